"""The paper's experiment (§III, Table I): in-walk kicks from walking on the spot.

``walk_kick(robot, spec, kick, trials)`` plans one walk on the spot with the kick as one step of
the kicking leg (:mod:`kickverify.gait`), then simulates it ``trials`` times, each a fresh
simulation from standing, with the ball's centre moved by a uniform random placement error of up
to ``placement_error`` (default ±1 cm, in x and in y, seeded: a real robot's ball estimate is not
exact). Per trial: kick distance, ball launch speed and elevation, whether the robot fell (within
``AFTER_KICK_S`` after the kick), the gait frequency of every step (the gait's own clock, and the
kicking foot's measured time in the air), the largest trunk tilt. The summary is Table I's:
mean / SD / min / max distance and the falls.

Kicks: ``analytic`` (the paper's design), ``improved`` (analytic.improved), ``optimal`` (an OCP
optimum, ``objective`` default ``distance``; played, like the analytic kick, as foot offsets over
the gait's kick step) and ``waveform`` (the baseline, a reconstruction: gait.waveform).

Pure: no printing (``progress`` is an optional callable), no files.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from kickverify.errors import SpecError
from kickverify.gait.plan import GaitParams, plan_walk
from kickverify.gait.waveform import LABEL as WAVEFORM_LABEL
from kickverify.gait.waveform import WaveformParams
from kickverify.sim.walking import AFTER_KICK_S, walk
from kickverify.task.ball import BallParams
from kickverify.task.scenario import Scenario

WALK_KICKS = ("analytic", "improved", "optimal", "waveform")
KICK_STEP = 6
"""The kick is the 7th step (3 s of walking on the spot before it)."""
STEPS_AFTER = 8
"""Steps planned after the kick (the robot keeps walking; it is simulated AFTER_KICK_S after it)."""
PLACEMENT_ERROR_M = 0.01
SEED = 0


def kick_trajectory(robot, spec, kick: str, objective: str = "distance", progress=None):
    """The KickTrajectory of an in-walk kick kind (None for the waveform kick)."""
    if kick == "analytic":
        from kickverify.analytic import generate

        return generate(robot, spec).trajectory
    if kick == "improved":
        from kickverify.analytic.improved import generate

        return generate(robot, spec).trajectory
    if kick == "optimal":
        from kickverify.ocp import solve

        return solve(robot, spec, objective, progress=progress).trajectory
    if kick == "waveform":
        return None
    raise SpecError(f"in-walk kick {kick!r}: use one of {', '.join(WALK_KICKS)}")


@dataclass
class Setup:
    """What every trial of one in-walk experiment shares: the plan (planned once; a trial differs
    from another only in the ball's placement error), the ball, its nominal centre and the seeded
    placement errors. :meth:`detached` is the picklable copy a worker process receives (the plan
    without its robot); :func:`run_trial` takes the robot separately."""

    kick: str
    trials: int
    plan: object
    ball: BallParams
    centre: np.ndarray
    errors: np.ndarray
    gait: GaitParams
    waveform: WaveformParams | None
    objective: str
    seed: int
    placement_error: float
    plan_s: float

    def detached(self) -> "Setup":
        return replace(self, plan=replace(self.plan, robot=None))

    def attached(self, robot) -> "Setup":
        return self if self.plan.robot is robot else replace(self, plan=replace(self.plan, robot=robot))

    def ball_pos(self, i: int) -> np.ndarray:
        """The ball's centre in trial ``i``: the nominal centre moved by that trial's error."""
        pos = self.centre.copy()
        pos[:2] += self.errors[i]
        return pos


def prepare(robot, spec, kick: str = "analytic", trials: int = 10, *, seed: int = SEED,
            placement_error: float = PLACEMENT_ERROR_M, gait: GaitParams | None = None,
            waveform: WaveformParams | None = None, objective: str = "distance", progress=None,
            trajectory=None) -> Setup:
    """Check the arguments, plan the walk and draw the placement errors (``walk_kick``'s first part)."""
    if kick not in WALK_KICKS:
        raise SpecError(f"in-walk kick {kick!r}: use one of {', '.join(WALK_KICKS)}")
    if not (isinstance(trials, int) and 1 <= trials <= 1000):
        raise SpecError(f"trials = {trials!r}: give a whole number from 1 to 1000")
    if not (math.isfinite(placement_error) and 0.0 <= placement_error <= 0.1):
        raise SpecError(f"placement error {placement_error!r} m is outside [0, 0.1]")
    gait = (gait or GaitParams()).check()
    t0 = time.perf_counter()
    if trajectory is None:
        trajectory = kick_trajectory(robot, spec, kick, objective, progress)
    wf = (waveform or WaveformParams()) if kick == "waveform" else None
    plan = plan_walk(robot, gait, n_steps=KICK_STEP + 1 + STEPS_AFTER, kick=trajectory, kick_step=KICK_STEP,
                     waveform=wf)
    t_plan = time.perf_counter() - t0
    scenario = Scenario.of(robot, spec)
    ball = BallParams(radius=spec.ball_radius, mass=spec.ball_mass, restitution=spec.restitution)
    # the ball relative to the kicking foot's foothold at the kick step (on the spot: its stance place)
    foothold = plan.steps[KICK_STEP].start
    stance_sole = plan.feet[0, 0, :2]
    centre = np.array(scenario.ball_centre, float)
    centre[:2] += foothold - stance_sole
    rng = np.random.default_rng(seed)
    errors = rng.uniform(-placement_error, placement_error, size=(trials, 2))
    return Setup(kick=kick, trials=trials, plan=plan, ball=ball, centre=centre, errors=errors, gait=gait,
                 waveform=wf, objective=objective, seed=seed, placement_error=placement_error, plan_s=t_plan)


def run_trial(robot, setup: Setup, i: int, record_frames: bool = False):
    """Trial ``i`` of the experiment: a fresh simulation of the plan (a WalkResult). Depends only
    on the robot, the setup and ``i``: trials may run in any order, in any process."""
    setup = setup.attached(robot)
    return walk(robot, setup.plan, ball=setup.ball, ball_pos=setup.ball_pos(i), record_frames=record_frames)


def summarize(robot, setup: Setup, results: list, keep_results: bool = False) -> dict:
    """The ``--json`` object from the trials' WalkResults (in trial order)."""
    plan, ball, gait, wf, kick = setup.plan, setup.ball, setup.gait, setup.waveform, setup.kick
    if len(results) != setup.trials:
        raise ValueError(f"{len(results)} results for {setup.trials} trials")
    rows = []
    for i, res in enumerate(results):
        rows.append(dict(
            kick_distance_m=_num(res.kick_distance_m),
            ball_launch_speed=_num(res.ball_launch_speed),
            ball_launch_elevation_deg=_num(res.ball_launch_elevation_deg),
            ball_launch_direction_deg=_num(res.ball_launch_direction_deg),
            impact_foot_speed=_num(res.impact_foot_speed),
            fell=bool(res.fell),
            step_frequencies_hz=[round(f, 6) for f in plan.step_frequencies()],
            kick_step_frequency_measured_hz=_num(res.kick_step_frequency_measured),
            step_frequencies_measured_hz=[_num(f) for f in res.measured_step_frequencies],
            max_trunk_tilt_deg=_num(res.max_trunk_tilt_deg),
            ball_placement_error_m=[float(e) for e in setup.errors[i]],
            ball_contacts=int(res.ball_contacts),
            real_time_factor=_num(res.real_time_factor),
        ))
    d = np.array([r["kick_distance_m"] if r["kick_distance_m"] is not None else np.nan for r in rows])
    ok = d[np.isfinite(d)]
    kick_step = plan.steps[KICK_STEP]
    out = dict(
        kick=kick,
        label=WAVEFORM_LABEL if kick == "waveform" else kick,
        robot=robot.name,
        summary=dict(
            mean_m=_num(ok.mean()) if ok.size else None,
            sd_m=_num(ok.std(ddof=1)) if ok.size > 1 else None,
            min_m=_num(ok.min()) if ok.size else None,
            max_m=_num(ok.max()) if ok.size else None,
            falls=int(sum(r["fell"] for r in rows)),
            trials=setup.trials,
            launch_speed_mean=_num(np.nanmean([_nan(r["ball_launch_speed"]) for r in rows])),
            kick_step_frequency_hz=kick_step.frequency,
            kick_duration_s=kick_step.t_end - kick_step.t_start,
            nominal_frequency_hz=gait.frequency,
        ),
        setup=dict(
            gait=dict(gait.__dict__),
            waveform=wf.as_dict() if wf is not None else None,
            objective=setup.objective if kick == "optimal" else None,
            kick_step=KICK_STEP, kick_window_s=list(plan.kick_window()),
            placement_error_m=setup.placement_error, seed=setup.seed,
            turf_deceleration_m_s2=float(ball.decel_roll),
            after_kick_s=AFTER_KICK_S,
            plan_s=setup.plan_s,
        ),
        trials=rows,
    )
    if keep_results:
        out["_plan"] = plan
        out["_results"] = list(results)
    return out


def walk_kick(robot, spec, kick: str = "analytic", trials: int = 10, *, seed: int = SEED,
              placement_error: float = PLACEMENT_ERROR_M, gait: GaitParams | None = None,
              waveform: WaveformParams | None = None, objective: str = "distance", progress=None,
              trajectory=None, keep_results: bool = False) -> dict:
    """Run the experiment (module docstring); returns the ``--json`` object. The parts
    (:func:`prepare`, :func:`run_trial`, :func:`summarize`) let a caller run the trials elsewhere
    (reports.inwalk runs them in worker processes); the result is the same."""
    say = progress or (lambda message: None)
    setup = prepare(robot, spec, kick, trials, seed=seed, placement_error=placement_error, gait=gait,
                    waveform=waveform, objective=objective, progress=progress, trajectory=trajectory)
    results = []
    for i in range(trials):
        say(f"in-walk {kick} kick: trial {i + 1}/{trials}")
        results.append(run_trial(robot, setup, i, record_frames=keep_results and i == 0))
    return summarize(robot, setup, results, keep_results)


def _nan(x):
    return math.nan if x is None else x


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def ratio(analytic: dict, baseline: dict) -> float | None:
    """Mean distance of one in-walk kick over another's (the paper: 1.43, maximum-impulse over waveform)."""
    a, b = analytic["summary"]["mean_m"], baseline["summary"]["mean_m"]
    return a / b if a is not None and b else None
