"""kickverify: how close is the analytic maximum-impulse kick to the optimum?

Subpackages, each owning one concept (data flows one way, through ``KickTrajectory``):

- :mod:`kickverify.robot`    RobotModel: Pinocchio + MuJoCo models, actuators, frames, stance pose
- :mod:`kickverify.analytic` the four-phase kick of Ficht & Behnke (2024)
- :mod:`kickverify.ocp`      Pinocchio->CasADi bridge and the kick trajectory optimisation
- :mod:`kickverify.compare`  feasibility audit and MuJoCo replay with a ball
- :mod:`kickverify.reports`  figures, tables, HTML/Markdown/JSON writers
"""

__version__ = "0.1.0"
