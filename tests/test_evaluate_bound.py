"""The optimum is an upper bound: a handful of analytic designs (different ω_k, τ_h, θ_ext, knee
flexion), replayed with the trunk fixed, beat no optimum of the same figure by more than 1 %.
(bench/bench_upper_bound.py does the same over 50 random designs.)"""

import math

import pytest

from kickverify.analytic import generate
from kickverify.evaluate.bound import OBJECTIVES, margins, replayed_figures
from kickverify.ocp import solve
from kickverify.sim.replay import replay
from kickverify.spec import KickSpec

DESIGNS = [dict(),                                                      # the paper's defaults
           dict(omega_kick=3.6, torque_hip=30.0, theta_ext=0.1),        # fast and strong (clipped)
           dict(omega_kick=2.4, torque_hip=12.0, theta_ext=0.2),        # slow
           dict(omega_kick=3.0, torque_hip=20.0, knee_flex=0.3),        # knee flexion modifier
           dict(omega_kick=3.4, torque_hip=45.0, theta_ext=0.05)]


@pytest.fixture(scope="module")
def bound(op2x):
    spec = KickSpec()
    optima = {o: solve(op2x, spec, o, knots=100) for o in OBJECTIVES}
    optima_replays = {o: replay(op2x, s.trajectory, "fixed-trunk", spec=spec) for o, s in optima.items()}
    kicks = []
    for values in DESIGNS:
        tr = generate(op2x, spec.with_overrides(**values)).trajectory
        kicks.append((str(values), replay(op2x, tr, "fixed-trunk", spec=spec)))
    return margins(optima, optima_replays, kicks), kicks


def test_no_design_beats_an_optimum(bound):
    m, kicks = bound
    assert all(math.isfinite(replayed_figures(r)["distance"]) for _, r in kicks)  # every design met the ball
    for objective, row in m.items():
        assert row["kicks"] == len(DESIGNS)
        assert row["margin_over_replayed_optimum"] <= 0.01, (objective, row)
        assert row["margin_over_plan"] <= 0.01, (objective, row)


def test_optima_replay_as_planned(bound):
    """The optimum's plan and its replay agree (foot speed within 1 %; ball speed and distance
    within the impact model's known gap: the actuators push during the contact)."""
    m, _ = bound
    assert abs(m["foot-speed"]["plan_to_replay"]) < 0.01
    assert -0.01 < m["ball-speed"]["plan_to_replay"] < 0.03
    assert -0.01 < m["distance"]["plan_to_replay"] < 0.06


def test_replayed_figures_by_hand():
    """Ball speed along the kick = launch speed x cos(elevation) x cos(azimuth)."""
    import numpy as np

    class R:
        impact_foot_speed = 1.5
        ball_launch_speed = 2.0
        ball_launch_elevation_deg = 60.0
        ball_launch_direction_deg = 0.0
        ball_start = np.array([0.5, 0.0, 0.11])
        ball_rest_position = np.array([3.0, 0.4, 0.11])

    f = replayed_figures(R())
    assert f["ball-speed"] == pytest.approx(1.0) and f["distance"] == pytest.approx(2.5) and f["foot-speed"] == 1.5


def test_replayed_figures_along_an_aimed_kick_by_hand():
    """A kick aimed at psi = 30 deg: the figures along d = (cos 30, sin 30), not along +x."""
    import numpy as np

    class R:
        impact_foot_speed = 2.0
        kick_direction_deg = 30.0
        ball_launch_speed = 4.0
        ball_launch_elevation_deg = 0.0
        ball_launch_direction_deg = 90.0  # 60 deg off the aim: cos 60 = 0.5 of it along d
        ball_start = np.array([0.5, 0.1, 0.11])
        ball_rest_position = np.array([0.5 + 3.0, 0.1 + 4.0, 0.11])  # 3 cos 30 + 4 sin 30 along d

    f = replayed_figures(R())
    assert f["ball-speed"] == pytest.approx(2.0)
    assert f["distance"] == pytest.approx(3.0 * math.sqrt(3.0) / 2.0 + 2.0)


def test_impact_model_matches_a_passive_contact_in_mujoco(op2x):
    """The plan's impact model treats the leg as a passive inertia while the ball is on the foot.
    Replayed with the kicking leg's actuators off during the contact, MuJoCo agrees with it: ball
    speed along the kick within 1 %, distance (the closed form of flight and roll) within 2 %. The
    whole plan-to-replay gap of an optimum is the actuators' push during those 10 ms."""
    from kickverify.evaluate.bound import planned_figure

    spec = KickSpec()
    for objective in ("ball-speed", "distance"):
        sol = solve(op2x, spec, objective, starts=("analytic",))
        passive = replayed_figures(replay(op2x, sol.trajectory, "fixed-trunk", spec=spec, passive_contact=True))
        assert passive[objective] == pytest.approx(planned_figure(sol, objective), rel=0.01 if objective == "ball-speed" else 0.02)
