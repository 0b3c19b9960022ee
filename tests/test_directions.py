"""Kicks aimed away from straight ahead (issue 14 part 2): the spec's direction, the task's feet
boxes and direction, the 3-D OCP's aim and foot clearance, the designs' and the standing OCP's
refusals, and the replay's launch error."""

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from kickverify.errors import SpecError
from kickverify.spec import KickSpec
from kickverify.task.scenario import Scenario, direction_vector, foot_box


@pytest.fixture(scope="module")
def robot():
    from kickverify.robot import load_robot

    return load_robot("op2x")


def test_direction_range():
    assert KickSpec(kick_direction_deg=-45.0).kick_direction_deg == -45.0
    for bad in (45.5, -60.0, 89.0, 120.0):
        with pytest.raises(SpecError, match="kick_direction_deg"):
            KickSpec(kick_direction_deg=bad)
    with pytest.raises(SpecError, match="lateral"):
        KickSpec(kick_direction_deg=60.0)
    assert KickSpec(kick_direction_deg=90.0).lateral and KickSpec(kick_direction_deg=-90.0).lateral
    assert not KickSpec(kick_direction_deg=45.0).lateral
    with pytest.raises(SpecError, match="not a number"):
        KickSpec(kick_direction_deg="left")


def test_direction_vector_by_hand():
    assert np.allclose(direction_vector(0.0), [1, 0, 0])
    assert np.allclose(direction_vector(30.0), [math.sqrt(3) / 2, 0.5, 0])
    assert np.allclose(direction_vector(-90.0), [0, -1, 0], atol=1e-15)


def test_feet_boxes_from_the_mjcf_by_hand(robot):
    # op2x.xml: right_sole_geom box at (0.04562, -0.005, -0.045) half (0.15, 0.08425, 0.01) and the
    # toe box at (0.16562, -0.005, -0.03) half (0.03, 0.07425, 0.025), both on right_foot, whose
    # right_sole site is at (0.04562, -0.005, -0.055): around the site x +-0.15, y +-0.08425,
    # z from 0 (the sole) to 0.05 (the toe box's top, -0.005 - (-0.055))
    box = foot_box(robot, "right_sole")
    assert np.allclose(box.min(axis=0), [-0.15, -0.08425, 0.0], atol=1e-12)
    assert np.allclose(box.max(axis=0), [0.15, 0.08425, 0.05], atol=1e-12)
    sc = Scenario.of(robot, KickSpec())
    # support (left) foot in the stance: hip y = +0.08, sole geom y offset +0.005, half width 0.08425
    # -> inner edge at 0.08 + 0.005 - 0.08425 = 0.00075 m; from x = 0.04562 - 0.0355 + 0.0355 - 0.15
    s = sc.support_foot
    assert s[:, 1].min() == pytest.approx(0.00075, abs=1e-9)
    assert s[:, 1].max() == pytest.approx(0.00075 + 2 * 0.08425, abs=1e-9)
    assert s[:, 2].min() == pytest.approx(sc.floor, abs=1e-9)
    assert s[:, 2].max() == pytest.approx(sc.floor + 0.05, abs=1e-9)
    assert s[:, 0].max() - s[:, 0].min() == pytest.approx(0.30, abs=1e-9)


def test_scenario_direction_and_stance_plane(robot):
    from kickverify.ocp.problem import KickOCP

    sc = Scenario.of(robot, KickSpec(kick_direction_deg=20.0))
    assert sc.directed and not Scenario.of(robot, KickSpec()).directed
    assert np.allclose(sc.direction, direction_vector(20.0))
    assert np.allclose(sc.lateral_direction, direction_vector(110.0))
    # the ball does not move with the direction
    assert np.allclose(sc.ball_centre, Scenario.of(robot, KickSpec()).ball_centre)
    ocp = KickOCP(robot, KickSpec(kick_direction_deg=20.0), knots=20)
    assert not ocp.sagittal and ocp.aim and ocp.feet_apart
    # the soles' inner edges at y = -0.00075 (kicking, right) and +0.00075: the plane y = 0, normal to the right
    n_c = ocp.stance_plane()
    assert np.allclose(n_c, [0.0, -1.0, 0.0, 0.0], atol=1e-9)


def test_refusals(robot):
    from kickverify.analytic import generate, generate_improved
    from kickverify.ocp.problem import KickOCP
    from kickverify.ocp.standing import StandingKickOCP

    aimed = KickSpec(kick_direction_deg=-20.0)
    for make in (generate, generate_improved):
        with pytest.raises(SpecError, match="other leg"):  # aimed to the right foot's outside
            make(robot, aimed)
    with pytest.raises(SpecError, match="3-D OCP"):
        KickOCP(robot, aimed, knots=20, sagittal=True)
    with pytest.raises(SpecError, match="Fatrop"):
        KickOCP(robot, aimed, knots=20, solver="fatrop")
    with pytest.raises(SpecError, match="straight ahead only"):
        StandingKickOCP(robot, aimed, knots=20)


def test_launch_error_wraps():
    from kickverify.sim.replay import ReplayResult

    err = ReplayResult.launch_direction_error_deg.fget
    cases = [(25.0, 20.0, 5.0), (-170.0, 170.0, 20.0), (10.0, -45.0, 55.0), (float("nan"), 0.0, float("nan"))]
    for launch, asked, expected in cases:
        class R:  # the property reads two attributes only
            ball_launch_direction_deg = launch
            kick_direction_deg = asked
        got = err(R())
        assert (math.isnan(got) and math.isnan(expected)) or got == pytest.approx(expected)


@pytest.mark.slow
def test_directed_ocp_aims_keeps_the_feet_apart_and_replays(robot):
    """The 3-D OCP aimed 20 deg left (100 intervals): the planned ball leaves at 20 deg, the hip
    yaw turns, and at every knot each corner of the kicking foot's box lies right of the plane
    between the feet (y <= -margin) and above the floor, recomputed here with numeric Pinocchio;
    the foot stays off the ball until the impact. Replayed in MuJoCo (trunk fixed): the ball
    leaves within 5 deg of the aim and the foot meets it at the planned speed (3 %)."""
    from kickverify.analytic import generate
    from kickverify.ocp.problem import FEET_MARGIN, KickOCP
    from kickverify.sim.replay import replay

    spec = KickSpec(kick_direction_deg=20.0)
    ocp = KickOCP(robot, spec, "foot-speed", knots=100)
    sol = ocp.solve(generate(robot, replace(spec, kick_direction_deg=0.0)).trajectory)
    lv = sol.launch_velocity
    assert math.degrees(math.atan2(lv[1], lv[0])) == pytest.approx(20.0, abs=1e-3)
    leg = ocp.leg
    yaw = leg.joint_names.index("right_hip_yaw")
    assert np.abs(sol.knots["q"][:, yaw]).max() > 0.1
    data = leg.pin_model.createData()
    box = foot_box(robot, "right_sole")
    side, low = -np.inf, np.inf
    for q in sol.knots["q"]:
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(q))
        M = data.oMf[leg.sole_id]
        corners = (np.asarray(M.rotation) @ box.T).T + np.asarray(M.translation)
        side, low = max(side, float(corners[:, 1].max())), min(low, float(corners[:, 2].min()))
    assert side <= -FEET_MARGIN + 1e-7
    assert low >= ocp.floor - 1e-7
    assert sol.stats.ball_gap_before_impact_m > 0.0
    # the same rule at 1 kHz, numerically (evaluate.audit.feet_rule: what the designs are held to)
    from kickverify.evaluate.audit import FEET_RULE_TOL, feet_rule

    assert feet_rule(robot, spec, sol.trajectory, step=1)[0] <= FEET_RULE_TOL
    assert sol.impact_foot_speed == pytest.approx(2.462, rel=0.01)  # golden: README "Kick directions"
    # the envelope held at the quarter points too: the 100-interval motion keeps it at 1 kHz
    from kickverify.ocp.problem import within_limits

    assert within_limits(robot, sol.trajectory)
    res = replay(robot, sol.trajectory, "fixed-trunk")
    assert res.valid_kick
    assert abs(res.launch_direction_error_deg) < 5.0
    assert res.impact_foot_speed == pytest.approx(sol.impact_foot_speed, rel=0.03)


def test_mirrored_kick_names_and_task(robot):
    m = robot.mirrored_kick()
    assert m.kick.joints == tuple(j.replace("right", "left") for j in robot.kick.joints)
    assert (m.kick.foot, m.kick.contact, m.kick.support) == ("left_foot", "left_toe", "right_sole")
    sc, sm = Scenario.of(robot, KickSpec()), Scenario.of(m, KickSpec())
    mirror = np.diag([1.0, -1.0, 1.0])
    assert np.allclose(sm.ball_centre, mirror @ sc.ball_centre)
    assert np.allclose(np.sort(sm.support_foot[:, 1]), np.sort(-sc.support_foot[:, 1]))
    from kickverify.task.scenario import kicks_outward

    assert [kicks_outward(robot, KickSpec(kick_direction_deg=d)) for d in (-20, 0, 20)] == [True, False, False]
    assert [kicks_outward(m, KickSpec(kick_direction_deg=d)) for d in (-20, 0, 20)] == [False, False, True]
    assert robot.kick.joints[0] in robot.joint_names and robot.mirrored_kick().mirrored_kick().kick == robot.kick


@pytest.mark.slow
def test_outward_kick_is_the_other_foots_mirror_image(robot):
    """The left foot's kick 20 deg to the right is the mirror image of the right foot's 20 deg to
    the left (the OP2X is mirror-symmetric): the right foot's optimum, mirrored joint for joint
    (yaw, roll and ankle roll and their torques change sign, so does the edge offset), satisfies
    every constraint of the left foot's problem with the same objective, and solving the left
    foot's problem from it stays there. Its replay moves the left leg and sends the ball right."""
    import casadi as ca

    from kickverify.analytic import generate
    from kickverify.ocp.problem import KickOCP
    from kickverify.sim.replay import replay
    from kickverify.trajectory import KickTrajectory

    spec_a, spec_b = KickSpec(kick_direction_deg=20.0), KickSpec(kick_direction_deg=-20.0)
    pa = KickOCP(robot, spec_a, "foot-speed", knots=30)
    a = pa.solve(generate(robot, replace(spec_a, kick_direction_deg=0.0)).trajectory)
    pb = KickOCP(robot.mirrored_kick(), spec_b, "foot-speed", knots=30)
    pb.build()
    n, N = pa.leg.nq, pa.N
    flip = np.array([-1.0, -1.0, 1.0, 1.0, -1.0])  # yaw, roll, pitch, knee, ankle roll (joints and actuators)
    x = np.array(pa.last_x, float)
    xb = x.copy()
    xb[2] = -x[2]
    for block in range(4):  # q, v, a, u: (N + 1) knots of n values each
        o = 3 + block * n * (N + 1)
        xb[o:o + n * (N + 1)] = (x[o:o + n * (N + 1)].reshape(N + 1, n) * flip).ravel()
    fg = ca.Function("fg", [pb.nlp["x"]], [pb.nlp["f"], pb.nlp["g"]])
    fb, gb = (np.array(v).ravel() for v in fg(xb))
    fa = float(np.array(ca.Function("f", [pa.nlp["x"]], [pa.nlp["f"]])(x)).ravel()[0])
    viol = max(float(np.max(pb.bounds["lbg"] - gb)), float(np.max(gb - pb.bounds["ubg"])), 0.0)
    assert viol < 1e-6
    assert fb[0] == pytest.approx(fa, rel=1e-9, abs=1e-12)
    mirrored = KickTrajectory(t=a.trajectory.t, joint_names=list(pb.leg.joint_names), q=a.trajectory.q * flip,
                              v=a.trajectory.v * flip, a=a.trajectory.a * flip, tau=a.trajectory.tau * flip,
                              phase=a.trajectory.phase, phase_labels=a.trajectory.phase_labels,
                              phase_boundaries=a.trajectory.phase_boundaries, impact_time=a.trajectory.impact_time,
                              impact_foot_speed=a.trajectory.impact_foot_speed, source="ocp", robot=robot.name,
                              parameters=dict(a.trajectory.parameters, kick_direction_deg=-20.0))
    b = pb.solve(mirrored)
    assert b.impact_foot_speed == pytest.approx(a.impact_foot_speed, rel=1e-4)
    assert np.allclose(b.launch_velocity, np.diag([1, -1, 1]) @ a.launch_velocity, atol=1e-3)
    res = replay(robot, b.trajectory, "fixed-trunk")
    assert res.valid_kick and res.ball_launch_direction_deg < 0.0


@pytest.mark.slow
def test_forty_five_degrees_from_solves_defaults_without_refinement(robot):
    """+45 deg from `solve`'s own analytic start (the improved design aimed), as `kickverify solve
    --direction 45 --starts analytic` runs it: the 100-interval optimum keeps every limit at
    1 kHz, so it is not refined (before the quarter-point envelope rows it was, and the
    200-interval problem did not converge within IPOPT's cap); replayed with the trunk fixed the
    ball leaves within 5 deg of the aim. Golden figures: bench/README.md "The 3-D OCP 2-10x faster"."""
    from kickverify import ocp
    from kickverify.ocp.problem import within_limits
    from kickverify.sim.replay import replay

    sol = ocp.solve(robot, KickSpec(kick_direction_deg=45.0), "foot-speed", starts=("analytic",))
    assert sol.stats.refinements == 0 and not getattr(sol.stats, "refinement_failed", None)
    assert len(sol.knots["t"]) == 101
    assert within_limits(robot, sol.trajectory)
    assert sol.impact_foot_speed == pytest.approx(2.9556, rel=0.005)
    res = replay(robot, sol.trajectory, "fixed-trunk")
    assert res.valid_kick
    assert abs(res.launch_direction_error_deg) < 5.0
    assert res.impact_foot_speed == pytest.approx(2.958, rel=0.01)
    assert res.kick_distance_m == pytest.approx(6.06, rel=0.02)


@pytest.mark.slow
def test_three_d_optimum_beats_the_sagittal_one_straight_ahead(robot):
    """Straight ahead, the hip yaw and roll add foot speed: the 3-D optimum (100 intervals, from the
    paper kick) against the sagittal one of the same spec. Golden figures: README "Kick directions"."""
    from kickverify.analytic import generate
    from kickverify.ocp.problem import KickOCP

    spec = KickSpec()
    guess = generate(robot, spec).trajectory
    flat = KickOCP(robot, spec, "foot-speed", knots=100).solve(guess)
    full = KickOCP(robot, spec, "foot-speed", knots=100, sagittal=False).solve(guess)
    lv = full.launch_velocity
    assert abs(math.degrees(math.atan2(lv[1], lv[0]))) < 1e-3
    assert flat.impact_foot_speed == pytest.approx(1.792, rel=0.005)
    assert full.impact_foot_speed == pytest.approx(2.03, rel=0.01)
    assert full.impact_foot_speed > 1.1 * flat.impact_foot_speed


def test_directed_analytic_start_is_the_improved_design(robot, monkeypatch):
    """ocp.solve's "analytic" start for a directed spec is the improved design aimed at ψ (a kick
    in that direction: +45 deg converges from it at 100 intervals, not from the straight paper
    kick); straight ahead it stays the paper kick. The solve itself is stubbed: only the guess is
    looked at."""
    from kickverify import ocp
    from kickverify.errors import InfeasibleKickError
    from kickverify.ocp import problem

    seen = []

    def stub(robot, spec, objective, warm=None, **kw):
        seen.append(warm)
        raise InfeasibleKickError("stub")

    monkeypatch.setattr(problem, "solve_refined", stub)
    for psi in (45.0, 0.0):
        with pytest.raises(InfeasibleKickError):
            ocp.solve(robot, KickSpec(kick_direction_deg=psi), starts=("analytic",), plane="3d")
    aimed, straight = seen
    assert aimed.parameters["design"] == "improved" and aimed.parameters["kick_direction_deg"] == 45.0
    assert straight.source == "analytic" and float(straight.parameters.get("kick_direction_deg") or 0.0) == 0.0


def test_ipopt_cpu_limit_grows_with_the_problem():
    """IPOPT's CPU-time cap is MAX_CPU_S per 100 intervals (a refinement to 200 gets twice)."""
    from kickverify.ocp.problem import MAX_CPU_S, KickOCP
    from kickverify.robot import load_robot

    r = load_robot("op2x")
    assert KickOCP(r, KickSpec(), knots=100)._solver_options()["ipopt.max_cpu_time"] == pytest.approx(MAX_CPU_S)
    assert KickOCP(r, KickSpec(), knots=200)._solver_options()["ipopt.max_cpu_time"] == pytest.approx(2 * MAX_CPU_S)
    assert KickOCP(r, KickSpec(), knots=50)._solver_options()["ipopt.max_cpu_time"] == pytest.approx(MAX_CPU_S)
