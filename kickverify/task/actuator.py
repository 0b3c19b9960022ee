"""The one actuator model: each group's torque-speed envelope, written once for every user.

A group of ``motors`` identical DC motors geared onto one tree joint (``robot.model.Actuator``
holds its figures: stall torque τ_s of the group, no-load speed ω_0). At joint speed ω the
group's torque lies in

    τ ∈ [ -τ_s · min(1, 1 + ω/ω_0),  τ_s · min(1, 1 - ω/ω_0) ]

Motoring torque falls linearly from τ_s at rest to zero at ω_0 (back-EMF against the supply
voltage); braking torque is limited by the current limit, τ_s.

Past the no-load speed
----------------------
The choice kickverify makes, and uses everywhere (OCP, audit, analytic defaults, MuJoCo replay):
**the motor is back-driven, not capped.** Above ω_0 the upper bound 1 - ω/ω_0 is negative: the
group can only brake, with at most τ_s (the formula above, unchanged). Nothing holds the joint
below ω_0: the rest of the leg can drive it faster (the shank group of the OP2X's parallelogram
does, when the hip swings), exactly as on the real servo, whose controller cannot stop it either.
Why not a hard speed cap: a cap is not a force a motor can exert, so the simulator could only
impose it by a fiction; with the envelope the OCP, the audit and the replay's controller all
forbid the same thing (motoring torque beyond the line), and allow the same thing (being
back-driven while braking). Joint velocity limits of a robot file (``velocity`` in
``[joints.*]``, URDF ``<limit velocity>``) are reported but not imposed: for the OP2X they are
this same envelope's no-load speed seen at the joint.

Forms
-----
- :func:`envelope_bounds`: numpy (lower, upper) at speeds ``speed`` (arrays broadcast).
- :func:`envelope_usage`: |τ| over what the envelope allows in τ's direction (> 1: infeasible).
- :func:`envelope_excess`: the worst violation in units of stall torque (the audit's figure).
- :meth:`ActuatorModel.casadi_rows`: the envelope as linear constraints in CasADi on normalised
  u = τ/τ_s and w = ω/ω_0: ``u + w ≤ 1``, ``u + w ≥ -1`` and ``|u| ≤ 1`` (variable bounds).
  Those three are the envelope exactly: for w ≥ 0 the upper bound is min(1, 1 - w) = 1 - w and
  the lower -1; for w < 0 the upper is 1 and the lower -(1 + w).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ENVELOPE_TOL", "ActuatorModel", "envelope_bounds", "envelope_excess", "envelope_usage"]

ENVELOPE_TOL = 0.005
"""A motion is inside the envelope when it leaves it by at most this fraction of the stall torque
(0.26 N m for a 4-motor XM540 group: below what the servo resolves)."""


def envelope_bounds(stall, no_load, speed):
    """(lower, upper) torque of DC-motor groups (stall torque, no-load speed) at joint speed
    ``speed``: [-τ_s·min(1, 1 + ω/ω_0), τ_s·min(1, 1 − ω/ω_0)]. Arrays broadcast."""
    ratio = np.asarray(speed, float) / no_load
    return -stall * np.minimum(1.0, 1.0 + ratio), stall * np.minimum(1.0, 1.0 - ratio)


def envelope_usage(torque, lower, upper):
    """|τ| over what the envelope [lower, upper] allows in the direction of τ (> 1: infeasible;
    inf where it allows nothing in that direction)."""
    torque = np.asarray(torque, float)
    allowed = np.where(torque >= 0, upper, -lower)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(allowed > 0, np.abs(torque) / np.where(allowed > 0, allowed, 1.0),
                        np.where(np.abs(torque) > 0, np.inf, 0.0))


def envelope_excess(torque, stall, no_load, speed):
    """Largest amount by which ``torque`` leaves the envelope, over the stall torque (≤ 0: inside)."""
    lower, upper = envelope_bounds(stall, no_load, speed)
    torque = np.asarray(torque, float)
    return float(np.max(np.maximum(torque - upper, lower - torque))) / float(stall)


@dataclass(frozen=True)
class ActuatorModel:
    """The envelope of a set of actuator groups acting through ``actuation`` (A: actuator speed =
    A @ coordinate speed; coordinate torque = Aᵀ τ_act)."""

    names: tuple
    stall: np.ndarray       #: N m per group
    no_load: np.ndarray     #: rad/s per group
    actuation: np.ndarray   #: (groups, coordinates)

    @classmethod
    def of(cls, actuators, actuation) -> "ActuatorModel":
        return cls(names=tuple(a.name for a in actuators),
                   stall=np.array([a.stall_torque for a in actuators], float),
                   no_load=np.array([a.no_load_speed for a in actuators], float),
                   actuation=np.asarray(actuation, float))

    def speeds(self, v):
        """Actuator speeds for coordinate speeds ``v`` ((n,) or (N, n))."""
        return np.asarray(v, float) @ self.actuation.T

    def torques(self, tau):
        """Actuator torques whose virtual work gives coordinate torques ``tau`` (least squares)."""
        tau = np.asarray(tau, float)
        return np.linalg.lstsq(self.actuation.T, tau.T, rcond=None)[0].T

    def bounds(self, speed):
        return envelope_bounds(self.stall, self.no_load, speed)

    def usage(self, torque, speed):
        return envelope_usage(torque, *self.bounds(speed))

    def casadi_rows(self, u, w, margin=1.0):
        """The envelope as CasADi rows on normalised torques ``u`` (τ/τ_s) and speeds ``w``
        (ω/ω_0): returns (expression, lower, upper) with ``-margin ≤ u + margin·w ≤ margin``;
        ``|u| ≤ margin`` belongs in the variables' bounds. ``margin`` < 1 shrinks the envelope
        about its centre (numerical head-room only; 1 is the model)."""
        return u + margin * w, -margin, margin


def actuators_of(robot, joint_names):
    """The actuator groups that drive the independent coordinates ``joint_names`` of ``robot``
    (robot order) and their actuation over those coordinates; ValueError naming the problem when
    a name is not a coordinate or a group also drives coordinates outside the set."""
    names = list(joint_names)
    unknown = [n for n in names if n not in robot.joint_names]
    if unknown:
        raise ValueError(f"{unknown[0]!r} is not an independent coordinate of {robot.name}")
    cols = [robot.index(n) for n in names]
    acts, rows = [], []
    for a in robot.actuators:
        t = np.asarray(a.transmission, float)
        inside = t[cols]
        if not np.any(inside):
            continue
        if np.any(np.delete(t, cols)):
            raise ValueError(f"actuator {a.name} also drives coordinates outside {names}")
        acts.append(a)
        rows.append(inside)
    return acts, np.array(rows).reshape(len(acts), len(cols))
