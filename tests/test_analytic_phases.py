"""Tests of kickverify.analytic.phases: eqs (1)-(10) of Ficht & Behnke (2024), §II.

Hand values use the spec r_b = 0.11 m, x_b = 0.2 m, z_h = 0.6 m, ω_k = 3 rad/s, τ_h = 50 N·m,
I_l = 0.6 kg·m² (DEFAULT, an "on the way" kick) and the same geometry with ω_k = 5 rad/s,
τ_h = 30 N·m (SWING_UP). The arithmetic is written out next to each literal.
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from kickverify.analytic import (
    DEFAULT_THETA_EXT,
    PHASE_LABELS,
    PhasePlan,
    knee_modifier,
    plan_phases,
    theta_kick_contact,
    theta_kick_paper,
)
from kickverify.errors import SpecError

GEOMETRY = dict(ball_radius=0.11, ball_distance=0.2, hip_height=0.6)
DEFAULT = dict(GEOMETRY, omega_kick=3.0, torque_hip=50.0, inertia_leg=0.6)
SWING_UP = dict(GEOMETRY, omega_kick=5.0, torque_hip=30.0, inertia_leg=0.6)

# θ_k, exact contact (h_c = r_b): pivot P = (0, h_c + L) = (0, 0.6), ball centre c = (0.2, 0.11)
#   L = 0.6 - 0.11 = 0.49;  d² = 0.2² + 0.49² = 0.04 + 0.2401 = 0.2801,  d = 0.529244745
#   φ = atan2(0.2, 0.49) = 0.387523806
#   cos β = (L² + d² - r_b²) / (2 L d) = (0.2401 + 0.2801 - 0.0121) / (0.98 · 0.529244745)
#         = 0.5081 / 0.518659850 = 0.979640124,  β = 0.202135304
#   θ_k = φ - β = 0.185388502
THETA_KICK = 0.185388502
# eq (1) reading: atan2(x_b - r_b, z_h - r_b) = atan2(0.09, 0.49) = 0.181648830
THETA_KICK_PAPER = 0.181648830
# at θ_paper the contact point is p = (0.49 sin θ, 0.11 + 0.49 (1 - cos θ)) = (0.088519245, 0.118061889)
# and |p - c| - r_b = 0.001771878 m short of the ball
GAP_PAPER = 0.001771878


def state_at_end(plan: PhasePlan, i: int):
    """θ, ω at the end of segment i by its own equation of motion."""
    dt = plan.segment_times[i + 1] - plan.segment_times[i]
    a = plan.segment_alpha[i]
    w = plan.segment_omega[i]
    return plan.segment_theta[i] + w * dt + 0.5 * a * dt * dt, w + a * dt


def contact_point(plan: PhasePlan, theta: float):
    x_o, z_o = plan.foot_offsets(theta)
    return x_o, plan.contact_height + z_o


def distance_to_ball_surface(plan: PhasePlan, theta: float) -> float:
    x, z = contact_point(plan, theta)
    return math.hypot(x - plan.ball_distance, z - plan.ball_radius) - plan.ball_radius


def check_identities(plan: PhasePlan):
    """The identities every plan must satisfy (used by hand-value and property tests)."""
    n = len(plan.segment_alpha)
    # 1e-12, unless the float resolution of the time axis is coarser: a time known to
    # ulp(t_k) leaves a velocity defect of α_k·ulp(t_k) (reached only for extreme specs, e.g.
    # α_k = 3000 rad/s² with t_k ≈ 1 s; for the hand-value specs tol = 1e-12)
    tol = max(1e-12, 16 * plan.alpha_kick * math.ulp(plan.t_kick))
    assert len(plan.segment_times) == n + 1
    assert plan.segment_times[0] == 0.0 and plan.segment_times[-1] == plan.t_kick
    assert all(b > a for a, b in zip(plan.segment_times, plan.segment_times[1:]))
    assert all(b >= a for a, b in zip(plan.phase_boundaries, plan.phase_boundaries[1:]))
    # starts at rest at 0
    assert plan.segment_theta[0] == 0.0 and plan.segment_omega[0] == 0.0
    assert plan.sample(0.0)[:2] == (0.0, 0.0)
    # continuity of θ and ω at every segment boundary (phase boundaries are among them)
    for i in range(n - 1):
        theta_end, omega_end = state_at_end(plan, i)
        assert theta_end == pytest.approx(plan.segment_theta[i + 1], abs=tol)
        assert omega_end == pytest.approx(plan.segment_omega[i + 1], abs=tol)
        theta_s, omega_s, _ = plan.sample(plan.segment_times[i + 1])
        assert theta_s == pytest.approx(theta_end, abs=tol)
        assert omega_s == pytest.approx(omega_end, abs=tol)
    assert all(b in plan.segment_times for b in plan.phase_boundaries)
    # ends at rest at 0, at t_k
    theta_end, omega_end = state_at_end(plan, n - 1)
    assert theta_end == pytest.approx(0.0, abs=tol)
    assert omega_end == pytest.approx(0.0, abs=tol)
    assert plan.sample(plan.t_kick) == (0.0, 0.0, 0.0)
    # |α| ≤ α_k
    assert max(abs(a) for a in plan.segment_alpha) <= plan.alpha_kick * (1 + 1e-12)
    # θ = θ_k, ω = ω_k at the impact, the end of the swing
    last_swing = max(i for i, phase in enumerate(plan.segment_phase) if phase == "swing")
    assert plan.segment_times[last_swing + 1] == plan.t_impact
    theta_i, omega_i = state_at_end(plan, last_swing)
    assert theta_i == pytest.approx(plan.theta_kick, abs=tol)
    assert omega_i == pytest.approx(plan.omega_kick, abs=tol)
    theta_s, omega_s, _ = plan.sample(plan.t_impact)
    assert theta_s == pytest.approx(plan.theta_kick, abs=tol)
    assert omega_s == pytest.approx(plan.omega_kick, abs=tol)
    # eqs (2)-(9)
    assert plan.alpha_kick == pytest.approx(plan.torque_hip / plan.inertia_leg, rel=1e-15)
    assert plan.t_accelerate == pytest.approx(plan.omega_kick / plan.alpha_kick, rel=1e-14)
    assert plan.theta_swing == pytest.approx(plan.omega_kick ** 2 / (2 * plan.alpha_kick),
                                             rel=1e-14)
    assert plan.theta_pre == pytest.approx(plan.theta_kick - plan.theta_swing, abs=1e-14)
    assert plan.theta_ret == pytest.approx(plan.theta_kick + plan.theta_ext, abs=1e-14)
    assert plan.t_ext == pytest.approx(plan.theta_ext / plan.omega_kick, rel=1e-14, abs=1e-300)
    assert plan.theta_post == pytest.approx(plan.theta_ret + plan.theta_swing, abs=1e-14)
    assert plan.t_return == pytest.approx(
        plan.t_accelerate + 2 * math.sqrt(plan.theta_post / plan.alpha_kick), rel=1e-14)
    assert plan.t_kick == pytest.approx(plan.t_pre + plan.t_swing + plan.t_ext + plan.t_return,
                                        rel=1e-14)
    assert plan.f_gait == pytest.approx(1 / plan.t_kick, rel=1e-15)
    assert plan.phase_boundaries[1] == pytest.approx(plan.t_pre, rel=1e-14, abs=0)
    assert plan.t_impact == pytest.approx(plan.t_pre + plan.t_swing, rel=1e-14)
    # prepare case
    if plan.prepare_case == "swing-up":
        assert plan.theta_pre < 0
        assert plan.t_pre == pytest.approx(2 * math.sqrt(-plan.theta_pre / plan.alpha_kick),
                                           rel=1e-14)
        theta_p, omega_p, _ = plan.sample(plan.t_pre)
        assert theta_p == pytest.approx(plan.theta_pre, abs=tol)
        assert omega_p == pytest.approx(0.0, abs=tol)
    else:
        assert plan.theta_pre >= 0 and plan.t_pre == 0.0
        assert plan.prepare_case == plan.on_the_way
    # θ on a dense grid: never below min(θ_pre, 0) nor above θ_post; the same as sample()
    t = np.linspace(-0.01, plan.t_kick + 0.01, 2001)
    theta, omega, alpha = plan.sample_array(t)
    assert theta.min() >= min(plan.theta_pre, 0.0) - 1e-12
    assert theta.max() <= plan.theta_post + 1e-12
    assert np.all(np.abs(alpha) <= plan.alpha_kick * (1 + 1e-12))
    for k in range(0, len(t), 97):
        assert plan.sample(float(t[k])) == pytest.approx(
            (theta[k], omega[k], alpha[k]), abs=1e-13)
    # contact point on the ball's surface at θ_k, outside it before
    assert distance_to_ball_surface(plan, plan.theta_kick) == pytest.approx(0.0, abs=1e-12)
    for th in np.linspace(0.0, plan.theta_kick, 50)[:-1]:
        assert distance_to_ball_surface(plan, float(th)) > 0.0


# ---------------------------------------------------------------------------------------------
# eq (1)
# ---------------------------------------------------------------------------------------------

def test_theta_kick_paper_hand_value():
    # atan2(x_b - r_b, z_h - r_b) = atan2(0.09, 0.49) = 0.181648830 rad
    assert theta_kick_paper(**GEOMETRY) == pytest.approx(THETA_KICK_PAPER, abs=1e-9)
    # the printed argument order would give atan2(0.49, 0.09) = 1.389147 rad and, by eq (10),
    # a foot raised by 0.49 (1 - cos 1.389147) = 0.4012 m: not what the function returns
    assert theta_kick_paper(**GEOMETRY) < 0.5


def test_theta_kick_contact_hand_value():
    assert theta_kick_contact(**GEOMETRY) == pytest.approx(THETA_KICK, abs=1e-9)
    # the default contact height is the ball radius
    assert theta_kick_contact(**GEOMETRY, contact_height=0.11) == theta_kick_contact(**GEOMETRY)


def test_theta_kick_contact_height_hand_value():
    # h_c = 0.05: pivot 0.05 + 0.49 = 0.54 m high, 0.54 - 0.11 = 0.43 m above the ball centre
    #   d² = 0.2² + 0.43² = 0.04 + 0.1849 = 0.2249, d = 0.474236228
    #   φ = atan2(0.2, 0.43) = 0.435353275
    #   cos β = (0.2401 + 0.2249 - 0.0121) / (0.98 · 0.474236228) = 0.4529 / 0.464751503
    #         = 0.974499268, β = 0.226317725
    #   θ_k = 0.435353275 - 0.226317725 = 0.209035551
    assert theta_kick_contact(**GEOMETRY, contact_height=0.05) == pytest.approx(0.209035551,
                                                                                abs=1e-9)


def test_contact_point_on_ball_at_theta_kick():
    plan = plan_phases(**DEFAULT)
    assert distance_to_ball_surface(plan, plan.theta_kick) == pytest.approx(0.0, abs=1e-12)
    x, z = contact_point(plan, plan.theta_kick)
    # by hand: (0.49 sin 0.185388502, 0.11 + 0.49 (1 - cos 0.185388502))
    #        = (0.49·0.184328393, 0.11 + 0.49·0.017135287) = (0.090321, 0.118396)
    # check: (0.2 - 0.090321)² + (0.118396 - 0.11)² = 0.0120295 + 0.0000705 = 0.0121 = r_b²
    assert (x, z) == pytest.approx((0.090321, 0.118396), abs=1e-6)


def test_contact_agrees_with_bisection():
    # independent check: bisection on the distance along the eq-(10) circle
    for hc in (0.0, 0.05, 0.11, 0.15):
        plan = plan_phases(**DEFAULT, contact_height=hc)
        lo, hi = 0.0, plan.theta_kick * 1.0000001
        assert distance_to_ball_surface(plan, hi) < 0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if distance_to_ball_surface(plan, mid) > 0:
                lo = mid
            else:
                hi = mid
        assert plan.theta_kick == pytest.approx(lo, abs=1e-12)


def test_paper_reading_differs_by_order_of_gap():
    plan = plan_phases(**DEFAULT)
    assert plan.theta_kick_paper == pytest.approx(THETA_KICK_PAPER, abs=1e-9)
    gap = distance_to_ball_surface(plan, plan.theta_kick_paper)
    assert gap == pytest.approx(GAP_PAPER, abs=1e-9)         # 1.77 mm short of the ball
    # θ_k - θ_paper = 0.185388502 - 0.181648830 = 0.003739672 rad
    difference = plan.theta_kick - plan.theta_kick_paper
    assert difference == pytest.approx(0.003739672, abs=1e-9)
    # O(gap): gap / L = 0.001771878 / 0.49 = 0.003616078 rad; the ratio is 1.034
    assert 1.0 < difference / (gap / plan.leg_length) < 1.1


def test_unreachable_ball():
    # reach with h_c = r_b: x_b ≤ sqrt((L + r_b)² - L²) = sqrt(0.36 - 0.2401) = 0.346266 m
    theta_kick_contact(0.11, 0.346, 0.6)
    with pytest.raises(SpecError, match=r"unreachable.*ball_distance <= 0.3463"):
        theta_kick_contact(0.11, 0.347, 0.6)
    with pytest.raises(SpecError, match="unreachable"):
        plan_phases(**dict(DEFAULT, ball_distance=0.5))
    # contact point 0.4 m high: the circle's pivot is 0.89 m high, 0.78 m above the ball
    # centre; d = sqrt(0.04 + 0.6084) = 0.8052 > L + r_b = 0.6 for every x_b
    with pytest.raises(SpecError, match="lower contact_height"):
        plan_phases(**DEFAULT, contact_height=0.4)


# ---------------------------------------------------------------------------------------------
# eqs (2)-(9), hand values
# ---------------------------------------------------------------------------------------------

def test_default_reduce_acceleration_hand_values():
    plan = plan_phases(**DEFAULT)
    assert plan.leg_length == pytest.approx(0.49, abs=1e-15)             # 0.6 - 0.11
    assert plan.theta_kick == pytest.approx(THETA_KICK, abs=1e-9)
    assert plan.alpha_kick == pytest.approx(83.333333333, abs=1e-8)      # eq 4: 50 / 0.6
    assert plan.t_accelerate == pytest.approx(0.036, abs=1e-15)          # eq 2: 3 / 83.333
    assert plan.theta_swing == pytest.approx(0.054, abs=1e-15)           # eq 3: ½·83.333·0.036²
    assert plan.theta_pre == pytest.approx(0.131388502, abs=1e-9)        # eq 3: 0.185389 - 0.054
    assert plan.prepare_case == "reduce-acceleration"                    # θ_pre ≥ 0: on the way
    assert plan.t_pre == 0.0
    assert plan.theta_swing_start == 0.0
    assert plan.alpha_swing == pytest.approx(24.273350041, abs=1e-8)     # 3² / (2·0.185388502)
    assert plan.t_swing == pytest.approx(0.123592335, abs=1e-9)          # 2·0.185388502 / 3
    assert plan.continue_by == "angle"
    assert plan.theta_ext == DEFAULT_THETA_EXT == 0.1
    assert plan.t_ext == pytest.approx(0.033333333, abs=1e-9)            # eq 6: 0.1 / 3
    assert plan.theta_ret == pytest.approx(0.285388502, abs=1e-9)        # eq 6: 0.185389 + 0.1
    assert plan.theta_post == pytest.approx(0.339388502, abs=1e-9)       # eq 7: 0.285389 + 0.054
    # eq 8: 0.036 + 2 sqrt(0.339388502 / 83.333333) = 0.036 + 2 sqrt(0.004072662)
    #     = 0.036 + 2·0.063817412 = 0.163634823
    assert plan.t_return == pytest.approx(0.163634823, abs=1e-9)
    # eq 9: 0 + 0.123592335 + 0.033333333 + 0.163634823 = 0.320560491 s, f_g = 3.119536 Hz
    assert plan.t_kick == pytest.approx(0.320560491, abs=1e-9)
    assert plan.f_gait == pytest.approx(3.119536, abs=1e-6)
    assert plan.t_impact == pytest.approx(0.123592335, abs=1e-9)
    # segments: swing at the reduced α, continue, then -α_k (brake), -α_k, +α_k
    assert plan.segment_phase == ("swing", "continue", "return", "return", "return")
    assert plan.segment_alpha == pytest.approx((24.273350041, 0.0, -83.333333333,
                                                -83.333333333, 83.333333333), abs=1e-8)
    # return: brake 0.036 s to θ_post, then 0.063817412 s each half, through θ_post/2 = 0.169694
    assert plan.segment_theta[3:] == pytest.approx((0.339388502, 0.169694251), abs=1e-9)
    # ω at θ_post/2: -sqrt(θ_post α_k) = -sqrt(0.339388502·83.333) = -5.318118 rad/s
    assert plan.segment_omega[4] == pytest.approx(-5.318118, abs=1e-6)
    check_identities(plan)


def test_default_accelerate_then_coast_hand_values():
    plan = plan_phases(**DEFAULT, on_the_way="accelerate-then-coast")
    assert plan.prepare_case == "accelerate-then-coast"
    assert plan.t_pre == 0.0
    assert plan.alpha_swing == pytest.approx(83.333333333, abs=1e-8)
    # α_k for 0.036 s to θ_sw = 0.054, then coast (0.185388502 - 0.054) / 3 = 0.043796167 s
    assert plan.t_swing == pytest.approx(0.079796167, abs=1e-9)
    assert plan.segment_phase[:2] == ("swing", "swing")
    assert plan.segment_times[1] == pytest.approx(0.036, abs=1e-15)
    assert plan.segment_theta[1] == pytest.approx(0.054, abs=1e-15)
    assert plan.segment_omega[1] == pytest.approx(3.0, abs=1e-14)
    assert plan.segment_alpha[1] == 0.0
    # eq 9: 0.079796167 + 0.033333333 + 0.163634823 = 0.276764323 s, f_g = 3.613182 Hz
    assert plan.t_kick == pytest.approx(0.276764323, abs=1e-9)
    assert plan.f_gait == pytest.approx(3.613182, abs=1e-6)
    # the return is the same as in the reduce-acceleration case
    assert plan.t_return == pytest.approx(0.163634823, abs=1e-9)
    check_identities(plan)


def test_swing_up_hand_values():
    plan = plan_phases(**SWING_UP)
    assert plan.alpha_kick == pytest.approx(50.0, abs=1e-12)             # eq 4: 30 / 0.6
    assert plan.t_accelerate == pytest.approx(0.1, abs=1e-15)            # eq 2: 5 / 50
    assert plan.theta_swing == pytest.approx(0.25, abs=1e-15)            # eq 3: ½·50·0.1²
    assert plan.theta_pre == pytest.approx(-0.064611498, abs=1e-9)       # 0.185389 - 0.25
    assert plan.prepare_case == "swing-up"
    assert plan.theta_swing_start == plan.theta_pre
    # eq 5: 2 sqrt(0.064611498 / 50) = 2·0.035947601 = 0.071895201 s
    assert plan.t_pre == pytest.approx(0.071895201, abs=1e-9)
    assert plan.t_swing == pytest.approx(0.1, abs=1e-15)
    assert plan.t_ext == pytest.approx(0.02, abs=1e-15)                  # eq 6: 0.1 / 5
    assert plan.theta_post == pytest.approx(0.535388502, abs=1e-9)       # eq 7: 0.285389 + 0.25
    # eq 8: 0.1 + 2 sqrt(0.535388502 / 50) = 0.1 + 2·0.103478355 = 0.306956710
    assert plan.t_return == pytest.approx(0.306956710, abs=1e-9)
    # eq 9: 0.071895201 + 0.1 + 0.02 + 0.306956710 = 0.498851911 s, f_g = 2.004603 Hz
    assert plan.t_kick == pytest.approx(0.498851911, abs=1e-9)
    assert plan.f_gait == pytest.approx(2.004603, abs=1e-6)
    assert plan.t_impact == pytest.approx(0.171895201, abs=1e-9)
    # prepare: -α_k to θ_pre/2 = -0.032305749 at t = 0.035947601 with
    # ω = -sqrt(0.064611498·50) = -1.797380 rad/s, then +α_k to stop at θ_pre
    assert plan.segment_phase[:3] == ("prepare", "prepare", "swing")
    assert plan.segment_alpha[:3] == pytest.approx((-50.0, 50.0, 50.0), abs=1e-12)
    assert plan.segment_times[1] == pytest.approx(0.035947601, abs=1e-9)
    assert plan.segment_theta[1] == pytest.approx(-0.032305749, abs=1e-9)
    assert plan.segment_omega[1] == pytest.approx(-1.797380, abs=1e-6)
    assert plan.sample(plan.t_pre / 2) == pytest.approx((-0.032305749, -1.797380, 50.0), abs=1e-6)
    check_identities(plan)


def test_on_the_way_boundary_case_agrees():
    # θ_pre = 0 exactly: both on-the-way options equal the swing at α_k from rest at 0
    theta_k = theta_kick_contact(**GEOMETRY)
    omega = 3.0
    torque = omega ** 2 / (2 * theta_k) * 0.6            # α_k = ω²/(2θ_k) so that θ_sw = θ_k
    a = plan_phases(**GEOMETRY, omega_kick=omega, torque_hip=torque, inertia_leg=0.6)
    b = plan_phases(**GEOMETRY, omega_kick=omega, torque_hip=torque, inertia_leg=0.6,
                    on_the_way="accelerate-then-coast")
    assert abs(a.theta_pre) < 1e-15
    assert a.t_kick == pytest.approx(b.t_kick, rel=1e-12)
    assert a.alpha_swing == pytest.approx(a.alpha_kick, rel=1e-12)
    check_identities(a)
    check_identities(b)


def test_continue_by_time():
    plan = plan_phases(**DEFAULT, t_ext=0.05)
    assert plan.continue_by == "time"
    assert plan.t_ext == 0.05
    assert plan.theta_ext == pytest.approx(0.15, abs=1e-15)              # 3 · 0.05
    assert plan.theta_ret == pytest.approx(0.335388502, abs=1e-9)        # 0.185389 + 0.15
    by_angle = plan_phases(**DEFAULT, theta_ext=0.15)
    assert by_angle.continue_by == "angle"
    assert by_angle.t_kick == pytest.approx(plan.t_kick, rel=1e-14)
    check_identities(plan)


def test_zero_extension():
    plan = plan_phases(**SWING_UP, theta_ext=0.0)
    assert plan.t_ext == 0.0 and "continue" not in plan.segment_phase
    assert plan.phase_boundaries[2] == plan.phase_boundaries[3]
    assert plan.phase_at(plan.t_impact) == "return"                     # later phase at a tie
    check_identities(plan)
    check_identities(plan_phases(**DEFAULT, t_ext=0.0))


# ---------------------------------------------------------------------------------------------
# sampling, phases, foot offsets
# ---------------------------------------------------------------------------------------------

def test_rest_outside_the_kick():
    plan = plan_phases(**SWING_UP)
    for t in (-1.0, -1e-12, plan.t_kick, plan.t_kick + 1.0):
        assert plan.sample(t) == (0.0, 0.0, 0.0)
    theta, omega, alpha = plan.sample_array(np.array([-1.0, plan.t_kick, 5.0]))
    assert not theta.any() and not omega.any() and not alpha.any()
    with pytest.raises(ValueError):
        plan.sample(float("nan"))
    assert np.isnan(plan.sample_array(np.array([np.nan]))[0][0])


def test_sample_array_shapes_and_scalar():
    plan = plan_phases(**DEFAULT)
    grid = np.linspace(0, plan.t_kick, 12).reshape(3, 4)
    theta, omega, alpha = plan.sample_array(grid)
    assert theta.shape == omega.shape == alpha.shape == (3, 4)
    theta0, omega0, alpha0 = plan.sample_array(plan.t_impact)
    assert float(theta0) == pytest.approx(plan.theta_kick, abs=1e-12)


def test_velocity_integrates_to_angle():
    plan = plan_phases(**SWING_UP)
    t = np.linspace(0.0, plan.t_kick, 200001)
    theta, omega, alpha = plan.sample_array(t)
    # trapezoid integral of ω equals θ; of α equals ω (α is piecewise constant)
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1]) * np.diff(t))))
    assert np.max(np.abs(integral - theta)) < 1e-9


def test_phase_at():
    plan = plan_phases(**SWING_UP)
    b = plan.phase_boundaries
    assert plan.phase_labels == PHASE_LABELS == ("prepare", "swing", "continue", "return")
    assert plan.phase_at(0.0) == "prepare"
    assert plan.phase_at(0.5 * (b[0] + b[1])) == "prepare"
    assert plan.phase_at(b[1]) == "swing"
    assert plan.phase_at(0.5 * (b[2] + b[3])) == "continue"
    assert plan.phase_at(b[3]) == "return"
    assert plan.phase_at(plan.t_kick) == "return"
    for t0, label in zip(plan.segment_times, plan.segment_phase):
        assert plan.phase_at(t0) == label
    with pytest.raises(ValueError):
        plan.phase_at(-0.001)
    with pytest.raises(ValueError):
        plan.phase_at(plan.t_kick + 0.001)
    # no prepare phase on the way: t = 0 is already the swing
    assert plan_phases(**DEFAULT).phase_at(0.0) == "swing"


def test_foot_offsets_eq10():
    plan = plan_phases(**DEFAULT)
    # θ = 0.3: x_o = 0.49 sin 0.3 = 0.49·0.295520 = 0.144805,
    #         z_o = 0.49 (1 - cos 0.3) = 0.49·0.044664 = 0.021885
    assert plan.foot_offsets(0.3) == pytest.approx((0.144805, 0.021885), abs=1e-6)
    assert plan.foot_offsets(0.0) == (0.0, 0.0)
    x, z = plan.foot_offsets(np.array([0.0, 0.3]))
    assert x == pytest.approx([0.0, 0.144805], abs=1e-6)
    assert z == pytest.approx([0.0, 0.021885], abs=1e-6)


# ---------------------------------------------------------------------------------------------
# knee modifier
# ---------------------------------------------------------------------------------------------

def test_knee_modifier_off_by_default():
    plan = plan_phases(**SWING_UP)
    for th in (plan.theta_pre, -0.01, 0.0, 0.1, plan.theta_kick, plan.theta_post):
        assert knee_modifier(th, plan.theta_pre, plan.theta_kick, plan.theta_post) == 0.0


def test_knee_modifier_values_and_zeros():
    plan = plan_phases(**SWING_UP)
    kw = dict(theta_pre=plan.theta_pre, theta_kick=plan.theta_kick, theta_post=plan.theta_post,
              flex_amplitude=0.4, follow_amplitude=0.2)
    assert knee_modifier(0.0, **kw) == 0.0
    assert knee_modifier(plan.theta_kick, **kw) == 0.0
    assert knee_modifier(0.5 * plan.theta_kick, **kw) == 0.0
    assert knee_modifier(plan.theta_pre, **kw) == pytest.approx(0.4, abs=1e-15)
    assert knee_modifier(plan.theta_post, **kw) == pytest.approx(0.2, abs=1e-15)
    # half-way: S(½) = 3/4 - 2/8 = ½
    assert knee_modifier(0.5 * plan.theta_pre, **kw) == pytest.approx(0.2, abs=1e-15)
    mid = 0.5 * (plan.theta_kick + plan.theta_post)
    assert knee_modifier(mid, **kw) == pytest.approx(0.1, abs=1e-15)
    arr = np.array([plan.theta_pre, 0.5 * plan.theta_pre, 0.0, plan.theta_kick, mid])
    assert knee_modifier(arr, **kw) == pytest.approx([0.4, 0.2, 0.0, 0.0, 0.1], abs=1e-15)
    assert plan.knee_offset(plan.theta_pre, 0.4) == pytest.approx(0.4, abs=1e-15)
    # on the way (θ_pre ≥ 0) there is no swing-up: the backswing lobe is inactive
    otw = plan_phases(**DEFAULT)
    assert otw.knee_offset(-0.05, 0.4) == 0.0


def test_knee_modifier_c1_in_theta_and_time():
    plan = plan_phases(**SWING_UP)
    amp = dict(flex_amplitude=0.4, follow_amplitude=0.2)
    h = 1e-7
    # C¹ in θ: one-sided slopes agree at the lobe ends (all zero there)
    for th in (plan.theta_pre, 0.0, plan.theta_kick, plan.theta_post):
        right = (plan.knee_offset(th + h, **amp) - plan.knee_offset(th, **amp)) / h
        left = (plan.knee_offset(th, **amp) - plan.knee_offset(th - h, **amp)) / h
        assert abs(right) < 1e-4 and abs(left) < 1e-4
    # C¹ in time along the kick: one-sided time derivatives agree everywhere on a grid
    t = np.linspace(h, plan.t_kick - h, 4001)
    t = np.concatenate((t, np.array(plan.segment_times[1:-1])))
    knee = lambda tt: plan.knee_offset(plan.sample_array(tt)[0], **amp)  # noqa: E731
    fwd = (knee(t + h) - knee(t)) / h
    bwd = (knee(t) - knee(t - h)) / h
    # second derivative is bounded by |Δ''| ω² + |Δ'| |α| ≲ 6·0.4/0.0646²·25 + 1.5·0.4/0.0646·50
    # ≈ 14800 rad/s², so a continuous slope gives |fwd - bwd| ≲ 14800·1e-7 = 1.5e-3
    assert np.max(np.abs(fwd - bwd)) < 5e-3
    assert knee(np.array([0.0, plan.t_impact, plan.t_kick])) == pytest.approx([0, 0, 0],
                                                                              abs=1e-12)


def test_knee_modifier_invalid():
    with pytest.raises(SpecError, match="theta_post"):
        knee_modifier(0.0, -0.1, 0.2, 0.1, 0.3)
    with pytest.raises(SpecError, match="flex_amplitude"):
        knee_modifier(0.0, -0.1, 0.2, 0.5, float("nan"))


# ---------------------------------------------------------------------------------------------
# invalid specs
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("change, name", [
    (dict(ball_distance=0.11), "ball_distance"),
    (dict(ball_distance=0.05), "ball_distance"),
    (dict(hip_height=0.11), "hip_height"),
    (dict(hip_height=0.0), "hip_height"),
    (dict(ball_radius=0.0), "ball_radius"),
    (dict(ball_radius=-0.1), "ball_radius"),
    (dict(omega_kick=0.0), "omega_kick"),
    (dict(omega_kick=-3.0), "omega_kick"),
    (dict(torque_hip=0.0), "torque_hip"),
    (dict(torque_hip=-1.0), "torque_hip"),
    (dict(inertia_leg=0.0), "inertia_leg"),
    (dict(inertia_leg=-0.6), "inertia_leg"),
    (dict(ball_radius=float("nan")), "ball_radius"),
    (dict(ball_distance=float("nan")), "ball_distance"),
    (dict(hip_height=float("nan")), "hip_height"),
    (dict(omega_kick=float("nan")), "omega_kick"),
    (dict(torque_hip=float("nan")), "torque_hip"),
    (dict(inertia_leg=float("nan")), "inertia_leg"),
    (dict(omega_kick=float("inf")), "omega_kick"),
    (dict(hip_height=float("inf")), "hip_height"),
    (dict(omega_kick="3"), "omega_kick"),
    (dict(theta_ext=-0.1), "theta_ext"),
    (dict(theta_ext=float("nan")), "theta_ext"),
    (dict(t_ext=-0.01), "t_ext"),
    (dict(t_ext=float("nan")), "t_ext"),
    (dict(theta_ext=0.1, t_ext=0.03), "theta_ext"),
    (dict(contact_height=-0.01), "contact_height"),
    (dict(contact_height=float("nan")), "contact_height"),
    (dict(on_the_way="coast"), "on_the_way"),
])
def test_invalid_spec_raises(change, name):
    with pytest.raises(SpecError, match=name) as info:
        plan_phases(**dict(DEFAULT, **change))
    message = str(info.value)
    assert "\n" not in message and ":" in message                      # one line, with a fix


def test_invalid_geometry_in_kick_angle_functions():
    with pytest.raises(SpecError, match="ball_distance"):
        theta_kick_paper(0.11, 0.1, 0.6)
    with pytest.raises(SpecError, match="hip_height"):
        theta_kick_contact(0.11, 0.2, 0.1)


def test_theta_range():
    # SWING_UP: θ_pre = -0.0646, θ_k = 0.1854, θ_post = 0.5354
    plan_phases(**SWING_UP, theta_range=(-1.0, 1.0))
    plan_phases(**SWING_UP, theta_range=(plan_phases(**SWING_UP).theta_pre, 0.54))
    with pytest.raises(SpecError, match="theta_pre"):
        plan_phases(**SWING_UP, theta_range=(-0.05, 1.0))
    with pytest.raises(SpecError, match="theta_kick"):
        plan_phases(**SWING_UP, theta_range=(-1.0, 0.1))
    with pytest.raises(SpecError, match="theta_post"):
        plan_phases(**SWING_UP, theta_range=(-1.0, 0.5))
    with pytest.raises(SpecError, match="nominal swing angle 0"):
        plan_phases(**SWING_UP, theta_range=(0.01, 1.0))
    with pytest.raises(SpecError, match="empty"):
        plan_phases(**SWING_UP, theta_range=(0.5, -0.5))
    with pytest.raises(SpecError, match="theta_range"):
        plan_phases(**SWING_UP, theta_range=(float("nan"), 1.0))
    with pytest.raises(SpecError, match="pair"):
        plan_phases(**SWING_UP, theta_range=1.0)
    # on the way θ_pre (0.131) is not visited: a range from 0 is fine
    plan_phases(**DEFAULT, theta_range=(0.0, 0.34))


def test_plan_is_frozen_and_deterministic():
    plan = plan_phases(**DEFAULT)
    with pytest.raises(AttributeError):
        plan.theta_kick = 0.0
    assert plan == plan_phases(**DEFAULT)


# ---------------------------------------------------------------------------------------------
# property tests
# ---------------------------------------------------------------------------------------------

@st.composite
def specs(draw):
    # humanoid-sized: balls 3-20 cm, hips up to 1.5 m, ω_k ≤ 20 rad/s, α_k ≤ 3000 rad/s²
    r_b = draw(st.floats(0.03, 0.2))
    z_h = draw(st.floats(r_b + 0.05, 1.5))
    h_c = draw(st.one_of(st.none(), st.floats(0.0, 1.5 * r_b)))
    hc = r_b if h_c is None else h_c
    length = z_h - r_b
    reach_sq = (length + r_b) ** 2 - (hc + length - r_b) ** 2
    assume(reach_sq > (1.02 * r_b) ** 2)
    x_b = r_b + draw(st.floats(0.01, 0.99)) * (math.sqrt(reach_sq) - r_b)
    spec = dict(ball_radius=r_b, ball_distance=x_b, hip_height=z_h, contact_height=h_c,
                omega_kick=draw(st.floats(0.5, 20.0)), torque_hip=draw(st.floats(1.0, 150.0)),
                inertia_leg=draw(st.floats(0.05, 3.0)),
                on_the_way=draw(st.sampled_from(["reduce-acceleration",
                                                 "accelerate-then-coast"])))
    # a leg swings less than a turn: θ_sw = ω_k² I_l / (2 τ_h) ≤ 2π (beyond it θ reaches hundreds of
    # rad and 1e-12 is below the float resolution of θ itself)
    assume(spec["omega_kick"] ** 2 * spec["inertia_leg"] / (2 * spec["torque_hip"]) <= 2 * math.pi)
    if draw(st.booleans()):
        spec["theta_ext"] = draw(st.floats(0.0, 0.5))
    else:
        spec["t_ext"] = draw(st.floats(0.0, 0.2))
    return spec


@settings(max_examples=300, deadline=None)
@given(specs())
def test_identities_hold_for_random_specs(spec):
    check_identities(plan_phases(**spec))


@settings(max_examples=200, deadline=None)
@given(specs(), st.floats(0.0, 1.0))
def test_sample_matches_sample_array(spec, u):
    plan = plan_phases(**spec)
    t = u * plan.t_kick
    theta, omega, alpha = plan.sample_array(np.array([t]))
    assert plan.sample(t) == pytest.approx((theta[0], omega[0], alpha[0]), abs=1e-13)
