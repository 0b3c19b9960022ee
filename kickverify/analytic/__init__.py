"""The paper's kick (Ficht & Behnke 2024, §II): phase timing, swing angle, foot offsets; and the
improved design beyond it (:mod:`kickverify.analytic.improved`, ``generate_improved``).

:mod:`kickverify.analytic.phases` is pure math (no robot): the four-phase plan and the
piecewise-constant-acceleration swing-angle trajectory θ_l(t).
"""

from kickverify.analytic.phases import (
    DEFAULT_THETA_EXT,
    ON_THE_WAY_OPTIONS,
    PHASE_LABELS,
    PhasePlan,
    knee_modifier,
    plan_phases,
    theta_kick_contact,
    theta_kick_paper,
)

__all__ = [
    "DEFAULT_THETA_EXT",
    "ON_THE_WAY_OPTIONS",
    "PHASE_LABELS",
    "PhasePlan",
    "knee_modifier",
    "plan_phases",
    "theta_kick_contact",
    "theta_kick_paper",
]

from kickverify.analytic.joint import AnalyticKick, generate  # noqa: E402

__all__ += ["AnalyticKick", "generate"]

from kickverify.analytic.improved import ImprovedKick  # noqa: E402
from kickverify.analytic.improved import generate as generate_improved  # noqa: E402

__all__ += ["ImprovedKick", "generate_improved"]
