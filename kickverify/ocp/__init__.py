"""Optimal control of the kick: the Pinocchio->CasADi bridge (:mod:`kickverify.ocp.bridge`),
the transcription, the kick problems and the solve.

Kept free of imports so that ``import kickverify.ocp.<module>`` loads only what it needs.
"""

STARTS = ("analytic", "rest", "foot-speed")
"""Initial guesses the optimum is sought from: the analytic kick of the spec, the robot at rest in
the stance, and (objectives other than foot-speed) the foot-speed optimum."""

MODES = ("fixed-trunk", "standing")
"""The OCP's models: the kicking leg with the trunk fixed, or the whole robot standing on one foot."""

AGREE = 0.005
"""Starts whose optimum is within this fraction of the best count as having agreed."""


def figure_of(solution, objective) -> float:
    """The figure an objective maximises (min-time: minus the time to impact)."""
    return {"foot-speed": solution.impact_foot_speed, "ball-speed": solution.ball_exit_speed,
            "distance": solution.distance, "min-time": -solution.t_impact}[objective]


def solve(robot, spec=None, objective="foot-speed", knots=100, warm_start=True, progress=None, warm=None,
          starts=STARTS, known=None, solver="ipopt", compiled=None, mode="fixed-trunk", envelope_margin=None,
          ball=None, reuse=False, plane="auto", max_cpu_s=None, workers=None):
    """Solve the kick OCP (see :mod:`kickverify.ocp.problem`) from several starts and keep the best.

    ``starts``: names from :data:`STARTS`, tried in that order; each is solved to convergence
    (``problem.solve_refined``: knots doubled while the forward-simulation defect exceeds 1 % or
    the 1 kHz motion leaves a limit). A start that cannot be made (no analytic kick for this spec)
    or does not converge is recorded and skipped. ``warm`` (a KickTrajectory) replaces the starts
    by that one guess (a caller that has the foot-speed optimum already passes it for another
    objective); ``warm_start=False`` is the rest start alone. ``known``: start name -> a
    KickTrajectory the caller already has for it (the report's foot-speed optimum), used instead of
    making that start again. ``solver``: ``"ipopt"`` (default) or ``"fatrop"`` (the stage form,
    :mod:`kickverify.ocp.fatrop`: the same optimum); ``compiled``: the NLP's functions from the
    compile cache (:mod:`kickverify.ocp.cache`; None: ``$KICKVERIFY_COMPILE``).

    ``mode``: ``"fixed-trunk"`` (the kicking leg, trunk fixed: :mod:`kickverify.ocp.problem`) or
    ``"standing"`` (the whole robot on its support foot: :mod:`kickverify.ocp.standing`; IPOPT,
    refined up to its own MAX_KNOTS). ``envelope_margin``: the fraction of each actuator's
    torque–speed envelope the plan may use (None: all of it, the upper bound; less leaves head-room
    for the feedback of a controller that tracks it). ``ball``: a BallParams other than the spec's
    (another turf: the distance objective's roll-out), None for the spec's. ``reuse``: return the
    optimum a call with the same inputs stored (:mod:`kickverify.ocp.optima`: keyed by the problem,
    the options and the code; ``stats.cache_hit`` says so), and store this one. ``plane``: the
    joints the fixed-trunk kick may move, ``"auto"`` (the sagittal ones unless the ball lies
    beyond the striking edge or the spec aims the kick away from straight ahead), ``"sagittal"`` or
    ``"3d"`` (every leg joint, the ball sent along the kick direction, the feet kept apart); for
    a directed kick the analytic start is the improved design aimed (:mod:`kickverify.analytic.improved`),
    or where that cannot be built the straight paper kick with its hip yaw turned (a guess).
    ``max_cpu_s``: IPOPT's CPU-time limit per problem (None: 120 s per 100 intervals, so a refinement
    to 200 gets 240 s). In standing mode a None ``envelope_margin`` or ``max_cpu_s`` takes the robot
    file's ``[standing]`` default (``robot.standing``) when it sets one.

    ``workers``: child processes the starts run in beside this one (:mod:`kickverify.ocp.forked`:
    forked once the NLP is built, each inheriting it; a costly start, the improved design aimed or
    the foot-speed optimum, made in a child while the NLP is built); 0: one after another here;
    None: ``$KICKVERIFY_SOLVE_WORKERS`` or one per CPU but one. Every start's optimum is the same
    either way.

    Returns the best :class:`~kickverify.ocp.problem.OcpSolution`; its ``starts`` lists every
    start as dict(start, status, figure, iterations, solve_time_s, agreed). Raises
    InfeasibleKickError when no start converges (each start's IPOPT status is in the message).
    """
    import time

    from kickverify.errors import InfeasibleKickError, SpecError
    from kickverify.ocp.problem import solve_refined
    from kickverify.spec import KickSpec

    spec = spec or KickSpec()
    if mode not in MODES:
        raise SpecError(f"OCP mode {mode!r}: use one of {', '.join(MODES)}")
    refine = {}
    if mode == "standing":
        from kickverify.ocp import standing

        if solver != "ipopt":
            raise SpecError("the standing OCP is solved with IPOPT only: use --solver ipopt")
        refine = dict(problem_class=standing.StandingKickOCP, max_knots=standing.MAX_KNOTS)
        envelope_margin, max_cpu_s = standing.robot_defaults(robot, envelope_margin, max_cpu_s)
    from kickverify.ocp.problem import PLANES

    if plane not in PLANES:
        raise SpecError(f"plane {plane!r}: use one of {', '.join(PLANES)}")
    if plane != "auto":
        refine["sagittal"] = plane == "sagittal"
    if max_cpu_s is not None:
        if not (isinstance(max_cpu_s, (int, float)) and 0 < max_cpu_s <= 86400):
            raise SpecError(f"max_cpu_s = {max_cpu_s!r}: give IPOPT's CPU-time limit per problem in seconds, 0 to 86400")
        if solver != "ipopt":
            raise SpecError("the CPU-time limit (--max-cpu) is IPOPT's: use --solver ipopt")
        refine["ipopt_options"] = {"ipopt.max_cpu_time": float(max_cpu_s)}
    if envelope_margin is not None:
        refine["envelope_margin"] = envelope_margin
    if ball is not None:
        refine["ball"] = ball
    unknown = [s for s in starts if s not in STARTS]
    if unknown or not starts:
        raise SpecError(f"start {unknown[0] if unknown else '(none)'!r}: give starts from {', '.join(STARTS)}")
    if warm is not None:
        plan = [("given", lambda: warm)]
    elif not warm_start:
        plan = [("rest", lambda: None)]
    else:
        plan = []
        known = known or {}
        for name in starts:
            if name in known:
                plan.append((name, lambda t=known[name]: t))
            elif name == "analytic":
                def make(robot=robot, spec=spec):
                    from dataclasses import replace

                    from kickverify.analytic import generate

                    if float(getattr(spec, "kick_direction_deg", 0.0) or 0.0):
                        # a directed kick starts from the improved design aimed (a kick in that
                        # direction: +45 deg converges in 365 IPOPT iterations from it, against
                        # 1605 and past the CPU cap from the straight kick), else from the
                        # straight paper kick, whose hip yaw the problem turns
                        from kickverify.analytic.improved import generate as generate_improved

                        try:  # the line law: fast, and the start the goldens were solved from
                            return generate_improved(robot, spec, swing_law="line").trajectory
                        except SpecError:
                            if getattr(spec, "lateral", False):
                                raise  # the straight kick strikes with the toe: no guess for the side edge
                    return generate(robot, replace(spec, kick_direction_deg=0.0)).trajectory
                plan.append(("analytic", make))
            elif name == "rest":
                plan.append(("rest", lambda: None))
            elif objective != "foot-speed":
                def make_foot():
                    best_foot = solve(robot, spec, "foot-speed", knots=knots, progress=progress,
                                      starts=tuple(s for s in starts if s != "foot-speed") or ("rest",),
                                      solver=solver, compiled=compiled, mode=mode, envelope_margin=envelope_margin,
                                      ball=ball, plane=plane, max_cpu_s=max_cpu_s)
                    return best_foot.trajectory
                plan.append(("foot-speed", make_foot))
    records, solutions = [], []
    problems = {}  # knots -> KickOCP: every start solves the same NLP, built once
    store_key = None
    # the problem first: its constructor rejects what it cannot solve (a directed standing kick,
    # a directed sagittal one, Fatrop in 3-D) in a second, before any start is made (the improved
    # design aimed takes half a minute)
    from kickverify.ocp.problem import KickOCP

    cls = refine.get("problem_class", KickOCP)
    options = {k: v for k, v in refine.items() if k not in ("problem_class", "max_knots")}
    problems[knots] = cls(robot, spec, objective, knots=knots, solver=solver, compiled=compiled, **options)
    if reuse:
        from kickverify.ocp import optima

        call = dict(knots=knots, starts=list(starts), warm_start=bool(warm_start), warm=optima.trajectory_digest(warm),
                    known={k: optima.trajectory_digest(v) for k, v in sorted((known or {}).items())},
                    solver=solver, compiled=bool(compiled), mode=mode, max_knots=refine.get("max_knots"), plane=plane,
                    max_cpu_s=max_cpu_s)
        store_key = optima.key(problems[knots].cache_key(), call)
        hit = optima.load(store_key)
        if hit is not None:
            if progress:
                progress(f"OCP {objective}: the optimum of an identical earlier solve (kickverify.ocp.optima)")
            return hit
    def solve_from(name, guess):
        return solve_refined(robot, spec, objective, knots=knots, warm=guess, progress=progress, problems=problems,
                             solver=solver, compiled=compiled, **refine)

    from kickverify.ocp import forked

    n_workers = forked.default_workers() if workers is None else int(workers)
    if n_workers > 0 and len(plan) > 1:
        costly = {name for name, _ in plan if name in COSTLY_STARTS and name not in (known or {})}
        outcomes = _side_by_side(plan, solve_from, problems[knots], n_workers, objective, progress, costly)
    else:
        outcomes = []
        for name, make in plan:
            t0 = time.perf_counter()
            try:
                guess = make()
            except (SpecError, InfeasibleKickError) as exc:
                outcomes.append((name, "no start", exc, time.perf_counter() - t0))
                continue
            if progress:
                progress(f"OCP {objective} from the {name} start")
            try:
                outcomes.append((name, "solved", solve_from(name, guess), time.perf_counter() - t0))
            except InfeasibleKickError as exc:
                outcomes.append((name, "failed", exc, time.perf_counter() - t0))
    for name, kind, value, seconds in outcomes:
        if kind == "solved":
            solutions.append(value)
            records.append(dict(start=name, status=value.stats.status, figure=figure_of(value, objective),
                                iterations=value.stats.iterations, solve_time_s=seconds, agreed=False))
        else:
            records.append(dict(start=name, status=f"no start: {value}" if kind == "no start" else str(value),
                                figure=None, iterations=None, solve_time_s=seconds, agreed=False))
    if not solutions:
        why = "; ".join(f"{r['start']}: {r['status']}" for r in records)
        raise InfeasibleKickError(f"the kick OCP ({objective}) converged from no start ({why})")
    best = max(solutions, key=lambda s: figure_of(s, objective))
    top = figure_of(best, objective)
    for r in records:
        if r["figure"] is not None:
            r["agreed"] = bool(abs(r["figure"] - top) <= AGREE * max(abs(top), 1e-9))
    best.starts = records
    if store_key is not None:
        optima.store(store_key, best)
    return best


COSTLY_STARTS = ("analytic", "foot-speed")
"""Starts whose guess takes time to make (the improved design aimed: seconds; the foot-speed optimum:
a solve): made in a child process while the NLP is built (:func:`_side_by_side`)."""


def _side_by_side(plan, solve_from, problem, workers, objective, progress, costly=COSTLY_STARTS):
    """The starts of ``plan`` ([(name, make)]) solved in forked children (:mod:`kickverify.ocp.forked`),
    at most ``workers`` + 1 at once: the ``costly`` guesses made in children while this process builds
    ``problem``'s solver, then each start solved in a child forked once its guess is there (so that
    it inherits the built solver). Returns [(name, kind, value, seconds)] in plan order, kind
    "solved" (value an OcpSolution), "no start" or "failed" (value the exception), as the serial
    loop of :func:`solve` records them."""
    import time

    from kickverify.errors import InfeasibleKickError, SpecError
    from kickverify.ocp import forked

    t_start = time.perf_counter()
    guesses, making, solving, outcomes = {}, {}, {}, {}
    try:
        for name, make in plan:
            if name in costly:
                making[name] = forked.Forked(make)
        problem.ready(progress)  # built here, beside the guesses being made
        queue = [name for name, _ in plan]
        makers = dict(plan)
        while queue or solving:
            for name, job in list(making.items()):
                if job.done():
                    del making[name]
                    try:
                        guesses[name] = (job.result(), job.seconds)
                    except (SpecError, InfeasibleKickError, forked.WorkerLost) as exc:
                        outcomes[name] = (name, "no start", exc, job.seconds)
                        queue.remove(name)
            for name in list(queue):
                if len(solving) + len(making) > workers:
                    break
                if name in making:
                    continue
                if name not in guesses:  # a start cheap to make (rest, a trajectory given)
                    t0 = time.perf_counter()
                    try:
                        guesses[name] = (makers[name](), time.perf_counter() - t0)
                    except (SpecError, InfeasibleKickError) as exc:
                        outcomes[name] = (name, "no start", exc, time.perf_counter() - t0)
                        queue.remove(name)
                        continue
                if progress:
                    progress(f"OCP {objective} from the {name} start")
                guess = guesses[name][0]
                solving[name] = forked.Forked(lambda name=name, guess=guess: solve_from(name, guess))
                queue.remove(name)
            for name, job in list(solving.items()):
                if job.done():
                    del solving[name]
                    try:
                        outcomes[name] = (name, "solved", job.result(), guesses[name][1] + job.seconds)
                    except (InfeasibleKickError, forked.WorkerLost) as exc:
                        outcomes[name] = (name, "failed", InfeasibleKickError(f"{exc}"), guesses[name][1] + job.seconds)
            if queue or solving:
                forked.wait_any([*making.values(), *solving.values()], timeout=1.0)
    finally:
        for job in [*making.values(), *solving.values()]:
            job.stop()
    if progress:
        progress(f"OCP {objective}: {len(plan)} starts side by side in {time.perf_counter() - t_start:.1f} s")
    return [outcomes[name] for name, _ in plan]
