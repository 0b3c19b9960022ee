"""What a kick is, independent of how it is made (analytic, OCP) or judged (audit, replay).

``Scenario.of(robot, spec)`` gathers, once, everything the makers and the judges must agree on:

- **the ball**: :class:`~kickverify.task.ball.BallParams` (radius, mass, restitution from the
  spec; contact time, turf friction and rolling deceleration from the ball model), its centre in
  3-D: ``ball_distance`` ahead of the toe's contact point in the stance, ``ball_lateral`` to its
  left, resting on the floor;
- **the kick direction** d (+x, the robot's forward axis) and **the floor** (the height of the
  kicking sole in the stance, where the support sole stands too);
- **the contact geometry**: the striking edge of the foot, a segment of length ``contact_width``
  (robot file, ``[kick] contact_width``; 0 = a point) through the contact frame along the foot's
  lateral axis e_y. A ball meets the edge at the edge point closest to its centre,
  p = toe + s e_y with s = clip((c − toe)·e_y, ±w/2), and the contact normal is the real one on the
  sphere, n = (c − p)/|c − p| (perpendicular to the edge wherever the ball is not beyond its end);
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

    @classmethod
    def of(cls, robot, spec) -> "Scenario":
        import pinocchio as pin

        leg = robot.leg_model()
        data = leg.pin_model.createData()
        q0 = leg.tree_q(leg.q_stance)
        pin.framesForwardKinematics(leg.pin_model, data, q0)
        floor = float(data.oMf[leg.sole_id].translation[2])
        contact = data.oMf[leg.contact_id]
        c0 = np.array(contact.translation)
        centre = np.array([c0[0] + spec.ball_distance, c0[1] + spec.ball_lateral, floor + spec.ball_radius])
        ball = BallParams(radius=spec.ball_radius, mass=spec.ball_mass, restitution=spec.restitution)
        return cls(robot_name=robot.name, ball=ball, ball_centre=centre, direction=KICK_DIRECTION.copy(),
                   floor=floor, contact_frame=leg.contact, contact_width=float(robot.kick.contact_width),
                   contact_stance=c0, lateral_axis_stance=np.array(contact.rotation[:, 1]),
                   hip_pivot=np.array(data.oMi[leg.hip_joint_id].translation),
                   actuators=ActuatorModel.of(leg.actuators, leg.actuation))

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
