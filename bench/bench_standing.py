"""Benchmark: the whole-body standing kick OCP (``kickverify solve --mode standing``) and its
tracked replay, for one robot.

Per run: ``ocp.solve(mode="standing")`` from the analytic start, as ``kickverify solve --mode
standing --starts analytic`` runs it (build, solve, refinement while the forward-simulation
defect is above 1 %, the numeric checks; build and solve times are the last problem's, total is
the whole call); then the standing
replay of the optimum with the whole-body tracker (``sim.wholebody``). Medians (min, max) over the
runs, the process's peak memory, the plan's figures and the replay's (foot speed against the plan,
support-foot slip, fall, distance, real-time factor).

    .venv/bin/python bench/bench_standing.py [--robot op2x|examples/g1.toml] [--spec FILE]
        [--knots 100] [--runs 3] [--envelope-margin M] [--tracking-law scale|qp] [--max-cpu S] [--json]

``--tracking-law``: the whole-body tracker's law (default: the robot file's ``[standing]``, else
``sim.wholebody.TRACK_LAW``; ``qp`` is the
least-distance QP with the capture-point CoM task, the G1 needs it). ``--max-cpu``: IPOPT's CPU
limit per problem (the G1's 200-interval problem needs more than the default 120 s on a busy machine).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import time


def _med(xs):
    return dict(median=statistics.median(xs), min=min(xs), max=max(xs))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--robot", default="op2x")
    p.add_argument("--spec", default=None)
    p.add_argument("--knots", type=int, default=100)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--envelope-margin", type=float, default=None, help="default: the robot file's [standing], else 1")
    p.add_argument("--tracking-law", default=None, choices=("scale", "qp"))
    p.add_argument("--max-cpu", type=float, default=None)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args()

    from kickverify.ocp import solve as ocp_solve
    from kickverify.ocp.standing import contact_figures
    from kickverify.robot import load_robot
    from kickverify.sim.replay import replay
    from kickverify.spec import load_spec
    from kickverify.sim import wholebody


    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    robot = load_robot(args.robot)
    spec = load_spec(args.spec)
    law = args.tracking_law or robot.standing.get("tracking_law", wholebody.TRACK_LAW)
    margin = args.envelope_margin if args.envelope_margin is not None else robot.standing.get("envelope_margin", 1.0)
    build, solve, iters, total, knots = [], [], [], [], []
    for _ in range(args.runs):
        # what `kickverify solve --mode standing --starts analytic` does: build, solve, refine while
        # the forward-simulation defect is above 1 %, check (build and solve: the last problem's)
        t0 = time.perf_counter()
        sol = ocp_solve(robot, spec, "foot-speed", knots=args.knots, mode="standing", starts=("analytic",),
                        envelope_margin=args.envelope_margin, max_cpu_s=args.max_cpu)
        total.append(time.perf_counter() - t0)
        build.append(sol.stats.build_time_s)
        solve.append(sol.stats.solve_time_s)
        iters.append(sol.stats.iterations)
        knots.append(sol.stats.knots)
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    contact = contact_figures(robot, sol.trajectory)
    res = replay(robot, sol.trajectory, "standing", spec=spec, tracking_law=law)
    out = dict(robot=robot.name, knots=args.knots, tracking_law=law, final_knots=knots, runs=args.runs, envelope_margin=margin,
               build_s=_med(build), solve_s=_med(solve), total_s=_med(total), iterations=iters,
               status=sol.stats.status, relative_interval_defect=sol.stats.relative_integration_defect,
               peak_rss_mib=rss1, rss_before_models_mib=rss0,
               plan=dict(impact_foot_speed=sol.impact_foot_speed, ball_exit_speed=sol.ball_exit_speed,
                         distance=sol.distance, t_impact=sol.t_impact, **contact),
               replay=dict(impact_foot_speed=res.impact_foot_speed,
                           foot_speed_ratio=res.impact_foot_speed / sol.impact_foot_speed,
                           impact_time_error_s=res.impact_time - sol.t_impact, support_slip_m=res.support_slip_m,
                           fell=res.fell, kick_distance_m=res.kick_distance_m, max_trunk_tilt_deg=res.max_trunk_tilt_deg,
                           saturation_fraction=res.max_saturation_fraction, wall_s=res.wall_time,
                           real_time_factor=res.real_time_factor),
               load_average=os.getloadavg())
    if args.json:
        print(json.dumps(out))
        return
    r, pl = out["replay"], out["plan"]
    print(f"{robot.name} standing OCP, foot-speed, {args.knots} knots, envelope margin {margin:g}, {law} law, "
          f"{args.runs} runs (load average {out['load_average'][0]:.2f})")
    for key in ("build_s", "solve_s", "total_s"):
        s = out[key]
        print(f"  {key[:-2]:16s} median {s['median']:.2f} s  (min {s['min']:.2f}, max {s['max']:.2f})")
    print(f"  last problem     {knots} intervals, {iters} iterations, {sol.stats.status}, relative interval defect "
          f"{sol.stats.relative_integration_defect:.4f}")
    print(f"  peak RSS         {rss1:.0f} MiB ({rss0:.0f} MiB before loading the models)")
    print(f"  plan             foot {pl['impact_foot_speed']:.3f} m/s at {pl['t_impact']:.3f} s, ball {pl['ball_exit_speed']:.3f} m/s, "
          f"{pl['distance']:.2f} m; normal force >= {pl['min_normal_force_fraction']:.2f} m g, friction ratio <= "
          f"{pl['max_friction_ratio']:.2f}, CoP >= {1000 * pl['min_cop_margin_m']:.1f} mm inside")
    print(f"  replay           foot {r['impact_foot_speed']:.3f} m/s ({100 * (r['foot_speed_ratio'] - 1):+.1f} %), "
          f"impact {1000 * r['impact_time_error_s']:+.1f} ms, slip {1000 * r['support_slip_m']:.1f} mm, "
          f"{'FELL' if r['fell'] else 'no fall'}, {r['kick_distance_m']:.2f} m, tilt {r['max_trunk_tilt_deg']:.1f} deg, "
          f"RTF {r['real_time_factor']:.1f}x")


if __name__ == "__main__":
    main()
