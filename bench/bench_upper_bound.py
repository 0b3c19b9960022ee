"""Benchmark: is the optimum an upper bound? 50 random analytic designs replayed (fixed trunk).

The OP2X default ball (spec values other than the design's stay at their defaults). Each design
draws ω_k (omega_kick), τ_h (torque_hip), θ_ext and the knee flexion of the backswing modifier
(numpy default_rng(seed)); designs the analytic kick cannot build are drawn again. Every design is
replayed in MuJoCo with the trunk fixed (torques clipped to the actuator envelope), and for each
objective (foot-speed, ball-speed, distance) the largest margin by which a replayed design beats
the optimum is reported, against the optimum's plan and against the optimum's own replay
(:mod:`kickverify.evaluate.bound`). Target: no margin above 1 %.

    .venv/bin/python bench/bench_upper_bound.py [--designs 50] [--seed 1] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

DESIGN_BOX = dict(omega_kick=(2.0, 3.7), torque_hip=(8.0, 52.0), theta_ext=(0.05, 0.2), knee_flex=(0.0, 0.4))


def designs(robot, base, n, seed):
    """(values, KickTrajectory) of n buildable analytic designs."""
    import numpy as np

    from kickverify.analytic import generate
    from kickverify.errors import KickverifyError

    rng = np.random.default_rng(seed)
    out, tries = [], 0
    while len(out) < n and tries < 20 * n:
        tries += 1
        values = {k: float(rng.uniform(*lim)) for k, lim in DESIGN_BOX.items()}
        try:
            out.append((values, generate(robot, base.with_overrides(**values)).trajectory))
        except KickverifyError:
            continue
    return out, tries


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--designs", type=int, default=50)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()

    from kickverify.evaluate.bound import OBJECTIVES, margins
    from kickverify.ocp import solve
    from kickverify.robot import load_robot
    from kickverify.sim.replay import replay
    from kickverify.spec import KickSpec

    t0 = time.perf_counter()
    robot = load_robot("op2x")
    spec = KickSpec()
    optima, optima_replays = {}, {}
    for objective in OBJECTIVES:
        optima[objective] = solve(robot, spec, objective)
        optima_replays[objective] = replay(robot, optima[objective].trajectory, "fixed-trunk", spec=spec)
        print(f"optimum {objective}: starts {[(s['start'], s['agreed']) for s in optima[objective].starts]}",
              file=sys.stderr, flush=True)
    built, tries = designs(robot, spec, args.designs, args.seed)
    kick_replays = []
    for i, (values, tr) in enumerate(built):
        kick_replays.append((json.dumps({k: round(v, 4) for k, v in values.items()}),
                             replay(robot, tr, "fixed-trunk", spec=spec.with_overrides(**values))))
        print(f"[{i + 1}/{len(built)}] replayed", file=sys.stderr, flush=True)
    m = margins(optima, optima_replays, kick_replays)
    out = dict(designs=len(built), draws=tries, margins=m, wall_time_s=time.perf_counter() - t0,
               optimum_starts={o: s.starts for o, s in optima.items()})
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"upper bound: {len(built)} analytic designs replayed (fixed trunk; {tries} draws), OP2X default ball")
    print(f"  {'objective':11s} {'optimum plan':>12s} {'its replay':>10s} {'best design':>11s} "
          f"{'margin/plan':>11s} {'margin/replay':>13s}")
    for o, r in m.items():
        print(f"  {o:11s} {r['optimum_planned']:12.4f} {r['optimum_replayed']:10.4f} {r['best']:11.4f} "
              f"{r['margin_over_plan']:+11.2%} {r['margin_over_replayed_optimum']:+13.2%}")
    print(f"  wall time {out['wall_time_s']:.0f} s")


if __name__ == "__main__":
    main()
