"""The improved closed-form design aimed away from straight ahead (issue 14 part 2, §5 of
kickverify.analytic.improved), with its line law (``swing_law="line"``; the default swings a
directed kick by the group law of §7, tests/test_analytic_group.py): the turn by hand and in
MuJoCo, the feet kept apart (MuJoCo's own geom distances, not the design's boxes), the mirror
image, the limits over random directions, the replayed launch direction and the command line."""

import json
import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from kickverify.analytic.improved import EDGE_MARGIN, generate
from kickverify.errors import SpecError
from kickverify.spec import KickSpec
from kickverify.task.scenario import Scenario, kicks_outward


@pytest.fixture(scope="module")
def robot():
    from kickverify.robot import load_robot

    return load_robot("op2x")


def kicker(robot, spec):
    return robot.mirrored_kick() if kicks_outward(robot, spec) else robot


_KICKS = {}


def aimed(robot, psi):
    """(spec, improved kick, line law) aimed at ψ with the leg --leg auto picks, made once per module."""
    if psi not in _KICKS:
        spec = KickSpec(kick_direction_deg=psi)
        _KICKS[psi] = spec, generate(kicker(robot, spec), spec, swing_law="line")
    return _KICKS[psi]


@pytest.fixture(scope="module")
def left20(robot):
    return aimed(robot, 20.0)


def _mj_state(robot, kicking, q_leg):
    """MuJoCo data of the whole robot in its stance with the kicking leg at ``q_leg``."""
    q = np.array(robot.stance, float)
    q[[robot.index(j) for j in kicking.kick.joints]] = q_leg
    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.mj_qpos(q, base_pos=robot.stance_base_position())
    mujoco.mj_kinematics(m, d)
    return m, d


def _site(m, d, name):
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
    return np.array(d.site_xpos[i]), np.array(d.site_xmat[i]).reshape(3, 3)


def _collision_geoms(m, body_of_site):
    b = m.site_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, body_of_site)]
    return [g for g in np.where(m.geom_bodyid == b)[0] if m.geom_contype[g] or m.geom_conaffinity[g]]


def test_turn_points_the_foot_and_puts_the_ball_on_the_edge_in_mujoco(robot, left20):
    """At the impact pose, read from MuJoCo (not Pinocchio): the toe's heading is the kick
    direction, the sole is level about its forward axis, and the ball's centre lies on the
    vertical plane along d through the edge point the design chose (the turn's aim, §5: towards
    the edge's inner end). By hand: a vertical
    hip yaw axis turns the foot by exactly ψ, and parallel hip and ankle roll axes level it with
    opposite angles."""
    spec, kick = left20
    turn = kick.turn
    assert turn["right_hip_yaw"] == pytest.approx(math.radians(20.0), abs=1e-9)
    assert turn["right_ankle_roll"] == pytest.approx(-turn["right_hip_roll"], abs=1e-9)
    assert turn["right_hip_roll"] < -0.1  # the foot moves out, away from the support foot
    # the swing line twists on the way the turn went, and its hip roll cancels the slide across the ball
    assert kick.twist["right_hip_yaw"] > 0.1 and kick.twist["right_ankle_roll"] == pytest.approx(-kick.twist["right_hip_roll"])
    assert abs(kick.slip_speed) < 1e-3
    from kickverify.task.impact import state_at

    tr = kick.trajectory
    m, d = _mj_state(robot, robot, state_at(tr, tr.impact_time)[0])
    p, R = _site(m, d, robot.kick.contact)
    sc = Scenario.of(robot, spec)
    assert math.degrees(math.atan2(R[1, 0], R[0, 0])) == pytest.approx(20.0, abs=0.05)
    assert abs(R[:, 2] @ sc.lateral_direction) < 1e-3
    m0, d0 = _mj_state(robot, robot, robot.leg_model().q_stance)
    assert np.allclose(_site(m0, d0, robot.kick.contact)[0], sc.contact_stance, atol=1e-6)  # the same frame
    offset = tr.parameters["edge_offset"]
    assert offset > 0.02  # towards the support foot's side, as the optimum meets it
    assert abs((sc.ball_centre - (p + offset * R[:, 1])) @ sc.lateral_direction) < 2e-3
    # the impact model's launch direction is the aim
    assert kick.launch_direction_deg == pytest.approx(20.0, abs=1e-3)  # the fixed point θ_r = θ_k to 1e-5 rad
    assert abs(tr.parameters["edge_offset"]) < sc.half_width - EDGE_MARGIN


def test_feet_apart_and_above_the_floor_by_mujocos_geoms(robot, left20):
    """Every 5 ms of the turned kick, MuJoCo's own distance between each collision geom of the
    kicking foot and of the support foot is positive (MuJoCo does not collide the robot with
    itself, so nothing in a replay would show it), and the kicking foot's geoms stay above the
    floor once it has left the stance."""
    _, kick = left20
    tr = kick.trajectory
    m = robot.mj_model
    kick_geoms = _collision_geoms(m, robot.kick.sole)
    support_geoms = _collision_geoms(m, robot.kick.support)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    fromto = np.zeros(6)
    closest_feet, lowest = np.inf, np.inf
    for i in range(0, len(tr.t), 5):
        _, d = _mj_state(robot, robot, tr.q[i])
        for g in kick_geoms:
            for h in support_geoms:
                closest_feet = min(closest_feet, mujoco.mj_geomDistance(m, d, g, h, 0.05, fromto))
        if 0.05 < tr.t[i] < tr.t[-1] - 0.05:
            lowest = min(lowest, min(mujoco.mj_geomDistance(m, d, g, floor, 0.05, fromto) for g in kick_geoms))
    assert closest_feet > 0.0
    assert lowest > 0.0


def test_box_gap_by_hand():
    """The separating-axis gap of two boxes against hand values: unit cubes 0.5 m apart face to
    face, overlapping by 0.2 m, and a cube turned 45 deg about z whose edge points at the other
    (centres 2 m apart: 2 - 0.5 - 0.5 sqrt 2)."""
    from kickverify.task.scenario import box_gap

    def box(c, R):
        return np.array([c + R @ (0.5 * np.array([x, y, z])) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])

    a = math.radians(45.0)
    Rz = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    I = np.eye(3)
    assert box_gap(box(np.zeros(3), I), box(np.array([1.5, 0, 0]), I)) == pytest.approx(0.5)
    assert box_gap(box(np.zeros(3), I), box(np.array([0.8, 0, 0]), I)) == pytest.approx(-0.2)
    assert box_gap(box(np.zeros(3), I), box(np.array([2.0, 0, 0]), Rz)) == pytest.approx(1.5 - 0.5 * math.sqrt(2))


def test_feet_side_by_hand(robot):
    """Scenario.feet_side (the 3-D OCP's feet rule) on a unit cube centred 1 m right of a plane
    n = -e_y, c = 0.1: the nearest face at -y = 0.5, so 0.5 - 0.1 = 0.4 m on the kicking side."""
    from dataclasses import replace

    sc = replace(Scenario.of(robot, KickSpec(kick_direction_deg=20.0)), feet_plane=np.array([0.0, -1.0, 0.0, 0.1]))
    cube = np.array([[x, -1.0 + y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    assert sc.feet_side(cube) == pytest.approx(0.4)
    assert sc.feet_side(cube + [0.0, 1.2, 0.0]) == pytest.approx(-0.8)


def test_feet_rule_holds_the_improved_design_and_catches_the_paper_one(robot, left20):
    """The improved design aimed +20 deg keeps the 3-D OCP's feet rule at every 1 kHz sample (its
    lines and moves are checked on Scenario.feet_side, the OCP's own rule; until 2026-12-20 it kept
    only the boxes apart and its wind-up swung the foot 42 cm past the plane, behind the support
    foot). The paper's design aimed +20 deg still keeps only the boxes apart: its follow-through
    passes 3.0 cm over the support toe at 0.92 s. evaluate.audit.feet_rule says so, checked against
    the same rule evaluated on MuJoCo's kinematics (the sole site's pose, the foot box in the sole
    frame); the gate of a directed check fails on it and the report says it, and passes the
    improved one. The straight stance keeps the rule, and a straight spec has none."""
    from kickverify.analytic import generate as generate_paper
    from kickverify.evaluate.audit import FEET_RULE_TOL, feet_rule
    from kickverify.reports.check import _feet_check
    from kickverify.study.compare import ANALYTIC, IMPROVED, Chain, feet_rule_notes
    from kickverify.task.scenario import FEET_MARGIN, foot_box

    spec, kick = left20
    assert feet_rule(robot, spec, kick.trajectory, step=1)[0] <= FEET_RULE_TOL
    assert _feet_check(robot, spec, kick.trajectory, "improved")[0].passed
    tr = generate_paper(robot, spec).trajectory
    past, when = feet_rule(robot, spec, tr)
    assert past == pytest.approx(0.0300, abs=5e-4) and when == pytest.approx(0.922, abs=0.01)
    sc, box = Scenario.of(robot, spec), foot_box(robot, robot.kick.sole)
    k = int(np.argmin(np.abs(tr.t - when)))
    m, d = _mj_state(robot, robot, tr.q[k])
    p, R = _site(m, d, robot.kick.sole)  # MuJoCo's world is the leg model's frame (test above)
    assert FEET_MARGIN - sc.feet_side((R @ box.T).T + p) == pytest.approx(past, abs=1e-6)
    still = type(tr)(**{**tr.__dict__, "q": np.tile(tr.q[0], (len(tr.t), 1))})
    assert feet_rule(robot, spec, still)[0] <= FEET_RULE_TOL
    assert feet_rule(robot, KickSpec(), tr) == (0.0, pytest.approx(float("nan"), nan_ok=True))
    gate = _feet_check(robot, spec, tr, "paper")
    assert len(gate) == 1 and not gate[0].passed and "3.0 cm" in gate[0].detail
    assert _feet_check(robot, KickSpec(), tr, "paper") == []
    notes = feet_rule_notes(Chain(robot=robot, spec=spec, trajectories={ANALYTIC: tr, IMPROVED: kick.trajectory}))
    assert len(notes) == 1 and "not a bound" in notes[0] and "paper design" in notes[0]


@pytest.mark.slow   # makes the -20 deg design (~40 s since the design keeps the feet rule)
def test_mirror_image(robot, left20):
    """-20 deg with the left foot is +20 deg with the right one, mirrored: the same swing, the
    turn's yaw and rolls negated, the same ball speed and distance."""
    spec, kick = left20
    _, other = aimed(robot, -20.0)
    assert other.exit_speed == pytest.approx(kick.exit_speed, rel=1e-9)
    assert other.distance == pytest.approx(kick.distance, rel=1e-9)
    for name, value in kick.turn.items():
        assert other.turn[name.replace("right", "left")] == pytest.approx(-value, abs=1e-9)
    a, b = kick.trajectory, other.trajectory
    assert np.allclose(a.t, b.t)
    sign = np.array([-1.0, -1.0, 1.0, 1.0, -1.0])  # yaw, roll, pitch, knee, ankle roll
    assert np.allclose(b.q, a.q * sign, atol=1e-9)


def test_outward_refusal(robot):
    with pytest.raises(SpecError, match="other leg"):
        generate(robot, KickSpec(kick_direction_deg=-20.0))


# ----------------------------------------------------------------------------- the paper's design, turned
@pytest.fixture(scope="module")
def paper20(robot):
    from kickverify.analytic import generate as generate_paper

    spec = KickSpec(kick_direction_deg=20.0)
    return spec, generate_paper(robot, spec), generate_paper(robot, KickSpec())


def test_paper_circle_turned_by_hand(robot, paper20):
    """The paper's kick aimed at +20 deg is its straight kick with the eq-(10) circle's plane turned
    by ψ about the vertical: the same θ_k and ω_k (I_l, and with it the times, from the turned
    impact pose), a turn before it and after it,
    and in the swing the sole on the vertical plane along d through the turned start (by hand:
    (p − p_0)·d⊥ = 0), its orientation turned by ψ; the toe's contact point at θ_l = 0 stands
    ball_distance behind the ball along d."""
    import pinocchio as pin

    from kickverify.analytic.joint import TURN_TIME

    spec, aimed_kick, straight = paper20
    assert aimed_kick.plan.theta_kick == pytest.approx(straight.plan.theta_kick, abs=1e-12)
    assert aimed_kick.plan.omega_kick == pytest.approx(straight.plan.omega_kick, abs=1e-12)
    tr = aimed_kick.trajectory
    assert tr.phase_labels == ["turn", "prepare", "swing", "continue", "return", "turn back"]
    assert tr.impact_time == pytest.approx(aimed_kick.plan.t_impact + TURN_TIME, abs=1e-12)
    # I_l is the full model's at the (turned) impact pose: close to the straight kick's, not equal
    assert aimed_kick.plan.inertia_leg == pytest.approx(straight.plan.inertia_leg, rel=0.05)
    leg = robot.leg_model()
    data = leg.pin_model.createData()
    sc = Scenario.of(robot, spec)
    swing = np.flatnonzero(np.asarray(tr.phase) == tr.phase_labels.index("swing"))
    start = np.flatnonzero(np.asarray(tr.phase) == tr.phase_labels.index("prepare"))[0]
    pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(tr.q[start]))
    p0 = np.array(data.oMf[leg.sole_id].translation)
    toe0 = np.array(data.oMf[leg.contact_id].translation)
    along = (sc.ball_centre - toe0) @ sc.direction
    assert along == pytest.approx(spec.ball_distance, abs=1e-6)
    assert abs((sc.ball_centre - toe0) @ sc.lateral_direction) < 1e-6
    for k in swing:
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(tr.q[k]))
        M = data.oMf[leg.sole_id]
        assert abs((np.array(M.translation) - p0) @ sc.lateral_direction) < 1e-7
        assert math.degrees(math.atan2(M.rotation[1, 0], M.rotation[0, 0])) == pytest.approx(20.0, abs=1e-5)


def test_paper_aimed_feet_apart_in_mujoco_and_replayed(robot, paper20):
    """MuJoCo's own geom distances keep the turned foot off the support foot all along, and the
    replayed ball leaves within 5 deg of the aim (measured -0.91 deg, 2.38 m); at ±45 deg the
    turned circle's start lies beyond the leg's reach: a one-line reach error."""
    from kickverify.analytic import generate as generate_paper
    from kickverify.sim.replay import replay

    spec, kick, _ = paper20
    tr = kick.trajectory
    m = robot.mj_model
    fromto = np.zeros(6)
    closest = min(mujoco.mj_geomDistance(m, _mj_state(robot, robot, tr.q[i])[1], g, h, 0.05, fromto)
                  for i in range(0, len(tr.t), 10)
                  for g in _collision_geoms(m, robot.kick.sole) for h in _collision_geoms(m, robot.kick.support))
    assert closest > 0.0
    res = replay(robot, tr, "fixed-trunk", spec=spec)
    assert res.valid_kick and abs(res.launch_direction_error_deg) < 5.0
    assert res.kick_distance_m == pytest.approx(2.377, rel=0.01)  # golden: README "Kick directions"
    with pytest.raises(SpecError, match="reach"):
        generate_paper(robot, KickSpec(kick_direction_deg=45.0))


@pytest.mark.slow   # three directed designs (~80 s); the straight property test stays in `make test`
@settings(max_examples=3, deadline=None, phases=[Phase.explicit, Phase.generate],
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(psi=st.floats(-45.0, 45.0).filter(lambda x: abs(x) > 1.0), distance=st.floats(0.16, 0.26))
def test_limits_and_aim_by_construction_over_random_directions(robot, psi, distance):
    """Any direction from -45 to 45 deg and a range of balls: the design either builds or says
    why in one line; a built kick keeps every actuator in its envelope and every joint in range
    (audited independently of the design's own check), aims the impact model's ball at ψ, and
    meets the ball away from the edge's ends."""
    from kickverify.evaluate.audit import audit

    spec = KickSpec(kick_direction_deg=psi, ball_distance=distance)
    leg = kicker(robot, spec)
    try:
        kick = generate(leg, spec, swing_law="line")
    except SpecError as exc:
        assert "\n" not in str(exc)
        return
    assert audit(leg, kick.trajectory).feasible
    assert kick.launch_direction_deg == pytest.approx(psi, abs=1e-3)
    sc = Scenario.of(leg, spec)
    assert abs(kick.trajectory.parameters["edge_offset"]) <= sc.half_width - EDGE_MARGIN + 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("psi", [20.0, -45.0])
def test_replayed_launch_direction(robot, psi):
    """Replayed with the trunk fixed, the ball leaves within 5 deg of the aim (measured: +0.02 deg
    at +20, +1.10 deg at -45) and the foot meets it at the planned speed (1 %). Golden figures of
    the README's "Kick directions" table."""
    from kickverify.sim.replay import replay

    spec, kick = aimed(robot, psi)
    res = replay(robot, kick.trajectory, "fixed-trunk", spec=spec)
    assert res.valid_kick
    assert abs(res.launch_direction_error_deg) < 5.0
    assert res.impact_foot_speed == pytest.approx(kick.trajectory.impact_foot_speed, rel=0.01)
    golden = {20.0: 3.441, -45.0: 2.506}[psi]
    assert res.kick_distance_m == pytest.approx(golden, rel=0.01)


def test_cli_direction(tmp_path):
    out = tmp_path / "k.npz"
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", "--design", "improved", "--direction", "-20",
                          "--swing-law", "line", "--json", "--out", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    f = json.loads(run.stdout)
    assert f["kicking_foot"] == "left_foot" and f["kick_direction_deg"] == -20.0
    assert f["launch_direction_deg"] == pytest.approx(-20.0, abs=1e-3)
    assert out.exists()
    for args, words in ((("--direction", "45"), "reach"),
                        (("--design", "improved", "--direction", "-20", "--leg", "robot"), "other leg"),
                        (("--design", "improved", "--direction", "60"), "kick_direction_deg")):
        run = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", *args], capture_output=True, text=True)
        assert run.returncode == 2 and words in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr


def test_the_vectorised_line_helpers_agree_with_the_pose_by_pose_ones(robot):
    """The search's batched forms (line_pose_array, clearances_along, ball_gap_on_line) against
    pose, the box's corners one by one and contact, on a turned and twisted line."""
    from kickverify.analytic.improved import _Leg

    spec = KickSpec(kick_direction_deg=20.0)
    sc = Scenario.of(robot, spec)
    legx = _Leg(robot)
    legx.theta_ref = legx.turn_pose_angle = 0.1
    legx.turn = legx.solve_turn(sc, 0.1, -0.1)
    legx.set_twist(sc, 0.4, -0.1, 0.1)
    thetas = np.linspace(-0.8, 0.3, 23)
    knees = -0.1 - 0.1 * thetas
    poses = legx.line_pose_array(thetas, knees)
    P, R = np.empty((len(thetas), 3)), np.empty((len(thetas), 3, 3))
    gap = legx.ball_gap_on_line(sc, -0.1, 0.1)
    for i, (th, k) in enumerate(zip(thetas, knees)):
        q = legx.pose(th, k)
        assert np.array_equal(poses[i], q)
        P[i], R[i] = legx.sole_pose(q)
        p = legx.contact(q, sc)
        assert gap(th) == pytest.approx(float(np.linalg.norm(sc.ball_centre - p)) - sc.ball.radius, abs=1e-15)
    floor, feet, ball = legx.clearances_along(P, R, sc)
    lo, hi = sc.kick_foot.min(axis=0), sc.kick_foot.max(axis=0)
    for i in range(len(thetas)):
        corners = np.array([P[i] + R[i] @ c for c in sc.kick_foot])  # the box, corner by corner
        assert floor[i] == pytest.approx(corners[:, 2].min() - legx.floor, abs=1e-14)
        assert feet[i] == pytest.approx(sc.feet_side(corners), abs=1e-14)
        # the ball's gap to the box: the distance from its centre to the nearest point of the box
        local = R[i].T @ (sc.ball_centre - P[i])
        nearest = np.array([min(max(x, a), b) for x, a, b in zip(local, lo, hi)])
        assert ball[i] == pytest.approx(float(np.linalg.norm(local - nearest)) - sc.ball.radius, abs=1e-14)
        assert legx.clearances(poses[i], sc) == pytest.approx((floor[i], feet[i], ball[i]), abs=1e-15)
    assert (feet < 0).any() and (feet > 0).any()  # the line crosses the feet rule: both signs compared
