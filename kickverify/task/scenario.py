"""What a kick is, independent of how it is made (analytic, OCP) or judged (audit, replay).

``Scenario.of(robot, spec)`` gathers, once, everything the makers and the judges must agree on:

- **the ball**: :class:`~kickverify.task.ball.BallParams` (radius, mass, restitution from the
  spec; contact time, turf friction and rolling deceleration from the ball model), its centre in
  3-D: ``ball_distance`` ahead of the striking edge's contact point in the stance (along the
  contact frame's x axis, level: the robot's forward axis for the toe, outward for the side edge),
  ``ball_lateral`` to its left, resting on the floor;
- **the kick direction** d = (cos ψ, sin ψ, 0), ψ = ``kick_direction_deg`` (0: +x, the robot's
  forward axis; positive to the left), where the ball is to go; the ball's place does not depend
  on it (a kick in another direction meets the same ball on another side), and **the floor** (the
  height of the kicking sole in the stance, where the support sole stands too);
- **the contact geometry**: the striking edge of the foot (the toe's; for the lateral kick at ±90°
  the side edge, ``[kick] side_contact``: :func:`striking_robot`), a segment of length ``contact_width``
  (robot file, ``[kick] contact_width``; 0 = a point) through the contact frame along the foot's
  lateral axis e_y. A ball meets the edge at the edge point closest to its centre,
  p = toe + s e_y with s = clip((c − toe)·e_y, ±w/2), and the contact normal is the real one on the
  sphere, n = (c − p)/|c − p| (perpendicular to the edge wherever the ball is not beyond its end);
- **the feet as boxes** (:func:`foot_box`): the corners of the box around the collision geoms of
  the kicking foot (in its sole frame) and of the support foot (in the stance), which a kick that
  moves the foot sideways must keep apart (the OP2X's soles are 1.5 mm apart in the stance);
- **the actuator model** of the kicking leg: :class:`~kickverify.task.actuator.ActuatorModel`,
  the envelope written once (and what a motor does past its no-load speed: back-driven,
  braking only).

The frame is the fixed-trunk leg model's (``RobotModel.leg_model``): the trunk at the stance, the
soles on the floor at z = 0. A Scenario holds numbers only and is never changed after it is made,
so any number of workers may share it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kickverify.task.actuator import ActuatorModel
from kickverify.task.ball import BallParams

KICK_DIRECTION = np.array([1.0, 0.0, 0.0])


def direction_vector(degrees: float) -> np.ndarray:
    """d = (cos ψ, sin ψ, 0): the horizontal unit vector ψ degrees left of +x."""
    a = np.radians(float(degrees))
    return np.array([np.cos(a), np.sin(a), 0.0])


def foot_box(robot, site: str) -> np.ndarray:
    """(8, 3) corners, in the frame of ``site``, of the smallest box aligned with that frame
    holding every collision geom (contype or conaffinity set) of the body the site is on, from
    each geom's own bounding box in MuJoCo (``geom_aabb``)."""
    import mujoco

    m = robot.mj_model
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise ValueError(f"{robot.name} has no site {site!r}")
    body = m.site_bodyid[sid]
    R_site = np.zeros(9)
    mujoco.mju_quat2Mat(R_site, m.site_quat[sid])
    R_site = R_site.reshape(3, 3)
    points = []
    for g in np.where(m.geom_bodyid == body)[0]:
        if not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[g])
        R = R.reshape(3, 3)
        c, h = m.geom_aabb[g][:3], m.geom_aabb[g][3:]
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    p_body = m.geom_pos[g] + R @ (c + h * np.array([sx, sy, sz]))
                    points.append(R_site.T @ (p_body - m.site_pos[sid]))
    if not points:
        raise ValueError(f"the body of site {site!r} of {robot.name} has no collision geom")
    P = np.array(points)
    lo, hi = P.min(axis=0), P.max(axis=0)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def feet_plane(kick_corners, support_corners) -> np.ndarray:
    """(n, c) of a vertical plane between two feet's box corners (world frame): n the horizontal
    unit vector from the support box's centre towards the kicking box's, c halfway between the
    boxes along it. A kick that moves the foot sideways keeps every corner of its box on the
    kicking side (n·x ≥ c + margin): the feet cannot touch, at the price of never crossing in
    front of the support foot."""
    kick_corners, support_corners = np.asarray(kick_corners, float), np.asarray(support_corners, float)
    n = kick_corners.mean(axis=0) - support_corners.mean(axis=0)
    n[2] = 0.0
    n /= np.linalg.norm(n)
    c = 0.5 * (float((kick_corners @ n).min()) + float((support_corners @ n).max()))
    return np.array([n[0], n[1], n[2], c])


FEET_MARGIN = 0.0005
"""m: the OCP keeps the kicking foot's box this far on its own side of the plane between the feet
(3-D kicks: :meth:`Scenario.feet_side`)."""


def box_gap(corners_a, corners_b) -> float:
    """A lower bound of the distance between two boxes given by their 8 corners each (in the
    order of :func:`foot_box`: x, then y, then z from low to high), by the separating-axis test:
    the largest gap between the boxes' projections on their 6 face normals and the 9 cross
    products of their edges. Positive: the boxes are apart by at least that much (the projection
    onto a unit axis does not lengthen any distance); ≤ 0: they touch or overlap."""
    (ca, A, ha), (cb, B, hb) = _box_frame(corners_a), _box_frame(corners_b)
    # the 9 edge cross products a_i × b_j, written out (numpy's cross is slow on tiny arrays)
    cross = np.stack([A[:, None, 1] * B[None, :, 2] - A[:, None, 2] * B[None, :, 1],
                      A[:, None, 2] * B[None, :, 0] - A[:, None, 0] * B[None, :, 2],
                      A[:, None, 0] * B[None, :, 1] - A[:, None, 1] * B[None, :, 0]], axis=-1).reshape(9, 3)
    axes = np.concatenate([A, B, cross])
    norms = np.sqrt(np.einsum("ij,ij->i", axes, axes))
    keep = norms > 1e-9
    axes = axes[keep] / norms[keep, None]
    reach = np.abs(axes @ A.T) @ ha + np.abs(axes @ B.T) @ hb
    return float((np.abs(axes @ (cb - ca)) - reach).max())


def _box_frame(corners):
    """(centre, unit edge directions as rows, half lengths) of a box given by its 8 corners."""
    c = np.asarray(corners, float)
    edges = np.array([c[4] - c[0], c[2] - c[0], c[1] - c[0]])  # x, y, z edges
    lengths = np.sqrt(np.einsum("ij,ij->i", edges, edges))
    return c.mean(axis=0), edges / np.where(lengths > 0, lengths, 1.0)[:, None], 0.5 * lengths


@dataclass(frozen=True)
class Scenario:
    robot_name: str
    ball: BallParams
    ball_centre: np.ndarray      #: (3,) m, leg-model frame
    direction: np.ndarray        #: (3,) unit, horizontal
    floor: float                 #: m, z of the floor
    contact_frame: str
    contact_width: float         #: m, length of the striking edge (0: a point)
    contact_stance: np.ndarray   #: (3,) m, contact frame in the stance
    lateral_axis_stance: np.ndarray  #: (3,) the edge's direction e_y in the stance
    hip_pivot: np.ndarray        #: (3,) m, the hip pitch axis point in the stance
    actuators: ActuatorModel
    direction_deg: float = 0.0   #: ψ, the kick direction in degrees (d = direction_vector(ψ))
    kick_foot: np.ndarray = None     #: (8, 3) m, the kicking foot's box corners in its sole frame
    support_foot: np.ndarray = None  #: (8, 3) m, the support foot's box corners in the stance
    feet_plane: np.ndarray = None    #: (4,) (n, c): the plane n·x = c between the feet in the stance

    @classmethod
    def of(cls, robot, spec) -> "Scenario":
        import pinocchio as pin

        lateral = bool(getattr(spec, "lateral", False))
        if lateral != bool(getattr(robot, "strikes_with_side", False)):
            from kickverify.errors import SpecError

            raise SpecError(f"kick_direction_deg = {spec.kick_direction_deg:g}: " + (
                "a lateral kick is struck with the foot's side edge; make it with striking_robot(robot, spec) "
                "(robot.lateral_kick())" if lateral else
                "the robot strikes with its side edge, which kicks at +-90 deg only; use the robot file's toe"))
        leg = robot.leg_model()
        data = leg.pin_model.createData()
        q0 = leg.tree_q(leg.q_stance)
        pin.framesForwardKinematics(leg.pin_model, data, q0)
        floor = float(data.oMf[leg.sole_id].translation[2])
        contact = data.oMf[leg.contact_id]
        c0 = np.array(contact.translation)
        # ahead of the striking edge: along the contact frame's x axis (the toe's: the robot's
        # forward axis; the side edge's: outward), level; ball_lateral to its left
        ahead = np.array([contact.rotation[0, 0], contact.rotation[1, 0], 0.0])
        ahead /= np.linalg.norm(ahead)
        left = np.array([-ahead[1], ahead[0], 0.0])
        centre = c0 + spec.ball_distance * ahead + spec.ball_lateral * left
        centre[2] = floor + spec.ball_radius
        ball = BallParams(radius=spec.ball_radius, mass=spec.ball_mass, restitution=spec.restitution)
        psi = float(getattr(spec, "kick_direction_deg", 0.0))
        # the support foot stands where the whole robot's stance puts it (the leg model's frame)
        full = robot.pin_model.createData()
        pin.framesForwardKinematics(robot.pin_model, full, robot.stance_configuration())
        support = full.oMf[robot.pin_model.getFrameId(robot.kick.support)]
        support_box = (np.asarray(support.rotation) @ foot_box(robot, robot.kick.support).T).T + np.asarray(
            support.translation)
        kick_box = foot_box(robot, robot.kick.sole)
        sole = data.oMf[leg.sole_id]
        plane = feet_plane((np.asarray(sole.rotation) @ kick_box.T).T + np.asarray(sole.translation), support_box)
        return cls(robot_name=robot.name, ball=ball, ball_centre=centre, direction=direction_vector(psi),
                   floor=floor, contact_frame=leg.contact, contact_width=float(robot.kick.contact_width),
                   contact_stance=c0, lateral_axis_stance=np.array(contact.rotation[:, 1]),
                   hip_pivot=np.array(data.oMi[leg.hip_joint_id].translation),
                   actuators=ActuatorModel.of(leg.actuators, leg.actuation), direction_deg=psi,
                   kick_foot=kick_box, support_foot=support_box, feet_plane=plane)

    def feet_side(self, corners) -> float:
        """How far (m) a box given by its corners (leg-model frame) lies on the kicking side of
        the plane between the feet in the stance: min over the corners of n·x − c. The OCP's
        feet rule for a 3-D kick is ``feet_side ≥ FEET_MARGIN`` at its knots and interval
        midpoints (the half-space is convex and holds the hip, so it keeps the whole leg off the
        support leg, which MuJoCo does not collide with). The improved design keeps the same
        rule; the paper's design aimed keeps only the looser separating-axis gap (:func:`box_gap`),
        which lets the foot pass in front of, behind or over the support foot
        (:func:`kickverify.evaluate.audit.feet_rule`)."""
        n, c = self.feet_plane[:3], self.feet_plane[3]
        return float((np.asarray(corners, float) @ n).min() - c)

    @property
    def directed(self) -> bool:
        """True for a kick aimed away from straight ahead (ψ ≠ 0)."""
        return abs(self.direction_deg) > 1e-9

    @property
    def lateral_direction(self) -> np.ndarray:
        """d⊥ = (−sin ψ, cos ψ, 0): horizontal, 90° left of the kick direction."""
        return np.array([-self.direction[1], self.direction[0], 0.0])

    @property
    def half_width(self) -> float:
        return 0.5 * self.contact_width

    def edge_offset(self, contact_position, lateral_axis, ball_centre=None) -> float:
        """s: where on the striking edge a ball centred at ``ball_centre`` meets it (numpy)."""
        c = self.ball_centre if ball_centre is None else ball_centre
        s = float(np.dot(np.asarray(c) - contact_position, lateral_axis))
        return float(np.clip(s, -self.half_width, self.half_width))

    def contact_point(self, contact_position, lateral_axis, ball_centre=None) -> np.ndarray:
        """The point of the edge that meets the ball (numpy): toe + s e_y."""
        return np.asarray(contact_position) + self.edge_offset(contact_position, lateral_axis, ball_centre) * np.asarray(lateral_axis)

    def needs_out_of_plane(self, margin: float = 0.005) -> bool:
        """True when the ball lies beyond the end of the striking edge (less ``margin``): the
        foot must then move sideways, so the out-of-plane joints may not be held."""
        lateral = float(np.dot(self.ball_centre - self.contact_stance, self.lateral_axis_stance))
        return abs(lateral) > max(self.half_width - margin, 0.0)


def kicks_outward(robot, spec) -> bool:
    """True when ``spec`` aims the kick towards the outside of ``robot``'s kicking foot (away from
    the support foot: a right foot kicking to the right). With the toe as the striking edge and the
    soles side by side, such a kick would have the foot pass in front of or over the support foot;
    the other foot's inward kick (``robot.mirrored_kick()``) is the mirror image of it."""
    sc = Scenario.of(striking_robot(robot, spec), spec)
    if not sc.directed:
        return False
    side = float(sc.support_foot[:, 1].mean() - sc.contact_stance[1])  # support foot to the left: > 0
    return sc.direction_deg * side < 0


def needs_other_leg(robot, spec) -> bool:
    """True when ``spec``'s kick is kicked by the other foot (``robot.mirrored_kick()``): a kick
    with the toe aimed to the kicking foot's outside (:func:`kicks_outward`), or a lateral kick
    (±90°) to its inside: the side edge strikes to the outside only, since the foot cannot swing
    through the support leg."""
    outward = kicks_outward(robot, spec)
    return (not outward) if getattr(spec, "lateral", False) else outward


def auto_kicking_robot(robot, spec):
    """The robot as ``--leg auto`` kicks ``spec``: the other leg where :func:`needs_other_leg` says
    so (``robot.mirrored_kick()``, ValueError if the robot cannot be mirrored), striking with the
    edge the kick uses (:func:`striking_robot`)."""
    return striking_robot(robot.mirrored_kick() if needs_other_leg(robot, spec) else robot, spec)


def striking_robot(robot, spec):
    """``robot`` striking with the edge ``spec``'s kick uses: the side edge for the lateral kick
    (``spec.lateral``: :meth:`~kickverify.robot.model.RobotModel.lateral_kick`), else the robot as
    it is (its toe). SpecError if a lateral kick is asked of a robot without a side edge."""
    if getattr(spec, "lateral", False):
        return robot.lateral_kick()
    return robot
