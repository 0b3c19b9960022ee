"""The improved design's group law (§7, kickverify.analytic.group): the closed form (G1)-(G2)
against numeric integration and finite differences, the line law as one point of it, the pieces
of the plan, and the designs it makes for a directed (+20 deg) and a lateral (-90 deg) kick:
within every limit (the audit, independently of the design's check), the feet rule at every
sample and MuJoCo's own geom distances, the aim, and the replayed figures (golden, README "The
improved design")."""

import math

import mujoco
import numpy as np
import pytest

from kickverify.analytic import group, improved
from kickverify.errors import SpecError
from kickverify.spec import KickSpec
from kickverify.task.scenario import Scenario, auto_kicking_robot


@pytest.fixture(scope="module")
def robot():
    from kickverify.robot import load_robot

    return load_robot("op2x")


_KICKS = {}


def designed(robot, psi, swing_law="auto"):
    """(spec, kicking robot, improved kick with ``swing_law``), made once per module."""
    if (psi, swing_law) not in _KICKS:
        spec = KickSpec(kick_direction_deg=psi)
        leg = auto_kicking_robot(robot, spec)
        _KICKS[psi, swing_law] = spec, leg, improved.generate(leg, spec, swing_law=swing_law)
    return _KICKS[psi, swing_law]


def test_group_law_closed_form_against_integration():
    """(G2) is the integral of (G1) mapped by A⁻¹: q(t_s) = q_k, q̇(0) = 0, q̇ the trapezoidal
    derivative of q and q̈ of q̇ (central differences), q(t) − q(0) the trapezoidal integral of q̇,
    and each group's speed A q̇ = W (1 − e^{−t/T}) at a time by hand."""
    rng = np.random.default_rng(3)
    n = 4
    A = np.eye(n) + np.tril(rng.uniform(-0.5, 0.5, (n, n)), -1)
    W, T, ts = rng.uniform(-4, 4, n), rng.uniform(0.01, 0.3, n), 0.35
    qk = rng.uniform(-1, 1, n)
    m = group.Move("group", 0.0, ts, qk, None, W=W, T=T, A_inv=np.linalg.inv(A))
    t = np.linspace(0.0, ts, 20001)
    q, v, a = m.sample(t)
    assert np.allclose(q[-1], qk, atol=1e-14) and np.allclose(v[0], 0.0, atol=1e-15)
    h = t[1] - t[0]
    assert np.allclose((q[2:] - q[:-2]) / (2 * h), v[1:-1], atol=1e-5)  # O(h² W/T²)
    assert np.allclose((v[2:] - v[:-2]) / (2 * h), a[1:-1], atol=1e-4 * np.abs(a).max())
    integral = np.concatenate([np.zeros((1, n)), np.cumsum(0.5 * (v[1:] + v[:-1]) * h, axis=0)])
    assert np.allclose(q - q[0], integral, atol=1e-8)
    k = 7000
    assert np.allclose(A @ v[k], W * (1.0 - np.exp(-t[k] / T)), atol=1e-12)
    # q_pre by hand: q_k − A⁻¹ W (t_s − T (1 − e^{−t_s/T}))
    assert np.allclose(q[0], qk - np.linalg.solve(A, W * (ts - T * (1.0 - np.exp(-ts / T)))), atol=1e-13)


def test_rest_and_line_moves():
    """A rest-to-rest move ends at rest at q1 after 2/√α with u(½ t) = ½; a line move decelerates
    at α along its unit direction; both against finite differences."""
    q0, q1 = np.array([0.1, -0.2, 0.3]), np.array([0.4, 0.0, -0.1])
    m = group.Move("rest", 0.0, 2.0 / math.sqrt(9.0), q0, q1, alpha=9.0)
    t = np.linspace(0.0, m.t1, 4001)
    q, v, a = m.sample(t)
    assert np.allclose(q[0], q0) and np.allclose(q[-1], q1, atol=1e-12) and np.allclose(v[[0, -1]], 0.0, atol=1e-12)
    assert np.allclose(q[2000], 0.5 * (q0 + q1), atol=1e-12)
    h = t[1] - t[0]
    assert np.allclose((q[2:] - q[:-2]) / (2 * h), v[1:-1], atol=1e-3)  # h α: the acceleration jumps at the middle
    u = np.array([0.6, 0.0, 0.8])
    ln = group.Move("line", 0.0, 0.5, q0, u, alpha=2.0, speed0=1.0)
    q, v, a = ln.sample(np.array([0.0, 0.25, 0.5]))
    assert np.allclose(q[2], q0 + (1.0 * 0.5 - 0.5 * 2.0 * 0.25) * u) and np.allclose(v[2], 0.0)
    assert np.allclose(a, -2.0 * u)


def test_group_brake_closed_form():
    """(B1): each group's speed A q̇ falls linearly from ω_c to 0 at its own τ_a and stays there; q̇
    is the central-difference derivative of q and q̈ of q̇ away from the stops; q − q_c the
    trapezoidal integral of q̇; the end pose q_c + A⁻¹ (ω_c τ/2) by hand."""
    rng = np.random.default_rng(5)
    n = 4
    A = np.eye(n) + np.tril(rng.uniform(-0.5, 0.5, (n, n)), -1)
    w, tau = rng.uniform(-4, 4, n), np.array([0.05, 0.12, 0.08, 0.2])
    qc = rng.uniform(-1, 1, n)
    m = group.Move("brake", 0.0, tau.max(), qc, None, W=w, T=tau, A_inv=np.linalg.inv(A))
    t = np.linspace(0.0, 0.2, 20001)
    q, v, a = m.sample(t)
    speeds = v @ A.T
    for g in range(n):
        assert np.allclose(speeds[:, g], w[g] * np.clip(1.0 - t / tau[g], 0.0, None), atol=1e-12)
    h = t[1] - t[0]
    away = np.all(np.abs(t[1:-1, None] - tau[None, :]) > 2 * h, axis=1)
    assert np.allclose(((q[2:] - q[:-2]) / (2 * h))[away], v[1:-1][away], atol=1e-9)
    assert np.allclose(((v[2:] - v[:-2]) / (2 * h))[away], a[1:-1][away], atol=1e-7)
    integral = np.concatenate([np.zeros((1, n)), np.cumsum(0.5 * (v[1:] + v[:-1]) * h, axis=0)])
    assert np.allclose(q - qc, integral, atol=1e-8)
    assert np.allclose(q[-1], qc + np.linalg.solve(A, 0.5 * w * tau), atol=1e-13)
    assert np.allclose(v[-1], 0.0, atol=1e-15) and np.allclose(a[-1], 0.0, atol=1e-15)


def test_the_line_brake_is_a_point_of_the_group_brake():
    """With every τ_a equal, (B1) from group speeds A (s u) is the constant deceleration s/τ along u
    (the line Move): the same poses, speeds and accelerations to rounding."""
    rng = np.random.default_rng(6)
    A = np.eye(3) + np.tril(rng.uniform(-0.5, 0.5, (3, 3)), -1)
    u = np.array([0.6, 0.0, -0.8])
    q0, speed, tau = np.array([0.2, 0.1, -0.3]), 4.0, 0.16
    brake = group.Move("brake", 0.0, tau, q0, None, W=A @ (speed * u), T=np.full(3, tau), A_inv=np.linalg.inv(A))
    line = group.Move("line", 0.0, tau, q0, u, alpha=speed / tau, speed0=speed)
    t = np.linspace(0.0, tau * (1 - 1e-12), 97)
    for x, y in zip(brake.sample(t), line.sample(t)):
        assert np.allclose(x, y, atol=1e-12)


def test_the_line_law_is_a_point_of_the_group_law(robot):
    """The NLP's start, every T_a = T and W = ω_∞ A e, is the line design's swing: the same poses
    and speeds at every time of the swing (to 1e-9), the same impact."""
    spec = KickSpec(kick_direction_deg=20.0)
    line = improved.generate(robot, spec, swing_law="line")
    legx = improved._Leg(robot)
    sc = Scenario.of(robot, spec)
    # the line design's search again, as generate runs it (the turn and twist left on legx)
    inner = 1.0 if float((sc.support_foot.mean(axis=0) - sc.contact_stance) @ sc.lateral_axis_stance) > 0 else -1.0
    candidates, _ = improved._turned_search(legx, sc, spec, "balanced",
                                            inner * improved.EDGE_FRACTIONS[0] * (sc.half_width - improved.EDGE_MARGIN))
    plan = improved._first_plan(legx, spec, candidates[:improved.PLAN_TRIES], sc)
    assert plan.theta_kick == pytest.approx(line.plan.theta_kick, abs=1e-12)
    law = group._Law(legx, sc, spec, "balanced")
    x0 = group._start(legx, plan)
    times = np.linspace(0.0, plan.t_swing, 50)
    _, q, v, _, _ = law.swing(x0, times)
    tr = line.trajectory
    b1 = plan.phase_boundaries[1]
    th, thd, _, k, kd, _ = plan.sample_array(b1 + times[:-1])
    s, sd, _, w, wd, _ = plan.sample_turn_array(b1 + times[:-1])
    q_line = np.array([legx.pose(a, b, c, d) for a, b, c, d in zip(th, k, s, w)])
    assert np.allclose(q[:-1], q_line, atol=1e-9)
    assert np.allclose(v[-1], legx.direction(1.0, -plan.knee_rate) * plan.omega_kick, atol=1e-9)
    f, _, _ = law.kick(x0)
    assert f.ball_exit_speed == pytest.approx(line.exit_speed, rel=1e-9)
    assert tr.impact_time == pytest.approx(plan.t_impact, abs=1e-12)


def _feet_distance(robot, kicking, tr):
    """MuJoCo's own least distance between the kicking foot's and the support foot's collision
    geoms every 5 ms, and the kicking foot's least distance to the floor once it has left the stance."""
    m = robot.mj_model
    d = mujoco.MjData(m)

    def geoms(site):
        b = m.site_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)]
        return [g for g in np.where(m.geom_bodyid == b)[0] if m.geom_contype[g] or m.geom_conaffinity[g]]

    kick_g, support_g = geoms(kicking.kick.sole), geoms(kicking.kick.support)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    fromto = np.zeros(6)
    cols = [robot.index(j) for j in kicking.kick.joints]
    feet = low = np.inf
    for i in range(0, len(tr.t), 5):
        q = np.array(robot.stance, float)
        q[cols] = tr.q[i]
        d.qpos[:] = robot.mj_qpos(q, base_pos=robot.stance_base_position())
        mujoco.mj_kinematics(m, d)
        feet = min(feet, min(mujoco.mj_geomDistance(m, d, g, h, 0.05, fromto) for g in kick_g for h in support_g))
        if 0.05 < tr.t[i] < tr.t[-1] - 0.05:
            low = min(low, min(mujoco.mj_geomDistance(m, d, g, floor, 0.05, fromto) for g in kick_g))
    return feet, low


@pytest.mark.parametrize("psi,swing_law", [(20.0, "auto"), (-90.0, "auto"), (0.0, "group")])
def test_group_design_within_every_limit_and_replayed(robot, psi, swing_law):
    """+20 deg (right foot, toe), -90 deg (right foot, side edge) and straight ahead with
    swing_law="group" (the leg turned to 0 deg, its hip yaw and roll swinging): the group law is chosen; the
    audit passes (every envelope, every range, independently of the design's own check); the 3-D
    OCP's feet rule holds at every 1 kHz sample and MuJoCo's own geom distances keep the feet
    apart and the kicking foot off the floor; the impact model's ball leaves along ψ with no slide
    across it; replayed with the trunk fixed, the foot meets the ball at the planned speed (1 %)
    and the ball leaves within 1 deg of ψ. Golden figures (2026-12-24, README "The improved design"):
    +20 deg 4.55 m planned, 4.69 m replayed (line law 3.37 / 3.44 m), every group braking on its own
    (B1); -90 deg 2.05 / 2.14 m (1.36 / 1.41 m), where the line brake stays; 0 deg 2.91 / 3.08 m
    (the sagittal line design 2.55 / 2.66 m), the line brake (2026-12-25)."""
    from kickverify.evaluate.audit import FEET_RULE_TOL, audit, feet_rule
    from kickverify.sim.replay import replay

    spec, leg, k = designed(robot, psi, swing_law)
    assert k.swing_law == "group" and isinstance(k.plan, group.GroupPlan) and k.swing_law_note == ""
    if psi == 0.0:  # a 3-D kick straight ahead: the hip yaw swings, and the feet rule is evaluated
        yaw = improved._Leg(leg).turn_coordinates()[0]  # (the NLP's foot reaches the rule's plane: a time)
        assert np.ptp(k.trajectory.q[:, yaw]) > 0.1
        assert not math.isnan(feet_rule(leg, spec, k.trajectory)[1])
    a = audit(leg, k.trajectory)
    assert a.feasible, [c.detail for c in a.failed()]
    assert a.max_usage <= 1.0
    assert feet_rule(leg, spec, k.trajectory, step=1)[0] <= FEET_RULE_TOL
    feet, low = _feet_distance(robot, leg, k.trajectory)
    assert feet > 0.0 and low > 0.0
    assert k.launch_direction_deg == pytest.approx(psi, abs=1e-6)
    assert abs(k.slip_speed) < 1e-6
    assert abs(k.trajectory.parameters["edge_offset"]) <= Scenario.of(leg, spec).half_width - improved.EDGE_MARGIN + 1e-9
    assert k.trajectory.phase_labels == ["prepare", "swing", "continue", "return"]
    assert k.trajectory.impact_time == pytest.approx(k.plan.t_impact, abs=1e-12)
    res = replay(robot, k.trajectory, "fixed-trunk", spec=spec)
    assert res.valid_kick and abs(res.launch_direction_error_deg) < 1.0
    assert res.impact_foot_speed == pytest.approx(k.trajectory.impact_foot_speed, rel=0.01)
    golden = {20.0: (4.547, 4.694), -90.0: (2.051, 2.137), 0.0: (2.915, 3.077)}[psi]
    tau = k.plan.brake_times
    assert k.plan.brake_law == {20.0: "group", -90.0: "line", 0.0: "line"}[psi]
    if psi == 20.0:  # the groups stop at their own times; each at rest after its τ_a
        assert np.ptp(tau) > 0.05
        brake = next(m for m in k.plan.moves if m.kind == "brake")
        A = np.linalg.inv(brake.A_inv)
        first = int(np.argmin(tau))
        speeds = brake.sample(np.array([0.0, tau[first] + 1e-6, brake.t1 - brake.t0 + 1e-9]))[1] @ A.T
        assert abs(speeds[0, first]) > 0.1 and abs(speeds[1, first]) < 1e-12 and np.allclose(speeds[2], 0.0, atol=1e-12)
    assert k.distance == pytest.approx(golden[0], rel=0.01)
    assert res.kick_distance_m == pytest.approx(golden[1], rel=0.01)
    line = improved.generate(leg, spec, swing_law="line")
    assert k.exit_speed > line.exit_speed and k.distance > line.distance


def test_straight_kick_and_the_line_law_are_untouched(robot):
    """Straight ahead the default (auto) does not try the group law (the sagittal design and its
    goldens stay; swing_law="group" does, above), and
    swing_law="line" gives the line design bit for bit; a bad swing law is a one-line error."""
    straight = improved.generate(robot, KickSpec())
    assert straight.swing_law == "line" and straight.figures()["swing_law"] == "line"
    assert straight.distance == pytest.approx(improved.generate(robot, KickSpec(), swing_law="line").distance, abs=0)
    with pytest.raises(SpecError, match="swing law 'bogus': use one of auto, line, group"):
        improved.generate(robot, KickSpec(), swing_law="bogus")


def test_cli_swing_law(tmp_path):
    import json
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", "--design", "improved", "--direction", "10",
                          "--json"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    f = json.loads(run.stdout)
    assert f["swing_law"] == "group" and len(f["group_W"]) == 5 and f["launch_direction_deg"] == pytest.approx(10.0, abs=1e-6)
    assert f["brake_law"] in ("line", "group") and len(f["brake_times"]) == 5 and min(f["brake_times"]) > 0.0
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", "--design", "improved", "--direction", "10",
                          "--swing-law", "line", "--json"], capture_output=True, text=True)
    assert run.returncode == 0 and json.loads(run.stdout)["swing_law"] == "line"
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", "--design", "improved", "--swing-law",
                          "group", "--json"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    f = json.loads(run.stdout)
    assert f["swing_law"] == "group" and f["kick_direction_deg"] == 0.0 and abs(f["launch_direction_deg"]) < 1e-6
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", "--swing-law", "line"],
                         capture_output=True, text=True)
    assert run.returncode == 2 and "--design improved" in run.stderr and len(run.stderr.strip().splitlines()) == 1


@pytest.mark.slow   # seven designs with the group law (~2 min)
@pytest.mark.parametrize("psi,distance", [(-35.0, 0.18), (-10.0, 0.24), (5.0, 0.20), (30.0, 0.22), (45.0, 0.20),
                                          (-90.0, 0.15), (90.0, 0.28)])
def test_group_designs_over_directions_and_balls(robot, psi, distance):
    """Property over directions and balls (lateral ones too): a design is built or refused in one line; a built one
    is within every limit (audit), keeps the feet rule, aims the impact model's ball at ψ and, when
    the group law is used, scores at least the line law's figure (balanced: exit speed × distance)."""
    from kickverify.evaluate.audit import FEET_RULE_TOL, audit, feet_rule

    spec = KickSpec(kick_direction_deg=psi, ball_distance=distance)
    leg = auto_kicking_robot(robot, spec)
    try:
        k = improved.generate(leg, spec)
    except SpecError as exc:
        assert "\n" not in str(exc)
        return
    assert audit(leg, k.trajectory).feasible
    assert feet_rule(leg, spec, k.trajectory, step=1)[0] <= FEET_RULE_TOL
    assert k.launch_direction_deg == pytest.approx(psi, abs=1e-3)
    if k.swing_law == "group":
        line = improved.generate(leg, spec, swing_law="line")
        assert k.exit_speed * k.distance >= line.exit_speed * line.distance


@pytest.mark.slow   # the straight group design and three 3-D optima (~1.5 min)
def test_check_gate_of_the_straight_group_design(robot):
    """`kickverify check --design improved --swing-law group` straight ahead: the 3-D kick is held
    against the 3-D optima (which bound it), with the feet rule among the checks; the impact
    model's ratios (2026-12-25: ball speed 0.91, distance 0.82 of the 3-D ball-speed and distance
    optima) are below 1."""
    from kickverify.reports.check import run_check

    checks, summary = run_check(robot, KickSpec(), 0.5, design="improved", swing_law="group")
    assert summary["swing_law"] == "group" and summary["optimum_plane"] == "3d"
    assert "within the optimum's feet rule" in [c.name for c in checks]
    assert summary["passed"], summary["failed"]
    assert 0.5 < summary["ratios"]["distance"] < 1.0 and 0.5 < summary["ratios"]["ball-speed"] < 1.0


@pytest.mark.slow   # a report without the in-walk section or renders: the straight group design, three 3-D optima (~1 min)
def test_report_of_the_straight_group_design(tmp_path):
    """`kickverify report --swing-law group` straight ahead: the improved design is the group law's
    3-D kick, its optima are the 3-D ones (no standing optimum, planned in the sagittal plane), and
    they bound it replayed: 3.08 m against the 3-D distance optimum's 3.63 m (2026-12-25), where the
    sagittal distance optimum replays to 2.74 m."""
    import json

    from kickverify.reports.report import run_report

    run_report(out=str(tmp_path / "rep"), progress=False, render=False, in_walk_trials=0, workers=0, swing_law="group")
    j = json.loads((tmp_path / "rep" / "results.json").read_text())
    assert "standing" not in j["trajectories"]
    assert any("(the group law)" in f for f in j["findings"] if f.startswith("**The improved design**"))
    mine = j["replays"]["improved/fixed-trunk"]["kick_distance_m"]
    best = j["replays"]["distance/fixed-trunk"]["kick_distance_m"]
    assert mine == pytest.approx(3.077, rel=0.01) and 3.3 < best and mine < best
