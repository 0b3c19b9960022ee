"""Bad robot files give one line naming the problem, exit status 2 and no traceback."""

import subprocess
import sys
from pathlib import Path

import pytest

from kickverify.errors import RobotFileError
from kickverify.robot import load_robot
from kickverify.robot.op2x import build_mjcf

OP2X = Path(build_mjcf.HERE)


def write_robot(tmp_path, toml_text=None, xml_text=None):
    xml = (OP2X / "op2x.xml").read_text() if xml_text is None else xml_text
    (tmp_path / "op2x.xml").write_text(xml)
    if not (tmp_path / "meshes").exists():  # op2x.xml's visual meshes, relative to it
        (tmp_path / "meshes").symlink_to(OP2X / "meshes")
    text = (OP2X / "op2x.toml").read_text() if toml_text is None else toml_text
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


def toml_with(replace_from, replace_to):
    text = (OP2X / "op2x.toml").read_text()
    assert replace_from in text
    return text.replace(replace_from, replace_to, 1)


CASES = {
    "missing file": (lambda tmp: tmp / "nope.toml", "not found"),
    "malformed toml": (lambda tmp: write_robot(tmp, toml_text="[robot\nname = 1"), "malformed TOML"),
    "malformed xml": (lambda tmp: write_robot(tmp, xml_text="<mujoco><worldbody></mujoco>"), "malformed XML"),
    "missing description": (lambda tmp: write_robot(tmp, toml_with('description = "op2x.xml"', 'description = "gone.xml"')), "not found"),
    "unknown joint in limits": (lambda tmp: write_robot(tmp, toml_with("[joints.right_hip_yaw]", "[joints.right_hip_wobble]")), "right_hip_wobble"),
    "unknown joint in leg": (lambda tmp: write_robot(tmp, toml_with('leg = ["right_hip_yaw"', 'leg = ["right_hip_yawn"')), "right_hip_yawn"),
    "unknown frame": (lambda tmp: write_robot(tmp, toml_with('contact = "right_toe"', 'contact = "right_big_toe"')), "right_big_toe"),
    "zero mass": (lambda tmp: write_robot(tmp, xml_text=(OP2X / "op2x.xml").read_text().replace('mass="0.31538736"', 'mass="0"', 1)), "mass"),
    "negative mass": (lambda tmp: write_robot(tmp, xml_text=(OP2X / "op2x.xml").read_text().replace('mass="0.31538736"', 'mass="-1"', 1)), "mass"),
    "leg not a chain": (lambda tmp: write_robot(tmp, toml_with('leg = ["right_hip_yaw"', 'leg = ["left_hip_yaw"')), "not a chain"),
    "leg out of order": (lambda tmp: write_robot(tmp, toml_with(
        'leg = ["right_hip_yaw", "right_hip_roll"', 'leg = ["right_hip_roll", "right_hip_yaw"')), "not a chain"),
    "contact not on foot": (lambda tmp: write_robot(tmp, toml_with('contact = "right_toe"', 'contact = "left_toe"')), "not on the foot"),
    "side contact not a frame": (lambda tmp: write_robot(tmp, toml_with('side_contact = "right_side"', 'side_contact = "right_flank"')), "right_flank"),
    "side contact not on foot": (lambda tmp: write_robot(tmp, toml_with('side_contact = "right_side"', 'side_contact = "left_side"')), "not on the kicking foot"),
    "side contact is the toe": (lambda tmp: write_robot(tmp, toml_with('side_contact = "right_side"', 'side_contact = "right_toe"')), "toe's contact frame"),
    "negative side width": (lambda tmp: write_robot(tmp, toml_with("side_contact_width = 0.24", "side_contact_width = -0.1")), "side_contact_width"),
    "non-numeric stall": (lambda tmp: write_robot(tmp, toml_with("stall_torque = 12.9", 'stall_torque = "lots"')), "not a number"),
    "zero no-load speed": (lambda tmp: write_robot(tmp, toml_with("no_load_speed = 3.87", "no_load_speed = 0")), "must be positive"),
    "stance outside limits": (lambda tmp: write_robot(tmp, toml_with("right_knee_pitch = 0.6", "right_knee_pitch = 3.0")), "outside its limits"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_robot_file_raises(case, tmp_path):
    make, needle = CASES[case]
    with pytest.raises(RobotFileError) as info:
        load_robot(make(tmp_path))
    message = str(info.value)
    assert needle in message
    assert "\n" not in message


@pytest.mark.parametrize("case", ["missing file", "malformed xml", "unknown frame", "leg not a chain", "zero mass"])
def test_bad_robot_file_cli(case, tmp_path):
    make, needle = CASES[case]
    path = make(tmp_path)
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "robot", "show", str(path)],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], run.stderr
    assert "Traceback" not in run.stderr


def test_generated_mjcf_is_committed():
    """op2x.xml is exactly what build_mjcf.py writes (the generator is the record)."""
    assert build_mjcf.model_xml() == (OP2X / "op2x.xml").read_text()


def test_inertias_physically_valid(op2x):
    import numpy as np

    for name, inertia in zip(op2x.pin_model.names, op2x.pin_model.inertias):
        if inertia.mass == 0:
            continue
        assert inertia.mass > 0, name
        eig = np.linalg.eigvalsh(inertia.inertia)
        assert eig.min() > 0, name
        a, b, c = np.sort(eig)
        assert a + b >= c * (1 - 1e-9), f"{name}: triangle inequality {a} + {b} < {c}"


def test_robot_show_json(op2x):
    import json

    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "robot", "show", "op2x", "--json"],
                         capture_output=True, text=True, check=True)
    data = json.loads(run.stdout)
    for key in ("total_mass_kg", "dof", "joints", "leg_inertia_hip_kgm2"):
        assert key in data
    assert data["dof"] == 24
    assert abs(data["total_mass_kg"] - 16.616) < 1e-3  # sum of the URDF masses
    for j in data["joints"]:
        assert {"name", "lower", "upper", "velocity_limit", "torque_limit"} <= set(j)
    hip = next(j for j in data["joints"] if j["name"] == "right_hip_pitch")
    assert hip["torque_limit"] == pytest.approx(8 * 12.9)  # thigh + shank groups (virtual work)


def test_leg_inertia_by_hand(op2x):
    """e_hipᵀ M e_hip equals Σ (I_yy,c + m d²) over the bodies moved by the hip, computed from the
    bodies' world positions (the hip pitch rotates everything below it about its axis; the
    knee body and foot translate but their CoMs still move on circles about the axis)."""
    import numpy as np
    import pinocchio as pin

    robot = op2x
    pm = robot.pin_model
    pd = pm.createData()
    q = robot.pin_configuration(robot.stance)
    pin.forwardKinematics(pm, pd, q)
    v = robot.pin_velocity(np.eye(robot.nq)[robot.index("right_hip_pitch")])
    pin.forwardKinematics(pm, pd, q, v)
    energy2 = 0.0  # 2 × kinetic energy at unit hip speed = e_hipᵀ M e_hip
    for jid in range(1, pm.njoints):
        inertia = pm.inertias[jid]
        if inertia.mass == 0:
            continue
        vel = pd.v[jid]  # local frame
        w = vel.angular
        c = inertia.lever
        vc = vel.linear + np.cross(w, c)
        energy2 += inertia.mass * vc @ vc + w @ inertia.inertia @ w
    assert energy2 == pytest.approx(robot.leg_inertia_about_hip(), rel=1e-12)
    assert 0.3 < energy2 < 0.8  # FACTS: ≈0.47 (parallel model) .. 0.75 (serial with hull CoMs)
