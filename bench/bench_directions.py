"""Benchmark: the kick sent in other directions (issue 14 part 2): the 3-D fixed-trunk OCP per
kick direction and the fixed-trunk replay of its optimum.

Per direction ψ (``kick_direction_deg``; the ball where the default spec puts it, straight ahead
of the toe): ``ocp.solve(plane="3d")`` as ``kickverify solve --direction ψ --plane 3d`` runs it
(every start given, refinement while the forward-simulation defect is above 1 % or the 1 kHz
motion leaves a limit; a kick to the right foot's outside by the left foot, as ``--leg auto``), then the fixed-trunk replay of the optimum: the ball's launch azimuth
against ψ, the replayed foot speed along d, the distance. The sagittal optimum (ψ = 0) is the
straight kick's reference. Wall times are the whole call (every start and refinement).

Then the closed-form designs aimed the same way (``--designs paper,improved``; ``--designs ''``
skips them, ``--no-ocp`` skips the OCP): the time to make each, its planned foot speed along d, and
its replays with the trunk fixed and standing: launch azimuth error, foot speed, distance, and
the ratio of the fixed-trunk distance to the optimum's replayed distance when the optimum ran.

    .venv/bin/python bench/bench_directions.py [--directions -45,-20,0,20,45] [--objective foot-speed]
    (directions -90 and 90: the lateral kick, struck with the side edge)
        [--starts analytic,rest] [--max-cpu S] [--designs paper,improved[,improved-group]] [--no-ocp] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--directions", default="-45,-20,0,20,45")
    p.add_argument("--objective", default="foot-speed")
    p.add_argument("--starts", default="analytic,rest")
    p.add_argument("--knots", type=int, default=100)
    p.add_argument("--max-cpu", type=float, default=None, help="IPOPT's CPU-time limit per problem, s")
    p.add_argument("--designs", default="paper,improved",
                   help="closed-form designs to aim too: paper, improved (its default swing law), improved-group "
                        "(swing_law=\"group\": the group law straight ahead too); '' for none")
    p.add_argument("--no-ocp", action="store_true", help="the designs only")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args()
    unknown = sorted(set(d for d in args.designs.split(",") if d) - {"paper", "improved", "improved-group"})
    if unknown:
        p.error(f"--designs: unknown design {', '.join(unknown)}; use paper, improved or improved-group")

    from kickverify import ocp
    from kickverify.errors import KickverifyError
    from kickverify.robot import load_robot
    from kickverify.sim.replay import replay
    from kickverify.spec import KickSpec

    from kickverify.task.scenario import auto_kicking_robot

    def kicking(spec):  # as `solve --leg auto`: the other foot where needed, the side edge for +-90 deg
        return auto_kicking_robot(right, spec)

    right = load_robot("op2x")
    starts = tuple(s for s in args.starts.split(",") if s)
    rows = []
    cases = [(0.0, "sagittal")] + [(float(x), "3d") for x in args.directions.split(",") if x]
    optimum_distance = {}
    for psi, plane in ([] if args.no_ocp else cases):
        spec = KickSpec(kick_direction_deg=psi)
        robot = kicking(spec)
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        row = dict(direction_deg=psi, plane=plane, foot=robot.kick.foot, load_before=load0)
        try:
            sol = ocp.solve(robot, spec, args.objective, knots=args.knots, starts=starts, plane=plane,
                            max_cpu_s=args.max_cpu)
        except KickverifyError as exc:
            row.update(error=str(exc), wall_s=time.perf_counter() - t0)
            rows.append(row)
            if not args.json:
                print(f"{psi:+6.1f} deg {plane:8s} FAILED after {row['wall_s']:.1f} s: {exc}", flush=True)
            continue
        wall = time.perf_counter() - t0
        lv = sol.launch_velocity
        res = replay(robot, sol.trajectory, "fixed-trunk", spec=spec)
        row.update(wall_s=wall, iterations=sol.stats.iterations, knots=sol.stats.knots,
                   refinements=sol.stats.refinements, solve_s=sol.stats.solve_time_s,
                   build_s=sol.stats.build_time_s, compiled=sol.stats.compiled, cache_hit=sol.stats.cache_hit,
                   starts=[(s["start"], s["figure"]) for s in sol.starts],
                   plan_foot_speed=sol.impact_foot_speed, plan_ball_speed=sol.ball_exit_speed,
                   plan_distance=sol.distance, ball_gap_before_impact_m=sol.stats.ball_gap_before_impact_m, plan_launch_deg=math.degrees(math.atan2(lv[1], lv[0])),
                   replay_foot_speed=res.impact_foot_speed, replay_launch_deg=res.ball_launch_direction_deg,
                   replay_launch_error_deg=res.launch_direction_error_deg,
                   replay_ball_speed=res.ball_launch_speed, replay_distance=res.kick_distance_m,
                   replay_valid=res.valid_kick, replay_problems=list(res.problems))
        rows.append(row)
        if plane == "3d":
            optimum_distance[psi] = res.kick_distance_m
        if not args.json:
            print(f"{psi:+6.1f} deg {plane:8s} {robot.kick.foot:10s} {wall:6.1f} s ({sol.stats.iterations} it, {sol.stats.knots} knots, load "
                  f"{load0:.1f}): plan foot {sol.impact_foot_speed:.3f} m/s, launch {row['plan_launch_deg']:+.2f} deg, "
                  f"{sol.distance:.2f} m, foot-ball gap before impact {sol.stats.ball_gap_before_impact_m * 1000:+.0f} mm; replay foot {res.impact_foot_speed:.3f} m/s, launch "
                  f"{res.ball_launch_direction_deg:+.2f} deg (error {res.launch_direction_error_deg:+.2f}), "
                  f"{res.kick_distance_m:.2f} m", flush=True)
    designs = [d for d in args.designs.split(",") if d]
    for psi in [c[0] for c in cases if c[1] == "3d"]:
        spec = KickSpec(kick_direction_deg=psi)
        robot = kicking(spec)
        for design in designs:
            row = dict(direction_deg=psi, design=design, foot=robot.kick.foot, load_before=os.getloadavg()[0])
            t0 = time.perf_counter()
            try:
                if design == "paper":
                    from kickverify.analytic import generate
                    kick = generate(robot, spec)
                else:  # improved, or improved-group: swing_law="group" (straight ahead too)
                    from kickverify.analytic.improved import generate as generate_improved
                    kick = generate_improved(robot, spec, swing_law="group" if design == "improved-group" else "auto")
            except KickverifyError as exc:
                row.update(error=str(exc), make_s=time.perf_counter() - t0)
                rows.append(row)
                if not args.json:
                    print(f"{psi:+6.1f} deg {design:8s} {robot.kick.foot:10s} not built: {exc}", flush=True)
                continue
            row.update(make_s=time.perf_counter() - t0, plan_foot_speed=kick.trajectory.impact_foot_speed)
            for mode in ("fixed-trunk", "standing"):
                res = replay(robot, kick.trajectory, mode, spec=spec)
                key = mode.replace("-", "_")
                row.update({f"{key}_launch_error_deg": res.launch_direction_error_deg,
                            f"{key}_foot_speed": res.impact_foot_speed, f"{key}_distance": res.kick_distance_m,
                            f"{key}_fell": bool(res.fell), f"{key}_valid": res.valid_kick})
            if psi in optimum_distance:
                row["distance_over_optimum"] = row["fixed_trunk_distance"] / optimum_distance[psi]
            rows.append(row)
            if not args.json:
                ratio = f", {row['distance_over_optimum']:.2f} of the optimum" if "distance_over_optimum" in row else ""
                print(f"{psi:+6.1f} deg {design:8s} {robot.kick.foot:10s} made in {row['make_s']:.2f} s: plan foot "
                      f"{row['plan_foot_speed']:.3f} m/s; fixed trunk launch error {row['fixed_trunk_launch_error_deg']:+.2f} "
                      f"deg, {row['fixed_trunk_distance']:.2f} m{ratio}; standing launch error "
                      f"{row['standing_launch_error_deg']:+.2f} deg, {row['standing_distance']:.2f} m"
                      f"{' FELL' if row['standing_fell'] else ''}", flush=True)
    if args.json:
        print(json.dumps(dict(benchmark="directions", objective=args.objective, starts=list(starts), rows=rows)))


if __name__ == "__main__":
    main()
