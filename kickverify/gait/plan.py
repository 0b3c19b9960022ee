"""The walking pattern: footsteps, ZMP reference, centre of mass, feet, joint references.

Timing, in the NimbRo convention (DESIGN.md: the gait phase advances by π·f_g per second and
one step is π, so the gait frequency f_g is in steps per second; nominal 2.4). Step i lasts
T_i = 1/f_i, from t_i to t_{i+1}; one leg swings while the other supports. Around every support
exchange there is a double-support window of ``double_support``·T_nominal, during which the
ZMP reference moves linearly from the old support foot to the new one; the swing foot is in the
air only between those windows. A kick step (``kind="kick"``) lasts t_k (eq. 9: f_g = 1/t_k)
and its kicking foot must leave the floor when the kick starts, so the exchange window before it
lies wholly in the step before, and the one after it in the step after. The steps around it
keep the nominal frequency.

Feet. A walking swing foot moves from its old foothold to the new one along x and y with a
minimum-jerk profile over its time in the air and rises by ``step_height`` with the profile
16 s²(1−s)² (zero slope at lift-off and touch-down). In the kick step the kicking foot follows the
kick's own foot path: the sole offsets of the KickTrajectory relative to its stance (forward
kinematics with the trunk fixed, as the trajectory was planned: for the paper's kick these are
the eq. (10) offsets x_o, z_o of θ_l(t), with the knee modifier inside the joint motion), added
to the foothold, plus the single-support clearance ``LIFT_M`` raised and lowered over the first
and last ``KICK_LIFT_S`` of the step (§II-E: "the sagittal foot offsets are then applied to the
gait's swing foot").

ZMP and centre of mass. The ZMP reference sits at each support sole frame moved ``zmp_inset``
towards the other foot (less sway) in walking steps, at the sole frame itself during a kick
(single support for t_k: all the margin). The CoM follows from Kajita's preview control
(:mod:`kickverify.gait.lipm`) at the robot's stance CoM height.

Joint references. The trunk is upright at the stance height; its horizontal position is iterated
until the whole-body CoM (Pinocchio, every link) is at the planned CoM, and each leg's joints come
from whole-leg IK (:mod:`kickverify.gait.ik`) of its sole target. Arms and head hold the stance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from kickverify.errors import SpecError
from kickverify.gait.ik import LegIK
from kickverify.gait.lipm import PreviewController
from kickverify.task.stance import LIFT_M, sole_rectangle

KICK_LIFT_S = 0.04
"""s; the kicking foot's clearance is raised (lowered) over this time at the kick step's start (end)."""
COM_ITERATIONS = 3
IK_MAX_MISS_M = 0.01
"""m; a foot target beyond the leg's reach by less than this is met as closely as the leg can (the
plan records the largest miss in ``extra['ik_max_miss_m']``); farther is an error."""


@dataclass(frozen=True)
class GaitParams:
    """The gait's settings (SI units)."""

    frequency: float = 2.4        #: f_g, steps per second (NimbRo: nominal 2.4, max 3.0)
    step_height: float = 0.03     #: m, swing foot clearance
    double_support: float = 0.2   #: fraction of a nominal step with both feet down
    zmp_inset: float = 0.03       #: m, ZMP reference inside the sole frame, towards the other foot
    period: float = 0.005         #: s, sample period of the plan
    preview_time: float = 1.6     #: s, preview horizon
    start_s: float = 0.6          #: s, double support before the first step
    stop_s: float = 1.0           #: s, double support after the last step

    def check(self) -> "GaitParams":
        for name, lo, hi in (("frequency", 0.2, 5.0), ("step_height", 0.0, 0.2), ("double_support", 0.0, 0.8),
                             ("zmp_inset", 0.0, 0.2), ("period", 1e-4, 0.05), ("preview_time", 0.2, 5.0),
                             ("start_s", 0.0, 10.0), ("stop_s", 0.0, 10.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise SpecError(f"gait {name} = {v!r} is outside [{lo:g}, {hi:g}]")
        return self


@dataclass(frozen=True)
class Step:
    swing: int               #: 0 = the kicking leg's side (robot.kick.sole), 1 = the support side
    t_start: float           #: s
    t_end: float             #: s
    start: np.ndarray        #: (2,) swing foothold before the step, m
    target: np.ndarray       #: (2,) swing foothold after the step, m
    kind: str = "walk"       #: "walk" or "kick"

    @property
    def frequency(self) -> float:
        """f_g of this step, steps per second."""
        return 1.0 / (self.t_end - self.t_start)


@dataclass
class WalkPlan:
    """A planned walk, sampled every ``period`` s from t = 0."""

    robot: object
    params: GaitParams
    steps: list[Step]
    t: np.ndarray            #: (M,)
    zmp_ref: np.ndarray      #: (M, 2)
    zmp: np.ndarray          #: (M, 2) ZMP of the planned CoM (cart-table)
    com: np.ndarray          #: (M, 3, 2) CoM position, velocity, acceleration per axis (x, y)
    com_height: float
    feet: np.ndarray         #: (M, 2, 3) sole positions (kicking side, support side)
    contact: np.ndarray      #: (M, 2) bool: the foot is on the floor
    base: np.ndarray         #: (M, 3) trunk position
    q: np.ndarray            #: (M, nq) joint references
    v: np.ndarray            #: (M, nq)
    support_share: np.ndarray  #: (M,) share of the weight on the support side (1 = all)
    soles: tuple
    kick: object = None      #: the KickTrajectory played in the kick step
    kick_step: int | None = None
    waveform: object = None  #: WaveformParams of a waveform kick step
    extra: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def step_frequencies(self) -> list[float]:
        return [s.frequency for s in self.steps]

    def kick_start(self) -> float:
        """s, plan time at which the kick step starts (the kick trajectory's t = 0)."""
        return self.steps[self.kick_step].t_start if self.kick_step is not None else math.nan

    def kick_window(self) -> tuple[float, float] | None:
        """(start, end) of the kick step in plan time, None without a kick."""
        if self.kick_step is None:
            return None
        s = self.steps[self.kick_step]
        return s.t_start, s.t_end

    @property
    def period(self) -> float:
        return self.params.period

    def support_polygon_margin(self) -> np.ndarray:
        """(M,) m: signed distance of the planned ZMP inside the support polygon (the convex
        hull of the soles on the floor; sole rectangles of ``extra['sole_half']``)."""
        hx, hy = self.extra["sole_half"]
        cx = self.extra["sole_centre"]
        out = np.empty(len(self.t))
        for k in range(len(self.t)):
            pts = []
            for f in range(2):
                if self.contact[k, f]:
                    c = self.feet[k, f, :2] + cx[f]
                    pts += [c + (sx * hx, sy * hy) for sx in (-1, 1) for sy in (-1, 1)]
            out[k] = _inside_convex(np.array(pts), self.zmp[k]) if pts else -math.inf
        return out


def _inside_convex(points: np.ndarray, p: np.ndarray) -> float:
    """Signed distance of p inside the convex hull of ``points`` (2-D, > 0 inside)."""
    hull = _hull(points)
    n = len(hull)
    d = math.inf
    for i in range(n):
        a, b = hull[i], hull[(i + 1) % n]
        e = b - a
        length = math.hypot(e[0], e[1])
        # counter-clockwise hull: inside is to the left of each edge
        d = min(d, (e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])) / length)
    return d


def _hull(points):
    pts = sorted(map(tuple, points))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s)


# ---------------------------------------------------------------------------------- footsteps
def footsteps(robot, params: GaitParams, n_steps: int, forward_speed: float = 0.0,
              kick_step: int | None = None, kick_duration: float | None = None,
              kick_kind: str = "kick") -> list[Step]:
    """The step list: ``n_steps`` alternating steps from the stance, the first swinging the side
    that makes step ``kick_step`` (if any) a step of the kicking leg; step ``kick_step`` lasts
    ``kick_duration`` (t_k) and keeps the foot where it was (an on-the-spot kick); with
    ``kick_kind="waveform"`` it keeps the nominal duration (the waveform kick does not stretch it)."""
    params.check()
    if n_steps < 1:
        raise SpecError(f"a walk needs at least one step, not {n_steps}")
    if not math.isfinite(forward_speed) or abs(forward_speed) > 0.5:
        raise SpecError(f"forward speed {forward_speed!r} m/s is outside [-0.5, 0.5]")
    if kick_step is not None:
        if not 0 <= kick_step < n_steps:
            raise SpecError(f"kick step {kick_step} is not one of the {n_steps} steps")
        if kick_kind == "kick" and not (kick_duration and kick_duration > 0):
            raise SpecError("a kick step needs the kick's duration t_k > 0")
    soles = _stance_soles(robot)
    feet = [soles[0][:2].copy(), soles[1][:2].copy()]
    first = 0 if kick_step is None else kick_step % 2
    length = forward_speed / params.frequency
    t = params.start_s
    out = []
    for i in range(n_steps):
        swing = (first + i) % 2  # i = kick_step -> swing 0 (the kicking side)
        swing = swing if kick_step is None else (0 if (i - kick_step) % 2 == 0 else 1)
        support = 1 - swing
        kick = i == kick_step
        T = kick_duration if kick and kick_kind == "kick" else 1.0 / params.frequency
        start = feet[swing].copy()
        target = start.copy()
        if not kick and length != 0.0 and i < n_steps - 1:
            target[0] = feet[support][0] + length
        elif not kick and i == n_steps - 1:
            target[0] = feet[support][0]  # the last step closes the feet
        out.append(Step(swing=swing, t_start=t, t_end=t + T, start=start, target=target,
                        kind=kick_kind if kick else "walk"))
        feet[swing] = target
        t += T
    return out


def _stance_soles(robot) -> list[np.ndarray]:
    q = robot.stance_configuration()
    return [robot.frame_position(f, q) for f in (robot.kick.sole, robot.kick.support)]


# ---------------------------------------------------------------------------------- the plan
def plan_walk(robot, params: GaitParams | None = None, *, n_steps: int = 10, forward_speed: float = 0.0,
              kick=None, kick_step: int | None = None, waveform=None) -> WalkPlan:
    """Plan a walk of ``n_steps`` steps (module docstring); with ``kick`` (a KickTrajectory of
    the kicking leg) step ``kick_step`` is the in-walk kick; with ``waveform``
    (:class:`~kickverify.gait.waveform.WaveformParams`) it is the waveform kick instead."""
    from kickverify.gait import waveform as wf

    if kick is not None and waveform is not None:
        raise SpecError("give either a kick trajectory or waveform parameters, not both")
    if waveform is not None:
        waveform = waveform.check()
    params = (params or GaitParams()).check()
    if robot.kick.support is None or not robot.floating:
        raise SpecError(f"walking needs a floating-base robot with two feet; {robot.name} has none")
    kicking = kick is not None or waveform is not None
    if kicking and kick_step is None:
        kick_step = max(2, n_steps // 2)
    if not kicking:
        kick_step = None
    t_k = kick.duration if kick is not None else None
    steps = footsteps(robot, params, n_steps, forward_speed, kick_step, t_k,
                      "waveform" if waveform is not None else "kick")
    T = params.period
    t_end = steps[-1].t_end + params.stop_s
    M = int(math.ceil(t_end / T)) + 1
    t = np.arange(M) * T
    soles = _stance_soles(robot)
    boxes = [sole_rectangle(robot, f) for f in (robot.kick.sole, robot.kick.support)]
    sole_half = np.minimum(boxes[0][0], boxes[1][0])
    sole_centre = [boxes[0][1], boxes[1][1]]
    ds = params.double_support / params.frequency

    # ---- exchange windows: (start, end) of the double support around each exchange
    n = len(steps)
    after = np.full(n, ds / 2)   # b_i: the swing foot lands this long before step i ends
    before = np.full(n, ds / 2)  # a_i: ... and leaves this long after step i starts
    for i, s in enumerate(steps):
        if s.kind == "kick":
            before[i] = 0.0
            after[i] = 0.0
            if i > 0:
                after[i - 1] = ds
            if i + 1 < n:
                before[i + 1] = ds
    before[0] = max(before[0], 0.0)

    # ---- feet (world) and contacts
    feet = np.empty((M, 2, 3))
    feet[:, 0] = soles[0]
    feet[:, 1] = soles[1]
    contact = np.ones((M, 2), bool)
    kick_offset = None
    if kick is not None:
        kick_offset = _kick_offsets(robot, kick)
    current = [soles[0].copy(), soles[1].copy()]
    for i, s in enumerate(steps):
        f = s.swing
        lift_off, touch = s.t_start + before[i], s.t_end - after[i]
        sel = (t >= s.t_start) & (t < s.t_end)
        ts = t[sel]
        if s.kind == "kick":
            rel = ts - s.t_start
            off = kick_offset(rel)
            up = min_jerk(rel / KICK_LIFT_S) - min_jerk((rel - (s.t_end - s.t_start - KICK_LIFT_S)) / KICK_LIFT_S)
            pos = np.tile(current[f], (len(ts), 1))
            pos[:, :3] += off
            pos[:, 2] += LIFT_M * up
            air = (rel > 0) & (rel < s.t_end - s.t_start)
        else:
            u = (ts - lift_off) / max(touch - lift_off, 1e-9)
            sxy = min_jerk(u)
            uc = np.clip(u, 0.0, 1.0)
            pos = np.tile(current[f], (len(ts), 1))
            pos[:, 0] = s.start[0] + (s.target[0] - s.start[0]) * sxy
            pos[:, 1] = s.start[1] + (s.target[1] - s.start[1]) * sxy
            pos[:, 2] = current[f][2] + params.step_height * 16 * uc ** 2 * (1 - uc) ** 2
            if s.kind == "waveform":
                pos += wf.offsets(waveform, uc)
            air = (u > 0) & (u < 1)
        feet[sel, f] = pos
        contact[np.flatnonzero(sel)[air], f] = False
        current[f] = np.array([s.target[0], s.target[1], current[f][2]])
        later = t >= s.t_end
        feet[later, f] = current[f]

    # ---- ZMP reference: support sole (inset towards the other foot), linear across exchanges
    def zmp_at(side, pos_xy, other_xy, inset):
        p = pos_xy + sole_centre[side] * np.array([1.0, 0.0])
        dy = other_xy[1] - pos_xy[1]
        return p + np.array([0.0, math.copysign(inset, dy) if dy else 0.0])

    # the walk starts and ends with the CoM over the feet as in the stance (static: ZMP = CoM)
    q_stance = robot.stance_configuration()
    com0 = robot.centre_of_mass(q_stance)
    stance_offset = com0[:2] - (soles[0][:2] + soles[1][:2]) / 2
    knots_t, knots_p = [0.0], [com0[:2].copy()]
    foot_xy = [soles[0][:2].copy(), soles[1][:2].copy()]
    for i, s in enumerate(steps):
        sup = 1 - s.swing
        inset = 0.0 if s.kind == "kick" else params.zmp_inset
        p = zmp_at(sup, foot_xy[sup], foot_xy[s.swing], inset)
        t_in0 = s.t_start - (after[i - 1] if i > 0 else ds / 2)
        t_in1 = s.t_start + before[i]
        knots_t += [t_in0, t_in1]
        knots_p += [knots_p[-1], p]
        # hold until the next exchange
        t_hold = s.t_end - after[i]
        knots_t.append(t_hold)
        knots_p.append(p)
        foot_xy[s.swing] = s.target.copy()
    mid1 = (foot_xy[0] + foot_xy[1]) / 2 + stance_offset
    knots_t += [steps[-1].t_end + ds / 2, t_end]
    knots_p += [mid1, mid1]
    knots_t = np.array(knots_t)
    knots_p = np.array(knots_p)
    order = np.argsort(knots_t, kind="stable")
    knots_t, knots_p = knots_t[order], knots_p[order]
    zmp_ref = np.stack([np.interp(t, knots_t, knots_p[:, a]) for a in range(2)], axis=1)

    # ---- CoM by preview control
    zc = float(com0[2])
    pc = PreviewController.make(T, zc, params.preview_time)
    x0 = np.array([[com0[0], com0[1]], [0.0, 0.0], [0.0, 0.0]])
    states, zmp = pc.run(zmp_ref, x0)  # states (M, 3, 2)

    # ---- whole-body joint references
    ik = LegIK(robot, (robot.kick.sole, robot.kick.support))
    base0 = robot.stance_base_position()
    offset = base0[:2] - com0[:2]  # trunk - CoM in the stance: first guess
    q = robot.stance.copy()
    Q = np.empty((M, robot.nq))
    B = np.empty((M, 3))
    pm, data = robot.pin_model, pin.Data(robot.pin_model)
    worst_miss = 0.0
    for k in range(M):
        base = np.array([states[k, 0, 0] + offset[0], states[k, 0, 1] + offset[1], base0[2]])
        targets = [pin.SE3(R, feet[k, f]) for f, R in ((0, kick_rotation(kick_offset, k, t, steps)), (1, np.eye(3)))]
        for _ in range(COM_ITERATIONS):
            try:
                q = ik.solve(q, base, targets, max_miss=IK_MAX_MISS_M)
            except SpecError as exc:
                in_kick = any(s.kind != "walk" and s.t_start <= t[k] < s.t_end for s in steps)
                fix = ("the kick's foot path leaves the leg's reach in the gait: lower the kick's speed or "
                       "reach (spec) or the waveform's amplitudes") if in_kick else \
                    "lower the step height or the step length"
                raise SpecError(f"walk plan at t = {t[k]:.3f} s: {exc}; {fix}") from None
            worst_miss = max(worst_miss, ik.last_miss)
            c = pin.centerOfMass(pm, data, robot.pin_configuration(q, base))
            err = states[k, 0] - c[:2]
            base[:2] += err
            if abs(err[0]) + abs(err[1]) < 1e-5:
                break
        offset = base[:2] - states[k, 0]
        Q[k] = q
        B[k] = base
    V = np.gradient(Q, T, axis=0)

    # ---- weight share of the support side: where the planned ZMP lies between the feet
    share = np.empty(M)
    for k in range(M):
        if contact[k, 0] and not contact[k, 1]:
            share[k] = 0.0
        elif contact[k, 1] and not contact[k, 0]:
            share[k] = 1.0
        else:
            a, b = feet[k, 0, :2], feet[k, 1, :2]
            ab = b - a
            share[k] = float(np.clip(np.dot(zmp[k] - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0))
    return WalkPlan(robot=robot, params=params, steps=steps, t=t, zmp_ref=zmp_ref, zmp=zmp, com=states,
                    com_height=zc, feet=feet, contact=contact, base=B, q=Q, v=V, support_share=share,
                    soles=(robot.kick.sole, robot.kick.support), kick=kick, kick_step=kick_step,
                    waveform=waveform,
                    extra=dict(sole_half=sole_half, sole_centre=sole_centre, omega=pc.omega, ik_max_miss_m=worst_miss,
                               exchange_before=before, exchange_after=after))


def kick_rotation(kick_offset, k, t, steps):
    """Sole orientation target of the kicking side at sample k (the kick's own foot rotation
    during the kick step; flat otherwise)."""
    if kick_offset is None:
        return np.eye(3)
    for s in steps:
        if s.kind == "kick" and s.t_start <= t[k] < s.t_end:
            return kick_offset.rotation(t[k] - s.t_start)
    return np.eye(3)


class _KickOffsets:
    """Sole offsets of a KickTrajectory relative to its stance, trunk fixed (forward kinematics)."""

    def __init__(self, robot, kick):
        cols = [robot.index(j) for j in kick.joint_names]
        pm, data = robot.pin_model, pin.Data(robot.pin_model)
        fid = pm.getFrameId(robot.kick.sole)
        base = robot.stance_base_position()
        pin.framesForwardKinematics(pm, data, robot.pin_configuration(robot.stance, base))
        M0 = data.oMf[fid].copy()
        self.t = np.asarray(kick.t, float) - float(kick.t[0])
        self.pos = np.empty((len(self.t), 3))
        self.rot = np.empty((len(self.t), 3))
        q = robot.stance.copy()
        for k in range(len(self.t)):
            q[cols] = kick.q[k]
            pin.framesForwardKinematics(pm, data, robot.pin_configuration(q, base))
            Mk = data.oMf[fid]
            self.pos[k] = Mk.translation - M0.translation
            self.rot[k] = pin.log3(Mk.rotation @ M0.rotation.T)

    def __call__(self, rel):
        return np.stack([np.interp(rel, self.t, self.pos[:, a]) for a in range(3)], axis=1)

    def rotation(self, rel):
        w = np.array([np.interp(rel, self.t, self.rot[:, a]) for a in range(3)])
        return pin.exp3(w)


def _kick_offsets(robot, kick):
    missing = [j for j in kick.joint_names if j not in robot.joint_names]
    if missing:
        raise SpecError(f"the kick moves {missing[0]!r}, which {robot.name} does not have")
    return _KickOffsets(robot, kick)


__all__ = ["GaitParams", "Step", "WalkPlan", "footsteps", "plan_walk"]
