"""The report's in-walk section: the paper's experiment (Table I) with the gait of kickverify.gait.

``run`` (or ``start``, to run it in worker processes beside other work) makes the data
(study.walkkick for each kick kind: the walk planned once, then every trial), ``figures`` draws the gait frequency
around the kick (the paper's 2.4 → f_g = 1/t_k) and the kicking foot's planned and measured
offsets over the kick step (the paper's Fig. 3 with the measured curve), ``markdown``/``html``
render the table.
"""

from __future__ import annotations

import html
import threading
import time

import numpy as np

from kickverify.gait.waveform import LABEL as WAVEFORM_LABEL
from kickverify.study.walkkick import prepare, ratio, run_trial, summarize, walk_kick

KICKS = ("analytic", "waveform")
PAPER = {"analytic": (7.53, 0.42, 6.79, 7.98), "waveform": (5.28, 0.31, 4.79, 5.69)}
"""Table I of the paper (MuJoCo, their turf): mean, SD, min, max distance in m."""
PAPER_RATIO = 1.43


def run(robot, spec, trials: int = 10, say=lambda message: None, workers=None) -> dict:
    return start(robot, spec, trials, say, workers).result()


def start(robot, spec, trials: int = 10, say=lambda message: None, workers=None) -> "Pending":
    """The experiment under way. With parallel ``workers`` (:class:`kickverify.reports.report.Workers`)
    its plans and trials run in the worker processes while the caller goes on; :meth:`Pending.steal`
    runs here the trials no worker has begun, :meth:`Pending.result` collects them. Without, it
    runs here when ``result()`` is called, as ``walk_kick`` does. The data are the same."""
    return Pending(robot, spec, trials, say, workers)


class Pending:
    """See :func:`start`. ``wall_s``: s from the start until the last trial was done."""

    def __init__(self, robot, spec, trials, say, workers):
        self.robot, self.spec, self.trials, self.say, self.workers = robot, spec, trials, say, workers
        self.wall_s = None
        self._out, self._error, self._thread = None, None, None
        self._setups, self._jobs = {}, {}
        self._t0 = time.perf_counter()
        if workers is not None and workers.parallel:
            # the plans first (in the workers; both at once if there are two), each kind's trials as
            # soon as its plan is back: a thread here waits for them, the caller goes on
            self.say(f"in-walk kicks ({', '.join(KICKS)}; {trials} trials each) in {workers.n} worker process(es) ...")
            plans = {kick: workers.submit(_prepare, spec, kick, trials) for kick in KICKS}
            self._thread = threading.Thread(target=self._submit_trials, args=(plans,), name="in-walk", daemon=True)
            self._thread.start()

    def _submit_trials(self, plans) -> None:
        try:
            for kick in KICKS:
                setup = plans[kick].wait()  # never run here: this thread only hands out work
                self._setups[kick] = setup.attached(self.robot)
                self._jobs[kick] = [self.workers.submit(run_trial, setup, i, i == 0) for i in range(self.trials)]
        except BaseException as exc:  # re-raised in the caller's thread
            self._error = exc

    def _submitted(self) -> None:
        self._thread.join()
        if self._error is not None:
            raise self._error

    def steal(self) -> None:
        """Run here, from the last, every trial no worker has begun (the workers take them from the
        first): the caller's process helps once its own work is done. Without workers: nothing."""
        if self._thread is None:
            return
        self._submitted()
        here = 0
        for kick in reversed(KICKS):
            for job in reversed(self._jobs[kick]):
                if not job.steal():
                    break
                here += 1
            else:
                continue
            break
        self.say(f"in-walk kicks: {here} of {len(KICKS) * self.trials} trials run here, the rest in the workers")

    def first(self) -> dict:
        """What :func:`figures` draws: each kind's plan and first trial (the rest may still be under
        way), in the shape of :meth:`result`'s."""
        if self._thread is None:
            return self.result()
        self._submitted()
        return {kick: dict(_plan=self._setups[kick].plan, _results=[self._jobs[kick][0].result()],
                           label=WAVEFORM_LABEL if kick == "waveform" else kick) for kick in KICKS}

    def result(self) -> dict:
        if self._out is not None:
            return self._out
        if self._thread is None:
            self._t0 = time.perf_counter()
            self._out = self._serial()
        else:
            self._submitted()
            out = {}
            for kick in KICKS:
                results = [job.result() for job in self._jobs[kick]]
                out[kick] = summarize(self.robot, self._setups[kick], results, keep_results=True)
            out["ratio_analytic_over_waveform"] = ratio(out["analytic"], out["waveform"])
            self._out = out
            last = max(job.finished for jobs in self._jobs.values() for job in jobs)
            self.wall_s = last - self._t0
            return self._out
        self.wall_s = time.perf_counter() - self._t0
        return self._out

    def _serial(self) -> dict:
        out = {}
        for kick in KICKS:
            self.say(f"in-walk {kick} kicks ({self.trials} trials) ...")
            out[kick] = walk_kick(self.robot, self.spec, kick, self.trials, keep_results=True, progress=self.say)
        out["ratio_analytic_over_waveform"] = ratio(out["analytic"], out["waveform"])
        return out


def _prepare(robot, spec, kick, trials):
    """(In a worker) the experiment's setup, without its robot (to be pickled back)."""
    return prepare(robot, spec, kick, trials).detached()


def json_part(data: dict) -> dict:
    """What results.json keeps (no simulation objects)."""
    keep = {}
    for k in KICKS:  # without the simulation objects and the wall-clock figures (results.json is deterministic)
        part = {kk: vv for kk, vv in data[k].items() if not kk.startswith("_")}
        part["setup"] = {kk: vv for kk, vv in part["setup"].items() if kk != "plan_s"}
        part["trials"] = [{kk: vv for kk, vv in t.items() if kk != "real_time_factor"} for t in part["trials"]]
        keep[k] = part
    keep["ratio_analytic_over_waveform"] = data["ratio_analytic_over_waveform"]
    keep["paper_table_1"] = {k: dict(zip(("mean_m", "sd_m", "min_m", "max_m"), v)) for k, v in PAPER.items()}
    keep["paper_ratio"] = PAPER_RATIO
    return keep


def figures(directory, data: dict, robot=None) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    # -- gait frequency over time around the kick
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for kick, color in zip(KICKS, ("C0", "C1")):
        plan = data[kick]["_plan"]
        t0 = plan.kick_start()
        ts, fs = [], []
        for s in plan.steps:
            ts += [s.t_start - t0, s.t_end - t0]
            fs += [s.frequency, s.frequency]
        ax.plot(ts, fs, color=color, label=f"{kick}: the gait's step frequency")
        res = data[kick]["_results"][0]
        mid = [(s.t_start + s.t_end) / 2 - t0 for s in plan.steps]
        ax.plot(mid, res.measured_step_frequencies, "o", ms=3, color=color,
                label=f"{kick}: measured (from the touch-downs)")
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("time from the kick step's start (s)")
    ax.set_ylabel("step frequency f_g (steps/s)")
    ax.set_xlim(-2.0, 3.0)
    ax.set_ylim(0.5, 3.0)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    name = "9_in_walk_step_frequency.png"
    fig.savefig(directory / name, dpi=110)
    plt.close(fig)
    out.append((name, "Gait step frequency around the in-walk kick: nominal 2.4 steps/s, the kick step at "
                      "f_g = 1/t_k (eq. 9) for the analytic kick, nominal for the waveform kick; dots: measured"))
    # -- the kicking foot over the kick step, planned against measured
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), sharey=False)
    for kick, color in zip(KICKS, ("C0", "C1")):
        plan = data[kick]["_plan"]
        res = data[kick]["_results"][0]
        a, b = plan.kick_window()
        foothold = np.append(plan.steps[plan.kick_step].start, plan.feet[0, 0, 2])
        sel = (plan.t >= a) & (plan.t <= b)
        sel_m = (res.t >= a) & (res.t <= b)
        for ax, axis, label in zip(axes, (0, 2), ("x (forward)", "z (up)")):
            ax.plot(plan.t[sel] - a, plan.feet[sel, 0, axis] - foothold[axis], color=color, label=f"{kick} planned")
            ax.plot(res.t[sel_m] - a, res.kick_foot[sel_m, axis] - foothold[axis], "--", color=color,
                    label=f"{kick} measured")
            ax.set_title(f"kicking sole offset, {label}", fontsize=9)
            ax.set_xlabel("time in the kick step (s)")
            ax.set_ylabel("m")
            ax.grid(alpha=0.3)
        if np.isfinite(res.impact_time):
            for ax in axes:
                ax.axvline(res.impact_time, color=color, lw=0.6, ls=":")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    name = "10_in_walk_swing.png"
    fig.savefig(directory / name, dpi=110)
    plt.close(fig)
    out.append((name, "The kicking sole's offset from its foothold over the kick step, planned (the gait's swing "
                      "foot plus the kick's offsets, eq. 10) and measured in MuJoCo; dotted: the impact"))
    # -- a filmstrip of one in-walk kick of each kind
    if robot is not None:
        from kickverify.sim import render

        if render.osmesa_available():
            for kick in KICKS:
                res = data[kick]["_results"][0]
                if len(res.frames) == 0 or not (np.isfinite(res.impact_time) or np.isfinite(res.trajectory_impact_time)):
                    continue  # nothing to centre the frames on: the ball was not hit and no impact was planned
                name = f"11_in_walk_filmstrip_{kick}.png"
                render.filmstrip(robot, res.render_view(), directory / name)
                out.append((name, f"The in-walk {data[kick]['label']} kick (trial 1): side view (top) and front-side "
                                  "view (bottom) around the impact, the ball's trace in orange"))
    return out


def table(data: dict) -> list[list[str]]:
    rows = [["kick", "trials", "distance mean ± SD (m)", "min (m)", "max (m)", "falls", "launch speed (m/s)",
             "kick step f_g (steps/s)", "paper, MuJoCo (m)"]]
    for kick in KICKS:
        s = data[kick]["summary"]
        p = PAPER[kick]
        f = lambda x: "n/a" if x is None else f"{x:.2f}"  # noqa: E731
        rows.append([data[kick]["label"], str(s["trials"]), f"{f(s['mean_m'])} ± {f(s['sd_m'])}", f(s["min_m"]),
                     f(s["max_m"]), f"{s['falls']}", f(s["launch_speed_mean"]), f"{s['kick_step_frequency_hz']:.2f}",
                     f"{p[0]:.2f} ± {p[1]:.2f}"])
    return rows


def notes(data: dict) -> list[str]:
    r = data["ratio_analytic_over_waveform"]
    a, w = data["analytic"], data["waveform"]
    setup = a["setup"]
    out = [
        f"Each trial is a fresh simulation: walking on the spot at {setup['gait']['frequency']:g} steps/s, the kick as "
        f"step {setup['kick_step'] + 1}, the robot walking on for {setup['after_kick_s']:g} s after it; the ball's centre "
        f"is placed with a uniform random error of up to ±{setup['placement_error_m'] * 100:g} cm in x and y "
        f"(seed {setup['seed']}). Turf: rolling deceleration {setup['turf_deceleration_m_s2']:g} m/s² "
        "(the paper's turf is not stated, so absolute distances are not comparable; launch speeds are).",
        f"Analytic over waveform: {'n/a' if r is None else f'{r:.2f}'} (the paper: {PAPER_RATIO}).",
        "The waveform kick is a reconstruction (kickverify.gait.waveform): the 2023 kick is described only as "
        f"waveforms added to the gait; its parameters {w['setup']['waveform']} were tuned here for distance "
        "(bench/bench_walk.py --tune-waveform).",
    ]
    if r is not None and r < 1.0:
        out.append("Here the waveform reconstruction goes further than the paper's kick: tracked by saturated joint "
                   "PD, it drives every actuator along its torque-speed envelope (a bang-bang swing, which is what "
                   "the optimum does), and in the gait the trunk's motion adds to the foot's speed; the paper's "
                   "design accelerates at a constant fraction of the envelope and does not use the knee.")
    return out


def markdown(data: dict, figs) -> list[str]:
    from kickverify.reports.tables import markdown_table

    md = ["## In-walk kicks (the paper's experiment, Table I)", "", markdown_table(table(data)), ""]
    md += [f"- {x}" for x in notes(data)] + [""]
    for name, caption in figs:
        md += [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]
    return md


def html_part(data: dict, figs, tmp) -> list[str]:
    import base64

    from kickverify.reports.tables import html_table

    body = ["<h2>In-walk kicks (the paper's experiment, Table I)</h2>", html_table(table(data)),
            "<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in notes(data)) + "</ul>"]
    for name, caption in figs:
        b64 = base64.b64encode((tmp / "figures" / name).read_bytes()).decode()
        body.append(f"<figure><img src='data:image/png;base64,{b64}' alt='{html.escape(caption)}'>"
                    f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    return body
