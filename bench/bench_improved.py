"""Cost of the improved analytic kick (kickverify.analytic.improved).

    .venv/bin/python bench/bench_improved.py

Prints, best of several repeats (wall time on this machine; the tests never assert on it):
- one sample of the swing law (S1), scalar, and one sample of the whole plan (θ, θ̇, θ̈, k, k̇, k̈);
- the full 1 kHz swing-angle plan: the plan from its constants (build_plan: closed form, Lambert W)
  and its samples at 1 kHz (sample_array), together;
- for scale, the whole design on the OP2X (search over swing lines with the robot's dynamics and
  the impact model, inverse dynamics at 1 kHz, the envelope check): kickverify analytic --design improved.
Targets of the issue: one sample <= 10 us, the 1 kHz plan <= 1 ms.
"""

from __future__ import annotations

import time
import timeit

import numpy as np

from kickverify.analytic.improved import build_plan, envelope_swing, generate


def best_of(fn, number, repeat=7):
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main():
    robot = None
    try:
        from kickverify.robot import load_robot

        robot = load_robot("op2x")
    except Exception as exc:  # pragma: no cover - the micro-benchmarks run without a robot
        print(f"(no robot: {exc})")
    if robot is not None:
        t0 = time.perf_counter()
        kick = generate(robot)
        t_design = time.perf_counter() - t0
        p = kick.plan
        constants = dict(theta_kick=p.theta_kick, knee_offset=p.knee_offset, knee_rate=p.knee_rate,
                         omega_inf=p.omega_inf, time_constant=p.time_constant, theta_pre=p.theta_pre,
                         theta_ext=p.theta_ext, alpha_continue=p.alpha_continue, alpha_brake=p.alpha_brake,
                         prepare_alphas=p.prepare_alphas, return_alphas=p.return_alphas,
                         prepare_via_line=p.prepare_via_line, return_via_line=p.return_via_line)
    else:
        constants = dict(theta_kick=0.3, knee_offset=0.25, knee_rate=0.15, omega_inf=3.42, time_constant=0.0335,
                         theta_pre=-0.11, theta_ext=0.1, alpha_continue=0.13, alpha_brake=125.0,
                         prepare_alphas=(66.8,), return_alphas=(53.6,))
    plan = build_plan(**constants)
    w, T = plan.omega_inf, plan.time_constant
    t_mid = plan.t_impact - 0.5 * plan.t_swing

    law = best_of(lambda: envelope_swing(0.05, w, T), 100000)
    sample = best_of(lambda: plan.sample(t_mid), 100000)

    def full_plan():
        pl = build_plan(**constants)
        n = int(pl.t_kick * 1000.0) + 1
        pl.sample_array(np.arange(n) / 1000.0)

    full = best_of(full_plan, 200)
    print("improved analytic kick: cost (best of 7 repeats)")
    print(f"  one sample of the swing law (S1), scalar       {law * 1e6:8.3f} us   (target <= 10 us)")
    print(f"  one sample of the plan (theta, knee, rates)    {sample * 1e6:8.3f} us   (target <= 10 us)")
    print(f"  full 1 kHz swing-angle plan: build + {int(plan.t_kick * 1000) + 1} samples "
          f"{full * 1e3:8.3f} ms   (target <= 1 ms)")
    if robot is not None:
        print(f"  whole design on the OP2X (search over {kick.lines_evaluated} lines, RNEA at 1 kHz, envelope "
              f"check): {t_design:.3f} s (first call, includes Pinocchio set-up)")


if __name__ == "__main__":
    main()
