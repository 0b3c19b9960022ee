"""Benchmark: `make report` for the OP2X, warm (a first run loads and caches what it can), with the
time of each stage. Target (issue): under 60 s on the 2-core development machine.

    .venv/bin/python bench/bench_report.py [--robot op2x] [--runs 2]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--robot", default="op2x")
    p.add_argument("--spec", default=None)
    p.add_argument("--runs", type=int, default=2)
    args = p.parse_args()
    import json

    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            out = Path(tmp) / f"report{run}"
            cmd = [sys.executable, "-m", "kickverify.cli", "report", "--robot", args.robot, "--out", str(out), "--quiet"]
            if args.spec:
                cmd += ["--spec", args.spec]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True)
            wall = time.perf_counter() - t0
            timings = json.loads((out / "results.json").read_text())["timings_s"]
            label = "cold" if run == 0 else "warm"
            print(f"run {run + 1} ({label}): {wall:.1f} s wall (process start to finish)"
                  + ("  target < 60 s: " + ("ok" if wall < 60 else "MISSED") if run else ""))
            for stage, s in timings.items():
                print(f"    {stage:34s} {s:7.2f} s")


if __name__ == "__main__":
    main()
