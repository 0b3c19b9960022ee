"""KickSpec: what the user chooses about a kick.

Values left at ``None`` take the robot's defaults (see ``kickverify.analytic.defaults``). A spec
file is TOML with a ``[kick]`` table whose keys are the field names below; command-line flags
override the file, which overrides the robot's defaults.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

from kickverify.errors import SpecError
from kickverify.io import read_toml



DIRECTION_MAX_DEG = 45.0
"""deg; the largest kick direction either side of straight ahead (the OP2X's hip yaw reaches 45.8 deg)."""
LATERAL_DEG = 90.0
"""deg; the lateral (side-foot) kick: the ball sent at ±90° with the outer edge of the foot on that
side (``[kick] side_contact``, :meth:`kickverify.robot.model.RobotModel.lateral_kick`)."""


def is_lateral(direction_deg: float) -> bool:
    """True for the lateral kick's direction, ±LATERAL_DEG."""
    return abs(abs(float(direction_deg)) - LATERAL_DEG) < 1e-9


RATE_MIN_HZ = 100.0
"""Hz; below this the 1 kHz replay would interpolate a kick from too few samples."""
RATE_MAX_HZ = 10000.0
"""Hz; above this a trajectory file gets large (10 kHz: 8,500 samples per second of kick) for no gain."""


@dataclass(frozen=True)
class KickSpec:
    ball_radius: float = 0.11        #: r_b, m (FIFA size 5)
    ball_mass: float = 0.43          #: kg (FIFA size 5: 410-450 g)
    ball_distance: float = 0.20      #: x_b, m: horizontal, from the toe's contact point to the ball centre (lateral kick: from the side edge's, outward)
    ball_lateral: float = 0.0        #: m: ball centre to the left (+) of the contact point (seen from the edge)
    hip_height: float | None = None  #: z_h, m: None = the robot's hip pitch axis height in the stance
    theta_ext: float | None = None   #: θ_ext, rad (eq 6); None and t_ext None: 0.1 rad
    t_ext: float | None = None       #: t_ext, s (eq 6), instead of θ_ext
    omega_kick: float | None = None  #: ω_k, rad/s: None = chosen on the envelope (defaults.py)
    torque_hip: float | None = None  #: τ_h, N m: None = chosen on the envelope (defaults.py)
    inertia_leg: float | None = None  #: I_l, kg m²: None = full model at the impact pose
    on_the_way: str = "reduce-acceleration"  #: prepare option if θ_pre ≥ 0 (§II-B)
    knee_flex: float = 0.0           #: knee flexion of the backswing modifier, rad (0: off)
    envelope_fraction: float = 0.85  #: ω_k = fraction × no-load speed when omega_kick is None (lowered, and said, if a phase leaves a joint range)
    target_speed: float | None = None  #: m/s, foot speed the min-time OCP must reach
    restitution: float = 0.8         #: foot-ball coefficient of restitution (ball-speed figure)
    rate_hz: float = 1000.0          #: sample rate of the trajectory
    kick_direction_deg: float = 0.0  #: where the ball is sent, deg from the robot's forward axis, positive to the left

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "on_the_way":
                continue
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SpecError(f"{f.name} = {value!r} is not a number; give a number in SI units")
            if not math.isfinite(value):
                raise SpecError(f"{f.name} = {value} is not finite; give a finite number")
        for name in ("ball_radius", "ball_mass", "rate_hz"):
            if getattr(self, name) <= 0:
                raise SpecError(f"{name} = {getattr(self, name):g} must be positive")
        for name in ("omega_kick", "torque_hip", "inertia_leg", "hip_height", "target_speed"):
            v = getattr(self, name)
            if v is not None and v <= 0:
                raise SpecError(f"{name} = {v:g} must be positive (or left out for the robot's default)")
        if self.ball_distance <= self.ball_radius:
            raise SpecError(f"ball_distance = {self.ball_distance:g} m must exceed ball_radius = {self.ball_radius:g} m: "
                            "the ball would overlap the foot or lie behind it; place it ahead of the toe")
        if not RATE_MIN_HZ <= self.rate_hz <= RATE_MAX_HZ:
            raise SpecError(f"rate_hz = {self.rate_hz:g} Hz is outside {RATE_MIN_HZ:g}-{RATE_MAX_HZ:g} Hz; "
                            "give a sample rate in that range (1000 is the default)")
        if not 0.0 < self.envelope_fraction < 1.0:
            raise SpecError(f"envelope_fraction = {self.envelope_fraction:g} must lie strictly between 0 and 1")
        if not 0.0 <= self.restitution <= 1.0:
            raise SpecError(f"restitution = {self.restitution:g} must lie in [0, 1]")
        if not (-DIRECTION_MAX_DEG <= self.kick_direction_deg <= DIRECTION_MAX_DEG or self.lateral):
            raise SpecError(f"kick_direction_deg = {self.kick_direction_deg:g} is outside -{DIRECTION_MAX_DEG:g} to "
                            f"{DIRECTION_MAX_DEG:g} deg; give a direction in that range, or +-{LATERAL_DEG:g} for the "
                            "lateral side-foot kick")
        if self.theta_ext is not None and self.t_ext is not None:
            raise SpecError("both theta_ext and t_ext are set; give the continue phase by angle or by time")

    @property
    def lateral(self) -> bool:
        """True for the lateral side-foot kick (kick_direction_deg = ±LATERAL_DEG): the ball lies
        ``ball_distance`` beside the foot's outer edge and is struck by it (Scenario)."""
        return is_lateral(self.kick_direction_deg)

    def with_overrides(self, **values) -> "KickSpec":
        return replace(self, **{k: v for k, v in values.items() if v is not None})

    def to_dict(self) -> dict:
        return asdict(self)


def load_spec(path: str | Path | None) -> KickSpec:
    """Read a spec TOML (``[kick]`` table); ``None`` gives the defaults."""
    if path is None:
        return KickSpec()
    path = Path(path)
    data = read_toml(path, SpecError, "spec")
    table = data.get("kick", data)
    known = {f.name for f in fields(KickSpec)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise SpecError(f"{path}: unknown spec key {unknown[0]!r}; known keys: {', '.join(sorted(known))}")
    return KickSpec(**table)
