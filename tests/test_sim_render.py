"""Seeing a kick: the filmstrip's framing and frames, the animation's schedule and file, the
viewer's playback and its one-line refusal without a display."""

import os
import subprocess
import sys

import numpy as np
import pytest

from kickverify.sim import render

pytestmark = pytest.mark.skipif(not render.osmesa_available(), reason="libOSMesa is not installed (make test installs it)")


@pytest.fixture(scope="module")
def replayed(op2x, tmp_path_factory):
    """The analytic kick (file and its fixed-trunk replay). Pictures are made in a subprocess:
    MUJOCO_GL must be set before mujoco is imported, and this process imported it already."""
    from kickverify.analytic import generate
    from kickverify.sim.replay import replay

    traj = generate(op2x).trajectory
    path = tmp_path_factory.mktemp("kick") / "analytic.npz"
    traj.save(path)
    return path, replay(op2x, traj, "fixed-trunk")


def test_framing_from_the_robot(op2x):
    f = render.Framing.of(op2x)
    # the OP2X's hip pitch axis 0.676 m above the floor in the stance (robot/op2x/README, "Stance")
    assert f.hip_height == pytest.approx(0.676, abs=1e-3)
    assert f.robot_height == pytest.approx(1.29365, abs=1e-5)
    # distance for a vertical extent E at fovy 45 deg: E / (2 tan 22.5 deg); E = 1.25 x 0.676 m
    assert f.distance("side") == pytest.approx(1.25 * 0.6758 / (2 * 0.41421356), rel=1e-3)
    assert f.distance("front-side") == pytest.approx(1.05 * 1.29365 / (2 * 0.41421356), rel=1e-6)
    # tracking: between foot and ball until the impact, on the ball after TRACK_BLEND_S
    foot, ball = np.array([0.1, -0.08, 0.05]), np.array([0.5, -0.08, 0.11])
    assert f.target("side", foot, ball, -0.1)[0] == pytest.approx(0.3)
    assert f.target("side", foot, ball, 0.0)[0] == pytest.approx(0.3)
    assert f.target("side", foot, ball, render.TRACK_BLEND_S + 0.01)[0] == pytest.approx(0.5)
    taller = render.Framing(hip_height=1.0, robot_height=1.85)
    assert taller.distance("front-side") / f.distance("front-side") == pytest.approx(1.85 / 1.29365)


def test_frames_around_the_impact(op2x, replayed):
    _, result = replayed
    shots = render.Shots(None, op2x, result)
    times = render.frame_times(shots)
    assert len(times) == len(render.FRAME_OFFSETS_S)
    i0 = render.FRAME_OFFSETS_S.index(0.0)
    # the impact frame is the first stored state at or after the first contact: the foot on the ball
    assert result.impact_time <= times[i0] < result.impact_time + 0.0021
    shots.set_state(times[i0])
    m, d = shots.scene.model, shots.data
    import mujoco

    mujoco.mj_collision(m, d)
    touching = [c for c in range(d.ncon) if shots.scene.ball_geom in d.contact.geom[c]
                and shots.scene.foot_geoms[[g for g in d.contact.geom[c] if g != shots.scene.ball_geom][0]]]
    assert touching, "the impact frame must show the foot touching the ball"
    for t, off in zip(times, render.FRAME_OFFSETS_S):
        if off != 0.0:
            assert t == pytest.approx(result.impact_time + off, abs=1e-9)
    # the ball is placed at its recorded centre, also after the robot's simulation ended
    late = result.t[-1] - 0.5
    k = int(np.searchsorted(result.t, late, side="right")) - 1
    assert np.allclose(shots.ball_at(late), [*result.ball_xy[k], result.ball_z[k]])
    assert shots.ball_at(result.t[0] - 1.0).tolist() == list(result.ball_start)


def test_labels():
    assert render.offset_label(-0.15) == "-150 ms" and render.offset_label(0.0004) == "impact, 0 ms"
    assert render.offset_label(0.02) == "+20 ms" and render.offset_label(0.0012, impact=True) == "impact, +1 ms"
    img = render.label(np.zeros((60, 120, 3), np.uint8) + 40, ["+20 ms"])
    assert img.shape == (60, 120, 3) and img.max() == 255 and img[40:, :].max() == 40  # text top-left only


def test_animation_schedule():
    from kickverify.sim import animate

    assert (animate.REAL_TIME_WINDOW_S, animate.SLOW_WINDOW_S) == ((-0.4, 0.5), (-0.03, 0.07))
    frames = animate.schedule(t_hit=0.3, t_start=-0.05, t_end=2.0, fps=20, slow=10)
    real = [f for f in frames if f.speed == "real time"]
    slow = [f for f in frames if f.speed == "1/10 speed"]
    # real time: -0.4..+0.5 s around the impact clipped at the record's start -0.05 s, every 50 ms
    assert real[0].t == pytest.approx(-0.05) and real[-1].t == pytest.approx(0.8) and len(real) == 18
    assert all(f.duration_ms == 50 for f in real)
    # slow motion: -30..+70 ms around the impact every 5 ms of replay, shown 50 ms each: 1/10 speed
    assert slow[0].t == pytest.approx(0.27) and slow[-1].t == pytest.approx(0.37) and len(slow) == 21
    assert np.allclose(np.diff([f.t for f in slow]), 0.005)
    assert [f.duration_ms for f in slow[:-1]] == [50] * 20 and slow[-1].duration_ms == 650  # pause before the loop
    with pytest.raises(ValueError):
        animate.schedule(0.3, 0.0, 1.0, fps=0)


SCRIPT = """
import sys
from kickverify.sim import render
render.prepare_environment()
from kickverify.robot import load_robot
from kickverify.sim.replay import replay
from kickverify.sim import animate
from kickverify.trajectory import KickTrajectory
robot = load_robot("op2x")
result = replay(robot, KickTrajectory.load(sys.argv[1]), "fixed-trunk")
with render.Studio(160, 120) as studio:
    render.filmstrip(robot, result, sys.argv[2], studio=studio)
    info = animate.animation(robot, result, sys.argv[3], studio=studio)
    animate.animation(robot, result, sys.argv[4], studio=studio)
print(info["frames"])
"""


def test_filmstrip_and_animation_files(replayed, tmp_path):
    from PIL import Image

    kick, result = replayed
    strip, webp, apng = tmp_path / "strip.png", tmp_path / "kick.webp", tmp_path / "kick.png"
    run = subprocess.run([sys.executable, "-c", SCRIPT, str(kick), str(strip), str(webp), str(apng)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    img = np.asarray(Image.open(strip).convert("RGB"))
    assert img.shape == (2 * 120, len(render.FRAME_OFFSETS_S) * 160, 3)  # side row, front-side row
    # the ball's trace (orange) is drawn in the ball-in-flight frame, not before the impact
    orange = (img[..., 0] > 180) & (img[..., 1] > 60) & (img[..., 1] < 160) & (img[..., 2] < 60)
    assert orange[:120, -160:].sum() > 20 and orange[:120, :160].sum() == 0
    n = int(run.stdout.split()[-1])
    for path, fmt in ((webp, "WEBP"), (apng, "PNG")):
        with Image.open(path) as im:
            assert im.format == fmt and im.is_animated and im.n_frames == n > 20


def test_animation_needs_a_known_suffix(op2x, replayed, tmp_path):
    from kickverify.errors import OutputError
    from kickverify.sim import animate

    with pytest.raises(OutputError, match="webp"):
        animate.animation(op2x, replayed[1], tmp_path / "kick.gif")


def test_viewer_playback():
    from kickverify.sim.view import KEY_BACKSPACE, KEY_LEFT, KEY_RIGHT, KEY_SPACE, Player

    p = Player(-0.1, 1.0)
    assert p.paused and p.t == -0.1  # opens paused at the start
    p.advance(0.5)
    assert p.t == -0.1
    p.key(KEY_SPACE)
    p.advance(0.5)
    assert p.t == pytest.approx(0.4)
    p.advance(0.7)  # past the end: loops to the start
    assert p.t == -0.1
    p.key(KEY_RIGHT), p.key(KEY_RIGHT), p.key(KEY_LEFT)
    assert p.t == pytest.approx(-0.09)
    p.key(KEY_BACKSPACE)
    assert p.t == -0.1


def test_view_without_a_display_is_one_line(replayed):
    kick, _ = replayed
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "view", str(kick)], capture_output=True, text=True, env=env)
    assert run.returncode == 2 and run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "no display" in lines[0] and "--render" in lines[0], run.stderr
