"""Walking in MuJoCo: a :class:`~kickverify.gait.plan.WalkPlan` played on the free robot, with
the balance feedback a ZMP gait has, optionally with a ball and an in-walk kick.

Control (every control tick, default 1 kHz)
-------------------------------------------
- Reference: the plan's joint angles and rates, interpolated linearly between plan samples.
- Feedforward: the quasi-static torques of the reference pose, ``τ = g(q) − Σ_f w_f J_fᵀ F_f``,
  F_f the wrench at sole f that alone balances gravity (6 base equations) and w_f the planned
  weight share of that foot (from where the planned ZMP lies between the feet). During the kick
  step the kicking leg's feedforward is the kick trajectory's own torque (inverse dynamics of the
  leg), as in the ``standing`` replay.
- Balance feedback on the divergent component of motion (the capture point of the linear
  inverted pendulum), ξ = c + ċ/ω with ω = √(g/z_c): e = ξ_measured − ξ_planned, c the whole
  robot's centre of mass (MuJoCo's subtree CoM of the trunk), ċ the trunk's velocity.
  * CoM correction (ankle/hip strategy) on the legs in contact, weighted by their planned share:
    the sagittal hip pitch moves by s·K_X·e_x (the foot swings forward under a robot tipping
    forward: the trunk is pushed back and the centre of pressure moves forward) and the ankle
    roll by −K_Y·e_y; plus small trunk attitude terms (roll, pitch and their rates).
  * Foot placement on the swing leg: its sole target moves by K_STEP·e (x and y) through the
    hip pitch and hip roll (the step lands where the capture point is going), faded in and out
    with the swing.
  Gains are joint reference changes in rad per m of capture-point error (module constants).
- Every actuator group: PD with the robot description's gains plus feedforward, saturated by its
  torque–speed envelope (:class:`~kickverify.sim.actuation.ActuatorController`, the one actuator
  model).

Measurements (:class:`WalkResult`): fall (trunk below ``FALL_HEIGHT_FRACTION`` of its start height
or tilted more than ``FALL_TILT_DEG``), the largest trunk tilt, the measured touch-downs of every
foot (its floor contacts' normal force rising above ``LOAD_FRACTION`` of the robot's weight after a
flight of at least ``MIN_FLIGHT_S``; lift-off: falling below it) and the measured step frequencies from them, the measured centre of pressure
of the floor contact forces, and the ball: impact, launch speed and elevation, kick distance
(the ball alone is stepped to rest once it is clear of the robot and the robot's time is up,
as in :func:`kickverify.sim.replay.replay`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from kickverify.errors import SpecError
from kickverify.sim.actuation import ActuatorController
from kickverify.sim.replay import (BALL_CLEARANCE_M, FALL_HEIGHT_FRACTION, FALL_TILT_DEG, FIELD_LENGTH_M,
                                   FRAME_PERIOD_S, STOP_SPEED, FastTurfResistance, build_scene, roll_ball_alone)
from kickverify.sim.ball import warning_counts
from kickverify.task.ball import BallParams
from kickverify.task.stance import leg_coordinates

K_X = 0.8          #: rad per m: support hip pitch per m of sagittal capture-point error
K_Y = 2.0          #: rad per m: support ankle roll per m of lateral capture-point error
K_X_ANKLE = 1.0    #: rad per m: support ankle pitch (legs that have one) per m of sagittal capture-point error
K_STEP = 0.5       #: foot placement: swing sole shift per m of capture-point error (m/m)
K_ATT = 0.2        #: rad/rad: trunk attitude
D_ATT = 0.02       #: rad/(rad/s)
DROP_M = 0.001     #: m, the robot starts this high above the floor
MIN_FLIGHT_S = 0.05
LOAD_FRACTION = 0.02  #: a foot carries weight above this fraction of the robot's (touch-down / lift-off)
AFTER_KICK_S = 3.0  #: s, the robot keeps walking this long after the kick (a fall shows)


@dataclass
class WalkResult:
    robot: str
    kick_source: str | None
    fell: bool
    fall_time: float                 #: s, nan if it did not fall
    max_trunk_tilt_deg: float
    simulated_time: float
    robot_time: float
    planned_step_frequencies: list
    touchdowns: list                 #: [(time, side)] measured
    liftoffs: list                   #: [(time, side)] measured
    measured_step_frequencies: list  #: per planned step (measured_step_frequencies), NaN if not measured
    kick_step_frequency_measured: float
    ball_contacts: int
    impact_time: float               #: s on the kick's clock
    impact_foot_speed: float
    ball_launch_speed: float
    ball_launch_elevation_deg: float
    ball_launch_direction_deg: float
    kick_distance_m: float
    ball_start: np.ndarray
    max_torque_over_envelope: float
    warnings: dict
    wall_time: float
    t: np.ndarray = field(repr=False, default=None)          #: (K,) control ticks
    trunk_tilt_deg: np.ndarray = field(repr=False, default=None)
    com: np.ndarray = field(repr=False, default=None)        #: (K, 2)
    cop: np.ndarray = field(repr=False, default=None)        #: (K, 2) measured centre of pressure
    kick_foot: np.ndarray = field(repr=False, default=None)  #: (K, 3) kicking sole position
    frames: np.ndarray = field(repr=False, default=None)
    frame_times: np.ndarray = field(repr=False, default=None)
    ball_path: np.ndarray = field(repr=False, default=None)        #: (K, 3) per tick while the robot is simulated
    ball_path_after: np.ndarray = field(repr=False, default=None)  #: (n, 3) per tick while the ball rolls alone
    ball_alone_from: float = math.nan                              #: s, plan time the ball was handed over
    kick_start: float = math.nan                                   #: s, plan time of the kick step's start
    ball_params: object = None
    timestep: float = math.nan
    trajectory_impact_time: float = math.nan

    def render_view(self):
        """This walk as the replay-shaped record :mod:`kickverify.sim.render` draws (the clock is
        the kick's: t = 0 at the kick step's start; the scene is the free robot with the ball)."""
        from types import SimpleNamespace

        t0 = self.kick_start
        tick = self.t[1] - self.t[0] if len(self.t) > 1 else 1e-3
        path = self.ball_path
        t = self.t - t0
        if len(self.ball_path_after):
            k0 = int(np.searchsorted(self.t, self.ball_alone_from)) + 1
            path = np.vstack([path[:k0], self.ball_path_after])
            t = np.concatenate([t[:k0], self.ball_alone_from - t0 + tick * np.arange(1, len(self.ball_path_after) + 1)])
        keep = np.all(np.isfinite(path), axis=1)
        return SimpleNamespace(mode="standing", ball_params=self.ball_params, ball_start=self.ball_start,
                               timestep=self.timestep, frames=self.frames, frame_times=self.frame_times - t0,
                               t=t[keep], ball_xy=path[keep, :2], ball_z=path[keep, 2],
                               impact_time=self.impact_time, trajectory_impact_time=self.trajectory_impact_time)

    @property
    def real_time_factor(self) -> float:
        return self.simulated_time / self.wall_time if self.wall_time > 0 else math.nan


def _static_torques(robot, plan) -> np.ndarray:
    """(M, nq) quasi-static torques of the planned poses with the planned weight shares."""
    pm = robot.pin_model
    data = pin.Data(pm)
    fids = [pm.getFrameId(f) for f in plan.soles]
    out = np.empty((len(plan.t), robot.nq))
    Pt = robot.coupling.T
    for k in range(len(plan.t)):
        qp = robot.pin_configuration(plan.q[k], plan.base[k])
        g = pin.computeGeneralizedGravity(pm, data, qp).copy()
        pin.computeJointJacobians(pm, data, qp)
        pin.updateFramePlacements(pm, data)
        tau = g.copy()
        share = plan.support_share[k]
        for fid, w in ((fids[0], 1.0 - share), (fids[1], share)):
            if w <= 0:
                continue
            J = pin.getFrameJacobian(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
            F = np.linalg.solve(J[:, :6].T, g[:6])
            tau -= w * (J.T @ F)
        out[k] = Pt @ tau[robot.pin_v_index]
    return out


def measured_step_frequencies(plan, touchdowns, window: float = 0.15) -> list:
    """Per planned step, the measured step frequency 1/T_i from the measured touch-downs: step i's
    swing foot lands at t_{i+1} − b_i in the plan (b_i: the double-support part before the step's
    end; 0 in a kick step), so T_i = (touch-down_i − touch-down_{i−1}) + b_i − b_{i−1}. Touch-downs
    are the crisp events of a step (a lift-off under load is not); each is the one nearest the
    planned time within ``window`` s. NaN where a foot did not land near the plan (a fall), and for
    the first step (no touch-down before it)."""
    after = plan.extra["exchange_after"]
    landed = []
    for i, s in enumerate(plan.steps):
        t_td = s.t_end - after[i]
        td = [t for t, f in touchdowns if f == s.swing and abs(t - t_td) < window]
        landed.append(min(td, key=lambda t: abs(t - t_td)) if td else math.nan)
    out = [math.nan]
    for i in range(1, len(plan.steps)):
        T = landed[i] - landed[i - 1] + after[i] - after[i - 1]
        out.append(1.0 / T if T > 0 else math.nan)
    return out


def _leg_levers(robot, side_frame):
    """Independent coordinates of one leg: hip roll (first roll), ankle roll (last roll), hip
    pitch (first pitch), from the chain's joint axes."""
    coords = leg_coordinates(robot, side_frame)
    rolls = [c for c, a in coords if abs(a[0]) > 0.9]
    pitches = [c for c, a in coords if abs(a[1]) > 0.9]
    if len(rolls) < 2 or not pitches:
        raise SpecError(f"walking needs hip roll, ankle roll and hip pitch joints on the {side_frame} leg of {robot.name}")
    # an ankle pitch (a pitch joint after the hip's, the knee is not one of leg_coordinates' on a
    # parallel leg): its sign turns the toe down for a positive coordinate
    ankle = None
    if len(pitches) >= 2 and pitches[-1] != pitches[0]:
        axis = dict(coords)[pitches[-1]]
        ankle = (pitches[-1], 1.0 if axis[1] > 0 else -1.0)
    return rolls[0], rolls[-1], pitches[0], ankle


def walk(robot, plan, *, ball: BallParams | None = None, ball_pos=None, control_rate: float = 1000.0,
         record_frames: bool = False, after_kick: float = AFTER_KICK_S, stop_speed: float = STOP_SPEED,
         max_ball_time: float = 30.0) -> WalkResult:
    """Simulate ``plan`` (module docstring). With a kick in the plan, ``ball_pos`` is the ball's
    centre (default: far away, no ball in play)."""
    wall0 = time.perf_counter()
    if ball is None:
        ball = BallParams()
    has_ball = ball_pos is not None
    if ball_pos is None:
        ball_pos = np.array([-5.0, 5.0, ball.radius])
    ball_pos = np.asarray(ball_pos, float)
    scene = build_scene(robot, "standing", ball, ball_pos)
    m = scene.model
    dt = float(m.opt.timestep)
    substeps = int(round(1.0 / (control_rate * dt)))
    if substeps < 1 or abs(substeps * dt * control_rate - 1.0) > 1e-9:
        raise SpecError(f"control period 1/{control_rate:g} s is not a whole number of {dt:g} s timesteps")
    tick = substeps * dt
    ctrl = ActuatorController(robot, model=m)
    A = ctrl.A

    # ---- references at the plan's samples, actuator coordinates
    T_ff = _static_torques(robot, plan)
    Q, V = plan.q.copy(), plan.v.copy()
    kick = plan.kick
    window_k = plan.kick_window()
    t_kick0, t_kick1 = window_k if window_k is not None else (math.nan, math.nan)
    kick_cols = [robot.index(j) for j in kick.joint_names] if kick is not None else []
    Qa, Va, Ta = ctrl.to_actuator(Q, V, T_ff)

    levers = [_leg_levers(robot, f) for f in plan.soles]
    sign = robot.kick.hip_forward_sign
    omega = plan.extra["omega"]
    # swing-sole shift -> joint offsets (hip pitch for x, hip roll with ankle roll counter-turned for y),
    # per m, from the stance Jacobian
    pm = robot.pin_model
    data = pin.Data(pm)
    qp0 = robot.stance_configuration()
    place = []
    for f, (hr, ar, hp, _) in zip(plan.soles, levers):
        J = pin.computeFrameJacobian(pm, data, qp0, pm.getFrameId(f), pin.LOCAL_WORLD_ALIGNED)
        Jq = J[:3][:, robot.pin_v_index] @ robot.coupling
        dx = 1.0 / Jq[0, hp]
        dy = 1.0 / Jq[1, hr]
        place.append((dx, dy))

    # ---- state
    d = mujoco.MjData(m)
    d.qpos[scene.joint_qpos] = robot.coupling @ plan.q[0]
    d.qpos[:3] = plan.base[0] + np.array([0.0, 0.0, DROP_M])
    d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
    d.qpos[scene.ball_qpos:scene.ball_qpos + 3] = ball_pos
    d.qpos[scene.ball_qpos + 3:scene.ball_qpos + 7] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(m, d)
    turf = FastTurfResistance(m, ball)
    trunk = scene.trunk_body
    z0 = float(d.xpos[trunk][2])
    floor = m.geom("floor").id
    foot_bodies = [m.site_bodyid[m.site(f).id] for f in plan.soles]
    foot_geom_side = np.full(m.ngeom, -1)
    for side, b in enumerate(foot_bodies):
        foot_geom_side[(m.geom_bodyid == b) & scene.robot_geoms] = side
    sole_sites = [m.site(f).id for f in plan.soles]
    bq, bd, bgeom = scene.ball_qpos, scene.ball_dof, scene.ball_geom
    robot_geoms, foot_geoms = scene.robot_geoms, scene.foot_geoms

    t_robot_end = plan.duration
    if window_k is not None:
        t_robot_end = max(min(plan.duration, t_kick1 + after_kick), t_kick1)
    n_ticks = int(math.ceil(t_robot_end / tick))
    rec_t = np.arange(n_ticks) * tick

    # ---- references at the control rate (actuator coordinates), interpolated once
    M = len(plan.t)
    kick_t = np.asarray(kick.t) - float(kick.t[0]) if kick is not None else None
    def at_ticks(values):
        return np.stack([np.interp(rec_t, plan.t, values[:, c]) for c in range(values.shape[1])], axis=1)

    Qt, Vt, Tt = at_ticks(Qa), at_ticks(Va), at_ticks(Ta)
    if kick is not None:
        rel = rec_t - t_kick0
        inside = (rel >= 0.0) & (rel <= kick.duration)
        tau_ind = np.zeros((int(inside.sum()), robot.nq))
        for j, c in enumerate(kick_cols):
            tau_ind[:, c] = np.interp(rel[inside], kick_t, kick.tau[:, j])
        kick_act = np.any(A[:, kick_cols] != 0, axis=1)
        # the kicking leg's feedforward is the trajectory's torque during the kick
        Tt[np.ix_(inside, kick_act)] = (tau_ind @ np.linalg.pinv(A.T).T)[:, kick_act]
    share_t = np.interp(rec_t, plan.t, plan.support_share)
    com_t = np.stack([np.interp(rec_t, plan.t, plan.com[:, i, a]) for i in (0, 1) for a in (0, 1)], axis=1)
    feet_t = np.stack([np.interp(rec_t, plan.t, plan.feet[:, f, a]) for f in (0, 1) for a in (0, 1)], axis=1)
    cont_t = plan.contact[np.clip(np.searchsorted(plan.t, rec_t, side="right") - 1, 0, M - 1)]
    cont_t &= plan.contact[np.clip(np.searchsorted(plan.t, rec_t, side="left"), 0, M - 1)]

    rec_tilt = np.zeros(n_ticks)
    rec_com = np.zeros((n_ticks, 2))
    rec_cop = np.full((n_ticks, 2), np.nan)
    rec_foot = np.zeros((n_ticks, 3))
    rec_ball = np.full((n_ticks, 3), np.nan)
    ball_after = []  # the ball's centre per control tick while it rolls alone
    rec_req = np.zeros((n_ticks, ctrl.n))
    rec_dq = np.zeros((n_ticks, ctrl.n))
    frames, frame_t = [], []
    frame_every = max(1, int(round(FRAME_PERIOD_S / tick)))
    q_ref = np.zeros(ctrl.n)
    dqi = np.zeros(robot.nq)
    fell, fall_time, max_tilt = False, math.nan, 0.0
    on_floor = [True, True]
    last_change = [0.0, 0.0]
    touchdowns, liftoffs = [], []
    impact_time = impact_speed = math.nan
    in_contact, launched, episodes, launch = False, False, 0, None
    ball_rest = ball_time = ball_t0 = None
    ball_warnings = {}
    vel6 = np.zeros(6)
    csite = scene.contact_site
    s_sole0, s_sole1 = sole_sites
    levers0, levers1 = levers
    qpos, qvel = d.qpos, d.qvel
    ball_live = has_ball
    load_min = LOAD_FRACTION * robot.total_mass() * 9.81

    for k in range(n_ticks):
        t_now = k * tick
        # ---- balance feedback: capture-point error relative to the feet on the floor (where the
        # robot really stands: a robot that slipped or lags the plan is not pulled back onto the
        # plan's world positions)
        c = d.subtree_com[trunk]
        share = share_t[k]
        ct = com_t[k]
        ft = feet_t[k]
        ex = (c[0] + qvel[0] / omega) - (ct[0] + ct[2] / omega)
        ey = (c[1] + qvel[1] / omega) - (ct[1] + ct[3] / omega)
        if share < 1.0:
            sp = d.site_xpos[s_sole0]
            ex -= (1.0 - share) * (sp[0] - ft[0])
            ey -= (1.0 - share) * (sp[1] - ft[1])
        if share > 0.0:
            sp = d.site_xpos[s_sole1]
            ex -= share * (sp[0] - ft[2])
            ey -= share * (sp[1] - ft[3])
        R = d.xmat[trunk]
        roll = math.atan2(R[7], R[8])
        pitch = math.asin(max(-1.0, min(1.0, -R[6])))
        dqi[:] = 0.0
        for side, (hr, ar, hp, ankle), wgt in ((0, levers0, 1.0 - share), (1, levers1, share)):
            if cont_t[k, side]:
                if ankle is None:  # a parallel leg (OP2X): the foot stays parallel to the trunk
                    dqi[hp] += wgt * sign * (K_X * ex + K_ATT * pitch + D_ATT * qvel[4])
                else:  # an ankle pitch: the ankle strategy moves the centre of pressure
                    dqi[ankle[0]] += wgt * ankle[1] * K_X_ANKLE * ex
                    dqi[hp] += wgt * sign * (K_ATT * pitch + D_ATT * qvel[4])
                dqi[ar] += wgt * (-K_Y * ey + K_ATT * roll + D_ATT * qvel[3])
            else:
                dx, dy = place[side]
                dqi[hp] += K_STEP * ex * dx
                dqi[hr] += K_STEP * ey * dy
                dqi[ar] -= K_STEP * ey * dy
        np.add(Qt[k], A @ dqi, out=q_ref)
        ctrl.compute(qpos, qvel, q_ref, Vt[k], Tt[k])
        ctrl.write(d)
        rec_req[k] = ctrl.requested
        rec_dq[k] = ctrl.dq
        # ---- physics
        for _ in range(substeps):
            if ball_live:
                turf.apply(d)
            mujoco.mj_step(m, d)
            if not ball_live:
                continue
            touching = False
            if d.ncon:
                g = d.contact.geom
                g1, g2 = g[:, 0], g[:, 1]
                with_ball = np.concatenate((g2[g1 == bgeom], g1[g2 == bgeom]))
                touching = bool(with_ball.size and robot_geoms[with_ball].any())
            if touching:
                if not in_contact:
                    episodes += 1
                if math.isnan(impact_time) and foot_geoms[with_ball].any():
                    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, csite, vel6, 0)
                    impact_time = d.time - t_kick0
                    impact_speed = float(vel6[3])
                in_contact = True
            elif in_contact:
                in_contact = False
                launched = True
                launch = np.array(qvel[bd:bd + 3])
        # ---- measurements
        up = float(d.xmat[trunk][8])
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, up))))
        rec_tilt[k] = tilt
        if tilt > max_tilt:
            max_tilt = tilt
        rec_com[k] = c[:2]
        rec_foot[k] = d.site_xpos[s_sole0]
        if ball_live:
            rec_ball[k] = qpos[bq:bq + 3]
        # feet on the floor: normal force above LOAD_FRACTION of the weight (a grazing contact
        # of a foot in the air is not a support)
        now_floor = [False, False]
        if d.ncon:
            g = d.contact.geom
            g1, g2 = g[:, 0], g[:, 1]
            other = np.where(g1 == floor, g2, np.where(g2 == floor, g1, -1))
            sides = np.where(other >= 0, foot_geom_side[other], -1)
            load = [0.0, 0.0]
            px = py = 0.0
            for ci in np.flatnonzero(sides >= 0):
                mujoco.mj_contactForce(m, d, int(ci), vel6)
                fz = abs(vel6[0])
                pos = d.contact.pos[ci]
                load[sides[ci]] += fz
                px += fz * pos[0]
                py += fz * pos[1]
            fz_sum = load[0] + load[1]
            if fz_sum > 1.0:
                rec_cop[k] = (px / fz_sum, py / fz_sum)
            now_floor = [load[0] > load_min, load[1] > load_min]
        for side in (0, 1):
            if now_floor[side] != on_floor[side]:
                if now_floor[side] and t_now - last_change[side] >= MIN_FLIGHT_S:
                    touchdowns.append((t_now, side))
                elif not now_floor[side]:
                    liftoffs.append((t_now, side))
                last_change[side] = t_now
                on_floor[side] = now_floor[side]
        if record_frames and k % frame_every == 0:
            frames.append(np.array(qpos))
            frame_t.append(t_now)
        if d.xpos[trunk][2] < FALL_HEIGHT_FRACTION * z0 or tilt > FALL_TILT_DEG:
            fell, fall_time = True, t_now
            n_ticks = k + 1
            break
        if has_ball and launched and not in_contact and ball_live and t_now > t_kick1:
            # the ball is clear of the robot (as in replay): from here on only the floor touches it
            bpos = qpos[bq:bq + 3]
            rel = d.geom_xpos[robot_geoms] - bpos
            dist = np.sqrt(np.einsum("ij,ij->i", rel, rel)) - m.geom_rbound[robot_geoms] - ball.radius
            if dist.min() > BALL_CLEARANCE_M and float(np.dot(-rel.mean(axis=0), qvel[bd:bd + 3])) > 0.0:
                ball_t0 = t_now
                ball_rest, ball_time, _, _, wb = roll_ball_alone(
                    scene, ball, d, stop_speed=stop_speed, max_time=max_ball_time, control_rate=control_rate,
                    start=ball_pos, on_tick=lambda b: ball_after.append(np.array(b)))
                ball_warnings = {f"ball_scene.{kk}": v for kk, v in wb.items()}
                # park the ball out of the robot's way; it has been rolled out on its own
                qpos[bq:bq + 3] = (-5.0, 5.0, ball.radius)
                qvel[bd:bd + 6] = 0.0
                ball_live = False
    robot_time = d.time
    warnings = {f"robot_scene.{kk}": v for kk, v in warning_counts(d).items()}

    # ---- the ball
    distance = math.nan
    sim_time = float(d.time)
    if has_ball:
        if ball_rest is None and launched and not in_contact:  # robot time up before the ball was clear
            ball_rest, ball_time, _, _, wb = roll_ball_alone(scene, ball, d, stop_speed=stop_speed,
                                                             max_time=max_ball_time, control_rate=control_rate,
                                                             start=ball_pos)
            ball_warnings = {f"ball_scene.{kk}": v for kk, v in wb.items()}
        rest = ball_rest if ball_rest is not None else np.array(qpos[bq:bq + 3])
        distance = min(FIELD_LENGTH_M, float(math.hypot(rest[0] - ball_pos[0], rest[1] - ball_pos[1])))
        warnings.update(ball_warnings)
        if ball_time is not None:
            sim_time += ball_time - float(d.time) if ball_time > d.time else 0.0
    if launch is None:
        launch_speed = elevation = direction = math.nan
    else:
        launch_speed = float(np.linalg.norm(launch))
        direction = math.degrees(math.atan2(launch[1], launch[0]))
        elevation = math.degrees(math.atan2(launch[2], math.hypot(launch[0], launch[1])))
    if window_k is not None:
        window = (rec_t[:n_ticks] >= t_kick0) & (rec_t[:n_ticks] <= t_kick1)
    else:
        window = np.ones(n_ticks, bool)
    usage = ctrl.usage(rec_req[:n_ticks][window], rec_dq[:n_ticks][window])
    max_usage = float(usage.max()) if usage.size else 0.0
    freqs = measured_step_frequencies(plan, touchdowns)
    kick_f = freqs[plan.kick_step] if window_k is not None else math.nan
    return WalkResult(
        robot=robot.name, kick_source=kick.source if kick is not None else "waveform" if plan.waveform else None, fell=fell, fall_time=fall_time,
        max_trunk_tilt_deg=max_tilt, simulated_time=sim_time, robot_time=float(robot_time),
        planned_step_frequencies=plan.step_frequencies(), touchdowns=touchdowns,
        measured_step_frequencies=freqs, kick_step_frequency_measured=kick_f, liftoffs=liftoffs, ball_contacts=episodes,
        impact_time=float(impact_time), impact_foot_speed=float(impact_speed), ball_launch_speed=launch_speed,
        ball_launch_elevation_deg=elevation, ball_launch_direction_deg=direction,
        kick_distance_m=distance if has_ball else math.nan, ball_start=ball_pos,
        max_torque_over_envelope=max_usage, warnings=warnings, wall_time=time.perf_counter() - wall0,
        t=rec_t[:n_ticks], trunk_tilt_deg=rec_tilt[:n_ticks], com=rec_com[:n_ticks], cop=rec_cop[:n_ticks],
        kick_foot=rec_foot[:n_ticks], frames=np.array(frames), frame_times=np.array(frame_t),
        ball_path=rec_ball[:n_ticks], ball_path_after=np.array(ball_after).reshape(-1, 3),
        ball_alone_from=math.nan if ball_t0 is None else float(ball_t0), kick_start=float(t_kick0),
        ball_params=ball, timestep=dt, trajectory_impact_time=float(kick.impact_time) if kick is not None else math.nan)
