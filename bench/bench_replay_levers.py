"""Benchmark: each MuJoCo and replay lever against a 0.25 ms elliptic reference (issue 10, item 4:
measure each lever before adopting it).

Reference: ``replay(..., timestep=0.25 ms, coarse_timestep=None)`` (impacts refined 4x as always,
elliptic cone). For each lever the analytic kick and the foot-speed optimum are replayed in both
modes; printed: impact foot speed, ball launch speed, kick distance, fall and largest tilt, each
figure's relative change from the reference, the worst over the four (kick, mode) pairs, the
worst change from the baseline (the replay before the levers: 1 ms, elliptic, no coarse steps),
the real-time factor (best of ``--repeat`` CPU times) and MuJoCo's own time per physics step of
the robot scene (its mjTIMER_STEP; the machine may be shared: the load average is printed). A lever is adopted only when every figure stays within 1 % of the reference
(or, where the baseline itself is farther, no farther than the baseline).

Levers: the physics step (0.5, 2 ms; 2 ms at 500 Hz control), coarse steps outside the impact
window (``coarse_timestep`` 2, 4, 5 ms), the ball alone at 0.5 ms (``ball_timestep``), the
pyramidal cone, solver iterations and tolerance, line-search iterations, the CG solver, the
parallelograms' equality solref, and contact pruning (contype/conaffinity: only ball-anything,
floor-feet and ball-floor pairs).

    .venv/bin/python bench/bench_replay_levers.py [--json] [--repeat N] [--only NAME,...]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

FIGURES = ("impact_foot_speed", "ball_launch_speed", "kick_distance_m", "max_trunk_tilt_deg")
MODES = ("fixed-trunk", "standing")
REFERENCE = dict(timestep=0.00025, coarse_timestep=None)
BASELINE = dict(coarse_timestep=None)


def _prune(scene, robot):
    """contype/conaffinity so that only pairs that can touch collide: the ball with everything,
    the floor with the ball and the feet; no robot self-collision."""
    import mujoco

    m = scene.model
    BALL, FLOOR, FOOT, BODY = 1, 2, 4, 8
    feet = scene.foot_geoms | scene.support_geoms
    for g in range(m.ngeom):
        if not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue
        if g == scene.ball_geom:
            m.geom_contype[g], m.geom_conaffinity[g] = BALL, FLOOR | FOOT | BODY
        elif g == scene.floor_geom:
            m.geom_contype[g], m.geom_conaffinity[g] = FLOOR, BALL | FOOT
        elif feet[g]:
            m.geom_contype[g], m.geom_conaffinity[g] = FOOT, BALL | FLOOR
        else:
            m.geom_contype[g], m.geom_conaffinity[g] = BODY, BALL
    del mujoco


def _option(**values):
    def mod(scene, robot):
        for k, v in values.items():
            setattr(scene.model.opt, k, v)
    return mod


def _eq_solref(timeconst):
    def mod(scene, robot):
        scene.model.eq_solref[:] = [timeconst, 1.0]
    return mod


LEVERS = {  # name: (replay keyword arguments, change of the compiled scene or None)
    "baseline 1 ms": (BASELINE, None),
    "step 0.5 ms": (dict(timestep=0.0005, coarse_timestep=None), None),
    "step 2 ms (500 Hz)": (dict(timestep=0.002, control_rate=500.0, coarse_timestep=None), None),
    "coarse 2 ms": (dict(coarse_timestep=0.002), None),
    "coarse 4 ms": (dict(coarse_timestep=0.004), None),
    "coarse 5 ms": (dict(coarse_timestep=0.005), None),
    "ball alone 0.5 ms": (dict(ball_timestep=0.0005), None),
    "pyramidal cone": (BASELINE, "pyramidal"),
    "iterations 20": (BASELINE, "iterations20"),
    "tolerance 1e-6": (BASELINE, "tolerance"),
    "ls_iterations 10": (BASELINE, "ls10"),
    "CG solver": (BASELINE, "cg"),
    "eq solref 4 ms": (BASELINE, "eq4"),
    "contact pruning": (BASELINE, "prune"),
}


def _mods():
    import mujoco

    return {"pyramidal": _option(cone=int(mujoco.mjtCone.mjCONE_PYRAMIDAL)), "iterations20": _option(iterations=20),
            "tolerance": _option(tolerance=1e-6), "ls10": _option(ls_iterations=10),
            "cg": _option(solver=int(mujoco.mjtSolver.mjSOL_CG)), "eq4": _eq_solref(0.004), "prune": _prune}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--json", action="store_true")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--only", default="", help="comma-separated lever names (default: all)")
    args = p.parse_args()

    from kickverify.analytic import generate
    from kickverify.ocp import solve
    from kickverify.robot import load_robot
    from kickverify.sim import replay as R
    from kickverify.spec import KickSpec

    robot = load_robot("op2x")
    spec = KickSpec()
    kicks = {"analytic": generate(robot, spec).trajectory,
             "foot-speed": solve(robot, spec, "foot-speed", starts=("analytic",)).trajectory}
    mods = _mods()
    build = R.build_scene
    import mujoco

    make_data = mujoco.MjData

    def run(tr, mode, kwargs, mod, repeat):
        def patched(robot_, mode_, ball, ball_pos, timestep=None):
            scene = build(robot_, mode_, ball, ball_pos, timestep)
            if mod is not None:
                mods[mod](scene, robot_)
            return scene

        datas = []

        def data(model):  # the replay's MjData, to read MuJoCo's own step timer
            d = make_data(model)
            datas.append(d)
            return d

        R.build_scene = patched
        R.clear_scene_cache()
        mujoco.MjData = data
        try:
            best, result, step_us = math.inf, None, math.inf
            for _ in range(repeat):
                datas.clear()
                c0 = time.process_time()
                result = R.replay(robot, tr, mode, spec=spec, **kwargs)
                best = min(best, time.process_time() - c0)
                robot_data = [d for d in datas if d.qpos.size > 7]
                t = robot_data[0].timer[int(mujoco.mjtTimer.mjTIMER_STEP)]
                step_us = min(step_us, t.duration / max(1, t.number) * 1e6)
        finally:
            R.build_scene = build
            mujoco.MjData = make_data
            R.clear_scene_cache()
        return result, best, step_us

    def figures(r):
        return {f: float(getattr(r, f)) for f in FIGURES} | {"fell": bool(r.fell)}

    def change(a, b):
        return {f: (a[f] / b[f] - 1.0 if b[f] else a[f] - b[f]) for f in FIGURES}

    ref, base = {}, {}
    for kick, tr in kicks.items():
        for mode in MODES:
            ref[kick, mode] = figures(run(tr, mode, REFERENCE, None, 1)[0])
    only = [s.strip() for s in args.only.split(",") if s.strip()]
    rows = []
    for name, (kwargs, mod) in LEVERS.items():
        if only and name not in only and name != "baseline 1 ms":
            continue
        for kick, tr in kicks.items():
            for mode in MODES:
                r, cpu, step_us = run(tr, mode, kwargs, mod, args.repeat)
                fig = figures(r)
                if name == "baseline 1 ms":
                    base[kick, mode] = fig
                vs_ref = change(fig, ref[kick, mode])
                vs_base = change(fig, base[kick, mode])
                worst = max(abs(v) for v in vs_ref.values()) if fig["fell"] == ref[kick, mode]["fell"] else math.inf
                rows.append(dict(lever=name, kick=kick, mode=mode, **fig, rtf_cpu=r.simulated_time / cpu,
                                 cpu_ms=cpu * 1e3, robot_step_us=step_us, **{f"vs_ref_{k}": v for k, v in vs_ref.items()},
                                 worst_vs_ref=worst, worst_vs_baseline=max(abs(v) for v in vs_base.values()),
                                 tracking_rms_rad=r.to_dict()["tracking_rms_rad"],
                                 saturation_fraction=r.max_saturation_fraction))
    load = os.getloadavg()
    if args.json:
        print(json.dumps(dict(reference=REFERENCE, load=list(load), rows=rows), indent=2))
        return
    print(f"{'lever':20s} {'kick':10s} {'mode':11s} {'foot m/s':>9s} {'launch':>7s} {'dist m':>7s} {'tilt':>6s} "
          f"{'worst vs ref':>12s} {'vs base':>8s} {'RTF(cpu)':>8s} {'us/step':>7s}")
    for r in rows:
        print(f"{r['lever']:20s} {r['kick']:10s} {r['mode']:11s} {r['impact_foot_speed']:9.4f} "
              f"{r['ball_launch_speed']:7.4f} {r['kick_distance_m']:7.3f} {r['max_trunk_tilt_deg']:6.2f} "
              f"{r['worst_vs_ref']:+12.2%} {r['worst_vs_baseline']:8.2%} {r['rtf_cpu']:8.1f} "
              f"{r['robot_step_us']:7.1f}{'  FELL' if r['fell'] else ''}")
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
