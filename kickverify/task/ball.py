"""The ball and the turf as a task sees them: parameters, contact constants, closed forms.

No simulator here: :mod:`kickverify.sim.ball` builds the MuJoCo ball and turf from these
parameters and measures them. The physics and the sources of every figure:


One concept: a FIFA size-5 ball (RoboCup AdultSize) that bounces with a chosen coefficient of
restitution and rolls out on turf with a chosen deceleration, at physics timesteps of 1 ms and
0.5 ms alike. Sources are ``shared/reference/nimbro_op2x/FACTS.md`` (table "Gait and ball"),
marked [O] where a source states the figure and [I] where it is inferred here.

Parameters (defaults of :class:`BallParams`)
--------------------------------------------
- radius 0.11 m, mass 0.43 kg: circumference 68-70 cm (r = 0.108-0.111 m), 410-450 g [O].
- inertia: thin hollow sphere, I = (2/3) m r^2 = 3.469e-3 kg m^2, written as an explicit
  ``<inertial>`` so MuJoCo does not fill the sphere with uniform density (that would give 2/5).
- restitution e = 0.8. Range from FIFA: dropped 2 m on steel it must rebound 1.15-1.65 m, so
  e = sqrt(h_r/h_d) = 0.76-0.91 [O/I]. On a foot or on turf the effective value is lower than on
  steel (both deform and dissipate), so the default sits at the low end of the range [I].
  One value serves ball-foot and ball-ground contacts: the ball geom has ``priority`` 1, so every
  contact the ball makes (robot geoms included) uses the ball's contact parameters.
- contact duration T_c = 10 ms: football impacts on a foot or a hard surface last about 8-12 ms
  [I, typical literature values]; it also spans 10 steps at 1 ms and 20 at 0.5 ms.
- sliding friction mu = 0.5 (ball on turf) [I]: no turf figure is published in our sources;
  measured ball-on-leather friction of nine match balls is 0.37-0.62 (Proceedings 2020, 49, 92).
- rolling deceleration a_roll = 0.6 m/s^2: EN 12234 (45 deg ramp, 1 m drop, 5-12 m of roll)
  gives about 0.5-1.2 m/s^2 [I]; the default is a fast, well-kept pitch near the low end.

Normal contact: a linear spring-damper, and what MuJoCo makes of it
---------------------------------------------------------------
MuJoCo's constraint solver drives the contact's relative normal acceleration towards
a_ref = -B v - K imp x, and for a single contact the outcome is a = imp a_ref + (1 - imp) a_0
(a_0 the unconstrained acceleration, x the penetration, v its rate). With ``solimp`` dmin = dmax
= imp constant and ``solref`` in the direct form (-k, -c), MuJoCo sets K = k/imp^2, B = c/imp,
so a = -c v - k x + (1 - imp) a_0: a mass-normalised linear spring-damper (k in 1/s^2, c in 1/s,
independent of the colliding masses) plus a 1 % leak of the free acceleration (imp = 0.99).
With w0 = sqrt(k), zeta = c / (2 w0), wd = w0 sqrt(1 - zeta^2), a contact that starts at x = 0
with speed v0 follows x(t) = (v0/wd) exp(-zeta w0 t) sin(wd t).

- If the contact could pull (tension allowed), it would end at x = 0, wd t = pi, and
  e = exp(-zeta pi / sqrt(1 - zeta^2)): the textbook relation.
- MuJoCo's contact only pushes: it ends when the force k x + c v reaches zero, earlier, at
  wd t = pi - 2 phi with tan(phi) = zeta / sqrt(1 - zeta^2); there the speed is exactly
  -v0 exp(-zeta w0 t), so  e = exp(-(zeta/sqrt(1-zeta^2)) (pi - 2 phi))  (valid for
  zeta < 1/sqrt(2), i.e. e > exp(-pi/2) = 0.208), and T_c = (pi - 2 phi)/wd.
  For e = 0.8 this gives zeta = 0.0744 (the textbook zeta, 0.0709, would give e = 0.808 in a
  pushing-only contact). :func:`damping_ratio_for_restitution` inverts the relation; w0 then
  follows from T_c: w0 = 300.1 rad/s, k = 9.006e4 1/s^2, c = 44.6 1/s (solref -90063 -44.63).
Measured (:func:`measure_restitution`, elliptic cone, implicitfast): the mean COR over drops of
0.9-1.1 m is 0.798 at 1 ms and 0.798 at 0.5 ms, but the step at which the contact is first seen
lands anywhere within one step of the true touch-down, and the spring then starts already
compressed by up to v h: a single drop scatters over 0.787-0.817 at 1 ms (1.0 m: 0.817) and over
0.791-0.804 at 0.5 ms (1.0 m: 0.797). From 2 m the ball rebounds 1.27 m (0.5 ms), inside FIFA's
1.15-1.65 m.

Rolling resistance: why not MuJoCo's condim 6
---------------------------------------------
Rolling resistance is a torque tau = mu_r N opposing the ball's rolling (mu_r a length, as in
MuJoCo's rolling friction). For a rolling ball (v = w r) with I = kappa m r^2,
m a = F and I dw/dt = -F r - mu_r N give  a_roll = mu_r g / (r (1 + kappa)),  so
mu_r = (1 + kappa) a_roll r / g = (5/3) 0.6 0.11 / 9.81 = 0.01121 m for the defaults.
MuJoCo's native rolling friction (condim 6) meets a_roll exactly while the ball rolls, but it
shares one friction cone with sliding friction, weighting angular against linear slip: while the
kicked ball still slides, the rolling torque takes a large part of the cone. Measured for a 3 m/s
launch at 1 ms: stopping distance 3.20 m (elliptic cone) and 3.81 m (pyramidal) against 2.87 m
from the closed form below, +11 % and +33 %. So the ball geom uses condim 3 (normal and sliding
friction only) and :class:`TurfResistance` applies tau = mu_r N (N the ball-floor normal force of
the last step) as an external torque through ``data.xfrc_applied``, opposing the ball's angular
velocity about the floor's tangent axes: MuJoCo's own rolling-friction law, outside the cone.
The replay must call :meth:`TurfResistance.apply` before every ``mj_step``. Measured with it
(:func:`measure_roll`, 3 m/s launch): 2.880 m at 1 ms and 2.874 m at 0.5 ms against 2.867 m
(+0.4 %, +0.25 %), either cone; spin-up 1.800 m/s = (3/5) v0 without the torque.

Noticed and left alone: while the ball slides fast, MuJoCo's soft friction rows push on the
normal too, so the ball hops by up to 0.4 mm (1 ms) in short, 20 N pulses that average to m g,
and the sliding deceleration comes out 1-4 % below mu g. No air drag is modelled (at 10 m/s a
ball loses about 1.3 m/s^2 to drag; EN 12234's figure covers drag at roll-out speeds only).

Slide, then roll (closed form)
------------------------------
A ball launched at v0 without spin slides: friction mu N decelerates it (mu g) and spins it up;
the rolling torque mu_r N also acts against the spin as soon as there is any. About the contact
point the friction force has no moment, so the angular momentum L = m r v + I w changes only by
-mu_r N t. Rolling starts when v = w r:
  t_s = v0 / (g (mu + (mu - mu_r/r)/kappa)),  v1 = v0 - mu g t_s,  x_s = v0 t_s - mu g t_s^2 / 2,
then the ball rolls out at a_roll: t_r = v1/a_roll, x_r = v1^2 / (2 a_roll).
Without rolling torque while sliding (mu_r -> 0 in that stage) angular momentum about the contact
point is conserved, m r v0 = (m r^2 + I) v1/r, so v1 = v0/(1 + kappa) = (3/5) v0 for the hollow
sphere and t_s = (2/5) v0/(mu g). With it, v1 = 0.544 v0 for the defaults.

Flight, bounces, slide and roll (closed form)
---------------------------------------------
:func:`launch_distance` (and :func:`launch_stages`, the same numbers split into stages): the
horizontal distance from launch to rest of the resting ball launched with horizontal speed
v_h >= 0, vertical speed v_z (either sign) and spin w0_spin >= 0 in the rolling sense
(w0_spin r <= v_h), on the turf of :mod:`kickverify.sim.ball`. Assumptions: no air drag, no spin
from the foot unless given, flat floor, motion in one vertical plane, MuJoCo's soft contacts as
configured above (their friction is what sets the bounce stage).

Impulse clock. Let P(t) = (1/m) int N dt, the floor's normal impulse per unit mass. Vertical
momentum gives exactly P = v_z(t) - v_z(0) + g t; the ball leaves at once for v_z > 0 and lands
at t1 = 2 max(v_z, 0)/g (x1 = v_h t1) with speed w0 = |v_z| (v_z < 0: at once), so after the
landing P = w0 + g tau + v_z(tau), tau = t - t1. Over every flight between bounces v_z is
linear with mean zero and P is constant, so anything linear in P has the same time integral
over a flight as on the averaged clock P = w0 + g tau: a jump of w0 at landing, then g per
second, whatever the restitution and the number of bounces.

Two variables. Every floor force is proportional to N: friction F (at the contact point) and
the rolling torque mu_r N. With the slip s = v - w r and u = (v + kappa w r)/(1 + kappa)
(angular momentum about the contact point over m r (1 + kappa)), friction has no moment about
the contact point, so u changes only by the rolling torque, whatever the friction law:
du/dP = -(mu_r/r)/(1 + kappa) = -a_roll/g, and v = u + beta s with beta = kappa/(1 + kappa).
The distance after landing is therefore
  int v dt = u_L^2/(2 a_roll) + beta S,   u_L = max(0, u0 - (a_roll/g) w0),
u0 = (v_h + kappa w0_spin r)/(1 + kappa), S = int s dt from the landing on (the slip integral).
Only S depends on the friction law; with both stages linear in P the u term is exact.

Coulomb slide (the plan, and the ground slide). Slipping forward, dv/dP = -mu and
d(w r)/dP = (mu - mu_r/r)/kappa, so ds/dP = -k_s, k_s = mu + (mu - mu_r/r)/kappa
= (1 + kappa)(mu - a_roll/g)/kappa: linear in P, so S_C = s_L^2/(2 k_s g) with
s_L = max(0, s0 - k_s w0), s0 = v_h - w0_spin r. At v_z = 0 this is :func:`slide_then_roll`
exactly (u0 - a_roll t_s = v1). Measured against MuJoCo this alone underestimates bouncing
launches by 6 % at 20 deg and 14 % at 35 deg elevation.

Impacts in MuJoCo: rate-limited friction. MuJoCo's friction rows drive the contact point's slip
velocity towards a_ref = -B s with B = c/imp (45 1/s; no position term for friction). On the
ground (N = m g) the cone binds (k_s g < B s for s > 0.24 m/s) and the slide is Coulomb. In an
impact N/m peaks near w0 times 300 1/s, the cone is wide enough for most of the T_c = 10 ms, so
each impact leaves the slip at q = exp(-B T_c) = 0.637 of its value (measured 0.632-0.643; at
the first landing dv/dP = -0.27, not -mu = -0.5), as long as
s/w < k_s (1 + e)/(1 - q) = 5.4 (about 10 deg without spin); both s and w then shrink by q and e
per bounce, so it stays so. The slip after landing n is s0 q^(n+1), the flight after it lasts
2 e^(n+1) w0/g, and  S_imp = (2 s0 w0/g) e q/(1 - e q)  (flights only: the impacts' own slip
integral, s0/B in all, is left out; it is about as large as what the lower COR of a sliding ball,
0.776 measured against e = 0.8, takes off the flights, and leaving it out keeps v_z = 0 exact).
Each regime leaves at least as much slip as the other would (both impact maps are increasing
in s), so  S = max(S_C, S_imp)  and
  distance = v_h t1 + u_L^2/(2 a_roll) + beta max(S_C, S_imp).
Against MuJoCo (tests/test_task_ball.py: 1 ms with the replay's 4x shorter steps around
impacts): within -1.2 %..+0.9 % for 1.5-4 m/s at -5..35 deg; 6 m/s at 45 deg +2.3 %; weakest
for slow, steep launches (0.5 m/s at 20 deg -3 %, 1 m/s at 60 deg -6 %: tiny bounces where the
cone binds at the pulse's edges and the contact ends soft). Without the shorter steps MuJoCo's
late-detected impacts add slip loss: up to -3.3 % (1.5 m/s, 10 deg).
Kinks (fmin/fmax): v_z = 0, S_C = S_imp, s_L = 0, u_L = 0. Only ``+ - * /``, ``fmin`` and
``fmax`` act on the inputs: ``xp=numpy`` for numbers and arrays, ``xp=casadi`` for SX/MX.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kickverify.errors import SpecError

GRAVITY = 9.81
"""m/s^2, the magnitude of MuJoCo's default gravity; the closed forms use it too."""

HOLLOW_SPHERE_KAPPA = 2.0 / 3.0
"""I / (m r^2) of a thin hollow sphere."""

RESTITUTION_MIN = math.exp(-math.pi / 2.0)
"""Smallest COR a pushing-only linear spring-damper can give (damping ratio 1/sqrt(2))."""
_SOLIMP_WIDTH = 0.001
"""m; irrelevant while dmin = dmax, but MuJoCo wants a value."""


def restitution_for_damping_ratio(zeta: float, *, tension: bool = False) -> float:
    """COR of a mass-normalised linear spring-damper with damping ratio ``zeta``.

    ``tension=False`` (MuJoCo): the contact ends when the force reaches zero;
    ``tension=True`` (textbook): it ends when the penetration returns to zero.
    """
    if not (0.0 <= zeta < 1.0 / math.sqrt(2.0)):
        raise SpecError(f"damping ratio {zeta} outside [0, 1/sqrt(2)): no rebound formula")
    q = zeta / math.sqrt(1.0 - zeta * zeta)
    if tension:
        return math.exp(-q * math.pi)
    return math.exp(-q * (math.pi - 2.0 * math.atan(q)))


def damping_ratio_for_restitution(restitution: float) -> float:
    """Damping ratio zeta of a pushing-only spring-damper that rebounds with COR ``restitution``.

    Solves q (pi - 2 atan q) = -ln e for q = zeta / sqrt(1 - zeta^2) (fixed point, contracting
    because q < 1 for e > exp(-pi/2)).
    """
    if not (RESTITUTION_MIN < restitution < 1.0):
        raise SpecError(
            f"restitution {restitution} outside ({RESTITUTION_MIN:.3f}, 1): choose a COR a "
            "pushing-only spring-damper can give"
        )
    target = -math.log(restitution)
    q = target / math.pi
    for _ in range(200):
        q_next = target / (math.pi - 2.0 * math.atan(q))
        if abs(q_next - q) < 1e-15:
            q = q_next
            break
        q = q_next
    return q / math.sqrt(1.0 + q * q)


def _positive(name: str, value: float, unit: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise SpecError(f"BallParams.{name} = {value!r} {unit}: must be a positive finite number")


@dataclass(frozen=True)
class BallParams:
    """Ball and turf, SI units. Defaults and their sources: see the module docstring."""

    radius: float = 0.11
    """m; FIFA size 5, circumference 68-70 cm."""
    mass: float = 0.43
    """kg; FIFA size 5, 410-450 g."""
    restitution: float = 0.8
    """COR of ball-ground and ball-foot contacts; FIFA steel rebound range 0.76-0.91."""
    contact_duration: float = 0.010
    """s; duration of one free impact of the linear spring-damper contact."""
    mu_slide: float = 0.5
    """Sliding (Coulomb) friction coefficient, ball on turf and on the foot."""
    decel_roll: float = 0.6
    """m/s^2; deceleration of a rolling ball on turf (EN 12234: about 0.5-1.2)."""
    impedance: float = 0.99
    """MuJoCo solimp dmin = dmax: the share of the reference acceleration the solver enforces."""
    kappa: float = field(default=HOLLOW_SPHERE_KAPPA)
    """I / (m r^2); 2/3 for the hollow ball."""

    def __post_init__(self) -> None:
        _positive("radius", self.radius, "m")
        _positive("mass", self.mass, "kg")
        _positive("contact_duration", self.contact_duration, "s")
        _positive("mu_slide", self.mu_slide, "")
        _positive("decel_roll", self.decel_roll, "m/s^2")
        _positive("kappa", self.kappa, "")
        if not (isinstance(self.restitution, (int, float)) and math.isfinite(self.restitution)
                and RESTITUTION_MIN < self.restitution < 1.0):
            raise SpecError(
                f"BallParams.restitution = {self.restitution!r}: must lie in "
                f"({RESTITUTION_MIN:.3f}, 1), e.g. 0.8 (FIFA range 0.76-0.91)"
            )
        if not (isinstance(self.impedance, (int, float)) and 0.0 < self.impedance < 1.0):
            raise SpecError(f"BallParams.impedance = {self.impedance!r}: must lie in (0, 1)")
        limit = self.mu_slide * GRAVITY / (1.0 + self.kappa)
        if self.decel_roll >= limit:
            raise SpecError(
                f"BallParams.decel_roll = {self.decel_roll} m/s^2 needs rolling torque above the "
                f"friction torque: keep it below mu_slide*g/(1+kappa) = {limit:.3f} m/s^2"
            )

    # ---------------------------------------------------------------- derived quantities
    @property
    def inertia(self) -> float:
        """kg m^2; about any axis through the centre, kappa m r^2."""
        return self.kappa * self.mass * self.radius**2

    @property
    def damping_ratio(self) -> float:
        """zeta of the normal spring-damper that gives :attr:`restitution`."""
        return damping_ratio_for_restitution(self.restitution)

    @property
    def natural_frequency(self) -> float:
        """w0 in rad/s, from T_c = (pi - 2 phi) / wd."""
        zeta = self.damping_ratio
        q = zeta / math.sqrt(1.0 - zeta * zeta)
        omega_damped = (math.pi - 2.0 * math.atan(q)) / self.contact_duration
        return omega_damped / math.sqrt(1.0 - zeta * zeta)

    @property
    def contact_stiffness(self) -> float:
        """k = w0^2 in 1/s^2 (mass-normalised, per unit effective mass of the contact)."""
        return self.natural_frequency**2

    @property
    def contact_damping(self) -> float:
        """c = 2 zeta w0 in 1/s (mass-normalised)."""
        return 2.0 * self.damping_ratio * self.natural_frequency

    @property
    def solref(self) -> tuple[float, float]:
        """MuJoCo direct form (-stiffness, -damping)."""
        return (-self.contact_stiffness, -self.contact_damping)

    @property
    def solimp(self) -> tuple[float, float, float, float, float]:
        """Constant impedance: dmin = dmax = :attr:`impedance`."""
        return (self.impedance, self.impedance, _SOLIMP_WIDTH, 0.5, 2.0)

    @property
    def rolling_resistance_length(self) -> float:
        """mu_r in m: tau = mu_r N gives :attr:`decel_roll`; mu_r = (1+kappa) a r / g."""
        return (1.0 + self.kappa) * self.decel_roll * self.radius / GRAVITY


# -------------------------------------------------------------------- closed forms
@dataclass(frozen=True)
class SlideRoll:
    """Stages of a ball launched without spin (closed form). SI units."""

    v0: float
    """m/s, launch speed."""
    slide_time: float
    """s, t_s."""
    slide_distance: float
    """m, x_s."""
    roll_speed: float
    """m/s, v1: speed when rolling starts (v = w r)."""
    roll_time: float
    """s, t_r."""
    roll_distance: float
    """m, x_r."""

    @property
    def stop_time(self) -> float:
        return self.slide_time + self.roll_time

    @property
    def stopping_distance(self) -> float:
        return self.slide_distance + self.roll_distance


def slide_then_roll(v0: float, params: BallParams, mu_slide: float | None = None,
                    decel_roll: float | None = None, g: float = GRAVITY,
                    resist_while_sliding: bool = True) -> SlideRoll:
    """Slide-then-roll stages for a ball launched at ``v0`` without spin (module docstring).

    ``resist_while_sliding``: the rolling torque mu_r N acts against the spin during the slide too
    (as in the MuJoCo scene with :class:`TurfResistance`); ``False`` gives v1 = v0/(1 + kappa).
    """
    mu = params.mu_slide if mu_slide is None else mu_slide
    a = params.decel_roll if decel_roll is None else decel_roll
    for label, value, unit in (("v0", v0, "m/s"), ("mu_slide", mu, ""),
                               ("decel_roll", a, "m/s^2"), ("g", g, "m/s^2")):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
            raise SpecError(f"slide_then_roll {label} = {value!r} {unit}: must be positive finite")
    kappa = params.kappa
    mu_r_over_r = (1.0 + kappa) * a / g if resist_while_sliding else 0.0
    if mu_r_over_r >= mu:
        raise SpecError(
            f"decel_roll = {a} m/s^2 with mu_slide = {mu}: the ball would never roll; keep "
            f"decel_roll below mu_slide*g/(1+kappa) = {mu * g / (1.0 + kappa):.3f} m/s^2"
        )
    slide_time = v0 / (g * (mu + (mu - mu_r_over_r) / kappa))
    roll_speed = v0 - mu * g * slide_time
    slide_distance = v0 * slide_time - 0.5 * mu * g * slide_time**2
    return SlideRoll(
        v0=float(v0),
        slide_time=slide_time,
        slide_distance=slide_distance,
        roll_speed=roll_speed,
        roll_time=roll_speed / a,
        roll_distance=roll_speed**2 / (2.0 * a),
    )


def stopping_distance(v0: float, params: BallParams, mu_slide: float | None = None,
                      decel_roll: float | None = None, g: float = GRAVITY,
                      resist_while_sliding: bool = True) -> float:
    """m; total slide-plus-roll distance of :func:`slide_then_roll`."""
    return slide_then_roll(v0, params, mu_slide, decel_roll, g,
                           resist_while_sliding).stopping_distance


# -------------------------------------------------------------------- launch: flight, bounces, roll
def _is_numeric(value) -> bool:
    return isinstance(value, (int, float, np.number, np.ndarray)) and not isinstance(value, bool)


def _check_launch(v_h, v_z, spin, radius: float, g) -> None:
    """SpecError for numeric launch inputs the closed form does not cover; symbols pass."""
    if not (isinstance(g, (int, float)) and math.isfinite(g) and g > 0.0):
        raise SpecError(f"launch g = {g!r} m/s^2: must be a positive finite number")
    for label, value, unit in (("v_h", v_h, "m/s"), ("v_z", v_z, "m/s"), ("spin", spin, "rad/s")):
        if _is_numeric(value) and not np.all(np.isfinite(value)):
            raise SpecError(f"launch {label} = {value!r} {unit}: must be finite")
    if _is_numeric(v_h) and np.any(np.asarray(v_h) < 0.0):
        raise SpecError(f"launch v_h = {v_h!r} m/s: the horizontal speed must be >= 0 (give the "
                        "speed along the launch direction)")
    if _is_numeric(spin) and np.any(np.asarray(spin) < 0.0):
        raise SpecError(f"launch spin = {spin!r} rad/s: only spin in the rolling sense (>= 0) is "
                        "covered by the closed form")
    if _is_numeric(v_h) and _is_numeric(spin) and np.any(np.asarray(spin) * radius
                                                         > np.asarray(v_h) * (1 + 1e-12)):
        raise SpecError(f"launch spin = {spin!r} rad/s with v_h = {v_h!r} m/s: spin*r above v_h "
                        "(the ball would slip backwards) is not covered by the closed form")


def _launch_terms(v_h, v_z, params: BallParams, spin, g, xp) -> dict:
    """The launch closed form's pieces as expressions of ``xp`` (module docstring, "Flight,
    bounces, slide and roll").

    Only ``+ - * /`` and ``xp.fmin``/``xp.fmax`` act on the inputs, so the same code evaluates on
    floats, numpy arrays and CasADi SX/MX.
    """
    mu, a_roll, kappa, r = params.mu_slide, params.decel_roll, params.kappa, params.radius
    k_s = (1.0 + kappa) * (mu - a_roll / g) / kappa     # -ds/dP while slipping (Coulomb)
    beta = kappa / (1.0 + kappa)                         # v = u + beta s
    q = impact_slip_ratio(params)                        # s after / s before one impact
    e = params.restitution
    series = 2.0 * e * q / (g * (1.0 - e * q))           # sum over flights, per (s0 w0)
    up = xp.fmax(v_z, 0.0)
    w0 = xp.fmax(v_z, -v_z)                              # |v_z|: landing speed
    flight_time = 2.0 * up / g
    flight_distance = v_h * flight_time
    slip0 = xp.fmax(v_h - spin * r, 0.0)                 # s0 (clamped for symbols)
    u_landed = xp.fmax((v_h + kappa * spin * r) / (1.0 + kappa) - (a_roll / g) * w0, 0.0)
    slip_landed = xp.fmax(slip0 - k_s * w0, 0.0)         # Coulomb: s after the landing jump
    slip_coulomb = slip_landed * slip_landed / (2.0 * k_s * g)
    slip_impacts = series * slip0 * w0
    slip_integral = xp.fmax(slip_coulomb, slip_impacts)
    rolling_distance = u_landed * u_landed / (2.0 * a_roll)
    return dict(flight_time=flight_time, flight_distance=flight_distance, landing_speed=w0,
                u_landed=u_landed, slip_landed=slip_landed, slip_coulomb=slip_coulomb,
                slip_impacts=slip_impacts, slip_integral=slip_integral,
                distance=flight_distance + rolling_distance + beta * slip_integral,
                k_s=k_s)


def impact_slip_ratio(params: BallParams) -> float:
    """q = exp(-B T_c), B = c / imp: the share of the slip s = v - w r a MuJoCo impact leaves.

    MuJoCo's friction rows drive the contact point's slip towards a_ref = -B s; during an impact
    the friction cone is wide enough for that, so the slip decays exponentially over the contact
    duration T_c instead of by mu (1 + e) w k_s (module docstring). 0.637 for the defaults.
    """
    return math.exp(-params.contact_damping / params.impedance * params.contact_duration)


def launch_distance(v_h, v_z, params: BallParams, xp=np, *, spin=0.0, g: float = GRAVITY):
    """m; horizontal distance from launch to rest: flight, bounces, slide, roll (module docstring,
    "Flight, bounces, slide and roll (closed form)").

    ``v_h`` >= 0 horizontal and ``v_z`` (either sign) vertical launch speed in m/s of the ball
    resting on the floor, ``spin`` omega0 in rad/s in the rolling sense (0 <= omega0 r <= v_h).
    ``xp`` supplies ``fmin``/``fmax``: ``numpy`` (default; floats and arrays, element-wise) or
    ``casadi`` (SX/MX/DM: the expression for an OCP). Numeric inputs outside the model raise
    :class:`~kickverify.errors.SpecError`; symbolic ones are not checked. The function is
    continuous, piecewise smooth, with kinks at v_z = 0, at |v_z| = P_s and where the roll-out
    speed reaches zero.
    """
    _check_launch(v_h, v_z, spin, params.radius, g)
    return _launch_terms(v_h, v_z, params, spin, g, xp)["distance"]


@dataclass(frozen=True)
class LaunchStages:
    """Stages of a launch from the floor (closed form of :func:`launch_stages`). SI units.

    Times after the landing run on the averaged impulse clock P = w0 + g tau (module docstring):
    exact for the distance, not the instants of particular bounces.
    """

    v_h: float
    """m/s, horizontal launch speed."""
    v_z: float
    """m/s, vertical launch speed (negative: into the floor)."""
    spin: float
    """rad/s, launch spin in the rolling sense."""
    flight_time: float
    """s, t1 = 2 max(v_z, 0) / g, launch to first landing."""
    flight_distance: float
    """m, x1 = v_h t1."""
    landing_speed: float
    """m/s, w0 = |v_z|: vertical speed at the first landing."""
    bounce_time: float
    """s, 2 e w0 / (g (1 - e)): how long the ball keeps bouncing after the first landing."""
    impact_limited: bool
    """True if MuJoCo's rate-limited impact friction sets the slip (S_imp > S_C), False if the
    Coulomb slide does."""
    slip_integral: float
    """m, S = integral of the slip s = v - w r from the landing on; the slip adds beta S."""
    slide_time: float
    """s, tau_s from the landing until the slip is gone: s_L / (k_s g) (Coulomb), the bounce time
    (impact-limited: the slip decays with the bounces)."""
    slide_distance: float
    """m, from the landing to the start of pure rolling (bounces and slide)."""
    roll_speed: float
    """m/s, v_r = max(0, u_L - a_roll tau_s): speed when pure rolling starts."""
    roll_time: float
    """s, v_r / a_roll."""
    roll_distance: float
    """m, x_r = v_r^2 / (2 a_roll)."""

    @property
    def stop_time(self) -> float:
        """s, launch to rest."""
        return self.flight_time + self.slide_time + self.roll_time

    @property
    def distance(self) -> float:
        """m, horizontal launch-to-rest distance (= :func:`launch_distance`)."""
        return self.flight_distance + self.slide_distance + self.roll_distance


def launch_stages(v_h: float, v_z: float, params: BallParams, *, spin: float = 0.0,
                  g: float = GRAVITY) -> LaunchStages:
    """Stage breakdown of :func:`launch_distance` for numbers (same closed form).

    The distance is the closed form's; the split between slide and roll follows the regime that
    sets the slip integral. At v_z = 0 it is :func:`slide_then_roll`'s.
    """
    for label, value in (("v_h", v_h), ("v_z", v_z), ("spin", spin)):
        if not (isinstance(value, (int, float, np.floating, np.integer))
                and not isinstance(value, bool)):
            raise SpecError(f"launch_stages {label} = {value!r}: give a number (launch_distance "
                            "takes arrays and CasADi symbols)")
    _check_launch(v_h, v_z, spin, params.radius, g)
    s = {k: float(v) for k, v in
         _launch_terms(float(v_h), float(v_z), params, float(spin), g, np).items()}
    e, a_roll = params.restitution, params.decel_roll
    bounce_time = 2.0 * e * s["landing_speed"] / (g * (1.0 - e))
    impact_limited = s["slip_impacts"] > s["slip_coulomb"]
    slide_time = bounce_time if impact_limited else s["slip_landed"] / (s["k_s"] * g)
    roll_speed = max(0.0, s["u_landed"] - a_roll * slide_time)
    roll_distance = roll_speed * roll_speed / (2.0 * a_roll)
    return LaunchStages(
        v_h=float(v_h), v_z=float(v_z), spin=float(spin), flight_time=s["flight_time"],
        flight_distance=s["flight_distance"], landing_speed=s["landing_speed"],
        bounce_time=bounce_time, impact_limited=impact_limited,
        slip_integral=s["slip_integral"], slide_time=slide_time,
        slide_distance=s["distance"] - s["flight_distance"] - roll_distance,
        roll_speed=roll_speed, roll_time=roll_speed / a_roll, roll_distance=roll_distance)
