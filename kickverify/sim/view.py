"""``kickverify view``: MuJoCo's interactive viewer (``mujoco.viewer``) on a replay.

The replay is simulated first (:func:`kickverify.sim.replay.replay`), then its recorded states
are played back in the viewer at real time, looping: the robot's stored poses and the ball's
recorded centre (:class:`kickverify.sim.render.Shots`), so what is seen is exactly what the
replay measured. It opens paused at the start; space plays and pauses, the right and left
arrow keys step 10 ms, backspace goes back to the start. The camera starts framed on the kicking
leg and the ball as the filmstrip's side view (the mouse moves it as usual).

The viewer needs a display: :func:`display_available` says whether there is one (Linux: DISPLAY
or WAYLAND_DISPLAY set); without one the CLI prints one line pointing to ``replay --render``.
"""

from __future__ import annotations

import os
import sys
import time

from kickverify.errors import OutputError

STEP_S = 0.01
"""s moved by one press of an arrow key."""
KEY_SPACE, KEY_RIGHT, KEY_LEFT, KEY_BACKSPACE = 32, 262, 263, 259  # GLFW key codes


def display_available() -> bool:
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def no_display_message(trajectory: str) -> str:
    return (f"no display to open MuJoCo's viewer on (DISPLAY is not set); render the replay instead: "
            f"kickverify replay {trajectory} --render kick.png")


class Player:
    """Playback state: the time shown, paused or playing, looping over the record."""

    def __init__(self, t_start: float, t_end: float):
        self.t_start, self.t_end = float(t_start), float(t_end)
        self.t = self.t_start
        self.paused = True

    def key(self, keycode: int) -> None:
        if keycode == KEY_SPACE:
            self.paused = not self.paused
        elif keycode == KEY_RIGHT:
            self.t = min(self.t_end, self.t + STEP_S)
        elif keycode == KEY_LEFT:
            self.t = max(self.t_start, self.t - STEP_S)
        elif keycode == KEY_BACKSPACE:
            self.t = self.t_start

    def advance(self, dt: float) -> None:
        if not self.paused:
            self.t += dt
            if self.t > self.t_end:  # loop
                self.t = self.t_start


def view(robot, result, trajectory_name: str = "TRAJECTORY.npz") -> None:
    """Open the viewer on ``result`` (a ReplayResult) and play it until the window is closed."""
    if not display_available():
        raise OutputError(no_display_message(trajectory_name))
    import mujoco
    import mujoco.viewer

    from kickverify.sim.render import CAMERA, Shots

    shots = Shots(None, robot, result)
    player = Player(shots.t_start, shots.t_end)
    shots.set_state(player.t)
    model, data = shots.scene.model, shots.data
    try:
        handle = mujoco.viewer.launch_passive(model, data, key_callback=player.key)
    except Exception as exc:  # no usable OpenGL display after all
        raise OutputError(f"cannot open MuJoCo's viewer ({exc}); {no_display_message(trajectory_name)}") from None
    with handle as viewer:
        foot = data.site_xpos[shots.scene.contact_site]
        ball = shots.ball_at(player.t)
        viewer.cam.lookat[:] = shots.framing.target("side", foot, ball, player.t - shots.t_hit)
        viewer.cam.distance = shots.framing.distance("side")
        viewer.cam.azimuth, viewer.cam.elevation = CAMERA["side"]["azimuth"], CAMERA["side"]["elevation"]
        last = time.perf_counter()
        while viewer.is_running():
            now = time.perf_counter()
            player.advance(now - last)
            last = now
            with viewer.lock():
                shots.set_state(player.t)
            viewer.sync()
            time.sleep(1.0 / 60.0)
