"""Plain-numpy oracle of the filter kernels and an exact linear Kalman filter.

Written straight from the textbook formulas with ``np.linalg`` and vectorised numpy, sharing
no code with the compiled kernels: K from a dense solve, P updated as ``P - K Pyy K^T`` (and
in Joseph form for the EKF), the raw sums of the cubature and unscented papers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _f64(a: NDArray[np.floating[Any]]) -> Array:
    """``a`` typed as float64 (np.linalg is annotated as returning any floating type)."""
    return np.asarray(a, dtype=np.float64)


def solve_lower(lower: Array, b: Array) -> Array:
    """X with L X = B."""
    return _f64(np.linalg.solve(lower, b))


def solve_lower_transposed(lower: Array, b: Array) -> Array:
    """X with L^T X = B."""
    return _f64(np.linalg.solve(lower.T, b))


def cho_solve(lower: Array, b: Array) -> Array:
    """X with (L L^T) X = B."""
    return _f64(np.linalg.solve(lower @ lower.T, b))


def cholesky(a: Array) -> Array:
    """Lower Cholesky factor of a."""
    return _f64(np.linalg.cholesky(a))


def cap_variances(p: Array, cap: Array) -> Array:
    """D P D with d_i = sqrt(cap_i / P_ii) where P_ii > cap_i, else 1."""
    diagonal = np.diag(p)
    d = np.where(diagonal > cap, np.sqrt(cap / diagonal), 1.0)
    return d[:, None] * p * d[None, :]


def time_update(
    x: Array, p: Array, q: Array, dx: Array, cap: Array, lower: Array, upper: Array
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Random walk with drift: (x + dx projected, cap(P + Q), which components were clipped)."""
    predicted = p + q
    x_new, clipped = project(x + dx, lower, upper)
    return x_new, cap_variances(0.5 * (predicted + predicted.T), cap), clipped


def cubature_rule(n: int) -> tuple[float, Array, Array]:
    """Scale sqrt(n) and the weights of the CKF's 2n + 1 points: the centre alone for the
    predicted measurement h(x), the 2n cubature points at 1/(2n) each for the covariances."""
    wm = np.concatenate([[1.0], np.zeros(2 * n)])
    wc = np.concatenate([[0.0], np.full(2 * n, 1.0 / (2 * n))])
    return math.sqrt(n), wm, wc


def unscented_rule(n: int, alpha: float, beta: float, kappa: float) -> tuple[float, Array, Array]:
    """Scale and mean / covariance weights of the 2n + 1 scaled sigma points."""
    lam = alpha**2 * (n + kappa) - n
    wm = np.full(2 * n + 1, 0.5 / (n + lam))
    wc = wm.copy()
    wm[0] = lam / (n + lam)
    wc[0] = lam / (n + lam) + 1.0 - alpha**2 + beta
    return math.sqrt(n + lam), wm, wc


def sigma_points(x: Array, p: Array, scale: float, centre: bool) -> Array:
    """Rows [x (if centre), x + scale S e_i, x - scale S e_i] with S = chol(P)."""
    s = cholesky(p)
    rows = [x[None, :]] if centre else []
    rows += [x + scale * s.T, x - scale * s.T]
    return np.concatenate(rows)


def difference_points(x: Array, relative_step: float) -> Array:
    """Rows [x, x + h_j e_j, x - h_j e_j] with h_j = relative_step max(1, |x_j|)."""
    h = relative_step * np.maximum(1.0, np.abs(x))
    return np.concatenate([x[None, :], x + np.diag(h), x - np.diag(h)])


def project(x: Array, lower: Array, upper: Array) -> tuple[Array, NDArray[np.bool_]]:
    """The clipped mean and which components were clipped."""
    clipped = np.clip(x, lower, upper)
    return clipped, clipped != x


def gaussian_correct(
    x: Array, p: Array, pxy: Array, pyy: Array, y_hat: Array, z: Array
) -> tuple[Array, Array, Array, float]:
    """Kalman correction from Pxy, Pyy: (x, P - K Pyy K^T, K, nis)."""
    gain = _f64(np.linalg.solve(pyy, pxy.T).T)
    innovation = z - y_hat
    nis = float(innovation @ np.linalg.solve(pyy, innovation))
    return x + gain @ innovation, p - gain @ pyy @ gain.T, gain, nis


def sigma_point_update(
    x: Array, p: Array, points: Array, y: Array, z: Array, r: Array, wm: Array, wc: Array
) -> tuple[Array, Array, Array, float]:
    """Unprojected sigma-point update: (x, P, K, nis)."""
    y_hat = wm @ y
    dy = y - y_hat
    dx = points - x
    pyy = (wc[:, None] * dy).T @ dy + r
    pxy = (wc[:, None] * dx).T @ dy
    return gaussian_correct(x, p, pxy, pyy, y_hat, z)


def extended_update(
    x: Array, p: Array, points: Array, y: Array, z: Array, r: Array
) -> tuple[Array, Array, Array, float]:
    """Unprojected EKF update with a central-difference Jacobian and the Joseph form."""
    n = x.size
    spacing = np.diag(points[1 : n + 1]) - np.diag(points[n + 1 :])
    h = ((y[1 : n + 1] - y[n + 1 :]) / spacing[:, None]).T
    pyy = h @ p @ h.T + r
    x_new, _, gain, nis = gaussian_correct(x, p, p @ h.T, pyy, y[0], z)
    a = np.eye(n) - gain @ h
    return x_new, a @ p @ a.T + gain @ r @ gain.T, gain, nis


class LinearKalmanFilter:
    """Exact Kalman filter of x_k+1 = x_k + dx + w, z = H x + c + v."""

    def __init__(self, x0: Array, p0: Array, q: Array, r: Array, h: Array, c: Array) -> None:
        self.x = np.array(x0, dtype=float)
        self.P = np.array(p0, dtype=float)
        self.Q, self.R, self.H, self.c = q, r, h, c
        self.nis = math.nan

    def predict(self, dx: Array) -> None:
        self.x = self.x + dx
        self.P = self.P + self.Q

    def update(self, z: Array) -> None:
        s = self.H @ self.P @ self.H.T + self.R
        gain = np.linalg.solve(s, self.H @ self.P).T
        innovation = z - (self.H @ self.x + self.c)
        self.nis = float(innovation @ np.linalg.solve(s, innovation))
        self.x = self.x + gain @ innovation
        a = np.eye(self.x.size) - gain @ self.H
        self.P = a @ self.P @ a.T + gain @ self.R @ gain.T


def random_covariance(rng: np.random.Generator, n: int, scale: float = 1.0) -> Array:
    """A random SPD (n, n) matrix with eigenvalues in [0.1, 1] times ``scale``."""
    basis, _ = np.linalg.qr(rng.normal(size=(n, n)))
    eigenvalues = scale * rng.uniform(0.1, 1.0, size=n)
    matrix = (basis * eigenvalues) @ basis.T
    return _f64(0.5 * (matrix + matrix.T))
