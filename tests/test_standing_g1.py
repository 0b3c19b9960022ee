"""The G1 standing on one leg (issue 11): the sole the floor can push on (one box over
the URDF's four 5 mm spheres, examples/g1.toml [feet]), the
plan's and the tracker's centre-of-pressure margins on it, and the balanced single-support pose
held in MuJoCo by the whole-body tracker's 'qp' law."""

from pathlib import Path

import numpy as np
import pytest

from kickverify.robot import load_robot
from kickverify.trajectory import KickTrajectory

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def g1():
    return load_robot(ROOT / "examples" / "g1.toml")


def test_sole_rectangle_of_the_box_feet_is_the_sphere_centres_rectangle(g1, op2x):
    """The G1's URDF foot touches the floor with four spheres (r = 5 mm) at x = −0.05 and 0.12 m,
    y = ±0.025 (heel) and ±0.03 m (toe) in the ankle-roll link, whose sole frame is at x = 0.035 m.
    examples/g1.toml's [feet] replaces them in MuJoCo by one box over their centres (2026-12-19;
    before, the support rectangle was the spheres' hull chord, half-sizes (0.085, 0.025), and
    without ``support`` their bounding squares, (0.09, 0.035)): x ∈ [−0.05, 0.12], y ∈ [−0.03,
    0.03], half-sizes (0.085, 0.03) centred on the sole frame, the same with or without
    ``support`` (a box pushes on its whole footprint). The OP2X's box feet: the same either way."""
    from kickverify.task.stance import sole_rectangle

    half, centre = sole_rectangle(g1, "left_sole", support=True)
    assert half == pytest.approx([0.085, 0.03], abs=1e-9)
    assert centre == pytest.approx([0.0, 0.0], abs=1e-9)
    half0, centre0 = sole_rectangle(g1, "left_sole")
    assert half0 == pytest.approx([0.085, 0.03], abs=1e-9)
    assert centre0 == pytest.approx([0.0, 0.0], abs=1e-9)
    a, b = sole_rectangle(op2x, op2x.kick.support), sole_rectangle(op2x, op2x.kick.support, support=True)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_cop_margins_fit_a_narrow_sole(g1):
    """Plan: 30 mm inside, at most 0.7 of the half-size: G1 box sole (0.085, 0.03) -> (0.03, 0.021),
    its CoP within ±9 mm laterally (with the spheres' chord, 0.025: ±7.5 mm); the OP2X's
    (0.15, 0.08425) -> (0.03, 0.03), as before. Tracker: 10 mm, at most a quarter: G1 ->
    (0.01, 0.0075), its CoP within ±22.5 mm (spheres: ±18.75 mm)."""
    from kickverify.ocp.standing import cop_margin, standing_model
    from kickverify.sim.wholebody import contact_rows

    assert cop_margin([0.085, 0.025]) == pytest.approx([0.03, 0.0175])
    assert cop_margin([0.085, 0.03]) == pytest.approx([0.03, 0.021])
    assert cop_margin([0.15, 0.08425]) == pytest.approx([0.03, 0.03])
    _, info = standing_model(g1)
    assert info["cop_margin"] == pytest.approx([0.03, 0.021])
    G, h = contact_rows(info)
    fz = info["weight"]

    def ok(w):
        return bool(np.all(G @ np.asarray(w, float) <= h + 1e-9))

    assert ok([0, 0, fz, 0.02249 * fz, 0, 0]) and not ok([0, 0, fz, 0.02251 * fz, 0, 0])   # y ≤ 30 − 7.5 mm
    assert ok([0, 0, fz, 0, -0.07499 * fz, 0]) and not ok([0, 0, fz, 0, -0.07501 * fz, 0])  # x ≤ 85 − 10 mm


def _still(g1, seconds):
    from kickverify.ocp.standing import standing_model
    from kickverify.task.stance import single_support_pose

    leg, info = standing_model(g1)
    names = list(leg.joint_names[info["n_root"]:])
    pose = single_support_pose(g1)
    t = np.linspace(0.0, seconds, 11)
    q = np.tile(pose.q[[g1.index(n) for n in names]], (len(t), 1))
    z = np.zeros_like(q)
    w = np.tile([0.0, 0.0, info["weight"], 0.0, 0.0, 0.0], (len(t), 1))
    return KickTrajectory(t=t, joint_names=names, q=q, v=z, a=z, tau=z, phase=np.zeros(len(t), int),
                          phase_labels=["swing"], phase_boundaries=[0.0, seconds], impact_time=seconds / 2,
                          impact_foot_speed=0.0, source="test", robot=g1.name, contact_wrench=w)


def test_g1_holds_its_single_support_pose_under_the_qp_tracker(g1, monkeypatch):
    """The G1 in MuJoCo, shifted onto its left foot by the balance phases, then its balanced
    single-support pose held for 0.3 + 1.5 s by the whole-body tracker's 'qp' law: no fall, the
    support foot does not slip by 5 mm (measured on the box sole, 2026-12-19: 0.2 mm, 2.8 deg of
    tilt; on the URDF's four spheres: 0.2 mm, 2.4 deg). With the 'scale' law the same replay on
    the spheres fell (75 deg): the support ankle roll is left 15 mrad off the pose by the balance
    phases, its correction needs a centre of pressure past the sole's edge, the scale drops to 0
    and no feedback is left while the soft sphere contacts let the foot roll; on the box sole it
    stands but the foot slips 52 mm (12 deg of tilt)."""
    from kickverify.sim import wholebody
    from kickverify.sim.replay import replay
    from kickverify.spec import load_spec

    monkeypatch.setattr(wholebody, "TRACK_LAW", "qp")
    res = replay(g1, _still(g1, 1.5), "standing", spec=load_spec(ROOT / "examples" / "g1_spec.toml"))
    assert not res.fell
    assert res.support_slip_m < 0.005
    assert res.max_trunk_tilt_deg < 10.0


def test_g1_standing_plan_starts_and_ends_in_the_statics_upright_and_inside_the_margins(g1):
    """A coarse G1 standing solve (40 intervals): the first and last knot at rest in the force
    sense (every acceleration 0, so the floor wrench is the pose's weight, F = (0, 0, m g)), the
    pelvis within TRUNK_TILT_MAX_DEG of upright at every knot, the normal force at least
    FZ_MIN_FRACTION of the weight, and the centre of pressure at least the plan's margin inside
    the box sole (examples/g1.toml [feet]; lateral 0.7 × 30 mm = 21 mm of the 30 mm half-width;
    17.5 mm of 25 mm on the spheres' chord before the box)."""
    import pinocchio as pin

    from kickverify.analytic import generate
    from kickverify.ocp.standing import FZ_MIN_FRACTION, TRUNK_TILT_MAX_DEG, StandingKickOCP
    from kickverify.spec import load_spec

    spec = load_spec(ROOT / "examples" / "g1_spec.toml")
    ocp = StandingKickOCP(g1, spec, "foot-speed", knots=40)
    sol = ocp.solve(warm=generate(g1, spec).trajectory)
    assert sol.stats.success
    kn = sol.knots
    assert np.abs(kn["a"][0]).max() < 1e-6 and np.abs(kn["a"][-1]).max() < 1e-6
    W = ocp._coordinate_torques(kn["q"], kn["v"], kn["a"], kn["tau_act"])[:, :6]
    weight = g1.total_mass() * 9.81
    for k in (0, -1):
        assert W[k, :3] == pytest.approx([0.0, 0.0, weight], abs=1e-6)
    fig = ocp.contact_figures(sol.trajectory)
    assert fig["min_normal_force_fraction"] >= FZ_MIN_FRACTION - 1e-6
    assert fig["min_cop_margin_m"] >= 0.021 - 1e-6
    m = ocp.leg.pin_model
    d = m.createData()
    fid = m.getFrameId(ocp._info["trunk"])
    for k in range(len(kn["t"])):
        pin.framesForwardKinematics(m, d, ocp.leg.coupling @ kn["q"][k])
        tilt = np.degrees(np.arccos(np.clip(d.oMf[fid].rotation[2, 2], -1.0, 1.0)))
        assert tilt <= TRUNK_TILT_MAX_DEG + 1e-4, k


@pytest.mark.slow
def test_g1_standing_optimum_with_the_files_defaults_replays_without_a_fall(g1):
    """Issue 11's G1 target, with examples/g1.toml's [standing] defaults (half of every envelope,
    85 % of every no-load speed, a price of 3 on the floor wrench's change, the yaw limit at 0.2 of
    the sole's half-width, the 'qp' law; IPOPT's cap raised here so that a slower machine still
    refines to 200 intervals): the foot-speed optimum (README "The G1", 2026-12-20: 200 intervals,
    toe 8.75 m/s, ball along the kick 4.09 m/s) replayed standing does not fall, meets the ball
    within 3 % of the planned toe speed (-2.0 %) and the support foot slips less than the issue's
    5 mm (4.6 mm). Golden, not an issue target: the ball leaves 16.7 deg right (the impact off the
    ball's centre line, README)."""
    from kickverify.ocp import solve
    from kickverify.sim.replay import replay
    from kickverify.spec import load_spec

    spec = load_spec(ROOT / "examples" / "g1_spec.toml")
    sol = solve(g1, spec, "foot-speed", mode="standing", starts=("analytic",), max_cpu_s=3000.0)
    assert sol.stats.knots == 200 and not sol.stats.refinement_failed
    assert sol.impact_foot_speed == pytest.approx(8.745, abs=0.05)
    assert sol.ball_exit_speed == pytest.approx(4.086, abs=0.05)
    r = replay(g1, sol.trajectory, "standing", spec=spec)
    assert not r.fell and r.foot_touched_ball
    assert r.impact_foot_speed == pytest.approx(sol.impact_foot_speed, rel=0.03)
    assert r.support_slip_m < 0.005
    assert r.support_slip_m == pytest.approx(0.00458, abs=0.0004)
    assert r.launch_direction_error_deg == pytest.approx(-16.7, abs=2.0)
