"""RobotModel: one robot, both engines, from one description.

A robot is a description (MJCF or URDF) read by both Pinocchio and MuJoCo, plus a TOML file that
names what kickverify needs and the description cannot say: the independent coordinates and how
coupled tree joints follow them, joint limits, the actuator groups with their torque-speed
envelope and reflected rotor inertia, the kicking leg and its frames, the stance pose.

Coordinates. ``q_tree`` are the 1-DoF tree joints of the description (Pinocchio order); ``q``
(``joint_names``) are the independent coordinates. Couplings are linear and constant:
``q_tree = coupling @ q``. For a robot without coupled joints ``coupling`` is the identity. All
dynamics in independent coordinates follow by projection: ``M = Cᵀ M_tree C``, ``b = Cᵀ b_tree``.

Actuators act on one tree joint each (as a MuJoCo motor does); their speed in independent
coordinates is ``actuation @ dq`` and the joint torques they produce are ``actuation.T @ tau_act``.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MOVING_REFERENCE = "LOCAL_WORLD_ALIGNED"

_LOCK = threading.RLock()  # guards the lazily built per-instance objects below (one lock: they are built rarely)


def _per_thread(cache: dict, make):
    """The object ``make()`` built for the calling thread: Pinocchio ``Data`` is scratch space that
    every algorithm writes, so two threads sharing one model each get their own."""
    key = threading.get_ident()
    obj = cache.get(key)
    if obj is None:
        with _LOCK:
            obj = cache.setdefault(key, make())
    return obj


def joint_chain(model, frame: str) -> list[str]:
    """Names of the Pinocchio joints from the root to the joint carrying ``frame``, in that order."""
    j = model.frames[model.getFrameId(frame)].parentJoint
    chain = []
    while j > 0:
        chain.append(model.names[j])
        j = model.parents[j]
    return chain[::-1]


def joint_inertia(model, data, q_tree) -> np.ndarray:
    """Pinocchio's joint-space inertia (crba fills the upper triangle), made symmetric."""
    import pinocchio as pin

    M = pin.crba(model, data, q_tree)
    return np.triu(M) + np.triu(M, 1).T


@dataclass(frozen=True)
class Actuator:
    """A group of identical motors geared onto one tree joint.

    Its figures only; how it behaves (the torque-speed envelope, and past the no-load speed) is
    :mod:`kickverify.task.actuator`, the one actuator model every layer uses.
    """

    name: str
    joint: str
    motors: int
    stall_torque_per_motor: float
    no_load_speed: float
    rotor_inertia_per_motor: float
    kp: float
    kd: float
    transmission: tuple[float, ...] = ()  # row of `actuation`, over RobotModel.joint_names

    @property
    def stall_torque(self) -> float:
        return self.motors * self.stall_torque_per_motor

    @property
    def armature(self) -> float:
        """Reflected rotor inertia of the whole group (kg m²)."""
        return self.motors * self.rotor_inertia_per_motor


@dataclass(frozen=True)
class KickLeg:
    """The kicking leg: its independent joints from hip to ankle and the frames the kick uses."""

    joints: tuple[str, ...]
    hip_pitch: str
    knee: str | None
    hip_forward_sign: float
    foot: str
    sole: str
    contact: str
    support: str
    contact_width: float = 0.0  #: m: the striking edge through ``contact`` along the foot's lateral axis
    #: the lateral (side-foot) kick's striking edge: a frame on the foot's outer side, x outward, y
    #: along the edge, z up (None: the robot has no lateral kick; :meth:`RobotModel.lateral_kick`)
    side_contact: str | None = None
    side_contact_width: float = 0.0  #: m: that edge's length along the frame's y axis


@dataclass
class RobotModel:
    name: str
    source: Path
    description: Path
    floating: bool
    pin_model: object
    mj_model: object
    joint_names: list[str]
    tree_joints: list[str]
    coupling: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    actuators: list[Actuator]
    kick: KickLeg
    stance: np.ndarray
    base_body: str
    notes: list[str] = field(default_factory=list)
    mj_spec_builder: object = None  #: () -> a fresh mujoco.MjSpec of the robot as mj_model was built
    self_collisions: object = None  #: kickverify.robot.collisions.SelfCollisions: the pairs MuJoCo does not collide
    balance: dict = field(default_factory=dict)  #: [balance] of the robot TOML (kickverify.sim.balance: the rest derived)
    standing: dict = field(default_factory=dict)  #: [standing] of the robot TOML (loader.STANDING_KEYS: the standing kick's defaults)

    def mj_spec(self):
        """A fresh ``mujoco.MjSpec`` of the robot, built exactly as ``mj_model`` was (resolved
        meshes, free joint, floor, frames as sites; armature is applied after compiling, from the
        actuators), for scenes that add bodies to it."""
        return self.mj_spec_builder()

    def mirrored_kick(self) -> "RobotModel":
        """The same robot kicking with its other leg: every name of the ``[kick]`` table with
        ``right`` and ``left`` swapped (joints, foot, sole, toe, support), the stance and
        everything else unchanged; the robot must be mirror-symmetric in those names. For a kick
        towards the kicking foot's outside (a right foot kicking to the right would have to pass
        in front of or over the support foot): the mirror of the other foot's inward kick.
        ValueError naming the first name that has no mirror."""
        from dataclasses import replace as _replace

        def swap(name):
            if name is None:
                return None
            out = name.replace("right", "\0").replace("left", "right").replace("\0", "left")
            out = out.replace("Right", "\0").replace("Left", "Right").replace("\0", "Left")
            if out == name:
                raise ValueError(f"{self.name}: kick name {name!r} names no side (right/left); the kick cannot be mirrored")
            return out

        k = self.kick
        kick = _replace(k, joints=tuple(swap(j) for j in k.joints), hip_pitch=swap(k.hip_pitch), knee=swap(k.knee),
                        foot=swap(k.foot), sole=swap(k.sole), contact=swap(k.contact), support=swap(k.support),
                        side_contact=swap(k.side_contact))
        missing = [j for j in kick.joints if j not in self.joint_names]
        frames = [f for f in (kick.sole, kick.contact, kick.support, kick.side_contact)
                  if f is not None and not self.pin_model.existFrame(f)]
        if missing or frames:
            raise ValueError(f"{self.name}: the mirrored kick's {(missing + frames)[0]!r} does not exist; the kick "
                             "cannot be mirrored")
        return _replace(self, kick=kick)

    def lateral_kick(self) -> "RobotModel":
        """The same robot and leg striking with the side edge (``[kick] side_contact``) instead of
        the toe: the lateral kick at ±90° (:data:`kickverify.spec.LATERAL_DEG`), which sends the ball
        to the kicking foot's outside with the foot's outer edge. Everything that reads
        ``kick.contact`` (the task's contact geometry, the OCP, the impact model, the replay) then
        uses that edge. Idempotent. SpecError if the robot file names no side edge."""
        from dataclasses import replace as _replace

        from kickverify.errors import SpecError

        k = self.kick
        if k.side_contact is None:
            raise SpecError(f"{self.name} has no side striking edge ([kick] side_contact in its robot file): "
                            "the lateral kick at +-90 deg cannot be made; name a frame on the foot's outer edge")
        if k.contact == k.side_contact:
            return self
        return _replace(self, kick=_replace(k, contact=k.side_contact, contact_width=k.side_contact_width))

    @property
    def strikes_with_side(self) -> bool:
        """True when the striking edge is the side edge (:meth:`lateral_kick`)."""
        return self.kick.side_contact is not None and self.kick.contact == self.kick.side_contact

    # ------------------------------------------------------------------ index maps
    def __post_init__(self):
        import mujoco
        import pinocchio as pin

        pm, mm = self.pin_model, self.mj_model
        self._pin = pin
        self._mujoco = mujoco
        self.pin_q_index = np.array([pm.joints[pm.getJointId(j)].idx_q for j in self.tree_joints])
        self.pin_v_index = np.array([pm.joints[pm.getJointId(j)].idx_v for j in self.tree_joints])
        self.mj_qpos_index = np.array(
            [mm.jnt_qposadr[mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in self.tree_joints])
        self.mj_dof_index = np.array(
            [mm.jnt_dofadr[mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in self.tree_joints])
        self.actuation = np.array([a.transmission for a in self.actuators]).reshape(len(self.actuators), self.nq)
        self._pin_datas = {}  # thread id -> pinocchio Data of pin_model (see _per_thread)

    @property
    def _pin_data(self):
        """Scratch ``pinocchio.Data`` of ``pin_model`` for the calling thread."""
        return _per_thread(self._pin_datas, self.pin_model.createData)

    @property
    def nq(self) -> int:
        """Number of independent joint coordinates (without the floating base)."""
        return len(self.joint_names)

    @property
    def dof(self) -> int:
        return self.nq + (6 if self.floating else 0)

    def index(self, joint: str) -> int:
        return self.joint_names.index(joint)

    def actuator(self, name: str) -> Actuator:
        return next(a for a in self.actuators if a.name == name)

    # ------------------------------------------------------------------ configurations
    def pin_configuration(self, q, base_pos=(0.0, 0.0, 0.0), base_quat_xyzw=(0.0, 0.0, 0.0, 1.0)):
        """Pinocchio configuration for independent coordinates ``q`` and the base pose."""
        out = self._pin.neutral(self.pin_model)
        if self.floating:
            out[:3] = base_pos
            out[3:7] = base_quat_xyzw
        out[self.pin_q_index] = self.coupling @ np.asarray(q, float)
        return out

    def pin_velocity(self, dq, base_twist_local=(0.0,) * 6):
        out = np.zeros(self.pin_model.nv)
        if self.floating:
            out[:6] = base_twist_local
        out[self.pin_v_index] = self.coupling @ np.asarray(dq, float)
        return out

    def mj_qpos(self, q, base_pos=(0.0, 0.0, 0.0), base_quat_wxyz=(1.0, 0.0, 0.0, 0.0)):
        out = np.array(self.mj_model.qpos0, float)
        if self.floating:
            out[:3] = base_pos
            out[3:7] = base_quat_wxyz
        out[self.mj_qpos_index] = self.coupling @ np.asarray(q, float)
        return out

    def mj_qvel(self, dq, base_lin_world=(0.0,) * 3, base_ang_local=(0.0,) * 3):
        out = np.zeros(self.mj_model.nv)
        if self.floating:
            out[:3] = base_lin_world
            out[3:6] = base_ang_local
        out[self.mj_dof_index] = self.coupling @ np.asarray(dq, float)
        return out

    def pin_projection(self) -> np.ndarray:
        """P with v_pin = P [base twist (local); dq] (velocities of independent coordinates)."""
        nb = 6 if self.floating else 0
        out = np.zeros((self.pin_model.nv, nb + self.nq))
        out[:nb, :nb] = np.eye(nb)
        out[self.pin_v_index, nb:] = self.coupling
        return out

    def mj_projection(self, base_rotation=np.eye(3)) -> np.ndarray:
        """P with v_mj = P [base twist (local linear, local angular); dq]. MuJoCo's free joint
        takes the linear velocity in the world frame, hence the rotation."""
        nb = 6 if self.floating else 0
        out = np.zeros((self.mj_model.nv, nb + self.nq))
        if self.floating:
            out[:3, :3] = base_rotation
            out[3:6, 3:6] = np.eye(3)
        out[self.mj_dof_index, nb:] = self.coupling
        return out

    def clip(self, q):
        return np.clip(q, self.lower, self.upper)

    # ------------------------------------------------------------------ derived figures
    def total_mass(self) -> float:
        return float(sum(inertia.mass for inertia in self.pin_model.inertias))

    def stance_base_position(self) -> np.ndarray:
        """Base position that puts the lower sole of the stance pose on the floor (z = 0)."""
        pin = self._pin
        q = self.pin_configuration(self.stance)
        pin.framesForwardKinematics(self.pin_model, self._pin_data, q)
        soles = [self._pin_data.oMf[self.pin_model.getFrameId(f)].translation for f in (self.kick.sole, self.kick.support)]
        base = np.zeros(3)
        base[2] = -min(s[2] for s in soles)
        return base

    def stance_configuration(self) -> np.ndarray:
        return self.pin_configuration(self.stance, self.stance_base_position() if self.floating else (0, 0, 0))

    def leg_inertia_about_hip(self, q=None, include_rotor=False) -> float:
        """Inertia of the kicking leg about the hip pitch axis for a rotation of the hip pitch
        coordinate alone (the other joints held), trunk fixed: e_hipᵀ M e_hip."""
        q = self.stance if q is None else np.asarray(q, float)
        return self.leg_model().inertia_about_hip(q[[self.index(j) for j in self.kick.joints]], include_rotor)

    def frame_position(self, frame: str, q_pin) -> np.ndarray:
        pin = self._pin
        pin.framesForwardKinematics(self.pin_model, self._pin_data, q_pin)
        return np.array(self._pin_data.oMf[self.pin_model.getFrameId(frame)].translation)

    def centre_of_mass(self, q_pin) -> np.ndarray:
        return np.array(self._pin.centerOfMass(self.pin_model, self._pin_data, q_pin))

    def height(self) -> float:
        """Top of the highest collision geometry with straight legs, soles on the floor."""
        mujoco = self._mujoco
        m = self.mj_model
        d = mujoco.MjData(m)
        d.qpos[:] = self.mj_qpos(np.zeros(self.nq))
        mujoco.mj_kinematics(m, d)
        sole_z = min(d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s)][2]
                     for s in (self.kick.sole, self.kick.support)) if self._has_sites() else None
        collision = [g for g in range(m.ngeom)  # visual geoms (no contacts) are not the robot's extent
                     if m.geom_bodyid[g] > 0 and (m.geom_contype[g] or m.geom_conaffinity[g])]
        top = max(d.geom_xpos[g][2] + m.geom_rbound[g] for g in collision)
        if sole_z is None:
            sole_z = min(d.geom_xpos[g][2] - m.geom_rbound[g] for g in collision)
        return float(top - sole_z)

    def _has_sites(self) -> bool:
        mujoco = self._mujoco
        return all(mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, s) >= 0
                   for s in (self.kick.sole, self.kick.support))

    def joint_torque_limits(self) -> np.ndarray:
        """Largest torque each independent joint can get at rest with the other joints' torques
        free: Σ over actuators of |transmission| × stall torque (virtual work)."""
        out = np.zeros(self.nq)
        for a in self.actuators:
            out += np.abs(np.array(a.transmission)) * a.stall_torque
        return out

    def summary(self) -> dict:
        """Everything `kickverify robot show` prints, as plain data."""
        q_pin = self.stance_configuration()
        torque = self.joint_torque_limits()
        joints = [dict(name=n, lower=float(self.lower[i]), upper=float(self.upper[i]),
                       velocity_limit=float(self.velocity_limit[i]), torque_limit=float(torque[i]),
                       stance=float(self.stance[i]))
                  for i, n in enumerate(self.joint_names)]
        actuators = [dict(name=a.name, joint=a.joint,
                          drives={n: c for n, c in zip(self.joint_names, a.transmission) if c != 0},
                          motors=a.motors, stall_torque_nm=a.stall_torque, no_load_speed_rad_s=a.no_load_speed,
                          rotor_inertia_kgm2=a.armature, kp=a.kp, kd=a.kd)
                     for a in self.actuators]
        return dict(
            name=self.name,
            description=str(self.description),
            dof=self.dof,
            floating_base=self.floating,
            joints=joints,
            actuators=actuators,
            total_mass_kg=self.total_mass(),
            height_m=self.height(),
            com_stance_m=self.centre_of_mass(q_pin).tolist(),
            kick_leg=dict(joints=list(self.kick.joints), hip_pitch=self.kick.hip_pitch, knee=self.kick.knee,
                          contact=self.kick.contact, support=self.kick.support),
            leg_inertia_hip_kgm2=self.leg_inertia_about_hip(),
            leg_inertia_hip_with_rotors_kgm2=self.leg_inertia_about_hip(include_rotor=True),
            notes=list(self.notes),
            excluded_collision_pairs=[list(p) for p in getattr(self.self_collisions, "excluded", ())],
        )


@dataclass
class LegModel:
    """The kicking leg alone with the trunk and everything else fixed at the stance pose: a
    fixed-base Pinocchio model (the analytic kick's and the OCP's assumption).

    ``coupling`` maps the leg's independent coordinates ``joint_names`` to this model's tree
    joints (in this model's order): q_tree = coupling @ q.
    """

    pin_model: object
    joint_names: list[str]
    coupling: np.ndarray
    q_stance: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    actuators: list
    actuation: np.ndarray  # actuator speed = actuation @ dq (leg coordinates)
    contact: str
    sole: str
    hip_pitch: str
    knee: str | None
    hip_forward_sign: float

    def __post_init__(self):
        self._datas = {}  # thread id -> pinocchio Data of pin_model (see _per_thread)
        self.contact_id = self.pin_model.getFrameId(self.contact)
        self.sole_id = self.pin_model.getFrameId(self.sole)

    @property
    def data(self):
        """Scratch ``pinocchio.Data`` of ``pin_model`` for the calling thread."""
        return _per_thread(self._datas, self.pin_model.createData)

    @property
    def nq(self) -> int:
        return len(self.joint_names)

    def index(self, joint: str) -> int:
        return self.joint_names.index(joint)

    def tree_q(self, q):
        return self.coupling @ np.asarray(q, float)

    @property
    def hip_joint_id(self) -> int:
        """Pinocchio joint id of the first tree joint the hip pitch coordinate moves (its axis is
        the hip pitch axis); the reduced model's revolute joints are 1..nq in q order."""
        col = self.coupling[:, self.index(self.hip_pitch)]
        return int(np.flatnonzero(col)[0]) + 1

    def mass_matrix(self, q, include_rotor=True) -> np.ndarray:
        """Joint-space inertia in the leg's coordinates, Cᵀ M_tree C (trunk fixed).

        Pinocchio's CRBA puts the reflected rotor inertia (``armature``) on the diagonal of
        M_tree; ``include_rotor=False`` takes it off again (M_links = M_tree − diag(armature))
        instead of changing the model, which other callers may be using at the same time."""
        M = joint_inertia(self.pin_model, self.data, self.tree_q(q))
        if not include_rotor:
            M = M - np.diag(np.asarray(self.pin_model.armature, float))
        return self.coupling.T @ M @ self.coupling

    def inertia_about_hip(self, q, include_rotor=True) -> float:
        """e_hipᵀ M e_hip: the leg's inertia about the hip pitch axis for the hip pitch coordinate
        alone, the other joints held."""
        i = self.index(self.hip_pitch)
        return float(self.mass_matrix(q, include_rotor)[i, i])


def _leg_model(self: RobotModel) -> LegModel:
    cached = getattr(self, "_leg_model_cache", None)
    if cached is not None:
        return cached
    with _LOCK:  # built once per RobotModel even when threads ask at the same time
        cached = getattr(self, "_leg_model_cache", None)
        if cached is None:
            cached = self._leg_model_cache = _build_leg_model(self)
    return cached


def _build_leg_model(self: RobotModel) -> LegModel:
    import pinocchio as pin

    leg_cols = [self.index(j) for j in self.kick.joints]
    moved = np.any(self.coupling[:, leg_cols] != 0, axis=1)
    for r, name in enumerate(self.tree_joints):
        if moved[r] and np.any(np.delete(self.coupling[r], leg_cols) != 0):
            raise ValueError(f"tree joint {name} couples the kicking leg with other joints")
    keep = [self.tree_joints[r] for r in range(len(self.tree_joints)) if moved[r]]
    pm = self.pin_model
    lock = [pm.getJointId(n) for n in self.tree_joints if n not in keep]
    if self.floating:
        lock = [1] + lock
    q_ref = self.stance_configuration()
    reduced = pin.buildReducedModel(pm, lock, q_ref)
    order = [reduced.names[j] for j in range(1, reduced.njoints)]
    rows = [self.tree_joints.index(n) for n in order]
    C = self.coupling[np.ix_(rows, leg_cols)]
    for a in self.actuators:
        if a.joint in order:
            reduced.armature[reduced.joints[reduced.getJointId(a.joint)].idx_v] = a.armature
    acts = [a for a in self.actuators if a.joint in order]
    A = np.array([[a.transmission[c] for c in leg_cols] for a in acts])
    leg = LegModel(pin_model=reduced, joint_names=list(self.kick.joints), coupling=C,
                   q_stance=self.stance[leg_cols].copy(), lower=self.lower[leg_cols].copy(),
                   upper=self.upper[leg_cols].copy(), velocity_limit=self.velocity_limit[leg_cols].copy(),
                   actuators=acts, actuation=A, contact=self.kick.contact, sole=self.kick.sole,
                   hip_pitch=self.kick.hip_pitch, knee=self.kick.knee, hip_forward_sign=self.kick.hip_forward_sign)
    return leg


RobotModel.leg_model = _leg_model
