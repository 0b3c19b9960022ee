"""The NLP assembled from knot templates (kickverify.ocp.templates) against the flat one.

The templated NLP is the fixed-trunk kick's default build (3-D and sagittal); the flat SX graph it replaces (CasADi's own
derivatives of the whole problem) is the independent reference here: the same rows in the same
order, the same bounds, and the same Jacobian, gradient and Hessian of the Lagrangian at random
points, on a hand-made toy problem and on the OP2X 3-D kick."""

import numpy as np
import pytest

ca = pytest.importorskip("casadi")


def _flat_derivatives(x, f, g, xv, lv, lf):
    lam, sf = ca.SX.sym("l", g.shape[0]), ca.SX.sym("sf")
    J = ca.Function("J", [x], [ca.jacobian(g, x)])(xv)
    H = ca.Function("H", [x, lam, sf], [ca.triu(ca.hessian(sf * f + ca.dot(lam, g), x)[0])])(xv, lv, lf)
    grad = ca.Function("gr", [x], [ca.gradient(f, x)])(xv)
    return np.array(ca.densify(J)), np.array(ca.densify(H)), np.array(grad).ravel()


def _templated_derivatives(opts, xv, lv, lf):
    g, J = opts["jac_g"](xv, [])
    H = opts["hess_lag"](xv, [], lf, lv)
    f, grad = opts["grad_f"](xv, [])
    return np.array(g).ravel(), np.array(ca.densify(J)), np.array(ca.densify(H)), float(f), np.array(grad).ravel()


def test_a_toy_problem_assembled_from_templates_has_the_flat_problems_derivatives():
    """Knot rows sharing the durations T with every knot, interval rows sharing each knot with
    two intervals (the Hessian's summed entries), and a global piece with the objective."""
    from kickverify.ocp.templates import TemplatedNLP

    N = 6
    nx = 2 + 2 * (N + 1)
    x = ca.SX.sym("x", nx)
    T, Q = x[0:2], ca.reshape(x[2:], 2, N + 1)

    def knot(q, T, a):
        return ca.vertcat(ca.sin(q[0] * q[1]) + a * T[0] ** 2, q[0] ** 3 * T[1])

    def interval(q0, q1, T, h):
        return q1 - q0 - h * T[0] * ca.cos(q0 + q1)

    f = ca.sumsqr(Q[:, 3]) * T[1] + T[0] * Q[0, 0]
    g_glob = ca.vertcat(Q[0, 2] * Q[1, 5], T[0] * T[1])
    g = ca.vertcat(*[knot(Q[:, k], T, 0.1 * k) for k in range(N + 1)],
                   *[interval(Q[:, k], Q[:, k + 1], T, 0.5 + k) for k in range(N)], g_glob)
    tn = TemplatedNLP(nx)
    z, p = ca.SX.sym("z", 4), ca.SX.sym("p", 1)
    tn.add_mapped(z, p, knot(z[0:2], z[2:4], p), -1.0, 1.0,
                  np.array([[2 + 2 * k, 3 + 2 * k, 0, 1] for k in range(N + 1)]).T, [[0.1 * k for k in range(N + 1)]])
    z2 = ca.SX.sym("z", 6)
    tn.add_mapped(z2, p, interval(z2[0:2], z2[2:4], z2[4:6], p), 0.0, 0.0,
                  np.array([[2 + 2 * k, 3 + 2 * k, 4 + 2 * k, 5 + 2 * k, 0, 1] for k in range(N)]).T,
                  [[0.5 + k for k in range(N)]])
    tn.add_global(x, g_glob, 0.0, [1.0, 2.0], f=f)
    _, opts = tn.functions()
    lbg, ubg = tn.bounds()
    assert lbg.tolist() == [-1.0] * 2 * (N + 1) + [0.0] * 2 * N + [0.0, 0.0]
    assert ubg.tolist() == [1.0] * 2 * (N + 1) + [0.0] * 2 * N + [1.0, 2.0]
    rng = np.random.default_rng(1)
    for _ in range(3):
        xv, lv, lf = rng.normal(size=nx), rng.normal(size=g.shape[0]), rng.normal()
        J0, H0, gr0 = _flat_derivatives(x, f, g, xv, lv, lf)
        gv, J, H, fv, gr = _templated_derivatives(opts, xv, lv, lf)
        np.testing.assert_allclose(gv, np.array(ca.Function("g", [x], [g])(xv)).ravel(), rtol=0, atol=1e-14)
        assert fv == pytest.approx(float(ca.Function("f", [x], [f])(xv)), abs=1e-14)
        np.testing.assert_allclose(J, J0, rtol=0, atol=1e-13)
        np.testing.assert_allclose(H, H0, rtol=0, atol=1e-13)
        np.testing.assert_allclose(gr, gr0, rtol=0, atol=1e-14)
    # the duration T0's diagonal collects every knot's term: d²/dT0² of Σ λ_k (0.1 k) T0² by hand
    assert H[0, 0] == pytest.approx(sum(2 * 0.1 * k * lv[2 * k] for k in range(N + 1)), abs=1e-13)


def test_a_template_input_must_be_one_nlp_variable():
    from kickverify.ocp.templates import TemplatedNLP

    tn = TemplatedNLP(4)
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 0)
    with pytest.raises(ValueError, match="not an NLP variable"):
        tn.add_mapped(z, p, z[0] * z[1], 0, 0, [[0, 1], [2, 4]], np.zeros((0, 2)))
    with pytest.raises(ValueError, match="two template inputs"):
        tn.add_mapped(z, p, z[0] * z[1], 0, 0, [[0, 1], [1, 1]], np.zeros((0, 2)))


@pytest.fixture(scope="module", params=["3d", "sagittal"])
def three_d_pair(op2x, request):
    """The OP2X 3-D kick at +20 deg, and the sagittal kick (its out-of-plane joints constants in
    the templates), 20 intervals (the flat derivatives in a second): templated and flat."""
    from kickverify.ocp.problem import KickOCP
    from kickverify.spec import KickSpec

    three_d = request.param == "3d"
    spec = KickSpec(kick_direction_deg=20.0 if three_d else 0.0)
    objective = "foot-speed" if three_d else "distance"  # the sagittal one: the objective's m_eff and flight too
    a = KickOCP(op2x, spec, objective, knots=20, sagittal=not three_d, compiled=False)
    b = KickOCP(op2x, spec, objective, knots=20, sagittal=not three_d, compiled=False)
    assert a._templated() and (a.frozen == []) == three_d
    b._templated = lambda: False
    a.build()
    b.build()
    return a, b


def test_the_templated_nlp_is_the_flat_one_row_for_row(three_d_pair):
    a, b = three_d_pair
    assert a.derivatives and not b.derivatives
    for k in ("lbx", "ubx", "lbg", "ubg"):
        np.testing.assert_array_equal(a.bounds[k], b.bounds[k])
    rng = np.random.default_rng(0)
    lo, hi = np.maximum(b.bounds["lbx"], -2.0), np.minimum(b.bounds["ubx"], 2.0)
    x = b.nlp["x"]
    for _ in range(2):
        xv = lo + (hi - lo) * rng.random(lo.size)
        lv, lf = rng.normal(size=b.bounds["lbg"].size), 0.7
        J0, H0, gr0 = _flat_derivatives(x, b.nlp["f"], b.nlp["g"], xv, lv, lf)
        g0 = np.array(ca.Function("g", [x], [b.nlp["g"]])(xv)).ravel()
        f0 = float(ca.Function("f", [x], [b.nlp["f"]])(xv))
        gv, J, H, fv, gr = _templated_derivatives(a.derivatives, xv, lv, lf)
        # the same expressions regrouped: round-off relative to each matrix's largest entry
        np.testing.assert_allclose(gv, g0, rtol=0, atol=1e-12 * np.abs(g0).max())
        assert fv == pytest.approx(f0, rel=1e-13)
        np.testing.assert_allclose(J, J0, rtol=0, atol=1e-13 * np.abs(J0).max())
        np.testing.assert_allclose(H, H0, rtol=0, atol=1e-13 * np.abs(H0).max())
        np.testing.assert_allclose(gr, gr0, rtol=0, atol=1e-14)
        # the MX oracle the solver evaluates g and f with is the same as jac_g's g
        og = ca.Function("og", [a.nlp["x"]], [a.nlp["g"], a.nlp["f"]])(xv)
        np.testing.assert_allclose(np.array(og[0]).ravel(), gv, rtol=0, atol=1e-14 * np.abs(gv).max())


def test_a_knots_time_is_the_affine_form_the_templates_use(three_d_pair):
    a, _ = three_d_pair
    for T1, T2 in ((0.3, 0.5), (0.11, 0.9)):
        for k in range(a.N + 1):
            al, be, ga = a._knot_time_coefficients(k)
            assert al * T1 + be * T2 + ga == pytest.approx(a._knot_time(k, T1, T2), abs=1e-15)


def test_compiled_templates_are_the_vm_ones_and_serve_every_direction_and_ball(op2x):
    """One library per leg: another direction, ball and knot count find the same entry."""
    from kickverify.ocp import cache
    from kickverify.ocp.problem import KickOCP
    from kickverify.spec import KickSpec

    if cache.compiler() is None:
        pytest.skip("no C compiler")
    first = KickOCP(op2x, KickSpec(kick_direction_deg=20.0), "foot-speed", knots=20, sagittal=False, compiled=True)
    first.build()
    assert first.cache_info.compiled and not first.cache_info.hit
    vm = KickOCP(op2x, KickSpec(kick_direction_deg=20.0), "foot-speed", knots=20, sagittal=False, compiled=False)
    vm.build()
    rng = np.random.default_rng(3)
    lo, hi = np.maximum(vm.bounds["lbx"], -2.0), np.minimum(vm.bounds["ubx"], 2.0)
    xv = lo + (hi - lo) * rng.random(lo.size)
    lv = rng.normal(size=vm.bounds["lbg"].size)
    _, J1, H1, _, _ = _templated_derivatives(first.derivatives, xv, lv, 1.0)
    _, J2, H2, _, _ = _templated_derivatives(vm.derivatives, xv, lv, 1.0)
    np.testing.assert_allclose(J1, J2, rtol=0, atol=1e-12 * np.abs(J2).max())
    np.testing.assert_allclose(H1, H2, rtol=0, atol=1e-12 * np.abs(H2).max())
    other = KickOCP(op2x, KickSpec(kick_direction_deg=35.0, ball_distance=0.18, ball_lateral=0.01), "foot-speed", knots=30,
                    sagittal=False, compiled=True)
    other.build()
    assert other.cache_info.hit and other.cache_info.key == first.cache_info.key
