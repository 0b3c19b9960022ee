"""[standing]: a robot file's defaults for the whole-body standing kick (kickverify.robot.loader
STANDING_KEYS), checked, and used by the standing OCP's contact model, ``ocp.solve`` and the
whole-body tracker, with an explicit argument winning over the file."""

from pathlib import Path

import numpy as np
import pytest

from kickverify.errors import RobotFileError
from kickverify.robot import load_robot
from kickverify.robot import loader

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def g1():
    return load_robot(ROOT / "examples" / "g1.toml")


def test_standing_table_is_checked():
    assert loader._standing_table(None, "x.toml") == {}
    ok = loader._standing_table({"envelope_margin": 0.5, "tracking_law": "qp", "torsion_fraction": 0.2,
                                 "max_cpu_s": 600}, "x.toml")
    assert ok == {"envelope_margin": 0.5, "tracking_law": "qp", "torsion_fraction": 0.2, "max_cpu_s": 600.0}
    assert loader._standing_table({"speed_margin": 0.9, "wrench_smoothing": 0}, "x.toml") == \
        {"speed_margin": 0.9, "wrench_smoothing": 0.0}
    for bad, words in (({"margin": 0.5}, "unknown key 'margin'"),
                       ({"tracking_law": "pd"}, "tracking_law = 'pd'; use one of 'scale', 'qp'"),
                       ({"envelope_margin": 1.5}, r"must lie in \[0.2, 1\]"),
                       ({"envelope_margin": 0.1}, r"must lie in \[0.2, 1\]"),
                       ({"envelope_margin": 0}, "envelope_margin"),
                       ({"torsion_fraction": 1.5}, r"must lie in \(0, 1\]"),
                       ({"torsion_fraction": "a lot"}, "is not a number"),
                       ({"max_cpu_s": 1e6}, r"\(0, 86400\]"),
                       ({"speed_margin": 0.4}, r"speed_margin = 0.4 must lie in \[0.5, 1\]"),
                       ({"speed_margin": 1.2}, r"must lie in \[0.5, 1\]"),
                       ({"wrench_smoothing": -1}, "must not be negative"),
                       ({"wrench_smoothing": 2e3}, r"must lie in \[0, 1000\]")):
        with pytest.raises(RobotFileError, match=words):
            loader._standing_table(bad, "x.toml")
    with pytest.raises(RobotFileError, match="must be a table"):
        loader._standing_table(0.5, "x.toml")


def test_tracking_laws_are_the_trackers():
    from kickverify.sim import wholebody

    assert loader.TRACKING_LAWS == wholebody.LAWS


def test_robot_defaults_yield_to_arguments(op2x, g1):
    from kickverify.ocp.standing import robot_defaults

    assert op2x.standing == {}
    assert robot_defaults(op2x) == (None, None)
    table = g1.standing
    assert robot_defaults(g1) == (table.get("envelope_margin"), table.get("max_cpu_s"))
    assert robot_defaults(g1, 0.9, 30.0) == (0.9, 30.0)


def test_torsion_fraction_sets_the_yaw_limit(op2x, g1):
    """The yaw-moment limit's radius is the fraction times the support sole's smaller half-size:
    OP2X (no [standing]) TORSION_FRACTION; the G1 its file's, times its box sole's 30 mm (the
    sphere centres' y = ±0.03 m, tests/test_robot_feet.py)."""
    from kickverify.ocp import standing

    _, info = standing.standing_model(op2x)
    assert info["torsion_radius"] == pytest.approx(standing.TORSION_FRACTION * min(info["sole_half"]), rel=1e-12)
    _, info = standing.standing_model(g1)
    assert min(info["sole_half"]) == pytest.approx(0.03, abs=1e-9)
    f = g1.standing.get("torsion_fraction", standing.TORSION_FRACTION)
    assert info["torsion_radius"] == pytest.approx(f * 0.03, rel=1e-9)


def test_tracker_law_from_the_file_unless_given(op2x, g1):
    from kickverify.sim.actuation import ActuatorController
    from kickverify.sim.wholebody import TRACK_LAW, WholeBodyTracker
    from kickverify.ocp.standing import standing_model
    from kickverify.task.stance import single_support_pose
    from kickverify.trajectory import KickTrajectory

    def still(robot):
        leg, info = standing_model(robot)
        names = list(leg.joint_names[info["n_root"]:])
        q = np.tile(single_support_pose(robot).q[[robot.index(n) for n in names]], (3, 1))
        z = np.zeros_like(q)
        w = np.tile([0.0, 0.0, info["weight"], 0.0, 0.0, 0.0], (3, 1))
        return KickTrajectory(t=np.array([0.0, 0.5, 1.0]), joint_names=names, q=q, v=z, a=z, tau=z,
                              phase=np.zeros(3, int), phase_labels=["swing"], phase_boundaries=[0.0, 1.0],
                              impact_time=0.5, impact_foot_speed=0.0, source="test", robot=robot.name,
                              contact_wrench=w)

    from kickverify.errors import SpecError
    from kickverify.sim.replay import replay

    with pytest.raises(SpecError, match="tracking law 'pd': use one of scale, qp"):
        replay(op2x, still(op2x), "standing", tracking_law="pd")
    assert WholeBodyTracker(op2x, still(op2x), ActuatorController(op2x)).law == TRACK_LAW
    tr = still(g1)
    ctrl = ActuatorController(g1)
    assert WholeBodyTracker(g1, tr, ctrl).law == g1.standing.get("tracking_law", TRACK_LAW)
    other = "scale" if g1.standing.get("tracking_law", TRACK_LAW) == "qp" else "qp"
    assert WholeBodyTracker(g1, tr, ctrl, law=other).law == other


def test_the_contact_model_is_in_the_standing_problems_key(op2x):
    """Two standing problems of the same robot whose [standing] torsion_fraction differs are two
    NLPs: the compile cache and the stored optima must not hand one the other's."""
    from dataclasses import replace

    from kickverify.ocp.standing import StandingKickOCP
    from kickverify.spec import KickSpec

    a = StandingKickOCP(op2x, KickSpec(), knots=10).cache_key()
    b = StandingKickOCP(replace(op2x, standing={"torsion_fraction": 0.1}), KickSpec(), knots=10).cache_key()
    assert a["contact"]["torsion_radius"] != b["contact"]["torsion_radius"]
    assert {k: v for k, v in a.items() if k != "contact"} == {k: v for k, v in b.items() if k != "contact"}


def test_solve_warns_when_the_ball_leaves_off_the_kick_direction(capsys):
    """cli._launch_off_aim by hand: the G1 standing optimum's launch velocity (4.73, -4.67, 1.77)
    m/s has azimuth atan2(-4.67, 4.73) = -44.6 deg; an aimed kick 1 deg off its 20 deg passes;
    the difference is wrapped (170 against -170 deg is 20 deg apart)."""
    import math

    from kickverify import cli

    g1 = dict(launch_velocity=[4.73, -4.67, 1.77], kick_direction_deg=0.0,
              launch_direction_deg=math.degrees(math.atan2(-4.67, 4.73)))
    assert cli._launch_off_aim(g1) == pytest.approx(-44.63, abs=0.01)
    assert cli._launch_off_aim(dict(launch_velocity=[1, 0, 0], kick_direction_deg=20.0, launch_direction_deg=21.0)) is None
    assert cli._launch_off_aim(dict(launch_velocity=[1, 0, 0], kick_direction_deg=170.0,
                                    launch_direction_deg=-170.0)) == pytest.approx(20.0)
    assert cli._launch_off_aim(dict(launch_velocity=None, launch_direction_deg=-44.6)) is None
