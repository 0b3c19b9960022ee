"""Impact figures of a KickTrajectory: where and how fast the toe meets the ball, the leg's
effective mass there, and the ball's exit speed.

Impact mechanics (FACTS.md): along the contact normal n (ball centre minus contact point), a foot
moving at v_n with effective mass M_eff = 1 / (nᵀ J M⁻¹ Jᵀ n) (J the contact point's linear
Jacobian, M the leg's joint-space inertia with the trunk fixed, reflected rotor inertia included)
sends a ball of mass m_b off along n at v_b = v_n (1 + e) M_eff / (M_eff + m_b). The figure
reported as the exit speed is that velocity's component along the kick direction d, v_b (n·d): a
kick is measured by how fast the ball goes where it is kicked, not by how hard it is scooped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kickverify.task.ball import launch_distance
from kickverify.task.scenario import Scenario


@dataclass
class ImpactFigures:
    time: float
    contact_point: np.ndarray
    normal: np.ndarray
    foot_velocity: np.ndarray     #: contact point velocity, m/s (world)
    foot_speed_kick: float        #: along the kick direction (x), m/s
    normal_speed: float           #: along the contact normal, m/s
    effective_mass: float         #: kg
    ball_exit_speed: float        #: m/s, along the kick direction: v_b (n·d)
    ball_exit_speed_normal: float  #: m/s, along the contact normal: v_b
    gap: float                    #: distance of the contact point from the ball surface, m
    distance: float = float("nan")  #: m, along the kick direction: closed form from the launch (task.ball)

    @property
    def launch_velocity(self) -> np.ndarray:
        """m/s, the ball's velocity as it leaves the foot (impact model): v_b n."""
        return self.ball_exit_speed_normal * self.normal


def ball_centre(robot, spec) -> np.ndarray:
    """Ball centre in the fixed-trunk leg frame (:class:`kickverify.task.Scenario`)."""
    return Scenario.of(robot, spec).ball_centre


def skew(r) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def state_at(trajectory, t):
    """(q, v) at time t, linear interpolation of the samples."""
    q = np.array([np.interp(t, trajectory.t, trajectory.q[:, j]) for j in range(trajectory.q.shape[1])])
    v = np.array([np.interp(t, trajectory.t, trajectory.v[:, j]) for j in range(trajectory.v.shape[1])])
    return q, v


def impact_figures(robot, trajectory, spec, q=None, v=None, scenario=None) -> ImpactFigures:
    """The impact at the trajectory's impact time (or at (q, v)): the edge point that meets the
    ball (the scenario's contact geometry), its velocity, the leg's effective mass along the real
    normal on the sphere, and the ball's exit speed."""
    import pinocchio as pin

    scenario = scenario or Scenario.of(robot, spec)
    leg = robot.leg_model()
    model, data = leg.pin_model, leg.pin_model.createData()
    if q is None:
        q, v = state_at(trajectory, trajectory.impact_time)
    C = leg.coupling
    qt = C @ q
    pin.framesForwardKinematics(model, data, qt)
    toe = data.oMf[leg.contact_id]
    p = scenario.contact_point(toe.translation, toe.rotation[:, 1])
    r = p - toe.translation
    J6 = pin.computeFrameJacobian(model, data, qt, leg.contact_id, pin.LOCAL_WORLD_ALIGNED) @ C
    J = J6[:3] - skew(r) @ J6[3:]
    M = leg.mass_matrix(q)
    c = scenario.ball_centre
    rel = c - p
    dist = float(np.linalg.norm(rel))
    n = rel / dist
    vc = J @ v
    vn = float(n @ vc)
    m_eff = 1.0 / float(n @ J @ np.linalg.solve(M, J.T @ n))
    vb_normal = max(vn, 0.0) * (1 + spec.restitution) * m_eff / (m_eff + spec.ball_mass)
    vb = vb_normal * float(n @ scenario.direction)
    distance = launch_distance_along(vb_normal * n, scenario)
    return ImpactFigures(time=float(trajectory.impact_time), contact_point=p, normal=n, foot_velocity=vc,
                         foot_speed_kick=float(vc @ scenario.direction), normal_speed=vn, effective_mass=m_eff,
                         ball_exit_speed=vb, ball_exit_speed_normal=vb_normal, gap=dist - spec.ball_radius,
                         distance=distance)


def launch_distance_along(launch, scenario) -> float:
    """m; the closed-form travel of a ball launched at ``launch`` (3-D, m/s), along the kick
    direction (the same expression the OCP's distance objective maximises)."""
    v_h = float(np.hypot(launch[0], launch[1]))
    if v_h <= 0.0:
        return 0.0
    along = float(np.dot(launch, scenario.direction)) / v_h
    return float(launch_distance(v_h, float(launch[2]), scenario.ball)) * along
