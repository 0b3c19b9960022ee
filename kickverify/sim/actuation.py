"""Actuation as the robot model describes it, for the MuJoCo replay.

Each actuator group is driven by joint PD plus a feedforward torque, in the group's own
coordinate (its tree joint), and the command is saturated by the group's torque-speed envelope
(:mod:`kickverify.task.actuator`, the one actuator model: back-EMF makes the available motoring torque fall linearly from stall
at rest to zero at no-load speed, and lets the group brake with at most the stall torque).
Reflected rotor inertia is in the MuJoCo model as joint armature (set by `kickverify.robot` from
the robot TOML), not here.

Gains. ``kp`` (N m/rad) and ``kd`` (N m s/rad) come from the robot TOML (for the OP2X: the team's
Gazebo gains, ``controllers_nop2x.yaml``), scaled by ``kp_scale`` and ``kd_scale``. The replay
(`kickverify.sim.replay`) uses them unscaled: with the trajectory's feedforward torque the
PD only corrects the model error, and the measured impact foot speed stays within 10 % of the
trajectory's (figures in the replay module's docstring).

The controller runs at a fixed control rate: the replay calls :meth:`ActuatorController.compute`
once per control tick and holds the torque over the physics steps in between.
"""

from __future__ import annotations

import mujoco
import numpy as np

from kickverify.task.actuator import envelope_bounds, envelope_usage

add, subtract, multiply, negative, minimum, maximum = np.add, np.subtract, np.multiply, np.negative, np.minimum, np.maximum


def _times_transpose(x, M):
    """x @ M.T; a time series (2-D x) by einsum: the BLAS product of a (N, n) series with a small
    matrix spends milliseconds starting its threads (measured 6-8 ms for 3250 x 18 on 2 cores,
    einsum 0.5 ms)."""
    if x.ndim == 2:
        return np.einsum("ij,kj->ik", x, M)
    return x @ M.T


class ActuatorController:
    """PD + feedforward per actuator group, saturated by the torque-speed envelope.

    ``model``: the MuJoCo model the controller acts on (default ``robot.mj_model``); another
    model (the replay's scene with a ball, or with the trunk welded) is indexed by joint name.
    """

    def __init__(self, robot, kp_scale: float = 1.0, kd_scale: float = 1.0, model=None):
        self.robot = robot
        acts = robot.actuators
        if model is None:
            self.dof = np.array([robot.mj_dof_index[robot.tree_joints.index(a.joint)] for a in acts], int)
            self.qpos = np.array([robot.mj_qpos_index[robot.tree_joints.index(a.joint)] for a in acts], int)
        else:
            ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, a.joint) for a in acts]
            self.dof = np.array([model.jnt_dofadr[i] for i in ids], int)
            self.qpos = np.array([model.jnt_qposadr[i] for i in ids], int)
        self.names = [a.name for a in acts]
        self.kp = np.array([a.kp for a in acts]) * kp_scale
        self.kd = np.array([a.kd for a in acts]) * kd_scale
        self.stall = np.array([a.stall_torque for a in acts])
        self.no_load = np.array([a.no_load_speed for a in acts])
        self.A = robot.actuation  # actuator speed = A @ dq (independent coordinates)
        self._At_pinv = np.linalg.pinv(self.A.T)
        self.saturated = np.zeros(len(acts), bool)
        n = len(acts)
        # work arrays of compute(): no allocation per control tick
        self.q = np.zeros(n)
        self.dq = np.zeros(n)
        self.requested = np.zeros(n)
        self.torque = np.zeros(n)
        self._lower = np.zeros(n)
        self._upper = np.zeros(n)
        self._tmp = np.zeros(n)
        self._stall_over_no_load = self.stall / self.no_load

    @property
    def n(self) -> int:
        return len(self.names)

    def to_actuator(self, q, dq, tau=None):
        """Independent-coordinate reference (q, dq, tau) -> actuator coordinates.

        Works on one sample (shape (nq,)) or on a time series (shape (N, nq)).
        """
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        tau_act = None if tau is None else _times_transpose(np.asarray(tau, float), self._At_pinv)
        return _times_transpose(q, self.A), _times_transpose(dq, self.A), tau_act

    def bounds(self, speed):
        return envelope_bounds(self.stall, self.no_load, speed)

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

    # ------------------------------------------------------------------ the replay's fast path
    def compute(self, qpos, qvel, q_ref_act, dq_ref_act, tau_ff_act):
        """Same law as :meth:`command`, without allocating: reads ``qpos``/``qvel`` (MuJoCo
        arrays), leaves the measured ``q``, ``dq``, the unsaturated ``requested`` torque and the
        saturated ``torque`` in this object's arrays and returns ``torque``."""
        q, dq, req, tmp, upper, lower = self.q, self.dq, self.requested, self._tmp, self._upper, self._lower
        qpos.take(self.qpos, out=q)
        qvel.take(self.dof, out=dq)
        subtract(q_ref_act, q, out=req)
        multiply(req, self.kp, out=req)
        subtract(dq_ref_act, dq, out=tmp)
        multiply(tmp, self.kd, out=tmp)
        add(req, tmp, out=req)
        add(req, tau_ff_act, out=req)
        # envelope: upper = min(stall, stall - stall/w0 * w), lower = max(-stall, -stall - stall/w0 * w)
        stall = self.stall
        multiply(dq, self._stall_over_no_load, out=tmp)
        subtract(stall, tmp, out=upper)
        minimum(upper, stall, out=upper)
        add(stall, tmp, out=lower)
        minimum(lower, stall, out=lower)
        negative(lower, out=lower)
        # np.clip(req, lower, upper) is minimum(maximum(req, lower), upper), without its wrappers
        maximum(req, lower, out=self.torque)
        minimum(self.torque, upper, out=self.torque)
        return self.torque

    def write(self, data, torque=None):
        """Write ``torque`` (default: the last :meth:`compute`) into ``data.qfrc_applied``."""
        data.qfrc_applied[self.dof] = self.torque if torque is None else torque

    def usage(self, requested, speed):
        """|requested torque| over what the envelope allows in its direction, per sample and
        actuator (arrays (N, n)); inf where the envelope allows nothing in that direction."""
        return envelope_usage(requested, *self.bounds(speed))
