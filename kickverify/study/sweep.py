"""``kickverify sweep``: the chain mapped over a sweep file's runs on Ray.

A run is one replay of one kick (:mod:`kickverify.study.sweepfile`): its kick is planned for the
run's spec and robot parameters, then replayed with the run's execution errors. Runs that share a
plan (same robot parameters, spec and kick) share it: the plan is made once, by a task of its own,
and handed (through Ray's object store) to the chunks of its runs, which are made and handed to
Ray as the workers take them (two per worker at a time, only for plans already made); a chunk's
size falls toward the end of the sweep so that the workers finish together. A worker with no plan
to make at the start loads the robot meanwhile (a warm-up task).
Each worker process keeps the robots it loaded (a memo per process: Ray workers are processes of
their own, and a robot depends on nothing but its parameters).

Engine: each worker is single-threaded (OMP/OpenBLAS/MKL at one thread: one run per CPU) and
imports neither pyarrow (the driver's) nor MuJoCo's GL backends (``MUJOCO_GL=disable``), and the
local instance runs without Ray's metrics export and task-event reporting (nothing here reads
them), its log monitor scanning for new log files every few seconds instead of ten times a second;
the driver keeps the rows it has in memory, writes every finished chunk as a part and rewrites
``results.parquet`` from memory (bench/README.md, "Sweep throughput on Ray").

Output in ``DIR``:
``parts/*.parquet``
    every finished chunk (chunks that come in together share a part), written atomically the
    moment it arrives: what survives an interruption.
``results.parquet``
    one row per run (every input and output; ``status`` ok or error, with the error), rewritten
    atomically from the parts every few seconds and at the end, when the parts are removed.
``summary.json``, ``figures/*.png``
    distance distributions per kick, sensitivity of the distance to each swept input, the
    analytic/optimal ratio over the swept range.

Resume: rerunning the same command reads what is in ``DIR`` and runs only the runs whose id is not
there (ids: sweepfile). A run that raises is recorded with its error; a chunk (or a plan) whose
worker process dies is retried once by Ray, and then its runs are recorded as crashed.

Security: Ray's endpoints have no access control worth the name (CVE-2023-48022). The local
instance (no ``address``) is made to listen on 127.0.0.1 only, with no dashboard, job server or
usage reporting, and the sweep checks that before it submits anything; ``address`` joins a
cluster the user runs (README, Sweeps: on a private network or through an SSH tunnel).
"""

from __future__ import annotations

import collections
import contextlib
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

from kickverify.errors import KickverifyError, OutputError, SpecError
from kickverify.evaluate.audit import audit
from kickverify.evaluate.bound import replayed_figures
from kickverify.evaluate.impact import impact_figures, launch_distance_along
from kickverify.io import check_writable_dir, leftover_temporaries, write_atomic
from kickverify.ocp import figure_of
from kickverify.robot import load_robot
from kickverify.sim.replay import replay
from kickverify.spec import KickSpec
from kickverify.study.compare import KICK_KINDS, STANDING, Chain, _quiet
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
    "plan.wall_time_s": "float64",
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
    import pyarrow as pa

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
_PLANS: collections.OrderedDict = collections.OrderedDict()  # plans made in this process (run_one without a plan)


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
    """(trajectory, figures, error) of the run's kick (error: why it is impossible, else None)."""
    if run.plan_key in _PLANS:
        _PLANS.move_to_end(run.plan_key)
        return _PLANS[run.plan_key]

    t0 = time.perf_counter()
    try:
        chain = Chain(robot=robot, spec=spec, kicks=(run.kick,), ball=_ball(run, spec))
        tr = KICK_KINDS[run.kick].make(chain, _quiet)
        figures = plan_figures(robot, spec, run.kick, tr, chain.solutions.get(run.kick))
        figures["plan.wall_time_s"] = time.perf_counter() - t0  # the plan's, once per plan key
        out = (tr, figures, None)
    except Exception as exc:  # recorded for every run of this plan (KickverifyError: the user's case)
        out = (None, {}, _error_text(exc))
    _PLANS[run.plan_key] = out
    while len(_PLANS) > PLAN_MEMO:
        _PLANS.popitem(last=False)
    return out


def plan_figures(robot, spec, kick: str, tr, sol=None) -> dict:
    """The plan's columns of a row (``plan.*``, ``model.*``) for the trajectory ``tr`` of ``kick``
    (``sol``: its OCP solution, if it is an optimum). A kicking-leg plan has the leg's impact model
    (trunk fixed: evaluate.impact); a whole-body plan (the standing optimum, ``tr.contact_wrench``
    set) the impact model of its own OCP on the standing robot, as in the report (compare.summary_rows)."""
    au = audit(robot, tr)
    if tr.contact_wrench is None:
        imp = impact_figures(robot, tr, spec)
        model = dict(distance=imp.distance, ball_exit_speed=imp.ball_exit_speed, effective_mass=imp.effective_mass)
        launch = None
    else:
        model = dict(distance=sol.distance, ball_exit_speed=sol.ball_exit_speed, effective_mass=sol.effective_mass)
        launch = [float(x) for x in np.ravel(sol.launch_velocity)]
    figures = {"plan.feasible": bool(au.feasible), "plan.max_torque_over_envelope": au.max_usage,
               "plan.impact_foot_speed": tr.impact_foot_speed, "plan.t_impact": tr.impact_time,
               "plan.t_kick": float(tr.t[-1]), "model.distance": model["distance"],
               "model.ball_exit_speed": model["ball_exit_speed"], "model.effective_mass": model["effective_mass"],
               LAUNCH: launch}
    if sol is not None:
        figures.update({"plan.ocp_status": sol.stats.status,
                        "plan.ocp_figure": figure_of(sol, OCP_OBJECTIVE.get(kick, kick))})
    return figures


LAUNCH = "_launch_velocity"
"""Key of a whole-body plan's launch velocity (m/s, its OCP's impact model) among a plan's figures:
the runs on another turf roll it out again. Not a column (rows keep the schema's columns only)."""

OCP_OBJECTIVE = {STANDING: "foot-speed"}
"""The objective of a kick's OCP where its name is not one (the standing optimum's: compare)."""

_STANDING_LEGS: dict = {}  # id(robot) -> (robot, the LegModel of both legs rooted at the support sole)


def _whole_body_displacement(robot, trajectory, dt: float) -> np.ndarray:
    """perturb.timing_displacement for a whole-body standing plan: the kicking foot's contact point
    in the standing model (ocp.standing: the robot rooted at its support sole, placed in the
    stance's fixed-trunk frame, the frame of the ball's position)."""
    if dt == 0.0:
        return np.zeros(2)
    import pinocchio as pin

    from kickverify.evaluate.impact import state_at
    from kickverify.ocp.standing import standing_model

    if id(robot) not in _STANDING_LEGS:
        _STANDING_LEGS[id(robot)] = (robot, standing_model(robot)[0])
    leg = _STANDING_LEGS[id(robot)][1]
    data = leg.pin_model.createData()
    cols = [leg.index(j) for j in trajectory.joint_names]
    points = []
    for t in (trajectory.impact_time, trajectory.impact_time + dt):
        qj, _ = state_at(trajectory, float(np.clip(t, trajectory.t[0], trajectory.t[-1])))
        q = np.array(leg.q_stance, float)
        q[cols] = qj
        pin.framesForwardKinematics(leg.pin_model, data, leg.tree_q(q))
        points.append(np.array(data.oMf[leg.contact_id].translation))
    return (points[1] - points[0])[:2]


def _error_text(exc) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return text if isinstance(exc, KickverifyError) else f"{type(exc).__name__}: {text}"


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def make_plan(run: dict, robot_name: str) -> tuple:
    """The remote plan task: ``(trajectory, figures, error)`` of the kick of ``run`` (a Run as a
    dict), for every run of its plan key; never raises (a plan that cannot be made has its error)."""
    run = Run(**run)
    try:
        spec = KickSpec(**run.spec)
        robot = _robot(robot_name, run.robot["rotor_inertia_scale"], run.robot["link_mass_scale"])
    except Exception as exc:  # noqa: BLE001 - recorded in every run of this plan
        return (None, {}, _error_text(exc))
    return _plan(run, robot, spec)


def run_one(run: Run, robot_name: str, plan: tuple | None = None) -> dict:
    """One run: plan (``plan``, from :func:`make_plan`, or made here with a memo), perturb, replay;
    never raises (the error is in the row)."""

    t0 = time.perf_counter()
    row = run_inputs(run)
    row.update(status="error", attempts=1)
    try:
        if run.invalid:
            raise SpecError(run.invalid)
        spec = KickSpec(**run.spec)
        robot = _robot(robot_name, run.robot["rotor_inertia_scale"], run.robot["link_mass_scale"])
        tr, figures, err = plan if plan is not None else _plan(run, robot, spec)
        row.update(figures)
        if err is not None:
            raise _Recorded(err)
        ball = _ball(run, spec)
        if ball is not None:
            scenario = dataclasses.replace(Scenario.of(robot, spec), ball=ball)
            if figures.get(LAUNCH) is None:
                imp = impact_figures(robot, tr, spec, scenario=scenario)
                row.update({"model.distance": imp.distance, "model.ball_exit_speed": imp.ball_exit_speed})
            else:  # a whole-body plan: its own launch, rolled out on this turf
                row["model.distance"] = launch_distance_along(np.array(figures[LAUNCH]), scenario)
        if tr.contact_wrench is None:
            dx, dy = timing_displacement(robot, tr, float(run.error["timing"]))
        else:
            dx, dy = _whole_body_displacement(robot, tr, float(run.error["timing"]))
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


def warm(robot_name: str) -> None:
    """The remote warm-up task, for a worker that has no plan to make at the start: this module's
    imports (Ray imports it to run this) and the nominal robot (kept: :func:`_robot`), made while
    another worker plans, instead of before this worker's first chunk. Never raises (a robot that
    cannot be loaded is the runs' error)."""
    with contextlib.suppress(Exception):
        _robot(robot_name, 1.0, 1.0)


def run_chunk(runs: list[dict], robot_name: str, plan: tuple | None = None) -> list[dict]:
    """The remote task: runs of one plan (``plan``: what :func:`make_plan` made for it), one after
    the other in this worker process."""
    crash = os.environ.get(CRASH_ENV)
    if crash and any(r["run_id"] == crash for r in runs):
        os._exit(17)
    delay = float(os.environ.get(DELAY_ENV, "0") or 0)
    out = []
    for r in runs:
        if delay > 0:
            time.sleep(delay)
        out.append(run_one(Run(**r), robot_name, plan))
    return out


# ------------------------------------------------------------------------------------ storage
class Store:
    """``DIR/parts/*.parquet`` (one per finished chunk) and ``DIR/results.parquet``.

    The rows on disk are read once (:meth:`read_rows`); the store then keeps them, and every row it
    writes, in memory, so that a consolidation writes ``results.parquet`` without reading the parts
    again. Consolidations are spaced by at least CONSOLIDATE_EVERY_S and by 20 times the last
    one's own time (the driver spends at most about 5 % of its time on them however large the sweep)."""

    def __init__(self, out: Path):
        self.out = Path(out)
        self.parts = self.out / PARTS
        self.last_consolidation = 0.0
        self.consolidation_s = 0.0
        self._rows: list[dict] | None = None  # every row on disk, in the order read and written

    def read_rows(self) -> list[dict]:
        import pyarrow.parquet as pq

        if self._rows is None:
            rows = []
            files = ([self.out / RESULTS] if (self.out / RESULTS).exists() else []) + sorted(self.parts.glob("*.parquet"))
            for f in files:
                try:
                    rows += pq.read_table(f, use_threads=False).to_pylist()
                except Exception as exc:  # a file cut off by something other than this program
                    raise OutputError(f"{f} cannot be read ({type(exc).__name__}); remove it and rerun") from None
            self._rows = rows
        return list(self._rows)

    def write_part(self, rows: list[dict]) -> None:
        self.read_rows()  # what is on disk first, so that memory holds the disk's rows in order
        self.parts.mkdir(exist_ok=True)
        key = hashlib.sha256("".join(r["run_id"] for r in rows).encode()).hexdigest()[:16]
        write_atomic(self.parts / f"part-{key}.parquet", _parquet_bytes(rows))
        self._rows += rows

    def due(self) -> bool:
        """Time for a consolidation (class docstring)."""
        wait = max(CONSOLIDATE_EVERY_S, 20.0 * self.consolidation_s)
        return time.monotonic() - self.last_consolidation > wait

    def consolidate(self, wanted: dict) -> list[dict]:
        """results.parquet := every row of a run in ``wanted`` (run id -> index), once each, in the
        sweep's order."""
        t0 = time.monotonic()
        rows, seen = [], set()
        for r in self.read_rows():
            if r["run_id"] in wanted and r["run_id"] not in seen:
                seen.add(r["run_id"])
                rows.append(dict(r, index=wanted[r["run_id"]]))
        rows.sort(key=lambda r: r["index"])
        write_atomic(self.out / RESULTS, _parquet_bytes(rows))
        self.last_consolidation = time.monotonic()
        self.consolidation_s = self.last_consolidation - t0
        return rows

    def remove_parts(self) -> None:
        """After a consolidation that has all their rows; also the temporary file of a
        ``results.parquet`` write that a killed driver left half-written (``io.write_atomic``'s
        ``.results.parquet.*``: never renamed, so never read)."""
        if self.parts.exists():
            shutil.rmtree(self.parts, ignore_errors=True)
        for tmp in leftover_temporaries(self.out / RESULTS):
            tmp.unlink(missing_ok=True)


def _parquet_bytes(rows: list[dict]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows, schema=schema()), sink)
    return sink.getvalue()


# ------------------------------------------------------------------------------------ Ray
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MUJOCO_GL": "disable",
              "KICKVERIFY_SOLVE_WORKERS": "0"}
"""Every worker single-threaded: a worker is one CPU's share (num_cpus=1), and a BLAS thread pool
in each would oversubscribe the cores, as would an OCP's starts forked side by side
(``KICKVERIFY_SOLVE_WORKERS``, :mod:`kickverify.ocp.forked`). Workers render nothing (the figures are the driver's): with
MuJoCo's GL backends off, ``import mujoco`` does not load GLFW (60 of the worker's 250 ms of imports)."""

QUIET_RAY_ENV = {
    "RAY_enable_metrics_collection": "0",       # no metrics export from workers, raylet and GCS
    "RAY_task_events_report_interval_ms": "0",  # no task events to the GCS (state API, dashboard)
    "RAY_LOG_MONITOR_MANY_FILES_THRESHOLD": "0",  # the log monitor looks for new log files every
    "LOG_NAME_UPDATE_INTERVAL_S": "5",          # 5 s instead of every 0.1 s (no logs go to the driver)
}
"""The local instance's processes without the background work a sweep never reads (they inherit the
driver's environment while ``ray.init`` starts them; Ray reads ``RAY_<config>`` from it)."""


@contextlib.contextmanager
def _env(values: dict):
    """``os.environ`` updated with ``values`` until the block ends (then as it was)."""
    before = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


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
        with _env({**WORKER_ENV, **QUIET_RAY_ENV}):  # inherited by the raylet, so by every worker
            ray.init(num_cpus=int(workers or os.cpu_count() or 1), _node_ip_address="127.0.0.1", **common)
        where = ray.util.get_node_ip_address()
        if where not in LOOPBACK:
            ray.shutdown()
            raise OutputError(f"the local Ray instance took {where} as its address instead of 127.0.0.1; "
                              "not running a sweep that other hosts could reach")
    else:
        try:  # the cluster's workers get the single-thread environment through the job's runtime env
            ray.init(address=address, runtime_env={"env_vars": dict(WORKER_ENV)}, **common)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise SpecError(f"--address {address}: cannot join that Ray cluster ({str(exc).splitlines()[0]})") from None
    return ray


CHUNK = 8
"""Runs in a chunk at the most (one task: one plan's runs, one after the other)."""
GUIDED = 3
"""A chunk is at most 1/GUIDED of a worker's share of the runs not yet handed out."""
AHEAD = 2
"""Chunks handed to Ray per worker at a time: one running, the next queued (no worker waits for
the driver between two chunks)."""


def chunk_size(left: int, workers: int) -> int:
    """Runs in the next chunk when ``left`` runs are not handed out yet (guided self-scheduling:
    CHUNK runs, fewer toward the end, so that the last chunks are short and the workers finish
    together)."""
    return max(1, min(CHUNK, math.ceil(left / (GUIDED * max(1, workers)))))


def _groups(todo: list[Run]) -> list[list[Run]]:
    """The runs of each plan, plans in the sweep's order of their first run."""
    groups: dict = {}
    for r in todo:
        groups.setdefault(r.plan_key, []).append(r)
    return list(groups.values())


class _Feeder:
    """What to hand to Ray next, in the sweep's order: plan tasks a few ahead (``workers`` more
    plans than the ones whose runs are being handed out: a worker that has no chunk makes the next
    plan meanwhile), and chunks of runs whose plan is made, keeping AHEAD chunks per worker with Ray.

    Chunks are made when they are handed out, each sized by what is left then (:func:`chunk_size`),
    and only for plans that are made (``made``), in the sweep's order. Ray queues tasks with
    different arguments (another plan) apart and serves those queues in no set order, and a chunk
    handed out before its plan is made holds a place that a chunk of a plan made meanwhile could
    have: so chunks made all at the start do not run in the order they were sized in (a chunk of 8
    could be the last to run: 0.4 s of idle tail with 2 workers, bench/README.md), and a worker
    that has made a plan waits for another's."""

    def __init__(self, todo: list[Run], workers: int):
        self.groups = _groups(todo)
        self.workers = max(1, int(workers))
        self.left = len(todo)
        self.pos = [0] * len(self.groups)  # each plan's next run
        self.planned = 0                   # plans handed out so far (groups[:planned])
        self.open: list[int] = []          # planned groups with runs left to hand out, in order

    def plans(self) -> list[list[Run]]:
        """The groups whose plan task is due now."""
        out = []
        while self.planned < len(self.groups) and len(self.open) <= self.workers:
            out.append(self.groups[self.planned])
            self.open.append(self.planned)
            self.planned += 1
        return out

    def chunk(self, in_flight: int, made) -> list[Run] | None:
        """The next chunk (runs of the first open plan whose key is in ``made``), or None when AHEAD
        chunks per worker are out already or no made plan has runs left."""
        if in_flight >= AHEAD * self.workers:
            return None
        i = next((i for i in self.open if self.groups[i][0].plan_key in made), None)
        if i is None:
            return None
        g = self.groups[i]
        size = min(len(g) - self.pos[i], chunk_size(self.left, self.workers))
        out = g[self.pos[i]:self.pos[i] + size]
        self.pos[i] += size
        self.left -= size
        if self.pos[i] == len(g):
            self.open.remove(i)
        return out

    def closed(self, plan_key: str) -> bool:
        """Every run of this plan handed out."""
        return all(self.groups[i][0].plan_key != plan_key for i in self.open)


def _chunks(todo: list[Run], workers: int) -> list[list[Run]]:
    """Every chunk :class:`_Feeder` hands out, in order, when every plan is made as soon as it is
    due and every chunk is taken as soon as it is handed out."""
    feeder, out = _Feeder(todo, workers), []
    made = set()
    while feeder.plans() or feeder.open:
        made.update(feeder.groups[i][0].plan_key for i in feeder.open)
        while (c := feeder.chunk(0, made)) is not None:
            out.append(c)
    return out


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
    """Run ``todo`` on Ray, each finished chunk into the store. Returns the runs done.

    Each plan is one task (:func:`make_plan`) and its result an argument of the chunks of its runs
    (Ray runs a chunk once its plan is in the object store). :class:`_Feeder` says what to submit
    when: plans a few ahead, and chunks as the workers take them, so that plans and replays of
    earlier plans run side by side, rows come in from the start and the last chunks are the short ones."""
    ray = start_ray(address, workers)
    try:
        n_workers = int(ray.cluster_resources().get("CPU", 1))
        options = dict(num_cpus=1, max_retries=1, retry_exceptions=False, enable_task_events=False)
        plan_task = ray.remote(**options)(make_plan)
        chunk_task = ray.remote(**options)(run_chunk)
        feeder = _Feeder(todo, n_workers)
        plans, refs = {}, {}  # plan key -> plan (the driver holds it while it hands out its runs); chunk -> runs
        making, made = {}, set()  # plan tasks not finished (ref -> key); keys of the finished

        def submit_plans() -> int:
            n = 0
            for g in feeder.plans():
                ref = plan_task.remote(asdict(g[0]), sweep.robot)
                plans[g[0].plan_key], making[ref] = ref, g[0].plan_key
                n += 1
            return n

        # every worker busy from the start: a plan each, else a warm-up (imports, robot)
        warm_task = ray.remote(**options)(warm)
        warm_ups = [warm_task.remote(sweep.robot) for _ in range(min(n_workers, len(todo)) - submit_plans())]

        def feed():
            while (c := feeder.chunk(len(refs), made)) is not None:
                key = c[0].plan_key
                refs[chunk_task.remote([asdict(r) for r in c], sweep.robot, plans[key])] = c
                if feeder.closed(key):  # its plan's last chunk: the next plan is due
                    del plans[key]
                    submit_plans()

        done = failed = 0
        t0 = time.perf_counter()
        while refs or making:
            ready, _ = ray.wait(list(refs) + list(making), num_returns=1, timeout=1.0)
            if ready and len(refs) + len(making) > 1:  # others that finished meanwhile go into the same part
                rest = [r for r in list(refs) + list(making) if r not in ready]
                more, _ = ray.wait(rest, num_returns=len(rest), timeout=0)
                ready += more
            for ref in [r for r in ready if r in making]:  # a plan made (or failed: its chunks say so)
                made.add(making.pop(ref))
            finished = {r: refs.pop(r) for r in ready if r in refs}
            feed()  # the workers' next chunks before the driver reads or writes anything
            rows = []
            for ref, chunk in finished.items():
                try:
                    rows += ray.get(ref)
                except ray.exceptions.RayError as exc:
                    crashed = isinstance(exc, (ray.exceptions.WorkerCrashedError, ray.exceptions.LocalRayletDiedError))
                    rows += _crashed_rows(chunk, exc, crashed)
            if rows:
                store.write_part(rows)
                done += len(rows)
                failed += sum(r["status"] != "ok" for r in rows)
            if finished and store.due():
                store.consolidate(wanted)
            if progress:
                elapsed = time.perf_counter() - t0
                eta = elapsed / done * (len(todo) - done) if done else float("nan")
                progress(done, len(todo), failed, eta)
        del warm_ups  # done long ago (they hold nothing)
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

    robot = load_robot(sweep.robot)  # a bad robot file is one line now, not an error in every run
    if "standing" in sweep.modes and not robot.floating:
        raise SpecError(f"{sweep.path}: [sweep] modes has 'standing' but robot {robot.name} has a fixed base "
                        "(no standing replay); remove 'standing' from modes")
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
    import pyarrow.parquet as pq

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
