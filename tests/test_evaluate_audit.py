"""The feasibility audit against hand-computed envelope figures."""

import numpy as np
import pytest

from kickverify.analytic import generate
from kickverify.evaluate.audit import audit
from kickverify.spec import KickSpec
from kickverify.trajectory import KickTrajectory


def hold(robot, tau_leg, v_leg, n=3):
    leg = robot.leg_model()
    t = np.linspace(0, 0.2, n)
    q = np.tile(leg.q_stance, (n, 1))
    return KickTrajectory(t=t, joint_names=leg.joint_names, q=q, v=np.tile(v_leg, (n, 1)), a=np.zeros((n, leg.nq)),
                          tau=np.tile(tau_leg, (n, 1)), phase=np.zeros(n, int), phase_labels=["swing"],
                          phase_boundaries=[0.0, 0.2], impact_time=0.1, impact_foot_speed=1.0, source="test",
                          robot=robot.name)


def test_envelope_usage_by_hand(op2x):
    """Knee torque 20 N m at knee speed 0 with hip speed 1.935 rad/s (half no-load): the shank
    group turns at 1.935 rad/s and carries the knee torque; by virtual work τ_hip = τ_thigh +
    τ_shank, τ_knee = τ_shank, so τ_shank = 20 and τ_thigh = τ_hip − 20. Envelope at half
    no-load speed: 51.6 × 0.5 = 25.8 N m → usage 20/25.8."""
    leg = op2x.leg_model()
    i_hip, i_knee = leg.index("right_hip_pitch"), leg.index("right_knee_pitch")
    tau = np.zeros(leg.nq)
    tau[i_hip], tau[i_knee] = 30.0, 20.0
    v = np.zeros(leg.nq)
    v[i_hip] = 3.87 / 2
    a = audit(op2x, hold(op2x, tau, v))
    by_name = {x.name: x for x in a.actuators}
    assert by_name["right_shank_pitch"].peak_usage == pytest.approx(20 / 25.8)
    assert by_name["right_thigh_pitch"].peak_usage == pytest.approx(10 / 25.8)
    assert a.feasible


def test_braking_allows_stall(op2x):
    """Torque against the motion (braking) is limited by the stall torque, not the EMF line."""
    leg = op2x.leg_model()
    tau = np.zeros(leg.nq)
    tau[leg.index("right_hip_roll")] = -25.0
    v = np.zeros(leg.nq)
    v[leg.index("right_hip_roll")] = 3.0
    a = audit(op2x, hold(op2x, tau, v))
    roll = next(x for x in a.actuators if x.name == "right_hip_roll")
    assert roll.peak_usage == pytest.approx(25.0 / 25.8)


def test_over_envelope_fails(op2x):
    leg = op2x.leg_model()
    tau = np.zeros(leg.nq)
    tau[leg.index("right_knee_pitch")] = 40.0
    v = np.zeros(leg.nq)
    v[leg.index("right_hip_pitch")] = 3.0  # shank group at 3 rad/s: 51.6 × (1 − 3/3.87) = 11.6 N m
    a = audit(op2x, hold(op2x, tau, v))
    assert not a.feasible
    assert "envelope right_shank_pitch" in [c.name for c in a.failed()]


def test_default_analytic_kick_audit_runs(op2x):
    a = audit(op2x, generate(op2x, KickSpec()).trajectory)
    assert any(c.name == "ball reached" and c.passed for c in a.checks)
    assert len(a.actuators) == 5
