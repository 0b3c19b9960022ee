"""The standing plan's head-room settings of a robot file's [standing] table (ocp.standing):
``wrench_smoothing`` (a price on the floor wrench's knot-to-knot change) and ``speed_margin``
(the envelope's no-load speeds scaled down), each against an independent computation; and the
whole-body tracker holding the plan's last pose after the trajectory."""

from dataclasses import replace

import numpy as np
import pytest

from kickverify.ocp.standing import StandingKickOCP
from kickverify.spec import KickSpec


def _objective(ocp):
    ca = ocp.ca
    ocp.build()
    return ca.Function("f", [ocp.nlp["x"]], [ocp.nlp["f"]])


def test_wrench_smoothing_is_the_price_of_the_numeric_wrench_changes(op2x):
    """At one (arbitrary, not dynamically consistent) point of the NLP, the objectives of the same
    problem with and without the price differ by W · Σ_k |w_{k+1} − w_k|² / N, with w_k the floor
    wrench over the weight from numeric Pinocchio's RNEA at the knots (the symbolic rows are
    CasADi's)."""
    W, N = 3.0, 12   # knots=N
    plain = StandingKickOCP(op2x, KickSpec(), knots=N)
    priced = StandingKickOCP(replace(op2x, standing={"wrench_smoothing": W}), KickSpec(), knots=N)
    assert plain.wrench_smoothing == 0.0 and priced.wrench_smoothing == W
    f0, f1 = _objective(plain), _objective(priced)
    x = plain.warm_start(None)
    rng = np.random.default_rng(7)
    x = x + np.concatenate([[0.0, 0.0, 0.0], 0.05 * rng.standard_normal(len(x) - 3)])
    _, _, _, Q, V, A, U = plain._unpack(x)
    tau = plain._coordinate_torques(Q, V, A, U * plain.shapes["stall"])
    w = tau[:, :6] / plain._info["weight"]
    expected = W * np.sum(np.diff(w, axis=0) ** 2) / plain.N   # N intervals in all (the contact's too)
    assert expected > 1e-3   # the point moves the wrench: the check is not 0 = 0
    assert float(f1(x)) - float(f0(x)) == pytest.approx(expected, rel=1e-9)


def test_speed_margin_keeps_every_knot_inside_the_scaled_envelope(op2x):
    """A plan solved with speed_margin s keeps every actuator at every knot inside the envelope
    whose no-load speed is s ω₀: |u + m ω/(s ω₀)| ≤ m (u = τ/τ_s, m the envelope margin). The
    optimum of the model's own envelope leaves that scaled one, and is faster at the toe."""
    s = 0.8
    free = StandingKickOCP(op2x, KickSpec(), knots=20)
    kept = StandingKickOCP(replace(op2x, standing={"speed_margin": s}), KickSpec(), knots=20)
    assert kept.speed_margin == s and kept.cache_key()["speed_margin"] == s != free.cache_key()["speed_margin"]

    def excess(ocp, sol, scale):
        act = ocp.scenario.actuators
        u = sol.knots["tau_act"] / act.stall
        w = sol.knots["v"] @ act.actuation.T / (act.no_load * scale)
        m = ocp.envelope_margin
        return float(np.max(np.abs(u + m * w)) - m)

    a, b = free.solve(), kept.solve()
    assert a.stats.success and b.stats.success
    assert excess(kept, b, s) < 1e-6
    assert excess(free, a, s) > 0.05
    assert b.impact_foot_speed < a.impact_foot_speed


def test_tracker_holds_the_last_pose_at_rest_after_the_trajectory(op2x):
    """WholeBodyTracker.reference: inside the samples linear, before them the first pose and after
    them the last, both at rest (the replay keeps the tracker on after the trajectory: the plan
    ends balanced, in its own pose)."""
    from kickverify.ocp.standing import standing_model
    from kickverify.sim.actuation import ActuatorController
    from kickverify.sim.wholebody import WholeBodyTracker
    from kickverify.task.stance import single_support_pose
    from kickverify.trajectory import KickTrajectory

    leg, info = standing_model(op2x)
    names = list(leg.joint_names[info["n_root"]:])
    q0 = single_support_pose(op2x).q[[op2x.index(n) for n in names]]
    t = np.array([0.0, 0.5, 1.0])
    q = np.stack([q0, q0 + 0.1, q0 + 0.2])
    v = np.tile(np.full(len(names), 0.2), (3, 1))
    a = np.tile(np.full(len(names), 0.3), (3, 1))
    tr = KickTrajectory(t=t, joint_names=names, q=q, v=v, a=a, tau=np.zeros_like(q), phase=np.zeros(3, int),
                        phase_labels=["swing"], phase_boundaries=[0.0, 1.0], impact_time=0.5, impact_foot_speed=0.0,
                        source="test", robot=op2x.name,
                        contact_wrench=np.tile([0.0, 0.0, info["weight"], 0.0, 0.0, 0.0], (3, 1)))
    wb = WholeBodyTracker(op2x, tr, ActuatorController(op2x))
    qr, vr, ar = wb.reference(0.25)
    assert np.allclose(qr, q0 + 0.05) and np.allclose(vr, 0.2) and np.allclose(ar, 0.3)
    for t_rel, pose in ((-0.1, q0), (1.2, q0 + 0.2)):
        qr, vr, ar = wb.reference(t_rel)
        assert np.allclose(qr, pose) and not vr.any() and not ar.any()
