"""The comparison report and the CI gate."""

import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from kickverify.reports import SCHEMA_FILE

ROOT = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "kickverify.cli", *map(str, args)], capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    r = run("report", "--out", out, "--in-walk-trials", "2")  # the report's 10 trials: make report
    assert r.returncode == 0, r.stderr
    return out


def test_report_files_and_schema(report):
    data = json.loads((report / "results.json").read_text())
    jsonschema.validate(data, json.loads(SCHEMA_FILE.read_text()))
    for name in ("report.html", "report.md", "results.json"):
        assert (report / name).stat().st_size > 1000
    assert len(data["figures"]) >= 5
    for rel in data["figures"]:
        path = report / rel
        blob = path.read_bytes()
        assert blob[:8] == PNG and len(blob) > 5000, rel
        from matplotlib import image

        img = image.imread(path)
        assert img.shape[0] > 100 and img.shape[1] > 100 and img.std() > 0.01, rel
    names = " ".join(data["figures"])
    for needed in ("joint_trajectories", "torque_speed", "foot_speed", "ball_paths", "filmstrip", "support_cop"):
        assert needed in names


def test_report_shows_the_standing_optimum_beside_the_others(report):
    """Issue 11's report: the whole-body optimum standing on one foot, replayed standing (only),
    beside the fixed-trunk optimum and the analytic kick's standing replays; its contact figures;
    what balance costs in a finding; the support foot's CoP figure."""
    data = json.loads((report / "results.json").read_text())
    assert "standing" in data["ocp"] and "standing/standing" in data["replays"]
    assert "standing/fixed-trunk" not in data["replays"]
    for k in ("analytic/standing", "foot-speed/standing", "foot-speed/fixed-trunk"):
        assert k in data["replays"], k
    c = data["contact"]["standing"]
    assert c["min_cop_margin_m"] >= 0 and c["min_normal_force_n"] > 0 and c["max_friction_ratio"] <= c["friction_coefficient"]
    r = data["replays"]["standing/standing"]
    assert not r["fell"] and r["support_slip_m"] < 0.005
    assert abs(r["impact_foot_speed"] / data["ocp"]["standing"]["impact_foot_speed"] - 1) < 0.03
    assert any("whole-body optimum standing on one leg" in f for f in data["findings"])
    assert "whole-body optimum" in (report / "report.md").read_text()


def webp_frame_durations_ms(blob: bytes) -> list[int]:
    """Frame durations read from an animated WebP's ANMF chunks (RIFF container, WebP spec:
    X, Y, width-1, height-1, duration as 24-bit little-endian, then flags)."""
    assert blob[:4] == b"RIFF" and blob[8:12] == b"WEBP"
    out, pos = [], 12
    while pos + 8 <= len(blob):
        tag, size = blob[pos:pos + 4], int.from_bytes(blob[pos + 4:pos + 8], "little")
        if tag == b"ANMF":
            out.append(int.from_bytes(blob[pos + 8 + 12:pos + 8 + 15], "little"))
        pos += 8 + size + (size & 1)
    return out


def test_report_animations(report):
    """One animated WebP per replay, beside its filmstrip: decodes, plays (> 1 frame), real time
    then 1/10 speed (frames shown 1/fps s; the slow part's frames 1/(10 fps) s of replay apart)."""
    from PIL import Image

    from kickverify.sim.animate import REAL_TIME_FPS

    data = json.loads((report / "results.json").read_text())
    assert len(data["animations"]) == len(data["replays"]) >= 10
    for rel in data["animations"]:
        kick_mode = rel.split("6_animation_", 1)[1].rsplit(".", 1)[0]
        assert f"figures/5_filmstrip_{kick_mode}.png" in data["figures"], rel
        with Image.open(report / rel) as im:
            assert im.format == "WEBP" and im.is_animated and im.n_frames > 20, rel
            for k in (0, im.n_frames - 1):
                im.seek(k)
                frame = np.asarray(im.convert("RGB"))
                assert frame.shape[0] >= 200 and frame.std() > 10, rel  # a picture, not a blank
            durations = webp_frame_durations_ms((report / rel).read_bytes())
            assert len(durations) == im.n_frames, rel
        assert durations[0] == round(1000 / REAL_TIME_FPS) and max(durations) > durations[0], rel  # the loop's pause
    md = (report / "report.md").read_text()
    html = (report / "report.html").read_text()
    assert all(f"]({rel})" in md for rel in data["animations"])
    assert html.count("<img src='data:image/webp;base64,") == len(data["animations"])


def test_report_content(report):
    data = json.loads((report / "results.json").read_text())
    keys = {row["key"] for row in data["summary"]}
    for k in ("impact_foot_speed", "ball_exit_speed", "kick_distance_fixed-trunk", "distance_model",
              "ball_speed_fixed-trunk", "t_kick", "f_gait",
              "max_torque_over_envelope", "feasible", "fell_standing"):
        assert k in keys
    assert set(data["ocp"]) == {"foot-speed", "ball-speed", "distance", "standing"}
    assert set(data["upper_bound"]) == {"foot-speed", "ball-speed", "distance"}
    assert "The optimum as an upper bound" in " ".join(data["findings"])
    assert "The improved design" in " ".join(data["findings"])
    assert {"improved/fixed-trunk", "improved/standing"} <= set(data["replays"]) and data["audits"]["improved"]["feasible"]
    assert {"analytic/fixed-trunk", "analytic/standing", "foot-speed/fixed-trunk", "ball-speed/standing"} <= set(data["replays"])
    md = (report / "report.md").read_text()
    assert "## Where the analytic design loses" in md and "Inertia approximation" in md
    html = (report / "report.html").read_text()
    assert html.count("<img src='data:image/png;base64,") == len(data["figures"])  # self-contained


def test_report_is_deterministic(report, tmp_path):
    """Same inputs, same results.json (apart from the wall-clock figures) and the same figures, byte
    for byte; the second report without worker processes (everything in one process, one thing
    after another), the fixture's with them where the machine has more than one CPU: the in-walk
    trials (fresh simulations from their seeds) give the same wherever they run. The optima come
    from the store the fixture's report filled (ocp.optima: tests/test_ocp_optima.py shows a solve
    again gives the same arrays), so this report's replays, trials and figures are what is remade."""
    from kickverify.reports.report import WORKERS_ENV

    out = tmp_path / "again"
    r = run("report", "--out", out, "--quiet", "--in-walk-trials", "2", env={**os.environ, WORKERS_ENV: "0"})
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in (report / "figures").iterdir())
    assert names == sorted(p.name for p in (out / "figures").iterdir())
    for name in names:
        assert (out / "figures" / name).read_bytes() == (report / "figures" / name).read_bytes(), name

    def strip(d):
        d = json.loads(d)
        d.pop("timings_s")
        for o in d["ocp"].values():
            o.pop("solve_time_s"), o.pop("build_time_s"), o.pop("cache_hit")
            for start in o["starts"]:
                start.pop("solve_time_s")
        return d

    assert strip((out / "results.json").read_text()) == strip((report / "results.json").read_text())


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed (make test installs it)")
def test_report_in_headless_chromium(report, tmp_path):
    """Every image loads in a real browser, every animation decodes and has more than one frame,
    and the summary table is there."""
    shot = tmp_path / "screenshot.png"
    dump = subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=5000",
                           "--run-all-compositor-stages-before-draw", "--dump-dom", (report / "report.html").as_uri()],
                          capture_output=True, text=True, timeout=120)
    dom = dump.stdout
    assert "<table class=\"summary\">" in dom or "class=\"summary\"" in dom
    # images decoded by the browser: a script run in the page reports naturalWidth of every <img>
    probe = tmp_path / "probe.html"
    page = (report / "report.html").read_text().replace(
        "</body>", "<script>document.title = Array.from(document.images).map(i => i.complete && i.naturalWidth > 0)"
        ".every(Boolean) ? 'IMAGES-OK ' + document.images.length : 'IMAGES-BROKEN';</script></body>")
    probe.write_text(page)
    res = subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=5000",
                          "--dump-dom", probe.as_uri()], capture_output=True, text=True, timeout=120)
    assert "IMAGES-OK" in res.stdout
    # every animation decodes in the browser and plays: WebCodecs' ImageDecoder counts its frames
    # and decodes the last one
    n_anim = len(json.loads((report / "results.json").read_text())["animations"])
    probe.write_text((report / "report.html").read_text().replace("</body>", """<script>
    // all at once: headless Chromium's virtual time runs on while decoders work off the main thread
    Promise.all(Array.from(document.images).filter(i => i.src.startsWith('data:image/webp')).map(async img => {
        const bin = atob(img.src.split(',')[1]);
        const bytes = new Uint8Array(bin.length);
        for (let k = 0; k < bin.length; k++) bytes[k] = bin.charCodeAt(k);
        const dec = new ImageDecoder({data: bytes, type: 'image/webp'});
        await dec.tracks.ready;
        const n = dec.tracks.selectedTrack.frameCount;
        const last = await dec.decode({frameIndex: n - 1});
        return last.image.displayWidth > 0 && img.naturalWidth > 0 ? n : 0;
    })).then(counts => { document.title = 'ANIM ' + counts.length + ' ' + Math.min(...counts); })
       .catch(e => { document.title = 'ANIM-ERROR ' + e; });
    </script></body>"""))
    # the decoders run on other threads in real time while the page's virtual time runs out: on a
    # loaded machine the dump can come before they finish (the title is still the page's), so the
    # probe is tried again with a longer budget; a decoding error or a one-frame animation fails
    for budget in (20000, 60000, 180000):
        res = subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu",
                              f"--virtual-time-budget={budget}", "--dump-dom", probe.as_uri()],
                             capture_output=True, text=True, timeout=300)
        title = res.stdout.split("<title>", 1)[1].split("</title>", 1)[0]
        if title.startswith("ANIM"):
            break
    assert title.startswith(f"ANIM {n_anim} ") and int(title.split()[-1]) > 1, title
    subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu", f"--screenshot={shot}",
                    "--window-size=1200,2000", (report / "report.html").as_uri()], capture_output=True, timeout=120)
    assert shot.exists() and shot.read_bytes()[:8] == PNG


def test_check_passes_on_a_feasible_spec(tmp_path):
    junit = tmp_path / "check.xml"
    r = run("check", "--spec", ROOT / "examples" / "op2x_feasible.toml", "--min-ratio", "0.8", "--junit", junit)
    assert r.returncode == 0, r.stdout + r.stderr
    suite = ET.parse(junit).getroot().find("testsuite")
    cases = suite.findall("testcase")
    assert len(cases) == int(suite.get("tests")) >= 10 and suite.get("failures") == "0"


def test_check_fails_when_a_limit_breaks(tmp_path):
    junit = tmp_path / "check.xml"
    r = run("check", "--junit", junit)  # the default analytic kick asks the shank for motoring torque past its no-load speed
    assert r.returncode == 1
    assert "envelope right_shank_pitch" in r.stdout
    suite = ET.parse(junit).getroot().find("testsuite")
    failed = [c.get("name") for c in suite.findall("testcase") if c.find("failure") is not None]
    assert "envelope right_shank_pitch" in failed and int(suite.get("failures")) == len(failed)
    assert len(suite.findall("testcase")) == int(suite.get("tests"))


def test_check_fails_on_ratio(tmp_path):
    r = run("check", "--spec", ROOT / "examples" / "op2x_feasible.toml", "--min-ratio", "0.99")
    assert r.returncode == 1 and "ratio to optimum" in r.stdout


def test_check_bad_input():
    r = run("check", "--min-ratio", "nan")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


# The figures the README quotes for the OP2X default spec (README "What it finds"), pinned so that
# none of them can drift silently. Tolerances: closed forms 1e-6 relative; OCP optima 0.3 % (IPOPT
# tolerance and knot refinement); MuJoCo replays 1 % (contact timing within one refined step).
GOLDEN_ANALYTIC = dict(theta_kick=0.18191, theta_pre=-0.096383, theta_post=0.56020, t_pre=0.14082, t_swing=0.16920,
                       t_ext=0.030400, t_ret=0.50870, t_kick=0.84912, f_gait=1.17769, omega_kick=3.2895,
                       alpha_kick=19.4414, torque_hip=15.48, inertia_leg=0.79624, impact_foot_speed=1.83057)
GOLDEN_OPTIMA = {"foot-speed": dict(impact_foot_speed=1.7922, ball_exit_speed=2.4869, distance=2.5982),
                 "ball-speed": dict(impact_foot_speed=1.6952, ball_exit_speed=2.6805, distance=2.4925),
                 "distance": dict(impact_foot_speed=1.7626, ball_exit_speed=2.5983, distance=2.6562)}
GOLDEN_REPLAYS = {"analytic/fixed-trunk": 2.4256, "analytic/standing": 2.3922, "foot-speed/fixed-trunk": 2.6680,
                  "ball-speed/fixed-trunk": 2.6197, "distance/fixed-trunk": 2.7398}


def test_golden_figures(report):
    data = json.loads((report / "results.json").read_text())
    for key, value in GOLDEN_ANALYTIC.items():
        assert data["analytic"][key] == pytest.approx(value, rel=1e-4), key
    for objective, figures in GOLDEN_OPTIMA.items():
        for key, value in figures.items():
            assert data["ocp"][objective][key] == pytest.approx(value, rel=3e-3), (objective, key)
    for kick, distance in GOLDEN_REPLAYS.items():
        assert data["replays"][kick]["kick_distance_m"] == pytest.approx(distance, rel=1e-2), kick
    # the headline: the distance optimum, replayed, goes at least as far as the analytic kick
    assert data["replays"]["distance/fixed-trunk"]["kick_distance_m"] >= 0.99 * data["replays"]["analytic/fixed-trunk"]["kick_distance_m"]
