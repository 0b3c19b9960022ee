"""Benchmark: what the MuJoCo timestep does to the replay's figures and its speed (issue "Speed",
item 4: measure each lever before adopting it).

Reference: the physics step 0.25 ms (impacts refined 4x as always). For each step the analytic kick
and the foot-speed optimum are replayed in both modes; printed: impact foot speed, ball launch
speed, kick distance, fall and largest tilt, each figure's relative change from the reference,
and the real-time factor. The control rate is 1 kHz (500 Hz for a 2 ms step, which 1 ms does not
divide). Nothing is adopted here: a lever is adopted when every figure stays within 1 %.

    .venv/bin/python bench/bench_replay_levers.py [--json]
"""

from __future__ import annotations

import argparse
import json
import time

STEPS = (0.00025, 0.0005, 0.001, 0.002)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--json", action="store_true")
    args = p.parse_args()

    from kickverify.analytic import generate
    from kickverify.ocp import solve
    from kickverify.robot import load_robot
    from kickverify.sim.replay import replay
    from kickverify.spec import KickSpec

    robot = load_robot("op2x")
    spec = KickSpec()
    kicks = {"analytic": generate(robot, spec).trajectory,
             "foot-speed": solve(robot, spec, "foot-speed", starts=("analytic",)).trajectory}
    rows = []
    for kick, tr in kicks.items():
        for mode in ("fixed-trunk", "standing"):
            ref = None
            for dt in STEPS:
                rate = min(1000.0, 1.0 / dt)
                t0 = time.perf_counter()
                r = replay(robot, tr, mode, spec=spec, timestep=dt, control_rate=rate)
                wall = time.perf_counter() - t0
                fig = dict(impact_foot_speed=r.impact_foot_speed, ball_launch_speed=r.ball_launch_speed,
                           kick_distance_m=r.kick_distance_m, max_trunk_tilt_deg=r.max_trunk_tilt_deg)
                if ref is None:
                    ref = fig
                change = {k: (v / ref[k] - 1.0 if ref[k] else 0.0) for k, v in fig.items()}
                rows.append(dict(kick=kick, mode=mode, timestep_s=dt, control_rate_hz=rate, fell=bool(r.fell),
                                 rtf=r.simulated_time / wall, **fig,
                                 **{f"change_{k}": v for k, v in change.items()},
                                 worst_change=max(abs(change[k]) for k in ("impact_foot_speed", "ball_launch_speed",
                                                                            "kick_distance_m"))))
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'kick':10s} {'mode':11s} {'step ms':>7s} {'foot m/s':>9s} {'launch m/s':>10s} {'dist m':>7s} "
          f"{'tilt deg':>8s} {'worst change':>12s} {'RTF':>6s}")
    for r in rows:
        print(f"{r['kick']:10s} {r['mode']:11s} {r['timestep_s'] * 1e3:7.2f} {r['impact_foot_speed']:9.4f} "
              f"{r['ball_launch_speed']:10.4f} {r['kick_distance_m']:7.3f} {r['max_trunk_tilt_deg']:8.2f} "
              f"{r['worst_change']:+12.2%} {r['rtf']:6.1f}{'  FELL' if r['fell'] else ''}")


if __name__ == "__main__":
    main()
