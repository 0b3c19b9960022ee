"""The kick OCP on the OP2X: solves, respects every limit, agrees with numeric Pinocchio."""

import json
import subprocess
import sys

import numpy as np
import pytest

from kickverify.evaluate.audit import ENVELOPE_TOL, audit
from kickverify.evaluate.impact import impact_figures
from kickverify.errors import InfeasibleKickError
from kickverify.ocp import solve
from kickverify.ocp.problem import KickOCP
from kickverify.spec import KickSpec
from kickverify.task.actuator import envelope_excess

KNOTS = 60


@pytest.fixture(scope="module")
def foot(op2x):
    return solve(op2x, KickSpec(), "foot-speed", knots=KNOTS)


@pytest.fixture(scope="module")
def ball(op2x):
    return solve(op2x, KickSpec(), "ball-speed", knots=KNOTS)


def test_solves_with_small_defects(foot):
    s = foot.stats
    assert s.success and s.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert s.constraint_violation < 1e-6
    assert s.max_dynamics_defect < 1e-5          # numeric RNEA residual at the knots, N m
    assert s.max_integration_defect < 2e-2       # forward simulation of each interval


def test_solution_within_every_limit(op2x, foot):
    a = audit(op2x, foot.trajectory)
    assert a.feasible, [c.detail for c in a.failed()]
    # the knots ride the whole envelope (ENVELOPE_MARGIN = 1): between knots the 1 kHz motion may
    # leave it by the curvature of v only, a small fraction of stall (the audit's tolerance)
    leg = op2x.leg_model()
    for k, act in enumerate(leg.actuators):
        excess = envelope_excess(a.actuators[k].torque, act.stall_torque, act.no_load_speed, a.actuators[k].speed)
        assert excess <= ENVELOPE_TOL, act.name


def test_rest_at_stance_and_ball_contact(op2x, foot):
    tr = foot.trajectory
    leg = op2x.leg_model()
    assert np.allclose(tr.q[0], leg.q_stance, atol=1e-8) and np.allclose(tr.q[-1], leg.q_stance, atol=1e-8)
    assert np.abs(tr.v[0]).max() < 1e-8 and np.abs(tr.v[-1]).max() < 1e-8
    k = foot.knots
    i = int(np.argmin(np.abs(k["t"] - foot.t_impact)))
    imp = impact_figures(op2x, tr, KickSpec(), q=k["q"][i], v=k["v"][i])
    assert abs(imp.gap) < 1e-6                   # the toe's contact point is on the ball's surface
    assert imp.normal_speed > 0


def test_symbolic_and_numeric_impact_agree(op2x, foot):
    """CasADi's effective mass and ball speed (the objective) equal the numeric computation."""
    k = foot.knots
    i = int(np.argmin(np.abs(k["t"] - foot.t_impact)))
    imp = impact_figures(op2x, foot.trajectory, KickSpec(), q=k["q"][i], v=k["v"][i])
    assert imp.effective_mass == pytest.approx(foot.effective_mass, rel=1e-9)
    assert imp.ball_exit_speed == pytest.approx(foot.ball_exit_speed, rel=1e-9)
    assert imp.foot_speed_kick == pytest.approx(foot.impact_foot_speed, rel=1e-9)


def test_objectives_are_consistent(foot, ball):
    """Each objective's optimum is at least as good as the other's solution on its own objective
    (the figure minus the small price on time, TIME_PRICE (m/s)/s × t_k)."""
    from kickverify.ocp.problem import TIME_PRICE

    def cost(sol, figure):
        return -figure + TIME_PRICE * sol.t_kick

    assert cost(ball, ball.ball_exit_speed) <= cost(foot, foot.ball_exit_speed) + 1e-3
    assert cost(foot, foot.impact_foot_speed) <= cost(ball, ball.impact_foot_speed) + 1e-3


def test_min_time_reaches_target(op2x):
    sol = solve(op2x, KickSpec(target_speed=1.2), "min-time", knots=KNOTS)
    assert sol.impact_foot_speed >= 1.2 - 1e-6
    assert sol.t_impact < 0.5


def test_impossible_target_is_infeasible(op2x):
    with pytest.raises(InfeasibleKickError) as info:
        solve(op2x, KickSpec(target_speed=10.0), "min-time", knots=30)
    assert "IPOPT status" in str(info.value)


def test_ball_out_of_reach(op2x):
    with pytest.raises(InfeasibleKickError):
        KickOCP(op2x, KickSpec(ball_distance=1.5), "foot-speed", knots=20)


def test_integration_defect_converges(op2x):
    """Trapezoidal collocation is second order: doubling the knots cuts the forward-simulation
    defect by about four."""
    d = [KickOCP(op2x, KickSpec(), "foot-speed", knots=n).solve().stats.relative_integration_defect
         for n in (40, 80)]
    assert d[1] < d[0] / 2.5


def test_cli_json(tmp_path):
    out = tmp_path / "opt.npz"
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "solve", "--knots", "40", "--json", "--out", str(out)],
                         capture_output=True, text=True, check=True)
    data = json.loads(run.stdout)
    for key in ("status", "iterations", "solve_time_s", "max_dynamics_defect", "impact_foot_speed",
                "ball_exit_speed", "t_kick", "analytic", "ratio"):
        assert key in data
    assert out.exists()


def test_cli_infeasible_one_line(tmp_path):
    spec = tmp_path / "far.toml"
    spec.write_text("[kick]\nball_distance = 1.5\n")
    out = tmp_path / "opt.npz"
    run = subprocess.run([sys.executable, "-m", "kickverify.cli", "solve", "--spec", str(spec), "--out", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert len(run.stderr.strip().splitlines()) == 1 and "Traceback" not in run.stderr
    assert not out.exists()


def test_ocp_solves_on_g1():
    """The OCP works for a robot that is not the OP2X (Unitree G1, example-robot-data)."""
    from pathlib import Path

    from kickverify.robot import load_robot
    from kickverify.spec import load_spec

    root = Path(__file__).resolve().parents[1] / "examples"
    robot = load_robot(root / "g1.toml")
    spec = load_spec(root / "g1_spec.toml")
    sol = KickOCP(robot, spec, "foot-speed", knots=60).solve()
    assert sol.stats.success
    assert sol.stats.max_dynamics_defect < 1e-4
    assert sol.impact_foot_speed > 1.0
    k = sol.knots
    i = int(np.argmin(np.abs(k["t"] - sol.t_impact)))
    imp = impact_figures(robot, sol.trajectory, spec, q=k["q"][i], v=k["v"][i])
    assert abs(imp.gap) < 1e-6


@pytest.mark.parametrize("lateral", [0.03, -0.03, 0.05])
def test_ball_off_the_foot_line(op2x, lateral):
    """A ball beside the foot's line is met by the striking edge behind its centre: the OCP solves
    and the real normal on the sphere lies in the sagittal plane (the impact point is at the
    ball's lateral offset on the edge)."""
    spec = KickSpec(ball_lateral=lateral)
    sol = solve(op2x, spec, "foot-speed", knots=KNOTS, starts=("analytic", "rest"))
    assert sol.edge_offset == pytest.approx(lateral, abs=1e-6)
    k = sol.knots
    i = int(np.argmin(np.abs(k["t"] - sol.t_impact)))
    imp = impact_figures(op2x, sol.trajectory, spec, q=k["q"][i], v=k["v"][i])
    assert abs(imp.gap) < 1e-6 and abs(imp.normal[1]) < 1e-6
    assert sol.impact_foot_speed > 1.5


def test_ball_the_paper_cannot_reach_is_solved(op2x):
    """A spec the analytic kick cannot build (the eq-(10) circle leaves the leg's reach) is solved."""
    spec = KickSpec(ball_distance=0.2806, ball_radius=0.0854, theta_ext=0.1372)
    sol = solve(op2x, spec, "foot-speed", knots=KNOTS)
    assert [s["start"] for s in sol.starts] == ["analytic", "rest"]
    assert sol.starts[0]["figure"] is None and "reach" in sol.starts[0]["status"]
    assert sol.starts[1]["agreed"] and sol.impact_foot_speed > 1.5


def test_distance_objective_symbolic_and_numeric(op2x):
    """The CasADi distance (the objective) equals the numeric closed form at the optimum's impact,
    and the distance optimum's distance is at least every other optimum's."""
    dist = solve(op2x, KickSpec(), "distance", knots=KNOTS, starts=("analytic",))
    k = dist.knots
    i = int(np.argmin(np.abs(k["t"] - dist.t_impact)))
    imp = impact_figures(op2x, dist.trajectory, KickSpec(), q=k["q"][i], v=k["v"][i])
    assert imp.distance == pytest.approx(dist.distance, rel=1e-9)
    assert imp.launch_velocity == pytest.approx(dist.launch_velocity, rel=1e-9)
    foot = solve(op2x, KickSpec(), "foot-speed", knots=KNOTS, starts=("analytic",))
    assert dist.distance >= foot.distance - 1e-3


def test_starts_are_recorded_and_agree(op2x):
    sol = solve(op2x, KickSpec(), "ball-speed", knots=KNOTS)
    assert [s["start"] for s in sol.starts] == ["analytic", "rest", "foot-speed"]
    best = max(s["figure"] for s in sol.starts)
    assert sol.ball_exit_speed == pytest.approx(best)
    assert sum(s["agreed"] for s in sol.starts) >= 2


def test_distance_optimum_plans_with_the_given_turf(op2x):
    """A sweep's perturbed turf reaches the distance objective: the optimum's distance is the closed
    form of its own launch on that turf (numpy), and a slower-rolling turf gives a shorter kick."""
    import math

    from kickverify.ocp.problem import KickOCP
    from kickverify.task.ball import BallParams, launch_distance

    spec = KickSpec()
    sols = {}
    for decel in (0.6, 1.2):
        ball = BallParams(radius=spec.ball_radius, mass=spec.ball_mass, restitution=spec.restitution, decel_roll=decel)
        ocp = KickOCP(op2x, spec, "distance", knots=40, ball=ball)
        assert ocp.scenario.ball.decel_roll == decel
        sol = ocp.solve()
        v = sol.launch_velocity
        vh = math.hypot(v[0], v[1])
        assert sol.distance == pytest.approx(float(launch_distance(vh, v[2], ball)) * v[0] / vh, rel=1e-6)
        sols[decel] = sol
    assert sols[1.2].distance < sols[0.6].distance - 0.1


def test_warm_start_plays_a_slow_guess_faster(op2x):
    """A guess slower than the OCP's time bounds (impact after 1.7 s where T1 <= 1 s: the
    improved design aimed, its turn before the wind-up) is played faster onto the knots, its path
    kept: knot k samples the guess at the time its phase reaches in the guess (hand values of the
    warp), v and a scaled by the rate and its square. A guess within the bounds is sampled as it is."""
    from dataclasses import replace

    from kickverify.analytic import generate

    kick = generate(op2x, KickSpec()).trajectory
    ocp = KickOCP(op2x, KickSpec(), "foot-speed", knots=100)
    n1, nc, n2, tc = ocp.N1, ocp.Nc, ocp.N2, ocp.t_contact
    # hand values of the warp: (T1, T2) = (1.0, 0.5) on a guess of (1.7, 0.8)
    times, source, rate = ocp._time_warp(1.0, 0.5, 1.7, 0.8)
    assert times[n1] == pytest.approx(1.0) and source[n1] == pytest.approx(1.7)
    assert source[n1 // 2] == pytest.approx(0.85) and rate[n1 // 2] == pytest.approx(1.7)
    assert source[n1 + nc] == pytest.approx(1.7 + tc) and rate[n1 + 1] == pytest.approx(1.0)
    k = n1 + nc + n2 // 2
    assert source[k] == pytest.approx(1.7 + tc + (times[k] - 1.0 - tc) * 0.8 / 0.5) and rate[k] == pytest.approx(1.6)
    assert source[-1] == pytest.approx(1.7 + tc + 0.8)
    # the paper kick itself is within the bounds: the knots sample it unchanged
    x = ocp.warm_start(kick)
    T1, T2 = x[0], x[1]
    assert T1 == pytest.approx(kick.impact_time)
    nf = len(ocp.free)
    q = x[3:3 + nf * (ocp.N + 1)].reshape(ocp.N + 1, nf)
    at = ocp._knot_times(T1, T2)
    assert np.allclose(q, np.stack([np.interp(at, kick.t, kick.q[:, j]) for j in ocp.free], axis=1))
    # the same kick 4 times slower: T1 clipped to 1 s, the path kept (the impact knot at the
    # guess's impact pose), speeds scaled back up
    slow = replace(kick, t=kick.t * 4, v=kick.v / 4, a=kick.a / 16, impact_time=kick.impact_time * 4)
    assert slow.impact_time > ocp.t_bounds[1]
    xs = ocp.warm_start(slow)
    assert xs[0] == pytest.approx(ocp.t_bounds[1])
    qs = xs[3:3 + nf * (ocp.N + 1)].reshape(ocp.N + 1, nf)
    vs = xs[3 + nf * (ocp.N + 1):3 + 2 * nf * (ocp.N + 1)].reshape(ocp.N + 1, nf)
    i = np.searchsorted(kick.t, kick.impact_time)
    q_imp = np.array([np.interp(kick.impact_time, kick.t, kick.q[:, j]) for j in ocp.free])
    v_imp = np.array([np.interp(kick.impact_time, kick.t, kick.v[:, j]) for j in ocp.free])
    assert np.allclose(qs[n1], q_imp, atol=1e-9) and i > 0
    assert np.allclose(vs[n1], v_imp / 4 * (slow.impact_time / xs[0]), atol=1e-9)


def test_refinement_that_fails_keeps_the_coarser_optimum(op2x):
    """solve_refined doubles the knots while the interval defect is above REFINE_TOL; when the refined
    problem does not converge it returns the last converged optimum with ``refinement_failed``
    saying why (a problem class stubbed: 100 intervals converge with a 3 % defect, 200 do not);
    with no converged problem at all the error propagates."""
    from types import SimpleNamespace

    from kickverify.ocp.problem import REFINE_TOL, SolverStats, solve_refined

    calls = []

    class Stub:
        def __init__(self, robot, spec, objective, knots=100, **kw):
            self.knots = knots

        def solve(self, warm=None, progress=None):
            calls.append(self.knots)
            if self.knots > 100:
                raise InfeasibleKickError("IPOPT status Maximum_CpuTime_Exceeded after 1020 iterations")
            stats = SolverStats("Solve_Succeeded", True, 300, 1.0, 0.1, 0.0, -2.9, 0.0, 0.0, 3 * REFINE_TOL, self.knots)
            return SimpleNamespace(stats=stats, trajectory=None)

    said = []
    sol = solve_refined(op2x, KickSpec(), knots=100, problem_class=Stub, progress=said.append)
    assert calls == [100, 200] and sol.stats.knots == 100
    assert sol.stats.refinement_failed.startswith("200 intervals: IPOPT status Maximum_CpuTime_Exceeded")
    assert any("did not converge" in m for m in said)
    calls.clear()
    with pytest.raises(InfeasibleKickError):
        solve_refined(op2x, KickSpec(), knots=200, problem_class=Stub)
