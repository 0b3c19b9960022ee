"""Self-collision pairs decided from the robot itself, and the ``[collisions]`` table.

MuJoCo filters contacts between a body and its parent only. Collision meshes of links two apart
in a chain (a hip-yaw housing and the thigh, a shank and the foot, two wrist links) often overlap
in every pose: left in, such a contact locks the joints between them. So at load the loader asks
MuJoCo for the contacts between the robot's own collision geoms (each link a body of its own,
nothing fused; the floor and the world ignored) within ``TOUCH_M``

- in the stance pose, and
- over ``samples`` poses drawn uniformly within the joint limits (seeded: every load finds the
  same pairs),

and excludes a pair of moving bodies (MuJoCo ``<exclude>``) when it touches in the stance or in at
least ``fraction`` of the sampled poses: geometry that overlaps wherever the joints are is part of
the mechanism, not a collision. Pairs that touch only in some poses (an arm reaching into the
trunk) stay in. The TOML can add pairs and keep pairs in::

    [collisions]
    exclude = [["leg_left_1_link", "leg_left_3_link"]]   # links (URDF) or bodies (MJCF)
    include = [["arm_left_7_link", "leg_left_3_link"]]   # keep these even if detected
    detect = true          # false: only the pairs in exclude
    samples = 200          # sampled poses (0: the stance only)
    fraction = 0.5         # share of the sampled poses a pair must touch in to be excluded

A pair names two links; a link fixed to another (a sensor frame, a URDF fixed joint) stands for the
moving body it rides on, and the exclusion covers every geom of both bodies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kickverify.errors import RobotFileError

TOUCH_M = 0.001
"""m; geoms this close count as touching."""
SAMPLES = 200
"""Poses sampled within the joint limits (besides the stance)."""
FRACTION = 0.5
"""A pair touching in at least this share of the sampled poses is excluded."""
SEED = 20240
"""Seed of the sampled poses (fixed: the same robot gives the same pairs)."""


@dataclass(frozen=True)
class CollisionSettings:
    detect: bool = True
    exclude: tuple = ()   #: ((link, link), ...) from the TOML
    include: tuple = ()
    samples: int = SAMPLES
    fraction: float = FRACTION


@dataclass(frozen=True)
class SelfCollisions:
    """What the loader decided. Pairs are (body, body) of the MuJoCo model, sorted by name."""

    excluded: tuple = ()                              #: the pairs MuJoCo does not collide
    in_stance: tuple = ()                             #: detected: touching in the stance
    sampled: dict = field(default_factory=dict)       #: detected: pair -> share of sampled poses (≥ fraction)
    from_file: tuple = ()                             #: [collisions] exclude
    kept: tuple = ()                                  #: [collisions] include that detection would have excluded
    samples: int = 0

    def notice(self) -> str | None:
        """One line naming the excluded pairs, or None when there are none."""
        if not self.excluded:
            return None
        why = []
        for a, b in self.excluded:
            tags = []
            if (a, b) in self.from_file:
                tags.append("[collisions] exclude")
            if (a, b) in self.in_stance:
                tags.append("touching in the stance")
            if (a, b) in self.sampled:
                tags.append(f"in {100 * self.sampled[(a, b)]:.0f} % of {self.samples} sampled poses")
            tag = ", ".join(tags)
            why.append(f"{a}-{b} ({tag})")
        kept = f"; kept by [collisions] include: {', '.join(f'{a}-{b}' for a, b in self.kept)}" if self.kept else ""
        return (f"self-collision: {len(self.excluded)} pair(s) of links excluded in MuJoCo: {', '.join(why)}{kept}"
                " (set [collisions] include/exclude to change)")


def _pair(a: str, b: str) -> tuple:
    return (a, b) if a <= b else (b, a)


def settings_from_table(table, path) -> CollisionSettings:
    """The ``[collisions]`` table of a robot TOML (RobotFileError naming the problem)."""
    if table is None:
        return CollisionSettings()
    if not isinstance(table, dict):
        raise RobotFileError(f"{path}: [collisions] must be a table with exclude, include, detect, samples, fraction")
    unknown = set(table) - {"exclude", "include", "detect", "samples", "fraction"}
    if unknown:
        raise RobotFileError(f"{path}: [collisions] has unknown key(s) {', '.join(sorted(unknown))}; "
                             "use exclude, include, detect, samples, fraction")

    def pairs(key):
        value = table.get(key, [])
        if not isinstance(value, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(isinstance(n, str) for n in p) for p in value):
            raise RobotFileError(f"{path}: [collisions] {key} must be a list of [\"link\", \"link\"] pairs")
        for a, b in value:
            if a == b:
                raise RobotFileError(f"{path}: [collisions] {key} pair [{a!r}, {b!r}] names one link twice")
        return tuple(tuple(p) for p in value)

    detect = table.get("detect", True)
    if not isinstance(detect, bool):
        raise RobotFileError(f"{path}: [collisions] detect = {detect!r} must be true or false")
    samples = table.get("samples", SAMPLES)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
        raise RobotFileError(f"{path}: [collisions] samples = {samples!r} must be a whole number >= 0")
    fraction = table.get("fraction", FRACTION)
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0.0 < fraction <= 1.0:
        raise RobotFileError(f"{path}: [collisions] fraction = {fraction!r} must lie in (0, 1]")
    return CollisionSettings(detect=detect, exclude=pairs("exclude"), include=pairs("include"),
                             samples=int(samples), fraction=float(fraction))


def _unfused(spec_builder):
    """The robot's MuJoCo model with every link a body of its own (nothing fused)."""
    spec = spec_builder()
    spec.compiler.fusestatic = False
    return spec.compile()


def _rep(model, body: int) -> str:
    """Name of the moving body ``body`` rides on (its weld body)."""
    import mujoco

    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.body_weldid[body]))


def _resolve(model, names, path, key) -> tuple:
    import mujoco

    out = []
    for a, b in names:
        reps = []
        for n in (a, b):
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)
            if i <= 0:
                raise RobotFileError(f"{path}: [collisions] {key} names {n!r}, which is not a link (body) with a "
                                     "place in MuJoCo's model; use a link name of the description")
            reps.append(_rep(model, i))
        if reps[0] == reps[1]:
            raise RobotFileError(f"{path}: [collisions] {key} pair [{a!r}, {b!r}]: both ride on body {reps[0]}, "
                                 "which never collides with itself")
        out.append(_pair(*reps))
    return tuple(dict.fromkeys(out))


def touching_pairs(model, data, margin: float = TOUCH_M) -> set:
    """Pairs of moving bodies (weld names) with robot geoms within ``margin`` in ``data``'s pose
    (geoms on the world body, the floor, are left out). Needs the positions computed
    (mj_kinematics, or mj_forward) and uses the model's own contact filters (parent-child,
    exclusions, contype/conaffinity)."""
    import mujoco

    saved = np.array(model.geom_margin)
    model.geom_margin[:] = margin
    try:
        mujoco.mj_collision(model, data)
        out = set()
        for c in range(data.ncon):
            g1, g2 = data.contact.geom[c]
            b1, b2 = model.geom_bodyid[g1], model.geom_bodyid[g2]
            if model.body_weldid[b1] == 0 or model.body_weldid[b2] == 0:
                continue
            if data.contact.dist[c] <= margin:
                out.add(_pair(_rep(model, b1), _rep(model, b2)))
    finally:
        model.geom_margin[:] = saved
    return out


def decide(spec_builder, tree_joints, poses_tree, settings: CollisionSettings, path) -> SelfCollisions:
    """The pairs to exclude. ``poses_tree``: (K, n_tree) tree joint values, the stance first, then
    the sampled poses (module docstring)."""
    import mujoco

    model = _unfused(spec_builder)
    from_file = _resolve(model, settings.exclude, path, "exclude")
    include = _resolve(model, settings.include, path, "include")
    in_stance, sampled = set(), {}
    n_samples = max(0, len(poses_tree) - 1)
    if settings.detect:
        data = mujoco.MjData(model)
        adr = [int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in tree_joints]
        counts: dict = {}
        for k, q in enumerate(poses_tree):
            data.qpos[:] = model.qpos0
            data.qpos[adr] = q
            mujoco.mj_kinematics(model, data)
            pairs = touching_pairs(model, data)
            if k == 0:
                in_stance = pairs
            else:
                for p in pairs:
                    counts[p] = counts.get(p, 0) + 1
        if n_samples:
            sampled = {p: c / n_samples for p, c in counts.items() if c / n_samples >= settings.fraction}
    detected = set(in_stance) | set(sampled)
    excluded = sorted((detected | set(from_file)) - set(include))
    kept = tuple(sorted(set(include) & detected))
    return SelfCollisions(excluded=tuple(excluded), in_stance=tuple(sorted(in_stance)),
                          sampled={p: sampled[p] for p in sorted(sampled)}, from_file=from_file,
                          kept=kept, samples=n_samples)


def sample_poses(coupling, lower, upper, stance, samples: int, seed: int = SEED) -> np.ndarray:
    """(1 + samples, n_tree): the stance, then independent coordinates drawn uniformly within their
    limits (±π where a limit is infinite), mapped to tree joints by the coupling."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    q = rng.uniform(lo, hi, size=(samples, len(stance)))
    return np.vstack([coupling @ np.asarray(stance, float), q @ np.asarray(coupling).T])


def exclusion_builder(spec_builder, excluded):
    """A spec builder like ``spec_builder`` whose specs exclude ``excluded``: each pair is
    expanded to every body (fused or not) of the two weld groups, so it holds whatever the
    compiler fuses."""
    if not excluded:
        return spec_builder
    model = _unfused(spec_builder)
    import mujoco

    groups: dict = {}
    for b in range(1, model.nbody):
        groups.setdefault(_rep(model, b), []).append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b))
    expanded = [(a, b) for p, q in excluded for a in groups[p] for b in groups[q]]

    def build():
        spec = spec_builder()
        for a, b in expanded:
            spec.add_exclude(bodyname1=a, bodyname2=b)
        return spec

    return build


def geom_points(model, data, body: int) -> np.ndarray:
    """(N, 3) world points of the collision geometry of ``body`` in ``data``'s pose (positions
    computed): mesh vertices, the lowest point of spheres, the bounding-box corners of other
    primitives. Geoms that collide with nothing (visual ones) are left out."""
    import mujoco

    pts = []
    for g in np.flatnonzero(model.geom_bodyid == body):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        R, c = data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
        kind = model.geom_type[g]
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            k = model.geom_dataid[g]
            v = model.mesh_vert[model.mesh_vertadr[k]:model.mesh_vertadr[k] + model.mesh_vertnum[k]]
            pts.append(v @ R.T + c)
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            pts.append((c - np.array([0.0, 0.0, model.geom_size[g][0]]))[None, :])
        else:
            aabb = model.geom_aabb[g]
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * aabb[3:] + aabb[:3]
            pts.append(corners @ R.T + c)
    return np.vstack(pts) if pts else np.zeros((0, 3))


# ---------------------------------------------------------------------------------------------
# [feet]: a sole's collision shape (MuJoCo only; Pinocchio has no contacts, the sole frame stays)
#
#     [feet.left_sole]          # a [kick] sole or support frame (a MuJoCo site)
#     box = "spheres"           # one box over the foot's collision spheres (below), or
#     box = { half_size = [hx, hy, hz], center = [cx, cy, cz] }   # m, in the sole frame
#
# Either way the box replaces every collision sphere of the frame's body and is aligned with
# the frame. "spheres": the box spans the spheres' centres in x and y (the floor pushes on a
# sphere only under its centre, so this rectangle is the polygon the spheres could push on)
# and their full extent in z (the bottom where the spheres' lowest point was). A URDF foot that
# touches the floor through a few tiny spheres (the Unitree G1: four 5 mm spheres) rocks on them
# in MuJoCo; the box is a flat sole of the same footprint.

@dataclass(frozen=True)
class SoleBox:
    frame: str
    source: str                               #: "spheres" or "given"
    half_size: tuple = ()                     #: m, in the frame ("given" only; "spheres": from the model)
    center: tuple = ()


def sole_boxes_from_table(table, path, frames) -> tuple:
    """The ``[feet]`` table of a robot TOML as SoleBox entries (RobotFileError naming the problem);
    ``frames``: the names it may use (the sites the kick needs)."""
    if table is None:
        return ()
    if not isinstance(table, dict):
        raise RobotFileError(f"{path}: [feet] must be a table of sole frames, e.g. [feet.left_sole] box = \"spheres\"")
    out = []
    for frame, entry in table.items():
        if frame not in frames:
            raise RobotFileError(f"{path}: [feet] names {frame!r}, which is not a frame of the kick; "
                                 f"use one of {', '.join(frames)}")
        if not isinstance(entry, dict) or set(entry) != {"box"}:
            raise RobotFileError(f"{path}: [feet.{frame}] must hold exactly box = \"spheres\" or "
                                 "box = {{ half_size = [hx, hy, hz], center = [cx, cy, cz] }}")
        box = entry["box"]
        if box == "spheres":
            out.append(SoleBox(frame=frame, source="spheres"))
            continue
        if not isinstance(box, dict) or set(box) != {"half_size", "center"}:
            raise RobotFileError(f"{path}: [feet.{frame}] box = {box!r}; use \"spheres\" or "
                                 "{ half_size = [hx, hy, hz], center = [cx, cy, cz] } (m, in the frame)")
        vals = {}
        for key in ("half_size", "center"):
            v = box[key]
            if (not isinstance(v, list) or len(v) != 3
                    or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
                raise RobotFileError(f"{path}: [feet.{frame}] box.{key} must be three numbers (m)")
            vals[key] = tuple(float(x) for x in v)
        if min(vals["half_size"]) <= 0:
            raise RobotFileError(f"{path}: [feet.{frame}] box.half_size {list(vals['half_size'])} must be > 0 on every axis")
        out.append(SoleBox(frame=frame, source="given", half_size=vals["half_size"], center=vals["center"]))
    return tuple(out)


def _quat_mat(q) -> np.ndarray:
    import mujoco

    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, float) / np.linalg.norm(q))
    return R.reshape(3, 3)


def box_over_spheres(centres, radii, site_pos, site_quat):
    """(half size, centre) in the site's frame of the box over spheres given in its body's frame:
    the centres' rectangle in the frame's x and y, the spheres' full extent along its z."""
    R = _quat_mat(site_quat)
    P = (np.asarray(centres, float) - np.asarray(site_pos, float)) @ R   # rows: R^T (c - s)
    r = np.asarray(radii, float)
    lo = np.array([P[:, 0].min(), P[:, 1].min(), (P[:, 2] - r).min()])
    hi = np.array([P[:, 0].max(), P[:, 1].max(), (P[:, 2] + r).max()])
    return (hi - lo) / 2, (hi + lo) / 2


def apply_sole_boxes(spec, boxes, where: str) -> None:
    """Replace, in the MjSpec ``spec`` (sites already added), each SoleBox's body's collision
    spheres by one box geom aligned with its frame; the box takes the first sphere's contact
    settings. RobotFileError naming the problem."""
    import mujoco

    for sb in boxes:
        site = spec.site(sb.frame)
        if site is None:
            raise RobotFileError(f"{where}: [feet] frame {sb.frame} is not a MuJoCo site")
        body = site.parent
        spheres = [g for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE and (g.contype or g.conaffinity)]
        if sb.source == "spheres":
            if len(spheres) < 2:
                raise RobotFileError(f"{where}: [feet.{sb.frame}] box = \"spheres\" but body {body.name} has "
                                 f"{len(spheres)} collision sphere(s); give half_size and center")
            h, c = box_over_spheres([g.pos for g in spheres], [g.size[0] for g in spheres], site.pos, site.quat)
            if min(h[:2]) <= 0:
                raise RobotFileError(f"{where}: [feet.{sb.frame}] the collision spheres of {body.name} lie on a line: "
                                 "no box; give half_size and center")
        else:
            h, c = np.asarray(sb.half_size), np.asarray(sb.center)
        like = spheres[0] if spheres else None
        R = _quat_mat(site.quat)
        box = body.add_geom(name=f"{sb.frame}_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(h),
                            pos=list(np.asarray(site.pos) + R @ c), quat=list(site.quat))
        if like is not None:
            for attr in ("contype", "conaffinity", "condim", "friction", "solref", "solimp", "solmix",
                         "priority", "margin", "gap", "group"):
                setattr(box, attr, getattr(like, attr))
        for g in spheres:
            spec.delete(g)
