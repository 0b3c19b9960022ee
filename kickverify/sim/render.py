"""Pictures of a replay: a filmstrip of frames around the impact (side and front-side views,
each labelled with its time, the ball's trace drawn) and the frames of an animation
(:mod:`kickverify.sim.animate`).

Framing. The camera is sized from the robot, not from fixed numbers: the side view shows the
kicking leg and the ball (its vertical extent is ``LEG_VIEW_SCALE`` × the hip height, the kicking
leg's hip pitch axis above the floor in the stance), the front-side view the whole robot and the
ball (``ROBOT_VIEW_SCALE`` × the robot's height). Both track the kick: the point looked at is
between the striking point of the foot and the ball until the impact (both in the frame as the
foot comes through), then moves onto the ball as it leaves (over ``TRACK_BLEND_S``).

State at a time t: the robot's pose is the stored scene state (``ReplayResult.frames``, every
``replay.FRAME_PERIOD_S``) at or just before t; after the robot's simulation ended (the ball is
clear of it, see :mod:`kickverify.sim.replay`) the robot holds its last pose, which is what the
replay assumes. The ball is placed at its recorded centre at t (``ball_xy``, ``ball_z``: every
control tick, also while it rolls alone). The trace is the ball centre's path from its start up
to t, drawn into the scene as thin capsules.

MuJoCo's offscreen renderer needs an OpenGL context; on a machine without a display that is
OSMesa (Debian: ``libosmesa6``) selected by ``MUJOCO_GL=osmesa`` *before* mujoco is imported.
``kickverify replay --render`` sets it itself (:func:`prepare_environment`); a library caller
that imported mujoco already must have set it. Renderers are closed explicitly (their teardown
at interpreter exit prints an OpenGL error otherwise): use :class:`Studio` as a context manager.
Shadows, reflections and multisampling are off: on OSMesa they cost 5-10x per frame.
"""

from __future__ import annotations

import ctypes.util
import functools
import io
import math
import os
from dataclasses import dataclass

import numpy as np

from kickverify.errors import OutputError

FRAME_WIDTH = 320
FRAME_HEIGHT = 240
FRAME_OFFSETS_S = (-0.15, -0.05, 0.0, 0.02, 0.06, 0.30)
"""s relative to the measured impact (the trajectory's impact time if the ball was not hit); the
last frame shows the ball in flight."""
VIEWS = ("side", "front-side")
LEG_VIEW_SCALE = 1.25
"""Side view: vertical extent shown = this × the hip height."""
ROBOT_VIEW_SCALE = 1.05
"""Front-side view: vertical extent shown = this × the robot's height."""
TRACK_BLEND_S = 0.12
"""s after the impact over which the camera's target moves from foot-and-ball onto the ball."""
CAMERA = {"side": dict(azimuth=90.0, elevation=-12.0), "front-side": dict(azimuth=125.0, elevation=-20.0)}
"""MuJoCo free-camera angles (degrees): side = from the kicking side (−y) looking at +y;
front-side = from ahead and to the kicking side."""
LATERAL_SIDE_AZIMUTH = 180.0
"""deg: the side view of a lateral kick (±90°) looks from ahead of the robot back at it, across the
kick: from the kicking side the ball would hide the foot."""
TRACE_RGBA = (1.0, 0.45, 0.0, 0.9)
TRACE_WIDTH_PX = 3.0
TRACE_SEGMENTS = 60
BALL_RGBA = (1.0, 1.0, 1.0, 1.0)
RENDER_MESH_GRID_M = 0.004
"""m; convex visual meshes are drawn as the convex hull of their vertices snapped to this grid
(the OP2X's 63,000 hull triangles become 5,500; the shape moves by at most the grid's half
diagonal, 3.5 mm, and a frame renders 2.5x faster on OSMesa). Render scenes only; 0 turns it off."""
HEADLIGHT_AMBIENT = (0.45, 0.45, 0.45)
HEADLIGHT_DIFFUSE = (0.55, 0.55, 0.55)


def osmesa_available() -> bool:
    return ctypes.util.find_library("OSMesa") is not None


def prepare_environment() -> None:
    """Select OSMesa for MuJoCo's renderer; call before mujoco is imported. Raises OutputError
    when libOSMesa is missing (importing mujoco with MUJOCO_GL=osmesa would fail)."""
    if not osmesa_available():
        raise OutputError("cannot render: libOSMesa is not installed (Debian: apt-get install libosmesa6)")
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")


def impact_time(result) -> float:
    """s on the trajectory's clock: the measured first contact, else the planned impact."""
    return float(result.impact_time if np.isfinite(result.impact_time) else result.trajectory_impact_time)


def hip_height(robot) -> float:
    """m: the kicking leg's hip pitch axis above the floor in the stance (Pinocchio)."""
    import pinocchio as pin

    pm = robot.pin_model
    data = pm.createData()
    base = robot.stance_base_position() if robot.floating else np.zeros(3)
    q = robot.pin_configuration(robot.stance, base)
    pin.forwardKinematics(pm, data, q)
    # the first tree joint the hip pitch coordinate moves (its axis is the hip pitch axis)
    col = robot.coupling[:, robot.index(robot.kick.hip_pitch)]
    hip = pm.getJointId(robot.tree_joints[int(np.flatnonzero(col)[0])])
    return float(data.oMi[hip].translation[2])


@dataclass(frozen=True)
class Framing:
    """The camera's size from the robot: hip height and robot height in m."""

    hip_height: float
    robot_height: float
    fovy_deg: float = 45.0

    @classmethod
    def of(cls, robot, fovy_deg: float = 45.0) -> "Framing":
        return cls(hip_height=hip_height(robot), robot_height=float(robot.height()), fovy_deg=fovy_deg)

    def extent(self, view: str) -> float:
        """m of the scene shown vertically at the target's distance."""
        return LEG_VIEW_SCALE * self.hip_height if view == "side" else ROBOT_VIEW_SCALE * self.robot_height

    def distance(self, view: str) -> float:
        """Camera distance for :meth:`extent` with the vertical field of view fovy."""
        return self.extent(view) / (2.0 * math.tan(math.radians(self.fovy_deg) / 2.0))

    def target(self, view: str, foot, ball, t_rel: float, trunk=None) -> np.ndarray:
        """Point looked at, for positions of the striking point, the ball and (front-side) the
        trunk, at t_rel s from the impact."""
        w = 0.5 + 0.5 * min(1.0, max(0.0, t_rel / TRACK_BLEND_S))  # 0.5: between foot and ball; 1: the ball
        x, y = (1.0 - w) * np.asarray(foot[:2]) + w * np.asarray(ball[:2])
        if view != "side" and trunk is not None:
            x, y = 0.5 * (x + trunk[0]), 0.5 * (y + trunk[1])
        return np.array([x, y, (0.42 if view == "side" else 0.5) * self.extent(view)])


def read_binary_stl(path) -> np.ndarray:
    """(F, 3, 3) float triangles of a binary STL; raises ValueError for anything else."""
    blob = open(path, "rb").read()
    if len(blob) < 84:
        raise ValueError(f"{path}: not a binary STL")
    n = int(np.frombuffer(blob[80:84], "<u4")[0])
    if 84 + 50 * n != len(blob):
        raise ValueError(f"{path}: not a binary STL")
    rec = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    return np.frombuffer(blob, rec, count=n, offset=84)["v"].astype(float)


def is_convex(triangles: np.ndarray, tol: float = 5e-4, planes: int = 400) -> bool:
    """Every vertex lies behind (or within ``tol`` m of) the planes of ``planes`` triangles
    spread evenly over the mesh (all of them if fewer), oriented outwards from the vertices'
    centroid: the mesh is (as far as those planes tell) its own convex hull. A non-convex mesh
    has vertices in front of a large share of its faces' planes, so a spread sample finds it."""
    verts = _snap(triangles.reshape(-1, 3), 1e-6).reshape(-1, 3).astype(float)  # distinct vertices (µm)
    step = max(1, len(triangles) // planes)
    triangles = triangles[::step]
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n, axis=1)
    keep = norm > 1e-12
    n, a = n[keep] / norm[keep, None], a[keep]
    centre = verts.mean(axis=0)
    flip = np.einsum("ij,ij->i", n, a - centre) < 0
    n[flip] *= -1.0
    d = np.einsum("ij,ij->i", n, a)
    for i in range(0, len(n), 256):
        if (verts @ n[i:i + 256].T - d[i:i + 256]).max() > tol:
            return False
    return True


def _decimated(spec, grid: float):
    """Replace every convex binary-STL mesh of ``spec`` by its vertices snapped to ``grid`` (m),
    given without faces: MuJoCo then builds their convex hull. Other meshes are left alone."""
    from pathlib import Path

    if grid <= 0:
        return spec
    root = Path(spec.modelfiledir or ".") / (spec.compiler.meshdir or "")
    for mesh in spec.meshes:
        if not mesh.file or not mesh.file.lower().endswith(".stl"):
            continue
        path = Path(mesh.file) if Path(mesh.file).is_absolute() else root / mesh.file
        key = (str(path), grid)
        if key not in _DECIMATED:
            try:
                tri = read_binary_stl(path)
            except (OSError, ValueError):
                _DECIMATED[key] = None
            else:
                _DECIMATED[key] = _snap(tri.reshape(-1, 3) * np.asarray(mesh.scale, float), grid) \
                    if is_convex(tri) else None
        snapped = _DECIMATED[key]
        if snapped is not None and len(snapped) >= 12:
            mesh.file = ""
            mesh.scale = [1.0, 1.0, 1.0]
            mesh.uservert = snapped
    return spec


_DECIMATED: dict = {}


def _snap(verts: np.ndarray, grid: float) -> np.ndarray:
    """The distinct grid points (m) the vertices round to, flattened float32."""
    cells = np.round(verts / grid).astype(np.int64)
    lo = cells.min(axis=0)
    cells -= lo
    span = cells.max(axis=0) + 1
    flat = np.unique((cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2])
    z = flat % span[2]
    y = (flat // span[2]) % span[1]
    x = flat // (span[1] * span[2])
    return ((np.column_stack([x, y, z]) + lo) * grid).astype(np.float32).ravel()


class _RenderRobot:
    """The robot as :func:`kickverify.sim.replay.build_scene` sees it, with its convex meshes
    decimated for drawing (``RENDER_MESH_GRID_M``); everything else is the robot's own."""

    def __init__(self, robot):
        self._robot = robot

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def mj_spec(self):
        return _decimated(self._robot.mj_spec(), RENDER_MESH_GRID_M)


class Studio:
    """MuJoCo scenes and offscreen renderers for replays, reused across replays of the same
    robot, mode and ball (one model per such scene). A context manager: closes every renderer."""

    def __init__(self, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT):
        self.width, self.height = int(width), int(height)
        self._scenes: dict = {}
        self._framing: dict = {}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        for _, _, renderer in self._scenes.values():
            renderer.close()
        self._scenes.clear()

    def framing(self, robot) -> Framing:
        if id(robot) not in self._framing:
            self._framing[id(robot)] = Framing.of(robot)
        return self._framing[id(robot)]

    def scene(self, robot, result):
        import mujoco

        from kickverify.sim.replay import build_scene

        b = result.ball_params
        key = (id(robot), result.mode, repr(b), tuple(np.round(result.ball_start, 9)), result.timestep)
        if key not in self._scenes:
            scene = build_scene(_RenderRobot(robot), result.mode, b, result.ball_start, result.timestep)
            model = scene.model
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
            model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
            model.vis.quality.offsamples = 0
            model.vis.quality.numslices, model.vis.quality.numstacks = 20, 12  # spheres and capsules, the trace
            model.geom_rgba[scene.ball_geom] = BALL_RGBA
            model.vis.headlight.ambient[:] = HEADLIGHT_AMBIENT
            model.vis.headlight.diffuse[:] = HEADLIGHT_DIFFUSE
            try:
                renderer = mujoco.Renderer(model, height=self.height, width=self.width)
            except Exception as exc:  # no OpenGL context
                raise OutputError(f"cannot render: MuJoCo's offscreen renderer failed ({exc}); "
                                  "install libosmesa6 and run with MUJOCO_GL=osmesa") from None
            self._scenes[key] = (scene, mujoco.MjData(model), renderer)
        return self._scenes[key]

    def shots(self, robot, result) -> "Shots":
        return Shots(self, robot, result)


class Shots:
    """Renders one replay at chosen times and views (see the module docstring). Without a
    studio it only poses the scene (:meth:`set_state`), for the interactive viewer."""

    def __init__(self, studio: Studio | None, robot, result):
        import mujoco

        from kickverify.sim.replay import build_scene

        if len(result.frames) == 0:
            raise OutputError("the replay stored no frames to render")
        self.mujoco = mujoco
        self.robot, self.result = robot, result
        if studio is None:
            self.scene = build_scene(robot, result.mode, result.ball_params, result.ball_start, result.timestep)
            self.data, self.renderer = mujoco.MjData(self.scene.model), None
            self.framing = Framing.of(robot)
        else:
            self.scene, self.data, self.renderer = studio.scene(robot, result)
            self.framing = studio.framing(robot)
        self.t_hit = impact_time(result)
        from kickverify.spec import is_lateral

        self.lateral = is_lateral(getattr(result, "kick_direction_deg", 0.0) or 0.0)
        n = min(len(result.t), len(result.ball_xy), len(result.ball_z))
        self.ball_t = np.asarray(result.t[:n])
        self.ball_path = np.column_stack([result.ball_xy[:n], result.ball_z[:n]]) if n else np.zeros((0, 3))
        keep = np.all(np.isfinite(self.ball_path), axis=1)
        self.ball_t, self.ball_path = self.ball_t[keep], self.ball_path[keep]
        self.t_start = float(result.frame_times[0])
        self.t_end = float(max(result.frame_times[-1], self.ball_t[-1] if len(self.ball_t) else -np.inf))
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.option = mujoco.MjvOption()

    def ball_at(self, t: float) -> np.ndarray:
        """Recorded ball centre at t (m): the tick at or before t; the start before the record."""
        if len(self.ball_t) == 0 or t < self.ball_t[0]:
            return np.asarray(self.result.ball_start, float)
        i = int(np.searchsorted(self.ball_t, t, side="right")) - 1
        return self.ball_path[max(i, 0)]

    def set_state(self, t: float) -> float:
        """Put the scene in its state at t (trajectory clock); returns the time of the robot pose
        shown (the stored frame at or before t)."""
        r = self.result
        i = int(np.searchsorted(r.frame_times, t + 1e-9, side="right")) - 1
        i = min(max(i, 0), len(r.frame_times) - 1)
        d, m = self.data, self.scene.model
        d.qpos[:] = r.frames[i]
        bq = self.scene.ball_qpos
        d.qpos[bq:bq + 3] = self.ball_at(t)
        self.mujoco.mj_kinematics(m, d)
        return float(r.frame_times[i])

    def _add_trace(self, t: float) -> None:
        mujoco = self.mujoco
        upto = self.ball_path[self.ball_t <= t]
        if len(upto) < 2:
            return
        moved = np.linalg.norm(upto - upto[0], axis=1) > 1e-3
        if not moved.any():
            return
        path = upto[np.argmax(moved) - 1 if np.argmax(moved) > 0 else 0:]
        step = max(1, int(math.ceil(len(path) / TRACE_SEGMENTS)))
        pts = np.vstack([path[::step], path[-1:]])
        scn = self.renderer.scene
        rgba = np.array(TRACE_RGBA, np.float32)
        for a, b in zip(pts[:-1], pts[1:]):
            if scn.ngeom >= scn.maxgeom or np.linalg.norm(b - a) < 1e-6:
                continue
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, TRACE_WIDTH_PX, a, b)
            scn.ngeom += 1

    def render(self, t: float, view: str = "side", trace: bool = True) -> np.ndarray:
        """(H, W, 3) uint8 image of the scene at t from ``view``."""
        if view not in VIEWS:
            raise ValueError(f"view {view!r}: use one of {', '.join(VIEWS)}")
        mujoco = self.mujoco
        self.set_state(t)
        d = self.data
        foot = d.site_xpos[self.scene.contact_site]
        ball = self.ball_at(t)
        trunk = d.xpos[self.scene.trunk_body]
        cam = self.camera
        cam.lookat[:] = self.framing.target(view, foot, ball, t - self.t_hit, trunk)
        cam.distance = self.framing.distance(view)
        cam.azimuth = LATERAL_SIDE_AZIMUTH if view == "side" and self.lateral else CAMERA[view]["azimuth"]
        cam.elevation = CAMERA[view]["elevation"]
        r = self.renderer
        r.update_scene(d, camera=cam, scene_option=self.option)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
            r.scene.flags[flag] = False
        if trace:
            self._add_trace(t)
        return np.array(r.render())


# ------------------------------------------------------------------------------------ labels
@functools.lru_cache(maxsize=8)
def _font(size: int):
    """Pillow's default font at ``size`` px, loaded once per size (every frame's label uses it)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


def label(image: np.ndarray, lines, corner: str = "top-left", size: int = 14) -> np.ndarray:
    """The image with text lines drawn on a dark box in a corner (Pillow)."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(image)
    draw = ImageDraw.Draw(img, "RGBA")
    font = _font(size)
    text = "\n".join(lines)
    box = draw.multiline_textbbox((0, 0), text, font=font, spacing=2)
    w, h = box[2] - box[0] + 8, box[3] - box[1] + 8
    x = 4 if corner.endswith("left") else img.width - w - 4
    y = 4 if corner.startswith("top") else img.height - h - 4
    draw.rectangle([x, y, x + w, y + h], fill=(0, 0, 0, 150))
    draw.multiline_text((x + 4 - box[0], y + 4 - box[1]), text, font=font, fill=(255, 255, 255, 255), spacing=2)
    return np.asarray(img)


def offset_label(dt_s: float, impact: bool = False) -> str:
    """Time from the impact in ms; the impact frame (first state after the first contact) says so."""
    ms = int(round(dt_s * 1000.0))
    text = "0 ms" if ms == 0 else f"{'+' if ms > 0 else '-'}{abs(ms)} ms"
    return f"impact, {text}" if impact or ms == 0 else text


def frame_times(shots: Shots, offsets=FRAME_OFFSETS_S) -> list[float]:
    """Times of the filmstrip's frames: t_hit + offset, the impact frame the first stored state
    at or after the first contact (the foot on the ball), all inside what was recorded."""
    out = []
    ft = shots.result.frame_times
    for off in offsets:
        t = shots.t_hit + off
        if off == 0.0:
            after = ft[ft >= shots.t_hit - 1e-9]
            t = float(after[0]) if len(after) else t
        out.append(float(min(max(t, shots.t_start), shots.t_end)))
    return out


def filmstrip(robot, result, path, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT, *,
              offsets=FRAME_OFFSETS_S, views=VIEWS, studio: Studio | None = None) -> np.ndarray:
    """Render ``result`` (a ReplayResult) at ``offsets`` s around the impact, one row per view,
    each frame labelled with its time from the impact, and write the PNG at ``path`` (atomically).
    Returns the image (H·rows, W·columns, 3) uint8."""
    from PIL import Image

    from kickverify.io import check_writable_file, write_atomic

    check_writable_file(path)
    own = studio is None
    studio = Studio(width, height) if own else studio
    try:
        shots = studio.shots(robot, result)
        times = frame_times(shots, offsets)
        rows = []
        for view in views:
            tiles = []
            for k, t in enumerate(times):
                img = shots.render(t, view)
                text = [offset_label(t - shots.t_hit, impact=offsets[k] == 0.0)]
                if not np.isfinite(result.impact_time):  # times are from the planned impact
                    text[0] = text[0].replace("impact", "planned impact (the ball was not hit)")
                if k == len(times) - 1 and offsets[-1] > 0.1:
                    text[0] += ", ball in flight"
                if k == 0:
                    text.append(f"{view} view")
                tiles.append(label(img, text))
            rows.append(np.concatenate(tiles, axis=1))
    finally:
        if own:
            studio.close()
    strip = np.concatenate(rows, axis=0)
    buf = io.BytesIO()
    Image.fromarray(strip).save(buf, format="PNG", optimize=False, compress_level=6)
    write_atomic(path, buf.getvalue())
    return strip
