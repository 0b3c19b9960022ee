"""Replay a KickTrajectory on the MuJoCo robot with a ball: ``replay(robot, trajectory, mode)``.

Modes
-----
``fixed-trunk``
    The analytic kick's and the fixed-base OCP's assumption. The scene is built with MjSpec from
    the robot's description: the trunk's free joint is removed, so the trunk is part of the world
    at the nominal stance height (``RobotModel.stance_base_position``, upright); the support foot
    stands on the floor (the stance puts its sole at z = 0), the floor is kept.
``standing``
    The whole robot free on the floor, with the balance controller of
    :mod:`kickverify.sim.balance`: the centre of mass is shifted over the support foot before
    the kick, the kicking foot is lifted a little, and the support leg's roll and pitch joints
    get feedback on the trunk's attitude during the kick (that module's docstring says exactly
    what it does and with which gains). A whole-body standing trajectory (the standing OCP's:
    it carries a planned contact wrench) is tracked inside its window by computed torque on the
    robot rooted at its support sole (:mod:`kickverify.sim.wholebody`; ``tracking="pd"`` falls
    back to the law below); the balance controller acts before and after it.

In both modes every actuator group is driven by :class:`~kickverify.sim.actuation.
ActuatorController` at ``control_rate`` (default 1 kHz): joint PD with the robot description's
gains plus the trajectory's feedforward torque (kicking leg) or gravity compensation at the
reference pose (the other joints; fixed-trunk mode only, in standing mode the balance
controller's quasi-static torques), saturated by each group's torque-speed envelope. Reflected
rotor inertia is the MuJoCo joint armature (copied from the robot model by joint name).

The ball
--------
A :class:`~kickverify.task.ball.BallParams` ball (default: radius and mass from the KickSpec,
FIFA size 5, 0.11 m, 0.43 kg; restitution from the KickSpec), its centre at the stance position
of the toe contact point plus ``ball_distance`` along x (the kick direction) and
``ball_lateral`` along y, at height ``ball_radius``. Contacts take the ball's parameters (the
ball geom has priority); :class:`~kickverify.sim.ball.TurfResistance` is applied before every
``mj_step``. The scene uses the elliptic friction cone and the implicitfast integrator, the
setting ball.py's restitution and roll-out figures were measured with.

Timeline and ending
-------------------
The trajectory's t = 0 is at ``lead_time`` of simulated time (fixed-trunk 0.1 s of holding the
stance so the ball and the support foot settle; standing: settle, shift and lift, see balance).
After the trajectory ends the final pose is held. The whole model is stepped until the ball is
clear of the robot: launched, out of contact, moving away, and farther than
``BALL_CLEARANCE_M`` from every robot collision geom's bounding sphere. From there on nothing can
touch the ball but the floor, and the ball alone (same floor, contact parameters, timestep,
solver options, turf resistance; ``ball_timestep`` if given) is stepped until its speed drops
below ``stop_speed`` or it has travelled ``FIELD_LENGTH_M`` (reported as capped) or ``max_time``
has passed. This keeps the physics (the robot cannot reach the ball any more) and saves the
~20-30 µs per step that the robot's 26 joints and contacts cost while the ball rolls for seconds.
The robot goes on alone, the scene's ball parked out of reach (``PARK_HEIGHT_M``), until the
trajectory's end (and, standing, ``HOLD_AFTER_KICK_S`` after it, so a fall shows); the series
take the ball from the ball scene. ``continue_ball_alone=False`` steps the whole model to the end
instead.

Coarse steps (``coarse_timestep``, default ``COARSE_TIMESTEP_S`` = 2 ms; ``None``: off). Where
nothing happens fast, one physics step and one control update of ``coarse_timestep`` replace that
many control periods: with the trunk fixed, once the ball is clear of the robot (the rest of the
trajectory). Not standing: the balance feedback at 500 Hz with 2 ms steps (tried before the kick
and in the hold) topples Romeo standing on one leg (125 deg of tilt against 1.8 deg at 1 ms),
though it kept the OP2X's standing figures within 0.3 %; under the whole-body tracker it let the
support foot slip 3.6 mm instead of 2.5 mm. Never while the
ball touches the robot, nor with the toe or a floor impact within two coarse steps of travel
(``_closing_speed``). The series are filled for every control tick (the ball linear in between).
Measured (bench/bench_replay_levers.py, against a 0.25 ms reference): the fixed-trunk figures
(foot speed, launch, distance, tilt) do not move (only the actuator and tracking figures of the
follow-through do, by < 1 %).

Impacts with shorter steps. A penalty contact enters the solver on the first step that finds the
bodies overlapping, so the spring starts compressed by up to v h (ball.py: "single drop
scatters"); for the kick (v ~ 1.8 m/s, contact w0 = 300 rad/s) that adds up to (w0 h)^2 = 9 % of
energy at h = 1 ms and showed as +1.6 % launch speed and +3.5 % kick distance against 0.5 ms. So
around impacts (the ball within ``REFINE_GAP`` plus two control periods of travel of the toe, or moving
faster than ``REFINE_SPEED`` vertically within ``REFINE_FLOOR_GAP`` plus two control periods of
travel of the floor, or touching the robot) the physics
steps are ``REFINE`` times shorter; the control rate is unchanged (more physics steps per tick).
Halving ``timestep`` halves the refined step too.

Metrics (``ReplayResult``)
--------------------------
- impact: the first step with a contact between the ball and a geom of the kicking foot; time on
  the trajectory's clock, foot speed = velocity of the striking edge's point that meets the ball
  (the ``kick.contact`` site moved along the edge to the contact, as the task's contact point;
  for a foot turning only about the edge's own axis the site's velocity) along the kick direction d (spec ``kick_direction_deg``; +x straight ahead) at that step, before
  the contact force acts.
- launch: the ball's velocity on the first step after its last contact with the robot ended:
  speed (3D), direction (azimuth from +x towards +y, elevation above the floor), in degrees.
- kick distance: horizontal distance from the ball's start to where it came to rest (or the
  field length, ``distance_capped``).
- fell: trunk origin below ``FALL_HEIGHT_FRACTION`` of its initial height or trunk tilt above
  ``FALL_TILT_DEG`` at any time the robot was simulated.
- actuators, over the trajectory's duration: the peak of the demanded (PD + feedforward) torque
  over what the envelope allows at the measured speed (> 1: saturated), and the fraction of
  control ticks on which the envelope clipped the command.
- tracking: RMS and peak of q_ref - q of the kicking leg's coordinates over the trajectory.
- support-foot slip: largest horizontal displacement of the support sole frame from its position
  at the trajectory's start, while the robot was simulated.
- MuJoCo warnings of both models.
Time series (control rate): ``t`` (trajectory clock), ``ball_xy``, ``foot_speed``,
``trunk_height``, ``ball_z``; ``frames``: qpos of the full scene every ``FRAME_PERIOD_S`` for rendering.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field, fields

import mujoco
import numpy as np

from kickverify.sim.actuation import ActuatorController
from kickverify.sim.ball import TurfResistance, add_ball, warning_counts
from kickverify.task.ball import BallParams
from kickverify.errors import SpecError, TrajectoryFileError
from kickverify.spec import KickSpec

MODES = ("fixed-trunk", "standing")
TRACKING = ("computed-torque", "pd")  #: how a whole-body standing trajectory is tracked (replay docstring)
WHOLE_BODY_HOLD_S = 0.3
"""s; a whole-body standing trajectory starts after this hold of its first state, already tracked
by the whole-body tracker, so that it starts from its own pose instead of the balance feedback's."""

FIELD_LENGTH_M = 14.0
"""m; cap of the kick distance: the length of a RoboCup Humanoid AdultSize field (14 m x 9 m)."""
FALL_HEIGHT_FRACTION = 0.6
"""The robot fell if its trunk origin drops below this fraction of its initial height."""
FALL_TILT_DEG = 45.0
"""The robot fell if its trunk tilts more than this from upright (degrees)."""
BALL_CLEARANCE_M = 0.10
"""m; the ball is clear of the robot when this far from every robot geom's bounding sphere."""
HOLD_AFTER_KICK_S = 1.0
"""s; standing mode simulates the robot at least this long after the trajectory ends."""
FIXED_LEAD_S = 0.1
"""s; fixed-trunk mode holds the stance this long before the trajectory starts."""
FRAME_PERIOD_S = 0.002
"""s; period of the stored scene states (``ReplayResult.frames``) for rendering (2 ms: the ball is
on the foot for about 10 ms, and the animation shows the impact at 1/10 speed)."""
STOP_SPEED = 0.01
"""m/s; the ball is at rest below this speed."""
MAX_TIME_S = 30.0
"""s; time cap after the trajectory's end."""
REFINE = 4
"""Physics steps are this many times shorter around the ball's impacts (module docstring)."""
REFINE_SPEED = 0.1
"""m/s; a ball moving slower than this towards the floor is not impacting it."""
REFINE_GAP = 0.02
"""m; gap below which an approaching ball counts as about to impact the foot."""
REFINE_FLOOR_GAP = 0.003
"""m; the same for the floor (the ball's speed towards it is known, two control periods ahead)."""
COARSE_TIMESTEP_S = 0.002
"""s; the default ``coarse_timestep`` of :func:`replay` (module docstring, "Coarse steps")."""
PARK_HEIGHT_M = 1000.0
"""m; where the robot scene's ball waits once the ball scene has taken it over."""


@dataclass
class ReplayResult:
    """What a replay measured. SI units; angles of directions in degrees."""

    mode: str
    robot: str
    source: str
    timestep: float                   #: s, physics
    control_rate: float               #: Hz
    impact_time: float                #: s on the trajectory's clock (nan: no impact)
    impact_foot_speed: float          #: m/s along the kick direction at the first contact
    trajectory_impact_time: float     #: s, the trajectory's own
    trajectory_impact_foot_speed: float  #: m/s, the trajectory's own
    ball_contacts: int                #: number of separate ball-robot contact episodes
    ball_launch_speed: float          #: m/s
    ball_launch_direction_deg: float  #: azimuth from +x towards +y
    ball_launch_elevation_deg: float  #: above the floor
    kick_distance_m: float            #: horizontal, start to rest (or the cap)
    distance_capped: bool
    field_length_m: float
    ball_rest_position: np.ndarray    #: (3,) m
    ball_stopped: bool                #: speed fell below stop_speed before the time cap
    fell: bool
    min_trunk_height: float           #: m
    max_trunk_tilt_deg: float
    actuator_names: list
    torque_over_envelope: np.ndarray  #: per actuator, peak demanded / allowed over the trajectory
    saturation_fraction: np.ndarray   #: per actuator, fraction of control ticks clipped
    tracking_joints: list             #: the kicking leg's coordinates
    tracking_rms: np.ndarray          #: rad, per kicking-leg joint
    tracking_max: np.ndarray          #: rad, per kicking-leg joint
    support_slip_m: float
    warnings: dict
    simulated_time: float             #: s, from the scene's start to the end
    robot_time: float                 #: s of it with the robot simulated
    ball_params: BallParams
    ball_start: np.ndarray            #: (3,) m
    lead_time: float                  #: s of simulated time before the trajectory's t = 0
    t: np.ndarray = field(repr=False)             #: (N,) s, trajectory clock, control rate
    ball_xy: np.ndarray = field(repr=False)       #: (N, 2) m
    foot_speed: np.ndarray = field(repr=False)    #: (N,) m/s along the kick direction, nan once the robot stops
    trunk_height: np.ndarray = field(repr=False)  #: (N,) m, nan once the robot stops
    frame_times: np.ndarray = field(repr=False)   #: (F,) s, trajectory clock
    frames: np.ndarray = field(repr=False)        #: (F, nq) qpos of the full scene
    ball_z: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)  #: (N,) m, ball centre height (as ball_xy)
    support_cop: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    kick_direction_deg: float = 0.0   #: the direction asked for (spec), azimuth from +x towards +y

    @property
    def launch_direction_error_deg(self) -> float:
        """The ball's launch azimuth less the direction asked for, in (-180, 180] deg (nan: no launch)."""
        e = (self.ball_launch_direction_deg - self.kick_direction_deg + 180.0) % 360.0 - 180.0
        return float(e) if math.isfinite(e) else math.nan
    """(N, 2) m: standing mode, the support foot's centre of pressure on the floor relative to its sole
    site (world axes), from MuJoCo's contact forces, at the control ticks of the trajectory (as ``t``);
    nan where the foot carries nothing."""
    wall_time: float = field(default=float("nan"), compare=False)  #: s, not part of the result
    foot_touched_ball: bool = True    #: the kicking foot touched the ball (False: no impact, no kick)
    self_contact_at_kick: tuple = ()  #: ("body-body", ...): the robot touching itself when the trajectory starts
    problems: tuple = ()              #: one line each: why the figures above are not a kick's

    @property
    def valid_kick(self) -> bool:
        """The foot met the ball and the robot was free of itself at the start: the figures are a kick's."""
        return not self.problems

    @property
    def real_time_factor(self) -> float:
        return self.simulated_time / self.wall_time

    @property
    def max_torque_over_envelope(self) -> float:
        return float(np.max(self.torque_over_envelope))

    @property
    def max_saturation_fraction(self) -> float:
        return float(np.max(self.saturation_fraction))

    def to_dict(self) -> dict:
        """Scalar metrics only (deterministic; no wall time). Non-finite numbers become None."""
        def num(x):
            x = float(x)
            return x if math.isfinite(x) else None

        return dict(
            mode=self.mode, robot=self.robot, source=self.source, timestep=self.timestep,
            control_rate=self.control_rate,
            impact_time=num(self.impact_time), impact_foot_speed=num(self.impact_foot_speed),
            trajectory_impact_time=num(self.trajectory_impact_time),
            trajectory_impact_foot_speed=num(self.trajectory_impact_foot_speed),
            ball_contacts=int(self.ball_contacts),
            ball_launch_speed=num(self.ball_launch_speed),
            ball_launch_direction_deg=num(self.ball_launch_direction_deg),
            kick_direction_deg=float(self.kick_direction_deg),
            launch_direction_error_deg=num(self.launch_direction_error_deg),
            ball_launch_elevation_deg=num(self.ball_launch_elevation_deg),
            kick_distance_m=num(self.kick_distance_m), distance_capped=bool(self.distance_capped),
            field_length_m=self.field_length_m, ball_stopped=bool(self.ball_stopped),
            fell=bool(self.fell), min_trunk_height=num(self.min_trunk_height),
            max_trunk_tilt_deg=num(self.max_trunk_tilt_deg),
            max_torque_over_envelope=num(self.max_torque_over_envelope),
            saturation_fraction=num(self.max_saturation_fraction),
            tracking_rms_rad=num(np.sqrt(np.mean(self.tracking_rms ** 2))),
            tracking_max_rad=num(np.max(self.tracking_max)),
            support_slip_m=num(self.support_slip_m),
            simulated_time=self.simulated_time, robot_time=self.robot_time,
            actuators={n: dict(torque_over_envelope=num(u), saturation_fraction=num(s))
                       for n, u, s in zip(self.actuator_names, self.torque_over_envelope,
                                          self.saturation_fraction)},
            warnings=dict(self.warnings),
            foot_touched_ball=bool(self.foot_touched_ball),
            self_contact_at_kick=", ".join(self.self_contact_at_kick),  # scalars only: "" for none
            problems="; ".join(self.problems),
        )

    def __eq__(self, other):  # numpy fields: compare element-wise, nan equal to nan
        if not isinstance(other, ReplayResult):
            return NotImplemented
        for f in fields(self):
            if not f.compare:
                continue
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True):
                    return False
            elif isinstance(a, float) and isinstance(b, float):
                if not (a == b or (math.isnan(a) and math.isnan(b))):
                    return False
            elif a != b:
                return False
        return True


# ------------------------------------------------------------------------------------ the scene
@dataclass
class Scene:
    """The replay's MuJoCo model and the indices the loop uses."""

    model: mujoco.MjModel
    mode: str
    ball_body: int
    ball_geom: int
    ball_qpos: int
    ball_dof: int
    robot_geoms: np.ndarray   #: bool mask over geoms: collision geoms of the robot
    foot_geoms: np.ndarray    #: bool mask over geoms: geoms of the kicking foot
    trunk_body: int
    contact_site: int
    support_site: int
    joint_qpos: np.ndarray    #: qpos address of each tree joint (robot.tree_joints order)
    joint_dof: np.ndarray
    support_geoms: np.ndarray = None  #: bool mask over geoms: geoms of the support foot
    floor_geom: int = -1
    ball_models: dict = None  #: BallParams -> (model, ball qpos address): ball_scene's, built once


SCENE_CACHE_SIZE = 4
"""Scenes each thread keeps for the next replay (:func:`cached_scene`)."""
_SCENES = threading.local()


def clear_scene_cache() -> None:
    """Forget this thread's cached scenes (after changing how :func:`build_scene` builds them)."""
    _SCENES.entries = []


def cached_scene(robot, mode: str, ball: BallParams, ball_pos, timestep: float | None = None) -> Scene:
    """:func:`build_scene`'s scene, kept per thread for the next replay of the same robot object (same
    stance), mode, ball, ball position and timestep: compiling the model costs ~11 ms of a replay's
    ~60. A replay changes only the model's ``opt.timestep``; it is set back here. Threads get scenes
    of their own (the replay changes the timestep while it runs)."""
    entries = getattr(_SCENES, "entries", None)
    if entries is None:
        entries = _SCENES.entries = []
    key = (mode, ball, tuple(float(x) for x in ball_pos), None if timestep is None else float(timestep),
           np.asarray(robot.stance, float).tobytes(), robot.mj_model.dof_armature.tobytes())
    for i, (r, kk, sc, dt0) in enumerate(entries):
        if r is robot and kk == key:
            entries.insert(0, entries.pop(i))
            sc.model.opt.timestep = dt0
            return sc
    sc = build_scene(robot, mode, ball, ball_pos, timestep)
    entries.insert(0, (robot, key, sc, float(sc.model.opt.timestep)))
    del entries[SCENE_CACHE_SIZE:]
    return sc


def _robot_spec(robot) -> mujoco.MjSpec:
    return robot.mj_spec()  # built as kickverify.robot built robot.mj_model


def ball_start_position(robot, spec: KickSpec) -> np.ndarray:
    """Ball centre: toe contact point's stance position + (ball_distance, ball_lateral), at
    height ball_radius (the point the analytic kick and the OCP aim at: impact.ball_centre)."""
    from kickverify.task.scenario import Scenario

    return Scenario.of(robot, spec).ball_centre


def build_scene(robot, mode: str, ball: BallParams, ball_pos, timestep: float | None = None) -> Scene:
    """The replay's model: the robot (trunk welded to the world in fixed-trunk mode), its floor
    and the ball; armature copied from ``robot.mj_model`` by joint name."""
    if mode not in MODES:
        raise SpecError(f"replay mode {mode!r}: use one of {', '.join(MODES)}")
    spec = _robot_spec(robot)
    root = spec.worldbody.first_body()
    if mode == "fixed-trunk" and robot.floating:
        joint = root.first_joint()
        if joint is not None and joint.type == mujoco.mjtJoint.mjJNT_FREE:
            spec.delete(joint)
        root.pos = list(robot.stance_base_position())
        root.quat = [1.0, 0.0, 0.0, 0.0]
        _keep_trunk_filter(spec, root)
    add_ball(spec, ball, pos=ball_pos)
    spec.compiler.fusestatic = False  # keep the (now jointless) trunk a body of its own in fixed-trunk mode
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if timestep is not None:
        if not (timestep > 0 and math.isfinite(timestep)):
            raise SpecError(f"timestep = {timestep!r} s must be positive")
        spec.option.timestep = float(timestep)
    model = spec.compile()
    src = robot.mj_model
    for j in range(src.njnt):
        name = mujoco.mj_id2name(src, mujoco.mjtObj.mjOBJ_JOINT, j)
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) if name else -1
        if k >= 0 and src.jnt_type[j] == model.jnt_type[k]:
            n = {0: 6, 1: 3}.get(int(src.jnt_type[j]), 1)
            model.dof_armature[model.jnt_dofadr[k]:model.jnt_dofadr[k] + n] = \
                src.dof_armature[src.jnt_dofadr[j]:src.jnt_dofadr[j] + n]
    ball_body = model.body("ball").id
    ball_geom = model.geom("ball").id
    floor = model.geom("floor").id
    robot_geoms = np.zeros(model.ngeom, bool)
    for g in range(model.ngeom):
        b = model.geom_bodyid[g]
        robot_geoms[g] = b != 0 and b != ball_body and g != floor and (model.geom_contype[g] or model.geom_conaffinity[g])
    foot_body = model.body(robot.kick.foot).id
    foot_geoms = (model.geom_bodyid == foot_body) & robot_geoms
    trunk = model.body(root.name).id

    def site(name):
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        if i < 0:
            raise SpecError(f"the replay needs {name!r} as a MuJoCo site of {robot.description.name}")
        return i

    jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in robot.tree_joints]
    support_body = model.site_bodyid[site(robot.kick.support)]
    return Scene(model=model, mode=mode, ball_body=ball_body, ball_geom=ball_geom,
                 ball_qpos=int(model.jnt_qposadr[model.joint("ball_free").id]),
                 ball_dof=int(model.jnt_dofadr[model.joint("ball_free").id]),
                 robot_geoms=robot_geoms, foot_geoms=foot_geoms, trunk_body=trunk,
                 contact_site=site(robot.kick.contact), support_site=site(robot.kick.support),
                 joint_qpos=np.array([model.jnt_qposadr[i] for i in jid]),
                 joint_dof=np.array([model.jnt_dofadr[i] for i in jid]),
                 support_geoms=(model.geom_bodyid == support_body) & robot_geoms, floor_geom=int(floor))


def _keep_trunk_filter(spec, root) -> None:
    """With its free joint gone the trunk is welded to the world, and MuJoCo's parent-child filter
    skips bodies welded to the world: the trunk would collide with the links hanging on it (hip
    and waist housings that overlap it by construction). Exclude those pairs as the filter did:
    every body of the trunk's weld group (the trunk and its jointless descendants) with each
    jointed child of one of them."""
    group, stack = [], [root]
    while stack:
        b = stack.pop()
        group.append(b)
        stack.extend(c for c in b.bodies if c.first_joint() is None)
    children = [c for b in group for c in b.bodies if c.first_joint() is not None]
    for b in group:
        for c in children:
            spec.add_exclude(bodyname1=b.name, bodyname2=c.name)


class FastTurfResistance(TurfResistance):
    """:class:`TurfResistance` with the same law and the same arithmetic, but finding the
    ball-floor contacts with one vectorised look-up instead of a Python loop over every contact
    of the scene (17 with the robot standing in it). tests/test_compare_replay.py checks it
    against the base class (same contacts, same law; scalar arithmetic, so agreement to rounding)."""

    def __init__(self, model, params, ball="ball", floor_geoms=("floor",), omega_eps=0.05):
        super().__init__(model, params, ball, floor_geoms, omega_eps)
        self._ball_ids = np.array(sorted(self._ball_geoms))
        self._floor_ids = np.array(sorted(self._floor_geoms))
        self._tau = np.zeros(3)
        others = [g for g in range(model.ngeom) if g not in self._ball_geoms and g not in self._floor_geoms]
        self._scene_is_ball_only = not others
        self._zero_on = None  # the MjData whose ball row apply_rows last set to zero

    def _rows(self, data):
        ncon = data.ncon
        if ncon == 0:
            return ()
        if self._scene_is_ball_only:
            return range(ncon)
        g = data.contact.geom
        a, b = g[:, 0], g[:, 1]
        if len(self._ball_ids) == 1 and len(self._floor_ids) == 1:
            ball, floor = self._ball_ids[0], self._floor_ids[0]
            hit = ((a == ball) & (b == floor)) | ((b == ball) & (a == floor))
        else:
            hit = ((np.isin(a, self._ball_ids) & np.isin(b, self._floor_ids))
                   | (np.isin(b, self._ball_ids) & np.isin(a, self._floor_ids)))
        return np.flatnonzero(hit).tolist()

    def rows(self, data):
        """The rows of ``data.contact`` between the ball and the floor (a list)."""
        return list(self._rows(data))

    def torque(self, data, rows=None):
        """Same law and operation order as the base class, in scalar arithmetic. ``rows``: the
        ball-floor rows of ``data.contact`` if the caller knows them (:meth:`rows`)."""
        tx = ty = tz = 0.0
        if rows is None:
            rows = self._rows(data)
        if rows:
            mujoco.mj_objectVelocity(self._model, data, mujoco.mjtObj.mjOBJ_BODY, self._body,
                                     self._velocity, 0)
            wx, wy, wz = self._velocity[:3].tolist()
            contact = data.contact
            efc_address, frame = contact.efc_address, contact.frame
            for i in rows:
                if efc_address[i] < 0:
                    continue
                mujoco.mj_contactForce(self._model, data, i, self._force)
                normal_force = float(self._force[0])
                if normal_force <= 0.0:
                    continue
                nx, ny, nz = frame[i, :3].tolist()
                dot = wx * nx + wy * ny + wz * nz
                ox, oy, oz = wx - dot * nx, wy - dot * ny, wz - dot * nz
                speed = math.sqrt(ox * ox + oy * oy + oz * oz)
                scale = self._mu_r * normal_force / max(speed, self._omega_eps)
                tx -= scale * ox
                ty -= scale * oy
                tz -= scale * oz
        self._tau[0], self._tau[1], self._tau[2] = tx, ty, tz
        return self._tau

    def apply(self, data):
        tau = self.torque(data)
        self._zero_on = None
        row = data.xfrc_applied[self._body]
        row[0] = row[1] = row[2] = 0.0
        row[3], row[4], row[5] = tau[0], tau[1], tau[2]

    def apply_rows(self, data, rows):
        """:meth:`apply` with the ball-floor rows of ``data.contact`` given (:meth:`rows`); with
        none the torque is zero and the ball's row is only written if it was not zero already."""
        if not rows:
            if self._zero_on is data:
                return
            tau = (0.0, 0.0, 0.0)
        else:
            tau = self.torque(data, rows)
        row = data.xfrc_applied[self._body]
        row[0] = row[1] = row[2] = 0.0
        row[3], row[4], row[5] = tau[0], tau[1], tau[2]
        self._zero_on = data if not rows else None


def ball_scene(scene: Scene, ball: BallParams) -> tuple[mujoco.MjModel, int]:
    """The ball alone on the replay's floor, with the replay's solver options."""
    src = scene.model
    spec = mujoco.MjSpec()
    spec.option.timestep = src.opt.timestep
    spec.option.cone = src.opt.cone
    spec.option.integrator = src.opt.integrator
    spec.option.gravity = list(src.opt.gravity)
    f = src.geom("floor")
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            friction=list(f.friction), solref=list(f.solref), solimp=list(f.solimp),
                            condim=int(f.condim[0]))
    add_ball(spec, ball, pos=(0.0, 0.0, ball.radius))
    model = spec.compile()
    return model, int(model.jnt_qposadr[model.joint("ball_free").id])


# ------------------------------------------------------------------------------------ inputs
def _spec_of(trajectory, spec):
    if spec is not None:
        return spec
    known = {f.name for f in fields(KickSpec)}
    values = {k: v for k, v in trajectory.parameters.items() if k in known}
    try:
        return KickSpec(**values)
    except (SpecError, TypeError) as exc:
        raise TrajectoryFileError(f"the trajectory's kick parameters are not a valid KickSpec ({exc})") from None


def _edge_point_speed(d, csite, vel6, bgeom, foot_geoms, half_width, dx, dy) -> float:
    """Speed along d = (dx, dy) of the striking edge's point that meets the ball (the task's
    contact point, toe + s e_y with s where the ball-foot contact lies along the edge, clipped to
    its half width), from the contact site's velocity ``vel6`` (rotation, translation; world
    axes): v_site + ω × s e_y. For a kick in the sagittal plane ω is along e_y and this is the
    site's own speed; a turning foot's edge point moves otherwise."""
    g = d.contact.geom[:d.ncon]
    idx = [i for i in range(d.ncon) if (g[i, 0] == bgeom and foot_geoms[g[i, 1]]) or (g[i, 1] == bgeom and foot_geoms[g[i, 0]])]
    v = np.array(vel6[3:6])
    if idx and half_width > 0:
        ey = d.site_xmat[csite].reshape(3, 3)[:, 1]
        s = float(np.clip(np.dot(d.contact.pos[idx[0]] - d.site_xpos[csite], ey), -half_width, half_width))
        v = v + np.cross(np.array(vel6[:3]), s * ey)
    return float(v[0] * dx + v[1] * dy)


def _closing_speed(m, d, csite, vel6, qvel, bd) -> float:
    """An upper bound of the speed at which the ball and the kicking toe approach each other, twice
    the sum of their speeds (m/s; the coarse steps' look-ahead)."""
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, csite, vel6, 0)
    a0, a1, a2 = vel6[3:6].tolist()
    b0, b1, b2 = qvel[bd:bd + 3].tolist()
    return 2.0 * (math.sqrt(a0 * a0 + a1 * a1 + a2 * a2) + math.sqrt(b0 * b0 + b1 * b1 + b2 * b2))


def kicking_robot(robot, trajectory):
    """``robot``, or the robot kicking with its other leg (RobotModel.mirrored_kick) when the
    trajectory moves exactly that leg's joints (a kick planned for the mirrored leg)."""
    names = set(trajectory.joint_names)
    if names == set(robot.kick.joints) or len(names) != len(robot.kick.joints):
        return robot
    try:
        other = robot.mirrored_kick()
    except ValueError:
        return robot
    return other if names == set(other.kick.joints) else robot


def _check(robot, trajectory):
    if trajectory.robot != robot.name:
        raise TrajectoryFileError(f"the trajectory is for robot {trajectory.robot!r}, not {robot.name!r}; "
                                  "replay it with --robot for that robot or make one for this robot")
    unknown = [j for j in trajectory.joint_names if j not in robot.joint_names]
    if unknown:
        raise TrajectoryFileError(f"the trajectory moves {unknown[0]}, which {robot.name} does not have")
    if len(trajectory.t) < 2 or not np.all(np.diff(trajectory.t) > 0):
        raise TrajectoryFileError("the trajectory's time grid is not increasing")
    for name in ("q", "v", "tau"):
        if not np.all(np.isfinite(getattr(trajectory, name))):
            raise TrajectoryFileError(f"the trajectory's {name} has non-finite values")


def _interp_columns(t_query, t, values):
    out = np.empty((len(t_query), values.shape[1]))
    for j in range(values.shape[1]):
        out[:, j] = np.interp(t_query, t, values[:, j])
    return out


def gravity_torque(robot, q) -> np.ndarray:
    """Static torque in independent coordinates holding pose ``q`` with the trunk fixed."""
    import pinocchio as pin

    pm = robot.pin_model
    data = pm.createData()
    qp = robot.pin_configuration(q, robot.stance_base_position() if robot.floating else (0, 0, 0))
    g = pin.computeGeneralizedGravity(pm, data, qp)
    return robot.coupling.T @ g[robot.pin_v_index]


# ------------------------------------------------------------------------------------ replay
def replay(robot, trajectory, mode: str = "fixed-trunk", *, spec: KickSpec | None = None,
           ball: BallParams | None = None, timestep: float | None = None,
           control_rate: float = 1000.0, kp_scale: float = 1.0, kd_scale: float = 1.0,
           stop_speed: float = STOP_SPEED, max_time: float = MAX_TIME_S,
           continue_ball_alone: bool = True, passive_contact: bool = False,
           tracking: str = "computed-torque", coarse_timestep: float | None = COARSE_TIMESTEP_S,
           ball_timestep: float | None = None, tracking_law: str | None = None) -> ReplayResult:
    """Replay ``trajectory`` on ``robot`` in MuJoCo with a ball (module docstring).

    ``passive_contact``: the kicking leg's actuators give no torque on the control ticks that
    start with the ball touching the robot: the impact model's own assumption (the leg a passive
    inertia while the ball is on the foot), to measure what the actuators' push adds.

    ``tracking``: how a whole-body standing trajectory (one with a planned contact wrench) is
    followed: ``"computed-torque"`` (default; :mod:`kickverify.sim.wholebody`, inverse dynamics
    of the robot rooted at its support sole) or ``"pd"`` (joint PD plus the plan's torques and the
    balance feedback, as for any other trajectory). Other trajectories always use the latter.
    ``tracking_law``: the computed-torque tracker's law (:data:`kickverify.sim.wholebody.LAWS`;
    None: the robot file's ``[standing] tracking_law``, else ``wholebody.TRACK_LAW``)."""
    from kickverify.sim import balance

    wall0 = time.perf_counter()
    _check(robot, trajectory)
    robot = kicking_robot(robot, trajectory)
    if mode not in MODES:
        raise SpecError(f"replay mode {mode!r}: use one of {', '.join(MODES)}")
    if tracking not in TRACKING:
        raise SpecError(f"tracking {tracking!r}: use one of {', '.join(TRACKING)}")
    if tracking_law is not None:
        from kickverify.sim.wholebody import LAWS

        if tracking_law not in LAWS:
            raise SpecError(f"tracking law {tracking_law!r}: use one of {', '.join(LAWS)}")
    if mode == "standing" and not robot.floating:
        raise SpecError(f"standing mode needs a floating-base robot; {robot.name} has a fixed base")
    spec = _spec_of(trajectory, spec)
    from kickverify.task.scenario import striking_robot

    robot = striking_robot(robot, spec)  # a lateral kick strikes with the side edge
    if ball is None:
        ball = BallParams(radius=spec.ball_radius, mass=spec.ball_mass, restitution=spec.restitution)
    ball_pos = ball_start_position(robot, spec)
    from kickverify.task.scenario import direction_vector

    dx, dy, _ = direction_vector(spec.kick_direction_deg)  # the kick direction d: foot speeds along it
    half_width = 0.5 * float(robot.kick.contact_width)
    scene = cached_scene(robot, mode, ball, ball_pos, timestep)
    m = scene.model
    dt = float(m.opt.timestep)
    if not control_rate > 0:
        raise SpecError(f"control_rate = {control_rate!r} Hz must be positive")
    substeps = int(round(1.0 / (control_rate * dt)))
    if substeps < 1 or abs(substeps * dt * control_rate - 1.0) > 1e-9:
        raise SpecError(f"control period 1/{control_rate:g} s is not a whole number of {dt:g} s timesteps")
    tick = substeps * dt

    # ---- reference in independent coordinates at every control tick
    cols = [robot.index(j) for j in trajectory.joint_names]
    t_traj0, t_traj1 = float(trajectory.t[0]), float(trajectory.t[-1])
    duration = t_traj1 - t_traj0
    whole_body = trajectory.contact_wrench is not None and tracking == "computed-torque"
    if mode == "standing":
        plan = balance.BalancePlan.make(robot, trajectory, cols, hold_s=WHOLE_BODY_HOLD_S if whole_body else 0.0)
        lead = plan.lead_time
    else:
        plan = None
        lead = FIXED_LEAD_S
    n_ref = int(math.ceil((lead + duration) / tick - 1e-9)) + 1
    t_sim = np.arange(n_ref) * tick
    t_rel = t_sim - lead + t_traj0
    Q = np.tile(robot.stance, (n_ref, 1))
    V = np.zeros_like(Q)
    T = np.zeros_like(Q)
    Q[:, cols] = _interp_columns(t_rel, trajectory.t, trajectory.q)
    inside = (t_rel >= t_traj0) & (t_rel <= t_traj1)
    V[:, cols] = _interp_columns(t_rel, trajectory.t, trajectory.v) * inside[:, None]
    T[:, cols] = _interp_columns(t_rel, trajectory.t, trajectory.tau)
    # before and after the trajectory the pose is held: the feedforward is the static torque of
    # that pose, not the trajectory's first or last torque (which may accelerate or brake the leg)
    for mask, k_end in ((t_rel < t_traj0, 0), (t_rel > t_traj1, -1)):
        if mask.any():
            q_hold = robot.stance.copy()
            q_hold[cols] = trajectory.q[k_end]
            T[mask, :] = 0.0
            T[np.ix_(mask, cols)] = gravity_torque(robot, q_hold)[cols]
    if trajectory.contact_wrench is not None:
        # a whole-body kick standing on one leg (ocp.standing) moves both legs from the balanced
        # single-support pose and back; the balance plan adds that pose's lean and lift itself
        if plan is None:
            raise SpecError("a whole-body standing kick (it has a planned contact wrench) replays in standing mode")
        Q[:, cols] -= (plan.phi * plan.lean + plan.lift)[cols]
        plan.capture_ref = _planned_capture_offset(robot, trajectory, t_rel, inside)
    others = [i for i in range(robot.nq) if i not in cols]
    if plan is None:
        T[:, others] = gravity_torque(robot, robot.stance)[others]
    else:
        plan.add_to_reference(t_sim, Q, V, T)
    ctrl = ActuatorController(robot, kp_scale=kp_scale, kd_scale=kd_scale, model=m)
    Qa, Va, Ta = ctrl.to_actuator(Q, V, T)
    kick_actuators = np.flatnonzero(np.any(ctrl.A[:, cols] != 0, axis=1))
    Qa, Va, Ta = (np.ascontiguousarray(x) for x in (Qa, Va, Ta))

    # ---- state
    d = mujoco.MjData(m)
    q_tree = robot.coupling @ robot.stance
    d.qpos[scene.joint_qpos] = q_tree
    if mode == "standing":
        base = robot.stance_base_position() + np.array([0.0, 0.0, balance.DROP_M])
        d.qpos[:3] = base
        d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
    d.qpos[scene.ball_qpos:scene.ball_qpos + 3] = ball_pos
    d.qpos[scene.ball_qpos + 3:scene.ball_qpos + 7] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(m, d)
    feedback = plan.feedback(robot, scene, ctrl) if plan is not None else None
    if whole_body and plan is not None:
        from kickverify.sim.wholebody import WholeBodyTracker

        # the tracker takes over for the hold before the trajectory (its first state as reference)
        # and keeps the robot in the trajectory's last state (the plan's balanced end) after it
        window = t_rel >= t_traj0 - WHOLE_BODY_HOLD_S
        feedback = WholeBodyTracker(robot, trajectory, ctrl, law=tracking_law).wrap(feedback, window, t_rel)
    turf = FastTurfResistance(m, ball)

    # ---- records
    n_max_robot = n_ref + int(math.ceil(max_time / tick)) + 2
    cap_ticks = int(math.ceil((lead + duration + max_time) / tick)) + 2
    rec_q = np.zeros((n_ref, ctrl.n))
    rec_dq = np.zeros((n_ref, ctrl.n))
    rec_req = np.zeros((n_ref, ctrl.n))
    rec_sat = np.zeros((n_ref, ctrl.n), bool)
    ts_ball = np.full((cap_ticks, 2), np.nan)
    ts_ball_z = np.full(cap_ticks, np.nan)
    ts_foot = np.full(cap_ticks, np.nan)
    ts_trunk = np.full(cap_ticks, np.nan)
    ts_cop = np.full((n_ref, 2), np.nan) if mode == "standing" else np.zeros((0, 2))
    sup_geoms, floor_geom = scene.support_geoms, scene.floor_geom
    f6 = np.zeros(6)
    frame_every = max(1, int(round(FRAME_PERIOD_S / tick)))
    frames, frame_t, frame_k = [], [], []
    vel6 = np.zeros(6)
    bq, bd = scene.ball_qpos, scene.ball_dof
    bgeom, robot_geoms, foot_geoms = scene.ball_geom, scene.robot_geoms, scene.foot_geoms
    trunk, csite, ssite = scene.trunk_body, scene.contact_site, scene.support_site
    z0 = float(d.xpos[trunk][2])
    min_height, max_tilt = z0, 0.0
    support0 = None
    self_contact = ()
    slip = 0.0
    impact_time = impact_speed = math.nan
    in_contact = False
    episodes = 0
    launch = None
    launched = False
    robot_rbound = m.geom_rbound[robot_geoms]
    hold_until = lead + duration + (HOLD_AFTER_KICK_S if mode == "standing" else 0.0)
    end_time = lead + duration + max_time
    qpos, qvel = d.qpos, d.qvel
    radius = ball.radius
    dt_fine = dt / REFINE
    lookahead = 2.0 * tick
    near_foot = REFINE_GAP + lookahead * 10.0  # 10 m/s: faster than any toe and ball together
    # coarse steps (module docstring): one physics step and one control update per ``span`` ticks
    # once the ball is clear of the robot, trunk fixed
    span_c = 1
    if coarse_timestep is not None:
        span_c = int(round(float(coarse_timestep) / tick))
        if span_c < 1 or abs(span_c * tick - float(coarse_timestep)) > 1e-9 * tick:
            raise SpecError(f"coarse_timestep = {coarse_timestep!r} s is not a whole number of control periods "
                            f"({tick:g} s)")
    h_coarse = span_c * tick
    lookahead_c = 2.0 * h_coarse
    ball_dt = dt if ball_timestep is None else float(ball_timestep)
    coarse = span_c > 1 and mode == "fixed-trunk"

    def clear_of_robot(bv) -> bool:
        """The ball farther than BALL_CLEARANCE_M from every robot geom's bounding sphere, moving away."""
        rel = d.geom_xpos[robot_geoms] - qpos[bq:bq + 3]
        dist = np.sqrt(np.einsum("ij,ij->i", rel, rel)) - robot_rbound - radius
        return dist.min() > BALL_CLEARANCE_M and float(np.dot(-rel.mean(axis=0), bv)) > 0.0

    t_now = float(d.time)
    released = False   # the ball is clear of the robot and moving away: it rolls on alone from here
    split = None       # (tick, roll_ball_alone's result) once the ball was handed to the ball scene
    kb = 0             # next tick the ball scene records
    robot_l = robot_geoms.tolist()
    foot_l = foot_geoms.tolist()
    floor_rows = turf.rows(d)
    h = dt
    k = 0
    stopped = capped = False
    robot_done = False
    site_xpos, xpos, xmat = d.site_xpos, d.xpos, d.xmat
    objvel, step = mujoco.mj_objectVelocity, mujoco.mj_step
    OBJ_SITE = mujoco.mjtObj.mjOBJ_SITE
    contact = d.contact
    n_cop = len(ts_cop)
    bx0, by0 = float(ball_pos[0]), float(ball_pos[1])
    while True:
        # ---- control tick k at time k * tick
        j = k if k < n_ref else n_ref - 1
        if feedback is not None:
            ctrl.compute(qpos, qvel, *feedback(d, j, Qa, Va, Ta))
        else:
            ctrl.compute(qpos, qvel, Qa[j], Va[j], Ta[j])
        if passive_contact and in_contact:
            ctrl.torque[kick_actuators] = 0.0
        ctrl.write(d)
        # shorter physics steps around impacts (ball near the toe or hitting the floor)
        tx, ty, tz = site_xpos[csite].tolist()
        bx, by, bz = qpos[bq:bq + 3].tolist()
        ex, ey, ez = bx - tx, by - ty, bz - tz
        vz = abs(float(qvel[bd + 2]))
        gap = math.sqrt(ex * ex + ey * ey + ez * ez) - radius
        span = 1
        if coarse and released and not in_contact and not (
                gap < REFINE_GAP + lookahead_c * _closing_speed(m, d, csite, vel6, qvel, bd)
                or (vz > REFINE_SPEED and bz - radius < vz * lookahead_c + REFINE_FLOOR_GAP)):
            span = span_c
            m.opt.timestep = h = h_coarse
            n_sub = 1
        elif (in_contact or gap < near_foot
              or (vz > REFINE_SPEED and bz - radius < vz * lookahead + REFINE_FLOOR_GAP)):
            m.opt.timestep = h = dt_fine
            n_sub = substeps * REFINE
        else:
            m.opt.timestep = h = dt
            n_sub = substeps
        if k < n_ref:
            np.not_equal(ctrl.torque, ctrl.requested, out=rec_sat[k])
            if span == 1:
                rec_q[k] = ctrl.q
                rec_dq[k] = ctrl.dq
                rec_req[k] = ctrl.requested
            else:
                k_end = min(k + span, n_ref)
                rec_q[k:k_end] = ctrl.q
                rec_dq[k:k_end] = ctrl.dq
                rec_req[k:k_end] = ctrl.requested
                rec_sat[k + 1:k_end] = rec_sat[k]
        for _ in range(n_sub):
            turf.apply_rows(d, floor_rows)
            step(m, d)
            # derived quantities after mj_step belong to the state before the step
            ncon = d.ncon
            touching = foot_hit = False
            floor_rows = ()
            if ncon:
                rows = []
                for i, (g1, g2) in enumerate(contact.geom.tolist()):
                    if g1 == bgeom:
                        o = g2
                    elif g2 == bgeom:
                        o = g1
                    else:
                        continue
                    if o == floor_geom:
                        rows.append(i)
                    elif robot_l[o]:
                        touching = True
                        if foot_l[o]:
                            foot_hit = True
                floor_rows = rows
            if touching:
                if not in_contact:
                    episodes += 1
                if foot_hit and math.isnan(impact_time):
                    objvel(m, d, OBJ_SITE, csite, vel6, 0)
                    impact_time = d.time - h - lead + t_traj0
                    impact_speed = _edge_point_speed(d, csite, vel6, bgeom, foot_geoms, half_width, dx, dy)
                in_contact = True
            elif in_contact:
                in_contact = False
                launched = True
                launch = np.array(qvel[bd:bd + 3])
        t_now = d.time
        # ---- per tick records (state after the tick)
        k1 = k + span
        qx, qy, qz = qpos[bq:bq + 3].tolist()
        zt = float(xpos[trunk, 2])
        if k < cap_ticks:
            objvel(m, d, OBJ_SITE, csite, vel6, 0)
            if split is not None:  # the ball scene records the ball
                ts_foot[k:k1] = vel6[3] * dx + vel6[4] * dy
                ts_trunk[k:k1] = zt
            elif span == 1:
                ts_ball[k] = qx, qy
                ts_ball_z[k] = qz
                ts_foot[k] = vel6[3] * dx + vel6[4] * dy
                ts_trunk[k] = zt
            else:  # the ball between the steps: linear
                kk = min(k1, cap_ticks)
                w = np.arange(1, kk - k + 1) / span
                ts_ball[k:kk, 0] = bx + w * (qx - bx)
                ts_ball[k:kk, 1] = by + w * (qy - by)
                ts_ball_z[k:kk] = bz + w * (qz - bz)
                ts_foot[k:kk] = vel6[3] * dx + vel6[4] * dy
                ts_trunk[k:kk] = zt
        if k < n_cop:
            ts_cop[k:k1] = support_cop(m, d, sup_geoms, floor_geom, site_xpos[ssite], f6)
        up = float(xmat[trunk, 8])
        if zt < min_height:
            min_height = zt
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, up))))
        if tilt > max_tilt:
            max_tilt = tilt
        if support0 is None:
            if t_now >= lead - 1e-12:
                support0 = np.array(site_xpos[ssite, :2])
                self_contact = _self_contacts(m, d, robot_geoms)
        else:
            s = site_xpos[ssite]
            sl = math.hypot(s[0] - support0[0], s[1] - support0[1])
            if sl > slip:
                slip = sl
        if span == 1:
            if k % frame_every == 0:
                frames.append(np.array(qpos))
                frame_t.append(t_now - lead + t_traj0)
                frame_k.append(k)
        elif (k + frame_every - 1) // frame_every * frame_every < k1:  # a frame tick in [k, k1)
            frames.append(np.array(qpos))
            frame_t.append(t_now - lead + t_traj0)
            frame_k.append(k1 - 1)
        k = k1
        # ---- ending
        if split is not None:
            if qz < 0.5 * PARK_HEIGHT_M:  # the parked ball has fallen far: park it again
                qpos[bq:bq + 3] = bx0, by0, PARK_HEIGHT_M
                qvel[bd:bd + 6] = 0.0
            if t_now >= hold_until or t_now >= end_time:
                robot_done = True
                break
            if k >= n_max_robot:
                break
            continue
        bv = qvel[bd:bd + 3]
        travelled = math.hypot(qx - bx0, qy - by0)
        if travelled >= FIELD_LENGTH_M:
            capped = True
            break
        if t_now >= end_time:
            break
        if launched and not in_contact and not released and continue_ball_alone and t_now < hold_until:
            released = clear_of_robot(bv)
            if released:  # hand the ball to the ball scene now; the robot goes on alone (module docstring)
                kb = k

                def record_ball(b):
                    nonlocal kb
                    if kb < cap_ticks:
                        ts_ball[kb] = b[0], b[1]
                        ts_ball_z[kb] = b[2]
                    kb += 1

                split = (k, roll_ball_alone(
                    scene, ball, d, start=ball_pos, control_rate=control_rate, stop_speed=stop_speed,
                    end_time=end_time, timestep=ball_dt, on_tick=record_ball))
                ball_quat = np.array(qpos[bq + 3:bq + 7])
                qpos[bq:bq + 3] = bx0, by0, PARK_HEIGHT_M  # out of everything's reach, falling freely
                qvel[bd:bd + 6] = 0.0
                d.xfrc_applied[scene.ball_body] = 0.0
                floor_rows = ()
                turf._zero_on = d
                if t_now >= hold_until:
                    robot_done = True
                    break
                continue
        if t_now >= hold_until and not in_contact:
            v0, v1, v2 = bv.tolist()
            speed = math.sqrt(v0 ** 2 + v1 ** 2 + v2 ** 2)
            if speed < stop_speed:
                stopped = True
                break
            if continue_ball_alone and launched and clear_of_robot(bv):
                robot_done = True
                break
        if k >= n_max_robot:
            break
    robot_time = d.time
    warnings = {f"robot_scene.{kk}": v for kk, v in warning_counts(d).items()}

    # ---- the ball alone
    if split is not None:
        k_split, (rest, sim_time, stopped, capped, wb) = split
        warnings.update({f"ball_scene.{kk}": v for kk, v in wb.items()})
        sim_time = max(sim_time, float(d.time))
        k = max(k, kb)
        for f, kf in enumerate(frame_k):  # the ball of the stored frames from the ball scene
            if kf >= k_split:
                frames[f][bq:bq + 3] = (ts_ball[kf, 0], ts_ball[kf, 1], ts_ball_z[kf]) if kf < min(kb, cap_ticks) else rest
                frames[f][bq + 3:bq + 7] = ball_quat
    elif robot_done:
        def record(b):
            nonlocal k
            if k < cap_ticks:
                ts_ball[k] = b[:2]
                ts_ball_z[k] = b[2]
            k += 1

        rest, sim_time, stopped, capped, wb = roll_ball_alone(
            scene, ball, d, start=ball_pos, control_rate=control_rate, stop_speed=stop_speed, end_time=end_time,
            timestep=ball_dt, on_tick=record)
        warnings.update({f"ball_scene.{kk}": v for kk, v in wb.items()})
    else:
        rest = np.array(qpos[bq:bq + 3])
        sim_time = d.time

    # ---- metrics
    n_ticks = min(k, cap_ticks)
    t_series = np.arange(n_ticks) * tick + tick - lead + t_traj0
    window = inside[:min(n_ref, k)]
    A_inv = np.linalg.inv(ctrl.A) if ctrl.A.shape[0] == ctrl.A.shape[1] else np.linalg.pinv(ctrl.A)
    q_meas = np.einsum("ij,kj->ik", rec_q[:min(n_ref, k)], A_inv)  # rec_q @ A_inv.T without BLAS threads (actuation)
    err = (Q[:min(n_ref, k)] - q_meas)[window][:, cols]
    usage = ctrl.usage(rec_req[:min(n_ref, k)][window], rec_dq[:min(n_ref, k)][window])
    if launch is None:
        launch_speed = direction = elevation = math.nan
    else:
        launch_speed = float(np.linalg.norm(launch))
        direction = math.degrees(math.atan2(launch[1], launch[0]))
        elevation = math.degrees(math.atan2(launch[2], math.hypot(launch[0], launch[1])))
    distance = FIELD_LENGTH_M if capped else float(math.hypot(rest[0] - ball_pos[0], rest[1] - ball_pos[1]))
    fell = min_height < FALL_HEIGHT_FRACTION * z0 or max_tilt > FALL_TILT_DEG
    touched = not math.isnan(impact_time)
    problems = []
    if not touched:
        problems.append(f"the kicking foot never touched the ball ({episodes} contact(s) of the ball with the "
                        f"robot, ball moved {distance:.2f} m): no kick happened, the figures are not a kick's")
    if self_contact:
        problems.append(f"the robot was in contact with itself when the kick started ({', '.join(self_contact)}): "
                        "its joints may be locked; exclude the pair in the robot file's [collisions] table if "
                        "the geometry overlaps by construction")
    return ReplayResult(
        mode=mode, robot=robot.name, source=trajectory.source, timestep=dt, control_rate=float(control_rate),
        impact_time=float(impact_time), impact_foot_speed=float(impact_speed),
        trajectory_impact_time=float(trajectory.impact_time),
        trajectory_impact_foot_speed=float(trajectory.impact_foot_speed),
        ball_contacts=episodes, ball_launch_speed=launch_speed, ball_launch_direction_deg=direction,
        ball_launch_elevation_deg=elevation, kick_distance_m=distance, distance_capped=capped,
        field_length_m=FIELD_LENGTH_M, ball_rest_position=rest, ball_stopped=stopped, fell=bool(fell),
        min_trunk_height=float(min_height), max_trunk_tilt_deg=float(max_tilt),
        actuator_names=list(ctrl.names),
        torque_over_envelope=usage.max(axis=0) if len(usage) else np.zeros(ctrl.n),
        saturation_fraction=rec_sat[:min(n_ref, k)][window].mean(axis=0) if window.any() else np.zeros(ctrl.n),
        tracking_joints=list(trajectory.joint_names),
        tracking_rms=np.sqrt(np.mean(err ** 2, axis=0)) if len(err) else np.zeros(len(cols)),
        tracking_max=np.abs(err).max(axis=0) if len(err) else np.zeros(len(cols)),
        support_slip_m=float(slip), warnings=warnings, simulated_time=float(sim_time),
        robot_time=float(robot_time), ball_params=ball, ball_start=ball_pos, lead_time=float(lead),
        t=t_series, ball_xy=ts_ball[:n_ticks], foot_speed=ts_foot[:n_ticks], trunk_height=ts_trunk[:n_ticks],
        frame_times=np.array(frame_t), frames=np.array(frames), ball_z=ts_ball_z[:n_ticks],
        support_cop=ts_cop[:min(n_ref, n_ticks)], kick_direction_deg=float(spec.kick_direction_deg),
        wall_time=time.perf_counter() - wall0,
        foot_touched_ball=touched, self_contact_at_kick=tuple(self_contact), problems=tuple(problems),
    )


def support_cop(m, d, foot_geoms, floor_geom, origin, f6=None) -> tuple:
    """The centre of pressure of the floor's contacts with ``foot_geoms`` (x, y relative to
    ``origin``, world axes, m): −M_y/F_z, M_x/F_z of the summed contact forces about ``origin``
    (condim-3 contacts carry no moment of their own); (nan, nan) with no load."""
    f6 = np.zeros(6) if f6 is None else f6
    fz = mx = my = 0.0
    ncon = d.ncon
    if not ncon:
        return (math.nan, math.nan)
    contact = d.contact
    ox, oy, oz = float(origin[0]), float(origin[1]), float(origin[2])
    frames = pos = None
    for i, (g1, g2) in enumerate(contact.geom.tolist()):
        if g1 == floor_geom and foot_geoms[g2]:
            sign = 1.0   # the normal points from geom1 (floor) to geom2 (foot): the force on the foot
        elif g2 == floor_geom and foot_geoms[g1]:
            sign = -1.0
        else:
            continue
        if frames is None:
            frames, pos = contact.frame, contact.pos
        mujoco.mj_contactForce(m, d, i, f6)
        f0, f1, f2 = float(f6[0]), float(f6[1]), float(f6[2])
        a0, a1, a2, b0, b1, b2, c0, c1, c2 = frames[i].tolist()
        # the same operations, in the same order, as sign * (f0 frame[0:3] + f1 frame[3:6] + f2 frame[6:9])
        Fx = sign * (f0 * a0 + f1 * b0 + f2 * c0)
        Fy = sign * (f0 * a1 + f1 * b1 + f2 * c1)
        Fz = sign * (f0 * a2 + f1 * b2 + f2 * c2)
        px, py, pz = pos[i].tolist()
        rx, ry, rz = px - ox, py - oy, pz - oz
        fz += Fz
        mx += ry * Fz - rz * Fy
        my += rz * Fx - rx * Fz
    if fz <= 1e-9:
        return (math.nan, math.nan)
    return (-my / fz, mx / fz)


def _self_contacts(m, d, robot_geoms) -> tuple:
    """("body-body", ...) for the contacts between two geoms of the robot in ``d`` (those MuJoCo
    found on the last step: penetrating geoms the model does not exclude), by moving body."""
    out = set()
    for c in range(d.ncon):
        g1, g2 = d.contact.geom[c]
        if robot_geoms[g1] and robot_geoms[g2]:
            a, b = (m.body(int(m.body_weldid[m.geom_bodyid[g]]) or int(m.geom_bodyid[g])).name for g in (g1, g2))
            out.add("-".join(sorted((a, b))))
    return tuple(sorted(out))


def _planned_capture_offset(robot, trajectory, t_rel, inside) -> np.ndarray:
    """(ticks, 2) m: a whole-body kick's planned capture point (CoM + its velocity / ω, ω = √(g/z))
    less its start pose's, at every control tick (zero outside the trajectory): the standing
    balance feedback's reference moves with it."""
    from kickverify.ocp.standing import planned_com

    com, vel, _ = planned_com(robot, trajectory)
    omega = math.sqrt(9.81 / max(0.2, float(com[0, 2])))
    xi = com[:, :2] + vel[:, :2] / omega
    xi -= xi[0]
    out = np.zeros((len(t_rel), 2))
    for a in range(2):
        out[inside, a] = np.interp(t_rel[inside], trajectory.t, xi[:, a])
    return out


def roll_ball_alone(scene: Scene, ball: BallParams, d: mujoco.MjData, *, start, control_rate: float = 1000.0,
                    stop_speed: float = STOP_SPEED, max_time: float = MAX_TIME_S, end_time: float | None = None,
                    timestep: float | None = None, on_tick=None):
    """Step the ball of ``scene`` alone from its state in ``d`` (same floor, contact parameters,
    timestep, solver options and turf; impacts on the floor refined as in :func:`replay`) until
    it is at rest, has travelled ``FIELD_LENGTH_M`` from ``start`` or the simulated time reaches
    ``end_time`` (default: ``max_time`` after ``d``'s). ``timestep``: the scene's unrefined step
    (default: the model's current one). ``on_tick(qpos_ball)`` is called once per control tick.
    Returns (rest position, simulated time at the end, stopped, capped, MuJoCo warnings of the
    ball scene)."""
    m = scene.model
    bq, bd = scene.ball_qpos, scene.ball_dof
    dt = float(m.opt.timestep) if timestep is None else float(timestep)
    substeps = max(1, int(round(1.0 / (control_rate * dt))))
    lookahead = 2.0 * substeps * dt
    if scene.ball_models is None:
        scene.ball_models = {}
    if ball not in scene.ball_models:
        scene.ball_models[ball] = ball_scene(scene, ball)
    mb, bq2 = scene.ball_models[ball]
    db = mujoco.MjData(mb)
    db.qpos[bq2:bq2 + 7] = d.qpos[bq:bq + 7]
    db.qvel[0:6] = d.qvel[bd:bd + 6]
    db.time = d.time
    db.qacc_warmstart[0:6] = d.qacc_warmstart[bd:bd + 6]
    mujoco.mj_forward(mb, db)
    turf_b = FastTurfResistance(mb, ball)
    ball_q, ball_v = db.qpos, db.qvel
    end_time = d.time + max_time if end_time is None else end_time
    stopped = capped = False
    step = mujoco.mj_step
    radius, sx, sy = ball.radius, float(start[0]), float(start[1])
    dt_fine, n_fine = dt / REFINE, substeps * REFINE
    bz_at, b3 = bq2 + 2, slice(bq2, bq2 + 3)
    # the turf (FastTurfResistance.apply, inlined: every contact of this scene is ball-floor)
    objvel, force_of, OBJ_BODY = mujoco.mj_objectVelocity, mujoco.mj_contactForce, mujoco.mjtObj.mjOBJ_BODY
    body, vel, f6 = turf_b._body, turf_b._velocity, turf_b._force
    mu_r, omega_eps = turf_b._mu_r, turf_b._omega_eps
    row = db.xfrc_applied[body]
    row[:] = 0.0
    zero = True
    contact = db.contact
    sqrt = math.sqrt
    while True:
        vz = abs(float(ball_v[2]))
        if vz > REFINE_SPEED and ball_q[bz_at] - radius < vz * lookahead + REFINE_FLOOR_GAP:
            mb.opt.timestep = dt_fine
            n_sub = n_fine
        else:
            mb.opt.timestep = dt
            n_sub = substeps
        for _ in range(n_sub):
            ncon = db.ncon
            if ncon:  # the same law and arithmetic as FastTurfResistance.torque
                tx = ty = tz = 0.0
                objvel(mb, db, OBJ_BODY, body, vel, 0)
                wx, wy, wz = vel[:3].tolist()
                efc_address, frame = contact.efc_address, contact.frame
                for i in range(ncon):
                    if efc_address[i] < 0:
                        continue
                    force_of(mb, db, i, f6)
                    normal_force = float(f6[0])
                    if normal_force <= 0.0:
                        continue
                    nx, ny, nz = frame[i, :3].tolist()
                    dot = wx * nx + wy * ny + wz * nz
                    ox, oy, oz = wx - dot * nx, wy - dot * ny, wz - dot * nz
                    scale = mu_r * normal_force / max(sqrt(ox * ox + oy * oy + oz * oz), omega_eps)
                    tx -= scale * ox
                    ty -= scale * oy
                    tz -= scale * oz
                row[3], row[4], row[5] = tx, ty, tz
                zero = False
            elif not zero:
                row[3] = row[4] = row[5] = 0.0
                zero = True
            step(mb, db)
        if on_tick is not None:
            on_tick(ball_q[b3])
        v0, v1, v2 = ball_v[0:3].tolist()
        if math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) < stop_speed:
            stopped = True
            break
        x, y, _ = ball_q[b3].tolist()
        if math.hypot(x - sx, y - sy) >= FIELD_LENGTH_M:
            capped = True
            break
        if db.time >= end_time:
            break
    return np.array(ball_q[b3]), float(db.time), stopped, capped, warning_counts(db)
