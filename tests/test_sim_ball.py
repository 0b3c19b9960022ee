"""Tests of kickverify.task.ball and kickverify.sim.ball: parameters, closed forms, and the ball in real MuJoCo physics."""

import math

import mujoco
import numpy as np
import pytest

from kickverify.sim import ball as B
from kickverify.task import ball as T
from kickverify.errors import SpecError

TIMESTEPS = (0.001, 0.0005)
PARAMS = T.BallParams()


# ------------------------------------------------------------------ parameters
def test_defaults_and_derived_values():
    p = PARAMS
    assert (p.radius, p.mass, p.restitution) == (0.11, 0.43, 0.8)
    # hollow sphere: I = 2/3 * 0.43 * 0.11^2 = 2/3 * 0.43 * 0.0121 = 0.00346867 kg m^2
    assert p.inertia == pytest.approx(0.00346867, rel=1e-6)
    # rolling torque length: mu_r = (1 + 2/3) * 0.6 * 0.11 / 9.81 = 0.11 / 9.81 = 0.0112130 m
    assert p.rolling_resistance_length == pytest.approx(0.11 / 9.81, rel=1e-12)
    # the damping ratio reproduces the target through the pushing-only relation ...
    assert T.restitution_for_damping_ratio(p.damping_ratio) == pytest.approx(0.8, abs=1e-12)
    # ... and is larger than the textbook one, exp(-zeta pi / sqrt(1 - zeta^2)) = 0.8 -> 0.07085
    zeta_textbook = -math.log(0.8) / math.sqrt(math.pi**2 + math.log(0.8) ** 2)
    assert zeta_textbook == pytest.approx(0.07085, abs=1e-5)
    assert T.restitution_for_damping_ratio(zeta_textbook, tension=True) == pytest.approx(0.8)
    assert p.damping_ratio == pytest.approx(0.07436, abs=1e-5)
    # solref direct form (-w0^2, -2 zeta w0); the contact lasts (pi - 2 phi)/wd = 10 ms
    zeta, w0 = p.damping_ratio, p.natural_frequency
    assert p.solref == pytest.approx((-w0 * w0, -2.0 * zeta * w0))
    q = zeta / math.sqrt(1 - zeta * zeta)
    assert (math.pi - 2 * math.atan(q)) / (w0 * math.sqrt(1 - zeta * zeta)) == pytest.approx(0.010)
    assert p.solimp[0] == p.solimp[1] == 0.99


@pytest.mark.parametrize(
    "kwargs",
    [
        {"radius": -0.11},
        {"mass": float("nan")},
        {"mass": 0.0},
        {"restitution": 1.2},
        {"restitution": 0.1},
        {"mu_slide": float("inf")},
        {"decel_roll": -0.6},
        {"decel_roll": 3.0},  # above mu g / (1 + kappa) = 2.94 m/s^2: the ball would never roll
        {"contact_duration": 0.0},
        {"impedance": 1.0},
    ],
)
def test_bad_parameters_raise_spec_error_with_one_line(kwargs):
    with pytest.raises(SpecError) as info:
        T.BallParams(**kwargs)
    assert "\n" not in str(info.value)


def test_bad_positions_and_names_raise_spec_error():
    with pytest.raises(SpecError):
        B.ball_body_xml(PARAMS, pos=(0.0, 0.0))
    with pytest.raises(SpecError):
        B.ball_body_xml(PARAMS, pos=(0.0, float("nan"), 0.11))
    model = mujoco.MjModel.from_xml_string(B.ball_scene_xml(PARAMS))
    with pytest.raises(SpecError):
        B.TurfResistance(model, PARAMS, ball="no_ball")
    with pytest.raises(SpecError):
        B.TurfResistance(model, PARAMS, floor_geoms=("no_floor",))


# ------------------------------------------------------------------ closed forms
def test_slide_then_roll_matches_hand_computation_without_slide_torque():
    # v0 = 3, mu = 0.5, g = 9.81, kappa = 2/3, no rolling torque while sliding:
    #   t_s = (2/5) v0 / (mu g) = 1.2 / 4.905 = 0.244648 s
    #   v1  = (3/5) v0 = 1.8 m/s
    #   x_s = v0 t_s - mu g t_s^2 / 2 = 0.733945 - 2.4525 * 0.0598527 = 0.587156 m
    #   t_r = v1 / a = 1.8 / 0.6 = 3.0 s,  x_r = v1^2 / (2 a) = 3.24 / 1.2 = 2.7 m
    s = T.slide_then_roll(3.0, PARAMS, 0.5, 0.6, 9.81, resist_while_sliding=False)
    assert s.slide_time == pytest.approx(0.244648, abs=1e-6)
    assert s.roll_speed == pytest.approx(1.8, abs=1e-12)
    assert s.slide_distance == pytest.approx(0.587156, abs=1e-6)
    assert s.roll_time == pytest.approx(3.0, abs=1e-12)
    assert s.roll_distance == pytest.approx(2.7, abs=1e-12)
    assert s.stopping_distance == pytest.approx(3.287156, abs=1e-6)


def test_slide_then_roll_matches_hand_computation_with_slide_torque():
    # mu_r / r = (5/3) 0.6 / 9.81 = 0.101937
    #   t_s = v0 / (g (mu + (mu - mu_r/r)/kappa)) = 3 / (9.81 (0.5 + 0.398063 * 1.5))
    #       = 3 / (9.81 * 1.097095) = 3 / 10.762500 = 0.278746 s
    #   v1  = 3 - 4.905 * 0.278746 = 1.632753 m/s (= 0.544 v0)
    #   x_s = 3 * 0.278746 - 2.4525 * 0.077699 = 0.836237 - 0.190557 = 0.645680 m
    #   x_r = 1.632753^2 / 1.2 = 2.665882 / 1.2 = 2.221568 m;  total 2.867247 m
    #   stop time t_s + v1/a = 3.000 s = L0 / (mu_r m g) = v0 / ((1 + kappa) a) = 3 / 1.0
    s = T.slide_then_roll(3.0, PARAMS, 0.5, 0.6, 9.81)
    assert s.slide_time == pytest.approx(0.278746, abs=1e-6)
    assert s.roll_speed == pytest.approx(1.632753, abs=1e-6)
    assert s.slide_distance == pytest.approx(0.645680, abs=1e-6)
    assert s.roll_distance == pytest.approx(2.221568, abs=1e-6)
    assert s.stop_time == pytest.approx(3.0, abs=1e-12)
    assert T.stopping_distance(3.0, PARAMS, 0.5, 0.6) == pytest.approx(2.867247, abs=1e-6)


def test_closed_form_rejects_bad_input():
    with pytest.raises(SpecError):
        T.slide_then_roll(-1.0, PARAMS)
    with pytest.raises(SpecError):
        T.slide_then_roll(3.0, PARAMS, mu_slide=0.1, decel_roll=0.6)  # 0.6 > 0.1 g / (5/3)


# ------------------------------------------------------------------ MJCF and MjSpec
def test_spec_and_xml_give_the_same_ball():
    from_xml = mujoco.MjModel.from_xml_string(B.ball_scene_xml(PARAMS))
    spec = mujoco.MjSpec()
    floor = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                    size=[10, 10, 0.1])
    assert floor is not None
    assert B.add_ball(spec, PARAMS, (0.0, 0.0, 0.11)) == "ball"
    with pytest.raises(SpecError):
        B.add_ball(spec, PARAMS, (1.0, 0.0, 0.11))  # the name is taken
    from_spec = spec.compile()
    for model in (from_xml, from_spec):
        body, geom = model.body("ball"), model.geom("ball")
        assert body.mass[0] == pytest.approx(0.43)
        assert body.inertia == pytest.approx([PARAMS.inertia] * 3)
        assert geom.size[0] == pytest.approx(0.11)
        assert geom.solref == pytest.approx(PARAMS.solref)
        assert geom.solimp == pytest.approx(PARAMS.solimp)
        assert geom.friction[0] == pytest.approx(0.5)
        assert (int(geom.priority[0]), int(geom.condim[0])) == (1, 3)
        assert model.jnt_type[model.joint("ball_free").id] == mujoco.mjtJoint.mjJNT_FREE


def test_turf_resistance_is_zero_in_the_air_and_mu_r_N_on_the_ground():
    model = mujoco.MjModel.from_xml_string(
        B.ball_scene_xml(PARAMS, pos=(0.0, 0.0, 0.5)))
    data = mujoco.MjData(model)
    turf = B.TurfResistance(model, PARAMS)
    data.qvel[3:6] = (0.0, 10.0, 0.0)
    mujoco.mj_forward(model, data)
    assert np.all(turf.torque(data) == 0.0)
    # resting on the floor (settled), rolling about +y: torque -mu_r N along y
    model = mujoco.MjModel.from_xml_string(B.ball_scene_xml(PARAMS))
    data = mujoco.MjData(model)
    turf = B.TurfResistance(model, PARAMS)
    for _ in range(300):
        mujoco.mj_step(model, data)
    data.qvel[:] = 0.0
    data.qvel[4] = 10.0
    mujoco.mj_forward(model, data)
    force = np.zeros(6)
    mujoco.mj_contactForce(model, data, 0, force)
    tau = turf.torque(data)
    assert tau[1] == pytest.approx(-PARAMS.rolling_resistance_length * force[0], rel=1e-9)
    assert tau[0] == pytest.approx(0.0, abs=1e-12)


# ------------------------------------------------------------------ MuJoCo physics
@pytest.mark.parametrize("timestep, tolerance", [(0.001, 0.025), (0.0005, 0.01)])
def test_drop_restitution(timestep, tolerance):
    drop = B.measure_restitution(PARAMS, drop_height=1.0, timestep=timestep)
    assert drop.warnings == {}
    assert drop.contact_steps >= 0.008 / timestep  # the 10 ms contact is resolved in steps
    for cor in (drop.cor_velocity, drop.cor_height):
        assert 0.76 <= cor <= 0.91  # FIFA range (2 m on steel: 1.15-1.65 m rebound)
        assert cor == pytest.approx(PARAMS.restitution, abs=tolerance)
    # the single drop scatters with where touch-down falls within a step; the mean does not
    mean = np.mean([B.measure_restitution(PARAMS, h, timestep).cor_height
                    for h in np.linspace(0.9, 1.1, 5)])
    assert mean == pytest.approx(PARAMS.restitution, abs=0.01)


def test_fifa_drop_from_two_metres():
    drop = B.measure_restitution(PARAMS, drop_height=2.0, timestep=0.0005)
    assert drop.warnings == {}
    assert 1.15 <= drop.rebound_height <= 1.65


@pytest.fixture(scope="module")
def launches():
    return {dt: B.measure_roll(PARAMS, v0=3.0, timestep=dt) for dt in TIMESTEPS}


@pytest.mark.parametrize("timestep", TIMESTEPS)
def test_launch_stops_where_the_closed_form_says(launches, timestep):
    run = launches[timestep]
    closed = T.slide_then_roll(3.0, PARAMS)
    assert run.warnings == {}
    assert run.distance == pytest.approx(closed.stopping_distance, rel=0.05)
    assert run.roll_speed == pytest.approx(closed.roll_speed, rel=0.02)
    assert run.stop_time == pytest.approx(closed.stop_time, rel=0.05)
    assert run.max_hop < 0.002  # contact chatter while sliding stays below 2 mm


def test_launch_with_pyramidal_cone():
    run = B.measure_roll(PARAMS, v0=3.0, timestep=0.001, cone="pyramidal")
    assert run.warnings == {}
    assert run.distance == pytest.approx(T.stopping_distance(3.0, PARAMS), rel=0.05)


@pytest.mark.parametrize("timestep", TIMESTEPS)
def test_spin_up_is_three_fifths_without_rolling_torque(timestep):
    run = B.measure_roll(PARAMS, v0=3.0, timestep=timestep, resistance=False, max_time=0.6)
    assert run.warnings == {}
    assert run.roll_speed == pytest.approx(0.6 * 3.0, rel=0.005)


def test_stopping_distance_is_timestep_insensitive(launches):
    coarse, fine = launches[0.001].distance, launches[0.0005].distance
    assert abs(coarse - fine) / fine < 0.02
