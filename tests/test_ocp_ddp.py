"""The box-constrained FDDP (kickverify.ocp.ddp, issue 10): its box-QP against SciPy, its analytic
derivatives against finite differences, the compiled solver against the NumPy one step by step,
and its optimum of the peer benchmark's G1 problem against IPOPT's on the same NLP."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from kickverify.ocp import ddp

ROOT = Path(__file__).resolve().parents[1]


def _bench(monkeypatch):
    spec = importlib.util.spec_from_file_location("bench_crocoddyl", ROOT / "bench" / "bench_crocoddyl.py")
    bench = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "bench_crocoddyl", bench)  # its dataclasses look their module up
    spec.loader.exec_module(bench)
    return bench


@pytest.fixture()
def g1(monkeypatch):
    """(bench module, its G1 problem with 30 intervals, the same as a ReachProblem)."""
    monkeypatch.chdir(ROOT)
    bench = _bench(monkeypatch)
    prob, _ = bench.pose(knots=30)
    return bench, prob, bench.reach_problem(prob)


def test_box_qp_against_scipy():
    from scipy.optimize import minimize

    rng = np.random.default_rng(0)
    for _ in range(100):
        n = 6
        A = rng.normal(size=(n, n))
        H, g = A @ A.T + 0.1 * np.eye(n), rng.normal(size=n) * 3
        lb, ub = -rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n)
        x, free, _ = ddp.box_qp(H, g, lb, ub, np.zeros(n))
        ref = minimize(lambda z: 0.5 * z @ H @ z + g @ z, np.zeros(n), jac=lambda z: H @ z + g,
                       bounds=list(zip(lb, ub)), method="L-BFGS-B", options=dict(ftol=1e-15, gtol=1e-12))
        assert 0.5 * x @ H @ x + g @ x <= ref.fun + 1e-12
        assert np.all(x >= lb) and np.all(x <= ub)
        at_bound = np.isclose(x, lb) | np.isclose(x, ub)
        assert np.all(free | at_bound)


def test_derivatives_against_finite_differences(g1):
    """F_x, F_u of the Euler step and the terminal cost's gradient (exact) and Gauss-Newton
    Hessian (Rᵀ R of the weighted residuals), by central differences of numeric Pinocchio."""
    import pinocchio as pin

    _, prob, rp = g1
    m = ddp._Model(rp)
    rng = np.random.default_rng(1)
    n = rp.model.nq
    x = np.concatenate([rp.x0[:n] + 0.2 * rng.normal(size=n), rng.normal(size=n)])
    u = 10 * rng.normal(size=n)
    Fx, Fu = m.step_derivatives(x, u)
    h = 1e-6
    Fx_fd = np.column_stack([(m.step(x + h * e, u) - m.step(x - h * e, u)) / (2 * h) for e in np.eye(2 * n)])
    Fu_fd = np.column_stack([(m.step(x, u + h * e) - m.step(x, u - h * e)) / (2 * h) for e in np.eye(n)])
    assert np.abs(Fx - Fx_fd).max() < 1e-6 * max(1.0, np.abs(Fx).max())
    assert np.abs(Fu - Fu_fd).max() < 1e-6 * max(1.0, np.abs(Fu).max())
    _, Lx, Lxx = m.terminal(x, derivatives=True)
    Lx_fd = np.array([(m.terminal(x + h * e) - m.terminal(x - h * e)) / (2 * h) for e in np.eye(2 * n)])
    assert np.abs(Lx - Lx_fd).max() < 1e-5 * np.abs(Lx).max()

    def residuals(x):
        q, v = x[:n], x[n:]
        data = rp.model.createData()
        pin.forwardKinematics(rp.model, data, q, v)
        pin.updateFramePlacements(rp.model, data)
        rpos = data.oMf[rp.frame_id].translation - rp.p_target
        rvel = pin.getFrameVelocity(rp.model, data, rp.frame_id, pin.LOCAL_WORLD_ALIGNED).linear - rp.v_target
        return np.concatenate([np.sqrt(rp.w_p) * rpos, np.sqrt(rp.w_v) * rvel])

    R = np.column_stack([(residuals(x + h * e) - residuals(x - h * e)) / (2 * h) for e in np.eye(2 * n)])
    assert np.abs(Lxx - R.T @ R).max() < 1e-5 * np.abs(Lxx).max()


def test_compiled_pieces_and_iterates_are_the_numpy_ones(g1):
    """The C++ solver (kickverify.ocp._ddp) and the NumPy one: the same step, derivatives and
    terminal cost at a random state, and the same iterates (cost after every step, step lengths,
    the solution) on the 30-interval G1 problem."""
    _, prob, rp = g1
    cpp = ddp.compiled_solver(rp)
    m = ddp._Model(rp)
    rng = np.random.default_rng(2)
    n = rp.model.nq
    x = np.concatenate([rp.x0[:n] + 0.2 * rng.normal(size=n), rng.normal(size=n)])
    u = 10 * rng.normal(size=n)
    np.testing.assert_allclose(cpp.step(x, u), m.step(x, u), rtol=0, atol=1e-13)
    for a, b in zip(cpp.step_derivatives(x, u), m.step_derivatives(x, u)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * max(1.0, np.abs(b).max()))
    for a, b in zip(cpp.terminal(x), m.terminal(x, derivatives=True)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    xs, us = np.tile(rp.x0, (rp.N + 1, 1)), np.tile(prob.u_guess, (rp.N, 1))
    a = ddp.solve(rp, xs, us, python=True)
    b = ddp.solve(rp, xs, us, python=False)
    assert a.converged and b.converged and a.iterations == b.iterations
    assert [h[1] for h in a.history] == [h[1] for h in b.history]  # the same step lengths
    np.testing.assert_allclose([h[0] for h in b.history], [h[0] for h in a.history], rtol=1e-9)
    np.testing.assert_allclose(b.us, a.us, rtol=0, atol=1e-7 * np.abs(a.us).max())


def test_optimum_is_ipopts_on_the_same_problem(g1):
    """The FDDP optimum of the 30-interval G1 problem against IPOPT's (bench's implicit-RNEA
    transcription, tol 1e-8, CasADi's exact derivatives), both scored by the benchmark's one
    numeric evaluation: the same cost within 1e-7 relative (with Pinocchio's LOCAL_WORLD_ALIGNED
    velocity derivative uncorrected it stopped 6e-6 above, as Crocoddyl does on the 100-interval
    problem), a rollout (no defect), the box kept."""
    bench, prob, rp = g1
    r = ddp.solve(rp, np.tile(rp.x0, (rp.N + 1, 1)), np.tile(prob.u_guess, (rp.N, 1)))
    ip = bench.solve_casadi(prob, tol=1e-8, variant="rnea")
    e_d, e_i = bench.evaluate(prob, r.xs, r.us), bench.evaluate(prob, ip["X"], ip["U"])
    assert r.converged and ip["converged"]
    assert e_d["cost"] == pytest.approx(e_i["cost"], rel=1e-7)
    assert e_d["cost"] >= e_i["cost"] * (1 - 1e-9)  # no lower than the NLP optimum
    assert e_d["max_defect"] < 1e-12 and e_d["box_violation"] == 0.0
    assert r.cost == pytest.approx(e_d["cost"], rel=1e-12)


def test_problem_refusals(g1):
    import pinocchio as pin

    _, prob, rp = g1
    for python in (True, False):
        with pytest.raises(ValueError, match="the guess must be"):
            ddp.solve(rp, np.zeros((3, 12)), None, python=python)
        with pytest.raises(ValueError, match="non-finite"):
            ddp.solve(rp, np.full((rp.N + 1, 12), np.nan), None, python=python)

    free = pin.buildSampleModelHumanoidRandom()  # a free-flyer: nq != nv
    with pytest.raises(ValueError, match="nq = nv"):
        ddp.ReachProblem(model=free, frame_id=0, dt=0.01, N=5, x0=np.zeros(free.nq + free.nv),
                         x_ref=np.zeros(free.nq + free.nv), u_lb=-np.ones(free.nv), u_ub=np.ones(free.nv), w_x=1,
                         w_u=1, w_p=1, w_v=1, p_target=np.zeros(3), v_target=np.zeros(3))
