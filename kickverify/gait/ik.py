"""Whole-leg inverse kinematics: sole poses relative to the trunk -> independent joint angles.

Each leg is the chain of independent coordinates from the trunk to its sole frame
(:func:`kickverify.task.stance.leg_columns`); the parallelogram couplings are inside the
Jacobian (``J_ind = J_tree · coupling``), so on the OP2X the foot's pitch cannot be commanded (it
stays parallel to the trunk) and on a robot with an ankle pitch it can. The solver is damped
Gauss-Newton on the 6-D error of the sole frame (position, and orientation weighted by
``ORIENTATION_WEIGHT`` m/rad), Pinocchio's kinematics, warm-started from the previous solution:
from a nearby pose it converges in 2–3 iterations. A target the leg cannot reach raises
:class:`~kickverify.errors.SpecError` naming the leg and the miss.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kickverify.errors import SpecError
from kickverify.task.stance import leg_columns

ORIENTATION_WEIGHT = 0.1
"""m per rad: weight of the orientation error against the position error."""
TOLERANCE_M = 1e-6
MAX_ITER = 30
DAMPING = 1e-6


class LegIK:
    """IK of both legs of ``robot`` with the base at a given position, upright (yaw 0)."""

    def __init__(self, robot, soles):
        self.robot = robot
        self.pm = robot.pin_model
        self.data = self.pm.createData()
        self.soles = tuple(soles)
        self.frame_ids = [self.pm.getFrameId(s) for s in self.soles]
        self.cols = []
        for s in self.soles:
            cols = leg_columns(robot, s)
            if not cols:
                raise SpecError(f"no leg joints lead to {s!r} on {robot.name}")
            self.cols.append(np.array(cols, int))
        self.lower, self.upper = robot.lower, robot.upper
        self._P = robot.coupling  # tree <- independent
        self.last_miss = 0.0

    def sole_poses(self, q, base_pos):
        """World placements (pin.SE3) of the soles for independent coordinates ``q``."""
        qp = self.robot.pin_configuration(q, base_pos)
        pin.framesForwardKinematics(self.pm, self.data, qp)
        return [self.data.oMf[f].copy() for f in self.frame_ids]

    def solve(self, q0, base_pos, targets, max_miss: float = 1e-4) -> np.ndarray:
        """Independent coordinates with each sole at its target (list of pin.SE3 in the world,
        one per sole); the other coordinates are taken from ``q0``. A target the leg misses by more
        than ``max_miss`` m raises SpecError; smaller misses (a target at the edge of the reach or
        the joint limits) leave the closest pose, and ``self.last_miss`` says by how much."""
        robot, pm, data = self.robot, self.pm, self.data
        q = np.array(q0, float)
        w = np.array([1, 1, 1, ORIENTATION_WEIGHT, ORIENTATION_WEIGHT, ORIENTATION_WEIGHT])
        for leg, (fid, cols, target) in enumerate(zip(self.frame_ids, self.cols, targets)):
            for it in range(MAX_ITER):
                qp = robot.pin_configuration(q, base_pos)
                pin.framesForwardKinematics(pm, data, qp)
                M = data.oMf[fid]
                err = np.concatenate((target.translation - M.translation,
                                      pin.log3(target.rotation @ M.rotation.T)))
                if np.linalg.norm(err[:3]) < TOLERANCE_M and np.linalg.norm(err[3:]) < 1e-5:
                    break
                J = pin.computeFrameJacobian(pm, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)
                Jq = (J[:, robot.pin_v_index] @ self._P)[:, cols]
                Jw = Jq * w[:, None]
                dq = Jw.T @ np.linalg.solve(Jw @ Jw.T + DAMPING * np.eye(6), err * w)
                q[cols] = np.clip(q[cols] + dq, self.lower[cols], self.upper[cols])
            miss = float(np.linalg.norm(err[:3]))
            self.last_miss = max(self.last_miss, miss) if leg else miss
            if miss > max_miss:
                raise SpecError(f"the {self.soles[leg]} target is out of the leg's reach by {miss * 1000:.1f} mm "
                                f"(trunk at {np.round(base_pos, 3).tolist()} m)")
        return q
