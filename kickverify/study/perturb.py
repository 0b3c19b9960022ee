"""Perturbed copies of a robot and of a kick's execution, for sweeps.

Nothing here changes what it is given: every function returns new objects (the Pinocchio and
MuJoCo models are copied before a figure in them is scaled).

Robot parameters (the robot *is* like this: the kicks are planned and replayed with it)
    ``rotor_inertia_scale``: every actuator group's reflected rotor inertia (joint armature in both
    engines) × s. ``link_mass_scale``: every link's mass and rotational inertia × s, in Pinocchio
    and in the MuJoCo scenes the replay builds (centres of mass unchanged).

Execution errors (the kick is planned for the nominal case; only the replay sees them)
    ``ball_x``, ``ball_y``: the ball lies that far (m) ahead of / left of where the plan put it.
    ``timing``: the foot meets the ball Δt (s) later along its planned path than planned (the
    kick's timeline is shifted by Δt against the ball): the ball is moved by the horizontal
    displacement of the contact point between t_impact and t_impact + Δt, so Δt > 0 meets the
    ball in the continue phase (θ_ext, eq. 6) and Δt < 0 before the end of the swing.
    ``torque_scale``: every actuator delivers s × the torque it is commanded, and its torque–speed
    envelope is s × the nominal one (a torque-constant error): the replay's robot has s × the
    stall torque, and the trajectory's feedforward and the PD gains are s × the planned ones
    (the gravity compensation of the joints outside the kicking leg stays nominal).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

ROBOT_DEFAULTS = dict(rotor_inertia_scale=1.0, link_mass_scale=1.0, turf_deceleration=None, restitution=None)
"""``None``: the nominal value (turf: BallParams' ``decel_roll``; restitution: the spec's)."""
ERROR_DEFAULTS = dict(ball_x=0.0, ball_y=0.0, timing=0.0, torque_scale=1.0)


def perturbed_robot(robot, rotor_inertia_scale: float = 1.0, link_mass_scale: float = 1.0):
    """A new RobotModel with scaled rotor inertia and link masses (module docstring)."""
    if rotor_inertia_scale == 1.0 and link_mass_scale == 1.0:
        return robot
    import mujoco
    import pinocchio as pin

    acts = [dataclasses.replace(a, rotor_inertia_per_motor=a.rotor_inertia_per_motor * rotor_inertia_scale)
            for a in robot.actuators]
    pm = pin.Model(robot.pin_model)
    mm = copy.copy(robot.mj_model)
    s = float(link_mass_scale)
    if s != 1.0:
        for i in range(pm.njoints):
            inertia = pm.inertias[i]
            pm.inertias[i] = pin.Inertia(inertia.mass * s, np.array(inertia.lever), np.array(inertia.inertia) * s)
        mm.body_mass[:] = robot.mj_model.body_mass * s
        mm.body_inertia[:] = robot.mj_model.body_inertia * s
    for a in acts:
        pm.armature[pm.joints[pm.getJointId(a.joint)].idx_v] = a.armature
        mm.dof_armature[mm.jnt_dofadr[mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, a.joint)]] = a.armature
    nominal_builder = robot.mj_spec_builder

    def build_spec():
        spec = nominal_builder()
        if s != 1.0:
            for body in spec.bodies:
                if body.mass > 0:
                    body.mass = body.mass * s
                    body.inertia = np.asarray(body.inertia) * s
                    body.fullinertia = np.asarray(body.fullinertia) * s
        return spec

    notes = list(robot.notes) + [f"perturbed: rotor inertia x{rotor_inertia_scale:g}, link masses x{s:g}"]
    return dataclasses.replace(robot, pin_model=pm, mj_model=mm, actuators=acts, mj_spec_builder=build_spec,
                               notes=notes)


def torque_scaled(robot, trajectory, scale: float):
    """(robot, trajectory, gain scale) for a replay whose actuators deliver ``scale`` × their
    command (module docstring)."""
    if scale == 1.0:
        return robot, trajectory, 1.0
    acts = [dataclasses.replace(a, stall_torque_per_motor=a.stall_torque_per_motor * scale) for a in robot.actuators]
    out = dataclasses.replace(robot, actuators=acts)
    nominal_leg = robot.leg_model()
    by_name = {a.name: a for a in acts}
    out._leg_model_cache = dataclasses.replace(nominal_leg, actuators=[by_name[a.name] for a in nominal_leg.actuators])
    return out, dataclasses.replace(trajectory, tau=np.asarray(trajectory.tau) * scale), float(scale)


def timing_displacement(robot, trajectory, dt: float) -> np.ndarray:
    """(dx, dy), m: horizontal displacement of the contact point from t_impact to t_impact + dt
    along the planned motion (times clamped to the trajectory)."""
    if dt == 0.0:
        return np.zeros(2)
    import pinocchio as pin

    from kickverify.evaluate.impact import state_at

    leg = robot.leg_model()
    data = leg.pin_model.createData()
    points = []
    for t in (trajectory.impact_time, trajectory.impact_time + dt):
        q, _ = state_at(trajectory, float(np.clip(t, trajectory.t[0], trajectory.t[-1])))
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(q))
        points.append(np.array(data.oMf[leg.contact_id].translation))
    return (points[1] - points[0])[:2]
