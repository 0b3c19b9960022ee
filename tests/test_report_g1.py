"""The report for a second robot, the Unitree G1, end to end (a file of its own so that
`make test`'s workers run it beside tests/test_reports.py's OP2X report)."""

import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

from kickverify.reports import SCHEMA_FILE

ROOT = Path(__file__).resolve().parents[1]


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "kickverify.cli", *map(str, args)], capture_output=True, text=True, **kw)


@pytest.mark.slow
def test_report_for_the_g1(tmp_path):
    """A second robot end to end: the report is written, and the analytic kick's default ω_k,
    which puts θ_pre outside the G1's hip range, is lowered and said so. (No in-walk section: the
    gait is tuned for the OP2X, README "In-walk kicks".)"""
    out = tmp_path / "g1"
    r = run("report", "--robot", ROOT / "examples" / "g1.toml", "--out", out, "--quiet", "--in-walk-trials", "0",
            "--no-standing-optimum", "--starts", "analytic")  # the G1's standing optimum takes minutes (bench/README.md)
    assert r.returncode == 0, r.stderr
    data = json.loads((out / "results.json").read_text())
    jsonschema.validate(data, json.loads(SCHEMA_FILE.read_text()))
    assert data["robot"]["name"] == "g1"
    assert "analytic" not in data["skipped"]
    assert "LOWERED" in str(data["analytic"]["defaults_used"]["omega_kick"])
    assert set(data["ocp"]) == {"foot-speed", "ball-speed", "distance"}
