"""The improved analytic kick (kickverify.analytic.improved): the closed form against hand values
and numeric integration, limits by construction over random specs, the paper design unchanged, the
CLI flags, the CI gate and the replayed targets."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from kickverify.analytic import generate as generate_paper
from kickverify.analytic import improved
from kickverify.analytic.improved import (PHASE_LABELS, build_plan, envelope_swing, envelope_swing_time,
                                          lambert_w0)
from kickverify.errors import SpecError
from kickverify.evaluate.audit import audit
from kickverify.evaluate.impact import impact_figures
from kickverify.spec import KickSpec
from kickverify.trajectory import KickTrajectory


@pytest.fixture(scope="module")
def kick(op2x):
    return improved.generate(op2x, KickSpec())


# ----------------------------------------------------------------------------- the closed form
@pytest.mark.parametrize("x, w", [(0.0, 0.0), (math.e, 1.0), (-1.0 / math.e, -1.0), (1.0, 0.5671432904097838),
                                  (-0.2, -0.25917110181907377), (2 * math.exp(2), 2.0), (-0.35, -0.7166388164560738)])
def test_lambert_w0_hand_values(x, w):
    assert lambert_w0(x) == pytest.approx(w, abs=1e-12)
    assert lambert_w0(x) * math.exp(lambert_w0(x)) == pytest.approx(x, abs=1e-14)


def test_envelope_swing_hand_values():
    """At t = T: θ̇ = ω_∞ (1 − 1/e), θ = ω_∞ T / e, θ̈ = ω_∞ / (T e); at t = 0 rest with θ̈ = ω_∞/T."""
    w, T = 3.5, 0.04
    th, om, al = envelope_swing(T, w, T)
    assert om == pytest.approx(w * (1 - 1 / math.e), rel=1e-14)
    assert th == pytest.approx(w * T / math.e, rel=1e-14)
    assert al == pytest.approx(w / (T * math.e), rel=1e-14)
    assert envelope_swing(0.0, w, T) == (0.0, 0.0, w / T)
    # the array form is the scalar form
    t = np.linspace(0, 0.3, 31)
    arr = envelope_swing(t, w, T)
    for i in (0, 7, 30):
        assert np.allclose([a[i] for a in arr], envelope_swing(float(t[i]), w, T), rtol=1e-14, atol=0)


def test_envelope_swing_time_inverts_the_law():
    w, T = 3.4, 0.033
    for t in (1e-4, 0.01, 0.033, 0.1, 0.2, 1.0, 30.0):
        angle = envelope_swing(t, w, T)[0]
        assert envelope_swing_time(angle, w, T) == pytest.approx(t, rel=1e-9, abs=1e-12)
    assert envelope_swing_time(0.0, w, T) == 0.0


def _rk4(f, y0, t_end, n):
    h = t_end / n
    y = np.array(y0, float)
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


@pytest.mark.parametrize("inertia, stall, no_load, gravity", [(0.444, 51.6, 3.87, 0.0), (0.8, 103.2, 3.87, 5.0),
                                                               (0.05, 3.0, 6.0, 0.4)])
def test_envelope_swing_against_rk4(inertia, stall, no_load, gravity):
    """(S1) is the exact solution of I θ̈ = τ_s (1 − θ̇/ω_0) − G from rest, T = I ω_0/τ_s,
    ω_∞ = ω_0 (1 − G/τ_s)."""
    T = inertia * no_load / stall
    w = no_load * (1 - gravity / stall)
    f = lambda y: np.array([y[1], (stall * (1 - y[1] / no_load) - gravity) / inertia])  # noqa: E731
    for t_end in (0.5 * T, 2 * T, 5 * T):
        th, om = _rk4(f, [0.0, 0.0], t_end, 4000)
        th_c, om_c, al_c = envelope_swing(t_end, w, T)
        assert th_c == pytest.approx(th, rel=1e-10, abs=1e-13)
        assert om_c == pytest.approx(om, rel=1e-10, abs=1e-13)
        assert al_c == pytest.approx(f([th, om])[1], rel=1e-9, abs=1e-12)


def test_plan_is_continuous_and_rests_at_both_ends():
    plan = build_plan(theta_kick=0.3, knee_offset=0.2, knee_rate=0.15, omega_inf=3.4, time_constant=0.034,
                      theta_pre=-0.12, theta_ext=0.1, alpha_continue=0.3, alpha_brake=120.0,
                      prepare_alphas=(60.0,), return_alphas=(50.0,))
    assert plan.phase_labels == PHASE_LABELS
    b = plan.phase_boundaries
    assert list(b) == sorted(b) and b[0] == 0.0
    # impact at the end of the swing, at θ_k with ω_k
    th, thd, _, k, kd, _ = plan.sample(plan.t_impact)
    assert th == pytest.approx(0.3, abs=1e-12) and thd == pytest.approx(plan.omega_kick, abs=1e-12)
    assert k == pytest.approx(0.2 - 0.15 * 0.3, abs=1e-12) and kd == pytest.approx(-0.15 * plan.omega_kick, abs=1e-12)
    assert plan.omega_kick == pytest.approx(3.4 * (1 - math.exp(-envelope_swing_time(0.42, 3.4, 0.034) / 0.034)))
    # θ, θ̇, k, k̇ continuous at every segment boundary; rest at 0 and at t_k
    for seg in plan.segments[1:]:
        before = plan.sample(seg.t0 - 1e-12)
        after = plan.sample(seg.t0)
        for i in (0, 1, 3, 4):
            assert after[i] == pytest.approx(before[i], abs=1e-8)
    assert plan.sample(0.0)[:2] == (0.0, 0.0)
    end = plan.sample(plan.t_kick - 1e-12)
    assert max(abs(x) for x in (end[0], end[1], end[3], end[4])) < 1e-8
    assert plan.sample(plan.t_kick) == (0.0,) * 6
    # sample_array is sample
    t = np.linspace(-0.01, plan.t_kick + 0.01, 777)
    arr = plan.sample_array(t)
    for i in (0, 100, 400, 776):
        assert np.allclose([a[i] for a in arr], plan.sample(float(t[i])), atol=1e-14, rtol=1e-14)


# ----------------------------------------------------------------------------- on the robot
def test_default_kick_contract(op2x, kick):
    tr = kick.trajectory
    paper = generate_paper(op2x, KickSpec()).trajectory
    assert tr.source == "analytic-improved"
    assert tr.joint_names == paper.joint_names
    assert tr.phase_labels == list(PHASE_LABELS)
    assert tr.t[0] == 0.0 and tr.impact_time == pytest.approx(kick.plan.t_impact)
    assert tr.impact_foot_speed > 1.5
    assert np.allclose(tr.q[0], op2x.leg_model().q_stance) and np.allclose(tr.q[-1], op2x.leg_model().q_stance)
    assert np.abs(tr.v[[0, -1]]).max() < 1e-8
    assert audit(op2x, tr).feasible


def test_impact_is_the_first_contact(op2x, kick):
    spec = kick.spec
    imp = impact_figures(op2x, kick.trajectory, spec)
    assert abs(imp.gap) < 5e-4  # linear interpolation of the 1 kHz samples at the impact time
    legx = improved._Leg(op2x)
    from kickverify.task.scenario import Scenario

    sc = Scenario.of(op2x, spec)
    p = kick.plan
    q = legx.pose(p.theta_kick, p.knee_kick)
    exact = impact_figures(op2x, kick.trajectory, spec, q=q, v=np.zeros_like(q), scenario=sc)
    assert abs(exact.gap) < 1e-8
    for th in np.linspace(p.theta_pre, p.theta_kick - 1e-4, 40):
        c = legx.contact(legx.pose(th, p.knee_offset - p.knee_rate * th), sc)
        assert np.linalg.norm(sc.ball_centre - c) > spec.ball_radius


def test_rates_are_the_derivatives_of_the_positions(kick):
    tr = kick.trajectory
    dt = tr.t[1] - tr.t[0]
    starts = np.array([s.t0 for s in kick.plan.segments] + [kick.plan.t_kick])
    ok = np.array([np.min(np.abs(starts - t)) > 2.5 * dt for t in tr.t[1:-1]])
    dq = (tr.q[2:] - tr.q[:-2]) / (2 * dt)
    dv = (tr.v[2:] - tr.v[:-2]) / (2 * dt)
    assert np.abs(dq - tr.v[1:-1])[ok].max() < 1e-3 * np.abs(tr.v).max()
    assert np.abs(dv - tr.a[1:-1])[ok].max() < 2e-2 * np.abs(tr.a).max()


def test_swing_rides_the_envelope(op2x, kick):
    """The thigh group is at its envelope at the start of the swing and near it at impact (the design
    uses the envelope, not a rectangle under it), and no group leaves it."""
    a = audit(op2x, kick.trajectory)
    thigh = next(x for x in a.actuators if x.name == "right_thigh_pitch")
    assert 0.95 < thigh.peak_usage <= 1.0
    assert kick.plan.omega_kick > 0.98 * kick.plan.omega_inf


@settings(max_examples=20, deadline=None, phases=[Phase.explicit, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow])
@given(distance=st.floats(0.14, 0.35), radius=st.floats(0.07, 0.12), lateral=st.floats(-0.05, 0.05),
       theta_ext=st.floats(0.05, 0.2))
def test_limits_by_construction_over_random_specs(op2x, distance, radius, lateral, theta_ext):
    spec = KickSpec(ball_distance=distance, ball_radius=radius, ball_lateral=lateral, theta_ext=theta_ext)
    try:
        k = improved.generate(op2x, spec)
    except SpecError as exc:  # only a ball beyond the leg's reach may stop the design
        assert str(exc).startswith("reach:"), str(exc)
        assert distance > 0.28
        return
    a = audit(op2x, k.trajectory)
    assert a.feasible, [c.detail for c in a.failed()]
    tr = k.trajectory
    assert np.allclose(tr.q[[0, -1]], op2x.leg_model().q_stance, atol=1e-9)
    assert k.exit_speed > 0


# ----------------------------------------------------------------------------- the CLI
def _cli(*args):
    return subprocess.run([sys.executable, "-m", "kickverify.cli", *args], capture_output=True, text=True)


def test_paper_design_unchanged_by_the_flag(op2x, tmp_path):
    """`analytic` with no --design is `--design paper`, and both are generate() bit for bit."""
    default, paper = tmp_path / "default.npz", tmp_path / "paper.npz"
    r1 = _cli("analytic", "--json", "--out", str(default))
    r2 = _cli("analytic", "--json", "--design", "paper", "--out", str(paper))
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    f1, f2 = json.loads(r1.stdout), json.loads(r2.stdout)
    f1.pop("trajectory_file"), f2.pop("trajectory_file")
    assert f1 == f2
    direct = generate_paper(op2x, KickSpec()).trajectory
    for path in (default, paper):
        tr = KickTrajectory.load(path)
        assert tr.source == "analytic"
        for name in ("t", "q", "v", "a", "tau", "phase"):
            assert np.array_equal(getattr(tr, name), getattr(direct, name))


def test_cli_improved(tmp_path, kick):
    out = tmp_path / "improved.npz"
    r = _cli("analytic", "--design", "improved", "--json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    f = json.loads(r.stdout)
    assert f["design"] == "improved" and f["impact"] == "balanced"
    assert f["theta_kick"] == pytest.approx(kick.plan.theta_kick, abs=1e-12)
    tr = KickTrajectory.load(out)
    assert tr.source == "analytic-improved" and np.array_equal(tr.q, kick.trajectory.q)
    r = _cli("analytic", "--design", "improved")
    assert r.returncode == 0 and "swing law: omega_inf" in r.stdout


@pytest.mark.parametrize("args, words", [(("--design", "improved", "--omega", "3"), "--omega applies to the paper"),
                                         (("--impact", "distance"), "--impact applies to --design improved"),
                                         (("--design", "improved", "--ball-distance", "0.35", "--ball-radius", "0.07"),
                                          "reach:"),
                                         (("--design", "curved",), "invalid choice")])
def test_cli_improved_errors(args, words):
    r = _cli("analytic", *args)
    assert r.returncode == 2
    assert words in r.stderr and len(r.stderr.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- gate and targets
@pytest.fixture(scope="module")
def optima(op2x):
    from kickverify.ocp import solve

    spec = KickSpec()
    foot = solve(op2x, spec, "foot-speed")
    return {"foot-speed": foot, **{o: solve(op2x, spec, o, known={"foot-speed": foot.trajectory})
                                   for o in ("ball-speed", "distance")}}


def test_check_gate_improved(op2x, optima, monkeypatch):
    """The gate audits the improved kick and compares its ball speed and distance (impact model)
    with the ball-speed and distance optima: 0.97 lies between the two ratios (0.961, 0.982). The
    optima are the module's (solved once; `kickverify check --design improved` solves them itself)."""
    import kickverify.ocp
    from kickverify.reports.check import junit_xml, run_check

    monkeypatch.setattr(kickverify.ocp, "solve", lambda robot, spec, objective, **kw: optima[objective])
    checks, summary = run_check(op2x, KickSpec(), 0.97, design="improved")
    assert summary["design"] == "improved"
    assert set(summary["ratios"]) == {"ball-speed", "distance"}
    assert summary["ratio"] == min(summary["ratios"].values()) >= 0.95
    assert summary["ratios"]["ball-speed"] >= 0.97 > summary["ratios"]["distance"]
    assert summary["failed"] == ["ratio to optimum (distance)"] and not summary["passed"]
    names = [c.name for c in checks]
    assert "ratio to optimum (ball-speed)" in names and "envelope right_thigh_pitch" in names
    assert b"ratio to optimum (distance)" in junit_xml(checks, op2x.name)


def test_replayed_targets_fixed_trunk(op2x, kick, optima):
    """≥ 95 % of the optimum on replayed distance and replayed ball speed along the kick, trunk fixed."""
    from kickverify.evaluate.bound import replayed_figures
    from kickverify.sim.replay import replay

    mine = replayed_figures(replay(op2x, kick.trajectory, "fixed-trunk"))
    for objective in ("ball-speed", "distance"):
        best = replayed_figures(replay(op2x, optima[objective].trajectory, "fixed-trunk"))[objective]
        assert mine[objective] >= 0.95 * best, (objective, mine[objective], best)
