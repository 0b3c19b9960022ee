"""ZMP preview control of the cart-table model (Kajita et al., ICRA 2003).

The centre of mass moves at constant height z_c; per horizontal axis its state is
x = (c, ċ, c̈) and the input is the jerk u = c⃛. With the sampling period T,

    x_{k+1} = A x_k + B u_k,    A = [[1, T, T²/2], [0, 1, T], [0, 0, 1]],   B = (T³/6, T²/2, T),
    p_k     = C x_k,            C = (1, 0, −z_c/g)                          (the ZMP, "cart-table")

Preview control minimises Σ Q_e (p_k − p_ref,k)² + R Δu_k² with the reference known N steps
ahead. Katayama's augmented form (state (e_k, Δx_k): the ZMP error and the state increment)

    Ã = [[1, C A], [0, A]],  B̃ = [[C B], [B]],  Q̃ = diag(Q_e, 0, 0, 0)

has the stationary Riccati solution P̃ of  P̃ = Ãᵀ P̃ Ã − Ãᵀ P̃ B̃ (R + B̃ᵀ P̃ B̃)⁻¹ B̃ᵀ P̃ Ã + Q̃
(``scipy.linalg.solve_discrete_are``), the feedback gain K̃ = (R + B̃ᵀ P̃ B̃)⁻¹ B̃ᵀ P̃ Ã = (G_i, G_x),
and the preview gains (Ã_c = Ã − B̃ K̃, Ĩ = (1, 0, 0, 0)):

    G_d(1) = −G_i,   X_1 = −Ã_cᵀ P̃ Ĩ,   G_d(j) = (R + B̃ᵀ P̃ B̃)⁻¹ B̃ᵀ X_{j−1},   X_j = Ã_cᵀ X_{j−1}.

The control law is Kajita's eq. (7):

    u_k = −G_i Σ_{i≤k} (p_i − p_ref,i) − G_x x_k − Σ_{j=1}^{N} G_d(j) p_ref,k+j.

Why preview control and not a QP: the walking pattern here is planned once, before the
simulation, from a footstep list; the preview law is a fixed linear filter (two dot products per
sample), needs no solver, and its gains come from one Riccati equation. A LIPM QP would only pay
off with constraints the filter cannot express (ZMP bounds as inequalities); the planned ZMP of
the preview controller is checked against the support polygon instead (``gait.plan``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

GRAVITY = 9.81


@dataclass(frozen=True)
class PreviewController:
    """Kajita's preview controller for one horizontal axis (both axes use the same gains)."""

    period: float        #: s, T
    com_height: float    #: m, z_c
    preview: int         #: N, samples of reference ahead
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    gain_integral: float          #: G_i
    gain_state: np.ndarray        #: G_x (3,)
    gain_preview: np.ndarray      #: G_d(1..N) (N,)

    @classmethod
    def make(cls, period: float, com_height: float, preview_time: float = 1.6,
             q_error: float = 1.0, r_input: float = 1e-6) -> "PreviewController":
        T, zc = float(period), float(com_height)
        if not (T > 0 and zc > 0 and preview_time > 0):
            raise ValueError("period, com_height and preview_time must be positive")
        A = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
        B = np.array([T ** 3 / 6, T * T / 2, T])
        C = np.array([1.0, 0.0, -zc / GRAVITY])
        At = np.zeros((4, 4))
        At[0, 0] = 1.0
        At[0, 1:] = C @ A
        At[1:, 1:] = A
        Bt = np.concatenate(([C @ B], B)).reshape(4, 1)
        Qt = np.zeros((4, 4))
        Qt[0, 0] = q_error
        R = np.array([[r_input]])
        P = solve_discrete_are(At, Bt, Qt, R)
        S = float(r_input + (Bt.T @ P @ Bt)[0, 0])
        K = (Bt.T @ P @ At).ravel() / S
        Ac = At - Bt @ K.reshape(1, 4)
        N = int(round(preview_time / T))
        Gd = np.empty(N)
        Gd[0] = -K[0]
        X = -Ac.T @ P @ np.array([1.0, 0.0, 0.0, 0.0])
        for j in range(1, N):
            Gd[j] = float(Bt[:, 0] @ X) / S
            X = Ac.T @ X
        return cls(period=T, com_height=zc, preview=N, A=A, B=B, C=C, gain_integral=float(K[0]),
                   gain_state=K[1:].copy(), gain_preview=Gd)

    @property
    def omega(self) -> float:
        """rad/s, the pendulum's natural frequency √(g / z_c)."""
        return math.sqrt(GRAVITY / self.com_height)

    def run(self, zmp_ref: np.ndarray, x0=None) -> tuple[np.ndarray, np.ndarray]:
        """CoM states (M, 3) and ZMP (M,) for a reference of M samples (one axis or (M, 2) for
        both). The reference is held at its last value beyond its end."""
        ref = np.asarray(zmp_ref, float)
        if ref.ndim == 2:
            outs = [self.run(ref[:, i], None if x0 is None else np.asarray(x0)[:, i]) for i in range(ref.shape[1])]
            return np.stack([o[0] for o in outs], axis=-1), np.stack([o[1] for o in outs], axis=-1)
        M, N = len(ref), self.preview
        padded = np.concatenate((ref, np.full(N, ref[-1])))
        # Σ_j G_d(j) p_ref(k + j), j = 1..N, for every k at once
        future = np.lib.stride_tricks.sliding_window_view(padded[1:], N)[:M]
        preview_term = future @ self.gain_preview
        x = np.array([ref[0], 0.0, 0.0]) if x0 is None else np.asarray(x0, float).copy()
        A, B, C, Gx, Gi = self.A, self.B, self.C, self.gain_state, self.gain_integral
        states = np.empty((M, 3))
        zmp = np.empty(M)
        err_sum = 0.0
        for k in range(M):
            states[k] = x
            p = C @ x
            zmp[k] = p
            err_sum += p - ref[k]
            u = -Gi * err_sum - Gx @ x - preview_term[k]
            x = A @ x + B * u
        return states, zmp
