"""study.compare_kicks is pure, and the robot model is safe to share."""

import threading

import numpy as np
import pytest

from kickverify.errors import SpecError
from kickverify.spec import KickSpec
from kickverify.study import compare_kicks
from kickverify.study.perturb import perturbed_robot, timing_displacement, torque_scaled


def snapshot(robot):
    pm, mm = robot.pin_model, robot.mj_model
    return dict(armature=np.array(pm.armature), masses=np.array([i.mass for i in pm.inertias]),
                inertias=np.array([i.inertia for i in pm.inertias]), mj_armature=np.array(mm.dof_armature),
                mj_mass=np.array(mm.body_mass), leg_armature=np.array(robot.leg_model().pin_model.armature),
                stall=[a.stall_torque for a in robot.actuators])


def same(a, b):
    return all(np.array_equal(np.asarray(a[k]), np.asarray(b[k])) for k in a)


def strip_times(d):
    d = dict(d)
    d.pop("timings_s")
    return d


def test_compare_kicks_is_pure(op2x):
    before = snapshot(op2x)
    spec = KickSpec(theta_ext=0.15)
    a = compare_kicks(op2x, spec, kicks=("analytic",), modes=("fixed-trunk",))
    b = compare_kicks(op2x, spec, kicks=("analytic",), modes=("fixed-trunk",))
    assert strip_times(a) == strip_times(b)
    assert same(before, snapshot(op2x))
    assert set(a["trajectories"]) == {"analytic"} and set(a["replays"]) == {"analytic/fixed-trunk"}
    assert a["ocp"] == {} and a["upper_bound"] == {}
    rows = {r["key"]: r for r in a["summary"]}
    assert rows["kick_distance_fixed-trunk"]["values"]["analytic"] > 1.0


def test_progress_is_the_callers(op2x, capsys):
    said = []
    compare_kicks(op2x, KickSpec(), kicks=("analytic",), modes=(), progress=said.append)
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""  # nothing printed by the study itself
    assert any("analytic" in s for s in said)


def test_unknown_kick_or_mode(op2x):
    with pytest.raises(SpecError):
        compare_kicks(op2x, KickSpec(), kicks=("moonshot",))
    with pytest.raises(SpecError):
        compare_kicks(op2x, KickSpec(), kicks=("analytic",), modes=("flying",))


def test_mass_matrix_does_not_touch_the_model(op2x):
    leg = op2x.leg_model()
    q = leg.q_stance + 0.1
    arm = np.array(leg.pin_model.armature)
    with_rotor, links = leg.mass_matrix(q, True), leg.mass_matrix(q, False)
    assert np.array_equal(arm, np.array(leg.pin_model.armature))
    C = leg.coupling
    assert np.allclose(with_rotor - links, C.T @ np.diag(arm) @ C, atol=1e-12)
    assert op2x.leg_inertia_about_hip(include_rotor=True) > op2x.leg_inertia_about_hip()


def test_threads_share_a_robot(op2x):
    """Pinocchio scratch data is per thread: concurrent callers get the serial answers."""
    leg = op2x.leg_model()
    qs = [leg.q_stance + 0.05 * k for k in range(8)]
    serial = [leg.mass_matrix(q) for q in qs]
    frames = [op2x.frame_position(op2x.kick.contact, op2x.pin_configuration(op2x.stance + 0.02 * k)) for k in range(8)]
    got, errors = {}, []

    def work(k):
        try:
            for _ in range(50):
                assert np.allclose(leg.mass_matrix(qs[k]), serial[k])
                assert np.allclose(op2x.frame_position(op2x.kick.contact,
                                                       op2x.pin_configuration(op2x.stance + 0.02 * k)), frames[k])
            got[k] = True
        except AssertionError as exc:
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(got) == 8


def test_perturbed_robot_is_a_copy(op2x):
    before = snapshot(op2x)
    heavy = perturbed_robot(op2x, rotor_inertia_scale=2.0, link_mass_scale=1.5)
    assert same(before, snapshot(op2x))
    assert heavy.total_mass() == pytest.approx(1.5 * op2x.total_mass())
    assert heavy.leg_inertia_about_hip() == pytest.approx(1.5 * op2x.leg_inertia_about_hip())
    rotor = lambda r: r.leg_inertia_about_hip(include_rotor=True) - r.leg_inertia_about_hip()  # noqa: E731
    assert rotor(heavy) == pytest.approx(2.0 * rotor(op2x))
    scene = heavy.mj_spec().compile()  # the replay's scenes are built from this spec
    assert scene.body_mass.sum() == pytest.approx(1.5 * op2x.mj_spec().compile().body_mass.sum())
    assert perturbed_robot(op2x) is op2x


def test_torque_scale_and_timing(op2x):
    from kickverify.analytic import generate

    tr = generate(op2x, KickSpec()).trajectory
    before = snapshot(op2x)
    weak, tr2, gain = torque_scaled(op2x, tr, 0.8)
    assert same(before, snapshot(op2x)) and gain == 0.8
    assert [a.stall_torque for a in weak.actuators] == pytest.approx([0.8 * a.stall_torque for a in op2x.actuators])
    assert np.allclose(tr2.tau, 0.8 * tr.tau) and not np.allclose(tr.tau, tr2.tau)
    late = timing_displacement(op2x, tr, 0.02)
    early = timing_displacement(op2x, tr, -0.02)
    assert late[0] > 0.01 and early[0] < -0.01  # the foot moves forward through the impact
    assert np.array_equal(timing_displacement(op2x, tr, 0.0), np.zeros(2))


def test_check_and_solve_go_through_the_study_function(op2x, monkeypatch):
    """`kickverify check` (both designs) and `kickverify solve` get their kicks from
    study.compare.run_chain, with no replay: a spy on it sees each call and what it returned is what
    they report. The OCP is stubbed (its "optimum" is the analytic kick), so nothing is solved."""
    from types import SimpleNamespace

    import kickverify.ocp
    import kickverify.sim.replay
    from kickverify.analytic import generate
    from kickverify.cli import solve_summary
    from kickverify.reports.check import run_check
    from kickverify.study import compare

    spec = KickSpec()
    tr = generate(op2x, spec).trajectory
    fake = SimpleNamespace(trajectory=tr, impact_foot_speed=2.0, ball_exit_speed=3.0, distance=4.0,
                           launch_velocity=np.zeros(3), edge_offset=0.0, effective_mass=1.0, t_impact=tr.impact_time,
                           t_kick=float(tr.t[-1]), starts=[dict(start="rest", agreed=True)],
                           stats=SimpleNamespace(to_dict=lambda: dict(status="stub")))
    solved = []
    monkeypatch.setattr(kickverify.ocp, "solve",
                        lambda robot, spec, objective, **kw: solved.append((objective, kw)) or fake)

    def no_replay(*a, **kw):
        raise AssertionError("check and solve replay nothing")
    monkeypatch.setattr(kickverify.sim.replay, "replay", no_replay)
    chains, real = [], compare.run_chain

    def spy(*a, **kw):
        chains.append(real(*a, **kw))
        return chains[-1]
    monkeypatch.setattr(compare, "run_chain", spy)

    _, paper = run_check(op2x, spec, 0.9, knots=40)
    assert [c.kicks for c in chains] == [("analytic", "foot-speed")] and not chains[0].replays
    assert paper["optimal_foot_speed"] == 2.0 and paper["analytic_foot_speed"] == chains[0].trajectories["analytic"].impact_foot_speed
    assert [(o, kw["knots"]) for o, kw in solved] == [("foot-speed", 40)]

    _, improved = run_check(op2x, spec, 0.9, knots=40, design="improved")
    assert chains[1].kicks == ("improved", "foot-speed", "ball-speed", "distance") and not chains[1].replays
    assert improved["ratios"]["ball-speed"] == chains[1].impacts["improved"].ball_exit_speed / 3.0
    assert improved["ratios"]["distance"] == chains[1].impacts["improved"].distance / 4.0

    solved.clear()
    out, sol = solve_summary(op2x, spec, "ball-speed", 40, starts=("rest",))
    assert chains[2].kicks == ("ball-speed", "analytic") and not chains[2].replays and sol is fake
    assert [o for o, _ in solved] == ["ball-speed"]
    assert solved[0][1]["starts"] == ("rest",) and solved[0][1]["knots"] == 40 and solved[0][1]["mode"] == "fixed-trunk"
    assert out["status"] == "stub" and out["ratio"] == chains[2].impacts["analytic"].ball_exit_speed / 3.0
    assert len(chains) == 3
