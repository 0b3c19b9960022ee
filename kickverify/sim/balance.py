"""Balance controller of the ``standing`` replay: stand on the support leg while the other kicks.

What it does, in order (times in simulated seconds; the kick trajectory starts at ``lead_time``):

1. settle (``SETTLE_S``): the robot, dropped ``DROP_M`` onto the floor in its stance, holds the
   stance in double support.
2. shift (``SHIFT_S``): the centre of mass moves sideways over the support sole with a
   minimum-jerk profile. Both legs lean by the same angle φ at their hip roll joints, and their
   ankle roll joints turn by −φ, so the trunk stays upright and both feet stay flat where they
   were (a parallelogram in the frontal plane). φ is solved (bisection, Pinocchio, stance pose with
   the kicking foot lifted) so that the CoM lies above the support sole frame.
3. lift (``LIFT_S``): the kicking foot rises by ``LIFT_M`` (hip pitch and knee offsets from the
   sole Jacobian at the stance). The lift and the lean stay on the kicking leg during the whole
   kick, added to the trajectory's joint angles (the trajectory leaves hip and ankle roll at the
   stance value, and its swing passes the sole through floor height at θ = 0: the lift is the
   clearance the fixed trunk does not need).
4. kick: the kicking leg follows the trajectory (+ the offsets); the support leg holds the leaned
   stance with feedback on the trunk's attitude (below).
5. after the trajectory: the kicking foot is put down again over ``LIFT_S`` and the pose held
   (a whole-body plan's replay instead keeps its tracker on, holding the plan's last pose:
   :mod:`kickverify.sim.wholebody`).

Feedforward. The legs get the quasi-static torques of the reference pose: gravity minus the
contact wrench at the feet, ``τ = g(q) − Jᵀ F``. F is the wrench at one foot's sole frame that
balances gravity alone (6 base equations, 6 unknowns); the support foot's share rises from 1/2
in double support to 1 by the end of the shift (a convex combination of the two one-foot
solutions still balances gravity). On the kicking leg the trajectory's own torque replaces it
once the trajectory starts. Arms and head: gravity compensation as in fixed-trunk mode.

Feedback, at the control rate, on the support leg's joint references (from the settle phase on;
the CoM terms fade in over the shift):

- lateral: the support ankle roll reference moves by ``−K_COM·e_y + K_ROLL·r + D_ROLL·ṙ``, with
  e_y the capture point of the CoM (MuJoCo's subtree CoM of the trunk, plus the trunk's lateral
  velocity over ω = √(g/z_CoM)) to the left of the support sole frame, and r the trunk roll (the
  IMU's, from the trunk orientation; ṙ its rate). An ankle strategy: the servo's extra torque
  moves the centre of pressure under the foot towards the side the CoM is going.
- sagittal: the support hip pitch reference moves by ``s·(K_COM·e_x + K_PITCH·p + D_PITCH·ṗ)``
  (s = the hip's forward sign, e_x the capture point ahead of the sole, p the trunk pitch): the
  support foot swings forward under a robot that tips forward. On the OP2X the foot stays
  parallel to the trunk (parallel leg), so the hip pitch is the only sagittal lever.

Why the CoM term carries the load: with the team's gains the support ankle roll servo
(170 N m/rad) is barely stiffer than the robot's gravitational toppling stiffness m g z_CoM
(~120 N m/rad), so on one foot the leaned stance sags outwards and the CoM walks off the foot
(measured: the robot fell during the lift with attitude feedback alone, at K_ROLL of 1 to 3).
Feeding back the capture point makes the ankle servo act on where the CoM goes. The attitude
terms are kept small: with them at 0 the largest trunk tilt of the default kick is 3.5 deg, with
0.3 it is 3.6 deg, with 1.0 4.4 deg (the robot stands in all three).

Gains are joint reference change in rad per m of capture point (K_COM), per rad and per rad/s of
attitude. The actuator PD gains are the robot description's, unchanged.

Gains from the robot (:func:`balance_gains`)
--------------------------------------------
The OP2X's hand-tuned K_COM = 3 rad/m did not carry over to heavier robots (a 90 kg TALOS fell in
every standing replay), so every figure is derived from the robot's own model unless its TOML's
``[balance]`` table gives it (the OP2X's file pins its hand-tuned values and timing, so its
results are unchanged; the derivation gives 2.88 against its hand-tuned 3.0 rad/m laterally):

- the linear inverted pendulum of the robot: total mass m, CoM height z_c above the soles in the
  stance, ω = √(g / z_c); capture point ξ = x + ẋ/ω, ξ̇ = ω (ξ − p) with p the centre of pressure.
- DCM (capture-point) control: p = ξ + (k/ω)(ξ − ξ_ref) makes ξ − ξ_ref decay at rate k; the
  CoP moves by Δp = k_dcm e with e = ξ − ξ_ref and k_dcm = 1 + k/ω (default ``K_DCM`` = 3, k = 2ω).
- the ankle is the lever: a CoP shift Δp needs Δτ = m g Δp at the support ankle, and a position
  servo of stiffness kp gives it for a reference change Δq = Δτ / kp, so
  K_COM = k_dcm m g / kp (rad per m of capture point) with kp the lever joint's stiffness in
  its own coordinate (Σ over its actuators kp_a A_a,j², by virtual work). Laterally the lever is
  the support ankle roll; sagittally the support ankle pitch when the support leg has one of
  its own (three independent pitch joints: hip, knee, ankle), otherwise (the OP2X's parallel leg)
  the support hip pitch, whose kp stands in the formula. Signs follow each joint's axis.
- the foot: the support foot's contact patch (its collision geometry within ``PATCH_M`` of its
  lowest point, in the stance, relative to the support sole frame) bounds the commanded CoP:
  with ``[balance] clip_cop = true`` Δp is clipped to ``COP_MARGIN`` of the patch on each side
  (off by default, see ``CLIP_COP``), and the weight-shift time is the shortest that keeps the LIPM's ZMP of the
  minimum-jerk shift within ``SHIFT_ZMP_MARGIN`` of the outer half of the foot: the shift's peak
  acceleration 10/√3 D/T² over ω² must stay below that margin, T = √(10 D / (√3 ω² ρ w)), D the
  lateral distance from the stance CoM to the support sole frame, w the patch's outer half-width
  or the CoP offset the ankle roll's stall torque can give, τ_s / (m g), if that is smaller
  (actuator limits; ``cop_torque_limit_m``), never shorter than ``SHIFT_S``.

- the lean: φ of :func:`kickverify.task.stance.single_support_pose`, which keeps it ``LEAN_MARGIN``
  inside the ranges of the joints it moves (the G1's ankle roll range, ±0.2618 rad, is narrower than
  the 0.2712 rad that puts its CoM exactly over the sole); the CoM target is then that pose's.
- the reference (``track_shift``, default on): the capture point's error is taken against the
  capture point of the planned minimum-jerk CoM path from the stance to the target,
  ξ_ref = c_ref + ċ_ref/ω, at full gain from the settle on, and while both feet are down both
  ankles share the offset (half each: together they give the CoP shift one ankle gives alone).
  With ``track_shift = false`` (the OP2X's file) the error is taken against the sole and faded in
  over the shift, on the support ankle only, as the hand-tuned controller did.

Attitude gains (rad per rad, rad per rad/s) are dimensionless choices kept from the OP2X.
Every derived figure and its source is in ``BalanceGains.source`` (``examples/standing_check.py``
prints them). Measured (examples/README.md): the OP2X, G1, TALOS and Romeo stand 5 s on one leg
and survive a kick at half the analytic default ω_k.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from kickverify.errors import SpecError
from kickverify.robot.collisions import geom_points
from kickverify.robot.loader import BALANCE_KEYS  # noqa: F401 (the [balance] table's keys, read by the loader)
from kickverify.task.stance import LEAN_MARGIN, LIFT_M, single_support_pose  # noqa: F401 (LIFT_M, LEAN_MARGIN: part of this module's API)

SETTLE_S = 0.3
SHIFT_S = 0.8
LIFT_S = 0.3
DROP_M = 0.001
K_COM = 3.0  # rad/m: the OP2X's hand-tuned gain (its robot file pins it; others derive theirs)
K_ROLL = 0.3
D_ROLL = 0.03
K_PITCH = 0.3
D_PITCH = 0.03
FF_SAMPLE_S = 0.02
K_DCM = 3.0
"""1 + k/ω: the CoP moves by K_DCM × the capture-point error (k = 2ω, the OP2X's hand gain)."""
COP_MARGIN = 0.8
"""The commanded CoP stays within this share of the support foot's contact patch."""
SHIFT_ZMP_MARGIN = 0.2
"""The weight shift's ZMP overshoot stays within this share of the foot's outer half-width (0.5
was too little for Romeo, whose 25.8 N m ankle moves the CoP 6.5 cm at most: it fell with a
1.03 s shift, stood with 1.5 s; 0.2 gives it 1.6 s)."""
PATCH_M = 0.005
"""m; collision geometry this close to the foot's lowest point is its contact patch."""
CLIP_COP = False
"""Clip the commanded CoP to the foot's patch (off: on the G1, whose ankle servo (150 N m/rad) is
softer than its toppling stiffness m g z_c (220 N m/rad), the clipped controller lost the
stiffness the capture-point term adds and the robot fell over its foot's edge; unclipped it
stands 5 s on one leg)."""
GRAVITY = 9.81


@dataclass(frozen=True)
class BalanceGains:
    """The standing controller's figures for one robot (module docstring, "Gains from the robot")."""

    settle_s: float
    shift_s: float
    lift_s: float
    k_dcm: float
    k_com_lateral: float         #: rad of ankle roll reference per m of lateral capture-point error
    k_com_sagittal: float        #: rad of the sagittal lever's reference per m of sagittal error
    k_roll: float
    d_roll: float
    k_pitch: float
    d_pitch: float
    sagittal: str                #: "ankle" (support ankle pitch) or "hip" (support hip pitch)
    lateral_joint: int           #: independent coordinate of the lateral lever
    sagittal_joint: int
    kick_lateral_joint: int      #: the kicking leg's twin of the lateral lever (shares it in double support)
    kick_sagittal_joint: int     #: ... of the sagittal lever (-1: none, hip mode)
    lateral_sign: float          #: +1 if the lateral lever's axis is +x
    sagittal_sign: float         #: ankle: +1 if its axis is +y; hip: the hip's forward sign
    mass: float                  #: kg
    com_height: float            #: m above the soles, stance
    omega: float                 #: rad/s, √(g / z_c)
    patch: tuple                 #: (x_min, x_max, y_min, y_max) m of the support foot's patch, sole frame
    cop_limits: tuple            #: (x_lo, x_hi, y_lo, y_hi) m: the commanded CoP offset's bounds
    cop_torque_limit_m: tuple    #: (sagittal, lateral) m: largest CoP offset the levers' stall torque gives
    track_shift: bool            #: the capture point follows the planned weight shift (else: the sole, faded in)
    phi: float                   #: rad, the lean of the weight shift (task.stance's, within the joint ranges)
    com_target: tuple            #: (x, y) m: the CoM relative to the support sole after the shift
    com0: tuple                  #: (x, y) m: the CoM in the stance (world, as the replay drops the robot)
    sole0: tuple                 #: (x, y) m: the support sole frame in the stance
    source: dict                 #: figure -> where it came from

    def to_dict(self) -> dict:
        from dataclasses import asdict

        out = asdict(self)
        for k in ("patch", "cop_limits", "cop_torque_limit_m"):
            out[k] = [float(x) for x in out[k]]
        return out


def _stiffness(robot, col: int) -> float:
    """kp of independent coordinate ``col`` (N m/rad): Σ kp_a A_a,col² (virtual work)."""
    return float(sum(a.kp * robot.actuation[k, col] ** 2 for k, a in enumerate(robot.actuators)))


def _stall(robot, col: int) -> float:
    return float(sum(a.stall_torque * abs(robot.actuation[k, col]) for k, a in enumerate(robot.actuators)))


def foot_patch(robot, frame: str) -> tuple:
    """(x_min, x_max, y_min, y_max), m: the contact patch of the foot carrying ``frame`` (its
    collision geometry within PATCH_M of its lowest point, in the stance) relative to ``frame``,
    in world axes. Meshes by their vertices, spheres by their lowest point, other primitives by
    their bounding box."""
    import mujoco

    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.mj_qpos(robot.stance, robot.stance_base_position() if robot.floating else (0, 0, 0))
    mujoco.mj_kinematics(m, d)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, frame)
    if site < 0:
        raise SpecError(f"standing mode needs {frame} as a MuJoCo site of {robot.name}")
    p = geom_points(m, d, m.site_bodyid[site])
    if not len(p):
        raise SpecError(f"standing mode: the foot carrying {frame} has no collision geometry to stand on")
    low = p[p[:, 2] <= p[:, 2].min() + PATCH_M] - d.site_xpos[site]
    return (float(low[:, 0].min()), float(low[:, 0].max()), float(low[:, 1].min()), float(low[:, 1].max()))


def balance_gains(robot) -> BalanceGains:
    """Every figure of the standing controller for ``robot``: its TOML's ``[balance]`` values
    where given, derived from the model otherwise (module docstring)."""
    from kickverify.task.stance import leg_coordinates

    given = dict(getattr(robot, "balance", None) or {})
    source = {}

    def pick(key, derived, how):
        if key in given:
            source[key] = "robot file [balance]"
            return given[key]
        source[key] = how
        return derived

    try:
        pose = single_support_pose(robot)
    except SpecError as exc:
        raise SpecError(f"standing mode: {exc}") from None
    mass = robot.total_mass()
    q_pin = robot.stance_configuration()
    com = robot.centre_of_mass(q_pin)
    z_c = float(com[2])
    if not z_c > 0.05:
        raise SpecError(f"standing mode: {robot.name}'s CoM is {z_c:.3f} m above its soles in the stance; "
                        "it cannot stand on them")
    omega = math.sqrt(GRAVITY / z_c)
    mg = mass * GRAVITY
    k_dcm = pick("k_dcm", K_DCM, "default K_DCM (k = 2 omega)")
    # levers and their signs
    sup = leg_coordinates(robot, robot.kick.support)
    axis = dict(sup)
    lat = pose.support_ankle_roll
    lat_sign = 1.0 if axis[lat][0] > 0 else -1.0
    pitch_coords = [c for c, a in sup if abs(a[1]) > 0.9]
    mode = given.get("sagittal", "ankle" if len(pitch_coords) >= 3 else "hip")
    if mode == "ankle" and len(pitch_coords) < 3:
        raise SpecError(f"[balance] sagittal = 'ankle' but {robot.name}'s support leg has no ankle pitch joint of "
                        "its own; use 'hip'")
    kick_coords = leg_coordinates(robot, robot.kick.foot)
    kick_lat = next(c for c in np.flatnonzero(pose.lean < 0) if c != lat)
    if mode == "ankle":
        sag = pitch_coords[-1]
        sag_sign = 1.0 if axis[sag][1] > 0 else -1.0
        kick_pitch = [c for c, a in kick_coords if abs(a[1]) > 0.9]
        kick_sag = kick_pitch[-1] if len(kick_pitch) >= 3 else -1
    else:
        sag = pose.support_hip_pitch
        sag_sign = robot.kick.hip_forward_sign
        kick_sag = -1
    source["sagittal"] = "robot file [balance]" if "sagittal" in given else (
        "support ankle pitch (the leg has its own)" if mode == "ankle" else "support hip pitch (no ankle pitch of its own)")
    kp_lat, kp_sag = _stiffness(robot, lat), _stiffness(robot, sag)
    for name, kp, col in (("lateral", kp_lat, lat), ("sagittal", kp_sag, sag)):
        if not kp > 0 and f"k_com_{name}" not in given:
            raise SpecError(f"standing mode: the {name} balance lever {robot.joint_names[col]} has kp = 0; "
                            "give its actuator a kp in the robot file")
    k_lat = pick("k_com_lateral", k_dcm * mg / kp_lat if kp_lat > 0 else 0.0,
                 f"k_dcm m g / kp = {k_dcm:g} x {mass:.3f} kg x {GRAVITY} / {kp_lat:g} N m/rad ({robot.joint_names[lat]})")
    k_sag = pick("k_com_sagittal", k_dcm * mg / kp_sag if kp_sag > 0 else 0.0,
                 f"k_dcm m g / kp = {k_dcm:g} x {mass:.3f} kg x {GRAVITY} / {kp_sag:g} N m/rad ({robot.joint_names[sag]})")
    # the foot
    patch = foot_patch(robot, robot.kick.support)
    rho = pick("cop_margin", COP_MARGIN, "default COP_MARGIN")
    clip = given.get("clip_cop", CLIP_COP)
    if clip:
        cop = (rho * patch[0], rho * patch[1], rho * patch[2], rho * patch[3])
    else:
        cop = (-math.inf, math.inf, -math.inf, math.inf)
    source["cop_limits"] = (("robot file [balance] clip_cop" if "clip_cop" in given else "default CLIP_COP")
                            + (": cop_margin x the support foot's contact patch" if clip else ": not clipped"))
    # the weight shift: LIPM ZMP overshoot within the outer half of the foot
    import pinocchio as pin

    pm, data = robot.pin_model, robot.pin_model.createData()
    pin.framesForwardKinematics(pm, data, q_pin)
    sole_y = float(data.oMf[pm.getFrameId(robot.kick.support)].translation[1])
    shift_d = abs(sole_y - float(com[1]))
    outer = patch[3] if sole_y > com[1] else -patch[2]
    torque_limit = (_stall(robot, sag) / mg, _stall(robot, lat) / mg)
    outer = min(outer, torque_limit[1])  # the ankle's stall torque bounds the CoP too
    zmp_margin = pick("shift_zmp_margin", SHIFT_ZMP_MARGIN, "default SHIFT_ZMP_MARGIN")
    t_lipm = math.sqrt(10.0 * shift_d / (math.sqrt(3.0) * omega ** 2 * zmp_margin * max(outer, 1e-3)))
    shift = pick("shift_s", max(SHIFT_S, round(t_lipm, 3)),
                 f"max({SHIFT_S} s, sqrt(10 D / (sqrt(3) omega^2 rho w)) = {t_lipm:.3f} s; D = {shift_d:.4f} m, "
                 f"w = {outer:.4f} m)")
    settle = pick("settle_s", SETTLE_S, "default SETTLE_S")
    lift = pick("lift_s", LIFT_S, "default LIFT_S")
    gains = {k: pick(k, v, "default (dimensionless, the OP2X's)") for k, v in
             (("k_roll", K_ROLL), ("d_roll", D_ROLL), ("k_pitch", K_PITCH), ("d_pitch", D_PITCH))}
    track = given.get("track_shift", True)
    # the lean is task.stance's, kept inside the ranges of the joints it moves there
    phi = pose.phi
    if pose.phi_balanced is not None and phi != pose.phi_balanced:
        source["phi"] = (f"task.stance's lean {pose.phi_balanced:.4f} rad kept {LEAN_MARGIN} rad inside the lean "
                         f"joints' ranges: {phi:.4f} rad")
    else:
        source["phi"] = "task.stance: the lean that puts the CoM over the support sole"
    q_end = robot.pin_configuration(robot.stance + phi * pose.lean + pose.lift, robot.stance_base_position())
    com_end = robot.centre_of_mass(q_end)
    sole_end = robot.frame_position(robot.kick.support, q_end)
    com_target = (float(com_end[0] - sole_end[0]), float(com_end[1] - sole_end[1]))
    source["track_shift"] = ("robot file [balance]" if "track_shift" in given else
                             "default: the capture point's reference follows the planned shift")
    sole_xy = data.oMf[pm.getFrameId(robot.kick.support)].translation
    return BalanceGains(settle_s=float(settle), shift_s=float(shift), lift_s=float(lift), k_dcm=float(k_dcm),
                        k_com_lateral=float(k_lat), k_com_sagittal=float(k_sag), sagittal=mode,
                        lateral_joint=int(lat), sagittal_joint=int(sag), lateral_sign=lat_sign,
                        kick_lateral_joint=int(kick_lat), kick_sagittal_joint=int(kick_sag),
                        sagittal_sign=float(sag_sign), mass=float(mass), com_height=z_c, omega=omega,
                        patch=patch, cop_limits=cop, cop_torque_limit_m=torque_limit, source=source,
                        track_shift=bool(track), com0=(float(com[0]), float(com[1])), phi=float(phi),
                        com_target=com_target,
                        sole0=(float(sole_xy[0]), float(sole_xy[1])),
                        **{k: float(v) for k, v in gains.items()})


STATIC_TORQUE_MEMO = 20000
"""Quasi-static torques remembered per robot (BalancePlan.static_torque)."""
_MEMO_LOCK = threading.Lock()
_MEMOS = []  # [(robot, fingerprint, memo dict)], newest first


def _fingerprint(robot) -> tuple:
    """What the standing controller's figures depend on and a test might change in place."""
    acts = tuple((a.name, a.joint, float(a.kp), float(a.kd), float(a.stall_torque), float(a.no_load_speed))
                 for a in robot.actuators)
    bal = tuple(sorted((k, repr(v)) for k, v in (getattr(robot, "balance", None) or {}).items()))
    return (np.asarray(robot.stance, float).tobytes(), acts, bal, repr(robot.kick))


def _robot_memo(robot) -> dict:
    """A dict of figures remembered for ``robot`` (the object, while its fingerprint holds): its
    lean, lift and gains, and quasi-static torques, so that a batch of replays computes them once."""
    fp = _fingerprint(robot)
    with _MEMO_LOCK:
        for i, (r, f, memo) in enumerate(_MEMOS):
            if r is robot:
                if f == fp:
                    return memo
                del _MEMOS[i]
                break
        memo = {}
        _MEMOS.insert(0, (robot, fp, memo))
        del _MEMOS[4:]
        return memo


def min_jerk(s):
    """Minimum-jerk 0 → 1 profile and its derivative for s in [0, 1] (clipped outside)."""
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


@dataclass
class BalancePlan:
    robot: object
    cols: list
    lead_time: float
    t_end: float                 #: s, simulated time at the trajectory's end
    phi: float                   #: rad, lean of both legs
    lift: np.ndarray             #: (nq,) joint offset lifting the kicking foot by LIFT_M
    lean: np.ndarray             #: (nq,) joint offset per rad of lean
    support_hip_roll: int
    support_ankle_roll: int
    support_hip_pitch: int
    ff_support: object = None    #: callable(q) -> joint torques, support foot carries all
    ff_kick: object = None
    gains: BalanceGains = None   #: the controller's figures (balance_gains)
    capture_ref: np.ndarray = None  #: (ticks, 2) m: a whole-body kick's planned capture point from its pose's, per control tick

    # ------------------------------------------------------------------ construction
    @classmethod
    def make(cls, robot, trajectory, cols, hold_s: float = 0.0):
        """``hold_s``: simulated seconds the lifted pose is held before the trajectory starts."""
        memo = _robot_memo(robot)
        if "pose" not in memo:
            try:
                pose = single_support_pose(robot)  # the lean and lift (task.stance)
            except SpecError as exc:
                raise SpecError(f"standing mode: {exc}") from None
            memo["pose"], memo["gains"] = pose, balance_gains(robot)
        pose, gains = memo["pose"], memo["gains"]
        lead = gains.settle_s + gains.shift_s + gains.lift_s + hold_s
        t_end = lead + float(trajectory.t[-1] - trajectory.t[0])
        return cls(robot=robot, cols=list(cols), lead_time=lead, t_end=t_end, phi=gains.phi, lift=pose.lift,
                   lean=pose.lean, support_hip_roll=pose.support_hip_roll,
                   support_ankle_roll=pose.support_ankle_roll, support_hip_pitch=pose.support_hip_pitch,
                   gains=gains)

    # ------------------------------------------------------------------ reference
    def profiles(self, t):
        """Lean (rad), lift fraction, support share, and their rates at simulated times t."""
        g = self.gains
        shift, dshift = min_jerk((t - g.settle_s) / g.shift_s)
        up, dup = min_jerk((t - g.settle_s - g.shift_s) / g.lift_s)
        down, ddown = min_jerk((t - self.t_end) / g.lift_s)
        lift = up - down
        dlift = dup / g.lift_s - ddown / g.lift_s
        share = 0.5 + 0.5 * shift
        return self.phi * shift, self.phi * dshift / g.shift_s, lift, dlift, share

    def add_to_reference(self, t_sim, Q, V, T):
        """Add lean and lift to the reference Q, V and set the legs' quasi-static feedforward
        (the kicking leg's only before and after the trajectory)."""
        robot = self.robot
        lean_a, dlean, lift, dlift, share = self.profiles(t_sim)
        Q += lean_a[:, None] * self.lean + lift[:, None] * self.lift
        V += dlean[:, None] * self.lean + dlift[:, None] * self.lift
        # quasi-static torques sampled every FF_SAMPLE_S
        step = max(1, int(round(FF_SAMPLE_S / (t_sim[1] - t_sim[0])))) if len(t_sim) > 1 else 1
        samples = list(range(0, len(t_sim), step))
        if samples[-1] != len(t_sim) - 1:
            samples.append(len(t_sim) - 1)
        ts = t_sim[samples]
        ff = np.zeros((len(samples), robot.nq))
        memo = _robot_memo(robot).setdefault("static_torque", {})  # looked up once, not per sample
        for n, i in enumerate(samples):
            ff[n] = self.static_torque(Q[i], share[i], memo)
        ffi = np.empty((len(t_sim), robot.nq))
        for c in range(robot.nq):
            ffi[:, c] = np.interp(t_sim, ts, ff[:, c])
        t_rel = t_sim - self.lead_time
        in_traj = (t_rel >= 0.0) & (t_sim <= self.t_end)
        keep = np.zeros_like(T, bool)
        keep[np.ix_(in_traj, self.cols)] = True
        T[:] = np.where(keep, T, ffi)

    def static_torque(self, q, share, memo=None):
        """τ = g − Jᵀ F: gravity held by the feet, the support foot taking ``share`` (remembered per
        robot for the next replay: the settle, shift and lift poses are the same for every kick;
        ``memo``: the robot's dict of them if the caller has it)."""
        key = (np.asarray(q, float).tobytes(), float(share))
        torques = _robot_memo(self.robot).setdefault("static_torque", {}) if memo is None else memo
        tau = torques.get(key)
        if tau is None:
            if len(torques) >= STATIC_TORQUE_MEMO:
                torques.clear()
            tau = torques[key] = self._static_torque(q, share)
        return tau.copy()

    def _static_torque(self, q, share):
        robot = self.robot
        import pinocchio as pin

        pm = robot.pin_model
        qp = robot.pin_configuration(q, robot.stance_base_position())
        data = getattr(self, "_pin_data", None)
        if data is None:
            data = self._pin_data = pm.createData()
        g = pin.computeGeneralizedGravity(pm, data, qp).copy()
        tau = g.copy()
        pin.computeJointJacobians(pm, data, qp)
        pin.framesForwardKinematics(pm, data, qp)
        for frame, w in ((robot.kick.support, share), (robot.kick.sole, 1.0 - share)):
            if w <= 0:
                continue
            J = pin.getFrameJacobian(pm, data, pm.getFrameId(frame), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            F = np.linalg.solve(J[:, :6].T, g[:6])
            tau -= w * (J.T @ F)
        return robot.coupling.T @ tau[robot.pin_v_index]

    # ------------------------------------------------------------------ feedback
    def feedback(self, robot, scene, ctrl):
        """The per-tick attitude feedback: a callable(data, j, Qa, Va, Ta) -> (q, dq, tau) refs
        in actuator coordinates (work arrays, valid until the next call)."""
        A = ctrl.A
        g = self.gains
        a_roll1 = np.ascontiguousarray(A[:, g.lateral_joint] * g.lateral_sign)
        a_pitch1 = np.ascontiguousarray(A[:, g.sagittal_joint] * g.sagittal_sign)
        # double support (tracking mode): both ankles share the CoP shift, half the offset each
        a_roll2, a_pitch2 = a_roll1, a_pitch1
        if g.track_shift:
            a_roll2 = np.ascontiguousarray(0.5 * (a_roll1 + A[:, g.kick_lateral_joint] * g.lateral_sign))
            if g.kick_sagittal_joint >= 0:
                a_pitch2 = np.ascontiguousarray(0.5 * (a_pitch1 + A[:, g.kick_sagittal_joint] * g.sagittal_sign))
        trunk = scene.trunk_body
        root = trunk
        ssite = scene.support_site
        q_out = np.zeros(ctrl.n)
        tmp = np.zeros(ctrl.n)
        omega = math.sqrt(9.81 / max(0.2, float(robot.centre_of_mass(robot.stance_configuration())[2])))
        active_from = g.settle_s
        shift_s, k_dcm = g.shift_s, g.k_dcm
        k_lat, k_sag = g.k_com_lateral, g.k_com_sagittal  # rad per m of capture-point error
        x_lo, x_hi, y_lo, y_hi = g.cop_limits
        k_roll, d_roll, k_pitch, d_pitch = g.k_roll, g.d_roll, g.k_pitch, g.d_pitch
        track = g.track_shift
        # the planned CoM path relative to the support sole: from the stance CoM to the sole
        off_x, off_y = g.com0[0] - g.sole0[0], g.com0[1] - g.sole0[1]
        end_x, end_y = g.com_target if track else (0.0, 0.0)
        off_x, off_y = off_x - end_x, off_y - end_y

        cref = self.capture_ref
        views = {}  # id(MjData) -> its arrays the feedback reads (views stay valid with the MjData)

        def fb(d, j, Qa, Va, Ta):
            if d.time < active_from:
                return Qa[j], Va[j], Ta[j]
            v = views.get(id(d))
            if v is None or v[0] is not d:
                v = views[id(d)] = (d, d.xmat[trunk], d.qvel[:6], d.subtree_com[root], d.site_xpos[ssite])
            _, R, w, c, s = v
            R6, R7, R8 = R[6:9].tolist()
            roll = math.atan2(R7, R8)
            pitch = math.asin(max(-1.0, min(1.0, -R6)))
            w0, w1, _, w3, w4, _ = w.tolist()
            c0, c1, _ = c.tolist()
            s0, s1, _ = s.tolist()
            # capture point of the CoM relative to the support sole (trunk velocity as CoM rate)
            ey = c1 - s1 + w1 / omega
            ex = c0 - s0 + w0 / omega
            if cref is not None and j < len(cref):  # a whole-body kick moves its CoM on purpose
                ex -= cref[j, 0]
                ey -= cref[j, 1]
            u = min(1.0, max(0.0, (d.time - active_from) / shift_s))  # progress of the shift
            if track:
                # DCM tracking: the error against the capture point of the planned shift
                # (ξ_ref = c_ref + ċ_ref / ω, c_ref the minimum-jerk path), at full gain throughout
                left = 1.0 - u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
                rate = -30.0 * u * u * (1.0 - u) ** 2 / shift_s
                ex -= end_x + off_x * (left + rate / omega)
                ey -= end_y + off_y * (left + rate / omega)
                share = 1.0
            else:
                share = u  # the error against the sole, faded in over the shift
            # the CoP the capture point asks of the support foot (k_dcm e) is kept on its patch
            if not y_lo <= k_dcm * ey <= y_hi:
                ey = min(y_hi, max(y_lo, k_dcm * ey)) / k_dcm
            if not x_lo <= k_dcm * ex <= x_hi:
                ex = min(x_hi, max(x_lo, k_dcm * ex)) / k_dcm
            du = share * (-k_lat * ey) + k_roll * roll + d_roll * w3
            dp = share * (k_sag * ex) + k_pitch * pitch + d_pitch * w4
            single = u >= 1.0
            np.multiply(a_roll1 if single else a_roll2, du, out=q_out)
            np.multiply(a_pitch1 if single else a_pitch2, dp, out=tmp)
            np.add(q_out, tmp, out=q_out)
            np.add(q_out, Qa[j], out=q_out)
            return q_out, Va[j], Ta[j]

        return fb
