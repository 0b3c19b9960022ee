"""Benchmark: kickverify's solvers against Crocoddyl's BoxFDDP on one kick.

Not a test. Crocoddyl (``pip install crocoddyl==3.2.1``, the ``bench`` extra) is needed only here.

**Crocoddyl needs its own interpreter.** The PyPI wheel libcrocoddyl 3.2.1 was compiled against
libpinocchio 4.0.0 but declares an unpinned ``libpinocchio``: beside this project's pin 4.1.0 it
imports, then computes wrong dynamics (its ABA drops gravity: 98 rad/s² off on the G1), wrong
frame placements, and segfaults in the frame-velocity residual. With pin 4.0.0 it agrees with
Pinocchio to the last bit. So the Crocoddyl half runs in a second venv (``--crocoddyl-python``,
with ``pin==4.0.0 crocoddyl==3.2.1``); this script checks Crocoddyl's ABA and frame placement
against numeric Pinocchio before timing it and refuses a broken pair. The model crosses between
the interpreters as plain numbers (joint axes, placements, inertias, armature, the contact
frame): Pinocchio 4.0's text format does not read 4.1's. The rebuilt model is checked against
kickverify's own at 1e-10 before anything runs.

The problem (one problem both can express; read top to bottom, Crocoddyl's recipe order):

- **State**: the Unitree G1's right leg as a fixed-base Pinocchio model, trunk and support leg
  locked at the stance (``load_robot("examples/g1.toml").leg_model().pin_model``: 6 revolute
  joints, rotor inertia as ``model.armature``); x = (q, v) ∈ R¹². The G1 leg has no coupled
  joints (C = I). The NimbRo-OP2X leg is *not* used: its parallelogram couplings (q_tree = C q)
  cannot be written as a Crocoddyl ``StateMultibody``, whose coordinates are the tree's own.
- **Actuation**: full, u = τ ∈ R⁶ (N m), box |τ_i| ≤ τ_s,i (the stall torques 88, 139, 88, 139,
  35, 35 N m) as the action models' control bounds, which BoxFDDP enforces by clamping.
- **Dynamics**: forward dynamics a = ABA(q, v, τ) and Crocoddyl's ``IntegratedActionModelEuler``,
  a symplectic Euler step (checked in its 3.2.1 source, ``core/integrator/euler.hxx``):
  v_{k+1} = v_k + Δt a_k, q_{k+1} = q_k + Δt v_{k+1}.
- **Horizon**: T = 0.4 s, N = 100 intervals, Δt = 4 ms; x_0 = (q_stance, 0) fixed.
- **Costs** (Crocoddyl's conventions: a quadratic activation is ½‖r‖², a running cost is
  multiplied by Δt, the terminal cost is not)::

      J = Σ_{k=0}^{N-1} Δt [ ½ w_x ‖x_k − x_s‖² + ½ w_u ‖u_k‖² ]
          + ½ w_p ‖p_toe(q_N) − p_ball‖² + ½ w_v ‖v_toe(q_N, v_N) − (v_target, 0, 0)‖²

  x_s = (q_stance, 0); p_toe, v_toe: position and linear velocity (LOCAL_WORLD_ALIGNED) of the
  contact frame ``right_toe``; p_ball: the point of the ball (radius 0.11 m, centre 0.20 m ahead
  of the stance toe, on the floor: ``examples/g1_spec.toml``) nearest to the stance toe;
  v_target = 3 m/s along the kick direction x. Weights below (``WEIGHTS``).

Both solvers start from the same guess: the stance held by the gravity torque at every knot
(a dynamically feasible rollout).

- **Crocoddyl**: ``DifferentialActionModelFreeFwdDynamics`` + ``IntegratedActionModelEuler``,
  ``ShootingProblem``, ``SolverBoxFDDP``; stops when the rollout is feasible and the expected cost
  reduction |d₁ + ½ d₂| < ``th_stop``.
- **kickverify**: the same costs written in CasADi with the Pinocchio→CasADi bridge
  (``CasadiDynamics.aba()``, ``.frame_placement``, ``.frame_velocity``), multiple shooting with the
  same Euler step (decision variables x_0..x_N, u_0..u_{N−1}; equality constraints
  x_{k+1} = F(x_k, u_k); |u| ≤ τ_s as variable bounds), IPOPT with the exact Hessian. IPOPT
  solves the constrained problem to its tolerance; FDDP may stop earlier at its threshold.
  Default variant ``fatrop`` (``_solve_fatrop``): the implicit-RNEA form in stages for Fatrop,
  one SX stage function called per stage (the generated C stays small), compiled once by
  ``kickverify.ocp.cache`` and a Gauss-Newton Hessian (``--hessian gn``, ``_gauss_newton_hessian``).

Default kickverify solver since 2026-12-24: ``--variant ddp``, kickverify's own box-constrained
FDDP (``kickverify.ocp.ddp``: C++ over Pinocchio's analytic derivatives, ``kickverify.ocp._ddp``),
from the same guess and stopped by the same ``th_stop`` as Crocoddyl's. The CasADi transcriptions
below stay as variants.

The two solutions are compared with ONE numeric evaluation (NumPy + Pinocchio, neither solver's
code): the cost J, the largest dynamics defect ‖x_{k+1} − F(x_k, u_k)‖_∞ with ``pinocchio.aba``,
and the largest torque-box violation. Each solver runs in its own subprocess (so the peak
resident memory is its own); each run builds its problem from the model afresh, and build and
solve times are reported separately.

    python3 -m venv .venv-crocoddyl && .venv-crocoddyl/bin/pip install pin==4.0.0 crocoddyl==3.2.1
    .venv/bin/python bench/bench_crocoddyl.py --crocoddyl-python .venv-crocoddyl/bin/python \
        [--runs 5] [--variant ddp|sx|map|rnea|fatrop] [--jit] [--hessian exact|gn] [--tol 1e-8]

The fastest kickverify variant: ``--variant ddp`` (the default). Of the NLP transcriptions,
``--variant fatrop --jit --hessian gn`` (Fatrop on the stage form, functions compiled once by
kickverify's compile cache, Gauss-Newton Hessian).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

import numpy as np

HORIZON = 0.4            #: s
KNOTS = 100              #: intervals: Δt = 4 ms
V_TARGET = 3.0           #: m/s along x at the end of the horizon
WEIGHTS = dict(x=1e-1,   #: ½ w_x ‖x − x_s‖² per second (rad², rad²/s²)
               u=1e-3,   #: ½ w_u ‖τ‖² per second (N² m²)
               p=1e4,    #: ½ w_p ‖p − p_ball‖² terminal (m²)
               v=1e2)    #: ½ w_v ‖v − v_target‖² terminal (m²/s²)
TH_STOP = 1e-9           #: Crocoddyl's default threshold on the expected cost reduction
MAXITER = 1000


@dataclass
class Problem:
    model: object          #: pinocchio.Model, fixed-base leg
    contact: str
    contact_id: int
    dt: float
    N: int
    x0: np.ndarray
    x_stance: np.ndarray
    u_lb: np.ndarray
    u_ub: np.ndarray
    u_guess: np.ndarray    #: gravity torque at the stance
    p_ball: np.ndarray
    v_ref: np.ndarray      #: (v_target, 0, 0)
    w: dict


def pose(horizon=HORIZON, knots=KNOTS, v_target=V_TARGET, weights=WEIGHTS) -> tuple[Problem, dict]:
    """The problem from kickverify's G1 leg, and the same as plain numbers (``to_numbers``)."""
    import pinocchio as pin

    from kickverify.robot import load_robot
    from kickverify.spec import load_spec

    leg = load_robot("examples/g1.toml").leg_model()
    spec = load_spec("examples/g1_spec.toml")
    if not np.allclose(leg.coupling, np.eye(leg.nq)):
        raise SystemExit("the leg has coupled joints: Crocoddyl's state cannot express them")
    model = leg.pin_model
    data = model.createData()
    q_s = leg.q_stance.copy()
    pin.framesForwardKinematics(model, data, q_s)
    floor = float(data.oMf[leg.sole_id].translation[2])
    toe0 = data.oMf[leg.contact_id].translation.copy()
    centre = np.array([toe0[0] + spec.ball_distance, toe0[1] + spec.ball_lateral, floor + spec.ball_radius])
    p_ball = centre + spec.ball_radius * (toe0 - centre) / np.linalg.norm(toe0 - centre)
    stall = np.array([a.stall_torque for a in leg.actuators])
    x_s = np.concatenate([q_s, np.zeros(model.nv)])
    numbers = dict(model=model_to_numbers(model, leg.contact), contact=leg.contact, dt=horizon / knots, N=knots,
                   x0=x_s.tolist(), x_stance=x_s.tolist(), u_lb=(-stall).tolist(), u_ub=stall.tolist(),
                   u_guess=pin.rnea(model, data, q_s, np.zeros(model.nv), np.zeros(model.nv)).tolist(),
                   p_ball=p_ball.tolist(), v_ref=[v_target, 0.0, 0.0], w=dict(weights))
    prob = from_numbers(numbers)
    _check_same_model(model, prob.model, leg.contact)
    return prob, numbers


def model_to_numbers(model, frame: str) -> dict:
    """A fixed-base chain of revolute joints and one operational frame, as plain numbers."""
    import pinocchio as pin

    joints = []
    for j in range(1, model.njoints):
        jm, name = model.joints[j], model.joints[j].shortname()
        axes = {"JointModelRX": [1, 0, 0], "JointModelRY": [0, 1, 0], "JointModelRZ": [0, 0, 1]}
        if name == "JointModelRevoluteUnaligned":
            axis = list(jm.axis)
        elif name in axes:
            axis = axes[name]
        else:
            raise SystemExit(f"joint {model.names[j]} is a {name}: only revolute joints are handed over")
        I = model.inertias[j]
        M = model.jointPlacements[j]
        joints.append(dict(name=model.names[j], parent=int(model.parents[j]), axis=axis,
                           rotation=M.rotation.tolist(), translation=M.translation.tolist(), mass=float(I.mass),
                           lever=I.lever.tolist(), inertia=I.inertia.tolist()))
    f = model.frames[model.getFrameId(frame)]
    return dict(joints=joints, armature=list(model.armature), gravity=list(model.gravity.linear),
                lower=list(model.lowerPositionLimit), upper=list(model.upperPositionLimit),
                effort=list(model.effortLimit), velocity=list(model.velocityLimit),
                frame=dict(name=frame, parent=int(f.parentJoint), rotation=f.placement.rotation.tolist(),
                           translation=f.placement.translation.tolist()))


def model_from_numbers(d: dict):
    import pinocchio as pin

    model = pin.Model()
    for j in d["joints"]:
        axis = np.array(j["axis"], float)
        kinds = {(1, 0, 0): pin.JointModelRX, (0, 1, 0): pin.JointModelRY, (0, 0, 1): pin.JointModelRZ}
        key = tuple(int(a) for a in axis) if np.allclose(axis, np.round(axis)) else None
        jm = kinds[key]() if key in kinds else pin.JointModelRevoluteUnaligned(axis)
        placement = pin.SE3(np.array(j["rotation"]), np.array(j["translation"]))
        jid = model.addJoint(j["parent"], jm, placement, j["name"])
        model.appendBodyToJoint(jid, pin.Inertia(j["mass"], np.array(j["lever"]), np.array(j["inertia"])), pin.SE3.Identity())
    model.armature[:] = d["armature"]
    model.lowerPositionLimit[:], model.upperPositionLimit[:] = d["lower"], d["upper"]
    model.effortLimit[:], model.velocityLimit[:] = d["effort"], d["velocity"]
    model.gravity = pin.Motion(np.array(d["gravity"]), np.zeros(3))
    f = d["frame"]
    model.addFrame(pin.Frame(f["name"], f["parent"], pin.SE3(np.array(f["rotation"]), np.array(f["translation"])),
                             pin.FrameType.OP_FRAME))
    return model


def from_numbers(d: dict) -> Problem:
    model = model_from_numbers(d["model"])
    a = {k: np.array(d[k], float) for k in ("x0", "x_stance", "u_lb", "u_ub", "u_guess", "p_ball", "v_ref")}
    return Problem(model=model, contact=d["contact"], contact_id=int(model.getFrameId(d["contact"])), dt=float(d["dt"]),
                   N=int(d["N"]), w=dict(d["w"]), **a)


def reach_problem(prob: Problem):
    """The same problem as kickverify.ocp.ddp's ReachProblem (its box-constrained FDDP)."""
    from kickverify.ocp.ddp import ReachProblem

    return ReachProblem(model=prob.model, frame_id=prob.contact_id, dt=prob.dt, N=prob.N, x0=prob.x0,
                        x_ref=prob.x_stance, u_lb=prob.u_lb, u_ub=prob.u_ub, w_x=prob.w["x"], w_u=prob.w["u"],
                        w_p=prob.w["p"], w_v=prob.w["v"], p_target=prob.p_ball, v_target=prob.v_ref)


def solve_ddp(prob: Problem, th_stop=TH_STOP, maxiter=MAXITER, python=False) -> dict:
    """kickverify's box-constrained FDDP (kickverify.ocp.ddp: C++ over Pinocchio's analytic
    derivatives), from the same guess as Crocoddyl's, stopped by the same threshold."""
    from kickverify.ocp import ddp

    t0 = time.perf_counter()
    rp = reach_problem(prob)
    xs = np.tile(prob.x0, (prob.N + 1, 1))
    us = np.tile(prob.u_guess, (prob.N, 1))
    if not python:
        solver = ddp.compiled_solver(rp)
        build = time.perf_counter() - t0
        t1 = time.perf_counter()
        out = solver.solve(xs, us, maxiter, th_stop)
        solve = time.perf_counter() - t1
        X, U, cost, it, ok = out["xs"], out["us"], out["cost"], out["iterations"], out["converged"]
    else:
        build = time.perf_counter() - t0
        t1 = time.perf_counter()
        r = ddp.solve(rp, xs, us, max_iter=maxiter, th_stop=th_stop, python=True)
        solve = time.perf_counter() - t1
        X, U, cost, it, ok = r.xs, r.us, r.cost, r.iterations, r.converged
    return dict(X=np.asarray(X), U=np.asarray(U), build_s=build, solve_s=solve, iterations=int(it), converged=bool(ok),
                solver_cost=float(cost), status="converged" if ok else "maxiter/stalled")


def _states(model, count=5, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield 0.5 * rng.normal(size=model.nq), rng.normal(size=model.nv), 20 * rng.normal(size=model.nv)


def _check_same_model(original, rebuilt, frame: str) -> None:
    import pinocchio as pin

    d0, d1 = original.createData(), rebuilt.createData()
    f0, f1 = original.getFrameId(frame), rebuilt.getFrameId(frame)
    err = 0.0
    for q, v, tau in _states(original):
        err = max(err, float(np.abs(pin.aba(original, d0, q, v, tau) - pin.aba(rebuilt, d1, q, v, tau)).max()))
        pin.framesForwardKinematics(original, d0, q)
        pin.framesForwardKinematics(rebuilt, d1, q)
        err = max(err, float(np.abs(d0.oMf[f0].homogeneous - d1.oMf[f1].homogeneous).max()))
    if err > 1e-10:
        raise SystemExit(f"the model rebuilt from numbers differs from kickverify's by {err:.1e}")


def check_crocoddyl(prob: Problem) -> None:
    """Crocoddyl's ABA and frame translation against numeric Pinocchio (catches an ABI mismatch)."""
    import crocoddyl
    import pinocchio as pin

    model, data = prob.model, prob.model.createData()
    state = crocoddyl.StateMultibody(model)
    act = crocoddyl.ActuationModelFull(state)
    costs = crocoddyl.CostModelSum(state, act.nu)
    costs.addCost("p", crocoddyl.CostModelResidual(
        state, crocoddyl.ResidualModelFrameTranslation(state, prob.contact_id, np.zeros(3), act.nu)), 2.0)
    dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, act, costs)
    dd = dam.createData()
    err = 0.0
    for q, v, tau in _states(model, seed=1):
        dam.calc(dd, np.concatenate([q, v]), tau)
        pin.framesForwardKinematics(model, data, q)
        err = max(err, float(np.abs(dd.xout - pin.aba(model, data, q, v, tau)).max()),
                  abs(dd.cost - float(np.sum(data.oMf[prob.contact_id].translation ** 2))))
    if err > 1e-8:
        raise SystemExit(
            f"crocoddyl {crocoddyl.__version__} with pin {pin.__version__} disagrees with numeric Pinocchio by "
            f"{err:.1e} (ABA / frame placement): a binary mismatch (libcrocoddyl 3.2.1 is built against "
            f"libpinocchio 4.0.0). Give --crocoddyl-python an interpreter with pin==4.0.0 crocoddyl==3.2.1.")


# ------------------------------------------------------------------ the one numeric evaluation
def euler_step(prob, data, x, u):
    import pinocchio as pin

    nq = prob.model.nq
    q, v = x[:nq], x[nq:]
    a = pin.aba(prob.model, data, q, v, u)
    v1 = v + prob.dt * a
    return np.concatenate([q + prob.dt * v1, v1])


def evaluate(prob: Problem, X: np.ndarray, U: np.ndarray) -> dict:
    """Cost, dynamics defect and torque-box violation of (X: (N+1) × 12, U: N × 6), numerically."""
    import pinocchio as pin

    model, data, w, nq = prob.model, prob.model.createData(), prob.w, prob.model.nq
    running = sum(prob.dt * (0.5 * w["x"] * np.sum((X[k] - prob.x_stance) ** 2) + 0.5 * w["u"] * np.sum(U[k] ** 2))
                  for k in range(prob.N))
    qN, vN = X[-1, :nq], X[-1, nq:]
    pin.forwardKinematics(model, data, qN, vN)
    pin.updateFramePlacements(model, data)
    p = data.oMf[prob.contact_id].translation
    vel = pin.getFrameVelocity(model, data, prob.contact_id, pin.LOCAL_WORLD_ALIGNED).linear
    reach = 0.5 * w["p"] * np.sum((p - prob.p_ball) ** 2)
    speed = 0.5 * w["v"] * np.sum((vel - prob.v_ref) ** 2)
    defect = max(float(np.abs(X[k + 1] - euler_step(prob, data, X[k], U[k])).max()) for k in range(prob.N))
    defect = max(defect, float(np.abs(X[0] - prob.x0).max()))
    box = float(max(np.max(U - prob.u_ub), np.max(prob.u_lb - U), 0.0))
    return dict(cost=running + reach + speed, running=running, reach=reach, speed=speed,
                toe_error_m=float(np.linalg.norm(p - prob.p_ball)), toe_velocity=vel.tolist(),
                max_defect=defect, box_violation=box,
                saturated=int(np.sum(np.isclose(np.abs(U), prob.u_ub, rtol=0, atol=1e-3 * prob.u_ub))))


# ------------------------------------------------------------------ Crocoddyl
def solve_crocoddyl(prob: Problem, th_stop=TH_STOP, maxiter=MAXITER) -> dict:
    import crocoddyl
    import pinocchio as pin

    t0 = time.perf_counter()
    state = crocoddyl.StateMultibody(prob.model)
    actuation = crocoddyl.ActuationModelFull(state)
    nu = actuation.nu
    running = crocoddyl.CostModelSum(state, nu)
    running.addCost("x_reg", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelState(state, prob.x_stance, nu)),
                    prob.w["x"])
    running.addCost("u_reg", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)), prob.w["u"])
    terminal = crocoddyl.CostModelSum(state, nu)
    terminal.addCost("reach", crocoddyl.CostModelResidual(
        state, crocoddyl.ResidualModelFrameTranslation(state, prob.contact_id, prob.p_ball, nu)), prob.w["p"])
    linear_only = crocoddyl.ActivationModelWeightedQuad(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]))
    terminal.addCost("speed", crocoddyl.CostModelResidual(state, linear_only, crocoddyl.ResidualModelFrameVelocity(
        state, prob.contact_id, pin.Motion(prob.v_ref, np.zeros(3)), pin.LOCAL_WORLD_ALIGNED, nu)), prob.w["v"])
    dam_run = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, running)
    dam_term = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, terminal)
    run_model = crocoddyl.IntegratedActionModelEuler(dam_run, prob.dt)
    run_model.u_lb, run_model.u_ub = prob.u_lb.copy(), prob.u_ub.copy()
    term_model = crocoddyl.IntegratedActionModelEuler(dam_term, 0.0)
    problem = crocoddyl.ShootingProblem(prob.x0.copy(), [run_model] * prob.N, term_model)
    solver = crocoddyl.SolverBoxFDDP(problem)
    solver.th_stop = th_stop
    xs = [prob.x0.copy() for _ in range(prob.N + 1)]
    us = [prob.u_guess.copy() for _ in range(prob.N)]
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    converged = solver.solve(xs, us, maxiter, False)
    solve = time.perf_counter() - t1
    return dict(X=np.array(solver.xs), U=np.array(solver.us), build_s=build, solve_s=solve,
                iterations=int(solver.iter), converged=bool(converged), solver_cost=float(solver.cost),
                status="converged" if converged else "maxiter/stalled", stop=float(solver.stop))


# ------------------------------------------------------------------ kickverify (CasADi + IPOPT)
def casadi_functions(prob: Problem, dyn=None):
    """(rnea, toe placement, toe velocity, running cost ℓ(x, u), terminal cost ℓ_T(x)) of the
    bench problem as CasADi functions through kickverify's Pinocchio bridge."""
    import casadi as ca

    from kickverify.ocp.bridge import CasadiDynamics

    model, dt, w = prob.model, prob.dt, prob.w
    nq, nv = model.nq, model.nv
    dyn = dyn or CasadiDynamics(model)
    rnea = dyn.rnea()
    place = dyn.frame_placement(prob.contact)
    vel = dyn.frame_velocity(prob.contact, "LOCAL_WORLD_ALIGNED")
    x, u = ca.SX.sym("x", nq + nv), ca.SX.sym("u", nv)
    ell = ca.Function("ell", [x, u], [dt * (0.5 * w["x"] * ca.sumsqr(x - prob.x_stance) + 0.5 * w["u"] * ca.sumsqr(u))])
    p, _ = place(x[:nq])
    vlin, _ = vel(x[:nq], x[nq:])
    ell_T = ca.Function("ell_T", [x], [0.5 * w["p"] * ca.sumsqr(p - prob.p_ball) + 0.5 * w["v"] * ca.sumsqr(vlin - prob.v_ref)])
    return rnea, place, vel, ell, ell_T


def solve_casadi(prob: Problem, tol=1e-8, variant="sx", linear_solver="mumps", extra=None, jit=False,
                 hessian="exact", jacobian="templates") -> dict:
    """Multiple shooting with the Euler step, IPOPT exact Hessian.

    variant ``sx``: every expression in SX (the bridge's ``aba`` inlined at each knot);
    ``map``: one SX step function mapped over the knots in an MX graph (smaller graph, calls);
    ``rnea``: the same Euler step written implicitly, as kickverify's own OCP does: a_k is a
    decision variable too, with rnea(q_k, v_k, a_k) = u_k, v_{k+1} = v_k + Δt a_k,
    q_{k+1} = q_k + Δt v_{k+1} (the same feasible set and optimum; RNEA's second derivatives are
    far cheaper than ABA's). ``jit`` compiles the NLP's functions with the system C compiler
    (its compile time is part of the build time).
    """
    import casadi as ca

    from kickverify.ocp.bridge import CasadiDynamics

    t0 = time.perf_counter()
    model, N, dt, w = prob.model, prob.N, prob.dt, prob.w
    nq, nv = model.nq, model.nv
    nx, nu = nq + nv, nv
    dyn = CasadiDynamics(model)
    aba = dyn.aba()
    rnea, place, vel, ell, ell_T = casadi_functions(prob, dyn)
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    if variant != "fatrop":
        a = aba(x[:nq], x[nq:], u)
        v1 = x[nq:] + dt * a
        F = ca.Function("F", [x, u], [ca.vertcat(x[:nq] + dt * v1, v1)])
    # one decision vector, interleaved knot by knot (x_0, u_0, [a_0,] x_1, ..., x_N): a banded KKT matrix
    if variant == "fatrop":
        return _solve_fatrop(prob, tol, rnea, place, vel, ell, ell_T, t0, extra=extra, jit=jit, hessian=hessian,
                             jacobian=jacobian)
    na = nv if variant == "rnea" else 0
    ns = nx + nu + na
    Sym = ca.SX if variant in ("sx", "rnea") else ca.MX
    z = Sym.sym("z", ns * N + nx)
    W = ca.reshape(z[:ns * N], ns, N)
    X = ca.horzcat(W[:nx, :], z[ns * N:])
    U = W[nx:nx + nu, :]
    if variant == "sx":
        g = ca.vertcat(*[F(X[:, k], U[:, k]) - X[:, k + 1] for k in range(N)])
    elif variant == "map":
        g = ca.vec(F.map(N)(X[:, :N], U) - X[:, 1:])
    else:
        Acc = W[nx + nu:, :]
        gaps = []
        for k in range(N):
            q, v, a = X[:nq, k], X[nq:, k], Acc[:, k]
            v1 = v + dt * a
            gaps.append(ca.vertcat(rnea(q, v, a) - U[:, k], X[nq:, k + 1] - v1, X[:nq, k + 1] - q - dt * v1))
        g = ca.vertcat(*gaps)
    if variant == "map":
        f = ca.sum2(ell.map(N)(X[:, :N], U)) + ell_T(X[:, N])
    else:
        f = sum(ell(X[:, k], U[:, k]) for k in range(N)) + ell_T(X[:, N])
    free = np.full(na, -np.inf)
    lbz = np.concatenate([np.concatenate([np.full(nx, -np.inf), prob.u_lb, free]) for _ in range(N)] + [np.full(nx, -np.inf)])
    ubz = np.concatenate([np.concatenate([np.full(nx, np.inf), prob.u_ub, -free]) for _ in range(N)] + [np.full(nx, np.inf)])
    lbz[:nx] = ubz[:nx] = prob.x0
    z0 = np.concatenate([np.concatenate([prob.x0, prob.u_guess, np.zeros(na)]) for _ in range(N)] + [prob.x0])
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": tol,
            "ipopt.linear_solver": linear_solver, "ipopt.max_iter": 3000}
    if jit:
        opts.update({"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}})
    opts.update(extra or {})
    solver = ca.nlpsol("kick_bench", "ipopt", dict(x=z, f=f, g=g), opts)
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    sol = solver(x0=z0, lbx=lbz, ubx=ubz, lbg=0.0, ubg=0.0)
    solve = time.perf_counter() - t1
    st = solver.stats()
    zs = np.array(sol["x"]).ravel()
    Xs = np.stack([zs[k * ns: k * ns + nx] for k in range(N + 1)])
    Us = np.stack([zs[k * ns + nx: k * ns + nx + nu] for k in range(N)])
    timings = {k: float(v) for k, v in st.items() if k.startswith("t_wall_")}
    return dict(X=Xs, U=Us, build_s=build, solve_s=solve, iterations=int(st["iter_count"]),
                converged=bool(st["success"]), solver_cost=float(sol["f"]), status=str(st["return_status"]),
                timings=timings)


def fatrop_nlp(prob, rnea, ell, ell_T) -> dict:
    """The ``fatrop`` variant's NLP (MX): one stage as an SX function, called at every stage; the
    generated C holds the stage and its derivatives once (the SX-expanded NLP is 76 MB of C for 100
    stages). Stage order z = (x_0, w_0, x_1, ..., x_N); rows per stage: the gap, at stage 0 the
    initial state, then rnea(q, v, a) − u."""
    import casadi as ca

    model, N, dt = prob.model, prob.N, prob.dt
    nq, nv = model.nq, model.nv
    nx, nw = nq + nv, 2 * nv
    ns = nx + nw
    x, w, xn = ca.SX.sym("x", nx), ca.SX.sym("w", nw), ca.SX.sym("xn", nx)
    q, v, u, a = x[:nq], x[nq:], w[:nv], w[nv:]
    v1 = v + dt * a
    stage = ca.Function("stage", [x, w, xn], [xn - ca.vertcat(q + dt * v1, v1), rnea(q, v, a) - u, ell(x, u)])
    z = ca.MX.sym("z", N * ns + nx)
    X = [z[k * ns:k * ns + nx] for k in range(N + 1)]
    W = [z[k * ns + nx:(k + 1) * ns] for k in range(N)]
    g, f = [], 0
    for k in range(N):
        gap, path, cost = stage(X[k], W[k], X[k + 1])
        g += [gap]
        if k == 0:
            g += [X[0] - prob.x0]
        g += [path]
        f += cost
    f += ell_T(X[N])
    return dict(x=z, f=f, g=ca.vertcat(*g))


def _solve_fatrop(prob, tol, rnea, place, vel, ell, ell_T, t0, extra=None, jit=False, hessian="gn",
                  jacobian="templates") -> dict:
    """Variant ``fatrop``: the ``rnea`` transcription in Fatrop's stage form, solved by Fatrop
    (``casadi.nlpsol(..., "fatrop")``, exact Hessian, Riccati-based interior point).

    Stage k: state x_k = (q_k, v_k), control w_k = (u_k, a_k); gap rows first,
    x_{k+1} − (q_k + Δt (v_k + Δt a_k), v_k + Δt a_k), then the stage's rows
    rnea(q_k, v_k, a_k) − u_k = 0 (a row on the control: the Riccati recursion eliminates it) and,
    at stage 0, x_0 = x_0 given. The torque box stays a variable bound. ``jit``: the NLP functions
    compiled by kickverify's compile cache (``kickverify.ocp.cache``: generated C, gcc, a shared
    library reused by later runs; its first compile is part of the first build).

    ``jacobian`` (with ``jit``): ``templates``, the constraint Jacobian assembled from one stage's
    SX Jacobian mapped over the stages (``kickverify.ocp.templates``), or ``mx``: CasADi's MX
    Jacobian of the stage calls.

    ``hessian``: ``exact`` (CasADi's AD of the Lagrangian) or ``gn``: Gauss-Newton, the cost's
    residual Jacobians Jᵣᵀ Jᵣ with the constraints' curvature left out (what FDDP uses too). The
    KKT conditions Fatrop stops on are the exact ones (gradients and Jacobians are exact), so the
    optimum is the same; only the steps differ: the exact Hessian of this problem is indefinite
    (the λ-weighted curvature of RNEA and the terminal kinematics), Fatrop regularises it at every
    iteration and needs ~55 of them, the Gauss-Newton one is positive semidefinite.
    """
    import casadi as ca

    model, N, dt = prob.model, prob.N, prob.dt
    nq, nv = model.nq, model.nv
    nx, nw = nq + nv, 2 * nv
    ns = nx + nw

    n_g = N * (nx + nv) + nx
    ng = [nx + nv] + [nv] * (N - 1) + [0]
    opts = {"print_time": False, "structure_detection": "manual", "N": N, "nx": [nx] * (N + 1),
            "nu": [nw] * N + [0], "ng": ng, "equality": [True] * n_g,
            "fatrop": {"print_level": 0, "tol": tol, "max_iter": 3000, "mu_init": 1e-6}}
    for key, value in (extra or {}).items():
        if key.startswith("fatrop."):
            opts["fatrop"][key[7:]] = value
        else:
            opts[key] = value
    cache_info = {}
    if hessian == "gn" and not jit:
        raise SystemExit("--hessian gn needs --jit (the Gauss-Newton Hessian enters through the compiled library)")
    if jit:
        from kickverify.ocp.cache import compiled_nlpsol

        def build():  # only on a cache miss: a hit builds nothing
            nlp = fatrop_nlp(prob, rnea, ell, ell_T)
            override = {"nlp_hess_l": _gauss_newton_hessian(prob, nlp, place, vel, ns)} if hessian == "gn" else {}
            if jacobian == "templates":
                override["nlp_jac_g"] = _template_jacobian(prob, rnea, nlp)
            return nlp, None, None, override or None

        solver, info = compiled_nlpsol("croc_bench", "fatrop", build, opts,
                                       key=("bench_crocoddyl", _problem_key(prob), hessian, jacobian))
        cache_info = info.to_dict()
    else:
        solver = ca.nlpsol("croc_bench", "fatrop", fatrop_nlp(prob, rnea, ell, ell_T), opts)
    inf = np.full(nx, np.inf)
    lbz = np.concatenate([np.concatenate([-inf, prob.u_lb, np.full(nv, -np.inf)]) for _ in range(N)] + [-inf])
    ubz = np.concatenate([np.concatenate([inf, prob.u_ub, np.full(nv, np.inf)]) for _ in range(N)] + [inf])
    z0 = np.concatenate([np.concatenate([prob.x0, prob.u_guess, np.zeros(nv)]) for _ in range(N)] + [prob.x0])
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    sol = solver(x0=z0, lbx=lbz, ubx=ubz, lbg=0.0, ubg=0.0)
    solve = time.perf_counter() - t1
    st = solver.stats()
    zs = np.array(sol["x"]).ravel()
    Xs = np.stack([zs[k * ns: k * ns + nx] for k in range(N + 1)])
    Us = np.stack([zs[k * ns + nx: k * ns + nx + nv] for k in range(N)])
    timings = {k: float(v) for k, v in st.items() if k.startswith("t_wall_")}
    timings.update({"fatrop_" + k: float(v) for k, v in st.get("fatrop", {}).items() if k.endswith("_time")})
    return dict(X=Xs, U=Us, build_s=build, solve_s=solve, iterations=int(st["iter_count"]),
                converged=bool(st["success"]), solver_cost=float(sol["f"]),
                status="Solve_Succeeded" if st["success"] else f"Fatrop return flag {st['return_status']}",
                timings=timings, cache=cache_info)


def _template_jacobian(prob, rnea, nlp):
    """``nlp_jac_g`` for Fatrop from one stage's rows as a template (``kickverify.ocp.templates``):
    the rows x_{k+1} − F(x_k, w_k) and rnea(q_k, v_k, a_k) − u_k of stage k, and at stage 0 the
    initial state between them (fatrop_nlp's order), differentiated once and mapped over the stages;
    the same values as CasADi's Jacobian of the MX graph (tests/test_ocp_fatrop.py)."""
    import casadi as ca

    from kickverify.ocp.templates import TemplatedNLP

    model, N, dt = prob.model, prob.N, prob.dt
    nq, nv = model.nq, model.nv
    nx, nw = nq + nv, 2 * nv
    ns = nx + nw
    x, w, xn, par = ca.SX.sym("x", nx), ca.SX.sym("w", nw), ca.SX.sym("xn", nx), ca.SX.sym("p", 0)
    q, v, u, a = x[:nq], x[nq:], w[:nv], w[nv:]
    v1 = v + dt * a
    gap, path = xn - ca.vertcat(q + dt * v1, v1), rnea(q, v, a) - u
    z = ca.vertcat(x, w, xn)
    tn = TemplatedNLP(N * ns + nx)
    index = lambda k: list(range(k * ns, k * ns + ns + nx))  # noqa: E731  x_k, w_k, x_{k+1}
    tn.add_mapped(z, par, ca.vertcat(gap, x - prob.x0, path), 0.0, 0.0, np.array([index(0)]).T, np.zeros((0, 1)))
    tn.add_mapped(z, par, ca.vertcat(gap, path), 0.0, 0.0, np.array([index(k) for k in range(1, N)]).T,
                  np.zeros((0, N - 1)))
    tn.add_global(ca.SX.sym("zz", N * ns + nx), ca.SX(0, 1), [], [])
    _, fns = tn.functions()
    jac = fns["jac_g"]
    xs, ps = ca.MX.sym("x", nlp["x"].shape[0]), ca.MX.sym("p", 0)
    g, J = jac(xs, ps)
    return ca.Function("nlp_jac_g", [xs, ps], [g, J], ["x", "p"], ["g", "jac_g_x"])


def _gauss_newton_hessian(prob, nlp, place, vel, ns):
    """``nlp_hess_l`` for Fatrop with the Gauss-Newton Hessian of the bench cost (module
    docstring): per running stage the constant ½ Δt w_x ‖x − x_s‖² + ½ Δt w_u ‖u‖² curvature
    Δt w_x I, Δt w_u I; at the end J_Tᵀ J_T of the terminal residual
    (√w_p (p_toe − p_ball), √w_v (v_toe − v_ref)); the gradient of the Lagrangian is exact."""
    import casadi as ca

    model, N, dt, w = prob.model, prob.N, prob.dt, prob.w
    nq, nv = model.nq, model.nv
    nx = nq + nv
    z = nlp["x"]
    lam_f, lam_g, p = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", nlp["g"].shape[0]), ca.MX.sym("p", 0)
    grad = ca.gradient(lam_f * nlp["f"] + ca.dot(lam_g, nlp["g"]), z)
    x = ca.SX.sym("x", nx)
    pt, _ = place(x[:nq])
    vt, _ = vel(x[:nq], x[nq:])
    r = ca.vertcat(np.sqrt(w["p"]) * (pt - prob.p_ball), np.sqrt(w["v"]) * (vt - prob.v_ref))
    J = ca.jacobian(r, x)
    term = ca.Function("gn_terminal", [x], [ca.mtimes(J.T, J)])
    run = np.diag(np.concatenate([np.full(nx, dt * w["x"]), np.full(nv, dt * w["u"]), np.zeros(ns - nx - nv)]))
    blocks = [ca.MX(ca.DM(run)) for _ in range(N)] + [term(z[N * ns:])]
    H = lam_f * ca.diagcat(*blocks)
    # the pattern Fatrop expects: symmetric, inside the stage blocks; keep the block-diagonal
    # pattern dense so that it never changes with the values
    pattern = ca.Sparsity(0, 0)
    for k in range(N):
        pattern = ca.diagcat(pattern, ca.Sparsity.dense(ns, ns))
    pattern = ca.diagcat(pattern, ca.Sparsity.dense(nx, nx))
    H = ca.project(H, pattern)
    return ca.Function("nlp_hess_l", [z, p, lam_f, lam_g], [grad, H], ["x", "p", "lam_f", "lam_g"],
                       ["grad_gamma_x", "hess_gamma_x_x"])


def _problem_key(prob) -> str:
    """A hash of everything the bench problem's NLP is built from (the compile cache's key)."""
    import hashlib

    h = hashlib.sha256()
    for a in (prob.x0, prob.x_stance, prob.u_lb, prob.u_ub, prob.p_ball, prob.v_ref):
        h.update(np.ascontiguousarray(a, float).tobytes())
    h.update(repr((prob.dt, prob.N, sorted(prob.w.items()), prob.contact)).encode())
    h.update(prob.model.saveToString().encode())
    return h.hexdigest()


# ------------------------------------------------------------------ workers and the table
def _worker(args) -> None:
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    with open(args.problem) as fh:
        prob = from_numbers(json.load(fh))
    if args.worker == "crocoddyl":
        check_crocoddyl(prob)
    rss_model = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    runs = []
    for _ in range(args.runs):
        if args.worker == "crocoddyl":
            r = solve_crocoddyl(prob, th_stop=args.th_stop)
        elif args.variant == "ddp":
            r = solve_ddp(prob, th_stop=args.th_stop)
        else:
            extra = json.loads(args.ipopt) if args.ipopt else None
            r = solve_casadi(prob, tol=args.tol, variant=args.variant, linear_solver=args.linear_solver, extra=extra,
                             jit=args.jit, hessian=args.hessian, jacobian=args.jacobian)
        runs.append(r)
    last = runs[-1]
    np.savez(args.out + ".npz", X=last["X"], U=last["U"])
    summary = {k: v for k, v in last.items() if k not in ("X", "U")}
    import pinocchio

    summary.update(build_s=[r["build_s"] for r in runs], solve_s=[r["solve_s"] for r in runs],
                   iterations=[r["iterations"] for r in runs],
                   timings=[r.get("timings", {}) for r in runs], pin=pinocchio.__version__,
                   rss_start_mib=rss0, rss_model_mib=rss_model,
                   rss_peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    if args.worker == "crocoddyl":
        import crocoddyl

        summary["crocoddyl"] = crocoddyl.__version__
    with open(args.out + ".json", "w") as fh:
        json.dump(summary, fh)


def _run_worker(name, args, tmp, problem_file) -> tuple[dict, np.ndarray, np.ndarray]:
    out = os.path.join(tmp, name)
    python = args.crocoddyl_python if name == "crocoddyl" else sys.executable
    cmd = [python, os.path.abspath(__file__), "--worker", name, "--problem", problem_file, "--out", out,
           "--runs", str(args.runs), "--tol", repr(args.tol), "--th-stop", repr(args.th_stop),
           "--variant", args.variant, "--linear-solver", args.linear_solver, "--hessian", args.hessian,
           "--jacobian", args.jacobian]
    if args.ipopt:
        cmd += ["--ipopt", args.ipopt]
    cmd += ["--jit"] if args.jit else ["--no-jit"]
    rc = subprocess.run(cmd, cwd=tmp).returncode
    if rc != 0:
        hint = ("; crocoddyl 3.2.1 works with pin 4.0.0 only (beside pin 4.1.0 it computes wrong dynamics or "
                "segfaults): give --crocoddyl-python a venv with pin==4.0.0 crocoddyl==3.2.1 (bench/README.md)"
                if name == "crocoddyl" else "")
        raise SystemExit(f"the {name} worker ({python}) failed with return code {rc}{hint}")
    with open(out + ".json") as fh:
        summary = json.load(fh)
    z = np.load(out + ".npz")
    return summary, z["X"], z["U"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5, help="solves per worker process")
    p.add_argument("--rounds", type=int, default=3,
                   help="worker processes per solver, alternating with the other's (the runs are pooled)")
    p.add_argument("--tol", type=float, default=None,
                   help="IPOPT/Fatrop tol (default 1e-8; fatrop 1e-6: the same cost to 1e-9, 18 instead of 26 iterations)")
    p.add_argument("--th-stop", type=float, default=TH_STOP, help="Crocoddyl th_stop")
    p.add_argument("--variant", choices=("sx", "map", "rnea", "fatrop", "ddp"), default="ddp",
                   help="kickverify solver: ddp (kickverify.ocp.ddp, box-constrained FDDP in C++ over Pinocchio's "
                        "analytic derivatives, the default), or IPOPT/Fatrop on a CasADi transcription: sx (ABA "
                        "inlined), map (ABA step mapped, MX), rnea (implicit), fatrop (rnea in stage form, Fatrop)")
    p.add_argument("--jit", action=argparse.BooleanOptionalAction, default=None,
                   help="compile the NLP functions with gcc (map: CasADi's jit; fatrop: kickverify's compile "
                        "cache); default: on for fatrop, off otherwise")
    p.add_argument("--hessian", choices=("exact", "gn"), default=None,
                   help="fatrop variant: exact Hessian of the Lagrangian, or gn (Gauss-Newton, needs --jit; "
                        "the default for fatrop)")
    p.add_argument("--jacobian", choices=("templates", "mx"), default="templates",
                   help="fatrop variant with --jit: the constraint Jacobian from one stage's SX Jacobian mapped "
                        "(kickverify.ocp.templates, default) or CasADi's MX Jacobian of the stage calls")
    p.add_argument("--v-target", type=float, default=V_TARGET, help="m/s")
    p.add_argument("--linear-solver", default="mumps")
    p.add_argument("--ipopt", default="", help='extra IPOPT/nlpsol options as JSON, e.g. \'{"ipopt.mu_strategy": "adaptive"}\'')
    p.add_argument("--crocoddyl-python", default=sys.executable,
                   help="interpreter with pin==4.0.0 crocoddyl==3.2.1 (default: this one)")
    p.add_argument("--worker", choices=("crocoddyl", "kickverify"), help=argparse.SUPPRESS)
    p.add_argument("--problem", help=argparse.SUPPRESS)
    p.add_argument("--out", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.tol is None:
        args.tol = 1e-6 if args.variant == "fatrop" else 1e-8
    if args.jit is None:
        args.jit = args.variant == "fatrop"
    if args.hessian is None:
        args.hessian = "gn" if args.variant == "fatrop" and args.jit else "exact"
    if args.worker:
        _worker(args)
        return

    # the workers run in a temporary directory and main() moves to the checkout: a relative
    # interpreter path (make's ".venv-crocoddyl/bin/python") is made absolute here, against the
    # directory it was given in (abspath, not realpath: a venv's python is a symlink that must stay
    # inside the venv)
    if os.sep in args.crocoddyl_python:
        args.crocoddyl_python = os.path.abspath(args.crocoddyl_python)
        if not os.path.exists(args.crocoddyl_python):
            raise SystemExit(f"--crocoddyl-python {args.crocoddyl_python}: no such interpreter; create it with "
                             "`python3 -m venv .venv-crocoddyl && .venv-crocoddyl/bin/pip install pin==4.0.0 crocoddyl==3.2.1`")
    os.chdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    prob, numbers = pose(v_target=args.v_target)
    with tempfile.TemporaryDirectory() as tmp:
        problem_file = os.path.join(tmp, "problem.json")
        with open(problem_file, "w") as fh:
            json.dump(numbers, fh)
        # the workers alternate, in turn first, for --rounds rounds: a shared machine's speed drifts
        # over seconds, and each side gets the same share of it; the runs of all rounds are pooled
        res = {}
        for r in range(args.rounds):
            for name in (("crocoddyl", "kickverify") if r % 2 == 0 else ("kickverify", "crocoddyl")):
                summary, X, U = _run_worker(name, args, tmp, problem_file)
                if name in res:
                    pooled = res[name][0]
                    for key in ("build_s", "solve_s", "iterations", "timings"):
                        pooled[key] = pooled[key] + summary[key]
                else:
                    res[name] = (summary, X, U)
    ev = {name: evaluate(prob, X, U) for name, (_, X, U) in res.items()}
    s = {name: r[0] for name, r in res.items()}
    med = {name: (statistics.median(s[name]["build_s"]), statistics.median(s[name]["solve_s"])) for name in s}
    print(f"G1 right leg, fixed base, T = {HORIZON} s, N = {KNOTS} (dt = {1e3 * prob.dt:.0f} ms), symplectic Euler, "
          f"|tau| <= stall, v_target = {args.v_target} m/s, weights {WEIGHTS}; {args.runs} runs x {args.rounds} "
          "alternating rounds each")
    if args.variant == "ddp":
        print(f"kickverify: box-constrained FDDP (kickverify.ocp.ddp, C++), th_stop {args.th_stop:g}; "
              f"Crocoddyl: BoxFDDP th_stop {args.th_stop:g}")
    else:
        print(f"kickverify: CasADi {args.variant}{' + jit' if args.jit else ''}, "
              f"{'Fatrop' if args.variant == 'fatrop' else 'IPOPT'} tol {args.tol:g}, linear solver {args.linear_solver}"
              f"{', ' + args.ipopt if args.ipopt else ''}; Crocoddyl: BoxFDDP th_stop {args.th_stop:g}")
    rows = [
        ("solve time, median (s)", lambda n: f"{med[n][1]:.4f}"),
        ("solve time, min/max (s)", lambda n: f"{min(s[n]['solve_s']):.4f}/{max(s[n]['solve_s']):.4f}"),
        ("build time, median (s)", lambda n: f"{med[n][0]:.4f}"),
        ("iterations", lambda n: f"{s[n]['iterations'][-1]}"),
        ("status", lambda n: s[n]["status"]),
        ("cost J (numeric)", lambda n: f"{ev[n]['cost']:.8f}"),
        ("  running / reach / speed", lambda n: f"{ev[n]['running']:.5f}/{ev[n]['reach']:.5f}/{ev[n]['speed']:.5f}"),
        ("cost reported by solver", lambda n: f"{s[n]['solver_cost']:.8f}"),
        ("toe error (mm)", lambda n: f"{1e3 * ev[n]['toe_error_m']:.2f}"),
        ("toe velocity (m/s)", lambda n: "(" + ", ".join(f"{c:.3f}" for c in ev[n]["toe_velocity"]) + ")"),
        ("max dynamics defect", lambda n: f"{ev[n]['max_defect']:.1e}"),
        ("torque-box violation (N m)", lambda n: f"{ev[n]['box_violation']:.1e}"),
        ("saturated torques (of 600)", lambda n: f"{ev[n]['saturated']}"),
        ("peak RSS (MiB)", lambda n: f"{s[n]['rss_peak_mib']:.0f} ({s[n]['rss_model_mib']:.0f} after loading the model)"),
    ]
    width = max(len(r[0]) for r in rows)
    solver_name = ("FDDP" if args.variant == "ddp" else
                   "Fatrop" + (", Gauss-Newton" if args.hessian == "gn" else "") if args.variant == "fatrop" else "IPOPT")
    print(f"{'':{width}}  {'kickverify (' + solver_name + ')':>26}  {'Crocoddyl (BoxFDDP)':>26}")
    for label, cell in rows:
        print(f"{label:{width}}  {cell('kickverify'):>26}  {cell('crocoddyl'):>26}")
    ratio_cost = ev["kickverify"]["cost"] / ev["crocoddyl"]["cost"]
    ratio_time = med["kickverify"][1] / med["crocoddyl"][1]
    ratio_total = sum(med["kickverify"]) / sum(med["crocoddyl"])
    print(f"cost ratio kickverify/Crocoddyl = {ratio_cost:.6f} (target: within 1 %: "
          f"{'ok' if abs(ratio_cost - 1) < 0.01 else 'MISSED'})")
    print(f"solve-time ratio kickverify/Crocoddyl = {ratio_time:.2f} (target <= 1: {'ok' if ratio_time <= 1 else 'MISSED'});"
          f" build + solve ratio = {ratio_total:.2f}")
    t = s["kickverify"]["timings"][-1]
    if t:
        print(f"{solver_name} time split (last run, s): " + ", ".join(
            f"{k[7:] if k.startswith('t_wall_') else k} {v:.4f}" for k, v in sorted(t.items())))
    cache_info = s["kickverify"].get("cache") or {}
    if cache_info:
        print(f"compile cache: {'hit' if cache_info.get('hit') else 'built'} on the last run (C generation "
              f"{cache_info.get('generate_s', 0):.2f} s, compiler {cache_info.get('compile_s', 0):.2f} s on a miss); "
              f"first build {s['kickverify']['build_s'][0]:.2f} s")


if __name__ == "__main__":
    main()
