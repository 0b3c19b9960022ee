"""Standing-mode figures of a robot (examples/README.md): 5 s on one leg, then a kick at half the
analytic default speed, both replayed standing with the balance gains from the robot's model.

    .venv/bin/python examples/standing_check.py examples/talos.toml [examples/romeo.toml ...]
"""

import sys

import numpy as np

from kickverify.analytic import joint
from kickverify.robot import load_robot
from kickverify.sim.balance import balance_gains
from kickverify.sim.replay import gravity_torque, replay
from kickverify.spec import KickSpec
from kickverify.trajectory import KickTrajectory


def hold_trajectory(robot, seconds, rate=100.0):
    """A 'kick' that holds the kicking leg in the stance (the same as tests/test_robot_newrobots.py)."""
    t = np.arange(int(round(seconds * rate)) + 1) / rate
    cols = [robot.index(j) for j in robot.kick.joints]
    q = np.tile(robot.stance[cols], (len(t), 1))
    tau = np.tile(gravity_torque(robot, robot.stance)[cols], (len(t), 1))
    z = np.zeros_like(q)
    return KickTrajectory(t=t, joint_names=list(robot.kick.joints), q=q, v=z, a=z, tau=tau,
                          phase=np.zeros(len(t), int), phase_labels=["hold"], phase_boundaries=[0.0, float(t[-1])],
                          impact_time=float("nan"), impact_foot_speed=float("nan"), source="hold",
                          robot=robot.name, parameters={})


def main(paths):
    for path in paths:
        robot = load_robot(path)
        g = balance_gains(robot)
        print(f"{robot.name}: k_com lateral {g.k_com_lateral:.3f} rad/m, sagittal {g.k_com_sagittal:.3f} rad/m "
              f"({g.sagittal} lever), shift {g.shift_s:.3f} s, lean {g.phi:+.4f} rad, foot patch "
              f"x {g.patch[0]:+.3f}..{g.patch[1]:+.3f} y {g.patch[2]:+.3f}..{g.patch[3]:+.3f} m")
        r = replay(robot, hold_trajectory(robot, 5.0), "standing", max_time=0.1)
        print(f"  5 s on one leg: fell {'yes' if r.fell else 'no'}, largest tilt {r.max_trunk_tilt_deg:.2f} deg, "
              f"support slip {r.support_slip_m * 1e3:.1f} mm")
        default = joint.generate(robot, KickSpec()).plan.omega_kick
        kick = joint.generate(robot, KickSpec(omega_kick=0.5 * default))
        r = replay(robot, kick.trajectory, "standing")
        print(f"  kick at half the default omega_k ({0.5 * default:.4f} rad/s, planned foot speed "
              f"{kick.trajectory.impact_foot_speed:.3f} m/s): foot {r.impact_foot_speed:.3f} m/s, ball "
              f"{r.ball_launch_speed:.3f} m/s, {r.kick_distance_m:.3f} m, fell {'yes' if r.fell else 'no'}, "
              f"largest tilt {r.max_trunk_tilt_deg:.2f} deg" + (f", NOT A KICK: {r.problems}" if r.problems else ""))


if __name__ == "__main__":
    main(sys.argv[1:] or ["op2x"])
