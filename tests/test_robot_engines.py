"""The MuJoCo and Pinocchio models of a robot agree (same independent coordinates).

Run for the built-in OP2X (MJCF) and the example Unitree G1 (URDF, examples/g1.toml)."""

import functools
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

N_CONFIGS = 50
TOL = 1e-6
G1_TOML = Path(__file__).resolve().parents[1] / "examples" / "g1.toml"


@functools.lru_cache(maxsize=None)
def _g1():
    from kickverify.robot import load_robot

    return load_robot(G1_TOML)


@pytest.fixture(scope="module", params=["op2x", "g1"])
def robot(request):
    return request.getfixturevalue("op2x") if request.param == "op2x" else _g1()


def rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12)


def random_state(robot, rng):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q = rng.uniform(lo, hi)
    dq = rng.uniform(-2.0, 2.0, robot.nq)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)  # x y z w
    pos = rng.uniform(-0.5, 0.5, 3) + [0, 0, 0.8]
    twist = rng.uniform(-1.0, 1.0, 6)
    return q, dq, pos, quat, twist


def engines_at(robot, q, dq, pos, quat_xyzw, twist):
    pm, pd = robot.pin_model, robot.pin_model.createData()
    mm, md = robot.mj_model, mujoco.MjData(robot.mj_model)
    qp = robot.pin_configuration(q, pos, quat_xyzw)
    vp = robot.pin_velocity(dq, twist)
    quat_wxyz = np.roll(quat_xyzw, 1)
    R = pin.Quaternion(np.array(quat_xyzw)).toRotationMatrix()
    md.qpos[:] = robot.mj_qpos(q, pos, quat_wxyz)
    md.qvel[:] = robot.mj_qvel(dq, R @ twist[:3], twist[3:])
    mujoco.mj_forward(mm, md)
    return pm, pd, qp, vp, mm, md, R


@pytest.fixture(scope="module")
def states(robot):
    rng = np.random.default_rng(20241013)
    return [random_state(robot, rng) for _ in range(N_CONFIGS)]


def test_total_mass(robot):
    assert rel(robot.total_mass(), robot.mj_model.body_mass.sum()) < 1e-12


def test_com_mass_matrix_gravity_bias_contact(robot, states):
    site = mujoco.mj_name2id(robot.mj_model, mujoco.mjtObj.mjOBJ_SITE, robot.kick.contact)
    fid = robot.pin_model.getFrameId(robot.kick.contact)
    worst = {}
    for q, dq, pos, quat, twist in states:
        pm, pd, qp, vp, mm, md, R = engines_at(robot, q, dq, pos, quat, twist)
        Pp = robot.pin_projection()
        Pm = robot.mj_projection(R)
        # centre of mass
        worst["com"] = max(worst.get("com", 0), rel(pin.centerOfMass(pm, pd, qp), md.subtree_com[0]))
        # mass matrix in independent coordinates (base twist in the base frame)
        Mp = pin.crba(pm, pd, qp)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        Mm = np.zeros((mm.nv, mm.nv))
        mujoco.mj_fullM(mm, md, Mm)
        worst["M"] = max(worst.get("M", 0), rel(Pp.T @ Mp @ Pp, Pm.T @ Mm @ Pm))
        # bias: MuJoCo's free-joint linear velocity is in the world frame, so the change of
        # coordinates adds d(R)/dt v_local = R (w x v_local) to its acceleration
        corr = np.zeros(mm.nv)
        corr[:3] = R @ np.cross(twist[3:], twist[:3])
        bp = pin.nonLinearEffects(pm, pd, qp, vp)
        worst["bias"] = max(worst.get("bias", 0), rel(Pp.T @ bp, Pm.T @ (md.qfrc_bias + Mm @ corr)))
        # gravity alone
        gp = pin.computeGeneralizedGravity(pm, pd, qp)
        md2 = mujoco.MjData(mm)
        md2.qpos[:] = md.qpos
        mujoco.mj_forward(mm, md2)
        worst["gravity"] = max(worst.get("gravity", 0), rel(Pp.T @ gp, Pm.T @ md2.qfrc_bias))
        # contact point position and Jacobian
        pin.computeJointJacobians(pm, pd, qp)
        pin.updateFramePlacements(pm, pd)
        worst["contact_pos"] = max(worst.get("contact_pos", 0), rel(pd.oMf[fid].translation, md.site_xpos[site]))
        Jp = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED)
        jacp, jacr = np.zeros((3, mm.nv)), np.zeros((3, mm.nv))
        mujoco.mj_jacSite(mm, md, jacp, jacr, site)
        worst["contact_jac"] = max(worst.get("contact_jac", 0), rel(Jp @ Pp, np.vstack([jacp, jacr]) @ Pm))
    for key, value in worst.items():
        print(f"{key}: worst relative error {value:.2e}")
        assert value < TOL, f"{key}: relative error {value:.2e}"


def test_couplings_hold_in_mujoco(op2x):
    """The parallelogram couplings are MuJoCo joint equalities: a state built from independent
    coordinates satisfies them (zero constraint violation)."""
    robot = op2x
    rng = np.random.default_rng(20241013)
    for q, dq, pos, quat, twist in [random_state(robot, rng) for _ in range(5)]:
        *_, mm, md, _ = engines_at(robot, q, dq, pos, quat, twist)
        eq = md.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert eq.sum() == mm.neq
        assert np.abs(md.efc_pos[eq]).max() < 1e-12


def test_armature_from_toml_in_both_engines(robot):
    for a in robot.actuators:
        i = robot.tree_joints.index(a.joint)
        assert robot.pin_model.armature[robot.pin_v_index[i]] == pytest.approx(a.armature)
        assert robot.mj_model.dof_armature[robot.mj_dof_index[i]] == pytest.approx(a.armature)
