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

How a_des is fitted to the contact (``law=`` of the tracker, else the robot file's ``[standing]
tracking_law``, else ``TRACK_LAW``):

- ``"scale"`` (default; the OP2X's figures in README are measured with it): a = a_ref + α (a_des −
  a_ref) with the largest α ∈ [0, 1] whose wrench the foot can take (:func:`contact_rows`). When
  the feedforward's own wrench is outside (a state the plan never visits) α = 0: no feedback at all.
- ``"qp"``: a minimises (a − a_des)ᵀ M_ll (a − a_des) + COM_WEIGHT · m |c̈(a) − c̈_des|² subject to
  the contact rows (and, ``QP_ENVELOPE``, leg actuator envelopes), solved exactly by least-distance
  programming on NNLS (:func:`ldp`, :func:`nearest_feasible`, :func:`least_squares_feasible`).
  c̈(a) = F_xy(a)/m is the CoM acceleration the floor force gives; c̈_des is capture-point feedback
  on the CoM *measured in MuJoCo* relative to the support sole (COM_K), which sees what the
  joint angles cannot: the whole robot rotating with a foot that rolls on its soft contacts.
  Measured on the G1 (tests/test_standing_g1.py): its single-support pose held 1.8 s by "qp"
  (slip 0.2 mm, tilt 2.4°), while "scale" lets it fall (75°). On the OP2X's standing optimum
  "qp" gives the toe speed of the plan within 0.02 % but 3.67 m and 4.9 mm of slip against
  "scale"'s 3.77 m and 2.9 mm, so "scale" stays the default.

Before the window (the weight shift) the balance feedback of :mod:`kickverify.sim.balance` acts
as for any standing replay. The window opens ``replay.WHOLE_BODY_HOLD_S`` before the trajectory
(its first pose held) and stays open after it: the tracker holds the plan's last pose, the
balanced single-support end at rest, for the rest of the replay. (Until 2026-12-20 the balance
feedback took over there and put the kicking foot down; on the G1 that hand-off turned the support
foot by 5° and rolled it onto an edge: 3.4 of the 6.4 mm of slip of one replay, and 17° of roll
after another. The OP2X's standing optimum: slip 2.9 → 2.65 mm, toe and distance unchanged.)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kickverify.task.actuator import envelope_bounds

TRACK_OMEGA = 10.0  #: rad/s, bandwidth of the joint-error response
TRACK_ZETA = 2.0    #: damping ratio of the joint-error response (overdamped)
CONTACT_COP_MARGIN_M = 0.01     #: m the feedback keeps the centre of pressure inside the sole ...
CONTACT_COP_MARGIN_FRACTION = 0.25  #: ... at most this fraction of the sole's half-size (G1: 6 mm of 25)
CONTACT_FZ_MIN_FRACTION = 0.05  #: the feedback keeps the normal force above this share of the weight
LAWS = ("scale", "qp")
"""How the feedback is fitted to the contact: ``"scale"`` shrinks the whole feedback by one factor
α ∈ [0, 1] (along the way from a_ref to a_des); ``"qp"`` picks the accelerations nearest a_des in
the legs' kinetic-energy metric whose floor wrench the foot can take and whose torques are inside
the envelope (:func:`nearest_feasible`)."""
TRACK_LAW = "scale"
COM_WEIGHT = 30.0
"""``"qp"`` law with the centre of mass measured: weight of the CoM task (m |c̈ − c̈_des|², against the
joints' (a − a_des)ᵀ M (a − a_des))."""
QP_ENVELOPE = "none"
"""Which leg actuators the ``"qp"`` law keeps inside their envelope as rows of its problem:
``"none"`` (the actuators clip the torque as in every replay), ``"support"`` or ``"all"``."""
COM_K = 2.0
"""The CoM task is capture-point (DCM) feedback: the divergent component ξ = c + ċ/ω₀ of the
linear inverted pendulum (ω₀ = √(g/z_c)) made to converge to the plan's at rate k = COM_K ω₀, which
is the PD c̈_des = c̈_ref − k ω₀ (c − c_ref) − (ω₀ + k)(ċ − ċ_ref) on the CoM (the plan's c̈_ref from
its floor force: m c̈_ref = F_ref − m g)."""


def ldp(G, h):
    """Least distance programming: the x of smallest norm with ``G x ≥ h``, or None when no x
    satisfies it. Lawson & Hanson (Solving Least Squares Problems, 1974, ch. 23): with
    E = [Gᵀ; hᵀ] and f = (0, …, 0, 1), the non-negative least squares u ≥ 0 minimising |E u − f|
    gives the residual r = E u − f; r = 0 means infeasible, otherwise x = −r[:n] / r[n]."""
    from scipy.optimize import nnls

    G = np.asarray(G, float)
    h = np.asarray(h, float)
    m, n = G.shape
    if m == 0 or np.all(h <= 0):  # x = 0 is inside
        return np.zeros(n)
    E = np.empty((n + 1, m))
    E[:n] = G.T
    E[n] = h
    f = np.zeros(n + 1)
    f[n] = 1.0
    u = nnls(E, f, maxiter=50 * (n + m))[0]
    r = E @ u - f
    if -r[n] < 1e-10:
        return None
    return -r[:n] / r[n]


def least_squares_feasible(H, y, A, b):
    """The a minimising |H a − y|² subject to ``A a ≤ b`` (H of full column rank), or None when the
    rows admit no a: with H = Q R (QR), |H a − y|² = |R a − Qᵀ y|² + const, the
    :func:`nearest_feasible` problem of metric Rᵀ R about R⁻¹ Qᵀ y."""
    Q, R = np.linalg.qr(H)
    a0 = np.linalg.solve(R, Q.T @ y)
    return nearest_feasible(R.T, a0, A, b)


def nearest_feasible(L, a_des, A, b):
    """The a minimising |Lᵀ (a − a_des)|² subject to ``A a ≤ b`` (L lower triangular, L Lᵀ the
    metric), or None when the rows admit no a. By x = Lᵀ (a − a_des): the least-distance problem
    −A L⁻ᵀ x ≥ A a_des − b (:func:`ldp`)."""
    import scipy.linalg as sla

    Linv_T = sla.solve_triangular(L, np.eye(len(a_des)), lower=True).T   # L⁻ᵀ
    AL = A @ Linv_T
    x = ldp(-AL, A @ a_des - b)
    return None if x is None else a_des + Linv_T @ x


def contact_rows(info, cop_margin: float | None = None, fz_min_fraction: float | None = None,
                 cop_fraction: float | None = None):
    """(G, h) with G w ≤ h the floor wrench w = (F_x, F_y, F_z, M_x, M_y, M_z) at the sole that the
    support foot can take flat: F_z ≥ ``fz_min_fraction`` of the weight, the friction pyramid of the
    standing model's μ, the centre of pressure ``cop_margin`` inside the sole rectangle, the yaw
    moment within torsional friction (the standing OCP's contact model, with the replay's margins:
    ``cop_margin``, at most ``cop_fraction`` of each half-size)."""
    mu = info["mu"] / np.sqrt(2.0)
    (hx, hy), (cx, cy) = info["sole_half"], info["sole_centre"]
    cop_margin = CONTACT_COP_MARGIN_M if cop_margin is None else cop_margin
    fz_min_fraction = CONTACT_FZ_MIN_FRACTION if fz_min_fraction is None else fz_min_fraction
    cop_fraction = CONTACT_COP_MARGIN_FRACTION if cop_fraction is None else cop_fraction
    mx, my = np.minimum(cop_margin, cop_fraction * np.asarray(info["sole_half"], float))
    x_lo, x_hi = cx - hx + mx, cx + hx - mx
    y_lo, y_hi = cy - hy + my, cy + hy - my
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

    def __init__(self, robot, trajectory, ctrl, omega: float = TRACK_OMEGA, zeta: float = TRACK_ZETA,
                 law: str | None = None):
        from kickverify.ocp.standing import standing_model

        if law is None:   # the robot file's [standing] tracking_law, else the module's default
            law = robot.standing.get("tracking_law", TRACK_LAW)
        if law not in LAWS:
            raise ValueError(f"tracking law {law!r}: use one of {', '.join(LAWS)}")
        self.law = law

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
        self._act_speed = np.ascontiguousarray(leg.actuation[:, nr:])
        self._stall = np.array([a.stall_torque for a in leg.actuators], float)
        self._no_load = np.array([a.no_load_speed for a in leg.actuators], float)
        self.qp_failures = 0
        sup = {robot.joint_names[c] for c in info["support_cols"]} - {robot.joint_names[c] for c in info["kick_cols"]}
        on_support = [i for i, a in enumerate(leg.actuators) if a.joint in sup]
        self._envelope_rows = {"none": [], "support": on_support, "all": list(range(len(leg.actuators)))}[QP_ENVELOPE]
        self.com = None   #: (c, ċ) measured, relative to the support sole in world axes (set by wrap)
        from kickverify.ocp.standing import planned_com

        com, vcom, sole = planned_com(robot, trajectory, (leg, info))
        self.com_ref = np.ascontiguousarray(com - sole)
        self.vcom_ref = np.ascontiguousarray(vcom)
        self.force_ref = np.ascontiguousarray(trajectory.contact_wrench[:, :3])
        self.mass = info["weight"] / 9.81
        self.omega0 = float(np.sqrt(9.81 / self.com_ref[0, 2]))
        self._robot = robot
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
        the first sample its first pose at rest, after the last its last pose at rest)."""
        t = self.t
        if t_rel < t[0]:  # the hold before the trajectory: its first pose, at rest
            self._k, self._s = -1, 0.0
            return self.q_ref[0], self._zero, self._zero
        if t_rel > t[-1]:  # the hold after it: the last pose (the plan's balanced end), at rest
            self._k, self._s = len(t) - 2, 1.0
            return self.q_ref[-1], self._zero, self._zero
        k = int(np.clip(np.searchsorted(t, t_rel, side="right") - 1, 0, len(t) - 2))
        s = (t_rel - t[k]) / (t[k + 1] - t[k])
        s = min(1.0, max(0.0, s))
        self._k, self._s = k, s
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
        if self.law == "qp":
            return self._qp_torques(qt, vt, q, v, q_ref, v_ref, a_ref)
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

    def _qp_torques(self, qt, vt, q, v, q_ref, v_ref, a_ref):
        """The ``"qp"`` law: τ and the wrench are affine in the legs' accelerations a,
        (w, τ) = b + M_s a with b = Cᵀ RNEA(q, v, 0) and M_s the legs' columns of Cᵀ M C; a is the
        nearest to a_des (metric: the legs' block of M) with G w ≤ h and every leg actuator inside
        its envelope at its measured speed. Rows that admit no a: the envelope is dropped (the
        actuators clip anyway), then the contact too (a = a_des, clipped)."""
        nr, C = self.nr, self.C
        model, data = self.model, self.data
        self._as[:] = 0.0
        b = C.T @ pin.rnea(model, data, qt, vt, C @ self._as)
        M = pin.crba(model, data, qt)
        M = np.triu(M) + np.triu(M, 1).T
        Ms = C.T @ M @ C[:, nr:]
        a_des = a_ref + self.kp * (q_ref - q) + self.kd * (v_ref - v)
        Mr, Ml = Ms[:nr], Ms[nr:]
        P = self._to_act
        lo, hi = envelope_bounds(self._stall, self._no_load, self._act_speed @ v)
        PM = P @ Ml
        Pb = P @ b[nr:]
        rows = self._envelope_rows
        A = np.vstack([self.G @ Mr, PM[rows], -PM[rows]])
        rhs = np.concatenate([self.h - self.G @ b[:nr], (hi - Pb)[rows], (Pb - lo)[rows]])
        L = np.linalg.cholesky(Ml)
        if self.com is None:
            H, y = L.T, L.T @ a_des
        else:
            w = np.sqrt(COM_WEIGHT / self.mass)
            F_des = self.mass * self._com_acc_des()
            H = np.vstack([L.T, w * Mr[:2]])
            y = np.concatenate([L.T @ a_des, w * (F_des - b[:2])])
        a = least_squares_feasible(H, y, A, rhs)
        if a is None:
            nc = len(self.h)
            a = least_squares_feasible(H, y, A[:nc], rhs[:nc])
            self.qp_failures += 1
        if a is None:
            a = a_des
        tau = b + Ms @ a
        self.alpha = float(np.linalg.norm(a - a_ref) / max(np.linalg.norm(a_des - a_ref), 1e-12))
        self.wrench[:] = tau[:nr]
        return P @ tau[nr:]

    def _com_acc_des(self):
        """c̈_des (x, y) of the CoM task (COM_K) at the time of the last :meth:`reference`."""
        k, s_ = self._k, self._s
        c, cd = self.com
        if k < 0:   # the hold before the trajectory: the first pose at rest
            c_ref, v_ref, f_ref = self.com_ref[0], np.zeros(3), np.array([0.0, 0.0, self.mass * 9.81])
        else:
            c_ref = (1 - s_) * self.com_ref[k] + s_ * self.com_ref[k + 1]
            v_ref = (1 - s_) * self.vcom_ref[k] + s_ * self.vcom_ref[k + 1]
            f_ref = (1 - s_) * self.force_ref[k] + s_ * self.force_ref[k + 1]
        w0 = self.omega0
        kk = COM_K * w0
        return f_ref[:2] / self.mass - kk * w0 * (c[:2] - c_ref[:2]) - (w0 + kk) * (cd[:2] - v_ref[:2])

    def wrap(self, feedback, inside, t_rel):
        """A replay feedback callable(data, j, Qa, Va, Ta) that tracks by computed torque at the
        control ticks j where ``inside[j]`` and calls ``feedback`` (the balance feedback) elsewhere."""
        ctrl = self._ctrl
        rows = self.act_rows
        cols = self.cols
        A_inv = self._A_inv
        q_out, v_out, t_out = self._q_out, self._v_out, self._t_out
        n_ref = len(inside)
        ids = {}

        def fb(d, j, Qa, Va, Ta):
            qa, va, ta = feedback(d, j, Qa, Va, Ta)
            if j >= n_ref or not inside[j]:
                return qa, va, ta
            if self.law == "qp" and COM_WEIGHT > 0:
                import mujoco

                m = d.model
                if not ids:
                    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, self._robot.kick.support)
                    ids.update(site=sid, root=int(m.body_rootid[m.site_bodyid[sid]]))
                mujoco.mj_subtreeVel(m, d)
                r = ids["root"]
                self.com = (d.subtree_com[r] - d.site_xpos[ids["site"]], np.array(d.subtree_linvel[r]))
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
