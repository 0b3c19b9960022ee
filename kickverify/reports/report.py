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
from kickverify.study.compare import (DIRECTED_KICKS, KICKS, MODES, OBJECTIVES, SCHEMA_VERSION, STANDING, Chain, findings,  # noqa: F401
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
    where = "beside the foot's side edge" if spec.lateral else "ahead of the toe"
    spec_line = (f"ball r = {spec.ball_radius} m, m = {spec.ball_mass} kg, {spec.ball_distance} m {where}; "
                 f"restitution {spec.restitution}")
    if abs(spec.kick_direction_deg) > 1e-9:
        spec_line += (f"; kick aimed at {spec.kick_direction_deg:+g} deg (positive to the left"
                      f"{', the lateral side-foot kick' if spec.lateral else ''}), kicked by {chain.robot.kick.foot} "
                      f"(striking edge {chain.robot.kick.contact}): both designs aimed and the 3-D optima of that "
                      "direction, every figure along the kick direction")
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
    # the kicking leg's figures take the kicking leg's trajectories (a whole-body plan has both legs)
    leg = list(chain.robot.leg_model().joint_names)
    legs = {k: t for k, t in chain.trajectories.items() if list(t.joint_names) == leg}
    if legs:
        fig.joint_trajectories(d / "1_joint_trajectories.png", chain.robot, legs)
        out.append(("1_joint_trajectories.png", "Hip (swing angle) and knee of the analytic and optimal kicks; "
                                                 "phases P/S/C/R of the analytic kick shaded (paper Fig. 3)"))
        fig.torque_speed(d / "2_torque_speed.png", chain.robot, {k: a for k, a in chain.audits.items() if k in legs})
        out.append(("2_torque_speed.png", "Each actuator's torque against its speed with the torque–speed envelope"))
        fig.foot_speed(d / "3_foot_speed.png", chain.robot, legs)
        out.append(("3_foot_speed.png", "Foot (contact point) speed along the kick, impact marked"))
    whole = {k: t for k, t in chain.trajectories.items() if t.contact_wrench is not None}
    if whole:
        from kickverify.ocp.standing import standing_model

        _, info = standing_model(chain.robot)
        shown = {k: (t, chain.replays.get((k, "standing"))) for k, t in whole.items()}
        for k in ("analytic", "foot-speed"):
            if (k, "standing") in chain.replays:
                shown[k] = (None, chain.replays[(k, "standing")])
        fig.cop_paths(d / "7_support_cop.png", info["sole_half"], info["sole_centre"], info["cop_margin"], shown)
        out.append(("7_support_cop.png", "Standing on one leg: the support foot's centre of pressure in its sole, "
                                          "planned by the whole-body optimum and measured in the standing replays"))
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


# ------------------------------------------------------------------------------------ workers
WORKERS_ENV = "KICKVERIFY_REPORT_WORKERS"
"""Worker processes beside this one for the report (0: none, everything in this process); default
(:func:`default_workers`): one per CPU this process may run on but one (this process, busy with the
chain meanwhile, takes its share of the trials afterwards), at most 8."""
_WORKER_ROBOT = None  # the robot a forked worker inherits (a RobotModel does not pickle)


def default_workers() -> int:
    from kickverify.ocp.forked import cpus_but_one, workers_from_env

    n = workers_from_env(WORKERS_ENV)
    return cpus_but_one() if n is None else n


class Workers:
    """Worker processes for the report's independent pieces of work (the in-walk plans and trials:
    each trial is a fresh simulation from its seed). ``submit(fn, *args)`` returns a :class:`Job`
    for ``fn(robot, *args)``: a worker runs it, or, if no worker has begun it when its result is
    wanted, this process does (:meth:`Job.result`). The workers are forked from this process once
    the robot is loaded (the robot, which does not pickle, is theirs by inheritance; arguments and
    results are pickled), so a job computes the same wherever it runs, and the report is the same
    with or without workers (tests/test_reports.py). ``n = 0``, or a platform that cannot fork:
    ``parallel`` is False and the callers do the work here, as before. A context manager: on
    leaving it, work not begun is cancelled and the workers end."""

    def __init__(self, robot, n: int):
        import multiprocessing

        self.robot, self.n, self._pool = robot, 0, None
        if n > 0 and "fork" in multiprocessing.get_all_start_methods():
            from concurrent.futures import ProcessPoolExecutor

            global _WORKER_ROBOT
            _WORKER_ROBOT = robot
            self._pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork"))
            self.n = n
            # fork them now, from this thread, before any other thread exists or any other work is
            # under way here (a fork inherits the locks held at that moment); with "fork", the
            # executor starts all its workers at the first submit
            for f in [self._pool.submit(int) for _ in range(n)]:
                f.result()

    @property
    def parallel(self) -> bool:
        return self._pool is not None

    def submit(self, fn, *args) -> "Job":
        return Job(self, fn, args, self._pool.submit(_in_worker, fn, *args) if self._pool is not None else None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        global _WORKER_ROBOT
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        _WORKER_ROBOT = None


class Job:
    """One submitted ``fn(robot, *args)`` (:class:`Workers`)."""

    def __init__(self, workers: Workers, fn, args, future):
        self._workers, self._fn, self._args, self._future = workers, fn, args, future
        self._here = False
        self._value = None
        self.finished = None  #: time.perf_counter() when its result was there (here or from the worker)
        if future is not None:
            future.add_done_callback(self._done)

    def _done(self, future) -> None:
        if not future.cancelled():
            self.finished = time.perf_counter()

    def _run_here(self):
        self._value = self._fn(self._workers.robot, *self._args)
        self._here = True
        self.finished = time.perf_counter()
        return self._value

    def begun(self) -> bool:
        """A worker has it (running, queued to it, or done there)."""
        return self._future is not None and (self._future.running() or self._future.done()) and not self._here

    def steal(self) -> bool:
        """Run it here now if no worker has begun it (True); False if one has (or it is done)."""
        if self._here:
            return True
        if self._future is None or self._future.cancel():
            self._run_here()
            return True
        return False

    def wait(self):
        """The result, from the worker; never run here (for a thread that only hands out work)."""
        if self._future is None:
            raise RuntimeError("a job without workers runs where its result is wanted: call result()")
        return self._future.result()

    def result(self):
        """The result: from the worker if one has begun it (waiting for it), else computed here."""
        if self._here or self.steal():
            return self._value
        value = self._future.result()
        if self.finished is None:  # its done-callback may run just after the waiter wakes
            self.finished = time.perf_counter()
        return value


def _in_worker(fn, *args):
    return fn(_WORKER_ROBOT, *args)


def _preload() -> None:
    """Import what the workers run before they are forked: each then has it without importing it
    again (the gait, the analytic kick, the walking simulation)."""
    import kickverify.analytic  # noqa: F401
    import kickverify.reports.inwalk  # noqa: F401
    import kickverify.sim.walking  # noqa: F401


def _start_in_walk(robot, spec, say, trials, workers):
    """The in-walk experiment (reports.inwalk) started (under way in the workers if there are
    any), or None; see :func:`_in_walk_section`."""
    from kickverify.reports import inwalk

    if not trials:
        return None
    return inwalk.start(robot, spec, trials, say, workers)


def _in_walk_section(pending, chain: Chain, directory: Path, robot, render: bool):
    """(the in-walk data, its figures, s spent drawing them); (None, [], 0) with the reason in
    ``chain.skipped`` if it could not run. With workers, this process first takes the trials they
    have not begun, then draws the figures (each kind's plan and first trial) while they finish.
    The in-walk stage time is the wall time from its start to its last trial (with workers: beside
    the chain and the figures)."""
    from kickverify.errors import KickverifyError
    from kickverify.reports import inwalk

    if pending is None:
        return None, [], 0.0
    try:
        pending.steal()
        first = pending.first()
        t0 = time.perf_counter()
        figs = inwalk.figures(directory, first, robot) if render else []
        drawn = time.perf_counter() - t0
        data = pending.result()
    except KickverifyError as exc:
        chain.skipped["in-walk kicks"] = str(exc)
        return None, [], 0.0
    chain.timings["in-walk kicks"] = pending.wall_s
    return data, figs, drawn


def run_report(robot="op2x", spec=None, out="report", progress=True, render=True, in_walk_trials=10,
               workers: int | None = None, standing_optimum: bool = True, reuse: bool = True,
               starts: tuple | None = None, direction: float | None = None, swing_law: str = "auto") -> dict:
    """``workers``: worker processes beside this one (:class:`Workers`; default
    :func:`default_workers`; 0: none, everything here, one thing after another).
    ``standing_optimum``: add the whole-body optimum standing on one foot (a floating-base robot
    only; ocp.standing: tens of seconds to minutes to solve). ``reuse``: optima an identical earlier
    solve stored are used (:mod:`kickverify.ocp.optima`; a warm report solves nothing again).
    ``starts``: the fixed-trunk optima's initial guesses (ocp.STARTS; None: all of them).
    ``direction``: the spec's ``kick_direction_deg`` overridden. A directed spec (not 0) gets the
    kicks of ``study.compare.DIRECTED_KICKS`` (both designs aimed and the three 3-D optima),
    kicked by the leg ``solve --leg auto`` picks, and neither the in-walk section (the gait kicks
    straight ahead) nor the standing optimum (planned in the sagittal plane). ``swing_law``: the
    improved design's (analytic.improved.SWING_LAWS); ``"group"`` straight ahead makes it a 3-D kick,
    so the fixed-trunk optima are then the 3-D ones (``plane="3d"``), which bound it, and there is
    no standing optimum (planned in the sagittal plane, it would not bound it)."""
    from kickverify.robot import load_robot
    from kickverify.spec import load_spec

    say = Progress(progress)
    check_writable_dir(out)  # fail before any work
    n_workers = default_workers() if workers is None else int(workers)
    if render:
        from kickverify.sim import render as render_mod

        if render_mod.osmesa_available():
            render_mod.prepare_environment()  # before mujoco is imported
    from kickverify.analytic.improved import check_swing_law

    check_swing_law(swing_law)
    model = load_robot(robot)  # bad input fails here, before any progress is printed
    spec_obj = load_spec(spec).with_overrides(kick_direction_deg=direction)
    directed = abs(spec_obj.kick_direction_deg) > 1e-9
    if directed:  # the three kicks aimed (docstring above): no in-walk section, no standing optimum
        from kickverify.task.scenario import auto_kicking_robot

        model = auto_kicking_robot(model, spec_obj)  # the leg and edge `solve --leg auto` picks
        in_walk_trials, standing_optimum = 0, False
    if swing_law == "group" and not directed:  # a 3-D kick: the 3-D optima (run_chain), no sagittal standing one
        standing_optimum = False
    say(f"robot {model.name} loaded" + (f", kicking with {model.kick.foot} at {spec_obj.kick_direction_deg:+g} deg"
                                        if directed else ""))
    if n_workers and in_walk_trials:
        _preload()
    with Workers(model, n_workers if in_walk_trials else 0) as pool:
        pending = _start_in_walk(model, spec_obj, say, in_walk_trials, pool)
        kicks = DIRECTED_KICKS if directed else KICKS + ((STANDING,) if standing_optimum and model.floating else ())
        options = dict(reuse=bool(reuse), **({"starts": tuple(starts)} if starts else {}))
        chain = run_chain(model, spec_obj, kicks, MODES, progress=say, solve_options=options, swing_law=swing_law)
        summary = model.summary()
        with staged_dir(out) as tmp:
            t0 = time.perf_counter()
            say("figures ...")
            figs = make_figures(tmp, chain, say) if render else []
            drawn = time.perf_counter() - t0
            walking, walk_figs, walk_drawn = _in_walk_section(pending, chain, tmp / "figures", model, render)
            chain.timings["figures"] = drawn + walk_drawn
            sections = []
            if walking is not None:
                from kickverify.reports import inwalk

                sections.append((inwalk.markdown(walking, walk_figs), inwalk.html_part(walking, walk_figs, tmp)))
            figs_all = figs + walk_figs
            data = results_json(chain, summary)
            if walking is not None:
                data["in_walk"] = inwalk.json_part(walking)
            data["figures"] = [f"figures/{n}" for n, _ in figs_all if not n.endswith(ANIMATION_SUFFIX)]
            data["animations"] = [f"figures/{n}" for n, _ in figs if n.endswith(ANIMATION_SUFFIX)]
            write_documents(tmp, chain, data, figs, sections)
            (tmp / "results.json").write_text(json.dumps(data, indent=2, sort_keys=True))
    say(f"report written to {out}/ (report.html, report.md, results.json, figures/)")
    return data
