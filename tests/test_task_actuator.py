"""task.actuator: the one actuator model, by hand, and its CasADi form against its numpy form."""

import casadi as ca
import numpy as np
import pytest

from kickverify.task.actuator import ActuatorModel, envelope_bounds, envelope_excess, envelope_usage


def test_envelope_by_hand():
    # a 4-motor XM540 group: 51.6 N m stall, 3.87 rad/s no-load
    lo, hi = envelope_bounds(51.6, 3.87, np.array([0.0, 1.935, 3.87, 5.805, -1.935, -5.805]))
    assert hi == pytest.approx([51.6, 25.8, 0.0, -25.8, 51.6, 51.6])
    assert lo == pytest.approx([-51.6, -51.6, -51.6, -51.6, -25.8, 25.8])


def test_past_no_load_only_braking():
    """Back-driven past no-load: the group must brake (upper bound negative), at most with stall."""
    lo, hi = envelope_bounds(10.0, 2.0, 3.0)
    assert hi == pytest.approx(-5.0) and lo == pytest.approx(-10.0)
    assert envelope_usage(1.0, lo, hi) == np.inf          # any motoring torque: infeasible
    assert envelope_usage(-7.0, lo, hi) == pytest.approx(0.7)
    assert envelope_excess(-4.0, 10.0, 2.0, 3.0) == pytest.approx(0.1)  # 1 N m too little braking


def test_casadi_rows_are_the_envelope():
    """u + w in [-1, 1] with |u| <= 1 is exactly τ in envelope_bounds(ω), on a grid."""
    model = ActuatorModel(names=("a",), stall=np.array([12.9]), no_load=np.array([3.87]), actuation=np.eye(1))
    u, w = ca.SX.sym("u"), ca.SX.sym("w")
    expr, lo, hi = model.casadi_rows(u, w)
    f = ca.Function("f", [u, w], [expr])
    for speed in np.linspace(-8, 8, 33):
        lower, upper = envelope_bounds(12.9, 3.87, speed)
        for tau in np.linspace(-14, 14, 57):
            inside_casadi = lo - 1e-12 <= float(f(tau / 12.9, speed / 3.87)) <= hi + 1e-12 and abs(tau) <= 12.9 + 1e-12
            inside_numpy = lower - 1e-9 <= tau <= upper + 1e-9
            assert inside_casadi == inside_numpy, (speed, tau)


def test_actuator_model_of_the_leg(op2x):
    leg = op2x.leg_model()
    model = ActuatorModel.of(leg.actuators, leg.actuation)
    rng = np.random.default_rng(3)
    v = rng.normal(size=(20, leg.nq))
    assert np.allclose(model.speeds(v), v @ leg.actuation.T)
    tau_act = rng.normal(size=(20, len(leg.actuators)))
    assert np.allclose(model.torques(tau_act @ leg.actuation), tau_act)
