"""Cubature Kalman filter for a random-walk state observed through a nonlinear model."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mu_can.filters._sigma_points import SigmaPointFilter


class CubatureKalmanFilter(SigmaPointFilter):
    """Cubature Kalman filter of ``x_k+1 = x_k + dx + w``, ``z = h(x) + v``; caller evaluates h.

    The third-degree spherical-radial cubature rule of Arasaratnam & Haykin (2009): 2n points
    ``x +/- sqrt(n) S e_i`` with weights 1/(2n), S the lower Cholesky factor of P. Because
    the process model is a random walk with a known drift ``dx``, the time update is exact
    (``x += dx``, ``P += Q``) and needs no cubature; the points are then drawn from the
    predicted (x, P), so that the gain accounts for Q. (filterpy's CKF reuses the propagated
    points in its update, so its gain ignores Q.)

    One step::

        f.predict(dx)                        # writes f.points
        for i in range(f.n_points):          # the caller's compiled model, its own buffer
            Y[i] = h(f.points[i])
        f.update(z, Y)

    The three filters of :mod:`mu_can.filters` share this interface and this one h.

    Parameters
    ----------
    x0 : (n,) array_like
        Initial mean, finite and within ``[lower, upper]``.
    P0 : (n, n) array_like
        Initial covariance, symmetric positive definite.
    Q : (n, n) array_like
        Process noise covariance per step, symmetric positive semidefinite.
    R : (m, m) array_like
        Measurement noise covariance, symmetric positive definite; m is taken from it.
    lower, upper : (n,) array_like, optional
        Box bounds on the mean, -inf and +inf by default.
    variance_cap : (n,) array_like, optional
        Largest predicted variance of each state, +inf by default.

    Attributes
    ----------
    x : (n,) ndarray
        Mean (read-only view; assign to reset).
    P : (n, n) ndarray
        Covariance (read-only view; assign to reset).
    Q : (n, n) ndarray
        Process noise covariance, may be written in place between steps.
    R : (m, m) ndarray
        Measurement noise covariance, may be written in place between steps.
    points : (n_points, n) ndarray
        Where the caller evaluates h; rewritten by ``predict`` and ``update``.
    n_points, n_states, n_measurements : int
        2n, n and m.
    innovation : (m,) ndarray
        ``z - y_hat`` of the last update.
    predicted_measurement : (m,) ndarray
        ``y_hat`` of the last update.
    innovation_covariance : (m, m) ndarray
        Pyy of the last update.
    innovation_covariance_factor : (m, m) ndarray
        Its lower Cholesky factor, with which the update solved for the gain and the NIS.
    gain : (n, m) ndarray
        Kalman gain of the last update.
    nis : float
        Normalised innovation squared ``e^T Pyy^-1 e`` of the last update (NaN before the
        first), chi-square with m degrees of freedom for a consistent filter.
    at_bound : (n,) ndarray of bool
        Which components of x the last predict or update clipped onto a bound.
    covariance_repairs : int
        How many factorisations of P or Pyy needed the Cholesky guard's jitter.
    lower, upper, variance_cap : (n,) ndarray
        The bounds and caps, read-only.

    Raises
    ------
    ValueError
        If an argument has the wrong shape, is not finite (bounds and caps may be infinite),
        if P0 or R is not symmetric positive definite or Q not positive semidefinite, if
        ``lower > upper`` somewhere, x0 lies outside the bounds or a cap is not positive.

    Notes
    -----
    Covariance: after every update P is symmetrised, and every factorisation of a
    covariance (predicted P, Pyy, updated P) goes through a guard: if round-off made it lose
    positive definiteness, its diagonal is multiplied by 1 + eps, eps = 1e-12, 1e-11, ...,
    1e-3, until the Cholesky factorisation succeeds, and ``covariance_repairs`` counts it.
    A covariance that this cannot repair (a fault, not round-off: e.g. an indefinite Q
    written in place) raises ``numpy.linalg.LinAlgError``.

    Variance cap: after ``P += Q`` each variance ``P_ii > cap_i`` is brought down to
    ``cap_i`` by scaling row and column i of P by ``sqrt(cap_i / P_ii)``, which keeps P
    symmetric positive definite and its correlations, so that the variance of an
    unobservable state never grows beyond its prior.

    Bounds: after each update the mean is projected (clipped) onto the box
    ``[lower, upper]`` and ``at_bound`` records which components were clipped; P is kept.
    This is estimate projection (D. Simon, "Kalman filtering with state constraints: a
    survey of linear and nonlinear algorithms", IET Control Theory & Applications, 2010)
    with an identity weight. The predicted mean ``x + dx`` is projected in the same way, so
    that the points are always drawn around a mean inside the box (the points themselves
    may leave it by a few standard deviations: h must accept them).

    ``predict`` and ``update`` allocate no arrays: they check shapes and call one compiled
    kernel each, which writes into buffers allocated here.

    References
    ----------
    I. Arasaratnam, S. Haykin, "Cubature Kalman filters", IEEE Transactions on Automatic
    Control 54(6), 2009. Equation numbers in the code are those of the CKF summary of
    Ji & Wu (eqs. 20-33).
    """

    def __init__(
        self,
        x0: ArrayLike,
        P0: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        *,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        variance_cap: ArrayLike | None = None,
    ) -> None:
        super().__init__(x0, P0, Q, R, lower, upper, variance_cap)

    def _point_count(self, n: int) -> int:
        return 2 * n

    def _rule(self, n: int) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        # eq. 21: xi_i = sqrt(n) [1]_i, w_i = 1 / (2n), for i = 1..2n
        weights = np.full(2 * n, 1.0 / (2 * n))
        return math.sqrt(n), weights, weights
