"""``kickverify sweep``: the chain mapped over a sweep file's runs on Ray.

A run is one replay of one kick (:mod:`kickverify.study.sweepfile`): its kick is planned for the
run's spec and robot parameters, then replayed with the run's execution errors. Runs that share a
plan (same robot parameters, spec and kick) are sent to a worker in chunks, and each worker
process keeps the plans and robots it made (a memo per process: Ray workers are processes of
their own, so nothing is shared between them, and a plan depends on nothing but its key).

Output in ``DIR``:
``parts/*.parquet``
    every finished chunk, written atomically the moment it arrives: what survives an interruption.
``results.parquet``
    one row per run (every input and output; ``status`` ok or error, with the error), rewritten
    atomically from the parts every few seconds and at the end, when the parts are removed.
``summary.json``, ``figures/*.png``
    distance distributions per kick, sensitivity of the distance to each swept input, the
    analytic/optimal ratio over the swept range.

Resume: rerunning the same command reads what is in ``DIR`` and runs only the runs whose id is not
there (ids: sweepfile). A run that raises is recorded with its error; a chunk whose worker
process dies is retried once by Ray and then recorded as crashed.

Security: Ray's endpoints have no access control worth the name (CVE-2023-48022). The local
instance (no ``address``) is made to listen on 127.0.0.1 only, with no dashboard, job server or
usage reporting, and the sweep checks that before it submits anything; ``address`` joins a
cluster the user runs (README, Sweeps: on a private network or through an SSH tunnel).
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import io
import json
import logging
import math
import os
import shutil
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from kickverify.errors import KickverifyError, OutputError, SpecError
from kickverify.evaluate.audit import audit
from kickverify.evaluate.bound import replayed_figures
from kickverify.evaluate.impact import impact_figures
from kickverify.io import check_writable_dir, write_atomic
from kickverify.ocp import figure_of
from kickverify.robot import load_robot
from kickverify.sim.replay import replay
from kickverify.spec import KickSpec
from kickverify.study.compare import KICK_KINDS, Chain, _quiet
from kickverify.study.perturb import (ERROR_DEFAULTS, ROBOT_DEFAULTS, perturbed_robot, timing_displacement,
                                      torque_scaled)
from kickverify.study.summary import summarize, write_figures
from kickverify.study.sweepfile import SPEC_FIELDS, Run, Sweep
from kickverify.task.ball import BallParams
from kickverify.task.scenario import Scenario

RESULTS = "results.parquet"
SUMMARY = "summary.json"
PARTS = "parts"
FIGURES = "figures"
CONSOLIDATE_EVERY_S = 5.0
PLAN_MEMO = 32
LOOPBACK = ("127.0.0.1", "::1", "localhost")

# column name -> pyarrow type name; every row has every column (null where it does not apply)
OUTPUTS = {
    "status": "string", "error": "string", "attempts": "int64", "wall_time_s": "float64",
    "applied.ball_x": "float64", "applied.ball_y": "float64",
    "plan.feasible": "bool", "plan.max_torque_over_envelope": "float64", "plan.impact_foot_speed": "float64",
    "plan.t_impact": "float64", "plan.t_kick": "float64", "plan.ocp_status": "string", "plan.ocp_figure": "float64",
    "model.distance": "float64", "model.ball_exit_speed": "float64", "model.effective_mass": "float64",
    "replay.distance": "float64", "replay.ball_speed": "float64", "replay.foot_speed": "float64",
    "replay.travel_m": "float64", "replay.ball_launch_speed": "float64", "replay.ball_launch_elevation_deg": "float64",
    "replay.ball_launch_direction_deg": "float64", "replay.impact_time": "float64", "replay.ball_contacts": "int64",
    "replay.fell": "bool", "replay.max_torque_over_envelope": "float64", "replay.saturation_fraction": "float64",
    "replay.tracking_rms_rad": "float64", "replay.max_trunk_tilt_deg": "float64", "replay.support_slip_m": "float64",
    "replay.distance_capped": "bool", "replay.ball_stopped": "bool", "replay.wall_time_s": "float64",
    "replay.warnings": "string",
}
HEADLINE = "replay.distance"
REPLAY_FIELDS = ("ball_launch_speed", "ball_launch_elevation_deg", "ball_launch_direction_deg", "impact_time",
                 "ball_contacts", "fell", "max_torque_over_envelope", "saturation_fraction", "tracking_rms_rad",
                 "max_trunk_tilt_deg", "support_slip_m", "distance_capped", "ball_stopped")
"""Fields of ReplayResult.to_dict() that become ``replay.<field>`` columns."""


def input_columns() -> dict:
    cols = {"run_id": "string", "plan_key": "string", "index": "int64", "point": "int64", "sample": "int64",
            "kick": "string", "mode": "string"}
    cols.update({f"spec.{f}": ("string" if f == "on_the_way" else "float64") for f in SPEC_FIELDS})
    cols.update({f"robot.{k}": "float64" for k in ROBOT_DEFAULTS})
    cols.update({f"error.{k}": "float64" for k in ERROR_DEFAULTS})
    return cols


def schema():
    types = {"string": pa.string(), "float64": pa.float64(), "int64": pa.int64(), "bool": pa.bool_()}
    return pa.schema([(n, types[t]) for n, t in {**input_columns(), **OUTPUTS}.items()])


def run_inputs(run: Run) -> dict:
    row = dict(run_id=run.run_id, plan_key=run.plan_key, index=run.index, point=run.point, sample=run.sample,
               kick=run.kick, mode=run.mode)
    row.update({f"spec.{k}": v for k, v in run.spec.items()})
    row.update({f"robot.{k}": v for k, v in run.robot.items()})
    row.update({f"error.{k}": v for k, v in run.error.items()})
    return row


# ------------------------------------------------------------------------------------ workers
_ROBOTS: dict = {}
_PLANS: collections.OrderedDict = collections.OrderedDict()


def _robot(name: str, rotor: float, links: float):

    key = (name, rotor, links)
    if key not in _ROBOTS:
        nominal = _ROBOTS.get((name, 1.0, 1.0)) or load_robot(name)
        _ROBOTS[(name, 1.0, 1.0)] = nominal
        _ROBOTS[key] = perturbed_robot(nominal, rotor, links)
    return _ROBOTS[key]


def _ball(run: Run, spec):
    """The run's ball when its turf is perturbed (the distance optimum plans with that turf), else None."""
    turf = run.robot["turf_deceleration"]
    if turf is None:
        return None
    return BallParams(radius=spec.ball_radius, mass=spec.ball_mass, restitution=spec.restitution,
                      decel_roll=float(turf))


def _plan(run: Run, robot, spec):
    """(trajectory, figures) of the run's kick, or the exception that made it impossible."""
    if run.plan_key in _PLANS:
        _PLANS.move_to_end(run.plan_key)
        return _PLANS[run.plan_key]

    try:
        chain = Chain(robot=robot, spec=spec, kicks=(run.kick,), ball=_ball(run, spec))
        tr = KICK_KINDS[run.kick].make(chain, _quiet)
        au, imp = audit(robot, tr), impact_figures(robot, tr, spec)
        sol = chain.solutions.get(run.kick)
        figures = {"plan.feasible": bool(au.feasible), "plan.max_torque_over_envelope": au.max_usage,
                   "plan.impact_foot_speed": tr.impact_foot_speed, "plan.t_impact": tr.impact_time,
                   "plan.t_kick": float(tr.t[-1]), "model.distance": imp.distance,
                   "model.ball_exit_speed": imp.ball_exit_speed, "model.effective_mass": imp.effective_mass}
        if sol is not None:
            figures.update({"plan.ocp_status": sol.stats.status, "plan.ocp_figure": figure_of(sol, run.kick)})
        out = (tr, figures, None)
    except Exception as exc:  # recorded for every run of this plan (KickverifyError: the user's case)
        out = (None, {}, _error_text(exc))
    _PLANS[run.plan_key] = out
    while len(_PLANS) > PLAN_MEMO:
        _PLANS.popitem(last=False)
    return out


def _error_text(exc) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return text if isinstance(exc, KickverifyError) else f"{type(exc).__name__}: {text}"


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def run_one(run: Run, robot_name: str) -> dict:
    """One run: plan (memo), perturb, replay; never raises (the error is in the row)."""

    t0 = time.perf_counter()
    row = run_inputs(run)
    row.update(status="error", attempts=1)
    try:
        if run.invalid:
            raise SpecError(run.invalid)
        spec = KickSpec(**run.spec)
        robot = _robot(robot_name, run.robot["rotor_inertia_scale"], run.robot["link_mass_scale"])
        tr, figures, err = _plan(run, robot, spec)
        row.update(figures)
        if err is not None:
            raise _Recorded(err)
        ball = _ball(run, spec)
        if ball is not None:
            imp = impact_figures(robot, tr, spec, scenario=dataclasses.replace(Scenario.of(robot, spec), ball=ball))
            row.update({"model.distance": imp.distance, "model.ball_exit_speed": imp.ball_exit_speed})
        dx, dy = timing_displacement(robot, tr, float(run.error["timing"]))
        bx, by = float(run.error["ball_x"]) + dx, float(run.error["ball_y"]) + dy
        row.update({"applied.ball_x": bx, "applied.ball_y": by})
        replay_spec = KickSpec(**dict(run.spec, ball_distance=spec.ball_distance + bx,
                                      ball_lateral=spec.ball_lateral + by))
        r_robot, r_tr, gain = torque_scaled(robot, tr, float(run.error["torque_scale"]))
        res = replay(r_robot, r_tr, run.mode, spec=replay_spec, ball=ball, kp_scale=gain, kd_scale=gain)
        fig, m = replayed_figures(res), res.to_dict()
        row.update({"replay.distance": fig["distance"], "replay.ball_speed": fig["ball-speed"],
                    "replay.foot_speed": fig["foot-speed"], "replay.travel_m": m["kick_distance_m"],
                    "replay.wall_time_s": res.wall_time, "replay.warnings": json.dumps(m["warnings"], sort_keys=True)})
        row.update({f"replay.{k}": m[k] for k in REPLAY_FIELDS})
        row["status"], row["error"] = "ok", None
    except _Recorded as exc:
        row["error"] = str(exc)
    except Exception as exc:  # noqa: BLE001 - a run that raises is recorded and the sweep goes on
        row["error"] = _error_text(exc)
    row["wall_time_s"] = time.perf_counter() - t0
    return _clean_row(row)


class _Recorded(Exception):
    pass


def _clean_row(row: dict) -> dict:
    types = {**input_columns(), **OUTPUTS}
    out = {}
    for name, kind in types.items():
        v = row.get(name)
        if v is None:
            out[name] = None
        elif kind == "float64":
            out[name] = _num(v)
        elif kind == "int64":
            out[name] = int(v)
        elif kind == "bool":
            out[name] = bool(v)
        else:
            out[name] = str(v)
    return out


CRASH_ENV = "KICKVERIFY_SWEEP_CRASH_RUN"
"""Fault injection for the tests of the crash path: the worker process that gets the run with this
id dies (os._exit) instead of running it. An environment variable of the caller, never a sweep file."""


DELAY_ENV = "KICKVERIFY_SWEEP_RUN_DELAY_S"
"""For the tests of interruption: each run first waits this many seconds, so that a signal sent
part-way through a small sweep lands while runs are still going. An environment variable of the
caller, never a sweep file."""


def run_chunk(runs: list[dict], robot_name: str) -> list[dict]:
    """The remote task: runs of one plan, one after the other in this worker process."""
    crash = os.environ.get(CRASH_ENV)
    if crash and any(r["run_id"] == crash for r in runs):
        os._exit(17)
    delay = float(os.environ.get(DELAY_ENV, "0") or 0)
    out = []
    for r in runs:
        if delay > 0:
            time.sleep(delay)
        out.append(run_one(Run(**r), robot_name))
    return out


# ------------------------------------------------------------------------------------ storage
class Store:
    """``DIR/parts/*.parquet`` (one per finished chunk) and ``DIR/results.parquet``."""

    def __init__(self, out: Path):
        self.out = Path(out)
        self.parts = self.out / PARTS
        self.last_consolidation = 0.0

    def read_rows(self) -> list[dict]:
        rows = []
        files = ([self.out / RESULTS] if (self.out / RESULTS).exists() else []) + sorted(self.parts.glob("*.parquet"))
        for f in files:
            try:
                rows += pq.read_table(f).to_pylist()
            except Exception as exc:  # a file cut off by something other than this program
                raise OutputError(f"{f} cannot be read ({type(exc).__name__}); remove it and rerun") from None
        return rows

    def write_part(self, rows: list[dict]) -> None:
        self.parts.mkdir(exist_ok=True)
        key = hashlib.sha256("".join(r["run_id"] for r in rows).encode()).hexdigest()[:16]
        write_atomic(self.parts / f"part-{key}.parquet", _parquet_bytes(rows))

    def consolidate(self, wanted: dict) -> list[dict]:
        """results.parquet := every row of a run in ``wanted`` (run id -> index), once each, in the
        sweep's order."""
        rows, seen = [], set()
        for r in self.read_rows():
            if r["run_id"] in wanted and r["run_id"] not in seen:
                seen.add(r["run_id"])
                rows.append(r)
        rows.sort(key=lambda r: wanted[r["run_id"]])
        for r in rows:
            r["index"] = wanted[r["run_id"]]
        write_atomic(self.out / RESULTS, _parquet_bytes(rows))
        self.last_consolidation = time.monotonic()
        return rows

    def remove_parts(self) -> None:
        """After a consolidation that has all their rows."""
        if self.parts.exists():
            shutil.rmtree(self.parts, ignore_errors=True)


def _parquet_bytes(rows: list[dict]) -> bytes:
    sink = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows, schema=schema()), sink)
    return sink.getvalue()


# ------------------------------------------------------------------------------------ Ray
def start_ray(address: str | None, workers: int | None):
    """``ray.init``: the local instance on loopback only (module docstring), or join ``address``.
    Ray is imported here, not at the top: the environment must be set before its import (its
    constants are read then), and only running a sweep needs it."""

    if address is None:
        # Ray's node address decides where its gRPC servers listen: with this set, Ray takes the
        # loopback address as the node's (ray._private.services.get_node_ip_address) and binds there.
        os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
        os.environ["RAY_USAGE_STATS_ENABLED"] = "0"  # no reporting to anyone
    import ray

    common = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR,
                  ignore_reinit_error=False)
    if ray.is_initialized():
        ray.shutdown()
    if address is None:
        ray.init(num_cpus=int(workers or os.cpu_count() or 1), _node_ip_address="127.0.0.1", **common)
        where = ray.util.get_node_ip_address()
        if where not in LOOPBACK:
            ray.shutdown()
            raise OutputError(f"the local Ray instance took {where} as its address instead of 127.0.0.1; "
                              "not running a sweep that other hosts could reach")
    else:
        try:
            ray.init(address=address, **common)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise SpecError(f"--address {address}: cannot join that Ray cluster ({str(exc).splitlines()[0]})") from None
    return ray


def _chunks(todo: list[Run], workers: int) -> list[list[Run]]:
    size = max(1, min(8, math.ceil(len(todo) / (4 * max(1, workers)))))  # small chunks: little idle tail
    groups: dict = {}
    for r in todo:
        groups.setdefault(r.plan_key, []).append(r)
    return [g[i:i + size] for g in groups.values() for i in range(0, len(g), size)]


def _crashed_rows(chunk: list[Run], exc, crashed: bool) -> list[dict]:
    first = (str(exc).strip().splitlines() or [""])[0][:200]
    why = "the worker process died twice (tried again once)" if crashed else "the worker task failed"
    rows = []
    for r in chunk:
        row = run_inputs(r)
        row.update(status="error", attempts=2 if crashed else 1, error=f"{why}: {type(exc).__name__}: {first}")
        rows.append(_clean_row(row))
    return rows


def execute(sweep: Sweep, todo: list[Run], store: Store, wanted: dict, address=None, workers=None,
            progress=None) -> int:
    """Run ``todo`` on Ray, each finished chunk into the store. Returns the runs done."""
    ray = start_ray(address, workers)
    try:
        n_workers = int(ray.cluster_resources().get("CPU", 1))
        remote = ray.remote(num_cpus=1, max_retries=1, retry_exceptions=False)(run_chunk)
        chunks = _chunks(todo, n_workers)
        refs = {remote.remote([asdict(r) for r in c], sweep.robot): c for c in chunks}
        done = failed = 0
        t0 = time.perf_counter()
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            for ref in ready:
                try:
                    rows = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    crashed = isinstance(exc, (ray.exceptions.WorkerCrashedError, ray.exceptions.LocalRayletDiedError))
                    rows = _crashed_rows(refs[ref], exc, crashed)
                store.write_part(rows)
                done += len(rows)
                failed += sum(r["status"] != "ok" for r in rows)
            if ready and time.monotonic() - store.last_consolidation > CONSOLIDATE_EVERY_S:
                store.consolidate(wanted)
            if progress:
                elapsed = time.perf_counter() - t0
                eta = elapsed / done * (len(todo) - done) if done else float("nan")
                progress(done, len(todo), failed, eta)
        return done
    finally:
        ray.shutdown()


# ------------------------------------------------------------------------------------ the sweep
def run_sweep(sweep: Sweep, out, address: str | None = None, workers: int | None = None, progress=None,
              figures: bool = True) -> dict:
    """Run what is missing of ``sweep`` into ``out`` and write its summary (module docstring).
    ``progress(done, total, failed, eta_s)`` is called as chunks finish."""
    out = check_writable_dir(out)
    if workers is not None and workers < 1:
        raise SpecError(f"--workers {workers}: give at least 1")
    if address is not None and workers is not None:
        raise SpecError("--workers is for the local instance; a cluster has the workers it has (drop --workers)")

    load_robot(sweep.robot)  # a bad robot file is one line now, not an error in every run
    out.mkdir(exist_ok=True)
    runs = sweep.runs()
    wanted = {r.run_id: r.index for r in runs}
    store = Store(out)
    have = {r["run_id"] for r in store.read_rows()}
    todo = [r for r in runs if r.run_id not in have]
    ran = 0
    try:
        if todo:
            ran = execute(sweep, todo, store, wanted, address, workers, progress)
    finally:  # also on Ctrl-C: what finished is in results.parquet (and still in the parts)
        rows = store.consolidate(wanted)
    store.remove_parts()
    summary = summarize(sweep, rows, ran_now=ran)
    if figures:
        summary["figures"] = write_figures(out / FIGURES, sweep, rows)
    write_atomic(out / SUMMARY, json.dumps(summary, indent=2, sort_keys=True))
    return summary


def load_results(out) -> list[dict]:
    """The rows of ``DIR/results.parquet``."""
    return pq.read_table(Path(out) / RESULTS).to_pylist()


def engine_overhead(rows: list[dict]) -> dict:
    """Per-run time outside the replay's own step loop (planning memo hits, perturbation, row)."""
    ok = [r for r in rows if r["status"] == "ok" and r["replay.wall_time_s"]]
    if not ok:
        return {}
    total = np.array([r["wall_time_s"] for r in ok])
    rep = np.array([r["replay.wall_time_s"] for r in ok])
    return dict(run_s=float(np.median(total)), replay_s=float(np.median(rep)),
                outside_replay_fraction=float(np.median((total - rep) / rep)))
