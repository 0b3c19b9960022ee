"""Tests of the launch closed form of kickverify.task.ball (flight, bounces, slide, roll) against
slide_then_roll, CasADi and the replay's MuJoCo ball."""

import math

import casadi
import mujoco
import numpy as np
import pytest

from kickverify.errors import SpecError
from kickverify.sim.ball import TurfResistance, ball_scene_xml
from kickverify.task import ball as T

PARAMS = T.BallParams()


# ------------------------------------------------------------------ closed form, numbers
@pytest.mark.parametrize("v0", [0.05, 0.3, 1.0, 2.5, 4.0, 8.0])
def test_no_vertical_speed_is_slide_then_roll(v0):
    ref = T.slide_then_roll(v0, PARAMS)
    assert float(T.launch_distance(v0, 0.0, PARAMS)) == pytest.approx(ref.stopping_distance,
                                                                      rel=1e-12)
    st = T.launch_stages(v0, 0.0, PARAMS)
    assert not st.impact_limited and st.flight_time == 0.0 and st.bounce_time == 0.0
    for name in ("slide_time", "slide_distance", "roll_speed", "roll_time", "roll_distance"):
        assert getattr(st, name) == pytest.approx(getattr(ref, name), rel=1e-12), name
    assert st.stop_time == pytest.approx(ref.stop_time, rel=1e-12)
    assert st.distance == pytest.approx(ref.stopping_distance, rel=1e-12)


def test_numpy_and_casadi_agree_on_a_grid():
    v_h = np.array([0.0, 0.2, 1.0, 2.5, 4.0, 7.0])
    v_z = np.array([-1.5, -0.3, -0.01, 0.0, 0.05, 0.4, 1.0, 2.0, 6.0])
    H, Z = np.meshgrid(v_h, v_z)
    for spin in (0.0, 1.5):
        mask = spin * PARAMS.radius <= H
        ref = T.launch_distance(H[mask], Z[mask], PARAMS, np, spin=spin)
        for sym in (casadi.SX, casadi.MX):
            x, z = sym.sym("v_h"), sym.sym("v_z")
            f = casadi.Function("d", [x, z], [T.launch_distance(x, z, PARAMS, casadi, spin=spin)])
            got = np.array([float(f(a, b)) for a, b in zip(H[mask], Z[mask])])
            np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-12)
        # scalars through numpy and the stage split give the same number
        for a, b in zip(H[mask], Z[mask]):
            assert T.launch_stages(float(a), float(b), PARAMS, spin=spin).distance == \
                pytest.approx(float(T.launch_distance(float(a), float(b), PARAMS, spin=spin)),
                              rel=1e-12, abs=1e-15)
    # the OCP needs a derivative: CasADi differentiates the same expression
    x, z = casadi.SX.sym("v_h"), casadi.SX.sym("v_z")
    d = T.launch_distance(x, z, PARAMS, casadi)
    grad = casadi.Function("g", [x, z], [casadi.jacobian(d, casadi.vertcat(x, z))])(2.0, 0.5)
    h = 1e-6
    fd = [(float(T.launch_distance(2.0 + h, 0.5, PARAMS)) - float(T.launch_distance(2.0 - h, 0.5, PARAMS))) / (2 * h),
          (float(T.launch_distance(2.0, 0.5 + h, PARAMS)) - float(T.launch_distance(2.0, 0.5 - h, PARAMS))) / (2 * h)]
    np.testing.assert_allclose(np.array(grad).ravel(), fd, rtol=1e-6)


def test_hand_computed_case():
    # defaults: mu = 0.5, a = 0.6, kappa = 2/3, e = 0.8, g = 9.81; v_h = 3, v_z = 1.
    # q = exp(-B T_c), B = c / imp = 44.6286 / 0.99 = 45.0794 1/s -> q = exp(-0.450794) = 0.637121
    # flight: t1 = 2 * 1 / 9.81 = 0.203874 s, x1 = 3 * 0.203874 = 0.611621 m
    # u0 = 3 / (5/3) = 1.8, u_L = 1.8 - (0.6/9.81) * 1 = 1.738838 m/s
    #   u_L^2 / (2 a) = 3.023557 / 1.2 = 2.519631 m
    # k_s = (5/3)(0.5 - 0.061162)/(2/3) = 1.097095; s_L = 3 - 1.097095 = 1.902905 m/s
    #   S_C = 1.902905^2 / (2 * 1.097095 * 9.81) = 3.621047 / 21.525 = 0.168226 m
    # e q = 0.509697; S_imp = (2 * 3 * 1 / 9.81) * 0.509697 / 0.490303 = 0.611621 * 1.039555
    #   = 0.635814 m  > S_C, so S = 0.635814 m; beta S = 0.4 * 0.635814 = 0.254326 m
    # distance = 0.611621 + 2.519631 + 0.254326 = 3.385578 m
    assert T.impact_slip_ratio(PARAMS) == pytest.approx(0.637121, abs=2e-6)
    assert float(T.launch_distance(3.0, 1.0, PARAMS)) == pytest.approx(3.385578, abs=2e-6)
    st = T.launch_stages(3.0, 1.0, PARAMS)
    assert st.impact_limited
    assert st.flight_distance == pytest.approx(0.611621, abs=1e-6)
    assert st.slip_integral == pytest.approx(0.635814, abs=2e-6)
    # bounces last 2 e w0 / (g (1 - e)) = 1.6 / 1.962 = 0.815494 s; rolling starts at
    # v_r = 1.738838 - 0.6 * 0.815494 = 1.249542 m/s, x_r = 1.249542^2 / 1.2 = 1.301128 m
    assert st.bounce_time == pytest.approx(0.815494, abs=1e-6)
    assert st.roll_distance == pytest.approx(1.301128, abs=2e-6)
    assert st.distance == pytest.approx(3.385578, abs=2e-6)


def test_monotone_in_speed_and_clamped_when_degenerate():
    assert float(T.launch_distance(0.0, 0.0, PARAMS)) == 0.0
    assert float(T.launch_distance(0.0, 3.0, PARAMS)) == 0.0  # straight up: lands where it left
    d = T.launch_distance(np.linspace(0.0, 8.0, 81), 0.5, PARAMS)
    assert np.all(np.diff(d) > 0.0)
    # a huge vertical speed uses up the rolling momentum: no negative roll-out
    st = T.launch_stages(0.5, 60.0, PARAMS)
    assert st.roll_speed == 0.0 and st.roll_distance == 0.0
    assert st.distance >= st.flight_distance > 0.0
    # spin in the rolling sense: a ball launched rolling (w r = v_h) on the ground is pure roll
    v = 2.0
    assert float(T.launch_distance(v, 0.0, PARAMS, spin=v / PARAMS.radius)) == \
        pytest.approx(v * v / (2.0 * PARAMS.decel_roll), rel=1e-12)


@pytest.mark.parametrize("args,kwargs", [
    ((-1.0, 0.0), {}),
    ((float("nan"), 0.0), {}),
    ((1.0, float("inf")), {}),
    ((1.0, 0.0), {"spin": -2.0}),
    ((1.0, 0.0), {"spin": 20.0}),  # w r = 2.2 m/s > v_h: slips backwards
    ((1.0, 0.0), {"g": 0.0}),
])
def test_bad_launch_raises_spec_error(args, kwargs):
    with pytest.raises(SpecError):
        T.launch_distance(*args, PARAMS, **kwargs)
    with pytest.raises(SpecError):
        T.launch_stages(*args, PARAMS, **kwargs)
    with pytest.raises(SpecError):
        T.launch_distance(np.array([1.0, args[0]]), args[1], PARAMS, **kwargs)


# ------------------------------------------------------------------ against MuJoCo
REFINE = 4          # as kickverify.sim.replay.REFINE
REFINE_SPEED = 0.1  # m/s, as replay.REFINE_SPEED
REFINE_FLOOR_GAP = 0.003  # m, as replay.REFINE_FLOOR_GAP


def _launch_in_mujoco(params, v_h, v_z, timestep=0.001, refine=REFINE, stop_speed=1e-3,
                      max_time=30.0):
    """Horizontal centre travel of the resting ball launched at (v_h, 0, v_z) without spin.

    The replay's ball alone: sim.ball.ball_scene_xml (elliptic cone, implicitfast), settled for
    0.3 s like measure_roll, TurfResistance before every mj_step, and the replay's shorter steps
    (timestep / refine) while the ball moves faster than REFINE_SPEED vertically within
    |v_z| * 2 ms + REFINE_FLOOR_GAP of the floor (two 1 kHz control periods of lookahead).
    """
    model = mujoco.MjModel.from_xml_string(ball_scene_xml(params, timestep))
    data = mujoco.MjData(model)
    turf = TurfResistance(model, params)
    for _ in range(int(round(0.3 / timestep))):
        turf.apply(data)
        mujoco.mj_step(model, data)
    data.qvel[:] = 0.0
    data.qvel[0], data.qvel[2] = v_h, v_z
    x0 = float(data.qpos[0])
    lookahead = 2.0 * timestep
    for _ in range(int(round(max_time / timestep))):
        vz = float(data.qvel[2])
        if abs(vz) > REFINE_SPEED and data.qpos[2] - params.radius < abs(vz) * lookahead + REFINE_FLOOR_GAP:
            model.opt.timestep, n_sub = timestep / refine, refine
        else:
            model.opt.timestep, n_sub = timestep, 1
        for _ in range(n_sub):
            turf.apply(data)
            mujoco.mj_step(model, data)
        if float(np.linalg.norm(data.qvel[:3])) < stop_speed:
            break
    else:
        raise AssertionError("the ball did not stop within max_time")
    assert abs(float(data.qpos[1])) < 1e-9  # stayed in its plane
    return float(data.qpos[0]) - x0


LAUNCHES = [(s, el) for s in (1.5, 2.5, 4.0) for el in (0.0, 10.0, 20.0, 35.0, -5.0)]


@pytest.mark.parametrize("speed,elevation_deg", LAUNCHES)
def test_closed_form_predicts_mujoco_launch_distance(speed, elevation_deg):
    el = math.radians(elevation_deg)
    v_h, v_z = speed * math.cos(el), speed * math.sin(el)
    measured = _launch_in_mujoco(PARAMS, v_h, v_z)
    predicted = float(T.launch_distance(v_h, v_z, PARAMS))
    assert predicted == pytest.approx(measured, rel=0.03), (
        f"{speed} m/s at {elevation_deg} deg: closed form {predicted:.4f} m, MuJoCo "
        f"{measured:.4f} m ({(predicted / measured - 1) * 100:+.2f} %)")
