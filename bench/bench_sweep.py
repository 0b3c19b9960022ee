"""Sweep throughput on Ray: a 200-run fixed-trunk replay sweep with 1 and with 2 local workers,
side by side in one run, and the engine's per-run overhead.

    .venv/bin/python bench/bench_sweep.py [--runs 200]

Speed-up = throughput with 2 workers / with 1 (target >= 1.7x on this 2-core machine).
Time outside replays = (workers x the sweep's wall time, Ray's start excluded, minus the sum of
the replays' wall times) / that sum: plans, robots, per-run work and the engine, whatever their
accounting. Per-run overhead of the engine = (workers x the sweep's wall time, Ray's start
excluded, minus the sum of the runs' own wall times and of the plans' times) / the sum of the
replays' wall times (target <= 5 %): Ray's scheduling, shipping plans and rows, writing the
parts, the workers' start (imports, robot) and the idle tail. Runs that share a plan (one analytic kick per grid point here)
share one plan task (study.sweep.make_plan); its time is the plan's (``plan.wall_time_s``), not
the engine's overhead.

Also printed, to read those figures by: the time from the call of ``run_sweep`` to the last row
(Ray's start included: work moved into or out of Ray's start shows there), and how many cores
processes other than this benchmark's own (the driver, Ray and its workers) kept busy during the
sweep (from /proc: CPU the workers could not have).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

SWEEP = """
[sweep]
name = "bench"
kicks = ["analytic"]
modes = ["fixed-trunk"]
samples = {samples}
seed = 11
[grid]
spec.theta_ext = [0.0, 0.1]
[random]
error.ball_x = {{ uniform = [-0.03, 0.03] }}
error.ball_y = {{ uniform = [-0.03, 0.03] }}
error.timing = {{ uniform = [-0.03, 0.03] }}
"""


def _busy_cpu_s() -> float:
    """CPU seconds the whole machine has been busy (all cores, /proc/stat)."""
    v = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    return (sum(v) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")


def _own_cpu_s() -> float:
    """CPU seconds of this process and all its descendants (the driver, Ray, its workers)."""
    children, cpu = {}, {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                st = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            children.setdefault(int(st[1]), []).append(int(d))
            cpu[int(d)] = (int(st[11]) + int(st[12])) / os.sysconf("SC_CLK_TCK")
    total, todo = 0.0, [os.getpid()]
    while todo:
        p = todo.pop()
        total += cpu.get(p, 0.0)
        todo += children.get(p, [])
    return total


def one(workers: int, runs: int, tmp: Path) -> dict:
    from kickverify.study import sweep as sw
    from kickverify.study.sweepfile import load_sweep

    f = tmp / f"bench_{workers}.toml"
    f.write_text(SWEEP.format(samples=runs // 2))
    sweep = load_sweep(f)
    out = tmp / f"out_{workers}"
    t_start = {}
    real_start = sw.start_ray

    def timed_start(address, n):  # Ray's start is reported apart from the sweep's work
        t0 = time.perf_counter()
        ray = real_start(address, n)
        t_start["s"] = time.perf_counter() - t0
        t_start["t1"] = time.perf_counter()
        t_start["cpu1"] = (_busy_cpu_s(), _own_cpu_s())
        return ray

    def progress(done, total, failed, eta):
        t_start["t_last"] = time.perf_counter()  # the last chunk's rows are in
        if done == total:
            t_start["cpu2"] = (_busy_cpu_s(), _own_cpu_s())

    load = os.getloadavg()[0]
    sw.start_ray = timed_start
    try:
        t0 = time.perf_counter()
        sw.run_sweep(sweep, out, workers=workers, figures=False, progress=progress)
        wall = time.perf_counter() - t0
    finally:
        sw.start_ray = real_start
    rows = sw.load_results(out)
    ok = [r for r in rows if r["status"] == "ok"]
    work = t_start["t_last"] - t_start["t1"]  # from Ray up to the last row in: the sweep's work
    (busy1, own1), (busy2, own2) = t_start["cpu1"], t_start["cpu2"]
    run_sum = sum(r["wall_time_s"] for r in rows)
    plan_sum = sum({r["plan_key"]: r["plan.wall_time_s"] or 0.0 for r in rows}.values())
    replay_sum = sum(r["replay.wall_time_s"] for r in ok)
    return dict(workers=workers, load_average_before=load, runs=len(rows), ok=len(ok), wall_s=wall,
                ray_start_s=t_start["s"], work_s=work, throughput_runs_per_s=len(rows) / work,
                call_to_last_row_s=t_start["t_last"] - t0, other_processes_cores=((busy2 - busy1) - (own2 - own1)) / work,
                run_s_mean=run_sum / len(rows), replay_s_mean=replay_sum / max(len(ok), 1), plan_s_total=plan_sum,
                engine_overhead_per_run_s=(workers * work - run_sum - plan_sum) / len(rows),
                engine_overhead_fraction=(workers * work - run_sum - plan_sum) / replay_sum,
                outside_replay_fraction=(workers * work - replay_sum) / replay_sum)


PLAIN = """
import sys, time
from kickverify.analytic import generate
from kickverify.robot import load_robot
from kickverify.sim.replay import replay
from kickverify.spec import KickSpec
n = int(sys.argv[1])
robot = load_robot("op2x")
tr = generate(robot, KickSpec()).trajectory
sys.stdout.write("ready\\n"); sys.stdout.flush(); sys.stdin.readline()
t0 = time.perf_counter()
for k in range(n):
    replay(robot, tr, "fixed-trunk", spec=KickSpec(ball_distance=0.2 + 0.0003 * (k % 100 - 50)))
print(time.perf_counter() - t0)
"""


def plain(workers: int, runs: int) -> float:
    """Throughput (replays/s) of ``workers`` plain processes, no engine: the machine's own speed-up."""
    import subprocess

    procs = [subprocess.Popen([sys.executable, "-c", PLAIN, str(runs // workers)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True) for _ in range(workers)]
    for p in procs:
        assert p.stdout.readline().strip() == "ready"
    for p in procs:  # all start their loops together
        p.stdin.write("go\n")
        p.stdin.flush()
    times = [float(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    return (runs // workers) * workers / max(times)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--repeat", type=int, default=1, help="pairs of (1 worker, 2 workers), order alternating")
    args = p.parse_args(argv)
    load0 = os.getloadavg()[0]
    pairs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            order = (1, 2) if k % 2 == 0 else (2, 1)
            d = Path(tmp) / f"pair{k}"
            d.mkdir()
            got = {w: one(w, args.runs, d) for w in order}
            base = {w: plain(w, args.runs) for w in order}
            got[1]["plain_runs_per_s"], got[2]["plain_runs_per_s"] = base[1], base[2]
            pairs.append((got[1], got[2]))
    results = [x for pair in pairs for x in pair]
    print(f"load average before: {load0:.2f} (2 cores; other users' work makes the 2-worker run slower per replay)")
    for r in results:
        print(f"{r['workers']} worker(s): {r['runs']} runs ({r['ok']} ok) in {r['work_s']:.1f} s "
              f"(+{r['ray_start_s']:.1f} s Ray start): {r['throughput_runs_per_s']:.2f} runs/s; run {r['run_s_mean'] * 1e3:.0f} ms, "
              f"replay {r['replay_s_mean'] * 1e3:.0f} ms; engine overhead {r['engine_overhead_per_run_s'] * 1e3:.1f} ms/run "
              f"= {r['engine_overhead_fraction']:.1%} of a replay; all time outside replays "
              f"{r['outside_replay_fraction']:.1%} of it (load average {r['load_average_before']:.2f} before; "
              f"{r['call_to_last_row_s']:.1f} s from the call to the last row; other processes kept "
              f"{r['other_processes_cores']:.2f} cores busy meanwhile)")
    speedups = [b["throughput_runs_per_s"] / a["throughput_runs_per_s"] for a, b in pairs]
    slowdowns = [b["replay_s_mean"] / a["replay_s_mean"] for a, b in pairs]
    for (a, b), s, slow in zip(pairs, speedups, slowdowns):
        machine = b["plain_runs_per_s"] / a["plain_runs_per_s"]
        print(f"speed-up 2 workers / 1: {s:.2f}x (target >= 1.7x); a replay took {slow:.2f}x as long with 2 workers "
              f"(1.00 on otherwise idle cores). Without any engine, 2 plain processes / 1: {machine:.2f}x "
              f"({a['plain_runs_per_s']:.2f} -> {b['plain_runs_per_s']:.2f} replays/s): the sweep gets {s / machine:.0%} "
              "of what this machine gives two processes right now")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(json.dumps(dict(results=results, speedups=speedups, replay_slowdowns=slowdowns,
                          load_average_before=load0, load_average_after=os.getloadavg()[0]), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
