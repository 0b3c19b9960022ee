"""The kick OCP: the kicking leg's full rigid-body dynamics under actuator limits (CasADi + IPOPT).

Recipe, top to bottom (Crocoddyl's order): state, actuation, dynamics, transcription, costs and
constraints, solver, checks.

- **State**: the kicking leg's independent coordinates q (and v, a) with the trunk and support leg
  fixed, the analytic kick's own assumption (``RobotModel.leg_model``).
- **Actuation**: one decision variable per actuator group, scaled by its stall torque
  (u = τ_act/τ_s); joint torques τ = Aᵀ τ_act by virtual work.
- **Dynamics**: implicit, by inverse dynamics from the Pinocchio→CasADi bridge:
  Cᵀ rnea(C q, C v, C a) = Aᵀ τ_act at every knot (C: couplings of the parallel leg).
- **Transcription**: direct collocation, trapezoidal, in three phases: start → impact (N₁
  intervals of T₁/N₁, T₁ free), the foot–ball contact (CONTACT_KNOTS intervals over the ball
  model's 10 ms contact time) and the return to rest (N₂ intervals of T₂/N₂, T₂ free), with
  q_{k+1} = q_k + h (v_k + v_{k+1})/2 and v_{k+1} = v_k + h (a_k + a_{k+1})/2. Why collocation
  with implicit dynamics: every constraint involves only neighbouring knots (a banded, very sparse
  Jacobian), RNEA is the cheapest exact dynamics (O(n), no matrix inverse in the graph), the
  torque–speed envelope is *linear* in (τ_act, v), and IPOPT gets exact second derivatives from
  CasADi. Multiple shooting would need an integrator (and its sensitivities) inside every
  interval for a gain that five joints do not need.
- **Constraints**: each actuator's torque–speed envelope at every knot (τ ≤ τ_s (1 − ω/ω₀),
  τ ≥ −τ_s (1 + ω/ω₀), |τ| ≤ τ_s; with a margin so that the 1 kHz resampling stays inside), joint
  position and velocity limits, rest at the stance at start and end, at the impact knot the toe's
  contact point on the ball's surface in the sagittal plane, moving into the ball; no braking
  along the kick during the contact; a follow-through of L θ_ext after it (the continue phase);
  the contact frame above the floor and the sole FOOT_CLEARANCE above it away from the rest
  poses; sagittal kicks (default) hold the out-of-plane joints at the stance. The durations carry
  a small price (TIME_PRICE) so that they do not drift where the objective is flat.
- **Objectives**: ``foot-speed`` (max contact-point velocity along the kick direction at impact:
  the paper's goal), ``ball-speed`` (max ball exit speed from the leg's effective mass at the
  contact point along the contact normal and the restitution: the ball leaves along n at
  v_n (1 + e) M_eff / (M_eff + m_b), M_eff = 1 / (nᵀ J M⁻¹ Jᵀ n); the objective is that velocity's
  component along the kick direction, n·d times it), ``min-time`` (shortest time to impact reaching the
  required foot speed). A small regulariser on the actuator rates keeps the solution smooth.
- **Checks after the solve**: the dynamics residual recomputed with numeric Pinocchio at every
  knot (not the CasADi functions), and a forward simulation of every interval with numeric ABA and
  the collocated (linear) torque (RK4) against the next knot.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from kickverify.errors import InfeasibleKickError, SpecError
from kickverify.task.actuator import ENVELOPE_TOL, ActuatorModel, envelope_excess
from kickverify.task.ball import launch_distance
from kickverify.task.scenario import Scenario

OBJECTIVES = ("foot-speed", "ball-speed", "distance", "min-time")
ENVELOPE_MARGIN = 1.0       #: the whole envelope (task.actuator): the optimum is an upper bound
VELOCITY_BOX = 3.0          #: |v| ≤ 3 × the joint's velocity figure: a numerical box, never active
RANGE_MARGIN = 0.01         #: rad kept clear of each joint limit
TIME_PRICE = 0.05           #: (m/s)/s: a kick must gain 5 cm/s of foot speed per second it takes longer
FOOT_CLEARANCE = 0.0        #: m, sole above the floor during the kick (0: not through it, as in the replay)
CONTACT_KNOTS = 4           #: intervals over the foot-ball contact after the impact
RAMP_TIME = 0.1             #: s over which the clearance ramps up (quadratically) from the rest poses
SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
REFINE_TOL = 0.01           #: relative interval defect above which the knots are doubled
MAX_KNOTS = 400             #: most collocation intervals (memory: ~1 GB at 400)
DISTANCE_SCALE = 2.0        #: m; the distance objective in units of a typical kick's (IPOPT scaling)


@dataclass
class SolverStats:
    status: str
    success: bool
    iterations: int
    solve_time_s: float
    build_time_s: float
    constraint_violation: float
    objective: float
    max_dynamics_defect: float        #: N m, numeric RNEA residual at the knots
    max_integration_defect: float     #: rad, rad/s: forward simulation of each interval vs the next knot
    relative_integration_defect: float  #: the same over the largest |q - q_stance| and |v| of the kick
    knots: int
    refinements: int = 0              #: times the knots were doubled (relative defect above REFINE_TOL)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class OcpSolution:
    objective: str
    trajectory: object            #: KickTrajectory (1 kHz)
    stats: SolverStats
    t_impact: float
    t_kick: float
    impact_foot_speed: float      #: m/s along the kick direction
    ball_exit_speed: float        #: m/s
    effective_mass: float         #: kg, leg at the contact along the contact normal
    distance: float = float("nan")  #: m, the closed form of the ball's travel from its launch (task.ball)
    launch_velocity: np.ndarray = None  #: (3,) m/s, the ball's launch velocity (impact model)
    edge_offset: float = 0.0      #: m, where on the striking edge the ball is met
    starts: list = field(default_factory=list)  #: multi-start record: (start, status, objective figure)
    knots: dict = field(default_factory=dict)  #: the collocation solution (t, q, v, a, tau_act)


class KickOCP:
    """The kick trajectory optimisation for one robot, spec and objective."""

    def __init__(self, robot, spec, objective="foot-speed", knots=100, impact_fraction=0.5,
                 t_bounds=(0.05, 1.0), sagittal=None, ipopt_options=None):
        import casadi as ca

        from kickverify.ocp.bridge import CasadiDynamics

        if objective not in OBJECTIVES:
            raise SpecError(f"objective {objective!r} is not one of {', '.join(OBJECTIVES)}")
        if not isinstance(knots, int) or not 10 <= knots <= MAX_KNOTS:
            raise SpecError(f"knots = {knots!r}: give an integer from 10 to {MAX_KNOTS}")
        if objective == "min-time" and spec.target_speed is None:
            raise SpecError("objective min-time needs the required impact foot speed: set target_speed in the spec")
        self.ca = ca
        self.robot, self.spec, self.objective = robot, spec, objective
        self.leg = leg = robot.leg_model()
        self.dyn = CasadiDynamics(leg.pin_model)
        self.scenario = Scenario.of(robot, spec)
        self.Nc = CONTACT_KNOTS
        self.t_contact = self.scenario.ball.contact_duration  # the ball model's contact time (10 ms)
        self.N1 = max(4, int(round(knots * impact_fraction)))
        self.N2 = max(4, knots - self.N1 - self.Nc)
        self.N = self.N1 + self.Nc + self.N2
        self.t_bounds = t_bounds
        self.ipopt_options = ipopt_options or {}
        # sagittal (default when the striking edge reaches the ball): the out-of-plane joints hold
        # the stance; a ball beyond the edge's end needs them
        if sagittal is None:
            sagittal = not self.scenario.needs_out_of_plane()
        self.sagittal = sagittal
        self.frozen = self._out_of_plane_joints() if sagittal else []
        self._geometry()

    def _out_of_plane_joints(self) -> list[int]:
        """Leg coordinates that do not rotate about the lateral (y) axis in the stance: held at
        the stance for a sagittal kick, the analytic kick's own plane of motion."""
        import pinocchio as pin

        leg = self.leg
        model, data = leg.pin_model, leg.pin_model.createData()
        qt = leg.tree_q(leg.q_stance)
        pin.computeJointJacobians(model, data, qt)
        frozen = []
        for i in range(leg.nq):
            dq = np.zeros(leg.nq)
            dq[i] = 1.0
            # angular velocity of the foot for a unit speed of coordinate i
            J = pin.getFrameJacobian(model, data, leg.sole_id, pin.LOCAL_WORLD_ALIGNED) @ leg.coupling
            w = J[3:] @ dq
            if np.linalg.norm(w[[0, 2]]) > 1e-6 and abs(w[1]) < 0.9 * np.linalg.norm(w):
                frozen.append(i)
        return frozen

    # ------------------------------------------------------------------------------ geometry
    def _geometry(self):
        spec, sc = self.spec, self.scenario
        self.floor = sc.floor
        self.ball_centre = sc.ball_centre
        self.direction = sc.direction
        # follow-through (the analytic kick's continue phase, eq 6): after the impact the contact
        # point must go on forward by the arc the analytic kick keeps ω_k for, L θ_ext
        from kickverify.analytic.phases import DEFAULT_THETA_EXT

        hip = sc.hip_pivot
        z_h = spec.hip_height if spec.hip_height is not None else float(hip[2] - self.floor)
        theta_ext = spec.theta_ext if spec.theta_ext is not None else DEFAULT_THETA_EXT
        if spec.t_ext is not None:
            theta_ext = 0.0 if spec.omega_kick is None else spec.omega_kick * spec.t_ext
        self.follow_through = max(0.0, (z_h - spec.ball_radius) * theta_ext)
        self._check_reach()

    def _check_reach(self):
        """Name a ball the striking edge cannot touch at all: over a grid of the sagittal joints
        (hip pitch, knee) with the sole above the floor, the edge point behind the ball comes no
        closer to its surface than the grid's resolution. (A ball beyond the edge's end: the
        distance from the hip against the longest hip-to-toe distance of the grid.)"""
        import pinocchio as pin

        leg, sc, r = self.leg, self.scenario, self.spec.ball_radius
        data = leg.pin_model.createData()
        idx = [leg.index(leg.hip_pitch)] + ([leg.index(leg.knee)] if leg.knee else [])
        grids = [np.linspace(leg.lower[i] if np.isfinite(leg.lower[i]) else -np.pi,
                             leg.upper[i] if np.isfinite(leg.upper[i]) else np.pi, n)
                 for i, n in zip(idx, (121, 61))]
        mesh = np.meshgrid(*grids, indexing="ij")
        closest, reach = np.inf, 0.0
        hip, c = sc.hip_pivot, sc.ball_centre
        for values in zip(*(m.ravel() for m in mesh)):
            q = leg.q_stance.copy()
            q[idx] = values
            pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(q))
            if data.oMf[leg.sole_id].translation[2] < self.floor - 1e-9:
                continue
            toe = data.oMf[leg.contact_id]
            p = sc.contact_point(toe.translation, toe.rotation[:, 1])
            reach = max(reach, float(np.linalg.norm(toe.translation - hip)))
            closest = min(closest, float(np.linalg.norm(p - c)) - r)
        # grid resolution: the toe moves at most (reach) x (angle step) between neighbours
        step = reach * max(float(np.diff(g).max()) for g in grids if len(g) > 1)
        if sc.needs_out_of_plane():
            gap = float(np.linalg.norm(c - hip)) - r
            if gap > math.hypot(reach, sc.half_width) + step:
                raise InfeasibleKickError(
                    f"ball out of reach: its nearest point is {gap:.3f} m from the hip, the toe reaches "
                    f"{reach:.3f} m; move the ball closer (smaller ball_distance)")
        elif closest > step:
            raise InfeasibleKickError(
                f"ball out of reach: with the hip pitch and knee anywhere in their ranges and the sole above the "
                f"floor, the toe's edge comes no closer than {closest:.3f} m to the ball (longest hip-to-toe "
                f"distance {reach:.3f} m); move the ball closer (smaller ball_distance)")

    def _knot_time(self, k, T1, T2):
        """Time of knot k (numbers or CasADi symbols): N1 intervals to the impact at T1, Nc
        intervals of the fixed contact time, N2 intervals of the return."""
        if k <= self.N1:
            return k * T1 / self.N1
        if k <= self.N1 + self.Nc:
            return T1 + (k - self.N1) * self.t_contact / self.Nc
        return T1 + self.t_contact + (k - self.N1 - self.Nc) * T2 / self.N2

    def _knot_times(self, T1, T2) -> np.ndarray:
        return np.array([float(self._knot_time(k, T1, T2)) for k in range(self.N + 1)])

    # ------------------------------------------------------------------------------ build
    def build(self):
        ca, leg, spec, sc = self.ca, self.leg, self.spec, self.scenario
        n, na, N = leg.nq, len(leg.actuators), self.N
        C = ca.DM(leg.coupling)
        act = sc.actuators
        A = act.actuation
        stall, no_load = act.stall, act.no_load
        rnea = self.dyn.rnea()
        place = self.dyn.frame_placement(leg.contact)
        place_sole = self.dyn.frame_placement(leg.sole)
        jac = self.dyn.frame_jacobian(leg.contact, "LOCAL_WORLD_ALIGNED")
        crba = self.dyn.crba()

        T1 = ca.SX.sym("T1")
        T2 = ca.SX.sym("T2")
        S = ca.SX.sym("s")  # where on the striking edge the ball is met (m from the contact frame)
        free = self.free = [i for i in range(n) if i not in self.frozen]
        nf = len(free)
        Qf = ca.SX.sym("q", nf, N + 1)
        Vf = ca.SX.sym("v", nf, N + 1)
        Af = ca.SX.sym("a", nf, N + 1)

        def full(Mf, const):
            rows, fi = [], 0
            for i in range(n):
                if i in free:
                    rows.append(Mf[fi, :])
                    fi += 1
                else:
                    rows.append(ca.SX(ca.DM.ones(1, N + 1) * const[i]))
            return ca.vertcat(*rows)

        Q, V, Aacc = full(Qf, leg.q_stance), full(Vf, np.zeros(n)), full(Af, np.zeros(n))
        U = ca.SX.sym("u", na, N + 1)
        g, lbg, ubg = [], [], []

        def add(expr, lo, hi):
            g.append(ca.vec(expr))
            size = g[-1].shape[0]
            lbg.extend(np.broadcast_to(lo, size).tolist() if np.ndim(lo) else [lo] * size)
            ubg.extend(np.broadcast_to(hi, size).tolist() if np.ndim(hi) else [hi] * size)

        def edge_point(qt, k_offset=S):
            """The striking point (toe + s e_y), its linear Jacobian and the foot's rotation."""
            p, R = place(qt)
            r = k_offset * R[:, 1]
            J6 = jac(qt) @ C
            J = J6[:3, :] - ca.skew(r) @ J6[3:, :]  # v_p = v_toe + ω × r
            return p + r, J, R

        tau_scale = np.maximum(np.abs(A.T) @ stall, 1.0)
        m = ENVELOPE_MARGIN
        for k in range(N + 1):
            qt, vt, at = C @ Q[:, k], C @ V[:, k], C @ Aacc[:, k]
            tau = C.T @ rnea(qt, vt, at)
            tau_act = stall * U[:, k]
            add((tau - ca.DM(A.T) @ tau_act) / tau_scale, 0.0, 0.0)  # implicit dynamics, scaled
            w = ca.DM(A) @ V[:, k] / no_load                          # actuator speed / no-load
            add(*act.casadi_rows(U[:, k], w, m))                      # the torque-speed envelope
            p, _ = place(qt)
            ps, _ = place_sole(qt)
            # above the floor; the sole clears it by FOOT_CLEARANCE away from the rest poses (a foot
            # planned to skim the floor would scrape it in the replay), ramped over RAMP_TIME
            t_k = self._knot_time(k, T1, T2)
            ramp = ca.fmin(1.0, (ca.fmin(t_k, T1 + self.t_contact + T2 - t_k) / RAMP_TIME) ** 2)  # from rest
            add(ca.vertcat(p[2], ps[2] - FOOT_CLEARANCE * ramp) - self.floor, 0.0, ca.inf)
        for k in range(N):
            h = self._knot_time(k + 1, T1, T2) - self._knot_time(k, T1, T2)
            # envelope at the interval midpoint too, on the collocation interpolants (v quadratic,
            # τ linear), so the resampled motion stays inside between the knots
            v_mid = (V[:, k] + V[:, k + 1]) / 2 + h * (Aacc[:, k] - Aacc[:, k + 1]) / 8
            w_mid = ca.DM(A) @ v_mid / no_load
            u_mid = (U[:, k] + U[:, k + 1]) / 2
            add(*act.casadi_rows(u_mid, w_mid, m))
            add(Qf[:, k + 1] - Qf[:, k] - h / 2 * (Vf[:, k] + Vf[:, k + 1]), 0.0, 0.0)
            add(Vf[:, k + 1] - Vf[:, k] - h / 2 * (Af[:, k] + Af[:, k + 1]), 0.0, 0.0)
        # impact: the striking edge meets the ball's surface, the normal is the real one on the sphere
        ki = self.N1
        qi = C @ Q[:, ki]
        p_c, J, R_i = edge_point(qi)
        v_c = J @ V[:, ki]
        rel = self.ball_centre - p_c
        add(ca.sumsqr(rel) - spec.ball_radius ** 2, 0.0, 0.0)           # on the ball's surface
        if sc.contact_width > 0 or not self.sagittal:
            add(ca.dot(rel, R_i[:, 1]), 0.0, 0.0)                      # perpendicular to the edge
        normal = rel / spec.ball_radius
        v_n = ca.dot(v_c, normal)
        add(v_n, 0.0, ca.inf)                                          # moving into the ball
        d = ca.DM(self.direction)
        v_dir = ca.dot(v_c, d)
        M = C.T @ crba(qi) @ C
        inv_m = ca.dot(normal, J @ ca.solve(M, J.T @ normal))
        m_eff = 1.0 / inv_m
        # the ball leaves along the normal (impact model, evaluate.impact); a kick wants its speed
        # along the kick direction (maximising the speed alone scoops the ball upwards)
        launch = v_n * (1 + spec.restitution) * m_eff / (m_eff + spec.ball_mass) * normal
        v_ball = ca.dot(launch, d)
        v_h = ca.sqrt(launch[0] ** 2 + launch[1] ** 2 + 1e-12)
        distance = launch_distance(v_h, launch[2], sc.ball, xp=ca) * v_ball / v_h  # closed form, along d
        if self.objective == "min-time":
            add(v_dir, spec.target_speed, ca.inf)
        # follow-through: a later knot of the return phase has the contact point further forward
        if self.follow_through > 0:
            k_ext = self.N1 + self.Nc + max(2, self.N2 // 4)
            p_ext, _, _ = edge_point(C @ Q[:, k_ext])
            add(ca.dot(p_ext - p_c, d), self.follow_through, ca.inf)
        # objective
        dU = U[:, 1:] - U[:, :-1]
        reg = 1e-4 * ca.sumsqr(dU) / N
        # a small price on time: among kicks of (nearly) equal speed prefer the shorter one, so the
        # free durations do not drift to their bounds where the objective is flat
        time_price = TIME_PRICE * (T1 + T2)
        # contact: the ball stays on the foot for t_contact; the impulse needs the foot to keep
        # its speed meanwhile (what the continue phase is for), so it may not brake before then
        for k in range(ki + 1, ki + self.Nc + 1):
            _, J_k, _ = edge_point(C @ Q[:, k])
            add(ca.dot(J_k @ V[:, k], d) - v_dir, 0.0, ca.inf)
        if self.objective == "foot-speed":
            f = -v_dir + reg + time_price
        elif self.objective == "ball-speed":
            f = -v_ball + reg + time_price
        elif self.objective == "distance":
            f = -distance / DISTANCE_SCALE + reg + time_price
        else:
            f = T1 + reg
        x = ca.vertcat(T1, T2, S, ca.vec(Qf), ca.vec(Vf), ca.vec(Af), ca.vec(U))
        # bounds
        lo_q = np.where(np.isfinite(leg.lower), leg.lower + RANGE_MARGIN, -10.0)
        hi_q = np.where(np.isfinite(leg.upper), leg.upper - RANGE_MARGIN, 10.0)
        lo_q, hi_q = np.minimum(lo_q, leg.q_stance), np.maximum(hi_q, leg.q_stance)
        vl = np.where(np.isfinite(leg.velocity_limit), VELOCITY_BOX * leg.velocity_limit, 50.0)
        lbq, ubq = np.tile(lo_q[:, None], (1, N + 1)), np.tile(hi_q[:, None], (1, N + 1))
        lbv, ubv = np.tile(-vl[:, None], (1, N + 1)), np.tile(vl[:, None], (1, N + 1))
        lbq, ubq, lbv, ubv = lbq[free], ubq[free], lbv[free], ubv[free]
        for k in (0, N):
            lbq[:, k] = ubq[:, k] = leg.q_stance[free]
            lbv[:, k] = ubv[:, k] = 0.0
        a_big = 1e3
        hw = sc.half_width
        lbx = np.concatenate([[self.t_bounds[0]] * 2, [-hw], lbq.ravel("F"), lbv.ravel("F"), [-a_big] * nf * (N + 1),
                              [-m] * na * (N + 1)])
        ubx = np.concatenate([[self.t_bounds[1]] * 2, [hw], ubq.ravel("F"), ubv.ravel("F"), [a_big] * nf * (N + 1),
                              [m] * na * (N + 1)])
        self.nlp = dict(x=x, f=f, g=ca.vertcat(*g))
        self.bounds = dict(lbx=lbx, ubx=ubx, lbg=np.array(lbg), ubg=np.array(ubg))
        self.outputs = ca.Function("outputs", [x], [v_dir, v_ball, m_eff, v_n, distance, launch, S])
        self.shapes = dict(n=n, na=na, stall=stall)

    # ------------------------------------------------------------------------------ warm start
    def warm_start(self, trajectory=None):
        """Initial guess from a KickTrajectory (the analytic kick) resampled onto the knots."""
        n, N = self.leg.nq, self.N
        if trajectory is None:
            T1, T2 = 0.3, 0.4
            q = np.tile(self.leg.q_stance, (N + 1, 1))
            v = np.zeros((N + 1, n))
            a = np.zeros((N + 1, n))
            tau = np.zeros((N + 1, n))
        else:
            T1 = float(trajectory.impact_time)
            T2 = float(trajectory.t[-1] - trajectory.impact_time - self.t_contact)
            times = self._knot_times(T1, max(T2, self.t_bounds[0]))
            interp = lambda Y: np.stack([np.interp(times, trajectory.t, Y[:, j]) for j in range(n)], axis=1)  # noqa: E731
            q, v, a, tau = (interp(Y) for Y in (trajectory.q, trajectory.v, trajectory.a, trajectory.tau))
        T1 = float(np.clip(T1, *self.t_bounds))
        T2 = float(np.clip(T2, *self.t_bounds))
        stall = self.shapes["stall"]
        tau_act = np.linalg.lstsq(self.leg.actuation.T, tau.T, rcond=None)[0].T
        u = np.clip(tau_act / stall, -0.95, 0.95)
        lo = np.where(np.isfinite(self.leg.lower), self.leg.lower, -10)
        hi = np.where(np.isfinite(self.leg.upper), self.leg.upper, 10)
        q = np.clip(q, lo, hi)
        vl = np.where(np.isfinite(self.leg.velocity_limit), self.leg.velocity_limit, 50.0)
        v = np.clip(v, -vl, vl)
        f = self.free
        sc = self.scenario
        s0 = sc.edge_offset(sc.contact_stance, sc.lateral_axis_stance)
        return np.concatenate([[T1, T2, s0], q[:, f].T.ravel("F"), v[:, f].T.ravel("F"), a[:, f].T.ravel("F"),
                               u.T.ravel("F")])

    # ------------------------------------------------------------------------------ solve
    def solve(self, warm=None, progress=None) -> OcpSolution:
        """Solve from ``warm`` (a KickTrajectory, or None: rest). The NLP and the IPOPT instance
        are built on the first call and reused by later ones (other starts of the same problem:
        building costs more than a solve)."""
        t0 = time.perf_counter()
        if getattr(self, "_solver", None) is None:
            self._solver = self._make_solver()
        solver = self._solver
        build_time = time.perf_counter() - t0
        return self._run(solver, warm, progress, build_time)

    def _make_solver(self):
        ca = self.ca
        self.build()
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": 3000, "ipopt.tol": 1e-8,
                "ipopt.acceptable_tol": 1e-6, "ipopt.max_cpu_time": 120.0,
                "ipopt.sb": "yes",
                # adaptive barrier update: on the kick it needs 3-7x fewer iterations than the
                # monotone default where the sole grazes the floor (563 -> 83 on one spec), same optimum
                "ipopt.mu_strategy": "adaptive"}
        opts.update(self.ipopt_options)
        return ca.nlpsol("kick", "ipopt", self.nlp, opts)

    def _run(self, solver, warm, progress, build_time) -> OcpSolution:
        x0 = self.warm_start(warm)
        if progress:
            progress(f"IPOPT: {self.nlp['x'].shape[0]} variables, {self.nlp['g'].shape[0]} constraints, {self.N} intervals")
        t1 = time.perf_counter()
        sol = solver(x0=x0, **self.bounds)
        solve_time = time.perf_counter() - t1
        st = solver.stats()
        self.timings = {k: v for k, v in st.items() if k.startswith("t_wall")}
        status = str(st.get("return_status", "unknown"))
        x = np.array(sol["x"]).ravel()
        g = np.array(sol["g"]).ravel()
        viol = float(np.max(np.concatenate([self.bounds["lbg"] - g, g - self.bounds["ubg"], [0.0]])))
        success = status in SUCCESS and viol < 1e-5
        if not success:
            raise InfeasibleKickError(
                f"the kick OCP ({self.objective}) found no feasible kick: IPOPT status {status} after "
                f"{st.get('iter_count', '?')} iterations (constraint violation {viol:.2e}); the ball may be out of reach "
                "or the actuator limits too weak for it")
        return self._solution(x, status, st, solve_time, build_time, viol, float(sol["f"]))

    def _unpack(self, x):
        n, na, N = self.leg.nq, len(self.leg.actuators), self.N
        f, nf = self.free, len(self.free)
        T1, T2 = x[0], x[1]
        o = 3
        out = []
        for const in (self.leg.q_stance, np.zeros(n), np.zeros(n)):
            M = np.tile(const, (N + 1, 1))
            M[:, f] = x[o:o + nf * (N + 1)].reshape(N + 1, nf)
            o += nf * (N + 1)
            out.append(M)
        U = x[o:o + na * (N + 1)].reshape(N + 1, na)
        t = self._knot_times(T1, T2)
        return (T1, T2, t, *out, U)

    def _solution(self, x, status, st, solve_time, build_time, viol, fval) -> OcpSolution:
        import pinocchio as pin

        T1, T2, t, Q, V, Acc, U = self._unpack(x)
        leg = self.leg
        C = leg.coupling
        stall = self.shapes["stall"]
        tau_act = U * stall
        tau_joint = tau_act @ leg.actuation  # (Aᵀ τ_act)ᵀ
        model, data = leg.pin_model, leg.pin_model.createData()
        dyn_defect = max(float(np.abs(C.T @ pin.rnea(model, data, C @ Q[k], C @ V[k], C @ Acc[k]) - tau_joint[k]).max())
                         for k in range(len(t)))
        # forward simulation of every interval with numeric ABA (independent coordinates)
        int_defect = 0.0
        self._interval_defects = []
        for k in range(len(t) - 1):
            h = t[k + 1] - t[k]
            state = np.concatenate([Q[k], V[k]])
            steps = 8
            for s in range(steps):
                tau0 = tau_joint[k] + (tau_joint[k + 1] - tau_joint[k]) * (s / steps)
                tau1 = tau_joint[k] + (tau_joint[k + 1] - tau_joint[k]) * ((s + 0.5) / steps)
                tau2 = tau_joint[k] + (tau_joint[k + 1] - tau_joint[k]) * ((s + 1) / steps)
                state = _rk4(model, data, C, state, (tau0, tau1, tau2), h / steps)
            err = np.abs(state - np.concatenate([Q[k + 1], V[k + 1]]))
            self._interval_defects.append(err)
            int_defect = max(int_defect, float(err.max()))
        scale = np.concatenate([np.full(leg.nq, max(np.abs(Q - leg.q_stance).max(), 1e-3)),
                                np.full(leg.nq, max(np.abs(V).max(), 1e-3))])
        rel_defect = 0.0
        for k in range(len(t) - 1):
            rel_defect = max(rel_defect, float((self._interval_defects[k] / scale).max()))
        out = self.outputs(x)
        v_dir, v_ball, m_eff, _, distance = (float(y) for y in out[:5])
        launch = np.array(out[5]).ravel()
        edge_offset = float(out[6])
        stats = SolverStats(status=status, success=True, iterations=int(st.get("iter_count", -1)),
                            solve_time_s=solve_time, build_time_s=build_time, constraint_violation=viol,
                            objective=fval, max_dynamics_defect=dyn_defect, max_integration_defect=int_defect,
                            relative_integration_defect=rel_defect, knots=self.N)
        self._edge_offset = edge_offset
        traj = self._resample(t, Q, V, Acc, tau_joint, T1, v_dir)
        return OcpSolution(objective=self.objective, trajectory=traj, stats=stats, t_impact=float(T1),
                           t_kick=float(t[-1]), impact_foot_speed=v_dir, ball_exit_speed=v_ball,
                           effective_mass=m_eff, distance=distance, launch_velocity=launch, edge_offset=edge_offset,
                           knots=dict(t=t, q=Q, v=V, a=Acc, tau_act=tau_act))

    def _resample(self, t, Q, V, Acc, tau_joint, T1, v_dir):
        """1 kHz KickTrajectory with the collocation's own interpolants (trapezoidal: a linear,
        v and q quadratic in each interval, exact at the knots) and the OCP's torques, linear
        between knots (the envelope is linear in torque and speed, so it holds between knots up
        to the small curvature of v)."""
        from kickverify.trajectory import KickTrajectory

        rate = self.spec.rate_hz
        tt = np.arange(int(math.floor(t[-1] * rate + 1e-9)) + 1) / rate
        if tt[-1] < t[-1] - 1e-12:
            tt = np.append(tt, t[-1])
        k = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(t) - 2)
        h = (t[k + 1] - t[k])[:, None]
        s = (tt - t[k])[:, None]
        q = Q[k] + V[k] * s + (V[k + 1] - V[k]) * s**2 / (2 * h)
        v = V[k] + Acc[k] * s + (Acc[k + 1] - Acc[k]) * s**2 / (2 * h)
        a = Acc[k] + (Acc[k + 1] - Acc[k]) * s / h
        tau = tau_joint[k] + (tau_joint[k + 1] - tau_joint[k]) * s / h
        labels = ["swing", "contact", "return"]
        phase = (tt >= T1).astype(int) + (tt >= T1 + self.t_contact).astype(int)
        params = dict(self.spec.to_dict())
        params.update(objective=self.objective, knots=self.N, ball_centre=self.ball_centre.tolist(),
                      sagittal=self.sagittal, edge_offset=float(self._edge_offset))
        return KickTrajectory(t=tt, joint_names=list(self.leg.joint_names), q=q, v=v, a=a, tau=tau, phase=phase,
                              phase_labels=labels,
                              phase_boundaries=[0.0, float(T1), float(T1 + self.t_contact), float(t[-1])],
                              impact_time=float(T1), impact_foot_speed=float(v_dir), source="ocp",
                              robot=self.robot.name, parameters=params)


def _rk4(model, data, C, state, taus, h):
    import pinocchio as pin

    from kickverify.robot.model import joint_inertia

    n = C.shape[1]

    def f(x, tau):
        q, v = x[:n], x[n:]
        M = joint_inertia(model, data, C @ q)
        b = pin.nonLinearEffects(model, data, C @ q, C @ v)
        a = np.linalg.solve(C.T @ M @ C, tau - C.T @ b)
        return np.concatenate([v, a])

    k1 = f(state, taus[0])
    k2 = f(state + h / 2 * k1, taus[1])
    k3 = f(state + h / 2 * k2, taus[1])
    k4 = f(state + h * k3, taus[2])
    return state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def within_limits(robot, trajectory) -> bool:
    """The 1 kHz motion inside every actuator's envelope (to ENVELOPE_TOL of stall, the audit's
    tolerance) and every joint's range: the check the audit (evaluate.audit) makes, from the same
    task model."""
    leg = robot.leg_model()
    model = ActuatorModel.of(leg.actuators, leg.actuation)
    tau, speed = model.torques(trajectory.tau), model.speeds(trajectory.v)
    for k in range(len(model.names)):
        if envelope_excess(tau[:, k], model.stall[k], model.no_load[k], speed[:, k]) > ENVELOPE_TOL:
            return False
    return bool(np.all(trajectory.q >= leg.lower - 1e-9) and np.all(trajectory.q <= leg.upper + 1e-9))


def solve_refined(robot, spec, objective="foot-speed", knots=100, warm=None, progress=None, problems=None,
                  **options) -> OcpSolution:
    """Solve, then double the knots (warm-started from the last solution) while the relative
    forward-simulation defect exceeds REFINE_TOL or the 1 kHz motion leaves the limits between
    knots, up to MAX_KNOTS intervals. ``problems``: a dict (knots -> KickOCP) shared by calls for
    the same robot, spec and objective, so that other starts reuse the built NLP."""
    refinements = 0
    problems = {} if problems is None else problems
    while True:
        if knots not in problems:
            problems[knots] = KickOCP(robot, spec, objective, knots=knots, **options)
        sol = problems[knots].solve(warm, progress=progress)
        sol.stats.refinements = refinements
        ok = sol.stats.relative_integration_defect <= REFINE_TOL and within_limits(robot, sol.trajectory)
        if ok or 2 * knots > MAX_KNOTS:
            return sol
        if progress:
            progress(f"refining: relative interval defect {sol.stats.relative_integration_defect:.3f}, "
                     f"{knots} -> {2 * knots} intervals")
        knots *= 2
        warm = sol.trajectory
        refinements += 1
