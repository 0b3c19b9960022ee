"""The lateral (side-foot) kick at +-90 deg (issue 14 part 2): the side edge in both engines, the
task's ball and leg rule for it, the refusals, and the 3-D OCP's lateral optimum aimed and replayed."""

import math
import subprocess
import sys

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from kickverify.errors import SpecError
from kickverify.spec import KickSpec
from kickverify.task.scenario import Scenario, needs_other_leg, striking_robot


@pytest.fixture(scope="module")
def robot():
    from kickverify.robot import load_robot

    return load_robot("op2x")


def _worst_feet_side(robot, spec, trajectory) -> float:
    """The least distance (m) by which the kicking foot's box stays on its side of the plane
    between the feet (Scenario.feet_side) over every fifth sample, by numeric Pinocchio."""
    sc = Scenario.of(robot, spec)
    leg = robot.leg_model()
    data = leg.pin_model.createData()
    worst = math.inf
    for q in trajectory.q[::5]:
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(q))
        sole = data.oMf[leg.sole_id]
        worst = min(worst, sc.feet_side((np.asarray(sole.rotation) @ sc.kick_foot.T).T + np.asarray(sole.translation)))
    return worst


def test_side_edge_frames_agree_in_both_engines_and_by_hand(robot):
    """op2x.xml: right_side at (0.01562, -0.08925, -0.035) on right_foot, the sole plate's top outer
    edge (plate centre x 0.04562 less 0.03, half width 0.08425 beyond its -0.005 offset, top at
    -0.045 + 0.01), turned -90 deg about z (x outward = -y of the foot, y along the foot's +x);
    left_side its mirror image. Pinocchio's frames and MuJoCo's sites agree at random poses."""
    pm, pd = robot.pin_model, robot.pin_model.createData()
    mm, md = robot.mj_model, mujoco.MjData(robot.mj_model)
    for name, y, x_axis, y_axis in (("right_side", -0.08925, [0, -1, 0], [1, 0, 0]),
                                    ("left_side", 0.08925, [0, 1, 0], [-1, 0, 0])):
        sid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, name)
        assert np.allclose(mm.site_pos[sid], [0.01562, y, -0.035], atol=1e-12)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, mm.site_quat[sid])
        R = R.reshape(3, 3)
        assert np.allclose(R[:, 0], x_axis, atol=1e-6) and np.allclose(R[:, 1], y_axis, atol=1e-6)
    rng = np.random.default_rng(3)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    worst_p = worst_R = 0.0
    for _ in range(10):
        q = rng.uniform(lo, hi)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        pos = rng.uniform(-0.5, 0.5, 3)
        pin.framesForwardKinematics(pm, pd, robot.pin_configuration(q, pos, quat))
        md.qpos[:] = robot.mj_qpos(q, pos, np.roll(quat, 1))
        mujoco.mj_kinematics(mm, md)
        for name in ("right_side", "left_side"):
            sid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, name)
            M = pd.oMf[pm.getFrameId(name)]
            worst_p = max(worst_p, float(np.abs(M.translation - md.site_xpos[sid]).max()))
            worst_R = max(worst_R, float(np.abs(M.rotation - md.site_xmat[sid].reshape(3, 3)).max()))
    assert worst_p < 1e-9 and worst_R < 1e-6


def test_lateral_scenario_by_hand(robot):
    """-90 deg: the right foot's side edge; its contact point in the stance at the side site
    (x 0.01562 in the foot = sole site x - 0.03; y: the hip 0.08 right, -0.005, -0.08425; z: 2 cm
    above the floor), the ball 0.20 m outward of it (-y) at its radius above the floor."""
    spec = KickSpec(kick_direction_deg=-90.0)
    lat = striking_robot(robot, spec)
    assert lat.kick.contact == "right_side" and lat.strikes_with_side and not robot.strikes_with_side
    assert lat.lateral_kick() is lat  # idempotent
    sc = Scenario.of(lat, spec)
    straight = Scenario.of(robot, KickSpec())
    sole_x = straight.contact_stance[0] - 0.15  # the toe site is 0.15 m ahead of the sole site
    assert sc.contact_stance == pytest.approx([sole_x - 0.03, -0.08 - 0.005 - 0.08425, sc.floor + 0.02], abs=1e-9)
    assert sc.ball_centre == pytest.approx(sc.contact_stance + [0.0, -0.20, 0.11 - 0.02], abs=1e-9)
    assert sc.direction == pytest.approx([0.0, -1.0, 0.0], abs=1e-15)
    assert sc.contact_width == pytest.approx(0.24)
    assert np.allclose(sc.lateral_axis_stance, [1.0, 0.0, 0.0])  # the edge runs along the foot
    # ball_lateral moves the ball along the edge, to its left seen from the edge (forward for the right foot)
    sc2 = Scenario.of(lat, KickSpec(kick_direction_deg=-90.0, ball_lateral=0.05))
    assert sc2.ball_centre - sc.ball_centre == pytest.approx([0.05, 0.0, 0.0], abs=1e-12)
    # the straight kick's ball is where it always was: 0.20 m ahead of the toe
    assert straight.ball_centre == pytest.approx(straight.contact_stance + [0.20, 0.0, 0.06], abs=1e-12)


def test_lateral_kick_needs_the_side_edge_and_the_foot_on_its_side(robot):
    with pytest.raises(SpecError, match="side edge"):
        Scenario.of(robot, KickSpec(kick_direction_deg=90.0))
    with pytest.raises(SpecError, match="side edge"):
        Scenario.of(robot.lateral_kick(), KickSpec(kick_direction_deg=20.0))
    # the right foot kicks to its outside (-90) laterally, to its inside (+20) with the toe
    rule = {d: needs_other_leg(robot, KickSpec(kick_direction_deg=d)) for d in (-90, -20, 0, 20, 90)}
    assert rule == {-90: False, -20: True, 0: False, 20: False, 90: True}
    from kickverify.task.scenario import auto_kicking_robot

    picked = {d: auto_kicking_robot(robot, KickSpec(kick_direction_deg=d)).kick.contact for d in (-90, -20, 20, 90)}
    assert picked == {-90: "right_side", -20: "left_toe", 20: "right_toe", 90: "left_side"}
    m = robot.mirrored_kick()
    assert m.kick.side_contact == "left_side" and m.lateral_kick().kick.contact == "left_side"
    assert robot.lateral_kick().mirrored_kick().kick == m.lateral_kick().kick
    from dataclasses import replace

    bare = replace(robot, kick=replace(robot.kick, side_contact=None))
    with pytest.raises(SpecError, match="side_contact"):
        striking_robot(bare, KickSpec(kick_direction_deg=-90.0))
    from kickverify.analytic import generate, generate_improved

    for make in (generate, generate_improved):
        with pytest.raises(SpecError, match="other leg"):  # the right foot's side edge faces right
            make(robot.lateral_kick(), KickSpec(kick_direction_deg=90.0))


def test_paper_design_in_the_lateral_plane(robot):
    """The paper's design with the hip roll as the swing joint (-90 deg, right foot): the circle
    of eq (10) in the lateral plane through the stance sole, radius z_r - r_b with z_r the hip roll
    axis's height, the sole level; no back-swing (theta_pre >= 0: inward the foot would cross the
    support leg), so omega_k is lowered until the swing from the stance fits (eq 2:
    theta_sw = I_l omega_k^2 / (2 tau_h) <= theta_k). Checked by hand from the plan's own numbers,
    the IK's sole on the circle, the audit and the replay (golden, 2026-12-24: 0.69 m, a lob)."""
    from kickverify.analytic import generate
    from kickverify.analytic.joint import lateral_leg
    from kickverify.evaluate.audit import audit
    from kickverify.sim.replay import replay

    spec = KickSpec(kick_direction_deg=-90.0)
    lat = striking_robot(robot, spec)
    leg = lateral_leg(lat, lat.leg_model())
    assert (leg.hip_pitch, leg.hip_forward_sign) == ("right_hip_roll", -1.0)
    k = generate(lat, spec)
    p = k.plan
    data = leg.pin_model.createData()
    pin.forwardKinematics(leg.pin_model, data, leg.tree_q(leg.q_stance))
    pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(leg.q_stance))
    z_roll = float(data.oMi[leg.hip_joint_id].translation[2] - data.oMf[leg.sole_id].translation[2])
    assert p.hip_height == pytest.approx(z_roll, abs=1e-12) and z_roll == pytest.approx(0.6954, abs=1e-4)
    assert p.theta_pre >= 0.0 and "LOWERED" in k.defaults_used["omega_kick"]
    # eq (2) with the envelope's torque at omega_k: the swing from theta_pre to theta_k
    theta_sw = p.inertia_leg * p.omega_kick ** 2 / (2 * p.torque_hip)
    assert theta_sw <= p.theta_kick + 1e-9
    assert p.torque_hip == pytest.approx(2 * 12.9 * (1 - p.omega_kick / 3.87), rel=1e-9)  # two hip roll motors
    # the sole on the lateral circle: outward (-y) L sin(theta), up L (1 - cos(theta)), level
    tr = k.trajectory
    i = int(np.searchsorted(tr.t, tr.impact_time))
    theta = float(p.sample_array(np.array([tr.t[i]]))[0][0])  # theta_l of that sample (the circle's angle)
    sole0 = np.array(data.oMf[leg.sole_id].translation)
    pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(tr.q[i]))
    M = data.oMf[leg.sole_id]
    L = z_roll - spec.ball_radius
    assert np.asarray(M.translation) - sole0 == pytest.approx([0.0, -L * math.sin(theta), L * (1 - math.cos(theta))], abs=1e-6)
    assert np.abs(np.asarray(M.rotation) - np.eye(3)).max() < 1e-6
    a = audit(lat, tr)
    assert a.feasible, a.failed()
    res = replay(robot, tr, "fixed-trunk")
    assert res.valid_kick and abs(res.launch_direction_error_deg) < 5.0
    assert res.kick_distance_m == pytest.approx(0.687, abs=0.02)
    left = generate(striking_robot(robot.mirrored_kick(), KickSpec(kick_direction_deg=90.0)), KickSpec(kick_direction_deg=90.0))
    assert left.plan.omega_kick == pytest.approx(p.omega_kick, rel=1e-6)


def test_lateral_lines_swing_out_level_and_lift_straight_up(robot):
    """§6's directions, checked by finite differences of Pinocchio's kinematics: along e_r the
    sole stays level and the side edge moves outward (-y for the right foot); along e_l the sole
    rises without moving forward or sideways; e_r moves the hip roll and the ankle roll only."""
    from kickverify.analytic.improved import _Leg

    lat = robot.lateral_kick()
    legx = _Leg(lat, lateral=True)
    names = legx.leg.joint_names
    moved = {names[i]: legx.e_swing[i] for i in np.flatnonzero(legx.e_swing)}
    assert moved == {"right_hip_roll": -1.0, "right_ankle_roll": 1.0}  # +roll moves a right foot inward
    assert legx.theta_lo == 0.0 and legx.theta_hi == pytest.approx(0.5 - 0.02)
    h = 1e-6
    for k in (0.0, 0.4):
        q0 = legx.pose(0.1, k)
        p0, R0 = legx.sole_pose(q0)
        p1, R1 = legx.sole_pose(legx.pose(0.1 + h, k))
        assert np.abs(R1 - R0).max() < 1e-9 and abs(R0[2, 1]) < 1e-12  # level, about the forward axis too
        assert (p1 - p0)[1] / h < -0.3  # outward
    p0, _ = legx.sole_pose(legx.pose(0.0, 0.0))
    p1, _ = legx.sole_pose(legx.pose(0.0, h))
    dp = (p1 - p0) / h
    assert abs(dp[0]) < 1e-6 and abs(dp[1]) < 1e-9 and dp[2] > 0.05  # 0.077 m/rad: the leg nearly straight


def test_lateral_improved_design_by_replay(robot):
    """The improved design of the lateral kick, line law (OP2X, default spec, -90 deg): within every limit
    by construction (the audit), the feet rule at every sample, the ball off the edge's middle,
    and, replayed with the trunk fixed, the ball within 5 deg of the kick; the left foot's +90 deg
    kick is its mirror image. Golden figures (2026-12-24): 1.41 m, launch -0.5 deg off."""
    from kickverify.analytic import generate_improved
    from kickverify.evaluate.audit import audit
    from kickverify.sim.replay import replay

    spec = KickSpec(kick_direction_deg=-90.0)
    lat = striking_robot(robot, spec)
    k = generate_improved(lat, spec, swing_law="line")  # the group law's: tests/test_analytic_group.py
    f = k.figures()
    assert f["theta_pre"] == 0.0 and f["launch_direction_deg"] == pytest.approx(-90.0, abs=1e-6)
    assert abs(k.trajectory.parameters["edge_offset"]) < 0.12 - 0.02
    rep = audit(lat, k.trajectory)
    assert rep.feasible, rep.failed()
    assert _worst_feet_side(lat, spec, k.trajectory) > 0.0
    res = replay(robot, k.trajectory, "fixed-trunk")
    assert res.valid_kick and abs(res.launch_direction_error_deg) < 5.0
    assert res.kick_distance_m == pytest.approx(1.413, abs=0.02)
    assert res.launch_direction_error_deg == pytest.approx(-0.51, abs=0.1)
    left = generate_improved(striking_robot(robot.mirrored_kick(), KickSpec(kick_direction_deg=90.0)),
                             KickSpec(kick_direction_deg=90.0), swing_law="line")
    assert left.exit_speed == pytest.approx(k.exit_speed, rel=1e-9)
    assert left.trajectory.q[:, 1] == pytest.approx(-k.trajectory.q[:, 1], abs=1e-12)  # the hip roll mirrored


def test_lateral_designs_over_random_specs(robot):
    """Property: over random balls beside the edge (0.12-0.32 m out, +-8 cm along it) and continue
    angles, the improved design of the lateral kick (its line law) is within every limit whenever it is built,
    keeps the feet rule, and otherwise names a joint limit or the reach in one line; the paper's
    lateral design is built or refused in one line (it may break limits, as straight ahead)."""
    from kickverify.analytic import generate, generate_improved
    from kickverify.evaluate.audit import audit

    rng = np.random.default_rng(5)
    lat = robot.lateral_kick()
    built = 0
    for _ in range(8):
        spec = KickSpec(kick_direction_deg=-90.0, ball_distance=float(rng.uniform(0.12, 0.32)),
                        ball_lateral=float(rng.uniform(-0.08, 0.08)), theta_ext=float(rng.uniform(0.0, 0.2)))
        try:
            k = generate_improved(lat, spec, swing_law="line")  # §6's lines; the group law's: test_analytic_group
        except SpecError as exc:
            assert str(exc).startswith(("joint limit:", "reach:")) and "\n" not in str(exc), str(exc)
            assert "outward" in str(exc) or str(exc).startswith("reach:")
        else:
            built += 1
            a = audit(lat, k.trajectory)
            assert a.feasible, [c.detail for c in a.failed()]
            assert _worst_feet_side(lat, spec, k.trajectory) > 0.0
        try:
            generate(lat, spec)
        except SpecError as exc:
            assert "\n" not in str(exc)
    assert built >= 5  # 6 of these 8 measured (2026-12-24)


def test_report_plots_the_lateral_kicks_swing_joint(robot):
    from kickverify.reports.figures import swing_joint

    _, i, sign, what = swing_joint(striking_robot(robot, KickSpec(kick_direction_deg=-90.0)))
    leg = robot.leg_model()
    assert (leg.joint_names[i], sign, what) == ("right_hip_roll", -1.0, "hip roll outward from stance")
    _, i, sign, what = swing_joint(robot)
    assert (leg.joint_names[i], sign) == ("right_hip_pitch", -1.0) and "pitch" in what


def test_cli_refuses_a_direction_between_the_ranges():
    r = subprocess.run([sys.executable, "-m", "kickverify.cli", "solve", "--direction", "60"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "+-90" in lines[0] and "Traceback" not in r.stderr


@pytest.mark.slow
def test_lateral_ocp_aims_mirrors_and_replays(robot):
    """The 3-D OCP of the lateral kick (100 intervals from rest, refined as solve does): the
    right foot's kick to -90 deg and the left foot's to +90 deg are mirror images (the same
    optimum), the planned ball leaves along the kick, and the replay sends it within 5 deg of it
    with the foot's side edge, the feet kept apart (the rule checked by numeric Pinocchio)."""
    from kickverify import ocp
    from kickverify.sim.replay import replay

    spec_r, spec_l = KickSpec(kick_direction_deg=-90.0), KickSpec(kick_direction_deg=90.0)
    right = striking_robot(robot, spec_r)
    left = striking_robot(robot.mirrored_kick(), spec_l)
    a = ocp.solve(right, spec_r, "foot-speed", starts=("rest",))
    b = ocp.solve(left, spec_l, "foot-speed", starts=("rest",))
    assert a.stats.success and b.stats.success
    assert b.impact_foot_speed == pytest.approx(a.impact_foot_speed, rel=1e-6)
    assert math.degrees(math.atan2(a.launch_velocity[1], a.launch_velocity[0])) == pytest.approx(-90.0, abs=1e-3)
    assert a.impact_foot_speed > 2.0  # 2.42 m/s measured (2026-12-24)
    res = replay(robot, a.trajectory, "fixed-trunk")  # the replay picks the side edge from the spec
    assert res.valid_kick and abs(res.launch_direction_error_deg) < 5.0
    assert res.impact_foot_speed == pytest.approx(a.impact_foot_speed, rel=0.03)
    assert _worst_feet_side(right, spec_r, a.trajectory) > 0.0  # the feet rule, recomputed
