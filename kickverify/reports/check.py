"""``kickverify check``: the CI gate on a kick design.

Passes (exit 0) when the analytic kick of the spec is feasible (every actuator torque and speed
within its envelope, every joint within its range and velocity limit, the ball reached) and close
enough to the optimum, fails (exit 1) with a table of the failed checks otherwise. The kicks come
from the study's chain (:func:`kickverify.study.compare.run_chain`, the one ``report`` and
``sweep`` use) with no replay mode, so it runs no replay and is fast. ``design``:

- ``"paper"`` (default): the paper's kick; its impact foot speed must be at least ``min_ratio`` of
  the optimum's (OCP objective ``foot-speed``).
- ``"improved"``: the improved design (:mod:`kickverify.analytic.improved`); the ball's exit speed
  along the kick and its closed-form distance, both from the impact model, must each be at least
  ``min_ratio`` of the ``ball-speed`` and ``distance`` optima's (the figures that design is built
  for). ``summary["ratio"]`` is the smaller of the two.

A directed spec also checks that the design keeps the 3-D optimum's feet rule (the kicking foot's
box on its side of the plane between the feet, :func:`kickverify.evaluate.audit.feet_rule`): a
design that leaves it is not bounded by that optimum.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass


@dataclass
class GateCheck:
    name: str
    passed: bool
    detail: str


DESIGNS = ("paper", "improved")


def _kicks(robot, spec, kicks, knots, swing_law="auto"):
    """The kicks through the study's chain (study.compare.run_chain, which takes the 3-D optima for
    the improved design's ``swing_law="group"`` straight ahead): made, audited and their impact
    figures computed, no replay; a kick that cannot be made raises (the gate cannot judge without it)."""
    from kickverify.study import compare

    return compare.run_chain(robot, spec, kicks=kicks, modes=(), solve_options=dict(knots=knots), required=kicks,
                             swing_law=swing_law)


def _feet_check(robot, spec, kick, design: str) -> list[GateCheck]:
    """A directed spec: the design's foot within the 3-D optimum's feet rule (evaluate.audit.feet_rule);
    outside it the optimum is not a bound on the design and the ratio compares different tasks."""
    from kickverify.evaluate.audit import FEET_RULE_TOL, feet_rule

    if not float(spec.kick_direction_deg) and kick.parameters.get("swing_law") != "group":  # a sagittal kick
        return []
    past, when = feet_rule(robot, spec, kick)
    return [GateCheck("within the optimum's feet rule", past <= FEET_RULE_TOL,
                      (f"{design} foot's box {100 * past:.1f} cm past the plane between the feet at t = {when:.3f} s "
                       "(the 3-D OCP keeps it on its side): the optimum does not bound this design" if past > FEET_RULE_TOL
                       else f"{design} foot's box on its side of the plane between the feet, as the 3-D OCP keeps it"))]


def run_check(robot, spec, min_ratio: float = 0.9, knots: int = 100, design: str = "paper",
              swing_law: str = "auto") -> tuple[list[GateCheck], dict]:
    """The gate: ``design``'s audit, and its figures over the optimum's (a directed spec: the design
    aimed and the 3-D optimum, both kicked by ``robot``'s leg; choose the leg before, as
    ``kickverify check`` does with the rule of ``solve --leg auto``). ``swing_law``: the improved
    design's (analytic.improved.SWING_LAWS); ``"group"`` straight ahead is held against the 3-D optima."""
    from kickverify.errors import SpecError

    if design == "improved":
        from kickverify.analytic.improved import check_swing_law

        check_swing_law(swing_law)
        return _run_check_improved(robot, spec, min_ratio, knots, swing_law)
    if design != "paper":
        raise SpecError(f"design {design!r}: use one of {', '.join(DESIGNS)}")
    if swing_law != "auto":
        raise SpecError(f"swing law {swing_law!r}: a swing law applies to the improved design only (the paper's swing "
                        "is its constant torque); drop it or gate the improved design (--design improved)")
    chain = _kicks(robot, spec, ("analytic", "foot-speed"), knots)
    kick, a, sol = chain.trajectories["analytic"], chain.audits["analytic"], chain.solutions["foot-speed"]
    checks = [GateCheck(c.name, c.passed, c.detail) for c in a.checks] + _feet_check(robot, spec, kick, "paper")
    ratio = kick.impact_foot_speed / sol.impact_foot_speed
    checks.append(GateCheck("ratio to optimum", ratio >= min_ratio,
                            f"analytic foot speed {kick.impact_foot_speed:.3f} m/s / optimal "
                            f"{sol.impact_foot_speed:.3f} m/s = {ratio:.3f} (required >= {min_ratio:g})"))
    summary = dict(passed=all(c.passed for c in checks), ratio=ratio, min_ratio=min_ratio,
                   kick_direction_deg=float(spec.kick_direction_deg), kicking_foot=robot.kick.foot,
                   analytic_foot_speed=kick.impact_foot_speed, optimal_foot_speed=sol.impact_foot_speed,
                   checks=[c.__dict__ for c in checks], failed=[c.name for c in checks if not c.passed])
    return checks, summary


def _run_check_improved(robot, spec, min_ratio, knots, swing_law="auto"):
    chain = _kicks(robot, spec, ("improved", "foot-speed", "ball-speed", "distance"), knots, swing_law)
    kick, a, imp = chain.trajectories["improved"], chain.audits["improved"], chain.impacts["improved"]
    foot = chain.solutions["foot-speed"]
    checks = [GateCheck(c.name, c.passed, c.detail) for c in a.checks] + _feet_check(robot, spec, kick, "improved")
    ratios, figures = {}, {}
    for objective, label, unit in (("ball-speed", "ball exit speed along the kick", "m/s"), ("distance", "distance", "m")):
        sol = chain.solutions[objective]
        mine = imp.ball_exit_speed if objective == "ball-speed" else imp.distance
        best = sol.ball_exit_speed if objective == "ball-speed" else sol.distance
        ratio = mine / best
        ratios[objective], figures[objective] = ratio, (mine, best)
        checks.append(GateCheck(f"ratio to optimum ({objective})", ratio >= min_ratio,
                                f"improved {label} {mine:.3f} {unit} / optimal {best:.3f} {unit} = {ratio:.3f} "
                                f"(required >= {min_ratio:g}; impact model, no replay)"))
    ratio = min(ratios.values())
    summary = dict(passed=all(c.passed for c in checks), design="improved", ratio=ratio, ratios=ratios,
                   swing_law=kick.parameters.get("swing_law", "line"),
                   optimum_plane="sagittal" if foot.trajectory.parameters.get("sagittal", True) else "3d",
                   kick_direction_deg=float(spec.kick_direction_deg), kicking_foot=robot.kick.foot,
                   min_ratio=min_ratio, improved_ball_exit_speed=figures["ball-speed"][0],
                   optimal_ball_exit_speed=figures["ball-speed"][1], improved_distance=figures["distance"][0],
                   optimal_distance=figures["distance"][1],
                   analytic_foot_speed=kick.impact_foot_speed, optimal_foot_speed=foot.impact_foot_speed,
                   checks=[c.__dict__ for c in checks], failed=[c.name for c in checks if not c.passed])
    return checks, summary


def junit_xml(checks: list[GateCheck], robot_name: str) -> bytes:
    failures = sum(not c.passed for c in checks)
    suite = ET.Element("testsuite", name=f"kickverify check {robot_name}", tests=str(len(checks)),
                       failures=str(failures), errors="0", skipped="0")
    for c in checks:
        case = ET.SubElement(suite, "testcase", classname=f"kickverify.{robot_name}", name=c.name)
        if not c.passed:
            ET.SubElement(case, "failure", message=c.detail).text = c.detail
        else:
            ET.SubElement(case, "system-out").text = c.detail
    root = ET.Element("testsuites")
    root.append(suite)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)
