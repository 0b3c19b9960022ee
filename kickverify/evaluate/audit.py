"""Feasibility audit of a KickTrajectory: torques against each actuator's torque-speed envelope
(the one actuator model, :mod:`kickverify.task.actuator`), joints against their position limits,
and whether the ball is reached.

Speeds are not capped: past its no-load speed an actuator may be back-driven while it brakes
(the envelope then allows braking torque only), as in the OCP and the MuJoCo replay. The peak
actuator speeds and the robot file's joint velocity figures are reported, not checked.

The trajectory's torques are inverse dynamics with the trunk fixed (``KickTrajectory.tau``, in the
leg's independent coordinates). Actuator torques follow from virtual work, τ = Aᵀ τ_act, and
actuator speeds from ω_act = A dq, with A the leg's actuation matrix (``RobotModel.leg_model``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from types import SimpleNamespace

import numpy as np

from kickverify.errors import TrajectoryFileError
from kickverify.task.actuator import ENVELOPE_TOL, ActuatorModel, actuators_of, envelope_excess

TOL = 1e-9  #: rad, joint range tolerance; the envelope's is task.actuator.ENVELOPE_TOL (of stall)
__all__ = ["ENVELOPE_TOL", "Audit", "Check", "audit", "feet_rule"]


@dataclass
class Check:
    name: str
    passed: bool
    value: float
    limit: float
    detail: str


@dataclass
class ActuatorAudit:
    name: str
    peak_usage: float          #: max over time of |τ| / envelope torque in τ's direction
    peak_torque: float         #: N m, max |τ_act|
    peak_speed: float          #: rad/s, max |ω_act|
    time_of_peak_usage: float  #: s
    torque: np.ndarray = field(repr=False)
    speed: np.ndarray = field(repr=False)


@dataclass
class Audit:
    source: str
    feasible: bool
    checks: list[Check]
    actuators: list[ActuatorAudit]
    max_usage: float

    def failed(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]

    def to_dict(self) -> dict:
        return dict(source=self.source, feasible=self.feasible, max_torque_over_envelope=self.max_usage,
                    checks=[asdict(c) for c in self.checks],
                    actuators=[dict(name=a.name, peak_usage=a.peak_usage, peak_torque=a.peak_torque,
                                    peak_speed=a.peak_speed, time_of_peak_usage=a.time_of_peak_usage)
                               for a in self.actuators])


def audit(robot, trajectory) -> Audit:
    """Check a kick against the robot's limits along the whole motion."""
    kicking = list(robot.kick.joints)
    names = list(trajectory.joint_names)
    try:  # the kicking leg, or (a whole-body kick) both legs
        if names[:len(kicking)] != kicking:
            raise ValueError("the kicking leg's coordinates do not lead")
        actuators, actuation = actuators_of(robot, names)
    except ValueError as exc:
        raise TrajectoryFileError(f"trajectory joints {trajectory.joint_names} are not robot {robot.name}'s kicking leg "
                                  f"{kicking} (or its legs; {exc}); give the --robot the trajectory was made for") from None
    cols = [robot.index(n) for n in names]
    leg = SimpleNamespace(actuators=actuators, joint_names=names, lower=robot.lower[cols], upper=robot.upper[cols])
    model = ActuatorModel.of(actuators, actuation)
    tau_act = model.torques(trajectory.tau)  # (N, n_act)
    speed_act = model.speeds(trajectory.v)
    usage_all = model.usage(tau_act, speed_act)
    checks, acts = [], []
    for k, a in enumerate(leg.actuators):
        usage = usage_all[:, k]
        i = int(np.argmax(usage))
        excess = envelope_excess(tau_act[:, k], a.stall_torque, a.no_load_speed, speed_act[:, k])
        acts.append(ActuatorAudit(a.name, float(usage[i]), float(np.abs(tau_act[:, k]).max()),
                                  float(np.abs(speed_act[:, k]).max()), float(trajectory.t[i]),
                                  tau_act[:, k], speed_act[:, k]))
        checks.append(Check(f"envelope {a.name}", bool(excess <= ENVELOPE_TOL), float(usage[i]), 1.0,
                            f"peak torque {tau_act[i, k]:+.2f} N m at {speed_act[i, k]:+.3f} rad/s (t = {trajectory.t[i]:.3f} s), "
                            f"{usage[i]:.3g} x the envelope; worst excess {max(excess, 0.0):.2%} of stall"))
    for j, name in enumerate(leg.joint_names):
        q = trajectory.q[:, j]
        lo, hi = leg.lower[j], leg.upper[j]
        worst = float(max(lo - q.min(), q.max() - hi, 0.0))
        checks.append(Check(f"range {name}", worst <= TOL, float(q.min() if lo - q.min() > q.max() - hi else q.max()),
                            float(lo if lo - q.min() > q.max() - hi else hi),
                            f"q in [{q.min():.3f}, {q.max():.3f}] rad, limits [{lo:.3f}, {hi:.3f}]"))
    reached = bool(trajectory.t[0] <= trajectory.impact_time <= trajectory.t[-1] and trajectory.impact_foot_speed > 0)
    checks.append(Check("ball reached", reached, float(trajectory.impact_foot_speed), 0.0,
                        f"impact at {trajectory.impact_time:.3f} s, foot speed {trajectory.impact_foot_speed:.3f} m/s"))
    max_usage = max(a.peak_usage for a in acts) if acts else 0.0
    return Audit(source=trajectory.source, feasible=all(c.passed for c in checks), checks=checks, actuators=acts,
                 max_usage=float(max_usage))


FEET_RULE_TOL = 1e-4  #: m: the OCP keeps its feet rule at knots and midpoints only; a 1 kHz sample may graze it


def feet_rule(robot, spec, trajectory, step: int = 2) -> tuple[float, float]:
    """How far a directed kick's foot leaves the 3-D OCP's feet rule: (m past it at the worst sample,
    the time of that sample), (0, nan) for a kick that keeps it or a straight spec's sagittal kick
    (every design but the group law's, ``swing_law="group"``, straight ahead). The rule is the
    kicking foot's box on its own side of the plane between the feet by ``FEET_MARGIN``
    (:meth:`~kickverify.task.scenario.Scenario.feet_side`); a kick that leaves it lies outside
    the feasible set the 3-D optimum is the best of, so that optimum does not bound it.
    Every ``step``-th sample, numeric Pinocchio on the kicking leg's model."""
    import pinocchio as pin

    from kickverify.task.scenario import FEET_MARGIN, Scenario, foot_box

    sc = Scenario.of(robot, spec)
    if not sc.directed and (trajectory.parameters or {}).get("swing_law") != "group":  # a sagittal kick keeps it
        return 0.0, float("nan")
    leg = robot.leg_model()
    data = leg.pin_model.createData()
    box = foot_box(robot, robot.kick.sole)
    worst, when = 0.0, float("nan")
    for k in range(0, len(trajectory.t), max(int(step), 1)):
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(trajectory.q[k]))
        M = data.oMf[leg.sole_id]
        past = FEET_MARGIN - sc.feet_side((np.asarray(M.rotation) @ box.T).T + np.asarray(M.translation))
        if past > worst:
            worst, when = float(past), float(trajectory.t[k])
    return worst, when
