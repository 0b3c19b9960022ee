"""What a kick is: the ball, the kick direction, the contact geometry, the floor and turf, and the
one actuator model, shared by the makers (analytic, ocp) and the judges (sim, evaluate)."""

from kickverify.task.actuator import ActuatorModel, envelope_bounds, envelope_usage
from kickverify.task.ball import BallParams
from kickverify.task.scenario import Scenario

__all__ = ["ActuatorModel", "BallParams", "Scenario", "envelope_bounds", "envelope_usage"]
