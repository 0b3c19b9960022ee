"""Balance controller of the ``standing`` replay: stand on the support leg while the other kicks.

What it does, in order (times in simulated seconds; the kick trajectory starts at ``lead_time``):

1. settle (``SETTLE_S``): the robot, dropped ``DROP_M`` onto the floor in its stance, holds the
   stance in double support.
2. shift (``SHIFT_S``): the centre of mass moves sideways over the support sole with a
   minimum-jerk profile. Both legs lean by the same angle φ at their hip roll joints, and their
   ankle roll joints turn by −φ, so the trunk stays upright and both feet stay flat where they
   were (a parallelogram in the frontal plane). φ is solved (bisection, Pinocchio, stance pose with
   the kicking foot lifted) so that the CoM lies above the support sole frame.
3. lift (``LIFT_S``): the kicking foot rises by ``LIFT_M`` (hip pitch and knee offsets from the
   sole Jacobian at the stance). The lift and the lean stay on the kicking leg during the whole
   kick, added to the trajectory's joint angles (the trajectory leaves hip and ankle roll at the
   stance value, and its swing passes the sole through floor height at θ = 0: the lift is the
   clearance the fixed trunk does not need).
4. kick: the kicking leg follows the trajectory (+ the offsets); the support leg holds the leaned
   stance with feedback on the trunk's attitude (below).
5. after the trajectory: the kicking foot is put down again over ``LIFT_S`` and the pose held.

Feedforward. The legs get the quasi-static torques of the reference pose: gravity minus the
contact wrench at the feet, ``τ = g(q) − Jᵀ F``. F is the wrench at one foot's sole frame that
balances gravity alone (6 base equations, 6 unknowns); the support foot's share rises from 1/2
in double support to 1 by the end of the shift (a convex combination of the two one-foot
solutions still balances gravity). On the kicking leg the trajectory's own torque replaces it
once the trajectory starts. Arms and head: gravity compensation as in fixed-trunk mode.

Feedback, at the control rate, on the support leg's joint references (from the settle phase on;
the CoM terms fade in over the shift):

- lateral: the support ankle roll reference moves by ``−K_COM·e_y + K_ROLL·r + D_ROLL·ṙ``, with
  e_y the capture point of the CoM (MuJoCo's subtree CoM of the trunk, plus the trunk's lateral
  velocity over ω = √(g/z_CoM)) to the left of the support sole frame, and r the trunk roll (the
  IMU's, from the trunk orientation; ṙ its rate). An ankle strategy: the servo's extra torque
  moves the centre of pressure under the foot towards the side the CoM is going.
- sagittal: the support hip pitch reference moves by ``s·(K_COM·e_x + K_PITCH·p + D_PITCH·ṗ)``
  (s = the hip's forward sign, e_x the capture point ahead of the sole, p the trunk pitch): the
  support foot swings forward under a robot that tips forward. On the OP2X the foot stays
  parallel to the trunk (parallel leg), so the hip pitch is the only sagittal lever.

Why the CoM term carries the load: with the team's gains the support ankle roll servo
(170 N m/rad) is barely stiffer than the robot's gravitational toppling stiffness m g z_CoM
(~120 N m/rad), so on one foot the leaned stance sags outwards and the CoM walks off the foot
(measured: the robot fell during the lift with attitude feedback alone, at K_ROLL of 1 to 3).
Feeding back the capture point makes the ankle servo act on where the CoM goes. The attitude
terms are kept small: with them at 0 the largest trunk tilt of the default kick is 3.5 deg, with
0.3 it is 3.6 deg, with 1.0 4.4 deg (the robot stands in all three).

Gains are joint reference change in rad per m of capture point (K_COM), per rad and per rad/s of
attitude; chosen by hand on the default kick (module constants). The actuator PD gains are the
robot description's, unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kickverify.errors import SpecError
from kickverify.task.stance import LIFT_M, single_support_pose  # noqa: F401 (LIFT_M: part of this module's API)

SETTLE_S = 0.3
SHIFT_S = 0.8
LIFT_S = 0.3
DROP_M = 0.001
K_COM = 3.0
K_ROLL = 0.3
D_ROLL = 0.03
K_PITCH = 0.3
D_PITCH = 0.03
FF_SAMPLE_S = 0.02


def min_jerk(s):
    """Minimum-jerk 0 → 1 profile and its derivative for s in [0, 1] (clipped outside)."""
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


@dataclass
class BalancePlan:
    robot: object
    cols: list
    lead_time: float
    t_end: float                 #: s, simulated time at the trajectory's end
    phi: float                   #: rad, lean of both legs
    lift: np.ndarray             #: (nq,) joint offset lifting the kicking foot by LIFT_M
    lean: np.ndarray             #: (nq,) joint offset per rad of lean
    support_hip_roll: int
    support_ankle_roll: int
    support_hip_pitch: int
    ff_support: object = None    #: callable(q) -> joint torques, support foot carries all
    ff_kick: object = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def make(cls, robot, trajectory, cols):
        try:
            pose = single_support_pose(robot)  # the lean and lift (task.stance)
        except SpecError as exc:
            raise SpecError(f"standing mode: {exc}") from None
        lead = SETTLE_S + SHIFT_S + LIFT_S
        t_end = lead + float(trajectory.t[-1] - trajectory.t[0])
        return cls(robot=robot, cols=list(cols), lead_time=lead, t_end=t_end, phi=pose.phi, lift=pose.lift,
                   lean=pose.lean, support_hip_roll=pose.support_hip_roll,
                   support_ankle_roll=pose.support_ankle_roll, support_hip_pitch=pose.support_hip_pitch)

    # ------------------------------------------------------------------ reference
    def profiles(self, t):
        """Lean (rad), lift fraction, support share, and their rates at simulated times t."""
        shift, dshift = min_jerk((t - SETTLE_S) / SHIFT_S)
        up, dup = min_jerk((t - SETTLE_S - SHIFT_S) / LIFT_S)
        down, ddown = min_jerk((t - self.t_end) / LIFT_S)
        lift = up - down
        dlift = dup / LIFT_S - ddown / LIFT_S
        share = 0.5 + 0.5 * shift
        return self.phi * shift, self.phi * dshift / SHIFT_S, lift, dlift, share

    def add_to_reference(self, t_sim, Q, V, T):
        """Add lean and lift to the reference Q, V and set the legs' quasi-static feedforward
        (the kicking leg's only before and after the trajectory)."""
        robot = self.robot
        lean_a, dlean, lift, dlift, share = self.profiles(t_sim)
        Q += lean_a[:, None] * self.lean + lift[:, None] * self.lift
        V += dlean[:, None] * self.lean + dlift[:, None] * self.lift
        # quasi-static torques sampled every FF_SAMPLE_S
        step = max(1, int(round(FF_SAMPLE_S / (t_sim[1] - t_sim[0])))) if len(t_sim) > 1 else 1
        samples = list(range(0, len(t_sim), step))
        if samples[-1] != len(t_sim) - 1:
            samples.append(len(t_sim) - 1)
        ts = t_sim[samples]
        ff = np.zeros((len(samples), robot.nq))
        for n, i in enumerate(samples):
            ff[n] = self.static_torque(Q[i], share[i])
        ffi = np.empty((len(t_sim), robot.nq))
        for c in range(robot.nq):
            ffi[:, c] = np.interp(t_sim, ts, ff[:, c])
        t_rel = t_sim - self.lead_time
        in_traj = (t_rel >= 0.0) & (t_sim <= self.t_end)
        keep = np.zeros_like(T, bool)
        keep[np.ix_(in_traj, self.cols)] = True
        T[:] = np.where(keep, T, ffi)

    def static_torque(self, q, share):
        """τ = g − Jᵀ F: gravity held by the feet, the support foot taking ``share``."""
        robot = self.robot
        import pinocchio as pin

        pm = robot.pin_model
        qp = robot.pin_configuration(q, robot.stance_base_position())
        data = getattr(self, "_pin_data", None)
        if data is None:
            data = self._pin_data = pm.createData()
        g = pin.computeGeneralizedGravity(pm, data, qp).copy()
        tau = g.copy()
        pin.computeJointJacobians(pm, data, qp)
        pin.framesForwardKinematics(pm, data, qp)
        for frame, w in ((robot.kick.support, share), (robot.kick.sole, 1.0 - share)):
            if w <= 0:
                continue
            J = pin.getFrameJacobian(pm, data, pm.getFrameId(frame), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            F = np.linalg.solve(J[:, :6].T, g[:6])
            tau -= w * (J.T @ F)
        return robot.coupling.T @ tau[robot.pin_v_index]

    # ------------------------------------------------------------------ feedback
    def feedback(self, robot, scene, ctrl):
        """The per-tick attitude feedback: a callable(data, j, Qa, Va, Ta) -> (q, dq, tau) refs
        in actuator coordinates (work arrays, valid until the next call)."""
        A = ctrl.A
        a_roll = np.ascontiguousarray(A[:, self.support_ankle_roll])
        a_pitch = np.ascontiguousarray(A[:, self.support_hip_pitch] * robot.kick.hip_forward_sign)
        trunk = scene.trunk_body
        root = trunk
        ssite = scene.support_site
        q_out = np.zeros(ctrl.n)
        tmp = np.zeros(ctrl.n)
        omega = math.sqrt(9.81 / max(0.2, float(robot.centre_of_mass(robot.stance_configuration())[2])))
        active_from = SETTLE_S

        def fb(d, j, Qa, Va, Ta):
            if d.time < active_from:
                return Qa[j], Va[j], Ta[j]
            R = d.xmat[trunk]
            roll = math.atan2(R[7], R[8])
            pitch = math.asin(max(-1.0, min(1.0, -R[6])))
            w = d.qvel
            c = d.subtree_com[root]
            s = d.site_xpos[ssite]
            # capture point of the CoM relative to the support sole (trunk velocity as CoM rate)
            ey = c[1] - s[1] + w[1] / omega
            ex = c[0] - s[0] + w[0] / omega
            share = min(1.0, max(0.0, (d.time - SETTLE_S) / SHIFT_S))
            du = share * (-K_COM * ey) + K_ROLL * roll + D_ROLL * w[3]
            dp = share * (K_COM * ex) + K_PITCH * pitch + D_PITCH * w[4]
            np.multiply(a_roll, du, out=q_out)
            np.multiply(a_pitch, dp, out=tmp)
            np.add(q_out, tmp, out=q_out)
            np.add(q_out, Qa[j], out=q_out)
            return q_out, Va[j], Ta[j]

        return fb
