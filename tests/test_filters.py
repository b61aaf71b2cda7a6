"""The three filters through their public interface: exactness, equivalences, documented rules."""

from __future__ import annotations

import math
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from mu_can.filters import (
    CubatureKalmanFilter,
    ExtendedKalmanFilter,
    UnscentedKalmanFilter,
    compiled,
)
from tests.oracles import filters as oracle

Array = oracle.Array
Filter = CubatureKalmanFilter | UnscentedKalmanFilter | ExtendedKalmanFilter
FilterFactory = Callable[..., Filter]


def _ukf_sharp(*args: Any, **kwargs: Any) -> UnscentedKalmanFilter:
    """A UKF with a negative centre mean weight, still exact on linear models."""
    return UnscentedKalmanFilter(*args, alpha=0.5, beta=2.0, kappa=1.0, **kwargs)


def _ckf_textbook(*args: Any, **kwargs: Any) -> CubatureKalmanFilter:
    """The cubature filter whose predicted measurement is its points' mean."""
    return CubatureKalmanFilter(*args, predict_at_mean=False, **kwargs)


FACTORIES: dict[str, FilterFactory] = {
    "ckf": CubatureKalmanFilter,
    "ckf-textbook": _ckf_textbook,
    "ukf": UnscentedKalmanFilter,
    "ukf-scaled": _ukf_sharp,
    "ekf": ExtendedKalmanFilter,
}


def _linear_model(
    rng: np.random.Generator, n: int, m: int
) -> tuple[Array, Array, Array, Array, Array]:
    """x0, P0, Q, R, H, c of a random linear model whose random walk acts on observed states.

    Q = H^T C H spans the row space of H, so the covariance stays bounded while the filter
    runs many steps.
    """
    h = rng.normal(size=(m, n))
    q = h.T @ oracle.random_covariance(rng, m, scale=0.05) @ h
    return (
        rng.normal(size=n),
        oracle.random_covariance(rng, n),
        0.5 * (q + q.T),
        oracle.random_covariance(rng, m, scale=0.3),
        np.concatenate([h, rng.normal(size=(m, 1))], axis=1),
    )


@pytest.mark.parametrize("name", FACTORIES)
@pytest.mark.parametrize(("n", "m"), [(1, 1), (2, 1), (3, 2), (4, 4), (5, 3), (6, 2), (6, 4)])
def test_filter_equals_the_exact_linear_kalman_filter(name: str, n: int, m: int) -> None:
    rng = np.random.default_rng(100 * n + m)
    x0, p0, q, r, hc = _linear_model(rng, n, m)
    h, c = hc[:, :n], hc[:, n]
    # A central difference of a linear h has no truncation error, only the round-off
    # eps |h(x)| / h_j, which the default step (tuned for curved models) leaves near 1e-9:
    # a larger step isolates the EKF's algebra. The default step is tested on a curved h.
    options = {"relative_step": 1e-3} if name == "ekf" else {}
    f = FACTORIES[name](x0, p0, q, r, **options)
    reference = oracle.LinearKalmanFilter(x0, p0, q, r, h, c)
    truth = x0.copy()
    for _ in range(300):
        dx = rng.normal(scale=0.05, size=n)
        truth += dx + rng.multivariate_normal(np.zeros(n), q)
        z = h @ truth + c + rng.multivariate_normal(np.zeros(m), r)
        f.predict(dx)
        reference.predict(dx)
        f.update(z, f.points @ h.T + c)
        reference.update(z)
        np.testing.assert_allclose(f.x, reference.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(f.P, reference.P, rtol=0, atol=1e-9)
        assert f.nis == pytest.approx(reference.nis, rel=1e-9, abs=1e-9)
    assert f.covariance_repairs == 0


def test_default_difference_step_gives_the_analytic_extended_update() -> None:
    rng = np.random.default_rng(12)
    n, m = 5, 3
    h = rng.normal(size=(m, n))
    r = oracle.random_covariance(rng, m, scale=0.1)
    f = ExtendedKalmanFilter(rng.normal(size=n), oracle.random_covariance(rng, n), np.eye(n), r)
    for _ in range(20):
        f.predict()
        x, p = f.x.copy(), f.P.copy()
        z = rng.normal(size=m)
        # h(x) = tanh(H x), Jacobian diag(1 - tanh^2(H x)) H
        jacobian = (1.0 - np.tanh(h @ x) ** 2)[:, None] * h
        pyy = jacobian @ p @ jacobian.T + r
        expected_x, _, _, _ = oracle.gaussian_correct(x, p, p @ jacobian.T, pyy, np.tanh(h @ x), z)
        f.update(z, np.tanh(f.points @ h.T))
        np.testing.assert_allclose(f.x, expected_x, rtol=1e-8, atol=1e-8)


def _saturating_model(rng: np.random.Generator, n: int, m: int) -> Callable[[Array], Array]:
    """A random tanh (saturation) measurement model evaluated row-wise on points."""
    h = rng.normal(size=(m, n))
    c = rng.normal(size=m)

    def model(points: Array) -> Array:
        return 1.5 * np.tanh(points @ h.T) + c

    return model


@pytest.mark.parametrize(("n", "m"), [(1, 1), (3, 2), (5, 3), (6, 4)])
def test_unit_unscented_filter_reproduces_the_textbook_cubature_filter(n: int, m: int) -> None:
    rng = np.random.default_rng(n + 10 * m)
    x0 = rng.normal(size=n)
    p0 = oracle.random_covariance(rng, n)
    q = oracle.random_covariance(rng, n, scale=0.01)
    r = oracle.random_covariance(rng, m, scale=0.1)
    h = _saturating_model(rng, n, m)
    ckf = CubatureKalmanFilter(x0, p0, q, r, predict_at_mean=False)
    ukf = UnscentedKalmanFilter(x0, p0, q, r, alpha=1.0, beta=0.0, kappa=0.0)
    for _ in range(500):
        z = h(rng.normal(size=(1, n)))[0]
        dx = rng.normal(scale=0.01, size=n)
        ckf.predict(dx)
        ukf.predict(dx)
        # The UKF's centre point has weight 0; its other points are the CKF's.
        np.testing.assert_array_equal(ukf.points[1:], ckf.points)
        ckf.update(z, h(ckf.points))
        ukf.update(z, h(ukf.points))
        np.testing.assert_allclose(ukf.x, ckf.x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ukf.P, ckf.P, rtol=1e-12, atol=1e-12)
        assert ukf.nis == pytest.approx(ckf.nis, rel=1e-12)


@pytest.mark.parametrize(("n", "m"), [(1, 1), (3, 2), (5, 3), (6, 4)])
def test_the_cubature_filter_predicts_h_at_its_mean_on_the_unscented_filters_points(
        n: int, m: int) -> None:
    rng = np.random.default_rng(n + 10 * m)
    x0 = rng.normal(size=n)
    p0 = oracle.random_covariance(rng, n)
    q = oracle.random_covariance(rng, n, scale=0.01)
    r = oracle.random_covariance(rng, m, scale=0.1)
    h = _saturating_model(rng, n, m)
    ckf = CubatureKalmanFilter(x0, p0, q, r)
    ukf = UnscentedKalmanFilter(x0, p0, q, r, alpha=1.0, beta=0.0, kappa=0.0)
    for _ in range(50):
        z = h(rng.normal(size=(1, n)))[0]
        ckf.predict()
        ukf.predict()
        np.testing.assert_array_equal(ukf.points, ckf.points)
        np.testing.assert_array_equal(ckf.points[0], ckf.x)
        y = h(ckf.points)
        ckf.update(z, y)
        np.testing.assert_array_equal(ckf.predicted_measurement, y[0])
        np.testing.assert_array_equal(ckf.innovation, z - y[0])
        # the same points from here on: the filters differ in their updates only
        ukf.x, ukf.P = ckf.x, ckf.P


def _concave_force(points: Array) -> Array:
    """A tyre's force per load against its mu (column 0) at a fixed slip demand of 0.9:
    mu where the tyre saturates, bending smoothly to the demand above it."""
    mu = points[:, :1]
    return 0.9 - np.logaddexp(0.0, -12.0 * (mu - 0.9)) / 12.0


@pytest.mark.parametrize("mu_true", [0.9, 1.0])
def test_a_wide_spread_over_a_concave_limit_does_not_bias_the_cubature_filter_up(
        mu_true: float) -> None:
    # Q regrows the variance to its cap of 0.15^2 before every update (a model error kept in
    # P, as the estimator's force-shape floor keeps it): the textbook filter settles where
    # the points' mean force matches z, above the truth; h at the mean matches it there.
    rng = np.random.default_rng(3)
    r = np.array([[0.02**2]])
    wide = [[0.15**2]]
    cap = np.array([0.15**2])
    ckf = CubatureKalmanFilter([0.8], wide, wide, r, variance_cap=cap)
    textbook = CubatureKalmanFilter([0.8], wide, wide, r, variance_cap=cap,
                                    predict_at_mean=False)
    truth = _concave_force(np.array([[mu_true]]))[0]
    settled = []
    for k in range(400):
        z = truth + rng.normal(scale=0.02, size=1)
        for f in (ckf, textbook):
            f.predict()
            f.update(z, _concave_force(np.asarray(f.points)))
        if k >= 300:
            settled.append((ckf.x[0], textbook.x[0]))
    ckf_mean, textbook_mean = np.mean(settled, axis=0)
    assert abs(ckf_mean - mu_true) < 0.02
    assert textbook_mean - mu_true > 0.05


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_nis_is_chi_square_with_m_degrees_of_freedom_on_a_matched_model(name: str) -> None:
    rng = np.random.default_rng(7)
    n, m, steps = 4, 3, 4000
    x0, p0, q, r, hc = _linear_model(rng, n, m)
    h, c = hc[:, :n], hc[:, n]
    truth = x0 + np.linalg.cholesky(p0) @ rng.normal(size=n)
    f = FACTORIES[name](x0, p0, q, r)
    nis = np.empty(steps)
    for k in range(steps):
        truth += rng.multivariate_normal(np.zeros(n), q)
        f.predict()
        f.update(h @ truth + c + rng.multivariate_normal(np.zeros(m), r), f.points @ h.T + c)
        nis[k] = f.nis
    # mean of chi2(m) is m, its variance 2m: 4 standard errors of the mean.
    assert abs(nis.mean() - m) < 4.0 * np.sqrt(2.0 * m / steps)


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_two_updates_between_predictions_are_sequential_updates(name: str) -> None:
    rng = np.random.default_rng(8)
    n, m = 3, 2
    x0, p0, q, r, hc = _linear_model(rng, n, m)
    h, c = hc[:, :n], hc[:, n]
    f = FACTORIES[name](x0, p0, q, r)
    reference = oracle.LinearKalmanFilter(x0, p0, q, r, h, c)
    f.predict()
    reference.predict(np.zeros(n))
    for z in rng.normal(size=(2, m)):
        f.update(z, f.points @ h.T + c)
        reference.update(z)
    np.testing.assert_allclose(f.x, reference.x, atol=1e-9)
    np.testing.assert_allclose(f.P, reference.P, atol=1e-9)


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_variance_cap_scales_row_and_column_and_keeps_the_correlation(name: str) -> None:
    p0 = np.array([[1.0, 0.5], [0.5, 1.0]])
    q = np.diag([3.0, 0.0])
    f = FACTORIES[name](np.zeros(2), p0, q, np.eye(1), variance_cap=[2.0, np.inf])
    f.predict()
    # P + Q = [[4, .5], [.5, 1]]; row and column 0 scaled by sqrt(2 / 4).
    expected = np.array([[2.0, 0.5 / np.sqrt(2.0)], [0.5 / np.sqrt(2.0), 1.0]])
    np.testing.assert_allclose(f.P, expected, rtol=1e-15)
    correlation = f.P[0, 1] / np.sqrt(f.P[0, 0] * f.P[1, 1])
    assert correlation == pytest.approx(0.5 / np.sqrt(4.0), rel=1e-14)


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_an_unobservable_state_never_exceeds_its_cap(name: str) -> None:
    # State 1 is never measured; its random walk would grow without bound.
    f = FACTORIES[name](np.zeros(2), np.eye(2), 0.1 * np.eye(2), np.eye(1), variance_cap=[10, 2])
    h = np.array([[1.0, 0.0]])
    for z in np.random.default_rng(9).normal(size=(100, 1)):
        f.predict()
        assert f.P[1, 1] <= 2.0
        f.update(z, f.points @ h.T)
    assert f.P[1, 1] == 2.0
    assert f.P[0, 0] < 1.0


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_bounds_project_the_mean_and_keep_the_covariance(name: str) -> None:
    # Scalar, H = 1, P = R = 1: the unconstrained update is x = 0.5 + 0.5 (z - 0.5).
    f = FACTORIES[name]([0.5], [[1.0]], [[0.0]], [[1.0]], lower=[0.0], upper=[1.0])
    f.update(np.array([10.0]), f.points.copy())
    assert f.x[0] == 1.0
    assert f.at_bound.tolist() == [True]
    assert f.P[0, 0] == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(f.innovation, [9.5], rtol=1e-12)
    f.update(np.array([-10.0]), f.points.copy())
    # from x = 1, P = 0.5: 1 + (1/3)(-11) < 0, clipped onto the lower bound.
    assert f.x[0] == 0.0
    assert f.at_bound.tolist() == [True]
    f.update(np.array([0.3]), f.points.copy())
    assert 0.0 < f.x[0] < 1.0
    assert f.at_bound.tolist() == [False]


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_a_drift_out_of_the_box_is_projected_before_the_points_are_drawn(name: str) -> None:
    f = FACTORIES[name]([0.9, 0.5], np.eye(2), np.zeros((2, 2)), np.eye(1), upper=[1.0, 1.0])
    f.predict(np.array([0.3, 0.1]))
    np.testing.assert_array_equal(f.x, [1.0, 0.6])
    assert f.at_bound.tolist() == [True, False]
    np.testing.assert_allclose(f.points.mean(axis=0), [1.0, 0.6], rtol=1e-15)


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_the_guard_repairs_a_covariance_that_round_off_made_indefinite(name: str) -> None:
    f = FACTORIES[name](np.zeros(2), np.eye(2), np.zeros((2, 2)), np.eye(2))
    # P + Q = [[1, 1], [1, 1 - 1e-15]] has an eigenvalue of -5e-16.
    f.Q[:, :] = [[0.0, 1.0], [1.0, -1e-15]]
    f.predict()
    assert f.covariance_repairs == 1
    assert np.all(np.linalg.eigvalsh(f.P) > 0.0)
    np.testing.assert_allclose(f.P, [[1.0, 1.0], [1.0, 1.0]], rtol=1e-9)


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_a_covariance_the_guard_cannot_repair_raises(name: str) -> None:
    f = FACTORIES[name](np.zeros(2), np.eye(2), np.zeros((2, 2)), np.eye(2))
    f.Q[:, :] = np.diag([0.0, -9.0])
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        f.predict()


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_non_finite_inputs_raise_and_leave_the_state_unchanged(name: str) -> None:
    f = FACTORIES[name](np.zeros(2), np.eye(2), 0.1 * np.eye(2), np.eye(1))
    x, p, points = f.x.copy(), f.P.copy(), f.points.copy()
    y = np.zeros((f.n_points, 1))
    with pytest.raises(ValueError, match="finite"):
        f.predict(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="finite"):
        f.update(np.array([np.inf]), y)
    y[1, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        f.update(np.zeros(1), y)
    f.R[0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        f.update(np.zeros(1), np.zeros((f.n_points, 1)))
    assert np.array_equal(f.x, x) and np.array_equal(f.P, p)
    assert np.array_equal(f.points, points)


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_step_arguments_of_the_wrong_shape_raise(name: str) -> None:
    f = FACTORIES[name](np.zeros(3), np.eye(3), np.eye(3), np.eye(2))
    good_y = np.zeros((f.n_points, 2))
    with pytest.raises(ValueError, match="dx"):
        f.predict(np.zeros(2))
    with pytest.raises(ValueError, match="dx"):
        f.predict([0.0, 0.0, 0.0])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="z"):
        f.update(np.zeros(3), good_y)
    with pytest.raises(ValueError, match="Y"):
        f.update(np.zeros(2), np.zeros((f.n_points + 1, 2)))


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_q_and_r_written_in_place_are_used_by_the_next_step(name: str) -> None:
    f = FACTORIES[name](np.zeros(1), [[1.0]], [[0.0]], [[1.0]])
    f.Q[0, 0] = 3.0
    f.predict()
    assert f.P[0, 0] == 4.0
    f.R[0, 0] = 4.0
    f.update(np.array([1.0]), f.points.copy())
    # K = 4 / (4 + 4), P = 4 - 4 K
    assert f.gain[0, 0] == pytest.approx(0.5, rel=1e-12)
    assert f.P[0, 0] == pytest.approx(2.0, rel=1e-12)
    assert f.innovation_covariance[0, 0] == pytest.approx(8.0, rel=1e-12)
    assert f.innovation_covariance_factor[0, 0] == pytest.approx(math.sqrt(8.0), rel=1e-12)
    assert f.predicted_measurement[0] == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_assigning_x_or_p_checks_it_and_redraws_the_points(name: str) -> None:
    f = FACTORIES[name](np.zeros(2), np.eye(2), np.eye(2), np.eye(1), upper=[5.0, 5.0])
    f.x = [1.0, 2.0]
    f.P = np.diag([4.0, 9.0])
    centre = f.points.mean(axis=0)
    np.testing.assert_allclose(centre, [1.0, 2.0], rtol=1e-14)
    if name != "ekf":
        spread = f.points - centre
        weights = 1.0 / (2 * 2)
        np.testing.assert_allclose(weights * spread.T @ spread, f.P, rtol=1e-14)
    with pytest.raises(ValueError, match="x must lie within"):
        f.x = [6.0, 0.0]
    with pytest.raises(ValueError, match="positive definite"):
        f.P = -np.eye(2)
    with pytest.raises(ValueError):
        f.x[0] = 3.0
    with pytest.raises(ValueError):
        f.points[0, 0] = 3.0


def test_points_follow_the_documented_layouts() -> None:
    x0, p0 = np.array([1.0, -2.0]), np.diag([4.0, 9.0])
    ckf = CubatureKalmanFilter(x0, p0, np.zeros((2, 2)), np.eye(1))
    ukf = UnscentedKalmanFilter(x0, p0, np.zeros((2, 2)), np.eye(1), alpha=0.5, kappa=1.0)
    ekf = ExtendedKalmanFilter(x0, p0, np.zeros((2, 2)), np.eye(1), relative_step=1e-3)
    assert (ckf.n_points, ukf.n_points, ekf.n_points) == (5, 5, 5)
    # Columns of S = diag(2, 3), scaled by sqrt(n) = sqrt(2) for the CKF and by
    # sqrt(alpha^2 (n + kappa)) = sqrt(0.75) for the UKF.
    offsets = np.diag([2.0, 3.0])
    ckf_pairs = np.concatenate([x0 + np.sqrt(2.0) * offsets, x0 - np.sqrt(2.0) * offsets])
    ukf_pairs = np.concatenate([x0 + np.sqrt(0.75) * offsets, x0 - np.sqrt(0.75) * offsets])
    np.testing.assert_allclose(ckf.points, np.concatenate([x0[None, :], ckf_pairs]), rtol=1e-15)
    np.testing.assert_allclose(ukf.points, np.concatenate([x0[None, :], ukf_pairs]), rtol=1e-15)
    # h_j = 1e-3 max(1, |x_j|) = (1e-3, 2e-3)
    ekf_points = np.array([[1, -2], [1.001, -2], [1, -1.998], [0.999, -2], [1, -2.002]])
    np.testing.assert_allclose(ekf.points, ekf_points, rtol=1e-15)


GOOD: dict[str, Any] = {
    "x0": np.zeros(2),
    "P0": np.eye(2),
    "Q": np.zeros((2, 2)),
    "R": np.eye(1),
}
BAD_ARGUMENTS: list[tuple[dict[str, Any], str]] = [
    ({"x0": np.zeros((2, 1))}, "x0 must have shape"),
    ({"x0": []}, "x0 must have shape"),
    ({"x0": [0.0, np.nan]}, "x0 must be finite"),
    ({"x0": ["a", "b"]}, "x0 must hold real numbers"),
    ({"x0": [1j, 0]}, "x0 must hold real numbers"),
    ({"P0": np.eye(3)}, r"P0 must have shape \(2, 2\)"),
    ({"P0": np.ones(2)}, "P0 must have shape"),
    ({"P0": [[1.0, 0.5], [0.0, 1.0]]}, "P0 must be symmetric"),
    ({"P0": [[1.0, 2.0], [2.0, 1.0]]}, "P0 must be positive definite"),
    ({"P0": np.zeros((2, 2))}, "P0 must be positive definite"),
    ({"P0": [[1.0, 0.0], [0.0, np.inf]]}, "P0 must be finite"),
    ({"Q": -np.eye(2)}, "Q must be positive semidefinite"),
    ({"Q": [[0.0, 1.0], [0.0, 0.0]]}, "Q must be symmetric"),
    ({"Q": np.zeros((3, 3))}, "Q must have shape"),
    ({"R": np.zeros((1, 1))}, "R must be positive definite"),
    ({"R": np.ones(1)}, "R must have shape"),
    ({"R": np.zeros((0, 0))}, "R must have shape"),
    ({"R": [[np.nan]]}, "R must be finite"),
    ({"lower": [0.0]}, r"lower must have shape \(2,\)"),
    ({"upper": [np.nan, 1.0]}, "upper must not hold NaN"),
    ({"lower": [1.0, 0.0], "upper": [0.0, 0.0]}, "lower must not exceed upper"),
    ({"lower": [0.5, -1.0]}, "x0 must lie within"),
    ({"variance_cap": [1.0, 0.0]}, "variance_cap must be positive"),
    ({"variance_cap": [1.0]}, "variance_cap must have shape"),
]


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
@pytest.mark.parametrize(("change", "message"), BAD_ARGUMENTS)
def test_bad_constructor_arguments_raise(name: str, change: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        FACTORIES[name](**{**GOOD, **change})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"alpha": 0.0}, "alpha must be 0.0001 to 1, not 0.0"),
        ({"alpha": np.nan}, "alpha must be 0.0001 to 1, not nan"),
        ({"alpha": 1.5}, "alpha must be 0.0001 to 1, not 1.5"),
        ({"beta": np.inf}, "beta must be 0 to 10, not inf"),
        ({"kappa": "1"}, "kappa must be a finite"),
        ({"kappa": -2.0}, "n \\+ kappa must be positive"),
    ],
)
def test_bad_unscented_parameters_raise(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        UnscentedKalmanFilter(**GOOD, **kwargs)


@pytest.mark.parametrize("step", [0.0, -1e-6, np.inf, "1e-6"])
def test_bad_difference_step_raises(step: Any) -> None:
    with pytest.raises(ValueError, match="relative_step"):
        ExtendedKalmanFilter(**GOOD, relative_step=step)


@pytest.mark.parametrize("name", ["ckf", "ukf", "ekf"])
def test_steps_allocate_nothing(name: str) -> None:
    n, m = 5, 3
    rng = np.random.default_rng(11)
    x0, p0, q, r, hc = _linear_model(rng, n, m)
    f = FACTORIES[name](x0, p0, q, r)
    h, c = hc[:, :n], hc[:, n]
    # The caller's buffers and a precomputed measurement stream: only the filter is measured.
    y = np.empty((f.n_points, m))
    dx = np.full(n, 1e-3)
    zs = rng.normal(size=(20_000, m))

    def run(count: int) -> None:
        for k in range(count):
            f.predict(dx)
            np.matmul(f.points, h.T, out=y)
            np.add(y, c, out=y)
            f.update(zs[k], y)

    run(1_000)
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot()
        run(20_000)
        after = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    growth = sum(stat.size_diff for stat in after.compare_to(before, "filename"))
    assert growth < 4096, f"{growth} bytes retained over 20000 steps"


@pytest.mark.parametrize("name", FACTORIES)
def test_the_compiled_entry_points_step_exactly_as_the_methods(name: str) -> None:
    """predict/update of mu_can.filters.compiled on kernel_state, with the statuses handed
    back, are the methods' own steps bit for bit, repairs and failures included."""
    rng = np.random.default_rng(7)
    x0, p0, q, r, hc = _linear_model(rng, 4, 3)
    h, c = hc[:, :4], hc[:, 4]
    by_method = FACTORIES[name](x0, p0, q, r)
    fused = FACTORIES[name](x0, p0, q, r)
    state = fused.kernel_state
    assert len(state) == len(compiled.KERNEL_STATE_FIELDS)
    kind, parameter, x, p, q_buf, r_buf, cap, bounds, at_bound, factor, points, *work = state
    vectors, matrices, pxy_t, gain_t, weights, jacobian, square = work
    for _ in range(20):
        dx = rng.normal(scale=0.1, size=4)
        z = rng.normal(size=3)
        by_method.predict(dx)
        fused.account_predict(compiled.predict(kind, parameter, x, p, q_buf, dx, cap, bounds,
                                               at_bound, factor, points))
        y = np.tanh(by_method.points @ h.T) + c  # curved, so the filters differ
        by_method.update(z, y)
        fused.account_update(*compiled.update(
            kind, parameter, x, p, points, y.copy(), z, r_buf, bounds, at_bound, vectors,
            matrices, pxy_t, gain_t, weights, jacobian, square, factor))
        assert np.array_equal(fused.x, by_method.x) and np.array_equal(fused.P, by_method.P)
        assert np.array_equal(fused.points, by_method.points)
        assert fused.nis == by_method.nis
    assert fused.covariance_repairs == by_method.covariance_repairs
    y = np.full((fused.n_points, 3), np.nan)
    with pytest.raises(ValueError, match="finite"):
        fused.account_update(*compiled.update(
            kind, parameter, x, p, points, y, z, r_buf, bounds, at_bound, vectors, matrices,
            pxy_t, gain_t, weights, jacobian, square, factor))
