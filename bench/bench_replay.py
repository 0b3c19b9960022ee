"""Benchmark: real-time factor of a full replay (the kick, then the ball rolling to rest),
control loop included, for both modes, and the throughput of a batch of fixed-trunk replays.
Not a test: it measures, it asserts nothing.

    .venv/bin/python bench/bench_replay.py [--repeat N] [--batch N] [--workers N] [--json]

RTF = simulated time / wall time of ``replay()`` (scene building and reference precomputation
included; the compiled scene is reused from the warm-up, as in any batch); the best of N runs after
one warm-up. Batch: ``kickverify.sim.batch.replay_many`` of N fixed-trunk replays (10 analytic
kicks at envelope fractions 0.60-0.85, each replayed N/10 times) on ``--workers`` threads, in
replays per minute of wall time. Targets: 100x fixed-trunk, 50x standing, 150 replays/min on 2
cores. ``--json`` prints one JSON object (``rtf_fixed_trunk``, ``rtf_standing``,
``batch_replays_per_min`` and the details, with the load average before and after: the machine
may be shared).

Physics share: one more replay per mode with ``mujoco.mj_step`` timed call by call (the replay
looks it up at every call, so a wrapper sees every step of the robot scene and the ball scene).
``physics_ms`` is the wall time inside MuJoCo's step (the wrapper's own ~0.1 µs per call
included), ``rtf_physics_ceiling`` = simulated time / ``physics_ms``: the real-time factor with no
time spent outside MuJoCo at all, which no change to kickverify's own loop can exceed; ``steps``
counts the steps per scene and timestep.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import time

import mujoco

from kickverify.analytic import generate
from kickverify.robot import load_robot
from kickverify.sim.batch import replay_many
from kickverify.sim.replay import replay
from kickverify.spec import KickSpec

TARGETS = {"fixed-trunk": 100.0, "standing": 50.0}


def physics_share(robot, trajectory, mode: str) -> dict:
    """One replay with every ``mujoco.mj_step`` call timed (module docstring, "Physics share")."""
    step = mujoco.mj_step
    per = collections.defaultdict(lambda: [0, 0.0])
    clock = time.perf_counter

    def timed(m, d, *args):
        t0 = clock()
        step(m, d, *args)
        entry = per[("robot" if m.nbody > 2 else "ball", round(m.opt.timestep * 1e6))]
        entry[1] += clock() - t0
        entry[0] += 1

    mujoco.mj_step = timed
    try:
        t0 = clock()
        result = replay(robot, trajectory, mode)
        wall = clock() - t0
    finally:
        mujoco.mj_step = step
    physics = sum(v[1] for v in per.values())
    return dict(physics_ms=physics * 1e3, wall_ms_timed=wall * 1e3,
                rtf_physics_ceiling=result.simulated_time / physics,
                steps={f"{scene} {us} us": dict(steps=n, us_per_step=1e6 * t / n)
                       for (scene, us), (n, t) in sorted(per.items())})
BATCH_TARGET = 150.0  # replays per minute on 2 cores


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--batch", type=int, default=100, help="fixed-trunk replays in the batch (0: none)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    out = {"load_before": list(os.getloadavg())}
    robot = load_robot("op2x")
    trajectory = generate(robot, KickSpec()).trajectory
    lines = []
    for mode, target in TARGETS.items():
        replay(robot, trajectory, mode)  # warm-up
        best = cpu = None
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            result = replay(robot, trajectory, mode)
            wall, used = time.perf_counter() - t0, time.process_time() - c0
            best = wall if best is None else min(best, wall)
            cpu = used if cpu is None else min(cpu, used)
        rtf = result.simulated_time / best
        key = mode.replace("-", "_")
        out[f"rtf_{key}"] = rtf
        share = physics_share(robot, trajectory, mode)
        out[key] = dict(simulated_s=result.simulated_time, robot_s=result.robot_time, wall_ms=best * 1e3,
                        cpu_ms=cpu * 1e3, target_rtf=target, kick_distance_m=result.kick_distance_m, **share)
        out[f"rtf_physics_ceiling_{key}"] = share["rtf_physics_ceiling"]
        lines.append(f"{mode:12s} simulated {result.simulated_time:6.3f} s (robot {result.robot_time:5.3f} s, "
                     f"ball alone {result.simulated_time - result.robot_time:5.3f} s), wall {best * 1e3:7.1f} ms, "
                     f"RTF {rtf:6.1f}x (target {target:g}x: {'met' if rtf >= target else 'missed'}); "
                     f"distance {result.kick_distance_m:.3f} m")
        lines.append(f"{'':12s} inside mj_step {share['physics_ms']:6.1f} ms: ceiling with no time outside MuJoCo "
                     f"RTF {share['rtf_physics_ceiling']:6.1f}x ("
                     + ", ".join(f"{k}: {v['steps']} x {v['us_per_step']:.1f} us" for k, v in share["steps"].items()) + ")")
    if args.batch > 0:
        kicks = [generate(robot, KickSpec(envelope_fraction=f)).trajectory
                 for f in (0.60, 0.63, 0.66, 0.69, 0.72, 0.75, 0.78, 0.81, 0.83, 0.85)]
        batch = [kicks[i % len(kicks)] for i in range(args.batch)]
        replay_many(robot, kicks[:args.workers], "fixed-trunk", workers=args.workers)  # warm-up: a scene per thread
        t0 = time.perf_counter()
        results = replay_many(robot, batch, "fixed-trunk", workers=args.workers)
        wall = time.perf_counter() - t0
        per_min = 60.0 * len(results) / wall
        out["batch_replays_per_min"] = per_min
        out["batch"] = dict(replays=len(results), workers=args.workers, wall_s=wall, target_per_min=BATCH_TARGET,
                            simulated_s=sum(r.simulated_time for r in results))
        lines.append(f"batch        {len(results)} fixed-trunk replays on {args.workers} threads in {wall:.2f} s: "
                     f"{per_min:.0f} replays/min (target {BATCH_TARGET:g}: "
                     f"{'met' if per_min >= BATCH_TARGET else 'missed'})")
    out["load_after"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print("\n".join(lines))
        print(f"load average before {out['load_before'][0]:.2f}, after {out['load_after'][0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
