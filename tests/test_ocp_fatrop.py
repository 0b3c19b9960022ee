"""Fatrop on the stage form gives IPOPT's optimum; the compile cache reuses, and rebuilds what is
damaged (kickverify.ocp.fatrop, kickverify.ocp.cache)."""

import json
import os
import sys

import numpy as np
import pytest

from kickverify.errors import SpecError
from kickverify.ocp import cache
from kickverify.ocp.fatrop import build_staged
from kickverify.ocp.problem import KickOCP
from kickverify.spec import KickSpec

needs_cc = pytest.mark.skipif(cache.compiler() is None, reason="no C compiler")


@pytest.fixture()
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


# ------------------------------------------------------------------ the stage form
def test_stage_form_is_the_same_nlp(op2x):
    """At the same point the stage form has the collocation NLP's cost, and IPOPT's optimum of the
    collocation NLP, lifted, satisfies every stage-form constraint (the lifting changes neither
    the cost nor the feasible set). Checked on the solution, not on the solver."""
    import casadi as ca

    ocp = KickOCP(op2x, KickSpec(), "foot-speed", knots=30)
    sol = ocp.solve()
    x = ocp.last_x
    st = build_staged(ocp)
    z = st.lift(x)
    assert np.array_equal(st.select(z), x)
    f_c = float(ca.Function("f", [ocp.nlp["x"]], [ocp.nlp["f"]])(x))
    f_s = float(ca.Function("f", [st.nlp["x"]], [st.nlp["f"]])(z))
    assert f_s == pytest.approx(f_c, rel=1e-12, abs=1e-12)
    assert f_c == pytest.approx(sol.stats.objective, rel=1e-12)
    g = np.array(ca.Function("g", [st.nlp["x"]], [st.nlp["g"]])(z)).ravel()
    b = st.bounds
    assert np.max(np.concatenate([b["lbg"] - g, g - b["ubg"]])) < 1e-7
    assert np.all(z >= b["lbx"] - 1e-9) and np.all(z <= b["ubx"] + 1e-9)
    # Fatrop's structure: every stage's gap rows close on the next state
    s = st.structure
    assert len(s["nx"]) == s["N"] + 1 == ocp.N + 1
    assert sum(s["nx"][1:]) + sum(s["ng"]) == len(b["lbg"])


@pytest.mark.parametrize("objective", ["foot-speed", "distance"])
def test_fatrop_and_ipopt_same_optimum_op2x(op2x, objective):
    """The issue's figure: 100 knots, warm-started from the analytic kick, both solvers at tol 1e-8:
    the same optimum within 1e-6 relative (objective and the figure it maximises)."""
    from kickverify.analytic import generate
    from kickverify.ocp import figure_of

    spec = KickSpec()
    warm = generate(op2x, spec).trajectory
    a = KickOCP(op2x, spec, objective, knots=100, solver="ipopt").solve(warm)
    b = KickOCP(op2x, spec, objective, knots=100, solver="fatrop").solve(warm)
    assert b.stats.solver == "fatrop" and b.stats.status == "Solve_Succeeded"
    assert b.stats.objective == pytest.approx(a.stats.objective, rel=1e-6)
    assert figure_of(b, objective) == pytest.approx(figure_of(a, objective), rel=1e-6)
    assert b.stats.max_dynamics_defect < 1e-5 and b.stats.constraint_violation < 1e-6


def test_unknown_solver_is_a_spec_error(op2x):
    with pytest.raises(SpecError, match="solver"):
        KickOCP(op2x, KickSpec(), "foot-speed", knots=20, solver="snopt")


# ------------------------------------------------------------------ the compile cache
def _small_nlp():
    """Rosenbrock on the unit disc: the unconstrained minimum (1, 1) lies outside x² + y² ≤ 1, so
    the optimum is on the circle (about (0.786, 0.618)); the compiled solve is checked against
    IPOPT on CasADi's own VM."""
    import casadi as ca

    x = ca.SX.sym("x", 2)
    f = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    return dict(x=x, f=f, g=ca.sumsqr(x)), ca.Function("extra", [x], [x[0] + x[1]])


OPTS = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10}


@needs_cc
def test_cache_reuses_and_rebuilds(cache_dir):
    import casadi as ca

    nlp, extra = _small_nlp()
    reference = ca.nlpsol("ref", "ipopt", nlp, OPTS)(x0=[0.5, 0.5], lbg=-np.inf, ubg=1.0)
    calls = []

    def build():
        calls.append(1)
        return nlp, [extra], {"lbg": np.array([-np.inf]), "ubg": np.array([1.0])}

    s1, i1 = cache.compiled_nlpsol("t", "ipopt", build, OPTS, key=["small", 1])
    assert not i1.hit and i1.compiled and i1.compile_s > 0 and calls == [1]
    r1 = s1(x0=[0.5, 0.5], lbg=-np.inf, ubg=1.0)
    # the compiled functions find the VM's optimum
    assert np.allclose(np.array(r1["x"]).ravel(), np.array(reference["x"]).ravel(), atol=1e-8)
    assert float(r1["f"]) == pytest.approx(float(reference["f"]), rel=1e-10)
    # second look-up: found, nothing built, same library, the payload and the extra function back
    s2, i2 = cache.compiled_nlpsol("t", "ipopt", build, OPTS, key=["small", 1])
    assert i2.hit and calls == [1] and i2.path == i1.path
    assert float(s2(x0=[0.5, 0.5], lbg=-np.inf, ubg=1.0)["f"]) == pytest.approx(float(r1["f"]), rel=1e-12)
    assert float(i2.payload["ubg"][0]) == 1.0
    assert float(cache.load_function(i2, "extra")([2.0, 3.0])) == 5.0
    # a different key is a different entry
    _, i3 = cache.compiled_nlpsol("t", "ipopt", build, OPTS, key=["small", 2])
    assert not i3.hit and i3.path != i1.path and calls == [1, 1]
    # a damaged library is never loaded: deleted and rebuilt
    lib = os.path.join(i1.path, "lib.so")
    with open(lib, "r+b") as fh:
        fh.seek(100)
        fh.write(b"\0garbage\0")
    s4, i4 = cache.compiled_nlpsol("t", "ipopt", build, OPTS, key=["small", 1])
    assert not i4.hit and i4.rebuilt and "checksum" in i4.reason and len(calls) == 3
    assert float(s4(x0=[0.5, 0.5], lbg=-np.inf, ubg=1.0)["f"]) == pytest.approx(float(r1["f"]), rel=1e-12)
    # so is an entry whose meta.json is truncated, or written by other versions
    meta = os.path.join(i1.path, "meta.json")
    with open(meta, "w") as fh:
        fh.write("{")
    _, i5 = cache.compiled_nlpsol("t", "ipopt", build, OPTS, key=["small", 1])
    assert i5.rebuilt and "meta.json" in i5.reason and len(calls) == 4
    with open(meta) as fh:
        m = json.load(fh)
    m["versions"]["casadi"] = "0.0.0"
    with open(meta, "w") as fh:
        json.dump(m, fh)
    _, i6 = cache.compiled_nlpsol("t", "ipopt", build, OPTS, key=["small", 1])
    assert i6.rebuilt and "versions" in i6.reason and len(calls) == 5


@needs_cc
def test_compile_too_large_for_memory_is_not_started(cache_dir, monkeypatch):
    """gcc needs ~110 bytes of memory per byte of generated C (measured: the OP2X sagittal
    problem's 18.8 MB took 2.03 GB). Where that is more than 60 % of the memory available the
    compile is not started (the 3-D kick's 145 MB passed 18 GB of a 24 GB machine): the cache
    says why and the solver evaluates on CasADi's VM, with the VM's optimum; nothing is stored."""
    import casadi as ca

    assert cache.compile_memory(18_800_000) == pytest.approx(2.03e9, rel=0.03)
    have = cache.available_memory()
    assert have is None or have > 0
    nlp, extra = _small_nlp()
    monkeypatch.setattr(cache, "available_memory", lambda: 1000)  # 1 kB: any C is too large
    s, info = cache.compiled_nlpsol("t", "ipopt", lambda: (nlp, [extra], {}), OPTS, key=["small", "memory"])
    assert not info.compiled and "GiB available" in info.reason and "generated C" in info.reason
    reference = ca.nlpsol("ref", "ipopt", nlp, OPTS)(x0=[0.5, 0.5], lbg=-np.inf, ubg=1.0)
    assert float(s(x0=[0.5, 0.5], lbg=-np.inf, ubg=1.0)["f"]) == pytest.approx(float(reference["f"]), rel=1e-10)
    assert not any(p.name == "lib.so" for p in (cache_dir / "ocp").rglob("*"))


def test_cache_dir_from_environment(cache_dir):
    assert cache.cache_root() == cache_dir / "ocp"
    assert cache.entry_dir("ab" + "0" * 62).parent == cache_dir / "ocp" / "ab"


@needs_cc
def test_compiled_kick_ocp_reuses_and_warm_starts(op2x, cache_dir, monkeypatch):
    """The kick OCP on compiled functions: the first KickOCP builds and compiles, a second one of
    the same problem builds nothing (no CasADi expression is made: the Pinocchio->CasADi functions
    are never created) and finds the same optimum as the uncompiled problem; started from the
    cached optimum it converges in a few iterations to it. (-O0: a quarter of -O1's compile time,
    the same functions.)"""
    monkeypatch.setenv(cache.FLAGS_ENV, "-O0")
    spec = KickSpec()
    plain = KickOCP(op2x, spec, "foot-speed", knots=10).solve()
    first = KickOCP(op2x, spec, "foot-speed", knots=10, compiled=True)
    a = first.solve()
    assert first.cache_info.compiled and not first.cache_info.hit and first.cache_info.compile_s > 0
    second = KickOCP(op2x, spec, "foot-speed", knots=10, compiled=True)
    b = second.solve()
    assert second.cache_info.hit and second._dyn is None and not hasattr(second, "nlp")
    assert b.stats.cache_hit and b.stats.compiled
    for s in (a, b):
        assert s.stats.objective == pytest.approx(plain.stats.objective, rel=1e-9)
        assert s.impact_foot_speed == pytest.approx(plain.impact_foot_speed, rel=1e-9)
    c = KickOCP(op2x, spec, "foot-speed", knots=10, compiled=True).solve("cached")
    assert c.stats.iterations < b.stats.iterations
    assert c.impact_foot_speed == pytest.approx(plain.impact_foot_speed, rel=1e-6)


def test_fatrop_and_ipopt_same_optimum_on_the_shared_g1_problem(monkeypatch):
    """The peer benchmark's G1 problem (bench/bench_crocoddyl.py: the G1 right leg, 100 Euler
    steps, reach the ball at 3 m/s): IPOPT on the implicit-RNEA transcription and Fatrop on its
    stage form reach the same cost within 1e-6 relative, each checked by the benchmark's one
    numeric evaluation (NumPy + Pinocchio, neither solver's code)."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(root)
    spec = importlib.util.spec_from_file_location("bench_crocoddyl", root / "bench" / "bench_crocoddyl.py")
    bench = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "bench_crocoddyl", bench)  # its dataclasses look their module up
    spec.loader.exec_module(bench)
    prob, _ = bench.pose()
    ip = bench.solve_casadi(prob, tol=1e-8, variant="rnea")
    fa = bench.solve_casadi(prob, tol=1e-8, variant="fatrop", jit=False, hessian="exact")
    assert ip["converged"] and fa["converged"] and fa["status"] == "Solve_Succeeded"
    e_ip, e_fa = bench.evaluate(prob, ip["X"], ip["U"]), bench.evaluate(prob, fa["X"], fa["U"])
    assert e_fa["cost"] == pytest.approx(e_ip["cost"], rel=1e-6)
    assert e_fa["max_defect"] < 1e-8 and e_fa["box_violation"] == 0.0


def test_the_peer_benchmarks_template_jacobian_is_casadis(monkeypatch):
    """bench/bench_crocoddyl.py's ``nlp_jac_g`` for Fatrop (one stage's SX Jacobian mapped over the
    stages, kickverify.ocp.templates) against CasADi's Jacobian of the MX stage graph at random
    points: the same rows, the same values."""
    import importlib.util
    from pathlib import Path

    import casadi as ca
    import numpy as np

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("bench_crocoddyl", root / "bench" / "bench_crocoddyl.py")
    bench = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "bench_crocoddyl", bench)
    spec.loader.exec_module(bench)
    prob, _ = bench.pose(knots=12)
    rnea, _, _, ell, ell_T = bench.casadi_functions(prob)
    nlp = bench.fatrop_nlp(prob, rnea, ell, ell_T)
    jac = bench._template_jacobian(prob, rnea, nlp)
    assert jac.name() == "nlp_jac_g" and jac.name_out() == ["g", "jac_g_x"]
    ref = ca.Function("ref", [nlp["x"]], [nlp["g"], ca.jacobian(nlp["g"], nlp["x"])])
    rng = np.random.default_rng(7)
    for _ in range(3):
        z = rng.normal(size=nlp["x"].shape[0]) * 0.4
        (g1, J1), (g2, J2) = jac(z, []), ref(z)
        np.testing.assert_allclose(np.array(g1).ravel(), np.array(g2).ravel(), rtol=0, atol=1e-12)
        J1, J2 = np.array(ca.densify(J1)), np.array(ca.densify(J2))
        np.testing.assert_allclose(J1, J2, rtol=0, atol=1e-10 * np.abs(J2).max())
