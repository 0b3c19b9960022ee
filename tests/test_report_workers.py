"""The report's worker processes (reports.report.Workers) and the in-walk experiment in parts
(study.walkkick.prepare / run_trial / summarize): a job computes the same wherever it runs.

The whole report with and without workers is compared in tests/test_reports.py
(test_report_is_deterministic)."""

import math
import os
import pickle
import time

import numpy as np
import pytest

from kickverify.errors import SpecError
from kickverify.reports.report import WORKERS_ENV, Workers, default_workers
from kickverify.spec import KickSpec


def _pid(robot, x):
    return robot, x, os.getpid()


def _sleep(robot, seconds):
    time.sleep(seconds)
    return os.getpid()


def test_jobs_run_in_a_worker_or_here():
    with Workers("the robot", 1) as pool:
        assert pool.parallel and pool.n == 1
        busy = pool.submit(_sleep, 1.0)  # the only worker is busy with it
        fillers = [pool.submit(_sleep, 0.0) for _ in range(2)]  # the executor's queue to the worker holds one
        late = pool.submit(_pid, 3)
        t0 = time.perf_counter()
        while not busy.begun() and time.perf_counter() - t0 < 10.0:
            time.sleep(0.01)
        assert busy.begun() and not late.begun()
        robot, x, pid = late.result()  # nobody has begun it: run here, with this process's robot
        assert (robot, x, pid) == ("the robot", 3, os.getpid())
        assert late.steal() and not late.begun()  # done here already
        assert not busy.steal() and busy.result() != os.getpid()  # ran in the worker
        for f in fillers:
            f.result()
        assert pool.submit(_pid, 4).wait()[2] != os.getpid()  # wait(): never here
    serial = Workers("the robot", 0)
    assert not serial.parallel
    job = serial.submit(_pid, 5)
    assert job.result() == ("the robot", 5, os.getpid())
    with pytest.raises(RuntimeError):
        serial.submit(_pid, 6).wait()


def test_default_workers(monkeypatch):
    monkeypatch.setenv(WORKERS_ENV, "0")
    assert default_workers() == 0
    monkeypatch.setenv(WORKERS_ENV, "3")
    assert default_workers() == 3
    for bad in ("two", "-1", "1000"):
        monkeypatch.setenv(WORKERS_ENV, bad)
        with pytest.raises(SpecError):
            default_workers()
    monkeypatch.delenv(WORKERS_ENV)
    assert 0 <= default_workers() <= 8


def _same(x, y) -> bool:
    """Equal bit for bit, NaN equal to NaN, through lists, tuples and dicts."""
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        x, y = np.asarray(x), np.asarray(y)
        return x.shape == y.shape and x.dtype == y.dtype and np.array_equal(x, y, equal_nan=x.dtype.kind == "f")
    if isinstance(x, float) and isinstance(y, float):
        return x == y or (math.isnan(x) and math.isnan(y))
    if isinstance(x, (list, tuple)):
        return type(x) is type(y) and len(x) == len(y) and all(_same(a, b) for a, b in zip(x, y))
    if isinstance(x, dict):
        return x.keys() == y.keys() and all(_same(x[k], y[k]) for k in x)
    return x == y


def _same_walk(a, b):
    """Two WalkResults equal bit for bit (but the wall-clock time)."""
    for name in a.__dataclass_fields__:
        if name != "wall_time":
            assert _same(getattr(a, name), getattr(b, name)), name


@pytest.mark.slow
def test_in_walk_trial_in_a_worker_is_the_same(op2x):
    """The plan once (its setup pickled without the robot), a trial in a worker and here: the same
    bit for bit, and walk_kick's numbers from the parts."""
    from kickverify.study import walkkick

    setup = walkkick.prepare(op2x, KickSpec(), "waveform", 2)
    detached = pickle.loads(pickle.dumps(setup.detached()))
    assert detached.plan.robot is None and detached.attached(op2x).plan.robot is op2x
    assert np.array_equal(detached.plan.q, setup.plan.q) and np.array_equal(detached.errors, setup.errors)
    with Workers(op2x, 1) as pool:
        there = pool.submit(walkkick.run_trial, detached, 1, True).wait()
    here = walkkick.run_trial(op2x, setup, 1, True)
    _same_walk(there, here)
    first = walkkick.run_trial(op2x, setup, 0)
    parts = walkkick.summarize(op2x, setup, [first, here])
    whole = walkkick.walk_kick(op2x, KickSpec(), "waveform", 2)
    for out in (parts, whole):
        out["setup"].pop("plan_s")
        for t in out["trials"]:
            t.pop("real_time_factor")
    assert parts == whole
