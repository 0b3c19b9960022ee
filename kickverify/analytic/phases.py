"""Phase plan and swing-angle trajectory of the maximum-impulse kick (Ficht & Behnke 2024, §II).

The kick is an offset θ_l(t) to the hip's sagittal angle, zero (with zero velocity ω_l) at the
start and at the end, built from segments of constant angular acceleration in four phases:

- *prepare* (§II-B, eq 5): swing back to θ_pre < 0 and stop there (only if needed, see below);
- *swing* (§II-A, eqs 1–4): accelerate with α_k = τ_h / I_l (eq 4) to ω_k, reached at θ_k;
- *continue* (§II-C, eq 6): keep ω_k for θ_ext (or t_ext) up to θ_ret = θ_k + θ_ext;
- *return* (§II-D, eqs 7–8): decelerate with α_k to rest at θ_post = θ_ret + θ_sw, then go back to
  θ = 0 in two symmetric sub-phases (−α_k down to θ_post/2, +α_k to stop at 0).

t_k = t_pre + t_sw + t_ext + t_ret and f_g = 1/t_k (eq 9); the foot offsets are eq (10),
x_o = L sin θ, z_o = L (1 − cos θ) with L = z_h − r_b.

Reading of eq (1)
-----------------
As printed, θ_k = atan2(z_h − r_b, x_b − r_b); with the usual atan2(y, x) this gives 1.39 rad for
r_b = 0.11 m, x_b = 0.2 m, z_h = 0.6 m, and by eq (10) a foot raised by 0.4 m: not a kick. Eq (10)
says the foot moves on a circle of radius L = z_h − r_b about a point at hip height (for a contact
point at ball-centre height), so the consistent reading is horizontal over vertical,
θ_k = atan2(x_b − r_b, z_h − r_b): the swing angle whose pendulum ray passes the ball's rear point at
ball-centre height. :func:`theta_kick_paper` implements that reading.

That reading is only approximate: at that angle the contact point (at distance L from the pivot)
is not on the ray's ball point (at distance √((x_b − r_b)² + L²) > L), and it has risen by
L (1 − cos θ). For the spec above it stops 1.77 mm short of the ball's surface, and the real contact
happens 3.7 mrad (0.185 389 − 0.181 649 rad) later. :func:`theta_kick_contact` computes the exact
angle: the contact point on the toe starts at height h_c (default h_c = r_b, the paper's
assumption) at horizontal distance x_b from the ball centre, moves on the eq-(10) circle about the
pivot P = (0, h_c + L), and first touches the ball's surface at θ_k = φ − β, with φ the angle of
the ball centre seen from P (from the downward vertical) and β from the law of cosines in the
triangle pivot–ball centre–contact point (sides L, d, r_b). :class:`PhasePlan` uses the exact
angle (``theta_kick``) so that peak velocity is reached at the impact that actually happens, and
records the eq-(1) reading (``theta_kick_paper``) beside it.

Prepare cases (§II-B)
---------------------
θ_pre = θ_k − θ_sw (eq 3). If θ_pre < 0 (``prepare_case = "swing-up"``) the leg first swings back
to θ_pre, split into symmetric halves about θ_pre/2 (α = −α_k then +α_k, eq 5). If θ_pre ≥ 0,
θ_pre lies *on the way* from 0 to θ_k and there is no prepare phase (t_pre = 0); the swing starts
from rest at θ = 0 with one of the two options the paper names:

- ``"reduce-acceleration"``: a constant reduced α = ω_k² / (2 θ_k) ≤ α_k, so that ω_k is reached
  exactly at θ_k; the new t_sw = 2 θ_k / ω_k.
- ``"accelerate-then-coast"``: α_k up to ω_k (reached at θ_sw ≤ θ_k), then coast at ω_k to θ_k;
  the new t_sw = ω_k/α_k + (θ_k − θ_sw)/ω_k.

The return phase always brakes at α_k, so eqs (7)–(8) use θ_sw = ω_k²/(2 α_k) and ω_k/α_k
(``theta_swing``, ``t_accelerate``) whatever the prepare case.

Representation and time convention
----------------------------------
A plan is a list of segments of constant acceleration: start times (plus the final time t_k),
accelerations, and θ, ω at each segment start. Zero-length segments are dropped; zero-length phases
(no prepare phase, θ_ext = 0) are kept with equal boundaries. Segments and phases are half-open
[start, end), so at a boundary the later one applies (acceleration is right-continuous; θ and ω
are continuous). Before t = 0 and from t = t_k on the leg is at rest: θ = ω = α = 0.
The start states are propagated over the stored segment times, so each segment starts where the
previous one ends up to rounding; the anchors (θ_k, ω_k at t_impact, rest at t_k) then hold up to
the float resolution of the time axis, α_k·ulp(t_k) in ω (below 1e-13 for humanoid-sized specs).
"""

from __future__ import annotations

import math
import numbers
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from kickverify.errors import SpecError

__all__ = [
    "DEFAULT_THETA_EXT",
    "ON_THE_WAY_OPTIONS",
    "PHASE_LABELS",
    "PhasePlan",
    "knee_modifier",
    "plan_phases",
    "theta_kick_contact",
    "theta_kick_paper",
]

#: Default extension angle θ_ext of the continue phase (eq 6), rad. At L = z_h − r_b ≈ 0.5 m the
#: foot keeps ω_k for about 5 cm past the nominal contact point, which covers a few centimetres of
#: ball-position and foot-placement error, while adding only θ_ext to θ_post (eq 7), the angle the
#: hip's range of motion must allow.
DEFAULT_THETA_EXT = 0.1

#: The two "on the way" options of §II-B, used when θ_pre ≥ 0.
ON_THE_WAY_OPTIONS = ("reduce-acceleration", "accelerate-then-coast")

#: Phase labels, in order.
PHASE_LABELS = ("prepare", "swing", "continue", "return")


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------

def _real(name: str, value, unit: str, fix: str) -> float:
    """``value`` as a float, or SpecError if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SpecError(f"{name} = {value!r} is not a number: {fix}")
    value = float(value)
    if not math.isfinite(value):
        raise SpecError(f"{name} = {value} {unit} is not finite: {fix}")
    return value


def _positive(name: str, value, unit: str, fix: str) -> float:
    value = _real(name, value, unit, fix)
    if value <= 0.0:
        raise SpecError(f"{name} = {value:g} {unit} must be > 0: {fix}")
    return value


def _non_negative(name: str, value, unit: str, fix: str) -> float:
    value = _real(name, value, unit, fix)
    if value < 0.0:
        raise SpecError(f"{name} = {value:g} {unit} must be >= 0: {fix}")
    return value


def _geometry(ball_radius, ball_distance, hip_height, contact_height):
    """Validated (r_b, x_b, z_h, h_c) as floats."""
    r_b = _positive("ball_radius (r_b)", ball_radius, "m", "give the ball radius in metres")
    x_b = _real("ball_distance (x_b)", ball_distance, "m",
                "give the horizontal distance from the foot tip to the ball centre in metres")
    z_h = _real("hip_height (z_h)", hip_height, "m",
                "give the average height of the hip origin above the ground in metres")
    if x_b <= r_b:
        raise SpecError(
            f"ball_distance (x_b) = {x_b:g} m must exceed ball_radius (r_b) = {r_b:g} m: the foot "
            f"tip would start inside the ball; place the ball more than one radius ahead of the foot")
    if z_h <= r_b:
        raise SpecError(
            f"hip_height (z_h) = {z_h:g} m must exceed ball_radius (r_b) = {r_b:g} m: the swing "
            f"radius L = z_h - r_b (eq 10) would not be positive; give the hip height in metres")
    if contact_height is None:
        h_c = r_b
    else:
        h_c = _non_negative("contact_height (h_c)", contact_height, "m",
                            "give the height of the toe's contact point above the ground in metres, "
                            "or None for the paper's h_c = r_b")
    return r_b, x_b, z_h, h_c


# --------------------------------------------------------------------------------------------
# kick angle (eq 1)
# --------------------------------------------------------------------------------------------

def theta_kick_paper(ball_radius: float, ball_distance: float, hip_height: float) -> float:
    """θ_k by eq (1), read as horizontal over vertical: atan2(x_b − r_b, z_h − r_b), rad.

    The swing angle whose pendulum ray from the hip (radius L = z_h − r_b, eq 10) passes the ball's
    rear point at ball-centre height. See the module docstring for why the printed argument order
    atan2(z_h − r_b, x_b − r_b) is not used. Raises SpecError on invalid geometry.
    """
    r_b, x_b, z_h, _ = _geometry(ball_radius, ball_distance, hip_height, None)
    return math.atan2(x_b - r_b, z_h - r_b)


def theta_kick_contact(ball_radius: float, ball_distance: float, hip_height: float,
                       contact_height: float | None = None) -> float:
    """Exact θ_k: the smallest θ > 0 at which the toe's contact point touches the ball, rad.

    The contact point starts at p(0) = (0, h_c) (h_c = ``contact_height``, default r_b as eq (1)
    assumes), the ball centre is c = (x_b, r_b), and p moves on the eq-(10) circle
    p(θ) = (L sin θ, h_c + L (1 − cos θ)), L = z_h − r_b, about the pivot P = (0, h_c + L).
    With d = |c − P|, φ = atan2(x_b, h_c + L − r_b) (direction of c from P, measured from the
    downward vertical towards the ball) and, by the law of cosines,
    cos β = (L² + d² − r_b²) / (2 L d), the circle meets the ball's surface at φ ± β; the first
    contact is θ_k = φ − β (> 0 because p(0) lies outside the ball when x_b > r_b).

    Raises SpecError if the circle misses the ball (d > L + r_b).
    """
    r_b, x_b, z_h, h_c = _geometry(ball_radius, ball_distance, hip_height, contact_height)
    length = z_h - r_b
    pivot_above_centre = h_c + length - r_b
    d = math.hypot(x_b, pivot_above_centre)
    cos_beta = (length * length + d * d - r_b * r_b) / (2.0 * length * d)
    if cos_beta > 1.0 or cos_beta < -1.0:
        reach_sq = (length + r_b) ** 2 - pivot_above_centre ** 2
        if reach_sq > r_b * r_b:
            fix = (f"move the ball closer (ball_distance <= {math.sqrt(reach_sq):.4g} m) or "
                   f"lower contact_height")
        else:
            fix = "lower contact_height or raise hip_height"
        raise SpecError(
            f"ball unreachable: the contact point's swing circle (radius L = z_h - r_b = "
            f"{length:.4g} m about a pivot {h_c + length:.4g} m high) passes {d - length - r_b:.4g} m "
            f"from the ball (ball_distance = {x_b:g} m, contact_height = {h_c:g} m): {fix}")
    phi = math.atan2(x_b, pivot_above_centre)
    beta = math.acos(cos_beta)
    return phi - beta


# --------------------------------------------------------------------------------------------
# knee modifier (§II-E)
# --------------------------------------------------------------------------------------------

def _smoothstep(u):
    """S(u) = 3u² − 2u³ on u clipped to [0, 1]: S(0) = 0, S(1) = 1, S'(0) = S'(1) = 0."""
    if isinstance(u, np.ndarray):
        u = np.clip(u, 0.0, 1.0)
    else:
        u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def knee_modifier(theta, theta_pre: float, theta_kick: float, theta_post: float,
                  flex_amplitude: float = 0.0, follow_amplitude: float = 0.0):
    """Knee flexion offset Δq_knee(θ_l) synchronised with the swing angle (§II-E), rad.

    "with the option of adding modifiers to synchronize the knee motion through extension and
    contraction based on θ_l". Positive values flex the knee (the caller maps the sign to its
    joint). With S the smoothstep S(u) = 3u² − 2u³ on u ∈ [0, 1]:

    - backswing lobe, θ_pre < θ < 0: Δ = A_flex · S(θ / θ_pre). The knee flexes while the leg
      swings up to θ_pre (fully, by ``flex_amplitude``, at θ_pre) and extends again as the swing
      brings the leg forward; it is straight (Δ = 0) from θ = 0 on, and so at θ_k.
    - follow-through lobe, θ_k < θ ≤ θ_post: Δ = A_follow · S((θ − θ_k) / (θ_post − θ_k)). After
      the impact the knee may flex by up to ``follow_amplitude`` at θ_post; it straightens again as
      the return brings the leg back through θ_k.
    - Δ = 0 elsewhere, in particular at θ = 0 (start and end of the kick) and at θ = θ_k.

    A function of θ alone that is zero at the kick's start (θ = 0) is zero again whenever the swing
    passes θ = 0, which is why the backswing extension completes at θ = 0 rather than exactly at
    θ_k. S is C¹ with zero slope at both ends, so Δ is C¹ in θ, and since θ(t) is C¹ (ω is
    continuous) Δ(θ(t)) is C¹ in time along the whole kick; the knee's velocity is
    Δ'(θ) ω and is zero at θ = 0 and at θ_k. The backswing lobe is inactive when θ_pre ≥ 0 (no
    swing-up). Both amplitudes default to 0: the modifier is off.

    ``theta`` may be a float or a numpy array; the result has the same kind.
    """
    theta_pre = _real("theta_pre", theta_pre, "rad", "pass PhasePlan.theta_pre")
    theta_kick = _positive("theta_kick", theta_kick, "rad", "pass PhasePlan.theta_kick")
    theta_post = _real("theta_post", theta_post, "rad", "pass PhasePlan.theta_post")
    if theta_post <= theta_kick:
        raise SpecError(f"theta_post = {theta_post:g} rad must exceed theta_kick = "
                        f"{theta_kick:g} rad: pass PhasePlan.theta_post")
    flex = _real("flex_amplitude", flex_amplitude, "rad", "give the knee flexion in rad (0: off)")
    follow = _real("follow_amplitude", follow_amplitude, "rad",
                   "give the knee flexion after impact in rad (0: off)")
    follow_span = theta_post - theta_kick
    if isinstance(theta, np.ndarray):
        theta = theta.astype(float, copy=False)
        out = np.zeros_like(theta)
        if theta_pre < 0.0 and flex != 0.0:
            back = theta < 0.0
            out[back] = flex * _smoothstep(theta[back] / theta_pre)
        if follow != 0.0:
            fwd = theta > theta_kick
            out[fwd] = follow * _smoothstep((theta[fwd] - theta_kick) / follow_span)
        return out
    theta = float(theta)
    if theta < 0.0:
        return flex * _smoothstep(theta / theta_pre) if theta_pre < 0.0 else 0.0
    if theta > theta_kick:
        return follow * _smoothstep((theta - theta_kick) / follow_span)
    return 0.0


# --------------------------------------------------------------------------------------------
# the plan
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class PhasePlan:
    """The four-phase swing-angle plan of §II; build it with :func:`plan_phases`.

    Angles in rad, velocities in rad/s, accelerations in rad/s², times in s, lengths in m.
    Segment arrays: ``segment_times`` has one more entry than the others (the last is t_k);
    segment i runs over [segment_times[i], segment_times[i+1]) with constant acceleration
    ``segment_alpha[i]`` from θ = ``segment_theta[i]``, ω = ``segment_omega[i]``.
    """

    # inputs
    ball_radius: float            #: r_b
    ball_distance: float          #: x_b, foot tip to ball centre, horizontal
    hip_height: float             #: z_h
    contact_height: float         #: h_c, initial height of the toe's contact point
    omega_kick: float             #: ω_k
    torque_hip: float             #: τ_h
    inertia_leg: float            #: I_l
    on_the_way: str               #: option used if θ_pre ≥ 0
    # swing (§II-A)
    leg_length: float             #: L = z_h − r_b, radius of the foot's circle (eq 10)
    theta_kick: float             #: θ_k, exact contact angle (see module docstring)
    theta_kick_paper: float       #: θ_k by eq (1), horizontal-over-vertical reading
    alpha_kick: float             #: α_k = τ_h / I_l (eq 4)
    t_accelerate: float           #: ω_k / α_k (eq 2 at α_k); also the return's braking time
    theta_swing: float            #: θ_sw = α_k t_sw² / 2 = ω_k² / (2 α_k) (eq 3, at α_k)
    theta_pre: float              #: θ_pre = θ_k − θ_sw (eq 3); visited only if swing-up
    prepare_case: str             #: "swing-up", "reduce-acceleration" or "accelerate-then-coast"
    t_pre: float                  #: t_pre (eq 5); 0 in the on-the-way cases
    theta_swing_start: float      #: θ at the start of the swing phase: θ_pre, or 0 on the way
    alpha_swing: float            #: acceleration in the swing (α_k, or ω_k²/(2θ_k) if reduced)
    t_swing: float                #: t_sw as planned: eq (2), or the new t_sw on the way
    # continue (§II-C)
    continue_by: str              #: "angle" (θ_ext given) or "time" (t_ext given)
    theta_ext: float              #: θ_ext (eq 6)
    t_ext: float                  #: t_ext = θ_ext / ω_k (eq 6)
    theta_ret: float              #: θ_ret = θ_k + θ_ext (eq 6)
    # return (§II-D)
    theta_post: float             #: θ_post = θ_ret + θ_sw (eq 7)
    t_return: float               #: t_ret = ω_k/α_k + 2 √(θ_post/α_k) (eq 8)
    # piecewise-constant acceleration
    phase_labels: tuple           #: PHASE_LABELS
    phase_boundaries: tuple       #: 5 times: 0, t_pre, +t_sw, +t_ext, +t_ret = t_k
    segment_times: tuple
    segment_alpha: tuple
    segment_theta: tuple
    segment_omega: tuple
    segment_phase: tuple          #: phase label of each segment
    _times_np: np.ndarray = field(init=False, repr=False, compare=False)
    _alpha_np: np.ndarray = field(init=False, repr=False, compare=False)
    _theta_np: np.ndarray = field(init=False, repr=False, compare=False)
    _omega_np: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "_times_np", np.array(self.segment_times, dtype=float))
        object.__setattr__(self, "_alpha_np", np.array(self.segment_alpha, dtype=float))
        object.__setattr__(self, "_theta_np", np.array(self.segment_theta, dtype=float))
        object.__setattr__(self, "_omega_np", np.array(self.segment_omega, dtype=float))

    # -- timing -------------------------------------------------------------------------------
    @property
    def t_kick(self) -> float:
        """t_k = t_pre + t_sw + t_ext + t_ret (eq 9), s."""
        return self.phase_boundaries[-1]

    @property
    def f_gait(self) -> float:
        """f_g = 1 / t_k (eq 9), Hz: the gait frequency for the kicking step."""
        return 1.0 / self.phase_boundaries[-1]

    @property
    def t_impact(self) -> float:
        """Time at which θ reaches θ_k (with ω = ω_k): the end of the swing phase, s."""
        return self.phase_boundaries[2]

    # -- sampling -----------------------------------------------------------------------------
    def sample(self, t: float) -> tuple[float, float, float]:
        """(θ_l, ω_l, α_l) at time t (float), by the constant-acceleration equations of motion.

        Zero before t = 0 and from t = t_k on. Plain floats and bisect: about a microsecond.
        """
        times = self.segment_times
        if not 0.0 <= t < times[-1]:
            if t != t:
                raise ValueError("sample(t): t is NaN")
            return 0.0, 0.0, 0.0
        i = bisect_right(times, t) - 1
        dt = t - times[i]
        alpha = self.segment_alpha[i]
        omega0 = self.segment_omega[i]
        return (self.segment_theta[i] + dt * (omega0 + 0.5 * alpha * dt),
                omega0 + alpha * dt, alpha)

    def sample_array(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`sample`: (θ_l, ω_l, α_l) arrays of the shape of ``t`` (NaN → NaN)."""
        t = np.asarray(t, dtype=float)
        times = self._times_np
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        dt = t - times[i]
        alpha = self._alpha_np[i]
        omega0 = self._omega_np[i]
        theta = self._theta_np[i] + dt * (omega0 + 0.5 * alpha * dt)
        omega = omega0 + alpha * dt
        rest = (t < 0.0) | (t >= times[-1])
        if rest.any():
            theta = np.where(rest, 0.0, theta)
            omega = np.where(rest, 0.0, omega)
            alpha = np.where(rest, 0.0, alpha)
        return theta, omega, alpha

    def phase_at(self, t: float) -> str:
        """Phase label at time t ∈ [0, t_k]; phases are [start, end), the last one includes t_k.

        At a shared boundary of a zero-length phase the later phase is returned.
        Raises ValueError outside [0, t_k].
        """
        bounds = self.phase_boundaries
        if not (0.0 <= t <= bounds[-1]):
            raise ValueError(f"phase_at(t): t = {t} s is outside the kick [0, {bounds[-1]}] s")
        i = min(bisect_right(bounds, t) - 1, len(self.phase_labels) - 1)
        return self.phase_labels[i]

    def foot_offsets(self, theta):
        """Sagittal foot offsets (x_o, z_o) of eq (10): L sin θ, L (1 − cos θ), m.

        ``theta`` may be a float or a numpy array.
        """
        length = self.leg_length
        if isinstance(theta, np.ndarray):
            return length * np.sin(theta), length * (1.0 - np.cos(theta))
        return length * math.sin(theta), length * (1.0 - math.cos(theta))

    def knee_offset(self, theta, flex_amplitude: float = 0.0, follow_amplitude: float = 0.0):
        """:func:`knee_modifier` with this plan's θ_pre, θ_k and θ_post."""
        return knee_modifier(theta, self.theta_pre, self.theta_kick, self.theta_post,
                             flex_amplitude, follow_amplitude)


def plan_phases(ball_radius: float, ball_distance: float, hip_height: float, omega_kick: float,
                torque_hip: float, inertia_leg: float, theta_ext: float | None = None,
                t_ext: float | None = None, on_the_way: str = "reduce-acceleration",
                contact_height: float | None = None,
                theta_range: tuple[float, float] | None = None) -> PhasePlan:
    """Plan the four phases of the kick (§II, eqs 1–9).

    Parameters (SI units, rad):
        ball_radius      r_b, m.
        ball_distance    x_b, m: horizontal distance from the foot tip's contact point to the
                         ball centre; must exceed r_b.
        hip_height       z_h, m: average height of the hip origin; must exceed r_b.
        omega_kick       ω_k > 0, rad/s: swing velocity at impact.
        torque_hip       τ_h > 0, N·m: hip torque available for the swing.
        inertia_leg      I_l > 0, kg·m²: leg inertia about the hip; α_k = τ_h / I_l (eq 4).
        theta_ext, t_ext the continue phase (eq 6), by angle (rad) or by time (s), ≥ 0; give at
                         most one. Neither: θ_ext = DEFAULT_THETA_EXT = 0.1 rad.
        on_the_way       what to do if θ_pre ≥ 0: "reduce-acceleration" or
                         "accelerate-then-coast" (see the module docstring).
        contact_height   h_c, m: initial height of the toe's contact point; None: r_b.
        theta_range      optional (lo, hi), rad: the swing angles the hip allows (as offsets of
                         the nominal gait angle). SpecError if 0, the visited θ_pre (swing-up),
                         θ_k or θ_post lies outside it.

    θ_k is the exact contact angle (:func:`theta_kick_contact`); the eq-(1) reading is kept in
    ``theta_kick_paper``. Raises SpecError on any invalid or unreachable spec.
    """
    theta_kick = theta_kick_contact(ball_radius, ball_distance, hip_height, contact_height)
    r_b, x_b, z_h, h_c = _geometry(ball_radius, ball_distance, hip_height, contact_height)
    omega_k = _positive("omega_kick (omega_k)", omega_kick, "rad/s",
                        "give the target swing velocity at impact in rad/s")
    tau_h = _positive("torque_hip (tau_h)", torque_hip, "N*m",
                      "give the hip torque available for the swing in N*m")
    inertia = _positive("inertia_leg (I_l)", inertia_leg, "kg*m^2",
                        "give the leg's inertia about the hip axis in kg*m^2")
    if on_the_way not in ON_THE_WAY_OPTIONS:
        raise SpecError(f"on_the_way = {on_the_way!r} is not an option: use one of "
                        f"{', '.join(repr(o) for o in ON_THE_WAY_OPTIONS)}")

    # eqs (2)-(4)
    alpha_k = tau_h / inertia
    t_accelerate = omega_k / alpha_k
    theta_swing = 0.5 * alpha_k * t_accelerate * t_accelerate
    theta_pre = theta_kick - theta_swing

    # eq (6)
    if theta_ext is not None and t_ext is not None:
        raise SpecError(f"both theta_ext = {theta_ext!r} rad and t_ext = {t_ext!r} s are given: "
                        f"set the continue phase by angle or by time, not both")
    if t_ext is not None:
        continue_by = "time"
        t_ext = _non_negative("t_ext", t_ext, "s", "give the continue phase's duration in s")
        theta_ext = omega_k * t_ext
    else:
        continue_by = "angle"
        if theta_ext is None:
            theta_ext = DEFAULT_THETA_EXT
        theta_ext = _non_negative("theta_ext (theta_ext)", theta_ext, "rad",
                                  "give the continue phase's extension angle in rad")
        t_ext = theta_ext / omega_k
    theta_ret = theta_kick + theta_ext
    # eqs (7)-(8)
    theta_post = theta_ret + theta_swing
    t_half_return = math.sqrt(theta_post / alpha_k)
    t_return = t_accelerate + 2.0 * t_half_return

    # segments: (duration, alpha, phase)
    segments = []
    if theta_pre < 0.0:
        prepare_case = "swing-up"
        t_half_pre = math.sqrt(-theta_pre / alpha_k)
        t_pre = 2.0 * t_half_pre                                  # eq (5)
        segments += [(t_half_pre, -alpha_k, "prepare"), (t_half_pre, alpha_k, "prepare")]
        theta_swing_start = theta_pre
        alpha_swing = alpha_k
        t_swing = t_accelerate                                    # eq (2)
        segments.append((t_swing, alpha_k, "swing"))
    else:
        prepare_case = on_the_way
        t_pre = 0.0
        theta_swing_start = 0.0
        if on_the_way == "reduce-acceleration":
            alpha_swing = omega_k * omega_k / (2.0 * theta_kick)
            t_swing = 2.0 * theta_kick / omega_k
            segments.append((t_swing, alpha_swing, "swing"))
        else:
            alpha_swing = alpha_k
            t_coast = theta_pre / omega_k                         # (θ_k − θ_sw) / ω_k
            t_swing = t_accelerate + t_coast
            segments += [(t_accelerate, alpha_k, "swing"), (t_coast, 0.0, "swing")]
    segments.append((t_ext, 0.0, "continue"))
    segments += [(t_accelerate, -alpha_k, "return"), (t_half_return, -alpha_k, "return"),
                 (t_half_return, alpha_k, "return")]

    b_pre = t_pre
    b_swing = b_pre + t_swing
    b_continue = b_swing + t_ext
    t_kick = b_continue + t_return                                # eq (9)
    phase_boundaries = (0.0, b_pre, b_swing, b_continue, t_kick)
    phase_start = dict(zip(PHASE_LABELS, phase_boundaries))

    # Segment start times: each phase starts on its boundary; zero-length segments (also those
    # shorter than the float resolution of t) are dropped.
    times, alphas, phases = [], [], []
    t, current_phase = 0.0, None
    for duration, alpha, phase in segments:
        if phase != current_phase:
            t, current_phase = phase_start[phase], phase
        if t + duration > t and t < t_kick:
            times.append(t)
            alphas.append(alpha)
            phases.append(phase)
        t += duration
    times.append(t_kick)
    # θ, ω at each segment start, propagated over the stored times, so that each segment starts
    # exactly where the previous one's equation of motion ends (continuity up to rounding).
    thetas, omegas = [], []
    theta, omega = 0.0, 0.0
    for k, alpha in enumerate(alphas):
        thetas.append(theta)
        omegas.append(omega)
        dt = times[k + 1] - times[k]
        theta += dt * (omega + 0.5 * alpha * dt)
        omega += alpha * dt

    if theta_range is not None:
        _check_range(theta_range, prepare_case, theta_pre, theta_kick, theta_post)

    return PhasePlan(
        ball_radius=r_b, ball_distance=x_b, hip_height=z_h, contact_height=h_c,
        omega_kick=omega_k, torque_hip=tau_h, inertia_leg=inertia, on_the_way=on_the_way,
        leg_length=z_h - r_b, theta_kick=theta_kick,
        theta_kick_paper=math.atan2(x_b - r_b, z_h - r_b),
        alpha_kick=alpha_k, t_accelerate=t_accelerate, theta_swing=theta_swing,
        theta_pre=theta_pre, prepare_case=prepare_case, t_pre=t_pre,
        theta_swing_start=theta_swing_start, alpha_swing=alpha_swing, t_swing=t_swing,
        continue_by=continue_by, theta_ext=theta_ext, t_ext=t_ext, theta_ret=theta_ret,
        theta_post=theta_post, t_return=t_return,
        phase_labels=PHASE_LABELS, phase_boundaries=phase_boundaries,
        segment_times=tuple(times), segment_alpha=tuple(alphas), segment_theta=tuple(thetas),
        segment_omega=tuple(omegas), segment_phase=tuple(phases),
    )


def _check_range(theta_range, prepare_case, theta_pre, theta_kick, theta_post):
    try:
        lo, hi = theta_range
    except (TypeError, ValueError):
        raise SpecError(f"theta_range = {theta_range!r} is not a pair: give (lo, hi) in rad") \
            from None
    lo = _real("theta_range lower bound", lo, "rad", "give (lo, hi) in rad")
    hi = _real("theta_range upper bound", hi, "rad", "give (lo, hi) in rad")
    if not lo < hi:
        raise SpecError(f"theta_range = ({lo:g}, {hi:g}) rad is empty: give lo < hi")
    span = f"outside theta_range [{lo:g}, {hi:g}] rad"
    if not lo <= 0.0 <= hi:
        raise SpecError(f"the nominal swing angle 0 rad (start and end of the kick) is {span}: "
                        f"give the range as offsets of the gait's hip angle")
    checks = []
    if prepare_case == "swing-up":
        checks.append(("theta_pre (θ_pre)", theta_pre,
                       "lower omega_kick or raise torque_hip (smaller θ_sw), or move the ball "
                       "further away (larger θ_k)"))
    checks += [("theta_kick (θ_k)", theta_kick, "change ball_distance or hip_height"),
               ("theta_post (θ_post)", theta_post,
                "reduce theta_ext/t_ext or omega_kick, or raise torque_hip (smaller θ_sw)")]
    for name, value, fix in checks:
        if not lo <= value <= hi:
            raise SpecError(f"{name} = {value:.4g} rad is {span}: {fix}")
