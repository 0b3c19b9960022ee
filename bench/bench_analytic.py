"""Benchmark of kickverify.analytic: speed only, never a test (DESIGN.md).

Run:  PYTHONPATH=. .venv/bin/python bench/bench_analytic.py

Prints the median wall time per call over repeats, with the target:
- one scalar PhasePlan.sample(t)                   target <= 10 us
- a full 1 kHz θ/ω/α trajectory via sample_array   target <= 1 ms

Hook for more benchmarks (e.g. the joint-trajectory IK of kickverify.analytic.joint): call
``bench_callable(label, fn, target_s)`` with a zero-argument callable from ``main`` below, or
append a ``(label, make_fn, target_s)`` entry to ``EXTRA_BENCHMARKS`` where ``make_fn(plan)``
returns that callable (set up outside the timed region).
"""

from __future__ import annotations

import statistics
import time
from typing import Callable

import numpy as np

from kickverify.analytic import plan_phases

#: The hand-value spec of tests/test_analytic_phases.py (an "on the way" kick) and its swing-up
#: variant (ω_k = 5 rad/s, τ_h = 30 N·m): the swing-up one has the most segments.
SPEC = dict(ball_radius=0.11, ball_distance=0.2, hip_height=0.6, omega_kick=5.0,
            torque_hip=30.0, inertia_leg=0.6)

#: (label, make_fn(plan) -> zero-argument callable, target in s or None). Extend me.
EXTRA_BENCHMARKS: list[tuple[str, Callable, float | None]] = []


def _make_joint_trajectory(plan):
    """Full analytic joint trajectory on the OP2X at 1 kHz: IK, exact rates, RNEA (target < 0.5 s).
    The plan argument is unused: generate() plans the OP2X's own default kick."""
    from kickverify.analytic import generate
    from kickverify.robot import load_robot
    from kickverify.spec import KickSpec

    robot = load_robot("op2x")
    robot.leg_model()
    return lambda: generate(robot, KickSpec())


EXTRA_BENCHMARKS.append(("analytic joint trajectory with IK, OP2X, 1 kHz", _make_joint_trajectory, 0.5))


def time_callable(fn: Callable[[], object], number: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean time of one call of ``fn`` over ``number`` calls, s."""
    fn()                                                     # warm up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)


def bench_callable(label: str, fn: Callable[[], object], target_s: float | None = None,
                   number: int | None = None, repeats: int = 15) -> float:
    """Time ``fn`` (zero arguments), print one line with the median and the target, return it."""
    if number is None:                                       # aim at ~20 ms per repeat
        once = time_callable(fn, 1, 3)
        number = max(1, min(100_000, int(0.02 / max(once, 1e-9))))
    median = time_callable(fn, number, repeats)
    verdict = ""
    if target_s is not None:
        verdict = f"  (target <= {_fmt(target_s)}: {'ok' if median <= target_s else 'MISSED'})"
    print(f"{label:<44s} {_fmt(median):>10s}{verdict}")
    return median


def _fmt(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:.2f} us"
    if seconds < 1.0:
        return f"{seconds * 1e3:.3f} ms"
    return f"{seconds:.3f} s"


def main() -> None:
    plan = plan_phases(**SPEC)
    print(f"plan: {plan.prepare_case}, {len(plan.segment_alpha)} segments, "
          f"t_k = {plan.t_kick:.4f} s, f_g = {plan.f_gait:.3f} Hz")

    t_mid = 0.5 * plan.t_kick
    bench_callable("PhasePlan.sample(t), one scalar", lambda: plan.sample(t_mid), 10e-6)

    grid = np.arange(0.0, plan.t_kick, 1e-3)                 # 1 kHz
    bench_callable(f"sample_array, 1 kHz trajectory ({grid.size} samples)",
                   lambda: plan.sample_array(grid), 1e-3)

    bench_callable("plan_phases(...), whole plan", lambda: plan_phases(**SPEC), None)

    # Joint-trajectory IK goes here (kickverify.analytic.joint), e.g.
    #   bench_callable("joint trajectory, 1 kHz", lambda: joint_trajectory(robot, plan, grid), ...)
    for label, make_fn, target_s in EXTRA_BENCHMARKS:
        bench_callable(label, make_fn(plan), target_s)


if __name__ == "__main__":
    main()
