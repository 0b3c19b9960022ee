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
  does not slide across the ball (its velocity has none either).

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
(C1)'s least deceleration, then the braking of §4 to rest on the same line (so the continue and the
braking are one straight line, as the line design's). return: rest to rest back to the stance
(directly, by q_pre and the prepare's way, or by the lifted stance). Every move keeps the rules
and the envelope by (R1), (C1) and the braking bound; the 1 kHz trajectory is checked against every
envelope and range before it is returned.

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

CHECK_STEP = 0.0005    #: s: the swing's check after the NLP (and W's scale, if it fails)
BALL_FREE_S = 0.006    #: s before the impact from which the foot's box may touch the ball (the edge may not)
MAX_ITER = 200         #: SLSQP iterations per solve (the designs measured converge in 40-100)
T_RANGE = (0.005, 1.0)  #: s: the time constants' bounds
SWING_TIME_RANGE = (0.05, 0.8)  #: s: the swing's duration bounds
POST_SAMPLES = 20      #: poses of the continue and braking line the NLP checks
ROW_SLACK = 1e-6       #: every inequality of the NLP is kept this far inside (so the checks after it pass)
SAMPLE_STEPS = (60, 120)  #: SAMPLES of the NLP's solves: the first, then (warm) the second if the check finds an excess
SCORE_GAIN = 1e-6      #: the group plan replaces the line plan only if it scores this much higher (relative)


@dataclass(frozen=True)
class Move:
    """One piece of a group plan over [t0, t1) in joint space (leg coordinates)."""

    kind: str            #: "rest" (rest to rest, ±α on u ∈ [0, 1]), "group" (G1-G2) or "line" (constant deceleration)
    t0: float
    t1: float
    q0: np.ndarray       #: rest: start pose; group: impact pose q_k; line: start pose
    q1: np.ndarray       #: rest: end pose; group: unused (q_pre); line: unit direction û
    alpha: float = 0.0   #: rest: α on u; line: the deceleration along û
    speed0: float = 0.0  #: line: the speed along û at t0
    W: np.ndarray = None  #: group: W_a
    T: np.ndarray = None  #: group: T_a
    A_inv: np.ndarray = None  #: group: A⁻¹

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
    alpha_brake: float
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
                    theta_ext=self.theta_ext, alpha_continue=self.alpha_continue, alpha_brake=self.alpha_brake,
                    prepare_via_line=self.prepare_way, return_via_line=self.return_way,
                    t_pre=b[1] - b[0], t_ext=b[3] - b[2], t_ret=b[4] - b[3], t_kick=self.t_kick,
                    f_gait=self.f_gait, t_impact=self.t_impact, nlp_iterations=self.nlp_iterations)


class _Law:
    """(G1)-(G2) on a leg, with the NLP's functions (module docstring)."""

    def __init__(self, legx, scenario, spec, impact: str, via=None):
        self.legx, self.sc, self.spec = legx, scenario, spec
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

    def swing(self, x, times=None, scale=1.0):
        W, T, ts, qk = self.unpack(x)
        t = np.linspace(0.0, ts, self.samples) if times is None else times
        m = Move("group", 0.0, ts, qk, None, W=scale * W, T=T, A_inv=self.A_inv)
        q, v, a = m.sample(t)
        return t, q, v, a, (v @ self.A.T)

    def kick(self, x, scale=1.0):
        """(impact figures, q_k, q̇ at the impact)."""
        W, T, ts, qk = self.unpack(x)
        v = self.A_inv @ (scale * W * (1.0 - np.exp(-ts / T)))
        from kickverify.task.impact import impact_figures

        return impact_figures(self.legx.robot, imp._ImpactAt(0.0), self.spec, q=qk, v=v, scenario=self.sc), qk, v

    def score(self, f) -> float:
        vd, D = float(f.ball_exit_speed), float(f.distance)
        return {"ball-speed": vd, "distance": D, "balanced": vd * D if vd > 0 else -math.inf}[self.impact]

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

    def post(self, x, scale=1.0):
        """The continue and the braking along û (module docstring): (û, speed at the impact, θ_ext,
        α_c, speed at θ_ext, α_b, arc to rest). SpecError where the envelope allows none."""
        legx, spec = self.legx, self.spec
        _, qk, vk = self.kick(x, scale)
        speed = float(np.linalg.norm(vk))
        if not speed > 0.0:
            raise SpecError("the group law's swing does not move the leg")
        u = vk / speed
        line = lambda s0, s1: [qk + s * u for s in np.linspace(s0, s1, POST_SAMPLES)]  # noqa: E731
        theta_ext = imp._theta_ext(spec, speed)
        alpha_c = imp.continue_deceleration(legx.terms(line(0.0, theta_ext), u), legx.stall, legx.no_load, speed)
        if spec.t_ext is not None:
            if speed - alpha_c * spec.t_ext <= 0.0:
                raise SpecError("the continue would stop the leg before t_ext")
            theta_ext = speed * spec.t_ext - 0.5 * alpha_c * spec.t_ext ** 2
        speed_ret_sq = speed * speed - 2.0 * alpha_c * theta_ext
        if speed_ret_sq <= 0.0:
            raise SpecError("the continue would stop the leg before theta_ext")
        speed_ret = math.sqrt(speed_ret_sq)
        span = 0.3
        for _ in range(10):
            alpha_b = imp.brake_deceleration(legx.terms(line(theta_ext, theta_ext + span), u), legx.stall,
                                             legx.no_load, speed_ret)
            s_post = theta_ext + speed_ret ** 2 / (2.0 * alpha_b)
            if s_post <= theta_ext + span:
                return u, speed, theta_ext, alpha_c, speed_ret, alpha_b, s_post
            span = s_post - theta_ext + 0.02
        raise SpecError("the braking range did not settle")

    def post_rows(self, x, scale=1.0):
        """The ranges, the floor and the feet rule along the continue and the braking."""
        legx = self.legx
        try:
            u, *_, s_post = self.post(x, scale)
        except SpecError:
            return np.full(POST_SAMPLES * (2 * self.n + 2), -1.0)
        _, qk, _ = self.kick(x, scale)
        q = qk + np.outer(np.linspace(0.0, s_post, POST_SAMPLES), u)
        P, R = zip(*(legx.sole_pose(qq) for qq in q))
        floor, feet, _ = legx.clearances_along(np.array(P), np.array(R), self.sc)
        return np.concatenate([(q - self.lo).ravel(), (self.hi - q).ravel(), 10.0 * (floor - imp.SOLE_CLEARANCE),
                               10.0 * (feet - FEET_MARGIN)])

    def inequalities(self, x):
        t, q, v, a, omega = self.swing(x)
        _, _, ts, qk = self.unpack(x)
        rows = np.concatenate([self.envelope_rows(q, v, a, omega), (q - self.lo).ravel(), (self.hi - q).ravel(),
                               self.rule_rows(t, q, ts, qk), self.post_rows(x), self.prepare_rows(q[0])])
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
        """SLSQP's bounds of x = (W, ln T, t_s, q_k)."""
        return ([(-w, w) for w in self.legx.no_load] + [tuple(math.log(b) for b in T_RANGE)] * self.n
                + [SWING_TIME_RANGE] + list(zip(self.lo, self.hi)))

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
    x, iterations = x0, 0
    for law.samples in SAMPLE_STEPS:  # denser where the check after the NLP finds an excess between its samples
        res = law.solve(x)
        iterations += int(res.nit)
        if not law.feasible(res.x) and law.samples == SAMPLE_STEPS[0]:
            # no feasible iterate: the swing's rules alone first (no continue, braking or prepare
            # rows), then every rule from there (OP2X +35 deg)
            swing_only = _Law(legx, scenario, spec, impact)
            swing_only.post_rows = lambda x, scale=1.0: np.zeros(0)
            first = swing_only.solve(x)
            res = law.solve(first.x)
            iterations += int(first.nit) + int(res.nit)
        x = res.x
        if not law.feasible(x):
            return None, f"the NLP ended infeasible ({res.message})"
        if _check_swing(law, x, 1.0):
            break
    scale = 1.0
    if not _check_swing(law, x, 1.0):
        lo, hi = 0.9, 1.0
        if not _check_swing(law, x, lo):
            return None, "the swing leaves an envelope between the NLP's samples"
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _check_swing(law, x, mid) else (lo, mid)
        scale = lo
        t, q, *_ = law.swing(x, scale=scale)
        if law.rule_rows(t, q, law.unpack(x)[2], law.unpack(x)[3]).min() < -1e-7:
            return None, "the slowed swing breaks a rule"
    f, qk, vk = law.kick(x, scale)
    if not law.score(f) > base * (1.0 + SCORE_GAIN):
        return None, "it scores no higher than the line"
    W, T, ts, _ = law.unpack(x)
    W = scale * W
    q_pre = qk - law.A_inv @ (W * (ts - T * (1.0 - np.exp(-ts / T))))
    # continue and braking: one straight line along the impact velocity (module docstring)
    try:
        u, speed, theta_ext, alpha_c, speed_ret, alpha_b, s_post = law.post(x, scale)
    except SpecError as exc:
        return None, str(exc)
    if law.post_rows(x, scale).min() < -1e-7:
        return None, "the continue or the braking takes a joint out of its range or the foot to the floor or the support foot"
    q_post = qk + s_post * u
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
    t_brake = speed_ret / alpha_b
    moves.append(Move("line", t, t + t_brake, qk + theta_ext * u, u, alpha=alpha_b, speed0=speed_ret))
    t += t_brake
    rest(ret_points, ret_alphas)
    return GroupPlan(W=W, T=T, swing_time=ts, q_pre=q_pre, q_kick=qk, v_kick=vk, group_speeds_kick=A @ vk,
                     speed_scale=scale, theta_ext=theta_ext, alpha_continue=alpha_c, alpha_brake=alpha_b,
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
