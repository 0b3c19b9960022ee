"""Solved optima kept on disk: ``ocp.solve(..., reuse=True)`` returns the optimum a previous call
with the same inputs found, instead of solving again.

Key: a SHA-256 of everything the answer depends on: the problem's own compile-cache key (the
robot's model and actuators, the spec, the objective, the knots, the bounds, the ball, the
problem class and the source of the modules that write the NLP, :meth:`KickOCP.cache_key`), the
call's options (starts, solver, mode, envelope margin, the trajectories given as starts, by their
bytes), the source of the modules that pick and refine the starts (``ocp``, ``ocp.problem``, the
analytic kick) and the pinned versions (:func:`kickverify.ocp.cache.versions`). Another input,
other code or another version is another key: an entry is never stale, only unused.

Where: ``optima/`` beside the compile cache (``$KICKVERIFY_CACHE_DIR`` or the user's cache dir).
An entry is a directory written whole under a temporary name and renamed into place; one that
cannot be read, or whose record does not match its key, is deleted and the optimum solved again.
Numbers only (JSON and ``.npz`` without pickles): an entry cannot make the reader run code.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

FORMAT = 1


def root() -> Path:
    from kickverify.ocp import cache

    return cache.cache_root().parent / "optima"


def _array_digest(h, x) -> None:
    h.update(np.ascontiguousarray(np.asarray(x, float)).tobytes())


def trajectory_digest(tr) -> str | None:
    """SHA-256 of a KickTrajectory's numbers and names (None for None)."""
    if tr is None:
        return None
    h = hashlib.sha256()
    for x in (tr.t, tr.q, tr.v, tr.a, tr.tau):
        _array_digest(h, x)
    if getattr(tr, "contact_wrench", None) is not None:
        _array_digest(h, tr.contact_wrench)
    h.update(json.dumps([list(tr.joint_names), float(tr.impact_time)]).encode())
    return h.hexdigest()


def key(problem_key: dict, call: dict) -> str:
    from kickverify.ocp import cache
    import kickverify.analytic.joint as joint_mod
    import kickverify.analytic.phases as phases_mod

    source = cache.source_digest(sys.modules["kickverify.ocp"], sys.modules["kickverify.ocp.problem"],
                                 sys.modules[__name__], joint_mod, phases_mod)
    return cache.digest(dict(kind="optimum", format=FORMAT, problem=problem_key, call=call, source=source))


def _entry(k: str) -> Path:
    return root() / k[:2] / k


def load(k: str):
    """The OcpSolution stored under key ``k``, or None (a damaged entry is deleted)."""
    import zipfile

    from kickverify.errors import TrajectoryFileError
    from kickverify.ocp.problem import OcpSolution, SolverStats
    from kickverify.trajectory import KickTrajectory

    path = _entry(k)
    if not path.is_dir():
        return None
    try:
        meta = json.loads((path / "meta.json").read_text())
        if meta.get("key") != k or meta.get("format") != FORMAT:
            raise ValueError("record does not match its key")
        tr = KickTrajectory.load(path / "trajectory.npz")
        with np.load(path / "knots.npz", allow_pickle=False) as z:
            knots = {name: z[name] for name in z.files}
        stats = SolverStats(**meta["stats"])
        sol = OcpSolution(objective=meta["objective"], trajectory=tr, stats=stats, t_impact=meta["t_impact"],
                          t_kick=meta["t_kick"], impact_foot_speed=meta["impact_foot_speed"],
                          ball_exit_speed=meta["ball_exit_speed"], effective_mass=meta["effective_mass"],
                          distance=meta["distance"], launch_velocity=np.array(meta["launch_velocity"]),
                          edge_offset=meta["edge_offset"], starts=meta["starts"], knots=knots)
        if not np.isclose(sol.impact_foot_speed, tr.impact_foot_speed, rtol=0, atol=1e-12):
            raise ValueError("the record's foot speed is not its trajectory's")
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, TrajectoryFileError):
        shutil.rmtree(path, ignore_errors=True)  # damaged: solved again
        return None
    sol.stats.cache_hit = True
    return sol


def store(k: str, sol) -> None:
    """Keep ``sol`` under ``k`` (written whole, then renamed into place; a read-only cache: nothing kept)."""
    path = _entry(k)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=path.parent))
    except OSError:
        return
    try:
        sol.trajectory.save(tmp / "trajectory.npz")
        np.savez(tmp / "knots.npz", **{name: np.asarray(v) for name, v in sol.knots.items()})
        meta = dict(key=k, format=FORMAT, objective=sol.objective, stats=sol.stats.to_dict(),
                    t_impact=float(sol.t_impact), t_kick=float(sol.t_kick),
                    impact_foot_speed=float(sol.impact_foot_speed), ball_exit_speed=float(sol.ball_exit_speed),
                    effective_mass=float(sol.effective_mass), distance=float(sol.distance),
                    launch_velocity=[float(x) for x in np.asarray(sol.launch_velocity).ravel()],
                    edge_offset=float(sol.edge_offset), starts=sol.starts)
        (tmp / "meta.json").write_text(json.dumps(meta, default=float))
        if path.exists():
            shutil.rmtree(path, ignore_errors=True)
        os.replace(tmp, path)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
