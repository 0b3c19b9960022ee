"""An animation of a replay: the kick at real time, then the impact again at 1/10 speed, looping,
as one animated WebP (or APNG for a ``.png`` path) written with Pillow.

The frames are :class:`kickverify.sim.render.Shots` renders of the side view (camera framed
from the robot's hip height and tracking foot and ball, the ball's trace drawn), each labelled
with its time from the impact and its speed. Real time: ``REAL_TIME_FPS`` frames per second
from ``REAL_TIME_WINDOW_S[0]`` to ``REAL_TIME_WINDOW_S[1]`` around the impact (clipped to what
the replay recorded), each shown 1/fps s. Slow motion: the same camera from
``SLOW_WINDOW_S[0]`` to ``SLOW_WINDOW_S[1]`` around the impact, a frame every
1/(fps · ``SLOW_FACTOR``) s of the replay (the stored states are 2 ms apart,
``replay.FRAME_PERIOD_S``), each shown 1/fps s: 1/10 speed.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from kickverify.errors import OutputError
from kickverify.sim.render import FRAME_HEIGHT, FRAME_WIDTH, Studio, label

REAL_TIME_FPS = 15
SLOW_FACTOR = 10
REAL_TIME_WINDOW_S = (-0.4, 0.5)
SLOW_WINDOW_S = (-0.03, 0.07)
FORMATS = {".webp": "WEBP", ".png": "PNG", ".apng": "PNG"}


@dataclass(frozen=True)
class Frame:
    t: float            #: s, trajectory clock
    duration_ms: int    #: how long it is shown
    speed: str          #: "real time" or "1/10 speed"


def schedule(t_hit: float, t_start: float, t_end: float, fps: int = REAL_TIME_FPS,
             slow: int = SLOW_FACTOR) -> list[Frame]:
    """The animation's frames for an impact at t_hit in a record from t_start to t_end (s)."""
    if not (fps > 0 and slow >= 1):
        raise ValueError("fps must be positive and the slow-motion factor at least 1")
    show = int(round(1000.0 / fps))
    out = []
    for window, step, speed in ((REAL_TIME_WINDOW_S, 1.0 / fps, "real time"),
                                (SLOW_WINDOW_S, 1.0 / (fps * slow), f"1/{slow} speed")):
        a = max(t_start, t_hit + window[0])
        b = min(t_end, t_hit + window[1])
        n = int(np.floor((b - a) / step + 1e-9)) + 1 if b >= a else 0
        out += [Frame(float(a + k * step), show, speed) for k in range(n)]
    if out:
        last = out[-1]
        out[-1] = Frame(last.t, last.duration_ms + 600, last.speed)  # a pause before the loop restarts
    return out


def animation(robot, result, path, *, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT,
              view: str = "side", studio: Studio | None = None) -> dict:
    """Render and write the animation of ``result`` (a ReplayResult) at ``path`` (.webp, or
    .png/.apng for APNG), atomically. Returns {"frames", "duration_s", "format"}."""
    from pathlib import Path

    from PIL import Image

    from kickverify.io import check_writable_file, write_atomic

    check_writable_file(path)
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise OutputError(f"{path}: an animation is written as .webp or .png (APNG); choose one of those suffixes")
    own = studio is None
    studio = Studio(width, height) if own else studio
    images, durations = [], []
    try:
        shots = studio.shots(robot, result)
        plan = schedule(shots.t_hit, shots.t_start, shots.t_end)
        if len(plan) < 2:
            raise OutputError("the replay recorded too little around the impact to animate")
        for f in plan:
            dt_ms = int(round((f.t - shots.t_hit) * 1000.0))
            hit = "impact" if np.isfinite(result.impact_time) else "planned impact (not hit)"
            text = [f"{f.speed}", f"{'+' if dt_ms > 0 else ''}{dt_ms} ms from {hit}"]
            images.append(Image.fromarray(label(shots.render(f.t, view), text)))
            durations.append(f.duration_ms)
    finally:
        if own:
            studio.close()
    buf = io.BytesIO()
    if fmt == "WEBP":
        images[0].save(buf, format="WEBP", save_all=True, append_images=images[1:], duration=durations,
                       loop=0, quality=80, method=0)
    else:
        images[0].save(buf, format="PNG", save_all=True, append_images=images[1:], duration=durations,
                       loop=0, compress_level=3)
    write_atomic(path, buf.getvalue())
    return {"frames": len(images), "duration_s": sum(durations) / 1000.0, "format": fmt}
