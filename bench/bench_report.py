"""Benchmark: `make report` for the OP2X, warm (a first run loads and caches what it can), with the
time of each stage. Target (issue 15): under 30 s on the 2-core development machine.

    .venv/bin/python bench/bench_report.py [--robot op2x] [--runs 2] [--workers N]

Per run: the wall time, the CPU time of the report and its worker processes (user + system; what
the machine must give it whatever else runs: on an idle 2-core machine the wall time cannot be
below half of it), the load averages before and after (other work on a shared machine slows a run),
and the stages' wall times from results.json's timings_s. With worker processes the in-walk
trials run beside the chain and the figures, so the stages overlap and do not add up to the wall
time. ``--workers`` sets KICKVERIFY_REPORT_WORKERS (default: the report's own, one per CPU but
one; 0: everything in one process, as before the workers).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 30.0


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--robot", default="op2x")
    p.add_argument("--spec", default=None)
    p.add_argument("--runs", type=int, default=2)
    p.add_argument("--workers", type=int, default=None, help="KICKVERIFY_REPORT_WORKERS for the runs")
    args = p.parse_args()
    import json

    env = dict(os.environ)
    if args.workers is not None:
        env["KICKVERIFY_REPORT_WORKERS"] = str(args.workers)
    warm = []
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            out = Path(tmp) / f"report{run}"
            cmd = [sys.executable, "-m", "kickverify.cli", "report", "--robot", args.robot, "--out", str(out), "--quiet"]
            if args.spec:
                cmd += ["--spec", args.spec]
            load0, cpu0 = _load(), _cpu_children()
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, env=env)
            wall = time.perf_counter() - t0
            cpu = _cpu_children() - cpu0
            timings = json.loads((out / "results.json").read_text())["timings_s"]
            label = "cold" if run == 0 else "warm"
            if run:
                warm.append(wall)
            print(f"run {run + 1} ({label}): {wall:.1f} s wall (process start to finish), {cpu:.1f} s CPU "
                  f"(report and workers); load average {load0} before, {_load()} after"
                  + (f"  target < {TARGET_S:g} s: " + ("ok" if wall < TARGET_S else "MISSED") if run else ""))
            for stage, s in timings.items():
                print(f"    {stage:34s} {s:7.2f} s")
    if len(warm) > 1:
        print(f"best warm run: {min(warm):.1f} s wall")


if __name__ == "__main__":
    main()
