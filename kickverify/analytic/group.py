"""The improved design's group law (§7 of :mod:`kickverify.analytic.improved`): every actuator group
swings on its own envelope law, for the kicks that leave the sagittal plane (directed and lateral).

Why
---
The line law (S1) moves the leg on one straight joint-space line with one speed ω_∞ and one time
constant T, so the group that binds first (for a directed kick the one-motor hip yaw) holds every
other group below its own speed. Measured on the 3-D optima's own impacts
(``bench/bench_law_ceiling.py``), that law reaches 0.57-0.64 of the optimum's closed-form distance
at 0°-45°; a law per group 0.78-0.88 under the swing's rules (SLSQP's local optima).

The law
-------
Each actuator group a (speed ω_a = (A q̇)_a, A the actuation matrix, square and invertible here)
accelerates from rest by its own first-order law, the exact motion of a DC motor on a constant load,

    ω_a(t) = W_a (1 − e^{−t/T_a}),   ω̇_a(t) = (W_a/T_a) e^{−t/T_a},   0 ≤ t ≤ t_s                (G1)

and the leg arrives at the impact pose q_k at t_s:

    q(t) = q_k − A⁻¹ β(t),   β_a(t) = ∫_t^{t_s} ω_a = W_a [(t_s − t) − T_a (e^{−t/T_a} − e^{−t_s/T_a})]   (G2)

so q_pre = q(0) = q_k − A⁻¹ β(0), q̇ = A⁻¹ ω, q̈ = A⁻¹ ω̇, all closed form in t. With every T_a
equal and W ∝ A e the law is the line law (S1) along e: the line design's swing is one point of
(G1), the start of the search below. (G1) is not bounded per group in closed form as (S2)-(S3)
bound the line (the groups' inertia couples their different exponentials), so the constants come
from a small NLP over x = (W, ln T, t_s, q_k) (SciPy's SLSQP, from the line design's swing):

- maximise the impact criterion of §3 (ball speed along d, closed-form distance, or their product)
  by the impact model at (q_k, q̇(t_s));
- the envelope of every group, by Pinocchio's RNEA, less ``ENVELOPE_MARGIN`` of stall, at
  ``SAMPLE_STEPS[0]`` times of the swing (and again from there at ``SAMPLE_STEPS[1]`` if the
  check below finds an excess); every joint within its range less ``TURN_RANGE_MARGIN``;
- the rules of §5: the foot's box ``SOLE_CLEARANCE`` above the floor and ``FEET_MARGIN`` on its
  side of the plane between the feet over the swing, the box off the ball until ``BALL_FREE_S``
  before the impact and the striking edge's point off it until the impact;
- at the impact: the edge touches the ball (gap 0) at least ``EDGE_MARGIN`` from its ends, the
  contact normal has no component across d (the ball leaves along the kick) and the edge point
  does not slide across the ball (its velocity has none either);
- after it: the continue and the braking below keep the ranges, the floor and the feet rule.

Every inequality is kept ``ROW_SLACK`` inside; where SLSQP stops without converging (its
``MAX_ITER``) the best feasible iterate it passed is the answer, and where it passed none, the
NLP is solved with the swing's rules alone first and then with every rule from there. The swing found is then checked every ``CHECK_STEP``
s; where the envelope is exceeded between the NLP's samples (after the denser solve), W is scaled down (bisection; the impact pose, the aim and the no-slide rule are
unchanged by a scale) until it holds.

Phases
------
prepare: rest to rest on straight joint-space lines from the stance to q_pre, directly, by the line
design's own prepare waypoints, or by its lifted stance (the first that keeps the rules), each by
(R1); the NLP keeps the last straight move of the second way inside the rules.
swing: (G1)-(G2). continue: θ_ext of joint-space arc past the impact along û = q̇(t_s)/|q̇(t_s)| with
(C1)'s least deceleration. braking, from the continue's end q_c with group speeds ω_c = A q̇: every
group decelerates uniformly to rest in its own time τ_a,

    ω_a(τ) = ω_c,a (1 − τ/τ_a),   β_a(τ) = ω_c,a (τ − τ²/(2 τ_a))   for τ < τ_a, then at rest,
    q(τ) = q_c + A⁻¹ β(τ)                                                                     (B1)

With every τ_a equal (B1) is the line design's braking on the line along û at the largest constant
deceleration the envelope allows (§4's bound): the NLP above is solved with that line brake first;
then, from its answer, again with the τ_a as unknowns (``brake_law = "group"``): the envelope
along (B1) by RNEA at the braking's samples and just before each group stops, the ranges, the
floor and the feet rule at its poses (these two POST_MARGIN further, so that they hold between
the samples). A group that would cross the plane between the feet or reach its range after the
impact can stop sooner than the others, so the impact may come faster or closer to a range. The
better answer that passes every check and has a prepare and a return is the plan; the group
brake's check every CHECK_STEP makes the braking longer (BRAKE_STRETCH) where an envelope is
exceeded between the samples. return: rest to rest back to the stance (directly, by q_pre and the
prepare's way, or by the lifted stance). Every move keeps the rules and the envelope by (R1), (C1),
the braking bound or the check of (B1); the 1 kHz trajectory is checked against every envelope and
range before it is returned.

:func:`improve` returns the group plan when it is built and scores above the line plan it starts
from, else None (the line plan stays).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kickverify.analytic import improved as imp
from kickverify.analytic.improved import PhaseTimes
from kickverify.errors import SpecError
from kickverify.task.scenario import FEET_MARGIN

KICK_CACHE = 256       #: impact figures a _Law keeps (kick)
CHECK_STEP = 0.0005    #: s: the swing's check after the NLP (and W's scale, if it fails)
BALL_FREE_S = 0.006    #: s before the impact from which the foot's box may touch the ball (the edge may not)
MAX_ITER = 200         #: SLSQP iterations per solve (the designs measured converge in 40-100)
T_RANGE = (0.005, 1.0)  #: s: the time constants' bounds
SWING_TIME_RANGE = (0.05, 0.8)  #: s: the swing's duration bounds
BRAKE_RANGE = (0.01, 1.0)  #: s: the bounds of each group's braking time τ_a
BRAKE_STRETCH = (1.0, 1.01, 1.02, 1.05, 1.1, 1.2)  #: τ's factors tried where the braking's check fails
BRAKE_START = 0.15     #: s: every τ_a of the group brake's start where the line brake gives none
POST_MARGIN = 0.001    #: m: the NLP's extra clearance of the floor and the feet rule at the braking's samples
POST_SAMPLES = 20      #: times of the braking (and poses of the continue, half as many) the NLP checks
ROW_SLACK = 1e-6       #: every inequality of the NLP is kept this far inside (so the checks after it pass)
SAMPLE_STEPS = (60, 120)  #: SAMPLES of the NLP's solves: the first, then (warm) the second if the check finds an excess
SCORE_GAIN = 1e-6      #: the group plan replaces the line plan only if it scores this much higher (relative)


@dataclass(frozen=True)
class Move:
    """One piece of a group plan over [t0, t1) in joint space (leg coordinates)."""

    kind: str            #: "rest" (rest to rest, ±α on u ∈ [0, 1]), "group" (G1-G2), "line" (constant deceleration) or "brake" (B1)
    t0: float
    t1: float
    q0: np.ndarray       #: rest: start pose; group: impact pose q_k; line, brake: start pose
    q1: np.ndarray       #: rest: end pose; group: unused (q_pre); line: unit direction û; brake: unused
    alpha: float = 0.0   #: rest: α on u; line: the deceleration along û
    speed0: float = 0.0  #: line: the speed along û at t0
    W: np.ndarray = None  #: group: W_a; brake: the group speeds ω_a at t0
    T: np.ndarray = None  #: group: T_a; brake: each group's time to rest τ_a
    A_inv: np.ndarray = None  #: group, brake: A⁻¹

    def sample(self, tau):
        """(q, q̇, q̈) at the times ``tau`` after t0 (array), each (len(tau), nq)."""
        tau = np.asarray(tau, float)
        if self.kind == "rest":
            half = 1.0 / math.sqrt(self.alpha)
            first = tau < half
            u = np.where(first, 0.5 * self.alpha * tau ** 2, 1.0 - 0.5 * self.alpha * (2 * half - tau) ** 2)
            du = np.where(first, self.alpha * tau, self.alpha * (2 * half - tau))
            ddu = np.where(first, self.alpha, -self.alpha)
            e = self.q1 - self.q0
            return self.q0 + np.outer(u, e), np.outer(du, e), np.outer(ddu, e)
        if self.kind == "line":
            s = self.speed0 * tau - 0.5 * self.alpha * tau ** 2
            v = self.speed0 - self.alpha * tau
            return self.q0 + np.outer(s, self.q1), np.outer(v, self.q1), np.outer(np.full_like(tau, -self.alpha), self.q1)
        if self.kind == "brake":  # (B1)
            tt = np.minimum(tau[:, None], self.T[None, :])
            omega = self.W * (1.0 - tt / self.T)
            beta = self.W * (tt - 0.5 * tt * tt / self.T)
            dw = np.where(tau[:, None] < self.T[None, :], -self.W / self.T, 0.0)
            return self.q0 + beta @ self.A_inv.T, omega @ self.A_inv.T, dw @ self.A_inv.T
        ts = self.t1 - self.t0
        E = np.exp(-tau[:, None] / self.T[None, :])
        omega = self.W * (1.0 - E)
        behind = self.W * ((ts - tau)[:, None] - self.T * (E - np.exp(-ts / self.T)))
        return (self.q0 - behind @ self.A_inv.T, omega @ self.A_inv.T, (self.W / self.T * E) @ self.A_inv.T)


@dataclass(frozen=True)
class GroupPlan(PhaseTimes):
    """The group law's plan (module docstring); angles rad, times s."""

    W: np.ndarray                #: (groups,) W_a of (G1), rad/s
    T: np.ndarray                #: (groups,) T_a, s
    swing_time: float            #: t_s
    q_pre: np.ndarray            #: the swing's start (rest)
    q_kick: np.ndarray           #: the impact pose
    v_kick: np.ndarray           #: q̇ at the impact
    group_speeds_kick: np.ndarray  #: A q̇ at the impact
    speed_scale: float           #: W's scale after the check (1: none)
    theta_ext: float             #: joint-space arc of the continue
    alpha_continue: float
    brake_law: str               #: "line" (one deceleration along û) or "group" (B1)
    brake_times: np.ndarray      #: (groups,) τ_a of (B1), s (all equal with the line brake)
    prepare_way: str             #: "direct", "line start" or "lift"
    return_way: str              #: "direct", "start" or "lift"
    moves: tuple                 #: Move, in time order
    phase_boundaries: tuple      #: 0, end of prepare, impact, end of continue, end
    nlp_iterations: int
    nlp_message: str
    phase_labels: tuple = ("prepare", "swing", "continue", "return")

    def sample_array(self, t, q_rest):
        """(Q, V, A) at the times ``t``: (len(t), nq) each; ``q_rest`` outside [0, t_k)."""
        t = np.asarray(t, float)
        nq = len(q_rest)
        Q = np.tile(np.asarray(q_rest, float), (len(t), 1))
        V, A = np.zeros((len(t), nq)), np.zeros((len(t), nq))
        for m in self.moves:
            sel = (t >= m.t0) & (t < m.t1)
            if sel.any():
                Q[sel], V[sel], A[sel] = m.sample(t[sel] - m.t0)
        return Q, V, A

    def figures(self) -> dict:
        b = self.phase_boundaries
        return dict(swing_law="group", group_W=self.W.tolist(), group_T=self.T.tolist(), t_swing=self.t_swing,
                    group_speeds_kick=self.group_speeds_kick.tolist(), speed_scale=self.speed_scale,
                    theta_ext=self.theta_ext, alpha_continue=self.alpha_continue, brake_law=self.brake_law, brake_times=self.brake_times.tolist(),
                    prepare_via_line=self.prepare_way, return_via_line=self.return_way,
                    t_pre=b[1] - b[0], t_ext=b[3] - b[2], t_ret=b[4] - b[3], t_kick=self.t_kick,
                    f_gait=self.f_gait, t_impact=self.t_impact, nlp_iterations=self.nlp_iterations)


class _Law:
    """(G1)-(G2) on a leg, with the NLP's functions (module docstring)."""

    def __init__(self, legx, scenario, spec, impact: str, via=None, after_impact: bool = True):
        self.legx, self.sc, self.spec = legx, scenario, spec
        self.after_impact = after_impact  #: False: the swing's rules alone (no continue and braking rows)
        self._kicks = {}  #: kick's answers by x
        leg = legx.leg
        self.n = leg.nq
        self.A = np.asarray(leg.actuation, float)
        self.A_inv = np.linalg.inv(self.A)
        self.to_act = legx.to_act @ legx.C.T
        self.lo = leg.lower + imp.TURN_RANGE_MARGIN
        self.hi = leg.upper - imp.TURN_RANGE_MARGIN
        self.impact = impact
        self.via = via  #: the pose the prepare's last straight move starts from (the line design's swing start)
        self.edge_limit = scenario.half_width - imp.EDGE_MARGIN  #: |s|: how far from the edge's middle the ball may be met

    def unpack(self, x):
        n = self.n
        return x[:n], np.exp(x[n:2 * n]), float(x[2 * n]), x[2 * n + 1:3 * n + 1]

    samples = SAMPLE_STEPS[0]  #: times of the swing the NLP checks the envelope and the rules at

    @property
    def post_samples(self) -> int:
        """Times of the braking the NLP checks (a third of the swing's, at least POST_SAMPLES)."""
        return max(POST_SAMPLES, self.samples // 3)

    def swing(self, x, times=None, scale=1.0):
        W, T, ts, qk = self.unpack(x)
        t = np.linspace(0.0, ts, self.samples) if times is None else times
        m = Move("group", 0.0, ts, qk, None, W=scale * W, T=T, A_inv=self.A_inv)
        q, v, a = m.sample(t)
        return t, q, v, a, (v @ self.A.T)

    def kick(self, x, scale=1.0):
        """(impact figures, q_k, q̇ at the impact); up to KICK_CACHE answers kept, all dropped when
        full (SLSQP asks for the objective, the equalities and the continue at the same points)."""
        n = self.n
        key = (np.asarray(x[:3 * n + 1], float).tobytes(), float(scale))
        cache = self._kicks
        if key not in cache:
            W, T, ts, qk = self.unpack(x)
            v = self.A_inv @ (scale * W * (1.0 - np.exp(-ts / T)))
            from kickverify.task.impact import impact_figures

            if len(cache) >= KICK_CACHE:
                cache.clear()
            qk = np.array(qk, float)
            cache[key] = (impact_figures(self.legx.robot, imp._ImpactAt(0.0), self.spec, q=qk, v=v, scenario=self.sc),
                          qk, v)
        return cache[key]

    def score(self, f) -> float:
        return imp.impact_score(self.impact, float(f.ball_exit_speed), float(f.distance))

    def envelope_rows(self, q, v, a, omega):
        legx, pin, C = self.legx, self.legx.pin, self.legx.C
        tau = np.array([self.to_act @ pin.rnea(legx.model, legx.data, C @ q[k], C @ v[k], C @ a[k])
                        for k in range(len(q))])
        stall, slope = legx.stall, legx.stall / legx.no_load
        eps = imp.ENVELOPE_MARGIN * stall
        upper = np.minimum(stall, stall - slope * omega) - eps
        lower = np.maximum(-stall, -stall - slope * omega) + eps
        return np.concatenate([((upper - tau) / stall).ravel(), ((tau - lower) / stall).ravel()])

    def rule_rows(self, t, q, ts, qk):
        """The rules of §5 along the swing (module docstring), scaled to ~1 per 0.1 m."""
        legx, sc = self.legx, self.sc
        P, R, gaps = np.empty((len(q), 3)), np.empty((len(q), 3, 3)), np.empty(len(q))
        c, r = sc.ball_centre, sc.ball.radius
        pin, model, data, C = legx.pin, legx.model, legx.data, legx.C
        sole_id, contact_id = legx.leg.sole_id, legx.leg.contact_id
        for k, qq in enumerate(q):  # one forward pass per pose for both frames
            pin.forwardKinematics(model, data, C @ qq)
            sole = pin.updateFramePlacement(model, data, sole_id)
            P[k], R[k] = sole.translation, sole.rotation
            toe = pin.updateFramePlacement(model, data, contact_id)
            gaps[k] = float(np.linalg.norm(c - sc.contact_point(toe.translation, toe.rotation[:, 1]))) - r
        floor, feet, ball = legx.clearances_along(P, R, sc)
        early = t < ts - BALL_FREE_S
        p_toe, e_y = imp._toe(legx, qk)
        edge = abs(float((c - p_toe) @ e_y))
        return np.concatenate([10.0 * (floor - imp.SOLE_CLEARANCE), 10.0 * (feet - FEET_MARGIN),
                               10.0 * np.where(early, ball, 1.0), 10.0 * gaps[:-1],
                               [10.0 * (self.edge_limit - edge)]])

    brake_law = "line"  #: "line": one constant deceleration along û (the NLP's first stage); "group": (B1) with x's τ_a

    def brake_times(self, x):
        """τ_a of (B1) in x (its last n unknowns, with the group brake)."""
        n = self.n
        return np.exp(x[3 * n + 1:4 * n + 1])

    def line_brake(self, qk, u, theta_ext, speed_ret) -> tuple:
        """(time to rest, arc to rest from q_k) of the largest constant deceleration along û inside
        every envelope (``improved.brake_deceleration``), from θ_ext on."""
        legx = self.legx
        span = 0.3
        for _ in range(10):
            poses = [qk + s * u for s in np.linspace(theta_ext, theta_ext + span, POST_SAMPLES)]
            alpha = imp.brake_deceleration(legx.terms(poses, u), legx.stall, legx.no_load, speed_ret)
            s_post = theta_ext + speed_ret ** 2 / (2.0 * alpha)
            if s_post <= theta_ext + span:
                return speed_ret / alpha, s_post
            span = speed_ret ** 2 / (2.0 * alpha) + 0.02
        raise SpecError("the braking range did not settle")

    def post(self, x, scale=1.0, brake=None):
        """The continue along û and the braking (module docstring): (û, speed at the impact, θ_ext,
        α_c, speed at θ_ext, the braking's Move from t = 0, the line brake's arc to rest from q_k or
        None). ``brake``: τ_a (default: by ``brake_law``). SpecError where the envelope allows no
        continue or braking."""
        legx, spec = self.legx, self.spec
        _, qk, vk = self.kick(x, scale)
        speed = float(np.linalg.norm(vk))
        if not speed > 0.0:
            raise SpecError("the group law's swing does not move the leg")
        u = vk / speed
        theta_ext = imp._theta_ext(spec, speed)
        line = [qk + s * u for s in np.linspace(0.0, theta_ext, POST_SAMPLES)]
        alpha_c = imp.continue_deceleration(legx.terms(line, u), legx.stall, legx.no_load, speed)
        if spec.t_ext is not None:
            if speed - alpha_c * spec.t_ext <= 0.0:
                raise SpecError("the continue would stop the leg before t_ext")
            theta_ext = speed * spec.t_ext - 0.5 * alpha_c * spec.t_ext ** 2
        speed_ret_sq = speed * speed - 2.0 * alpha_c * theta_ext
        if speed_ret_sq <= 0.0:
            raise SpecError("the continue would stop the leg before theta_ext")
        speed_ret = math.sqrt(speed_ret_sq)
        s_post = None
        if brake is not None:
            tau = np.asarray(brake, float)
        elif self.brake_law == "group":
            tau = self.brake_times(x)
        else:
            t_brake, s_post = self.line_brake(qk, u, theta_ext, speed_ret)
            tau = np.full(self.n, t_brake)
        omega_c = self.A @ (speed_ret * u)
        m = Move("brake", 0.0, float(tau.max()), qk + theta_ext * u, None, W=omega_c, T=tau, A_inv=self.A_inv)
        return u, speed, theta_ext, alpha_c, speed_ret, m, s_post

    def brake_samples(self, m, step=None):
        """Times of the braking ``m`` to check: ``post_samples`` (or every ``step``), and just before each group stops."""
        end = m.t1 - m.t0
        t = np.linspace(0.0, end, self.post_samples) if step is None else np.append(np.arange(0.0, end, step), end)
        return np.sort(np.concatenate([t, m.T * (1.0 - 1e-9)]))

    def post_rows(self, x, scale=1.0, brake=None, step=None):
        """The rows of the continue and the braking: with the line brake (and no ``brake``), the
        ranges, the floor and the feet rule at POST_SAMPLES poses of the line (its envelope holds by
        the bound); with the group brake, every envelope along it (RNEA) and the ranges, the floor
        and the feet rule along the continue and the braking, at the NLP's samples (``step`` None:
        the floor and the feet rule POST_MARGIN further, so that they hold between the samples
        too) or every ``step``."""
        legx, n = self.legx, self.n
        line = self.brake_law == "line" and brake is None
        try:
            u, _, theta_ext, _, _, m, s_post = self.post(x, scale, brake)
        except SpecError:
            if line:
                return np.full(POST_SAMPLES * (2 * n + 2), -1.0)
            ns = self.post_samples + n
            poses = self.post_samples // 2 + ns
            return np.full(2 * n * ns + (2 * n + 2) * poses, -1.0)
        if line:
            q = self.kick(x, scale)[1] + np.outer(np.linspace(0.0, s_post, POST_SAMPLES), u)
            envelope, margin = np.zeros(0), 0.0
        else:
            q, v, a = m.sample(self.brake_samples(m, step))
            envelope = self.envelope_rows(q, v, a, v @ self.A.T)
            q = np.concatenate([m.q0 - np.outer(np.linspace(theta_ext, 0.0, self.post_samples // 2, endpoint=False), u), q])
            margin = POST_MARGIN if step is None else 0.0
        P, R = zip(*(legx.sole_pose(qq) for qq in q))
        floor, feet, _ = legx.clearances_along(np.array(P), np.array(R), self.sc)
        return np.concatenate([envelope, (q - self.lo).ravel(), (self.hi - q).ravel(),
                               10.0 * (floor - imp.SOLE_CLEARANCE - margin), 10.0 * (feet - FEET_MARGIN - margin)])

    def inequalities(self, x):
        t, q, v, a, omega = self.swing(x)
        _, _, ts, qk = self.unpack(x)
        rows = np.concatenate([self.envelope_rows(q, v, a, omega), (q - self.lo).ravel(), (self.hi - q).ravel(),
                               self.rule_rows(t, q, ts, qk),
                               self.post_rows(x) if self.after_impact else np.zeros(0), self.prepare_rows(q[0])])
        return rows - ROW_SLACK

    def prepare_rows(self, q_pre):
        """The rules along the straight move from ``via`` to the swing's start (the prepare's last move)."""
        if self.via is None:
            return np.zeros(0)
        legx, leg = self.legx, self.legx.leg
        q = self.via + np.outer(np.linspace(0.0, 1.0, imp.LINE_SAMPLES + 1)[1:], q_pre - self.via)  # straight_move_acceleration's poses
        P, R = zip(*(legx.sole_pose(qq) for qq in q))
        floor, feet, ball = legx.clearances_along(np.array(P), np.array(R), self.sc)
        return np.concatenate([(q - leg.lower).ravel(), (leg.upper - q).ravel(), 10.0 * floor,
                               10.0 * (feet - FEET_MARGIN), 10.0 * ball])

    def equalities(self, x):
        f, _, _ = self.kick(x)
        d_perp = self.sc.lateral_direction
        return np.array([10.0 * f.gap, float(f.normal @ d_perp), float(f.foot_velocity @ d_perp) / 3.0])

    def solve(self, x0):
        from scipy.optimize import minimize

        f0 = self.score(self.kick(x0)[0])
        scale = abs(f0) if math.isfinite(f0) and f0 != 0.0 else 1.0
        best = [None, -math.inf]  # the best feasible iterate: the answer where SLSQP stops without converging

        def keep(xk):
            if self.feasible(xk):
                value = self.score(self.kick(xk)[0])
                if value > best[1]:
                    best[:] = [np.array(xk), value]

        constraints = [dict(type="ineq", fun=self.inequalities)]
        if len(self.equalities(x0)):
            constraints.append(dict(type="eq", fun=self.equalities))
        res = minimize(lambda x: -self.score(self.kick(x)[0]) / scale, x0, method="SLSQP", bounds=self.bounds(),
                       constraints=constraints, options=dict(maxiter=MAX_ITER, ftol=1e-9), callback=keep)
        if not (res.success and self.feasible(res.x)) and best[0] is not None:
            res.x = best[0]
            res.message = f"{res.message}; the best feasible iterate kept"
        return res

    def bounds(self) -> list:
        """SLSQP's bounds of x = (W, ln T, t_s, q_k, ln τ)."""
        return ([(-w, w) for w in self.legx.no_load] + [tuple(math.log(b) for b in T_RANGE)] * self.n
                + [SWING_TIME_RANGE] + list(zip(self.lo, self.hi))
                + ([tuple(math.log(b) for b in BRAKE_RANGE)] * self.n if self.brake_law == "group" else []))

    def feasible(self, x) -> bool:
        """Every inequality of the NLP kept (less ROW_SLACK's tenth) and every equality to 1e-7."""
        return bool(self.inequalities(x).min() >= -1e-7 and np.all(np.abs(self.equalities(x)) <= 1e-7))


def _start(legx, line_plan):
    """x of the line design's swing: every T_a = T, W = ω_∞ A e (module docstring)."""
    e = legx.direction(1.0, -line_plan.knee_rate)
    W = line_plan.omega_inf * (np.asarray(legx.leg.actuation, float) @ e)
    T = np.full(len(W), line_plan.time_constant)
    qk = legx.pose(line_plan.theta_kick, line_plan.knee_kick)
    return np.concatenate([W, np.log(T), [line_plan.t_swing], qk])


def _rest_moves(legx, scenario, points, ball: bool):
    """α of (R1) for each straight move between ``points`` (None for a move of no length); None if
    one breaks a rule (``improved.straight_move_acceleration``)."""
    alphas = []
    for q0, q1 in zip(points[:-1], points[1:]):
        if np.allclose(q0, q1, atol=1e-12):
            alphas.append(None)
            continue
        poses = [q0 + u * (q1 - q0) for u in np.linspace(0.0, 1.0, imp.LINE_SAMPLES + 1)]
        try:
            alphas.append(imp.straight_move_acceleration(legx, poses, q1 - q0, scenario, ball))
        except imp._BelowFloor:
            return None
    return alphas


def _check_swing(law: _Law, x, scale):
    """True when the swing at W's ``scale`` keeps every envelope every CHECK_STEP (module docstring)."""
    _, _, ts, _ = law.unpack(x)
    times = np.append(np.arange(0.0, ts, CHECK_STEP), ts)
    t, q, v, a, omega = law.swing(x, times, scale)
    return bool(law.envelope_rows(q, v, a, omega).min() >= -1e-9)


def _solve_stage(law: _Law, x, fallback: bool):
    """(x, SLSQP's result, iterations) of the NLP from ``x`` at SAMPLE_STEPS[0] samples, again at
    the denser SAMPLE_STEPS[1] where the check after it finds an excess between them; ``fallback``:
    where SLSQP passes no feasible iterate, the swing's rules alone first, then every rule from
    there (OP2X +35 deg). (None, why, iterations) where it ends infeasible."""
    iterations = 0
    for law.samples in SAMPLE_STEPS:
        res = law.solve(x)
        iterations += int(res.nit)
        if fallback and not law.feasible(res.x) and law.samples == SAMPLE_STEPS[0]:
            first = _Law(law.legx, law.sc, law.spec, law.impact, after_impact=False).solve(x)
            res = law.solve(first.x)
            iterations += int(first.nit) + int(res.nit)
        x = res.x
        if not law.feasible(x):
            return None, f"the NLP ended infeasible ({res.message})", iterations
        if _check_swing(law, x, 1.0) and (law.brake_law == "line"
                                          or law.post_rows(x, 1.0, None, CHECK_STEP).min() >= -1e-9):
            break
    return x, res, iterations


def _checked(law: _Law, x):
    """(W's scale, τ) of the swing and the braking of ``x`` checked every CHECK_STEP (module
    docstring), or why they fail (one line)."""
    scale = 1.0
    if not _check_swing(law, x, 1.0):
        lo, hi = 0.9, 1.0
        if not _check_swing(law, x, lo):
            return "the swing leaves an envelope between the NLP's samples"
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _check_swing(law, x, mid) else (lo, mid)
        scale = lo
        t, q, *_ = law.swing(x, scale=scale)
        if law.rule_rows(t, q, law.unpack(x)[2], law.unpack(x)[3]).min() < -1e-7:
            return "the slowed swing breaks a rule"
    try:
        tau = law.post(x, scale)[5].T
    except SpecError as exc:
        return str(exc)
    if law.brake_law == "line":
        if law.post_rows(x, scale).min() < -1e-7:
            return ("the continue or the braking takes a joint out of its range or the foot to the floor or the "
                    "support foot")
        return scale, tau
    for stretch in BRAKE_STRETCH:  # where an envelope is exceeded between the NLP's samples, a longer braking
        if law.post_rows(x, scale, tau * stretch, CHECK_STEP).min() >= -1e-9:
            return scale, tau * stretch
    return "the group brake leaves an envelope or a rule between the NLP's samples"


def improve(legx, scenario, spec, impact: str, line_plan):
    """(the group plan (module docstring) from ``line_plan``, an ``improved.ImprovedPlan`` built on
    ``legx`` in its current state, or None; "" or why not, one line)."""
    leg = legx.leg
    A = np.asarray(leg.actuation, float)
    if A.shape[0] != A.shape[1] or abs(np.linalg.det(A)) < 1e-9:
        return None, "the leg's actuation matrix is not square and invertible"
    from kickverify.analytic.improved import waypoints

    pre_moves, _ = waypoints(line_plan.theta_pre, line_plan.theta_post, line_plan.knee_offset, line_plan.knee_rate,
                             line_plan.prepare_via_line, line_plan.return_via_line, line_plan.turned,
                             line_plan.theta_ref, line_plan.knee_lift)
    line_way = [legx.pose(*pre_moves[0][0])] + [legx.pose(*b) for _, b in pre_moves] if pre_moves else \
        [np.array(leg.q_stance, float)]
    law = _Law(legx, scenario, spec, impact, via=line_way[-1])
    x0 = _start(legx, line_plan)
    base = law.score(law.kick(x0)[0])
    # first the line brake, then every group braking on its own (B1) from there
    found, why = [], ""
    xa, res, iterations = _solve_stage(law, x0, fallback=True)
    if xa is None:
        return None, res
    checked = _checked(law, xa)
    if isinstance(checked, str):
        why = checked
    else:
        found.append((law, xa, res, *checked))
    law_b = _Law(legx, scenario, spec, impact, via=line_way[-1])
    law_b.brake_law = "group"
    try:
        tau0 = checked[1] if found else law.post(xa)[5].T
    except SpecError:
        tau0 = np.full(law.n, BRAKE_START)
    xb, res_b, it_b = _solve_stage(law_b, np.concatenate([xa, np.log(np.clip(tau0, *BRAKE_RANGE))]), fallback=False)
    iterations += it_b
    if xb is not None:
        checked_b = _checked(law_b, xb)
        if not isinstance(checked_b, str):
            found.append((law_b, xb, res_b, *checked_b))
    if not found:
        return None, why or "the braking after the kick keeps no rule"
    if len(found) == 2:  # the line brake's answer first, the group brake's where it scores higher
        line_score, group_score = (c[0].score(c[0].kick(c[1], c[3])[0]) for c in found)
        if group_score > line_score * (1.0 + SCORE_GAIN):
            found.reverse()
    for law, x, res, scale, tau in found:  # the best that also has a prepare and a return
        plan, why = _plan(legx, scenario, line_plan, line_way, base, iterations, law, x, res, scale, tau)
        if plan is not None:
            break
    return plan, why


def _plan(legx, scenario, line_plan, line_way, base, iterations, law, x, res, scale, tau):
    """(the group plan of the NLP's ``x`` with W's ``scale`` and the braking's ``τ``, "") or (None, why)."""
    leg = legx.leg
    A = law.A
    f, qk, vk = law.kick(x, scale)
    if not law.score(f) > base * (1.0 + SCORE_GAIN):
        return None, "it scores no higher than the line"
    W, T, ts, _ = law.unpack(x)
    W = scale * W
    q_pre = qk - law.A_inv @ (W * (ts - T * (1.0 - np.exp(-ts / T))))
    u, speed, theta_ext, alpha_c, speed_ret, brake, _ = law.post(x, scale, tau)
    q_post = brake.sample(np.array([brake.t1]))[0][0]
    # prepare and return: straight joint-space moves by the first way that keeps the rules
    stance = np.array(leg.q_stance, float)
    lift = legx.pose(0.0, line_plan.knee_lift, 0.0, 0.0) if line_plan.knee_lift else None
    prepares = [("direct", [stance, q_pre]), ("line start", [*line_way, q_pre])]
    if lift is not None:
        prepares.append(("lift", [stance, lift, q_pre]))
    for prepare_way, pre_points in prepares:
        pre_alphas = _rest_moves(legx, scenario, pre_points, ball=True)
        if pre_alphas is not None:
            break
    else:
        return None, "no prepare keeps the rules"
    returns = [("direct", [q_post, stance]), ("start", [q_post, *reversed(pre_points)]),
               ("impact", [q_post, qk, *reversed(pre_points)])]
    if lift is not None:
        returns.append(("lift", [q_post, lift, stance]))
    for return_way, ret_points in returns:
        ret_alphas = _rest_moves(legx, scenario, ret_points, ball=False)
        if ret_alphas is not None:
            break
    else:
        return None, "no return keeps the rules"
    moves, t = [], 0.0

    def rest(points, alphas):
        nonlocal t
        for q0, q1, alpha in zip(points[:-1], points[1:], alphas):
            if alpha is None:
                continue
            dt = 2.0 / math.sqrt(alpha)
            moves.append(Move("rest", t, t + dt, np.array(q0), np.array(q1), alpha=alpha))
            t += dt

    rest(pre_points, pre_alphas)
    b_prepare = t
    moves.append(Move("group", t, t + ts, qk, q_pre, W=W, T=T, A_inv=law.A_inv))
    t += ts
    b_swing = t
    t_ext = theta_ext / speed if alpha_c == 0.0 else (speed - speed_ret) / alpha_c
    if theta_ext > 0.0:
        moves.append(Move("line", t, t + t_ext, qk, u, alpha=alpha_c, speed0=speed))
        t += t_ext
    b_continue = t
    moves.append(Move("brake", t, t + brake.t1, brake.q0, None, W=brake.W, T=brake.T, A_inv=law.A_inv))
    t += brake.t1
    rest(ret_points, ret_alphas)
    return GroupPlan(W=W, T=T, swing_time=ts, q_pre=q_pre, q_kick=qk, v_kick=vk, group_speeds_kick=A @ vk,
                     speed_scale=scale, theta_ext=theta_ext, alpha_continue=alpha_c, brake_law=law.brake_law, brake_times=tau,
                     prepare_way=prepare_way, return_way=return_way, moves=tuple(moves),
                     phase_boundaries=(0.0, b_prepare, b_swing, b_continue, t), nlp_iterations=iterations,
                     nlp_message=str(res.message)), ""


def trajectory_arrays(legx, plan: GroupPlan, rate: float):
    """(t, Q, V, A, T) of the group plan at ``rate`` Hz, torques by inverse dynamics, checked against
    every envelope and range (``improved.check_limits``: a failure is a bug, KickverifyError)."""
    n = int(math.floor(plan.t_kick * rate + 1e-9)) + 1
    t = np.arange(n) / rate
    if t[-1] < plan.t_kick - 1e-12:
        t = np.append(t, plan.t_kick)
    Q, V, Acc = plan.sample_array(t, legx.leg.q_stance)
    T = np.array([legx.kin.torques(Q[i], V[i], Acc[i]) for i in range(len(t))])
    imp.check_limits(legx, t, Q, V, T, "the improved kick's group law")
    return t, Q, V, Acc, T
