"""The ball and the turf in MuJoCo: MJCF fragments, the turf's rolling resistance, measurements.

Parameters, physics and closed forms: :mod:`kickverify.task.ball` (its docstring explains the
contact model and why rolling resistance is applied here as an external torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from kickverify.errors import SpecError
from kickverify.task.ball import GRAVITY, BallParams, _positive

TORSIONAL_FRICTION = 0.005
"""m; unused with condim 3, kept at MuJoCo's default so a condim change stays sensible."""


# -------------------------------------------------------------------- MJCF / MjSpec
def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _geom_attributes(params: BallParams) -> dict[str, str]:
    return {
        "type": "sphere",
        "size": repr(float(params.radius)),
        "condim": "3",
        "priority": "1",
        "friction": _fmt((params.mu_slide, TORSIONAL_FRICTION, 1e-4)),
        "solref": _fmt(params.solref),
        "solimp": _fmt(params.solimp),
    }


def _check_pos(pos) -> tuple[float, float, float]:
    try:
        p = tuple(float(v) for v in pos)
    except (TypeError, ValueError):
        raise SpecError(f"ball position {pos!r}: give three numbers (x, y, z) in m") from None
    if len(p) != 3 or not all(math.isfinite(v) for v in p):
        raise SpecError(f"ball position {pos!r}: give three finite numbers (x, y, z) in m")
    return p


def ball_body_xml(params: BallParams, pos=(0.0, 0.0, 0.11), name: str = "ball") -> str:
    """The ball as an MJCF ``<body>`` for ``<worldbody>``: free joint, explicit hollow inertia,
    one sphere geom (also named ``name``) carrying the contact parameters, priority 1."""
    x, y, z = _check_pos(pos)
    inertia = params.inertia
    attrs = " ".join(f'{k}="{v}"' for k, v in _geom_attributes(params).items())
    return (
        f'<body name="{name}" pos="{x!r} {y!r} {z!r}">\n'
        f'  <freejoint name="{name}_free"/>\n'
        f'  <inertial pos="0 0 0" mass="{params.mass!r}" '
        f'diaginertia="{inertia!r} {inertia!r} {inertia!r}"/>\n'
        f'  <geom name="{name}" {attrs} rgba="1 1 1 1"/>\n'
        f"</body>"
    )


def floor_geom_xml(params: BallParams, name: str = "floor", half_size: float = 10.0) -> str:
    """A turf plane at z = 0 with the ball's contact parameters.

    Ball contacts take the ball's parameters anyway (priority); these only set what the floor
    gives other geoms that touch it without a priority of their own.
    """
    _positive("floor half_size", half_size, "m")
    attrs = _geom_attributes(params)
    return (
        f'<geom name="{name}" type="plane" size="{half_size!r} {half_size!r} 0.1" condim="3" '
        f'friction="{attrs["friction"]}" solref="{attrs["solref"]}" '
        f'solimp="{attrs["solimp"]}" rgba="0.2 0.5 0.2 1"/>'
    )


def add_ball(spec: mujoco.MjSpec, params: BallParams, pos=(0.0, 0.0, 0.11),
             name: str = "ball") -> str:
    """Add the ball to ``spec``'s world body (same content as :func:`ball_body_xml`).

    Returns the body name (its sphere geom has the same name, its free joint ``name + "_free"``).
    """
    p = _check_pos(pos)
    if spec.body(name) is not None:
        raise SpecError(f"the scene already has a body named {name!r}: pass another ball name")
    body = spec.worldbody.add_body(name=name, pos=list(p))
    body.add_freejoint(name=f"{name}_free")
    body.mass = params.mass
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = [params.inertia] * 3
    body.explicitinertial = True
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[params.radius, 0.0, 0.0],
        condim=3,
        priority=1,
        friction=[params.mu_slide, TORSIONAL_FRICTION, 1e-4],
        solref=list(params.solref),
        solimp=list(params.solimp),
        rgba=[1.0, 1.0, 1.0, 1.0],
    )
    return name


def ball_scene_xml(params: BallParams, timestep: float = 0.001, pos=None,
                   cone: str = "elliptic", integrator: str = "implicitfast") -> str:
    """A standalone scene: turf floor named ``floor`` and the ball named ``ball``.

    ``pos`` defaults to the ball resting on the floor. Cone and integrator as the replay uses them.
    """
    _positive("timestep", timestep, "s")
    if cone not in ("elliptic", "pyramidal"):
        raise SpecError(f"cone {cone!r}: use 'elliptic' or 'pyramidal'")
    if pos is None:
        pos = (0.0, 0.0, params.radius)
    return (
        '<mujoco model="ball_on_turf">\n'
        f'  <option timestep="{timestep!r}" cone="{cone}" integrator="{integrator}"/>\n'
        "  <worldbody>\n"
        f"    {floor_geom_xml(params)}\n"
        f"{_indent(ball_body_xml(params, pos), 4)}\n"
        "  </worldbody>\n"
        "</mujoco>\n"
    )


def _indent(text: str, n: int) -> str:
    return "\n".join(" " * n + line for line in text.splitlines())


# -------------------------------------------------------------------- turf resistance
class TurfResistance:
    """Rolling resistance of the turf, tau = mu_r N, applied through ``data.xfrc_applied``.

    Call :meth:`apply` before every ``mj_step`` (it overwrites the ball's row of
    ``xfrc_applied``: nothing else may use that row). N is the normal force of each ball-floor
    contact from the last step (zero in the air, so a flying ball feels none); the torque opposes
    the ball's angular velocity about the floor's tangent axes, and fades linearly below
    ``omega_eps`` so the ball comes to rest without chattering.
    """

    def __init__(self, model: mujoco.MjModel, params: BallParams, ball: str = "ball",
                 floor_geoms=("floor",), omega_eps: float = 0.05) -> None:
        ball_body = model.body(ball) if _has(model, mujoco.mjtObj.mjOBJ_BODY, ball) else None
        if ball_body is None:
            raise SpecError(f"the model has no body named {ball!r}: add the ball with add_ball")
        self._body = ball_body.id
        self._ball_geoms = {g for g in range(model.ngeom) if model.geom_bodyid[g] == self._body}
        floor_ids = set()
        for floor in floor_geoms:
            if not _has(model, mujoco.mjtObj.mjOBJ_GEOM, floor):
                raise SpecError(f"the model has no geom named {floor!r}: name the floor geom(s)")
            floor_ids.add(model.geom(floor).id)
        self._floor_geoms = floor_ids
        self._mu_r = params.rolling_resistance_length
        _positive("omega_eps", omega_eps, "rad/s")
        self._omega_eps = omega_eps
        self._model = model
        self._force = np.zeros(6)
        self._velocity = np.zeros(6)

    def torque(self, data: mujoco.MjData) -> np.ndarray:
        """The resistance torque (world frame, N m) for the current contacts and velocity."""
        tau = np.zeros(3)
        mujoco.mj_objectVelocity(self._model, data, mujoco.mjtObj.mjOBJ_BODY, self._body,
                                 self._velocity, 0)
        omega = self._velocity[:3]
        for i in range(data.ncon):
            contact = data.contact[i]
            g1, g2 = contact.geom1, contact.geom2
            if not ((g1 in self._ball_geoms and g2 in self._floor_geoms)
                    or (g2 in self._ball_geoms and g1 in self._floor_geoms)):
                continue
            if contact.efc_address < 0:
                continue
            mujoco.mj_contactForce(self._model, data, i, self._force)
            normal_force = self._force[0]
            if normal_force <= 0.0:
                continue
            n = np.asarray(contact.frame[:3])
            omega_t = omega - np.dot(omega, n) * n
            speed = float(np.linalg.norm(omega_t))
            tau -= self._mu_r * normal_force * omega_t / max(speed, self._omega_eps)
        return tau

    def apply(self, data: mujoco.MjData) -> None:
        """Write the resistance torque into the ball's row of ``data.xfrc_applied``."""
        data.xfrc_applied[self._body, :3] = 0.0
        data.xfrc_applied[self._body, 3:] = self.torque(data)


def _has(model: mujoco.MjModel, objtype, name: str) -> bool:
    return mujoco.mj_name2id(model, objtype, name) >= 0


def warning_counts(data: mujoco.MjData) -> dict[str, int]:
    """Non-zero MuJoCo warning counters of ``data``, by warning name."""
    out = {}
    for i in range(int(mujoco.mjtWarning.mjNWARNING)):
        number = int(data.warning[i].number)
        if number:
            out[mujoco.mjtWarning(i).name] = number
    return out


# -------------------------------------------------------------------- measurements in MuJoCo
@dataclass(frozen=True)
class RestitutionMeasurement:
    """A drop onto the floor, measured in MuJoCo."""

    drop_height: float
    """m, ball bottom above the floor at release."""
    timestep: float
    """s."""
    speed_in: float
    """m/s, downward speed on the last step before the contact."""
    speed_out: float
    """m/s, upward speed on the first step after it."""
    rebound_height: float
    """m, apex of the ball bottom after the bounce."""
    contact_steps: int
    """Steps with an active ball-floor contact."""
    warnings: dict
    """Non-zero MuJoCo warning counters."""

    @property
    def cor_velocity(self) -> float:
        return self.speed_out / self.speed_in

    @property
    def cor_height(self) -> float:
        return math.sqrt(self.rebound_height / self.drop_height)


def _ball_floor_force(model, data, ball_geom: int, floor_geom: int) -> float:
    force = np.zeros(6)
    total = 0.0
    for i in range(data.ncon):
        c = data.contact[i]
        if {c.geom1, c.geom2} == {ball_geom, floor_geom} and c.efc_address >= 0:
            mujoco.mj_contactForce(model, data, i, force)
            total += force[0]
    return total


def measure_restitution(params: BallParams, drop_height: float = 1.0, timestep: float = 0.001,
                        cone: str = "elliptic") -> RestitutionMeasurement:
    """Drop the ball from ``drop_height`` (its bottom above the floor) and measure the bounce.

    COR two ways: speed after / speed before the contact, and sqrt(rebound / drop height).
    """
    _positive("drop_height", drop_height, "m")
    xml = ball_scene_xml(params, timestep, pos=(0.0, 0.0, params.radius + drop_height), cone=cone)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    ball, floor = model.geom("ball").id, model.geom("floor").id
    fall_time = math.sqrt(2.0 * drop_height / GRAVITY)
    max_steps = int(math.ceil((3.0 * fall_time + 10.0 * params.contact_duration) / timestep))
    speed_in = speed_out = None
    contact_steps = 0
    apex = -math.inf
    previous_vz = 0.0
    for _ in range(max_steps):
        mujoco.mj_step(model, data)
        pushing = _ball_floor_force(model, data, ball, floor) > 0.0
        vz = float(data.qvel[2])
        if speed_in is None:
            if pushing:
                speed_in = -previous_vz
                contact_steps = 1
        elif speed_out is None:
            if pushing:
                contact_steps += 1
            else:
                speed_out = vz
        else:
            apex = max(apex, float(data.qpos[2]) - params.radius)
            if vz < 0.0:
                break
        previous_vz = vz
    if speed_in is None or speed_out is None or apex == -math.inf:
        raise RuntimeError("measure_restitution: no complete bounce simulated (bug)")
    return RestitutionMeasurement(drop_height, timestep, speed_in, speed_out, apex,
                                  contact_steps, warning_counts(data))


@dataclass(frozen=True)
class RollMeasurement:
    """A ground launch without spin, measured in MuJoCo."""

    v0: float
    timestep: float
    roll_speed: float
    """m/s, speed at which the ball rolls on: when the slip s = v - w r first falls below 1 % of
    v0, v - kappa s / (1 + kappa) (same angular momentum about the contact point, no slip)."""
    slide_time: float
    """s, time of that event after launch."""
    stop_time: float
    """s, time until the speed falls below ``stop_speed``."""
    distance: float
    """m, centre travel from launch to stop."""
    max_hop: float
    """m, largest height of the ball bottom above its resting height (contact chatter)."""
    warnings: dict


def measure_roll(params: BallParams, v0: float = 3.0, timestep: float = 0.001,
                 cone: str = "elliptic", resistance: bool = True, stop_speed: float = 1e-3,
                 max_time: float = 30.0) -> RollMeasurement:
    """Launch the resting ball along +x at ``v0`` without spin; simulate until it stops.

    ``resistance=False`` leaves out :class:`TurfResistance` (the ball then never stops; the run
    ends at ``max_time``), which isolates the slide stage.
    """
    _positive("v0", v0, "m/s")
    model = mujoco.MjModel.from_xml_string(ball_scene_xml(params, timestep, cone=cone))
    data = mujoco.MjData(model)
    turf = TurfResistance(model, params)
    settle_steps = int(round(0.3 / timestep))
    for _ in range(settle_steps):
        turf.apply(data)
        mujoco.mj_step(model, data)
    rest_height = float(data.qpos[2])
    data.qvel[:] = 0.0
    data.qvel[0] = v0
    x0 = float(data.qpos[0])
    ball = model.body("ball").id
    velocity = np.zeros(6)
    roll_speed = slide_time = None
    max_hop = 0.0
    steps = 0
    max_steps = int(round(max_time / timestep))
    while steps < max_steps:
        if resistance:
            turf.apply(data)
        else:
            data.xfrc_applied[:] = 0.0
        mujoco.mj_step(model, data)
        steps += 1
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, ball, velocity, 0)
        vx, omega_y = float(velocity[3]), float(velocity[1])  # world frame: (rot, lin)
        max_hop = max(max_hop, float(data.qpos[2]) - rest_height)
        if roll_speed is None:
            slip = vx - params.radius * omega_y
            if slip < 0.01 * v0:
                # the speed the ball keeps once the slip is gone, at the same angular momentum
                # about the contact point: v - kappa slip / (1 + kappa)
                roll_speed = vx - params.kappa * slip / (1.0 + params.kappa)
                slide_time = steps * timestep
        elif resistance and vx < stop_speed:
            break
    if roll_speed is None:
        raise RuntimeError("measure_roll: the ball never started rolling (bug)")
    return RollMeasurement(v0, timestep, roll_speed, slide_time, steps * timestep,
                           float(data.qpos[0]) - x0, max_hop, warning_counts(data))
