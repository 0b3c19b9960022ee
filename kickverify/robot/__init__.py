"""The robot: one description, both engines (Pinocchio and MuJoCo), actuators, frames, stance.

``load_robot("op2x")`` gives the built-in NimbRo-OP2X; ``load_robot("path/robot.toml")`` a user
robot. This package imports nothing else of kickverify but its exceptions.
"""

from kickverify.robot.loader import builtin_names, load_robot
from kickverify.robot.model import Actuator, KickLeg, RobotModel

__all__ = ["Actuator", "KickLeg", "RobotModel", "builtin_names", "load_robot"]
