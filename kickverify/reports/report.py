"""The comparison report."""

from __future__ import annotations

import html
import json
import sys
import time

from kickverify.reports.output import check_writable_dir, staged_dir

SCHEMA_VERSION = 1

# Stages of the chain, in order. A stage is "built" when its module provides the entry point.
STAGES = [
    ("robot", "robot model summary", "kickverify.robot", "load_robot"),
    ("analytic", "analytic maximum-impulse kick", "kickverify.analytic", "generate"),
    ("ocp", "optimal kick (OCP)", "kickverify.ocp", "solve"),
    ("audit", "feasibility audit", "kickverify.compare", "audit"),
    ("replay", "MuJoCo replay with a ball", "kickverify.compare", "replay"),
]


def _built(module: str, attr: str) -> bool:
    import importlib

    try:
        return hasattr(importlib.import_module(module), attr)
    except ImportError:
        return False


class Progress:
    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.t0 = time.perf_counter()

    def __call__(self, message: str) -> None:
        if self.enabled:
            print(f"[{time.perf_counter() - self.t0:7.1f} s] {message}", file=sys.stderr, flush=True)


def robot_table(summary: dict) -> list[list[str]]:
    rows = [["joint", "lower (rad)", "upper (rad)", "stance (rad)", "velocity limit (rad/s)", "torque limit (N m)"]]
    for j in summary["joints"]:
        rows.append([j["name"], f"{j['lower']:.3f}", f"{j['upper']:.3f}", f"{j['stance']:.3f}",
                     f"{j['velocity_limit']:.2f}", f"{j['torque_limit']:.2f}"])
    return rows


def markdown_table(rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
    out += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    return "\n".join(out)


def html_table(rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows[1:])
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def run_report(robot="op2x", spec=None, out="report", progress=True) -> dict:
    from kickverify.robot import load_robot

    say = Progress(progress)
    check_writable_dir(out)  # fail before any work
    say(f"loading robot {robot}")
    model = load_robot(robot)
    summary = model.summary()
    stages = {key: _built(mod, attr) for key, _, mod, attr in STAGES}
    missing = [label for key, label, _, _ in STAGES if not stages[key]]
    results = {"schema_version": SCHEMA_VERSION, "robot": summary, "stages": stages, "spec": spec}

    sections_md = [f"# kickverify report: {summary['name']}", ""]
    if missing:
        sections_md += ["**Stages not built yet** (no numbers are shown for them): " + ", ".join(missing) + ".", ""]
    facts = [["figure", "value"],
             ["total mass", f"{summary['total_mass_kg']:.3f} kg"],
             ["height", f"{summary['height_m']:.3f} m"],
             ["degrees of freedom", str(summary["dof"])],
             ["CoM in the stance pose", "(" + ", ".join(f"{c:.4f}" for c in summary["com_stance_m"]) + ") m"],
             ["leg inertia about the hip pitch axis", f"{summary['leg_inertia_hip_kgm2']:.4f} kg m²"],
             ["the same with reflected rotor inertia", f"{summary['leg_inertia_hip_with_rotors_kgm2']:.4f} kg m²"]]
    sections_md += ["## Robot", "", markdown_table(facts), "", "### Joints", "", markdown_table(robot_table(summary)), ""]
    md = "\n".join(sections_md)
    body = [f"<h1>kickverify report: {html.escape(summary['name'])}</h1>"]
    if missing:
        body.append("<p><strong>Stages not built yet</strong> (no numbers are shown for them): "
                    + html.escape(", ".join(missing)) + ".</p>")
    body += ["<h2>Robot</h2>", html_table(facts), "<h3>Joints</h3>", html_table(robot_table(summary))]
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>kickverify report</title>"
            "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}table{border-collapse:collapse}"
            "td,th{border:1px solid #bbb;padding:0.2em 0.6em;text-align:right}th{background:#eee}</style>"
            "</head><body>" + "\n".join(body) + "</body></html>\n")
    say(f"writing {out}")
    with staged_dir(out) as tmp:
        (tmp / "report.md").write_text(md)
        (tmp / "report.html").write_text(page)
        (tmp / "results.json").write_text(json.dumps(results, indent=2, sort_keys=True))
    say("done")
    return results
