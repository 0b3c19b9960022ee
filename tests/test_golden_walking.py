"""The figures README quotes for the in-walk experiment and the standing optimum (golden).

README "In-walk kicks" (Table I) and "Standing on one leg": rounded there to the digits below; a
change of the gait, the controller, the OCP or the simulation that moves them fails here first."""

import pytest

from kickverify.spec import KickSpec

README_IN_WALK = {  # mean, SD, min, max distance (m), falls, launch speed (m/s)
    "analytic": (2.27, 0.05, 2.15, 2.32, 0, 2.59),
    "waveform": (4.61, 0.13, 4.39, 4.81, 0, 3.71),
}


@pytest.mark.slow
@pytest.mark.parametrize("kick", sorted(README_IN_WALK))
def test_in_walk_table(op2x, kick):
    from kickverify.study.walkkick import walk_kick

    s = walk_kick(op2x, KickSpec(), kick, 10)["summary"]
    mean, sd, lo, hi, falls, launch = README_IN_WALK[kick]
    assert s["falls"] == falls
    for got, want in ((s["mean_m"], mean), (s["sd_m"], sd), (s["min_m"], lo), (s["max_m"], hi),
                      (s["launch_speed_mean"], launch)):
        assert got == pytest.approx(want, abs=0.006)


@pytest.mark.slow
def test_standing_optimum(op2x):
    """README: 2.28 m/s at the toe, ball 2.98 m/s, closed-form distance 3.76 m (from the analytic
    start; the rest start agrees, README), refined to 200 intervals; replayed standing with the
    whole-body tracker: 2.27 m/s at the toe (−0.4 %), 3.77 m, the support foot slips 2.7 mm (2.5 before the
    tracker held the end pose too), no fall."""
    from kickverify.ocp import solve
    from kickverify.sim.replay import replay

    sol = solve(op2x, KickSpec(), "foot-speed", mode="standing", starts=("analytic",))
    assert sol.stats.relative_integration_defect < 0.01
    assert sol.impact_foot_speed == pytest.approx(2.28, abs=0.006)
    assert sol.ball_exit_speed == pytest.approx(2.98, abs=0.006)
    assert sol.distance == pytest.approx(3.76, abs=0.006)
    r = replay(op2x, sol.trajectory, "standing")
    assert not r.fell and r.support_slip_m < 0.004
    assert r.impact_foot_speed == pytest.approx(2.27, abs=0.01)
    assert r.kick_distance_m == pytest.approx(3.74, abs=0.03)
