"""Benchmark: the 3-D kick OCP for any direction and ball (issue 14: "the 3-D OCP made robust, the
reference optimum for every direction").

``--n`` random specs (numpy default_rng(seed)): kick_direction_deg −45…45, ball_distance
0.14–0.30 m, ball_radius 0.07–0.12 m, ball_lateral ±0.03 m. For each: ``ocp.solve(plane="3d")``
as ``kickverify solve --direction ψ`` runs it (the leg ``--leg auto`` picks; starts analytic, the
improved design aimed where it builds, and rest), then the optimum's fixed-trunk replay: whether it
converged (or the one-line reason), the wall time of the whole solve, the knots and refinements,
each start's figure, the planned foot speed, and the replayed launch azimuth's error against ψ
and distance. Targets (issue 14): every direction solved, the replayed launch within 5° of ψ.

    .venv/bin/python bench/bench_any_direction.py [--n 24] [--seed 0] [--json] [--results FILE.jsonl]

Per-spec results are appended to ``--results`` as they come (a rerun with the same file skips
the specs already there).
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from pathlib import Path

from bench_any_ball import draw_specs, random_specs_parser, run_resumable

BOX = dict(kick_direction_deg=(-45.0, 45.0), ball_distance=(0.14, 0.30), ball_radius=(0.07, 0.12),
           ball_lateral=(-0.03, 0.03))


def run_one(right, values: dict) -> dict:
    from kickverify import ocp
    from kickverify.errors import KickverifyError
    from kickverify.sim.replay import replay
    from kickverify.spec import KickSpec
    from kickverify.task.scenario import kicks_outward

    spec = KickSpec(**values)
    robot = right.mirrored_kick() if kicks_outward(right, spec) else right  # as `solve --leg auto`
    row = dict(spec=values, foot=robot.kick.foot, load_before=os.getloadavg()[0])
    t0 = time.perf_counter()
    try:
        sol = ocp.solve(robot, spec, "foot-speed", plane="3d")
    except KickverifyError as exc:
        row.update(converged=False, error=str(exc), time_s=time.perf_counter() - t0)
        return row
    row.update(converged=True, time_s=time.perf_counter() - t0, knots=sol.stats.knots,
               refinements=sol.stats.refinements, refinement_failed=sol.stats.refinement_failed,
               starts=[dict(start=s["start"], figure=s["figure"], status=s["status"][:120]) for s in sol.starts],
               foot_speed=sol.impact_foot_speed, distance_plan=sol.distance)
    res = replay(robot, sol.trajectory, "fixed-trunk", spec=spec)
    row.update(replay_foot_speed=res.impact_foot_speed, launch_error_deg=res.launch_direction_error_deg,
               replay_distance=res.kick_distance_m, replay_valid=res.valid_kick)
    return row


def summarise(rows: list[dict]) -> dict:
    conv = [r for r in rows if r["converged"]]
    errors = [abs(r["launch_error_deg"]) for r in conv if r.get("launch_error_deg") is not None]
    return dict(
        specs=len(rows), converged=len(conv),
        failed=[dict(spec=r["spec"], error=r["error"]) for r in rows if not r["converged"]],
        time_s=dict(median=statistics.median(r["time_s"] for r in rows), max=max(r["time_s"] for r in rows)),
        refined=sum(1 for r in conv if r["refinements"]),
        refinement_failed=sum(1 for r in conv if r["refinement_failed"]),
        analytic_start_made=sum(1 for r in conv if any(s["start"] == "analytic" and s["figure"] is not None
                                                       for s in r["starts"])),
        launch_error_deg=dict(median=statistics.median(errors), max=max(errors)) if errors else None,
        launch_within_5_deg=sum(e <= 5.0 for e in errors),
    )


def main() -> None:
    args = random_specs_parser(24).parse_args()

    from kickverify.robot import load_robot

    right = load_robot("op2x")
    specs = draw_specs(args.n, args.seed, BOX)
    path = Path(args.results) if args.results else None

    def say(i, r):
        what = (f"launch {r['launch_error_deg']:+.2f} deg, {r['foot_speed']:.3f} m/s" if r["converged"]
                else r["error"][:100])
        print(f"[{i + 1}/{len(specs)}] psi {r['spec']['kick_direction_deg']:+6.1f} {'ok ' if r['converged'] else 'FAIL'} "
              f"{r['time_s']:5.1f} s {what}", file=sys.stderr, flush=True)

    rows = run_resumable(specs, lambda values: run_one(right, values), path, say)
    s = summarise(rows)
    if args.json:
        print(json.dumps(dict(benchmark="any_direction", seed=args.seed, **s, rows=rows), indent=2, default=str))
        return
    print(f"OP2X 3-D foot-speed OCP over {s['specs']} random directions and balls (seed {args.seed})")
    print(f"  solved           {s['converged']} / {s['specs']}; refined {s['refined']}, refinement failed "
          f"{s['refinement_failed']}; analytic start made {s['analytic_start_made']}")
    print(f"  time per spec    median {s['time_s']['median']:.1f} s, max {s['time_s']['max']:.1f} s (both starts)")
    if s["launch_error_deg"]:
        print(f"  replayed launch  |error| median {s['launch_error_deg']['median']:.2f} deg, max "
              f"{s['launch_error_deg']['max']:.2f} deg; within 5 deg: {s['launch_within_5_deg']} / {s['converged']}")
    for r in s["failed"]:
        print(f"  failed: {r['spec']}: {r['error']}")


if __name__ == "__main__":
    main()
