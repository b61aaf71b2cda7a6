"""The tyre's stiffnesses as priors: learnt where they can be, carried into R where not.

The configured stiffnesses per load are a prior (a spec-sheet guess, or the generic ones);
across tyres they spread by a third. A factor on each, longitudinal and cornering, front and
rear, ``theta`` = ln(factor), (4,), with covariance ``P_theta`` (4, 4), lives here beside the
mu filter. The mu filter's model runs on the factors, and their uncertainty enters its
measurement covariance as a Schmidt "consider" term,

    R += J P_theta J^T,    J = dz / d theta at the mu filter's estimate,

so that a stiffness not known reads as an uncertain force, not as friction. As states of the
mu filter itself they widened its cubature spread (sqrt(n) sigma per axis) until, at cruise,
its low-mu points saturated and dragged mu from 0.8 to 0.45 in 20 s on the bench's
all-wheel-drive car, with nothing learnt: there the a_x row holds drag and rolling
resistance the model lacks.

The longitudinal factors learn from the innovation of the mu filter's updated estimate, one
row at a time (each row's own variance, before the consider term), while |a_x| is at least
:data:`LEARN_MIN_ACCEL_MPS2`, so that cruise's unmodelled drag does not read as a soft tyre;
near the limit the force no longer hangs on the stiffness, J falls, and the factors keep
what the braking and driving in the linear range taught them. The cornering factors are
considered only, never learnt: v_y, a state of the mu filter, takes up a cornering
stiffness error in its slip angles, and the factors learnt from its estimate converged to
the configured stiffness within 3 % while the tyre's was 43 % above it.

The buffer ``k`` holds, in the slots ``K_*``: theta, P_theta, the factors exp(theta) the
model reads, J, the rows' variances, and scratch for two state points and their predictions,
a row of J and a gain.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import (
    C_NORMALISED,
    C_RATE_HZ,
    C_STIFFNESS_BOUND,
    C_STIFFNESS_RATE,
    C_STIFFNESS_VAR,
    C_VY_INDEX,
)
from mu_can.vehicle.kernels import S_LONGITUDINAL, S_SIZE, measure_points_scaled

K_THETA = 0  # S_SIZE slots: ln of the factors, in the order of the S_* slots
K_COV = K_THETA + S_SIZE  # S_SIZE**2 slots: P_theta, row-major
K_SCALES = K_COV + S_SIZE * S_SIZE  # S_SIZE slots: exp(theta), what the model reads
K_JACOBIAN = K_SCALES + S_SIZE  # 3 * S_SIZE slots: J = dz / d theta, row-major
K_ROW_VAR = K_JACOBIAN + 3 * S_SIZE  # 3 slots: each row's variance before the consider term
K_WORK = K_ROW_VAR + 3  # 2 n + 6 + 2 S_SIZE slots: two state points, their predictions,
# and a row of J and the gain of the factors' update

LOG_STEP = 0.01
"""Step of theta in the central differences of J [1]."""

LEARN_MIN_ACCEL_MPS2 = 0.5
"""|a_x| from which the longitudinal factors learn [m/s^2]: at 0.05 g the tyre force is some
five times the drag and rolling resistance of a car at 100 km/h, and a 6 % climb's steady
drive (0.06 g) teaches them; unlearnt, its drive slip on a tyre softer than the configured
one read as a tyre near its limit, mu 0.9 falling to 0.5 within six seconds."""


def stiffness_buffer_size(n_states: int) -> int:
    """Length of the buffer ``k`` for a mu filter of ``n_states`` states."""
    return K_WORK + 2 * n_states + 6 + 2 * S_SIZE


def initial_stiffness(c: NDArray[np.float64], k: NDArray[np.float64]) -> None:
    """The prior: factors of 1 (the configured stiffnesses), P_theta = var I (``c``)."""
    k[:] = 0.0
    for j in range(S_SIZE):
        k[K_COV + j * S_SIZE + j] = c[C_STIFFNESS_VAR]
        k[K_SCALES + j] = 1.0


@numba.njit(cache=True, nogil=True)
def _jacobian(
    c: NDArray[np.float64],
    k: NDArray[np.float64],
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
) -> None:
    """J = dz / d theta at ``x`` into ``k``'s slots K_JACOBIAN (central differences); the
    prediction at ``x`` itself into the first row of the work predictions."""
    n = x.shape[0]
    points = k[K_WORK : K_WORK + 2 * n].reshape((2, n))
    z = k[K_WORK + 2 * n : K_WORK + 2 * n + 6].reshape((2, 3))
    scales = k[K_SCALES : K_SCALES + S_SIZE]
    normalised = c[C_NORMALISED] != 0.0
    vy_index = int(c[C_VY_INDEX])
    for j in range(2):
        for i in range(n):
            points[j, i] = x[i]
    for j in range(S_SIZE):
        scale = scales[j]
        scales[j] = scale * math.exp(LOG_STEP)
        measure_points_scaled(points[:1], p, u, normalised, vy_index, z[:1], scales)
        scales[j] = scale * math.exp(-LOG_STEP)
        measure_points_scaled(points[1:], p, u, normalised, vy_index, z[1:], scales)
        scales[j] = scale
        for i in range(3):
            k[K_JACOBIAN + i * S_SIZE + j] = (z[0, i] - z[1, i]) / (2.0 * LOG_STEP)
    measure_points_scaled(points[:1], p, u, normalised, vy_index, z[:1], scales)


@numba.njit(cache=True, nogil=True)
def add_stiffness_uncertainty(
    c: NDArray[np.float64],
    k: NDArray[np.float64],
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    r_cov: NDArray[np.float64],
) -> None:
    """R += J P_theta J^T at the mu filter's estimate ``x`` (module docstring); nothing
    without a stiffness prior. Keeps R's diagonal before the term for
    :func:`learn_stiffness`."""
    if c[C_STIFFNESS_VAR] == 0.0:
        return
    for i in range(3):
        k[K_ROW_VAR + i] = r_cov[i, i]
    _jacobian(c, k, x, p, u)
    for a in range(3):
        for b in range(3):
            total = 0.0
            for i in range(S_SIZE):
                ja = k[K_JACOBIAN + a * S_SIZE + i]
                for j in range(S_SIZE):
                    total += ja * k[K_COV + i * S_SIZE + j] * k[K_JACOBIAN + b * S_SIZE + j]
            r_cov[a, b] += total


@numba.njit(cache=True, nogil=True)
def learn_stiffness(
    c: NDArray[np.float64],
    k: NDArray[np.float64],
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    z: NDArray[np.float64],
) -> None:
    """One step of the longitudinal factors' filter on the measurement ``z`` (3,) at the mu
    filter's updated estimate ``x``: the random walk (up to the prior's variance), then each
    row as a scalar update (module docstring), theta held within +-``C_STIFFNESS_BOUND``;
    nothing without a prior."""
    prior = c[C_STIFFNESS_VAR]
    if prior == 0.0:
        return
    growth = c[C_STIFFNESS_RATE] / c[C_RATE_HZ]
    for j in range(S_LONGITUDINAL, S_LONGITUDINAL + 2):
        slot = K_COV + j * S_SIZE + j
        k[slot] = min(k[slot] + growth, prior)
    if abs(z[0]) < LEARN_MIN_ACCEL_MPS2:
        return
    _jacobian(c, k, x, p, u)
    n = x.shape[0]
    predicted = k[K_WORK + 2 * n : K_WORK + 2 * n + 3]
    h = k[K_WORK + 2 * n + 6 : K_WORK + 2 * n + 6 + S_SIZE]
    gain = k[K_WORK + 2 * n + 6 + S_SIZE : K_WORK + 2 * n + 6 + 2 * S_SIZE]
    bound = c[C_STIFFNESS_BOUND]
    for row in range(3):
        for j in range(S_SIZE):
            # the cornering factors' columns stay out: they are considered, not learnt
            learnt = S_LONGITUDINAL <= j < S_LONGITUDINAL + 2
            h[j] = k[K_JACOBIAN + row * S_SIZE + j] if learnt else 0.0
        # S = h P h' + r;  K = P h' / S;  theta += K nu;  P -= K h P
        s = k[K_ROW_VAR + row]
        for i in range(S_SIZE):
            ph = 0.0
            for j in range(S_SIZE):
                ph += k[K_COV + i * S_SIZE + j] * h[j]
            gain[i] = ph
            s += h[i] * ph
        if not s > 0.0:
            continue
        nu = z[row] - predicted[row]
        for i in range(S_SIZE):
            gain[i] /= s
            k[K_THETA + i] += gain[i] * nu
        for i in range(S_SIZE):
            for j in range(S_SIZE):
                k[K_COV + i * S_SIZE + j] -= gain[i] * gain[j] * s
        # the rows after see the factors this one moved, to first order
        for i in range(S_SIZE):
            delta = gain[i] * nu
            for r2 in range(row + 1, 3):
                predicted[r2] += k[K_JACOBIAN + r2 * S_SIZE + i] * delta
    for j in range(S_SIZE):
        k[K_THETA + j] = min(max(k[K_THETA + j], -bound), bound)
        k[K_SCALES + j] = math.exp(k[K_THETA + j])
