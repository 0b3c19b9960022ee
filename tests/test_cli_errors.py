"""A table of bad inputs across all commands: one line, exit status 2, no traceback, no output."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def files(tmp):
    (tmp / "malformed.toml").write_text("[kick\nball_radius = ")
    (tmp / "unknown_key.toml").write_text("[kick]\nball_speed = 3\n")
    (tmp / "negative_radius.toml").write_text("[kick]\nball_radius = -0.11\n")
    (tmp / "text_value.toml").write_text("[kick]\nball_distance = 'far'\n")
    (tmp / "far.toml").write_text("[kick]\nball_distance = 1.5\n")
    (tmp / "behind.toml").write_text("[kick]\nball_distance = -0.3\n")
    (tmp / "zero_torque.toml").write_text("[kick]\ntorque_hip = 0.0\n")
    (tmp / "garbage.npz").write_bytes(b"not a trajectory at all")
    (tmp / "robot_malformed.toml").write_text("[robot]\nname = 'x'\ndescription = ")
    (tmp / "a_file").write_text("x")
    (tmp / "fast_rate.toml").write_text("[kick]\nrate_hz = 1e7\n")
    (tmp / "aimed.toml").write_text("[kick]\nkick_direction_deg = 20\n")


CASES = [
    # (command line, out path relative to tmp that must not appear)
    (["robot", "show", "{tmp}/missing.toml"], None),
    (["robot", "show", "{tmp}/robot_malformed.toml"], None),
    (["robot", "wave"], None),
    (["dance"], None),
    (["analytic", "--ball-distance", "-0.1", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--ball-distance", "0.05", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--ball-distance", "3", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--omega", "nan", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--torque", "0", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--inertia", "-1", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--omega", "fast"], None),
    (["analytic", "--spec", "{tmp}/missing.toml"], None),
    (["analytic", "--spec", "{tmp}/malformed.toml"], None),
    (["analytic", "--spec", "{tmp}/unknown_key.toml"], None),
    (["analytic", "--spec", "{tmp}/text_value.toml"], None),
    (["analytic", "--spec", "{tmp}/behind.toml", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--out", "{tmp}/no/such/dir/o.npz"], "no"),
    (["analytic", "--robot", "{tmp}/missing.toml"], None),
    (["solve", "--knots", "5", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--objective", "max-fun"], None),
    (["solve", "--knots", "100000000", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--starts", "moon", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--spec", "{tmp}/fast_rate.toml", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--spec", "{tmp}/fast_rate.toml", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--objective", "min-time", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--spec", "{tmp}/far.toml", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--spec", "{tmp}/zero_torque.toml", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--direction", "60", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--max-cpu", "-1", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--max-cpu", "nan", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--max-cpu", "60", "--solver", "fatrop", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--direction", "20", "--mode", "standing", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--direction", "20", "--solver", "fatrop", "--out", "{tmp}/o.npz"], "o.npz"),
    (["solve", "--direction", "20", "--plane", "sagittal", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--direction", "60", "--out", "{tmp}/o.npz"], "o.npz"),
    (["analytic", "--design", "improved", "--direction", "-60", "--out", "{tmp}/o.npz"], "o.npz"),
    (["report", "--direction", "-46", "--out", "{tmp}/rep"], "rep"),
    (["report", "--spec", "{tmp}/aimed.toml", "--direction", "inf", "--out", "{tmp}/rep"], "rep"),
    (["check", "--direction", "50", "--junit", "{tmp}/j.xml"], "j.xml"),
    (["check", "--design", "improved", "--direction", "nan", "--junit", "{tmp}/j.xml"], "j.xml"),
    (["check", "--swing-law", "group", "--junit", "{tmp}/j.xml"], "j.xml"),
    (["report", "--swing-law", "bogus", "--out", "{tmp}/rep"], "rep"),
    (["check", "--design", "improved", "--swing-law", "bogus", "--junit", "{tmp}/j.xml"], "j.xml"),
    (["replay", "{tmp}/missing.npz"], None),
    (["replay", "{tmp}/garbage.npz"], None),
    (["replay", "{tmp}/garbage.npz", "--mode", "flying"], None),
    (["report", "--out", "{tmp}/no/such/dir/report"], "no"),
    (["report", "--out", "{tmp}/a_file/report"], None),
    (["report", "--robot", "{tmp}/missing.toml", "--out", "{tmp}/rep"], "rep"),
    (["report", "--spec", "{tmp}/negative_radius.toml", "--out", "{tmp}/rep"], "rep"),
    (["check", "--min-ratio", "nan"], None),
    (["check", "--spec", "{tmp}/malformed.toml", "--junit", "{tmp}/j.xml"], "j.xml"),
]


@pytest.mark.parametrize("argv,out", CASES, ids=[" ".join(c[0][:3]) for c in CASES])
def test_bad_input(argv, out, tmp_path):
    files(tmp_path)
    before = set(p.name for p in tmp_path.iterdir())
    args = [a.format(tmp=tmp_path) for a in argv]
    r = subprocess.run([sys.executable, "-m", "kickverify.cli", *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("kickverify: error:")
    assert "Traceback" not in r.stderr and r.stdout == ""
    after = set(p.name for p in tmp_path.iterdir())
    assert after == before, f"left output behind: {after - before}"
    if out:
        assert not (tmp_path / out).exists()


def test_replay_of_other_robots_trajectory(tmp_path):
    """A trajectory made for one robot, replayed on another: one line, exit 2."""
    traj = tmp_path / "g1.npz"
    ok = subprocess.run([sys.executable, "-m", "kickverify.cli", "analytic", "--robot", str(ROOT / "examples" / "g1.toml"),
                         "--spec", str(ROOT / "examples" / "g1_spec.toml"), "--out", str(traj)], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    r = subprocess.run([sys.executable, "-m", "kickverify.cli", "replay", str(traj)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
