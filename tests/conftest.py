import atexit
import os
import shutil
import tempfile

import pytest
from hypothesis import settings

# The same examples on every run: a property test that fails does so on every machine, and CI
# cannot turn red on a draw. HYPOTHESIS_PROFILE=explore draws fresh random examples.
settings.register_profile("deterministic", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))

# Hermetic caches: the compile cache and the stored optima (kickverify.ocp.cache, .optima) of a test
# session live in a directory of its own, neither read from nor written to the user's.
_CACHE = tempfile.mkdtemp(prefix="kickverify-test-cache-")
os.environ["KICKVERIFY_CACHE_DIR"] = _CACHE
atexit.register(shutil.rmtree, _CACHE, True)


@pytest.fixture(scope="session")
def op2x():
    from kickverify.robot import load_robot

    return load_robot("op2x")


def hold_stance(robot, seconds):
    """Simulate the robot in MuJoCo from its stance with joint PD holding it (ActuatorController).
    Returns (data, trunk height change in m, worst tilt in degrees, saturated control samples,
    MuJoCo warnings)."""
    import mujoco
    import numpy as np

    from kickverify.sim.actuation import ActuatorController

    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.mj_qpos(robot.stance, robot.stance_base_position() + [0, 0, 0.002])
    mujoco.mj_forward(m, d)
    ctrl = ActuatorController(robot)
    q_ref, dq_ref, _ = ctrl.to_actuator(robot.stance, np.zeros(robot.nq))
    z0 = d.qpos[2]
    worst_tilt, saturated = 0.0, 0
    for _ in range(int(round(seconds / m.opt.timestep))):
        ctrl.apply(d, ctrl.command(d, q_ref, dq_ref))
        saturated += int(ctrl.saturated.sum())
        mujoco.mj_step(m, d)
        up = d.xmat[1].reshape(3, 3)[:, 2]
        worst_tilt = max(worst_tilt, float(np.degrees(np.arccos(np.clip(up[2], -1, 1)))))
    warnings = {mujoco.mjtWarning(i).name: int(d.warning[i].number) for i in range(len(d.warning)) if d.warning[i].number}
    return d, float(d.qpos[2] - z0), worst_tilt, saturated, warnings
