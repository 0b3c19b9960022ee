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
    A law per actuator group a: its speed  ω_a(t) = W_a (1 − e^{−t/T_a})  from rest (t = 0) to the
    impact at t_s, each group with its own W_a and T_a; the joints follow q(t) = q_k − A⁻¹ ∫_t^{t_s} ω,
    arriving at the optimum's impact pose q_k. (W, T, t_s) maximise the objective subject to every
    group's envelope (``task.actuator``, less the design's ``ENVELOPE_MARGIN``), checked by
    Pinocchio's RNEA at ``--samples`` times of the swing, and the joint ranges. No floor, feet or
    ball rule: an upper figure of this law at this pose.
``group, design rules``
    The same law with the impact pose free too, and every rule the improved design keeps (§5): the
    edge touches the ball (gap 0) between ``EDGE_MARGIN`` of its ends, the contact normal along d
    (n·d⊥ = 0: the impact model's launch along the aim), no slide of the edge point across the ball
    (v·d⊥ = 0), the foot's box ``SOLE_CLEARANCE`` above the floor and ``FEET_MARGIN`` on its side of
    the plane between the feet along the swing, and off the ball until 10 ms before the impact;
    joint ranges less ``TURN_RANGE_MARGIN``. Started from the optimum's pose and from the group
    solution above; SLSQP, a local optimum.

A group law is still closed form in t (three exponentials' worth of arithmetic per group): what it
gives up against the optimum is the wind-up (the optimum's swing does not start from rest) and the
back-driven groups (the optimum's hip yaw turns past its no-load speed at +20°, driven by the rest
of the leg). What a design would give up on top: the prepare, continue and return phases this
bench does not build, and the replay's difference from the impact model.

    .venv/bin/python bench/bench_law_ceiling.py [--directions 20,45] [--objective distance]
        [--samples 60] [--json]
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


class GroupLaw:
    """ω_a(t) = W_a (1 − e^{−t/T_a}) per actuator group, from rest to the impact pose at t_s."""

    def __init__(self, legx, robot, spec, scenario, samples: int):
        import pinocchio as pin

        from kickverify.analytic import improved as imp

        self.pin, self.imp = pin, imp
        self.legx, self.robot, self.spec, self.sc = legx, robot, spec, scenario
        leg = legx.leg
        self.n = leg.nq
        self.A = leg.actuation
        self.Ainv = np.linalg.inv(self.A)
        self.to_act = legx.to_act @ legx.C.T
        self.samples = samples
        self.lo = leg.lower + imp.TURN_RANGE_MARGIN
        self.hi = leg.upper - imp.TURN_RANGE_MARGIN

    def unpack(self, x, pose):
        n = self.n
        return x[:n], np.exp(x[n:2 * n]), float(x[2 * n]), (x[2 * n + 1:3 * n + 1] if pose is None else pose)

    def path(self, W, T, ts, qk):
        t = np.linspace(0.0, ts, self.samples)
        E = np.exp(-t[:, None] / T[None, :])
        omega = W * (1.0 - E)
        alpha = W / T * E
        behind = W * ((ts - t)[:, None] - T * (E - np.exp(-ts / T)))   # ∫_t^{t_s} ω
        return t, qk - behind @ self.Ainv.T, omega @ self.Ainv.T, alpha @ self.Ainv.T, omega

    def impact(self, x, pose):
        W, T, ts, qk = self.unpack(x, pose)
        v = self.Ainv @ (W * (1.0 - np.exp(-ts / T)))
        return _impact(self.robot, self.spec, self.sc, qk, v), qk, v

    def inequalities(self, x, pose, rules: bool):
        legx, pin, C = self.legx, self.pin, self.legx.C
        W, T, ts, qk = self.unpack(x, pose)
        t, q, qd, qdd, omega = self.path(W, T, ts, qk)
        tau = np.array([self.to_act @ pin.rnea(legx.model, legx.data, C @ q[k], C @ qd[k], C @ qdd[k])
                        for k in range(len(t))])
        stall, slope = legx.stall, legx.stall / legx.no_load
        eps = self.imp.ENVELOPE_MARGIN * stall
        upper = np.minimum(stall, stall - slope * omega) - eps
        lower = np.maximum(-stall, -stall - slope * omega) + eps
        parts = [((upper - tau) / stall).ravel(), ((tau - lower) / stall).ravel(),
                 (q - self.lo).ravel(), (self.hi - q).ravel()]
        if rules:
            from kickverify.task.scenario import FEET_MARGIN

            P, R = zip(*(legx.sole_pose(qq) for qq in q))
            floor, feet, ball = legx.clearances_along(np.array(P), np.array(R), self.sc)
            early = t < ts - 0.01
            f, _, _ = self.impact(x, pose)
            p_toe, e_y = self.imp._toe(legx, qk)
            edge = abs(float((self.sc.ball_centre - p_toe) @ e_y))
            parts += [10.0 * (floor - self.imp.SOLE_CLEARANCE), 10.0 * (feet - FEET_MARGIN), 10.0 * np.where(early, ball, 1.0),
                      [10.0 * (self.sc.half_width - self.imp.EDGE_MARGIN - edge)]]
        return np.concatenate(parts)

    def equalities(self, x, pose):
        f, qk, v = self.impact(x, pose)
        return np.array([10.0 * f.gap, float(f.normal @ self.sc.lateral_direction),
                         float(f.foot_velocity @ self.sc.lateral_direction) / 3.0])

    def solve(self, x0, pose, rules: bool, objective: str):
        from scipy.optimize import minimize

        legx = self.legx
        key = "distance" if objective == "distance" else "ball_exit_speed"
        bounds = ([(-w, w) for w in legx.no_load] + [(math.log(0.005), math.log(1.0))] * self.n + [(0.05, 0.8)]
                  + ([] if pose is not None else list(zip(self.lo, self.hi))))
        cons = [dict(type="ineq", fun=lambda x: self.inequalities(x, pose, rules))]
        if pose is None:
            cons.append(dict(type="eq", fun=lambda x: self.equalities(x, pose)))
        res = minimize(lambda x: -float(getattr(self.impact(x, pose)[0], key)), x0, method="SLSQP",
                       bounds=bounds, constraints=cons, options=dict(maxiter=400, ftol=1e-8))
        viol = max(0.0, -float(self.inequalities(res.x, pose, rules).min()))
        if pose is None:
            viol = max(viol, float(np.abs(self.equalities(res.x, pose)).max()))
        f, qk, v = self.impact(res.x, pose)
        W, T, ts, _ = self.unpack(res.x, pose)
        return dict(x=res.x, ok=bool(viol < 1e-6), violation=viol, iterations=int(res.nit),
                    ball_speed=float(f.ball_exit_speed), distance=float(f.distance), swing_time=ts,
                    W=W.tolist(), T=T.tolist(), impact_group_speeds=(self.A @ v).tolist(), message=str(res.message))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--directions", default="20,45")
    p.add_argument("--objective", default="distance", choices=("distance", "ball-speed"))
    p.add_argument("--samples", type=int, default=60, help="times of the swing the envelope is checked at")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)

    from kickverify import ocp
    from kickverify.analytic import improved as imp
    from kickverify.robot import load_robot
    from kickverify.spec import KickSpec
    from kickverify.task.impact import impact_figures
    from kickverify.task.scenario import Scenario, auto_kicking_robot

    base = load_robot("op2x")
    out = dict(load_before=list(os.getloadavg()), objective=args.objective, directions=[])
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
        law = GroupLaw(legx, robot, spec, sc, args.samples)
        idx = [tr.joint_names.index(n) for n in legx.leg.joint_names]
        i = int(np.searchsorted(tr.t, tr.impact_time))
        qk, vk = tr.q[i, idx], tr.v[i, idx]
        w_opt = np.clip(law.A @ vk, -0.95 * legx.no_load, 0.95 * legx.no_load)
        x0 = np.concatenate([0.6 * w_opt, np.log(np.full(law.n, 0.08)), [0.3]])
        fixed = law.solve(x0, qk, rules=False, objective=args.objective)
        row["group_optimum_pose"] = {k: v for k, v in fixed.items() if k != "x"}
        best = None
        for start in (np.concatenate([x0, qk]), np.concatenate([fixed["x"], qk])):
            res = law.solve(start, None, rules=True, objective=args.objective)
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
