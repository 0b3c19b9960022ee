"""[feet]: a sole's collision spheres replaced by one box in MuJoCo (kickverify.robot.collisions),
by hand values, on the G1 (examples/g1.toml), and against Pinocchio's sole frame."""

from pathlib import Path

import numpy as np
import pytest

from kickverify.errors import RobotFileError
from kickverify.robot import collisions, load_robot

ROOT = Path(__file__).resolve().parents[1]

# the G1 URDF's left foot: four spheres r = 5 mm on the ankle-roll link; sole frame at (0.035, 0, -0.035)
G1_SPHERES = [(-0.05, 0.025, -0.03), (-0.05, -0.025, -0.03), (0.12, 0.03, -0.03), (0.12, -0.03, -0.03)]
G1_SOLE = (0.035, 0.0, -0.035)


@pytest.fixture(scope="module")
def g1():
    return load_robot(ROOT / "examples" / "g1.toml")


def test_box_over_spheres_by_hand():
    """Centres in the sole frame: x = -0.05 - 0.035 = -0.085 and 0.12 - 0.035 = 0.085, y within
    ±0.03, z = -0.03 + 0.035 = 0.005; the radius adds ±0.005 in z only: half size
    (0.085, 0.03, 0.005), centre (0, 0, 0.005) (bottom on the sole frame)."""
    h, c = collisions.box_over_spheres(G1_SPHERES, [0.005] * 4, G1_SOLE, [1, 0, 0, 0])
    assert h == pytest.approx([0.085, 0.03, 0.005], abs=1e-12)
    assert c == pytest.approx([0.0, 0.0, 0.005], abs=1e-12)
    # a frame turned 90 deg about z (frame x = body y): the rectangle's sides swap, the centre's
    # body-x offset 0.01 becomes frame -y
    q = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]
    h, c = collisions.box_over_spheres(G1_SPHERES, [0.005] * 4, (0.025, 0.0, -0.035), q)
    assert h == pytest.approx([0.03, 0.085, 0.005], abs=1e-12)
    assert c == pytest.approx([0.0, -0.01, 0.005], abs=1e-12)


def test_feet_table_is_checked():
    frames = ["left_sole", "right_sole"]
    assert collisions.sole_boxes_from_table(None, "x.toml", frames) == ()
    (b,) = collisions.sole_boxes_from_table({"left_sole": {"box": "spheres"}}, "x.toml", frames)
    assert (b.frame, b.source) == ("left_sole", "spheres")
    (b,) = collisions.sole_boxes_from_table(
        {"left_sole": {"box": {"half_size": [0.1, 0.04, 0.005], "center": [0.01, 0, 0.005]}}}, "x.toml", frames)
    assert b.source == "given" and b.half_size == (0.1, 0.04, 0.005) and b.center == (0.01, 0.0, 0.005)
    for bad, words in (({"toe": {"box": "spheres"}}, "not a frame of the kick"),
                       ({"left_sole": {"box": "capsules"}}, "use \"spheres\""),
                       ({"left_sole": {"box": "spheres", "x": 1}}, "exactly box"),
                       ({"left_sole": {"box": {"half_size": [0.1, 0, 0.01], "center": [0, 0, 0]}}}, "> 0"),
                       ({"left_sole": {"box": {"half_size": [0.1, 0.1], "center": [0, 0, 0]}}}, "three numbers")):
        with pytest.raises(RobotFileError, match=words):
            collisions.sole_boxes_from_table(bad, "x.toml", frames)


def test_g1_feet_are_one_box_each_in_mujoco(g1):
    """Each ankle-roll link collides through one box (no sphere left) of half size
    (0.085, 0.03, 0.005) at (0.035, 0, -0.03) on the link, with the spheres' contact settings."""
    import mujoco

    m = g1.mj_model
    for side in ("left", "right"):
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{side}_ankle_roll_link")
        geoms = [g for g in np.where(m.geom_bodyid == body)[0] if m.geom_contype[g] or m.geom_conaffinity[g]]
        assert len(geoms) == 1
        g = geoms[0]
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) == f"{side}_sole_box"
        assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        assert m.geom_size[g] == pytest.approx([0.085, 0.03, 0.005], abs=1e-12)
        assert m.geom_pos[g] == pytest.approx([0.035, 0.0, -0.03], abs=1e-12)
        assert m.geom_friction[g] == pytest.approx([1.0, 0.005, 0.0001])
        assert (m.geom_condim[g], m.geom_contype[g], m.geom_conaffinity[g]) == (3, 1, 1)


def test_mujoco_pinocchio_and_foot_box_agree_on_the_box_sole(g1):
    """In the stance, the box's 8 corners from MuJoCo (geom pose) equal foot_box's corners put
    in the world through Pinocchio's sole frame placement, and its 4 bottom corners lie on the
    floor (z = 0, where the stance puts the sole frames), for both feet."""
    import mujoco
    import pinocchio as pin

    from kickverify.task.scenario import foot_box

    m = g1.mj_model
    d = mujoco.MjData(m)
    base = g1.stance_base_position()
    d.qpos[:] = g1.mj_qpos(g1.stance, base)
    mujoco.mj_forward(m, d)
    pm = g1.pin_model
    pd = pm.createData()
    pin.framesForwardKinematics(pm, pd, g1.pin_configuration(g1.stance, base))
    for site in ("left_sole", "right_sole"):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{site}_box")
        R, h = d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
        mj = np.array([d.geom_xpos[g] + R @ (h * [sx, sy, sz]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        oMf = pd.oMf[pm.getFrameId(site)]
        box = foot_box(g1, site)
        assert box[0] == pytest.approx([-0.085, -0.03, 0.0], abs=1e-12)
        assert box[-1] == pytest.approx([0.085, 0.03, 0.01], abs=1e-12)
        pin_world = np.array([oMf.rotation @ p + oMf.translation for p in box])
        assert pin_world == pytest.approx(mj, abs=1e-9)
        assert mj[::2, 2] == pytest.approx(0.0, abs=1e-9)



def test_g1_notes_name_the_box(g1):
    notes = [n for n in g1.notes if n.startswith("[feet]")]
    assert notes == [f"[feet] {s}: MuJoCo collides the foot through one box over its collision spheres' centres "
                     "(half size 85.0 x 30.0 x 5.0 mm, aligned with the frame); Pinocchio is unchanged"
                     for s in ("right_sole", "left_sole")]


def test_a_given_box_is_placed_in_the_sole_frame(tmp_path):
    """left_sole box given as half size (0.1, 0.04, 0.006), centre (0.01, 0, 0.006) in the sole
    frame (0.035, 0, -0.035 on the link, unrotated): a MuJoCo box of that size at
    (0.045, 0, -0.029) on the link; the right foot, not listed, keeps its four spheres."""
    import mujoco

    text = (ROOT / "examples" / "g1.toml").read_text()
    head, _, rest = text.partition("[feet.right_sole]")
    rest = rest.split("[[actuators]]", 1)[1]
    given = '[feet.left_sole]\nbox = { half_size = [0.1, 0.04, 0.006], center = [0.01, 0.0, 0.006] }\n\n[[actuators]]'
    (tmp_path / "g1.toml").write_text(head + given + rest)
    r = load_robot(tmp_path / "g1.toml")
    m = r.mj_model
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "left_sole_box")
    assert m.geom_size[g] == pytest.approx([0.1, 0.04, 0.006], abs=1e-12)
    assert m.geom_pos[g] == pytest.approx([0.045, 0.0, -0.029], abs=1e-12)
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "right_ankle_roll_link")
    assert sorted(m.geom_type[np.where(m.geom_bodyid == body)[0]]) == [mujoco.mjtGeom.mjGEOM_SPHERE] * 4
