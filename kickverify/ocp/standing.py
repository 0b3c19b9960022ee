"""The whole-body kick standing on one leg: the kick OCP on the robot rooted at its support sole.

Model. In single support with the sole flat on the floor the support foot does not move, so the
robot is a tree hanging from it (:func:`kickverify.robot.reroot.reroot`): the support sole is the
root, with six 1-DoF root joints (x, y, z, roll, pitch, yaw) at the sole frame that never move.
Their generalised forces in the inverse dynamics are the floor's wrench on the foot at the sole,
in the sole's (world-aligned) axes: (F_x, F_y, F_z, M_x, M_y, M_z). Everything else of the fixed-
trunk OCP (:class:`~kickverify.ocp.problem.KickOCP`: collocation, the torque–speed envelope of every
actuator, the impact model, the objectives, the checks after the solve) is used as it is, over
the coordinates of both legs; arms and head hold the pose. The exact floating-base single-support
dynamics ``M q̈ + h = Sᵀτ + J_cᵀ f`` with the support foot fixed, and f, come out of one RNEA.

Contact (every knot and interval midpoint's envelope as in the fixed-trunk OCP):

- normal force F_z ≥ ``FZ_MIN_FRACTION`` m g (the foot stays loaded);
- friction pyramid inside the cone of μ = ``FRICTION_MARGIN`` × the scene's friction
  (the smaller of the sole's and the floor's): |F_x|, |F_y| ≤ μ F_z / √2;
- centre of pressure (−M_y/F_z, M_x/F_z) inside the sole rectangle the floor can push on
  (:func:`kickverify.task.stance.sole_rectangle` with ``support=True``) less ``COP_MARGIN``, at
  most ``COP_MARGIN_FRACTION`` of each half-size (:func:`cop_margin`);
- yaw moment |M_z| ≤ μ F_z r with r = ``TORSION_FRACTION`` (or the robot file's ``[standing]
  torsion_fraction``) of the sole's smaller half-size (a conservative torsional friction radius).

Objective: the fixed-trunk OCP's, plus ``SUPPORT_SMOOTHING`` on the support leg and, per robot,
``WRENCH_SMOOTHING`` on the floor wrench's change; the envelope's no-load speeds may be scaled by
``SPEED_MARGIN`` (both from the robot file's ``[standing]`` table, README "Standing defaults").

Start and end: the statically balanced single-support pose of :mod:`kickverify.task.stance` (the
lean that puts the CoM over the support sole, the kicking foot lifted), at rest. A sagittal kick
holds the out-of-plane joints of both legs (hip yaw, hip roll, ankle roll) at that pose; the
hip pitch and knee of both legs move.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin

from kickverify.errors import SpecError
from kickverify.ocp.problem import KickOCP
from kickverify.robot.model import LegModel
from kickverify.robot.reroot import EUCLIDEAN_ROOT, configuration, reroot
from kickverify.task.actuator import ActuatorModel
from kickverify.task.scenario import Scenario
from kickverify.task.stance import leg_columns, single_support_pose, sole_rectangle

FRICTION_MARGIN = 0.8
COP_MARGIN = 0.03          #: m kept inside the sole rectangle (head-room for the replay's tracking errors) ...
COP_MARGIN_FRACTION = 0.7
"""... but at most this fraction of the rectangle's half-size on each axis (the G1's sole, 25 mm
half-wide between its contact spheres, would have no room left; the OP2X's 150 × 84 mm keeps 30 mm)."""
FZ_MIN_FRACTION = 0.5      #: the normal force stays above this fraction of the weight
GRAVITY = 9.81
TORSION_FRACTION = 0.3
"""The torsional friction radius as a fraction of the sole's smaller half-size. Conservative on
purpose: the optimum rides this limit (the swing's yaw reaction), and MuJoCo's box foot (condim 3,
soft contacts) creeps in yaw near it: replayed, 0.5 let the support foot slip 5.8 mm, 0.3 2.5 mm
(2.28 against 2.32 m/s at the toe planned)."""
BALL_CLEARANCE_M = 0.02     #: m between the striking edge and the ball before the impact ...
CLEARANCE_FREE_KNOTS = 3    #: ... but for the last knots before it
T_BOUNDS = (0.05, 1.0)
"""s; bounds of the time to the impact and of the return: the fixed-trunk OCP's, so that the two
optima answer the same task. (Until the whole-body tracker, 0.5 s: the optimum winds up with the
whole body for 0.9 s, pumping the CoM back and forth, which joint PD could not follow; the
tracker follows it within 0.4 % at the toe.)"""
MAX_KNOTS = 200            #: refinement stops here (400 intervals: IPOPT's 120 s cap on this machine)
SUPPORT_SMOOTHING = 1e-6   #: (m/s) per (rad/s²)² of the support leg's knot-to-knot acceleration change
WRENCH_SMOOTHING = 0.0
"""(m/s) per (m g)² of the floor wrench's mean squared knot-to-knot change (forces in units of the
weight, moments in m g · m), added to the objective; the robot file's ``[standing]
wrench_smoothing`` overrides it. 0: the optimum may pump the normal force between its bound and
2 m g within 0.1 s to widen its CoP and yaw limits, which the G1's replay does not follow."""
SPEED_MARGIN = 1.0
"""The share of every actuator's no-load speed the standing plan may reach (``KickOCP.speed_margin``;
the robot file's ``[standing] speed_margin`` overrides it): below 1 the tracker keeps torque to
correct with at the plan's fastest (the G1's kicking knee at 95 % of its no-load speed)."""
TRUNK_TILT_MAX_DEG = 20.0
"""deg; at every knot the trunk (the floating base's body: the IMU, the head and the arms on it)
stays within this angle of upright. The OP2X's parallelogram legs keep its trunk parallel to the
support sole (0 deg in every pose: inactive there); the G1's serial legs let the foot-speed optimum
fold the pelvis 69 deg over the support leg, a whip of the whole upper body no tracker follows on
a 5 cm wide foot (measured: a fall 0.55 s into the replay)."""
REST_ACCELERATION = True
"""The first and the last knot at rest in the force sense too: every acceleration zero, so the
plan's floor wrench and torques there are the pose's statics (the replay holds that pose before
the kick). Without it the G1's optimum starts with F_z = 1.6–2.9 m g and its support ankle pitch
at its 35 N m stall torque at t = 0, a step the tracker has to take from the static pose in one
control tick."""


def robot_defaults(robot, envelope_margin=None, max_cpu_s=None) -> tuple:
    """(envelope_margin, max_cpu_s) of a standing solve: the arguments, where None the robot
    file's ``[standing]`` figures (None where it sets none: the OCP's own defaults)."""
    table = robot.standing
    return (table.get("envelope_margin") if envelope_margin is None else envelope_margin,
            table.get("max_cpu_s") if max_cpu_s is None else max_cpu_s)


def torsion_fraction(robot) -> float:
    """The robot's torsional friction radius as a share of its support sole's smaller half-size:
    its file's ``[standing] torsion_fraction``, else ``TORSION_FRACTION``."""
    return float(robot.standing.get("torsion_fraction", TORSION_FRACTION))


def standing_model(robot) -> tuple[LegModel, dict]:
    """The LegModel of both legs with the robot rooted at its support sole (module docstring),
    and facts the OCP needs (root coordinates, pose, sole rectangle, friction)."""
    if not robot.floating:
        raise SpecError(f"standing needs a floating-base robot; {robot.name} has a fixed base")
    try:
        pose = single_support_pose(robot)
    except SpecError as exc:
        raise SpecError(f"standing OCP: {exc}") from None
    pm = robot.pin_model
    kick_cols = leg_columns(robot, robot.kick.sole)
    sup_cols = leg_columns(robot, robot.kick.support)
    cols = kick_cols + [c for c in sup_cols if c not in kick_cols]
    moved = np.any(robot.coupling[:, cols] != 0, axis=1)
    for r, name in enumerate(robot.tree_joints):
        if moved[r] and np.any(np.delete(robot.coupling[r], cols) != 0):
            raise SpecError(f"tree joint {name} couples the legs with other joints")
    keep = {robot.tree_joints[r] for r in range(len(robot.tree_joints)) if moved[r]}
    # the sole in the fixed-trunk frame of the stance (Scenario's world): the root's placement
    q_stance = robot.stance_configuration()
    data = pm.createData()
    pin.framesForwardKinematics(pm, data, q_stance)
    sole_world = data.oMf[pm.getFrameId(robot.kick.support)].copy()
    if not np.allclose(sole_world.rotation, np.eye(3), atol=1e-6):
        raise SpecError(f"the support sole of {robot.name} is not flat and straight in the stance")
    new, jmap = reroot(pm, robot.kick.support, root="euclidean", at_frame=True, root_placement=sole_world)
    q_pose = configuration(new, pm, robot.pin_configuration(pose.q, robot.stance_base_position()), jmap)
    lock = [new.getJointId(n) for n in robot.tree_joints if n not in keep]
    reduced = pin.buildReducedModel(new, lock, q_pose)
    order = [reduced.names[j] for j in range(1, reduced.njoints)]
    n_root = len(EUCLIDEAN_ROOT)
    if order[:n_root] != list(EUCLIDEAN_ROOT):
        raise RuntimeError(f"unexpected joint order of the standing model: {order[:n_root]}")
    n = n_root + len(cols)
    C = np.zeros((len(order), n))
    C[:n_root, :n_root] = np.eye(n_root)
    for i, name in enumerate(order[n_root:], start=n_root):
        C[i, n_root:] = robot.coupling[robot.tree_joints.index(name), cols]
    acts = [a for a in robot.actuators if a.joint in keep]
    for a in acts:
        reduced.armature[reduced.joints[reduced.getJointId(a.joint)].idx_v] = a.armature
    A = np.zeros((len(acts), n))
    for i, a in enumerate(acts):
        A[i, n_root:] = np.array(a.transmission)[cols]
    names = list(EUCLIDEAN_ROOT) + [robot.joint_names[c] for c in cols]
    inf = np.full(n_root, np.inf)
    leg = LegModel(pin_model=reduced, joint_names=names, coupling=C,
                   q_stance=np.concatenate([np.zeros(n_root), pose.q[cols]]),
                   lower=np.concatenate([-inf, robot.lower[cols]]), upper=np.concatenate([inf, robot.upper[cols]]),
                   velocity_limit=np.concatenate([inf, robot.velocity_limit[cols]]),
                   actuators=acts, actuation=A, contact=robot.kick.contact, sole=robot.kick.sole,
                   hip_pitch=robot.kick.hip_pitch, knee=robot.kick.knee, hip_forward_sign=robot.kick.hip_forward_sign)
    half, centre = sole_rectangle(robot, robot.kick.support, support=True)
    mu = _scene_friction(robot) * FRICTION_MARGIN
    info = dict(n_root=n_root, cols=cols, kick_cols=kick_cols, support_cols=sup_cols, pose=pose,
                sole_half=half, sole_centre=centre, cop_margin=cop_margin(half), mu=mu, torsion_radius=torsion_fraction(robot) * float(min(half)),
                weight=robot.total_mass() * GRAVITY, sole_world=sole_world,
                trunk=[f.name for f in pm.frames if f.parentJoint == 1 and f.type == pin.FrameType.BODY][0])
    return leg, info


def cop_margin(half, margin: float = COP_MARGIN, fraction: float = COP_MARGIN_FRACTION) -> np.ndarray:
    """(x, y) m the plan keeps its centre of pressure inside a sole rectangle of half-sizes
    ``half``: ``margin``, but at most ``fraction`` of each half-size."""
    return np.minimum(margin, fraction * np.asarray(half, float))


def _scene_friction(robot) -> float:
    """The sliding friction of the support sole on the floor in the MuJoCo model (the smaller of
    the two geoms' coefficients, MuJoCo's default combination is the larger: this is the safe side)."""
    m = robot.mj_model
    import mujoco

    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, robot.kick.support)
    body = m.site_bodyid[site]
    foot = [m.geom_friction[g][0] for g in range(m.ngeom) if m.geom_bodyid[g] == body]
    floor = [m.geom_friction[g][0] for g in range(m.ngeom) if m.geom_bodyid[g] == 0]
    return float(min(foot + floor)) if foot else 1.0


class StandingKickOCP(KickOCP):
    """The kick OCP standing on the support leg (module docstring)."""

    fast_step = False  # IPOPT's default KKT solves, as the standing goldens were measured with

    def __init__(self, robot, spec, objective="foot-speed", knots=100, **kw):
        psi = float(getattr(spec, "kick_direction_deg", 0.0))
        if abs(psi) > 1e-9 or kw.get("sagittal") is False:
            raise SpecError(f"the standing OCP kicks straight ahead only (kick_direction_deg = {psi:g}, plane "
                            f"{'3d' if kw.get('sagittal') is False else 'auto'}): solve a directed or 3-D kick "
                            "with --mode fixed-trunk")
        kw.setdefault("t_bounds", T_BOUNDS)
        margin = robot_defaults(robot)[0]   # the robot file's [standing] envelope_margin
        if margin is not None and kw.get("envelope_margin") is None:
            kw["envelope_margin"] = margin
        self._standing, self._info = standing_model(robot)
        self._support_names = {robot.joint_names[c] for c in self._info["support_cols"]}
        self._wrenches = []
        self.wrench_smoothing = float(robot.standing.get("wrench_smoothing", WRENCH_SMOOTHING))
        self.speed_margin = float(robot.standing.get("speed_margin", SPEED_MARGIN))
        super().__init__(robot, spec, objective, knots, **kw)

    def cache_key(self) -> dict:
        """KickOCP's key and the contact model's figures, which the reduced model does not carry
        (the sole rectangle from MuJoCo's foot geometry, μ, the torsion radius, the weight)."""
        key = super().cache_key()
        info = self._info
        key["contact"] = dict(sole_half=[float(x) for x in info["sole_half"]],
                              sole_centre=[float(x) for x in info["sole_centre"]],
                              cop_margin=np.asarray(info["cop_margin"], float).ravel().tolist(),
                              mu=float(info["mu"]), torsion_radius=float(info["torsion_radius"]),
                              weight=float(info["weight"]))
        key["wrench_smoothing"] = self.wrench_smoothing
        key["speed_margin"] = self.speed_margin
        return key

    # ---- hooks of KickOCP
    def _leg_model(self, robot):
        return self._standing

    def _make_scenario(self, robot, spec):
        leg = self._standing
        return replace(Scenario.of(robot, spec), actuators=ActuatorModel.of(leg.actuators, leg.actuation))

    def _frozen_coordinates(self, sagittal: bool) -> list[int]:
        """The root coordinates always, and for a sagittal kick (the fixed-trunk rule) every
        coordinate that turns the kicking foot about another axis than the lateral one: hip yaw,
        hip roll and ankle roll of both legs hold the pose."""
        out = set(range(self._info["n_root"]))
        if sagittal:
            out |= set(self._out_of_plane_joints())
        return sorted(out)

    def _inertia_coordinates(self) -> list[int]:
        """The impact moves every coordinate but the root's: the support foot stays on the floor."""
        return list(range(self._info["n_root"], self.leg.nq))

    def _dynamics_rows(self, add, tau, tau_act, tau_scale):
        """The legs' rows: implicit dynamics as in the fixed-trunk OCP. The root rows: the floor's
        wrench at the sole, inside the contact model (module docstring)."""
        ca = self.ca
        info = self._info
        nr = info["n_root"]
        self._add = add   # KickOCP.build's row adder, for the rows of _extra_cost (called in the same build)
        A = ca.DM(self.scenario.actuators.actuation)
        add((tau[nr:] - (A.T @ tau_act)[nr:]) / tau_scale[nr:], 0.0, 0.0)
        w = tau[:nr] / info["weight"]  # the wrench in units of the weight (N, N m per m g)
        self._wrenches.append(w)
        fx, fy, fz, mx, my, mz = (w[i] for i in range(6))
        mu = info["mu"] / math.sqrt(2.0)
        (hx, hy), (cx, cy) = info["sole_half"], info["sole_centre"]
        mx_, my_ = info["cop_margin"]
        x_lo, x_hi = cx - hx + mx_, cx + hx - mx_
        y_lo, y_hi = cy - hy + my_, cy + hy - my_
        r = info["mu"] * info["torsion_radius"]
        add(fz, FZ_MIN_FRACTION, ca.inf)
        add(ca.vertcat(fx - mu * fz, -fx - mu * fz, fy - mu * fz, -fy - mu * fz,
                       -my - x_hi * fz, my + x_lo * fz, mx - y_hi * fz, -mx + y_lo * fz,
                       mz - r * fz, -mz - r * fz), -ca.inf, 0.0)

    def _knot_rows(self, add, k, qt):
        """Before the impact the striking edge (its middle and both ends) stays out of the ball and
        behind its centre along the kick: a standing kick can wind up with the whole body, and
        without this the wind-up swings the foot through the ball (or over it) and back (the
        fixed-trunk optimum never comes near it)."""
        ca = self.ca
        if TRUNK_TILT_MAX_DEG is not None:
            _, R_t = self.dyn.frame_placement(self._info["trunk"])(qt)
            add(R_t[2, 2], math.cos(math.radians(TRUNK_TILT_MAX_DEG)), ca.inf)
        if k >= self.N1:
            return
        p, R = self.dyn.frame_placement(self.leg.contact)(qt)
        c = ca.DM(self.ball_centre)
        # a clearance until the last intervals before the impact (a graze would push the ball early)
        gap = BALL_CLEARANCE_M if k < self.N1 - CLEARANCE_FREE_KNOTS else 0.0
        r2 = (self.spec.ball_radius + gap) ** 2
        hw = self.scenario.half_width
        points = [p + s * R[:, 1] for s in ((0.0, -hw, hw) if hw > 0 else (0.0,))]
        add(ca.vertcat(*[ca.sumsqr(x - c) - r2 for x in points]), 0.0, ca.inf)
        d = ca.DM(self.direction)
        add(ca.vertcat(*[ca.dot(x - c, d) for x in points]), -ca.inf, 0.0)

    def _extra_cost(self, Q, V, Acc, T1, T2):
        """Smoothness of the support leg: SUPPORT_SMOOTHING × the mean squared change of its
        accelerations from knot to knot. Trapezoidal collocation admits a support leg whose
        velocity flips sign from knot to knot (knot-exact implicit dynamics, far from the true
        motion between knots: a forward simulation misses the next knot by 1 rad/s) and that
        pumps the toe; the support leg of a real kick moves slowly."""
        ca = self.ca
        if REST_ACCELERATION:
            free = list(self.free)
            self._add(ca.vertcat(Acc[free, 0], Acc[free, Acc.shape[1] - 1]), 0.0, 0.0)
        cost = 0.0
        wrenches, self._wrenches = self._wrenches[-(self.N + 1):], []
        if self.wrench_smoothing > 0:
            W = ca.horzcat(*wrenches)
            cost = cost + self.wrench_smoothing * ca.sumsqr(W[:, 1:] - W[:, :-1]) / self.N
        sup = [i for i in range(self._info["n_root"], self.leg.nq)
               if i in self.free and self.leg.joint_names[i] in self._support_names]
        if not sup:
            return cost
        dA = Acc[sup, 1:] - Acc[sup, :-1]
        return cost + SUPPORT_SMOOTHING * ca.sumsqr(dA) / self.N

    def _coordinate_torques(self, Q, V, Acc, tau_act):
        """Coordinate torques at the knots; the root's are the floor's wrench (numeric RNEA)."""
        leg, nr = self.leg, self._info["n_root"]
        tau = tau_act @ leg.actuation
        model, data = leg.pin_model, leg.pin_model.createData()
        C = leg.coupling
        for k in range(len(Q)):
            tau[k, :nr] = (C.T @ pin.rnea(model, data, C @ Q[k], C @ V[k], C @ Acc[k]))[:nr]
        return tau

    def warm_start(self, trajectory=None):
        """The kicking leg's KickTrajectory (the analytic kick, fixed trunk) on the kicking leg's
        coordinates, plus the single-support pose's lift; the support leg at the pose."""
        if trajectory is not None and trajectory.contact_wrench is None:
            info = self._info
            n = self.leg.nq
            lift = info["pose"].lift
            q = np.tile(self.leg.q_stance, (len(trajectory.t), 1))
            v = np.zeros_like(q)
            a = np.zeros_like(q)
            tau = np.zeros_like(q)
            for j, name in enumerate(trajectory.joint_names):
                i = self.leg.index(name)
                q[:, i] = trajectory.q[:, j] + lift[self.robot.index(name)]
                v[:, i], a[:, i], tau[:, i] = trajectory.v[:, j], trajectory.a[:, j], trajectory.tau[:, j]
            from kickverify.trajectory import KickTrajectory

            trajectory = KickTrajectory(t=trajectory.t, joint_names=list(self.leg.joint_names), q=q, v=v, a=a,
                                        tau=tau, phase=trajectory.phase, phase_labels=trajectory.phase_labels,
                                        phase_boundaries=trajectory.phase_boundaries,
                                        impact_time=trajectory.impact_time,
                                        impact_foot_speed=trajectory.impact_foot_speed, source=trajectory.source,
                                        robot=trajectory.robot)
            assert q.shape[1] == n
        elif trajectory is not None:
            trajectory = self._full(trajectory)
        return super().warm_start(trajectory)

    def _full(self, trajectory):
        """A whole-body KickTrajectory of this problem back on all the problem's coordinates."""
        from kickverify.trajectory import KickTrajectory

        n = self.leg.nq
        q = np.tile(self.leg.q_stance, (len(trajectory.t), 1))
        v, a, tau = np.zeros_like(q), np.zeros_like(q), np.zeros_like(q)
        for j, name in enumerate(trajectory.joint_names):
            i = self.leg.index(name)
            q[:, i], v[:, i], a[:, i], tau[:, i] = (trajectory.q[:, j], trajectory.v[:, j], trajectory.a[:, j],
                                                    trajectory.tau[:, j])
        tau[:, :6] = trajectory.contact_wrench
        assert q.shape[1] == n
        return KickTrajectory(t=trajectory.t, joint_names=list(self.leg.joint_names), q=q, v=v, a=a, tau=tau,
                              phase=trajectory.phase, phase_labels=trajectory.phase_labels,
                              phase_boundaries=trajectory.phase_boundaries, impact_time=trajectory.impact_time,
                              impact_foot_speed=trajectory.impact_foot_speed, source=trajectory.source,
                              robot=trajectory.robot)

    def _resample(self, t, Q, V, Acc, tau_joint, T1, v_dir):
        """The whole-body KickTrajectory: both legs' coordinates, the floor's wrench at the
        support sole (``contact_wrench``, N and N m in the sole's axes) and the trunk's pose."""
        full = super()._resample(t, Q, V, Acc, tau_joint, T1, v_dir)
        nr = self._info["n_root"]
        from kickverify.trajectory import KickTrajectory

        params = dict(full.parameters)
        params.update(mode="standing")
        return KickTrajectory(t=full.t, joint_names=full.joint_names[nr:], q=full.q[:, nr:], v=full.v[:, nr:],
                              a=full.a[:, nr:], tau=full.tau[:, nr:], phase=full.phase, phase_labels=full.phase_labels,
                              phase_boundaries=full.phase_boundaries, impact_time=full.impact_time,
                              impact_foot_speed=full.impact_foot_speed, source="ocp-standing", robot=full.robot,
                              parameters=params, contact_wrench=full.tau[:, :nr])

    def contact_figures(self, trajectory) -> dict:
        return contact_figures(self.robot, trajectory, self._info)


def contact_figures(robot, trajectory, info=None) -> dict:
    """Along a whole-body trajectory: the smallest normal force over the weight, the largest
    friction ratio |F_t|/F_z, the centre of pressure's smallest distance to the sole's edge, the
    largest yaw moment over its limit."""
    info = info or standing_model(robot)[1]
    w = trajectory.contact_wrench
    fz = w[:, 2]
    ratio = np.hypot(w[:, 0], w[:, 1]) / np.maximum(fz, 1e-9)
    cop = np.stack([-w[:, 4] / fz, w[:, 3] / fz], axis=1)
    (hx, hy), (cx, cy) = info["sole_half"], info["sole_centre"]
    edge = np.minimum(np.minimum(cop[:, 0] - (cx - hx), (cx + hx) - cop[:, 0]),
                      np.minimum(cop[:, 1] - (cy - hy), (cy + hy) - cop[:, 1]))
    yaw = np.abs(w[:, 5]) / (info["mu"] * info["torsion_radius"] * np.maximum(fz, 1e-9))
    return dict(min_normal_force_n=float(fz.min()), min_normal_force_fraction=float(fz.min() / info["weight"]),
                max_friction_ratio=float(ratio.max()),
                friction_coefficient=info["mu"], min_cop_margin_m=float(edge.min()),
                max_yaw_moment_over_limit=float(yaw.max()))


def planned_com(robot, trajectory, model=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The centre of mass of a whole-body standing KickTrajectory at its samples, with the support
    sole where the standing model puts it: (com (N, 3), com velocity (N, 3), support sole
    position (3,)), m and m/s in the fixed-trunk frame of the stance."""
    leg, info = model or standing_model(robot)
    m = leg.pin_model
    d = m.createData()
    C = leg.coupling
    cols = [leg.index(j) for j in trajectory.joint_names]
    q = np.tile(leg.q_stance, (len(trajectory.t), 1))
    v = np.zeros_like(q)
    q[:, cols], v[:, cols] = trajectory.q, trajectory.v
    com = np.empty((len(q), 3))
    vel = np.empty((len(q), 3))
    for k in range(len(q)):
        qt = C @ q[k]
        com[k] = pin.centerOfMass(m, d, qt, C @ v[k])
        vel[k] = d.vcom[0]
    return com, vel, np.array(info["sole_world"].translation)
