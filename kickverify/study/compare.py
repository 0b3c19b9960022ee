"""``compare_kicks``: the whole chain for one robot and spec, as plain data.

The stages, each timed (a stage that cannot run for this robot/spec is recorded with the reason
in ``skipped`` instead of raising): every kick asked for (the analytic kick of the paper, the OCP
optima; :data:`KICK_KINDS` says how each is made), its audit and impact figures, the MuJoCo
replay of every kick in every replay mode, and the analytic kick as a lower bound of each optimum
(``upper_bound``). :func:`compare_kicks` returns what ``results.json`` holds (``reports`` renders
it and adds its figures); :func:`run_chain` returns the objects themselves (trajectories, replays)
for the figures.

Pure: nothing is printed (``progress`` is a callable the caller may pass), nothing is written,
and the robot is not changed (its models are read; :mod:`kickverify.robot.model` keeps scratch
data per thread). The same robot and spec give the same results, apart from wall-clock times.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from kickverify.errors import KickverifyError, SpecError

SCHEMA_VERSION = 3
ANALYTIC = "analytic"
OBJECTIVES = ("foot-speed", "ball-speed", "distance")
"""The OCP objectives the report compares the analytic kick with."""
IMPROVED = "improved"
STANDING = "standing"
"""The whole-body optimum standing on the support foot (foot-speed objective, ocp.standing): a
whole-body trajectory, replayed in standing mode only."""
KICKS = (ANALYTIC, IMPROVED) + OBJECTIVES
"""The kicks of the report, in the order they are made (a later optimum may start from an earlier one):
the paper's design, the improved design (analytic.improved) and the optima."""
MODES = ("fixed-trunk", "standing")
DIRECTED_KICKS = (ANALYTIC, IMPROVED) + OBJECTIVES
"""The kicks of a report for a spec aimed away from straight ahead (``kick_direction_deg`` not 0):
both closed-form designs aimed, and the 3-D optima of that direction, every objective (ocp.solve
plans a directed spec in 3-D: 4-8 s a solve on the knot templates, bench/README.md "The 3-D OCP
from knot templates"; the foot-speed optimum is the later ones' third start)."""
BOUND_OBJECTIVES = ("foot-speed", "ball-speed", "distance")
"""Objectives whose figure a replay also measures (evaluate.bound), so the analytic kick can be
held against the optimum."""


@dataclass
class Chain:
    """Everything the chain produced (objects, not numbers), and why a stage did not run."""

    robot: object
    spec: object
    kicks: tuple = KICKS
    analytic: object = None
    solutions: dict = field(default_factory=dict)   # objective -> OcpSolution
    trajectories: dict = field(default_factory=dict)  # kick -> KickTrajectory
    audits: dict = field(default_factory=dict)
    impacts: dict = field(default_factory=dict)
    replays: dict = field(default_factory=dict)     # (kick, mode) -> ReplayResult
    bound: dict = field(default_factory=dict)       # evaluate.bound.margins of the analytic kick (fixed trunk)
    skipped: dict = field(default_factory=dict)     # stage -> reason
    timings: dict = field(default_factory=dict)     # stage -> s
    swing_law: str = "auto"                          # the improved design's (analytic.improved.SWING_LAWS)
    ball: object = None                             # BallParams other than the spec's (a sweep's turf) for the optima
    solve_options: dict = field(default_factory=dict)  # more keyword arguments of ocp.solve for every optimum


def _quiet(message: str) -> None:
    pass


def _stage(chain: Chain, name: str, say, fn, required: bool = False):
    say(f"{name} ...")
    t0 = time.perf_counter()
    try:
        return fn()
    except KickverifyError as exc:
        if required:
            raise
        chain.skipped[name] = str(exc)
        say(f"{name}: not run: {exc}")
        return None
    finally:
        chain.timings[name] = time.perf_counter() - t0


# ------------------------------------------------------------------------------------ kicks
def _make_analytic(chain: Chain, say):
    """The paper's kick (analytic.generate)."""
    from kickverify.analytic import generate

    chain.analytic = generate(chain.robot, chain.spec)
    return chain.analytic.trajectory


def _make_improved(chain: Chain, say):
    """The improved closed-form design (analytic.improved) with the chain's swing law."""
    from kickverify.analytic.improved import generate

    return generate(chain.robot, chain.spec, swing_law=chain.swing_law).trajectory


def _make_optimum(objective: str):
    """The OCP optimum of ``objective`` from every start (ocp.STARTS); a foot-speed optimum the
    chain already has is the third start of the others. ``chain.solve_options`` go to ocp.solve
    (knots, starts, solver, mode, ...; a ``progress`` there takes the solver's lines instead of ``say``)."""
    def make(chain: Chain, say):
        from kickverify.ocp import solve

        foot = chain.solutions.get("foot-speed")
        known = {"foot-speed": foot.trajectory} if foot is not None else {}
        options = dict(dict(progress=say, known=known, ball=chain.ball), **chain.solve_options)
        sol = solve(chain.robot, chain.spec, objective, **options)
        chain.solutions[objective] = sol
        return sol.trajectory
    return make


def _make_standing(chain: Chain, say):
    """The foot-speed optimum of the whole robot standing on its support foot (ocp.standing), from
    the analytic start (the rest start agrees on the OP2X: README "Standing on one leg"); kept as
    ``chain.solutions["standing"]``. ``chain.solve_options`` other than the fixed-trunk problem's
    own (knots, starts, solver, mode, compiled) go to ocp.solve."""
    from kickverify.ocp import solve

    own = ("knots", "starts", "solver", "mode", "compiled")
    options = dict(dict(progress=say, starts=("analytic",), ball=chain.ball),
                   **{k: v for k, v in chain.solve_options.items() if k not in own})
    sol = solve(chain.robot, chain.spec, "foot-speed", mode="standing", **options)
    chain.solutions[STANDING] = sol
    return sol.trajectory


@dataclass(frozen=True)
class KickKind:
    """How one kick of the chain is made: ``make(chain, say) -> KickTrajectory`` (it may also keep
    its own objects in the chain, e.g. the OCP solution), and the stage name it is timed under."""

    stage: str
    make: object


KICK_KINDS = {
    ANALYTIC: KickKind("analytic", _make_analytic),
    IMPROVED: KickKind("analytic improved", _make_improved),
    **{o: KickKind(f"ocp {o}", _make_optimum(o)) for o in ("foot-speed", "ball-speed", "distance", "min-time")},
    STANDING: KickKind("ocp standing", _make_standing),
}
"""Every kick the chain can make, by name. A new kind of kick (say an optimum standing on one leg)
is a new entry here; :func:`run_chain` and the sweep take kick names from this table."""


def check_kicks(kicks, modes) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``kicks`` and ``modes`` as tuples, each name known; SpecError otherwise."""
    kicks, modes = tuple(kicks), tuple(modes)
    for k in kicks:
        if k not in KICK_KINDS:
            raise SpecError(f"kick {k!r}: give kicks from {', '.join(KICK_KINDS)}")
    for m in modes:
        if m not in MODES:
            raise SpecError(f"replay mode {m!r}: give modes from {', '.join(MODES)}")
    if len(set(kicks)) != len(kicks) or len(set(modes)) != len(modes):
        raise SpecError("a kick or a replay mode is named twice; name each once")
    return kicks, modes


def run_chain(robot, spec, kicks=KICKS, modes=MODES, progress=None, solve_options=None, required=(),
              swing_law="auto") -> Chain:
    """Make every kick of ``kicks`` (in that order), audit it, compute its impact figures, replay it
    in every mode of ``modes``, and hold the analytic kick against the optima (upper bound).

    ``modes=()`` replays nothing (``kickverify check`` and ``solve``: the kicks, their audits and
    impact figures only). ``solve_options``: more keyword arguments of ``ocp.solve`` for every
    optimum (knots, starts, solver, compiled, mode, envelope_margin, progress). ``required``: kicks
    whose error is raised (the chain stops there) instead of being recorded in ``skipped``.
    ``swing_law``: the improved design's (analytic.improved.generate); ``"group"`` straight ahead
    makes it a 3-D kick, so the fixed-trunk optima are then the 3-D ones (``plane="3d"``, unless
    ``solve_options`` name a plane), which bound it."""
    # imported here: reports imports this module before it picks MuJoCo's GL backend (MUJOCO_GL
    # must be set before mujoco is first imported), and ocp/analytic load compiled code
    from kickverify.evaluate.audit import audit
    from kickverify.evaluate.bound import margins
    from kickverify.evaluate.impact import impact_figures
    from kickverify.sim.replay import replay

    from kickverify.analytic.improved import check_swing_law

    kicks, modes = check_kicks(kicks, modes)
    check_swing_law(swing_law)
    say = progress or _quiet
    solve_options = dict(solve_options or {})
    if swing_law == "group" and not float(getattr(spec, "kick_direction_deg", 0.0) or 0.0):
        solve_options.setdefault("plane", "3d")
    chain = Chain(robot=robot, spec=spec, kicks=kicks, solve_options=solve_options, swing_law=swing_law)
    for kick in kicks:
        kind = KICK_KINDS[kick]
        tr = _stage(chain, kind.stage, say, lambda k=kind: k.make(chain, say), required=kick in required)
        if tr is not None:
            chain.trajectories[kick] = tr
    leg = list(robot.leg_model().joint_names)
    for kick, tr in chain.trajectories.items():
        chain.audits[kick] = audit(robot, tr)
        if list(tr.joint_names) == leg:  # the impact model is the kicking leg's, trunk fixed
            chain.impacts[kick] = impact_figures(robot, tr, spec)
        else:  # a whole-body plan (the standing OCP) has its own contact figures
            chain.skipped[f"impact {kick}"] = "a whole-body kick: the impact model is the kicking leg's, trunk fixed"
    if not robot.floating and "standing" in modes:
        chain.skipped["replay standing"] = f"robot {robot.name} has a fixed base: no standing replay"
        modes = tuple(m for m in modes if m != "standing")
    for kick, tr in chain.trajectories.items():
        for mode in modes:
            if tr.contact_wrench is not None and mode != "standing":
                continue  # a whole-body plan on one foot replays standing only
            r = _stage(chain, f"replay {kick} {mode}", say, lambda t=tr, m=mode: replay(robot, t, m, spec=spec))
            if r is not None:
                chain.replays[(kick, mode)] = r
    optima = {o: s for o, s in chain.solutions.items()
              if o in BOUND_OBJECTIVES and (o, "fixed-trunk") in chain.replays}
    if ("analytic", "fixed-trunk") in chain.replays and optima:
        chain.bound = margins(optima, {o: chain.replays[(o, "fixed-trunk")] for o in optima},
                              [("analytic", chain.replays[("analytic", "fixed-trunk")])])
    return chain


def compare_kicks(robot, spec, kicks=KICKS, modes=MODES, progress=None) -> dict:
    """The content of ``results.json`` for one robot and spec (without the report's own
    ``figures`` list and figure timing): see the module docstring."""
    return results_json(run_chain(robot, spec, kicks, modes, progress), robot.summary())


# ------------------------------------------------------------------------------------ numbers
def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def summary_rows(chain: Chain) -> list[dict]:
    """The summary table: one row per figure, a value per kick, the ratio analytic/optimal."""
    rows = []

    def add(key, label, unit, per_kick, optimal_kick, better="higher"):
        values = {k: _num(per_kick(k)) for k in chain.trajectories}
        a, o = values.get("analytic"), values.get(optimal_kick)
        ratio = a / o if (a is not None and o not in (None, 0.0)) else None
        rows.append(dict(key=key, label=label, unit=unit, values=values, optimal=optimal_kick, ratio=ratio,
                         better=better))

    imp = chain.impacts
    r = chain.replays
    from kickverify.evaluate.bound import replayed_figures

    def model(k, figure):
        """The impact model's figure: evaluate.impact's for a kicking-leg plan, the whole-body OCP's
        own (its impact model on the standing robot) for a whole-body plan."""
        if k in imp:
            return getattr(imp[k], figure)
        if k == STANDING and k in chain.solutions:
            return getattr(chain.solutions[k], figure)
        return None

    def replayed(k, mode, figure):
        return replayed_figures(r[(k, mode)])[figure] if (k, mode) in r else None

    # headline: how far and how fast the ball goes, each against the optimum of that same figure
    for mode in MODES:
        add(f"kick_distance_{mode}", f"ball distance along the kick, replay {mode}", "m",
            lambda k, m=mode: replayed(k, m, "distance"), "distance")
    add("distance_model", "ball distance along the kick, closed form from the impact model", "m",
        lambda k: model(k, "distance"), "distance")
    for mode in MODES:
        add(f"ball_speed_{mode}", f"ball launch speed along the kick, replay {mode}", "m/s",
            lambda k, m=mode: replayed(k, m, "ball-speed"), "ball-speed")
    add("ball_exit_speed", "ball exit speed along the kick (impact model)", "m/s", lambda k: model(k, "ball_exit_speed"), "ball-speed")
    add("impact_foot_speed", "impact foot speed (plan)", "m/s", lambda k: chain.trajectories[k].impact_foot_speed, "foot-speed")
    add("impact_foot_speed_fixed-trunk", "impact foot speed, replay fixed-trunk", "m/s",
        lambda k: replayed(k, "fixed-trunk", "foot-speed"), "foot-speed")
    add("effective_mass", "leg effective mass at the contact", "kg", lambda k: model(k, "effective_mass"), "ball-speed")
    for mode in MODES:
        add(f"ball_launch_elevation_{mode}", f"ball launch elevation, replay {mode}", "deg",
            lambda k, m=mode: r[(k, m)].ball_launch_elevation_deg if (k, m) in r else None, "distance")
    add("t_impact", "time to impact", "s", lambda k: chain.trajectories[k].impact_time, "foot-speed", "lower")
    add("t_kick", "kick time t_k", "s", lambda k: chain.trajectories[k].t[-1], "foot-speed", "lower")
    add("f_gait", "gait frequency f_g = 1/t_k", "Hz", lambda k: 1.0 / chain.trajectories[k].t[-1], "foot-speed")
    add("max_torque_over_envelope", "peak torque over the envelope", "-", lambda k: chain.audits[k].max_usage, "foot-speed",
        "lower")
    add("feasible", "within every limit (audit)", "bool", lambda k: float(chain.audits[k].feasible), "foot-speed")
    for mode in MODES:
        add(f"fell_{mode}", f"robot fell, replay {mode}", "bool",
            lambda k, m=mode: float(chain.replays[(k, m)].fell) if (k, m) in chain.replays else None, "foot-speed",
            "lower")
    return rows


def feet_rule_notes(chain: Chain) -> list[str]:
    """A directed spec: whether each closed-form design keeps the 3-D optimum's feet rule
    (evaluate.audit.feet_rule); one that leaves it is not bounded by that optimum."""
    if not float(getattr(chain.spec, "kick_direction_deg", 0.0) or 0.0):
        return []
    from kickverify.evaluate.audit import FEET_RULE_TOL, feet_rule

    out = []
    for kick, name in ((ANALYTIC, "paper design"), (IMPROVED, "improved design")):
        tr = chain.trajectories.get(kick)
        if tr is None:
            continue
        past, when = feet_rule(chain.robot, chain.spec, tr)
        if past > FEET_RULE_TOL:
            out.append(f"**Feet rule ({name}).** Its foot's box goes {100 * past:.1f} cm past the plane between the feet "
                       f"(t = {when:.3f} s), which the 3-D optimum keeps its foot behind: the optimum is not a bound on "
                       "this design, and the ratio compares two tasks (README \"Kick directions\").")
    return out


def findings(chain: Chain) -> list[str]:
    """Where the analytic design loses to the optimum, named from the numbers."""
    out = replay_notes(chain) + feet_rule_notes(chain)
    a = chain.analytic
    if a is None and "analytic" not in chain.kicks:
        return out
    if a is None:
        return [f"The analytic kick could not be built for this spec: {chain.skipped.get('analytic')}"] + out
    f = a.figures()
    au = chain.audits["analytic"]
    opt = chain.solutions.get("foot-speed")
    if not au.feasible:
        fails = [c for c in au.failed()]
        worst = "; ".join(c.detail if c.name.startswith(("envelope", "speed")) else f"{c.name}: {c.detail}"
                          for c in fails[:4])
        out.append(f"**Feasibility.** The analytic kick breaks {len(fails)} limit(s): "
                   + ", ".join(c.name for c in fails) + f". Worst: {worst}.")
    else:
        out.append("**Feasibility.** The analytic kick stays within every torque, speed and joint limit.")
    from kickverify.analytic.joint import hip_envelope

    hip_torque_at_rest = hip_envelope(chain.robot.leg_model())[1](0.0)
    out.append(f"**Torque falling with speed.** The paper holds τ_h constant up to ω_k. On the envelope, "
               f"τ_h = {f['torque_hip']:.1f} N m is all the hip has left at ω_k = {f['omega_kick']:.2f} rad/s "
               f"({f['omega_kick'] / f['omega_max']:.0%} of the no-load speed {f['omega_max']:.2f} rad/s), although at rest it "
               f"could give {hip_torque_at_rest:.1f} N m. "
               + (f"The optimum uses the whole envelope (peak {chain.audits['foot-speed'].max_usage:.0%} of what it allows) "
                  f"and reaches the ball in {opt.t_impact:.3f} s against the analytic "
                  f"{chain.trajectories['analytic'].impact_time:.3f} s."
                  if opt else ""))
    i5, ifull, ilinks = f["inertia_leg_five_mass"], f["inertia_leg_full"], f["inertia_leg_links"]
    out.append(f"**Inertia approximation.** The five-mass model gives I_l = {i5:.3f} kg m², the full rigid-body model "
               f"{ilinks:.3f} kg m² (links) and {ifull:.3f} kg m² with the reflected rotor inertia the hip must also "
               f"accelerate: with the five-mass value α_k would be {ifull / i5 - 1:+.0%} off, and t_sw = ω_k/α_k with it.")
    if opt is not None and chain.robot.kick.knee:
        leg = chain.robot.leg_model()
        k_i = leg.index(leg.knee)
        h_i = leg.index(leg.hip_pitch)
        import numpy as np

        ta, to = chain.trajectories["analytic"], opt.trajectory
        va = np.array([np.interp(ta.impact_time, ta.t, ta.v[:, j]) for j in range(leg.nq)])
        vo = np.array([np.interp(to.impact_time, to.t, to.v[:, j]) for j in range(leg.nq)])
        out.append(f"**The knee.** At impact the analytic kick moves the hip at {va[h_i]:+.2f} rad/s and the knee at "
                   f"{va[k_i]:+.2f} rad/s (the knee motion is only what the eq-(10) foot path forces on the IK); the optimum "
                   f"moves them at {vo[h_i]:+.2f} and {vo[k_i]:+.2f} rad/s. Foot speed: analytic "
                   f"{ta.impact_foot_speed:.2f} m/s, optimum {to.impact_foot_speed:.2f} m/s "
                   f"(ratio {ta.impact_foot_speed / to.impact_foot_speed:.3f}).")
    ft, st = chain.replays.get(("analytic", "fixed-trunk")), chain.replays.get(("analytic", "standing"))
    if ft is not None and st is not None:
        # a share lost only against a positive baseline, and only between two kicks that happened
        valid = not getattr(ft, "problems", ()) and not getattr(st, "problems", ())
        lost = (f"{1 - st.kick_distance_m / ft.kick_distance_m:+.0%} lost" if valid and ft.kick_distance_m > 0
                else "no share lost given: " + ("a replay is not a kick, see above" if not valid
                                                else "the fixed-trunk ball did not move"))
        out.append(f"**Balance.** Standing on one leg instead of a fixed trunk, the analytic kick sends the ball "
                   f"{st.kick_distance_m:.2f} m instead of {ft.kick_distance_m:.2f} m ({lost}); the robot "
                   f"{'fell' if st.fell else 'did not fall'} (tilt up to {st.max_trunk_tilt_deg:.1f}°, support foot slip "
                   f"{st.support_slip_m * 1000:.1f} mm).")
    out += _standing_findings(chain)
    if chain.bound:
        parts, gaps = [], []
        labels = {"foot-speed": "impact foot speed", "ball-speed": "ball speed along the kick", "distance": "distance"}
        for o, m in chain.bound.items():
            if m.get("best") is None:
                continue
            parts.append(f"{labels[o]} {m['best']:.3f} against the optimum's {m['optimum_replayed']:.3f} replayed "
                         f"({m['margin_over_replayed_optimum']:+.1%}) and {m['optimum_planned']:.3f} planned "
                         f"({m['margin_over_plan']:+.1%})")
            gaps.append(f"{labels[o]} {m['plan_to_replay']:+.1%}")
        beaten = [o for o, m in chain.bound.items() if m.get("best") is not None
                  and max(m["margin_over_replayed_optimum"], m["margin_over_plan"]) > 0.01]
        out.append("**The optimum as an upper bound.** Replayed with the trunk fixed, the analytic kick reaches "
                   + "; ".join(parts) + ". "
                   + ("It beats no optimum by more than 1 %." if not beaten else
                      f"It beats the optimum of {', '.join(beaten)} by more than 1 %: see the modelling gap.")
                   + " The optima's own replays differ from their plans by " + ", ".join(gaps)
                   + ": the plan's impact model treats the leg as a passive inertia during the ball's 10 ms on the "
                   "foot, while in MuJoCo the actuators keep pushing (replayed with them off during the contact, "
                   "`passive_contact`, the optima's ball speed and distance come within 0.1 % and 0.5 % of their "
                   "plans: bench/README.md).")
    ri = chain.replays.get((IMPROVED, "fixed-trunk"))
    if ri is not None and IMPROVED in chain.audits:
        from kickverify.evaluate.bound import replayed_figures

        fi = replayed_figures(ri)
        parts = []
        for objective, label, unit in (("ball-speed", "ball speed along the kick", "m/s"), ("distance", "distance", "m"),
                                       ("foot-speed", "impact foot speed", "m/s")):
            ro = chain.replays.get((objective, "fixed-trunk"))
            if ro is not None:
                best = replayed_figures(ro)[objective]
                parts.append(f"{label} {fi[objective]:.3f} {unit} ({fi[objective] / best:.3f} of the {objective} optimum's "
                             f"{best:.3f})")
        ok = chain.audits[IMPROVED].feasible
        tr = chain.trajectories.get(IMPROVED)
        law = ("every actuator group on its own envelope law (the group law)" if tr is not None
               and tr.parameters.get("swing_law") == "group" else "envelope swing law")
        out.append(f"**The improved design** ({law}, the leg's own path, impact placed by the impact "
                   f"model: README \"The improved design\") is {'within every limit' if ok else 'NOT within every limit'}"
                   + (f"; replayed with the trunk fixed it reaches " + "; ".join(parts) if parts else "") + ".")
    ball = chain.solutions.get("ball-speed")
    if ball is not None:
        ia = chain.impacts["analytic"]
        out.append(f"**Impulse, not foot speed.** The ball leaves along the contact normal n at v_n (1+e) M_eff/(M_eff+m_b), of which n·d goes along the kick: the analytic kick meets "
                   f"the ball with M_eff = {ia.effective_mass:.2f} kg, the ball-speed optimum with "
                   f"{ball.effective_mass:.2f} kg; model exit speeds {ia.ball_exit_speed:.2f} against "
                   f"{ball.ball_exit_speed:.2f} m/s (ratio {ia.ball_exit_speed / ball.ball_exit_speed:.3f}).")
    return out


def _standing_findings(chain: Chain) -> list[str]:
    """What balance costs: the whole-body optimum replayed standing, against the fixed-trunk
    foot-speed optimum replayed with the trunk fixed and standing."""
    ws = chain.replays.get((STANDING, "standing"))
    sol = chain.solutions.get(STANDING)
    if ws is None or sol is None:
        return []
    ff, fs = chain.replays.get(("foot-speed", "fixed-trunk")), chain.replays.get(("foot-speed", "standing"))
    c = _contact(chain.robot, sol.trajectory)
    text = (f"**The whole-body optimum standing on one leg** (ocp.standing) plans {sol.impact_foot_speed:.2f} m/s at "
            f"the toe, the ball at {sol.ball_exit_speed:.2f} m/s and {sol.distance:.2f} m (closed form), the support "
            f"foot's centre of pressure at least {c['min_cop_margin_m'] * 1000:.0f} mm inside its sole, friction ratio "
            f"up to {c['max_friction_ratio']:.2f}, normal force at least {c['min_normal_force_n']:.0f} N. Replayed "
            f"standing (whole-body tracking, sim.wholebody) it meets the ball at {ws.impact_foot_speed:.2f} m/s "
            f"({ws.impact_foot_speed / sol.impact_foot_speed - 1:+.1%} of the plan) and sends it {ws.kick_distance_m:.2f} m; "
            f"the robot {'FELL' if ws.fell else 'stays up'} (support foot slip {ws.support_slip_m * 1000:.1f} mm).")
    if ff is not None:
        text += (f" With the trunk fixed the foot-speed optimum reaches {ff.impact_foot_speed:.2f} m/s and "
                 f"{ff.kick_distance_m:.2f} m")
        if fs is not None:
            text += (f"; that plan replayed standing {fs.impact_foot_speed:.2f} m/s and {fs.kick_distance_m:.2f} m"
                     + (" (it fell)" if fs.fell else ""))
        text += "."
        if fs is not None and ff.kick_distance_m > 0:
            text += (f" What balance costs: the fixed-trunk plan replayed standing keeps "
                     f"{fs.kick_distance_m / ff.kick_distance_m:.0%} of its distance;")
        else:
            text += " What balance costs:"
        if ff.impact_foot_speed > 0 and ff.kick_distance_m > 0:
            text += (f" planned standing, the whole robot adds to the swing instead "
                     f"({ws.impact_foot_speed / ff.impact_foot_speed - 1:+.0%} toe speed, "
                     f"{ws.kick_distance_m / ff.kick_distance_m - 1:+.0%} distance against the fixed-trunk "
                     f"optimum with the trunk fixed).")
    return [text]


def replay_notes(chain: Chain) -> list[str]:
    """Replays whose numbers do not describe the planned kick, and why."""
    out = []
    for (kick, mode), r in chain.replays.items():
        for problem in getattr(r, "problems", ()):
            out.append(f"**Replay {kick}, {mode}: NOT A KICK.** {problem[0].upper()}{problem[1:]}.")
        if r.ball_contacts == 0 and not getattr(r, "problems", ()):
            out.append(f"**Replay {kick}, {mode}.** The foot never touched the ball in MuJoCo (planned impact at "
                       f"{r.trajectory_impact_time:.3f} s): check the robot's collision shapes at the contact frame.")
        elif math.isfinite(r.impact_time) and r.impact_time < 0:
            out.append(f"**Replay {kick}, {mode}.** The robot touched the ball {-r.impact_time:.3f} s before the kick "
                       "started (while shifting its weight), so the kick's figures do not describe this replay.")
        if r.fell:
            out.append(f"**Replay {kick}, {mode}.** The robot fell (lowest trunk height {r.min_trunk_height:.2f} m, "
                       f"tilt up to {r.max_trunk_tilt_deg:.0f}°).")
    return out


def results_json(chain: Chain, summary: dict) -> dict:
    def traj_info(tr):
        return dict(source=tr.source, samples=len(tr.t), duration_s=float(tr.t[-1]), impact_time=tr.impact_time,
                    impact_foot_speed=tr.impact_foot_speed)

    data = dict(
        schema_version=SCHEMA_VERSION,
        versions=_versions(),
        robot=summary,
        spec=chain.spec.to_dict(),
        skipped=dict(chain.skipped),
        timings_s={k: round(v, 3) for k, v in chain.timings.items()},
        analytic=({k: v for k, v in chain.analytic.figures().items()} if chain.analytic else None),
        ocp={o: dict(s.stats.to_dict(), impact_foot_speed=s.impact_foot_speed, ball_exit_speed=s.ball_exit_speed,
                     distance=s.distance, launch_velocity=s.launch_velocity, edge_offset=s.edge_offset,
                     effective_mass=s.effective_mass, t_impact=s.t_impact, t_kick=s.t_kick, starts=s.starts,
                     starts_agreed=sum(bool(x["agreed"]) for x in s.starts))
             for o, s in chain.solutions.items()},
        contact={o: _contact(chain.robot, s.trajectory) for o, s in chain.solutions.items()
                 if s.trajectory.contact_wrench is not None},
        trajectories={k: traj_info(t) for k, t in chain.trajectories.items()},
        audits={k: a.to_dict() for k, a in chain.audits.items()},
        upper_bound=chain.bound,
        impacts={k: dict(effective_mass=i.effective_mass, ball_exit_speed=i.ball_exit_speed, distance=i.distance,
                         normal_speed=i.normal_speed, foot_speed_kick=i.foot_speed_kick, gap_m=i.gap)
                 for k, i in chain.impacts.items()},
        replays={f"{k}/{m}": r.to_dict() for (k, m), r in chain.replays.items()},
        summary=summary_rows(chain),
        findings=findings(chain),
    )
    return _clean(data)


def _contact(robot, trajectory) -> dict:
    """A whole-body plan's contact figures (ocp.standing.contact_figures)."""
    from kickverify.ocp.standing import contact_figures

    return contact_figures(robot, trajectory)


def _versions() -> dict:
    """The versions that made the numbers (the bridge is compiled against pin and casadi)."""
    import casadi
    import mujoco
    import numpy
    import pinocchio

    import kickverify

    return dict(kickverify=kickverify.__version__, pinocchio=pinocchio.__version__, casadi=casadi.__version__,
                mujoco=mujoco.__version__, numpy=numpy.__version__)


def _clean(x):
    """JSON-safe: numpy to lists/floats, non-finite floats to None."""
    import numpy as np

    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        return _num(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x
