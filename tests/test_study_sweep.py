"""kickverify sweep: sweep files, a real sweep on a local Ray instance killed and resumed, and a
local instance that listens on loopback only."""

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from kickverify.errors import SpecError
from kickverify.study.sweepfile import load_sweep

ROOT = Path(__file__).resolve().parents[1]
SMALL = """
[sweep]
name = "resume"
kicks = ["analytic"]
modes = ["fixed-trunk"]
samples = 12
seed = 3
[grid]
spec.theta_ext = [0.0, 0.2]
[random]
error.ball_x = { uniform = [-0.02, 0.02] }
error.timing = { uniform = [-0.02, 0.02] }
"""


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "kickverify.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600, **kw)


BAD = {
    "unknown_field": "[sweep]\nkicks = ['analytic']\nspeed = 3\n",
    "unknown_table": "[sweep]\n[extras]\nx = 1\n",
    "unknown_variable": "[sweep]\n[grid]\nspec.ball_speed = [1.0]\n",
    "unknown_group": "[sweep]\n[grid]\nos.system = [1.0]\n",
    "empty_list": "[sweep]\n[grid]\nspec.theta_ext = []\n",
    "empty_linspace": "[sweep]\n[grid]\nspec.ball_distance = { from = 0.3, to = 0.2, num = 3 }\n",
    "zero_num": "[sweep]\n[grid]\nspec.ball_distance = { from = 0.2, to = 0.3, num = 0 }\n",
    "empty_uniform": "[sweep]\nseed = 1\n[random]\nerror.timing = { uniform = [0.03, -0.03] }\n",
    "negative_samples": "[sweep]\nsamples = -4\nseed = 1\n[random]\nerror.timing = { uniform = [-0.03, 0.03] }\n",
    "no_seed": "[sweep]\nsamples = 4\n[random]\nerror.timing = { uniform = [-0.03, 0.03] }\n",
    "samples_without_random": "[sweep]\nsamples = 4\n",
    "unknown_kick": "[sweep]\nkicks = ['bicycle']\n",
    "unknown_mode": "[sweep]\nmodes = ['flying']\n",
    "code_as_value": "[sweep]\n[grid]\nspec.theta_ext = [\"__import__('os').system('touch {tmp}/pwned')\"]\n",
    "bad_spec_point": "[sweep]\n[grid]\nspec.ball_distance = [0.05]\n",
    "negative_scale": "[sweep]\n[grid]\nrobot.rotor_inertia_scale = [-1.0]\n",
    "malformed": "[sweep\nrobot = ",
    "missing_robot": "[sweep]\nrobot = 'no_such_robot.toml'\n",
    "standing_kick_without_standing_mode": "[sweep]\nkicks = ['analytic', 'standing']\nmodes = ['fixed-trunk']\n",
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_sweep_file(name, tmp_path):
    f = tmp_path / f"{name}.toml"
    f.write_text(BAD[name].replace("{tmp}", str(tmp_path)))
    r = cli("sweep", f, "--out", tmp_path / "out")
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("kickverify: error:") and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "pwned").exists()


def test_missing_file_and_bad_workers(tmp_path):
    r = cli("sweep", tmp_path / "none.toml", "--out", tmp_path / "out")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    f = tmp_path / "s.toml"
    f.write_text("[sweep]\n")
    r = cli("sweep", f, "--out", tmp_path / "out", "--workers", "0")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def test_runs_are_deterministic(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(SMALL)
    a, b = load_sweep(f).runs(), load_sweep(f).runs()
    assert [r.run_id for r in a] == [r.run_id for r in b] and len(a) == 24 == len({r.run_id for r in a})
    assert [r.values for r in a] == [r.values for r in b]
    # common random numbers: every grid point sees the same draws
    by_point = {}
    for r in a:
        by_point.setdefault(r.point, []).append((r.values["error.ball_x"], r.values["error.timing"]))
    assert by_point[0] == by_point[1]
    # another seed, other draws; a variable added changes no other's draws
    f.write_text(SMALL.replace("seed = 3", "seed = 4"))
    assert [r.values["error.ball_x"] for r in load_sweep(f).runs()] != [r.values["error.ball_x"] for r in a]
    f.write_text(SMALL + "error.ball_y = { normal = [0.0, 0.01] }\n")
    assert [r.values["error.ball_x"] for r in load_sweep(f).runs()] == [r.values["error.ball_x"] for r in a]


def test_examples_load():
    for f in sorted((ROOT / "examples" / "sweeps").glob("*.toml")):
        sweep = load_sweep(f)
        assert sweep.runs(), f
    smoke = load_sweep(ROOT / "examples" / "sweeps" / "smoke.toml")
    assert len(smoke.runs()) <= 16 and set(smoke.modes) == {"fixed-trunk"}


def test_a_file_that_is_not_toml_data(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[sweep]\nrobot = 'op2x'\nkicks = 'analytic'\n")
    with pytest.raises(SpecError):
        load_sweep(f)


def _listening_sockets_of(pids) -> list[str]:
    """Local addresses of the TCP sockets in LISTEN state that the processes ``pids`` hold."""
    inodes = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            continue
    out = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        for line in Path(table).read_text().splitlines()[1:]:
            parts = line.split()
            if parts[3] != "0A" or parts[9] not in inodes:  # 0A: LISTEN
                continue
            hexaddr = parts[1].split(":")[0]
            if v6:
                words = [hexaddr[i:i + 8] for i in range(0, 32, 8)]
                raw = b"".join(bytes.fromhex(w)[::-1] for w in words)
                import ipaddress

                addr = ipaddress.IPv6Address(raw)
                out.append(str(addr.ipv4_mapped) if addr.ipv4_mapped else str(addr))
            else:
                out.append(".".join(str(b) for b in bytes.fromhex(hexaddr)[::-1]))
    return out


def _descendants(root: int) -> list[int]:
    children = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                ppid = int(Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d))
    out, todo = [], [root]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def test_local_instance_listens_on_loopback_only():
    from kickverify.study.sweep import start_ray

    ray = start_ray(None, 1)
    try:
        @ray.remote
        def pid():
            return os.getpid()

        ray.get(pid.remote())  # a worker is up
        addrs = _listening_sockets_of(_descendants(os.getpid()))
        assert len(addrs) >= 3, addrs  # GCS, raylet, workers, ...
        assert all(a in ("127.0.0.1", "::1") for a in addrs), addrs
        assert ray.util.get_node_ip_address() == "127.0.0.1"
    finally:
        ray.shutdown()


def _results(out):
    import pyarrow.parquet as pq

    return pq.read_table(out / "results.parquet").to_pylist() if (out / "results.parquet").exists() else []


def _part_rows(out):
    import pyarrow.parquet as pq

    return sum(pq.read_table(p).num_rows for p in (out / "parts").glob("*.parquet")) if (out / "parts").exists() else 0


def _start(f, out):
    """The sweep in a process group of its own, each run slowed by 0.4 s (DELAY_ENV) so that the
    signals below land part-way through however fast the machine is."""
    from kickverify.study.sweep import DELAY_ENV

    return subprocess.Popen([sys.executable, "-m", "kickverify.cli", "sweep", str(f), "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env=dict(os.environ, **{DELAY_ENV: "0.4"}), preexec_fn=_default_sigint)


def _default_sigint():
    """A test run started in the background by a non-interactive shell (a CI job) has SIGINT
    ignored, and a child inherits that: give the sweep the default disposition, as an interactive
    user's Ctrl-C finds it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_rows(proc, out, n, timeout=240):
    t0 = time.monotonic()
    while _part_rows(out) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout
        time.sleep(0.05)


def test_sweep_killed_and_resumed(tmp_path):
    f = tmp_path / "resume.toml"
    f.write_text(SMALL)
    out = tmp_path / "out"
    ids = [r.run_id for r in load_sweep(f).runs()]

    # 1. Ctrl-C part-way: exit 130, what finished is in results.parquet
    proc = _start(f, out)
    try:
        _wait_for_rows(proc, out, 1)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        _kill_group(proc)
    assert proc.returncode == 130, err
    first = _results(out)
    assert 0 < len(first) < len(ids)
    assert len({r["run_id"] for r in first}) == len(first)

    # 2. killed outright (SIGKILL, the driver and its Ray processes) part-way through the rest
    proc = _start(f, out)
    try:
        _wait_for_rows(proc, out, len(first) + 1)
    finally:
        _kill_group(proc)
    import pyarrow.parquet as pq

    for part in (out / "parts").glob("*.parquet"):  # every part a whole file (atomic writes)
        assert pq.read_table(part).num_rows >= 1

    # 3. the same command again finishes it: every run once, nothing lost, nothing duplicated
    r = cli("sweep", f, "--out", out, "--workers", "2")
    assert r.returncode == 0, r.stderr
    rows = _results(out)
    assert sorted(x["run_id"] for x in rows) == sorted(ids)
    assert [x["index"] for x in rows] == list(range(len(ids)))
    assert all(x["status"] == "ok" for x in rows), [x["error"] for x in rows if x["status"] != "ok"]
    before = {x["run_id"]: x for x in first}
    for x in rows:  # the runs of the first attempt were kept, not run again
        if x["run_id"] in before:
            assert x == before[x["run_id"]]
    assert not (out / "parts").exists()
    assert (out / "summary.json").exists() and (out / "figures" / "distance_distributions.png").exists()
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []  # no temporary files left

    # 4. a finished sweep runs nothing
    r = cli("sweep", f, "--out", out, "--workers", "2")
    assert r.returncode == 0 and "(0 run now, 24 already" in r.stdout, r.stdout
    assert _results(out) == rows

    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"]["total"] == 24 and summary["runs"]["failed"] == 0
    assert summary["groups"]["analytic/fixed-trunk"]["distance"]["n"] == 24
    assert "error.timing" in summary["sensitivity"]["analytic/fixed-trunk"]


def _kill_group(proc):
    """SIGKILL the process group this test started (the sweep's driver and its local Ray)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=60)


def test_a_crashing_worker_is_retried_once_then_recorded(tmp_path):
    """The worker process dies on one run (fault injection): Ray runs it once more, it dies again,
    and the run is recorded as crashed; the other runs are done and the sweep exits 0."""
    from kickverify.study.sweep import CRASH_ENV

    f = tmp_path / "crash.toml"
    f.write_text("[sweep]\nkicks = ['analytic']\n[grid]\nspec.theta_ext = [0.0, 0.1, 0.2, 0.3]\n")
    victim = load_sweep(f).runs()[1].run_id
    r = cli("sweep", f, "--out", tmp_path / "out", "--workers", "2", env=dict(os.environ, **{CRASH_ENV: victim}))
    assert r.returncode == 0, r.stderr
    rows = {x["run_id"]: x for x in _results(tmp_path / "out")}
    assert len(rows) == 4
    assert rows[victim]["status"] == "error" and "died twice" in rows[victim]["error"] and rows[victim]["attempts"] == 2
    assert all(x["status"] == "ok" for k, x in rows.items() if k != victim)
    assert "1 failed" in r.stdout


def test_a_whole_body_kick_is_replayed_standing_only(tmp_path):
    """The standing optimum replays in standing mode only (as in the report): a sweep with it and
    no standing mode fails up front, naming the fix; with both modes its fixed-trunk runs are not
    made, the other kicks' are."""
    f = tmp_path / "s.toml"
    f.write_text("[sweep]\nkicks = ['standing']\nmodes = ['fixed-trunk']\n")
    with pytest.raises(SpecError, match="replays in standing mode only.*add 'standing' to modes"):
        load_sweep(f)
    f.write_text("[sweep]\nkicks = ['analytic', 'standing']\nmodes = ['fixed-trunk', 'standing']\n"
                 "[grid]\nspec.theta_ext = [0.0, 0.1]\n")
    runs = load_sweep(f).runs()
    assert [(r.point, r.kick, r.mode) for r in runs] == [
        (p, k, m) for p in (0, 1) for k, m in (("analytic", "fixed-trunk"), ("analytic", "standing"),
                                               ("standing", "standing"))]
    assert [r.index for r in runs] == list(range(6)) and len({r.run_id for r in runs}) == 6


def test_a_whole_body_plan_runs(op2x, tmp_path):
    """A run of a whole-body plan (the standing OCP's trajectory: both legs, a floor wrench) gets
    its model figures from its own OCP, its timing error from the kicking foot of the robot
    standing on its support foot, and its replay standing. Before, every such run recorded the
    error of the kicking leg's impact model fed a whole-body trajectory. A coarse solve (20
    intervals, no refinement) keeps it quick: the sweep's own solve of the optimum takes 30-60 s."""
    from kickverify.analytic import generate
    from kickverify.evaluate.impact import launch_distance_along
    from kickverify.ocp.standing import StandingKickOCP
    from kickverify.spec import KickSpec
    from kickverify.study.sweep import plan_figures, run_one
    from kickverify.task.ball import BallParams
    from kickverify.task.scenario import Scenario

    spec = KickSpec()
    sol = StandingKickOCP(op2x, spec, "foot-speed", knots=20, t_bounds=(0.05, 0.5)).solve(
        warm=generate(op2x, spec).trajectory)
    tr = sol.trajectory
    assert tr.contact_wrench is not None and len(tr.joint_names) > len(op2x.leg_model().joint_names)
    figures = plan_figures(op2x, spec, "standing", tr, sol)
    assert figures["model.distance"] == sol.distance and figures["model.effective_mass"] == sol.effective_mass
    assert figures["plan.ocp_figure"] == sol.impact_foot_speed == figures["plan.impact_foot_speed"]

    f = tmp_path / "s.toml"
    f.write_text("[sweep]\nkicks = ['standing']\nmodes = ['standing']\n[grid]\nerror.timing = [0.01]\n"
                 "robot.turf_deceleration = [0.9]\n")
    sweep = load_sweep(f)
    (run,) = sweep.runs()
    row = run_one(run, sweep.robot, (tr, figures, None))
    assert row["status"] == "ok" and row["error"] is None, row["error"]
    # 10 ms late along the planned path: the ball lies that much further along the foot's way
    dx = row["applied.ball_x"]
    assert 0.75 * sol.impact_foot_speed * 0.01 < dx < 1.25 * sol.impact_foot_speed * 0.01
    assert abs(row["applied.ball_y"]) < 0.2 * dx
    # the plan's own launch rolled out on this run's turf (0.9 m/s² against the nominal 0.6: shorter)
    ball = BallParams(radius=spec.ball_radius, mass=spec.ball_mass, restitution=spec.restitution, decel_roll=0.9)
    turf = dataclasses.replace(Scenario.of(op2x, spec), ball=ball)
    assert row["model.distance"] == pytest.approx(launch_distance_along(sol.launch_velocity, turf))
    assert row["model.distance"] < 0.9 * sol.distance
    assert row["replay.ball_contacts"] >= 1 and row["replay.distance"] > 0.5 and row["mode"] == "standing"


def test_chunks_hand_out_every_run_once_and_shrink_at_the_end(tmp_path):
    """The feeder (study.sweep._Feeder) hands out every run once, in its plan's order, in chunks
    of at most CHUNK runs that shrink toward the end of the sweep (the last ones single runs)."""
    from kickverify.study.sweep import CHUNK, _chunks

    f = tmp_path / "s.toml"
    f.write_text(SMALL.replace("samples = 12", "samples = 60"))
    runs = load_sweep(f).runs()
    chunks = _chunks(runs, 2)
    assert sorted(r.index for c in chunks for r in c) == list(range(len(runs)))
    for c in chunks:
        assert len({r.plan_key for r in c}) == 1 and [r.index for r in c] == sorted(r.index for r in c)
    sizes = [len(c) for c in chunks]
    assert max(sizes) == CHUNK and sizes[-3:] == [1, 1, 1]
    assert sizes[len(sizes) // 2:] == sorted(sizes[len(sizes) // 2:], reverse=True)


def test_finished_store_removes_a_killed_drivers_temporary_results(tmp_path):
    """A driver killed while it wrote results.parquet (io.write_atomic: a temporary beside it,
    renamed only when whole) leaves `.results.parquet.*`; the next run that finishes the sweep
    removes it with the parts, and keeps results.parquet itself (seen in a fresh-clone run of
    test_sweep_killed_and_resumed, 2026-12-20)."""
    from kickverify.study.sweep import RESULTS, Store

    store = Store(tmp_path)
    store.parts.mkdir()
    (store.parts / "part-0.parquet").write_bytes(b"x")
    (tmp_path / RESULTS).write_bytes(b"rows")
    (tmp_path / f".{RESULTS}.a7h99kdo").write_bytes(b"half")
    (tmp_path / ".other").write_bytes(b"not the store's")
    store.remove_parts()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other", RESULTS]


def test_leftover_temporaries_are_the_ones_write_atomic_makes(tmp_path, monkeypatch):
    """io.write_atomic killed before its rename (os.replace failing here) removes its temporary
    itself; one a SIGKILL left (made by mkstemp with write_atomic's prefix) is what
    io.leftover_temporaries names, and only for that file."""
    import tempfile

    from kickverify import io as kio

    target = tmp_path / "results.parquet"
    fd, left = tempfile.mkstemp(prefix=".results.parquet.", dir=tmp_path)  # as write_atomic names it
    os.close(fd)
    (tmp_path / ".other.parquet.x").write_bytes(b"")
    kio.write_atomic(target, b"rows")
    assert target.read_bytes() == b"rows"
    assert kio.leftover_temporaries(target) == [Path(left)]
    monkeypatch.setattr(kio.os, "replace", lambda a, b: (_ for _ in ()).throw(OSError("killed")))
    with pytest.raises(OSError):
        kio.write_atomic(target, b"more")
    assert kio.leftover_temporaries(target) == [Path(left)]
