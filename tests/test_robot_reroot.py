"""The robot rooted at its support foot against the robot's own model (kinematics and dynamics)."""

import numpy as np
import pinocchio as pin
import pytest

from kickverify.errors import RobotFileError
from kickverify.robot.reroot import configuration, reroot, velocity


@pytest.fixture(scope="module")
def pair(op2x):
    m = op2x.pin_model
    new, jmap = reroot(m, op2x.kick.support)
    rng = np.random.default_rng(7)
    q = pin.neutral(m)
    q[7:] = rng.uniform(-0.5, 0.5, m.nq - 7)
    q[:3] = [0.1, 0.2, 0.7]
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)).coeffs()
    return m, new, jmap, q, rng


def test_rerooted_model_has_the_same_bodies_frames_and_mass(op2x, pair):
    m, new, jmap, q, _ = pair
    assert new.nv == m.nv and new.nq == m.nq
    assert sum(i.mass for i in new.inertias) == pytest.approx(op2x.total_mass(), rel=1e-12)
    d, dn = m.createData(), new.createData()
    pin.framesForwardKinematics(m, d, q)
    jf = m.frames[m.getFrameId(op2x.kick.support)].parentJoint
    qn = configuration(new, m, q, jmap, d.oMi[jf])
    pin.framesForwardKinematics(new, dn, qn)
    for f in m.frames:
        if f.name in ("universe", "root"):
            continue
        a, b = d.oMf[m.getFrameId(f.name)], dn.oMf[new.getFrameId(f.name)]
        assert np.allclose(a.translation, b.translation, atol=1e-12), f.name
        assert np.allclose(a.rotation, b.rotation, atol=1e-12), f.name
    assert np.allclose(pin.centerOfMass(m, d, q), pin.centerOfMass(new, dn, qn), atol=1e-12)


def test_rerooted_inverse_dynamics_is_the_original_with_the_foot_held(op2x, pair):
    """The original floating model with its base moving so that the support foot stays still
    (velocity and acceleration from the foot's Jacobian), the contact wrench from its base rows:
    the re-rooted model's RNEA gives the same joint torques and, in its root rows, the same wrench."""
    m, new, jmap, q, rng = pair
    d, dn = m.createData(), new.createData()
    jf = m.frames[m.getFrameId(op2x.kick.support)].parentJoint
    v, a = np.zeros(m.nv), np.zeros(m.nv)
    v[6:] = rng.uniform(-2, 2, m.nv - 6)
    a[6:] = rng.uniform(-10, 10, m.nv - 6)
    J = pin.computeJointJacobian(m, d, q, jf)  # LOCAL
    Jb, Jj = J[:, :6], J[:, 6:]
    v[:6] = -np.linalg.solve(Jb, Jj @ v[6:])
    pin.forwardKinematics(m, d, q, v, np.zeros(m.nv))
    drift = d.a[jf].vector.copy()
    a[:6] = -np.linalg.solve(Jb, Jj @ a[6:] + drift)
    pin.forwardKinematics(m, d, q, v, a)
    assert np.abs(d.v[jf].vector).max() < 1e-12 and np.abs(d.a[jf].vector).max() < 1e-10
    tau = pin.rnea(m, d, q, v, a)
    wrench = np.linalg.solve(Jb.T, tau[:6])
    tau_joints = tau[6:] - Jj.T @ wrench
    pin.framesForwardKinematics(m, d, q)
    qn = configuration(new, m, q, jmap, d.oMi[jf])
    tn = pin.rnea(new, dn, qn, velocity(new, m, v, jmap), velocity(new, m, a, jmap))
    assert np.allclose(tn[:6], wrench, atol=1e-9)
    for jo, jn in jmap.items():
        if jn is not None:
            assert tn[new.joints[jn].idx_v] == pytest.approx(tau_joints[m.joints[jo].idx_v - 6], abs=1e-9)


def test_reroot_names_a_bad_frame(op2x):
    with pytest.raises(RobotFileError, match="not in the model"):
        reroot(op2x.pin_model, "no_such_frame")


def test_euclidean_root_at_the_sole_gives_the_floor_wrench_at_the_sole(op2x, pair):
    """Six 1-DoF root joints at the sole frame: at rest their generalised forces are the wrench
    that holds the robot up, at the sole: force m g up, moment (c − p_sole) × m g about the sole."""
    m, _, jmap, q, _ = pair
    new, jm = reroot(m, op2x.kick.support, root="euclidean", at_frame=True)
    assert new.nq == new.nv == m.nv
    qs = op2x.stance_configuration()
    d = m.createData()
    pin.framesForwardKinematics(m, d, qs)
    sole = d.oMf[m.getFrameId(op2x.kick.support)]
    assert np.allclose(sole.rotation, np.eye(3), atol=1e-12)  # the stance's sole is axis-aligned
    qn = configuration(new, m, qs, jm)
    tau = pin.rnea(new, new.createData(), qn, np.zeros(new.nv), np.zeros(new.nv))
    c = pin.centerOfMass(m, d, qs)
    mg = op2x.total_mass() * 9.81
    expected_moment = np.cross(c - sole.translation, [0.0, 0.0, mg])
    assert np.allclose(tau[:3], [0.0, 0.0, mg], atol=1e-9)
    assert np.allclose(tau[3:6], expected_moment, atol=1e-9)


@pytest.mark.parametrize("root", ["free-flyer", "euclidean"])
def test_rerooted_model_is_depth_first_so_crba_agrees_with_rnea_and_the_kinetic_energy(op2x, pair, root):
    """Pinocchio's CRBA (and ABA) need each joint's subtree right after it; RNEA does not, so a
    model in another topological order gives a mass matrix that RNEA and the bodies' kinetic energy
    contradict (it did: 1 % off on the OP2X's kinetic energy, 10 % on the support leg's columns).
    M from CRBA against RNEA's columns and against ½ Σ vᵢ·Iᵢvᵢ (+ armature) from forward kinematics."""
    m, _, jmap, q_old, rng = pair
    new, jmap = reroot(m, op2x.kick.support, root=root)
    assert new.check(new.createData())
    for j in range(1, new.njoints):  # every subtree contiguous
        sub = sorted(new.subtrees[j])
        assert sub == list(range(j, j + len(sub))), new.names[j]
    d = new.createData()
    q = configuration(new, m, q_old, jmap)
    M = pin.crba(new, d, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    g = pin.rnea(new, d, q, np.zeros(new.nv), np.zeros(new.nv)).copy()
    cols = np.column_stack([pin.rnea(new, d, q, np.zeros(new.nv), e) - g for e in np.eye(new.nv)])
    assert np.allclose(M, cols, atol=1e-10)
    for _ in range(3):
        v = rng.normal(size=new.nv)
        pin.forwardKinematics(new, d, q, v)
        ke = sum(0.5 * d.v[i].vector @ new.inertias[i].matrix() @ d.v[i].vector for i in range(1, new.njoints))
        ke += 0.5 * np.sum(new.armature * v ** 2)
        assert 0.5 * v @ M @ v == pytest.approx(ke, rel=1e-10)
