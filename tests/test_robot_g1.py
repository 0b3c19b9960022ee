"""The Unitree G1 example (examples/g1.toml, URDF from the example-robot-data wheel) and the loader
features it needs: descriptions inside installed packages, extra frames, URDF meshes for MuJoCo.

The engine-agreement checks (mass, CoM, mass matrix, gravity, bias, contact point and Jacobian)
run for the G1 in tests/test_robot_engines.py, parametrized over robots."""

import json
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from kickverify.errors import RobotFileError, SpecError
from kickverify.robot import load_robot
from conftest import hold_stance

ROOT = Path(__file__).resolve().parents[1]
G1_TOML = ROOT / "examples" / "g1.toml"
G1_SPEC = ROOT / "examples" / "g1_spec.toml"
OP2X_TOML = ROOT / "kickverify" / "robot" / "op2x" / "op2x.toml"


@pytest.fixture(scope="module")
def g1():
    return load_robot(G1_TOML)


def urdf_limits(path):
    out = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") == "revolute" and limit is not None:
            out[joint.get("name")] = {k: float(limit.get(k)) for k in ("lower", "upper", "effort", "velocity")}
    return out


def frame_sites_agree(robot, names, n_configs=20, seed=7):
    """Worst distance (m) between each Pinocchio frame and the MuJoCo site of the same name."""
    rng = np.random.default_rng(seed)
    pm, pd = robot.pin_model, robot.pin_model.createData()
    mm, md = robot.mj_model, mujoco.MjData(robot.mj_model)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    worst = 0.0
    for _ in range(n_configs):
        q = rng.uniform(lo, hi)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        pos = rng.uniform(-0.5, 0.5, 3)
        pin.framesForwardKinematics(pm, pd, robot.pin_configuration(q, pos, quat) if robot.floating else robot.pin_configuration(q))
        md.qpos[:] = robot.mj_qpos(q, pos, np.roll(quat, 1)) if robot.floating else robot.mj_qpos(q)
        mujoco.mj_kinematics(mm, md)
        for name in names:
            site = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, name)
            assert site >= 0, f"no MuJoCo site {name}"
            oMf = pd.oMf[pm.getFrameId(name)]
            worst = max(worst, np.linalg.norm(oMf.translation - md.site_xpos[site]))
            worst = max(worst, np.linalg.norm(oMf.rotation - md.site_xmat[site].reshape(3, 3)))
    return worst


# ------------------------------------------------------------------------------------ the model
def test_g1_loads_from_the_installed_package(g1):
    assert g1.name == "g1"
    assert g1.floating and g1.dof == 35 and g1.nq == 29
    assert "site-packages" in str(g1.description) and g1.description.name == "g1_29dof_rev_1_0.urdf"
    assert g1.total_mass() == pytest.approx(33.34114202, abs=1e-9)  # sum of the URDF's link masses
    # the free-flyer root is the same joint in both engines, and so are the 29 tree joints
    assert g1.pin_model.names[1] == "root_joint"
    assert mujoco.mj_id2name(g1.mj_model, mujoco.mjtObj.mjOBJ_JOINT, 0) == "root_joint"
    assert g1.mj_model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    mj_joints = {mujoco.mj_id2name(g1.mj_model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, g1.mj_model.njnt)}
    assert mj_joints == set(g1.tree_joints) and len(g1.tree_joints) == 29


def test_g1_limits_and_actuators_come_from_the_urdf(g1):
    limits = urdf_limits(g1.description)
    assert set(limits) == set(g1.joint_names)
    for i, name in enumerate(g1.joint_names):
        assert g1.lower[i] == pytest.approx(limits[name]["lower"])
        assert g1.upper[i] == pytest.approx(limits[name]["upper"])
        assert g1.velocity_limit[i] == pytest.approx(limits[name]["velocity"])
    assert {a.joint for a in g1.actuators} == set(g1.joint_names)  # every joint is driven
    for a in g1.actuators:
        assert a.motors == 1
        assert a.stall_torque == pytest.approx(limits[a.joint]["effort"])
        assert a.no_load_speed == pytest.approx(limits[a.joint]["velocity"])
        assert a.armature > 0


def test_g1_kick_leg_and_frames(g1):
    leg = g1.kick
    assert leg.joints == ("right_hip_pitch_joint", "right_hip_roll_joint", "right_hip_yaw_joint",
                          "right_knee_joint", "right_ankle_pitch_joint", "right_ankle_roll_joint")
    assert leg.hip_forward_sign == -1
    # the TOML's frames exist in both engines at the same place
    assert frame_sites_agree(g1, ["right_toe", "right_sole", "left_toe", "left_sole"]) < 1e-12
    # stance: soles flat on the floor, the toe ahead of the sole and above the floor
    q = g1.stance_configuration()
    pm, pd = g1.pin_model, g1.pin_model.createData()
    pin.framesForwardKinematics(pm, pd, q)
    for sole in ("right_sole", "left_sole"):
        oMf = pd.oMf[pm.getFrameId(sole)]
        assert abs(oMf.translation[2]) < 1e-12
        assert np.allclose(oMf.rotation, np.eye(3), atol=1e-12)
    toe = np.array(pd.oMf[pm.getFrameId("right_toe")].translation)
    sole = np.array(pd.oMf[pm.getFrameId("right_sole")].translation)
    assert toe[0] - sole[0] == pytest.approx(0.105) and toe[2] == pytest.approx(0.015)
    # positive hip pitch swings the foot backwards (hence hip_forward_sign = -1)
    q2 = g1.pin_configuration(g1.stance + 0.1 * np.eye(g1.nq)[g1.index("right_hip_pitch_joint")], q[:3])
    pin.framesForwardKinematics(pm, pd, q2)
    assert pd.oMf[pm.getFrameId("right_toe")].translation[0] < toe[0]


def test_g1_stands_one_second_with_pd(g1):
    d, dz, worst_tilt, saturated, warnings = hold_stance(g1, 1.0)
    m = g1.mj_model
    assert not warnings, warnings
    assert saturated == 0
    assert abs(dz) < 0.02, f"pelvis moved {dz:+.4f} m"
    assert worst_tilt < 5.0, f"tilt {worst_tilt:.2f} deg"
    feet = [m.body(f"{s}_ankle_roll_link").id for s in ("left", "right")]
    on_floor = {m.geom_bodyid[c.geom2] if m.geom_bodyid[c.geom1] == 0 else m.geom_bodyid[c.geom1] for c in d.contact[:d.ncon]}
    assert on_floor == set(feet)  # only the feet touch the floor


def test_g1_robot_show_json():
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "robot", "show", str(G1_TOML), "--json"],
                         capture_output=True, text=True, check=True)
    data = json.loads(run.stdout)
    assert data["name"] == "g1" and data["dof"] == 35
    assert data["total_mass_kg"] == pytest.approx(33.341, abs=1e-3)
    hip = next(j for j in data["joints"] if j["name"] == "right_hip_pitch_joint")
    assert hip["torque_limit"] == pytest.approx(88.0) and hip["velocity_limit"] == pytest.approx(32.0)
    assert 0.5 < data["leg_inertia_hip_kgm2"] < 1.5


def test_g1_analytic_kick():
    from kickverify.analytic import generate
    from kickverify.spec import KickSpec, load_spec

    robot = load_robot(G1_TOML)
    # 0.85 of the hip's 32 rad/s no-load speed leaves 15 % of the stall torque on the envelope:
    # the swing would need tens of radians. Given explicitly, that ω_k is an error ...
    with pytest.raises(SpecError, match="theta_pre"):
        generate(robot, KickSpec(omega_kick=0.85 * 32.0))
    # ... left to the defaults, ω_k is lowered to the largest that fits, and said (issue 16)
    fitted = generate(robot, KickSpec())
    assert fitted.defaults_used["omega_kick"].startswith("LOWERED")
    assert fitted.figures()["omega_kick"] == pytest.approx(9.6, abs=0.1)
    kick = generate(robot, load_spec(G1_SPEC))
    traj = kick.trajectory
    leg = robot.leg_model()
    q = np.asarray(traj.q)
    assert np.all(q >= leg.lower - 1e-9) and np.all(q <= leg.upper + 1e-9)
    figures = kick.figures()
    assert figures["omega_kick"] == pytest.approx(9.6)
    assert figures["impact_foot_speed"] > 3.0


# ------------------------------------------------------------------------------------ loader features
G1_HEAD = 'description_package = "example-robot-data"'


def g1_with(tmp_path, old, new):
    text = G1_TOML.read_text()
    assert old in text
    path = tmp_path / "g1.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("old, new, needle", [
    (G1_HEAD, 'description_package = "no-such-robot-package"', "not installed"),
    ('urdf/g1_29dof_rev_1_0.urdf"', 'urdf/g1_nope.urdf"', "is not a file of the installed example-robot-data"),
    ('parent = "right_ankle_roll_link", position = [0.14', 'parent = "right_big_toe_link", position = [0.14', "right_big_toe_link"),
    ('position = [0.14, 0.0, -0.02] }     #', 'position = [0.14, 0.0] }     #', "list of 3 numbers"),
    ("right_toe = { parent", "right_ankle_roll_link = { parent", "already has a frame"),
    ('right_toe = { parent = "right_ankle_roll_link",', 'right_toe = { parent = "right_ankle_roll_link", size = 1,', "unknown key"),
])
def test_bad_package_or_frame_one_line(tmp_path, old, new, needle):
    with pytest.raises(RobotFileError) as info:
        load_robot(g1_with(tmp_path, old, new))
    assert needle in str(info.value)
    assert "\n" not in str(info.value)


def test_missing_package_cli_exit_2(tmp_path):
    path = g1_with(tmp_path, G1_HEAD, 'description_package = "no-such-robot-package"')
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "robot", "show", str(path)], capture_output=True, text=True)
    assert run.returncode == 2 and run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "not installed" in lines[0] and "Traceback" not in run.stderr


def test_frames_on_an_mjcf_robot(tmp_path):
    """[frames] works for MJCF descriptions too: a rotated heel frame on the OP2X's foot."""
    text = OP2X_TOML.read_text().replace('description = "op2x.xml"', f'description = "{OP2X_TOML.parent / "op2x.xml"}"')
    text += '\n[frames]\nright_heel = { parent = "right_foot", position = [-0.1, 0.01, -0.05], rpy = [0.1, -0.2, 0.3] }\n'
    path = tmp_path / "op2x.toml"
    path.write_text(text)
    robot = load_robot(path)
    assert frame_sites_agree(robot, ["right_heel", "right_toe"]) < 1e-12


def binary_stl(path):
    """A tetrahedron as a binary STL (MuJoCo reads binary STL only)."""
    import struct

    v = [(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    data = bytearray(b"\0" * 80) + struct.pack("<I", len(faces))
    for f in faces:
        data += struct.pack("<3f", 0, 0, 0)
        for i in f:
            data += struct.pack("<3f", *v[i])
        data += struct.pack("<H", 0)
    path.write_bytes(bytes(data))


def two_link_urdf(mesh_uri):
    """A fixed-base leg: hip (revolute) -> shank, a foot link on a fixed, rotated joint (MuJoCo
    fuses it into the shank), a mesh collision on the shank."""
    inertial = '<inertial><origin xyz="0.01 0 -0.1"/><mass value="{m}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/></inertial>'
    return textwrap.dedent(f"""\
        <robot name="twolink">
          <link name="base">{inertial.format(m=2.0)}</link>
          <link name="shank">{inertial.format(m=1.0)}
            <collision><geometry><mesh filename="{mesh_uri}"/></geometry></collision></link>
          <link name="foot">{inertial.format(m=0.5)}</link>
          <joint name="hip" type="revolute"><parent link="base"/><child link="shank"/>
            <origin xyz="0 0.05 -0.1" rpy="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint>
          <joint name="knee" type="revolute"><parent link="shank"/><child link="foot_carrier"/>
            <origin xyz="0 0 -0.2"/><axis xyz="0 1 0"/><limit lower="0" upper="2" effort="10" velocity="5"/></joint>
          <link name="foot_carrier">{inertial.format(m=0.3)}</link>
          <joint name="foot_fixed" type="fixed"><parent link="foot_carrier"/><child link="foot"/>
            <origin xyz="0.02 0 -0.2" rpy="0 0.3 0.2"/></joint>
        </robot>
        """)


def test_urdf_package_meshes_and_fused_link_frames(tmp_path):
    """package:// meshes resolve to a folder above the URDF; a [kick] frame on a link that MuJoCo
    fuses away (fixed joint) becomes a site at the same place; masses agree."""
    pkg = tmp_path / "ws" / "twolink_description"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    binary_stl(pkg / "meshes" / "shank.stl")
    (pkg / "urdf" / "twolink.urdf").write_text(two_link_urdf("package://twolink_description/meshes/shank.stl"))
    toml = tmp_path / "twolink.toml"
    toml.write_text(textwrap.dedent(f"""\
        [robot]
        description = "{pkg / 'urdf' / 'twolink.urdf'}"
        base = "fixed"
        [frames]
        toe = {{ parent = "foot", position = [0.1, 0, -0.02], rpy = [0, 0.1, 0] }}
        [[actuators]]
        joint = "hip"
        stall_torque = 10
        no_load_speed = 5
        [kick]
        leg = ["hip", "knee"]
        hip_pitch = "hip"
        foot = "foot_carrier"
        sole = "foot"
        contact = "toe"
        support = "base"
        """))
    robot = load_robot(toml)
    assert robot.mj_model.nmesh == 1
    # moving masses agree (MuJoCo fuses the fixed base into its world body and drops its mass)
    moving = sum(inertia.mass for inertia in robot.pin_model.inertias[1:])
    assert moving == pytest.approx(1.8) and robot.mj_model.body_mass[1:].sum() == pytest.approx(moving, rel=1e-12)
    assert frame_sites_agree(robot, ["foot", "toe"]) < 1e-12

    (pkg / "urdf" / "twolink.urdf").write_text(two_link_urdf("package://missing_description/meshes/shank.stl"))
    with pytest.raises(RobotFileError, match="mesh package://missing_description/meshes/shank.stl not found"):
        load_robot(toml)


def test_rerooted_g1_keeps_every_joint_limit(g1):
    """Pinocchio 4 keeps lower and upper velocity and effort limits beside the symmetric ones: the
    re-rooted model copies them all by joint (left at their default, the lower velocity limit
    was above the upper one and buildReducedModel refused the model: no standing OCP on the G1)."""
    from kickverify.ocp.standing import standing_model
    from kickverify.robot.reroot import reroot

    m = g1.pin_model
    new, _ = reroot(m, g1.kick.support, root="euclidean", at_frame=True)
    for j in range(1, m.njoints):
        name = m.names[j]
        if name in ("universe", "root_joint") or not new.existJointName(name) or m.joints[j].nv == 0:
            continue
        a, b = m.joints[j], new.joints[new.getJointId(name)]
        for field in ("lowerVelocityLimit", "upperVelocityLimit", "lowerEffortLimit", "upperEffortLimit", "armature"):
            assert getattr(new, field)[b.idx_v] == getattr(m, field)[a.idx_v], (name, field)
    assert np.isfinite(m.upperVelocityLimit[m.joints[m.getJointId(g1.kick.hip_pitch)].idx_v])
    leg, _ = standing_model(g1)  # builds (it raised ValueError before)
    assert leg.nq > 6


def test_single_support_pose_stays_inside_the_joint_ranges(g1, op2x):
    """The lean that would put the G1's CoM exactly over its sole turns the ankle rolls to 0.271 rad,
    past their ±0.2618 rad range (the standing OCP planned from a pose MuJoCo cannot reach): the
    pose keeps LEAN_MARGIN inside every range and its CoM stays inside the sole. The OP2X's lean
    is not stopped: its CoM is over the sole frame (1e-9 m)."""
    from kickverify.task.stance import LEAN_MARGIN, single_support_pose

    for robot, stopped in ((g1, True), (op2x, False)):
        pose = single_support_pose(robot)
        moved = np.flatnonzero(pose.lean)
        assert np.all(pose.q[moved] >= robot.lower[moved] + LEAN_MARGIN - 1e-12)
        assert np.all(pose.q[moved] <= robot.upper[moved] - LEAN_MARGIN + 1e-12)
        assert (abs(pose.phi) < abs(pose.phi_balanced)) == stopped
        qp = robot.pin_configuration(pose.q, robot.stance_base_position())
        off = robot.centre_of_mass(qp)[1] - robot.frame_position(robot.kick.support, qp)[1]
        if stopped:
            assert abs(pose.phi_balanced) == pytest.approx(0.2712, abs=1e-3)
            assert 0.001 < abs(off) < 0.03  # a few mm off the sole frame, well inside the sole
        else:
            assert abs(off) < 1e-9
