"""The impact model as the judges use it: :mod:`kickverify.task.impact` (it lives in the task
layer because the improved analytic design places its impact with it too)."""

from kickverify.task.impact import ImpactFigures, ball_centre, impact_figures, launch_distance_along, skew, state_at

__all__ = ["ImpactFigures", "ball_centre", "impact_figures", "launch_distance_along", "skew", "state_at"]
