"""Walking benchmarks: real-time factor of walking and of the in-walk kicks, and the waveform
baseline's tuning search.

    .venv/bin/python bench/bench_walk.py                 # RTF: walking on the spot, in-walk kicks
    .venv/bin/python bench/bench_walk.py --json          # the same as one JSON object
    .venv/bin/python bench/bench_walk.py --tune-waveform # the waveform kick's parameter search

RTF = simulated time / wall time of ``sim.walking.walk`` (MuJoCo stepping, the controller, the
ball's roll-out); planning (``gait.plan_walk``: preview control and IK at 200 Hz) is timed apart.
The tuning search tries a grid of waveform amplitudes and windows on the OP2X with the default
spec, one trial each without placement error, and reports the one with the largest distance
whose robot did not fall (the defaults of gait.waveform.WaveformParams).
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
import time

from kickverify.errors import KickverifyError
from kickverify.gait.plan import GaitParams, plan_walk
from kickverify.gait.waveform import WaveformParams
from kickverify.robot import load_robot
from kickverify.sim.walking import walk
from kickverify.spec import KickSpec
from kickverify.study.walkkick import walk_kick


def rtf(runs: int) -> dict:
    """Walking on the spot for 60 s and forward at 0.1 m/s for 20 s (falls, tilt, speed reached),
    the real-time factors, and the in-walk kicks' real-time factors."""
    robot = load_robot("op2x")
    out = {}
    gait = GaitParams()
    for label, n_steps, speed in (("spot_60s", 144, 0.0), ("forward_20s", 48, 0.1)):
        t0 = time.perf_counter()
        plan = plan_walk(robot, gait, n_steps=n_steps, forward_speed=speed)
        out[f"plan_{label}_s"] = time.perf_counter() - t0
        vals = []
        for _ in range(runs if label == "spot_60s" else 1):
            res = walk(robot, plan)
            vals.append(res.real_time_factor)
        walking_s = plan.steps[-1].t_end - plan.steps[0].t_start
        out[f"walk_{label}_fell"] = res.fell
        out[f"walk_{label}_max_tilt_deg"] = res.max_trunk_tilt_deg
        out[f"walk_{label}_speed_m_s"] = float((res.com[-1, 0] - res.com[0, 0]) / walking_s)
        out[f"rtf_walking_{label}"] = statistics.median(vals)
    for kick in ("analytic", "waveform"):
        res = walk_kick(robot, KickSpec(), kick, trials=runs)
        r = [t["real_time_factor"] for t in res["trials"]]
        out[f"rtf_walk_kick_{kick}"] = statistics.median(r)
        out[f"plan_walk_kick_{kick}_s"] = res["setup"]["plan_s"]
    return out


def tune() -> dict:
    robot = load_robot("op2x")
    spec = KickSpec()
    grid = dict(back=(0.04, 0.08, 0.12, 0.16), forward=(0.20, 0.24), forward_start=(0.1, 0.2, 0.3), lift=(0.02, 0.04))
    rows = []
    for values in itertools.product(*grid.values()):
        kw = dict(zip(grid, values))
        kw["back_end"] = min(0.6, kw["forward_start"] + 0.15)
        try:
            wp = WaveformParams(**kw)
            res = walk_kick(robot, spec, "waveform", trials=1, placement_error=0.0, waveform=wp)
        except KickverifyError as exc:
            rows.append(dict(params=kw, error=str(exc)))
            continue
        tr = res["trials"][0]
        rows.append(dict(params=kw, distance_m=tr["kick_distance_m"], fell=tr["fell"],
                         launch_speed=tr["ball_launch_speed"], tilt_deg=tr["max_trunk_tilt_deg"]))
        print(json.dumps(rows[-1]), file=sys.stderr)
    ok = [r for r in rows if "error" not in r and not r["fell"] and r["distance_m"] is not None]
    best = max(ok, key=lambda r: r["distance_m"]) if ok else None
    return dict(grid={k: list(v) for k, v in grid.items()}, tried=len(rows), feasible=len(ok), best=best, rows=rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--tune-waveform", action="store_true")
    a = ap.parse_args(argv)
    out = tune() if a.tune_waveform else rtf(a.runs)
    if a.json or a.tune_waveform:
        print(json.dumps(out if a.json else {k: v for k, v in out.items() if k != "rows"}, indent=None if a.json else 1))
    else:
        for k, v in out.items():
            print(f"{k:32s} {v:.3f}" if isinstance(v, float) else f"{k:32s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
