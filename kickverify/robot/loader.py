"""Read a robot TOML (and the URDF/MJCF it points to) into a RobotModel.

Every problem in a user's files raises RobotFileError with one line naming the file, the problem
and the fix. The TOML format is specified in the repository README ("Robot files").
"""

from __future__ import annotations

import functools
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from kickverify.io import read_toml
from kickverify.errors import RobotFileError
from kickverify.robot.collada import collada_vertices as _collada_vertices
from kickverify.robot import collisions as selfcollision
from kickverify.robot.model import Actuator, KickLeg, RobotModel, joint_chain


BUILTIN = {"op2x": Path(__file__).resolve().parent / "op2x" / "op2x.toml"}

BALANCE_KEYS = ("settle_s", "shift_s", "lift_s", "k_dcm", "k_com_lateral", "k_com_sagittal", "k_roll", "d_roll",
                "k_pitch", "d_pitch", "sagittal", "cop_margin", "shift_zmp_margin", "clip_cop",
                "track_shift")
"""Keys of a robot TOML's ``[balance]`` table: the standing controller's figures
(``kickverify.sim.balance``); every one is optional, what is missing is derived from the model."""
TRACKING_LAWS = ("scale", "qp")  #: sim.wholebody.LAWS (the robot layer does not import the simulator)
STANDING_KEYS = ("envelope_margin", "speed_margin", "tracking_law", "torsion_fraction", "wrench_smoothing",
                 "max_cpu_s")
"""Keys of a robot TOML's ``[standing]`` table: the robot's defaults for the whole-body standing
kick (``kickverify solve --mode standing`` and its replay); every one is optional:
``envelope_margin`` (the standing OCP's share of every actuator envelope, [0.2, 1]; default 1),
``speed_margin`` (the share of every no-load speed the standing plan may reach, [0.5, 1]; default
``ocp.standing.SPEED_MARGIN``), ``wrench_smoothing`` (the price of the floor wrench's knot-to-knot
change, m/s per (m g)², [0, 1000]; default ``ocp.standing.WRENCH_SMOOTHING``),
``tracking_law`` (the whole-body tracker's law, ``"scale"`` or ``"qp"``; default
``sim.wholebody.TRACK_LAW``), ``torsion_fraction`` (the yaw-moment limit's friction radius as a
share of the support sole's smaller half-size, (0, 1]; default ``ocp.standing.TORSION_FRACTION``),
``max_cpu_s`` (IPOPT's CPU limit per standing problem, s; default ``ocp.problem.MAX_CPU_S`` per 100
intervals). An argument given to ``solve``/``replay`` (or on the command line) wins over the file."""


def builtin_names() -> list[str]:
    return sorted(BUILTIN)


def load_robot(name_or_path: str | os.PathLike = "op2x") -> RobotModel:
    """Load a built-in robot by name (``op2x``) or a user robot from its TOML file."""
    key = str(name_or_path)
    path = BUILTIN.get(key, Path(key))
    if not path.exists():
        hint = f"built-in robots: {', '.join(builtin_names())}"
        raise RobotFileError(f"robot file {key} not found ({hint}, or give the path of a robot TOML file)")
    if path.is_dir():
        raise RobotFileError(f"robot file {path} is a directory: give the path of a robot TOML file")
    return _build(path, read_toml(path, RobotFileError, "robot"))


# ---------------------------------------------------------------------------------------------
def _need(table: dict, key: str, path: Path, where: str):
    if key not in table:
        raise RobotFileError(f"{path}: [{where}] has no '{key}'; add it (see README, Robot files)")
    return table[key]


def _number(value, path: Path, what: str, positive: bool = False, nonnegative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RobotFileError(f"{path}: {what} = {value!r} is not a number")
    value = float(value)
    if not math.isfinite(value):
        raise RobotFileError(f"{path}: {what} = {value} is not finite; give a finite number")
    if positive and value <= 0:
        raise RobotFileError(f"{path}: {what} = {value:g} must be positive")
    if nonnegative and value < 0:
        raise RobotFileError(f"{path}: {what} = {value:g} must not be negative")
    return value


def _check_description(desc: Path, toml_path: Path) -> tuple[str, list[str]]:
    """Parse the XML ourselves first: clear errors for malformed files and missing masses.
    Returns the kind ("urdf" or "mjcf") and the zero-mass links merged into their parents."""
    if not desc.exists():
        raise RobotFileError(f"{toml_path}: description {desc} not found; fix [robot] description")
    kind = desc.suffix.lower()
    if kind not in (".xml", ".mjcf", ".urdf"):
        raise RobotFileError(f"{toml_path}: description {desc.name} is neither .urdf nor .xml (MJCF)")
    try:
        root = ET.parse(desc).getroot()
    except ET.ParseError as exc:
        raise RobotFileError(f"{desc}: malformed XML ({exc}); fix the file") from None
    if root.tag == "robot":
        return "urdf", _check_urdf_masses(root, desc)
    if root.tag == "mujoco":
        for tag in ("inertial", "geom"):
            for el in root.iter(tag):
                if el.get("mass") is not None and float(el.get("mass")) <= 0 and tag == "inertial":
                    raise RobotFileError(f"{desc}: an <inertial> has mass {el.get('mass')}; masses must be positive")
        return "mjcf", []
    raise RobotFileError(f"{desc}: root element <{root.tag}> is neither <robot> (URDF) nor <mujoco> (MJCF)")


def _urdf_mass(link, desc: Path) -> float:
    mass = link.find("inertial/mass")
    if mass is None:
        return 0.0
    try:
        value = float(mass.get("value", "0"))
    except ValueError:
        raise RobotFileError(f"{desc}: link {link.get('name')} has mass {mass.get('value')!r}, not a number; "
                             "fix its <inertial><mass value>") from None
    if not math.isfinite(value) or value < 0:
        raise RobotFileError(f"{desc}: link {link.get('name')} has mass {value:g}; masses must not be negative")
    return value


def _check_urdf_masses(root, desc: Path) -> list[str]:
    """Zero-mass links are fine where they do not move on their own: a link on a fixed joint is
    merged into its parent by both engines (Pinocchio appends its inertia, zero, to the parent's
    joint; MuJoCo fuses it into the parent body), as is common for ROS sensor frames. A body that
    moves, a link on a moving joint together with every link fixed to it, needs mass; if it has
    none, RobotFileError names the link and the fix. Returns the merged zero-mass links."""
    links = {l.get("name"): l for l in root.findall("link")}
    children: dict[str, list[tuple[str, str]]] = {}
    parent_joint: dict[str, tuple[str, str]] = {}
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            continue
        children.setdefault(parent.get("link"), []).append((child.get("link"), j.get("type", "fixed")))
        parent_joint[child.get("link")] = (j.get("name"), j.get("type", "fixed"))
    mass = {name: _urdf_mass(link, desc) for name, link in links.items()}

    def fused_mass(name, seen=()):
        total = mass.get(name, 0.0)
        for child, kind in children.get(name, []):
            if kind == "fixed" and child not in seen:
                total += fused_mass(child, (*seen, name))
        return total

    for name in links:
        joint = parent_joint.get(name)
        if joint is not None and joint[1] != "fixed" and not fused_mass(name) > 0:
            raise RobotFileError(
                f"{desc}: link {name} moves on {joint[1]} joint {joint[0]} but has no mass (nor has any link fixed "
                f"to it); give it an <inertial> with a positive mass and inertia, or make {joint[0]} fixed")
    return sorted(n for n, l in links.items() if l.find("inertial/mass") is not None and mass[n] == 0.0
                  and parent_joint.get(n, ("", "fixed"))[1] == "fixed" and n in parent_joint)


def _description_path(path: Path, robot: dict) -> Path:
    """[robot] description, relative to the TOML file, or, with ``description_package``, relative
    to the install location of that installed Python distribution (its name as pip knows it), so
    that a description shipped in a wheel (e.g. example-robot-data's URDFs) is found wherever the
    wheel is installed. Nothing is fetched: the distribution must be installed."""
    rel = str(_need(robot, "description", path, "robot"))
    package = robot.get("description_package")
    if package is None:
        return (path.parent / rel).resolve()
    from importlib import metadata

    try:
        dist = metadata.distribution(str(package))
    except metadata.PackageNotFoundError:
        raise RobotFileError(
            f"{path}: [robot] description_package {package!r} is not installed; "
            f"install it (pip install {package}) or give a description relative to this file") from None
    desc = Path(dist.locate_file(rel)).resolve()
    if not desc.exists():
        raise RobotFileError(f"{path}: {rel} is not a file of the installed {package} {dist.version} ({desc}); "
                             "fix [robot] description")
    return desc


def _vector(value, n: int, path: Path, what: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != n:
        raise RobotFileError(f"{path}: {what} = {value!r} must be a list of {n} numbers")
    return np.array([_number(x, path, f"{what}[{i}]") for i, x in enumerate(value)])


def _add_frames(pm, frames: dict, path: Path, desc: Path) -> None:
    """[frames]: extra frames fixed on a link, ``name = { parent = "link or frame", position =
    [x, y, z], rpy = [r, p, y] }`` (m, rad; in the parent frame), added to Pinocchio as
    operational frames. MuJoCo gets them as sites (see _site_placements)."""
    import pinocchio as pin

    if not isinstance(frames, dict):
        raise RobotFileError(f"{path}: [frames] must be a table of name = {{ parent, position }}")
    for name, t in frames.items():
        if not isinstance(t, dict):
            raise RobotFileError(f"{path}: frames.{name} must be a table {{ parent = ..., position = [x, y, z] }}")
        unknown = set(t) - {"parent", "position", "rpy"}
        if unknown:
            raise RobotFileError(f"{path}: frames.{name} has unknown key(s) {', '.join(sorted(unknown))}; "
                                 "use parent, position, rpy")
        parent = str(_need(t, "parent", path, f"frames.{name}"))
        if pm.existFrame(name):
            raise RobotFileError(f"{path}: frames.{name}: {desc.name} already has a frame {name}; choose another name")
        if not pm.existFrame(parent):
            raise RobotFileError(f"{path}: frames.{name}: parent {parent} is not a link (or frame) of {desc.name}")
        pos = _vector(t.get("position", [0.0, 0.0, 0.0]), 3, path, f"frames.{name}.position")
        rpy = _vector(t.get("rpy", [0.0, 0.0, 0.0]), 3, path, f"frames.{name}.rpy")
        pf = pm.getFrameId(parent)
        placement = pm.frames[pf].placement * pin.SE3(pin.rpy.rpyToMatrix(*rpy), pos)
        pm.addFrame(pin.Frame(str(name), pm.frames[pf].parentJoint, pf, placement, pin.FrameType.OP_FRAME))


def _site_placements(pm, names) -> list:
    """For each Pinocchio frame in ``names``: (name, MuJoCo body name or None for the world,
    placement in that body). The body is the one moved by the frame's parent joint: the
    Pinocchio BODY frame hanging directly off that joint, which both importers name alike
    (MuJoCo fuses links on fixed joints into that body, so it is the only one sure to exist)."""
    import pinocchio as pin

    out = []
    for name in names:
        frame = pm.frames[pm.getFrameId(name)]
        j = frame.parentJoint
        if j == 0:
            out.append((name, None, frame.placement))
            continue
        body = next((f for f in pm.frames if f.type == pin.FrameType.BODY and f.parentJoint == j
                     and pm.frames[f.parentFrame].type == pin.FrameType.JOINT), None)
        if body is None:
            raise RobotFileError(f"frame {name}: joint {pm.names[j]} moves no body; attach the frame to a link")
        out.append((name, body.name, body.placement.inverse() * frame.placement))
    return out


def _balanced_inertias(pm, mm) -> list[str]:
    """'link (principal moments A, B, C -> A', B', C' kg m²)' for every MuJoCo body whose principal
    moments differ from Pinocchio's (same name: the body's own joint) by more than 0.1 % of the trace."""
    import mujoco

    out = []
    for b in range(1, mm.nbody):
        name = mujoco.mj_id2name(mm, mujoco.mjtObj.mjOBJ_BODY, b)
        if not pm.existFrame(name):
            continue
        f = pm.frames[pm.getFrameId(name)]
        pin_moments = np.linalg.eigvalsh(pm.inertias[f.parentJoint].inertia)
        mj_moments = np.sort(np.asarray(mm.body_inertia[b], float))
        trace = float(np.sum(pin_moments))
        if trace > 0 and np.max(np.abs(pin_moments - mj_moments)) > 1e-3 * trace:
            out.append(f"{name} (principal moments {', '.join(f'{x:.3g}' for x in pin_moments)} -> "
                       f"{', '.join(f'{x:.3g}' for x in mj_moments)} kg m^2)")
    return out


def _load_engines(desc: Path, kind: str, floating: bool, frames: dict, site_names, path: Path,
                  balanced_links: list, sole_boxes: tuple = ()):
    import mujoco
    import pinocchio as pin

    try:
        if kind == "mjcf":
            pm = pin.buildModelFromMJCF(str(desc))
            if not floating and pm.joints[1].shortname() == "JointModelFreeFlyer":
                raise RobotFileError(f"{desc}: has a free joint but the TOML says base = 'fixed'")
        else:
            pm = pin.buildModelFromUrdf(str(desc), pin.JointModelFreeFlyer()) if floating else pin.buildModelFromUrdf(str(desc))
        root_joint = pm.names[1] if floating else None
        spec = _mujoco_base_spec(desc, kind, floating, root_joint)
    except RobotFileError:
        raise
    except Exception as exc:  # both parsers raise plain exceptions with long messages
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotFileError(f"{desc}: cannot be loaded ({first})") from None
    _add_frames(pm, frames, path, desc)
    # frames the kick needs as MuJoCo sites: user frames, and [kick] frames MuJoCo lacks
    wanted = [n for n in dict.fromkeys(site_names) if pm.existFrame(n) and spec.site(n) is None]
    try:
        sites = []
        for name, body, placement in _site_placements(pm, wanted):
            if (spec.worldbody if body is None else spec.body(body)) is None:
                raise RobotFileError(f"{desc}: frame {name} rides on body {body}, which MuJoCo does not have")
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(placement.rotation).reshape(-1))
            sites.append((name, body, np.array(placement.translation), quat))

        balance = []  # set once: MuJoCo must balance inertias the URDF gives against A + B >= C

        def build_spec():
            """A fresh MjSpec of the robot exactly as the RobotModel's MuJoCo model was built
            (meshes resolved, free joint, floor, sites): for scenes that add to it."""
            fresh = _mujoco_base_spec(desc, kind, floating, root_joint)
            for name, body, pos, q in sites:
                (fresh.worldbody if body is None else fresh.body(body)).add_site(name=name, pos=pos, quat=q)
            selfcollision.apply_sole_boxes(fresh, sole_boxes, str(path))
            if balance:
                fresh.compiler.balanceinertia = True
            return fresh

        try:
            mm = build_spec().compile()
        except ValueError as exc:
            # a URDF inertia that no rigid body has (principal moments violate A + B >= C):
            # MuJoCo refuses it, Pinocchio takes it. MuJoCo's balanceinertia replaces the moments
            # of such a body by their mean; the note names the links and both sets of moments.
            if kind != "urdf" or "balanceinertia" not in str(exc):
                raise
            balance.append(True)
            mm = build_spec().compile()
            balanced_links.extend(_balanced_inertias(pm, mm))
    except RobotFileError:
        raise
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotFileError(f"{desc}: MuJoCo cannot compile it ({first})") from None
    return pm, mm, build_spec


def _mujoco_base_spec(desc: Path, kind: str, floating: bool, root_joint):
    import mujoco

    if kind == "mjcf":
        return mujoco.MjSpec.from_file(str(desc))
    return _mujoco_spec_from_urdf(desc, floating, root_joint)


@functools.lru_cache(maxsize=512)
def _collada_cached(path: str, mtime_ns: int) -> np.ndarray:
    return _collada_vertices(path)


def collada_vertices(path) -> np.ndarray:
    """The COLLADA reader's vertices, parsed once per file version (specs are rebuilt often)."""
    return _collada_cached(str(path), os.stat(path).st_mtime_ns)


def _mesh_file(uri: str, desc: Path) -> str:
    """A URDF mesh reference as a path MuJoCo can open. ``package://NAME/REL`` is resolved the
    ROS way without ROS: NAME is a folder that holds the URDF (at any depth) or sits beside one
    of its ancestors. ``file://`` URIs lose their scheme; plain relative paths stay relative
    to the URDF (MuJoCo resolves them there)."""
    if uri.startswith("file://"):
        return uri[len("file://"):]
    if not uri.startswith("package://"):
        return uri
    name, _, rel = uri[len("package://"):].partition("/")
    for folder in (desc.parent, *desc.parent.parents):
        for candidate in ((folder / rel) if folder.name == name else None, folder / name / rel):
            if candidate is not None and candidate.is_file():
                return str(candidate)
    raise RobotFileError(f"{desc}: mesh {uri} not found: package {name} is neither a folder holding the URDF "
                         "nor beside one of its parent folders")


def _mujoco_spec_from_urdf(desc: Path, floating: bool, root_joint: str | None):
    """MuJoCo spec from a URDF with MuJoCo's own URDF reader, which imports the collision
    geometry only (visual meshes are dropped) and fuses links on fixed joints into their parent
    body (masses and inertias add up as in Pinocchio). Added with MjSpec: mesh files resolved
    (package:// URIs), a free joint named like Pinocchio's root joint (floating base), a floor,
    and the simulation options of the built-in robot (1 ms step, implicitfast)."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(desc))
    spec.compiler.discardvisual = True
    for mesh in spec.meshes:
        mesh.file = _mesh_file(mesh.file, desc)
        if mesh.file.lower().endswith(".dae"):
            # MuJoCo reads no COLLADA; it collides a mesh as its convex hull, so the vertices do
            path = Path(mesh.file) if Path(mesh.file).is_absolute() else desc.parent / mesh.file
            try:
                vertices = collada_vertices(path)
            except (OSError, ValueError, ET.ParseError) as exc:
                raise RobotFileError(f"{desc}: collision mesh {mesh.file} cannot be read ({exc}); "
                                     "convert it to STL or OBJ") from None
            mesh.file = ""
            mesh.uservert = (vertices * np.asarray(mesh.scale, float)).reshape(-1).tolist()
            mesh.scale = [1.0, 1.0, 1.0]
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    root = spec.worldbody.first_body()
    if floating and root is not None:
        root.add_freejoint(name=root_joint)
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    return spec


def _build(path: Path, spec: dict) -> RobotModel:
    robot = spec.get("robot")
    if not isinstance(robot, dict):
        raise RobotFileError(f"{path}: no [robot] table; add [robot] with name and description")
    name = str(robot.get("name", path.stem))
    desc = _description_path(path, robot)
    base = robot.get("base", "floating")
    if base not in ("floating", "fixed"):
        raise RobotFileError(f"{path}: [robot] base = {base!r}; use 'floating' or 'fixed'")
    floating = base == "floating"
    kind, massless = _check_description(desc, path)
    kick_table = spec.get("kick") if isinstance(spec.get("kick"), dict) else {}
    frames_table = spec.get("frames", {})
    site_names = list(frames_table) if isinstance(frames_table, dict) else []
    site_names += [str(kick_table[r]) for r in ("sole", "contact", "support") if r in kick_table]
    balanced = []
    sole_boxes = selfcollision.sole_boxes_from_table(spec.get("feet"), path, list(dict.fromkeys(site_names)))
    pm, mm, build_spec = _load_engines(desc, kind, floating, frames_table, site_names, path, balanced, sole_boxes)

    import mujoco

    # tree joints: every 1-DoF joint of the Pinocchio model after the root
    first = 2 if floating else 1
    if floating and (pm.njoints < 2 or pm.joints[1].nq != 7):
        raise RobotFileError(f"{desc}: base = 'floating' but the model has no free root joint")
    tree = []
    for jid in range(first, pm.njoints):
        jm = pm.joints[jid]
        if jm.nq != 1 or jm.nv != 1:
            raise RobotFileError(f"{desc}: joint {pm.names[jid]} has {jm.nv} DoF; only 1-DoF joints are supported")
        tree.append(pm.names[jid])
    for j in tree:
        if mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, j) < 0:
            raise RobotFileError(f"{desc}: joint {j} exists for Pinocchio but not for MuJoCo")

    couplings = spec.get("couplings", {})
    for j in couplings:
        if j not in tree:
            raise RobotFileError(f"{path}: [couplings] names unknown joint {j}; joints are: {', '.join(tree[:8])}...")
    names: list[str] = []
    for j in tree:
        terms = couplings.get(j)
        if terms is None:
            if j not in names:
                names.append(j)
            continue
        if not isinstance(terms, dict) or not terms:
            raise RobotFileError(f"{path}: coupling of {j} must be a table {{ joint = coefficient }}")
        for k in terms:
            if k in couplings:
                raise RobotFileError(f"{path}: coupling of {j} refers to {k}, which is itself coupled")
            if k not in names:
                names.append(k)
    C = np.zeros((len(tree), len(names)))
    for r, j in enumerate(tree):
        if j in couplings:
            for k, c in couplings[j].items():
                C[r, names.index(k)] = _number(c, path, f"coupling {j}.{k}")
        else:
            C[r, names.index(j)] = 1.0

    # limits
    joints = spec.get("joints", {})
    lower = np.full(len(names), -np.inf)
    upper = np.full(len(names), np.inf)
    vel = np.full(len(names), np.inf)
    for i, n in enumerate(names):
        if n in tree and n not in joints:
            jid = pm.getJointId(n)
            iq = pm.joints[jid].idx_q
            lo, hi = pm.lowerPositionLimit[iq], pm.upperPositionLimit[iq]
            if np.isfinite(lo) and np.isfinite(hi) and hi > lo and not (lo <= -1e10):
                lower[i], upper[i] = lo, hi
            v = pm.velocityLimit[pm.joints[jid].idx_v]
            if np.isfinite(v) and v > 0:
                vel[i] = v
    for n, t in joints.items():
        if n not in names:
            raise RobotFileError(f"{path}: [joints.{n}] is not a joint of {desc.name}; check the name")
        if not isinstance(t, dict):
            raise RobotFileError(f"{path}: [joints.{n}] must be a table with lower, upper, velocity")
        i = names.index(n)
        if "lower" in t:
            lower[i] = _number(t["lower"], path, f"joints.{n}.lower")
        if "upper" in t:
            upper[i] = _number(t["upper"], path, f"joints.{n}.upper")
        if "velocity" in t:
            vel[i] = _number(t["velocity"], path, f"joints.{n}.velocity", positive=True)
        if lower[i] >= upper[i]:
            raise RobotFileError(f"{path}: joints.{n}: lower {lower[i]:g} is not below upper {upper[i]:g}")

    # actuators
    actuators = []
    for k, a in enumerate(spec.get("actuators", [])):
        where = f"actuators[{k}]"
        an = str(a.get("name", f"actuator{k}"))
        joint = str(_need(a, "joint", path, where))
        if joint not in tree:
            raise RobotFileError(f"{path}: actuator {an} drives unknown joint {joint}; use a joint of {desc.name}")
        row = tuple(float(x) for x in C[tree.index(joint)])
        actuators.append(Actuator(
            name=an, joint=joint,
            motors=int(_number(a.get("motors", 1), path, f"{where}.motors", positive=True)),
            stall_torque_per_motor=_number(_need(a, "stall_torque", path, where), path, f"{an}.stall_torque", positive=True),
            no_load_speed=_number(_need(a, "no_load_speed", path, where), path, f"{an}.no_load_speed", positive=True),
            rotor_inertia_per_motor=_number(a.get("rotor_inertia", 0.0), path, f"{an}.rotor_inertia", nonnegative=True),
            kp=_number(a.get("kp", 0.0), path, f"{an}.kp", nonnegative=True),
            kd=_number(a.get("kd", 0.0), path, f"{an}.kd", nonnegative=True),
            transmission=row,
        ))
    if len({a.joint for a in actuators}) != len(actuators):
        raise RobotFileError(f"{path}: two actuators drive the same joint; give each joint one actuator group")

    # the kicking leg
    kick = spec.get("kick")
    if not isinstance(kick, dict):
        raise RobotFileError(f"{path}: no [kick] table; name the kicking leg's joints and frames")
    leg = [str(j) for j in _need(kick, "leg", path, "kick")]
    for j in leg:
        if j not in names:
            raise RobotFileError(f"{path}: [kick] leg names unknown joint {j}; check the name")
    hip = str(_need(kick, "hip_pitch", path, "kick"))
    knee = kick.get("knee")
    for role, j in (("hip_pitch", hip), ("knee", knee)):
        if j is not None and j not in leg:
            raise RobotFileError(f"{path}: [kick] {role} = {j} is not one of the leg's joints")
    frames = {}
    for role in ("foot", "sole", "contact", "support"):
        f = str(_need(kick, role, path, "kick"))
        if not pm.existFrame(f):
            raise RobotFileError(f"{path}: [kick] {role} = {f} is not a frame (body or site) of {desc.name}")
        frames[role] = f
    _check_chain(path, pm, tree, C, names, leg, frames)
    sign = _number(kick.get("hip_forward_sign", 1.0), path, "kick.hip_forward_sign")
    if sign not in (-1.0, 1.0):
        raise RobotFileError(f"{path}: kick.hip_forward_sign must be 1 or -1")
    width = _number(kick.get("contact_width", 0.0), path, "kick.contact_width")
    if not width >= 0.0:
        raise RobotFileError(f"{path}: kick.contact_width = {width} m must be >= 0 (0: the contact frame is a point)")
    side = kick.get("side_contact")
    if side is not None:
        side = str(side)
        if not pm.existFrame(side):
            raise RobotFileError(f"{path}: [kick] side_contact = {side} is not a frame (body or site) of {desc.name}")
        if side == frames["contact"]:
            raise RobotFileError(f"{path}: [kick] side_contact = {side} is the toe's contact frame; name a frame on "
                                 "the foot's outer side edge (x outward, y along the edge, z up)")
        if pm.frames[pm.getFrameId(side)].parentJoint != pm.frames[pm.getFrameId(frames["contact"])].parentJoint:
            raise RobotFileError(f"{path}: [kick] side_contact = {side} is not on the kicking foot (the link of "
                                 f"{frames['contact']}); name a frame on the foot's outer side")
    side_width = _number(kick.get("side_contact_width", 0.0), path, "kick.side_contact_width")
    if not side_width >= 0.0:
        raise RobotFileError(f"{path}: kick.side_contact_width = {side_width} m must be >= 0 (0: the side frame is a point)")
    kick_leg = KickLeg(joints=tuple(leg), hip_pitch=hip, knee=None if knee is None else str(knee), hip_forward_sign=sign,
                       foot=frames["foot"], sole=frames["sole"], contact=frames["contact"], support=frames["support"],
                       contact_width=float(width), side_contact=side, side_contact_width=float(side_width))

    stance = np.zeros(len(names))
    for n, v in spec.get("stance", {}).items():
        if n not in names:
            raise RobotFileError(f"{path}: [stance] names unknown joint {n}")
        stance[names.index(n)] = _number(v, path, f"stance.{n}")
    for i, n in enumerate(names):
        if not lower[i] <= stance[i] <= upper[i]:
            raise RobotFileError(f"{path}: stance {n} = {stance[i]:g} is outside its limits [{lower[i]:g}, {upper[i]:g}]")

    # self-collision (kickverify.robot.collisions): pairs that touch in the stance or in most poses
    notes = []
    if massless:
        notes.append(f"{len(massless)} zero-mass link(s) on fixed joints merged into their parents: "
                     f"{', '.join(massless)}")
    if balanced:
        notes.append("the URDF's inertia of " + ", ".join(balanced) + " violates A + B >= C; MuJoCo balances it "
                     "(compiler balanceinertia), Pinocchio uses it as given")
    settings = selfcollision.settings_from_table(spec.get("collisions"), path)
    poses = selfcollision.sample_poses(C, lower, upper, stance, settings.samples if settings.detect else 0)
    self_collisions = selfcollision.decide(build_spec, tree, poses, settings, path)
    if self_collisions.excluded:
        build_spec = selfcollision.exclusion_builder(build_spec, self_collisions.excluded)
        try:
            mm = build_spec().compile()
        except Exception as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise RobotFileError(f"{desc}: MuJoCo cannot compile it with the self-collision exclusions ({first})") from None
        notes.append(self_collisions.notice())
    # reflected rotor inertia goes into both engines from this one place
    for a in actuators:
        pm.armature[pm.joints[pm.getJointId(a.joint)].idx_v] = a.armature
        mm.dof_armature[mm.jnt_dofadr[mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, a.joint)]] = a.armature

    base_body = pm.frames[pm.getFrameId(pm.names[1])].name if floating else "universe"
    model = RobotModel(name=name, source=path, description=desc, floating=floating, pin_model=pm, mj_model=mm,
                      joint_names=names, tree_joints=tree, coupling=C, lower=lower, upper=upper,
                      velocity_limit=vel, actuators=actuators, kick=kick_leg, stance=stance, base_body=base_body,
                      mj_spec_builder=build_spec, notes=notes, self_collisions=self_collisions,
                      balance=_balance_table(spec.get("balance"), path),
                      standing=_standing_table(spec.get("standing"), path))
    model.notes.extend(_sole_notes(model))
    model.notes.extend(_sole_box_notes(mm, sole_boxes))
    return model


def _sole_box_notes(mm, sole_boxes) -> list[str]:
    """One note per [feet] box: what replaced the foot's collision spheres in MuJoCo."""
    import mujoco

    out = []
    for sb in sole_boxes:
        g = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_GEOM, f"{sb.frame}_box")
        h = mm.geom_size[g] * 1e3
        how = "over its collision spheres' centres" if sb.source == "spheres" else "as given"
        out.append(f"[feet] {sb.frame}: MuJoCo collides the foot through one box {how} (half size "
                   f"{h[0]:.1f} x {h[1]:.1f} x {h[2]:.1f} mm, aligned with the frame); Pinocchio is unchanged")
    return out


SOLE_TOL_M = 2e-4
"""m; a foot's collision geometry reaching further below its sole frame than this gets a note."""


def _sole_notes(robot) -> list[str]:
    """A note for each [kick] sole frame the foot's collision geometry reaches below in the stance:
    the stance puts the frames on the floor, so that foot starts inside it (a kicking foot then
    drags on the floor with the trunk fixed)."""
    import mujoco

    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.mj_qpos(robot.stance, robot.stance_base_position() if robot.floating else (0, 0, 0))
    mujoco.mj_kinematics(m, d)
    out = []
    for role, frame in (("sole", robot.kick.sole), ("support", robot.kick.support)):
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, frame)
        if site < 0:
            continue
        pts = selfcollision.geom_points(m, d, m.site_bodyid[site])
        if len(pts):
            below = float(d.site_xpos[site][2] - pts[:, 2].min())
            if below > SOLE_TOL_M:
                out.append(f"[kick] {role} = {frame} is {below * 1e3:.1f} mm above the lowest point of its foot's "
                           "collision geometry: in the stance that foot starts inside the floor; put the frame "
                           "at the bottom of the foot (a [frames] entry)")
    return out


def _keyed_table(table, path: Path, name: str, keys) -> dict:
    """An optional TOML table of known keys: {} when absent, else the table (RobotFileError naming
    the table and its keys when it is not a table or has a key outside ``keys``)."""
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise RobotFileError(f"{path}: [{name}] must be a table of {', '.join(keys)}")
    unknown = sorted(set(table) - set(keys))
    if unknown:
        raise RobotFileError(f"{path}: [{name}] has unknown key {unknown[0]!r}; keys: {', '.join(keys)}")
    return table


def _balance_table(table, path: Path) -> dict:
    """``[balance]``: overrides of the standing controller's derived figures (see BALANCE_KEYS)."""
    out = {}
    table = _keyed_table(table, path, "balance", BALANCE_KEYS)
    for k, v in table.items():
        if k in ("clip_cop", "track_shift"):
            if not isinstance(v, bool):
                raise RobotFileError(f"{path}: [balance] clip_cop = {v!r} must be true or false")
            out[k] = v
        elif k == "sagittal":
            if v not in ("ankle", "hip"):
                raise RobotFileError(f"{path}: [balance] sagittal = {v!r}; use 'ankle' or 'hip'")
            out[k] = v
        elif k in ("cop_margin", "shift_zmp_margin"):
            x = _number(v, path, f"balance.{k}", positive=True)
            if x > 1.0:
                raise RobotFileError(f"{path}: [balance] {k} = {x:g} must lie in (0, 1]")
            out[k] = x
        elif k.endswith("_s") or k == "k_dcm":
            out[k] = _number(v, path, f"balance.{k}", positive=True)
        else:
            out[k] = _number(v, path, f"balance.{k}", nonnegative=True)
    return out


_STANDING_RANGES = {  # key: (lowest, highest, lowest allowed, unit of the message)
    "envelope_margin": (0.2, 1.0, True, ""),          # the OCP's own bounds
    "speed_margin": (0.5, 1.0, True, ""),
    "torsion_fraction": (0.0, 1.0, False, ""),
    "wrench_smoothing": (0.0, 1000.0, True, " m/s per (m g)^2"),
    "max_cpu_s": (0.0, 86400.0, False, " s"),
}


def _standing_table(table, path: Path) -> dict:
    """``[standing]``: the robot's defaults for the whole-body standing kick (see STANDING_KEYS)."""
    out = {}
    table = _keyed_table(table, path, "standing", STANDING_KEYS)
    for k, v in table.items():
        if k == "tracking_law":
            if v not in TRACKING_LAWS:
                raise RobotFileError(f"{path}: [standing] tracking_law = {v!r}; use one of {', '.join(map(repr, TRACKING_LAWS))}")
            out[k] = v
            continue
        lo, hi, closed, unit = _STANDING_RANGES[k]
        x = _number(v, path, f"standing.{k}", positive=not closed, nonnegative=closed)
        if x > hi or x < lo:
            raise RobotFileError(f"{path}: [standing] {k} = {x:g} must lie in {'[' if closed else '('}{lo:g}, {hi:g}]{unit}")
        out[k] = x
    return out


def _check_chain(path, pm, tree, C, names, leg, frames):
    """The kicking leg must be one chain: every tree joint moved by a leg coordinate lies on the
    path from the base to the foot (or on a branch carrying only parallel-mechanism mass that
    follows a joint on that path), the leg's hip comes before its ankle, and the contact and sole
    frames ride on the foot."""
    foot_joint = pm.frames[pm.getFrameId(frames["foot"])].parentJoint
    ancestors = joint_chain(pm, frames["foot"])
    on_path_order = []
    for q in leg:
        col = names.index(q)
        moved = [tree[r] for r in range(len(tree)) if C[r, col] != 0]
        path_joints = [m for m in moved if m in ancestors]
        if not path_joints:
            raise RobotFileError(
                f"{path}: kicking leg is not a chain: joint {q} does not move the foot {frames['foot']}; "
                "list only joints between the trunk and the kicking foot")
        on_path_order.append(min(ancestors.index(m) for m in path_joints))
    if on_path_order != sorted(on_path_order):
        raise RobotFileError(f"{path}: kicking leg is not a chain in order: list [kick] leg from hip to ankle")
    for role in ("contact", "sole"):
        fj = pm.frames[pm.getFrameId(frames[role])].parentJoint
        if fj != foot_joint:
            raise RobotFileError(f"{path}: [kick] {role} frame {frames[role]} is not on the foot {frames['foot']}")
    support_joint = pm.frames[pm.getFrameId(frames["support"])].parentJoint
    if support_joint == foot_joint:
        raise RobotFileError(f"{path}: [kick] support frame {frames['support']} is on the kicking foot; use the other foot")
