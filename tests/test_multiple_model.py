"""The multiple-model estimator: both tyre-model forms, weighed by near-limit evidence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

from mu_can.estimator import (
    EstimatorSettings,
    MuEstimator,
    MultipleModelEstimator,
    Status,
    make_estimator,
)
from mu_can.estimator.multiple_model import mix_estimates
from mu_can.estimator.signals import Signal
from mu_can.estimator.step import known_speed_log_likelihood
from mu_can.estimator.step_runs import ROW_SIZE
from mu_can.filters._kernels import ROW_WHITENED, SLICE_PYY_FACTOR
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters
from tests.own_model_drive import drive, sine_steer

VEHICLE = VehicleParameters()
# the own model's tyre, stiffness and shape exactly (as in test_estimator)
TYRE = TyreParameters(stiffness_std=0.0, shape_error_share=0.0)
# noise-free own-model drives: R at sensor level (as in test_estimator)
# nominal radii and no straight running: no calibration; no compliance (as in test_estimator)
OWN_MODEL = {"model": "auto", "accel_noise_mps2": 0.3,
             "yaw_acceleration_model_error_radps2": 0.3, "mu_common_rate_per_s": 0.02,
             "wheel_radius_std": 0.0, "steer_compliance_deg_per_kn": 0.0,
             "steer_compliance_std_deg_per_kn": 0.0}


def run(normalised: bool, mu: float, steer_amplitude_rad: float) -> MultipleModelEstimator:
    estimator = MultipleModelEstimator(VEHICLE, TYRE, EstimatorSettings(**OWN_MODEL))
    for t_ns, signals, _ in drive(np.full(4, mu), 8.0, sine_steer(steer_amplitude_rad, 0.5),
                                  normalised=normalised):
        estimator.step(t_ns, signals)
    return estimator


@pytest.mark.parametrize("normalised", [False, True])
@pytest.mark.parametrize("mu_true", [0.4, 0.7])
def test_the_form_the_tyre_follows_wins_and_its_estimate_is_reported(normalised, mu_true):
    # a sine steer to about 0.8 of the friction limit
    estimator = run(normalised, mu_true, 0.025 + 0.06 * mu_true)
    assert estimator.normalised_probability == pytest.approx(float(normalised), abs=0.01)
    np.testing.assert_allclose(estimator.mu, mu_true, atol=0.05 * mu_true + 0.01)
    winner = estimator.normalised if normalised else estimator.exact
    np.testing.assert_allclose(estimator.mu, winner.mu, atol=0.01)


def test_without_excitation_no_evidence_is_banked_and_the_exact_form_leads():
    estimator = run(normalised=True, mu=0.6, steer_amplitude_rad=0.0)
    settings = estimator.settings
    assert estimator.evidence == 0.0
    assert estimator.normalised_probability == pytest.approx(
        1.0 / (1.0 + math.exp(settings.form_prior_log_odds)))
    np.testing.assert_allclose(estimator.mu, estimator.exact.mu, atol=0.01)
    assert np.all(estimator.std >= estimator.exact.std)


def test_discarding_what_was_learnt_forgets_both_forms_and_the_evidence():
    estimator = run(normalised=True, mu=0.4, steer_amplitude_rad=0.049)
    assert estimator.normalised_probability > 0.99 and not estimator.status & Status.RELEARNING
    estimator.discard_learnt()
    settings = estimator.settings
    assert estimator.evidence == 0.0
    assert estimator.normalised_probability == pytest.approx(
        1.0 / (1.0 + math.exp(settings.form_prior_log_odds)))
    np.testing.assert_array_equal(estimator.mu, settings.mu_initial)
    np.testing.assert_array_equal(estimator.std, settings.mu_initial_std)
    assert estimator.status & Status.RELEARNING
    for form in (estimator.exact, estimator.normalised):
        assert form.yaw_rate_offset_radps == form.accel_x_offset_mps2 == 0.0


def test_make_estimator_builds_what_the_settings_ask_for():
    assert isinstance(make_estimator(VEHICLE, TYRE, EstimatorSettings(model="auto")),
                      MultipleModelEstimator)
    assert isinstance(make_estimator(VEHICLE, TYRE, EstimatorSettings()), MuEstimator)
    with pytest.raises(ValueError, match="make_estimator"):
        MuEstimator(VEHICLE, TYRE, EstimatorSettings(model="auto"))
    with pytest.raises(ValueError, match="model auto"):
        MultipleModelEstimator(VEHICLE, TYRE, EstimatorSettings(model="exact"))


finite_mu = st.floats(0.0, 1.5)
positive_std = st.floats(0.001, 0.5)


@given(st.floats(0.0, 1.0), st.lists(finite_mu, min_size=8, max_size=8),
       st.lists(positive_std, min_size=8, max_size=8))
def test_mixture_moments_match_quadrature(weight, mus, stds):
    mu_a, mu_b = np.array(mus[:4]), np.array(mus[4:])
    std_a, std_b = np.array(stds[:4]), np.array(stds[4:])
    mu_out, std_out = np.empty(4), np.empty(4)
    mix_estimates(weight, mu_a, std_a, mu_b, std_b, mu_out, std_out)
    # the mixture's first two moments by Gauss-Hermite quadrature of each component
    nodes, node_weights = np.polynomial.hermite_e.hermegauss(5)
    node_weights = node_weights / node_weights.sum()
    for w in range(4):
        xa, xb = mu_a[w] + std_a[w] * nodes, mu_b[w] + std_b[w] * nodes
        mean = (1 - weight) * node_weights @ xa + weight * node_weights @ xb
        second = (1 - weight) * node_weights @ xa**2 + weight * node_weights @ xb**2
        assert mu_out[w] == pytest.approx(mean, abs=1e-12)
        assert std_out[w] ** 2 == pytest.approx(second - mean**2, rel=1e-9, abs=1e-12)


@given(st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6), st.floats(0.05, 4.0),
       st.floats(0.05, 4.0), st.floats(-0.9, 0.9),
       st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3), st.floats(0.0, 0.5))
def test_log_likelihood_differences_match_scipy_with_v_x_taken_as_known(
        innovations, scale_a, scale_b, correlation, speed_jacobian, speed_std):
    def covariance(scale: float) -> np.ndarray:
        c = np.full((3, 3), correlation * 0.5)
        np.fill_diagonal(c, 1.0)
        return scale * c

    nu_a, nu_b = np.array(innovations[:3]), np.array(innovations[3:])
    s_a, s_b = covariance(scale_a), covariance(scale_b)
    j = np.array(speed_jacobian)
    v_x_term = speed_std**2 * np.outer(j, j)

    def ours(nu: np.ndarray, s: np.ndarray) -> float:
        # the update's S carries the v_x term, and its factor and whitened innovation are
        # what the update leaves; the likelihood takes the term off again
        vectors = np.zeros((3, 3))
        matrices = np.zeros((2, 3, 3))
        matrices[SLICE_PYY_FACTOR] = np.linalg.cholesky(s + v_x_term)
        vectors[ROW_WHITENED] = np.linalg.solve(matrices[SLICE_PYY_FACTOR], nu)
        nis = float(vectors[ROW_WHITENED] @ vectors[ROW_WHITENED])
        return known_speed_log_likelihood(nis, vectors, matrices, j, speed_std**2, np.zeros(3))

    expected = (multivariate_normal(np.zeros(3), s_b).logpdf(nu_b)
                - multivariate_normal(np.zeros(3), s_a).logpdf(nu_a))
    assert ours(nu_b, s_b) - ours(nu_a, s_a) == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_a_likelihood_whose_covariance_is_not_positive_definite_is_nan():
    vectors = np.zeros((3, 3))
    matrices = np.zeros((2, 3, 3))
    matrices[SLICE_PYY_FACTOR] = np.eye(3)  # S = I
    # the v_x term taken off is larger than the whole S: no evidence, not a number
    assert math.isnan(known_speed_log_likelihood(0.0, vectors, matrices, np.array([2.0, 0, 0]),
                                                 1.0, np.zeros(3)))


def test_step_by_step_and_in_runs_bank_the_same_evidence_and_mix_the_same_estimate():
    # a drive the normalised form explains, so evidence is banked, with a yaw rate of the
    # wrong sign early on: implausible inputs, what was learnt and the evidence discarded
    steps = list(drive(np.full(4, 0.4), 8.0, sine_steer(0.049, 0.5), normalised=True))
    t_ns = np.array([t for t, _, _ in steps], dtype=np.int64)
    signals = np.array([s for _, s, _ in steps])
    flipped = slice(150, 250)
    signals[flipped, Signal.YAW_RATE] *= -1.0
    one_by_one = MultipleModelEstimator(VEHICLE, TYRE, EstimatorSettings(**OWN_MODEL))
    statuses = np.array([one_by_one.step(int(t), s) for t, s in zip(t_ns, signals,
                                                                      strict=True)])
    in_runs = MultipleModelEstimator(VEHICLE, TYRE, EstimatorSettings(**OWN_MODEL))
    run_statuses = np.zeros(len(steps), dtype=np.int64)
    rows = np.zeros((len(steps), ROW_SIZE))
    half = len(steps) // 3
    in_runs.run_steps(t_ns[:half], signals[:half], run_statuses[:half], rows[:half])
    in_runs.run_steps(t_ns[half:], signals[half:], run_statuses[half:], rows[half:])
    np.testing.assert_array_equal(run_statuses, statuses)
    seen = np.bitwise_or.reduce(statuses)
    assert seen & Status.INPUTS_IMPLAUSIBLE and seen & Status.RELEARNING
    assert in_runs.evidence == one_by_one.evidence != 0.0
    assert in_runs.normalised_probability == one_by_one.normalised_probability > 0.5
    np.testing.assert_array_equal(in_runs.mu, one_by_one.mu)
    np.testing.assert_array_equal(in_runs.std, one_by_one.std)
    np.testing.assert_array_equal(in_runs.levels, one_by_one.levels)
    np.testing.assert_array_equal(rows[-1, :4], one_by_one.mu)
