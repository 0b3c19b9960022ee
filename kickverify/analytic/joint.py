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
acceleration (swing angle and time); 0.85 keeps θ_pre inside the OP2X's backward hip range. The
audit shows what the choice costs: gravity is not in the paper's τ_h, and the OCP uses the whole
envelope rather than one rectangle under it.

I_l is the kicking leg's inertia about the hip pitch axis from the full rigid-body model at the
impact pose (the IK solution at θ_k), including the actuators' reflected rotor inertia, which the
hip torque must accelerate too. It is reported beside the links-only value and the paper's
five-mass approximation (one point mass per limb and one for the trunk, [9] of the paper).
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

    def _jac(self, frame_id, q_tree):
        pin = self.pin
        J = pin.computeFrameJacobian(self.model, self.data, q_tree, frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J @ self.leg.coupling

    def solve(self, position, q_guess):
        """Leg coordinates putting the sole frame at ``position`` with its stance orientation."""
        pin = self.pin
        q = np.array(q_guess, float)
        target_rot = self.sole0.rotation
        for _ in range(IK_MAX_ITER):
            qt = self.leg.tree_q(q)
            pin.framesForwardKinematics(self.model, self.data, qt)
            oMf = self.data.oMf[self.leg.sole_id]
            err = np.concatenate([position - oMf.translation, pin.log3(target_rot @ oMf.rotation.T)])
            if np.linalg.norm(err) < IK_TOL:
                return q
            J = self._jac(self.leg.sole_id, qt)
            q = q + np.linalg.lstsq(J, err, rcond=None)[0]
        raise SpecError(f"inverse kinematics did not converge for the foot at {np.round(position, 4).tolist()} m: "
                        "the foot offsets leave the leg's workspace; lower theta_ext or move the ball closer")

    def rates(self, q, xdot, xddot):
        """(v, a) of the leg coordinates for sole linear velocity/acceleration, orientation fixed."""
        pin = self.pin
        qt = self.leg.tree_q(q)
        J = self._jac(self.leg.sole_id, qt)
        pinv = np.linalg.pinv(J)
        v = pinv @ np.concatenate([xdot, np.zeros(3)])
        vt = self.leg.coupling @ v
        pin.forwardKinematics(self.model, self.data, qt, vt, np.zeros_like(vt))
        drift = pin.getFrameClassicalAcceleration(self.model, self.data, self.leg.sole_id, pin.LOCAL_WORLD_ALIGNED)
        a = pinv @ (np.concatenate([xddot, np.zeros(3)]) - np.concatenate([drift.linear, drift.angular]))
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


def swing_range(leg):
    """Swing angles θ_l the hip pitch range allows (θ_l > 0 swings the foot forward)."""
    i = leg.index(leg.hip_pitch)
    s = leg.hip_forward_sign
    lo = (leg.lower[i] - leg.q_stance[i]) * s
    hi = (leg.upper[i] - leg.q_stance[i]) * s
    return (min(lo, hi), max(lo, hi))


# ------------------------------------------------------------------------------------ generate
def generate(robot, spec: KickSpec | None = None) -> AnalyticKick:
    """The analytic kick of ``spec`` on ``robot`` as a KickTrajectory (plus plan and figures)."""
    spec = spec or KickSpec()
    leg = robot.leg_model()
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
        used["hip_height"] = "hip pitch axis height in the stance"
    omega_max, torque_env = hip_envelope(leg)
    if spec.omega_kick is not None:
        omega_k = spec.omega_kick
        if omega_k >= omega_max:
            raise SpecError(f"omega_kick = {omega_k:g} rad/s is not below the hip's no-load speed {omega_max:.3g} rad/s: "
                            "the actuators cannot reach it; give a smaller --omega")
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
    sole0 = kin.sole0.translation

    def sole_target(theta):
        return sole0 + np.array([length * math.sin(theta), 0.0, length * (1.0 - math.cos(theta))])

    q_impact = kin.solve(sole_target(theta_k), leg.q_stance)
    inertia_full = leg.inertia_about_hip(q_impact, include_rotor=True)
    inertia_links = leg.inertia_about_hip(q_impact, include_rotor=False)
    inertia_five = kin.inertia_five_mass(q_impact)
    if spec.inertia_leg is not None:
        inertia = spec.inertia_leg
    else:
        inertia = inertia_full
        used["inertia_leg"] = "full model at the impact pose, with reflected rotor inertia"
    plan = plan_phases(spec.ball_radius, spec.ball_distance, hip_height, omega_k, tau_h, inertia,
                       theta_ext=spec.theta_ext, t_ext=spec.t_ext, on_the_way=spec.on_the_way,
                       contact_height=contact_height, theta_range=swing_range(leg))
    traj = _joint_trajectory(robot, leg, kin, plan, spec, sole_target, length)
    return AnalyticKick(plan=plan, trajectory=traj, spec=spec, inertia_full=inertia_full,
                        inertia_links=inertia_links, inertia_five_mass=inertia_five, omega_max=omega_max,
                        torque_envelope_at_kick=torque_env(omega_k), hip_height=hip_height,
                        contact_height=contact_height, defaults_used=used)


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


def _joint_trajectory(robot, leg, kin, plan, spec, sole_target, length) -> KickTrajectory:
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
    q = leg.q_stance.copy()
    for k in range(len(t)):
        th, om, al = theta[k], omega[k], alpha[k]
        s, c = math.sin(th), math.cos(th)
        pos = sole_target(th)
        xdot = np.array([length * c * om, 0.0, length * s * om])
        xddot = np.array([length * (c * al - s * om * om), 0.0, length * (s * al + c * om * om)])
        q = kin.solve(pos, q)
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
    q_i = kin.solve(sole_target(th_i), Q[int(np.argmin(np.abs(t - plan.t_impact)))])
    v_i, _ = kin.rates(q_i, np.array([length * math.cos(th_i) * plan.omega_kick, 0.0,
                                      length * math.sin(th_i) * plan.omega_kick]), np.zeros(3))
    foot_v = kin.contact_velocity(q_i, v_i)
    params = dict(spec.to_dict())
    params.update(theta_kick=plan.theta_kick, omega_kick=plan.omega_kick, torque_hip=plan.torque_hip,
                  inertia_leg=plan.inertia_leg, hip_height=plan.hip_height, contact_height=plan.contact_height,
                  prepare_case=plan.prepare_case, impact_foot_velocity=foot_v.tolist())
    return KickTrajectory(t=t, joint_names=list(leg.joint_names), q=Q, v=V, a=A, tau=T, phase=phase,
                          phase_labels=list(PHASE_LABELS), phase_boundaries=[float(b) for b in plan.phase_boundaries],
                          impact_time=float(plan.t_impact), impact_foot_speed=float(foot_v[0]),
                          source="analytic", robot=robot.name, parameters=params)
