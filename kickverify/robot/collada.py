"""Vertices of a COLLADA (.dae) mesh, for MuJoCo, which reads STL, OBJ and MSH but not COLLADA.

ROS URDFs often give their collision meshes as COLLADA files (Romeo, iCub in example-robot-data).
MuJoCo collides a mesh as its convex hull, so its vertices are all a collision mesh needs: the
loader hands them to MuJoCo as the mesh's ``uservert`` (MuJoCo then builds the hull itself).

What is read (COLLADA 1.4/1.5, the subset ROS exporters write): every ``<geometry>``'s
``<vertices>`` POSITION source (a ``<float_array>`` read through its ``<accessor>`` stride), placed by
the ``<node>`` hierarchy of the scene that instantiates it (``<matrix>``, ``<translate>``,
``<rotate>``, ``<scale>``, applied in document order as the spec says), scaled by ``<unit meter>``
and turned Z-up from ``<up_axis>`` Y_UP (the spec's rotation; X_UP is refused). Geometries no
node instantiates are taken as they are. Anything else (materials, normals, faces, skins) is not
needed for a convex hull and is ignored.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np


def _strip(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _children(el, name):
    return [c for c in el if _strip(c.tag) == name]


def _floats(text) -> np.ndarray:
    return np.array([float(x) for x in (text or "").split()], float)


def _rotation(axis, angle_deg) -> np.ndarray:
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    t = math.radians(angle_deg)
    x, y, z = a
    c, s, C = math.cos(t), math.sin(t), 1.0 - math.cos(t)
    R = np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                  [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                  [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])
    out = np.eye(4)
    out[:3, :3] = R
    return out


def _node_transform(node) -> np.ndarray:
    """The node's local transform: its transformation elements multiplied in document order."""
    T = np.eye(4)
    for el in node:
        tag = _strip(el.tag)
        v = _floats(el.text) if tag in ("matrix", "translate", "rotate", "scale") else None
        if tag == "matrix" and v.size == 16:
            M = v.reshape(4, 4)
        elif tag == "translate" and v.size == 3:
            M = np.eye(4)
            M[:3, 3] = v
        elif tag == "rotate" and v.size == 4:
            if not np.any(v[:3]):
                continue
            M = _rotation(v[:3], v[3])
        elif tag == "scale" and v.size == 3:
            M = np.diag([v[0], v[1], v[2], 1.0])
        else:
            continue
        T = T @ M
    return T


def _geometry_positions(geometry) -> np.ndarray:
    mesh = next(iter(_children(geometry, "mesh")), None)
    if mesh is None:
        return np.zeros((0, 3))
    sources = {s.get("id"): s for s in _children(mesh, "source")}
    out = []
    for vertices in _children(mesh, "vertices"):
        for inp in _children(vertices, "input"):
            if inp.get("semantic") != "POSITION":
                continue
            src = sources.get((inp.get("source") or "").lstrip("#"))
            if src is None:
                continue
            arr = next(iter(_children(src, "float_array")), None)
            values = _floats(arr.text if arr is not None else "")
            stride = 3
            for tc in _children(src, "technique_common"):
                for acc in _children(tc, "accessor"):
                    stride = int(acc.get("stride", 3))
            if stride < 3 or values.size < stride:
                continue
            out.append(values[: values.size // stride * stride].reshape(-1, stride)[:, :3])
    return np.vstack(out) if out else np.zeros((0, 3))


def collada_vertices(path: str | Path) -> np.ndarray:
    """(N, 3) vertex positions of every geometry of the COLLADA file at ``path``, in metres, Z up,
    as placed by its scene. ValueError if the file is not COLLADA or holds no vertices."""
    root = ET.parse(str(path)).getroot()
    if _strip(root.tag) != "COLLADA":
        raise ValueError(f"{path} is not a COLLADA file (root <{_strip(root.tag)}>)")
    scale, up = 1.0, "Y_UP"  # the COLLADA defaults
    for asset in _children(root, "asset"):
        for unit in _children(asset, "unit"):
            scale = float(unit.get("meter", 1.0))
        for ua in _children(asset, "up_axis"):
            up = (ua.text or "Y_UP").strip()
    geometries = {}
    for lib in _children(root, "library_geometries"):
        for g in _children(lib, "geometry"):
            geometries[g.get("id")] = g
    placed = []
    used = set()

    def walk(node, T):
        T = T @ _node_transform(node)
        for inst in _children(node, "instance_geometry"):
            gid = (inst.get("url") or "").lstrip("#")
            g = geometries.get(gid)
            if g is None:
                continue
            used.add(gid)
            p = _geometry_positions(g)
            if len(p):
                placed.append(p @ T[:3, :3].T + T[:3, 3])
        for child in _children(node, "node"):
            walk(child, T)

    for lib in _children(root, "library_visual_scenes"):
        for scene in _children(lib, "visual_scene"):
            for node in _children(scene, "node"):
                walk(node, np.eye(4))
    for gid, g in geometries.items():
        if gid not in used:
            p = _geometry_positions(g)
            if len(p):
                placed.append(p)
    if not placed:
        raise ValueError(f"{path} holds no mesh vertices")
    v = np.vstack(placed) * scale
    if up == "Y_UP":    # the spec's conversion to Z up: (x, y, z) -> (x, -z, y)
        v = np.column_stack([v[:, 0], -v[:, 2], v[:, 1]])
    elif up != "Z_UP":
        raise ValueError(f"{path}: up_axis {up} is not converted (only Y_UP and Z_UP are)")
    return v
