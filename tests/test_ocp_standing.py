"""The kick OCP standing on one leg (ocp.standing): model, contact rows, a solve and its checks."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from kickverify.ocp.standing import COP_MARGIN, FZ_MIN_FRACTION, StandingKickOCP, standing_model
from kickverify.spec import KickSpec


@pytest.fixture(scope="module")
def model(op2x):
    return standing_model(op2x)


def test_standing_model_holds_the_pose_with_the_weight_on_the_sole(op2x, model):
    """At rest in the single-support pose the root's generalised forces are the weight, up, and its
    moment about the sole; the lean puts the CoM above the sole frame laterally (task.stance)."""
    leg, info = model
    qt = leg.tree_q(leg.q_stance)
    m = leg.pin_model
    d = m.createData()
    tau = leg.coupling.T @ pin.rnea(m, d, qt, np.zeros(m.nv), np.zeros(m.nv))
    c = pin.centerOfMass(m, d, qt)
    p = info["sole_world"].translation
    mg = op2x.total_mass() * 9.81
    assert np.allclose(tau[:3], [0, 0, mg], atol=1e-9)
    assert np.allclose(tau[3:6], np.cross(c - p, [0, 0, mg]), atol=1e-9)
    assert abs(c[1] - p[1]) < 1e-6  # the CoP of the static pose is under the sole frame laterally
    # the same pose in the robot's own model: the support sole where the re-rooted model puts it
    pin.framesForwardKinematics(m, d, qt)
    assert np.allclose(d.oMf[m.getFrameId(op2x.kick.support)].translation, p, atol=1e-12)


def test_contact_rows_by_hand(op2x):
    """The contact rows of one knot for hand-made wrenches: on the limits, inside, outside."""
    ocp = StandingKickOCP(op2x, KickSpec(), "foot-speed", knots=20)
    info = ocp._info
    W = info["weight"]
    (hx, hy), (cx, cy) = info["sole_half"], info["sole_centre"]
    n = ocp.leg.nq

    def rows(wrench):
        got = []

        def add(expr, lo, hi):
            got.append((np.array(ocp.ca.DM(ocp.ca.evalf(expr))).ravel(), lo, hi))
        tau = ocp.ca.DM(np.concatenate([wrench, np.zeros(n - 6)]))
        ocp._dynamics_rows(add, tau, ocp.ca.DM.zeros(len(ocp.leg.actuators)), np.ones(n))
        return got

    def ok(wrench):
        return all(np.all(v >= np.asarray(lo) - 1e-12) and np.all(v <= np.asarray(hi) + 1e-12)
                   for v, lo, hi in rows(wrench))

    fz = W
    x_hi = cx + hx - COP_MARGIN
    assert ok([0, 0, fz, 0, 0, 0])                                     # weight at the sole frame
    assert ok([0, 0, fz, 0, -x_hi * fz, 0])                            # CoP on its front limit
    assert not ok([0, 0, fz, 0, -(x_hi + 0.005) * fz, 0])              # ... 5 mm beyond it
    mu = info["mu"] / np.sqrt(2)
    assert ok([mu * fz * 0.99, 0, fz, 0, 0, 0]) and not ok([mu * fz * 1.01, 0, fz, 0, 0, 0])
    assert not ok([0, 0, 0.9 * FZ_MIN_FRACTION * W, 0, 0, 0])         # the foot unloads
    assert not ok([0, 0, fz, 0, 0, 1.01 * info["mu"] * info["torsion_radius"] * fz])  # it would spin


@pytest.mark.slow
def test_standing_solve_is_dynamically_consistent_and_inside_the_contact_model(op2x):
    """A coarse solve: converged, the numeric residual small, the planned wrench equal to the one
    the robot's own floating-base model needs with the support foot held, contact limits kept."""
    from kickverify.analytic import generate

    spec = KickSpec()
    ocp = StandingKickOCP(op2x, spec, "foot-speed", knots=40)
    sol = ocp.solve(warm=generate(op2x, spec).trajectory)
    assert sol.stats.success and sol.stats.max_dynamics_defect < 1e-5
    tr = sol.trajectory
    assert tr.contact_wrench is not None and tr.joint_names[0] == op2x.kick.joints[0]
    fig = ocp.contact_figures(tr)
    assert fig["min_normal_force_fraction"] >= FZ_MIN_FRACTION - 1e-6
    assert fig["min_normal_force_n"] == pytest.approx(tr.contact_wrench[:, 2].min())
    assert fig["min_normal_force_n"] == pytest.approx(fig["min_normal_force_fraction"] * op2x.total_mass() * 9.81)
    assert fig["max_friction_ratio"] <= ocp._info["mu"] + 1e-6
    assert fig["min_cop_margin_m"] >= COP_MARGIN - 1e-6
    assert sol.impact_foot_speed > 1.8  # the whole body helps: above the fixed-trunk optimum (1.79 m/s)
    # independent: the original floating model, base moving so that the support sole stays still,
    # against the OCP's wrench at the knots
    kn = sol.knots
    W_ocp = ocp._coordinate_torques(kn["q"], kn["v"], kn["a"], kn["tau_act"])[:, :6]
    names = ocp.leg.joint_names[6:]
    cols = [op2x.index(j) for j in names]
    m = op2x.pin_model
    d = m.createData()
    fid = m.getFrameId(op2x.kick.support)
    jf = m.frames[fid].parentJoint
    sole_world = ocp._info["sole_world"]
    for k in np.linspace(0, len(kn["t"]) - 1, 9).astype(int):
        qi, vi, ai = op2x.stance.copy(), np.zeros(op2x.nq), np.zeros(op2x.nq)
        qi[cols], vi[cols], ai[cols] = kn["q"][k, 6:], kn["v"][k, 6:], kn["a"][k, 6:]
        q = op2x.pin_configuration(qi)
        pin.framesForwardKinematics(m, d, q)
        base = sole_world * d.oMf[fid].inverse() * d.oMi[1]  # the trunk placement that puts the sole in place
        q[:3], q[3:7] = base.translation, pin.Quaternion(base.rotation).coeffs()
        v, a = op2x.pin_velocity(vi), op2x.pin_velocity(ai)
        J = pin.computeJointJacobian(m, d, q, jf)
        Jb, Jj = J[:, :6], J[:, 6:]
        v[:6] = -np.linalg.solve(Jb, Jj @ v[6:])
        pin.forwardKinematics(m, d, q, v, np.zeros(m.nv))
        a[:6] = -np.linalg.solve(Jb, Jj @ a[6:] + d.a[jf].vector)
        tau = pin.rnea(m, d, q, v, a)
        f_joint = pin.Force(np.linalg.solve(Jb.T, tau[:6]))  # on the foot, in its joint frame
        f_sole = m.frames[fid].placement.actInv(f_joint)      # at the sole, in the sole's axes
        assert np.allclose(f_sole.vector, W_ocp[k], atol=1e-6), k


@pytest.mark.slow
def test_standing_optimum_replays_standing_as_planned(op2x):
    """The standing optimum (whole envelope: the upper bound), replayed in MuJoCo from its pose
    with the whole-body tracker (sim.wholebody): no fall, the support foot slips less than 5 mm,
    the foot meets the ball within 3 % of the planned speed and 5 ms of the planned time, and the
    ball goes further than the analytic kick's standing replay (2.39 m). At the plan's own states
    the tracker's model gives the plan's torques and floor wrench (plan and replay agree)."""
    from kickverify.analytic import generate
    from kickverify.sim.actuation import ActuatorController
    from kickverify.sim.replay import replay
    from kickverify.sim.wholebody import WholeBodyTracker

    spec = KickSpec()
    # 60 intervals over at most 0.5 s each way keep it quick and accurate (the default 1 s bounds
    # need the refinement to 200 intervals: tests/test_golden_walking.py replays that one)
    ocp = StandingKickOCP(op2x, spec, "foot-speed", knots=60, t_bounds=(0.05, 0.5))
    sol = ocp.solve(warm=generate(op2x, spec).trajectory)
    assert sol.stats.relative_integration_defect < 0.02  # 1.5 %: a plan that the forward simulation confirms
    tr = sol.trajectory
    # the tracker's law on the knots themselves (between knots the plan's torque is interpolated)
    kn = sol.knots
    tau_knots = ocp._coordinate_torques(kn["q"], kn["v"], kn["a"], kn["tau_act"])
    names = list(ocp.leg.joint_names[6:])
    at_knots = replace(tr, t=kn["t"], joint_names=names, q=kn["q"][:, 6:], v=kn["v"][:, 6:], a=kn["a"][:, 6:],
                       tau=tau_knots[:, 6:], contact_wrench=tau_knots[:, :6], phase=np.zeros(len(kn["t"]), int))
    wb = WholeBodyTracker(op2x, at_knots, ActuatorController(op2x))
    At = wb.leg.actuation[:, 6:].T
    for k in range(0, len(kn["t"]), 7):
        tau = At @ wb.torques(kn["q"][k, 6:], kn["v"][k, 6:], float(kn["t"][k]))
        assert np.allclose(tau, tau_knots[k, 6:], atol=1e-6), k
        assert np.allclose(wb.wrench, tau_knots[k, :6], atol=1e-6), k
    res = replay(op2x, tr, "standing", spec=spec)
    assert not res.fell and res.valid_kick
    assert res.support_slip_m < 0.005
    assert res.impact_foot_speed == pytest.approx(sol.impact_foot_speed, rel=0.03)
    assert abs(res.impact_time - sol.t_impact) < 0.005
    assert res.kick_distance_m > 2.39


@pytest.mark.slow
def test_solve_standing_json_has_the_contact_figures_on_top(tmp_path):
    """Issue 11's target: `kickverify solve --mode standing --json` (OP2X, 20 intervals refined
    as the defect asks) prints min_cop_margin_m >= 0, max_friction_ratio <= mu and
    min_normal_force_n > 0 at the top of its object, the same figures as its "contact" table."""
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "kickverify.cli", "solve", "--mode", "standing", "--knots", "20",
                          "--starts", "analytic", "--json", "--out", str(tmp_path / "o.npz")],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    c = d["contact"]
    assert d["mode"] == "standing" and d["success"]
    for key in ("min_cop_margin_m", "max_friction_ratio", "min_normal_force_n"):
        assert d[key] == c[key]
    assert d["min_cop_margin_m"] >= 0 and d["min_normal_force_n"] > 0
    assert d["max_friction_ratio"] <= c["friction_coefficient"]
