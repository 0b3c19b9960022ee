"""Benchmark: the OP2X foot-speed kick OCP, 100 knots, warm-started from the analytic kick.

Medians (min, max) over runs of the solver's own time, of building the problem (a fresh
``KickOCP`` every run: the NLP's expressions, CasADi's derivatives and the solver instance, or,
``--compiled``, the look-up and load of the compiled library), and of the whole ``solve()``
(build, solve, the numeric checks and the 1 kHz resampling), with the process's peak memory.

Default: the solve's default, the NLP from knot templates whose derivatives are compiled once per
leg (``kickverify.ocp.templates``). ``--vm``: nothing compiled (CasADi's virtual machine).
``--compiled``: the whole NLP's functions from the compile cache (``kickverify.ocp.cache``). The
first run of a new problem (or leg) generates and compiles them (reported apart as ``compile_s``
and not in the medians); every later run only loads them. ``--from-cache``: the later runs start
from the optimum the cache holds for this problem (primal and dual) instead of the analytic kick.
``--json`` prints one JSON object (keys below) instead of the table.

    .venv/bin/python bench/bench_ocp.py [--runs 5] [--knots 100] [--objective foot-speed]
        [--solver ipopt|fatrop] [--compiled [--from-cache] | --vm] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import time


def _stats(xs):
    return dict(median=statistics.median(xs), min=min(xs), max=max(xs))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--knots", type=int, default=100)
    p.add_argument("--objective", default="foot-speed")
    p.add_argument("--solver", choices=("ipopt", "fatrop"), default="ipopt")
    p.add_argument("--compiled", action="store_true", help="the whole NLP's functions compiled, from the compile cache")
    p.add_argument("--vm", action="store_true", help="nothing compiled: CasADi's virtual machine")
    p.add_argument("--from-cache", action="store_true", help="with --compiled: later runs start from the cached optimum")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args()

    from kickverify.analytic import generate
    from kickverify.ocp.problem import KickOCP
    from kickverify.robot import load_robot
    from kickverify.spec import KickSpec

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    robot = load_robot("op2x")
    spec = KickSpec()
    warm = generate(robot, spec).trajectory
    solve_t, build_t, iters, total, compile_runs = [], [], [], [], []
    first = None
    compiled = True if args.compiled else (False if args.vm else None)
    warm_up = compiled is not False
    for run in range(args.runs + (1 if warm_up else 0)):
        t0 = time.perf_counter()
        ocp = KickOCP(robot, spec, args.objective, knots=args.knots, solver=args.solver, compiled=compiled)
        t_init = time.perf_counter() - t0
        start = "cached" if args.from_cache and run > 0 else warm
        sol = ocp.solve(start)
        elapsed = time.perf_counter() - t0
        info = ocp.cache_info
        if warm_up and run == 0:
            # the first run of the compiled bench builds (or finds) the entry: reported apart
            first = dict(total_s=elapsed, hit=bool(info and info.hit), generate_s=info.generate_s if info else 0.0,
                         compile_s=info.compile_s if info else 0.0, iterations=sol.stats.iterations,
                         solve_s=sol.stats.solve_time_s)
            continue
        total.append(elapsed)
        solve_t.append(sol.stats.solve_time_s)
        build_t.append(t_init + sol.stats.build_time_s)  # KickOCP() and the NLP + solver (or the cache look-up)
        iters.append(sol.stats.iterations)
        if info is not None:
            compile_runs.append(info.hit)
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    figure = {"foot-speed": sol.impact_foot_speed, "ball-speed": sol.ball_exit_speed, "distance": sol.distance,
              "min-time": -sol.t_impact}[args.objective]
    mode = "whole NLP compiled" if args.compiled else ("VM" if args.vm else "templates compiled")
    out = dict(solver=args.solver, compiled=args.compiled, mode=mode, templated=ocp._templated(),
               from_cache=args.from_cache, objective=args.objective,
               knots=args.knots, runs=args.runs,
               solve_median_s=statistics.median(solve_t), solve_min_s=min(solve_t), solve_max_s=max(solve_t),
               build_median_s=statistics.median(build_t), build_min_s=min(build_t), build_max_s=max(build_t),
               total_median_s=statistics.median(total), iterations=iters, status=sol.stats.status,
               figure=figure, impact_foot_speed=sol.impact_foot_speed, ball_exit_speed=sol.ball_exit_speed,
               distance=sol.distance, first_compiled_run=first, cache_hits=compile_runs,
               peak_rss_mib=rss1, load_average=os.getloadavg())
    if args.json:
        print(json.dumps(out))
        return
    tag = f"{args.solver}, {mode}{', from the cached optimum' if args.from_cache else ''}"
    print(f"OP2X {args.objective} OCP, {args.knots} knots, {tag}, {args.runs} runs "
          f"(load average {out['load_average'][0]:.2f})")
    print(f"  solve            median {out['solve_median_s']:.3f} s  (min {out['solve_min_s']:.3f}, max {out['solve_max_s']:.3f})"
          f"  target <= 0.2 s: {'ok' if out['solve_median_s'] <= 0.2 else 'MISSED'}")
    print(f"  build            median {out['build_median_s']:.3f} s  (min {out['build_min_s']:.3f}, max {out['build_max_s']:.3f})")
    print(f"  build + solve    median {out['build_median_s'] + out['solve_median_s']:.3f} s"
          f"  target (second solve) <= 0.3 s: {'ok' if out['build_median_s'] + out['solve_median_s'] <= 0.3 else 'MISSED'}")
    print(f"  total per solve  median {out['total_median_s']:.3f} s (build + solve + numeric checks + 1 kHz resampling)")
    if first:
        print(f"  first run        {first['total_s']:.1f} s ({'found in the cache' if first['hit'] else 'built'}: "
              f"C generation {first['generate_s']:.1f} s, compiler {first['compile_s']:.1f} s)")
    print(f"  iterations       {iters}")
    print(f"  result           {args.objective} {figure:.4f}, foot speed {sol.impact_foot_speed:.4f} m/s, "
          f"ball {sol.ball_exit_speed:.4f} m/s, status {sol.stats.status}")
    print(f"  peak RSS         {rss1:.0f} MiB (process; {rss0:.0f} MiB before loading kickverify's models)")


if __name__ == "__main__":
    main()
