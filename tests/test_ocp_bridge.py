"""kickverify.ocp.bridge: CasADi functions from the compiled bridge against numeric Pinocchio.

Tolerances. Values: ``|casadi - pinocchio|_max <= 1e-10 * max(1, |pinocchio|_max)``, i.e.
absolute 1e-10 for quantities of order one or less and relative 1e-10 (to the largest entry) for
larger ones (accelerations of light links reach 1e3). Derivatives: CasADi's exact Jacobians
against central finite differences (step 1e-6) of numeric Pinocchio, to 1e-6 in the same mixed
absolute/relative sense; the finite differences themselves are only good to about 1e-8.

Models: Pinocchio's random sample humanoid (free-flyer root, nq = nv + 1), the sample
manipulator (fixed base), the humanoid with non-zero armature, and the NimbRo-OP2X MJCF once
``kickverify/robot/op2x/op2x.xml`` exists (skipped with a reason until then).
"""

from __future__ import annotations

import sys
from pathlib import Path

import casadi
import numpy as np
import pinocchio as pin
import pytest

import kickverify
import kickverify.ocp
from kickverify.errors import BridgeError, RobotFileError
from kickverify.ocp import bridge
from kickverify.ocp.bridge import CasadiDynamics

N_STATES = 100
N_DERIVATIVE_STATES = 10
VALUE_TOL = 1e-10
DERIVATIVE_TOL = 1e-6
FD_STEP = 1e-6
REFERENCES = ("LOCAL", "WORLD", "LOCAL_WORLD_ALIGNED")

# Hook for the robot of the project: picked up as soon as the robot engineer adds the file.
OP2X_MJCF = Path(kickverify.__file__).parent / "robot" / "op2x" / "op2x.xml"


def _humanoid() -> pin.Model:
    return pin.buildSampleModelHumanoidRandom(True)


def _manipulator() -> pin.Model:
    return pin.buildSampleModelManipulator()


def _humanoid_with_armature() -> pin.Model:
    model = pin.buildSampleModelHumanoidRandom(True)
    model.armature = np.random.default_rng(7).uniform(0.01, 0.5, model.nv)
    return model


def _op2x() -> pin.Model:
    if not OP2X_MJCF.exists():
        pytest.skip(f"{OP2X_MJCF} does not exist yet (added with the robot model); hook ready")
    return pin.buildModelFromMJCF(str(OP2X_MJCF))


MODELS = {
    "humanoid_freeflyer": _humanoid,
    "manipulator_fixed_base": _manipulator,
    "humanoid_armature": _humanoid_with_armature,
    "op2x_mjcf": _op2x,
}


@pytest.fixture(scope="module", params=list(MODELS))
def case(request):
    """(model, CasadiDynamics, states): built once per model for the whole module."""
    model = MODELS[request.param]()
    rng = np.random.default_rng(20240611)
    states = []
    for _ in range(N_STATES):
        # Integrating from the neutral configuration keeps quaternions unit and needs no
        # finite limits (an MJCF free joint has none).
        q = pin.integrate(model, pin.neutral(model), rng.uniform(-1.5, 1.5, model.nv))
        v = rng.uniform(-2.0, 2.0, model.nv)
        a = rng.uniform(-5.0, 5.0, model.nv)
        tau = rng.uniform(-5.0, 5.0, model.nv)
        states.append((q, v, a, tau))
    return model, CasadiDynamics(model), states


def _frames(model: pin.Model) -> list[str]:
    """Three frames spread over the tree: one near the root, one in the middle, the last one."""
    names = [frame.name for frame in model.frames][1:]
    picks = sorted({0, len(names) // 2, len(names) - 1})
    return [names[i] for i in picks]


def _full(dm) -> np.ndarray:
    return np.asarray(casadi.DM(dm).full(), dtype=float)


def _assert_close(actual, expected, tol: float, what: str) -> None:
    actual = _full(actual) if not isinstance(actual, np.ndarray) else actual
    expected = np.asarray(expected, dtype=float).reshape(actual.shape)
    scale = max(1.0, float(np.abs(expected).max()))
    error = float(np.abs(actual - expected).max())
    assert error <= tol * scale, f"{what}: max error {error:.3e} > {tol:.0e} * {scale:.3e}"


# --------------------------------------------------------------------------------------------
# values at 100 states


def test_joint_space_dynamics(case):
    model, dyn, states = case
    data = model.createData()
    aba, rnea, crba, bias, gravity = dyn.aba(), dyn.rnea(), dyn.crba(), dyn.bias(), dyn.gravity()
    for q, v, a, tau in states:
        _assert_close(aba(q, v, tau), pin.aba(model, data, q, v, tau), VALUE_TOL, "aba")
        _assert_close(rnea(q, v, a), pin.rnea(model, data, q, v, a), VALUE_TOL, "rnea")
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # full symmetric from the upper triangle
        M_casadi = _full(crba(q))
        _assert_close(M_casadi, M, VALUE_TOL, "crba")
        assert np.array_equal(M_casadi, M_casadi.T), "crba: M is not exactly symmetric"
        _assert_close(bias(q, v), pin.nonLinearEffects(model, data, q, v), VALUE_TOL, "bias")
        _assert_close(gravity(q), pin.computeGeneralizedGravity(model, data, q), VALUE_TOL, "g")


def test_dynamics_are_consistent(case):
    """aba inverts rnea, and M a + b = rnea: the functions agree with each other too."""
    model, dyn, states = case
    aba, rnea, crba, bias = dyn.aba(), dyn.rnea(), dyn.crba(), dyn.bias()
    for q, v, a, _tau in states[:20]:
        tau = _full(rnea(q, v, a))
        _assert_close(aba(q, v, tau), a, 1e-8, "aba(rnea(a)) == a")
        _assert_close(_full(crba(q)) @ a + _full(bias(q, v)).ravel(), tau.ravel(), 1e-9, "M a + b")


def test_frames(case):
    model, dyn, states = case
    data = model.createData()
    for name in _frames(model):
        fid = model.getFrameId(name)
        placement = dyn.frame_placement(name)
        for q, v, a, _tau in states:
            pin.forwardKinematics(model, data, q, v, a)
            oMf = pin.updateFramePlacement(model, data, fid)
            p, R = placement(q)
            _assert_close(p, oMf.translation, VALUE_TOL, f"placement p of {name}")
            _assert_close(R, oMf.rotation, VALUE_TOL, f"placement R of {name}")
        for ref in REFERENCES:
            rf = bridge.REFERENCE_FRAMES[ref]
            velocity = dyn.frame_velocity(name, ref)
            acceleration = dyn.frame_acceleration(name, ref)
            classical = dyn.frame_acceleration(name, ref, classical=True)
            jacobian = dyn.frame_jacobian(name, ref)
            for q, v, a, _tau in states:
                pin.forwardKinematics(model, data, q, v, a)
                expected = pin.getFrameVelocity(model, data, fid, rf)
                linear, angular = velocity(q, v)
                _assert_close(linear, expected.linear, VALUE_TOL, f"velocity {name} {ref}")
                _assert_close(angular, expected.angular, VALUE_TOL, f"velocity {name} {ref}")
                expected = pin.getFrameAcceleration(model, data, fid, rf)
                linear, angular = acceleration(q, v, a)
                _assert_close(linear, expected.linear, VALUE_TOL, f"acceleration {name} {ref}")
                _assert_close(angular, expected.angular, VALUE_TOL, f"acceleration {name} {ref}")
                expected = pin.getFrameClassicalAcceleration(model, data, fid, rf)
                linear, angular = classical(q, v, a)
                _assert_close(linear, expected.linear, VALUE_TOL, f"classical acc {name} {ref}")
                _assert_close(angular, expected.angular, VALUE_TOL, f"classical acc {name} {ref}")
                J = pin.computeFrameJacobian(model, data, q, fid, rf)
                _assert_close(jacobian(q), J, VALUE_TOL, f"jacobian {name} {ref}")


def test_centre_of_mass_and_centroidal(case):
    model, dyn, states = case
    data = model.createData()
    com, com_jacobian = dyn.com(), dyn.com_jacobian()
    momentum, centroidal_map = dyn.centroidal_momentum(), dyn.centroidal_map()
    for q, v, _a, _tau in states:
        _assert_close(com(q), pin.centerOfMass(model, data, q), VALUE_TOL, "com")
        _assert_close(com_jacobian(q), pin.jacobianCenterOfMass(model, data, q), VALUE_TOL, "Jcom")
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        linear, angular = momentum(q, v)
        _assert_close(linear, hg.linear, VALUE_TOL, "centroidal linear momentum")
        _assert_close(angular, hg.angular, VALUE_TOL, "centroidal angular momentum")
        _assert_close(centroidal_map(q), pin.ccrba(model, data, q, v), VALUE_TOL, "Ag")


# --------------------------------------------------------------------------------------------
# derivatives


def _central_difference(f, x: np.ndarray) -> np.ndarray:
    columns = []
    for i in range(x.size):
        step = np.zeros_like(x)
        step[i] = FD_STEP
        columns.append((np.asarray(f(x + step)) - np.asarray(f(x - step))) / (2 * FD_STEP))
    return np.column_stack(columns)


@pytest.mark.parametrize("algorithm", ["aba", "rnea"])
def test_derivatives_against_finite_differences(case, algorithm):
    """d/dq, d/dv, d/d(tau or a) by CasADi against central differences of numeric Pinocchio.

    With respect to q the derivative is taken in the ambient coordinates of q (a free-flyer's
    quaternion entries moved one at a time, unnormalised), the same for both sides.
    """
    model, dyn, states = case
    data = model.createData()
    function = getattr(dyn, algorithm)()
    numeric = getattr(pin, algorithm)
    last = function.name_in(2)  # "tau" for aba, "a" for rnea
    inputs = function.sx_in()
    out = function.call(inputs)[0]
    jacobians = casadi.Function(
        f"{algorithm}_jacobians", inputs, [casadi.jacobian(out, x) for x in inputs]
    )
    for q, v, a, tau in states[:N_DERIVATIVE_STATES]:
        u = tau if algorithm == "aba" else a
        d_q, d_v, d_u = (_full(j) for j in jacobians(q, v, u))
        _assert_close(
            d_q, _central_difference(lambda x: numeric(model, data, x, v, u), q),
            DERIVATIVE_TOL, f"d{algorithm}/dq",
        )
        _assert_close(
            d_v, _central_difference(lambda x: numeric(model, data, q, x, u), v),
            DERIVATIVE_TOL, f"d{algorithm}/dv",
        )
        _assert_close(
            d_u, _central_difference(lambda x: numeric(model, data, q, v, x), u),
            DERIVATIVE_TOL, f"d{algorithm}/d{last}",
        )


def test_tangent_derivatives_match_pinocchio_analytic(case):
    """Chain rule through pin.integrate: CasADi's dq-Jacobian equals computeABADerivatives."""
    model, dyn, states = case
    data = model.createData()
    aba = dyn.aba()
    q_sym = casadi.SX.sym("q", model.nq)
    v_sym, tau_sym = casadi.SX.sym("v", model.nv), casadi.SX.sym("tau", model.nv)
    d_aba = casadi.Function("d_aba", [q_sym, v_sym, tau_sym],
                            [casadi.jacobian(aba(q_sym, v_sym, tau_sym), q_sym)])
    for q, v, _a, tau in states[:N_DERIVATIVE_STATES]:
        # dq/d(dv) at dv = 0 of q (+) dv, by central differences of pin.integrate.
        dq_ddv = _central_difference(lambda dv: pin.integrate(model, q, dv), np.zeros(model.nv))
        ddq_dq, _ddq_dv, _ddq_dtau = pin.computeABADerivatives(model, data, q, v, tau)
        _assert_close(_full(d_aba(q, v, tau)) @ dq_ddv, ddq_dq, DERIVATIVE_TOL, "aba tangent dq")


# --------------------------------------------------------------------------------------------
# armature


def test_armature_is_honoured():
    """Armature adds diag(armature) to M, armature * a to rnea, and changes aba accordingly."""
    plain = _humanoid()
    armed = plain.copy()
    armed.armature = np.random.default_rng(3).uniform(0.01, 0.5, plain.nv)
    plain_dyn, armed_dyn = CasadiDynamics(plain), CasadiDynamics(armed)
    rng = np.random.default_rng(5)
    data = armed.createData()
    for _ in range(10):
        q = pin.integrate(plain, pin.neutral(plain), rng.uniform(-1, 1, plain.nv))
        v, a = rng.uniform(-2, 2, plain.nv), rng.uniform(-5, 5, plain.nv)
        M_plain, M_armed = _full(plain_dyn.crba()(q)), _full(armed_dyn.crba()(q))
        _assert_close(M_armed - M_plain, np.diag(armed.armature), VALUE_TOL, "M armature")
        tau_plain, tau_armed = _full(plain_dyn.rnea()(q, v, a)), _full(armed_dyn.rnea()(q, v, a))
        _assert_close(tau_armed - tau_plain, armed.armature * a, VALUE_TOL, "rnea armature")
        _assert_close(armed_dyn.aba()(q, v, tau_armed), a, 1e-8, "aba with armature")
        _assert_close(armed_dyn.aba()(q, v, tau_armed),
                      pin.aba(armed, data, q, v, tau_armed.ravel()), VALUE_TOL, "aba vs pin")


# --------------------------------------------------------------------------------------------
# API


def test_functions_are_named_and_cached():
    model = _manipulator()
    dyn = CasadiDynamics(model)
    assert dyn.aba() is dyn.aba()
    assert dyn.frame_jacobian("effector_body", "WORLD") is dyn.frame_jacobian(
        "effector_body", pin.ReferenceFrame.WORLD
    )
    assert dyn.frame_jacobian("effector_body", "WORLD") is not dyn.frame_jacobian(
        "effector_body", "LOCAL"
    )
    expected = {
        "aba": (["q", "v", "tau"], ["a"]),
        "rnea": (["q", "v", "a"], ["tau"]),
        "crba": (["q"], ["M"]),
        "bias": (["q", "v"], ["b"]),
        "gravity": (["q"], ["g"]),
        "com": (["q"], ["com"]),
        "com_jacobian": (["q"], ["J"]),
        "centroidal_momentum": (["q", "v"], ["linear", "angular"]),
        "centroidal_map": (["q"], ["Ag"]),
    }
    for method, (names_in, names_out) in expected.items():
        function = getattr(dyn, method)()
        assert isinstance(function, casadi.Function)
        assert function.name_in() == names_in and function.name_out() == names_out, method
    assert dyn.frame_placement("effector_body").name_out() == ["p", "R"]
    assert dyn.frame_velocity("effector_body").name_in() == ["q", "v"]
    assert dyn.frame_acceleration("effector_body").name_in() == ["q", "v", "a"]
    assert dyn.frame_jacobian("effector_body").size_out(0) == (6, model.nv)
    assert dyn.crba().size_out(0) == (model.nv, model.nv)


def test_symbolic_inputs_in_an_expression_graph():
    """The functions take MX symbols, as an OCP transcription uses them."""
    model = _manipulator()
    dyn = CasadiDynamics(model)
    q, v, tau = (casadi.MX.sym(n, model.nv) for n in ("q", "v", "tau"))
    a = dyn.aba()(q, v, tau)
    assert isinstance(a, casadi.MX) and a.shape == (model.nv, 1)
    residual = casadi.Function("r", [q, v, tau], [dyn.rnea()(q, v, a) - tau])
    x = pin.randomConfiguration(model)
    assert float(np.abs(_full(residual(x, np.ones(model.nv), np.ones(model.nv)))).max()) < 1e-9


def test_unknown_frame_and_reference():
    dyn = CasadiDynamics(_manipulator())
    with pytest.raises(RobotFileError, match="'no_such_frame' is not in the Pinocchio model"):
        dyn.frame_placement("no_such_frame")
    with pytest.raises(ValueError, match="reference frame 'BODY'"):
        dyn.frame_jacobian("effector_body", "BODY")


def test_missing_extension_raises_bridge_error(monkeypatch):
    monkeypatch.setattr(bridge, "_extension", None)
    # A None entry in sys.modules makes the import fail; the package attribute would bypass it.
    monkeypatch.setitem(sys.modules, "kickverify.ocp._bridge", None)
    monkeypatch.delattr(kickverify.ocp, "_bridge", raising=False)
    with pytest.raises(BridgeError, match="missing or does not load.*make test") as info:
        CasadiDynamics(_manipulator())
    assert "\n" not in str(info.value)


def test_version_mismatch_raises_bridge_error(monkeypatch):
    extension = bridge.load_extension()
    monkeypatch.setattr(bridge, "_extension", None)
    monkeypatch.setattr(extension, "CASADI_VERSION", "0.0.1")
    with pytest.raises(BridgeError, match="casadi 0.0.1 but pin .* casadi 3.8.2") as info:
        bridge.load_extension()
    assert "pip install -e ." in str(info.value) and "\n" not in str(info.value)


def test_extension_records_the_pinned_versions():
    extension = bridge.load_extension()
    assert extension.PINOCCHIO_VERSION == pin.__version__
    assert extension.CASADI_VERSION == casadi.__version__
