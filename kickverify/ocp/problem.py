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
  poses; sagittal kicks (default) hold the out-of-plane joints at the stance. 3-D kicks (a kick
  direction ψ ≠ 0, a ball beyond the striking edge, or ``sagittal=False``) move every leg joint
  and add: the aim, n·d⊥ = 0 and v_c·d⊥ = 0 at the impact (the ball leaves horizontally along d
  and the foot does not slide across it, at the impact and over the contact, which friction in
  the replay would turn into a sideways launch; not for a ball beyond the edge kicked straight, whose corner hit sends it sideways); the feet apart, every
  corner of the kicking foot's box on its side of the vertical plane between the feet in the
  stance (FEET_MARGIN) and above the floor; the ball met by the edge, not a face of the toe (the
  normal between the front face's and the top face's, n·x_foot ≥ 0 and n·z_foot ≥ 0: a rolled
  foot otherwise meets the ball with its front face, whose normal the edge model does not know); the ball where it lies, outside the foot's box grown
  by the ball's radius (a smooth box, exponent SUPERELLIPSE) at the knots and interval midpoints
  until BALL_FREE_KNOTS before the impact. The box rows are written on the one face that holds
  the least value (its four corners) and an orientation row that keeps it so (the foot turned
  less than 90° from the stance: :meth:`KickOCP.foot_faces`), and the envelope is held at the
  intervals' quarter points too (ENVELOPE_POINTS_3D), so the 1 kHz motion keeps it without
  doubling the knots; MUMPS orders the 3-D KKT system by AMD (THREE_D_MUMPS_ORDER). The durations carry
  a small price (TIME_PRICE) so that they do not drift where the objective is flat.
- **Objectives**: ``foot-speed`` (max contact-point velocity along the kick direction at impact:
  the paper's goal), ``ball-speed`` (max ball exit speed from the leg's effective mass at the
  contact point along the contact normal and the restitution: the ball leaves along n at
  v_n (1 + e) M_eff / (M_eff + m_b), M_eff = 1 / (nᵀ J M⁻¹ Jᵀ n); the objective is that velocity's
  component along the kick direction, n·d times it), ``min-time`` (shortest time to impact reaching the
  required foot speed). A small regulariser on the actuator rates keeps the solution smooth.
- **Solver**: IPOPT (default, MUMPS, adaptive barrier) on this NLP, or Fatrop on its stage form
  (``solver="fatrop"``, :mod:`kickverify.ocp.fatrop`: the same optimum); either on CasADi's
  virtual machine or on compiled functions from the compile cache (``compiled=True``,
  :mod:`kickverify.ocp.cache`), which can also start from the problem's cached optimum
  (``solve("cached")``). By default the NLP is built from knot templates
  (:mod:`kickverify.ocp.templates`: each knot's and interval's rows one function, differentiated
  once and mapped; :meth:`KickOCP._templated`), whose derivatives are compiled once per leg and
  plane.
- **Checks after the solve**: the dynamics residual recomputed with numeric Pinocchio at every
  knot (not the CasADi functions), and a forward simulation of every interval with numeric ABA and
  the collocated (linear) torque (RK4) against the next knot.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace

import numpy as np

from kickverify.errors import InfeasibleKickError, SpecError
from kickverify.task.actuator import ENVELOPE_TOL, ActuatorModel, envelope_excess
from kickverify.task.ball import launch_distance
from kickverify.task.scenario import FEET_MARGIN, Scenario  # FEET_MARGIN: the feet rule (Scenario.feet_side)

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
MAX_CPU_S = 120.0           #: s, IPOPT's CPU-time limit per 100 intervals (a refined problem's grows with its size)
MAX_KNOTS = 400             #: most collocation intervals (memory: ~1 GB at 400)
DISTANCE_SCALE = 2.0        #: m; the distance objective in units of a typical kick's (IPOPT scaling)
A_BIG = 1e3                 #: rad/s², bound on the joint accelerations (numerical, never active)
FOOT_LIFT_3D = 0.005        #: m, a 3-D kick's foot box above the floor away from the rest poses (ramped as RAMP_TIME):
#: a foot that turns or slides on the floor is held by friction in the replay (-14 % foot speed at +20 deg)
BALL_FREE_KNOTS = 1         #: 3-D kicks keep the ball outside the foot at the knots up to this many before the impact
SUPERELLIPSE = 8            #: exponent of the smooth box (foot box grown by the ball's radius) the ball stays outside
THREE_D_TOL = 1e-6          #: IPOPT tol of 3-D kicks (1e-8: the same optimum to 1e-4, 30 % more iterations)
#: IPOPT's ``fast_step_computation`` for the fixed-trunk kick: no residual check and iterative refinement
#: of each KKT solve. Measured (2026-12-24, scratch script, 28 sagittal problems: 25 random OP2X balls,
#: the G1, Romeo, TALOS): the same optima (largest relative difference 2.6e-8), 2717 against 2737 IPOPT
#: iterations, 12.8 against 13.8 s; OP2X default spec compiled 0.20 -> 0.165 s (56 iterations against 55),
#: 3-D +20/+45 deg 6-7 % faster; the G1 alone takes more (90 -> 122 iterations). The standing OCP keeps
#: IPOPT's default (its replayed figures are sensitive to the optimum's last digits: not re-measured).
FAST_STEP = True
ENVELOPE_POINTS_3D = (0.25, 0.75)  #: 3-D kicks: interval fractions where the envelope is held besides the midpoint
#: MUMPS's fill-reducing ordering for 3-D kicks: approximate minimum degree. MUMPS's automatic choice
#: (METIS here) spent 92-110 ms per IPOPT iteration on the 3-D OP2X problem against 33-37 ms with AMD,
#: same optimum to 1e-6, equal or fewer iterations (+10 deg: 407 -> 107); bench/README.md
THREE_D_MUMPS_ORDER = 0
PLANES = ("auto", "sagittal", "3d")  #: the OCP's joints: auto (sagittal unless the ball or the aim needs more)
SOLVERS = ("ipopt", "fatrop")  #: NLP solvers (kickverify.ocp.fatrop: the stage form for Fatrop)
#: Fatrop's options: its monotone barrier from mu 1e-3 (1e-1, its default, drives mu to 1e-9 long
#: before the kick converges, then crawls) and exact rank decisions in its Riccati recursion
#: (linsol_lu_fact_tol 1e-12: at its default the recursion mis-ranks the stage constraints and
#: regularises the Hessian by 1e-2 at every iteration; 500 iterations do not converge)
FATROP_OPTIONS = {"print_level": 0, "tol": 1e-8, "max_iter": 3000, "mu_init": 1e-3, "linsol_lu_fact_tol": 1e-12}
COMPILE_ENV = "KICKVERIFY_COMPILE"  #: "1": compiled NLP functions by default (kickverify.ocp.cache); "0": not even the knot templates


def compile_default() -> bool:
    """Whether a KickOCP compiles its functions when not told (``$KICKVERIFY_COMPILE``)."""
    import os

    return os.environ.get(COMPILE_ENV, "").strip().lower() in ("1", "yes", "true", "on")


def compile_refused() -> bool:
    """``$KICKVERIFY_COMPILE`` set to 0 / no / false / off: nothing compiled unless asked for."""
    import os

    return os.environ.get(COMPILE_ENV, "").strip().lower() in ("0", "no", "false", "off")


def shutil_rmtree(path):
    import shutil

    shutil.rmtree(path, ignore_errors=True)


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
    solver: str = "ipopt"             #: the NLP solver (SOLVERS)
    compiled: bool = False            #: the NLP's functions (or its knot templates' derivatives) came from the compile cache
    cache_hit: bool = False           #: the whole NLP was found there (nothing was built), or the optimum in ocp.optima
    ball_gap_before_impact_m: float = float("nan")  #: m, nearest the kicking foot's box came to the ball's
    #: surface before the impact (1 kHz, up to 5 ms before it; < 0: it went through the ball first)
    refinement_failed: str = ""       #: why the refined problem did not converge (this is the coarser optimum)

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

    speed_margin = 1.0
    """The envelope's no-load speeds are taken as this fraction of the actuators' (1: the model);
    below 1 the plan keeps speed head-room, where a tracker still has torque to correct with."""

    fast_step = FAST_STEP
    """IPOPT's fast_step_computation (see FAST_STEP); a derived problem may turn it off."""

    def __init__(self, robot, spec, objective="foot-speed", knots=100, impact_fraction=0.5,
                 t_bounds=(0.05, 1.0), sagittal=None, ipopt_options=None, solver="ipopt", compiled=None,
                 envelope_margin=ENVELOPE_MARGIN, ball=None):
        import casadi as ca

        if objective not in OBJECTIVES:
            raise SpecError(f"objective {objective!r} is not one of {', '.join(OBJECTIVES)}")
        if not isinstance(knots, int) or not 10 <= knots <= MAX_KNOTS:
            raise SpecError(f"knots = {knots!r}: give an integer from 10 to {MAX_KNOTS}")
        if solver not in SOLVERS:
            raise SpecError(f"solver {solver!r} is not one of {', '.join(SOLVERS)}")
        if objective == "min-time" and spec.target_speed is None:
            raise SpecError("objective min-time needs the required impact foot speed: set target_speed in the spec")
        if not (isinstance(envelope_margin, (int, float)) and 0.2 <= envelope_margin <= 1.0):
            raise SpecError(f"envelope margin {envelope_margin!r}: give the fraction of each actuator's envelope "
                            "the plan may use, from 0.2 to 1 (1: the whole envelope, an upper bound)")
        self.envelope_margin = float(envelope_margin)
        self.ca = ca
        self.robot, self.spec, self.objective = robot, spec, objective
        self.leg = self._leg_model(robot)
        self._dyn = None
        self.scenario = self._make_scenario(robot, spec)
        if ball is not None:  # another ball or turf than the spec's (a sweep's perturbed turf)
            self.scenario = replace(self.scenario, ball=ball)
        self.Nc = CONTACT_KNOTS
        self.t_contact = self.scenario.ball.contact_duration  # the ball model's contact time (10 ms)
        self.N1 = max(4, int(round(knots * impact_fraction)))
        self.N2 = max(4, knots - self.N1 - self.Nc)
        self.N = self.N1 + self.Nc + self.N2
        self.t_bounds = t_bounds
        self.ipopt_options = ipopt_options or {}
        self.solver = solver
        self.compiled = self._whole_compile = False  # resolved below, once the problem's plane is known
        self.A_BIG = A_BIG
        self.cache_info = None        #: kickverify.ocp.cache.CacheInfo of the last build (compiled only)
        self.t_impact_bounds = t_bounds
        # sagittal (default when the striking edge reaches the ball and the kick goes straight
        # ahead): the out-of-plane joints hold the stance; a ball beyond the edge's end needs them,
        # and so does a kick aimed elsewhere. sagittal=False asked for: the 3-D kick, aimed at d.
        sc = self.scenario
        if sagittal is None:
            sagittal = not (sc.needs_out_of_plane() or sc.directed)
            self.aim = sc.directed
        else:
            self.aim = not sagittal
        if sagittal and sc.directed:
            raise SpecError(f"kick_direction_deg = {sc.direction_deg:g} needs the hip yaw and roll: solve the 3-D OCP "
                            "(--plane 3d or auto), not the sagittal one")
        if not sagittal and solver == "fatrop":
            raise SpecError("Fatrop's stage form covers the sagittal kick only: use --solver ipopt for a 3-D kick "
                            "(a kick direction or --plane 3d)")
        self.sagittal = sagittal
        self.frozen = self._frozen_coordinates(sagittal)
        self.free = [i for i in range(self.leg.nq) if i not in self.frozen]
        self.shapes = dict(n=self.leg.nq, na=len(self.leg.actuators), stall=self.scenario.actuators.stall)
        # compiled: asked for (True, or $KICKVERIFY_COMPILE=1) a sagittal kick compiles its whole NLP
        # (the exact problem's entry, which keeps its optimum); otherwise the knot templates compile once
        # per leg, unless compiled=False or $KICKVERIFY_COMPILE=0
        asked = bool(compiled) if compiled is not None else compile_default()
        self._whole_compile = asked and self.sagittal
        self.compiled = asked or (compiled is None and self._templated() and not compile_refused())
        self._geometry()

    @property
    def feet_apart(self) -> bool:
        """A 3-D kick keeps its foot out of the support foot's box (a sagittal one cannot reach it)."""
        return not self.sagittal

    @property
    def dyn(self):
        """The Pinocchio->CasADi functions (made when the NLP is first built)."""
        if self._dyn is None:
            from kickverify.ocp.bridge import CasadiDynamics

            self._dyn = CasadiDynamics(self.leg.pin_model)
        return self._dyn

    def cache_key(self) -> dict:
        """Everything the NLP is made from (the compile cache's key): the kicking leg's Pinocchio
        model and coupling, its actuators, limits and stance, the spec, the transcription's
        settings and the source of the modules that write it."""
        import hashlib

        import kickverify.ocp.bridge as bridge_mod
        import kickverify.ocp.fatrop as fatrop_mod
        import kickverify.ocp.templates as templates_mod
        import kickverify.task.actuator as actuator_mod
        import kickverify.task.ball as ball_mod
        import kickverify.task.scenario as scenario_mod
        from kickverify.ocp import cache

        leg = self.leg
        h = hashlib.sha256(leg.pin_model.saveToString().encode())
        for a in (leg.coupling, leg.actuation, leg.q_stance, leg.lower, leg.upper, leg.velocity_limit):
            h.update(np.ascontiguousarray(a, float).tobytes())
        return dict(model=h.hexdigest(), robot=self.robot.name, actuators=[repr(a) for a in leg.actuators],
                    frames=[leg.contact, leg.sole], spec=self.spec.to_dict(), objective=self.objective,
                    knots=[self.N1, self.Nc, self.N2], t_bounds=list(self.t_bounds), sagittal=self.sagittal,
                    aim=self.aim,
                    frozen=list(self.frozen), solver=self.solver, envelope_margin=self.envelope_margin,
                    ball=repr(self.scenario.ball),
                    problem=f"{type(self).__module__}.{type(self).__qualname__}",  # a derived problem is another NLP
                    source=cache.source_digest(sys.modules[__name__], sys.modules[type(self).__module__], fatrop_mod,
                                               templates_mod, bridge_mod, actuator_mod, ball_mod, scenario_mod))

    # ---- what a derived problem (ocp.standing) changes
    settings = dict(distance_scale=DISTANCE_SCALE, foot_clearance=FOOT_CLEARANCE, ramp_time=RAMP_TIME,
                    time_price=TIME_PRICE)
    """The transcription's settings, for the stage form (kickverify.ocp.fatrop)."""
    HOOKS = ("_dynamics_rows", "_knot_rows", "_extra_cost", "_inertia_coordinates")

    def changed_hooks(self) -> list[str]:
        """The hooks this problem's class overrides (the stage form writes the base problem only)."""
        return [h for h in self.HOOKS if getattr(type(self), h) is not getattr(KickOCP, h)]

    def _leg_model(self, robot):
        """The model the OCP moves: the kicking leg with the trunk fixed."""
        return robot.leg_model()

    def _make_scenario(self, robot, spec):
        return Scenario.of(robot, spec)

    def _frozen_coordinates(self, sagittal: bool) -> list[int]:
        """Coordinates held at the stance: the out-of-plane joints of a sagittal kick."""
        return self._out_of_plane_joints() if sagittal else []

    def _inertia_coordinates(self) -> list[int]:
        """Coordinates the impact moves (the effective mass at the contact point)."""
        return list(range(self.leg.nq))

    def _dynamics_rows(self, add, tau, tau_act, tau_scale):
        """Implicit dynamics at one knot: coordinate torques from inverse dynamics = Aᵀ τ_act."""
        A = self.scenario.actuators.actuation
        add((tau - self.ca.DM(A.T) @ tau_act) / tau_scale, 0.0, 0.0)

    def _knot_rows(self, add, k, qt):
        """More constraints of a derived problem at knot k (tree configuration ``qt``; none here)."""

    def _extra_cost(self, Q, V, Acc, T1, T2):
        """More regularisation of a derived problem (CasADi scalar; none here)."""
        return 0.0

    def _coordinate_torques(self, Q, V, Acc, tau_act):
        """Coordinate torques at the knots from the actuator torques (rows: knots)."""
        return tau_act @ self.leg.actuation

    def _foot_rotation_rates(self) -> np.ndarray:
        """(3, n): the kicking foot's angular velocity (world axes) per unit speed of each leg
        coordinate, in the stance."""
        import pinocchio as pin

        leg = self.leg
        model, data = leg.pin_model, leg.pin_model.createData()
        pin.computeJointJacobians(model, data, leg.tree_q(leg.q_stance))
        return (pin.getFrameJacobian(model, data, leg.sole_id, pin.LOCAL_WORLD_ALIGNED) @ leg.coupling)[3:]

    def _out_of_plane_joints(self) -> list[int]:
        """Leg coordinates that do not rotate about the lateral (y) axis in the stance: held at
        the stance for a sagittal kick, the analytic kick's own plane of motion."""
        W = self._foot_rotation_rates()
        return [i for i in range(self.leg.nq)
                if np.linalg.norm(W[[0, 2], i]) > 1e-6 and abs(W[1, i]) < 0.9 * np.linalg.norm(W[:, i])]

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
        if not (self._whole_compile and self._cached_entry() is not None):
            self._check_reach()  # a compiled entry exists only for a problem that passed it

    def _cached_entry(self):
        from kickverify.ocp import cache

        return cache.lookup(cache.digest(dict(caller=self.cache_key(), plugin=self.solver)))[0]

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
        hip, c = sc.hip_pivot, sc.ball_centre
        # the grid's poses placed one by one, the distances over all of them at once
        # (Scenario.contact_point: the toe + s e_y, s the ball's offset along the edge, clipped to it)
        toes, axes = [], []
        for values in zip(*(m.ravel() for m in mesh)):
            q = leg.q_stance.copy()
            q[idx] = values
            pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(q))
            if data.oMf[leg.sole_id].translation[2] < self.floor - 1e-9:
                continue
            toe = data.oMf[leg.contact_id]
            toes.append(toe.translation.copy())
            axes.append(toe.rotation[:, 1].copy())
        closest, reach = np.inf, 0.0
        if toes:
            toes, axes = np.array(toes), np.array(axes)
            s_edge = np.clip(np.einsum("ij,ij->i", c - toes, axes), -sc.half_width, sc.half_width)
            points = toes + s_edge[:, None] * axes
            reach = float(np.linalg.norm(toes - hip, axis=1).max())
            closest = float(np.linalg.norm(points - c, axis=1).min()) - r
        # grid resolution: the toe moves at most (reach) x (angle step) between neighbours
        step = reach * max(float(np.diff(g).max()) for g in grids if len(g) > 1)
        if sc.needs_out_of_plane() or not self.sagittal:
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
        from kickverify.ocp.templates import with_frozen

        ca, leg, spec, sc = self.ca, self.leg, self.spec, self.scenario
        n, na, N = leg.nq, len(leg.actuators), self.N
        C = ca.DM(leg.coupling)
        act = sc.actuators
        A = act.actuation
        stall, no_load = act.stall, act.no_load * self.speed_margin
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

        def full(Mf, const):  # the horizon's coordinates, the frozen ones held at const
            return ca.horzcat(*[with_frozen(Mf[:, k], const, free) for k in range(N + 1)])

        Q, V, Aacc = full(Qf, leg.q_stance), full(Vf, np.zeros(n)), full(Af, np.zeros(n))
        U = ca.SX.sym("u", na, N + 1)
        plane = self.stance_plane() if self.feet_apart else None  # (n, c): n·x = c between the feet
        faces = self.foot_faces() if self.feet_apart else None
        lo_f, hi_f = sc.kick_foot.min(axis=0), sc.kick_foot.max(axis=0)
        box_mid, box_reach = (lo_f + hi_f) / 2, (hi_f - lo_f) / 2 + spec.ball_radius  # foot box grown by r_b
        g, lbg, ubg = [], [], []

        def collector(g, lbg, ubg):
            def add(expr, lo, hi):
                g.append(ca.vec(expr))
                size = g[-1].shape[0]
                lbg.extend(np.broadcast_to(lo, size).tolist() if np.ndim(lo) else [lo] * size)
                ubg.extend(np.broadcast_to(hi, size).tolist() if np.ndim(hi) else [hi] * size)
            return add

        add = collector(g, lbg, ubg)

        def edge_point(qt, k_offset=S):
            """The striking point (toe + s e_y), its linear Jacobian and the foot's rotation."""
            p, R = place(qt)
            r = k_offset * R[:, 1]
            J6 = jac(qt) @ C
            J = J6[:3, :] - ca.skew(r) @ J6[3:, :]  # v_p = v_toe + ω × r
            return p + r, J, R

        def ramp_at(t, T1, T2):
            """0 at the rest poses, rising quadratically to 1 over RAMP_TIME (CasADi)."""
            return ca.fmin(1.0, (ca.fmin(t, T1 + self.t_contact + T2 - t) / RAMP_TIME) ** 2)

        def foot_rows(add, qt, ball, lift=0.0, centre=None):
            """3-D kicks: the kicking foot's box on its own side of the plane between the feet, its
            corners above the floor (a tilted foot), and (``ball``) the ball where it lies (``centre``:
            the ball's centre, a template's parameter; the problem's ball by default) outside the
            box grown by the ball's radius (a smooth box, exponent SUPERELLIPSE)."""
            ps, R_s = place_sole(qt)
            # a linear function's least value over the box lies on the face its sign along the
            # face's axis picks; that sign is held (the foot turned less than 90 deg from the
            # stance), so the face's four corners give the same rows as all eight (faces())
            (side, j_side, sg_side), (low, j_low, sg_low) = faces
            n_pl = ca.DM(plane[:3])
            side_c = ca.horzcat(*[ps + R_s @ ca.DM(c) for c in sc.kick_foot[side]])  # (3, 4)
            low_c = ca.horzcat(*[ps + R_s @ ca.DM(c) for c in sc.kick_foot[low]])
            add(side_c.T @ n_pl - plane[3], FEET_MARGIN, ca.inf)
            add(low_c[2, :] - self.floor - lift, -1e-9, ca.inf)
            add(ca.vertcat(sg_side * ca.dot(R_s[:, j_side], n_pl), sg_low * R_s[2, j_low]), 0.0, ca.inf)
            if ball:
                rel_f = R_s.T @ ((ca.DM(self.ball_centre) if centre is None else centre) - ps) - ca.DM(box_mid)
                add(ca.sum1((rel_f / ca.DM(box_reach)) ** SUPERELLIPSE), 1.0, ca.inf)

        tau_scale = np.maximum(np.abs(A.T) @ stall, 1.0)
        m = self.envelope_margin

        def knot_rows(add, q, v, a, u, t, T1, T2, ball, centre=None):
            """One knot's rows (full coordinates q, v, a; actuator torques u; its time t)."""
            qt, vt, at = C @ q, C @ v, C @ a
            tau = C.T @ rnea(qt, vt, at)
            tau_act = stall * u
            self._dynamics_rows(add, tau, tau_act, tau_scale)  # implicit dynamics, scaled
            w = ca.DM(A) @ v / no_load                                 # actuator speed / no-load
            add(*act.casadi_rows(u, w, m))                            # the torque-speed envelope
            p, _ = place(qt)
            ps, _ = place_sole(qt)
            # above the floor; the sole clears it by FOOT_CLEARANCE away from the rest poses (a foot
            # planned to skim the floor would scrape it in the replay), ramped over RAMP_TIME
            ramp = ramp_at(t, T1, T2)
            add(ca.vertcat(p[2], ps[2] - FOOT_CLEARANCE * ramp) - self.floor, 0.0, ca.inf)
            if self.feet_apart:
                foot_rows(add, qt, ball=ball, lift=FOOT_LIFT_3D * ramp, centre=centre)
            return qt

        def interval_rows(add, k0, k1, h, t_mid, T1, T2, feet, centre=None):
            """One interval's rows between knots k0 = (q, v, a, u) and k1."""
            (q0, v0, a0, u0), (q1, v1, a1, u1) = k0, k1
            # envelope at the interval midpoint too, on the collocation interpolants (v quadratic,
            # τ linear), so the resampled motion stays inside between the knots
            # (= interval_speed(..., 0.5) where the trapezoid rows hold; written on V[:, k + 1] as
            # it always was, so the sagittal NLP and its iterates stay the same)
            v_mid = (v0 + v1) / 2 + h * (a0 - a1) / 8
            w_mid = ca.DM(A) @ v_mid / no_load
            u_mid = (u0 + u1) / 2
            add(*act.casadi_rows(u_mid, w_mid, m))
            if not self.sagittal:
                # 3-D kicks: at the quarter points as well (v quadratic, τ linear: a row's excess
                # between checked points falls with the square of their spacing), so the 1 kHz
                # motion keeps the envelope to ENVELOPE_TOL without doubling the knots
                for sigma in ENVELOPE_POINTS_3D:
                    v_s = interval_speed(v0, a0, a1, h, sigma)
                    u_s = u0 + sigma * (u1 - u0)
                    add(*act.casadi_rows(u_s, ca.DM(A) @ v_s / no_load, m))
            if feet:  # the same between the knots (q quadratic)
                q_mid = (q0 + q1) / 2 + h * (v0 - v1) / 8
                foot_rows(add, C @ q_mid, ball=True, lift=FOOT_LIFT_3D * ramp_at(t_mid, T1, T2), centre=centre)
            add(q1[free] - q0[free] - h / 2 * (v0[free] + v1[free]), 0.0, 0.0)
            add(v1[free] - v0[free] - h / 2 * (a0[free] + a1[free]), 0.0, 0.0)

        last_ball = self.N1 - BALL_FREE_KNOTS  # the ball rows up to this knot (and interval before it)
        templated = self._templated()
        if templated:
            tn = self._knot_templates(knot_rows, interval_rows, collector, last_ball, nf, na)
        else:
            for k in range(N + 1):
                qt = knot_rows(add, Q[:, k], V[:, k], Aacc[:, k], U[:, k], self._knot_time(k, T1, T2), T1, T2,
                               ball=k <= last_ball)
                self._knot_rows(add, k, qt)
            for k in range(N):
                h = self._knot_time(k + 1, T1, T2) - self._knot_time(k, T1, T2)
                t_mid = (self._knot_time(k, T1, T2) + self._knot_time(k + 1, T1, T2)) / 2
                interval_rows(add, (Q[:, k], V[:, k], Aacc[:, k], U[:, k]),
                              (Q[:, k + 1], V[:, k + 1], Aacc[:, k + 1], U[:, k + 1]), h, t_mid, T1, T2,
                              feet=self.feet_apart and k < last_ball)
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
        if not self.sagittal:  # the ball meets the edge, not a face: n between the front and top faces' normals
            add(ca.vertcat(ca.dot(normal, R_i[:, 0]), ca.dot(normal, R_i[:, 2])), 0.0, ca.inf)
        if self.aim:  # the ball leaves along the normal: horizontally along d; and the foot does not slide
            # across it (friction would turn the launch towards a sideways foot velocity; the impact model has none)
            add(ca.vertcat(ca.dot(normal, ca.DM(sc.lateral_direction)), ca.dot(v_c, ca.DM(sc.lateral_direction))),
                0.0, 0.0)
        v_n = ca.dot(v_c, normal)
        add(v_n, 0.0, ca.inf)                                          # moving into the ball
        d = ca.DM(self.direction)
        v_dir = ca.dot(v_c, d)
        keep = self._inertia_coordinates()
        M = (C.T @ crba(qi) @ C)[keep, keep]
        J_keep = J[:, keep]
        inv_m = ca.dot(normal, J_keep @ ca.solve(M, J_keep.T @ normal))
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
        reg = 1e-4 * ca.sumsqr(dU) / N + self._extra_cost(Q, V, Aacc, T1, T2)
        # a small price on time: among kicks of (nearly) equal speed prefer the shorter one, so the
        # free durations do not drift to their bounds where the objective is flat
        time_price = TIME_PRICE * (T1 + T2)
        # contact: the ball stays on the foot for t_contact; the impulse needs the foot to keep
        # its speed meanwhile (what the continue phase is for), so it may not brake before then
        for k in range(ki + 1, ki + self.Nc + 1):
            _, J_k, _ = edge_point(C @ Q[:, k])
            add(ca.dot(J_k @ V[:, k], d) - v_dir, 0.0, ca.inf)
            if self.aim:  # nor slide across the ball while it is on the foot
                add(ca.dot(J_k @ V[:, k], ca.DM(sc.lateral_direction)), 0.0, 0.0)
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
        lo_q, hi_q, vl = self._box()
        lbq, ubq = np.tile(lo_q[:, None], (1, N + 1)), np.tile(hi_q[:, None], (1, N + 1))
        lbv, ubv = np.tile(-vl[:, None], (1, N + 1)), np.tile(vl[:, None], (1, N + 1))
        lbq, ubq, lbv, ubv = lbq[free], ubq[free], lbv[free], ubv[free]
        for k in (0, N):
            lbq[:, k] = ubq[:, k] = leg.q_stance[free]
            lbv[:, k] = ubv[:, k] = 0.0
        a_big = A_BIG
        hw = sc.half_width
        lbx = np.concatenate([[self.t_bounds[0]] * 2, [-hw], lbq.ravel("F"), lbv.ravel("F"), [-a_big] * nf * (N + 1),
                              [-m] * na * (N + 1)])
        ubx = np.concatenate([[self.t_bounds[1]] * 2, [hw], ubq.ravel("F"), ubv.ravel("F"), [a_big] * nf * (N + 1),
                              [m] * na * (N + 1)])
        if templated:  # the rows that join distant knots, and the objective: one function of all of x
            tn.add_global(x, ca.vertcat(*g), np.array(lbg), np.array(ubg), f=f)
            if self.compiled:  # the templates compiled once per leg (not per direction or ball)
                self.cache_info = tn.compile(getattr(self, "_progress", None))
            self.nlp, self.derivatives = tn.functions()
            lbg, ubg = tn.bounds()
        else:
            self.nlp, self.derivatives = dict(x=x, f=f, g=ca.vertcat(*g)), {}
        self.bounds = dict(lbx=lbx, ubx=ubx, lbg=np.array(lbg), ubg=np.array(ubg))
        self.outputs = ca.Function("outputs", [x], [v_dir, v_ball, m_eff, v_n, distance, launch, S])
        self.shapes = dict(n=n, na=na, stall=stall)

    def _templated(self) -> bool:
        """Build the rows of every knot and interval as template functions mapped over them
        (kickverify.ocp.templates) rather than one flat graph: every IPOPT problem of this class
        (the 3-D NLP differentiated whole took 4-5 s and its 145 MB of C did not compile; the
        sagittal one 0.6 s). With ``compiled``, the templates' derivatives come from the compile
        cache, compiled once per leg and plane. Flat: a sagittal kick asked to compile (the whole
        exact problem compiled, its optimum kept for ``solve("cached")``), Fatrop's stage form,
        and derived problems (their hooks take k)."""
        return not self.changed_hooks() and self.solver == "ipopt" and not self._whole_compile

    def _knot_time_coefficients(self, k: int) -> tuple[float, float, float]:
        """(α, β, γ): knot k's time is α T1 + β T2 + γ (_knot_time)."""
        if k <= self.N1:
            return k / self.N1, 0.0, 0.0
        if k <= self.N1 + self.Nc:
            return 1.0, 0.0, (k - self.N1) * self.t_contact / self.Nc
        return 1.0, (k - self.N1 - self.Nc) / self.N2, self.t_contact

    def _knot_templates(self, knot_rows, interval_rows, collector, last_ball, nf, na):
        """The knots' and intervals' rows as templates (build()'s own row functions on one
        knot's symbols), mapped over them in the flat NLP's row order: the knots up to
        ``last_ball`` (ball rows), the later ones, the intervals before it (feet rows between
        the knots), the later ones."""
        import casadi as ca

        from kickverify.ocp.templates import TemplatedNLP, with_frozen

        leg, N, free = self.leg, self.N, self.free
        n = leg.nq
        # the NLP's layout: T1, T2, s, then q, v, a (free coordinates, knot by knot), then u
        nx = 3 + 3 * nf * (N + 1) + na * (N + 1)
        tn = TemplatedNLP(nx)

        def knot_index(k):
            base = 3 + k * nf
            return ([base + i for i in range(nf)] + [base + nf * (N + 1) + i for i in range(nf)]
                    + [base + 2 * nf * (N + 1) + i for i in range(nf)]
                    + [3 + 3 * nf * (N + 1) + k * na + j for j in range(na)])

        def knot_symbols(tag):
            qf, vf, af = (ca.SX.sym(f"{c}{tag}", nf) for c in "qva")
            u = ca.SX.sym(f"u{tag}", na)

            zs = ca.vertcat(qf, vf, af, u)
            return zs, (with_frozen(qf, leg.q_stance, free), with_frozen(vf, np.zeros(n), free),
                        with_frozen(af, np.zeros(n), free), u)

        T = ca.SX.sym("T", 2)
        coeff = ca.SX.sym("c", 6)  # the knot's time as α T1 + β T2 + γ, then the ball's centre
        ball = np.asarray(self.ball_centre, float)
        z0, k0 = knot_symbols("0")
        # the ball rows (3-D kicks only) up to last_ball: two templates; a sagittal kick's knots are alike
        knot_groups = (range(0, last_ball + 1), range(last_ball + 1, N + 1)) if self.feet_apart else (range(N + 1),)
        interval_groups = (range(0, last_ball), range(last_ball, N)) if self.feet_apart else (range(N),)
        for ks in knot_groups:
            if not len(ks):
                continue
            rows, lo, hi = [], [], []
            t = coeff[0] * T[0] + coeff[1] * T[1] + coeff[2]
            knot_rows(collector(rows, lo, hi), *k0, t, T[0], T[1], ball=self.feet_apart and ks[0] <= last_ball,
                      centre=coeff[3:])
            idx = np.array([knot_index(k) + [0, 1] for k in ks]).T
            par = np.array([np.concatenate([self._knot_time_coefficients(k), ball]) for k in ks]).T
            tn.add_mapped(ca.vertcat(z0, T), coeff, ca.vertcat(*rows), lo, hi, idx, par)
        z1, k1 = knot_symbols("1")
        hc = ca.SX.sym("h", 9)  # the interval's length and its midpoint's time as α T1 + β T2 + γ; the ball
        for ks in interval_groups:
            if not len(ks):
                continue
            rows, lo, hi = [], [], []
            h = hc[0] * T[0] + hc[1] * T[1] + hc[2]
            t_mid = hc[3] * T[0] + hc[4] * T[1] + hc[5]
            interval_rows(collector(rows, lo, hi), k0, k1, h, t_mid, T[0], T[1],
                          feet=self.feet_apart and ks[0] < last_ball, centre=hc[6:])
            idx = np.array([knot_index(k) + knot_index(k + 1) + [0, 1] for k in ks]).T
            par = []
            for k in ks:
                a0, a1 = np.array(self._knot_time_coefficients(k)), np.array(self._knot_time_coefficients(k + 1))
                par.append(np.concatenate([a1 - a0, (a0 + a1) / 2, ball]))
            tn.add_mapped(ca.vertcat(z0, z1, T), hc, ca.vertcat(*rows), lo, hi, idx, np.array(par).T)
        return tn

    def _box(self):
        """Joint position bounds (RANGE_MARGIN inside the limits, the stance always inside) and
        the numerical velocity box, over all leg coordinates."""
        leg = self.leg
        lo_q = np.where(np.isfinite(leg.lower), leg.lower + RANGE_MARGIN, -10.0)
        hi_q = np.where(np.isfinite(leg.upper), leg.upper - RANGE_MARGIN, 10.0)
        lo_q, hi_q = np.minimum(lo_q, leg.q_stance), np.maximum(hi_q, leg.q_stance)
        vl = np.where(np.isfinite(leg.velocity_limit), VELOCITY_BOX * leg.velocity_limit, 50.0)
        return lo_q, hi_q, vl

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
            # the guess's own durations to the impact and back, and the OCP's (within its bounds):
            # a guess slower than the bounds allow (the improved design aimed: a turn, then the
            # wind-up; impact after 1.7 s) is played faster, its path kept, v and a scaled by the rate
            t1 = float(trajectory.impact_time)
            t2 = max(float(trajectory.t[-1]) - t1 - self.t_contact, self.t_bounds[0])
            T1, T2 = (float(np.clip(x, *self.t_bounds)) for x in (t1, t2))
            times, source, rate = self._time_warp(T1, T2, t1, t2)
            interp = lambda Y: np.stack([np.interp(source, trajectory.t, Y[:, j]) for j in range(n)], axis=1)  # noqa: E731
            q, v, a, tau = (interp(Y) for Y in (trajectory.q, trajectory.v, trajectory.a, trajectory.tau))
            v, a = v * rate[:, None], a * rate[:, None] ** 2
            aimed = float(trajectory.parameters.get("kick_direction_deg") or 0.0)
            if self.scenario.directed and abs(aimed) < 1e-9:  # a straight kick as the guess of a directed one
                q, v, a = self._turned(times, q, v, a, T1)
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

    def _time_warp(self, T1, T2, t1, t2):
        """The knot times for durations (T1, T2), the times of a guess with durations (t1, t2)
        they sample, and the rate dτ/dt: each phase of the guess stretched onto the knots' phase
        (to the impact, the fixed contact time, the return)."""
        times = self._knot_times(T1, T2)
        tc = self.t_contact
        pre, post = times <= T1, times > T1 + tc
        source = np.where(pre, times * t1 / T1, np.where(post, t1 + tc + (times - T1 - tc) * t2 / T2,
                                                         times - T1 + t1))
        rate = np.where(pre, t1 / T1, np.where(post, t2 / T2, 1.0))
        return times, source, rate

    def _turned(self, times, q, v, a, t_impact):
        """A straight kick's knots with the hip yaw turned towards the kick direction (a guess,
        not a kick): ψ·b(t) added, b rising smoothly (quintic) from 0 at the start to 1 at the
        impact and falling back to 0 at the end, with its rates."""
        j = self._yaw_coordinate()
        if j is None:
            return q, v, a
        psi = math.radians(self.scenario.direction_deg)
        q, v, a = q.copy(), v.copy(), a.copy()
        t_end = float(times[-1])
        for k, t in enumerate(times):
            up = t <= t_impact
            T = t_impact if up else max(t_end - t_impact, 1e-6)
            s = min(max((t if up else t - t_impact) / max(T, 1e-6), 0.0), 1.0)
            b = 10 * s**3 - 15 * s**4 + 6 * s**5
            db = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
            ddb = (60 * s - 180 * s**2 + 120 * s**3) / T**2
            sign = 1.0 if up else -1.0
            q[k, j] += psi * (b if up else 1.0 - b)
            v[k, j] += sign * psi * db
            a[k, j] += sign * psi * ddb
        return q, v, a

    def _yaw_coordinate(self):
        """The leg coordinate that turns the foot about the vertical in the stance (hip yaw), or None."""
        W = self._foot_rotation_rates()
        return next((i for i in range(self.leg.nq) if abs(W[2, i]) > 0.9 * np.linalg.norm(W[:, i]) > 1e-6), None)

    def foot_faces(self):
        """The kicking foot box's faces the 3-D feet rule and floor rows need: for the plane
        between the feet and for the floor, (corner indices of the face, the sole-frame axis j
        normal to it, the sign s of that axis's component along the plane's normal / the
        vertical in the stance). The least of n·x over the box's eight corners is over the four
        of that face while s·(R e_j)·n ≥ 0 (a linear function is least at the vertex its signs
        pick), so the OCP writes four corners and that one orientation row instead of eight
        corners: the same feasible set for every foot turned less than 90° from the stance."""
        import pinocchio as pin

        leg = self.leg
        data = leg.pin_model.createData()
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(leg.q_stance))
        R0 = np.asarray(data.oMf[leg.sole_id].rotation)
        box = self.scenario.kick_foot
        out = []
        for normal in (self.stance_plane()[:3], np.array([0.0, 0.0, 1.0])):
            along = R0.T @ normal
            j = int(np.argmax(np.abs(along)))
            sign = 1.0 if along[j] > 0 else -1.0
            edge = box[:, j].min() if sign > 0 else box[:, j].max()
            idx = np.where(np.abs(box[:, j] - edge) < 1e-12)[0]  # four (all eight if the box is flat along j)
            out.append((idx, j, sign))
        return tuple(out)

    def stance_plane(self) -> np.ndarray:
        """(n, c) of the plane between the feet in the stance (``Scenario.feet_plane``): a 3-D kick
        keeps every corner of its foot's box on the kicking side (n·x ≥ c + FEET_MARGIN). A plane
        chosen per knot would let the foot cross in front of the support foot; it made IPOPT's
        problem bilinear and 2.6x slower."""
        return self.scenario.feet_plane

    # ------------------------------------------------------------------------------ solve
    def solve(self, warm=None, progress=None) -> OcpSolution:
        """Solve from ``warm``: a KickTrajectory, None (rest) or ``"cached"`` (the optimum the
        compile cache holds for this exact problem, primal and dual: ``compiled`` sagittal kicks only; raises
        InfeasibleKickError when there is none). The NLP and the solver instance are built on
        the first call and reused by later ones (other starts of the same problem: building
        costs more than a solve)."""
        t0 = time.perf_counter()
        if getattr(self, "_solver", None) is None:
            self._progress = progress
            self._solver = self._make_solver()
        built_before = self.__dict__.pop("_build_unreported", 0.0)  # by ready(): the first solve reports it
        solver = self._solver
        dual = None
        if isinstance(warm, str):
            if warm != "cached":
                raise SpecError(f"warm start {warm!r}: give a KickTrajectory, None or 'cached'")
            dual = self.cached_solution()
            if dual is None:
                raise InfeasibleKickError("no cached optimum for this problem (solve it once with compiled=True)")
            solver = self._warm_solver()
        build_time = time.perf_counter() - t0 + built_before
        return self._run(solver, warm, progress, build_time, dual)

    def ready(self, progress=None) -> "KickOCP":
        """Build the NLP and its solver now, if they are not yet (the first :meth:`solve` does it
        otherwise, and reports the time either way): ``ocp.solve`` builds before it forks the
        processes that solve its starts, so that each inherits the built solver."""
        if getattr(self, "_solver", None) is None:
            self._progress = progress
            t0 = time.perf_counter()
            self._solver = self._make_solver()
            self._build_unreported = time.perf_counter() - t0
        return self

    def cached_solution(self) -> dict | None:
        """The optimum stored in this problem's compile-cache entry (x, lam_g, lam_x in the
        solver's own layout, and its objective), or None."""
        if not self.compiled or self._templated() or self.cache_info is None or not self.cache_info.compiled:
            return None  # a template entry is shared by many problems: it keeps no optimum
        from pathlib import Path

        from kickverify.ocp import cache

        payload = cache.load_payload(Path(self.cache_info.path))
        keys = ("solution_x", "solution_lam_g", "solution_lam_x", "solution_f")
        if not all(k in payload for k in keys):
            return None
        sol = {k[9:]: payload[k] for k in keys}
        if sol["x"].shape != self._bounds["lbx"].shape or sol["lam_g"].shape != self._bounds["lbg"].shape:
            return None
        return sol

    def _warm_solver(self):
        """The same compiled functions with the solver told to start from a primal-dual point
        (IPOPT: warm_start_init_point, small barrier; Fatrop: its barrier from 1e-8)."""
        if getattr(self, "_warm", None) is None:
            from pathlib import Path

            lib = str(Path(self.cache_info.path) / "lib.so")
            if self.solver == "ipopt":
                opts = self._solver_options()
                opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-8,
                             "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9,
                             "ipopt.warm_start_slack_bound_push": 1e-9, "ipopt.warm_start_slack_bound_frac": 1e-9,
                             "ipopt.warm_start_bound_frac": 1e-9})
            else:
                opts = self._solver_options(self.staged.structure)
                opts["fatrop"]["mu_init"] = 1e-8
            self._warm = self.ca.nlpsol("kick_warm", self.solver, lib, opts)
        return self._warm

    def _remember(self, z, lam_g, lam_x, f) -> None:
        """Keep the best optimum found for this problem in its cache entry (warm="cached")."""
        if not self.compiled or self._templated() or self.cache_info is None or not self.cache_info.compiled:
            return
        from kickverify.ocp import cache

        best = self.cached_solution()
        if best is not None and float(best["f"]) <= f:
            return
        try:
            cache.update_payload(self.cache_info, solution_x=z, solution_lam_g=lam_g, solution_lam_x=lam_x,
                                 solution_f=np.array(f))
        except OSError:
            pass  # a read-only cache: nothing remembered

    def _solver_options(self, structure=None) -> dict:
        if self.solver == "ipopt":
            opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": 3000, "ipopt.tol": 1e-8,
                    "ipopt.acceptable_tol": 1e-6, "ipopt.max_cpu_time": MAX_CPU_S * max(1.0, self.N / 100),
                    "ipopt.sb": "yes",
                    # adaptive barrier update: on the kick it needs 3-7x fewer iterations than the
                    # monotone default where the sole grazes the floor (563 -> 83 on one spec), same optimum
                    "ipopt.mu_strategy": "adaptive"}
            if self.fast_step:
                opts["ipopt.fast_step_computation"] = "yes"
            if not self.sagittal:  # 3-D: the last 0.01 % of the optimum took 30 % of the iterations (+20 deg: 373 -> 263)
                opts["ipopt.tol"] = THREE_D_TOL
                opts["ipopt.mumps_pivot_order"] = THREE_D_MUMPS_ORDER
            opts.update(self.ipopt_options)
            return opts
        s = structure
        opts = {"print_time": False, "structure_detection": "manual", "N": s["N"], "nx": s["nx"], "nu": s["nu"],
                "ng": s["ng"], "equality": s["equality"], "fatrop": dict(FATROP_OPTIONS)}
        for key, value in self.ipopt_options.items():  # solver options: "fatrop.<name>" or nlpsol's own
            if key.startswith("fatrop."):
                opts["fatrop"][key[7:]] = value
            else:
                opts[key] = value
        return opts

    def _make_solver(self):
        if self.compiled and not self._templated():
            return self._make_compiled()
        if self.solver == "fatrop":
            from kickverify.ocp.fatrop import build_staged

            st = self.staged = build_staged(self)
            self.nlp, self.outputs = st.nlp, st.outputs
            self._lift, self._select, self._bounds = st.lift, st.select, st.bounds
            self._dims = (st.nlp["x"].shape[0], st.nlp["g"].shape[0])
            return self.ca.nlpsol("kick", "fatrop", st.nlp, self._solver_options(st.structure))
        self.build()
        self._lift, self._select, self._bounds = (lambda x: x), (lambda z: z), self.bounds
        self._dims = (self.nlp["x"].shape[0], self.nlp["g"].shape[0])
        return self.ca.nlpsol("kick", "ipopt", self.nlp, dict(self._solver_options(), **self.derivatives))

    def _make_compiled(self):
        """The solver on compiled functions from the compile cache (kickverify.ocp.cache): built,
        differentiated, generated and compiled on the first use of this exact problem, loaded
        (milliseconds) by every later one."""
        import casadi as ca

        from kickverify.ocp import cache
        from kickverify.ocp.fatrop import build_staged

        key = dict(caller=self.cache_key(), plugin=self.solver)
        k = cache.digest(key)
        info = cache.CacheInfo(key=k, path=str(cache.entry_dir(k)), hit=False)
        path, why = cache.lookup(k)
        if path is not None:
            payload = cache.load_payload(path)
            if not {"lbx", "ubx", "lbg", "ubg"} <= set(payload):
                path, why = None, "payload unreadable"
                shutil_rmtree(cache.entry_dir(k))
        if path is None:
            info.rebuilt, info.reason = bool(why), why
            if self.solver == "fatrop":
                st = build_staged(self)
                nlp, bounds, structure = st.nlp, st.bounds, st.structure
                extra = [st.outputs, st.impact_function]
                payload = dict(bounds, **st.layout())
            else:
                self.build()
                nlp, bounds, structure = self.nlp, self.bounds, None
                extra = [self.outputs]
                payload = dict(bounds)
            base = ca.nlpsol("kick", self.solver, nlp, self._solver_options(structure))
            try:
                path, info.generate_s, info.compile_s = cache.store(k, key, cache.solver_functions(base) + extra,
                                                                  payload)
            except (OSError, subprocess.CalledProcessError) as exc:  # no compiler: CasADi's own VM
                info.compiled, info.reason = False, f"not compiled: {exc}"
                self.cache_info = info
                self._set_layout(payload, st.outputs if self.solver == "fatrop" else self.outputs,
                                 st.impact_function if self.solver == "fatrop" else None)
                return base
        else:
            info.hit = True
        lib = str(path / "lib.so")
        self._set_layout(payload, ca.external("outputs", lib),
                         ca.external("impact_lift", lib) if self.solver == "fatrop" else None)
        t0 = time.perf_counter()
        structure = self.staged.structure if self.solver == "fatrop" else None
        solver = ca.nlpsol("kick", self.solver, lib, self._solver_options(structure))
        info.load_s = time.perf_counter() - t0
        self.cache_info = info
        return solver

    def _set_layout(self, payload, outputs, impact_function):
        from kickverify.ocp.fatrop import StagedNLP

        self.outputs = outputs
        if self.solver == "fatrop":
            st = self.staged = StagedNLP.from_layout(payload, impact_function, outputs)
            self._lift, self._select, self._bounds = st.lift, st.select, st.bounds
            self._dims = (st.nz, len(st.bounds["lbg"]))
        else:
            self._bounds = {k: payload[k] for k in ("lbx", "ubx", "lbg", "ubg")}
            self._lift, self._select = (lambda x: x), (lambda z: z)
            self._dims = (len(self._bounds["lbx"]), len(self._bounds["lbg"]))

    def _run(self, solver, warm, progress, build_time, dual=None) -> OcpSolution:
        if dual is not None:
            start = dict(x0=dual["x"], lam_g0=dual["lam_g"], lam_x0=dual["lam_x"])
        else:
            start = dict(x0=self._lift(self.warm_start(warm)))
        if progress:
            progress(f"{self._solver_name()}: {self._dims[0]} variables, {self._dims[1]} constraints, "
                     f"{self.N} intervals{' (compiled)' if self.compiled else ''}")
        t1 = time.perf_counter()
        sol = solver(**start, **self._bounds)
        solve_time = time.perf_counter() - t1
        st = solver.stats()
        self.timings = {k: v for k, v in st.items() if k.startswith("t_wall")}
        status = str(st.get("return_status", "unknown"))
        if self.solver == "fatrop":  # Fatrop reports a number; name it as IPOPT does
            status = "Solve_Succeeded" if st.get("success") else f"Fatrop_Failed (return flag {status})"
        x = self.last_x = self._select(np.array(sol["x"]).ravel())  # the collocation variables
        g = np.array(sol["g"]).ravel()
        b = self._bounds
        viol = float(np.max(np.concatenate([b["lbg"] - g, g - b["ubg"], [0.0]])))
        success = status in SUCCESS and viol < 1e-5
        if not success:
            raise InfeasibleKickError(
                f"the kick OCP ({self.objective}) found no feasible kick: {self._solver_name()} status {status} after "
                f"{st.get('iter_count', '?')} iterations (constraint violation {viol:.2e}); the ball may be out of reach "
                "or the actuator limits too weak for it")
        self._remember(np.array(sol["x"]).ravel(), np.array(sol["lam_g"]).ravel(), np.array(sol["lam_x"]).ravel(),
                       float(sol["f"]))
        return self._solution(x, status, st, solve_time, build_time, viol, float(sol["f"]))

    def _solver_name(self) -> str:
        return {"ipopt": "IPOPT", "fatrop": "Fatrop"}[self.solver]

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
        tau_joint = self._coordinate_torques(Q, V, Acc, tau_act)  # (Aᵀ τ_act)ᵀ
        model, data = leg.pin_model, leg.pin_model.createData()
        dyn_defect = max(float(np.abs(C.T @ pin.rnea(model, data, C @ Q[k], C @ V[k], C @ Acc[k]) - tau_joint[k]).max())
                         for k in range(len(t)))
        # forward simulation of every interval with numeric ABA (independent coordinates; those
        # that move: a standing problem's root is the floor holding the foot, not simulated)
        mv = self._inertia_coordinates()
        Cs = C[:, mv]
        int_defect = 0.0
        self._interval_defects = []
        for k in range(len(t) - 1):
            h = t[k + 1] - t[k]
            state = np.concatenate([Q[k, mv], V[k, mv]])
            steps = 8
            for s in range(steps):
                tau0 = tau_joint[k] + (tau_joint[k + 1] - tau_joint[k]) * (s / steps)
                tau1 = tau_joint[k] + (tau_joint[k + 1] - tau_joint[k]) * ((s + 0.5) / steps)
                tau2 = tau_joint[k] + (tau_joint[k + 1] - tau_joint[k]) * ((s + 1) / steps)
                state = _rk4(model, data, Cs, state, (tau0[mv], tau1[mv], tau2[mv]), h / steps)
            err = np.abs(state - np.concatenate([Q[k + 1, mv], V[k + 1, mv]]))
            self._interval_defects.append(err)
            int_defect = max(int_defect, float(err.max()))
        scale = np.concatenate([np.full(len(mv), max(np.abs(Q - leg.q_stance).max(), 1e-3)),
                                np.full(len(mv), max(np.abs(V).max(), 1e-3))])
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
                            relative_integration_defect=rel_defect, knots=self.N, solver=self.solver,
                            compiled=bool(self.cache_info and self.cache_info.compiled),
                            cache_hit=bool(self.cache_info and self.cache_info.hit and not self._templated()))
        self._edge_offset = edge_offset
        traj = self._resample(t, Q, V, Acc, tau_joint, T1, v_dir)
        if not self.changed_hooks():  # the fixed-trunk leg: its frame is the ball's
            stats.ball_gap_before_impact_m = self.ball_gap_before_impact(traj)
        return OcpSolution(objective=self.objective, trajectory=traj, stats=stats, t_impact=float(T1),
                           t_kick=float(t[-1]), impact_foot_speed=v_dir, ball_exit_speed=v_ball,
                           effective_mass=m_eff, distance=distance, launch_velocity=launch, edge_offset=edge_offset,
                           knots=dict(t=t, q=Q, v=V, a=Acc, tau_act=tau_act))

    def ball_gap_before_impact(self, traj, lead=0.005, step=2) -> float:
        """The smallest distance from the ball's surface to the kicking foot's box (task
        Scenario.kick_foot) over the trajectory's samples (every ``step``-th) until ``lead`` s
        before the impact, numeric Pinocchio. The OCP places the ball at the impact knot only; a
        3-D swing could pass through it earlier, which this finds (negative)."""
        import pinocchio as pin

        leg, sc = self.leg, self.scenario
        data = leg.pin_model.createData()
        lo, hi = sc.kick_foot.min(axis=0), sc.kick_foot.max(axis=0)
        gap = math.inf
        for k in range(0, len(traj.t), step):
            if traj.t[k] > traj.impact_time - lead:
                break
            pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(traj.q[k]))
            M = data.oMf[leg.sole_id]
            p = np.asarray(M.rotation).T @ (sc.ball_centre - np.asarray(M.translation))
            gap = min(gap, float(np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0))) - sc.ball.radius)
        return gap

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


def interval_speed(v0, a0, a1, h, sigma):
    """The collocation's speed at the fraction ``sigma`` of an interval of length ``h`` (numbers or
    CasADi): the acceleration linear from a0 to a1, integrated from v0 (the trapezoidal
    transcription's interpolant, as ``KickOCP._resample`` samples it)."""
    return v0 + h * (sigma * a0 + sigma ** 2 / 2 * (a1 - a0))


def within_limits(robot, trajectory) -> bool:
    """The 1 kHz motion inside every actuator's envelope (to ENVELOPE_TOL of stall, the audit's
    tolerance) and every joint's range: the check the audit (evaluate.audit) makes, from the same
    task model."""
    from kickverify.task.actuator import actuators_of

    acts, actuation = actuators_of(robot, trajectory.joint_names)  # the kicking leg, or both legs
    cols = [robot.index(n) for n in trajectory.joint_names]
    model = ActuatorModel.of(acts, actuation)
    tau, speed = model.torques(trajectory.tau), model.speeds(trajectory.v)
    for k in range(len(model.names)):
        if envelope_excess(tau[:, k], model.stall[k], model.no_load[k], speed[:, k]) > ENVELOPE_TOL:
            return False
    return bool(np.all(trajectory.q >= robot.lower[cols] - 1e-9) and np.all(trajectory.q <= robot.upper[cols] + 1e-9))


def solve_refined(robot, spec, objective="foot-speed", knots=100, warm=None, progress=None, problems=None,
                  problem_class=None, max_knots=MAX_KNOTS, **options) -> OcpSolution:
    """Solve, then double the knots (warm-started from the last solution) while the relative
    forward-simulation defect exceeds REFINE_TOL or the 1 kHz motion leaves the limits between
    knots, up to MAX_KNOTS intervals. A refined problem that does not converge leaves the last
    converged optimum, its ``stats.refinement_failed`` saying why (its defect and limits as measured). ``problems``: a dict (knots -> KickOCP) shared by calls for
    the same robot, spec and objective, so that other starts reuse the built NLP. ``problem_class``:
    KickOCP (default) or a problem derived from it (ocp.standing.StandingKickOCP)."""
    problem_class = problem_class or KickOCP
    refinements = 0
    problems = {} if problems is None else problems
    last = None
    while True:
        if knots not in problems:
            problems[knots] = problem_class(robot, spec, objective, knots=knots, **options)
        try:
            sol = problems[knots].solve(warm, progress=progress)
        except InfeasibleKickError as exc:
            if last is None:
                raise
            # the coarser problem converged, its refinement did not (3-D +-45 deg: 1020 IPOPT iterations
            # at 200 intervals within 240 s of CPU): that optimum, saying so, rather than none
            last.stats.refinement_failed = f"{knots} intervals: {exc}"
            if progress:
                progress(f"refining to {knots} intervals did not converge ({exc}); keeping the {knots // 2}-interval "
                         f"optimum (relative interval defect {last.stats.relative_integration_defect:.3f})")
            return last
        sol.stats.refinements = refinements
        ok = sol.stats.relative_integration_defect <= REFINE_TOL and within_limits(robot, sol.trajectory)
        if ok or 2 * knots > max_knots:
            return sol
        if progress:
            progress(f"refining: relative interval defect {sol.stats.relative_integration_defect:.3f}, "
                     f"{knots} -> {2 * knots} intervals")
        knots *= 2
        warm = sol.trajectory
        last = sol
        refinements += 1
