"""The vehicle and tyre model: analytic values, signs, and the kernels against the oracle."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.simulation.tyre import MagicFormulaTyre, rig_force_curves
from mu_can.vehicle.kernels import (
    U_FZ,
    U_ROAD_WHEEL_ANGLE,
    U_SIZE,
    U_VX,
    U_VY,
    U_WHEEL_SPEED,
    U_YAW_RATE,
    dugoff_forces,
    measure_points,
    measure_points_scaled,
    mu_sensitivity,
    mu_sensitivity_scaled,
    vertical_loads,
    wheel_slip,
)
from mu_can.vehicle.parameters import (
    FL,
    FR,
    GRAVITY_MPS2,
    RL,
    RR,
    TyreParameters,
    VehicleParameters,
    pack_parameters,
)
from tests.oracles import vehicle_model as oracle

VEHICLE = VehicleParameters()
BENCH_TYRE = MagicFormulaTyre()
TYRE = TyreParameters()
P = pack_parameters(VEHICLE, TYRE)
CX = TYRE.longitudinal_stiffness_per_load
CY = TYRE.cornering_stiffness_per_load


def model_inputs(vx, vy, r, delta, wheel_speed, ax, ay):
    u = np.zeros(U_SIZE)
    u[U_VX], u[U_VY], u[U_YAW_RATE], u[U_ROAD_WHEEL_ANGLE] = vx, vy, r, delta
    u[U_WHEEL_SPEED : U_WHEEL_SPEED + 4] = wheel_speed
    u[U_FZ : U_FZ + 4] = vertical_loads(P, ax, ay)
    return u


# --- vertical loads (eq. 5) -------------------------------------------------------------


@given(st.floats(-12, 12), st.floats(-12, 12))
def test_vertical_loads_sum_to_weight(ax, ay):
    assert sum(vertical_loads(P, ax, ay)) == pytest.approx(VEHICLE.mass_kg * GRAVITY_MPS2)


def test_static_loads_split_by_cg_position():
    fz = vertical_loads(P, 0.0, 0.0)
    weight = VEHICLE.mass_kg * GRAVITY_MPS2
    front = weight * VEHICLE.cg_to_rear_axle_m / VEHICLE.wheelbase_m
    assert fz[FL] == pytest.approx(front / 2) and fz[FR] == pytest.approx(front / 2)
    assert fz[RL] + fz[RR] == pytest.approx(weight - front)


def test_left_turn_moves_load_to_outer_right_wheels():
    fz_straight = vertical_loads(P, 0.0, 0.0)
    fz = vertical_loads(P, 0.0, 5.0)  # left turn: a_y > 0
    assert fz[FR] > fz_straight[FR] > fz[FL]
    assert fz[RR] > fz_straight[RR] > fz[RL]
    transfer = VEHICLE.mass_kg * 5.0 * VEHICLE.cg_height_m / VEHICLE.track_front_m
    assert fz[FR] - fz[FL] == pytest.approx(
        2 * transfer * VEHICLE.cg_to_rear_axle_m / VEHICLE.wheelbase_m
    )


def test_roll_stiffness_share_splits_lateral_transfer():
    car = VehicleParameters(roll_stiffness_share_front=0.6)
    fz = vertical_loads(pack_parameters(car, TYRE), 0.0, 5.0)
    transfer = car.mass_kg * 5.0 * car.cg_height_m
    assert fz[FR] - fz[FL] == pytest.approx(2 * 0.6 * transfer / car.track_front_m)
    assert fz[RR] - fz[RL] == pytest.approx(2 * 0.4 * transfer / car.track_rear_m)
    assert sum(fz) == pytest.approx(car.mass_kg * GRAVITY_MPS2)


def test_braking_moves_load_forward():
    fz = vertical_loads(P, -6.0, 0.0)
    static = vertical_loads(P, 0.0, 0.0)
    assert fz[FL] > static[FL] and fz[RL] < static[RL]
    assert (fz[FL] + fz[FR]) - (static[FL] + static[FR]) == pytest.approx(
        VEHICLE.mass_kg * 6.0 * VEHICLE.cg_height_m / VEHICLE.wheelbase_m
    )


# --- slips (eqs. 6-8) ---------------------------------------------------------------------


def test_left_turn_slip_angle_signs():
    # steady left turn: r > 0, delta > 0, small vy; front tyres steer into the turn
    vx, r, delta = 15.0, 0.3, 0.06
    alphas = [wheel_slip(P, w, vx, -0.1, r, delta, vx)[0] for w in range(4)]
    assert alphas[FL] > 0 and alphas[FR] > 0  # front lateral force to the left
    assert alphas[RL] > 0 and alphas[RR] > 0  # rear: vy - b r < 0 -> alpha > 0
    # eq. 6 with the wheel's own y: the left (inner) wheel sees the lower speed
    a = VEHICLE.cg_to_front_axle_m
    expected_fl = delta - math.atan((-0.1 + a * r) / (vx - VEHICLE.track_front_m / 2 * r))
    assert alphas[FL] == pytest.approx(expected_fl)


def test_left_wheels_roll_slower_in_left_turn():
    vx, r = 15.0, 0.4
    # a free-rolling wheel has kappa = 0 at its own centre speed
    v_left = vx - VEHICLE.track_rear_m / 2 * r
    v_right = vx + VEHICLE.track_rear_m / 2 * r
    assert wheel_slip(P, RL, vx, 0.0, r, 0.0, v_left)[1] == pytest.approx(0.0, abs=1e-12)
    assert wheel_slip(P, RR, vx, 0.0, r, 0.0, v_right)[1] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("wheel_speed, sign", [(18.0, 1), (14.0, -1)])
def test_slip_ratio_sign_driving_and_braking(wheel_speed, sign):
    _, kappa = wheel_slip(P, RL, 16.0, 0.0, 0.0, 0.0, wheel_speed)
    assert np.sign(kappa) == sign
    assert kappa == pytest.approx((wheel_speed - 16.0) / max(wheel_speed, 16.0))
    fx, _ = dugoff_forces(0.9, 4000.0, 0.0, kappa, CX, CY, False)
    assert np.sign(fx) == sign  # driving force positive, braking negative


@given(st.floats(0, 60), st.floats(0, 60))
def test_slip_ratio_bounded(wheel_speed, vx):
    _, kappa = wheel_slip(P, FL, vx, 0.0, 0.0, 0.0, wheel_speed)
    assert -1.0 <= kappa <= 1.0 and math.isfinite(kappa)


# --- Dugoff (eqs. 2-4) --------------------------------------------------------------------


@pytest.mark.parametrize("kappa", [0.001, 0.005, -0.004])
def test_dugoff_linear_range_is_stiffness_times_slip(kappa):
    fz, mu = 4000.0, 0.9
    fx, fy = dugoff_forces(mu, fz, 0.0, kappa, CX, CY, False)
    s = abs(kappa)
    assert fx == pytest.approx(math.copysign(CX * fz * s / (1 - s), kappa), rel=1e-12)
    assert fy == 0.0
    fx, fy = dugoff_forces(mu, fz, 0.01, 0.0, CX, CY, False)
    assert fy == pytest.approx(CY * fz * math.tan(0.01), rel=1e-12)


def test_dugoff_continuous_at_lambda_one():
    fz, s = 4000.0, 0.0
    # lambda = mu / (2 c_y tan(alpha)) = 1 at tan(alpha) = mu / (2 c_y)
    alpha_1 = math.atan(0.9 / (2 * CY))
    below = dugoff_forces(0.9, fz, alpha_1 * (1 - 1e-9), s, CX, CY, False)[1]
    above = dugoff_forces(0.9, fz, alpha_1 * (1 + 1e-9), s, CX, CY, False)[1]
    assert below == pytest.approx(above, rel=1e-7)
    assert above == pytest.approx(0.9 * fz / 2, rel=1e-7)  # force at lambda = 1 is mu Fz / 2


@settings(max_examples=300)
@given(
    mu=st.floats(0.0, 1.5),
    fz=st.floats(0.0, 1e4),
    alpha=st.floats(-1.2, 1.2),
    kappa=st.floats(-0.999, 0.999),
    normalised=st.booleans(),
)
def test_dugoff_never_exceeds_mu_fz(mu, fz, alpha, kappa, normalised):
    fx, fy = dugoff_forces(mu, fz, alpha, kappa, CX, CY, normalised)
    assert math.hypot(fx, fy) <= mu * fz * (1 + 1e-12) + 1e-9


@given(mu=st.floats(0.05, 1.3), alpha=st.floats(0, 1.2), kappa=st.floats(-0.9, 0.9))
def test_dugoff_lateral_force_odd_in_slip_angle(mu, alpha, kappa):
    fx_p, fy_p = dugoff_forces(mu, 4000.0, alpha, kappa, CX, CY, False)
    fx_n, fy_n = dugoff_forces(mu, 4000.0, -alpha, kappa, CX, CY, False)
    assert fy_n == -fy_p and fx_n == fx_p


def test_dugoff_finite_at_wheel_lock():
    fx, fy = dugoff_forces(0.8, 4000.0, 0.05, -1.0, CX, CY, False)
    assert math.isfinite(fx) and math.isfinite(fy)
    assert fx == pytest.approx(-0.8 * 4000.0 * CX / math.hypot(CX, CY * math.tan(0.05)), rel=1e-6)


@given(st.floats(0.05, 1.3), st.floats(-0.3, 0.3), st.floats(-0.5, 0.5))
def test_normalised_form_scales_linearly_with_mu(mu, alpha, kappa):
    fx, fy = dugoff_forces(mu, 4000.0, alpha, kappa, CX, CY, True)
    fx1, fy1 = dugoff_forces(1.0, 4000.0, alpha, kappa, CX, CY, False)
    assert fx == pytest.approx(mu * fx1) and fy == pytest.approx(mu * fy1)


# --- measurement model (eqs. 1, 12) ---------------------------------------------------------

manoeuvre = st.tuples(
    st.floats(4.0, 40.0),  # vx
    st.floats(-1.0, 1.0),  # vy
    st.floats(-0.6, 0.6),  # r
    st.floats(-0.15, 0.15),  # delta
    st.lists(st.floats(0.8, 1.2), min_size=4, max_size=4),  # wheel speed / vx
    st.floats(-8, 4),  # ax
    st.floats(-8, 8),  # ay
)


SEDAN_WITH_DRAG = VehicleParameters(roll_stiffness_share_front=0.62, drag_area_m2=0.65)
LOAD_SENSITIVE_TYRE = TyreParameters(nominal_load_n=4045.0, longitudinal_load_sensitivity=0.05,
                                     cornering_load_sensitivity=0.2)
CURVE_TYRE = replace(LOAD_SENSITIVE_TYRE, longitudinal_curve=rig_force_curves(BENCH_TYRE)[0],
                     lateral_curve=rig_force_curves(BENCH_TYRE)[1])
TYRES = [TYRE, LOAD_SENSITIVE_TYRE, CURVE_TYRE]


# mu from the limits table's lowest mu_min: at 0 (or a subnormal) the normalised slip divides
# by mu, outside any state the filter may hold.
@settings(max_examples=300)
@given(manoeuvre, st.lists(st.floats(0.01, 1.4), min_size=4, max_size=4), st.booleans(),
       st.sampled_from([VEHICLE, SEDAN_WITH_DRAG]), st.sampled_from(TYRES))
def test_measure_points_matches_oracle(case, mus, normalised, car, tyre):
    vx, vy, r, delta, ratios, ax, ay = case
    ws = vx * np.array(ratios)
    p = pack_parameters(car, tyre)
    u = model_inputs(vx, vy, r, delta, ws, ax, ay)
    u[U_FZ : U_FZ + 4] = vertical_loads(p, ax, ay)
    points = np.array([[*mus, vy], [*mus[::-1], -vy]])
    y = np.zeros((2, 3))
    measure_points(points, p, u, normalised, 4, y)
    expected = oracle.measure(car, tyre, points, vx, r, delta, ws, ax, ay, normalised)
    np.testing.assert_allclose(y, expected, rtol=1e-9, atol=1e-9)
    # a 4-state point set reads vy from the inputs instead
    y4 = np.zeros((2, 3))
    measure_points(np.ascontiguousarray(points[:1, :4]).repeat(2, 0), p, u, normalised, -1, y4)
    np.testing.assert_allclose(y4[0], expected[0], rtol=1e-9, atol=1e-9)


@settings(max_examples=200)
@given(manoeuvre, st.lists(st.floats(0.0, 1.4), min_size=5, max_size=5), st.booleans(),
       st.sampled_from(TYRES), st.integers(0, 2**32 - 1))
def test_points_that_share_wheels_with_the_first_give_what_each_gives_alone(
    case, mus, normalised, tyre, seed
):
    # rows like an EKF's difference points (one state moved from the first row) and others
    vx, vy, r, delta, ratios, ax, ay = case
    p = pack_parameters(VEHICLE, tyre)
    u = model_inputs(vx, vy, r, delta, vx * np.array(ratios), ax, ay)
    u[U_FZ : U_FZ + 4] = vertical_loads(p, ax, ay)
    rng = np.random.default_rng(seed)
    first = np.array([*mus[:4], vy])
    points = np.repeat(first[None, :], 12, axis=0)
    for k in range(1, 11):
        points[k, (k - 1) % 5] = mus[4] if k < 6 else rng.uniform(0.0, 1.4)
    points[11] = rng.uniform(0.0, 1.4, size=5)
    y = np.zeros((12, 3))
    measure_points(points, p, u, normalised, 4, y)
    alone = np.zeros((1, 3))
    for k in range(12):
        measure_points(points[k : k + 1], p, u, normalised, 4, alone)
        assert np.array_equal(y[k], alone[0])


@settings(max_examples=200)
@given(manoeuvre, st.lists(st.floats(0.1, 1.3), min_size=4, max_size=4), st.booleans(),
       st.sampled_from(TYRES))
def test_mu_jacobian_matches_finite_differences(case, mus, normalised, tyre):
    vx, vy, r, delta, ratios, ax, ay = case
    p = pack_parameters(VEHICLE, tyre)
    u = model_inputs(vx, vy, r, delta, vx * np.array(ratios), ax, ay)
    x = np.array([*mus, vy])
    jac = np.zeros((3, 4))
    mu_sensitivity(x, p, u, normalised, 4, jac)
    h = 1e-6
    points = np.repeat(x[None, :], 8, axis=0)
    for w in range(4):
        points[2 * w, w] += h
        points[2 * w + 1, w] -= h
    y = np.zeros((8, 3))
    measure_points(points, p, u, normalised, 4, y)
    fd = (y[0::2] - y[1::2]).T / (2 * h)
    # a kink at lambda = 1 makes the one-sided slopes differ there: skip those rare points
    scale = np.abs(fd).max() + 1e-3
    np.testing.assert_allclose(jac, fd, atol=2e-4 * scale)



@settings(max_examples=200)
@given(manoeuvre, st.lists(st.floats(0.01, 1.4), min_size=4, max_size=4),
       st.lists(st.floats(0.4, 2.5), min_size=4, max_size=4), st.booleans(),
       st.sampled_from(TYRES))
def test_scaled_stiffness_points_match_oracle(case, mus, scales, normalised, tyre):
    vx, vy, r, delta, ratios, ax, ay = case
    ws = vx * np.array(ratios)
    p = pack_parameters(VEHICLE, tyre)
    u = model_inputs(vx, vy, r, delta, ws, ax, ay)
    u[U_FZ : U_FZ + 4] = vertical_loads(p, ax, ay)
    points = np.array([[*mus, vy], [*mus[::-1], -vy]])
    factors = np.array(scales)
    y = np.zeros((2, 3))
    measure_points_scaled(points, p, u, normalised, 4, y, factors)
    expected = oracle.measure(VEHICLE, tyre, points, vx, r, delta, ws, ax, ay, normalised,
                              scales=factors)
    np.testing.assert_allclose(y, expected, rtol=1e-9, atol=1e-9)
    # factors of 1 are the configured stiffnesses, bit for bit
    unscaled = np.zeros((2, 3))
    measure_points(points, p, u, normalised, 4, unscaled)
    measure_points_scaled(points, p, u, normalised, 4, y, np.ones(4))
    np.testing.assert_array_equal(y, unscaled)


@settings(max_examples=100)
@given(manoeuvre, st.lists(st.floats(0.1, 1.3), min_size=4, max_size=4),
       st.lists(st.floats(0.4, 2.5), min_size=4, max_size=4), st.booleans(),
       st.sampled_from(TYRES))
def test_scaled_mu_jacobian_matches_finite_differences(case, mus, scales, normalised, tyre):
    vx, vy, r, delta, ratios, ax, ay = case
    p = pack_parameters(VEHICLE, tyre)
    u = model_inputs(vx, vy, r, delta, vx * np.array(ratios), ax, ay)
    x = np.array([*mus, vy])
    factors = np.array(scales)
    jac = np.zeros((3, 4))
    mu_sensitivity_scaled(x, p, u, normalised, 4, jac, factors)
    h = 1e-6
    points = np.repeat(x[None, :], 8, axis=0)
    for w in range(4):
        points[2 * w, w] += h
        points[2 * w + 1, w] -= h
    y = np.zeros((8, 3))
    measure_points_scaled(points, p, u, normalised, 4, y, factors)
    fd = (y[0::2] - y[1::2]).T / (2 * h)
    scale = np.abs(fd).max() + 1e-3
    np.testing.assert_allclose(jac, fd, atol=2e-4 * scale)

def test_normalised_measurement_is_linear_in_mu():
    u = model_inputs(16.7, 0.2, 0.3, 0.08, np.array([16.5, 17.2, 16.6, 17.1]), -1.0, 4.0)
    x = np.array([0.3, 0.9, 0.6, 1.1, 0.2])
    jac = np.zeros((3, 4))
    mu_sensitivity(x, P, u, True, 4, jac)
    y = np.zeros((1, 3))
    measure_points(x[None, :], P, u, True, 4, y)
    np.testing.assert_allclose(y[0], jac @ x[:4], rtol=1e-12)


def test_drag_lowers_the_ax_row_by_its_deceleration():
    u = model_inputs(25.0, 0.0, 0.0, 0.0, np.full(4, 25.0), 0.0, 0.0)
    points = np.full((1, 5), 0.8)
    points[0, 4] = 0.0
    without, with_drag = np.zeros((1, 3)), np.zeros((1, 3))
    measure_points(points, P, u, False, 4, without)
    measure_points(points, pack_parameters(SEDAN_WITH_DRAG, TYRE), u, False, 4, with_drag)
    drag_mps2 = 0.5 * 1.225 * 0.65 * 25.0**2 / SEDAN_WITH_DRAG.mass_kg
    assert without[0, 0] - with_drag[0, 0] == pytest.approx(drag_mps2)
    np.testing.assert_allclose(with_drag[0, 1:], without[0, 1:])


def test_exact_model_blind_to_mu_in_linear_range():
    # gentle cornering: every tyre far from saturation -> z independent of mu
    vx = 16.7
    u = model_inputs(vx, 0.0, 0.05, 0.01, np.full(4, vx), 0.0, 1.0)
    y = np.zeros((2, 3))
    points = np.array([[0.9, 0.9, 0.9, 0.9, 0.0], [0.5, 0.6, 0.7, 0.8, 0.0]])
    measure_points(points, P, u, False, 4, y)
    np.testing.assert_array_equal(y[0], y[1])
    jac = np.ones((3, 4))
    mu_sensitivity(np.array([0.5, 0.6, 0.7, 0.8, 0.0]), P, u, False, 4, jac)
    assert not jac.any()


def test_rear_yaw_rows_use_half_track_with_sign():
    # pure rear longitudinal forces: the yaw moment is (-T_r/2 F_x,RL + T_r/2 F_x,RR) (ERRATA)
    vx = 20.0
    ws = np.array([vx, vx, vx * 1.01, vx * 1.03])
    u = model_inputs(vx, 0.0, 0.0, 0.0, ws, 0.0, 0.0)
    y = np.zeros((1, 3))
    measure_points(np.array([[1.0, 1.0, 1.0, 1.0, 0.0]]), P, u, False, 4, y)
    fz = u[U_FZ : U_FZ + 4]
    fx = [dugoff_forces(1.0, fz[w], 0.0, wheel_slip(P, w, vx, 0, 0, 0, ws[w])[1], CX, CY, False)[0]
          for w in (2, 3)]
    half = VEHICLE.track_rear_m / 2
    assert y[0, 2] == pytest.approx((-half * fx[0] + half * fx[1]) / VEHICLE.yaw_inertia_kgm2)
    assert y[0, 0] == pytest.approx(sum(fx) / VEHICLE.mass_kg)
