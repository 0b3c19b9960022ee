"""Many replays at once: ``replay_many(robot, trajectories, mode)``.

A batch of kicks (a sweep, a study) replays each trajectory with :func:`kickverify.sim.replay.replay`
on a pool of threads, one replay per thread at a time. Each replay has its own ``MjData``, and each
thread its own compiled scene (:func:`kickverify.sim.replay.cached_scene` keeps scenes per thread:
a replay changes its model's timestep while it runs, so threads cannot share one). MuJoCo's
``mj_step`` releases the GIL, so while one thread steps the physics another runs its Python
control loop: two threads keep both cores of a 2-core machine busy. Results are those of the
serial replays, bit for bit (every replay is deterministic and shares nothing mutable), in the
order of ``trajectories``.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

from kickverify.sim.replay import replay


def default_workers() -> int:
    """Threads for a batch: the cores this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def replay_many(robot, trajectories, mode: str = "fixed-trunk", *, workers: int | None = None, **kwargs) -> list:
    """:func:`~kickverify.sim.replay.replay` of every trajectory (same ``mode`` and keyword
    arguments), on ``workers`` threads (default :func:`default_workers`; 1: in this thread, one
    after the other). Returns the ``ReplayResult`` list in the trajectories' order; the first
    error of a replay is raised."""
    trajectories = list(trajectories)
    n = default_workers() if workers is None else int(workers)
    if n < 1:
        raise ValueError(f"workers = {workers!r}: give at least 1")
    if n == 1 or len(trajectories) <= 1:
        return [replay(robot, tr, mode, **kwargs) for tr in trajectories]
    with ThreadPoolExecutor(max_workers=min(n, len(trajectories)), thread_name_prefix="replay") as pool:
        return list(pool.map(lambda tr: replay(robot, tr, mode, **kwargs), trajectories))
