"""Box-constrained feasibility-driven DDP (FDDP) for least-squares OCPs of a fixed-base leg.

The shared G1 problem of ``bench/bench_crocoddyl.py`` (issue 10) is a least-squares OCP with
torque bounds and no other constraint: for that class a Riccati/DDP method with analytic
derivatives needs far fewer operations per iteration than an interior-point method on the NLP
(Fatrop's 18 iterations cost 1.7x Crocoddyl's whole solve in its Riccati steps alone). This module
is that method, over the same Pinocchio model the bridge uses:

- **Problem** (:class:`ReachProblem`): x = (q, v) of a fixed-base model whose joints are all
  one-dimensional (nq = nv), u = τ with lb ≤ u ≤ ub; symplectic Euler with Δt,
  a = ABA(q, v, u), v⁺ = v + Δt a, q⁺ = q + Δt v⁺; running cost Δt (½ w_x ‖x − x_ref‖² +
  ½ w_u ‖u‖²); terminal cost ½ w_p ‖p(q) − p*‖² + ½ w_v ‖ṗ(q, v) − v*‖², p and ṗ a frame's
  position and linear velocity (LOCAL_WORLD_ALIGNED). The terminal residuals are handled by
  Gauss-Newton (L_xx = Rᵀ R), as Crocoddyl's residual costs are. ∂ṗ/∂q is Pinocchio's
  LOCAL_WORLD_ALIGNED frame-velocity derivative plus ω × J_lin: Pinocchio's leaves out the turn of
  the frame's axes (found by finite differences; Crocoddyl's frame-velocity residual uses it as
  it is, and stops 6e-6 above the optimum of this problem).
- **Derivatives**, analytic: ∂a/∂q, ∂a/∂v and M⁻¹ by Pinocchio's ``computeABADerivatives``,

      F_x = [[I + Δt² A_q, Δt I + Δt² A_v], [Δt A_q, I + Δt A_v]],   F_u = [[Δt² M⁻¹], [Δt M⁻¹]],

  the frame's ∂p/∂q and ∂ṗ/∂(q, v) by ``getFrameJacobian`` / ``getFrameVelocityDerivatives``.
- **Backward pass** (gaps f̄_{k+1} = F(x_k, u_k) − x_{k+1} included, as FDDP does):
  V'_x ← V'_x + V'_xx f̄', Q_x = ℓ_x + F_xᵀ V'_x, Q_u = ℓ_u + F_uᵀ V'_x, Q_xx = ℓ_xx + F_xᵀ V'_xx F_x
  (+ μ I), Q_uu = ℓ_uu + F_uᵀ V'_xx F_u (+ μ I), Q_ux = F_uᵀ V'_xx F_x; the step of the controls is
  the box-QP min ½ δuᵀ Q_uu δu + Q_uᵀ δu over lb − u ≤ δu ≤ ub − u: the unconstrained step
  k = −Q_uu⁻¹ Q_u with K = −Q_uu⁻¹ Q_ux where it lies inside the box (then it is the QP's solution),
  else projected Newton (:func:`box_qp`) with feedback K = −Q_uu,ff⁻¹ Q_ux,f on the free controls
  (zero on the clamped ones);
  V_x = Q_x + Kᵀ Q_uu k + Kᵀ Q_u + Q_uxᵀ k, V_xx = Q_xx + Kᵀ Q_uu K + Kᵀ Q_ux + Q_uxᵀ K.
  While the iterate is not yet a rollout (the guess, until a full step), the step is the
  unconstrained one, clamped in the forward pass, as Crocoddyl's BoxFDDP does: on the G1 problem
  the box-QP step from the guess overshoots (its full step raised the cost 512 → 605 where the
  clamped unconstrained one lowers it to 25.7).
- **Forward pass** (FDDP's nonlinear rollout): x̂_0 = x_0 + (α − 1) f̄_0 ... x̂_{k+1} =
  F(x̂_k, û_k) − (1 − α) f̄_{k+1}, û_k = clamp(u_k + α k_k + K_k (x̂_k − x_k)); a full step closes
  every gap.
- **Line search and stop**: α = 1, ½, ¼, … accepted when the cost falls by at least
  ``ACCEPT`` × the model's prediction ΔJ(α) = α Σ Q_uᵀk + ½ α² Σ kᵀ Q_uu k (or, with gaps open, rises
  by less than ``ACCEPT_RISE`` × it); μ shrinks ×10 after a long step, grows ×10 after a short one
  or a failed factorisation; stop when the iterate is feasible and |ΔJ(1)| < ``th_stop``.

:func:`solve` runs the compiled implementation (``kickverify.ocp._ddp``, C++ over Pinocchio's
double-precision algorithms, the same steps) when it is built and ``python=False``; the NumPy one
here otherwise. tests/test_ocp_ddp.py checks that both give the same iterates, the derivatives
against finite differences, and the optimum against IPOPT's on the same problem.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

ACCEPT = 0.1          #: a step is taken when the cost falls by this share of the predicted fall
ACCEPT_RISE = 2.0     #: ... or, gaps still open, rises by less than this share of the prediction
ALPHAS = tuple(0.5 ** i for i in range(11))  #: the line search's step lengths
REG_INIT, REG_MIN, REG_MAX, REG_FACTOR = 1e-9, 1e-9, 1e9, 10.0
STEP_LONG, STEP_SHORT = 0.5, 0.01  #: α above: μ shrinks; α at or below: μ grows
QP_MAX_ITER = 100


@dataclass
class ReachProblem:
    """The least-squares OCP of the module docstring (arrays in SI units)."""

    model: object            #: pinocchio.Model, fixed base, nq = nv
    frame_id: int            #: the frame whose terminal position and velocity are costed
    dt: float
    N: int
    x0: np.ndarray           #: (nq + nv,) the fixed initial state
    x_ref: np.ndarray        #: (nq + nv,) the running cost's reference state
    u_lb: np.ndarray
    u_ub: np.ndarray
    w_x: float
    w_u: float
    w_p: float
    w_v: float
    p_target: np.ndarray     #: (3,) m
    v_target: np.ndarray     #: (3,) m/s

    def __post_init__(self):
        if self.model.nq != self.model.nv:
            raise ValueError("ReachProblem needs one-dimensional joints (nq = nv): the model has "
                             f"nq = {self.model.nq}, nv = {self.model.nv}")
        for name in ("x0", "x_ref", "u_lb", "u_ub", "p_target", "v_target"):
            setattr(self, name, np.asarray(getattr(self, name), float))
        if not np.all(self.u_lb < self.u_ub):
            raise ValueError("every lower torque bound must lie below its upper bound")


@dataclass
class DDPResult:
    xs: np.ndarray           #: (N + 1, nx)
    us: np.ndarray           #: (N, nu)
    cost: float
    iterations: int
    converged: bool
    stop: float              #: |ΔJ(1)| of the last direction
    solve_s: float
    history: list = field(default_factory=list)  #: (cost, α, μ) per iteration


class _Model:
    """The problem's dynamics and costs with their derivatives (NumPy + Pinocchio)."""

    def __init__(self, prob: ReachProblem):
        import pinocchio as pin

        self.pin, self.p = pin, prob
        self.data = prob.model.createData()
        self.n = prob.model.nq

    def step(self, x, u):
        pin, p, n = self.pin, self.p, self.n
        q, v = x[:n], x[n:]
        a = pin.aba(p.model, self.data, q, v, u)
        v1 = v + p.dt * a
        return np.concatenate([q + p.dt * v1, v1])

    def step_derivatives(self, x, u):
        pin, p, n, dt = self.pin, self.p, self.n, self.p.dt
        q, v = x[:n], x[n:]
        Aq, Av, Minv = pin.computeABADerivatives(p.model, self.data, q, v, u)
        Minv = np.triu(Minv) + np.triu(Minv, 1).T  # Pinocchio fills the upper triangle
        eye = np.eye(n)
        Fx = np.block([[eye + dt * dt * Aq, dt * eye + dt * dt * Av], [dt * Aq, eye + dt * Av]])
        Fu = np.vstack([dt * dt * Minv, dt * Minv])
        return Fx, Fu

    def running_cost(self, x, u):
        p = self.p
        dx = x - p.x_ref
        return p.dt * 0.5 * (p.w_x * float(dx @ dx) + p.w_u * float(u @ u))

    def terminal(self, x, derivatives=False):
        pin, p, n = self.pin, self.p, self.n
        q, v = x[:n], x[n:]
        model, data = p.model, self.data
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        rp = np.array(data.oMf[p.frame_id].translation) - p.p_target
        rv = np.array(pin.getFrameVelocity(model, data, p.frame_id, pin.LOCAL_WORLD_ALIGNED).linear) - p.v_target
        cost = 0.5 * (p.w_p * float(rp @ rp) + p.w_v * float(rv @ rv))
        if not derivatives:
            return cost
        pin.computeJointJacobians(model, data, q)
        Jp = pin.getFrameJacobian(model, data, p.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        pin.computeForwardKinematicsDerivatives(model, data, q, v, np.zeros(n))
        dq, dv = pin.getFrameVelocityDerivatives(model, data, p.frame_id, pin.LOCAL_WORLD_ALIGNED)
        # Pinocchio's LOCAL_WORLD_ALIGNED ∂v/∂q lacks the turn of the frame's axes: the derivative of
        # the origin's linear velocity in world axes is that plus ω × J_lin (checked by finite
        # differences in tests/test_ocp_ddp.py; without it the gradient is off and the solver stops
        # 6e-6 above the optimum, as Crocoddyl's ResidualModelFrameVelocity does)
        J6 = pin.getFrameJacobian(model, data, p.frame_id, pin.LOCAL_WORLD_ALIGNED)
        w = J6[3:] @ v
        dq_lin = dq[:3] + np.cross(w[None, :], Jp.T).T
        Rp = np.hstack([Jp, np.zeros((3, n))])
        Rv = np.hstack([dq_lin, dv[:3]])
        Lx = p.w_p * Rp.T @ rp + p.w_v * Rv.T @ rv
        Lxx = p.w_p * Rp.T @ Rp + p.w_v * Rv.T @ Rv
        return cost, Lx, Lxx


def box_qp(H, g, lb, ub, x0, max_iter=QP_MAX_ITER):
    """min ½ xᵀ H x + gᵀ x over lb ≤ x ≤ ub (H positive definite) by projected Newton (Bertsekas;
    Tassa et al. 2014), from ``x0`` clipped into the box. Returns (x, free mask, Cholesky factor
    of H on the free set); None if H on the free set is not positive definite."""
    x = np.clip(x0, lb, ub)
    free = np.ones(len(g), bool)
    for _ in range(max_iter):
        grad = g + H @ x
        clamped = ((x <= lb) & (grad > 0)) | ((x >= ub) & (grad < 0))
        free = ~clamped
        if not free.any():
            break
        Hff = H[np.ix_(free, free)]
        try:
            L = np.linalg.cholesky(Hff)
        except np.linalg.LinAlgError:
            return None
        step = np.zeros_like(x)
        step[free] = -np.linalg.solve(Hff, grad[free])
        if float(np.abs(step).max()) < 1e-14:
            break
        f0 = float(0.5 * x @ H @ x + g @ x)
        alpha, moved = 1.0, False
        while alpha > 1e-10:
            xn = np.clip(x + alpha * step, lb, ub)
            fn = float(0.5 * xn @ H @ xn + g @ xn)
            if fn - f0 <= 0.1 * float(grad @ (xn - x)):  # Armijo on the projected arc
                x, moved = xn, True
                break
            alpha *= 0.5
        if not moved:
            break
    Hff = H[np.ix_(free, free)]
    try:
        L = np.linalg.cholesky(Hff) if free.any() else np.zeros((0, 0))
    except np.linalg.LinAlgError:
        return None
    return x, free, L


def solve(prob: ReachProblem, xs=None, us=None, max_iter=100, th_stop=1e-9, python=False) -> DDPResult:
    """Solve ``prob`` from (xs, us) (default: x0 at every knot, zero torque); the compiled solver
    unless ``python`` or it is not built."""
    if not python:
        try:
            from kickverify.ocp import _ddp  # noqa: F401
        except ImportError:
            python = True
    xs = np.tile(prob.x0, (prob.N + 1, 1)) if xs is None else np.array(xs, float)
    us = np.zeros((prob.N, prob.model.nv)) if us is None else np.array(us, float)
    nx = prob.model.nq + prob.model.nv
    if xs.shape != (prob.N + 1, nx) or us.shape != (prob.N, prob.model.nv):
        raise ValueError(f"the guess must be xs ({prob.N + 1}, {nx}) and us ({prob.N}, {prob.model.nv}); "
                         f"got {xs.shape} and {us.shape}")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(us))):
        raise ValueError("the guess has non-finite values")
    if not (max_iter >= 1 and th_stop > 0):
        raise ValueError(f"max_iter = {max_iter} must be >= 1 and th_stop = {th_stop} > 0")
    if python:
        return _solve_numpy(prob, xs, us, max_iter, th_stop)
    return _solve_compiled(prob, xs, us, max_iter, th_stop)


def compiled_solver(prob: ReachProblem):
    """The C++ solver (``kickverify.ocp._ddp.BoxFDDP``) of ``prob``: ``.solve(xs, us, max_iter,
    th_stop)`` and its pieces ``.step``, ``.step_derivatives``, ``.terminal``. ImportError if the
    module is not built."""
    from kickverify.ocp import _ddp

    return _ddp.BoxFDDP(prob.model.saveToString(), int(prob.frame_id), float(prob.dt), int(prob.N),
                        prob.x0, prob.x_ref, prob.u_lb, prob.u_ub, float(prob.w_x), float(prob.w_u),
                        float(prob.w_p), float(prob.w_v), prob.p_target, prob.v_target)


def _solve_compiled(prob, xs, us, max_iter, th_stop) -> DDPResult:
    solver = compiled_solver(prob)
    t0 = time.perf_counter()
    out = solver.solve(xs, us, int(max_iter), float(th_stop))
    dt = time.perf_counter() - t0
    return DDPResult(xs=np.array(out["xs"]), us=np.array(out["us"]), cost=float(out["cost"]),
                     iterations=int(out["iterations"]), converged=bool(out["converged"]), stop=float(out["stop"]),
                     solve_s=dt, history=[tuple(h) for h in out["history"]])


def _solve_numpy(prob, xs, us, max_iter, th_stop) -> DDPResult:
    t0 = time.perf_counter()
    m = _Model(prob)
    N, n = prob.N, prob.model.nq
    nx, nu = 2 * n, prob.model.nv
    lb, ub = prob.u_lb, prob.u_ub
    us = np.clip(us, lb, ub)

    def gaps_and_cost(xs, us):
        fs = np.zeros((N + 1, nx))
        fs[0] = prob.x0 - xs[0]
        cost = 0.0
        for k in range(N):
            fs[k + 1] = m.step(xs[k], us[k]) - xs[k + 1]
            cost += m.running_cost(xs[k], us[k])
        return fs, cost + m.terminal(xs[N])

    fs, cost = gaps_and_cost(xs, us)
    feasible = False  # the guess is not a rollout of its controls until a full step makes it one (as FDDP)
    mu = REG_INIT
    k_ff = np.zeros((N, nu))
    K_fb = np.zeros((N, nu, nx))
    history, converged, stop, it = [], False, math.inf, 0
    for it in range(1, max_iter + 1):
        # derivatives at the iterate
        Fxs, Fus = zip(*(m.step_derivatives(xs[k], us[k]) for k in range(N)))
        _, Lx_T, Lxx_T = m.terminal(xs[N], derivatives=True)
        # backward pass, retried with more regularisation when a Q_uu is not positive definite
        while True:
            ok, d1, d2 = _backward(prob, xs, us, fs, Fxs, Fus, Lx_T, Lxx_T, mu, k_ff, K_fb, feasible)
            if ok:
                break
            mu = min(mu * REG_FACTOR, REG_MAX)
            if mu >= REG_MAX:
                return DDPResult(xs, us, cost, it, False, stop, time.perf_counter() - t0, history)
        stop = abs(d1 + 0.5 * d2)
        if feasible and stop < th_stop:
            converged = True
            break
        # line search
        accepted = None
        for alpha in ALPHAS:
            xt, ut, ct = _forward(prob, m, xs, us, fs, k_ff, K_fb, alpha, feasible)
            if not math.isfinite(ct):
                continue
            predicted = alpha * d1 + 0.5 * alpha * alpha * d2
            change = ct - cost
            if predicted < 0.0:
                if change <= ACCEPT * predicted:
                    accepted = (alpha, xt, ut, ct)
                    break
            elif change <= ACCEPT_RISE * predicted:  # gaps open: a small rise closes them
                accepted = (alpha, xt, ut, ct)
                break
        if accepted is None:
            mu = min(mu * REG_FACTOR, REG_MAX)
            history.append((cost, 0.0, mu))
            if mu >= REG_MAX:
                break
            continue
        alpha, xs, us, cost = accepted
        feasible = feasible or alpha == 1.0
        fs, _ = gaps_and_cost(xs, us) if not feasible else (np.zeros((N + 1, nx)), None)
        if alpha > STEP_LONG:
            mu = max(mu / REG_FACTOR, REG_MIN)
        if alpha <= STEP_SHORT:
            mu = min(mu * REG_FACTOR, REG_MAX)
        history.append((cost, alpha, mu))
    return DDPResult(xs=xs, us=us, cost=cost, iterations=it, converged=converged, stop=stop,
                     solve_s=time.perf_counter() - t0, history=history)


def _backward(prob, xs, us, fs, Fxs, Fus, Lx_T, Lxx_T, mu, k_ff, K_fb, feasible):
    N = prob.N
    nx, nu = xs.shape[1], us.shape[1]
    dt = prob.dt
    Vxx = Lxx_T.copy()
    Vx = Lx_T + Vxx @ fs[N]
    d1 = d2 = 0.0
    for k in range(N - 1, -1, -1):
        Fx, Fu = Fxs[k], Fus[k]
        lx = dt * prob.w_x * (xs[k] - prob.x_ref)
        lu = dt * prob.w_u * us[k]
        VxxFx = Vxx @ Fx
        Qx = lx + Fx.T @ Vx
        Qu = lu + Fu.T @ Vx
        Qxx = dt * prob.w_x * np.eye(nx) + Fx.T @ VxxFx + mu * np.eye(nx)
        Quu = dt * prob.w_u * np.eye(nu) + Fu.T @ Vxx @ Fu + mu * np.eye(nu)
        Qux = Fu.T @ VxxFx
        try:
            np.linalg.cholesky(Quu)
        except np.linalg.LinAlgError:
            return False, 0.0, 0.0
        kk = -np.linalg.solve(Quu, Qu)
        lo, hi = prob.u_lb - us[k], prob.u_ub - us[k]
        if not feasible or (np.all(kk >= lo) and np.all(kk <= hi)):
            # the unconstrained step: while gaps are open (the guess) clamped in the rollout, as
            # BoxFDDP does; inside the box it is the box-QP's own solution
            K = -np.linalg.solve(Quu, Qux)
        else:  # the box-QP step, feedback on the free controls
            qp = box_qp(Quu, Qu, lo, hi, k_ff[k])
            if qp is None:
                return False, 0.0, 0.0
            kk, free, L = qp
            K = np.zeros((nu, nx))
            if free.any():
                K[free] = -np.linalg.solve(Quu[np.ix_(free, free)], Qux[free])
        k_ff[k], K_fb[k] = kk, K
        d1 += float(Qu @ kk)
        d2 += float(kk @ Quu @ kk)
        Vx = Qx + K.T @ (Quu @ kk) + K.T @ Qu + Qux.T @ kk
        Vxx = Qxx + K.T @ Quu @ K + K.T @ Qux + Qux.T @ K
        Vxx = 0.5 * (Vxx + Vxx.T)
        Vx = Vx + Vxx @ fs[k]
    return True, d1, d2


def _forward(prob, m, xs, us, fs, k_ff, K_fb, alpha, feasible):
    N = prob.N
    xt = np.empty_like(xs)
    ut = np.empty_like(us)
    xt[0] = prob.x0 if feasible or alpha == 1.0 else xs[0] + alpha * fs[0]
    cost = 0.0
    for k in range(N):
        ut[k] = np.clip(us[k] + alpha * k_ff[k] + K_fb[k] @ (xt[k] - xs[k]), prob.u_lb, prob.u_ub)
        cost += m.running_cost(xt[k], ut[k])
        nxt = m.step(xt[k], ut[k])
        xt[k + 1] = nxt if feasible or alpha == 1.0 else nxt - (1.0 - alpha) * fs[k + 1]
        if not np.all(np.isfinite(xt[k + 1])):
            return xt, ut, math.inf
    return xt, ut, cost + m.terminal(xt[N])
