"""The tyre keys as priors: the learnt stiffness factors, their consider term, the shape's
floor and its reported mid-range error, a config without ``tyre:``, and near-limit drives on
held-out tyres."""

from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.cli.main import main
from mu_can.estimator.settings import (
    C_RATE_HZ,
    C_SHAPE_ERROR_SHARE,
    C_STIFFNESS_BOUND,
    C_STIFFNESS_RATE,
    C_STIFFNESS_VAR,
    EstimatorSettings,
    pack_settings,
)
from mu_can.estimator.shape_error import MID_RANGE_RATIO, hold_shape_floor, report_shape_bias
from mu_can.estimator.stiffness import (
    K_COV,
    K_JACOBIAN,
    K_ROW_VAR,
    K_SCALES,
    K_THETA,
    add_stiffness_uncertainty,
    initial_stiffness,
    learn_stiffness,
    stiffness_buffer_size,
)
from mu_can.evaluation import read_estimate_table, read_truth_table
from mu_can.evaluation.accuracy import TruthSeries, truth_at
from mu_can.evaluation.honesty import read_level_table, read_level_truth, score_honesty
from mu_can.simulation.tyre import TYRE_FAMILY, FrictionScaling, slip_stiffnesses, tyre_forces_array
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config
from mu_can.vehicle.kernels import (
    U_FZ,
    U_ROAD_WHEEL_ANGLE,
    U_SIZE,
    U_VX,
    U_WHEEL_SPEED,
    U_YAW_RATE,
    dugoff_forces,
)
from mu_can.vehicle.kernels import vertical_loads as kernel_loads
from mu_can.vehicle.parameters import (
    DUGOFF_SHAPE_ERROR_SHARE,
    TyreParameters,
    VehicleParameters,
    pack_parameters,
)
from tests.oracles import tyre_prior as oracle
from tests.oracles import vehicle_model

VEHICLE = VehicleParameters()
TYRE = TyreParameters()
P = pack_parameters(VEHICLE, TYRE)
LOG_STD = math.log1p(0.35)

manoeuvre = st.tuples(
    st.floats(5.0, 40.0),  # vx
    st.floats(-0.8, 0.8),  # vy
    st.floats(-0.5, 0.5),  # r
    st.floats(-0.12, 0.12),  # delta
    st.lists(st.floats(0.9, 1.1), min_size=4, max_size=4),  # wheel speed / vx
    st.floats(-8, 4),  # ax
    st.floats(-8, 8),  # ay
)


def _case(case, mus, log_factors):
    vx, vy, r, delta, ratios, ax, ay = case
    u = np.zeros(U_SIZE)
    u[U_VX], u[U_YAW_RATE], u[U_ROAD_WHEEL_ANGLE] = vx, r, delta
    u[U_WHEEL_SPEED : U_WHEEL_SPEED + 4] = vx * np.array(ratios)
    u[U_FZ : U_FZ + 4] = kernel_loads(P, ax, ay)
    c = pack_settings(EstimatorSettings(), 100.0, "front")
    c[C_STIFFNESS_VAR] = LOG_STD**2
    c[C_STIFFNESS_BOUND] = 2.5 * LOG_STD
    k = np.zeros(stiffness_buffer_size(5))
    initial_stiffness(c, k)
    k[K_THETA : K_THETA + 4] = log_factors
    k[K_SCALES : K_SCALES + 4] = np.exp(log_factors)
    x = np.array([*mus, vy])
    inputs = dict(vx=vx, r=r, delta=delta, wheel_speed=u[U_WHEEL_SPEED : U_WHEEL_SPEED + 4],
                  fz=u[U_FZ : U_FZ + 4], normalised=False)
    return c, k, x, u, inputs


@settings(max_examples=100, deadline=None)
@given(manoeuvre, st.lists(st.floats(0.1, 1.3), min_size=4, max_size=4),
       st.lists(st.floats(-0.5, 0.5), min_size=4, max_size=4))
def test_stiffness_consider_term_matches_its_oracle(case, mus, log_factors):
    c, k, x, u, inputs = _case(case, mus, log_factors)
    r_cov = np.diag([1.0, 1.2, 0.5])
    expected_r = r_cov.copy()
    add_stiffness_uncertainty(c, k, x, P, u, r_cov)
    jacobian = oracle.stiffness_jacobian(VEHICLE, TYRE, x, np.exp(log_factors), inputs)
    np.testing.assert_allclose(k[K_JACOBIAN : K_JACOBIAN + 12].reshape(3, 4), jacobian,
                               rtol=1e-7, atol=1e-9)
    p_theta = k[K_COV : K_COV + 16].reshape(4, 4)
    np.testing.assert_allclose(r_cov, oracle.consider(expected_r, jacobian, p_theta),
                               rtol=1e-7, atol=1e-9)
    np.testing.assert_array_equal(k[K_ROW_VAR : K_ROW_VAR + 3], [1.0, 1.2, 0.5])


@settings(max_examples=100, deadline=None)
@given(manoeuvre, st.lists(st.floats(0.1, 1.3), min_size=4, max_size=4),
       st.lists(st.floats(-0.5, 0.5), min_size=4, max_size=4),
       st.lists(st.floats(-9, 9), min_size=3, max_size=3))
def test_stiffness_learning_matches_its_oracle(case, mus, log_factors, z):
    c, k, x, u, inputs = _case(case, mus, log_factors)
    k[K_ROW_VAR : K_ROW_VAR + 3] = [1.0, 1.0, 0.4]
    theta0 = k[K_THETA : K_THETA + 4].copy()
    p0 = k[K_COV : K_COV + 16].reshape(4, 4).copy()
    z = np.array(z)
    learn_stiffness(c, k, x, P, u, z)
    scales = np.exp(log_factors)
    jacobian = oracle.stiffness_jacobian(VEHICLE, TYRE, x, scales, inputs)
    predicted = vehicle_model.measure_at_loads(VEHICLE, TYRE, x[None, :], scales=scales,
                                               **inputs)[0]
    theta, p_theta = oracle.learn(
        theta0, p0, jacobian, z, predicted, np.array([1.0, 1.0, 0.4]),
        c[C_STIFFNESS_RATE] / c[C_RATE_HZ], c[C_STIFFNESS_VAR], c[C_STIFFNESS_BOUND])
    np.testing.assert_allclose(k[K_THETA : K_THETA + 4], theta, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(k[K_COV : K_COV + 16].reshape(4, 4), p_theta, rtol=1e-6,
                               atol=1e-12)
    np.testing.assert_array_equal(k[K_SCALES : K_SCALES + 4], np.exp(k[K_THETA : K_THETA + 4]))
    # the cornering factors are considered, never learnt
    np.testing.assert_array_equal(k[K_THETA + 2 : K_THETA + 4], theta0[2:])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.05, 1.3), min_size=4, max_size=4),
       st.lists(st.floats(0.0, 1.3), min_size=4, max_size=4),
       st.lists(st.floats(1e-6, 0.06), min_size=4, max_size=4), st.floats(0.0, 0.3))
def test_shape_floor_matches_its_oracle(mus, reference, variances, share):
    c = pack_settings(EstimatorSettings(), 100.0, "front")
    c[C_SHAPE_ERROR_SHARE] = share
    x = np.array([*mus, 0.1])
    covariance = np.diag([*variances, 0.09])
    covariance[0, 1] = covariance[1, 0] = 0.3 * math.sqrt(variances[0] * variances[1])
    expected = oracle.shape_floor(share, x, covariance, np.array(reference))
    raised = not np.array_equal(expected, covariance)
    held = hold_shape_floor(c, x, covariance, np.array(reference))
    np.testing.assert_allclose(covariance, expected, rtol=1e-12, atol=1e-15)
    assert held == raised
    assert np.all(np.sqrt(np.diagonal(covariance)[:4])
                  >= share * np.maximum(mus, reference) * (1 - 1e-12))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.05, 1.3), min_size=4, max_size=4),
       st.lists(st.floats(0.0, 1.3), min_size=4, max_size=4),
       st.lists(st.floats(1e-6, 0.06), min_size=4, max_size=4), st.floats(0.0, 0.3))
def test_reported_shape_bias_matches_its_oracle(mus, reference, variances, share):
    c = pack_settings(EstimatorSettings(), 100.0, "front")
    c[C_SHAPE_ERROR_SHARE] = share
    x = np.array([*mus, 0.1])
    covariance = np.diag([*variances, 0.09])
    std = np.sqrt(np.array(variances))
    expected_std = oracle.reported_shape_bias(
        MID_RANGE_RATIO * share, x, covariance, np.array(reference), std)
    report_shape_bias(c, x, covariance, np.array(reference), std)
    np.testing.assert_allclose(std, expected_std, rtol=1e-12)
    # the filter's covariance is its own
    np.testing.assert_array_equal(covariance, np.diag([*variances, 0.09]))
    assert np.all(std >= MID_RANGE_RATIO * share * np.maximum(mus, reference) * (1 - 1e-12))


def _dugoff_mu_error(tyre_name: str, axis: int, utilisation: float) -> float:
    """Relative error of the mu that Dugoff's curve (at the tyre's own stiffness) reads from a
    Magic Formula tyre's force at ``utilisation`` of its peak, at the slip it takes, in pure
    longitudinal (``axis`` 0) or lateral (1) slip, mu 0.9 at the nominal load."""
    tyre, mu = TYRE_FAMILY[tyre_name], 0.9
    fz = tyre.nominal_load_n
    slips = np.linspace(1e-5, 0.3, 6000)
    kappa, alpha = (slips, 0.0) if axis == 0 else (0.0, slips)
    force = tyre_forces_array(kappa, alpha, fz, mu, FrictionScaling.PEAK, tyre)[axis]
    target = utilisation * force.max()
    slip = slips[np.argmax(force >= target)]
    kx, ky = slip_stiffnesses(fz, tyre.pack())
    low, high = target / fz, 3.0
    for _ in range(60):  # Dugoff's force grows with mu: bisect for the mu that gives target
        mid = 0.5 * (low + high)
        args = (slip, 0.0) if axis == 0 else (0.0, slip)
        f = dugoff_forces(mid, fz, args[1], args[0], kx / fz, ky / fz, False)[axis]
        low, high = (low, mid) if f >= target else (mid, high)
    return high / mu - 1.0


@pytest.mark.parametrize("tyre_name", sorted(TYRE_FAMILY))
def test_dugoff_reads_the_family_tyres_low_below_the_limit_within_the_reported_std(tyre_name):
    share = DUGOFF_SHAPE_ERROR_SHARE
    for axis in (0, 1):
        errors = {u: _dugoff_mu_error(tyre_name, axis, u)
                  for u in (0.4, 0.5, 0.6, 0.8, 0.9, 1.0)}
        # from 40 % of the peak force to 60 % it reads low, beyond the filter's two sigma
        # there (at half the peak by 20-25 %) but within the reported two sigma
        assert all(-2.0 * MID_RANGE_RATIO * share <= errors[u] < 0.0 for u in (0.4, 0.5, 0.6))
        assert errors[0.5] < -2.0 * share, errors
        # near the limit it reads high, within the filter's own two sigma
        assert all(0.0 < errors[u] <= 2.0 * share for u in (0.8, 0.9, 1.0)), errors


def _without_tyre(config: Path) -> Path:
    top = yaml.safe_load(config.read_text(encoding="utf-8"))
    del top["tyre"]
    config.write_text(yaml.safe_dump(top, sort_keys=False), encoding="utf-8")
    return config


def _quiet(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    return code, out.getvalue()


def test_a_config_without_a_tyre_section_loads_runs_and_shows_its_prior(tmp_path):
    config = _without_tyre(write_config(BENCH_VEHICLES["sedan"], tmp_path / "c.yaml"))
    code, shown = _quiet(["check-config", "--config", str(config)])
    assert code == 0
    assert "stiffness prior 20 / 18 per load +-35%, learnt per axle" in shown
    log = tmp_path / "x.log"
    assert _quiet(["simulate", "--scenario", "paper_dry", "--duration", "8", "--vehicle",
                   "sedan", "--tyre", "all_season", "--out", str(log)])[0] == 0
    assert _quiet(["replay", str(log), "--config", str(config),
                   "--out", str(tmp_path / "x.csv")])[0] == 0
    est = read_estimate_table(tmp_path / "x.csv")
    assert est.mu.shape[0] > 700 and np.all(np.isfinite(est.mu)) and np.all(est.std > 0)


def _near_limit(tmp_path: Path, vehicle: str, tyre: str, scenario: str, prior: bool):
    """Per-wheel 2-sigma coverage and confidently wrong share of a held-out tyre's drive,
    with a spec-sheet config 30 % off in both stiffnesses."""
    config = write_config(BENCH_VEHICLES[vehicle], tmp_path / f"{prior}.yaml", None,
                          (0.3, -0.3))
    if not prior:  # the stiffnesses taken as given, the shape as exact: the old estimator
        top = yaml.safe_load(config.read_text(encoding="utf-8"))
        top["tyre"] |= {"stiffness_std": 0.0, "shape_error_share": 0.0}
        config.write_text(yaml.safe_dump(top, sort_keys=False), encoding="utf-8")
    log = tmp_path / "x.log"
    if not log.exists():
        assert _quiet(["simulate", "--scenario", scenario, "--vehicle", vehicle, "--tyre", tyre,
                       "--sensors", "ideal", "--out", str(log)])[0] == 0
    table = tmp_path / f"{prior}.csv"
    assert _quiet(["replay", str(log), "--config", str(config), "--out", str(table)])[0] == 0
    est, truth = read_estimate_table(table), read_truth_table(tmp_path / "x.truth.csv")
    at = truth_at(TruthSeries(truth.t - truth.t[0], truth.mu, truth.util, truth.vx),
                  est.t - truth.t[0])
    error = est.mu - at.mu
    coverage = np.mean(np.abs(error) <= 2 * est.std, axis=0)
    confidently_wrong = np.mean((est.std < 0.05) & (np.abs(error) > 0.1), axis=0)
    return coverage, confidently_wrong


@pytest.mark.parametrize(("vehicle", "tyre"), [("sedan", "all_season"), ("awd", "light_truck")])
def test_near_limit_drives_on_held_out_tyres_are_covered_and_never_confidently_wrong(
    tmp_path, vehicle, tyre
):
    # every wheel meets the 95 % goal on paper_dry (ideal sensors); the stiffnesses and shape
    # taken as exact cover the front-left wheel far less
    coverage, confidently_wrong = _near_limit(tmp_path, vehicle, tyre, "paper_dry", True)
    assert np.all(confidently_wrong == 0.0)
    assert np.all(coverage >= 0.95), coverage
    old_coverage, _ = _near_limit(tmp_path, vehicle, tyre, "paper_dry", False)
    assert coverage.min() > old_coverage.min() + 0.1, (coverage, old_coverage)


def test_a_split_mu_stop_is_covered_at_every_level(tmp_path):
    # spec-sheet config 30 % off in both stiffnesses; the road's band held Dugoff's error
    # below the limit out and covered the truth in 70 % of the steps
    config = write_config(BENCH_VEHICLES["sedan"], tmp_path / "c.yaml", None, (0.3, -0.3))
    log = tmp_path / "x.log"
    assert _quiet(["simulate", "--scenario", "split_mu", "--duration", "10", "--vehicle",
                   "sedan", "--tyre", "summer_touring", "--sensors", "ideal",
                   "--out", str(log)])[0] == 0
    assert _quiet(["replay", str(log), "--config", str(config),
                   "--out", str(tmp_path / "x.csv")])[0] == 0
    table = read_level_table(tmp_path / "x.csv")
    scores = score_honesty(table, read_level_truth(tmp_path / "x.truth.csv", table.t))
    for level, columns in scores.items():
        for column in columns:
            assert column.coverage >= 0.95, (level, column)
            assert column.confidently_wrong == 0.0, (level, column)
