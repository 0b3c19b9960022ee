"""Stored optima (ocp.optima, ``solve(..., reuse=True)``): the same inputs give the stored optimum,
other inputs another, a damaged entry is solved again."""

import numpy as np
import pytest

from kickverify.spec import KickSpec


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("KICKVERIFY_CACHE_DIR", str(tmp_path))
    return tmp_path


def _solve(op2x, spec=None, **kw):
    from kickverify.ocp import solve

    return solve(op2x, spec or KickSpec(), "foot-speed", knots=40, starts=("analytic",), reuse=True, **kw)


def test_same_inputs_give_the_stored_optimum(op2x, cache_dir):
    from kickverify.ocp import solve

    first = _solve(op2x)
    assert not first.stats.cache_hit
    again = _solve(op2x)
    assert again.stats.cache_hit
    for name in ("t", "q", "v", "a", "tau"):
        assert np.array_equal(getattr(again.trajectory, name), getattr(first.trajectory, name))
    for name in ("t", "q", "v", "a", "tau_act"):
        assert np.array_equal(again.knots[name], first.knots[name])
    assert again.starts == first.starts and again.distance == first.distance
    assert np.array_equal(again.launch_velocity, first.launch_velocity)
    fresh = solve(op2x, KickSpec(), "foot-speed", knots=40, starts=("analytic",))  # not reused: solved again
    assert not fresh.stats.cache_hit and np.array_equal(fresh.trajectory.q, first.trajectory.q)


def test_other_inputs_are_another_entry(op2x, cache_dir):
    _solve(op2x)
    other = _solve(op2x, KickSpec(ball_distance=KickSpec().ball_distance + 0.02))
    assert not other.stats.cache_hit
    assert not _solve(op2x, envelope_margin=0.9).stats.cache_hit
    assert len(list((cache_dir / "optima").glob("*/*"))) == 3


@pytest.mark.parametrize("damage", ["meta", "trajectory", "key"])
def test_a_damaged_entry_is_solved_again(op2x, cache_dir, damage):
    import json

    first = _solve(op2x)
    (entry,) = list((cache_dir / "optima").glob("*/*"))
    if damage == "meta":
        (entry / "meta.json").write_text("{ not json")
    elif damage == "trajectory":
        (entry / "trajectory.npz").write_bytes(b"PK\x03\x04 truncated")
    else:  # a record that claims another key
        meta = json.loads((entry / "meta.json").read_text())
        meta["key"] = "0" * 64
        (entry / "meta.json").write_text(json.dumps(meta))
    again = _solve(op2x)
    assert not again.stats.cache_hit
    assert np.array_equal(again.trajectory.q, first.trajectory.q)
    assert _solve(op2x).stats.cache_hit  # stored again, whole
