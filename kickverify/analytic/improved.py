"""The improved analytic kick (``kickverify analytic --design improved``): closed form, parametric,
inside every actuator's torque–speed envelope by construction.

The paper's design (:mod:`kickverify.analytic.phases`, :mod:`kickverify.analytic.joint`) swings the
hip with one constant torque τ_h, moves the foot on the eq-(10) circle of radius z_h − r_b (which
the real leg cannot follow, so the IK moves the knee) and meets the ball at the first contact of
that circle. This design keeps the paper's four phases and its closed form, and changes three
things: the swing law, the foot path and where the impact is.

Notation: θ is the swing angle (hip pitch offset from the stance, > 0 forward, θ = s_h Δq_hip with
s_h = ``hip_forward_sign``), k the knee offset from the stance (Δq_knee, in the knee coordinate's
own sign), τ_a, ω_0,a the stall torque and no-load speed of actuator group a. The leg moves on
straight lines of its joint space, so along each phase q(t) = q_0 + e ξ(t) for a scalar ξ (θ itself,
or a progress u ∈ [0, 1]) and a constant direction e; every group then turns at ω_a = c_a ξ̇ with
c_a = (A e)_a (A the actuation matrix) and, by inverse dynamics, needs the torque

    τ_act,a = m_a(ξ) ξ̈ + b_a(ξ) ξ̇² + g_a(ξ),      m = A⁻ᵀ M e,  b = A⁻ᵀ C(q, e) e,  g = A⁻ᵀ g(q)     (I1)

(M, C, g of the fixed-trunk leg, reflected rotor inertia included). In the group's direction of
motion (σ_a = sign c_a; u_a = σ_a τ_act,a, μ_a = σ_a m_a, β_a = σ_a b_a, γ_a = σ_a g_a) the envelope
of :mod:`kickverify.task.actuator` reads  −τ_a ≤ u_a ≤ τ_a (1 − |c_a| ξ̇ / ω_0,a).

1. Swing law: the exact solution on the effective envelope
-----------------------------------------------------------
Along the swing line (ξ = θ) the swing follows

    θ̈ = (ω_∞ − θ̇) / T,  from rest at θ_pre:                                                (S1)
    θ̇(t) = ω_∞ (1 − e^{−t/T}),   θ(t) = θ_pre + ω_∞ (t − T (1 − e^{−t/T})),   θ̈ = (ω_∞/T) e^{−t/T}

which is I θ̈ = τ_s (1 − θ̇/ω_0) − G, the DC-motor line minus a constant margin, with I = T τ_s/ω_0
and ω_∞ = ω_0 (1 − G/τ_s). The two constants come from the groups driving the swing. Bound the
speed-independent and centrifugal terms of (I1) over the swing's range of θ,

    Γ_a = max_θ γ_a + max(max_θ β_a, 0) ω_∞² + ε τ_a,   M_a = max(max_θ μ_a, 0),
    Γ'_a = min_θ γ_a + min(min_θ β_a, 0) ω_∞² − ε τ_a,  M'_a = max(max_θ (−μ_a), 0)

(ε = ``ENVELOPE_MARGIN``). Along (S1) θ̈ = (ω_∞ − θ̇)/T is linear in θ̇, so u_a is bounded by
straight lines in θ̇ ∈ [0, ω_∞], and the envelope, also a straight line, holds for all θ̇ if it
holds at both ends:

    ω_∞ = min_a ω_a*,   ω_a*: the root of (ω_0,a/|c_a|)(1 − (G_a + B_a ω²)/τ_a) = ω              (S2)
    T   = max_a max( M_a ω_∞ / (τ_a − Γ_a),  M'_a ω_∞ / (τ_a + Γ'_a) )                            (S3)

(G_a = max γ_a + ε τ_a, B_a = max(max β_a, 0); groups that do not move, c_a = 0, bound only T, by
their ±τ_a). For the OP2X with the knee held the thigh group binds: T = 0.444 kg m² × 3.87 rad/s /
51.6 N m ≈ 0.033 s, against the paper's t_sw = 0.169 s at τ_h = 15.5 N m. The swing reaches the
fraction f = ``SWING_SPEED_FRACTION`` of ω_∞ at impact, which fixes its angle and time:

    t_sw = −T ln(1 − f),   θ_sw = θ_k − θ_pre = ω_∞ T (−ln(1 − f) − f).                      (S4)

If the hip's range (less ``HIP_RANGE_MARGIN``) or the stance (θ_pre ≤ 0, see 4.) bounds θ_pre,
the time to a given angle θ_sw is the inverse of (S1) in closed form with Lambert's W₀:

    t(θ_sw) = T (s + 1 + W₀(−e^{−(s+1)})),   s = θ_sw / (ω_∞ T),   ω_k = ω_∞ (1 − e^{−t/T}).   (S5)

Gravity is in the margins Γ (the law stays closed form); the range of θ in Γ depends on θ_pre,
which depends on (ω_∞, T): (S2)–(S4) are iterated until the range used covers the swing.

2. Foot path: the leg's own geometry, the knee synchronised
-----------------------------------------------------------
No circle and no IK: the joints themselves follow the lines, and the foot goes where the leg's
kinematics takes it. Along the swing (and continue, and the braking part of return)

    Δq_hip = θ / s_h,   k(θ) = k_c − κ θ                                                      (P1)

(k_c: knee offset where the line crosses θ = 0; κ: knee rate per unit swing, > 0 extends the knee
while the hip swings forward). The optima of the OCP do this (foot-speed, ball-speed and distance
optima of the default spec: the knee flexes by 0.05–0.36 rad in the backswing and extends at
0.21–0.63 rad/s while the hip swings at 3.4–3.6 rad/s at impact, κ ≈ 0.06–0.18; the shank group
then turns faster than the thigh, past its no-load speed, back-driven). With the knee held (κ = 0)
the OP2X's parallelogram keeps the foot parallel to the pelvis and moves the sole on a circle about
the bars' base, radius 0.497 m in the stance, not z_h − r_b = 0.566 m.

3. Impact placed by the impact model
------------------------------------
For a line (k_c, κ) the impact angle θ_k is the first θ > 0 at which the striking edge
(:class:`kickverify.task.Scenario`) touches the ball (bisection on the gap |c − p(θ)| − r_b), and the
impact model (:mod:`kickverify.evaluate.impact`, called at design time) gives the ball's exit
velocity v_b n, v_b = (n·J e) ω_k (1 + e_r) M_eff / (M_eff + m_b), with ω_k from (S2)–(S5) for that
line, its speed along the kick v_d = v_b (n·d), and its closed-form travel D (flight, bounces, slide
and roll, :func:`kickverify.evaluate.impact.launch_distance_along`). The design takes the (k_c, κ)
that maximises ``impact``:

- ``"ball-speed"``: v_d, the exit velocity along the kick. It meets the ball low on its back
  (launch 11°) and, replayed, gives 98 % of the ball-speed optimum but only 93 % of the distance
  optimum's distance (default spec);
- ``"distance"``: D. It lifts the ball (24°): 97 % of the distance, 94 % of the ball speed;
- ``"balanced"`` (default): v_d · D, the product, whose maximum is where a relative gain in one
  costs the same relative loss in the other (d ln v_d = −d ln D): 98 % and 97 %.

The search is a coarse grid (``KNEE_OFFSETS`` × ``KNEE_RATES``) and then a local refinement
(``REFINE_STEPS`` halvings of a 3 × 3 pattern), over the lines whose swing keeps the sole
``SOLE_CLEARANCE`` above the floor and the knee within its range (if the continue, braking or return
of the best line leaves a limit, the next best line is taken). A ball
that no such line meets raises SpecError "reach: ..." (OP2X: r_b = 0.07 m beyond x_b ≈ 0.325 m;
the parallel leg's two 0.26 m bars do not reach further with the foot parallel to the pelvis).

4. Phases (labels ``PHASE_LABELS``: prepare, swing, continue, return)
---------------------------------------------------------------------
- prepare: rest to rest from the stance (θ = 0, k = 0) to the swing's start (θ_pre, k_pre =
  k_c − κ θ_pre) on the straight joint-space line between them, ξ = u ∈ [0, 1], two halves of
  constant acceleration ±α_p (the paper's eq-(5) shape). With μ̄_a = max(M_a, M'_a) the envelope
  holds at both halves if  (μ̄_a + B_a) α + τ_a |c_a| √α / ω_0,a ≤ τ_a − G_a  and
  (μ̄_a + B'_a) α ≤ τ_a + G'_a:

      √α_p = min_a [−τ_a|c_a|/ω_0,a + √((τ_a|c_a|/ω_0,a)² + 4 (μ̄_a + B_a)(τ_a − G_a))] / (2 (μ̄_a + B_a))   (R1)

  (and the second bound), t_p = 2/√α_p. θ_pre = min(θ_k − θ_sw, 0): a far ball is swung at from
  the stance angle (the prepare then moves the knee alone, if k_c ≠ 0). Where the straight line
  would take the sole below the floor, the prepare goes by the swing line's own point (0, k_c):
  the knee alone first (the foot straight up), then back along the swing line (:func:`waypoints`),
  each move by (R1).
- swing: (S1) from rest at θ_pre to θ_k (impact, the end of the phase: ``impact_time``).
- continue: θ from θ_k to θ_ret = θ_k + θ_ext (spec θ_ext or t_ext, default 0.1 rad) with the
  smallest constant deceleration the envelope needs beyond the impact, where gravity keeps growing:

      α_c = max(0, max_a (Γ_a,c − τ_a (1 − |c_a| ω_k/ω_0,a)) / min_θ μ_a),  ω_ret² = ω_k² − 2 α_c θ_ext.   (C1)

- return: brake at constant α_b to rest at θ_post = θ_ret + ω_ret²/(2 α_b), the largest the
  groups' braking torque allows, α_b = min_a (τ_a + Γ'_a) / M_a (and the bounds of the other
  groups), then rest to rest back to the stance (θ = 0, k = 0) on the straight line, as (R1), or,
  where that line would take the sole below the floor, back along the swing line to (0, k_c) and
  the knee alone down to the stance.

5. Kicks in other directions (``kick_direction_deg`` ψ, −45° to 45°)
---------------------------------------------------------------------
The ball stays where the spec puts it; the kick sends it along d = (cos ψ, sin ψ, 0). With the
toe's edge as the striking edge the launch is along the contact normal, which is perpendicular to
the edge (Scenario), so the foot must point along d at the impact, with its sole level about its
forward axis, the ball on the edge, and no slide across d. Turning the foot in the stance by the
hip yaw alone would put its toe (an inward turn) or heel (outward) through the support foot (the
OP2X's soles are 1.5 mm apart), and the ball would lie beside the turned swing plane (OP2X, +20°:
13.5 cm right of the edge's middle). So a directed kick is kicked by the foot on the inside of
the direction (a right foot kicks to the left; ``kicks_outward`` names the other case, kicked by
the mirror image, ``RobotModel.mirrored_kick``), and every line of §2 gains two terms:

    q(θ, k) = q_stance + e_h θ/s_h + e_k k + q_turn + (θ − θ_r) q_twist                        (T1)

- the turn q_turn (hip yaw ψ_y, hip roll φ, ankle roll ρ): at the pose of the impact it points the
  foot along d (heading ψ), keeps the sole level about its forward axis (R_sole e_z · d⊥ = 0) and
  puts the ball's centre on the vertical plane along d through the edge's middle,
  (c − p_edge)·d⊥ = 0 (Newton's method, three equations in three unknowns; a vertical yaw axis
  gives ψ_y = ψ exactly and parallel roll axes ρ = −φ: the foot moves out by the hip roll, away
  from the support foot, OP2X +20°: φ = −0.218 rad);
- the twist q_twist = κ_y e_yaw + κ_r (e_hip roll − e_ankle roll): κ_y ≥ 0 rad of hip yaw per rad
  of swing, further the way the turn went, and the hip roll rate κ_r that cancels the striking
  point's velocity across the kick at the impact, (J_p (e_line))·d⊥ = 0, which is linear in κ_r.
  The striking point lies beside the hip's yaw axis (the foot was moved out), so turning the hip
  moves it along d: the yaw actuator adds its power to the swing (OP2X +20°: κ_y = 0.875, impact
  foot speed 2.09 m/s against 1.81 m/s turned without a twist);
- θ_r = θ_k: each line passes the turned pose at its own impact (a fixed point, iterated to
  ``TWIST_TOL``), so the heading at the impact is ψ whatever κ_y; the turn itself is solved at the
  impact pose of the best line and the lines searched again (locally) until that pose settles.

The search of §3 runs over (k_c, κ, κ_y) (grid ``YAW_RATES``, the pattern one step either way in
κ_y). A directed line must also keep every joint in range, every corner of the foot's box above the
floor, the box on its own side of the plane between the feet by ``FEET_MARGIN``
(:meth:`~kickverify.task.scenario.Scenario.feet_side`: the 3-D OCP's feet rule, so that the
optimum bounds the design; the half-space holds the hip, so the legs cannot cross; until
2026-12-20 only the boxes were kept apart, which let the wind-up pass behind the support foot)
and off the ball until just before the impact, over the swing and
``BRAKE_ALLOWANCE`` past the continue. The prepare turns the leg on its way to the swing's start
(s: 0 → 1 on its first move), the return turns it back: straight, by (0, k_c), or back along the
swing line to its start and the prepare retraced (the first of the three that keeps the feet
apart). Everything else (swing law, continue, braking, the envelope by construction) is §1–§4
with the line direction e of (T1).

6. The lateral kick (``kick_direction_deg`` ±90°)
-------------------------------------------------
The ball lies ``ball_distance`` beside the foot's outer side edge (``[kick] side_contact``: the
OP2X's sole plate's top outer edge behind the toe box) and is sent outward along d = ±y, kicked
by the foot on that side (the paper's "lateral plane", hip roll as the swing joint). The lines of
§2 are written in two other directions,

    q(θ, k) = q_stance + e_r θ + e_l k,   e_r = σ (e_hip roll − e_ankle roll),   e_l = e_knee + c e_hip pitch     (L1)

e_r swings the leg out about the hip roll axis (σ the sign that moves the side edge outward) with
the ankle roll opposite, so the sole stays level (the hip pitch chain keeps the foot parallel to
the pelvis; its roll is the hip's plus the ankle's); e_l shortens the leg straight up: the hip
pitch rate c = −(∂x_sole/∂q_knee)/(∂x_sole/∂q_hip) in the stance keeps the sole's forward
position. Straight ahead, the edge stays along the foot's forward axis and perpendicular to d, so
the contact normal's horizontal part is along d at any impact on the edge: the ball leaves along
the kick without a turn. θ ≥ 0: a back-swing inward would take the foot across the plane between
the feet (every line is checked on the 3-D OCP's feet rule, the floor and the ball as in §5), so
the swing starts from rest at θ_pre = 0 and is timed by (S5). Everything else is §1–§4 over the
grid ``LATERAL_KNEE_OFFSETS`` × ``LATERAL_KNEE_RATES``. OP2X, −90°: T = 0.131 s (two hip roll
motors swing the whole leg), θ_k = 0.165 rad, ω_k = 2.20 of ω_∞ = 3.51 rad/s; the 3-D optimum
instead winds the leg up forward and out and whips the heel outward with the hip yaw, which no
line from the stance can do (README, "The lateral kick").

7. The group law (directed and lateral kicks by default, ``swing_law="auto"``; straight ahead too with ``"group"``)
-------------------------------------------------------------------------------------------------------------------
The line's one ω_∞ and T hold every group below the speed of the one that binds first (for a
directed kick the one-motor hip yaw). :mod:`kickverify.analytic.group` swings each actuator group
on its own law from rest, ω_a(t) = W_a (1 − e^{−t/T_a}), to an impact pose it chooses; the line's
swing is one point of that law (every T_a = T, W = ω_∞ A e) and the start of the small NLP that
finds (W, T, t_s, q_k) under every rule above (envelope at samples, ranges, floor, feet, ball, the
edge, the aim, no slide). The continue runs along the impact velocity by (C1); the braking first
on the same straight line by the braking bound, then (a second solve from that answer) with every
group braking on its own to rest in its own time (B1), where that scores higher; prepare and return
by (R1) moves. It replaces the line design when it is built and scores higher by ``impact`` (OP2X:
+20° 4.55 m against 3.37 m by the impact model). ``swing_law="line"`` keeps (S1) always; by default
(``"auto"``) a kick straight ahead uses it too, in the sagittal plane, bounded by the sagittal
optimum and made in about 0.4 s. ``swing_law="group"`` also swings a kick straight ahead by the
group law, started from the line design of the leg turned to 0° (§5 with d straight ahead: the
striking edge's inner half on the ball), where it scores higher than the sagittal line: a 3-D
kick, bounded only by the 3-D optimum (OP2X: 2.91 m against 2.55 m by the impact model, 3.08
against 2.66 m replayed with the trunk fixed, made in about 13 s).

Every bound is taken over samples of the line every ``RANGE_STEP`` rad of θ (or 1/``LINE_SAMPLES`` of
u) plus ε τ_a; the trajectory (inverse dynamics at ``spec.rate_hz``) is checked against the envelope
before it is returned, so a violation is a bug and raises :class:`~kickverify.errors.KickverifyError`.
Spec fields of the paper's design (ω_k, τ_h, I_l, z_h, ``on_the_way``, ``knee_flex``,
``envelope_fraction``) are not used; :func:`generate` lists them as ignored.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from kickverify.analytic.joint import LegKinematics, swing_range
from kickverify.analytic.phases import DEFAULT_THETA_EXT
from kickverify.errors import KickverifyError, SpecError
from kickverify.spec import KickSpec
from kickverify.task.actuator import envelope_excess
from kickverify.task.scenario import FEET_MARGIN, Scenario
from kickverify.trajectory import KickTrajectory

__all__ = [
    "PHASE_LABELS",
    "ImprovedKick",
    "ImprovedPlan",
    "envelope_swing",
    "envelope_swing_time",
    "generate",
    "lambert_w0",
]

PHASE_LABELS = ("prepare", "swing", "continue", "return")
SWING_SPEED_FRACTION = 0.99   #: f: the swing reaches f ω_∞ at impact when the hip range allows (S4)
ENVELOPE_MARGIN = 0.002       #: ε: margin of every bound, fraction of the group's stall torque
RANGE_STEP = 0.005            #: rad of θ between the samples the bounds are taken over
LINE_SAMPLES = 40             #: samples of a rest-to-rest line (prepare, return)
SOLE_CLEARANCE = 0.005        #: m: the sole stays this far above the floor along the swing line
HIP_RANGE_MARGIN = 0.02       #: rad kept from the hip pitch limits
KNEE_RANGE_MARGIN = 0.02      #: rad kept from the knee limits
KNEE_OFFSETS = tuple(np.round(np.arange(-0.2, 0.61, 0.1), 3))   #: k_c grid, rad
KNEE_RATES = tuple(np.round(np.arange(-0.1, 0.51, 0.1), 3))     #: κ grid, rad/rad
LATERAL_KNEE_OFFSETS = tuple(np.round(np.arange(0.0, 1.41, 0.1), 3))  #: the lateral kick's k_c grid (§6): the foot lifted
LATERAL_KNEE_RATES = tuple(np.round(np.arange(-0.6, 0.61, 0.2), 3))   #: its κ grid (> 0: the leg lengthens as it swings out)
REFINE_STEPS = 4              #: halvings of the local pattern search around the best grid line
LOCAL_REFINE_STEPS = 1        #: the last of them, from the best line of the turn before (§5)
IMPACT_CRITERIA = ("balanced", "ball-speed", "distance")  #: what the impact placement maximises (§3)
SWING_LAWS = ("auto", "line", "group")  #: auto: the group law (§7) where it is built and scores higher (directed and lateral kicks); line: (S1) always; group: as auto, and straight ahead too
DEFAULT_IMPACT = "balanced"
NO_CONTACT = "the striking edge does not reach the ball on this line"
CONTACT_STEP = 0.01           #: rad: scan step of the first-contact search
CONTACT_TOL = 1e-10           #: rad: bisection tolerance of θ_k
TURN_TOL = 1e-10              #: Newton tolerance of the turn (rad, and m of the edge's lateral error)
TURN_MAX_ITER = 30
TURN_RANGE_MARGIN = 0.01      #: rad kept from the limits of the turning joints
TURN_ITERATIONS = 4           #: the turn is solved at the impact pose, which the turn moves: repeat
TWIST_ITERATIONS = 4          #: of the fixed point θ_r = θ_k of a twisted line (§5)
TWIST_TOL = 1e-5              #: rad: its tolerance (the heading at impact is off by κ_y times what is left)
TURN_POSE_TOL = 1e-3          #: rad: ... until the impact pose moves less than this (heading error < κ_y × it)
# FEET_MARGIN (m): a turned foot's box stays this far on its side of the plane between the feet:
# the task layer's, the 3-D OCP's own
YAW_RATES = (0.0, 0.25, 0.5, 0.75)  #: κ_y grid of a directed kick's swing line (§5), rad of hip yaw per rad of swing
LIFT_CLEARANCE = 0.01         #: m: the "lift" way holds the sole this far above the support foot's box
BRAKE_ALLOWANCE = 0.15       #: rad past θ_k + θ_ext a directed line is checked over in the search (the braking)
BALL_FREE_SWING = 0.02        #: rad before θ_k from which the box may touch the ball (where the edge meets it)
TURN_GUESS = (0.25, 0.1)      #: (θ, k) of the first turn, before any impact pose is known
EDGE_FRACTIONS = (0.5, 0.0)   #: where the turned kick meets the ball on the edge: fractions of the way from its
#: middle to EDGE_MARGIN from its inner end, the first the leg allows (§5; the 3-D optimum meets it at the inner
#: end; 0.9 went 3 % further with the trunk fixed but sent the ball 15.6 deg off at +10 deg standing, where the
#: balance controller's lean moves the foot along the edge)
PLAN_TRIES = 12               #: a directed kick's best lines tried for a plan before the next edge point
EDGE_MARGIN = 0.02            #: m: the ball meets the striking edge at least this far from its ends


# --------------------------------------------------------------------------------------------
# the swing law (pure math)
# --------------------------------------------------------------------------------------------

def lambert_w0(x: float) -> float:
    """Principal branch W₀ of Lambert's W (w e^w = x) for x ≥ −1/e, by Halley's iteration."""
    if x < -1.0 / math.e - 1e-15:
        raise ValueError(f"lambert_w0({x}): x must be >= -1/e")
    if x == 0.0:
        return 0.0
    if x < -0.3:  # near the branch point: series in p = sqrt(2 (e x + 1))
        p = math.sqrt(max(2.0 * (math.e * x + 1.0), 0.0))
        w = -1.0 + p - p * p / 3.0 + 11.0 / 72.0 * p ** 3
    else:
        w = math.log1p(x) if x < 3 else math.log(x) - math.log(math.log(x))
    for _ in range(30):
        ew = math.exp(w)
        f = w * ew - x
        wp1 = w + 1.0
        if wp1 == 0.0:
            break
        step = f / (ew * wp1 - (w + 2.0) * f / (2.0 * wp1))
        w -= step
        if abs(step) <= 1e-15 * (1.0 + abs(w)):
            break
    return w


def envelope_swing(t, omega_inf: float, time_constant: float):
    """(θ − θ_0, θ̇, θ̈) of (S1) from rest at t = 0: ω_∞ (t − T(1 − e^{−t/T})), ω_∞ (1 − e^{−t/T}),
    (ω_∞/T) e^{−t/T}. ``t`` may be a float (about a microsecond) or a numpy array."""
    if isinstance(t, np.ndarray):
        decay = np.exp(-t / time_constant)
    else:
        decay = math.exp(-t / time_constant)
    return (omega_inf * (t - time_constant * (1.0 - decay)), omega_inf * (1.0 - decay),
            omega_inf / time_constant * decay)


def envelope_swing_time(angle: float, omega_inf: float, time_constant: float) -> float:
    """The time (S1) takes from rest to cover ``angle`` ≥ 0: T (s + 1 + W₀(−e^{−(s+1)})) (S5)."""
    if angle <= 0.0:
        return 0.0
    s = angle / (omega_inf * time_constant)
    if s > 700.0:  # e^{-(s+1)} underflows: W₀ ≈ its argument
        return time_constant * (s + 1.0 - math.exp(-(s + 1.0)))
    return time_constant * (s + 1.0 + lambert_w0(-math.exp(-(s + 1.0))))


# --------------------------------------------------------------------------------------------
# the plan: segments of the swing angle θ and the knee offset k
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Segment:
    """One piece of the plan over [t0, t1): a scalar ξ with a constant acceleration (``law``
    "constant", ``alpha``) or the envelope law (S1) (``law`` "envelope", ``omega_inf``,
    ``time_constant``; from rest), and (θ, k, s, w) = (theta0, knee0, turn0, twist0) + (dtheta, dknee,
    dturn, dtwist) (ξ − xi0) (s, w: the turn fraction and the twist coefficient of a directed kick, §5;
    0 for a kick straight ahead)."""

    phase: int
    t0: float
    t1: float
    law: str
    xi0: float
    xi_dot0: float
    alpha: float
    omega_inf: float
    time_constant: float
    theta0: float
    dtheta: float
    knee0: float
    dknee: float
    turn0: float = 0.0         #: turn fraction s (§5) at ξ = xi0; s = turn0 + dturn (ξ − xi0)
    dturn: float = 0.0
    twist0: float = 0.0        #: twist coefficient w (§5) at ξ = xi0; w = twist0 + dtwist (ξ − xi0)
    dtwist: float = 0.0

    def xi(self, tau):
        """(ξ − ξ_0, ξ̇, ξ̈) at time ``tau`` after the segment's start (float or array)."""
        if self.law == "envelope":
            return envelope_swing(tau, self.omega_inf, self.time_constant)
        if isinstance(tau, np.ndarray):
            return (tau * (self.xi_dot0 + 0.5 * self.alpha * tau), self.xi_dot0 + self.alpha * tau,
                    np.full_like(tau, self.alpha))
        return tau * (self.xi_dot0 + 0.5 * self.alpha * tau), self.xi_dot0 + self.alpha * tau, self.alpha


class PhaseTimes:
    """The times of a four-phase plan with ``phase_boundaries`` (0, end of prepare, impact, end of
    continue, end) and ``phase_labels``: shared by the line plan and the group law's (§7)."""

    @property
    def t_kick(self) -> float:
        return self.phase_boundaries[-1]

    @property
    def f_gait(self) -> float:
        return 1.0 / self.t_kick

    @property
    def t_impact(self) -> float:
        return self.phase_boundaries[2]

    @property
    def t_swing(self) -> float:
        return self.phase_boundaries[2] - self.phase_boundaries[1]

    def phase_index(self, t):
        """Index into ``phase_labels`` at each time of ``t`` (the last phase includes t_k)."""
        b = np.asarray(self.phase_boundaries)
        return np.clip(np.searchsorted(b, np.asarray(t, float), side="right") - 1, 0, len(self.phase_labels) - 1)


@dataclass(frozen=True)
class ImprovedPlan(PhaseTimes):
    """The improved design's plan (module docstring); angles rad, times s."""

    theta_kick: float          #: θ_k, swing angle at impact
    knee_kick: float           #: k at impact, rad
    knee_offset: float         #: k_c, knee offset where the swing line crosses θ = 0
    knee_rate: float           #: κ, rad of knee extension per rad of swing
    omega_inf: float           #: ω_∞ of (S2), rad/s
    time_constant: float       #: T of (S3), s
    omega_kick: float          #: ω_k = θ̇ at impact
    theta_pre: float           #: θ at the swing's start (rest)
    knee_pre: float            #: k there
    theta_swing: float         #: θ_sw = θ_k − θ_pre
    theta_ext: float           #: θ_ext of the continue phase
    theta_ret: float           #: θ_k + θ_ext
    omega_ret: float           #: θ̇ at θ_ret
    alpha_continue: float      #: α_c (C1), deceleration
    alpha_brake: float         #: α_b, deceleration to rest at θ_post
    theta_post: float          #: θ at rest after the kick
    knee_post: float           #: k there
    prepare_alphas: tuple      #: α_p of (R1) of each prepare move, 1/s² on the progress u
    return_alphas: tuple       #: the same for the way back
    prepare_via_line: object   #: prepare by (0, k_c) (True) or lifted by the knee ("lift") (see :func:`waypoints`)
    return_via_line: object    #: return by (0, k_c) (True), or by the swing's start and the prepare ("start")
    segments: tuple            #: Segment, in time order
    phase_boundaries: tuple    #: 0, end of prepare, swing (impact), continue, return (= t_k)
    phase_labels: tuple = PHASE_LABELS
    turned: bool = False       #: a directed kick: the prepare turns the leg, the return turns it back (§5)
    theta_ref: float = 0.0     #: θ_r of a directed kick: where the swing line passes the turned pose (§5)
    knee_lift: float = 0.0     #: knee offset of the "lift" way of prepare or return (§5)
    _starts: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "_starts", tuple(s.t0 for s in self.segments))

    def sample(self, t: float):
        """(θ, θ̇, θ̈, k, k̇, k̈) at time t (float; rest at the stance outside [0, t_k))."""
        if not 0.0 <= t < self.phase_boundaries[-1]:
            if t != t:
                raise ValueError("sample(t): t is NaN")
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        seg = self.segments[bisect_right(self._starts, t) - 1]
        d, v, a = seg.xi(t - seg.t0)
        return (seg.theta0 + seg.dtheta * d, seg.dtheta * v, seg.dtheta * a,
                seg.knee0 + seg.dknee * d, seg.dknee * v, seg.dknee * a)

    def sample_array(self, t):
        """Vectorised :meth:`sample`: six arrays of the shape of ``t``."""
        t = np.asarray(t, dtype=float)
        out = [np.zeros_like(t) for _ in range(6)]
        for seg in self.segments:
            sel = (t >= seg.t0) & (t < seg.t1)
            if not sel.any():
                continue
            d, v, a = seg.xi(t[sel] - seg.t0)
            out[0][sel] = seg.theta0 + seg.dtheta * d
            out[1][sel] = seg.dtheta * v
            out[2][sel] = seg.dtheta * a
            out[3][sel] = seg.knee0 + seg.dknee * d
            out[4][sel] = seg.dknee * v
            out[5][sel] = seg.dknee * a
        return tuple(out)

    def sample_turn_array(self, t):
        """(s, ṡ, s̈, w, ẇ, ẅ): the turn fraction and the twist coefficient of a directed kick (§5)
        at each time of ``t`` (0 outside [0, t_k), and everywhere for a kick straight ahead)."""
        t = np.asarray(t, dtype=float)
        out = [np.zeros_like(t) for _ in range(6)]
        for seg in self.segments:
            sel = (t >= seg.t0) & (t < seg.t1)
            if not sel.any() or not (seg.turn0 or seg.dturn or seg.twist0 or seg.dtwist):
                continue
            d, v, a = seg.xi(t[sel] - seg.t0)
            out[0][sel] = seg.turn0 + seg.dturn * d
            out[1][sel] = seg.dturn * v
            out[2][sel] = seg.dturn * a
            out[3][sel] = seg.twist0 + seg.dtwist * d
            out[4][sel] = seg.dtwist * v
            out[5][sel] = seg.dtwist * a
        return tuple(out)


def _rest_to_rest(phase, t0, alpha, theta0, theta1, knee0, knee1, turn0=0.0, turn1=0.0, twist0=0.0, twist1=0.0):
    """Two constant-acceleration halves (±α on u ∈ [0, 1]) from (θ0, k0, s0, w0) to (θ1, k1, s1, w1)
    (§4, R1)."""
    half = 1.0 / math.sqrt(alpha)
    peak = math.sqrt(alpha)
    common = dict(phase=phase, law="constant", omega_inf=0.0, time_constant=0.0,
                  dtheta=theta1 - theta0, dknee=knee1 - knee0, dturn=turn1 - turn0, dtwist=twist1 - twist0)
    segs = [Segment(t0=t0, t1=t0 + half, xi0=0.0, xi_dot0=0.0, alpha=alpha, theta0=theta0, knee0=knee0,
                    turn0=turn0, twist0=twist0, **common),
            Segment(t0=t0 + half, t1=t0 + 2 * half, xi0=0.5, xi_dot0=peak, alpha=-alpha,
                    theta0=theta0 + 0.5 * (theta1 - theta0), knee0=knee0 + 0.5 * (knee1 - knee0),
                    turn0=turn0 + 0.5 * (turn1 - turn0), twist0=twist0 + 0.5 * (twist1 - twist0), **common)]
    return segs, t0 + 2 * half


def swing_states(theta_kick, omega_inf, time_constant, theta_pre, theta_ext, alpha_continue, alpha_brake) -> dict:
    """The swing, continue and braking in closed form: t_sw and ω_k (S5), ω_ret and t_ext (C1),
    θ_ret, θ_post = θ_ret + ω_ret²/(2 α_b) and the braking time ω_ret/α_b."""
    t_sw = envelope_swing_time(theta_kick - theta_pre, omega_inf, time_constant)
    omega_k = omega_inf * (1.0 - math.exp(-t_sw / time_constant))
    omega_ret_sq = omega_k * omega_k - 2.0 * alpha_continue * theta_ext
    if omega_ret_sq <= 0.0:
        raise SpecError(f"the continue phase would stop the leg before theta_ext = {theta_ext:.4g} rad "
                        f"(deceleration {alpha_continue:.4g} rad/s^2 from {omega_k:.4g} rad/s): lower theta_ext")
    omega_ret = math.sqrt(omega_ret_sq)
    t_ext = theta_ext / omega_k if alpha_continue == 0.0 else (omega_k - omega_ret) / alpha_continue
    theta_ret = theta_kick + theta_ext
    return dict(t_swing=t_sw, omega_kick=omega_k, omega_ret=omega_ret, t_ext=t_ext, theta_ret=theta_ret,
                theta_post=theta_ret + omega_ret * omega_ret / (2.0 * alpha_brake), t_brake=omega_ret / alpha_brake)


def waypoints(theta_pre, theta_post, knee_offset, knee_rate, prepare_via_line, return_via_line, turned=False,
              theta_ref=0.0, knee_lift=0.0):
    """The rest-to-rest moves of prepare and return as lists of ((θ0, k0, s0, w0), (θ1, k1, s1, w1)):
    straight from the stance to the swing's start and back, or (``*_via_line``) by the swing line's
    own point at θ = 0, (0, k_c), with the knee alone between it and the stance (used where the
    straight line would take the sole below the floor), or (``return_via_line == "start"``) back along
    the swing line to its start and the prepare's way back from there, or (``"lift"``, either way) by
    the stance lifted by the knee alone to ``knee_lift`` (the sole above the support foot) (a directed
    kick whose turned foot would meet the support foot on the other ways). s is the turn fraction and w the twist
    coefficient (§5): a directed kick (``turned``) turns on the first move of the prepare and back
    on the last of the return, and on the swing line w = θ − θ_r; both 0 throughout otherwise.
    Zero-length moves are dropped."""
    knee = lambda th: knee_offset - knee_rate * th  # noqa: E731  (P1)
    s = 1.0 if turned else 0.0
    w = lambda th: s * (th - theta_ref)  # noqa: E731
    stance, cross = (0.0, 0.0, 0.0, 0.0), (0.0, knee_offset, s, w(0.0))
    start, end = (theta_pre, knee(theta_pre), s, w(theta_pre)), (theta_post, knee(theta_post), s, w(theta_post))
    lift = (0.0, knee_lift, 0.0, 0.0)
    if prepare_via_line == "lift":  # the foot lifted above the support foot by the knee first, then turned
        pre = [stance, lift, start]
    else:
        pre = [stance, cross, start] if prepare_via_line else [stance, start]
    if return_via_line == "start":  # back along the swing line to its start, then the prepare retraced
        ret = [end, *reversed(pre)]
    elif return_via_line == "lift":
        ret = [end, lift, stance]
    else:
        ret = [end, cross, stance] if return_via_line else [end, stance]
    pairs = lambda pts: [(a, b) for a, b in zip(pts[:-1], pts[1:]) if a != b]  # noqa: E731
    return pairs(pre), pairs(ret)


def build_plan(theta_kick, knee_offset, knee_rate, omega_inf, time_constant, theta_pre, theta_ext,
               alpha_continue, alpha_brake, prepare_alphas=(), return_alphas=(), prepare_via_line=False,
               return_via_line=False, turned=False, theta_ref=0.0, knee_lift=0.0) -> ImprovedPlan:
    """The plan from the design's constants: closed form, no robot, no iteration. ``*_alphas``: α of
    (R1) for each move of :func:`waypoints` (prepare, return), in order; ``turned``: a directed
    kick (§5), turned on the swing line (s = 1, w = θ − ``theta_ref``)."""
    knee = lambda th: knee_offset - knee_rate * th  # noqa: E731  (P1)
    st = swing_states(theta_kick, omega_inf, time_constant, theta_pre, theta_ext, alpha_continue, alpha_brake)
    pre_moves, ret_moves = waypoints(theta_pre, st["theta_post"], knee_offset, knee_rate, prepare_via_line,
                                     return_via_line, turned, theta_ref, knee_lift)
    s_line = 1.0 if turned else 0.0
    if len(pre_moves) != len(prepare_alphas) or len(ret_moves) != len(return_alphas):
        raise ValueError(f"build_plan: {len(pre_moves)} prepare and {len(ret_moves)} return moves need as many alphas")
    segs, t = [], 0.0
    for ((th0, k0, s0, w0), (th1, k1, s1, w1)), alpha in zip(pre_moves, prepare_alphas):
        more, t = _rest_to_rest(0, t, alpha, th0, th1, k0, k1, s0, s1, w0, w1)
        segs += more
    b_prepare = t

    def on_line(phase, t0, t1, xi0, xi_dot0, law, alpha=0.0, w=0.0, T=0.0):
        return Segment(phase=phase, t0=t0, t1=t1, law=law, xi0=xi0, xi_dot0=xi_dot0, alpha=alpha,
                       omega_inf=w, time_constant=T, theta0=xi0, dtheta=1.0, knee0=knee(xi0), dknee=-knee_rate,
                       turn0=s_line, twist0=s_line * (xi0 - theta_ref), dtwist=s_line)

    segs.append(on_line(1, t, t + st["t_swing"], theta_pre, 0.0, "envelope", w=omega_inf, T=time_constant))
    t += st["t_swing"]
    b_swing = t
    if theta_ext > 0.0:
        segs.append(on_line(2, t, t + st["t_ext"], theta_kick, st["omega_kick"], "constant", alpha=-alpha_continue))
        t += st["t_ext"]
    b_continue = t
    segs.append(on_line(3, t, t + st["t_brake"], st["theta_ret"], st["omega_ret"], "constant", alpha=-alpha_brake))
    t += st["t_brake"]
    for ((th0, k0, s0, w0), (th1, k1, s1, w1)), alpha in zip(ret_moves, return_alphas):
        more, t = _rest_to_rest(3, t, alpha, th0, th1, k0, k1, s0, s1, w0, w1)
        segs += more
    return ImprovedPlan(theta_kick=theta_kick, knee_kick=knee(theta_kick), knee_offset=knee_offset,
                        knee_rate=knee_rate, omega_inf=omega_inf, time_constant=time_constant,
                        omega_kick=st["omega_kick"], theta_pre=theta_pre, knee_pre=knee(theta_pre),
                        theta_swing=theta_kick - theta_pre, theta_ext=theta_ext, theta_ret=st["theta_ret"],
                        omega_ret=st["omega_ret"], alpha_continue=alpha_continue, alpha_brake=alpha_brake,
                        theta_post=st["theta_post"], knee_post=knee(st["theta_post"]),
                        prepare_alphas=tuple(float(a) for a in prepare_alphas),
                        return_alphas=tuple(float(a) for a in return_alphas),
                        prepare_via_line=prepare_via_line, return_via_line=return_via_line,
                        segments=tuple(segs), phase_boundaries=(0.0, b_prepare, b_swing, b_continue, t),
                        turned=bool(turned), theta_ref=float(theta_ref), knee_lift=float(knee_lift))


# --------------------------------------------------------------------------------------------
# the robot: inverse-dynamics terms (I1) along a line, and the bounds of §1 and §4
# --------------------------------------------------------------------------------------------

@dataclass
class _Terms:
    """(I1) in each group's direction of motion, over samples of one line: arrays (samples, groups)."""

    c: np.ndarray        #: (groups,) actuator speed per unit ξ̇
    mu: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray


class _Leg:
    """The fixed-trunk leg and its actuator groups, with the poses of the design's lines."""

    def __init__(self, robot, lateral: bool = False):
        import pinocchio as pin

        self.pin = pin
        self.robot = robot
        self.leg = leg = robot.leg_model()
        self.kin = LegKinematics(leg)
        self.model = leg.pin_model
        self.data = self.model.createData()
        self.C = leg.coupling
        self.i_hip = leg.index(leg.hip_pitch)
        self.i_knee = leg.index(leg.knee) if leg.knee else None
        self.hip_sign = float(leg.hip_forward_sign)
        self.to_act = np.linalg.pinv(leg.actuation.T)  # actuator torques = to_act @ leg torques (least squares)
        self.stall = np.array([a.stall_torque for a in leg.actuators], float)
        self.no_load = np.array([a.no_load_speed for a in leg.actuators], float)
        self.turn = np.zeros(leg.nq)     #: sets ``turned`` too
        self.lateral = bool(lateral)     #: the lateral kick (§6): hip roll swings, the side edge strikes
        #: d pose / dθ and d pose / dk: the hip pitch and the knee (§2); the lateral kick's (§6) below
        self.e_swing = np.zeros(leg.nq)
        self.e_swing[self.i_hip] = 1.0 / self.hip_sign
        self.e_knee = np.zeros(leg.nq)
        if self.i_knee is not None:
            self.e_knee[self.i_knee] = 1.0
        if self.lateral:
            lo, hi = self._lateral_lines()
        else:
            lo, hi = swing_range(leg)
            lo, hi = lo + HIP_RANGE_MARGIN, hi - HIP_RANGE_MARGIN
        self.theta_lo, self.theta_hi = lo, hi
        if self.i_knee is not None:
            k = self.i_knee
            self.knee_lo = leg.lower[k] - leg.q_stance[k] + KNEE_RANGE_MARGIN
            self.knee_hi = leg.upper[k] - leg.q_stance[k] - KNEE_RANGE_MARGIN
        else:
            self.knee_lo = self.knee_hi = 0.0
        self.twist = np.zeros(leg.nq)    #: its swing line's turn per rad of swing (§5)
        self.theta_ref = 0.0             #: θ_r: where the swing line passes the turned pose
        self.turn_pose_angle = 0.0       #: θ of the pose the turn was solved at
        self.cancel_slip = True          #: the hip roll rate cancels the slide across the ball (§5)

    def _lateral_lines(self):
        """§6: the lateral kick's swing direction (hip roll outward, the ankle roll opposite: the
        sole level) and knee direction (the knee with the hip pitch that keeps the sole's forward
        position: the leg shortened straight up), from the Jacobians in the stance; the swing's
        range (θ ≥ 0: an inward back-swing would cross the plane between the feet)."""
        pin, leg = self.pin, self.leg
        if self.i_knee is None:
            raise SpecError(f"{self.robot.name}'s kicking leg has no knee: the lateral kick's design cannot lift the foot")
        from kickverify.analytic.joint import lateral_leg

        _, _, ia = self.turn_coordinates()
        roll = lateral_leg(self.robot, leg)  # the hip roll and the sign that swings the foot outward
        ir, sigma = leg.index(roll.hip_pitch), float(roll.hip_forward_sign)
        qt = self.C @ leg.q_stance
        pin.computeJointJacobians(self.model, self.data, qt)
        pin.framesForwardKinematics(self.model, self.data, qt)
        Js = (pin.getFrameJacobian(self.model, self.data, leg.sole_id, pin.LOCAL_WORLD_ALIGNED) @ self.C)[:3]
        self.e_swing = np.zeros(leg.nq)
        self.e_swing[ir], self.e_swing[ia] = sigma, -sigma
        self.e_knee = np.zeros(leg.nq)
        self.e_knee[self.i_knee] = 1.0
        self.e_knee[self.i_hip] = -float(Js[0, self.i_knee]) / float(Js[0, self.i_hip])
        hi = min((leg.upper[i] - leg.q_stance[i]) / e if e > 0 else (leg.lower[i] - leg.q_stance[i]) / e
                 for i, e in enumerate(self.e_swing) if e != 0.0) - HIP_RANGE_MARGIN
        return 0.0, float(hi)

    @property
    def boxed(self) -> bool:
        """True when the foot's box is checked against the floor, the support foot and the ball
        (a turned kick, §5, or the lateral one, §6): the foot leaves the sagittal plane."""
        return self.turned or self.lateral

    def pose(self, theta, knee, turn=1.0, twist=None):
        """Leg coordinates at swing angle θ, knee offset k, turn fraction s and twist coefficient w
        (§5; default w = s (θ − θ_r), the swing line's; turn and twist are zero for a kick straight
        ahead)."""
        q = self.leg.q_stance + theta * self.e_swing + knee * self.e_knee
        if self.turned:
            q += turn * self.turn + (turn * (theta - self.theta_ref) if twist is None else twist) * self.twist
        return q

    def direction(self, dtheta, dknee, dturn=0.0, dtwist=None):
        """d pose / dξ of a line (default dw = dθ, the swing line's)."""
        e = dtheta * self.e_swing + dknee * self.e_knee
        if self.turned:
            e += dturn * self.turn + (dtheta if dtwist is None else dtwist) * self.twist
        return e

    def set_twist(self, scenario, yaw_rate, knee_offset, knee_rate):
        """The twist of the swing line (§5): ``yaw_rate`` rad of hip yaw per rad of swing (further
        the way the turn went: κ_y ≥ 0, the same for a kick and its mirror image), and the
        hip roll rate (the ankle roll opposite, the sole kept level) that cancels the striking
        point's velocity across the kick at the turned pose θ_r: (J_p e)·d⊥ = 0, linear in it."""
        iy, ir, ia = self.turn_coordinates()
        self.twist = np.zeros(self.leg.nq)
        if yaw_rate == 0.0 and not self.cancel_slip:
            return
        e_yaw, e_roll = np.zeros(self.leg.nq), np.zeros(self.leg.nq)
        e_yaw[iy] = 1.0 if self.turn[iy] >= 0.0 else -1.0  # κ_y ≥ 0 turns on the way the turn went
        e_roll[ir], e_roll[ia] = 1.0, -1.0
        self.twist = yaw_rate * e_yaw
        q = self.pose(self.theta_ref, knee_offset - knee_rate * self.theta_ref)
        Jp = self.point_jacobian(q, scenario)
        dl = scenario.lateral_direction
        base = float(dl @ Jp @ self.direction(1.0, -knee_rate))
        per_roll = float(dl @ Jp @ e_roll)
        self.twist = yaw_rate * e_yaw - base / per_roll * e_roll

    def lift_knee(self, scenario):
        """The knee offset (the other joints at the stance) that lifts the sole ``LIFT_CLEARANCE``
        above the support foot's box, by bisection; None if the knee's range does not reach it."""
        if self.i_knee is None:
            return None
        height = float(scenario.support_foot[:, 2].max()) - self.floor + LIFT_CLEARANCE
        for top in (self.knee_hi, self.knee_lo):  # the way the knee flexes lifts the foot
            if top == 0.0 or self.sole_height(self.pose(0.0, top, 0.0, 0.0)) < height:
                continue
            lo, hi = 0.0, top
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if self.sole_height(self.pose(0.0, mid, 0.0, 0.0)) < height:
                    lo = mid
                else:
                    hi = mid
            return hi
        return None

    def point_jacobian(self, q, scenario):
        """(3, nq) linear Jacobian of the striking edge's point that meets the ball."""
        pin = self.pin
        qt = self.C @ q
        pin.framesForwardKinematics(self.model, self.data, qt)
        toe = self.data.oMf[self.leg.contact_id]
        p = scenario.contact_point(toe.translation, toe.rotation[:, 1])
        J6 = pin.computeFrameJacobian(self.model, self.data, qt, self.leg.contact_id, pin.LOCAL_WORLD_ALIGNED) @ self.C
        r = p - np.array(toe.translation)
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        return J6[:3] - skew @ J6[3:]

    # ---- directed kicks (§5)
    @property
    def turn(self) -> np.ndarray:
        """The turn of a directed kick (§5): leg-coordinate offsets (zero straight ahead)."""
        return self._turn

    @turn.setter
    def turn(self, value):
        self._turn = np.asarray(value, float)
        self.turned = bool(np.any(self._turn != 0.0))

    def turn_coordinates(self):
        """(yaw, hip roll, ankle roll) leg coordinates: the ones that turn the sole about the
        vertical and about the forward axis in the stance (the hip's roll is the first of the
        latter, the ankle's the last). SpecError if the leg has no such joints."""
        import pinocchio as pin

        qt = self.C @ self.leg.q_stance
        pin.computeJointJacobians(self.model, self.data, qt)
        pin.framesForwardKinematics(self.model, self.data, qt)
        W = (pin.getFrameJacobian(self.model, self.data, self.leg.sole_id, pin.LOCAL_WORLD_ALIGNED) @ self.C)[3:]
        norm = np.linalg.norm(W, axis=0)
        yaw = [i for i in range(self.leg.nq) if norm[i] > 1e-6 and abs(W[2, i]) > 0.9 * norm[i]]
        roll = [i for i in range(self.leg.nq) if norm[i] > 1e-6 and abs(W[0, i]) > 0.9 * norm[i]]
        if not yaw or len(roll) < 2:
            raise SpecError(f"{self.robot.name}'s kicking leg has no hip yaw and two roll joints (hip and ankle): "
                            "the closed-form designs cannot turn the kick; solve the 3-D optimum instead "
                            "(kickverify solve --direction DEG)")
        return yaw[0], roll[0], roll[-1]

    def sole_pose(self, q):
        self.pin.forwardKinematics(self.model, self.data, self.C @ q)
        sole = self.pin.updateFramePlacement(self.model, self.data, self.leg.sole_id)
        return np.array(sole.translation), np.array(sole.rotation)

    def clearances(self, q, scenario, pose=None):
        """(lowest corner of the kicking foot's box above the floor, how far the box lies on its
        own side of the plane between the feet (:meth:`~kickverify.task.scenario.Scenario.feet_side`,
        the 3-D OCP's feet rule), the ball's distance outside the box less its radius), m.
        ``pose``: the sole's (p, R) at ``q`` if the caller has it. One pose of :meth:`clearances_along`."""
        p, R = self.sole_pose(q) if pose is None else pose
        return tuple(float(x[0]) for x in self.clearances_along(p[None, :], R[None, :, :], scenario))

    def clearances_along(self, P, R, scenario):
        """The three clearances of :meth:`clearances` for many sole poses at once (positions (n, 3),
        rotations (n, 3, 3)): arrays of the floor clearance, the feet rule's distance and the ball's gap."""
        corners = np.einsum("nij,kj->nki", R, scenario.kick_foot) + P[:, None, :]
        floor = corners[:, :, 2].min(axis=1) - self.floor
        n, c = scenario.feet_plane[:3], scenario.feet_plane[3]
        feet = (corners @ n).min(axis=1) - c
        lo, hi = scenario.kick_foot.min(axis=0), scenario.kick_foot.max(axis=0)
        local = np.einsum("nji,nj->ni", R, scenario.ball_centre - P)
        outside = local - np.minimum(np.maximum(local, lo), hi)
        ball = np.sqrt(np.einsum("ni,ni->n", outside, outside)) - scenario.ball.radius
        return floor, feet, ball

    def solve_turn(self, scenario, theta, knee, edge_offset=0.0):
        """The turn (§5): leg-coordinate offsets of the hip yaw, hip roll and ankle roll that
        point the foot along d, keep the sole level about its forward axis, and bring the striking
        edge's point ``edge_offset`` (m from its middle, along e_y) onto the vertical plane through
        the ball along d, at the pose (θ, k). Newton's method with a finite-difference Jacobian;
        SpecError if the joint ranges do not allow it."""
        iy, ir, ia = self.turn_coordinates()
        d, dl, c = scenario.direction, scenario.lateral_direction, scenario.ball_centre
        psi = math.atan2(d[1], d[0])
        base = self.pose(theta, knee, 0.0)

        def residual(x):
            q = base.copy()
            q[[iy, ir, ia]] += x
            self.pin.framesForwardKinematics(self.model, self.data, self.C @ q)
            R = np.array(self.data.oMf[self.leg.sole_id].rotation)
            toe = self.data.oMf[self.leg.contact_id]
            heading = math.atan2(R[1, 0], R[0, 0])
            point = np.array(toe.translation) + edge_offset * np.array(toe.rotation[:, 1])
            return np.array([math.remainder(heading - psi, 2 * math.pi), float(R[:, 2] @ dl), float((c - point) @ dl)])

        x = np.zeros(3)
        x[0] = psi  # a yaw axis along the vertical turns the foot by its angle
        f = residual(x)
        for _ in range(TURN_MAX_ITER):
            if np.linalg.norm(f) < TURN_TOL:
                break
            J = np.empty((3, 3))
            for j in range(3):
                h = np.zeros(3)
                h[j] = 1e-7
                J[:, j] = (residual(x + h) - f) / 1e-7
            x = x - np.linalg.solve(J, f)
            f = residual(x)
        else:
            raise SpecError(f"the kick cannot be turned to {scenario.direction_deg:+g} deg: the foot cannot be "
                            "pointed along the kick with the ball on its striking edge (no convergence)")
        turn = np.zeros(self.leg.nq)
        turn[[iy, ir, ia]] = x
        q = base + turn
        bad = [self.leg.joint_names[i] for i in (iy, ir, ia)
               if not self.leg.lower[i] + TURN_RANGE_MARGIN <= q[i] <= self.leg.upper[i] - TURN_RANGE_MARGIN]
        if bad:
            raise SpecError(f"the kick cannot be turned to {scenario.direction_deg:+g} deg: it would take "
                            f"{', '.join(bad)} out of range (hip yaw {x[0]:+.3f}, hip roll {x[1]:+.3f}, ankle roll "
                            f"{x[2]:+.3f} rad): aim the kick closer to straight ahead")
        return turn

    def terms(self, poses, e) -> _Terms:
        """(I1)'s m, b, g per pose, as actuator torques, signed by each group's direction of motion:
        m = A⁻ᵀ Cᵀ M(q) C e, b = A⁻ᵀ Cᵀ (rnea(q, C e, 0) − g(q)), g = A⁻ᵀ Cᵀ rnea(q, 0, 0) (C the
        coupling of the leg coordinates to the tree's). The tree's vectors are gathered pose by pose
        and mapped to the actuators in one product (the design calls this ~3000 times a search)."""
        pin, model, data, C = self.pin, self.model, self.data, self.C
        c = self.leg.actuation @ e
        sign = np.where(c >= 0.0, 1.0, -1.0)
        zero = np.zeros(model.nv)
        ev = C @ e
        tree = np.asarray(poses, float) @ C.T
        n = len(tree)
        mass, grav, cor = np.empty((n, model.nv)), np.empty((n, model.nv)), np.empty((n, model.nv))
        crba, rnea = pin.crba, pin.rnea
        for i in range(n):
            qt = tree[i]
            mass[i] = crba(model, data, qt) @ ev
            grav[i] = rnea(model, data, qt, zero, zero)
            cor[i] = rnea(model, data, qt, ev, zero)
        to_act = self.to_act @ C.T
        return _Terms(c=c, mu=(mass @ to_act.T) * sign, beta=((cor - grav) @ to_act.T) * sign,
                      gamma=(grav @ to_act.T) * sign)

    def line_poses(self, theta_a, theta_b, knee_offset, knee_rate) -> np.ndarray:
        """(n, nq) poses of the swing line (P1) every ``RANGE_STEP`` from θ_a to θ_b (rows as :meth:`pose`)."""
        n = max(2, int(math.ceil(abs(theta_b - theta_a) / RANGE_STEP)) + 1)
        thetas = np.linspace(theta_a, theta_b, n)
        return self.line_pose_array(thetas, knee_offset - knee_rate * thetas)

    def line_pose_array(self, thetas, knees) -> np.ndarray:
        """:meth:`pose` (turn 1, the swing line's twist) for arrays of θ and k at once."""
        thetas = np.asarray(thetas, float)
        q = self.leg.q_stance + np.outer(thetas, self.e_swing) + np.outer(np.asarray(knees, float) * np.ones_like(thetas), self.e_knee)
        if self.turned:
            q += self.turn + (thetas - self.theta_ref)[:, None] * self.twist
        return q

    def sole_height(self, q):
        return float(self.sole_pose(q)[0][2] - self.floor)

    def contact(self, q, scenario):
        """(edge point, toe rotation) of ``q``."""
        self.pin.framesForwardKinematics(self.model, self.data, self.C @ q)
        toe = self.data.oMf[self.leg.contact_id]
        return scenario.contact_point(toe.translation, toe.rotation[:, 1])

    def ball_gap_on_line(self, scenario, knee_offset, knee_rate):
        """θ ↦ |c − p(θ)| − r_b on the swing line (P1): the ball's gap to the striking edge's point
        nearest to it (:meth:`Scenario.contact_point`), as :meth:`contact` of :meth:`pose` computes it,
        with the contact frame alone placed (the first-contact search calls it ~200 000 times)."""
        pin, model, data, C = self.pin, self.model, self.data, self.C
        fid = self.leg.contact_id
        q_stance, e_swing, e_knee = self.leg.q_stance, self.e_swing, self.e_knee
        turned, turn, twist, theta_ref = self.turned, self.turn, self.twist, self.theta_ref
        c, r, half = scenario.ball_centre, scenario.ball.radius, scenario.half_width

        def gap(theta):
            q = q_stance + theta * e_swing + (knee_offset - knee_rate * theta) * e_knee
            if turned:
                q += turn + (theta - theta_ref) * twist
            pin.forwardKinematics(model, data, C @ q)
            toe = pin.updateFramePlacement(model, data, fid)
            p, e_y = toe.translation, toe.rotation[:, 1]
            s = min(max(float(np.dot(c - p, e_y)), -half), half)
            d = c - (p + s * e_y)
            return math.sqrt(float(d.dot(d))) - r

        return gap

    @property
    def floor(self):
        if not hasattr(self, "_floor"):
            self.pin.framesForwardKinematics(self.model, self.data, self.C @ self.leg.q_stance)
            self._floor = float(self.data.oMf[self.leg.sole_id].translation[2])
        return self._floor


def _margin(stall):
    return ENVELOPE_MARGIN * stall


def swing_constants(terms: _Terms, stall, no_load) -> tuple[float, float]:
    """(ω_∞, T) of (S2)–(S3) from the terms (I1) over the swing's range."""
    eps = _margin(stall)
    G = terms.gamma.max(axis=0) + eps
    Gl = terms.gamma.min(axis=0) - eps
    B = np.maximum(terms.beta.max(axis=0), 0.0)
    Bl = np.minimum(terms.beta.min(axis=0), 0.0)
    Mp = np.maximum(terms.mu.max(axis=0), 0.0)
    Mn = np.maximum((-terms.mu).max(axis=0), 0.0)
    c = np.abs(terms.c)
    moving = c > 1e-12
    if not moving.any():
        raise SpecError("no actuator group moves along the swing: check the robot's [kick] hip_pitch")
    omegas = []
    for a in np.flatnonzero(moving):
        w0 = no_load[a] / c[a]
        if G[a] >= stall[a]:
            raise SpecError(f"gravity on actuator group {a} ({G[a]:.3g} N m) reaches its stall torque "
                            f"{stall[a]:.3g} N m along the swing: the leg cannot swing there")
        # (w0/τ) B ω² + ω − w0 (1 − G/τ) = 0
        qa = w0 * B[a] / stall[a]
        rhs = w0 * (1.0 - G[a] / stall[a])
        omegas.append(rhs if qa < 1e-15 else (-1.0 + math.sqrt(1.0 + 4.0 * qa * rhs)) / (2.0 * qa))
    omega_inf = min(omegas)
    # the ω² terms at ω_∞
    Gh = G + B * omega_inf ** 2
    Glo = Gl + Bl * omega_inf ** 2
    if np.any(Gh >= stall) or np.any(Glo <= -stall):
        raise SpecError("gravity and the swing's centrifugal terms exceed an actuator group's stall torque")
    T = float(np.max(np.maximum(Mp * omega_inf / (stall - Gh), Mn * omega_inf / (stall + Glo))))
    if not T > 0.0:
        raise SpecError("the swing line loads no actuator group: check the robot's [kick] joints")
    return float(omega_inf), T


def continue_deceleration(terms: _Terms, stall, no_load, omega_k) -> float:
    """α_c of (C1): the least constant deceleration from ω_k inside every envelope."""
    eps = _margin(stall)
    c = np.abs(terms.c)
    G = terms.gamma.max(axis=0) + np.maximum(terms.beta.max(axis=0), 0.0) * omega_k ** 2 + eps
    upper = stall * (1.0 - c * omega_k / no_load)
    need = G - upper
    mu_min = terms.mu.min(axis=0)
    alpha = 0.0
    for a in np.flatnonzero(need > 0.0):
        if mu_min[a] <= 0.0:
            raise SpecError(f"past the impact actuator group {a} would need braking the swing cannot give: "
                            "lower theta_ext or move the ball")
        alpha = max(alpha, need[a] / mu_min[a])
    return float(alpha)


def brake_deceleration(terms: _Terms, stall, no_load, omega_ret) -> float:
    """α_b: the largest constant deceleration from ω_ret to rest inside every envelope."""
    eps = _margin(stall)
    c = np.abs(terms.c)
    Gh = terms.gamma.max(axis=0) + np.maximum(terms.beta.max(axis=0), 0.0) * omega_ret ** 2 + eps
    Gl = terms.gamma.min(axis=0) + np.minimum(terms.beta.min(axis=0), 0.0) * omega_ret ** 2 - eps
    Mp = np.maximum(terms.mu.max(axis=0), 0.0)
    Mn = np.maximum((-terms.mu).max(axis=0), 0.0)
    upper = np.where(c > 1e-12, stall * (1.0 - c * np.maximum(omega_ret, 0.0) / no_load), stall)
    limits = []
    for a in range(len(stall)):
        if Mp[a] > 0.0:  # decelerating lowers u: the braking torque τ_a bounds it
            limits.append((stall[a] + Gl[a]) / Mp[a])
        if Mn[a] > 0.0:  # decelerating raises u: the motoring bound does
            limits.append((upper[a] - Gh[a]) / Mn[a])
    alpha = min(limits) if limits else float("inf")
    if not alpha > 0.0 or not math.isfinite(alpha):
        raise SpecError("no braking is possible after the kick inside the actuators' envelopes")
    return float(alpha)


def rest_to_rest_acceleration(terms: _Terms, stall, no_load) -> float:
    """α of (R1) for a rest-to-rest move on u ∈ [0, 1] (peak speed √α)."""
    eps = _margin(stall)
    c = np.abs(terms.c)
    G = terms.gamma.max(axis=0) + eps
    Gl = terms.gamma.min(axis=0) - eps
    B = np.maximum(terms.beta.max(axis=0), 0.0)
    Bl = np.maximum(-terms.beta.min(axis=0), 0.0)
    mu_bar = np.maximum(np.abs(terms.mu.max(axis=0)), np.abs(terms.mu.min(axis=0)))
    alpha = float("inf")
    for a in range(len(stall)):
        if G[a] >= stall[a] or Gl[a] <= -stall[a]:
            raise SpecError(f"gravity on actuator group {a} reaches its stall torque along the kick")
        k2 = mu_bar[a] + B[a]
        k1 = stall[a] * c[a] / no_load[a]
        k0 = stall[a] - G[a]
        if k2 > 1e-15:
            s = (-k1 + math.sqrt(k1 * k1 + 4.0 * k2 * k0)) / (2.0 * k2)
        elif k1 > 0.0:
            s = k0 / k1
        else:
            s = float("inf")
        alpha = min(alpha, s * s)
        if mu_bar[a] + Bl[a] > 1e-15:
            alpha = min(alpha, (stall[a] + Gl[a]) / (mu_bar[a] + Bl[a]))
    if not (alpha > 0.0 and math.isfinite(alpha)):
        raise SpecError("the stance cannot be left or reached inside the actuators' envelopes")
    return alpha


# --------------------------------------------------------------------------------------------
# the design: one line (k_c, κ) -> its impact; the search; the trajectory
# --------------------------------------------------------------------------------------------

@dataclass
class _Candidate:
    knee_offset: float
    knee_rate: float
    theta_kick: float
    theta_pre: float
    omega_inf: float
    time_constant: float
    omega_kick: float
    exit_speed: float        #: ball's exit speed along the kick, m/s (impact model)
    distance: float          #: its closed-form travel, m
    reason: str = ""         #: why the line is not usable ("" if it is)
    yaw_rate: float = 0.0    #: κ_y of a directed kick's line (§5)
    twist: np.ndarray = None  #: the line's twist (§5), leg coordinates per rad of swing
    theta_ref: float = 0.0   #: θ_r: where the line passes the turned pose (its impact, §5)


def _first_contact(legx: _Leg, scenario, knee_offset, knee_rate):
    """θ_k: the first θ in (0, θ_hi] at which the striking edge touches the ball on line (P1)."""
    gap = legx.ball_gap_on_line(scenario, knee_offset, knee_rate)
    if gap(0.0) <= 0.0:
        return None
    lo = 0.0
    n = int(math.ceil(legx.theta_hi / CONTACT_STEP))
    for i in range(1, n + 1):
        hi = min(i * CONTACT_STEP, legx.theta_hi)
        if gap(hi) <= 0.0:
            while hi - lo > CONTACT_TOL:
                mid = 0.5 * (lo + hi)
                if gap(mid) <= 0.0:
                    hi = mid
                else:
                    lo = mid
            return hi
        lo = hi
    return None


def _swing_law(legx: _Leg, knee_offset, knee_rate, theta_kick):
    """(ω_∞, T, θ_pre, ω_k) of §1 for the line, iterated until its range covers the swing."""
    e = legx.direction(1.0, -knee_rate)
    theta_pre_guess = theta_kick - 0.5
    for _ in range(8):
        lo = max(min(theta_pre_guess - 0.02, 0.0), legx.theta_lo)
        terms = legx.terms(legx.line_poses(lo, theta_kick, knee_offset, knee_rate), e)
        w, T = swing_constants(terms, legx.stall, legx.no_load)
        f = SWING_SPEED_FRACTION
        theta_sw = w * T * (-math.log(1.0 - f) - f)
        theta_pre = max(min(theta_kick - theta_sw, 0.0), legx.theta_lo)
        if theta_pre >= lo - 1e-12:
            t_sw = envelope_swing_time(theta_kick - theta_pre, w, T)
            return w, T, theta_pre, w * (1.0 - math.exp(-t_sw / T))
        theta_pre_guess = theta_pre
    if legx.turned:  # a twisted line whose terms change too fast along it: not a usable line
        raise SpecError("the swing's range did not settle on this line")
    raise KickverifyError("the improved swing's range did not settle: a bug in kickverify")


def _check_line(legx: _Leg, knee_offset, knee_rate, theta_a, theta_b, scenario=None, theta_kick=None) -> str:
    """"" if the swing line keeps the knee in range and the sole above the floor over [θ_a, θ_b];
    for a turned kick (§5) also every corner of the foot's box above the floor clearance and on
    its side of the plane between the feet, and the box clear of the ball before θ_k."""
    for th in (theta_a, theta_b):
        k = knee_offset - knee_rate * th
        if not legx.knee_lo <= k <= legx.knee_hi:
            return f"knee offset {k:.3f} rad at theta = {th:.3f} rad outside its range"
    n = max(2, int(math.ceil((theta_b - theta_a) / 0.01)) + 1)
    thetas = np.linspace(theta_a, theta_b, n)
    poses = legx.line_pose_array(thetas, knee_offset - knee_rate * thetas)
    # the sole's pose sample by sample, up to the first one below the clearance (nothing past it counts)
    P, R = np.empty((n, 3)), np.empty((n, 3, 3))
    low = None
    for i in range(n):
        P[i], R[i] = legx.sole_pose(poses[i])
        if float(P[i, 2] - legx.floor) < SOLE_CLEARANCE:
            low = i
            break
    m = n if low is None else low + 1
    if not legx.boxed:
        return "" if low is None else f"sole below {SOLE_CLEARANCE * 1e3:g} mm clearance at theta = {thetas[low]:.3f} rad"
    # a turned kick: the box's checks at every sample so far, then the first sample that fails any,
    # reported as the checks come (the sole, a joint's range, the floor, the support foot, the ball)
    q, P, R, th = poses[:m], P[:m], R[:m], thetas[:m]
    out = (q < legx.leg.lower + TURN_RANGE_MARGIN) | (q > legx.leg.upper - TURN_RANGE_MARGIN)
    floor, feet, ball = legx.clearances_along(P, R, scenario)
    early = th < theta_kick - BALL_FREE_SWING if theta_kick is not None else np.zeros(m, bool)
    bad = out.any(axis=1) | (floor < SOLE_CLEARANCE) | (feet < FEET_MARGIN) | (early & (ball < 0.0))
    if low is not None:
        bad[low] = True
    if not bad.any():
        return ""
    i = int(np.argmax(bad))
    if i == low:
        return f"sole below {SOLE_CLEARANCE * 1e3:g} mm clearance at theta = {th[i]:.3f} rad"
    if out[i].any():
        return f"{legx.leg.joint_names[int(np.argmax(out[i]))]} out of range at theta = {th[i]:.3f} rad"
    if floor[i] < SOLE_CLEARANCE:
        return f"a corner of the turned foot below {SOLE_CLEARANCE * 1e3:g} mm clearance at theta = {th[i]:.3f} rad"
    if feet[i] < FEET_MARGIN:
        return f"the turned foot reaches the support foot at theta = {th[i]:.3f} rad"
    return f"the turned foot's box meets the ball before the edge does (theta = {th[i]:.3f} rad)"


def _evaluate(legx: _Leg, scenario, spec, knee_offset, knee_rate, yaw_rate=0.0) -> _Candidate:
    from kickverify.task.impact import impact_figures

    turn_pose = legx.turn_pose_angle
    bad = lambda why: _Candidate(knee_offset, knee_rate, math.nan, math.nan, math.nan, math.nan,  # noqa: E731
                                 math.nan, -math.inf, -math.inf, why, yaw_rate, legx.twist.copy(), legx.theta_ref)
    if legx.turned:  # the line passes the turned pose at its own impact: θ_r = θ_k, a fixed point (§5)
        legx.theta_ref = turn_pose
        for _ in range(TWIST_ITERATIONS):
            legx.set_twist(scenario, yaw_rate, knee_offset, knee_rate)
            theta_k = _first_contact(legx, scenario, knee_offset, knee_rate)
            if theta_k is None or abs(theta_k - legx.theta_ref) < TWIST_TOL:
                break
            legx.theta_ref = theta_k
    else:
        theta_k = _first_contact(legx, scenario, knee_offset, knee_rate)
    if theta_k is None:
        return bad(NO_CONTACT)
    try:
        w, T, theta_pre, omega_k = _swing_law(legx, knee_offset, knee_rate, theta_k)
    except SpecError as exc:
        return bad(str(exc))
    end = theta_k + _theta_ext(spec, omega_k) + (BRAKE_ALLOWANCE if legx.turned else 0.0)
    why = _check_line(legx, knee_offset, knee_rate, theta_pre, min(end, legx.theta_hi), scenario, theta_k)
    if why:
        return bad(why)
    q = legx.pose(theta_k, knee_offset - knee_rate * theta_k)
    v = legx.direction(1.0, -knee_rate) * omega_k
    imp = impact_figures(legx.robot, _ImpactAt(0.0), spec, q=q, v=v, scenario=scenario)
    return _Candidate(knee_offset, knee_rate, theta_k, theta_pre, w, T, omega_k,
                      float(imp.ball_exit_speed), float(imp.distance), "", yaw_rate, legx.twist.copy(), legx.theta_ref)


@dataclass
class _ImpactAt:
    impact_time: float


def impact_score(impact: str, exit_speed: float, distance: float) -> float:
    """What the impact placement maximises (§3, :data:`IMPACT_CRITERIA`): the exit speed along the
    kick, the closed-form distance, or (``"balanced"``) their product (−inf for a ball sent back)."""
    return {"ball-speed": exit_speed, "distance": distance,
            "balanced": exit_speed * distance if exit_speed > 0 else -math.inf}[impact]


def _edge_offsets(scenario):
    """§5: where a turned kick meets the ball on its striking edge, in the order tried: the
    ``EDGE_FRACTIONS`` of the way from its middle towards its inner end (the support foot's
    side), m along e_y."""
    inner = 1.0 if float((scenario.support_foot.mean(axis=0) - scenario.contact_stance)
                         @ scenario.lateral_axis_stance) > 0 else -1.0
    reach = max(scenario.half_width - EDGE_MARGIN, 0.0)
    return [inner * fraction * reach for fraction in EDGE_FRACTIONS]


def _theta_ext(spec, omega_k):
    if spec.t_ext is not None:
        return spec.t_ext * omega_k
    return DEFAULT_THETA_EXT if spec.theta_ext is None else spec.theta_ext


def _search(legx: _Leg, scenario, spec, impact: str, around=None) -> tuple[list, int]:
    """The usable lines (k_c, κ) (and κ_y for a directed kick, §5), best ``impact`` figure first
    (§3: grid, then pattern refinement around the best; ``around`` = (k_c, κ, κ_y): no grid, the
    last ``LOCAL_REFINE_STEPS`` refinements from that line), and the number of lines evaluated."""
    cache = {}
    def score(c):
        return impact_score(impact, c.exit_speed, c.distance)

    def ev(k, r, y=0.0):
        key = (round(k, 9), round(r, 9), round(y, 9))
        if key not in cache:
            cache[key] = _evaluate(legx, scenario, spec, k, r, y)
        return cache[key]

    grid_offsets, grid_rates = (LATERAL_KNEE_OFFSETS, LATERAL_KNEE_RATES) if legx.lateral else (KNEE_OFFSETS, KNEE_RATES)
    knee_rates = grid_rates if legx.i_knee is not None else (0.0,)
    knee_offsets = grid_offsets if legx.i_knee is not None else (0.0,)
    yaw_rates = YAW_RATES if legx.turned else (0.0,)
    if around is not None:
        best = ev(*around)
    if around is None or not math.isfinite(score(best)):
        around = None
        best = max((ev(k, r, y) for k in knee_offsets for r in knee_rates for y in yaw_rates), key=score)
    if not math.isfinite(best.exit_speed):
        reasons = sorted({c.reason for c in cache.values()})
        if all(r == NO_CONTACT or r.startswith("sole below") for r in reasons):
            raise SpecError(f"reach: the ball (ball_distance {spec.ball_distance:g} m, ball_radius {spec.ball_radius:g} m) "
                            f"lies beyond the leg's reach on every swing line of the improved design that keeps the "
                            f"sole {SOLE_CLEARANCE * 1e3:g} mm above the floor (knee offsets "
                            f"{KNEE_OFFSETS[0]:g} to {KNEE_OFFSETS[-1]:g} rad, knee rates {KNEE_RATES[0]:g} to "
                            f"{KNEE_RATES[-1]:g}): move the ball closer")
        raise SpecError(f"no swing line of the improved design meets the ball within the leg's limits "
                        f"({'; '.join(reasons[:3])}): move the ball closer or lower theta_ext")
    if legx.i_knee is not None:
        dk = grid_offsets[1] - grid_offsets[0]
        dr = grid_rates[1] - grid_rates[0]
        dy = YAW_RATES[1] - YAW_RATES[0] if legx.turned else 0.0
        # the 3 x 3 pattern in (k_c, κ), and (a directed kick) one step either way in κ_y
        pattern = [(i, j, 0) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
        if legx.turned:
            pattern += [(0, 0, -1), (0, 0, 1)]
        skip = REFINE_STEPS - LOCAL_REFINE_STEPS if around is not None else 0
        dk, dr, dy = dk / 2 ** skip, dr / 2 ** skip, dy / 2 ** skip
        for _ in range(REFINE_STEPS - skip):
            dk, dr, dy = dk / 2, dr / 2, dy / 2
            improved = True
            while improved:
                improved = False
                around = [ev(best.knee_offset + i * dk, best.knee_rate + j * dr, max(best.yaw_rate + m * dy, 0.0))
                          for i, j, m in pattern]
                top = max(around, key=score)
                if score(top) > score(best) + 1e-9:
                    best, improved = top, True
    others = sorted((c for c in cache.values() if c is not best and math.isfinite(score(c))), key=score, reverse=True)
    return [best, *others], len(cache)


@dataclass
class ImprovedKick:
    """The improved analytic kick: its plan, the trajectory and the figures the CLI prints."""

    plan: ImprovedPlan
    trajectory: KickTrajectory
    spec: KickSpec
    exit_speed: float            #: ball's exit speed along the kick, impact model, m/s
    distance: float              #: its closed-form travel along the kick, m
    effective_mass: float        #: kg, at impact along the contact normal
    lines_evaluated: int         #: swing lines (k_c, κ) the search evaluated
    impact: str = DEFAULT_IMPACT  #: the criterion the impact placement maximised (§3)
    ignored: tuple = ()          #: spec fields of the paper's design this design does not use
    turn: dict = field(default_factory=dict)  #: a directed kick's turn (§5): joint name -> rad (none by the group law)
    twist: dict = field(default_factory=dict)  #: its swing line's twist (§5): joint name -> rad per rad of swing
    slip_speed: float = 0.0            #: m/s: the striking point's velocity across the kick at impact
    kick_direction_deg: float = 0.0    #: ψ, where the ball is to go
    launch_direction_deg: float = 0.0  #: where the impact model sends it (the contact normal)
    swing_law: str = "line"            #: "line" ((S1), ``plan`` an ImprovedPlan) or "group" (§7, ``plan`` a group.GroupPlan)
    line_plan: ImprovedPlan = None     #: the line design the group law started from (swing_law "group")
    swing_law_note: str = ""           #: why the group law was not used ("" if it was, or not tried)

    def figures(self) -> dict:
        p = self.plan
        if self.swing_law == "group":
            line = self.line_plan
            return dict(
                design="improved", **p.figures(), line_theta_kick=line.theta_kick, line_omega_kick=line.omega_kick,
                line_omega_inf=line.omega_inf, line_time_constant=line.time_constant,
                impact_foot_speed=self.trajectory.impact_foot_speed, ball_exit_speed=self.exit_speed,
                distance=self.distance, effective_mass=self.effective_mass, lines_evaluated=self.lines_evaluated,
                impact=self.impact, ignored=list(self.ignored), kick_direction_deg=self.kick_direction_deg,
                launch_direction_deg=self.launch_direction_deg, turn=dict(self.turn), twist={},
                slip_speed=self.slip_speed, kicking_foot=self.trajectory.parameters.get("kicking_foot"))
        b = p.phase_boundaries
        return dict(swing_law="line", swing_law_note=self.swing_law_note,
            design="improved", theta_kick=p.theta_kick, theta_pre=p.theta_pre, theta_swing=p.theta_swing,
            theta_ret=p.theta_ret, theta_post=p.theta_post, theta_ext=p.theta_ext,
            knee_kick=p.knee_kick, knee_pre=p.knee_pre, knee_post=p.knee_post, knee_offset=p.knee_offset,
            knee_rate=p.knee_rate, omega_inf=p.omega_inf, time_constant=p.time_constant,
            omega_kick=p.omega_kick, omega_ret=p.omega_ret, alpha_continue=p.alpha_continue,
            alpha_brake=p.alpha_brake, alpha_prepare=[float(a) for a in p.prepare_alphas], alpha_return=[float(a) for a in p.return_alphas],
            prepare_via_line=p.prepare_via_line, return_via_line=p.return_via_line,
            t_pre=b[1] - b[0], t_swing=b[2] - b[1], t_ext=b[3] - b[2], t_ret=b[4] - b[3], t_kick=p.t_kick,
            f_gait=p.f_gait, t_impact=p.t_impact, impact_foot_speed=self.trajectory.impact_foot_speed,
            ball_exit_speed=self.exit_speed, distance=self.distance, effective_mass=self.effective_mass,
            lines_evaluated=self.lines_evaluated, impact=self.impact, ignored=list(self.ignored),
            kick_direction_deg=self.kick_direction_deg, launch_direction_deg=self.launch_direction_deg,
            turn=dict(self.turn), twist=dict(self.twist), slip_speed=self.slip_speed, kicking_foot=self.trajectory.parameters.get("kicking_foot"),
        )


_PAPER_ONLY = ("hip_height", "omega_kick", "torque_hip", "inertia_leg", "knee_flex")


def generate(robot, spec: KickSpec | None = None, impact: str = DEFAULT_IMPACT, swing_law: str = "auto") -> ImprovedKick:
    """The improved analytic kick of ``spec`` on ``robot`` (module docstring) as a KickTrajectory.

    ``swing_law`` (:data:`SWING_LAWS`): ``"auto"`` swings a directed or lateral kick by the group
    law of §7 (:mod:`kickverify.analytic.group`) where it is built and scores higher than the line
    law, and a kick straight ahead by the line law in the sagittal plane; ``"line"`` by the line
    law (S1) always; ``"group"`` as ``"auto"``, and a kick straight ahead too by the group law
    from the leg turned to 0° where it scores higher (a 3-D kick: the hip yaw and roll swing, so
    only the 3-D optimum, ``plane="3d"``, bounds it).
    SpecError (one line) if no swing line meets the ball within the leg's limits."""
    from kickverify.task.impact import impact_figures

    spec = spec or KickSpec()
    if impact not in IMPACT_CRITERIA:
        raise SpecError(f"impact criterion {impact!r}: use one of {', '.join(IMPACT_CRITERIA)}")
    check_swing_law(swing_law)
    ignored = tuple(n for n in _PAPER_ONLY if getattr(spec, n) not in (None, 0.0))
    if spec.on_the_way != KickSpec().on_the_way:
        ignored += ("on_the_way",)
    if spec.envelope_fraction != KickSpec().envelope_fraction:
        ignored += ("envelope_fraction",)
    if spec.theta_ext is not None and spec.theta_ext < 0.0:
        raise SpecError(f"theta_ext = {spec.theta_ext:g} rad must be >= 0")
    if spec.t_ext is not None and spec.t_ext < 0.0:
        raise SpecError(f"t_ext = {spec.t_ext:g} s must be >= 0")
    legx = _Leg(robot, lateral=spec.lateral)
    scenario = Scenario.of(robot, spec)
    if spec.lateral:  # §6: the side edge, the hip roll swinging out; the feet rule by the box checks
        from kickverify.task.scenario import needs_other_leg

        if needs_other_leg(robot, spec):
            raise SpecError(f"kick_direction_deg = {spec.kick_direction_deg:g} is to the inside of {robot.kick.foot}: "
                            "a lateral kick is struck with the outer edge of the foot on its side; kick with the other "
                            "leg (robot.mirrored_kick(); on the command line --leg auto)")
        candidates, n_lines = _search(legx, scenario, spec, impact)
        plan = _first_plan(legx, spec, candidates, scenario)
    elif scenario.directed:
        from kickverify.task.scenario import kicks_outward

        if kicks_outward(robot, spec):
            raise SpecError(f"kick_direction_deg = {spec.kick_direction_deg:g} is to the outside of {robot.kick.foot}: "
                            "its turned foot would pass through the support foot; kick with the other leg "
                            "(robot.mirrored_kick(); on the command line --leg auto)")
        # §5: the ball met as far towards the edge's inner end (the support foot's side) as the leg allows
        n_lines, errors = 0, []
        for offset in _edge_offsets(scenario):
            try:
                candidates, n = _turned_search(legx, scenario, spec, impact, offset)
                n_lines += n
                plan = _first_plan(legx, spec, candidates[:PLAN_TRIES], scenario)
                break
            except SpecError as exc:
                errors.append(exc)
        else:
            raise errors[-1]
    else:
        candidates, n_lines = _search(legx, scenario, spec, impact)
        plan = _first_plan(legx, spec, candidates, scenario)
    gplan, note = None, ""
    if legx.boxed and swing_law != "line":  # §7: the group law from this line design
        from kickverify.analytic import group

        gplan, note = group.improve(legx, scenario, spec, impact, plan)
    elif swing_law == "group":  # §7 straight ahead: from the leg turned to 0°
        gplan, note = _straight_group(legx, scenario, spec, impact, plan)
    if gplan is not None:
        traj = _group_trajectory(legx, gplan, spec)
        q_kick, v_kick = gplan.q_kick, gplan.v_kick
    else:
        traj = _trajectory(legx, plan, spec)
        q_kick = legx.pose(plan.theta_kick, plan.knee_kick)
        v_kick = legx.direction(1.0, -plan.knee_rate) * plan.omega_kick
    imp = impact_figures(robot, traj, spec, q=q_kick, v=v_kick, scenario=scenario)
    traj.impact_foot_speed = float(imp.foot_speed_kick)
    traj.parameters["impact_foot_velocity"] = [float(x) for x in imp.foot_velocity]
    turn, twist, slip = {}, {}, 0.0
    if legx.boxed:
        iy, ir, ia = legx.turn_coordinates()
        names = legx.leg.joint_names
        if legx.turned:
            turn = {names[i]: float(legx.turn[i]) for i in (iy, ir, ia)}
            twist = {names[i]: float(legx.twist[i]) for i in (iy, ir, ia)}
        slip = float(scenario.lateral_direction @ legx.point_jacobian(q_kick, scenario) @ v_kick)
        lateral = scenario.edge_offset(*_toe(legx, q_kick))
        if abs(lateral) > scenario.half_width - EDGE_MARGIN + 1e-9:
            raise SpecError(f"the {'lateral' if legx.lateral else 'turned'} kick meets the ball {lateral * 1e3:+.1f} mm from the middle of the striking "
                            f"edge, within {EDGE_MARGIN * 1e3:g} mm of its end: "
                            + ("move the ball along the edge (ball_lateral)" if legx.lateral else "aim closer to straight ahead"))
        if legx.turned and gplan is None:  # the group law (§7) has no turn of its own: its pose is the NLP's
            traj.parameters["turn"] = turn
            traj.parameters["twist"] = twist
            traj.parameters["theta_ref"] = float(legx.theta_ref)
        traj.parameters["edge_offset"] = float(lateral)
    return ImprovedKick(plan=plan if gplan is None else gplan, trajectory=traj, spec=spec,
                        exit_speed=float(imp.ball_exit_speed),
                        distance=float(imp.distance), effective_mass=float(imp.effective_mass),
                        lines_evaluated=n_lines, impact=impact, ignored=ignored, turn=turn if gplan is None else {},
                        twist=twist if legx.turned and gplan is None else {}, slip_speed=slip if legx.boxed else 0.0,
                        kick_direction_deg=float(spec.kick_direction_deg),
                        launch_direction_deg=float(np.degrees(np.arctan2(imp.normal[1], imp.normal[0]))),
                        swing_law="line" if gplan is None else "group", line_plan=None if gplan is None else plan,
                        swing_law_note=note)


def check_swing_law(swing_law: str) -> None:
    """SpecError (one line) unless ``swing_law`` is one of :data:`SWING_LAWS`; the chain, the gate
    and the report ask before any work."""
    if swing_law not in SWING_LAWS:
        raise SpecError(f"swing law {swing_law!r}: use one of {', '.join(SWING_LAWS)}")


def _straight_group(legx: _Leg, scenario, spec, impact: str, plan: ImprovedPlan):
    """§7 for a kick straight ahead: (the group plan, "") where it scores higher by ``impact`` than
    the sagittal line design ``plan``, else (None, why); ``legx`` is left turned for the group plan
    and as it was otherwise. The group law starts from the line design of the leg turned to 0° (§5
    with d straight ahead: the striking edge's inner half on the ball, the foot led by the hip yaw
    and roll), as for a directed kick; the hip yaw, hip roll and ankle roll then swing too."""
    from kickverify.analytic import group
    from kickverify.task.impact import impact_figures

    if legx.i_knee is None:
        return None, "the leg has no knee"
    def score(f):
        return impact_score(impact, f.ball_exit_speed, f.distance)

    robot = legx.robot
    line = impact_figures(robot, _trajectory(legx, plan, spec), spec, q=legx.pose(plan.theta_kick, plan.knee_kick),
                          v=legx.direction(1.0, -plan.knee_rate) * plan.omega_kick, scenario=scenario)
    saved = (legx.turn.copy(), legx.twist.copy(), legx.theta_ref, legx.turn_pose_angle)
    gplan, note = None, "the leg cannot be turned to 0 deg with the ball on its striking edge"
    try:
        for offset in _edge_offsets(scenario):
            try:
                candidates, _ = _turned_search(legx, scenario, spec, impact, offset)
                turned_plan = _first_plan(legx, spec, candidates[:PLAN_TRIES], scenario)
            except SpecError:
                continue
            gplan, note = group.improve(legx, scenario, spec, impact, turned_plan)
            break
    except SpecError as exc:
        gplan, note = None, str(exc)
    if gplan is not None:
        f = impact_figures(robot, _group_trajectory(legx, gplan, spec), spec, q=gplan.q_kick, v=gplan.v_kick,
                           scenario=scenario)
        if score(f) > score(line) * (1.0 + group.SCORE_GAIN):
            return gplan, ""
        gplan, note = None, "it scores no higher than the line straight ahead"
    legx.turn, legx.twist, legx.theta_ref, legx.turn_pose_angle = saved
    return None, note


def _first_plan(legx: _Leg, spec, candidates, scenario) -> ImprovedPlan:
    """The plan of the best line whose continue, braking and return fit the leg's limits."""
    first_error = None
    for best in candidates:
        try:
            return _plan(legx, spec, best, scenario)
        except SpecError as exc:
            first_error = first_error or exc
    raise first_error


def _toe(legx: _Leg, q):
    """(contact frame position, its lateral axis e_y) at ``q``."""
    legx.pin.framesForwardKinematics(legx.model, legx.data, legx.C @ q)
    toe = legx.data.oMf[legx.leg.contact_id]
    return np.array(toe.translation), np.array(toe.rotation[:, 1])


def _turned_search(legx: _Leg, scenario, spec, impact: str, edge_offset: float = 0.0) -> tuple[list, int]:
    """§5: the turn solved at the impact pose of the best line, the lines searched again with it,
    until the impact pose settles (the turn moves where the edge meets the ball, which moves the
    impact pose a little)."""
    theta_g, knee_g = TURN_GUESS
    total, around = 0, None
    for _ in range(TURN_ITERATIONS):
        legx.turn = np.zeros(legx.leg.nq)
        legx.twist = np.zeros(legx.leg.nq)
        legx.theta_ref = legx.turn_pose_angle = theta_g
        legx.turn = legx.solve_turn(scenario, theta_g, knee_g, edge_offset)
        candidates, n = _search(legx, scenario, spec, impact, around)
        total += n
        best = candidates[0]
        around = (best.knee_offset, best.knee_rate, best.yaw_rate)
        knee_k = best.knee_offset - best.knee_rate * best.theta_kick
        moved = abs(best.theta_kick - theta_g) + abs(knee_k - knee_g)
        theta_g, knee_g = best.theta_kick, knee_k
        if moved < TURN_POSE_TOL:
            break
    return candidates, total


def _plan(legx: _Leg, spec, best: _Candidate, scenario=None) -> ImprovedPlan:
    k_c, kappa, theta_k = best.knee_offset, best.knee_rate, best.theta_kick
    if legx.turned:
        legx.twist, legx.theta_ref = best.twist.copy(), best.theta_ref
    e = legx.direction(1.0, -kappa)
    stall, no_load = legx.stall, legx.no_load
    omega_k = best.omega_kick
    theta_ext = _theta_ext(spec, omega_k)
    # continue (C1)
    terms_c = legx.terms(legx.line_poses(theta_k, theta_k + theta_ext, k_c, kappa), e)
    alpha_c = continue_deceleration(terms_c, stall, no_load, omega_k)
    if spec.t_ext is not None:  # the continue lasts t_ext: θ_ext = ω_k t_ext − α_c t_ext²/2
        if omega_k - alpha_c * spec.t_ext <= 0.0:
            raise SpecError(f"t_ext = {spec.t_ext:g} s: the leg would stop before it ends; lower t_ext")
        theta_ext = omega_k * spec.t_ext - 0.5 * alpha_c * spec.t_ext ** 2
    # brake, iterated until the range its bound is taken over covers it
    span = 0.3
    for _ in range(10):
        st = swing_states(theta_k, best.omega_inf, best.time_constant, best.theta_pre, theta_ext, alpha_c, 1.0)
        theta_ret, omega_ret = st["theta_ret"], st["omega_ret"]
        terms_b = legx.terms(legx.line_poses(theta_ret, theta_ret + span, k_c, kappa), e)
        alpha_b = brake_deceleration(terms_b, stall, no_load, omega_ret)
        st = swing_states(theta_k, best.omega_inf, best.time_constant, best.theta_pre, theta_ext, alpha_c, alpha_b)
        if st["theta_post"] <= theta_ret + span:
            break
        span = st["theta_post"] - theta_ret + 0.02
    else:
        raise KickverifyError("the improved design's braking range did not settle: a bug in kickverify")
    theta_post = st["theta_post"]
    if theta_post > legx.theta_hi:
        what = "hip roll's outward" if legx.lateral else "hip's forward"
        raise SpecError(f"joint limit: the kick would swing to theta_post = {theta_post:.4f} rad, beyond the {what} "
                        f"range {legx.theta_hi + HIP_RANGE_MARGIN:.4f} rad: lower theta_ext or move the ball closer")
    why = _check_line(legx, k_c, kappa, best.theta_pre, theta_post, scenario)
    if why:
        raise SpecError(f"the improved kick's swing line fails past the impact ({why}): lower theta_ext")
    # prepare and return: straight where the sole stays above the floor, else by the swing line
    alphas, via = {}, {}
    knee_lift = legx.lift_knee(scenario) if legx.turned else None
    lifted = ("lift",) if knee_lift is not None else ()
    for part in ("prepare", "return"):
        for via_line in ((False, True, *lifted) if part == "prepare" else (False, True, "start", *lifted)):
            pre, ret = waypoints(best.theta_pre, theta_post, k_c, kappa, via.get("prepare", via_line), via_line,
                                 legx.turned, legx.theta_ref, knee_lift or 0.0)
            moves = pre if part == "prepare" else ret
            try:
                alphas[part] = [_move_acceleration(legx, a, b, scenario, ball=part == "prepare") for a, b in moves]
            except _BelowFloor:
                continue
            via[part] = via_line
            break
        else:
            raise SpecError(f"the improved kick's {part} would take the sole below the floor or the knee out of its "
                            f"range{', the foot into the support foot or the ball' if legx.turned else ''}: move the "
                            "ball or lower theta_ext")
    return build_plan(theta_k, k_c, kappa, best.omega_inf, best.time_constant, best.theta_pre, theta_ext,
                      alpha_c, alpha_b, alphas["prepare"], alphas["return"], via["prepare"], via["return"],
                      turned=legx.turned, theta_ref=legx.theta_ref, knee_lift=knee_lift or 0.0)


class _BelowFloor(Exception):
    pass


def _move_acceleration(legx: _Leg, start, end, scenario=None, ball=True) -> float:
    """α of (R1) for the rest-to-rest move from (θ, k, s) ``start`` to ``end``; _BelowFloor if the
    straight line takes the sole below the floor or the knee out of its range, or (a turned kick,
    §5) any corner of the foot's box below the floor or past the plane between the feet, or
    (``ball``: before the impact) the box into the ball."""
    (th0, k0, s0, w0), (th1, k1, s1, w1) = start, end
    us = np.linspace(0.0, 1.0, LINE_SAMPLES + 1)
    poses = [legx.pose(th0 + u * (th1 - th0), k0 + u * (k1 - k0), s0 + u * (s1 - s0), w0 + u * (w1 - w0)) for u in us]
    return straight_move_acceleration(legx, poses, legx.direction(th1 - th0, k1 - k0, s1 - s0, w1 - w0), scenario, ball)


def straight_move_acceleration(legx: _Leg, poses, e, scenario=None, ball=True) -> float:
    """α of (R1) for a rest-to-rest move through ``poses`` (the LINE_SAMPLES + 1 poses of a straight
    joint-space line, d pose / du = ``e``); _BelowFloor where a pose takes the sole below the floor or
    the knee out of its range, or (a turned or lateral kick) any corner of the foot's box below the
    floor or past the plane between the feet, or (``ball``: before the impact) the box into the ball,
    or any joint out of its range. Used by the line plan and the group law's (§7)."""
    i_knee = legx.i_knee
    for q in poses[1:-1]:
        sole = legx.sole_pose(q)
        if float(sole[0][2] - legx.floor) < -1e-6:
            raise _BelowFloor
        if i_knee is not None and not legx.leg.lower[i_knee] <= q[i_knee] <= legx.leg.upper[i_knee]:
            raise _BelowFloor  # the knee offset within knee_lo/hi less their margins: its whole range
        if legx.boxed:
            floor, feet, gap = legx.clearances(q, scenario, sole)
            if floor < -1e-6 or feet < FEET_MARGIN or (ball and gap < 0.0):
                raise _BelowFloor
    if legx.boxed and any(((q < legx.leg.lower) | (q > legx.leg.upper)).any() for q in poses):
        raise _BelowFloor
    return rest_to_rest_acceleration(legx.terms(poses, e), legx.stall, legx.no_load)


def check_limits(legx: _Leg, t, Q, V, T, what: str) -> None:
    """The envelope of every group and every range at every sample of a design's trajectory (a
    failure is a bug: the bounds are by construction): KickverifyError naming ``what``."""
    leg = legx.leg
    tau_act = T @ legx.to_act.T
    speed = V @ leg.actuation.T
    for a, act in enumerate(leg.actuators):
        excess = envelope_excess(tau_act[:, a], act.stall_torque, act.no_load_speed, speed[:, a])
        if excess > 1e-6:
            i = int(np.argmax(np.maximum(tau_act[:, a] - act.stall_torque * np.minimum(1, 1 - speed[:, a] / act.no_load_speed),
                                         -act.stall_torque * np.minimum(1, 1 + speed[:, a] / act.no_load_speed) - tau_act[:, a])))
            raise KickverifyError(f"{what} leaves {act.name}'s envelope by {excess:.2%} of stall at "
                                  f"t = {t[i]:.3f} s: a bug in kickverify")
    bad = (Q < leg.lower - 1e-9) | (Q > leg.upper + 1e-9)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise KickverifyError(f"{what} takes {leg.joint_names[j]} to {Q[i, j]:.4f} rad, outside its range: "
                              "a bug in kickverify")


def _trajectory(legx: _Leg, plan: ImprovedPlan, spec) -> KickTrajectory:
    leg, kin = legx.leg, legx.kin
    rate = spec.rate_hz
    n = int(math.floor(plan.t_kick * rate + 1e-9)) + 1
    t = np.arange(n) / rate
    if t[-1] < plan.t_kick - 1e-12:
        t = np.append(t, plan.t_kick)
    th, thd, thdd, k, kd, kdd = plan.sample_array(t)
    nq = leg.nq
    Q = np.tile(leg.q_stance, (len(t), 1))
    V, A, T = (np.zeros((len(t), nq)) for _ in range(3))
    Q += np.outer(th, legx.e_swing) + np.outer(k, legx.e_knee)
    V += np.outer(thd, legx.e_swing) + np.outer(kd, legx.e_knee)
    A += np.outer(thdd, legx.e_swing) + np.outer(kdd, legx.e_knee)
    if legx.turned:  # §5: the turn fraction s(t) times the turn
        s, sd, sdd, w, wd, wdd = plan.sample_turn_array(t)
        Q += np.outer(s, legx.turn) + np.outer(w, legx.twist)
        V += np.outer(sd, legx.turn) + np.outer(wd, legx.twist)
        A += np.outer(sdd, legx.turn) + np.outer(wdd, legx.twist)
    for i in range(len(t)):
        T[i] = kin.torques(Q[i], V[i], A[i])
    check_limits(legx, t, Q, V, T, "the improved kick")
    params = dict(spec.to_dict())
    params.update(design="improved", theta_kick=plan.theta_kick, knee_kick=plan.knee_kick,
                  knee_offset=plan.knee_offset, knee_rate=plan.knee_rate, omega_inf=plan.omega_inf,
                  time_constant=plan.time_constant, omega_kick=plan.omega_kick, theta_pre=plan.theta_pre,
                  theta_post=plan.theta_post, kicking_foot=legx.robot.kick.foot, phase_labels_meaning=(
                      "prepare: rest to rest from the stance to the swing's start; swing: envelope law (S1) to "
                      "the impact; continue: theta_ext past it; return: brake to rest, then rest to rest to the stance"))
    return KickTrajectory(t=t, joint_names=list(leg.joint_names), q=Q, v=V, a=A, tau=T, phase=plan.phase_index(t),
                          phase_labels=list(PHASE_LABELS), phase_boundaries=[float(b) for b in plan.phase_boundaries],
                          impact_time=float(plan.t_impact), impact_foot_speed=float("nan"),
                          source="analytic-improved", robot=legx.robot.name, parameters=params)



def _group_trajectory(legx: _Leg, plan, spec) -> KickTrajectory:
    """The group law's plan (§7) at ``spec.rate_hz``, checked as :func:`_trajectory` checks its own."""
    from kickverify.analytic import group

    t, Q, V, A, T = group.trajectory_arrays(legx, plan, spec.rate_hz)
    params = dict(spec.to_dict())
    params.update(design="improved", swing_law="group", group_W=[float(w) for w in plan.W],
                  group_T=[float(x) for x in plan.T], swing_time=float(plan.swing_time),
                  speed_scale=float(plan.speed_scale), kicking_foot=legx.robot.kick.foot, phase_labels_meaning=(
                      "prepare: rest to rest from the stance to the swing's start; swing: every actuator group on "
                      "its own envelope law (G1) to the impact; continue: theta_ext past it along the impact "
                      "velocity; return: brake to rest, then rest to rest to the stance"))
    return KickTrajectory(t=t, joint_names=list(legx.leg.joint_names), q=Q, v=V, a=A, tau=T, phase=plan.phase_index(t),
                          phase_labels=list(PHASE_LABELS), phase_boundaries=[float(b) for b in plan.phase_boundaries],
                          impact_time=float(plan.t_impact), impact_foot_speed=float("nan"),
                          source="analytic-improved", robot=legx.robot.name, parameters=params)
