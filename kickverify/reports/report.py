"""The comparison report: the whole chain for one robot and spec.

Stages (each timed; a stage that cannot run for this robot/spec is recorded with the reason, and
the report says so instead of showing numbers): the analytic kick and its audit, the OCP with
``foot-speed`` and with ``ball-speed`` and their audits, the MuJoCo replays of every kick in
``fixed-trunk`` and ``standing`` mode, the figures. Output, written into a temporary directory
and moved into place in one step: ``report.html`` (self-contained), ``report.md``,
``results.json`` (schema ``results.schema.json``), ``figures/*.png``.
"""

from __future__ import annotations

import base64
import html
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from kickverify.errors import KickverifyError
from kickverify.io import check_writable_dir, staged_dir

SCHEMA_VERSION = 3
SCHEMA_FILE = Path(__file__).resolve().parent / "results.schema.json"
KICKS = ("analytic", "foot-speed", "ball-speed", "distance")
OBJECTIVES = ("foot-speed", "ball-speed", "distance")
MODES = ("fixed-trunk", "standing")


class Progress:
    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.t0 = time.perf_counter()

    def __call__(self, message: str) -> None:
        if self.enabled:
            print(f"[{time.perf_counter() - self.t0:6.1f} s] {message}", file=sys.stderr, flush=True)


@dataclass
class Chain:
    """Everything the chain produced (objects, not numbers), and why a stage did not run."""

    robot: object
    spec: object
    analytic: object = None
    solutions: dict = field(default_factory=dict)   # objective -> OcpSolution
    trajectories: dict = field(default_factory=dict)  # kick -> KickTrajectory
    audits: dict = field(default_factory=dict)
    impacts: dict = field(default_factory=dict)
    replays: dict = field(default_factory=dict)     # (kick, mode) -> ReplayResult
    bound: dict = field(default_factory=dict)       # evaluate.bound.margins of the analytic kick (fixed trunk)
    skipped: dict = field(default_factory=dict)     # stage -> reason
    timings: dict = field(default_factory=dict)     # stage -> s


def _stage(chain: Chain, name: str, say, fn):
    say(f"{name} ...")
    t0 = time.perf_counter()
    try:
        return fn()
    except KickverifyError as exc:
        chain.skipped[name] = str(exc)
        say(f"{name}: not run: {exc}")
        return None
    finally:
        chain.timings[name] = time.perf_counter() - t0


def run_chain(robot, spec, say) -> Chain:
    from kickverify.analytic import generate
    from kickverify.evaluate.audit import audit
    from kickverify.evaluate.impact import impact_figures
    from kickverify.sim.replay import replay
    from kickverify.ocp import solve

    chain = Chain(robot=robot, spec=spec)
    chain.analytic = _stage(chain, "analytic", say, lambda: generate(robot, spec))
    if chain.analytic is not None:
        chain.trajectories["analytic"] = chain.analytic.trajectory
    for objective in OBJECTIVES:
        # every start (ocp.STARTS); the foot-speed optimum just solved is the third start of the others
        foot = chain.solutions.get("foot-speed")
        known = {"foot-speed": foot.trajectory} if foot is not None else {}
        sol = _stage(chain, f"ocp {objective}", say,
                     lambda o=objective, k=known: solve(robot, spec, o, progress=say, known=k))
        if sol is not None:
            chain.solutions[objective] = sol
            chain.trajectories[objective] = sol.trajectory
    for kick, tr in chain.trajectories.items():
        chain.audits[kick] = audit(robot, tr)
        chain.impacts[kick] = impact_figures(robot, tr, spec)
    modes = MODES if robot.floating else ("fixed-trunk",)
    if not robot.floating:
        chain.skipped["replay standing"] = f"robot {robot.name} has a fixed base: no standing replay"
    for kick, tr in chain.trajectories.items():
        for mode in modes:
            r = _stage(chain, f"replay {kick} {mode}", say, lambda t=tr, m=mode: replay(robot, t, m, spec=spec))
            if r is not None:
                chain.replays[(kick, mode)] = r
    from kickverify.evaluate.bound import margins

    optima = {o: s for o, s in chain.solutions.items() if (o, "fixed-trunk") in chain.replays}
    if ("analytic", "fixed-trunk") in chain.replays and optima:
        chain.bound = margins(optima, {o: chain.replays[(o, "fixed-trunk")] for o in optima},
                              [("analytic", chain.replays[("analytic", "fixed-trunk")])])
    return chain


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
        values = {k: _num(per_kick(k)) for k in KICKS if k in chain.trajectories}
        a, o = values.get("analytic"), values.get(optimal_kick)
        ratio = a / o if (a is not None and o not in (None, 0.0)) else None
        rows.append(dict(key=key, label=label, unit=unit, values=values, optimal=optimal_kick, ratio=ratio,
                         better=better))

    imp = chain.impacts
    r = chain.replays
    from kickverify.evaluate.bound import replayed_figures

    def replayed(k, mode, figure):
        return replayed_figures(r[(k, mode)])[figure] if (k, mode) in r else None

    # headline: how far and how fast the ball goes, each against the optimum of that same figure
    for mode in MODES:
        add(f"kick_distance_{mode}", f"ball distance along the kick, replay {mode}", "m",
            lambda k, m=mode: replayed(k, m, "distance"), "distance")
    add("distance_model", "ball distance along the kick, closed form from the impact model", "m",
        lambda k: imp[k].distance, "distance")
    for mode in MODES:
        add(f"ball_speed_{mode}", f"ball launch speed along the kick, replay {mode}", "m/s",
            lambda k, m=mode: replayed(k, m, "ball-speed"), "ball-speed")
    add("ball_exit_speed", "ball exit speed along the kick (impact model)", "m/s", lambda k: imp[k].ball_exit_speed, "ball-speed")
    add("impact_foot_speed", "impact foot speed (plan)", "m/s", lambda k: chain.trajectories[k].impact_foot_speed, "foot-speed")
    add("impact_foot_speed_fixed-trunk", "impact foot speed, replay fixed-trunk", "m/s",
        lambda k: replayed(k, "fixed-trunk", "foot-speed"), "foot-speed")
    add("effective_mass", "leg effective mass at the contact", "kg", lambda k: imp[k].effective_mass, "ball-speed")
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


def findings(chain: Chain) -> list[str]:
    """Where the analytic design loses to the optimum, named from the numbers."""
    out = replay_notes(chain)
    a = chain.analytic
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
                  f"and reaches the ball in {opt.t_impact:.3f} s against the analytic {f['t_impact']:.3f} s."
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
        loss = 1 - st.kick_distance_m / ft.kick_distance_m if ft.kick_distance_m else float("nan")
        out.append(f"**Balance.** Standing on one leg instead of a fixed trunk, the analytic kick sends the ball "
                   f"{st.kick_distance_m:.2f} m instead of {ft.kick_distance_m:.2f} m ({loss:+.0%} lost); the robot "
                   f"{'fell' if st.fell else 'did not fall'} (tilt up to {st.max_trunk_tilt_deg:.1f}°, support foot slip "
                   f"{st.support_slip_m * 1000:.1f} mm).")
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
                   "foot, while in MuJoCo the actuators keep pushing, and the foot's friction on the ball turns it.")
    ball = chain.solutions.get("ball-speed")
    if ball is not None:
        ia = chain.impacts["analytic"]
        out.append(f"**Impulse, not foot speed.** The ball leaves along the contact normal n at v_n (1+e) M_eff/(M_eff+m_b), of which n·d goes along the kick: the analytic kick meets "
                   f"the ball with M_eff = {ia.effective_mass:.2f} kg, the ball-speed optimum with "
                   f"{ball.effective_mass:.2f} kg; model exit speeds {ia.ball_exit_speed:.2f} against "
                   f"{ball.ball_exit_speed:.2f} m/s (ratio {ia.ball_exit_speed / ball.ball_exit_speed:.3f}).")
    return out


def replay_notes(chain: Chain) -> list[str]:
    """Replays whose numbers do not describe the planned kick, and why."""
    out = []
    for (kick, mode), r in chain.replays.items():
        if r.ball_contacts == 0:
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


# ------------------------------------------------------------------------------------ writers
def _fmt(value, unit):
    if value is None:
        return "–"
    if unit == "bool":
        return "yes" if value else "no"
    return f"{value:.3f}"


def summary_table(rows) -> list[list[str]]:
    head = ["figure", "unit", "analytic", "optimal: foot-speed", "optimal: ball-speed", "optimal: distance",
            "analytic / optimal"]
    table = [head]
    for r in rows:
        v = r["values"]
        ratio = "–" if r["ratio"] is None or r["unit"] == "bool" else f"{r['ratio']:.3f} (vs {r['optimal']})"
        table.append([r["label"], r["unit"], _fmt(v.get("analytic"), r["unit"]), _fmt(v.get("foot-speed"), r["unit"]),
                      _fmt(v.get("ball-speed"), r["unit"]), _fmt(v.get("distance"), r["unit"]), ratio])
    return table


def markdown_table(rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
    out += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    return "\n".join(out)


def html_table(rows: list[list[str]], cls="") -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows[1:])
    return f"<table class='{cls}'><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def robot_table(summary: dict) -> list[list[str]]:
    rows = [["joint", "lower (rad)", "upper (rad)", "stance (rad)", "velocity limit (rad/s)", "torque limit (N m)"]]
    for j in summary["joints"]:
        rows.append([j["name"], f"{j['lower']:.3f}", f"{j['upper']:.3f}", f"{j['stance']:.3f}",
                     f"{j['velocity_limit']:.2f}", f"{j['torque_limit']:.2f}"])
    return rows


def _md_inline(text: str) -> str:
    """**bold** to <strong> for the HTML version of a finding."""
    parts = html.escape(text).split("**")
    return "".join(f"<strong>{p}</strong>" if i % 2 else p for i, p in enumerate(parts))


def write_documents(tmp: Path, chain: Chain, data: dict, figures: list[tuple[str, str]]) -> None:
    s = data["robot"]
    spec = chain.spec
    table = summary_table(data["summary"])
    facts = [["figure", "value"],
             ["total mass", f"{s['total_mass_kg']:.3f} kg"], ["height", f"{s['height_m']:.3f} m"],
             ["degrees of freedom", str(s["dof"])],
             ["leg inertia about the hip pitch axis (stance)", f"{s['leg_inertia_hip_kgm2']:.4f} kg m²"],
             ["the same with reflected rotor inertia", f"{s['leg_inertia_hip_with_rotors_kgm2']:.4f} kg m²"]]
    solver = [["objective", "status", "iterations", "solve (s)", "knots", "constraint violation",
               "dynamics defect (N m)", "interval defect (rel.)", "starts agreeing"]]
    for o, st in data["ocp"].items():
        solver.append([o, st["status"], str(st["iterations"]), f"{st['solve_time_s']:.2f}", str(st["knots"]),
                       f"{st['constraint_violation']:.1e}", f"{st['max_dynamics_defect']:.1e}",
                       f"{st['relative_integration_defect']:.1e}",
                       f"{st['starts_agreed']} of {len(st['starts'])} "
                       f"({', '.join(x['start'] for x in st['starts'] if x['agreed'])})"])
    skipped = [f"{k}: {v}" for k, v in chain.skipped.items()]
    spec_line = (f"ball r = {spec.ball_radius} m, m = {spec.ball_mass} kg, {spec.ball_distance} m ahead of the toe; "
                 f"restitution {spec.restitution}")
    ver = ", ".join(f"{k} {v}" for k, v in data["versions"].items())
    md = [f"# kickverify report: {s['name']}", "",
          "How close is the analytic maximum-impulse kick (Ficht & Behnke 2024) to the optimum of the same kick "
          "under the robot's full dynamics and actuator limits, and what does each do in MuJoCo?", "",
          f"Spec: {spec_line}.", "", f"Made with {ver}.", ""]
    if skipped:
        md += ["**Stages not run:**", ""] + [f"- {x}" for x in skipped] + [""]
    md += ["## Summary", "", markdown_table(table), "",
           "Ratios are analytic over the optimum named; a kick that is not within every limit is not a kick the "
           "robot can do as planned, whatever its ratio.", "",
           "## Where the analytic design loses", ""] + [f"- {x}" for x in data["findings"]] + [""]
    md += ["## Figures", ""]
    for name, caption in figures:
        md += [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]
    md += ["## Optimal control", "", markdown_table(solver), "",
           "## Robot", "", markdown_table(facts), "", markdown_table(robot_table(s)), "",
           "## Stage times", "", markdown_table([["stage", "time (s)"]] + [[k, f"{v:.2f}"] for k, v in chain.timings.items()]),
           ""]
    (tmp / "report.md").write_text("\n".join(md))

    body = [f"<h1>kickverify report: {html.escape(s['name'])}</h1>",
            "<p>How close is the analytic maximum-impulse kick (Ficht &amp; Behnke 2024) to the optimum of the same kick "
            "under the robot's full dynamics and actuator limits, and what does each do in MuJoCo?</p>",
            f"<p>Spec: {html.escape(spec_line)}.</p>", f"<p>Made with {html.escape(ver)}.</p>"]
    if skipped:
        body.append("<p><strong>Stages not run:</strong></p><ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in skipped) + "</ul>")
    body += ["<h2>Summary</h2>", html_table(table, "summary"),
             "<p>Ratios are analytic over the optimum named; a kick that is not within every limit is not a kick the "
             "robot can do as planned, whatever its ratio.</p>",
             "<h2>Where the analytic design loses</h2><ul>" + "".join(f"<li>{_md_inline(x)}</li>" for x in data["findings"]) + "</ul>",
             "<h2>Figures</h2>"]
    for name, caption in figures:
        b64 = base64.b64encode((tmp / "figures" / name).read_bytes()).decode()
        body.append(f"<figure><img src='data:image/png;base64,{b64}' alt='{html.escape(caption)}'>"
                    f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    body += ["<h2>Optimal control</h2>", html_table(solver), "<h2>Robot</h2>", html_table(facts), html_table(robot_table(s)),
             "<h2>Stage times</h2>", html_table([["stage", "time (s)"]] + [[k, f"{v:.2f}"] for k, v in chain.timings.items()])]
    page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>kickverify report: "
            f"{html.escape(s['name'])}</title><style>"
            "body{font-family:system-ui,sans-serif;max-width:62em;margin:2em auto;padding:0 1em;line-height:1.4}"
            "table{border-collapse:collapse;margin:0.5em 0 1em}td,th{border:1px solid #bbb;padding:0.2em 0.5em}"
            "th{background:#eee}td{text-align:right}td:first-child{text-align:left}"
            "figure{margin:1em 0}img{max-width:100%}figcaption{font-size:0.9em;color:#444}"
            "</style></head><body>" + "\n".join(body) + "</body></html>\n")
    (tmp / "report.html").write_text(page)


def make_figures(tmp: Path, chain: Chain, say) -> list[tuple[str, str]]:
    from kickverify.reports import figures as fig

    d = tmp / "figures"
    d.mkdir()
    out = []
    if chain.trajectories:
        fig.joint_trajectories(d / "1_joint_trajectories.png", chain.robot, chain.trajectories)
        out.append(("1_joint_trajectories.png", "Hip (swing angle) and knee of the analytic and optimal kicks; "
                                                 "phases P/S/C/R of the analytic kick shaded (paper Fig. 3)"))
        fig.torque_speed(d / "2_torque_speed.png", chain.robot, chain.audits)
        out.append(("2_torque_speed.png", "Each actuator's torque against its speed with the torque–speed envelope"))
        fig.foot_speed(d / "3_foot_speed.png", chain.robot, chain.trajectories)
        out.append(("3_foot_speed.png", "Foot (contact point) speed along the kick, impact marked"))
    if chain.replays:
        fig.ball_paths(d / "4_ball_paths.png", chain.replays)
        out.append(("4_ball_paths.png", "The ball's path seen from above in every replay, with the distances"))
        out += _filmstrips(d, chain, say)
    return out


def _filmstrips(d: Path, chain: Chain, say) -> list[tuple[str, str]]:
    from kickverify.sim import render

    if not render.osmesa_available():
        chain.skipped["filmstrips"] = "MuJoCo's offscreen renderer needs Debian's libosmesa6 (make test installs it)"
        return []
    out = []
    for (kick, mode), r in chain.replays.items():
        name = f"5_filmstrip_{kick}_{mode}.png"
        say(f"rendering {name}")
        render.filmstrip(chain.robot, r, d / name)
        out.append((name, f"Filmstrip of the {kick} kick, {mode} replay, from before impact to after"))
    return out


def run_report(robot="op2x", spec=None, out="report", progress=True, render=True) -> dict:
    from kickverify.robot import load_robot
    from kickverify.spec import load_spec

    say = Progress(progress)
    check_writable_dir(out)  # fail before any work
    if render:
        from kickverify.sim import render as render_mod

        if render_mod.osmesa_available():
            render_mod.prepare_environment()  # before mujoco is imported
    model = load_robot(robot)  # bad input fails here, before any progress is printed
    spec_obj = load_spec(spec)
    say(f"robot {model.name} loaded")
    chain = run_chain(model, spec_obj, say)
    summary = model.summary()
    with staged_dir(out) as tmp:
        t0 = time.perf_counter()
        say("figures ...")
        figs = make_figures(tmp, chain, say) if render else []
        chain.timings["figures"] = time.perf_counter() - t0
        data = results_json(chain, summary)
        data["figures"] = [f"figures/{n}" for n, _ in figs]
        write_documents(tmp, chain, data, figs)
        (tmp / "results.json").write_text(json.dumps(data, indent=2, sort_keys=True))
    say(f"report written to {out}/ (report.html, report.md, results.json, figures/)")
    return data
