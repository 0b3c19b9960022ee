"""The comparison report: renders what :mod:`kickverify.study.compare` computes for one robot
and spec.

The chain (the analytic kick, the OCP optima, their audits, the MuJoCo replays in ``fixed-trunk``
and ``standing`` mode, the upper bound; a stage that cannot run is recorded with the reason and the
report says so instead of showing numbers) is ``study.run_chain``; its numbers are
``study.results_json``. This module adds the figures and writes, into a temporary directory moved
into place in one step: ``report.html`` (self-contained), ``report.md``, ``results.json`` (schema
``results.schema.json``), ``figures/*.png`` and ``figures/*.webp`` (one animation per replay,
embedded in the HTML; the Markdown links it below its filmstrip, the still fallback).
"""

from __future__ import annotations

import base64
import html
import json
import sys
import time
from pathlib import Path

from kickverify.io import check_writable_dir, staged_dir
from kickverify.reports.tables import html_table, markdown_table  # noqa: F401 (part of this module's API)
from kickverify.study.compare import (KICKS, MODES, OBJECTIVES, SCHEMA_VERSION, Chain, findings,  # noqa: F401
                                      results_json, run_chain, summary_rows)

SCHEMA_FILE = Path(__file__).resolve().parent / "results.schema.json"
ANIMATION_SUFFIX = ".webp"


class Progress:
    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.t0 = time.perf_counter()

    def __call__(self, message: str) -> None:
        if self.enabled:
            print(f"[{time.perf_counter() - self.t0:6.1f} s] {message}", file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------------ writers
def _fmt(value, unit):
    if value is None:
        return "–"
    if unit == "bool":
        return "yes" if value else "no"
    return f"{value:.3f}"


def summary_table(rows) -> list[list[str]]:
    head = ["figure", "unit", "analytic (paper)", "improved design", "optimal: foot-speed", "optimal: ball-speed",
            "optimal: distance", "analytic / optimal", "improved / optimal"]
    table = [head]
    for r in rows:
        v = r["values"]
        imp, opt = v.get("improved"), v.get(r["optimal"])
        positive = opt is not None and opt > 0  # a ratio only against a positive baseline
        ratio = ("–" if r["ratio"] is None or r["unit"] == "bool" or not positive
                 else f"{r['ratio']:.3f} (vs {r['optimal']})")
        ratio_imp = ("–" if imp is None or not positive or r["unit"] == "bool"
                     else f"{imp / opt:.3f} (vs {r['optimal']})")
        table.append([r["label"], r["unit"], _fmt(v.get("analytic"), r["unit"]), _fmt(imp, r["unit"]),
                      _fmt(v.get("foot-speed"), r["unit"]), _fmt(v.get("ball-speed"), r["unit"]),
                      _fmt(v.get("distance"), r["unit"]), ratio, ratio_imp])
    return table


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


def write_documents(tmp: Path, chain: Chain, data: dict, figures: list[tuple[str, str]], sections=()) -> None:
    """``sections``: extra (markdown lines, html parts) after the figures (the in-walk section)."""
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
        if name.endswith(ANIMATION_SUFFIX):  # the still fallback is the replay's filmstrip, just above
            md += [f"*{caption}: [animation](figures/{name}) (animated WebP)*", ""]
            continue
        md += [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]
    for md_part, _ in sections:
        md += md_part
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
        mime = "image/webp" if name.endswith(ANIMATION_SUFFIX) else "image/png"
        body.append(f"<figure><img src='data:{mime};base64,{b64}' alt='{html.escape(caption)}'>"
                    f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    for _, html_part in sections:
        body += html_part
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
    """Per replay a filmstrip (PNG) and an animation (WebP; ``ANIMATION_SUFFIX``)."""
    from kickverify.reports import figures as fig
    from kickverify.sim import render

    if not render.osmesa_available():
        chain.skipped["filmstrips"] = "MuJoCo's offscreen renderer needs Debian's libosmesa6 (make test installs it)"
        return []
    out = []
    for item in fig.replay_pictures(d, chain.robot, chain.replays, say):
        kick, mode = item["kick"], item["mode"]
        out.append((item["filmstrip"], f"The {kick} kick, {mode} replay: side view (top) and front-side view "
                                       "(bottom) around the impact, the ball's trace in orange"))
        if item["animation"]:
            out.append((item["animation"], f"The {kick} kick, {mode} replay at real time, then the impact "
                                           "at 1/10 speed"))
    return out


def _in_walk(robot, spec, chain: Chain, say, trials):
    """The in-walk experiment (reports.inwalk), or None with the reason in ``chain.skipped``."""
    from kickverify.errors import KickverifyError
    from kickverify.reports import inwalk

    if not trials:
        return None
    t0 = time.perf_counter()
    try:
        out = inwalk.run(robot, spec, trials, say)
    except KickverifyError as exc:
        chain.skipped["in-walk kicks"] = str(exc)
        return None
    chain.timings["in-walk kicks"] = time.perf_counter() - t0
    return out


def run_report(robot="op2x", spec=None, out="report", progress=True, render=True, in_walk_trials=10) -> dict:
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
    chain = run_chain(model, spec_obj, KICKS, MODES, progress=say)
    walking = _in_walk(model, spec_obj, chain, say, in_walk_trials)
    summary = model.summary()
    with staged_dir(out) as tmp:
        t0 = time.perf_counter()
        say("figures ...")
        figs = make_figures(tmp, chain, say) if render else []
        sections = []
        if walking is not None:
            from kickverify.reports import inwalk

            walk_figs = inwalk.figures(tmp / "figures", walking, model) if render else []
            sections.append((inwalk.markdown(walking, walk_figs), inwalk.html_part(walking, walk_figs, tmp)))
            figs_all = figs + walk_figs
        else:
            figs_all = figs
        chain.timings["figures"] = time.perf_counter() - t0
        data = results_json(chain, summary)
        if walking is not None:
            data["in_walk"] = inwalk.json_part(walking)
        data["figures"] = [f"figures/{n}" for n, _ in figs_all if not n.endswith(ANIMATION_SUFFIX)]
        data["animations"] = [f"figures/{n}" for n, _ in figs if n.endswith(ANIMATION_SUFFIX)]
        write_documents(tmp, chain, data, figs, sections)
        (tmp / "results.json").write_text(json.dumps(data, indent=2, sort_keys=True))
    say(f"report written to {out}/ (report.html, report.md, results.json, figures/)")
    return data
