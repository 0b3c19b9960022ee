"""compare.replay: the kick replayed in MuJoCo with a ball, both modes; CLI replay; filmstrip."""

import ctypes.util
import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from kickverify.analytic import generate
from kickverify.cli import main
from kickverify.sim.ball import TurfResistance
from kickverify.task.ball import BallParams
from kickverify.sim.replay import (FIELD_LENGTH_M, FastTurfResistance, ReplayResult, ball_start_position,
                                       build_scene, replay)
from kickverify.errors import SpecError, TrajectoryFileError
from kickverify.spec import KickSpec


@pytest.fixture(scope="module")
def kick(op2x):
    return generate(op2x, KickSpec()).trajectory


@pytest.fixture(scope="module")
def fixed(op2x, kick):
    return replay(op2x, kick, "fixed-trunk")


@pytest.fixture(scope="module")
def standing(op2x, kick):
    return replay(op2x, kick, "standing")


def test_fixed_trunk_kicks_the_ball_forward_at_the_trajectorys_foot_speed(fixed, kick):
    assert isinstance(fixed, ReplayResult)
    assert np.isfinite(fixed.impact_time)
    assert abs(fixed.impact_time - kick.impact_time) < 0.02
    rel = fixed.impact_foot_speed / kick.impact_foot_speed - 1.0
    assert abs(rel) <= 0.10, f"foot speed {fixed.impact_foot_speed:.3f} vs {kick.impact_foot_speed:.3f} m/s"
    assert fixed.ball_rest_position[0] - fixed.ball_start[0] > 0.5
    assert fixed.ball_launch_speed > kick.impact_foot_speed  # a light ball leaves faster than the foot
    assert abs(fixed.ball_launch_direction_deg) < 5.0
    assert fixed.ball_stopped and not fixed.distance_capped
    assert fixed.field_length_m == FIELD_LENGTH_M
    assert not fixed.fell
    assert fixed.warnings == {}


def test_result_metrics_and_series(fixed, op2x):
    d = fixed.to_dict()
    for key in ("impact_time", "impact_foot_speed", "ball_launch_speed", "kick_distance_m", "fell",
                "max_torque_over_envelope", "saturation_fraction"):
        assert key in d
    json.dumps(d)  # scalars only
    assert all(not isinstance(v, (list, np.ndarray)) for v in d.values())
    n = len(fixed.t)
    assert fixed.ball_xy.shape == (n, 2) and fixed.foot_speed.shape == (n,) and fixed.trunk_height.shape == (n,)
    assert len(fixed.actuator_names) == len(op2x.actuators)
    assert np.all((fixed.saturation_fraction >= 0) & (fixed.saturation_fraction <= 1))
    # the default analytic kick exceeds the envelope (the audit says so): the replay saturates
    assert fixed.max_torque_over_envelope > 1.0
    assert fixed.tracking_rms.shape == (5,) and np.all(np.isfinite(fixed.tracking_rms))
    ball_start = ball_start_position(op2x, KickSpec())
    assert np.allclose(fixed.ball_start, ball_start)
    assert ball_start[2] == pytest.approx(0.11)


def test_deterministic(op2x, kick, fixed):
    again = replay(op2x, kick, "fixed-trunk")
    assert again == fixed
    assert again.to_dict() == fixed.to_dict()


def test_halving_the_timestep_changes_the_distance_by_at_most_3_percent(op2x, kick, fixed):
    half = replay(op2x, kick, "fixed-trunk", timestep=fixed.timestep / 2)
    assert half.control_rate == fixed.control_rate
    assert abs(half.kick_distance_m / fixed.kick_distance_m - 1.0) <= 0.03, (half.kick_distance_m, fixed.kick_distance_m)


def test_standing_mode_runs_and_stands(standing, kick):
    d = standing.to_dict()
    for key in ("impact_time", "impact_foot_speed", "ball_launch_speed", "kick_distance_m", "min_trunk_height",
                "max_trunk_tilt_deg", "support_slip_m", "tracking_rms_rad", "saturation_fraction"):
        assert d[key] is not None and np.isfinite(d[key]), key
    # measured here: the balance controller keeps the OP2X up for the default kick
    assert not standing.fell
    assert standing.kick_distance_m > 0.5
    assert abs(standing.impact_foot_speed / kick.impact_foot_speed - 1.0) <= 0.10
    assert standing.support_slip_m < 0.01
    assert standing.warnings == {}


def test_fast_turf_resistance_matches_ball_py(op2x):
    ball = BallParams()
    scene = build_scene(op2x, "fixed-trunk", ball, [0.5, -0.085, 0.11])
    m = scene.model
    d = mujoco.MjData(m)
    d.qpos[scene.joint_qpos] = op2x.coupling @ op2x.stance
    d.qvel[scene.ball_dof:scene.ball_dof + 6] = [2.0, 0.3, 0.0, 1.0, -3.0, 0.5]
    fast, slow = FastTurfResistance(m, ball), TurfResistance(m, ball)
    nonzero = 0
    for _ in range(200):
        a, b = fast.torque(d).copy(), slow.torque(d)
        assert np.allclose(a, b, rtol=1e-12, atol=1e-15)
        nonzero += bool(np.any(a != 0.0))
        fast.apply(d)
        mujoco.mj_step(m, d)
    assert nonzero > 20


def test_ball_alone_turf_is_fast_turf_resistance(op2x):
    """roll_ball_alone inlines FastTurfResistance's law for speed: the same ball rolled on the ball
    scene with FastTurfResistance.apply follows it to 1e-12 m at every tick."""
    from kickverify.sim.replay import ball_scene, roll_ball_alone

    ball = BallParams()
    scene = build_scene(op2x, "fixed-trunk", ball, [0.5, -0.085, 0.11])
    d = mujoco.MjData(scene.model)
    bq, bd = scene.ball_qpos, scene.ball_dof
    d.qpos[bq:bq + 3] = [0.5, -0.085, ball.radius - 1e-4]  # rolling on the turf: no floor impact to refine
    d.qvel[bd:bd + 6] = [2.0, 0.3, 0.0, -0.3 / ball.radius, 2.0 / ball.radius, 0.5]
    ticks = []
    roll_ball_alone(scene, ball, d, start=[0.5, -0.085], end_time=d.time + 0.4,
                    on_tick=lambda b: ticks.append(np.array(b)))
    mb, bq2 = ball_scene(scene, ball)
    db = mujoco.MjData(mb)
    db.qpos[bq2:bq2 + 7] = d.qpos[bq:bq + 7]
    db.qvel[0:6] = d.qvel[bd:bd + 6]
    db.time = d.time
    mujoco.mj_forward(mb, db)
    turf = FastTurfResistance(mb, ball)
    assert len(ticks) >= 390
    for want in ticks:
        turf.apply(db)
        mujoco.mj_step(mb, db)
        assert np.allclose(db.qpos[bq2:bq2 + 3], want, rtol=0.0, atol=1e-12)
    assert ticks[-1][0] - 0.5 > 0.5  # it rolled


def test_bad_inputs(op2x, kick):
    with pytest.raises(SpecError):
        replay(op2x, kick, "flying")
    other = type(kick)(**{**kick.__dict__, "robot": "g1"})
    with pytest.raises(TrajectoryFileError):
        replay(op2x, other, "fixed-trunk")


# ------------------------------------------------------------------------------------------ CLI
@pytest.fixture(scope="module")
def kick_file(kick, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "kick.npz"
    kick.save(path)
    return path


def test_cli_json(kick_file, capsys):
    assert main(["replay", str(kick_file), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("impact_time", "impact_foot_speed", "ball_launch_speed", "kick_distance_m", "fell",
                "max_torque_over_envelope", "saturation_fraction"):
        assert key in d
    assert d["mode"] == "fixed-trunk"


@pytest.mark.parametrize("content", [None, b"garbage"])
def test_cli_bad_trajectory_file(tmp_path, capsys, content):
    path = tmp_path / "kick.npz"
    if content is not None:
        path.write_bytes(content)
    assert main(["replay", str(path), "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert len(out.err.strip().splitlines()) == 1


def test_cli_trajectory_for_another_robot(kick, tmp_path, capsys):
    path = tmp_path / "g1.npz"
    type(kick)(**{**kick.__dict__, "robot": "g1"}).save(path)
    assert main(["replay", str(path)]) == 2
    out = capsys.readouterr()
    assert out.out == "" and "g1" in out.err and len(out.err.strip().splitlines()) == 1


def test_cli_unwritable_render_path(kick_file, tmp_path, capsys):
    target = tmp_path / "missing" / "strip.png"
    assert main(["replay", str(kick_file), "--render", str(target)]) == 2
    out = capsys.readouterr()
    assert out.out == "" and len(out.err.strip().splitlines()) == 1
    assert not target.exists()


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None,
                    reason="libOSMesa is not installed (Debian: apt-get install libosmesa6)")
def test_cli_render_filmstrip(kick_file, tmp_path):
    # a fresh interpreter: MUJOCO_GL must be set before mujoco is imported
    target = tmp_path / "strip.png"
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "replay", str(kick_file), "--render", str(target)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "error" not in run.stderr.lower(), run.stderr
    from matplotlib import image as mpimg

    img = mpimg.imread(target)
    assert img.shape[0] == 2 * 240 and img.shape[1] >= 4 * 320  # side and front-side rows (sim/render.py)
    assert img[..., :3].std() > 0.05  # not a blank frame


def test_open_loop_mujoco_follows_the_rigid_body_kick(op2x, kick):
    """The fixed-trunk scene driven open loop by the analytic kick's inverse-dynamics torques (no
    PD, no envelope) follows the rigid-body trajectory: the MuJoCo parallelogram is rigid. With
    MuJoCo's default equality impedance (0.9-0.95) the hip pitch was 59 mrad ahead after 0.25 s."""
    from kickverify.sim.replay import gravity_torque

    cols = [op2x.index(j) for j in kick.joint_names]
    others = [i for i in range(op2x.nq) if i not in cols]
    hold = gravity_torque(op2x, op2x.stance)
    sc = build_scene(op2x, "fixed-trunk", BallParams(), (5.0, 0.0, 0.11))  # the ball out of the way
    m, d = sc.model, mujoco.MjData(sc.model)
    q = op2x.stance.copy()
    q[cols] = kick.q[0]
    d.qpos[sc.joint_qpos] = op2x.coupling @ q
    mujoco.mj_forward(m, d)
    dof = np.array([sc.joint_dof[op2x.tree_joints.index(a.joint)] for a in op2x.actuators])
    to_act = np.linalg.pinv(op2x.actuation.T)
    worst = 0.0
    for _ in range(int(round(0.4 / m.opt.timestep))):
        tau = hold.copy()
        tau[cols] = [np.interp(d.time, kick.t, kick.tau[:, j]) for j in range(len(cols))]
        tau[others] = hold[others]
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[dof] = to_act @ tau
        mujoco.mj_step(m, d)
        q_mj = np.linalg.lstsq(op2x.coupling, d.qpos[sc.joint_qpos], rcond=None)[0][cols]
        q_plan = [np.interp(d.time, kick.t, kick.q[:, j]) for j in range(len(cols))]
        worst = max(worst, float(np.abs(q_mj - q_plan).max()))
    assert worst < 0.005, f"open-loop MuJoCo left the rigid-body kick by {worst:.4f} rad"


def test_replay_of_the_optimum_matches_its_plan(op2x):
    """Plan and replay agree for the OCP's optimum (it rides the actuator envelope): impact time
    within 3 ms, impact foot speed within 1 %. Before the replay held the static torque of the
    first pose during its lead-in it held the trajectory's first (accelerating) torque and met the
    ball 30-60 ms late."""
    from kickverify.ocp import solve

    sol = solve(op2x, KickSpec(), "foot-speed", starts=("analytic",))
    r = replay(op2x, sol.trajectory, "fixed-trunk")
    assert abs(r.impact_time - sol.t_impact) < 0.003
    assert r.impact_foot_speed == pytest.approx(sol.impact_foot_speed, rel=0.01)
    assert r.to_dict()["tracking_max_rad"] < 0.05


# ------------------------------------------------------------------------------- speed levers
def test_batch_replays_on_threads_are_the_serial_replays(op2x, kick, fixed):
    from kickverify.sim.batch import replay_many

    other = generate(op2x, KickSpec(envelope_fraction=0.7)).trajectory
    got = replay_many(op2x, [kick, other, kick], "fixed-trunk", workers=2)
    assert got[0] == fixed and got[2] == fixed
    assert got[1] == replay(op2x, other, "fixed-trunk")
    assert replay_many(op2x, [], "fixed-trunk", workers=2) == []
    with pytest.raises(ValueError):
        replay_many(op2x, [kick], "fixed-trunk", workers=0)


def test_the_ball_scene_takes_the_ball_once_it_is_clear(fixed, standing, kick):
    """The ball rolls on alone from its release; the series and the stored frames show it (not the
    robot scene's parked ball), without a gap."""
    from kickverify.sim.replay import PARK_HEIGHT_M

    for r in (fixed, standing):
        assert np.all(np.isfinite(r.ball_xy)) and np.all(np.isfinite(r.ball_z))
        assert r.ball_z.max() < 1.0 and r.frames[:, -5].max() < 1.0 < PARK_HEIGHT_M  # ball qpos z: never parked
        step = np.linalg.norm(np.diff(r.ball_xy, axis=0), axis=1)
        assert step.max() < 0.01  # < 10 m/s at 1 kHz: no jump at the hand-over
        assert r.ball_xy[-1] == pytest.approx(r.ball_rest_position[:2], abs=1e-12)
        assert r.simulated_time >= r.robot_time
    from kickverify.sim.replay import HOLD_AFTER_KICK_S

    duration = float(kick.t[-1] - kick.t[0])
    assert fixed.robot_time >= fixed.lead_time + duration - 1e-9  # the robot runs the whole trajectory
    assert standing.robot_time >= standing.lead_time + duration + HOLD_AFTER_KICK_S - 1e-9  # and the hold


def test_coarse_timestep_must_be_whole_control_periods(op2x, kick):
    with pytest.raises(SpecError):
        replay(op2x, kick, "fixed-trunk", coarse_timestep=0.0015)
