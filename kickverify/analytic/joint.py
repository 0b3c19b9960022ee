"""The analytic kick on the robot: defaults from the robot, IK, inverse dynamics (§II on a robot).

``generate(robot, spec)`` plans the phases (``phases.plan_phases``), turns the swing angle θ_l(t)
into sagittal foot offsets (eq 10), solves the kicking leg's inverse kinematics with Pinocchio
relative to the nominal stance (trunk and support foot fixed, the kicking foot keeps its stance
orientation), differentiates it exactly (v = J⁺ ẋ, a = J⁺ (ẍ − J̇v)), and computes the joint torques
by RNEA with the trunk fixed. The result is a ``KickTrajectory``.

Defaults for τ_h and ω_k
------------------------
The paper takes τ_h from the actuator's specification and ω_k as the peak hip velocity, and assumes
the hip holds τ_h all the way up to ω_k. A DC-motor actuator cannot: its torque falls linearly
from stall τ_s at rest to zero at the no-load speed ω_0 (back-EMF). For a swing of the hip with
the other leg joints held, each actuator group a turns at |A_a,hip| ω, so the hip speed is at most
ω_max = min_a ω_0,a / |A_a,hip| and the torque the envelope still allows at hip speed ω is
τ_env(ω) = Σ_a |A_a,hip| τ_s,a (1 − |A_a,hip| ω / ω_0,a). The defaults put the constant-torque
rectangle of the paper's swing under that line:

    ω_k = f · ω_max,  τ_h = τ_env(ω_k)     (f = ``spec.envelope_fraction``, default 0.85)

so the hip can hold τ_h at every speed up to ω_k. f trades peak speed (the kick's goal) against
acceleration (swing angle and time); 0.85 keeps θ_pre inside the OP2X's backward hip range. On
other robots it may not (the G1's θ_pre would be −24 rad, TALOS's ankle pitch would leave its
range at θ_post): when the spec leaves ω_k to the robot and the default puts a phase outside a
joint range, ``generate`` uses the largest ω_k below it that keeps every phase inside the ranges
(bisection, τ_h = τ_env at that ω_k) and says so in ``defaults_used["omega_kick"]`` ("LOWERED to
..., the default ... fails: <the reason>"); an explicit ω_k is never changed. Hip-range failures
name the hip pitch angle a phase needs, q = q_stance + s θ_l, and the joint's own range. The
audit shows what the choice costs: gravity is not in the paper's τ_h, and the OCP uses the whole
envelope rather than one rectangle under it.

I_l is the kicking leg's inertia about the hip pitch axis from the full rigid-body model at the
impact pose (the IK solution at θ_k), including the actuators' reflected rotor inertia, which the
hip torque must accelerate too. It is reported beside the links-only value and the paper's
five-mass approximation (one point mass per limb and one for the trunk, [9] of the paper).

IK and the reach of the eq-(10) circle
--------------------------------------
``LegKinematics.solve`` runs plain Gauss-Newton first (its solution is unchanged wherever it
converges inside the joint limits) and falls back to damped least squares (Levenberg-Marquardt,
steps of at most IK_MAX_STEP, projected onto the joint limits). Eq (10) moves the sole on a circle
of radius L = z_h − r_b about a point L above its stance position. With the trunk fixed and the
sole keeping its stance orientation the leg can follow that circle only as far as its reach and
joint limits allow. On the OP2X the parallel leg keeps the foot parallel to the pelvis, so the sole
moves like the tip of two 0.26 m bars whose effective base lies h_B = 0.497 m above the stance
sole. That base sits below the hip pitch axis (z_h = 0.676 m) by the 0.1045 m knee link plus the
0.0746 m ankle height. The sole is then
√(L² + (L − h_B)² − 2 L (L − h_B) cos θ_l) from that base, which grows with |θ_l| because L > h_B,
and the knee is straight (its lower limit 0 rad) once that reaches 0.52 m. For r_b = 0.07–0.12 m
this happens at |θ_l| = 0.61–0.88 rad, while θ_post = θ_k + θ_ext + θ_sw (eq 7) reaches 0.43–0.90 rad.
So the kick fails on the leg's reach, not on the IK. ``generate`` therefore follows the circle
over the swing angles the plan visits (θ_pre or 0 to θ_post) before sampling the trajectory, and
raises a one-line SpecError naming the reach or the joint limit, the first swing angle that fails,
the shortfall and the fix. :func:`circle_within_reach` gives the same verdict without building the
kick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kickverify.analytic.phases import PHASE_LABELS, PhasePlan, plan_phases
from kickverify.errors import SpecError
from kickverify.spec import KickSpec
from kickverify.task.actuator import envelope_bounds
from kickverify.trajectory import KickTrajectory

IK_TOL = 1e-10
IK_MAX_ITER = 50
IK_DAMPED_MAX_ITER = 500   #: Levenberg-Marquardt iterations of the fallback / closest-pose solve
IK_MAX_STEP = 0.2          #: rad: largest change of one leg coordinate in one damped step
LIMIT_TOL = 1e-9           #: rad: tolerance of the joint-limit checks
REACH_STEP = 0.01          #: rad: step of θ_l in the reach sweep along the eq-(10) circle
REACH_THETA_TOL = 1e-6     #: rad: resolution of the first out-of-reach swing angle


@dataclass
class AnalyticKick:
    """The analytic kick: the plan, the trajectory and the figures the CLI prints."""

    plan: PhasePlan
    trajectory: KickTrajectory
    spec: KickSpec
    inertia_full: float          #: kg m², links + reflected rotors, impact pose (the default I_l)
    inertia_links: float         #: kg m², links only, impact pose
    inertia_five_mass: float     #: kg m², five-mass approximation, impact pose
    omega_max: float             #: rad/s, hip speed at which the envelope gives no torque
    torque_envelope_at_kick: float  #: N m, τ_env(ω_k)
    hip_height: float            #: z_h, m
    contact_height: float        #: h_c, m
    defaults_used: dict = field(default_factory=dict)

    def figures(self) -> dict:
        p = self.plan
        return dict(
            theta_kick=p.theta_kick, theta_kick_paper=p.theta_kick_paper, theta_swing=p.theta_swing,
            theta_pre=p.theta_pre, theta_ret=p.theta_ret, theta_post=p.theta_post, theta_ext=p.theta_ext,
            t_pre=p.t_pre, t_swing=p.t_swing, t_ext=p.t_ext, t_ret=p.t_return, t_kick=p.t_kick,
            f_gait=p.f_gait, omega_kick=p.omega_kick, alpha_kick=p.alpha_kick, torque_hip=p.torque_hip,
            inertia_leg=p.inertia_leg, inertia_leg_full=self.inertia_full, inertia_leg_links=self.inertia_links,
            inertia_leg_five_mass=self.inertia_five_mass, prepare_case=p.prepare_case,
            hip_height=self.hip_height, contact_height=self.contact_height, omega_max=self.omega_max,
            torque_envelope_at_kick=self.torque_envelope_at_kick, t_impact=p.t_impact,
            impact_foot_speed=self.trajectory.impact_foot_speed, defaults_used=self.defaults_used,
            kick_direction_deg=float(self.spec.kick_direction_deg),
            kicking_foot=self.trajectory.parameters.get("kicking_foot"),
            turn_time=float(self.trajectory.parameters.get("turn_time", 0.0)),
        )


# ------------------------------------------------------------------------------------------ IK
class LegKinematics:
    """IK and its exact derivatives for the kicking foot, on the fixed-trunk leg model."""

    def __init__(self, leg):
        import pinocchio as pin

        self.pin = pin
        self.leg = leg
        self.model = leg.pin_model
        self.data = self.model.createData()
        q0 = leg.tree_q(leg.q_stance)
        pin.framesForwardKinematics(self.model, self.data, q0)
        self.sole0 = self.data.oMf[leg.sole_id].copy()
        self.contact0 = self.data.oMf[leg.contact_id].translation.copy()
        self.target_rotation = np.array(self.sole0.rotation)  #: the sole's orientation the IK holds
        self.q_start = np.array(leg.q_stance, float)           #: the pose at θ_l = 0 (a directed kick's: turned)

    def _jac(self, frame_id, q_tree):
        pin = self.pin
        J = pin.computeFrameJacobian(self.model, self.data, q_tree, frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J @ self.leg.coupling

    def solve(self, position, q_guess):
        """Leg coordinates putting the sole frame at ``position`` with its stance orientation.

        First the plain Gauss-Newton iteration from ``q_guess`` (it converges quadratically inside
        the workspace, and its solution is kept bit for bit wherever it converges inside the joint
        limits). If it does not converge, or converges outside the joint limits, a damped
        least-squares (Levenberg-Marquardt) iteration with step limiting and projection onto the
        joint limits takes over from ``q_guess``. If that cannot reach the target either, SpecError
        names how far the target lies beyond the leg's reach (or which joint limit stops it).
        """
        status, q, residual = self.solve_status(position, q_guess)
        if status != "reach":
            return q  # "joint limit": a solution outside the limits; the caller's limit check names the joint
        raise SpecError(f"reach: the sole target {np.round(position, 4).tolist()} m lies "
                        f"{np.linalg.norm(residual[:3]):.4g} m beyond the leg's reach with the stance orientation "
                        f"({self.describe_limits(q)}): lower theta_ext or move the ball closer")

    def solve_status(self, position, q_guess):
        """(status, q, e) of the IK for ``position``: status "ok" (q within the joint limits, e = 0),
        "joint limit" (the target is reachable only outside the limits: q is that solution) or
        "reach" (no pose within the limits reaches it: q is the closest one, e the error left)."""
        q = self._solve_gauss_newton(position, q_guess)
        if q is not None and self.within_limits(q):
            return "ok", q, np.zeros(6)
        q_damped, residual = self.solve_closest(position, q_guess)
        if np.linalg.norm(residual) < IK_TOL:
            return "ok", q_damped, residual
        if q is not None:
            return "joint limit", q, residual
        return "reach", q_damped, residual

    def _sole_error(self, position, q):
        """(tree q, 6-vector error): sole position error (m) and orientation error log3 (rad)."""
        pin = self.pin
        qt = self.leg.tree_q(q)
        pin.framesForwardKinematics(self.model, self.data, qt)
        oMf = self.data.oMf[self.leg.sole_id]
        err = np.concatenate([position - oMf.translation, pin.log3(self.target_rotation @ oMf.rotation.T)])
        return qt, err

    def _solve_gauss_newton(self, position, q_guess):
        """Undamped Gauss-Newton, q ← q + J⁺ e; None if it does not converge in IK_MAX_ITER steps."""
        q = np.array(q_guess, float)
        for _ in range(IK_MAX_ITER):
            qt, err = self._sole_error(position, q)
            if not np.all(np.isfinite(err)):
                return None
            if np.linalg.norm(err) < IK_TOL:
                return q
            J = self._jac(self.leg.sole_id, qt)
            q = q + np.linalg.lstsq(J, err, rcond=None)[0]
        return None

    def within_limits(self, q, tol=LIMIT_TOL) -> bool:
        return bool(np.all(q >= self.leg.lower - tol) and np.all(q <= self.leg.upper + tol))

    def solve_closest(self, position, q_guess):
        """(q, e): the leg coordinates within the joint limits that bring the sole closest to
        ``position`` with its stance orientation (least squares of the 6-vector error e, metres and
        radians), and the error left there (zero up to IK_TOL if the target is reachable).

        Levenberg-Marquardt: Δq = (J_fᵀ J_f + λ diag(J_fᵀ J_f) + λ ε I)⁻¹ J_fᵀ e over the free joints f
        (a joint at a limit with the gradient pushing it outward is held), each step scaled to
        at most IK_MAX_STEP rad per joint and projected onto [lower, upper]; λ shrinks on success
        and grows on failure.
        """
        lower, upper = self.leg.lower, self.leg.upper
        q = np.clip(np.array(q_guess, float), lower, upper)
        qt, err = self._sole_error(position, q)
        cost = float(err @ err)
        damping = 1e-3
        for _ in range(IK_DAMPED_MAX_ITER):
            if math.sqrt(cost) < IK_TOL:
                break
            J = self._jac(self.leg.sole_id, qt)
            gradient = J.T @ err  # the cost decreases along +gradient
            held = ((q <= lower + LIMIT_TOL) & (gradient < 0)) | ((q >= upper - LIMIT_TOL) & (gradient > 0))
            free = ~held
            if not np.any(free):
                break
            Jf = J[:, free]
            H = Jf.T @ Jf
            improved = False
            while damping < 1e12:
                A = H + damping * (np.diag(np.diag(H)) + 1e-9 * np.eye(len(H)))
                step = np.zeros_like(q)
                step[free] = np.linalg.solve(A, Jf.T @ err)
                biggest = np.abs(step).max()
                if biggest > IK_MAX_STEP:
                    step *= IK_MAX_STEP / biggest
                q_new = np.clip(q + step, lower, upper)
                qt_new, err_new = self._sole_error(position, q_new)
                cost_new = float(err_new @ err_new)
                if cost_new < cost:
                    improved = True
                    change = cost - cost_new
                    q, qt, err, cost = q_new, qt_new, err_new, cost_new
                    damping = max(damping / 3.0, 1e-12)
                    break
                damping *= 4.0
            if not improved or change <= 1e-16 * max(cost, 1e-30) or np.abs(step).max() < 1e-14:
                break
        return q, err

    def describe_limits(self, q) -> str:
        """The joints of ``q`` at (or beyond) a limit, e.g. "right_knee_pitch at its lower limit 0 rad"."""
        parts = []
        for i, name in enumerate(self.leg.joint_names):
            if q[i] <= self.leg.lower[i] + 1e-6:
                parts.append(f"{name} at its lower limit {self.leg.lower[i]:.4g} rad")
            elif q[i] >= self.leg.upper[i] - 1e-6:
                parts.append(f"{name} at its upper limit {self.leg.upper[i]:.4g} rad")
        return ", ".join(parts) if parts else "no joint at a limit: the leg's reach with the sole's orientation"

    def rates(self, q, xdot, xddot, omega=None, omega_dot=None):
        """(v, a) of the leg coordinates for sole linear velocity/acceleration and angular velocity/
        acceleration (world frame; default zero: the orientation held)."""
        pin = self.pin
        omega = np.zeros(3) if omega is None else np.asarray(omega, float)
        omega_dot = np.zeros(3) if omega_dot is None else np.asarray(omega_dot, float)
        qt = self.leg.tree_q(q)
        J = self._jac(self.leg.sole_id, qt)
        pinv = np.linalg.pinv(J)
        v = pinv @ np.concatenate([xdot, omega])
        vt = self.leg.coupling @ v
        pin.forwardKinematics(self.model, self.data, qt, vt, np.zeros_like(vt))
        drift = pin.getFrameClassicalAcceleration(self.model, self.data, self.leg.sole_id, pin.LOCAL_WORLD_ALIGNED)
        a = pinv @ (np.concatenate([xddot, omega_dot]) - np.concatenate([drift.linear, drift.angular]))
        return v, a

    def contact_velocity(self, q, v):
        qt = self.leg.tree_q(q)
        return (self._jac(self.leg.contact_id, qt) @ v)[:3]

    def torques(self, q, v, a):
        """Inverse dynamics (RNEA, trunk fixed) in leg coordinates: Cᵀ τ_tree."""
        C = self.leg.coupling
        tau = self.pin.rnea(self.model, self.data, C @ q, C @ v, C @ a)
        return C.T @ tau

    def inertia_five_mass(self, q) -> float:
        """The leg as one point mass at its CoM (five-mass model: one mass per limb), about the
        hip pitch axis: m_leg · d², d the CoM's distance from the axis."""
        pin = self.pin
        leg = self.leg
        qt = leg.tree_q(q)
        pin.forwardKinematics(self.model, self.data, qt)
        jid = leg.hip_joint_id
        axis_placement = self.data.oMi[jid]
        axis = axis_placement.rotation @ np.array(_joint_axis(self.model, jid), float)
        below = [j for j in range(1, self.model.njoints) if _is_descendant(self.model, j, jid)]
        mass = sum(self.model.inertias[j].mass for j in below)
        com = sum(self.model.inertias[j].mass * (self.data.oMi[j].act(self.model.inertias[j].lever)) for j in below) / mass
        r = com - axis_placement.translation
        d2 = r @ r - (r @ axis) ** 2
        return float(mass * d2)


def _joint_axis(model, jid):
    name = model.joints[jid].shortname()
    if name.startswith("JointModelR") and name[-1] in "XYZ":
        return {"X": [1, 0, 0], "Y": [0, 1, 0], "Z": [0, 0, 1]}[name[-1]]
    if hasattr(model.joints[jid], "axis"):
        return list(model.joints[jid].axis)
    raise SpecError(f"joint {model.names[jid]} is not a revolute joint; the hip pitch must be revolute")


def _is_descendant(model, j, ancestor) -> bool:
    while j > 0:
        if j == ancestor:
            return True
        j = model.parents[j]
    return False


# ------------------------------------------------------------------------------------ defaults
def hip_envelope(leg):
    """(ω_max, τ_env) for a swing of the hip pitch coordinate alone; τ_env is a function of ω."""
    i = leg.index(leg.hip_pitch)
    acts = [(abs(leg.actuation[k, i]), a) for k, a in enumerate(leg.actuators) if leg.actuation[k, i] != 0]
    if not acts:
        raise SpecError(f"no actuator drives the hip pitch {leg.hip_pitch}; add one to the robot file")
    omega_max = min(a.no_load_speed / c for c, a in acts)

    def torque(omega):  # motoring torque each group still has at its speed c ω, by virtual work
        return sum(c * max(0.0, float(envelope_bounds(a.stall_torque, a.no_load_speed, c * omega)[1])) for c, a in acts)

    return omega_max, torque


def lateral_leg(robot, leg):
    """The leg model of the paper's design in the lateral plane (the lateral kick, ±90°): the hip
    roll as the swing joint in place of the hip pitch (``hip_pitch`` names it, ``hip_forward_sign``
    is the sign that swings the foot outward, away from the support foot), so that the paper's
    pendulum, its envelope (:func:`hip_envelope`), its inertia (I_l about the roll axis) and its
    hip height (the roll axis's) are the lateral plane's. SpecError if the leg has no hip roll."""
    import pinocchio as pin
    from dataclasses import replace

    data = leg.pin_model.createData()
    qt = leg.tree_q(leg.q_stance)
    pin.computeJointJacobians(leg.pin_model, data, qt)
    pin.framesForwardKinematics(leg.pin_model, data, qt)
    W = (pin.getFrameJacobian(leg.pin_model, data, leg.sole_id, pin.LOCAL_WORLD_ALIGNED) @ leg.coupling)
    rolls = [i for i in range(leg.nq) if np.linalg.norm(W[3:, i]) > 1e-6 and abs(W[3, i]) > 0.9 * np.linalg.norm(W[3:, i])]
    if not rolls:
        raise SpecError(f"{robot.name}'s kicking leg has no hip roll: the paper's design cannot swing in the lateral plane")
    i = rolls[0]  # the hip's roll is the first roll joint from the hip
    out = np.array(data.oMf[leg.contact_id].rotation[:, 0])  # the side edge's outward normal
    sign = 1.0 if float(out @ W[:3, i]) > 0 else -1.0
    return replace(leg, hip_pitch=leg.joint_names[i], hip_forward_sign=sign)


def swing_range(leg):
    """Swing angles θ_l the hip pitch range allows (θ_l > 0 swings the foot forward)."""
    i = leg.index(leg.hip_pitch)
    s = leg.hip_forward_sign
    lo = (leg.lower[i] - leg.q_stance[i]) * s
    hi = (leg.upper[i] - leg.q_stance[i]) * s
    return (min(lo, hi), max(lo, hi))


# ------------------------------------------------------------------------------------ generate
@dataclass
class _Setup:
    """Everything ``generate`` derives from robot and spec before the trajectory."""

    leg: object
    kin: LegKinematics
    used: dict
    hip_height: float            #: z_h, m
    contact_height: float        #: h_c, m
    omega_max: float
    torque_env: object
    length: float                #: L = z_h − r_b, m (eq 10)
    sole_target: object          #: θ_l ↦ sole position on the eq-(10) circle
    q_impact: np.ndarray
    inertia_full: float
    inertia_links: float
    inertia_five: float
    plan: PhasePlan
    anchor: np.ndarray = None    #: the sole at θ_l = 0 of the eq-(10) circle (a directed kick's is turned)
    turn: np.ndarray = None      #: (3, 3) rotation about z of the circle's plane (the kick direction)


@dataclass
class _CircleFailure:
    """Where the eq-(10) circle leaves what the leg can do (see :func:`_sweep_circle`)."""

    kind: str                    #: "reach" or "joint limit"
    theta_first: float           #: rad: first swing angle θ_l (from 0) the leg cannot follow
    theta_worst: float           #: rad: the visited θ_l with the largest shortfall
    shortfall: float             #: m beyond the reach ("reach") or rad beyond the limit ("joint limit")
    detail: str                  #: the joints at their limits, or the joint beyond its limit


def _setup(robot, spec: KickSpec, omega_default: float | None = None) -> _Setup:
    """Everything before the trajectory. ``omega_default``: the ω_k to use when the spec leaves it
    to the robot (None: ``envelope_fraction`` × ω_max)."""
    leg = robot.leg_model()
    if spec.lateral:  # the paper's derivation in the lateral plane: the hip roll swings the leg out
        leg = lateral_leg(robot, leg)
    kin = LegKinematics(leg)
    used = {}
    # geometry: heights above the floor (the support sole is on the floor at z = 0 in the stance)
    import pinocchio as pin

    q0 = leg.tree_q(leg.q_stance)
    pin.framesForwardKinematics(kin.model, kin.data, q0)
    floor = kin.data.oMf[kin.model.getFrameId(robot.kick.sole)].translation[2]
    pin.forwardKinematics(kin.model, kin.data, q0)
    hip_axis_height = float(kin.data.oMi[leg.hip_joint_id].translation[2] - floor)
    contact_height = float(kin.contact0[2] - floor)
    hip_height = spec.hip_height if spec.hip_height is not None else hip_axis_height
    if spec.hip_height is None:
        used["hip_height"] = ("hip roll axis height in the stance (the lateral plane's pendulum)" if spec.lateral
                              else "hip pitch axis height in the stance")
    omega_max, torque_env = hip_envelope(leg)
    if spec.omega_kick is not None:
        omega_k = spec.omega_kick
        if omega_k >= omega_max:
            raise SpecError(f"omega_kick = {omega_k:g} rad/s is not below the hip's no-load speed {omega_max:.3g} rad/s: "
                            "the actuators cannot reach it; give a smaller --omega")
    elif omega_default is not None:
        omega_k = float(omega_default)
        used["omega_kick"] = f"{omega_k / omega_max:.4g} x hip no-load speed {omega_max:.3f} rad/s"
    else:
        omega_k = spec.envelope_fraction * omega_max
        used["omega_kick"] = f"{spec.envelope_fraction:g} x hip no-load speed {omega_max:.3f} rad/s"
    if spec.torque_hip is not None:
        tau_h = spec.torque_hip
    else:
        tau_h = torque_env(omega_k)
        used["torque_hip"] = f"torque-speed envelope at omega_kick ({tau_h:.2f} N m)"
    # θ_k depends on geometry only: IK at θ_k gives the impact pose for I_l
    from kickverify.analytic.phases import theta_kick_contact

    theta_k = theta_kick_contact(spec.ball_radius, spec.ball_distance, hip_height, contact_height)
    length = hip_height - spec.ball_radius
    anchor, turn = _directed_frame(robot, spec, kin)  # the circle's θ_l = 0 and its rotation about z

    def sole_target(theta):
        return anchor + turn @ np.array([length * math.sin(theta), 0.0, length * (1.0 - math.cos(theta))])

    status, q_impact, _ = kin.solve_status(sole_target(theta_k), kin.q_start)
    if status != "ok":
        # the stance is a poor start there: follow the circle from θ_l = 0 to θ_k instead
        failure, q_impact = _sweep_circle(kin, sole_target, theta_k)
        if failure is not None:
            raise SpecError(_failure_message(failure, spec, length, contact_height, theta_k=theta_k))
    inertia_full = leg.inertia_about_hip(q_impact, include_rotor=True)
    inertia_links = leg.inertia_about_hip(q_impact, include_rotor=False)
    inertia_five = kin.inertia_five_mass(q_impact)
    if spec.inertia_leg is not None:
        inertia = spec.inertia_leg
    else:
        inertia = inertia_full
        used["inertia_leg"] = "full model at the impact pose, with reflected rotor inertia"
    theta_range = swing_range(leg)
    if spec.lateral:  # no back-swing inward: it would take the foot through the support leg
        theta_range = (0.0, theta_range[1])
    try:
        plan = plan_phases(spec.ball_radius, spec.ball_distance, hip_height, omega_k, tau_h, inertia,
                           theta_ext=spec.theta_ext, t_ext=spec.t_ext, on_the_way=spec.on_the_way,
                           contact_height=contact_height, theta_range=theta_range)
    except SpecError as exc:
        if "outside theta_range" not in str(exc):
            raise
        free = plan_phases(spec.ball_radius, spec.ball_distance, hip_height, omega_k, tau_h, inertia,
                           theta_ext=spec.theta_ext, t_ext=spec.t_ext, on_the_way=spec.on_the_way,
                           contact_height=contact_height)
        raise SpecError(_hip_range_message(leg, free, str(exc))) from None
    return _Setup(leg=leg, kin=kin, used=used, hip_height=hip_height, contact_height=contact_height,
                  omega_max=omega_max, torque_env=torque_env, length=length, sole_target=sole_target,
                  q_impact=q_impact, inertia_full=inertia_full, inertia_links=inertia_links,
                  inertia_five=inertia_five, plan=plan, anchor=anchor, turn=turn)


def _directed_frame(robot, spec: KickSpec, kin: LegKinematics):
    """(anchor, R_ψ): where the eq-(10) circle starts (the sole at θ_l = 0) and the rotation of its
    plane about the vertical. Straight ahead: the stance sole and the identity. Aimed at ψ (the
    direction as a rotation of the foot path): the plane turned by ψ, and the circle placed so that
    the toe's contact point at θ_l = 0 stands ``ball_distance`` behind the ball along d, the ball on
    the middle of the striking edge (the sagittal geometry of eqs 1 and 10, turned); the sole
    there is turned by ψ, and the pose reaching it is ``kin.q_start``. SpecError when the kick is
    aimed to the kicking foot's outside (the other leg kicks it) or the leg cannot reach the turned
    start."""
    from kickverify.task.scenario import Scenario, kicks_outward, needs_other_leg

    sc = Scenario.of(robot, spec)
    if not sc.directed:
        return np.array(kin.sole0.translation), np.eye(3)
    psi = math.radians(sc.direction_deg)
    turn = np.array([[math.cos(psi), -math.sin(psi), 0.0], [math.sin(psi), math.cos(psi), 0.0], [0.0, 0.0, 1.0]])
    if spec.lateral:  # the circle in the lateral plane through the stance sole; the foot is not turned
        if needs_other_leg(robot, spec):
            raise SpecError(f"kick_direction_deg = {spec.kick_direction_deg:g} is to the inside of {robot.kick.foot}: "
                            "a lateral kick is struck with the outer edge of the foot on its side; kick with the "
                            "other leg (robot.mirrored_kick(); on the command line --leg auto)")
        return np.array(kin.sole0.translation), turn
    if kicks_outward(robot, spec):
        raise SpecError(f"kick_direction_deg = {spec.kick_direction_deg:g} is to the outside of {robot.kick.foot}: "
                        "its turned foot would pass through the support foot; kick with the other leg "
                        "(robot.mirrored_kick(); on the command line --leg auto)")
    R0 = np.array(kin.sole0.rotation)
    contact_in_sole = R0.T @ (kin.contact0 - kin.sole0.translation)
    contact_height = float(kin.contact0[2] - sc.floor)
    contact_start = sc.ball_centre - turn @ np.array([spec.ball_distance, 0.0, spec.ball_radius - contact_height])
    anchor = contact_start - turn @ R0 @ contact_in_sole
    kin.target_rotation = turn @ R0
    status, q, residual = kin.solve_status(anchor, kin.leg.q_stance)
    if status != "ok":
        kin.target_rotation = R0
        raise SpecError(f"reach: the paper's circle turned to {sc.direction_deg:+g} deg starts with the sole at "
                        f"{np.round(anchor, 3).tolist()} m, which the leg cannot reach turned "
                        f"({kin.describe_limits(q)}): aim closer to straight ahead or use --design improved")
    kin.q_start = q
    return anchor, turn


FEET_GAP = 0.0005  #: m: a directed paper kick keeps the feet's boxes this far apart
TURN_TIME = 0.4    #: s: a directed paper kick's turn from the stance to the circle's start, and back
TURN_LIFT = 0.02   #: m: the sole's lift half way through the turn (it does not slide on the floor)


def _turn_path(start, end, psi, u):
    """Sole position, velocity, acceleration and yaw rate, yaw acceleration (per unit u, u̇ = 1)
    of the turn from ``start`` to ``end`` with the yaw from 0 to ψ: minimum-jerk σ(u) = 10u³ − 15u⁴
    + 6u⁵ along the straight line and the yaw, and a lift H β(u), β = 64 (u(1 − u))³, all at rest
    at both ends."""
    sigma = u ** 3 * (10 - 15 * u + 6 * u * u)
    d_sigma = 30 * u * u * (1 - u) ** 2
    dd_sigma = 60 * u * (1 - u) * (1 - 2 * u)
    g = u * (1 - u)
    beta, d_beta, dd_beta = 64 * g ** 3, 64 * 3 * g * g * (1 - 2 * u), 64 * (6 * g * (1 - 2 * u) ** 2 - 6 * g * g)
    delta, up = np.asarray(end) - np.asarray(start), np.array([0.0, 0.0, TURN_LIFT])
    return (start + delta * sigma + up * beta, delta * d_sigma + up * d_beta, delta * dd_sigma + up * dd_beta,
            psi * sigma, psi * d_sigma, psi * dd_sigma)


def _turn_samples(kin: LegKinematics, anchor, turn, t, forward=True):
    """(Q, V, A) of the turn over the times ``t`` in [0, TURN_TIME] (``forward``: stance to the
    circle's start; else back), by IK with the orientation turning with the yaw."""
    R0 = np.array(kin.sole0.rotation)
    psi = math.atan2(turn[1, 0], turn[0, 0])
    start, end = np.array(kin.sole0.translation), np.asarray(anchor)
    Q, V, A = (np.zeros((len(t), kin.leg.nq)) for _ in range(3))
    q = kin.leg.q_stance.copy() if forward else kin.q_start.copy()
    held = kin.target_rotation
    try:
        for k, tk in enumerate(t):
            u = tk / TURN_TIME if forward else 1.0 - tk / TURN_TIME
            du = (1.0 if forward else -1.0) / TURN_TIME
            p, dp, ddp, yaw, dyaw, ddyaw = _turn_path(start, end, psi, min(max(u, 0.0), 1.0))
            c, s_ = math.cos(yaw), math.sin(yaw)
            kin.target_rotation = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ R0
            q = kin.solve(p, q)
            v, a = kin.rates(q, dp * du, ddp * du * du, np.array([0.0, 0.0, dyaw * du]),
                             np.array([0.0, 0.0, ddyaw * du * du]))
            Q[k], V[k], A[k] = q, v, a
    finally:
        kin.target_rotation = held
    return Q, V, A


def _hip_range_message(leg, plan: PhasePlan, detail: str) -> str:
    """The hip-range failure of ``plan`` in joint coordinates: the phase angle θ_l, the hip pitch
    angle q = q_stance + s θ_l it needs (s = hip_forward_sign) and the joint's own range."""
    i = leg.index(leg.hip_pitch)
    s, q0, lo, hi = leg.hip_forward_sign, leg.q_stance[i], leg.lower[i], leg.upper[i]
    checks = ([("theta_pre (the backswing, eq 3)", plan.theta_pre)] if plan.prepare_case == "swing-up" else [])
    checks += [("theta_k (the impact, eq 1)", plan.theta_kick), ("theta_post (the end of the continue phase, eq 7)",
                                                                 plan.theta_post)]
    fix = detail.split(": ", 1)[1] if ": " in detail else detail
    for name, theta in checks:
        q = q0 + s * theta
        if not lo - LIMIT_TOL <= q <= hi + LIMIT_TOL:
            return (f"joint limit: {name} = {theta:.4g} rad of swing would put {leg.hip_pitch} at {q:.4g} rad "
                    f"(stance {q0:.4g} rad {'+' if s > 0 else '-'} theta_l), outside its range "
                    f"[{lo:.4g}, {hi:.4g}] rad: {fix}")
    return f"joint limit: {leg.hip_pitch} range [{lo:.4g}, {hi:.4g}] rad: {detail}"


OMEGA_FIT_REL_TOL = 1e-4
"""Relative resolution of the largest ω_k that keeps every phase inside the joint ranges."""
OMEGA_FIT_MIN = 1e-3
"""Smallest ω_k tried, as a share of the default: below it the failure is not the swing's."""


def _fitted_setup(robot, spec: KickSpec) -> _Setup:
    """_setup and the circle check; when the spec leaves ω_k to the robot and the default
    (``envelope_fraction`` × ω_max) puts a phase outside a joint range ("joint limit:" failures:
    the hip range, or a leg joint along the eq-(10) circle), the largest ω_k below it that keeps
    every phase inside the ranges and the leg's reach (bisection: θ_sw = I_l ω_k² / (2 τ_h),
    eq 2, grows with ω_k, and with it θ_pre and θ_post move out, eqs 3 and 7), with τ_h the envelope
    at that ω_k unless the spec gives it. Explicit ω_k is never changed: its failure is raised."""
    def attempt(omega):
        try:
            setup = _setup(robot, spec, omega)
            return setup, _check_circle(setup, spec)
        except SpecError as exc:
            return None, str(exc)

    setup, reason = attempt(None)
    if reason is None:
        return setup
    if spec.omega_kick is not None or not reason.startswith("joint limit:"):
        raise SpecError(reason)  # explicit ω_k, or not a joint range (the reach, the ball): its own fix
    omega_max, _ = hip_envelope(lateral_leg(robot, robot.leg_model()) if spec.lateral else robot.leg_model())
    top = spec.envelope_fraction * omega_max
    lo_setup, why = attempt(OMEGA_FIT_MIN * top)
    if why is not None:
        raise SpecError(reason)  # not the swing's size: a smaller omega_k cannot help
    lo, hi = OMEGA_FIT_MIN * top, top
    while hi - lo > OMEGA_FIT_REL_TOL * top:
        mid = 0.5 * (lo + hi)
        s_mid, why = attempt(mid)
        if why is None:
            lo, lo_setup = mid, s_mid
        else:
            hi = mid
    lo_setup.used["omega_kick"] = (
        f"LOWERED to {lo:.4f} rad/s = {lo / omega_max:.4f} x hip no-load speed {omega_max:.3f} rad/s, the largest "
        f"that keeps every phase inside the joint ranges (the default {spec.envelope_fraction:g} x no-load speed "
        f"= {top:.4f} rad/s fails: {reason})")
    return lo_setup


def visited_swing_range(plan: PhasePlan) -> tuple[float, float]:
    """(θ_lo, θ_hi), rad: the swing angles the plan passes through. θ_hi = θ_post (eq 7); θ_lo = θ_pre
    (eq 3) if the leg swings back first ("swing-up"), else 0 (the swing starts at θ_l = 0)."""
    return (min(0.0, plan.theta_pre) if plan.prepare_case == "swing-up" else 0.0, plan.theta_post)


def _sweep_circle(kin: LegKinematics, sole_target, theta_end: float):
    """Follow the eq-(10) circle from θ_l = 0 (the stance) to ``theta_end`` by continuation (steps of
    at most REACH_STEP, each IK warm-started from the previous pose). Returns (failure, q): failure
    None and q the pose at ``theta_end`` if the sole stays inside the leg's reach and joint limits;
    otherwise a _CircleFailure with the first θ_l that fails (bisected to REACH_THETA_TOL) and the
    largest shortfall over the rest of the arc, and q the last pose that was reached."""
    n = max(1, math.ceil(abs(theta_end) / REACH_STEP))
    thetas = np.linspace(0.0, theta_end, n + 1)
    q_ok, theta_ok = kin.q_start.copy(), 0.0
    for k in range(1, len(thetas)):
        status, q, _ = kin.solve_status(sole_target(thetas[k]), q_ok)
        if status == "ok":
            q_ok, theta_ok = q, float(thetas[k])
            continue
        # bisect the first failing angle between the last good one and this one
        theta_bad = float(thetas[k])
        while abs(theta_bad - theta_ok) > REACH_THETA_TOL:
            mid = 0.5 * (theta_ok + theta_bad)
            status_mid, q_mid, _ = kin.solve_status(sole_target(mid), q_ok)
            if status_mid == "ok":
                q_ok, theta_ok = q_mid, mid
            else:
                theta_bad = mid
        # the largest shortfall over the rest of the visited arc
        worst = None
        q_warm = q_ok
        for theta in [theta_bad, *thetas[k:]]:
            status, q, residual = kin.solve_status(sole_target(theta), q_warm)
            if status == "ok":
                q_warm = q
                continue
            if status == "reach":
                shortfall, detail = float(np.linalg.norm(residual[:3])), kin.describe_limits(q)
            else:
                shortfall, detail = _limit_excess(kin.leg, q)
            q_warm = q
            rank = (status == "reach", shortfall)  # a reach shortfall outranks a joint limit
            if worst is None or rank > (worst[0] == "reach", worst[1]):
                worst = (status, shortfall, float(theta), detail)
        kind, shortfall, theta_worst, detail = worst
        return _CircleFailure(kind=kind, theta_first=theta_bad, theta_worst=theta_worst,
                              shortfall=shortfall, detail=detail), q_ok
    return None, q_ok


def _limit_excess(leg, q) -> tuple[float, str]:
    """(rad, text): the joint of ``q`` furthest beyond its limit."""
    excess = np.maximum(leg.lower - q, q - leg.upper)
    i = int(np.argmax(excess))
    side, bound = ("lower", leg.lower[i]) if q[i] < leg.lower[i] else ("upper", leg.upper[i])
    return float(excess[i]), (f"{leg.joint_names[i]} would need {q[i]:.4f} rad, {excess[i]:.4g} rad beyond its "
                              f"{side} limit {bound:.4g} rad")


def _ball_distance_for_contact(theta, spec: KickSpec, length, contact_height) -> float | None:
    """x_b at which the toe's contact point, on the eq-(10) circle, first touches the ball at swing
    angle θ (the inverse of ``theta_kick_contact``); None if no ball position gives that θ_k."""
    r_b = spec.ball_radius
    px = length * math.sin(theta)
    pz = contact_height + length * (1.0 - math.cos(theta))
    dz = pz - r_b
    if theta <= 0.0 or abs(dz) > r_b:
        return None
    return px + math.sqrt(r_b * r_b - dz * dz)


def _failure_message(failure: _CircleFailure, spec: KickSpec, length, contact_height,
                     theta_k: float, plan: PhasePlan | None = None) -> str:
    """One line: what stops the eq-(10) circle (reach or a joint limit), at which θ_l, by how much, the fix."""
    f = failure
    where = f"theta_l = {f.theta_worst:.4f} rad"
    if plan is not None and f.theta_worst == plan.theta_post:
        where = f"theta_post = {f.theta_worst:.4f} rad"
    elif plan is not None and f.theta_worst == plan.theta_pre:
        where = f"theta_pre = {f.theta_worst:.4f} rad"
    elif plan is None and f.theta_worst == theta_k:
        where = f"theta_k = {f.theta_worst:.4f} rad"
    if f.kind == "reach":
        what = (f"reach: the eq-(10) foot circle (L = z_h - r_b = {length:.4g} m) takes the sole out of the "
                f"leg's reach from theta_l = {f.theta_first:.4f} rad; at {where} it is "
                f"{f.shortfall:.4g} m beyond it ({f.detail})")
    else:
        what = (f"joint limit: the eq-(10) foot circle (L = z_h - r_b = {length:.4g} m) leaves the leg's joint "
                f"limits from theta_l = {f.theta_first:.4f} rad; at {where} {f.detail}")
    budget = f.theta_first
    fixes = []
    if budget > 0.0:
        if plan is None:  # the impact angle θ_k itself is out of reach
            x_b = _ball_distance_for_contact(budget - 1e-4, spec, length, contact_height)
            fixes.append(f"move the ball closer: theta_k = {theta_k:.4f} rad must stay below {budget:.4f} rad"
                         + (f" (ball_distance < {x_b:.4g} m)" if x_b else "")
                         + ", and theta_post = theta_k + theta_ext + theta_swing below it too")
        else:
            # θ_post = θ_k + θ_ext + θ_sw (eqs 6-7) must stay below the first failing angle
            ext_max = budget - plan.theta_kick - plan.theta_swing
            if ext_max > 0.0:
                if plan.continue_by == "time":
                    fixes.append(f"lower t_ext to < {ext_max / plan.omega_kick:.4g} s")
                else:
                    fixes.append(f"lower theta_ext to < {ext_max:.4g} rad")
            theta_k_max = budget - plan.theta_ext - plan.theta_swing
            x_b = _ball_distance_for_contact(theta_k_max, spec, length, contact_height) if theta_k_max > 0 else None
            if x_b is not None and x_b > spec.ball_radius:
                fixes.append(f"move the ball closer (ball_distance < about {x_b:.4g} m)")
            if not fixes:
                fixes.append(f"lower omega_kick or raise torque_hip (theta_swing = {plan.theta_swing:.4g} rad; "
                             f"theta_post = {plan.theta_post:.4g} rad must stay below {budget:.4f} rad)")
    else:  # the backswing to θ_pre = θ_k − θ_sw (eq 3)
        fixes.append(f"lower omega_kick or raise torque_hip (smaller theta_swing), or move the ball further "
                     f"away, so that theta_pre stays above {budget:.4f} rad")
    return f"{what}: {' or '.join(fixes)}"


def _check_circle(setup: _Setup, spec: KickSpec) -> str | None:
    """None if the eq-(10) circle keeps the sole within reach and joint limits over the swing
    angles the plan visits (θ_pre or 0 to θ_post), else the one-line reason."""
    lo, hi = visited_swing_range(setup.plan)
    for end in (hi, lo):
        if end == 0.0:
            continue
        failure, _ = _sweep_circle(setup.kin, setup.sole_target, end)
        if failure is not None:
            return _failure_message(failure, spec, setup.length, setup.contact_height,
                                    theta_k=setup.plan.theta_kick, plan=setup.plan)
    return None


def circle_within_reach(robot, spec: KickSpec | None = None) -> tuple[bool, str]:
    """Whether the paper's design can be built for ``spec`` on ``robot``: (True, summary) if the
    eq-(10) circle (x_o = L sin θ_l, z_o = L (1 − cos θ_l), L = z_h − r_b) keeps the kicking sole,
    with its stance orientation and the trunk fixed, inside the leg's reach and joint limits over
    every swing angle the plan visits (θ_pre, or 0, to θ_post; eqs 3, 7), else (False, reason).

    The reason is the one-line SpecError ``generate`` raises: the reach ("reach: ...", how far
    beyond it the sole would have to go) or the joint limit ("joint limit: ..."), the first swing
    angle θ_l that fails, and the fix; or the planning error (e.g. θ_post outside the hip range).
    The knee modifier (§II-E) is not part of the circle; ``generate`` checks it separately.
    """
    spec = spec or KickSpec()
    try:
        setup = _fitted_setup(robot, spec)
    except SpecError as exc:
        return False, str(exc)
    lo, hi = visited_swing_range(setup.plan)
    return True, (f"in reach: the eq-(10) circle (L = {setup.length:.4g} m) keeps the sole inside the leg's reach "
                  f"and joint limits for theta_l in [{lo:.4f}, {hi:.4f}] rad")


def refuse_directed(spec: KickSpec, what: str) -> None:
    """SpecError for a kick aimed away from straight ahead where ``what`` (a command) handles the
    straight kick only."""
    psi = float(getattr(spec, "kick_direction_deg", 0.0))
    if abs(psi) > 1e-9:
        raise SpecError(f"kick_direction_deg = {psi:g}: {what} judges kicks straight ahead only; for a directed kick "
                        "use kickverify analytic --direction DEG --out K.npz, kickverify solve --direction DEG and "
                        "kickverify replay K.npz")


def generate(robot, spec: KickSpec | None = None) -> AnalyticKick:
    """The analytic kick of ``spec`` on ``robot`` as a KickTrajectory (plus plan and figures).

    SpecError (one line) if the spec is invalid or the paper's design cannot be built on the robot:
    :func:`circle_within_reach` names the reach or joint limit, the swing angle and the fix."""
    spec = spec or KickSpec()
    setup = _fitted_setup(robot, spec)
    plan = setup.plan
    traj = _joint_trajectory(robot, setup.leg, setup.kin, plan, spec, setup.sole_target, setup.length, setup)
    return AnalyticKick(plan=plan, trajectory=traj, spec=spec, inertia_full=setup.inertia_full,
                        inertia_links=setup.inertia_links, inertia_five_mass=setup.inertia_five,
                        omega_max=setup.omega_max, torque_envelope_at_kick=setup.torque_env(plan.omega_kick),
                        hip_height=setup.hip_height, contact_height=setup.contact_height,
                        defaults_used=setup.used)


def _knee_terms(plan, spec, theta, omega, alpha):
    """Knee modifier Δ(θ) and its time derivatives (C¹ smoothstep lobes; derivatives in θ by
    central differences of the closed form)."""
    if spec.knee_flex == 0.0:
        return 0.0, 0.0, 0.0
    h = 1e-6
    f = lambda th: plan.knee_offset(th, spec.knee_flex)  # noqa: E731
    d0 = f(theta)
    d1 = (f(theta + h) - f(theta - h)) / (2 * h)
    d2 = (f(theta + h) - 2 * d0 + f(theta - h)) / (h * h)
    return d0, d1 * omega, d2 * omega * omega + d1 * alpha


def _joint_trajectory(robot, leg, kin, plan, spec, sole_target, length, setup=None) -> KickTrajectory:
    rate = spec.rate_hz
    n = int(math.floor(plan.t_kick * rate + 1e-9)) + 1
    t = np.arange(n) / rate
    if t[-1] < plan.t_kick - 1e-12:
        t = np.append(t, plan.t_kick)
    theta, omega, alpha = plan.sample_array(t)
    nq = leg.nq
    Q, V, A, T = (np.zeros((len(t), nq)) for _ in range(4))
    phase = np.array([PHASE_LABELS.index(plan.phase_at(ti)) if ti < plan.t_kick else len(PHASE_LABELS) - 1 for ti in t])
    i_hip = leg.index(leg.hip_pitch)
    i_knee = leg.index(leg.knee) if leg.knee else None
    turn = np.eye(3) if setup is None or setup.turn is None else setup.turn
    directed = not np.allclose(turn, np.eye(3)) and not spec.lateral  # turned to the circle's start and back
    q = kin.q_start.copy()
    for k in range(len(t)):
        th, om, al = theta[k], omega[k], alpha[k]
        s, c = math.sin(th), math.cos(th)
        pos = sole_target(th)
        xdot = turn @ np.array([length * c * om, 0.0, length * s * om])
        xddot = turn @ np.array([length * (c * al - s * om * om), 0.0, length * (s * al + c * om * om)])
        try:
            q = kin.solve(pos, q)
        except SpecError as exc:
            raise SpecError(f"at theta_l = {th:.4f} rad (t = {t[k]:.3f} s) {exc}") from None
        v, a = kin.rates(q, xdot, xddot)
        if i_knee is not None and spec.knee_flex != 0.0:
            # leg contraction: knee flexes by Δ, hip compensates by −Δ/2 (foot pulled towards the hip)
            d0, d1, d2 = _knee_terms(plan, spec, th, om, al)
            delta = np.zeros(nq)
            delta[i_knee] = 1.0
            delta[i_hip] = 0.5 * leg.hip_forward_sign  # hip moves backward by Δ/2 (θ_l sense)
            Q[k], V[k], A[k] = q + d0 * delta, v + d1 * delta, a + d2 * delta
        else:
            Q[k], V[k], A[k] = q, v, a
        T[k] = kin.torques(Q[k], V[k], A[k])
    labels, boundaries, t_impact = list(PHASE_LABELS), [float(b) for b in plan.phase_boundaries], float(plan.t_impact)
    if directed:  # the turn from the stance to the circle's start before the phases, and back after them
        n_turn = int(round(TURN_TIME * rate))
        t_there = np.arange(n_turn) / rate
        t_back = np.arange(1, n_turn + 1) / rate
        parts = [_turn_samples(kin, setup.anchor, turn, t_there, True), (Q, V, A),
                 _turn_samples(kin, setup.anchor, turn, t_back, False)]
        Q, V, A = (np.concatenate([part[i] for part in parts]) for i in range(3))
        T = np.array([kin.torques(Q[k], V[k], A[k]) for k in range(len(Q))])
        t = np.concatenate([t_there, t + TURN_TIME, t_back + TURN_TIME + t[-1]])
        phase = np.concatenate([np.zeros(n_turn, int), phase + 1, np.full(n_turn, len(PHASE_LABELS) + 1)])
        labels = ["turn", *labels, "turn back"]
        boundaries = [0.0, *(TURN_TIME + b for b in boundaries), float(t[-1])]
        t_impact += TURN_TIME
    if directed or spec.lateral:
        _check_feet(robot, leg, kin, Q, t)
    # limits
    for i, name in enumerate(leg.joint_names):
        lo, hi = leg.lower[i], leg.upper[i]
        bad = np.nonzero((Q[:, i] < lo - 1e-9) | (Q[:, i] > hi + 1e-9))[0]
        if len(bad):
            k = bad[0]
            raise SpecError(f"the kick takes {name} to {Q[k, i]:.3f} rad at t = {t[k]:.3f} s, outside its range "
                            f"[{lo:.3f}, {hi:.3f}]: lower theta_ext, omega or the knee flex, or move the ball")
    # impact: exact, at t_impact
    th_i = plan.theta_kick
    q_i = kin.solve(sole_target(th_i), Q[int(np.argmin(np.abs(t - t_impact)))])
    v_i, _ = kin.rates(q_i, turn @ np.array([length * math.cos(th_i) * plan.omega_kick, 0.0,
                                             length * math.sin(th_i) * plan.omega_kick]), np.zeros(3))
    foot_v = kin.contact_velocity(q_i, v_i)
    params = dict(spec.to_dict())
    params.update(theta_kick=plan.theta_kick, omega_kick=plan.omega_kick, torque_hip=plan.torque_hip,
                  inertia_leg=plan.inertia_leg, hip_height=plan.hip_height, contact_height=plan.contact_height,
                  prepare_case=plan.prepare_case, impact_foot_velocity=foot_v.tolist())
    if directed:
        params.update(kicking_foot=robot.kick.foot, turn_time=TURN_TIME)
    if spec.lateral:
        params.update(kicking_foot=robot.kick.foot, swing_joint=leg.hip_pitch)
    return KickTrajectory(t=t, joint_names=list(leg.joint_names), q=Q, v=V, a=A, tau=T, phase=phase,
                          phase_labels=labels, phase_boundaries=boundaries,
                          impact_time=t_impact, impact_foot_speed=float(foot_v @ turn[:, 0]),
                          source="analytic", robot=robot.name, parameters=params)


def _check_feet(robot, leg, kin, Q, t) -> None:
    """A directed kick's foot box kept off the support foot's (separating-axis gap) and above the
    floor at every sample; SpecError naming the time otherwise."""
    from kickverify.task.scenario import box_gap, foot_box

    pin = kin.pin
    box = foot_box(robot, robot.kick.sole)
    data = robot.pin_model.createData()
    pin.framesForwardKinematics(robot.pin_model, data, robot.stance_configuration())
    support = data.oMf[robot.pin_model.getFrameId(robot.kick.support)]
    support_box = (np.asarray(support.rotation) @ foot_box(robot, robot.kick.support).T).T + np.asarray(support.translation)
    floor = float(kin.sole0.translation[2])
    for k in range(0, len(t), 2):
        pin.framesForwardKinematics(kin.model, kin.data, leg.tree_q(Q[k]))
        M = kin.data.oMf[leg.sole_id]
        corners = (np.asarray(M.rotation) @ box.T).T + np.asarray(M.translation)
        if box_gap(corners, support_box) < FEET_GAP:
            raise SpecError(f"the turned paper kick would put {robot.kick.foot} into the support foot at t = {t[k]:.3f} s: "
                            "aim closer to straight ahead or use --design improved")
        if corners[:, 2].min() < floor - 1e-4:
            raise SpecError(f"the turned paper kick would put {robot.kick.foot} {1e3 * (floor - corners[:, 2].min()):.1f} mm "
                            f"into the floor at t = {t[k]:.3f} s: aim closer to straight ahead or use --design improved")
