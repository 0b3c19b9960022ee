"""The OCP's starts side by side: work run in a forked child process, its answer sent back.

``ocp.solve`` tries every start of a kick (the analytic kick, rest, ...) on the same NLP. Building
that NLP can cost as much as a solve (the standing OCP; the 3-D kick's took 7–11 s before it was
built from knot templates, kickverify.ocp.templates), and making a start can too (the improved
design aimed: 1–6 s), so on a machine with more than one core the
starts run in child processes **forked after the NLP is built**: each inherits the built solver
(copy-on-write memory, nothing serialised), solves its start and sends the optimum back pickled.
A start whose guess is costly to make is made in a child forked before the build, beside it.

Each start's answer is the one a serial solve finds (the same NLP, the same starting point, the
same deterministic IPOPT: tests/test_ocp_forked.py compares them). A child that dies without an
answer (killed, out of memory) is reported as that start's failure, never a hang; leaving the
caller (an exception, Ctrl-C) ends every child still running.

``KICKVERIFY_SOLVE_WORKERS``: child processes at once besides the caller (0: everything in this
process, as before); default one per CPU this process may run on but one, at most 8. A sweep's
Ray workers set it to 0 (the sweep already runs one task per core); a child never forks again.
"""

from __future__ import annotations

import os
import time

from kickverify.errors import KickverifyError, SpecError

WORKERS_ENV = "KICKVERIFY_SOLVE_WORKERS"


def default_workers() -> int:
    """Child processes beside this one for the starts (``KICKVERIFY_SOLVE_WORKERS``, or one per
    CPU this process may run on but one, at most 8); 0 where the platform cannot fork."""
    import multiprocessing

    if "fork" not in multiprocessing.get_all_start_methods():
        return 0
    n = workers_from_env(WORKERS_ENV)
    return cpus_but_one() if n is None else n


def workers_from_env(name: str) -> int | None:
    """The number of worker processes ``$name`` asks for (0 to 64), None if it is unset or empty;
    SpecError naming the variable when it is not a whole number in that range."""
    text = os.environ.get(name, "").strip()
    if not text:
        return None
    try:
        n = int(text)
    except ValueError:
        raise SpecError(f"{name}={text!r}: give a whole number of worker processes (0: none)") from None
    if not 0 <= n <= 64:
        raise SpecError(f"{name}={n}: give 0 to 64 worker processes")
    return n


def cpus_but_one() -> int:
    """One worker per CPU this process may run on but one (this process), at most 8."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cpus = os.cpu_count() or 1
    return max(0, min(cpus - 1, 8))


class Forked:
    """``fn()`` running in a forked child process. :meth:`result` is its return value (pickled
    back), or the exception it raised, raised here; ``seconds`` its wall time in the child."""

    def __init__(self, fn):
        import multiprocessing

        ctx = multiprocessing.get_context("fork")
        self.connection, send = ctx.Pipe(duplex=False)
        self._process = ctx.Process(target=_child, args=(fn, send), daemon=True)
        self._process.start()
        send.close()
        self._answer = None

    def done(self) -> bool:
        """The child has answered (or ended without an answer): :meth:`result` will not wait."""
        return self._answer is not None or self.connection.poll()

    def result(self):
        if self._answer is None:
            try:
                self._answer = self.connection.recv()
            except (EOFError, OSError):
                self._process.join()
                self._answer = ("lost", f"its worker process ended without an answer (exit code "
                                        f"{self._process.exitcode}: killed, or out of memory)", 0.0)
            self.connection.close()
            self._process.join()
        kind, value, self.seconds = self._answer
        if kind == "ok":
            return value
        if kind == "lost":
            raise WorkerLost(value)
        raise value

    def stop(self) -> None:
        """End the child if it is still running (no answer is then to be had)."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        if self._answer is None:
            self._answer = ("lost", "its worker process was stopped", 0.0)
            self.connection.close()


class WorkerLost(KickverifyError):
    """A forked child ended without sending its answer."""


def wait_any(jobs, timeout=None) -> None:
    """Block until one of ``jobs`` (Forked) has answered or ended."""
    from multiprocessing.connection import wait

    pending = [j.connection for j in jobs if not j.done()]
    if len(pending) == len(jobs):
        wait(pending, timeout)


def _child(fn, send) -> None:
    os.environ[WORKERS_ENV] = "0"  # a child does its own work in itself
    t0 = time.perf_counter()
    try:
        answer = ("ok", fn())
    except BaseException as exc:  # noqa: BLE001 - handed to the parent, which decides
        answer = ("error", exc)
    seconds = time.perf_counter() - t0
    try:
        send.send((*answer, seconds))
    except Exception as exc:  # noqa: BLE001 - an answer that does not pickle
        send.send(("error", KickverifyError(f"a worker's answer could not be sent back ({type(exc).__name__}: {exc})"),
                   seconds))
    send.close()
