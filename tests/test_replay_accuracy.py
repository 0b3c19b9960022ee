"""The replay's speed levers keep its accuracy (issue 10, item 4).

Every replay figure (impact foot speed, ball launch speed, kick distance, fall, largest trunk tilt)
of the default replay (its levers: coarse steps outside the impact window, the ball handed to the
ball scene once clear) against a reference run at a 0.25 ms physics step with the elliptic cone
and no coarse steps, for the analytic kick and the foot-speed optimum in both modes.

A figure passes within 1 % of the reference. Where the replay before the levers (1 ms, no coarse
steps: the baseline) is itself farther than that from the reference, the levers may not take the
figure farther away than the baseline is, + 0.1 % (measured, bench/bench_replay_levers.py: the
foot-speed optimum's distance fixed-trunk, baseline -1.03 %, from the ball rolling alone at 1 ms;
the foot-speed optimum standing meets the ball 50 ms after its planned impact, on the decelerating
foot, and no step short of the reference's converges there: 1 ms +14 %, 0.5 ms +5 %, 0.125 ms
-1.2 to -2.5 %, in foot speed and distance). The fall is the same as the reference's.
"""

import math

import pytest

from kickverify.analytic import generate
from kickverify.sim.replay import replay
from kickverify.spec import KickSpec

pytestmark = pytest.mark.slow

FIGURES = ("impact_foot_speed", "ball_launch_speed", "kick_distance_m", "max_trunk_tilt_deg")
REFERENCE = dict(timestep=0.00025, coarse_timestep=None)
BASELINE = dict(coarse_timestep=None)
TOLERANCE = 0.01
SLACK = 0.001


@pytest.fixture(scope="module")
def kicks(op2x):
    from kickverify.ocp import solve

    spec = KickSpec()
    return {"analytic": generate(op2x, spec).trajectory,
            "foot-speed": solve(op2x, spec, "foot-speed", starts=("analytic",)).trajectory}


def _deviation(got, want):
    if want == 0.0:
        return abs(got)  # a fixed trunk never tilts: 0 deg in both
    return abs(got / want - 1.0)


@pytest.mark.parametrize("mode", ["fixed-trunk", "standing"])
@pytest.mark.parametrize("kick", ["analytic", "foot-speed"])
def test_levers_keep_every_figure_within_1_percent_of_the_reference(op2x, kicks, kick, mode):
    spec = KickSpec()
    tr = kicks[kick]
    ref = replay(op2x, tr, mode, spec=spec, **REFERENCE)
    base = replay(op2x, tr, mode, spec=spec, **BASELINE)
    got = replay(op2x, tr, mode, spec=spec)
    assert got.fell == ref.fell
    assert got.valid_kick and ref.valid_kick
    for f in FIGURES:
        r, b, g = (float(getattr(x, f)) for x in (ref, base, got))
        assert all(math.isfinite(v) for v in (r, b, g)), f
        allowed = max(TOLERANCE, _deviation(b, r) + SLACK)
        assert _deviation(g, r) <= allowed, (
            f"{kick} {mode}: {f} {g:.5f} against the reference's {r:.5f} ({_deviation(g, r):+.2%}; "
            f"baseline {b:.5f}, allowed {allowed:.2%})")


def test_coarse_steps_leave_the_fixed_trunk_kick_alone(op2x, kicks):
    """Fixed trunk, the coarse steps start once the ball is clear of the robot: nothing the ball
    does depends on them (the follow-through's tracking figures may move)."""
    tr = kicks["analytic"]
    a = replay(op2x, tr, "fixed-trunk", coarse_timestep=None)
    b = replay(op2x, tr, "fixed-trunk")
    for f in ("impact_time", "impact_foot_speed", "ball_launch_speed", "kick_distance_m"):
        assert getattr(b, f) == pytest.approx(getattr(a, f), rel=1e-9), f
    assert b.to_dict()["tracking_rms_rad"] == pytest.approx(a.to_dict()["tracking_rms_rad"], rel=0.01)
