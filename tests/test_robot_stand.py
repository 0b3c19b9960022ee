"""The MuJoCo OP2X stands for 2 s in its nominal pose held by joint PD control."""

from conftest import hold_stance


def test_stands_two_seconds_without_warnings(op2x):
    _, dz, tilt, _, warnings = hold_stance(op2x, 2.0)
    assert not warnings, warnings
    assert abs(dz) < 0.02, f"trunk moved {dz:+.4f} m"
    assert tilt < 5.0, f"tilt {tilt:.2f} deg"
