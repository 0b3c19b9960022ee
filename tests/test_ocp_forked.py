"""The OCP's starts side by side (kickverify.ocp.forked, ocp._side_by_side): forked children find
what one process finds one start after another, a child's failure or death is that start's
record, never a hang, and the worker count is read as documented."""

import os
import signal

import numpy as np
import pytest

from kickverify.errors import InfeasibleKickError, KickverifyError, SpecError
from kickverify.spec import KickSpec


def test_starts_side_by_side_find_what_one_after_another_finds(op2x):
    from kickverify import ocp

    serial = ocp.solve(op2x, KickSpec(), "foot-speed", knots=40, starts=("analytic", "rest"), workers=0)
    forked = ocp.solve(op2x, KickSpec(), "foot-speed", knots=40, starts=("analytic", "rest"), workers=1)
    for name in ("t", "q", "v", "a", "tau"):
        assert np.array_equal(getattr(forked.trajectory, name), getattr(serial.trajectory, name))
    assert [r["start"] for r in forked.starts] == ["analytic", "rest"]
    for a, b in zip(forked.starts, serial.starts):
        assert (a["start"], a["status"], a["figure"], a["iterations"], a["agreed"]) == \
            (b["start"], b["status"], b["figure"], b["iterations"], b["agreed"])
    # the build is reported once per process that solved: by the best start either way
    assert forked.stats.build_time_s > 0.01 and serial.stats.build_time_s > 0.01


class _Problem:
    built = False

    def ready(self, progress=None):
        self.built = True
        return self


def test_side_by_side_records_every_start_in_order_whatever_fails():
    from kickverify.ocp import _side_by_side

    def no_guess():
        raise SpecError("reach: no analytic kick for this ball")

    def solve_from(name, guess):
        if name == "rest":
            raise InfeasibleKickError("IPOPT status Infeasible_Problem_Detected")
        if name == "given":
            os.kill(os.getpid(), signal.SIGKILL)  # a child killed (out of memory) ends without an answer
        return (name, guess)

    plan = [("analytic", no_guess), ("rest", lambda: None), ("foot-speed", lambda: "optimum"),
            ("given", lambda: "trajectory")]
    problem = _Problem()
    out = _side_by_side(plan, solve_from, problem, workers=1, objective="distance", progress=None)
    assert [o[0] for o in out] == ["analytic", "rest", "foot-speed", "given"]
    kinds = {name: kind for name, kind, _, _ in out}
    assert kinds == {"analytic": "no start", "rest": "failed", "foot-speed": "solved", "given": "failed"}
    values = {name: value for name, _, value, _ in out}
    assert values["foot-speed"] == ("foot-speed", "optimum")
    assert "reach" in str(values["analytic"]) and "Infeasible" in str(values["rest"])
    assert "without an answer" in str(values["given"])
    # the parent built the problem itself (the children inherit it)
    assert problem.built


def test_a_bug_in_a_child_is_raised_and_the_other_children_end():
    from kickverify.ocp import _side_by_side

    def solve_from(name, guess):
        if name == "rest":
            raise ZeroDivisionError("a bug")
        import time

        time.sleep(60)

    with pytest.raises(ZeroDivisionError):
        _side_by_side([("given", lambda: 1), ("rest", lambda: None)], solve_from, _Problem(), workers=1,
                      objective="foot-speed", progress=None)
    import multiprocessing

    assert not [p for p in multiprocessing.active_children() if p.is_alive()]


def test_forked_answers_values_errors_and_unpicklable_results():
    from kickverify.ocp.forked import Forked, WorkerLost

    job = Forked(lambda: {"x": np.arange(3)})
    assert np.array_equal(job.result()["x"], np.arange(3)) and job.seconds >= 0.0
    with pytest.raises(InfeasibleKickError, match="no kick"):
        Forked(lambda: (_ for _ in ()).throw(InfeasibleKickError("no kick"))).result()
    with pytest.raises(KickverifyError, match="could not be sent back"):
        Forked(lambda: (lambda: 0)).result()  # a lambda does not pickle
    with pytest.raises(WorkerLost, match="without an answer"):
        Forked(lambda: os._exit(3)).result()


def test_a_child_never_forks_again():
    from kickverify.ocp.forked import Forked, default_workers

    assert Forked(default_workers).result() == 0


@pytest.mark.parametrize("value, ok", [("0", 0), ("3", 3), ("-1", None), ("two", None), ("65", None)])
def test_the_worker_count_from_the_environment(monkeypatch, value, ok):
    from kickverify.ocp.forked import WORKERS_ENV, default_workers

    monkeypatch.setenv(WORKERS_ENV, value)
    if ok is None:
        with pytest.raises(SpecError, match=WORKERS_ENV):
            default_workers()
    else:
        assert default_workers() == ok


def test_the_default_is_one_per_cpu_but_one(monkeypatch):
    from kickverify.ocp.forked import WORKERS_ENV, default_workers

    monkeypatch.delenv(WORKERS_ENV, raising=False)
    assert default_workers() == max(0, min(len(os.sched_getaffinity(0)) - 1, 8))
