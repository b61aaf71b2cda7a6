"""The estimator core on signals from its own model: convergence, honesty, status, purity."""

from __future__ import annotations

import gc
import math
import tracemalloc

import numpy as np
import pytest

from mu_can.config import load_config
from mu_can.estimator import EstimatorSettings, MuEstimator, Signal, Status, make_estimator
from mu_can.estimator.settings import TyreModelForm
from mu_can.estimator.signals import N_SIGNALS
from mu_can.estimator.status import NOT_EXCITED_ANY, consumer_may_act
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters
from tests.oracles.estimator_step import reference_step
from tests.own_model_drive import drive, sine_steer

VEHICLE = VehicleParameters()
# the own model's tyre is the filter's, stiffness and shape exactly
TYRE = TyreParameters(stiffness_std=0.0, shape_error_share=0.0)
# The own-model drives are noise-free and exactly the filter's model, so R is set at sensor
# level; the defaults also carry the tyre-model error of a real (or Magic Formula) tyre. Q is
# the faster random walk of the first tuning: the EKF, whose Jacobian vanishes wherever the
# estimate puts a tyre in Dugoff's linear range, converges only with it.
# The own model's wheels roll on the nominal radii, and its sine steers never drive
# straight: there the calibration's prior uncertainty would stay in every slip. Its steering
# gives way to no force.
OWN_MODEL = {"accel_noise_mps2": 0.3, "yaw_acceleration_model_error_radps2": 0.3,
             "mu_common_rate_per_s": 0.02, "wheel_radius_std": 0.0,
             "steer_compliance_deg_per_kn": 0.0, "steer_compliance_std_deg_per_kn": 0.0}


def run(estimator, mu, duration_s, steer, **kwargs):
    """Step ``estimator`` through a drive; returns the OR of all status bits."""
    seen = 0
    for t_ns, signals, _ in drive(np.asarray(mu, float), duration_s, steer, **kwargs):
        seen |= estimator.step(t_ns, signals)
    return seen


@pytest.mark.parametrize("method", ["ckf", "ukf", "ekf"])
@pytest.mark.parametrize("mu_true", [0.3, 0.6, 0.9])
def test_converges_on_its_own_model_near_the_limit(method, mu_true):
    estimator = MuEstimator(VEHICLE, TYRE, EstimatorSettings(method=method, **OWN_MODEL))
    # a sine steer whose lateral acceleration reaches about 0.8 of the friction limit
    amplitude = 0.025 + 0.06 * mu_true
    run(estimator, [mu_true] * 4, 8.0, sine_steer(amplitude, 0.5))
    np.testing.assert_allclose(estimator.mu, mu_true, atol=0.05 * mu_true + 0.01)
    assert np.all(estimator.std < 0.15)


def test_straight_cruise_is_not_excited_and_uncertainty_grows_to_the_prior():
    settings = EstimatorSettings()
    estimator = MuEstimator(VEHICLE, TYRE, settings)
    estimator.step(0, np.full(N_SIGNALS, np.nan))
    run(estimator, [0.9] * 4, 5.0, sine_steer(0.0, 0.5))
    assert estimator.status & NOT_EXCITED_ANY == NOT_EXCITED_ANY
    np.testing.assert_allclose(estimator.std, settings.mu_initial_std, rtol=1e-9)
    np.testing.assert_allclose(estimator.mu, settings.mu_initial, atol=1e-6)


def test_uncertainty_grows_again_when_excitation_ends():
    estimator = MuEstimator(VEHICLE, TYRE, EstimatorSettings(**OWN_MODEL))
    run(estimator, [0.6] * 4, 6.0, sine_steer(0.06, 0.5))
    informed = estimator.std.copy()
    run(estimator, [0.6] * 4, 3.0, sine_steer(0.0, 0.5))  # time restarts: a new drive
    assert np.all(estimator.std > informed * 1.2)


def test_left_right_difference_of_an_axle_stays_uncertain():
    # three body measurements tell roughly one mu per axle apart (ERRATA): the filter must
    # show the left/right split as uncertainty, while the axle mean is well known
    estimator = MuEstimator(VEHICLE, TYRE, EstimatorSettings(**OWN_MODEL))
    run(estimator, [0.6] * 4, 10.0, sine_steer(0.08, 0.5))
    P = estimator.filter.P
    for left, right in ((0, 1), (2, 3)):
        std_difference = math.sqrt(P[left, left] + P[right, right] - 2 * P[left, right])
        std_mean = math.sqrt(P[left, left] + P[right, right] + 2 * P[left, right]) / 2
        assert std_difference > 2.5 * std_mean
        assert estimator.std[left] > std_mean and estimator.std[right] > std_mean


def test_stale_input_stops_the_update_and_is_flagged():
    estimator = MuEstimator(VEHICLE, TYRE)
    gen = drive(np.full(4, 0.6), 8.0, sine_steer(0.06, 0.5))
    for _ in range(500):
        t_ns, signals, _ = next(gen)
        estimator.step(t_ns, signals)
    std_before = estimator.std.copy()
    mu_before = estimator.mu.copy()
    for _ in range(100):
        t_ns, signals, _ = next(gen)
        signals = signals.copy()
        signals[Signal.YAW_RATE] = np.nan
        status = estimator.step(t_ns, signals)
        assert status & Status.INPUTS_STALE
        assert status & NOT_EXCITED_ANY == NOT_EXCITED_ANY
    assert np.all(estimator.std > std_before)
    np.testing.assert_array_equal(estimator.mu, mu_before)
    for t_ns, signals, _ in gen:
        status = estimator.step(t_ns, signals)
    assert not status & Status.INPUTS_STALE


def test_low_speed_suspends_the_update():
    estimator = MuEstimator(VEHICLE, TYRE)
    run(estimator, [0.6] * 4, 2.0, sine_steer(0.05, 0.5), speed_mps=2.0)
    assert estimator.status & Status.LOW_SPEED
    np.testing.assert_allclose(estimator.mu, EstimatorSettings().mu_initial)


def test_braking_slip_on_every_wheel_is_bridged_by_a_x():
    estimator = MuEstimator(VEHICLE, TYRE)
    errors = []
    brake_pulse = lambda t: -0.08 if 3 < t < 5 else 0.0  # noqa: E731
    gen = drive(np.full(4, 0.6), 6.0, sine_steer(0.0, 0.5), slip=brake_pulse)
    seen = 0
    for t_ns, signals, truth in gen:
        seen |= estimator.step(t_ns, signals)
        if t_ns > 1e9:
            # v_x lags the truth by half a derivative window: 40 ms at 5.4 m/s^2 is 0.22 m/s
            errors.append(estimator.vx_mps - truth[0])
    assert seen & Status.SPEED_BRIDGED
    assert max(abs(e) for e in errors) < 0.35
    np.testing.assert_allclose(estimator.mu, 0.6, atol=0.05)


def test_estimate_is_held_within_its_physical_bounds():
    settings = EstimatorSettings()
    estimator = MuEstimator(VEHICLE, TYRE, settings)
    low = 0.0
    for t_ns, signals, _ in drive(np.full(4, 0.04), 6.0, sine_steer(0.05, 0.5), speed_mps=12.0):
        estimator.step(t_ns, signals)
        low = min(low, estimator.mu.min()) if low else estimator.mu.min()
        assert np.all(estimator.mu >= settings.mu_min) and np.all(estimator.mu <= settings.mu_max)
    assert low == settings.mu_min


def test_time_gap_restarts_the_input_window():
    estimator = MuEstimator(VEHICLE, TYRE)
    gen = drive(np.full(4, 0.6), 3.0, sine_steer(0.05, 0.5))
    for t_ns, signals, _ in gen:
        estimator.step(t_ns, signals)
    assert not estimator.status & Status.WARMING_UP
    assert estimator.step(t_ns + 10**10, signals) & Status.WARMING_UP
    assert estimator.step(t_ns - 10**9, signals) & Status.WARMING_UP  # time went backwards


def vx_error_while_braking(share: float) -> float:
    """Mean |v_x - truth| [m/s] over a brake pulse with every wheel at -1.5 % slip, the
    accelerometer reading 0.3 m/s^2 too much deceleration while braking (a tilt, as when
    the body pitches): the integration drifts low, and the fastest wheel, slipping too,
    holds v_x up."""
    estimator = MuEstimator(VEHICLE, TYRE, EstimatorSettings(braking_reference_share=share))
    errors, truths = [], []
    for t_ns, signals, truth in drive(np.full(4, 0.9), 4.0, lambda t: 0.0,
                                      slip=lambda t: -0.015 if t >= 2.0 else 0.0):
        signals = signals.copy()
        if t_ns >= 2_000_000_000:
            signals[Signal.ACCEL_X] -= 0.3
        estimator.step(t_ns, signals)
        truths.append(truth[0])
        # the inputs are taken at the centre of the 80 ms window: 4 steps back
        if t_ns >= 2_500_000_000:
            errors.append(abs(estimator.vx_mps - truths[-5]))
    return float(np.mean(errors))


def test_the_braking_reference_is_corrected_for_its_own_slip():
    # all four wheels slip alike, so the fastest one too: taken as rolling freely it holds
    # v_x its whole slip low; with share 0.5 of the deceleration, half of it is taken off
    free, corrected = vx_error_while_braking(0.0), vx_error_while_braking(0.5)
    assert free > 0.1  # 1.5 % of about 15 m/s
    assert corrected < 0.75 * free
    with pytest.raises(ValueError, match="braking_reference_share"):
        EstimatorSettings(braking_reference_share=1.5)


def vx_error_rolling_freely(rolling_resistance: float, model: TyreModelForm = "exact",
                            stiffness_per_load: float = 20.0) -> float:
    """v_x - truth [m/s] after 2 s at 15 m/s, the rear (free) wheels rolling slow by the
    slip of a rolling resistance f_r = 0.012 at ``stiffness_per_load``, as a tyre carrying
    -f_r F_z does. The estimate starts, and stays, at the true mu 0.9."""
    tyre = TyreParameters(rolling_resistance_coefficient=rolling_resistance,
                          stiffness_std=0.0, shape_error_share=0.0)
    # the radii are nominal: the drive's front wheels roll without the drive slip the model
    # gives them, which a calibration would take for a radius
    estimator = MuEstimator(VEHICLE, tyre, EstimatorSettings(model=model, mu_initial=0.9,
                                                             mu_initial_std=1e-3,
                                                             wheel_radius_std=0.0))
    slip = 0.012 / stiffness_per_load
    truths = []
    for t_ns, signals, truth in drive(np.full(4, 0.9), 2.0, lambda t: 0.0, speed_mps=15.0):
        signals = signals.copy()
        signals[Signal.WHEEL_SPEED_RL : Signal.WHEEL_SPEED_RR + 1] *= 1.0 - slip
        estimator.step(t_ns, signals)
        truths.append(truth[0])
    # the inputs are taken at the centre of the 80 ms window: 4 steps back
    return estimator.vx_mps - truths[-5]


def test_the_free_wheels_reference_is_corrected_for_their_rolling_resistance():
    assert vx_error_rolling_freely(0.0) == pytest.approx(-15.0 * 0.012 / 20.0, rel=0.05)
    assert abs(vx_error_rolling_freely(0.012)) < 1e-9


def test_under_the_normalised_form_the_rolling_resistance_slip_scales_with_the_wheels_mu():
    """The normalised form's stiffness is mu c_x (eq. 4): on a road that scales the whole
    curve, a free wheel at mu 0.9 rolls slow by f_r / (0.9 c_x), and v_x is corrected for
    that, where the exact form's c_x would leave it 15 x 0.012 x (1/18 - 1/20) m/s low. The
    estimate is held at 0.9 +- 0.001, and the correction takes mu one sigma up."""
    similar_road = 0.9 * 20.0
    assert abs(vx_error_rolling_freely(0.012, "normalised", similar_road)) < 2e-5
    assert vx_error_rolling_freely(0.012, "exact", similar_road) == pytest.approx(
        -15.0 * 0.012 * (1 / similar_road - 1 / 20.0), rel=0.05)


def vx_error_after_a_long_stop(offset_time_s: float, driven_axle: str = "front",
                               speed_signal: bool = False) -> tuple[float, float]:
    """|v_x - truth| [m/s] at the end of 3 s of braking at -2 % slip on every wheel, after 3 s
    of rolling freely, the accelerometer reading 0.2 m/s^2 high throughout; and the learnt
    offset. ``speed_signal``: the car also sends its speed over ground."""
    vehicle = VehicleParameters(driven_axle=driven_axle)
    estimator = MuEstimator(vehicle, TYRE,
                            EstimatorSettings(accel_x_offset_time_s=offset_time_s))
    truths = []
    for t_ns, signals, truth in drive(np.full(4, 0.9), 6.0, lambda t: 0.0, vehicle=vehicle,
                                      slip=lambda t: -0.02 if t >= 3.0 else 0.0):
        signals = signals.copy()
        signals[Signal.ACCEL_X] += 0.2
        if speed_signal:
            signals[Signal.SPEED] = truth[0]
        estimator.step(t_ns, signals)
        truths.append(truth[0])
    # the inputs are taken at the centre of the 80 ms window: 4 steps back
    return abs(estimator.vx_mps - truths[-5]), estimator.accel_x_offset_mps2


def test_an_accelerometer_offset_learnt_rolling_freely_keeps_a_long_stop_from_drifting():
    error, offset = vx_error_after_a_long_stop(10.0)
    assert offset == pytest.approx(0.2, abs=0.01)
    blind_error, blind_offset = vx_error_after_a_long_stop(0.0)
    assert blind_offset == 0.0
    assert blind_error > 0.5  # 0.2 m/s^2 over 3 s
    assert error < 0.1 * blind_error
    # an all-wheel drive has no free wheel to learn it from, unless it sends its speed
    assert vx_error_after_a_long_stop(10.0, "all")[1] == 0.0
    assert vx_error_after_a_long_stop(10.0, "all", speed_signal=True)[1] == pytest.approx(
        0.2, abs=0.01)


@pytest.mark.parametrize("outage", ["time gap", "stale inputs"])
def test_the_speed_after_an_outage_is_taken_afresh(outage):
    # 10 s without inputs, and the car is slower by 9 m/s when they return: the gate on the
    # old speed must not hold the wheels off
    estimator = MuEstimator(VEHICLE, TYRE)
    t_ns = 0
    for t_ns, signals, _ in drive(np.full(4, 0.6), 3.0, sine_steer(0.05, 0.5)):
        estimator.step(t_ns, signals)
    resume_ns = t_ns + 10**10
    if outage == "stale inputs":
        for k in range(1, 1000):
            estimator.step(t_ns + k * 10**7, np.full(N_SIGNALS, np.nan))
    for t_ns, signals, _ in drive(np.full(4, 0.6), 1.0, sine_steer(0.05, 0.5), speed_mps=8.0):
        estimator.step(resume_ns + t_ns, signals)
    assert estimator.vx_mps == pytest.approx(8.0, abs=0.2)


@pytest.mark.parametrize("model", ["exact", "normalised", "auto"])
def test_replay_is_bit_for_bit(model):
    runs = []
    for _ in range(2):
        estimator = make_estimator(VEHICLE, TYRE, EstimatorSettings(model=model))
        out = []
        for t_ns, signals, _ in drive(np.full(4, 0.6), 3.0, sine_steer(0.06, 0.5)):
            status = estimator.step(t_ns, signals)
            out.append((*estimator.mu, *estimator.std, status))
        runs.append(np.array(out))
    assert runs[0].tobytes() == runs[1].tobytes()
    assert np.all(np.isfinite(runs[0]))


@pytest.mark.parametrize("model", ["exact", "auto"])
def test_step_allocates_nothing(model):
    estimator = make_estimator(VEHICLE, TYRE, EstimatorSettings(model=model))
    recorded = [s.copy() for _, s, _ in drive(np.full(4, 0.6), 4.0, sine_steer(0.06, 0.5))]
    period_ns = 10_000_000
    n = len(recorded)
    k = 0

    def growth_over(n_steps: int) -> int:
        """Net bytes still held, after ``n_steps`` steps, by allocations in mu_can's code."""
        nonlocal k
        gc.collect()
        tracemalloc.start(10)
        before = tracemalloc.take_snapshot()
        for _ in range(n_steps):
            estimator.step(k * period_ns, recorded[k % n])
            k += 1
        gc.collect()
        after = tracemalloc.take_snapshot()
        tracemalloc.stop()
        in_package = [tracemalloc.Filter(True, "*/mu_can/*")]
        return sum(d.size_diff for d in after.filter_traces(in_package).compare_to(
            before.filter_traces(in_package), "filename"))

    growth_over(n)  # warm-up: every branch of the step has run once
    short, long = growth_over(n), growth_over(10 * n)
    # what stays is the handful of floats the last step left in attributes (which of them are
    # new objects varies by a float or two), not a per-step cost: 10x the steps, not 10x held
    assert short <= 256 and long <= short + 64


@pytest.mark.parametrize("model", ["exact", "auto"])
def test_absurd_inputs_never_escape_as_exceptions_or_nan(model):
    estimator = make_estimator(VEHICLE, TYRE, EstimatorSettings(model=model))
    seen = 0
    for k, (t_ns, signals, _) in enumerate(drive(np.full(4, 0.6), 4.0, sine_steer(0.06, 0.5))):
        if 200 <= k < 220:
            signals = signals.copy()
            signals[Signal.ACCEL_Y] = 1e300 * (-1) ** k  # overflows the model to inf
            signals[Signal.WHEEL_SPEED_FL] = 1e9
        seen |= estimator.step(t_ns, signals)
        assert np.all(np.isfinite(estimator.mu)) and np.all(np.isfinite(estimator.std))
    assert seen & (Status.FILTER_RESET | Status.INPUTS_IMPLAUSIBLE)  # caught, one way or the other


def test_inconsistent_innovations_are_detected_and_the_filter_restarts():
    estimator = MuEstimator(VEHICLE, TYRE)
    gen = drive(np.full(4, 0.6), 9.0, sine_steer(0.06, 0.5))
    statuses = []
    # excitation is judged at a mu that falls from the prior's upper side at 0.1 a second:
    # on this wet road the tyres first count as excited after some 5 s
    wild = 600
    for k, (t_ns, signals, _) in enumerate(gen):
        if k >= wild:  # a yaw-rate sensor gone wild: the model cannot follow it
            signals = signals.copy()
            signals[Signal.YAW_RATE] += 0.5 * math.sin(k / 3.0)
        statuses.append(estimator.step(t_ns, signals))
    resets = [k for k, status in enumerate(statuses) if status & Status.FILTER_RESET]
    assert not [k for k in resets if k < wild]  # consistent data never trips the test
    assert resets and resets[0] < wild + 150  # the wild sensor does, within 1.5 s
    assert np.all(np.isfinite(estimator.mu))
    # informed before, the restarted estimate is the prior's again, and says so until informed
    assert not statuses[resets[0] - 1] & Status.RELEARNING
    assert statuses[resets[0]] & Status.RELEARNING
    assert not consumer_may_act(statuses[resets[0]])


def test_a_stuck_yaw_rate_sensor_is_caught_as_implausible():
    estimator = MuEstimator(VEHICLE, TYRE)
    statuses, mus, stds = [], [], []
    stuck = None
    for k, (t_ns, signals, _) in enumerate(drive(np.full(4, 0.6), 8.0, sine_steer(0.06, 0.5))):
        if k >= 300:
            signals = signals.copy()
            stuck = signals[Signal.YAW_RATE] if stuck is None else stuck
            signals[Signal.YAW_RATE] = stuck
        statuses.append(estimator.step(t_ns, signals))
        mus.append(estimator.mu.copy())
        stds.append(estimator.std.copy())
    flagged = [bool(s & Status.INPUTS_IMPLAUSIBLE) for s in statuses]
    assert not any(flagged[:300])
    assert all(flagged[300 + 150 :])  # within 1.5 s, and for as long as it stays stuck
    # while flagged what the false inputs taught is discarded: the prior, and it says so
    settings = EstimatorSettings()
    np.testing.assert_array_equal(np.array(mus[300 + 150 :]), settings.mu_initial)
    np.testing.assert_array_equal(np.array(stds[300 + 150 :]), settings.mu_initial_std)
    assert all(s & Status.RELEARNING for s in statuses[300 + 150 :])


def test_rejects_a_nonpositive_rate():
    with pytest.raises(ValueError, match="rate_hz"):
        MuEstimator(VEHICLE, TYRE, rate_hz=0.0)


YAW_RATE_OFFSET_RADPS = 0.01  # 0.6 deg/s: several times what an ESC leaves uncompensated


def straight_then_sine(t_s: float) -> float:
    return 0.0 if t_s < 4.0 else 0.06 * math.sin(2 * math.pi * 0.5 * (t_s - 4.0))


def drive_with_yaw_rate_offset(estimator, steer, offset_radps, duration_s=12.0):
    """Step ``estimator`` through a drive whose yaw-rate sensor reads ``offset_radps`` high;
    returns the learnt offset after each step."""
    offsets = []
    for t_ns, signals, _ in drive(np.full(4, 0.8), duration_s, steer):
        signals = signals.copy()
        signals[Signal.YAW_RATE] += offset_radps
        estimator.step(t_ns, signals)
        offsets.append(estimator.yaw_rate_offset_radps)
    return np.array(offsets)


def test_a_yaw_rate_offset_learnt_driving_straight_does_not_move_the_estimate():
    clean = MuEstimator(VEHICLE, TYRE)
    drive_with_yaw_rate_offset(clean, straight_then_sine, 0.0)
    offset = MuEstimator(VEHICLE, TYRE)
    offsets = drive_with_yaw_rate_offset(offset, straight_then_sine, YAW_RATE_OFFSET_RADPS)
    # learnt within the 4 s straight, and kept while cornering
    np.testing.assert_allclose(offsets[390:], YAW_RATE_OFFSET_RADPS,
                               rtol=0.01)
    np.testing.assert_allclose(offset.mu, clean.mu, atol=0.01)
    # not learnt, the offset reads as a bank (a_y - v_x r off zero driving straight): the
    # bank estimate takes it off the v_y integration, which would otherwise carry it into
    # every slip angle, so the estimate stays near the clean one
    blind = MuEstimator(VEHICLE, TYRE, EstimatorSettings(yaw_rate_offset_time_s=0.0))
    assert np.all(drive_with_yaw_rate_offset(blind, straight_then_sine,
                                             YAW_RATE_OFFSET_RADPS) == 0.0)
    assert np.max(np.abs(blind.mu - clean.mu)) < 0.05


def test_a_yaw_rate_offset_is_not_learnt_while_turning():
    estimator = MuEstimator(VEHICLE, TYRE)
    offsets = drive_with_yaw_rate_offset(estimator, lambda t: 0.02, YAW_RATE_OFFSET_RADPS,
                                         duration_s=4.0)
    assert np.all(offsets == 0.0)


def disturbed_drive():
    """A near-limit drive with a stale stretch, a wild yaw-rate sensor, absurd inputs and a
    biased yaw rate, then a crawl after a gap: every branch of the step, the filter's
    restarts and the discarding of what implausible inputs taught included."""
    for k, (t_ns, signals, _) in enumerate(drive(np.full(4, 0.6), 6.0, sine_steer(0.06, 0.5))):
        signals = signals.copy()
        if 150 <= k < 170:
            signals[Signal.WHEEL_SPEED_FL] = np.nan
        elif 300 <= k < 360:
            signals[Signal.YAW_RATE] += 0.5 * math.sin(k / 3.0)
        elif 450 <= k < 460:
            signals[Signal.ACCEL_Y] = 1e300 * (-1) ** k
        elif 500 <= k < 540:
            signals[Signal.YAW_RATE] += 0.3
        yield t_ns, signals
    for t_ns, signals, _ in drive(np.full(4, 0.6), 2.0, sine_steer(0.05, 0.5), speed_mps=2.0):
        yield t_ns + 7 * 10**9, signals


@pytest.mark.parametrize("method", ["ckf", "ukf", "ekf"])
@pytest.mark.parametrize("model", ["exact", "normalised"])
def test_the_compiled_step_is_its_parts_bit_for_bit(method, model):
    settings = EstimatorSettings(method=method, model=model)
    fused = MuEstimator(VEHICLE, TYRE, settings)
    parts = MuEstimator(VEHICLE, TYRE, settings)
    seen = 0
    for t_ns, signals in disturbed_drive():
        status = fused.step(t_ns, signals)
        assert status == reference_step(parts, t_ns, signals)
        assert np.array_equal(fused.filter.x, parts.filter.x)
        assert np.array_equal(fused.filter.P, parts.filter.P)
        assert np.array_equal(fused.std, parts.std)
        assert np.array_equal(fused.levels, parts.levels)
        # the same formula, by scalar Cholesky there and numpy's here
        np.testing.assert_allclose(fused.innovation_log_likelihood,
                                   parts.innovation_log_likelihood, rtol=1e-12, atol=1e-12)
        seen |= status
    assert fused.filter.covariance_repairs == parts.filter.covariance_repairs
    for bit in (Status.INPUTS_STALE, Status.FILTER_RESET, Status.LOW_SPEED,
                Status.INPUTS_IMPLAUSIBLE, Status.RELEARNING):
        assert seen & bit, bit


def test_the_cubature_filter_predicts_h_at_its_mean_only_on_the_tyres_own_curves():
    # On Dugoff's shape the points' mean stays, whose upward term near the limit offsets
    # Dugoff's low reading below it (MuEstimator._make_filter): the honesty bench's spec-sheet
    # configs, without curves, keep the textbook rule
    curves = load_config(None)
    assert curves.tyre.has_curves
    for tyre, centred in ((curves.tyre, True), (TyreParameters(), False)):
        estimator = MuEstimator(curves.vehicle, tyre, EstimatorSettings(method="ckf"))
        f = estimator.filter
        assert f.n_points == 2 * f.n_states + centred
        run(estimator, [0.6, 0.6, 0.6, 0.6], 2.0, sine_steer(0.05, 0.5))
        if centred:
            np.testing.assert_array_equal(f.points[0], f.x)
