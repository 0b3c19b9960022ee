"""The replay's actuator model agrees with the robot's Actuator envelope (the same law is written
in task.actuator once; the controller has an allocation-free copy of its arithmetic, compute)."""

import mujoco
import numpy as np

from kickverify.sim.actuation import ActuatorController
from kickverify.task.actuator import envelope_bounds, envelope_usage


def test_controller_envelope_matches_actuator_envelope(op2x):
    ctrl = ActuatorController(op2x)
    rng = np.random.default_rng(7)
    speeds = rng.uniform(-6.0, 6.0, (200, len(op2x.actuators)))
    for w in speeds:
        lower, upper = ctrl.bounds(w)
        for k, a in enumerate(op2x.actuators):
            lo, hi = envelope_bounds(a.stall_torque, a.no_load_speed, w[k])
            assert lower[k] == lo and upper[k] == hi


def test_fast_path_saturates_like_the_envelope(op2x):
    ctrl = ActuatorController(op2x)
    m = op2x.mj_model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(11)
    n = len(op2x.actuators)
    for _ in range(100):
        d.qpos[:] = op2x.mj_qpos(op2x.clip(op2x.stance + rng.normal(0, 0.1, op2x.nq)))
        d.qvel[:] = rng.uniform(-5.0, 5.0, m.nv)
        q_ref, dq_ref, ff = rng.normal(0, 0.2, n), rng.normal(0, 2.0, n), rng.normal(0, 30.0, n)
        torque = ctrl.compute(d.qpos, d.qvel, q_ref, dq_ref, ff).copy()
        dq = d.qvel[ctrl.dof]
        requested = ctrl.kp * (q_ref - d.qpos[ctrl.qpos]) + ctrl.kd * (dq_ref - dq) + ff
        for k, a in enumerate(op2x.actuators):
            lo, hi = envelope_bounds(a.stall_torque, a.no_load_speed, dq[k])
            assert abs(torque[k] - np.clip(requested[k], lo, hi)) <= 1e-12 * max(1.0, abs(requested[k]))
        usage = ctrl.usage(requested[None, :], dq[None, :])[0]
        for k, a in enumerate(op2x.actuators):
            assert usage[k] == envelope_usage(requested[k], *envelope_bounds(a.stall_torque, a.no_load_speed, dq[k])) or (np.isinf(usage[k]) and np.isinf(envelope_usage(requested[k], *envelope_bounds(a.stall_torque, a.no_load_speed, dq[k]))))
