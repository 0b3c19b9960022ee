"""Generate ``op2x.xml``, the NimbRo-OP2X description shared by MuJoCo and Pinocchio.

Run ``python -m kickverify.robot.op2x.build_mjcf`` to regenerate; a test checks that the committed
file is what this script writes. Every number is either read from the team's released URDF
(``nimbro_op2x_hull.urdf``, AIS-Bonn/humanoid_op_ros, BSD-3) or an estimate whose reasoning is in
``README.md`` next to this file. The visual geometry is the team's hull meshes (``meshes/``,
placed as the URDF's <visual> elements place them: :func:`visual_meshes`); they carry no mass and
no contacts. The script only builds geometry and inertia; joint limits,
actuators, rotor inertia and the stance pose are in ``op2x.toml`` (one source for both engines).

Mechanism (see README): each leg is a double parallelogram. The thigh bars (front and back) rotate
with the thigh angle phi1; the knee body and the foot keep the pelvis orientation; the shank bars
rotate with phi2. As a kinematic tree that is

    hip_roll_link -> thigh_pitch (phi1)        -> thigh bar (front)
                  -> thigh_pitch_back (= phi1)  -> thigh bar (back)
    thigh bar (front) -> knee_parallel (= -phi1) -> knee body
    knee body -> shank_pitch (phi2 - 0: absolute, the knee body is parallel to the pelvis) -> shank bar (front)
              -> shank_pitch_back (= phi2)      -> shank bar (back)
    shank bar (front) -> ankle_parallel (= -phi2) -> ankle body -> ankle_roll -> foot

with the couplings written as MuJoCo joint equalities. The team's serial-equivalent coordinates are
hip_pitch = phi1 and knee_pitch = phi2 - phi1 (ankle pitch = -phi2 is passive), which op2x.toml uses
as the independent coordinates.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "op2x.xml"
MESH_DIR = "meshes"
"""The team's hull meshes (``meshes/``, BSD-3, provenance in ``meshes/README.md``): VISUAL geometry
only (class ``visual``: no contacts, no mass; every body has an explicit ``<inertial>``)."""

# ---------------------------------------------------------------------------------------------
# URDF data (nimbro_op2x_hull.urdf). Masses in kg, tensors in kg m^2 as written in the file
# (ixx, iyy, izz, ixy, ixz, iyz); the right side is used and mirrored (the two sides agree to <1e-4).
URDF = {
    "trunk": (5.06692801, (0.18042907, 0.16069639, 0.05070835, -0.00003477, 0.00412903, -0.00149697)),
    "hip_yaw": (0.31538736, (0.00083031, 0.00132167, 0.00121851, 0.0, 0.00000087, 0.0)),
    "hip_roll": (0.52680550, (0.00120200, 0.00166590, 0.00112573, 0.0, 0.00001968, -0.00000740)),
    "thigh": (0.55499173, (0.01456501, 0.01458714, 0.00214713, -0.00000047, 0.00009111, 0.00002339)),
    "shank": (1.83365379, (0.02014567, 0.02047566, 0.00481117, -0.00000142, -0.00052860, 0.00002624)),
    "ankle": (0.52680550, (0.00054388, 0.00100778, 0.00112573, 0.0, -0.00001644, -0.00000164)),
    "foot": (0.49970531, (0.00157166, 0.00509988, 0.00557515, -0.00008685, -0.00064756, 0.00005307)),
    "shoulder": (0.15970499, (0.00030253, 0.00024077, 0.00035553, -0.00000407, 0.00000011, -0.00003234)),
    "upper_arm": (0.52300771, (0.00862891, 0.00859246, 0.00061847, -0.00000237, -0.00039851, 0.00002156)),
    "lower_arm": (0.47523964, (0.00852265, 0.00849800, 0.00044576, 0.0, -0.00000004, 0.00026661)),
    "neck": (0.19581279, (0.00030225, 0.00028951, 0.00006618, 0.0, -0.00001219, 0.00000473)),
    "head": (0.52270194, (0.00594799, 0.00657505, 0.00294225, -0.00000704, -0.00027581, -0.00002352)),
}

# Centre-of-mass estimates in the URDF link frame (the URDF's own <origin> are all zero).
# Leg values are FACTS.md's hull-mesh estimates; the others are estimated in README.md.
COM = {
    "trunk": (-0.0061, 0.0, 0.134),  # from the URDF tensor itself (see README, "trunk")
    "hip_yaw": (0.0, 0.0, -0.030),
    "hip_roll": (0.0, 0.0, -0.017),
    "thigh": (0.002, 0.0, -0.131),
    "shank": (0.004, 0.0, -0.126),
    "ankle": (0.0, 0.0, -0.017),
    "foot": (0.038, 0.0, -0.025),
    "shoulder": (0.0, -0.030, -0.008),
    "upper_arm": (0.020, 0.0, -0.124),
    "lower_arm": (0.0, 0.0, -0.120),
    "neck": (0.0, 0.0, 0.025),
    "head": (0.020, 0.0, 0.060),
}


def tensor(values) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def shift(mass: float, offset) -> np.ndarray:
    """Parallel-axis term m(|d|^2 E - d d^T)."""
    d = np.asarray(offset, float)
    return mass * (d @ d * np.eye(3) - np.outer(d, d))


def physically_valid(inertia: np.ndarray) -> bool:
    eig = np.linalg.eigvalsh(inertia)
    if eig.min() <= 0:
        return False
    a, b, c = eig
    return a + b >= c * (1 - 1e-9)


def central_inertia(link: str) -> tuple[np.ndarray, str]:
    """Central inertia of a URDF link: the tensor is taken about the joint if that is physically
    possible with the hull CoM (the FACTS hypothesis), else as given about the CoM."""
    mass, values = URDF[link]
    about_joint = tensor(values)
    candidate = about_joint - shift(mass, COM[link])
    if physically_valid(candidate):
        return candidate, "about-joint"
    return about_joint, "as-central"


def split(link: str, parts: list[tuple[str, float, tuple]]) -> dict:
    """Split a URDF link into sub-bodies (name, mass fraction, CoM in the URDF link frame).

    The combined CoM of the parts is the link CoM; the central inertia left after removing the
    parts' parallel-axis terms about that CoM is shared out in proportion to mass.
    """
    mass, _ = URDF[link]
    central, how = central_inertia(link)
    com = sum(f * np.asarray(c) for _, f, c in parts)
    rest = central - sum(shift(f * mass, np.asarray(c) - com) for _, f, c in parts)
    out = {}
    for name, f, c in parts:
        inertia = f * rest
        if not physically_valid(inertia):
            raise ValueError(f"split of {link} gives an invalid inertia for {name}")
        out[name] = (f * mass, np.asarray(c, float), inertia, how)
    return out


def fmt(values, digits=6) -> str:
    return " ".join(f"{v:.{digits}g}" if abs(v) > 0 else "0" for v in values)


def inertial_xml(mass: float, com, inertia: np.ndarray, frame_offset=(0.0, 0.0, 0.0)) -> str:
    """<inertial> with fullinertia; com is given in the URDF link frame, frame_offset is the
    position of the URDF link origin in this MJCF body's frame."""
    pos = np.asarray(com) + np.asarray(frame_offset)
    full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
    return f'<inertial pos="{fmt(pos)}" mass="{mass:.8g}" fullinertia="{fmt(full, 8)}"/>'


# ---------------------------------------------------------------------------------------------
# Kinematics (URDF parallel chain, right side; y is mirrored for the left side)
THIGH_FRONT_PIVOT = np.array([0.0355, 0.0, -0.01955])  # in hip_roll_link
THIGH_BACK_PIVOT = np.array([-0.036, 0.0, -0.04755])
BAR = 0.26  # pivot-to-pivot length of every bar
KNEE_FRONT_TO_SHANK_FRONT = np.array([0.0, 0.0, -0.1045])
KNEE_BACK_TO_SHANK_BACK = np.array([0.0, 0.0, -0.0485])
ANKLE_FRONT_TO_ROLL = np.array([-0.0355, 0.0, -0.01955])
SERIAL_HIP_PITCH = np.array([0.0, 0.0, -0.03345])  # serial chain, in hip_roll_link
SERIAL_KNEE = SERIAL_HIP_PITCH + np.array([0.0, 0.0, -0.29835])
SOLE = np.array([0.04562, -0.005, -0.055])  # sole frame from the ankle-roll (foot) link
FOOT_SIZE = (0.30, 0.1685)  # length, width (FACTS)
SOLE_THICKNESS = 0.02
TOE_HEIGHT = 0.05  # height of the toe cap above the sole (estimate, README)
SIDE_QUAT = {False: "0.707107 0 0 -0.707107", True: "0.707107 0 0 0.707107"}
"""The side sites' frames (the lateral kick's striking edge, the sole plate's top outer edge behind
the toe box, its middle 0.03 m behind the plate's): x outward (the side face's normal), y along the edge, z up, as the toe site's axes are for the toe's
edge: the foot's frame turned -90 deg (right foot) or +90 deg (left) about its z axis."""


def leg_geometry():
    """Positions (in hip_roll_link, zero pose) of the bodies of the parallel chain."""
    knee_front = THIGH_FRONT_PIVOT + [0, 0, -BAR]
    knee_back = THIGH_BACK_PIVOT + [0, 0, -BAR]
    shank_front = knee_front + KNEE_FRONT_TO_SHANK_FRONT
    shank_back = knee_back + KNEE_BACK_TO_SHANK_BACK
    ankle_front = shank_front + [0, 0, -BAR]
    ankle_roll = ankle_front + ANKLE_FRONT_TO_ROLL
    return dict(knee_front=knee_front, knee_back=knee_back, shank_front=shank_front,
                shank_back=shank_back, ankle_front=ankle_front, ankle_roll=ankle_roll)


def leg_inertials():
    """Mass properties of the parallel-leg bodies, CoMs in hip_roll_link coordinates."""
    g = leg_geometry()
    # thigh_link (URDF frame origin at the serial hip pitch): two equal bars, CoM at mid-bar
    thigh = split("thigh", [
        ("thigh_front", 0.5, tuple(THIGH_FRONT_PIVOT + [0, 0, -BAR / 2] - SERIAL_HIP_PITCH)),
        ("thigh_back", 0.5, tuple(THIGH_BACK_PIVOT + [0, 0, -BAR / 2] - SERIAL_HIP_PITCH)),
    ])
    # shank_link (URDF frame origin at the serial knee): the knee body and two equal shank bars;
    # the mass split makes the combined CoM height equal to the hull estimate (README, "shank").
    bar_mid_front = g["shank_front"] + [0, 0, -BAR / 2] - SERIAL_KNEE
    bar_mid_back = g["shank_back"] + [0, 0, -BAR / 2] - SERIAL_KNEE
    knee_body_com = np.array([COM["shank"][0], 0.0, 0.5 * (g["knee_front"][2] + g["shank_front"][2]) - SERIAL_KNEE[2]])
    bar_z = 0.5 * (bar_mid_front[2] + bar_mid_back[2])
    f_bars = (COM["shank"][2] - knee_body_com[2]) / (bar_z - knee_body_com[2])
    shank = split("shank", [
        ("knee_body", 1.0 - f_bars, tuple(knee_body_com)),
        ("shank_front", f_bars / 2, tuple(bar_mid_front)),
        ("shank_back", f_bars / 2, tuple(bar_mid_back)),
    ])
    return thigh, shank, f_bars


def mirror_y(v):
    return np.array([v[0], -v[1], v[2]])


def mirror_inertia(inertia):
    m = np.diag([1.0, -1.0, 1.0])
    return m @ inertia @ m


def body_inertial(name: str, side: float, frame_offset=(0.0, 0.0, 0.0)):
    """Whole URDF link as one body: (mass, com, inertia) mirrored for side = +1 (left)."""
    mass, _ = URDF[name]
    inertia, _ = central_inertia(name)
    com = np.asarray(COM[name], float)
    if side > 0:
        com, inertia = mirror_y(com), mirror_inertia(inertia)
    return inertial_xml(mass, com, inertia, frame_offset)


def part_inertial(part, side: float, body_origin):
    """A split part; CoM given relative to its URDF link origin; body_origin is the MJCF body's
    origin expressed in that same URDF link frame."""
    mass, com, inertia, _ = part
    com = np.asarray(com) - np.asarray(body_origin)
    if side > 0:
        com, inertia = mirror_y(com), mirror_inertia(inertia)
    return inertial_xml(mass, com, inertia)


# Visual meshes: MJCF body -> (STL of the URDF link it is, that link's origin in the body frame).
# The URDF draws the legs with its parallel_* links (its serial thigh/shank/ankle/foot visuals are
# commented out "Use parallel link visuals"); the MJCF bodies are those links (README, Mechanism).
# The ankle body is parallel_*_ankle_link, whose visual the URDF places at (-0.0355, 0, 0.0139).
ANKLE_VISUAL_ORIGIN = (-0.0355, 0.0, 0.0139)


def visual_meshes() -> dict[str, tuple[str, tuple]]:
    """{MJCF body: (mesh file stem, position of the mesh frame in the body)} as the URDF's
    <visual> elements place them (all with rpy 0)."""
    zero = (0.0, 0.0, 0.0)
    out = {"trunk": ("trunk_link", zero), "neck_link": ("neck_link", zero), "head_link": ("head_link", zero)}
    for s in ("right", "left"):
        out.update({
            f"{s}_hip_yaw_link": ("hip_yaw_link", zero),
            f"{s}_hip_roll_link": (f"{s}_hip_link", zero),
            f"{s}_thigh_front": ("thigh_front_link", zero),
            f"{s}_thigh_back": ("thigh_back_link", zero),
            f"{s}_knee_body": ("knee_link", zero),
            f"{s}_shank_front": ("shank_front_link", zero),
            f"{s}_shank_back": ("shank_back_link", zero),
            f"{s}_ankle_body": (f"{s}_ankle_link", ANKLE_VISUAL_ORIGIN),
            f"{s}_foot": (f"{s}_foot_link", zero),
            f"{s}_shoulder_pitch_link": (f"{s}_shoulder_link", zero),
            f"{s}_upper_arm_link": (f"{s}_upper_arm_link", zero),
            f"{s}_lower_arm_link": (f"{s}_lower_arm_link", zero),
        })
    return out


def visual(body: str) -> str:
    mesh, pos = visual_meshes()[body]
    cls = "visual_foot" if body.endswith("_foot") else "visual"
    at = f' pos="{fmt(pos)}"' if any(pos) else ""
    return f'<geom name="{body}_visual" class="{cls}" mesh="{mesh}"{at}/>'


def mesh_assets() -> str:
    names = sorted({m for m, _ in visual_meshes().values()})
    return "\n    ".join(f'<mesh name="{n}" file="{MESH_DIR}/{n}.STL"/>' for n in names)


def capsule(p0, p1, radius, name):
    return f'<geom name="{name}" class="collision" type="capsule" fromto="{fmt(p0)} {fmt(p1)}" size="{radius}"/>'


def leg_xml(side_name: str, side: float) -> str:
    s = side_name
    y = lambda v: mirror_y(v) if side > 0 else np.asarray(v, float)  # noqa: E731
    g = leg_geometry()
    thigh, shank, _ = leg_inertials()
    hip_y = 0.08 * side
    sole = y(SOLE)
    length, width = FOOT_SIZE
    toe_x = sole[0] + length / 2
    sole_center = sole + [0, 0, SOLE_THICKNESS / 2]
    toe_center = np.array([toe_x - 0.03, sole[1], sole[2] + TOE_HEIGHT / 2])
    # bodies' origins in the URDF link frames, for the split parts
    thigh_front_origin = THIGH_FRONT_PIVOT - SERIAL_HIP_PITCH
    thigh_back_origin = THIGH_BACK_PIVOT - SERIAL_HIP_PITCH
    knee_origin = g["knee_front"] - SERIAL_KNEE
    shank_front_origin = g["shank_front"] - SERIAL_KNEE
    shank_back_origin = g["shank_back"] - SERIAL_KNEE
    ankle_front_in_ankle_link = g["ankle_front"] - (SERIAL_KNEE + [0, 0, -0.29835])
    return f"""
      <body name="{s}_hip_yaw_link" pos="0 {hip_y:g} 0.0005">
        <joint name="{s}_hip_yaw" axis="0 0 1"/>
        {body_inertial("hip_yaw", side)}
        {visual(s + "_hip_yaw_link")}
        <geom name="{s}_hip_yaw_geom" class="collision" type="sphere" size="0.035" pos="0 0 -0.03"/>
        <body name="{s}_hip_roll_link" pos="0 0 -0.061">
          <joint name="{s}_hip_roll" axis="1 0 0"/>
          {body_inertial("hip_roll", side)}
          {visual(s + "_hip_roll_link")}
          <body name="{s}_thigh_front" pos="{fmt(y(THIGH_FRONT_PIVOT))}">
            <joint name="{s}_thigh_pitch" axis="0 1 0"/>
            {part_inertial(thigh["thigh_front"], side, thigh_front_origin)}
            {visual(s + "_thigh_front")}
            {capsule((0, 0, 0), (0, 0, -BAR), 0.03, s + "_thigh_geom")}
            <body name="{s}_knee_body" pos="0 0 {-BAR:g}">
              <joint name="{s}_knee_parallel" axis="0 1 0"/>
              {part_inertial(shank["knee_body"], side, knee_origin)}
              {visual(s + "_knee_body")}
              <body name="{s}_shank_front" pos="{fmt(KNEE_FRONT_TO_SHANK_FRONT)}">
                <joint name="{s}_shank_pitch" axis="0 1 0"/>
                {part_inertial(shank["shank_front"], side, shank_front_origin)}
                {visual(s + "_shank_front")}
                {capsule((0, 0, 0), (0, 0, -BAR), 0.03, s + "_shank_geom")}
                <body name="{s}_ankle_body" pos="0 0 {-BAR:g}">
                  <joint name="{s}_ankle_parallel" axis="0 1 0"/>
                  {body_inertial("ankle", side, ankle_front_in_ankle_link * -1)}
                  {visual(s + "_ankle_body")}
                  <body name="{s}_foot" pos="{fmt(ANKLE_FRONT_TO_ROLL)}">
                    <joint name="{s}_ankle_roll" axis="1 0 0"/>
                    {body_inertial("foot", side)}
                    {visual(s + "_foot")}
                    <geom name="{s}_sole_geom" class="collision" type="box" pos="{fmt(sole_center)}" size="{length / 2:g} {width / 2:g} {SOLE_THICKNESS / 2:g}"/>
                    <geom name="{s}_toe_geom" class="collision" type="box" pos="{fmt(toe_center)}" size="0.03 {width / 2 - 0.01:g} {TOE_HEIGHT / 2:g}"/>
                    <site name="{s}_sole" pos="{fmt(sole)}"/>
                    <site name="{s}_toe" pos="{fmt([toe_x, sole[1], sole[2] + TOE_HEIGHT])}"/>
                    <site name="{s}_side" pos="{fmt([sole[0] - 0.03, sole[1] + np.sign(side) * width / 2, sole[2] + SOLE_THICKNESS])}" quat="{SIDE_QUAT[side > 0]}"/>
                  </body>
                </body>
              </body>
              <body name="{s}_shank_back" pos="{fmt(g["shank_back"] - g["knee_front"])}">
                <joint name="{s}_shank_pitch_back" axis="0 1 0"/>
                {part_inertial(shank["shank_back"], side, shank_back_origin)}
                {visual(s + "_shank_back")}
              </body>
            </body>
          </body>
          <body name="{s}_thigh_back" pos="{fmt(y(THIGH_BACK_PIVOT))}">
            <joint name="{s}_thigh_pitch_back" axis="0 1 0"/>
            {part_inertial(thigh["thigh_back"], side, thigh_back_origin)}
            {visual(s + "_thigh_back")}
          </body>
        </body>
      </body>"""


def arm_xml(s: str, side: float) -> str:
    y = 0.1498 * side
    return f"""
      <body name="{s}_shoulder_pitch_link" pos="0 {y:g} 0.236">
        <joint name="{s}_shoulder_pitch" axis="0 1 0"/>
        {body_inertial("shoulder", side)}
        {visual(s + "_shoulder_pitch_link")}
        <body name="{s}_upper_arm_link" pos="0 {0.05575 * side:g} -0.015">
          <joint name="{s}_shoulder_roll" axis="1 0 0"/>
          {body_inertial("upper_arm", side)}
          {visual(s + "_upper_arm_link")}
          {capsule((0, 0, 0), (0.04033, 0, -0.24891), 0.03, s + "_upper_arm_geom")}
          <body name="{s}_lower_arm_link" pos="0.04033 0 -0.24891">
            <joint name="{s}_elbow_pitch" axis="0 1 0"/>
            {body_inertial("lower_arm", side)}
            {visual(s + "_lower_arm_link")}
            {capsule((0, 0, 0), (0, 0, -0.24), 0.03, s + "_lower_arm_geom")}
          </body>
        </body>
      </body>"""


def trunk_height_straight() -> float:
    """Trunk origin height with straight legs, sole on the ground."""
    g = leg_geometry()
    return -(g["ankle_roll"][2] + SOLE[2] - 0.061 + 0.0005)


def model_xml() -> str:
    equalities = []
    for s in ("right", "left"):
        equalities += [
            f'<joint name="{s}_thigh_back_eq" joint1="{s}_thigh_pitch_back" joint2="{s}_thigh_pitch" polycoef="0 1 0 0 0"/>',
            f'<joint name="{s}_knee_parallel_eq" joint1="{s}_knee_parallel" joint2="{s}_thigh_pitch" polycoef="0 -1 0 0 0"/>',
            f'<joint name="{s}_shank_back_eq" joint1="{s}_shank_pitch_back" joint2="{s}_shank_pitch" polycoef="0 1 0 0 0"/>',
            f'<joint name="{s}_ankle_parallel_eq" joint1="{s}_ankle_parallel" joint2="{s}_shank_pitch" polycoef="0 -1 0 0 0"/>',
        ]
    eq = "\n    ".join(equalities)
    z0 = trunk_height_straight() + 0.01
    return f"""<!-- NimbRo-OP2X for kickverify. GENERATED by kickverify/robot/op2x/build_mjcf.py: do not edit.
     Sources and assumptions: kickverify/robot/op2x/README.md. Joint limits, actuators, rotor
     inertia and the stance pose live in op2x.toml and are applied by kickverify.robot. -->
<mujoco model="nimbro_op2x">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <joint damping="0" frictionloss="0"/>
    <default class="collision">
      <geom contype="2" conaffinity="1" condim="3" friction="1.0 0.005 0.0001" rgba="0.3 0.4 0.8 1" group="3"/>
    </default>
    <default class="visual">
      <geom type="mesh" contype="0" conaffinity="0" density="0" group="2" rgba="0.78 0.79 0.82 1"/>
      <default class="visual_foot">
        <geom rgba="0.15 0.3 0.75 1"/>
      </default>
    </default>
    <equality solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </default>
  <asset>
    {mesh_assets()}
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="2" condim="3" friction="1.0 0.005 0.0001" rgba="0.25 0.5 0.25 1"/>
    <body name="trunk" pos="0 0 {z0:.4f}">
      <freejoint name="root"/>
      {body_inertial("trunk", -1)}
      {visual("trunk")}
      <geom name="trunk_geom" class="collision" type="box" pos="-0.01 0 0.16" size="0.09 0.13 0.15"/>
      <site name="imu" pos="0 0 0.1"/>
      {leg_xml("right", -1.0)}
      {leg_xml("left", 1.0)}
      {arm_xml("right", -1.0)}
      {arm_xml("left", 1.0)}
      <body name="neck_link" pos="0.04 0 0.3098">
        <joint name="neck_yaw" axis="0 0 1"/>
        {body_inertial("neck", -1)}
        {visual("neck_link")}
        <body name="head_link" pos="0 0 0.04975">
          <joint name="head_pitch" axis="0 1 0"/>
          {body_inertial("head", -1)}
          {visual("head_link")}
          <geom name="head_geom" class="collision" type="sphere" pos="0.02 0 0.07" size="0.085"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    {eq}
  </equality>
</mujoco>
"""


def main() -> None:
    text = model_xml()
    OUT.write_text(text)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
