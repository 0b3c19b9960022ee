"""Whole-body tracking of a standing kick: computed torque on the robot rooted at its support sole.

A whole-body standing trajectory (:mod:`kickverify.ocp.standing`, it carries a planned contact
wrench) moves both legs and, through the support leg, the trunk. Joint PD with the plan's torques
as feedforward tracks it poorly (measured: the support foot tips 7–17° and slips 55 mm): a PD on the
support ankle sees the whole robot's inertia, and every tracking error of one joint changes the
torque the others need. This module closes the loop through the model the plan was made on.

Law, at every control tick inside the trajectory's window:

    a_des = a_ref + K_p (q_ref − q) + K_d (v_ref − v)                   (the legs' coordinates)
    τ     = Cᵀ RNEA_s(C q_s, C v_s, C a_s),  q_s = (0, q), v_s = (0, v), a_s = (0, a_des)

with RNEA_s the inverse dynamics of the robot rooted at its support sole (six root joints at the
sole, held still: the support foot flat and not slipping, the plan's own contact model) and C its
couplings. Its leg rows are the joint torques that give the legs the wanted accelerations *with the
foot held*; its root rows are the floor wrench that this needs (the same quantity the OCP bounds).
The leg torques go to the actuators through the transmission (least squares), as feedforward with
no joint PD on the legs; the envelope clips them as always. Arms and head, locked onto the trunk
in the model, keep their own PD. K_p = ω², K_d = 2ζω: a critically damped second-order error
response of bandwidth ω, the same for every joint (the inertia is in the law, not in the gains).

Outside the window (the weight shift before, the hold after) the balance feedback of
:mod:`kickverify.sim.balance` acts as for any standing replay.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

TRACK_OMEGA = 10.0  #: rad/s, bandwidth of the joint-error response
TRACK_ZETA = 2.0    #: damping ratio of the joint-error response (overdamped)
CONTACT_COP_MARGIN_M = 0.01     #: m the feedback keeps the centre of pressure inside the sole
CONTACT_FZ_MIN_FRACTION = 0.05  #: the feedback keeps the normal force above this share of the weight


def contact_rows(info, cop_margin: float = CONTACT_COP_MARGIN_M, fz_min_fraction: float = CONTACT_FZ_MIN_FRACTION):
    """(G, h) with G w ≤ h the floor wrench w = (F_x, F_y, F_z, M_x, M_y, M_z) at the sole that the
    support foot can take flat: F_z ≥ ``fz_min_fraction`` of the weight, the friction pyramid of the
    standing model's μ, the centre of pressure ``cop_margin`` inside the sole rectangle, the yaw
    moment within torsional friction (the standing OCP's contact model, with the replay's margins)."""
    mu = info["mu"] / np.sqrt(2.0)
    (hx, hy), (cx, cy) = info["sole_half"], info["sole_centre"]
    x_lo, x_hi = cx - hx + cop_margin, cx + hx - cop_margin
    y_lo, y_hi = cy - hy + cop_margin, cy + hy - cop_margin
    r = info["mu"] * info["torsion_radius"]
    G = np.array([
        [0, 0, -1, 0, 0, 0],                                # F_z ≥ f_min
        [1, 0, -mu, 0, 0, 0], [-1, 0, -mu, 0, 0, 0],        # |F_x| ≤ μ F_z / √2
        [0, 1, -mu, 0, 0, 0], [0, -1, -mu, 0, 0, 0],        # |F_y| ≤ μ F_z / √2
        [0, 0, -x_hi, 0, -1, 0], [0, 0, x_lo, 0, 1, 0],     # x_lo ≤ −M_y / F_z ≤ x_hi
        [0, 0, -y_hi, 1, 0, 0], [0, 0, y_lo, -1, 0, 0],     # y_lo ≤ M_x / F_z ≤ y_hi
        [0, 0, -r, 0, 0, 1], [0, 0, -r, 0, 0, -1],          # |M_z| ≤ μ r F_z
    ], float)
    h = np.zeros(len(G))
    h[0] = -fz_min_fraction * info["weight"]
    return G, h


class WholeBodyTracker:
    """Computed-torque tracking of a whole-body standing trajectory (module docstring)."""

    def __init__(self, robot, trajectory, ctrl, omega: float = TRACK_OMEGA, zeta: float = TRACK_ZETA):
        from kickverify.ocp.standing import standing_model

        leg, info = standing_model(robot)
        self.leg, self.info = leg, info
        nr = info["n_root"]
        self.nr = nr
        names = list(leg.joint_names[nr:])
        if sorted(names) != sorted(trajectory.joint_names):
            raise ValueError("the trajectory's coordinates are not the standing model's legs")
        self.cols = np.array([robot.index(n) for n in names], int)        # robot coordinates of the legs
        traj_idx = [list(trajectory.joint_names).index(n) for n in names]
        self.t = np.asarray(trajectory.t, float)
        self.q_ref = np.ascontiguousarray(trajectory.q[:, traj_idx])
        self.v_ref = np.ascontiguousarray(trajectory.v[:, traj_idx])
        self.a_ref = np.ascontiguousarray(trajectory.a[:, traj_idx])
        self.kp, self.kd = omega ** 2, 2.0 * zeta * omega
        self._zero = np.zeros(len(names))
        self.G, self.h = contact_rows(info)
        self.alpha = 1.0
        self.model = leg.pin_model
        self.data = self.model.createData()
        self.C = np.ascontiguousarray(leg.coupling)
        # actuators: the robot's, those of the legs get the computed torque
        robot_acts = [a.name for a in robot.actuators]
        leg_acts = [a.name for a in leg.actuators]
        self.act_rows = np.array([robot_acts.index(n) for n in leg_acts], int)
        # τ_legs = A_legᵀ τ_act  ->  τ_act = pinv(A_legᵀ) τ_legs
        self._to_act = np.linalg.pinv(leg.actuation[:, nr:].T)
        # measured independent coordinates from the actuators' joints: q_act = A q
        self._A_inv = np.linalg.pinv(ctrl.A)
        self._ctrl = ctrl
        n = leg.nq
        self._qs = np.zeros(n)
        self._vs = np.zeros(n)
        self._as = np.zeros(n)
        self.wrench = np.zeros(6)
        self._q_out = np.zeros(ctrl.n)
        self._v_out = np.zeros(ctrl.n)
        self._t_out = np.zeros(ctrl.n)

    def reference(self, t_rel: float):
        """(q, v, a) of the legs at trajectory time ``t_rel`` (linear between the samples; before
        the first sample its pose at rest)."""
        t = self.t
        if t_rel < t[0]:  # the hold before the trajectory: its first pose, at rest
            return self.q_ref[0], self._zero, self._zero
        k = int(np.clip(np.searchsorted(t, t_rel, side="right") - 1, 0, len(t) - 2))
        s = (t_rel - t[k]) / (t[k + 1] - t[k])
        s = min(1.0, max(0.0, s))
        return ((1 - s) * self.q_ref[k] + s * self.q_ref[k + 1], (1 - s) * self.v_ref[k] + s * self.v_ref[k + 1],
                (1 - s) * self.a_ref[k] + s * self.a_ref[k + 1])

    def torques(self, q, v, t_rel: float) -> np.ndarray:
        """The legs' actuator torques (in the order of the standing model's actuators) for the
        measured legs' coordinates ``q``, ``v`` at trajectory time ``t_rel``; also sets
        :attr:`wrench`, the floor wrench at the sole this asks for."""
        q_ref, v_ref, a_ref = self.reference(t_rel)
        nr = self.nr
        self._qs[nr:] = q
        self._vs[nr:] = v
        C = self.C
        qt, vt = C @ self._qs, C @ self._vs
        self._as[nr:] = a_ref
        tau0 = C.T @ pin.rnea(self.model, self.data, qt, vt, C @ self._as)
        self._as[nr:] += self.kp * (q_ref - q) + self.kd * (v_ref - v)
        tau1 = C.T @ pin.rnea(self.model, self.data, qt, vt, C @ self._as)
        # the feedback's share: as much as keeps the floor wrench the contact can give (τ and the
        # wrench are affine in the acceleration, so along the way from a_ref to a_des too)
        G, h = self.G, self.h
        w0, dw = tau0[:nr], tau1[:nr] - tau0[:nr]
        rate = G @ dw
        room = h - G @ w0
        grows = rate > 1e-12
        alpha = float(np.min(np.maximum(room[grows], 0.0) / rate[grows], initial=1.0)) if grows.any() else 1.0
        self.alpha = alpha = min(1.0, max(0.0, alpha))
        tau = tau0 + alpha * (tau1 - tau0)
        self.wrench[:] = tau[:nr]
        return self._to_act @ tau[nr:]

    def wrap(self, feedback, inside, t_rel):
        """A replay feedback callable(data, j, Qa, Va, Ta) that tracks by computed torque at the
        control ticks j where ``inside[j]`` and calls ``feedback`` (the balance feedback) elsewhere."""
        ctrl = self._ctrl
        rows = self.act_rows
        cols = self.cols
        A_inv = self._A_inv
        q_out, v_out, t_out = self._q_out, self._v_out, self._t_out
        n_ref = len(inside)

        def fb(d, j, Qa, Va, Ta):
            qa, va, ta = feedback(d, j, Qa, Va, Ta)
            if j >= n_ref or not inside[j]:
                return qa, va, ta
            q_act = d.qpos[ctrl.qpos]
            v_act = d.qvel[ctrl.dof]
            q_ind = A_inv @ q_act
            v_ind = A_inv @ v_act
            tau = self.torques(q_ind[cols], v_ind[cols], float(t_rel[j]))
            q_out[:], v_out[:], t_out[:] = qa, va, ta
            q_out[rows] = q_act[rows]   # no joint PD on the legs: the law above is the feedback
            v_out[rows] = v_act[rows]
            t_out[rows] = tau
            return q_out, v_out, t_out

        return fb
