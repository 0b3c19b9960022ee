"""Is the optimum an upper bound? Replayed kicks against the optimum of each figure.

For every objective the OCP maximises a figure that the MuJoCo replay also measures:

==============  =========================================  ==========================================
objective       planned figure (OcpSolution)               replayed figure (ReplayResult)
==============  =========================================  ==========================================
``foot-speed``  contact point's speed along d at impact    contact site's speed along d at the first
                                                           foot-ball contact
``ball-speed``  impact model's exit velocity along d       launch velocity along d (3-D launch speed
                                                           × cos elevation × cos azimuth)
``distance``    closed form of flight, bounces, slide and  distance from the ball's start to rest,
                roll from the impact model's launch,       along d
                along d
==============  =========================================  ==========================================

``margins`` says by how much the best of a set of replayed kicks beats the optimum, both against
the optimum's planned figure and against the optimum's own replay. The second is the one that
compares like with like (both sides through the same simulator); the first adds the modelling
difference of the plan (the impact model ignores the actuators' push during the 10 ms contact
and the foot-ball friction), which :func:`plan_to_replay` quantifies for the optimum itself.
"""

from __future__ import annotations

import math

OBJECTIVES = ("foot-speed", "ball-speed", "distance")


def replayed_figures(result) -> dict:
    """The three figures of a :class:`~kickverify.sim.replay.ReplayResult` (nan where the foot
    missed the ball), each along the kick direction d = (cos ψ, sin ψ) of the replay
    (``kick_direction_deg`` ψ; straight ahead d = +x)."""
    psi = math.radians(float(getattr(result, "kick_direction_deg", 0.0)))
    if not math.isfinite(result.ball_launch_speed):
        ball = math.nan
    else:
        ball = (result.ball_launch_speed * math.cos(math.radians(result.ball_launch_elevation_deg))
                * math.cos(math.radians(result.ball_launch_direction_deg) - psi))
    rest = result.ball_rest_position - result.ball_start
    distance = float(rest[0] * math.cos(psi) + rest[1] * math.sin(psi)) if math.isfinite(ball) else math.nan
    return {"foot-speed": float(result.impact_foot_speed), "ball-speed": float(ball), "distance": distance}


def planned_figure(solution, objective) -> float:
    """The figure the optimum of ``objective`` planned (ocp.figure_of)."""
    from kickverify.ocp import figure_of

    return figure_of(solution, objective)


def plan_to_replay(solution, replay_result, objective) -> float:
    """Replayed over planned figure of an optimum, minus 1 (the plan's modelling error)."""
    return replayed_figures(replay_result)[objective] / planned_figure(solution, objective) - 1.0


def margins(optima: dict, optima_replays: dict, kick_replays: list) -> dict:
    """Per objective: the best replayed kick and its margin over the optimum.

    ``optima``: objective -> OcpSolution; ``optima_replays``: objective -> ReplayResult of that
    optimum; ``kick_replays``: list of (label, ReplayResult). A margin > 0 means a kick beat the
    optimum by that fraction."""
    out = {}
    for objective, sol in optima.items():
        figures = [(label, replayed_figures(r)[objective]) for label, r in kick_replays]
        figures = [(label, f) for label, f in figures if math.isfinite(f)]
        if not figures:
            out[objective] = dict(best=None, kicks=0)
            continue
        label, best = max(figures, key=lambda x: x[1])
        planned = planned_figure(sol, objective)
        replayed = replayed_figures(optima_replays[objective])[objective] if objective in optima_replays else math.nan
        out[objective] = dict(
            kicks=len(figures), best_kick=label, best=best,
            optimum_planned=planned, optimum_replayed=replayed,
            margin_over_plan=best / planned - 1.0,
            margin_over_replayed_optimum=best / replayed - 1.0 if math.isfinite(replayed) else None,
            plan_to_replay=replayed / planned - 1.0 if math.isfinite(replayed) else None,
        )
    return out
