"""New robots without surgery (issue 16): humanoid URDFs from example-robot-data load as they are
(zero-mass sensor links, COLLADA meshes, overlapping collision meshes), get sane kick defaults,
stand on one leg with balance gains from their own model, and run the whole chain.

The examples are examples/talos.toml (PAL TALOS, 90 kg) and examples/romeo.toml (Aldebaran Romeo,
41 kg), beside examples/g1.toml and the built-in OP2X; examples/README.md records every figure.
"""

import math
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import mujoco
import numpy as np
import pytest

from kickverify.errors import RobotFileError, SpecError
from kickverify.robot import collisions, load_robot
from kickverify.robot.collada import collada_vertices
from kickverify.robot.loader import _check_urdf_masses
from kickverify.spec import KickSpec

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TALOS, ROMEO, G1 = (str(EXAMPLES / n) for n in ("talos.toml", "romeo.toml", "g1.toml"))


def _erd(rel):
    from importlib import metadata

    return Path(metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots/" + rel))


@pytest.fixture(scope="module")
def talos():
    return load_robot(TALOS)


@pytest.fixture(scope="module")
def romeo():
    return load_robot(ROMEO)


# ------------------------------------------------------------------------------ 1. masses
URDF_CHAIN = """<robot name="t">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><inertial><mass value="{arm}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="camera"><inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"><inertial><mass value="{tool}"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="cam" type="fixed"><parent link="base"/><child link="camera"/></joint>
  <joint name="fix" type="fixed"><parent link="arm"/><child link="tool"/></joint>
</robot>"""


def _masses(arm, tool):
    import xml.etree.ElementTree as ET

    return _check_urdf_masses(ET.fromstring(URDF_CHAIN.format(arm=arm, tool=tool)), Path("t.urdf"))


def test_zero_mass_links_on_fixed_joints_merge():
    assert _masses(1.0, 0.5) == ["camera"]          # the sensor frame: merged, and named
    assert _masses(0.0, 0.5) == ["camera"]          # a massless moving link carrying a fixed mass: fine


def test_moving_massless_link_names_link_and_fix():
    with pytest.raises(RobotFileError) as info:
        _masses(0.0, 0.0)
    msg = str(info.value)
    assert "link arm moves on revolute joint j1" in msg and "<inertial>" in msg and "make j1 fixed" in msg
    assert "\n" not in msg


def test_real_urdf_with_moving_massless_fingers_is_refused(tmp_path):
    # example-robot-data's full Romeo: its finger links move on revolute joints with mass 0
    path = tmp_path / "romeo_full.toml"
    path.write_text(Path(ROMEO).read_text().replace("romeo_small.urdf", "romeo.urdf"))
    with pytest.raises(RobotFileError, match=r"link \w*(Finger|Thumb)\w*Link moves on revolute joint"):
        load_robot(path)


def test_talos_loads_unedited(talos):
    # the four rgbd sensor frames with an explicit zero-mass <inertial> (the first error)
    assert "rgbd_depth_frame" in talos.notes[0] and "merged into their parents" in talos.notes[0]
    # both engines agree on the mass (90.27 kg: example-robot-data's TALOS reduced)
    assert talos.total_mass() == pytest.approx(float(sum(talos.mj_model.body_mass)), rel=1e-9)
    assert talos.total_mass() == pytest.approx(90.272, abs=1e-3)
    assert talos.nq == 32


def test_sole_frame_above_the_foot_geometry_gets_a_note(tmp_path):
    # TALOS's URDF sole frame sits 0.4 mm above its foot mesh (z = -0.107 against -0.1074 m)
    path = tmp_path / "talos.toml"
    path.write_text(Path(TALOS).read_text().replace('sole = "right_sole" ', 'sole = "right_sole_link" ', 1))
    notes = [n for n in load_robot(path).notes if "mm above the lowest point" in n]
    assert len(notes) == 1 and notes[0].startswith("[kick] sole = right_sole_link is 0.4 mm above")
    assert not [n for n in load_robot("op2x").notes if "mm above" in n]


# ------------------------------------------------------------------------------ COLLADA meshes
DAE = """<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="{unit}"/><up_axis>{up}</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="6">0 0 0 1 2 3</float_array>
      <technique_common><accessor source="#pa" count="2" stride="3"/></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n">
    <translate>10 0 0</translate><scale>2 2 2</scale><instance_geometry url="#g"/>
  </node></visual_scene></library_visual_scenes>
</COLLADA>"""


@pytest.mark.parametrize("up, unit, expected", [
    ("Z_UP", "1", [[10, 0, 0], [12, 4, 6]]),                 # p' = T (S p): translate after scale
    ("Z_UP", "0.01", [[0.1, 0, 0], [0.12, 0.04, 0.06]]),
    ("Y_UP", "1", [[10, 0, 0], [12, -6, 4]]),                # (x, y, z) -> (x, -z, y)
])
def test_collada_vertices_by_hand(tmp_path, up, unit, expected):
    path = tmp_path / "m.dae"
    path.write_text(DAE.format(up=up, unit=unit))
    np.testing.assert_allclose(collada_vertices(path), expected, atol=1e-12)


def test_romeo_collada_collision_meshes(romeo):
    # COLLADA collision meshes reach MuJoCo as vertex clouds (convex hulls): the right foot's
    # (RAnkleRoll.dae, scaled by its node) reaches its sole 0.9 mm above the URDF's r_sole frame
    m = romeo.mj_model
    foot = m.body("r_ankle").id
    meshes = [g for g in range(m.ngeom) if m.geom_bodyid[g] == foot and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert meshes
    v = collada_vertices(_erd("romeo_description/meshes/V1/collision/RAnkleRoll.dae"))
    assert v[:, 2].min() == pytest.approx(-0.0675, abs=5e-4)
    assert any("balances it" in n for n in romeo.notes)  # RShoulderYawLink's inertia violates A + B >= C


# ------------------------------------------------------------------------------ 2. self-collision
MJCF = """<mujoco><worldbody>
  <body name="a" pos="0 0 1"><freejoint/><geom type="box" size="0.1 0.1 0.1"/>
    <body name="b" pos="0 0 -0.15"><joint name="jb" type="hinge" axis="0 1 0" range="-1 1"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.05" size="0.01"/>
      <body name="c" pos="0 0 0"><joint name="jc" type="hinge" axis="1 0 0" range="-1 1"/>
        <geom type="sphere" size="0.06"/></body></body>
    <body name="d" pos="0.4 0 0"><joint name="jd" type="hinge" axis="0 0 1" range="-1 1"/>
      <geom type="box" size="0.02 0.02 0.02" pos="0 0.2 0"/></body>
    <body name="g" pos="0.4 0 0"><joint name="jg" type="hinge" axis="0 0 1" range="-1 1"/>
      <body name="e" pos="0 0.23 0"><geom type="box" size="0.03 0.03 0.03"/></body></body>
  </body></worldbody></mujoco>"""


def _spec():
    return mujoco.MjSpec.from_string(MJCF)


def _decide(**settings):
    tree = ["jb", "jc", "jd", "jg"]
    lower, upper = np.array([-1.0, -1.0, -1.0, 0.0]), np.array([1.0, 1.0, 1.0, 0.0])  # jg held at 0
    s = collisions.CollisionSettings(**settings)
    stance = np.array([0.0, 0.0, 0.8, 0.0])  # d clear of e in the stance
    poses = collisions.sample_poses(np.eye(4), lower, upper, stance, s.samples)
    return collisions.decide(_spec, tree, poses, s, Path("t.toml"))


def test_overlapping_non_adjacent_links_are_found_and_excluded():
    found = _decide()
    # a and c are two apart (b between) and overlap in every pose: MuJoCo does not filter them
    assert ("a", "c") in found.in_stance and found.sampled[("a", "c")] == 1.0
    assert ("a", "c") in found.excluded
    # d's box meets e's (e is fixed on g: the pair is d-g) in about a quarter of the poses: a
    # collision of some poses, not of the mechanism, so it stays in
    assert ("d", "g") not in found.excluded and ("d", "g") not in found.in_stance
    notice = found.notice()
    assert notice.startswith("self-collision: 1 pair(s)") and "a-c" in notice and "\n" not in notice
    # the exclusion holds in the compiled model: no a-c contact left
    m = collisions.exclusion_builder(_spec, found.excluded)().compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    assert ("a", "c") not in collisions.touching_pairs(m, d)
    m0 = _spec().compile()
    d0 = mujoco.MjData(m0)
    mujoco.mj_kinematics(m0, d0)
    assert ("a", "c") in collisions.touching_pairs(m0, d0)


def test_sampled_share_matches_the_geometry():
    # d's box (half-size 0.02, 0.2 m from jd's z axis) overlaps e's (half-size 0.03, 0.23 m from
    # it, fixed on g) while their x-extents overlap, |0.2 sin jd| < 0.05 (corners aside): |jd| <
    # asin(0.25) = 0.253 rad, about 25 % of the uniform ±1 rad range; counted on a fine grid here
    found = _decide(fraction=0.01)
    share = found.sampled[("d", "g")]
    m = _spec().compile()
    d = mujoco.MjData(m)
    grid = np.linspace(-1, 1, 2001)
    hits = 0
    for q in grid:
        d.qpos[:] = m.qpos0
        d.qpos[m.jnt_qposadr[m.joint("jd").id]] = q
        mujoco.mj_kinematics(m, d)
        hits += ("d", "g") in collisions.touching_pairs(m, d)
    assert share == pytest.approx(hits / len(grid), abs=0.07)   # 200 samples: SD ≈ 0.03
    assert hits / len(grid) == pytest.approx(math.asin(0.25), abs=0.03)


def test_collisions_table_exclude_and_include():
    found = _decide(include=(("c", "a"),), exclude=(("e", "d"),))   # e stands for g, the body it is fixed on
    assert ("a", "c") not in found.excluded and found.kept == (("a", "c"),)
    assert ("d", "g") in found.excluded and ("d", "g") in found.from_file
    assert "kept by [collisions] include: a-c" in found.notice()
    with pytest.raises(RobotFileError, match="not a link"):
        _decide(exclude=(("a", "nope"),))


@pytest.mark.parametrize("table, needle", [
    ({"exclude": [["a"]]}, "pairs"), ({"exclude": [["a", "a"]]}, "twice"), ({"fraction": 0}, "fraction"),
    ({"samples": -1}, "samples"), ({"detect": "yes"}, "detect"), ({"other": 1}, "unknown key"),
])
def test_collisions_table_errors(table, needle):
    with pytest.raises(RobotFileError, match=needle):
        collisions.settings_from_table(table, Path("r.toml"))


def test_talos_pairs_found_from_the_robot(talos):
    # the overlaps: hip-yaw housing and thigh, shank and foot, the two wrist links; and
    # pelvis and upper torso (in most poses)
    expected = {("leg_left_1_link", "leg_left_3_link"), ("leg_right_1_link", "leg_right_3_link"),
                ("leg_left_4_link", "leg_left_6_link"), ("leg_right_4_link", "leg_right_6_link"),
                ("arm_left_5_link", "arm_left_7_link"), ("arm_right_5_link", "arm_right_7_link"),
                ("base_link", "torso_2_link")}
    assert set(talos.self_collisions.excluded) == expected
    assert talos.summary()["excluded_collision_pairs"] == [list(p) for p in sorted(expected)]
    # the built-in OP2X and the G1 have none: their models are unchanged
    assert load_robot("op2x").self_collisions.excluded == ()


# ------------------------------------------------------------------------------ 4. defaults
def test_default_omega_lowered_to_fit_the_ranges_and_said(talos):
    from kickverify.analytic import joint

    kick = joint.generate(talos, KickSpec())
    used = kick.defaults_used["omega_kick"]
    assert used.startswith("LOWERED to") and "the default 0.85 x no-load speed" in used
    omega = kick.plan.omega_kick
    omega_max, tau_env = joint.hip_envelope(talos.leg_model())
    assert omega < 0.85 * omega_max
    assert kick.plan.torque_hip == pytest.approx(tau_env(omega))     # τ_h: the envelope at that ω_k
    # the largest: a little faster leaves the ranges (the bisection's other end)
    setup = joint._setup(talos, KickSpec(), omega * (1 + 5 * joint.OMEGA_FIT_REL_TOL))
    assert joint._check_circle(setup, KickSpec()) is not None
    # an explicit omega_kick is never changed: its failure is raised
    with pytest.raises(SpecError, match="joint limit"):
        joint.generate(talos, KickSpec(omega_kick=0.85 * omega_max))


def test_hip_range_error_in_joint_coordinates():
    from kickverify.analytic import joint

    g1 = load_robot(G1)
    leg = g1.leg_model()
    omega_max, _ = joint.hip_envelope(leg)
    with pytest.raises(SpecError) as info:
        joint.generate(g1, KickSpec(omega_kick=0.85 * omega_max))
    msg = str(info.value)
    # θ_pre of the backswing, and the hip pitch angle it needs: q = q_stance + s θ (s = -1)
    theta = float(msg.split("theta_pre (the backswing, eq 3) = ")[1].split(" rad")[0])
    q = float(msg.split("right_hip_pitch_joint at ")[1].split(" rad")[0])
    assert q == pytest.approx(-0.3 - theta, abs=2e-2 * abs(theta))
    i = leg.index("right_hip_pitch_joint")
    assert f"[{leg.lower[i]:.4g}, {leg.upper[i]:.4g}] rad" in msg
    assert "theta_range" not in msg


# ------------------------------------------------------------------------------ 3. balance gains
def test_balance_gains_from_the_model():
    from kickverify.sim import balance

    g1 = load_robot(G1)
    g = balance.balance_gains(g1)
    m = float(sum(g1.mj_model.body_mass))                  # MuJoCo's mass: an independent sum
    kp = {a.joint: a.kp for a in g1.actuators}
    assert g.sagittal == "ankle" and g1.joint_names[g.sagittal_joint] == "left_ankle_pitch_joint"
    assert g1.joint_names[g.lateral_joint] == "left_ankle_roll_joint"
    assert g.k_com_lateral == pytest.approx(balance.K_DCM * m * 9.81 / kp["left_ankle_roll_joint"], rel=1e-9)
    assert g.k_com_sagittal == pytest.approx(balance.K_DCM * m * 9.81 / kp["left_ankle_pitch_joint"], rel=1e-9)
    # the foot: the G1's four 5 mm sole spheres at x = -0.05 and 0.12, |y| <= 0.03 (left foot),
    # relative to left_sole at x = 0.035
    np.testing.assert_allclose(g.patch, (-0.085, 0.085, -0.03, 0.03), atol=1e-6)
    # the shift: T = sqrt(10 D / (sqrt(3) ω² ρ w)), ω² = g / z_c
    com = g1.centre_of_mass(g1.stance_configuration())
    sole = g1.frame_position("left_sole", g1.stance_configuration())
    D, w = abs(sole[1] - com[1]), 0.03
    T = math.sqrt(10 * D / (math.sqrt(3) * (9.81 / com[2]) * balance.SHIFT_ZMP_MARGIN * w))
    assert g.shift_s == pytest.approx(T, abs=1e-3)
    # the lean is kept inside the G1's ±0.2618 rad ankle roll range
    assert abs(g.phi) <= 0.2618 - balance.LEAN_MARGIN + 1e-9 and "kept" in g.source["phi"]


def test_balance_table_overrides_and_op2x_keeps_its_hand_gains(tmp_path):
    from kickverify.sim import balance

    g = balance.balance_gains(load_robot("op2x"))
    assert (g.k_com_lateral, g.k_com_sagittal, g.shift_s, g.track_shift) == (3.0, 3.0, 0.8, False)
    assert g.sagittal == "hip" and g.source["k_com_lateral"] == "robot file [balance]"
    path = tmp_path / "g1.toml"
    path.write_text(Path(G1).read_text() + "\n[balance]\nk_dcm = 2.0\nshift_s = 2.5\n")
    g2 = balance.balance_gains(load_robot(path))
    assert g2.shift_s == 2.5 and g2.k_dcm == 2.0
    assert g2.k_com_lateral == pytest.approx(balance.balance_gains(load_robot(G1)).k_com_lateral * 2 / 3)
    for bad, needle in (("k_dcm = -1", "must be positive"), ("sagittal = 'knee'", "sagittal"), ("wobble = 1", "unknown key")):
        path.write_text(Path(G1).read_text() + f"\n[balance]\n{bad}\n")
        with pytest.raises(RobotFileError, match=needle):
            load_robot(path)


# ------------------------------------------------------------------------------ 2. replay flags
def hold_trajectory(robot, seconds, rate=100.0):
    """A 'kick' that holds the kicking leg in the stance: to stand, and to never touch the ball."""
    from kickverify.sim.replay import gravity_torque
    from kickverify.trajectory import KickTrajectory

    t = np.arange(int(round(seconds * rate)) + 1) / rate
    cols = [robot.index(j) for j in robot.kick.joints]
    q = np.tile(robot.stance[cols], (len(t), 1))
    tau = np.tile(gravity_torque(robot, robot.stance)[cols], (len(t), 1))
    z = np.zeros_like(q)
    return KickTrajectory(t=t, joint_names=list(robot.kick.joints), q=q, v=z, a=z, tau=tau,
                          phase=np.zeros(len(t), int), phase_labels=["hold"], phase_boundaries=[0.0, float(t[-1])],
                          impact_time=float("nan"), impact_foot_speed=float("nan"), source="hold",
                          robot=robot.name, parameters={})


def test_replay_that_never_touches_the_ball_says_so(op2x):
    from kickverify.sim.replay import replay
    from kickverify.study.compare import replay_notes

    r = replay(op2x, hold_trajectory(op2x, 0.3), "fixed-trunk", max_time=0.2)
    assert not r.foot_touched_ball and not r.valid_kick
    assert r.problems[0].startswith("the kicking foot never touched the ball")
    d = r.to_dict()
    assert d["foot_touched_ball"] is False and d["problems"] == r.problems[0] and d["self_contact_at_kick"] == ""
    notes = replay_notes(types.SimpleNamespace(replays={("analytic", "fixed-trunk"): r}))
    assert notes[0].startswith("**Replay analytic, fixed-trunk: NOT A KICK.** The kicking foot never touched")


def test_robot_in_self_contact_at_the_kick_says_so(tmp_path):
    from kickverify.analytic import joint
    from kickverify.sim.replay import replay

    # keep the kicking leg's shank-foot overlap in: the robot is in contact with itself
    path = tmp_path / "talos.toml"
    path.write_text(Path(TALOS).read_text() + '\n[collisions]\ninclude = [["leg_right_4_link", "leg_right_6_link"]]\n')
    robot = load_robot(path)
    assert ("leg_right_4_link", "leg_right_6_link") not in robot.self_collisions.excluded
    kick = joint.generate(robot, KickSpec())
    r = replay(robot, kick.trajectory, "fixed-trunk", max_time=0.5)
    assert "leg_right_4_link-leg_right_6_link" in r.self_contact_at_kick
    assert any(p.startswith("the robot was in contact with itself when the kick started") for p in r.problems)


def test_percentages_only_against_a_positive_baseline():
    from kickverify.reports.report import summary_table

    rows = [dict(key="d", label="distance", unit="m", values={"analytic": 0.28, "improved": 0.3, "distance": 0.0},
                 optimal="distance", ratio=None),
            dict(key="s", label="speed", unit="m/s", values={"analytic": 1.0, "improved": 1.0, "distance": 2.0},
                 optimal="distance", ratio=0.5)]
    table = summary_table(rows)
    assert table[1][-2:] == ["–", "–"]
    assert table[2][-2:] == ["0.500 (vs distance)", "0.500 (vs distance)"]


# ------------------------------------------------------------------------------ 3, 6. end to end
@pytest.mark.slow
@pytest.mark.parametrize("toml", ["op2x", G1, TALOS, ROMEO], ids=["op2x", "g1", "talos", "romeo"])
def test_stands_on_one_leg_five_seconds(toml):
    from kickverify.sim.replay import replay

    robot = load_robot(toml)
    r = replay(robot, hold_trajectory(robot, 5.0), "standing", max_time=0.1)
    assert not r.fell and r.max_trunk_tilt_deg < 6.0 and r.support_slip_m < 0.02, (
        r.max_trunk_tilt_deg, r.support_slip_m)


@pytest.mark.slow
@pytest.mark.parametrize("toml", [G1, TALOS, ROMEO], ids=["g1", "talos", "romeo"])
def test_survives_a_kick_at_half_the_default_speed(toml):
    from kickverify.analytic import joint
    from kickverify.sim.replay import replay

    robot = load_robot(toml)
    default = joint.generate(robot, KickSpec()).plan.omega_kick
    kick = joint.generate(robot, KickSpec(omega_kick=0.5 * default))
    r = replay(robot, kick.trajectory, "standing")
    assert r.valid_kick and not r.fell, (r.problems, r.max_trunk_tilt_deg)
    assert r.kick_distance_m > 0.1


@pytest.mark.slow
@pytest.mark.parametrize("toml", [TALOS], ids=["talos"])  # Romeo's own run: examples/README.md (suite time)
def test_end_to_end(toml):
    """load, analytic, solve (10 knots, refined as the solver needs), replay: no URDF edited (the
    standing replays are the two tests above)."""
    from kickverify import ocp
    from kickverify.analytic import joint
    from kickverify.sim.replay import replay

    robot = load_robot(toml)
    kick = joint.generate(robot, KickSpec())
    best = ocp.solve(robot, KickSpec(), knots=10, starts=("analytic",))
    assert best.stats.status == "Solve_Succeeded"
    # the optimum is at least as fast at the foot as the analytic plan it started from
    assert best.trajectory.impact_foot_speed >= kick.trajectory.impact_foot_speed
    r = replay(robot, kick.trajectory, "fixed-trunk", max_time=5.0)
    assert r.valid_kick, r.problems
    assert r.impact_foot_speed == pytest.approx(kick.trajectory.impact_foot_speed, rel=0.15)
    # the optimum's replay is a kick too; its foot falls short of the plan (TALOS: 3.0 of 6.7 m/s):
    # the OCP keeps the sole and contact frames above the floor, not the foot's corners, and the
    # pitched foot's toe drags on the floor in MuJoCo (examples/README.md)
    r = replay(robot, best.trajectory, "fixed-trunk", max_time=5.0)
    assert r.valid_kick, r.problems
