"""The report for a kick aimed away from straight ahead (`kickverify report --direction DEG`).

The chain with the two closed-form designs only (``DIRECTED_KICKS`` without the optima) at -20 deg:
the leg `solve --leg auto` picks, both designs aimed and replayed in both modes, no in-walk
section and no standing optimum, results.json valid against its schema; and the whole directed
chain at +20 deg with the three 3-D optima (about 30 s on the knot templates).
"""

import json

import jsonschema
import pytest

from kickverify.reports import report as report_mod
from kickverify.reports.report import SCHEMA_FILE
from kickverify.study import compare

pytestmark = pytest.mark.slow


def test_directed_chain_without_the_optimum(tmp_path, monkeypatch):
    assert compare.DIRECTED_KICKS == (compare.ANALYTIC, compare.IMPROVED, "foot-speed", "ball-speed", "distance")
    monkeypatch.setattr(report_mod, "DIRECTED_KICKS", (compare.ANALYTIC, compare.IMPROVED))
    out = tmp_path / "rep"
    data = report_mod.run_report(out=out, progress=False, render=False, direction=-20.0)
    jsonschema.validate(data, json.loads(SCHEMA_FILE.read_text()))
    assert json.loads((out / "results.json").read_text())["spec"]["kick_direction_deg"] == -20.0
    # -20 deg is to the right foot's outside: the left foot kicks (the mirrored robot)
    assert data["robot"]["kick_leg"]["contact"] == "left_toe" and data["robot"]["kick_leg"]["support"] == "right_sole"
    assert set(data["trajectories"]) == {"analytic", "improved"}
    assert "in_walk" not in data and not data["ocp"]
    for kick in ("analytic", "improved"):
        assert data["audits"][kick]["feasible"] or kick == "analytic"
        fixed = data["replays"][f"{kick}/fixed-trunk"]
        assert fixed["foot_touched_ball"] and not fixed["problems"], (kick, fixed["problems"])
        assert abs(fixed["launch_direction_error_deg"]) < 5.0 and fixed["kick_direction_deg"] == -20.0, kick
        assert f"{kick}/standing" in data["replays"]
    # the golden figures of tests/test_analytic_group.py and tests/test_directions_improved.py, mirrored
    # (+20 deg there: the improved design by the group law 4.694 m, the paper design 2.377 m)
    assert data["replays"]["improved/fixed-trunk"]["kick_distance_m"] == pytest.approx(4.694, rel=0.02)
    assert data["replays"]["analytic/fixed-trunk"]["kick_distance_m"] == pytest.approx(2.377, rel=0.02)
    # the summary's figures are along the kick direction d, not along +x (cos 20 deg = 0.94 of it)
    row = next(r for r in data["summary"] if r["key"] == "kick_distance_fixed-trunk")
    for kick in ("analytic", "improved"):
        assert row["values"][kick] == pytest.approx(data["replays"][f"{kick}/fixed-trunk"]["kick_distance_m"], rel=0.01)
    md = (out / "report.md").read_text()
    assert "kick aimed at -20 deg" in md and "left_toe" in md
    # the paper design leaves the 3-D optimum's feet rule at -20 deg, the improved one keeps it
    # (README "The feet rule")
    feet = [f for f in data["findings"] if f.startswith("**Feet rule")]
    assert len(feet) == 1 and "not a bound" in feet[0] and "(paper design)" in feet[0] and "3.0 cm" in feet[0], feet


def test_directed_report_with_the_three_3d_optima(tmp_path):
    """The whole directed chain at +20 deg (the right foot; no figures): both designs and the 3-D
    optima of every objective, each optimum's replay launched along the aim, no design beating an
    optimum, and the README's figures ("Kick directions": paper 2.377 m, improved 4.694 m (the
    group law; 3.441 m by the line law), the distance optimum 6.07 m replayed with the trunk fixed)."""
    out = tmp_path / "rep"
    data = report_mod.run_report(out=out, progress=False, render=False, direction=20.0, reuse=False)
    jsonschema.validate(data, json.loads(SCHEMA_FILE.read_text()))
    assert set(data["trajectories"]) == {"analytic", "improved", "foot-speed", "ball-speed", "distance"}
    for objective in compare.OBJECTIVES:
        assert data["audits"][objective]["feasible"], objective
        fixed = data["replays"][f"{objective}/fixed-trunk"]
        assert fixed["foot_touched_ball"] and abs(fixed["launch_direction_error_deg"]) < 5.0, objective
    for objective, m in data["upper_bound"].items():
        assert m["margin_over_plan"] < 0.01 and m["margin_over_replayed_optimum"] < 0.01, (objective, m)
    replays = data["replays"]
    assert replays["analytic/fixed-trunk"]["kick_distance_m"] == pytest.approx(2.377, rel=0.02)
    assert replays["improved/fixed-trunk"]["kick_distance_m"] == pytest.approx(4.694, rel=0.02)
    assert replays["distance/fixed-trunk"]["kick_distance_m"] == pytest.approx(6.07, rel=0.02)
    row = next(r for r in data["summary"] if r["key"] == "kick_distance_fixed-trunk")
    assert row["values"]["improved"] / row["values"]["distance"] == pytest.approx(0.773, abs=0.015)
    assert any(f.startswith("**The improved design** (every actuator group on its own envelope law (the group law)")
               for f in data["findings"])
    assert "3-D optima of that direction" in (out / "report.md").read_text()
