"""Unscented Kalman filter with scaled sigma points, same interface as the cubature filter."""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mu_can import limits
from mu_can.filters._sigma_points import SigmaPointFilter


class UnscentedKalmanFilter(SigmaPointFilter):
    """Unscented Kalman filter of ``x_k+1 = x_k + dx + w``, ``z = h(x) + v``; caller evaluates h.

    The 2n + 1 scaled sigma points of Wan & van der Merwe (2000): ``points[0] = x`` and
    ``x +/- sqrt(n + lambda) S e_i`` with ``lambda = alpha^2 (n + kappa) - n``, S the lower
    Cholesky factor of the predicted P; mean weights ``W0m = lambda / (n + lambda)``,
    covariance weights ``W0c = W0m + 1 - alpha^2 + beta``, and ``1 / (2 (n + lambda))`` for
    the other points. The defaults ``alpha = 1``, ``beta = 0``, ``kappa = 0`` give the
    centre point zero weight and reproduce the textbook cubature rule,
    :class:`~mu_can.filters.CubatureKalmanFilter` with ``predict_at_mean=False``.

    Interface, attributes, covariance guard, variance cap and bound projection are those of
    :class:`~mu_can.filters.CubatureKalmanFilter`, with ``n_points = 2n + 1``.

    Parameters
    ----------
    x0, P0, Q, R, lower, upper, variance_cap
        As for :class:`~mu_can.filters.CubatureKalmanFilter`.
    alpha : float
        Spread of the points, within :data:`mu_can.limits.UKF_ALPHA` (1e-4 to 1).
    beta : float
        Prior-knowledge term of the centre covariance weight (2 is optimal for a Gaussian),
        within :data:`mu_can.limits.UKF_BETA` (0 to 10).
    kappa : float
        Secondary scaling, with ``n + kappa > 0``.

    Raises
    ------
    ValueError
        As for :class:`~mu_can.filters.CubatureKalmanFilter`, or if alpha or beta is
        outside its limits, kappa not finite or ``n + kappa <= 0``.

    Notes
    -----
    A negative centre weight (small alpha) can make Pyy indefinite; the Cholesky guard then
    repairs it and counts it in ``covariance_repairs``.

    References
    ----------
    E. A. Wan, R. van der Merwe, "The unscented Kalman filter for nonlinear estimation",
    IEEE AS-SPCC Symposium, 2000.
    """

    def __init__(
        self,
        x0: ArrayLike,
        P0: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        *,
        alpha: float = 1.0,
        beta: float = 0.0,
        kappa: float = 0.0,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        variance_cap: ArrayLike | None = None,
    ) -> None:
        limits.UKF_ALPHA.check("alpha", alpha)
        limits.UKF_BETA.check("beta", beta)
        if not isinstance(kappa, numbers.Real) or not math.isfinite(kappa):
            raise ValueError(f"kappa must be a finite real number, got {kappa!r}")
        self._alpha: float = float(alpha)
        self._beta: float = float(beta)
        self._kappa: float = float(kappa)
        super().__init__(x0, P0, Q, R, lower, upper, variance_cap)

    def _point_count(self, n: int) -> int:
        return 2 * n + 1

    def _rule(self, n: int) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        if n + self._kappa <= 0.0:
            raise ValueError(f"n + kappa must be positive, got n = {n}, kappa = {self._kappa}")
        # lambda = alpha^2 (n + kappa) - n, points at x +/- sqrt(n + lambda) S e_i
        spread = self._alpha**2 * (n + self._kappa) - n
        mean_weights = np.full(2 * n + 1, 1.0 / (2.0 * (n + spread)))
        covariance_weights = mean_weights.copy()
        # W0m = lambda / (n + lambda), W0c = W0m + 1 - alpha^2 + beta
        mean_weights[0] = spread / (n + spread)
        covariance_weights[0] = mean_weights[0] + 1.0 - self._alpha**2 + self._beta
        return math.sqrt(n + spread), mean_weights, covariance_weights
