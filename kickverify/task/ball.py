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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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
