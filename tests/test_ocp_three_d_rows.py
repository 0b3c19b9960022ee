"""The 3-D kick OCP's cheaper rows (issue 14: the 3-D OCP's speed): the feet rule and the floor
written on one face of the foot's box and an orientation row instead of all eight corners, and
the envelope held at the intervals' quarter points on the collocation's own interpolant."""

import numpy as np
import pinocchio as pin
import pytest

from kickverify.spec import KickSpec


@pytest.fixture(scope="module")
def problem():
    from kickverify.ocp.problem import KickOCP
    from kickverify.robot import load_robot

    robot = load_robot("op2x")
    return KickOCP(robot, KickSpec(kick_direction_deg=20.0), "foot-speed", knots=10)


def test_face_rows_equal_the_eight_corners_wherever_the_orientation_row_holds(problem):
    """Over 4000 leg poses drawn uniformly in the joint ranges, recomputed with numeric Pinocchio:
    where a face's orientation row holds, the least feet-rule value and the lowest corner over its
    four corners equal those over all eight (to 1e-12). The stance holds both rows with room, and
    the rows hold over most of the joint box (a foot turned past 90 deg would need more range)."""
    leg, sc = problem.leg, problem.scenario
    (side, j_side, s_side), (low, j_low, s_low) = problem.foot_faces()
    assert len(side) == len(low) == 4
    n, c = sc.feet_plane[:3], sc.feet_plane[3]
    box = sc.kick_foot
    data = leg.pin_model.createData()
    rng = np.random.default_rng(7)
    lo, hi = np.where(np.isfinite(leg.lower), leg.lower, -3.0), np.where(np.isfinite(leg.upper), leg.upper, 3.0)
    held_side = held_low = 0
    for q in rng.uniform(lo, hi, size=(4000, leg.nq)):
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(q))
        M = data.oMf[leg.sole_id]
        R, p = np.asarray(M.rotation), np.asarray(M.translation)
        corners = (R @ box.T).T + p
        if s_side * R[:, j_side] @ n >= 0:
            held_side += 1
            assert (corners[side] @ n).min() - c == pytest.approx((corners @ n).min() - c, abs=1e-12)
        if s_low * R[2, j_low] >= 0:
            held_low += 1
            assert corners[low, 2].min() == pytest.approx(corners[:, 2].min(), abs=1e-12)
    assert held_side == held_low == 4000  # the OP2X's ranges cannot turn the foot that far
    pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(leg.q_stance))
    R0 = np.asarray(data.oMf[leg.sole_id].rotation)
    assert s_side * R0[:, j_side] @ n > 0.99 and s_low * R0[2, j_low] > 0.99


def test_a_face_rows_choice_by_hand():
    """A box [0, 2] x [-1, 1] x [0, 0.5] turned 30 deg about z: for the normal (0, -1, 0) the
    least of n.x is on the face y = +1 (the sign of (R^T n)_y is negative) and equals the eight
    corners' least; turned 120 deg the sign flips and the face no longer gives the least."""
    box = np.array([[x, y, z] for x in (0, 2) for y in (-1, 1) for z in (0, 0.5)], float)
    n = np.array([0.0, -1.0, 0.0])
    face = box[:, 1] == 1.0
    for deg, same in ((30.0, True), (120.0, False)):
        a = np.radians(deg)
        R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        vals = (R @ box.T).T @ n
        # by hand at 30 deg: corners (2, 1, z) -> -(2 sin30 + cos30) = -1.866 is the least
        if same:
            assert vals.min() == pytest.approx(-(2 * np.sin(a) + np.cos(a)))
            assert R[:, 1] @ n < 0
        assert bool(np.isclose(vals[face].min(), vals.min())) is same


def test_interval_speed_against_integrating_the_linear_acceleration():
    """v(σh) = v0 + h(σ a0 + σ²/2 (a1 − a0)): by hand (v0 1, a0 2, a1 6, h 0.1, σ 1/4: 1.0625),
    and against the trapezoid sum of a(t) = a0 + (a1 − a0) t / h on a fine grid, and against
    the 1 kHz resample's formula the replay is given (KickOCP._resample) at each quarter point."""
    from kickverify.ocp.problem import ENVELOPE_POINTS_3D, interval_speed

    assert interval_speed(1.0, 2.0, 6.0, 0.1, 0.25) == pytest.approx(1.0625, abs=1e-15)
    rng = np.random.default_rng(3)
    for _ in range(20):
        v0, a0, a1 = rng.normal(size=3) * 5
        h = rng.uniform(0.005, 0.05)
        for sigma in (*ENVELOPE_POINTS_3D, 0.5):
            t = np.linspace(0.0, sigma * h, 2001)
            a = a0 + (a1 - a0) * t / h
            integral = v0 + float(np.sum((a[1:] + a[:-1]) / 2 * np.diff(t)))
            assert interval_speed(v0, a0, a1, h, sigma) == pytest.approx(integral, abs=1e-9)
            s = sigma * h
            resampled = v0 + a0 * s + (a1 - a0) * s ** 2 / (2 * h)
            assert interval_speed(v0, a0, a1, h, sigma) == pytest.approx(resampled, abs=1e-12)


def test_three_d_rows_and_solver_options(problem):
    """The 3-D problem holds the envelope at the midpoint and the quarter points of every
    interval (na rows each), writes the face rows, and orders MUMPS by AMD; the sagittal problem
    keeps its midpoint rows and MUMPS's own choice."""
    from kickverify.ocp.problem import THREE_D_MUMPS_ORDER, KickOCP

    problem.build()
    assert problem._solver_options()["ipopt.mumps_pivot_order"] == THREE_D_MUMPS_ORDER
    flat = KickOCP(problem.robot, KickSpec(), "foot-speed", knots=10)
    assert "ipopt.mumps_pivot_order" not in flat._solver_options()
    flat.build()
    na, N = len(problem.leg.actuators), problem.N
    pre = problem.N1 - 1  # knots and midpoints with the ball rows (BALL_FREE_KNOTS = 1)
    # rows the 3-D problem adds to the sagittal one: quarter-point envelope rows, face rows
    # (4 plane + 4 floor + 2 orientation) at every knot and the pre-impact midpoints, a ball row
    # at those, the impact's edge and aim rows (2 + 2), contact-slide rows (Nc), and the free
    # out-of-plane joints' trapezoid rows (q and v)
    extra = (2 * na * N + 10 * (N + 1) + 10 * pre + (pre + 1) + pre + 4 + problem.Nc
             + 2 * (len(problem.free) - len(flat.free)) * N)
    assert problem.nlp["g"].shape[0] - flat.nlp["g"].shape[0] == extra
