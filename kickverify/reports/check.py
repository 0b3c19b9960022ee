"""``kickverify check``: the CI gate on a kick design.

Passes (exit 0) when the analytic kick of the spec is feasible (every actuator torque and speed
within its envelope, every joint within its range and velocity limit, the ball reached) and its
impact foot speed is at least ``min_ratio`` of the optimum (OCP objective ``foot-speed``).
Fails (exit 1) with a table of the failed checks otherwise. It runs no replay, so it is fast.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass


@dataclass
class GateCheck:
    name: str
    passed: bool
    detail: str


def run_check(robot, spec, min_ratio: float = 0.9, knots: int = 100) -> tuple[list[GateCheck], dict]:
    from kickverify.analytic import generate
    from kickverify.evaluate.audit import audit
    from kickverify.ocp import solve

    kick = generate(robot, spec)
    a = audit(robot, kick.trajectory)
    checks = [GateCheck(c.name, c.passed, c.detail) for c in a.checks]
    sol = solve(robot, spec, "foot-speed", knots=knots)
    ratio = kick.trajectory.impact_foot_speed / sol.impact_foot_speed
    checks.append(GateCheck("ratio to optimum", ratio >= min_ratio,
                            f"analytic foot speed {kick.trajectory.impact_foot_speed:.3f} m/s / optimal "
                            f"{sol.impact_foot_speed:.3f} m/s = {ratio:.3f} (required >= {min_ratio:g})"))
    summary = dict(passed=all(c.passed for c in checks), ratio=ratio, min_ratio=min_ratio,
                   analytic_foot_speed=kick.trajectory.impact_foot_speed, optimal_foot_speed=sol.impact_foot_speed,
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
