"""task.scenario: ball placement, the striking edge and its contact point, shared by OCP and replay."""

import numpy as np
import pinocchio as pin
import pytest

from kickverify.evaluate.impact import impact_figures
from kickverify.spec import KickSpec
from kickverify.task.scenario import Scenario


def test_ball_placed_from_the_toe(op2x):
    spec = KickSpec(ball_distance=0.25, ball_lateral=0.03, ball_radius=0.1)
    sc = Scenario.of(op2x, spec)
    assert sc.ball_centre - sc.contact_stance == pytest.approx([0.25, 0.03, sc.floor + 0.1 - sc.contact_stance[2]])
    assert sc.floor == pytest.approx(0.0, abs=1e-9)          # the stance puts the soles on the floor
    assert sc.contact_width == pytest.approx(0.1485)


def test_edge_point_behind_the_ball(op2x):
    sc = Scenario.of(op2x, KickSpec(ball_lateral=0.03))
    p = sc.contact_point(sc.contact_stance, sc.lateral_axis_stance)
    assert p - sc.contact_stance == pytest.approx([0, 0.03, 0], abs=1e-12)
    assert not sc.needs_out_of_plane()
    far = Scenario.of(op2x, KickSpec(ball_lateral=0.09))     # beyond the edge's end (0.07425 m)
    assert far.needs_out_of_plane()
    assert far.edge_offset(far.contact_stance, far.lateral_axis_stance) == pytest.approx(0.07425)


def test_edge_point_velocity_by_finite_differences(op2x):
    """impact_figures' edge-point velocity (J_toe − [r]× J_ω) against the point's finite difference."""
    spec = KickSpec(ball_lateral=0.04)
    sc = Scenario.of(op2x, spec)
    leg = op2x.leg_model()
    data = leg.pin_model.createData()
    rng = np.random.default_rng(5)
    q = leg.q_stance + rng.normal(0, 0.1, leg.nq)
    v = rng.normal(0, 1.0, leg.nq)

    def point(qq):
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(qq))
        toe = data.oMf[leg.contact_id]
        s = sc.edge_offset(sc.contact_stance, sc.lateral_axis_stance)  # the offset fixed on the foot
        return toe.translation + s * toe.rotation[:, 1]

    class _T:  # impact_figures needs only the impact time when (q, v) are given
        impact_time = 0.0

    # out-of-plane joints at the stance: the sagittal kick, where the edge point keeps its offset
    q2 = q.copy()
    for j in ("right_hip_yaw", "right_hip_roll", "right_ankle_roll"):
        q2[leg.index(j)] = leg.q_stance[leg.index(j)]
    v2 = v.copy()
    imp = impact_figures(op2x, _T(), spec, q=q2, v=v2, scenario=sc)
    h = 1e-7
    fd = (point(q2 + h * v2) - point(q2 - h * v2)) / (2 * h)
    assert imp.foot_velocity == pytest.approx(fd, abs=1e-6)
