"""Optimal control of the kick: the Pinocchio->CasADi bridge (:mod:`kickverify.ocp.bridge`),
the transcription, the kick problems and the solve.

Kept free of imports so that ``import kickverify.ocp.<module>`` loads only what it needs.
"""


def solve(robot, spec=None, objective="foot-speed", knots=100, warm_start=True, progress=None, warm=None):
    """Solve the kick OCP (see :mod:`kickverify.ocp.problem`); warm-started from the analytic kick
    (``ball-speed``: from the ``foot-speed`` optimum), or from ``warm`` (a KickTrajectory) if given
    — a caller that has the foot-speed optimum already passes it for ``ball-speed``.

    The knots are doubled while the solution's relative forward-simulation defect exceeds 1 %
    or its 1 kHz resampling leaves a limit (``problem.solve_refined``).
    Returns an :class:`~kickverify.ocp.problem.OcpSolution` (KickTrajectory + SolverStats). Raises
    InfeasibleKickError when IPOPT finds no feasible kick (its status is in the message).
    """
    from kickverify.ocp.problem import solve_refined
    from kickverify.spec import KickSpec

    spec = spec or KickSpec()
    if warm is None and warm_start:
        from kickverify.analytic import generate
        from kickverify.errors import SpecError

        try:
            warm = generate(robot, spec).trajectory
        except SpecError:
            warm = None  # the analytic kick cannot be built for this spec: start from rest
        if objective == "ball-speed":
            # the exit speed couples foot speed and effective mass and has poor local optima (a slow
            # kick with the leg stretched): start from the fastest kick instead of the analytic one
            warm = solve_refined(robot, spec, "foot-speed", knots=knots, warm=warm, progress=progress).trajectory
    return solve_refined(robot, spec, objective, knots=knots, warm=warm, progress=progress)
