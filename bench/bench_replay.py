"""Benchmark: real-time factor of a full replay (the kick, then the ball rolling to rest),
control loop included, for both modes. Not a test: it measures, it asserts nothing.

    .venv/bin/python bench/bench_replay.py [--repeat N]

RTF = simulated time / wall time of ``replay()`` (scene building and reference precomputation
included); the best of N runs after one warm-up. Targets: 100x fixed-trunk, 50x standing.
"""

from __future__ import annotations

import argparse
import time

from kickverify.analytic import generate
from kickverify.sim.replay import replay
from kickverify.robot import load_robot
from kickverify.spec import KickSpec

TARGETS = {"fixed-trunk": 100.0, "standing": 50.0}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    robot = load_robot("op2x")
    trajectory = generate(robot, KickSpec()).trajectory
    for mode, target in TARGETS.items():
        replay(robot, trajectory, mode)  # warm-up
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            result = replay(robot, trajectory, mode)
            wall = time.perf_counter() - t0
            best = wall if best is None else min(best, wall)
        rtf = result.simulated_time / best
        print(f"{mode:12s} simulated {result.simulated_time:6.3f} s (robot {result.robot_time:5.3f} s, "
              f"ball alone {result.simulated_time - result.robot_time:5.3f} s), wall {best * 1e3:7.1f} ms, "
              f"RTF {rtf:6.1f}x (target {target:g}x: {'met' if rtf >= target else 'missed'}); "
              f"distance {result.kick_distance_m:.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
