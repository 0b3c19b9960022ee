"""The whole-body tracker (sim.wholebody): its computed-torque law against independent statics and
the joint-space inertia (CRBA), on the OP2X's balanced single-support pose."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from kickverify.sim.actuation import ActuatorController
from kickverify.sim.wholebody import TRACK_OMEGA, TRACK_ZETA, WholeBodyTracker
from kickverify.task.stance import single_support_pose
from kickverify.trajectory import KickTrajectory


@pytest.fixture(scope="module")
def still(op2x):
    """A whole-body standing 'trajectory' that holds the balanced single-support pose for 0.1 s."""
    from kickverify.ocp.standing import standing_model

    leg, info = standing_model(op2x)
    names = list(leg.joint_names[info["n_root"]:])
    pose = single_support_pose(op2x)
    t = np.linspace(0.0, 0.1, 11)
    q = np.tile(pose.q[[op2x.index(n) for n in names]], (len(t), 1))
    z = np.zeros_like(q)
    tr = KickTrajectory(t=t, joint_names=names, q=q, v=z, a=z, tau=z, phase=np.zeros(len(t), int),
                        phase_labels=["swing"], phase_boundaries=[0.0, 0.1], impact_time=0.05,
                        impact_foot_speed=0.0, source="test", robot=op2x.name,
                        contact_wrench=np.zeros((len(t), 6)))
    return tr, pose, names


def test_still_pose_needs_the_static_torques_and_the_weight_on_the_sole(op2x, still):
    """No error, no motion: the legs' torques are the statics of the robot's own floating model
    with the whole weight on the support sole (τ = g − Jᵀ F, computed here), and the floor wrench
    is the weight through the centre of mass: F = (0, 0, m g), M = (c − p) × F."""
    tr, pose, names = still
    ctrl = ActuatorController(op2x)
    wb = WholeBodyTracker(op2x, tr, ctrl)
    tau_act = wb.torques(tr.q[0], np.zeros(len(names)), 0.05)
    tau_legs = wb.leg.actuation[:, 6:].T @ tau_act
    pm = op2x.pin_model
    d = pm.createData()
    qp = op2x.pin_configuration(pose.q, op2x.stance_base_position())
    g = pin.computeGeneralizedGravity(pm, d, qp).copy()
    pin.computeJointJacobians(pm, d, qp)
    pin.framesForwardKinematics(pm, d, qp)
    fid = pm.getFrameId(op2x.kick.support)
    J = pin.getFrameJacobian(pm, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    F = np.linalg.solve(J[:, :6].T, g[:6])
    tau_static = op2x.coupling.T @ (g - J.T @ F)[op2x.pin_v_index]
    cols = [op2x.index(n) for n in names]
    assert np.allclose(tau_legs, tau_static[cols], atol=1e-6)
    mg = op2x.total_mass() * 9.81
    c = pin.centerOfMass(pm, d, qp)
    p = d.oMf[fid].translation
    expected = np.array([0.0, 0.0, mg, (c[1] - p[1]) * mg, -(c[0] - p[0]) * mg, 0.0])
    assert np.allclose(wb.wrench, expected, atol=1e-6)


def test_feedback_acts_through_the_joint_space_inertia(op2x, still):
    """A position error δ in one coordinate (at rest) adds K_p δ M[:, j] to the torques, a velocity
    error adds K_d δ M[:, j]: M from CRBA of the standing model (independent of the RNEA in the law)."""
    tr, pose, names = still
    wb = WholeBodyTracker(op2x, tr, ActuatorController(op2x))
    At = wb.leg.actuation[:, 6:].T
    q0, z = tr.q[0].copy(), np.zeros(len(names))
    base = At @ wb.torques(q0, z, 0.05)
    m, C = wb.leg.pin_model, wb.leg.coupling
    qs = np.concatenate([np.zeros(6), q0])
    Mt = pin.crba(m, m.createData(), C @ qs)  # upper triangle
    M = C.T @ (np.triu(Mt) + np.triu(Mt, 1).T) @ C
    kp, kd = TRACK_OMEGA ** 2, 2 * TRACK_ZETA * TRACK_OMEGA
    delta = 1e-3
    for j in (names.index(op2x.kick.hip_pitch), names.index(op2x.kick.knee), 0):
        # the reference δ ahead of the measured (still) pose: gravity unchanged, + K_p δ M e_j
        ahead = WholeBodyTracker(op2x, _shifted(tr, j, delta), ActuatorController(op2x))
        assert np.allclose(At @ ahead.torques(q0, z, 0.05) - base, kp * delta * M[6:, 6 + j], atol=1e-6)
        v = z.copy()
        v[j] = -delta
        # a velocity error of -δ: + K_d δ M e_j, plus Coriolis terms of order δ² (below 1e-5 here)
        assert np.allclose(At @ wb.torques(q0, v, 0.05) - base, kd * delta * M[6:, 6 + j], atol=1e-5)


def _shifted(tr, j, delta):
    q = tr.q.copy()
    q[:, j] += delta
    return KickTrajectory(t=tr.t, joint_names=tr.joint_names, q=q, v=tr.v, a=tr.a, tau=tr.tau, phase=tr.phase,
                          phase_labels=tr.phase_labels, phase_boundaries=tr.phase_boundaries,
                          impact_time=tr.impact_time, impact_foot_speed=0.0, source="test", robot=tr.robot,
                          contact_wrench=tr.contact_wrench)


def test_tracking_choice_is_checked(op2x, still):
    from kickverify.errors import SpecError
    from kickverify.sim.replay import replay

    with pytest.raises(SpecError, match="tracking"):
        replay(op2x, still[0], "standing", tracking="lqr")


def test_replay_measures_the_support_cop_under_the_centre_of_mass(op2x, still):
    """Holding the balanced single-support pose, the support foot's centre of pressure from
    MuJoCo's contact forces (replay's support_cop) is the ground projection of the centre of mass
    (MuJoCo's subtree CoM of the whole robot, from the stored states), within 2 mm over a second."""
    import mujoco

    from kickverify.sim.replay import ball_start_position, build_scene, replay
    from kickverify.spec import KickSpec
    from kickverify.task.ball import BallParams

    tr = still[0]
    t = np.linspace(0.0, 1.5, 16)  # the same pose held for 1.5 s; the last second is compared
    z = np.zeros((len(t), tr.q.shape[1]))
    tr = replace(tr, t=t, q=np.tile(tr.q[0], (len(t), 1)), v=z, a=z, tau=z, phase=np.zeros(len(t), int),
                 phase_boundaries=[0.0, 1.5], impact_time=0.75, contact_wrench=np.zeros((len(t), 6)))
    res = replay(op2x, tr, "standing", spec=KickSpec())
    assert not res.fell and res.support_cop.shape[1] == 2
    spec = KickSpec()
    scene = build_scene(op2x, "standing", BallParams(radius=spec.ball_radius, mass=spec.ball_mass,
                                                     restitution=spec.restitution), ball_start_position(op2x, spec))
    d = mujoco.MjData(scene.model)
    t_cop = res.t[:len(res.support_cop)]
    got, want = [], []
    for t, f in zip(res.frame_times, res.frames):
        if not 0.5 <= t <= tr.t[-1]:
            continue
        d.qpos[:] = f
        mujoco.mj_forward(scene.model, d)
        trunk = scene.trunk_body
        com = d.subtree_com[trunk]
        sole = d.site_xpos[scene.support_site]
        k = int(np.argmin(np.abs(t_cop - t)))
        got.append(res.support_cop[k])
        want.append(com[:2] - sole[:2])
    assert len(got) > 20
    assert np.allclose(np.mean(got, axis=0), np.mean(want, axis=0), atol=0.002)


def test_least_distance_programming_by_hand():
    """ldp: min |x| with G x ≥ h (Lawson & Hanson's NNLS form) on cases solved by hand."""
    from kickverify.sim.wholebody import ldp

    assert ldp([[1.0]], [1.0]) == pytest.approx([1.0])                    # x ≥ 1: x = 1
    assert ldp([[1.0], [-1.0]], [1.0, 0.0]) is None                       # x ≥ 1 and x ≤ 0: none
    assert ldp([[1.0], [-1.0]], [-1.0, -2.0]) == pytest.approx([0.0])     # -1 ≤ x ≤ 2: x = 0 inside
    # x + y ≥ 2: the point of the line nearest the origin, (1, 1)
    assert ldp([[1.0, 1.0]], [2.0]) == pytest.approx([1.0, 1.0])
    # x ≥ 1, y ≥ 3, x + y ≥ 2 (inactive): (1, 3)
    assert ldp([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], [1.0, 3.0, 2.0]) == pytest.approx([1.0, 3.0])


def test_nearest_feasible_and_least_squares_by_hand():
    """nearest_feasible: min (a − a_des)ᵀ L Lᵀ (a − a_des) with A a ≤ b; least_squares_feasible:
    min |H a − y|² with A a ≤ b. Hand cases."""
    from kickverify.sim.wholebody import least_squares_feasible, nearest_feasible

    # identity metric, a_des = (2, 2), a_x + a_y ≤ 2: the projection (1, 1)
    assert nearest_feasible(np.eye(2), np.array([2.0, 2.0]), np.array([[1.0, 1.0]]), np.array([2.0])) == \
        pytest.approx([1.0, 1.0])
    # metric diag(4, 1) (L = diag(2, 1)): min 4 (x−2)² + (y−2)² on x + y = 2 -> x = 1.6, y = 0.4
    L = np.diag([2.0, 1.0])
    assert nearest_feasible(L, np.array([2.0, 2.0]), np.array([[1.0, 1.0]]), np.array([2.0])) == \
        pytest.approx([1.6, 0.4])
    # already inside: a_des itself
    assert nearest_feasible(L, np.array([0.5, 0.5]), np.array([[1.0, 1.0]]), np.array([2.0])) == \
        pytest.approx([0.5, 0.5])
    # |H a − y|² with two targets for one variable, a = 0 and a = 4 (weights 1 and 3): unconstrained
    # a = 3; with a ≤ 1: a = 1
    H, y = np.array([[1.0], [np.sqrt(3.0)]]), np.array([0.0, 4.0 * np.sqrt(3.0)])
    assert least_squares_feasible(H, y, np.zeros((0, 1)), np.zeros(0)) == pytest.approx([3.0])
    assert least_squares_feasible(H, y, np.array([[1.0]]), np.array([1.0])) == pytest.approx([1.0])
    assert least_squares_feasible(H, y, np.array([[1.0], [-1.0]]), np.array([1.0, -2.0])) is None


def test_qp_law_keeps_the_still_pose_statics_and_the_contact_rows(op2x, still):
    """The 'qp' law: with no error it gives the pose's statics (the 'scale' law's, already checked
    against the floating model above); with a large error the wrench it asks for stays inside the
    contact rows while the 'scale' law's direction is kept as far as they allow."""
    from kickverify.sim.wholebody import contact_rows

    tr, pose, names = still
    ctrl = ActuatorController(op2x)
    scale = WholeBodyTracker(op2x, tr, ctrl, law="scale")
    qp = WholeBodyTracker(op2x, tr, ctrl, law="qp")
    z = np.zeros(len(names))
    assert np.allclose(qp.torques(tr.q[0], z, 0.05), scale.torques(tr.q[0], z, 0.05), atol=1e-6)
    assert np.allclose(qp.wrench, scale.wrench, atol=1e-6)
    # the support ankle roll 0.1 rad off: the feedback (ω² e = 10 rad/s² about the ankle) would
    # put the centre of pressure far outside the sole
    j = names.index(op2x.joint_names[pose.support_ankle_roll])
    q = tr.q[0].copy()
    q[j] += 0.1
    qp.torques(q, z, 0.05)
    G, h = contact_rows(qp.info)
    assert np.all(G @ qp.wrench <= h + 1e-6)
    assert np.max(G @ qp.wrench - h) > -1e-6   # on a limit: the feedback was cut to fit
    with pytest.raises(ValueError):
        WholeBodyTracker(op2x, tr, ctrl, law="nope")
