"""The MuJoCo OP2X stands for 2 s in its nominal pose held by joint PD control."""

import mujoco
import numpy as np

from kickverify.compare.actuation import ActuatorController


def test_stands_two_seconds_without_warnings(op2x):
    robot = op2x
    m = robot.mj_model
    d = mujoco.MjData(m)
    base = robot.stance_base_position() + [0, 0, 0.002]
    d.qpos[:] = robot.mj_qpos(robot.stance, base)
    mujoco.mj_forward(m, d)
    ctrl = ActuatorController(robot)
    q_ref, dq_ref, _ = ctrl.to_actuator(robot.stance, np.zeros(robot.nq))
    z0 = d.qpos[2]
    steps = int(round(2.0 / m.opt.timestep))
    worst_tilt = 0.0
    for _ in range(steps):
        ctrl.apply(d, ctrl.command(d, q_ref, dq_ref))
        mujoco.mj_step(m, d)
        up = d.xmat[1].reshape(3, 3)[:, 2]
        worst_tilt = max(worst_tilt, np.degrees(np.arccos(np.clip(up[2], -1, 1))))
    warnings = {mujoco.mjtWarning(i).name: int(d.warning[i].number) for i in range(len(d.warning)) if d.warning[i].number}
    assert not warnings, warnings
    assert abs(d.qpos[2] - z0) < 0.02, f"trunk moved {d.qpos[2] - z0:+.4f} m"
    assert worst_tilt < 5.0, f"tilt {worst_tilt:.2f} deg"
