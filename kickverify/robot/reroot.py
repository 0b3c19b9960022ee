"""A Pinocchio model of the same robot rooted at another body: standing on one foot.

In single support with the sole flat on the floor, the support foot is the robot's base: the
whole robot is a tree hanging from that foot. :func:`reroot` builds that tree from the robot's own
model (rooted at the trunk): a free-flyer at the support foot's body, the joints from the foot up to
the trunk reversed, every other branch as it was. With the new root fixed (zero velocity and
acceleration), the new model's inverse dynamics gives at once the joint torques of every joint and,
in its free-flyer rows, the wrench the floor must apply on the foot (Pinocchio's convention: a
spatial force in the foot joint's frame). That is the exact single-support dynamics, without
contact constraints or a floating base to integrate.

Reversing a joint. Pinocchio places a child joint frame at ``F_child = F_parent · M · X(q)`` (M the
joint placement, X the joint motion). Going the other way, ``F_parent = F_child · X(q)⁻¹ · M⁻¹``,
and for a revolute joint ``X(q)⁻¹`` is the rotation by q about the *negated* axis. So the reversed
joint keeps its name, its coordinate q (same value, same limits, same armature on its degree of
freedom: the couplings of a parallel leg stay exactly as they are), its axis negated, and the body
that was its parent hangs from it at ``M⁻¹`` (the next reversed joint up the path is placed there
too). Inertias, frames and side branches move with their bodies.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kickverify.errors import RobotFileError


def _reversed_joint(jm):
    """The joint model moving by q about the negated axis (revolute and prismatic joints)."""
    short = jm.shortname()
    if short.startswith("JointModelR") and short[-1] in "XYZ" and "Unbounded" not in short:
        axis = np.eye(3)["XYZ".index(short[-1])]
        return pin.JointModelRevoluteUnaligned(*(-axis))
    if short == "JointModelRevoluteUnaligned":
        return pin.JointModelRevoluteUnaligned(*(-np.asarray(jm.axis, float)))
    if short.startswith("JointModelP") and short[-1] in "XYZ":
        axis = np.eye(3)["XYZ".index(short[-1])]
        return pin.JointModelPrismaticUnaligned(*(-axis))
    raise RobotFileError(f"cannot stand the model on this foot: joint type {short} on the path to the trunk "
                         "cannot be reversed (revolute and prismatic joints only)")


EUCLIDEAN_ROOT = ("root_x", "root_y", "root_z", "root_roll", "root_pitch", "root_yaw")


def reroot(model, frame: str, root: str = "free-flyer", at_frame: bool = False, root_placement=None):
    """The model rooted at the body carrying ``frame`` (e.g. the support sole). Returns (new
    model, joint id map old -> new).

    ``root``: ``"free-flyer"`` (one joint named ``root``) or ``"euclidean"``: six 1-DoF joints
    (:data:`EUCLIDEAN_ROOT`: prismatic x, y, z, then revolute about x, y, z), so that configuration
    and velocity have the same size; at zero they leave the root where it is, and their
    generalised forces are the wrench on the foot at the root's origin in the root's axes (forces
    along x, y, z; moments about them). ``at_frame``: the root's origin and axes are ``frame``
    itself instead of the foot body's joint frame. ``root_placement`` (pin.SE3): where the root
    is in the world at zero (default: the world's origin)."""
    if not model.existFrame(frame):
        raise RobotFileError(f"frame {frame!r} is not in the model")
    jf = model.frames[model.getFrameId(frame)].parentJoint
    if jf == 0:
        raise RobotFileError(f"frame {frame!r} is fixed to the world")
    # path from the foot's joint up to (not including) the old root joint
    path = [jf]
    while model.parents[path[-1]] != 0 and model.parents[model.parents[path[-1]]] != 0:
        path.append(model.parents[path[-1]])
    old_root = model.parents[path[-1]]  # the trunk's joint (free-flyer or fixed to the world)
    on_path = set(path)
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    jmap = {}
    # where each old body ends up: (new joint, placement of the old joint frame in the new one)
    body_at = {}
    first = pin.SE3.Identity() if root_placement is None else root_placement
    if root == "free-flyer":
        top = new.addJoint(0, pin.JointModelFreeFlyer(), first, "root")
    elif root == "euclidean":
        top = 0
        for name, jm in zip(EUCLIDEAN_ROOT, (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ(),
                                              pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ())):
            top = new.addJoint(top, jm, first if top == 0 else pin.SE3.Identity(), name)
    else:
        raise ValueError(f"root {root!r}: 'free-flyer' or 'euclidean'")
    # the foot body's joint frame in the root's frame
    to_foot = model.frames[model.getFrameId(frame)].placement.inverse() if at_frame else pin.SE3.Identity()
    new.appendBodyToJoint(top, model.inertias[jf], to_foot)
    body_at[jf] = (top, to_foot)
    jmap[jf] = None  # the foot's own joint is gone: the foot is the base

    def side_branches(body):
        """The body's other children, copied down as they were (each subtree whole, in turn)."""
        nj, offset = body_at[body]
        for child in range(1, model.njoints):
            if model.parents[child] == body and child not in on_path:
                _copy_subtree(model, child, new, nj, offset, jmap, body_at, exclude=on_path)

    # Depth-first order (Pinocchio's CRBA, ABA and Minv need every joint's subtree to follow it
    # without a gap; RNEA does not): at each body on the reversed path its side branches come
    # whole, then the path goes on, so the rest of the path is the last subtree of every joint.
    side_branches(jf)
    prev = top
    placement = to_foot
    for j in path:
        parent_body = model.parents[j]
        nj = new.addJoint(prev, _reversed_joint(model.joints[j]), placement, model.names[j])
        _copy_joint_data(model, j, new, nj)
        jmap[j] = nj
        Minv = model.jointPlacements[j].inverse()
        new.appendBodyToJoint(nj, model.inertias[parent_body], Minv)
        body_at[parent_body] = (nj, Minv)
        side_branches(parent_body)
        prev, placement = nj, Minv
    # frames
    for f in model.frames:
        if f.name == "universe" or f.parentJoint == 0:
            continue
        if f.type == pin.FrameType.JOINT and f.name in ("root",) and f.parentJoint == old_root:
            continue
        nj, offset = body_at[f.parentJoint]
        ftype = f.type
        if f.type == pin.FrameType.JOINT and f.parentJoint in on_path:
            ftype = pin.FrameType.OP_FRAME  # a reversed joint's old frame is just a frame now
        if new.existFrame(f.name) and ftype == pin.FrameType.JOINT:
            continue
        new.addFrame(pin.Frame(f.name, nj, offset * f.placement, ftype), False)
    return new, jmap


_DOF_FIELDS = ("velocityLimit", "effortLimit", "lowerVelocityLimit", "upperVelocityLimit", "lowerEffortLimit",
               "upperEffortLimit", "lowerDryFrictionLimit", "upperDryFrictionLimit", "armature", "damping", "friction")


def _copy_joint_data(model, j, new, nj):
    iq, iv = model.joints[j].idx_q, model.joints[j].idx_v
    nq, nv = model.joints[j].nq, model.joints[j].nv
    jq, jv = new.joints[nj].idx_q, new.joints[nj].idx_v
    new.lowerPositionLimit[jq:jq + nq] = model.lowerPositionLimit[iq:iq + nq]
    new.upperPositionLimit[jq:jq + nq] = model.upperPositionLimit[iq:iq + nq]
    # per-DoF figures; Pinocchio 4 keeps lower and upper velocity and effort limits beside the
    # symmetric ones (a lower limit left at its default fails buildReducedModel's check)
    for name in _DOF_FIELDS:
        if hasattr(model, name):
            getattr(new, name)[jv:jv + nv] = getattr(model, name)[iv:iv + nv]


def _copy_subtree(model, j, new, parent_new, offset, jmap, body_at, exclude):
    nj = new.addJoint(parent_new, model.joints[j], offset * model.jointPlacements[j], model.names[j])
    _copy_joint_data(model, j, new, nj)
    new.appendBodyToJoint(nj, model.inertias[j], pin.SE3.Identity())
    jmap[j] = nj
    body_at[j] = (nj, pin.SE3.Identity())
    for child in range(1, model.njoints):
        if model.parents[child] == j and child not in exclude:
            _copy_subtree(model, child, new, nj, pin.SE3.Identity(), jmap, body_at, exclude)


def _copy_joints(new, model, old, jmap, out, idx: str, size: str):
    """Copy each mapped joint's entries of ``old`` (the old model's q or v) into ``out``."""
    for j_old, j_new in jmap.items():
        if j_new is None:
            continue
        jo, jn = model.joints[j_old], new.joints[j_new]
        i, n, k = getattr(jn, idx), getattr(jn, size), getattr(jo, idx)
        out[i:i + n] = old[k:k + n]
    return out


def configuration(new, model, q_old, jmap, root_placement=None) -> np.ndarray:
    """The new model's configuration for the old model's joint configuration ``q_old`` (its
    free-flyer part ignored) with a free-flyer root at ``root_placement`` (pin.SE3, world; a
    Euclidean root stays at zero)."""
    q = pin.neutral(new)
    if root_placement is not None:
        q[:7] = pin.SE3ToXYZQUAT(root_placement)
    return _copy_joints(new, model, q_old, jmap, q, "idx_q", "nq")


def velocity(new, model, v_old, jmap) -> np.ndarray:
    """The new model's velocity for the old joint velocities (the new root at rest)."""
    return _copy_joints(new, model, v_old, jmap, np.zeros(new.nv), "idx_v", "nv")
