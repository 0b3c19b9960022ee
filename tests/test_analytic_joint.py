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


# ------------------------------------------------------------------ reach of the eq-(10) circle
from kickverify.analytic.joint import circle_within_reach  # noqa: E402

#: The reported failure: θ_post = θ_k + θ_ext + θ_sw = 0.3370 + 0.1372 + 0.2812 = 0.7554 rad, but the
#: eq-(10) circle (L = 0.5904 m) leaves the OP2X leg's reach at θ_l = 0.6657 rad (knee straight).
REPORTED = dict(ball_distance=0.2806, ball_radius=0.0854, theta_ext=0.1372)


def _straight_leg_reach_angle(L, h_base=2 * 0.26 * math.cos(0.3), reach=0.52):
    """θ_l at which the sole, on the circle of radius L about a point L above it, is ``reach`` from
    the leg's effective base h_base above the stance sole (OP2X: two 0.26 m bars, knee 0.6 rad)."""
    a = L - h_base
    return math.acos((L * L + a * a - reach * reach) / (2 * L * a))


def test_reported_spec_names_the_reach(op2x):
    """The reported spec cannot be built: one line naming the reach, where it is lost and the fix."""
    with pytest.raises(SpecError) as info:
        generate(op2x, KickSpec(**REPORTED))
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("reach:")
    assert "right_knee_pitch at its lower limit 0 rad" in message
    assert "theta_post = 0.7554 rad" in message
    L = 0.67582497 - REPORTED["ball_radius"]
    assert f"theta_l = {_straight_leg_reach_angle(L):.4f} rad" in message  # 0.6657
    assert "lower theta_ext to < 0.04749 rad" in message and "move the ball closer" in message
    assert L == pytest.approx(0.5904, abs=1e-4)
    # the shortfall is the sole's distance beyond the straight leg at θ_post
    hb = 2 * 0.26 * math.cos(0.3)
    th = 0.7554446418237897
    beyond = math.sqrt(L * L + (L - hb) ** 2 - 2 * L * (L - hb) * math.cos(th)) - 0.52
    assert f"{beyond:.4g} m beyond it" in message


def test_the_named_fixes_build(op2x):
    """The fixes the message names make the kick buildable, and just past them it is not."""
    assert generate(op2x, KickSpec(**{**REPORTED, "theta_ext": 0.0474})).plan.theta_post < 0.6657
    assert generate(op2x, KickSpec(**{**REPORTED, "ball_distance": 0.228})).trajectory.q.shape[1] == 5
    ok, why = circle_within_reach(op2x, KickSpec(**{**REPORTED, "theta_ext": 0.0476}))
    assert not ok and why.startswith("reach:")


def test_joint_limit_is_named():
    """With the knee's lower limit raised to 0.5 rad the circle of the default spec needs the knee
    below it near θ_post: the message names the joint, its limit and the excess."""
    from kickverify.robot import load_robot

    robot = load_robot("op2x")  # a private copy: its leg model is changed below
    leg = robot.leg_model()
    leg.lower[leg.index("right_knee_pitch")] = 0.5
    explicit = KickSpec(omega_kick=0.85 * 3.87)  # the default ω_k, given: never changed (issue 16)
    with pytest.raises(SpecError) as info:
        generate(robot, explicit)
    message = str(info.value)
    assert message.startswith("joint limit:") and "\n" not in message
    assert "right_knee_pitch would need" in message and "beyond its lower limit 0.5 rad" in message
    assert "theta_post = 0.5602 rad" in message
    assert circle_within_reach(robot, explicit) == (False, message)
    # left to the defaults, ω_k is lowered until the circle stays inside the limit, and said
    fitted = generate(robot, KickSpec())
    assert fitted.defaults_used["omega_kick"].startswith("LOWERED") and message in fitted.defaults_used["omega_kick"]
    assert fitted.plan.omega_kick < 0.85 * 3.87


def test_impact_out_of_reach_is_named(op2x):
    """A higher hip (L = 0.63 m) puts even θ_k = 0.556 rad beyond the reach (0.537 rad)."""
    spec = KickSpec(ball_distance=0.45, ball_radius=0.12, theta_ext=0.0, hip_height=0.75)
    with pytest.raises(SpecError) as info:
        generate(op2x, spec)
    message = str(info.value)
    assert message.startswith("reach:") and "at theta_k = 0.5562 rad" in message
    assert f"from theta_l = {_straight_leg_reach_angle(0.63, reach=0.52):.4f} rad" in message


@pytest.mark.parametrize("values", [
    {},                                                              # default: in reach
    dict(ball_distance=0.247, ball_radius=0.118, theta_ext=0.072),  # in reach
    dict(ball_distance=0.199, ball_radius=0.094, theta_ext=0.197, ball_lateral=0.05),
    dict(ball_distance=0.146, ball_radius=0.108, theta_ext=0.131, ball_lateral=-0.05),
    REPORTED,                                                        # beyond the reach at θ_post
    dict(ball_distance=0.339, ball_radius=0.086, theta_ext=0.113),  # beyond the reach
    dict(ball_distance=0.35, ball_radius=0.12, theta_ext=0.2, ball_lateral=0.05),
    dict(theta_ext=3.0),                                             # θ_post beyond the hip range
])
def test_predicate_agrees_with_generate(op2x, values):
    spec = KickSpec(**values)
    ok, why = circle_within_reach(op2x, spec)
    try:
        generate(op2x, spec)
        built, message = True, None
    except SpecError as exc:
        built, message = False, str(exc)
    assert ok == built
    if ok:
        assert why.startswith("in reach")
    else:
        assert why == message and why.split(":")[0] in ("reach", "joint limit")


def test_predicate_agrees_on_the_edge_of_reach(op2x):
    """θ_post just inside and just outside the reach angle 0.6657 rad (θ_ext 1e-4 rad apart)."""
    inside = KickSpec(**{**REPORTED, "theta_ext": 0.0474})
    outside = KickSpec(**{**REPORTED, "theta_ext": 0.0476})
    assert circle_within_reach(op2x, inside)[0] and not circle_within_reach(op2x, outside)[0]
    generate(op2x, inside)
    with pytest.raises(SpecError, match="^reach:"):
        generate(op2x, outside)


def test_lateral_ball_within_the_edge_keeps_the_sagittal_kick(op2x, kick):
    """A ball off-centre by up to 5 cm (inside the 0.1485 m striking edge) gives the same kick."""
    for lateral in (-0.05, 0.05):
        other = generate(op2x, KickSpec(ball_lateral=lateral))
        assert np.array_equal(other.trajectory.q, kick.trajectory.q)


def test_default_solution_unchanged(kick):
    """The default kick is the one before the damped fallback and the reach check (figures
    recorded from that version, where they agreed bit for bit), and its knee at θ_post matches the two-bar geometry."""
    tr = kick.trajectory
    assert len(tr.t) == 851
    i = int(np.argmin(np.abs(tr.t - tr.impact_time)))
    assert i == 310
    assert tr.q[i, 2:4] == pytest.approx([-0.4983664646750456, 0.5829096822129171], abs=1e-12)
    assert tr.impact_foot_speed == pytest.approx(1.8305702735637486, abs=1e-12)
    assert kick.inertia_full == pytest.approx(0.7962381004702054, abs=1e-12)
    assert kick.plan.theta_post == pytest.approx(0.5602019366077604, abs=1e-12)
    knee = tr.joint_names.index("right_knee_pitch")
    assert tr.q[:, knee].min() == pytest.approx(0.4185532858381202, abs=1e-12)
    # the sole is d = 2 · 0.26 · cos(knee / 2) from the leg's effective base (samples miss θ_post by ~1e-5 rad)
    hb, L = 2 * 0.26 * math.cos(0.3), kick.plan.hip_height - kick.plan.ball_radius
    d = math.sqrt(L * L + (L - hb) ** 2 - 2 * L * (L - hb) * math.cos(kick.plan.theta_post))
    assert tr.q[:, knee].min() == pytest.approx(2 * math.acos(d / 0.52), abs=1e-5)


def test_damped_solve_is_the_closest_pose(op2x):
    """Beyond the reach the damped solve stops at the straight knee, as close as the leg gets."""
    leg = op2x.leg_model()
    kin = LegKinematics(leg)
    L, hb, th = 0.5904, 2 * 0.26 * math.cos(0.3), 0.85
    target = kin.sole0.translation + [L * math.sin(th), 0, L * (1 - math.cos(th))]
    q, residual = kin.solve_closest(target, leg.q_stance)
    assert np.all(q >= leg.lower) and np.all(q <= leg.upper)
    assert q[leg.index("right_knee_pitch")] == pytest.approx(0.0, abs=1e-9)
    beyond = math.sqrt(L * L + (L - hb) ** 2 - 2 * L * (L - hb) * math.cos(th)) - 0.52
    assert np.linalg.norm(residual[:3]) == pytest.approx(beyond, rel=1e-4)
    with pytest.raises(SpecError, match="^reach: .* beyond the leg's reach"):
        kin.solve(target, leg.q_stance)
    # inside the reach the damped solve finds the Gauss-Newton solution
    th = 0.6
    target = kin.sole0.translation + [L * math.sin(th), 0, L * (1 - math.cos(th))]
    q_gn = kin.solve(target, leg.q_stance)
    q_lm, residual = kin.solve_closest(target, leg.q_stance)
    assert np.linalg.norm(residual) < 1e-10 and np.allclose(q_lm, q_gn, atol=1e-7)
