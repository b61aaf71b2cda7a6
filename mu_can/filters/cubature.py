"""Cubature Kalman filter for a random-walk state observed through a nonlinear model."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mu_can.filters._sigma_points import SigmaPointFilter


class CubatureKalmanFilter(SigmaPointFilter):
    """Cubature Kalman filter of ``x_k+1 = x_k + dx + w``, ``z = h(x) + v``; caller evaluates h.

    The third-degree spherical-radial cubature rule of Arasaratnam & Haykin (2009): 2n points
    ``x +/- sqrt(n) S e_i`` with weights 1/(2n), S the lower Cholesky factor of P, give the
    cross covariance Pxy and the innovation covariance Pyy. By default the predicted
    measurement is h at the mean, ``y_hat = h(x)``, from a centre point ``points[0] = x``
    (weight 1 in y_hat, 0 in the covariances), not the cubature mean ``sum_i Y_i / (2n)``;
    Pyy is taken about that y_hat, so it holds the gap between the two besides the points'
    spread. ``predict_at_mean=False`` is the textbook rule: 2n points, y_hat their mean (the
    :class:`~mu_can.filters.UnscentedKalmanFilter` with ``alpha = 1, beta = 0, kappa = 0``
    on the same pairs).

    Why h at the mean: where h is concave over the points' spread (a tyre's force near its
    friction limit, as a function of mu), ``sum_i Y_i / (2n) < h(x)`` by about
    ``h'' P / 2``, a term independent of the spread's scale. A wide P that the data do not
    shrink (an unobservable direction, a model-error floor held in P) keeps it from step to
    step, and the textbook filter then settles where that mean, not h(x), matches z: above
    the truth. With y_hat = h(x) the filter settles where the model at its estimate
    explains the measurement, as the EKF does, and keeps the cubature rule's derivative-free
    secants over the spread for its gain, where the EKF's derivative at the mean vanishes
    (a tyre in its linear range).

    Because the process model is a random walk with a known drift ``dx``, the time update is
    exact (``x += dx``, ``P += Q``) and needs no cubature; the points are then drawn from the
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
    predict_at_mean : bool
        Predict the measurement as h at the mean (default), or as the cubature points' mean
        (False: the textbook rule).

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
        Where the caller evaluates h: row 0 the mean (``predict_at_mean`` only), then the
        pairs ``x + sqrt(n) S e_i`` (i = 0..n-1) and ``x - sqrt(n) S e_i``; rewritten by
        ``predict`` and ``update``.
    n_points, n_states, n_measurements : int
        2n + 1 (2n without ``predict_at_mean``), n and m.
    innovation : (m,) ndarray
        ``z - y_hat`` of the last update.
    predicted_measurement : (m,) ndarray
        ``y_hat`` of the last update: ``h(x)``, or the points' mean without
        ``predict_at_mean``.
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
    Ji & Wu (eqs. 20-33), but eq. 28, whose cubature mean this filter replaces by h(x). The
    divided-difference filters of M. Norgaard, N. K. Poulsen, O. Ravn, "New developments in
    state estimation for nonlinear systems", Automatica 36(11), 2000, take h(x) likewise.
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
        predict_at_mean: bool = True,
    ) -> None:
        self._predict_at_mean = bool(predict_at_mean)
        super().__init__(x0, P0, Q, R, lower, upper, variance_cap)

    def _point_count(self, n: int) -> int:
        return 2 * n + 1 if self._predict_at_mean else 2 * n

    def _rule(self, n: int) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        # eq. 21: xi_i = sqrt(n) [1]_i, w_i = 1 / (2n), for i = 1..2n
        weights = np.full(2 * n, 1.0 / (2 * n))
        if not self._predict_at_mean:
            return math.sqrt(n), weights, weights
        # behind the centre point x_0 = x, which alone gives y_hat = h(x) (class docstring)
        # and adds nothing to Pxy and Pyy but their centre y_hat
        mean_weights = np.zeros(2 * n + 1)
        mean_weights[0] = 1.0
        covariance_weights = np.concatenate(([0.0], weights))
        return math.sqrt(n), mean_weights, covariance_weights
