"""The walking gait: preview control, leg IK, the walk plan, walking and in-walk kicks in MuJoCo."""

import json
import math
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from kickverify.errors import SpecError
from kickverify.spec import KickSpec
from kickverify.gait.ik import LegIK
from kickverify.task.stance import leg_columns
from kickverify.gait.lipm import GRAVITY, PreviewController
from kickverify.gait.plan import GaitParams, footsteps, plan_walk
from kickverify.gait.waveform import WaveformParams, lobe, offsets


# ------------------------------------------------------------------------------- preview control
def test_preview_matrices_are_the_cart_table_model():
    pc = PreviewController.make(0.01, 0.6)
    T = 0.01
    # one step of constant jerk u from rest: c = u T³/6, ċ = u T²/2, c̈ = u T (hand values)
    x = pc.A @ np.zeros(3) + pc.B * 2.0
    assert np.allclose(x, [2.0 * T ** 3 / 6, 2.0 * T * T / 2, 2.0 * T])
    # ZMP of the cart-table: p = c − z_c/g · c̈
    assert np.allclose(pc.C @ np.array([0.1, 0.5, 2.0]), 0.1 - 0.6 / GRAVITY * 2.0)
    assert pc.omega == pytest.approx(math.sqrt(GRAVITY / 0.6))


def test_preview_gain_matches_iterated_riccati_difference_equation():
    """The DARE solution (scipy) against the Riccati difference equation iterated to a fixed point."""
    T, zc, qe, r = 0.005, 0.6, 1.0, 1e-6
    pc = PreviewController.make(T, zc, 1.6, q_error=qe, r_input=r)
    A, B, C = pc.A, pc.B, pc.C
    At = np.block([[np.ones((1, 1)), (C @ A)[None]], [np.zeros((3, 1)), A]])
    Bt = np.concatenate(([C @ B], B))[:, None]
    Q = np.diag([qe, 0, 0, 0])
    P = Q.copy()
    for _ in range(200000):
        S = r + (Bt.T @ P @ Bt).item()
        Pn = At.T @ P @ At - (At.T @ P @ Bt) @ (Bt.T @ P @ At) / S + Q
        if np.max(np.abs(Pn - P)) < 1e-12 * max(1.0, np.max(np.abs(P))):
            P = Pn
            break
        P = Pn
    K = (Bt.T @ P @ At).ravel() / (r + (Bt.T @ P @ Bt).item())
    assert pc.gain_integral == pytest.approx(K[0], rel=1e-5)
    assert np.allclose(pc.gain_state, K[1:], rtol=1e-5)


def test_preview_tracks_a_zmp_step_and_anticipates_it():
    pc = PreviewController.make(0.005, 0.6)
    t = np.arange(1200) * 0.005
    ref = np.where(t >= 3.0, 0.1, 0.0)
    states, zmp = pc.run(ref)
    k_step = int(np.searchsorted(t, 3.0))
    # preview: the CoM leaves before the step and crosses halfway when the reference steps (the
    # pendulum's motion is symmetric about the step); to start it the ZMP first moves back
    assert states[k_step, 0] == pytest.approx(0.05, abs=0.003)
    assert zmp[k_step - 20:k_step].min() < -1e-3
    assert abs(zmp[-1] - 0.1) < 1e-4 and abs(states[-1, 0] - 0.1) < 1e-4
    assert abs(states[-1, 1]) < 1e-4
    # the cart-table identity along the whole motion, from finite differences of c
    c = states[:, 0]
    acc = np.gradient(np.gradient(c, 0.005), 0.005)
    assert np.max(np.abs((c - 0.6 / GRAVITY * acc) - zmp)[5:-5]) < 2e-3


# ------------------------------------------------------------------------------- inverse kinematics
def test_leg_columns_include_the_knee_through_the_coupling(op2x):
    cols = leg_columns(op2x, op2x.kick.sole)
    assert [op2x.joint_names[c] for c in cols] == list(op2x.kick.joints)


def test_leg_ik_reaches_targets_and_agrees_with_forward_kinematics(op2x):
    ik = LegIK(op2x, (op2x.kick.sole, op2x.kick.support))
    base = op2x.stance_base_position()
    start = ik.sole_poses(op2x.stance, base)
    targets = [pin.SE3(np.eye(3), start[0].translation + [0.06, -0.02, 0.05]),
               pin.SE3(np.eye(3), start[1].translation + [-0.03, 0.01, 0.0])]
    q = ik.solve(op2x.stance, base, targets)
    got = ik.sole_poses(q, base)
    for g, t in zip(got, targets):
        assert np.linalg.norm(g.translation - t.translation) < 1e-5
        assert np.linalg.norm(pin.log3(g.rotation @ t.rotation.T)) < 1e-4  # the foot stays flat
    # an independent forward kinematics: MuJoCo's, through the full tree
    import mujoco
    m = op2x.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = op2x.mj_qpos(q, base)
    mujoco.mj_kinematics(m, d)
    assert np.allclose(d.site_xpos[m.site(op2x.kick.sole).id], targets[0].translation, atol=1e-5)
    with pytest.raises(SpecError, match="out of the leg.s reach by"):
        ik.solve(op2x.stance, base, [pin.SE3(np.eye(3), start[0].translation + [0.5, 0, 0]), start[1]])


# ------------------------------------------------------------------------------- the walk plan
@pytest.fixture(scope="module")
def kick_plan(op2x):
    from kickverify.analytic import generate

    kick = generate(op2x, None).trajectory
    return kick, plan_walk(op2x, GaitParams(), n_steps=6, kick=kick, kick_step=3)


def test_planned_zmp_stays_inside_the_support_polygon(kick_plan):
    _, plan = kick_plan
    margin = plan.support_polygon_margin()
    assert margin.min() > 0.03  # m: the ZMP of the planned CoM, inside the soles on the floor


def test_kick_step_lasts_t_k_and_the_others_are_nominal(kick_plan):
    kick, plan = kick_plan
    f = plan.step_frequencies()
    assert f[3] == pytest.approx(1.0 / kick.duration, rel=1e-12)  # eq. (9)
    assert all(x == pytest.approx(2.4) for i, x in enumerate(f) if i != 3)
    s = plan.steps[3]
    assert s.kind == "kick" and s.swing == 0  # the kicking leg's step
    # the kicking foot is in the air for the whole kick step, both feet down around it
    inside = (plan.t > s.t_start + 0.01) & (plan.t < s.t_end - 0.01)
    assert not plan.contact[inside, 0].any() and plan.contact[inside, 1].all()


def test_plan_joint_references_put_the_com_and_the_feet_where_planned(op2x, kick_plan):
    """The IK'd whole-body pose (Pinocchio, every link) against the preview controller's CoM and the
    planned feet: the plan's two models of the robot agree."""
    _, plan = kick_plan
    pm = op2x.pin_model
    data = pm.createData()
    for k in range(0, len(plan.t), 37):
        qp = op2x.pin_configuration(plan.q[k], plan.base[k])
        c = pin.centerOfMass(pm, data, qp)
        assert np.allclose(c[:2], plan.com[k, 0], atol=1e-4)
        pin.framesForwardKinematics(pm, data, qp)
        for f, name in enumerate(plan.soles):
            assert np.allclose(data.oMf[pm.getFrameId(name)].translation, plan.feet[k, f], atol=1e-4)


def test_kick_step_foot_offsets_are_the_kick_trajectory(op2x, kick_plan):
    """During the kick step the kicking sole moves relative to its foothold as the kick's own forward
    kinematics says (trunk fixed), plus the single-support clearance."""
    from kickverify.task.stance import LIFT_M

    kick, plan = kick_plan
    s = plan.steps[3]
    t_imp = s.t_start + kick.impact_time
    k = int(np.argmin(np.abs(plan.t - t_imp)))
    qk = op2x.stance.copy()
    cols = [op2x.index(j) for j in kick.joint_names]
    j = int(np.argmin(np.abs(kick.t - (plan.t[k] - s.t_start))))
    qk[cols] = kick.q[j]
    base = op2x.stance_base_position()
    off = op2x.frame_position(op2x.kick.sole, op2x.pin_configuration(qk, base)) - \
        op2x.frame_position(op2x.kick.sole, op2x.pin_configuration(op2x.stance, base))
    got = plan.feet[k, 0] - np.append(s.start, plan.feet[0, 0, 2])
    assert np.allclose(got, off + [0, 0, LIFT_M], atol=5e-3)


def test_footsteps_validate_their_input(op2x):
    with pytest.raises(SpecError, match="at least one step"):
        footsteps(op2x, GaitParams(), 0)
    with pytest.raises(SpecError, match="kick step 9"):
        footsteps(op2x, GaitParams(), 4, kick_step=9, kick_duration=0.8)
    with pytest.raises(SpecError, match="frequency"):
        GaitParams(frequency=0.0).check()


def test_waveform_lobes_by_hand():
    assert lobe(0.5, 0.0, 1.0) == pytest.approx(1.0)
    assert lobe(0.25, 0.0, 1.0) == pytest.approx(0.5)
    assert np.allclose(lobe([-0.1, 1.2], 0.0, 1.0), 0.0, atol=1e-15)
    p = WaveformParams(back=0.05, forward=0.2, lift=0.03, back_end=0.4, forward_start=0.3, lift_end=1.0)
    o = offsets(p, [0.0, 0.2, 0.65, 1.0])
    assert np.allclose(o[0], 0) and np.allclose(o[-1], 0)  # lands where the gait puts it
    assert o[1, 0] == pytest.approx(-0.05 * math.sin(math.pi * 0.5) ** 2)
    assert o[2, 0] == pytest.approx(0.2)
    with pytest.raises(SpecError, match="outside"):
        WaveformParams(forward=0.9).check()


# ------------------------------------------------------------------------------- MuJoCo
@pytest.mark.slow
def test_walking_on_the_spot_does_not_fall_and_keeps_its_rhythm(op2x):
    from kickverify.sim.walking import walk

    plan = plan_walk(op2x, GaitParams(), n_steps=12)
    res = walk(op2x, plan)
    assert not res.fell and res.max_trunk_tilt_deg < 6.0
    f = np.array(res.measured_step_frequencies)
    # every step after the first measured; each within 10 % of 2.4 steps/s (left and right steps
    # alternate a little around it), their mean within 2 %
    assert len(f) == 12 and np.all(np.abs(f[1:] - 2.4) < 0.24) and abs(f[1:].mean() - 2.4) < 0.05
    # the measured centre of pressure stays under the feet: within the soles' bounding box
    cop = res.cop[np.isfinite(res.cop[:, 0])]
    assert len(cop) > 100
    assert np.all(np.abs(cop[:, 1]) < 0.085 + 0.09) and np.all(np.abs(cop[:, 0] - 0.046) < 0.16)


@pytest.mark.slow
def test_in_walk_analytic_kick_hits_the_ball_and_the_robot_walks_on(op2x, kick_plan):
    from kickverify.sim.walking import walk
    from kickverify.task.scenario import Scenario

    kick, plan = kick_plan
    res = walk(op2x, plan, ball_pos=Scenario.of(op2x, KickSpec()).ball_centre, after_kick=1.0)
    assert not res.fell
    assert res.ball_contacts >= 1 and res.impact_time == pytest.approx(kick.impact_time, abs=0.05)
    assert res.ball_launch_speed > 1.5 and res.kick_distance_m > 1.0
    # the kick step measured from the touch-downs is 1/t_k within 3 % (the gait's clock sets it exactly,
    # test above; measured, the kicking foot lands 10-20 ms late after the fast return phase), the
    # steps after it are nominal within 5 %
    assert res.kick_step_frequency_measured == pytest.approx(1.0 / kick.duration, rel=0.03)
    f = np.array(res.measured_step_frequencies)
    assert np.all(np.abs(f[4:] - 2.4) < 0.24)


def test_walk_kick_cli_json_and_errors(tmp_path):
    r = subprocess.run([sys.executable, "-m", "kickverify.cli", "walk-kick", "--kick", "waveform", "--trials", "1",
                        "--json", "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out["summary"]) >= {"mean_m", "sd_m", "min_m", "max_m", "falls"}
    t = out["trials"][0]
    assert set(t) >= {"kick_distance_m", "ball_launch_speed", "ball_launch_elevation_deg", "fell",
                      "step_frequencies_hz", "max_trunk_tilt_deg"}
    assert json.loads((tmp_path / "walk_kick_waveform.json").read_text()) == out
    bad = subprocess.run([sys.executable, "-m", "kickverify.cli", "walk-kick", "--trials", "0"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "trials" in bad.stderr
