"""Benchmark: the kick OCP for any ball position (issue "A trustworthy optimum", item 4).

100 random specs from the box ball_distance 0.14–0.35 m, ball_radius 0.07–0.12 m, ball_lateral
±0.05 m, ball_mass 0.3–0.6 kg, restitution 0.6–0.9, θ_ext 0.05–0.2 rad (numpy default_rng(seed)).
For each: the OP2X ``foot-speed`` OCP as ``kickverify solve`` runs it (every start: analytic kick
when it builds, rest), its wall time per start and in all, whether it converged (or the one-line
reason it is infeasible), and whether the analytic kick builds and, if not, whether the eq-(10)
circle itself leaves the leg's reach (``analytic.joint.circle_within_reach``).
Targets: ≥ 99 of 100 converge, each start in under 5 s; the analytic kick builds wherever the
circle stays in reach.

    .venv/bin/python bench/bench_any_ball.py [--n 100] [--seed 0] [--json] [--results FILE.jsonl]

Per-spec results are appended to ``--results`` as they come (a rerun with the same file skips the
specs already there), so an interrupted run loses nothing.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

BOX = dict(ball_distance=(0.14, 0.35), ball_radius=(0.07, 0.12), ball_lateral=(-0.05, 0.05),
           ball_mass=(0.3, 0.6), restitution=(0.6, 0.9), theta_ext=(0.05, 0.2))


def draw_specs(n: int, seed: int, box: dict | None = None) -> list[dict]:
    """``n`` spec values drawn uniformly from ``box`` (default BOX), field by field in its order."""
    import numpy as np

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append({k: float(rng.uniform(*lim)) for k, lim in (box or BOX).items()})
    return out


def run_resumable(items: list[dict], run, path: Path | None, say) -> list[dict]:
    """``run(values)`` for every item, the rows appended to the JSON-lines file ``path`` as they
    come; an item whose ``spec`` the file already holds is not run again (an interrupted run
    loses nothing). ``say(i, row)`` reports each new row."""
    done = {}
    if path and path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done[json.dumps(r["spec"], sort_keys=True)] = r
    rows = []
    for i, values in enumerate(items):
        key = json.dumps(values, sort_keys=True)
        if key in done:
            rows.append(done[key])
            continue
        r = run(values)
        rows.append(r)
        if path:
            with path.open("a") as f:
                f.write(json.dumps(r) + "\n")
        say(i, r)
    return rows


def run_one(robot, values: dict) -> dict:
    from kickverify.analytic import generate
    from kickverify.analytic import joint as analytic_joint
    from kickverify.errors import KickverifyError
    from kickverify.ocp import solve
    from kickverify.spec import KickSpec

    spec = KickSpec(**values)
    row = dict(spec=values)
    t0 = time.perf_counter()
    try:
        sol = solve(robot, spec, "foot-speed")
        row.update(converged=True, foot_speed=sol.impact_foot_speed, ball_speed=sol.ball_exit_speed,
                   starts=sol.starts, knots=sol.stats.knots)
    except KickverifyError as exc:
        row.update(converged=False, error=str(exc))
    row["time_s"] = time.perf_counter() - t0
    try:
        generate(robot, spec)
        row["analytic"] = "builds"
    except KickverifyError as exc:
        row["analytic"] = str(exc)
    reach = getattr(analytic_joint, "circle_within_reach", None)
    if reach is not None:
        ok, why = reach(robot, spec)
        row["circle_in_reach"] = bool(ok)
        row["circle_reason"] = why
    return row


def summarise(rows: list[dict]) -> dict:
    conv = [r for r in rows if r["converged"]]
    start_times = [s["solve_time_s"] for r in conv for s in r["starts"] if s["figure"] is not None]
    in_reach = [r for r in rows if r.get("circle_in_reach")]
    return dict(
        specs=len(rows), converged=len(conv),
        infeasible=[dict(spec=r["spec"], error=r["error"]) for r in rows if not r["converged"]],
        time_per_spec_s=dict(median=statistics.median(r["time_s"] for r in rows), max=max(r["time_s"] for r in rows)),
        time_per_start_s=dict(median=statistics.median(start_times), max=max(start_times)) if start_times else None,
        starts_over_5_s=sum(t > 5.0 for t in start_times),
        starts_agreeing=sum(all(s["agreed"] for s in r["starts"] if s["figure"] is not None) for r in conv),
        analytic_builds=sum(r["analytic"] == "builds" for r in rows),
        circle_in_reach=len(in_reach),
        analytic_fails_in_reach=[dict(spec=r["spec"], error=r["analytic"]) for r in in_reach if r["analytic"] != "builds"],
    )


def random_specs_parser(n: int) -> argparse.ArgumentParser:
    """The options of a benchmark over random specs: --n, --seed, --json, --results (resumable)."""
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=n)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    p.add_argument("--results", default=None, help="JSON-lines file of per-spec results (resumable)")
    return p


def main() -> None:
    args = random_specs_parser(100).parse_args()

    from kickverify.robot import load_robot

    robot = load_robot("op2x")
    specs = draw_specs(args.n, args.seed)
    path = Path(args.results) if args.results else None

    def say(i, r):
        print(f"[{i + 1}/{len(specs)}] {'ok ' if r['converged'] else 'INF'} {r['time_s']:5.1f} s "
              f"analytic {'builds' if r['analytic'] == 'builds' else 'no'}", file=sys.stderr, flush=True)

    rows = run_resumable(specs, lambda values: run_one(robot, values), path, say)
    s = summarise(rows)
    if args.json:
        print(json.dumps(s, indent=2))
        return
    print(f"OP2X foot-speed OCP over {s['specs']} random specs (seed {args.seed})")
    print(f"  converged        {s['converged']} / {s['specs']}  (target >= 99)")
    print(f"  time per start   median {s['time_per_start_s']['median']:.2f} s, max {s['time_per_start_s']['max']:.2f} s; "
          f"{s['starts_over_5_s']} starts over 5 s")
    print(f"  time per spec    median {s['time_per_spec_s']['median']:.2f} s, max {s['time_per_spec_s']['max']:.2f} s (all starts)")
    print(f"  starts agreeing  {s['starts_agreeing']} of {s['converged']} specs: every start within 0.5 % of the best")
    print(f"  analytic builds  {s['analytic_builds']} / {s['specs']}; circle in reach {s['circle_in_reach']}; "
          f"fails although in reach: {len(s['analytic_fails_in_reach'])}")
    for r in s["infeasible"]:
        print(f"  infeasible: {r['spec']}: {r['error']}")


if __name__ == "__main__":
    main()
