"""Benchmark: the OP2X foot-speed kick OCP, 100 knots, warm-started from the analytic kick.

Median over runs of IPOPT's solve time (and of building the NLP), with the process's peak memory.
Target (issue): solve under 1 s on the 2-core development machine.

    .venv/bin/python bench/bench_ocp.py [--runs 5] [--knots 100]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--knots", type=int, default=100)
    p.add_argument("--objective", default="foot-speed")
    args = p.parse_args()

    from kickverify.analytic import generate
    from kickverify.ocp.problem import KickOCP
    from kickverify.robot import load_robot
    from kickverify.spec import KickSpec

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    robot = load_robot("op2x")
    spec = KickSpec()
    warm = generate(robot, spec).trajectory
    solve_t, build_t, iters, total = [], [], [], []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        sol = KickOCP(robot, spec, args.objective, knots=args.knots).solve(warm)
        total.append(time.perf_counter() - t0)
        solve_t.append(sol.stats.solve_time_s)
        build_t.append(sol.stats.build_time_s)
        iters.append(sol.stats.iterations)
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"OP2X {args.objective} OCP, {args.knots} knots, warm-started, {args.runs} runs")
    print(f"  IPOPT solve      median {statistics.median(solve_t):.3f} s  (min {min(solve_t):.3f}, max {max(solve_t):.3f})"
          f"  target < 1 s: {'ok' if statistics.median(solve_t) < 1 else 'MISSED'}")
    print(f"  build NLP        median {statistics.median(build_t):.3f} s")
    print(f"  total per solve  median {statistics.median(total):.3f} s (build + solve + numeric checks + 1 kHz resampling)")
    print(f"  iterations       {iters}")
    print(f"  result           foot speed {sol.impact_foot_speed:.4f} m/s, ball {sol.ball_exit_speed:.4f} m/s, status {sol.stats.status}")
    print(f"  peak RSS         {rss1:.0f} MiB (process; {rss0:.0f} MiB before loading kickverify's models)")


if __name__ == "__main__":
    main()
