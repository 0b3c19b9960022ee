"""The analytic kick on the OP2X: IK, derivatives, inverse dynamics, impact, CLI."""

import json
import math
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from kickverify.analytic import generate
from kickverify.analytic.joint import LegKinematics
from kickverify.errors import SpecError
from kickverify.spec import KickSpec
from kickverify.trajectory import KickTrajectory


@pytest.fixture(scope="module")
def kick(op2x):
    return generate(op2x, KickSpec())


def test_contact_point_on_ball_surface_at_theta_kick(op2x, kick):
    """At θ_k the eq-(10) offsets put the toe's contact point on the ball's surface."""
    leg = op2x.leg_model()
    kin = LegKinematics(leg)
    p, spec = kick.plan, kick.spec
    L = p.hip_height - spec.ball_radius
    sole = kin.sole0.translation + [L * math.sin(p.theta_kick), 0, L * (1 - math.cos(p.theta_kick))]
    q = kin.solve(sole, leg.q_stance)
    pin.framesForwardKinematics(kin.model, kin.data, leg.tree_q(q))
    contact = kin.data.oMf[leg.contact_id].translation
    c0 = kin.contact0
    floor = kin.data.oMf[leg.sole_id].translation[2] - (sole[2] - kin.sole0.translation[2])
    ball = np.array([c0[0] + spec.ball_distance, c0[1], floor + spec.ball_radius])
    assert np.linalg.norm(contact - ball) == pytest.approx(spec.ball_radius, abs=1e-9)
    # and before θ_k it is outside the ball
    sole_early = kin.sole0.translation + [L * math.sin(0.9 * p.theta_kick), 0, L * (1 - math.cos(0.9 * p.theta_kick))]
    q = kin.solve(sole_early, q)
    pin.framesForwardKinematics(kin.model, kin.data, leg.tree_q(q))
    assert np.linalg.norm(kin.data.oMf[leg.contact_id].translation - ball) > spec.ball_radius + 1e-3


def test_velocities_and_accelerations_consistent_with_positions(kick):
    tr = kick.trajectory
    dt = tr.t[1] - tr.t[0]
    # central differences of q and v inside constant-acceleration segments (away from switches)
    switches = np.array(kick.plan.segment_times)
    ok = np.array([np.min(np.abs(switches - t)) > 2.5 * dt for t in tr.t[1:-1]])
    dq = (tr.q[2:] - tr.q[:-2]) / (2 * dt)
    dv = (tr.v[2:] - tr.v[:-2]) / (2 * dt)
    scale_v = np.abs(tr.v).max()
    scale_a = np.abs(tr.a).max()
    assert np.abs(dq - tr.v[1:-1])[ok].max() < 1e-3 * scale_v
    assert np.abs(dv - tr.a[1:-1])[ok].max() < 2e-2 * scale_a


def test_rest_at_start_and_end(kick):
    tr = kick.trajectory
    assert np.allclose(tr.q[0], tr.q[-1], atol=1e-9)
    assert np.abs(tr.v[0]).max() < 1e-9 and np.abs(tr.v[-1]).max() < 1e-9


def test_torques_match_full_model_dynamics(op2x, kick):
    """RNEA on the reduced fixed-trunk leg equals M a + b of the full floating model with the
    base held still (an independent computation on the other model)."""
    tr = kick.trajectory
    robot = op2x
    base = robot.stance_base_position()
    leg_cols = [robot.index(j) for j in tr.joint_names]
    pm = robot.pin_model
    pd = pm.createData()
    P = robot.pin_projection()[:, 6:]
    for k in range(0, len(tr.t), 97):
        q = robot.stance.copy()
        v = np.zeros(robot.nq)
        a = np.zeros(robot.nq)
        q[leg_cols], v[leg_cols], a[leg_cols] = tr.q[k], tr.v[k], tr.a[k]
        qp = robot.pin_configuration(q, base)
        M = pin.crba(pm, pd, qp)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(pm, pd, qp, P @ v)
        tau = P.T @ (M @ (P @ a) + b)
        assert np.allclose(tau[leg_cols], tr.tau[k], atol=1e-9 * max(1, np.abs(tau).max()))


def test_impact_foot_speed_by_hand(kick):
    """The foot translates on the eq-(10) circle: at impact the contact point moves at
    L ω_k (cos θ_k, sin θ_k), so its speed along the kick is L ω_k cos θ_k."""
    p = kick.plan
    L = p.hip_height - p.ball_radius
    assert kick.trajectory.impact_foot_speed == pytest.approx(L * p.omega_kick * math.cos(p.theta_kick), rel=1e-8)


def test_hip_follows_swing_angle_in_sign(op2x, kick):
    tr = kick.trajectory
    i = tr.joint_names.index(op2x.kick.hip_pitch)
    theta, _, _ = kick.plan.sample_array(tr.t)
    hip_swing = (tr.q[:, i] - tr.q[0, i]) * op2x.kick.hip_forward_sign
    assert np.corrcoef(hip_swing, theta)[0, 1] > 0.99


def test_defaults_on_the_envelope(op2x, kick):
    """τ_h is what the envelope allows at ω_k for a swing of both leg pitch groups."""
    f = kick.figures()
    thigh = op2x.actuator("right_thigh_pitch")
    shank = op2x.actuator("right_shank_pitch")
    omega = 0.85 * 3.87
    by_hand = thigh.stall_torque * (1 - omega / 3.87) + shank.stall_torque * (1 - omega / 3.87)
    assert f["omega_kick"] == pytest.approx(omega)
    assert f["torque_hip"] == pytest.approx(by_hand)
    assert f["inertia_leg_links"] < f["inertia_leg_full"]
    assert 0.3 < f["inertia_leg_five_mass"] < 1.0


def test_knee_modifier_flexes_backswing_only(op2x):
    k = generate(op2x, KickSpec(knee_flex=0.3))
    tr = k.trajectory
    i = tr.joint_names.index(op2x.kick.knee)
    base = generate(op2x, KickSpec()).trajectory
    diff = tr.q[:, i] - base.q[:, i]
    theta, _, _ = k.plan.sample_array(tr.t)
    assert diff.max() == pytest.approx(0.3, abs=0.02)
    assert np.abs(diff[theta >= 0]).max() < 1e-9


def test_save_load_roundtrip(tmp_path, kick):
    path = tmp_path / "kick.npz"
    kick.trajectory.save(path)
    back = KickTrajectory.load(path)
    assert back.joint_names == kick.trajectory.joint_names
    assert np.array_equal(back.q, kick.trajectory.q)
    assert back.impact_time == kick.trajectory.impact_time


def test_theta_outside_hip_range_is_spec_error(op2x):
    with pytest.raises(SpecError):
        generate(op2x, KickSpec(theta_ext=3.0))


def test_cli_json_keys(tmp_path):
    out = tmp_path / "k.npz"
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", "--json", "--out", str(out)],
                         capture_output=True, text=True, check=True)
    data = json.loads(run.stdout)
    for key in ("theta_kick", "theta_swing", "theta_pre", "theta_ret", "theta_post", "t_pre", "t_swing",
                "t_ext", "t_ret", "t_kick", "f_gait", "omega_kick", "alpha_kick", "inertia_leg", "impact_foot_speed"):
        assert key in data
    assert out.exists()


@pytest.mark.parametrize("flags", [["--ball-distance", "0.05"], ["--omega", "-1"], ["--omega", "nan"],
                                   ["--torque", "0"], ["--inertia", "-2"], ["--hip-height", "0.05"],
                                   ["--spec", "/nonexistent.toml"], ["--theta-ext", "3"], ["--ball-distance", "2"]])
def test_cli_bad_input(flags, tmp_path):
    out = tmp_path / "k.npz"
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", "--out", str(out), *flags],
                         capture_output=True, text=True)
    assert run.returncode == 2, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and "Traceback" not in run.stderr
    assert not out.exists()
