"""The statically balanced single-support pose a kick starts from and ends in.

From the robot's double-support stance: both legs lean by the same angle φ at their hip roll
joints while their ankle roll joints turn by −φ (a parallelogram in the frontal plane: the trunk
stays upright and both feet stay flat where they were), and the kicking foot rises by ``LIFT_M``
(hip pitch and knee offsets from the sole Jacobian). φ is the lean that puts the centre of mass
above the support sole frame (bisection, Pinocchio), so the centre of pressure of the static pose
lies under the sole frame laterally, unless a joint range stops the lean first: φ is kept
``LEAN_MARGIN`` inside the ranges of the joints it moves, and the CoM must then still be
``LEAN_COM_MARGIN_M`` inside the sole (SpecError otherwise). The MuJoCo standing replay shifts into this pose before the
kick (:mod:`kickverify.sim.balance`), and the standing OCP starts and ends in it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kickverify.errors import SpecError
from kickverify.robot.model import joint_chain

LIFT_M = 0.012
"""m; the kicking foot's clearance in single support."""
LEAN_MARGIN = 0.02
"""rad; the lean keeps the joints it moves this far inside their ranges."""
LEAN_COM_MARGIN_M = 0.01
"""m; a lean stopped by a joint range must still leave the CoM this far inside the sole."""


@dataclass(frozen=True)
class SingleSupportPose:
    q: np.ndarray                 #: (nq,) independent coordinates of the pose
    phi: float                    #: rad, lean of both legs
    lean: np.ndarray              #: (nq,) joint offset per rad of lean
    lift: np.ndarray              #: (nq,) joint offset lifting the kicking foot by LIFT_M
    support_hip_roll: int
    support_ankle_roll: int
    support_hip_pitch: int
    phi_balanced: float = None    #: rad, the lean that puts the CoM exactly over the sole frame (phi unless a range stops it)


def leg_coordinates(robot, frame):
    """Independent coordinates moving the chain from the base to ``frame``, in chain order,
    with the unit axis (body frame) of the first tree joint each one moves."""
    pm = robot.pin_model
    out = []
    for name in joint_chain(pm, frame):
        if name not in robot.tree_joints:
            continue
        r = robot.tree_joints.index(name)
        nz = np.nonzero(robot.coupling[r])[0]
        if len(nz) != 1:
            continue
        c = int(nz[0])
        if any(c == cc for cc, _ in out):
            continue
        jm = pm.joints[pm.getJointId(name)]
        short = jm.shortname()
        if short.startswith("JointModelR") and short[-1] in "XYZ":
            axis = np.eye(3)["XYZ".index(short[-1])]
        elif hasattr(jm, "axis"):
            axis = np.asarray(jm.axis, float)
        else:
            continue
        out.append((c, axis))
    return out


def leg_columns(robot, frame) -> list[int]:
    """Independent coordinates that move ``frame`` relative to the base: every coordinate a tree
    joint of its chain depends on through the couplings (on the OP2X the knee, which no tree joint
    follows alone), in coordinate order."""
    rows = [robot.tree_joints.index(j) for j in joint_chain(robot.pin_model, frame) if j in robot.tree_joints]
    return sorted({int(c) for r in rows for c in np.flatnonzero(robot.coupling[r])})


def _pick(coords, axis_index, which):
    sel = [c for c, a in coords if abs(a[axis_index]) > 0.9]
    if not sel:
        return None
    return sel[0] if which == "first" else sel[-1]


def single_support_pose(robot) -> SingleSupportPose:
    """The lean-and-lift pose of the module docstring (SpecError if the robot lacks the joints)."""
    import pinocchio as pin

    sup = leg_coordinates(robot, robot.kick.support)
    kick = leg_coordinates(robot, robot.kick.foot)
    idx = dict(s_hr=_pick(sup, 0, "first"), s_ar=_pick(sup, 0, "last"), s_hp=_pick(sup, 1, "first"),
               k_hr=_pick(kick, 0, "first"), k_ar=_pick(kick, 0, "last"))
    if any(v is None for v in idx.values()) or idx["s_hr"] == idx["s_ar"] or idx["k_hr"] == idx["k_ar"]:
        raise SpecError(f"standing needs hip roll, ankle roll and hip pitch joints on both legs of "
                        f"{robot.name}; use the fixed-trunk mode")
    nq = robot.nq
    lean = np.zeros(nq)
    lean[[idx["s_hr"], idx["k_hr"]]] = 1.0
    lean[[idx["s_ar"], idx["k_ar"]]] = -1.0
    i_hip = robot.index(robot.kick.hip_pitch)
    i_knee = robot.index(robot.kick.knee) if robot.kick.knee else None
    lift = np.zeros(nq)
    pm = robot.pin_model
    data = pm.createData()
    if i_knee is not None:
        cols = [i_hip, i_knee]
        qp = robot.pin_configuration(robot.stance, robot.stance_base_position())
        J = pin.computeFrameJacobian(pm, data, qp, pm.getFrameId(robot.kick.sole), pin.LOCAL_WORLD_ALIGNED)
        Jq = (J[:3][:, robot.pin_v_index] @ robot.coupling)[:, cols]
        lift[cols] = np.linalg.solve(Jq[[0, 2]], np.array([0.0, LIFT_M]))

    def com_offset(phi):
        qp = robot.pin_configuration(robot.stance + phi * lean + lift, robot.stance_base_position())
        com = pin.centerOfMass(pm, data, qp)
        pin.framesForwardKinematics(pm, data, qp)
        return float(com[1] - data.oMf[pm.getFrameId(robot.kick.support)].translation[1])

    lo, hi = -0.5, 0.5
    flo = com_offset(lo)
    if flo * com_offset(hi) > 0:
        raise SpecError(f"no lean of the legs puts {robot.name}'s CoM over the support foot")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        fm = com_offset(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    balanced = 0.5 * (lo + hi)
    # kept LEAN_MARGIN inside the ranges of the joints the lean moves (the G1's ankle roll range,
    # ±0.2618 rad, is narrower than the 0.2712 rad that puts its CoM exactly over the sole frame)
    lo_phi, hi_phi = -np.inf, np.inf
    for i in np.flatnonzero(lean):
        c, q0 = lean[i], robot.stance[i] + lift[i]
        a, b = (robot.lower[i] + LEAN_MARGIN - q0) / c, (robot.upper[i] - LEAN_MARGIN - q0) / c
        lo_phi, hi_phi = max(lo_phi, min(a, b)), min(hi_phi, max(a, b))
    if lo_phi > hi_phi:
        raise SpecError(f"the lean joints of {robot.name} cannot lean {LEAN_MARGIN} rad inside their ranges")
    phi = float(min(hi_phi, max(lo_phi, balanced)))
    if phi != balanced:
        off = com_offset(phi)
        (_, hy), (_, cy) = sole_rectangle(robot, robot.kick.support)
        if abs(off - cy) > hy - LEAN_COM_MARGIN_M:
            raise SpecError(f"{robot.name}'s lean joints' ranges allow a lean of {phi:.3f} rad, which leaves its "
                            f"CoM {off * 1000:.0f} mm from the support sole frame, less than "
                            f"{LEAN_COM_MARGIN_M * 1000:.0f} mm inside the sole: it cannot stand on one leg this way")
    return SingleSupportPose(q=robot.stance + phi * lean + lift, phi=phi, lean=lean, lift=lift,
                             support_hip_roll=idx["s_hr"], support_ankle_roll=idx["s_ar"],
                             support_hip_pitch=idx["s_hp"], phi_balanced=float(balanced))


def sole_rectangle(robot, sole: str, support: bool = False):
    """The sole's floor contact as a rectangle: (half sizes (x, y), centre offset (x, y) from the
    ``sole`` frame), in m, from the robot's MuJoCo collision geoms of the sole's body whose lowest
    point is within 2 mm of the floor in the stance (boxes exactly; other shapes by their bounding
    sphere).

    ``support=True``: the rectangle inside the polygon the floor can push on, for a centre of
    pressure. A box pushes on its whole footprint, a sphere only at the point under its centre
    (the G1's feet are four 5 mm spheres: their bounding squares would widen the sole by 5 mm on
    every side, a fifth of its half-width). The points are the boxes' footprint corners and the
    spheres' centres; the rectangle spans their x range, and across it the y range that both its
    ends (the points within 1 mm of the smallest and of the largest x) cover: the chords of the
    convex hull there, so the rectangle lies inside the hull. For boxes only it is their
    bounding rectangle, as without ``support`` (unchanged for the OP2X)."""
    import mujoco

    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.mj_qpos(robot.stance, robot.stance_base_position())
    mujoco.mj_forward(m, d)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, sole)
    if site < 0:
        raise SpecError(f"{sole!r} is not a site of {robot.name}'s MuJoCo model")
    body = m.site_bodyid[site]
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    points, boxes_only = [], True
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != body or not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            ext = np.abs(d.geom_xmat[g].reshape(3, 3)) @ m.geom_size[g]
        else:
            ext = np.full(3, m.geom_rbound[g])
        c = d.geom_xpos[g]
        if c[2] - ext[2] > 0.002:
            continue
        lo = np.minimum(lo, (c - ext)[:2])
        hi = np.maximum(hi, (c + ext)[:2])
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            points += [c[:2] + np.array([sx * ext[0], sy * ext[1]]) for sx in (-1, 1) for sy in (-1, 1)]
        elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            points.append(np.array(c[:2]))
            boxes_only = False
        else:
            boxes_only = False
            points += [c[:2] + np.array([sx * ext[0], sy * ext[1]]) for sx in (-1, 1) for sy in (-1, 1)]
    if not np.all(np.isfinite(lo)):
        raise SpecError(f"no collision geometry of {sole!r}'s body touches the floor in the stance")
    if support and not boxes_only:
        P = np.array(points)
        x_lo, x_hi = P[:, 0].min(), P[:, 0].max()
        ends = [P[np.abs(P[:, 0] - x) <= 1e-3, 1] for x in (x_lo, x_hi)]
        y_lo, y_hi = max(e.min() for e in ends), min(e.max() for e in ends)
        if y_hi <= y_lo:
            raise SpecError(f"the floor contact of {sole!r} has no width at both its ends: no sole rectangle")
        lo, hi = np.array([x_lo, y_lo]), np.array([x_hi, y_hi])
    return (hi - lo) / 2, (hi + lo) / 2 - d.site_xpos[site][:2]
