"""Benchmark: how far a closed-form swing law can get towards the 3-D optimum (issue 14's 90 % per
direction), measured on the optimum's own impact. Not a test: it measures, it asserts nothing.

Per direction ψ (``--directions``; the leg and striking edge as ``--leg auto``): the 3-D
fixed-trunk optimum of ``--objective`` (default ``distance``; ``ocp.solve(plane="3d", reuse=True)``,
so a second run solves nothing), its impact by the impact model (``task.impact.impact_figures``:
the ball's exit speed along d and its closed-form distance), and three swings from rest scored by
the same model:

``line``
    The improved design's law (``analytic.improved`` (S1)-(S5): one straight joint-space line, one
    speed ω_∞ and time constant T for every group) on the line through the optimum's impact pose
    along its least-squares fit over the optimum's forward swing, and along the optimum's impact
    velocity; the better of the two. (The README's "0.63 of the optimum's distance at +20°".)
``group, optimum's pose``
    The improved design's group law (``analytic.group`` (G1)-(G2)): each actuator group a on its
    own speed  ω_a(t) = W_a (1 − e^{−t/T_a})  from rest (t = 0) to the impact at t_s; the joints
    follow q(t) = q_k − A⁻¹ ∫_t^{t_s} ω, arriving here at the optimum's impact pose q_k. (W, T, t_s)
    maximise the objective subject to every group's envelope (less the design's
    ``ENVELOPE_MARGIN``, by Pinocchio's RNEA at ``--samples`` times of the swing) and the joint
    ranges. No floor, feet or ball rule: an upper figure of this law at this pose.
``group, design rules``
    The same law with the impact pose free too, and every rule the design's NLP keeps
    (``analytic.group._Law``: the edge touching the ball away from its ends, the aim, no slide, the
    floor, the feet rule, the ball, and a continue and braking inside the rules; ``--swing-rules-only``
    drops the last). Started from the
    optimum's pose and from the group solution above; SLSQP, a local optimum. The design itself
    starts from its line design instead and must also build a prepare and a return.

A group law is still closed form in t (three exponentials' worth of arithmetic per group): what it
gives up against the optimum is the wind-up (the optimum's swing does not start from rest) and the
back-driven groups (the optimum's hip yaw turns past its no-load speed at +20°, driven by the rest
of the leg). What a design would give up on top: the prepare, continue and return phases this
bench does not build, and the replay's difference from the impact model.

    .venv/bin/python bench/bench_law_ceiling.py [--directions 20,45] [--objective distance]
        [--samples 60] [--swing-rules-only] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np


def _impact(robot, spec, scenario, q, v):
    from kickverify.analytic.improved import _ImpactAt
    from kickverify.task.impact import impact_figures

    return impact_figures(robot, _ImpactAt(0.0), spec, q=q, v=v, scenario=scenario)


def line_ceiling(legx, robot, spec, scenario, tr) -> dict:
    """The design's line law (S1)-(S5) through the optimum's impact pose (module docstring)."""
    from kickverify.analytic import improved as imp

    leg = legx.leg
    idx = [tr.joint_names.index(n) for n in leg.joint_names]
    i = int(np.searchsorted(tr.t, tr.impact_time))
    Q, qk, vk = tr.q[:, idx], tr.q[i, idx], tr.v[i, idx]
    # the forward swing: from the last rest (the speed along the impact velocity changes sign) before the impact
    along = tr.v[:i + 1, idx] @ vk
    j0 = int(np.flatnonzero(along <= 0.0)[-1]) + 1 if np.any(along <= 0.0) else 0
    s = (Q[j0:i + 1] - qk) @ vk / float(vk @ vk)          # progress along the impact velocity
    A = np.vstack([s, np.ones_like(s)]).T
    e_fit = np.linalg.lstsq(A, Q[j0:i + 1], rcond=None)[0][0]
    best = None
    for name, e in (("fit", e_fit), ("impact velocity", vk)):
        e = e / np.linalg.norm(e)
        span = float((Q[j0] - qk) @ e)                    # < 0: the swing's start behind the impact
        poses = qk[None, :] + np.outer(np.linspace(span, 0.0, 60), e)
        terms = legx.terms(poses, e)
        w, T = imp.swing_constants(terms, legx.stall, legx.no_load)
        t_sw = imp.envelope_swing_time(-span, w, T)
        wk = w * (1.0 - math.exp(-t_sw / T))
        f = _impact(robot, spec, scenario, qk, e * wk)
        row = dict(line=name, omega_inf=w, time_constant=T, swing_time=t_sw, ball_speed=f.ball_exit_speed,
                   distance=f.distance)
        if best is None or row["distance"] > best["distance"]:
            best = row
    return best


def _at_pose_law(legx, spec, scenario, objective, pose):
    """``analytic.group``'s law with the impact pose held at ``pose`` and no rule but the envelope
    and the ranges: x = (W, ln T, t_s)."""
    from kickverify.analytic import group

    class AtPose(group._Law):
        def unpack(self, x):
            n = self.n
            return x[:n], np.exp(x[n:2 * n]), float(x[2 * n]), pose

        def bounds(self):
            return super().bounds()[:2 * self.n + 1]

        def inequalities(self, x):
            t, q, v, a, omega = self.swing(x)
            return np.concatenate([self.envelope_rows(q, v, a, omega), (q - self.lo).ravel(),
                                   (self.hi - q).ravel()]) - group.ROW_SLACK

        def equalities(self, x):
            return np.zeros(0)

    return AtPose(legx, scenario, spec, objective)


def group_solve(law, x0) -> dict:
    """``law.solve`` from ``x0``: the figures of the answer (None where it is not feasible)."""
    res = law.solve(x0)
    f, qk, v = law.kick(res.x)
    W, T, ts, _ = law.unpack(res.x)
    return dict(x=res.x, ok=law.feasible(res.x), iterations=int(res.nit), ball_speed=float(f.ball_exit_speed),
                distance=float(f.distance), swing_time=ts, W=W.tolist(), T=T.tolist(),
                impact_group_speeds=(law.A @ v).tolist(), message=str(res.message))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--directions", default="20,45")
    p.add_argument("--objective", default="distance", choices=("distance", "ball-speed"))
    p.add_argument("--samples", type=int, default=60, help="times of the swing the envelope is checked at")
    p.add_argument("--swing-rules-only", action="store_true",
                   help="group law, design rules: drop the rule that a continue and braking inside the rules follows the impact")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)

    from kickverify import ocp
    from kickverify.analytic import group
    from kickverify.analytic import improved as imp
    from kickverify.robot import load_robot
    from kickverify.spec import KickSpec
    from kickverify.task.impact import impact_figures
    from kickverify.task.scenario import Scenario, auto_kicking_robot

    base = load_robot("op2x")
    out = dict(load_before=list(os.getloadavg()), objective=args.objective, swing_rules_only=args.swing_rules_only,
               directions=[])
    lines = []
    for psi in (float(x) for x in args.directions.split(",") if x):
        spec = KickSpec(kick_direction_deg=psi)
        robot = auto_kicking_robot(base, spec)
        t0 = time.perf_counter()
        sol = ocp.solve(robot, spec, args.objective, plane="3d", reuse=True)
        t_ocp = time.perf_counter() - t0
        tr = sol.trajectory
        sc = Scenario.of(robot, spec)
        legx = imp._Leg(robot, lateral=spec.lateral)
        opt = impact_figures(robot, tr, spec, scenario=sc)
        row = dict(direction_deg=psi, leg=robot.kick.foot, ocp_s=t_ocp,
                   optimum=dict(ball_speed=float(opt.ball_exit_speed), distance=float(opt.distance)))
        t0 = time.perf_counter()
        row["line"] = line_ceiling(legx, robot, spec, sc, tr)
        idx = [tr.joint_names.index(n) for n in legx.leg.joint_names]
        i = int(np.searchsorted(tr.t, tr.impact_time))
        qk, vk = tr.q[i, idx], tr.v[i, idx]
        A = np.asarray(legx.leg.actuation, float)
        w_opt = np.clip(A @ vk, -0.95 * legx.no_load, 0.95 * legx.no_load)
        x0 = np.concatenate([0.6 * w_opt, np.log(np.full(len(w_opt), 0.08)), [0.3]])
        at_pose = _at_pose_law(legx, spec, sc, args.objective, qk)
        at_pose.samples = args.samples
        fixed = group_solve(at_pose, x0)
        row["group_optimum_pose"] = {k: v for k, v in fixed.items() if k != "x"}
        # --swing-rules-only: the swing's rules alone, no continue and braking line after the impact
        law = group._Law(legx, sc, spec, args.objective, after_impact=not args.swing_rules_only)
        law.samples = args.samples
        best = None
        for start in (np.concatenate([x0, qk]), np.concatenate([fixed["x"], qk])):
            res = group_solve(law, start)
            if res["ok"] and (best is None or res["distance"] > best["distance"]):
                best = res
        row["group_design_rules"] = None if best is None else {k: v for k, v in best.items() if k != "x"}
        row["laws_s"] = time.perf_counter() - t0
        for k in ("line", "group_optimum_pose", "group_design_rules"):
            if row[k] is not None:
                row[k]["ratio_ball_speed"] = row[k]["ball_speed"] / row["optimum"]["ball_speed"]
                row[k]["ratio_distance"] = row[k]["distance"] / row["optimum"]["distance"]
        out["directions"].append(row)
        lines.append(f"{psi:+6.1f} deg ({robot.kick.foot}): optimum ({args.objective}) ball {opt.ball_exit_speed:.3f} m/s, "
                     f"{opt.distance:.3f} m (impact model; OCP {t_ocp:.1f} s)")
        for k, label in (("line", "line law (S1), optimum's line"), ("group_optimum_pose", "group law, optimum's pose"),
                         ("group_design_rules", "group law, design rules")):
            r = row[k]
            lines.append(f"    {label:32s} " + ("no feasible solution" if r is None else
                         f"ball {r['ball_speed']:.3f} m/s ({r['ratio_ball_speed']:.3f}), "
                         f"distance {r['distance']:.3f} m ({r['ratio_distance']:.3f})"))
        lines.append(f"    ({row['laws_s']:.0f} s)")
    out["load_after"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
