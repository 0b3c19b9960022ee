"""Actuation as the robot model describes it, for the MuJoCo replay.

Each actuator group is driven by joint PD plus a feedforward torque, in the group's own
coordinate (its tree joint), and the command is saturated by the group's torque-speed envelope
(`Actuator.torque_bounds`: back-EMF makes the available motoring torque fall linearly from stall
at rest to zero at no-load speed). Reflected rotor inertia is in the MuJoCo model as joint
armature (set by `kickverify.robot` from the robot TOML), not here.
"""

from __future__ import annotations

import numpy as np


class ActuatorController:
    """PD + feedforward per actuator group, saturated by the torque-speed envelope."""

    def __init__(self, robot, kp_scale: float = 1.0, kd_scale: float = 1.0):
        self.robot = robot
        acts = robot.actuators
        self.dof = np.array([robot.mj_dof_index[robot.tree_joints.index(a.joint)] for a in acts], int)
        self.qpos = np.array([robot.mj_qpos_index[robot.tree_joints.index(a.joint)] for a in acts], int)
        self.kp = np.array([a.kp for a in acts]) * kp_scale
        self.kd = np.array([a.kd for a in acts]) * kd_scale
        self.stall = np.array([a.stall_torque for a in acts])
        self.no_load = np.array([a.no_load_speed for a in acts])
        self.A = robot.actuation  # actuator speed = A @ dq (independent coordinates)
        self._At_pinv = np.linalg.pinv(self.A.T)
        self.saturated = np.zeros(len(acts), bool)

    def to_actuator(self, q, dq, tau=None):
        """Independent-coordinate reference (q, dq, tau) -> actuator coordinates."""
        tau_act = None if tau is None else self._At_pinv @ np.asarray(tau, float)
        return self.A @ np.asarray(q, float), self.A @ np.asarray(dq, float), tau_act

    def bounds(self, speed):
        ratio = speed / self.no_load
        upper = self.stall * np.minimum(1.0, 1.0 - ratio)
        lower = -self.stall * np.minimum(1.0, 1.0 + ratio)
        return lower, upper

    def command(self, data, q_ref_act, dq_ref_act, tau_ff_act=None):
        """Torques of the actuator groups for the MuJoCo state in ``data``, saturated."""
        q = data.qpos[self.qpos]
        dq = data.qvel[self.dof]
        tau = self.kp * (q_ref_act - q) + self.kd * (dq_ref_act - dq)
        if tau_ff_act is not None:
            tau = tau + tau_ff_act
        lower, upper = self.bounds(dq)
        out = np.clip(tau, lower, upper)
        self.saturated = out != tau
        return out

    def apply(self, data, torque):
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[self.dof] = torque
