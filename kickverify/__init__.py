"""kickverify: how close is the analytic maximum-impulse kick to the optimum?

Subpackages, each owning one concept (data flows one way, through ``KickTrajectory``):

- :mod:`kickverify.robot`    RobotModel: Pinocchio + MuJoCo models, actuators, frames, stance pose
- :mod:`kickverify.task`     what a kick is: ball, direction, contact geometry, floor, turf, actuator model
- :mod:`kickverify.analytic` the four-phase kick of Ficht & Behnke (2024)
- :mod:`kickverify.ocp`      Pinocchio->CasADi bridge and the kick trajectory optimisation
- :mod:`kickverify.sim`      MuJoCo: scene, ball and turf, controllers, replay, rendering
- :mod:`kickverify.evaluate` feasibility audit, impact model, upper-bound figures
- :mod:`kickverify.reports`  figures, tables, HTML/Markdown/JSON writers
"""

__version__ = "0.1.0"
