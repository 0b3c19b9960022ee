"""Filmstrip of a replay: a few frames from before the impact to after, side by side in one PNG.

MuJoCo's offscreen renderer needs an OpenGL context; on a machine without a display that is
OSMesa (Debian: ``libosmesa6``) selected by ``MUJOCO_GL=osmesa`` *before* mujoco is imported.
``kickverify replay --render`` sets it itself (:func:`prepare_environment`); a library caller
that imported mujoco already must have set it. The renderer is closed explicitly (its teardown
at interpreter exit prints an OpenGL error otherwise).
"""

from __future__ import annotations

import ctypes.util
import io
import os

import numpy as np

from kickverify.errors import OutputError

FRAME_WIDTH = 320
FRAME_HEIGHT = 240
FRAME_OFFSETS_S = (-0.15, -0.05, 0.0, 0.05, 0.15, 0.3)
"""s relative to the measured impact (the trajectory's impact time if the ball was not hit)."""


def osmesa_available() -> bool:
    return ctypes.util.find_library("OSMesa") is not None


def prepare_environment() -> None:
    """Select OSMesa for MuJoCo's renderer; call before mujoco is imported. Raises OutputError
    when libOSMesa is missing (importing mujoco with MUJOCO_GL=osmesa would fail)."""
    if not osmesa_available():
        raise OutputError("cannot render: libOSMesa is not installed (Debian: apt-get install libosmesa6)")
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")


def filmstrip(robot, result, path, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT) -> np.ndarray:
    """Render frames of ``result`` (a ReplayResult) around the impact and write them, left to
    right, as one PNG at ``path`` (written atomically). Returns the image (H, W·n, 3) uint8."""
    import mujoco
    from matplotlib import image as mpimg

    from kickverify.sim.replay import build_scene
    from kickverify.io import check_writable_file, write_atomic

    check_writable_file(path)
    if len(result.frames) == 0:
        raise OutputError("the replay stored no frames to render")
    scene = build_scene(robot, result.mode, result.ball_params, result.ball_start, result.timestep)
    model = scene.model
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    data = mujoco.MjData(model)
    t_hit = result.impact_time if np.isfinite(result.impact_time) else result.trajectory_impact_time
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = [float(result.ball_start[0]) - 0.1, float(result.ball_start[1]), 0.42]
    camera.distance = 2.4
    camera.azimuth = -60.0
    camera.elevation = -12.0
    images = []
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # no OpenGL context
        raise OutputError(f"cannot render: MuJoCo's offscreen renderer failed ({exc}); "
                          "install libosmesa6 and run with MUJOCO_GL=osmesa") from None
    try:
        for offset in FRAME_OFFSETS_S:
            i = int(np.argmin(np.abs(result.frame_times - (t_hit + offset))))
            data.qpos[:] = result.frames[i]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            images.append(np.array(renderer.render()))
    finally:
        renderer.close()
    strip = np.concatenate(images, axis=1)
    buf = io.BytesIO()
    mpimg.imsave(buf, strip, format="png")
    write_atomic(path, buf.getvalue())
    return strip
