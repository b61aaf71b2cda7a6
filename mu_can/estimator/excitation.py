"""Which tyres the measurements can say anything about, and the per-wheel std of a step."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import (
    C_INFORMATION_MIN,
    C_MU_MAX,
    C_NORMALISED,
    C_RATE_HZ,
    C_VY_INDEX,
    C_WHEEL_SPEED_VAR,
)
from mu_can.estimator.status import Status
from mu_can.estimator.wheel_calibration import (
    pull_reading,
    restore_readings,
    rolling_speed_at_step,
    slip_variance,
)
from mu_can.vehicle.kernels import (
    U_WHEEL_SPEED,
    mu_sensitivity,
)

_NOT_EXCITED = (
    int(Status.NOT_EXCITED_FL),
    int(Status.NOT_EXCITED_FR),
    int(Status.NOT_EXCITED_RL),
    int(Status.NOT_EXCITED_RR),
)
_AT_BOUND = int(Status.AT_BOUND)
SLIP_SIGMA = 2.0
"""A slip ratio within this many sigma of what the wheel's calibration and the speeds leave
open is taken as no evidence of a force; the update's information is judged this many sigma
below the estimate."""
# The update gate's information floor, as a share of the excitation's: evidence that would
# take a hundred times as long to bring the std to ``excitation_std`` still informs (it adds
# up over a drive), none at all does not.
_GATE_SHARE = 0.01

REFERENCE_DECAY_PER_S = 0.1
"""How fast the mu at which excitation is judged may fall [1/s, per second of updates]: from
the prior's upper side to a wet road's in some five seconds, whatever the estimate does
meanwhile. Slower, a tyre truly near a low limit would count as not excited for longer than
it takes the estimate to learn that limit."""


@numba.njit(cache=True, nogil=True)
def not_excited_flags(
    jacobian: NDArray[np.float64], r_cov: NDArray[np.float64], information_min: float
) -> int:
    """NOT_EXCITED_* bits of the wheels whose Fisher information is below ``information_min``.

    The information of wheel i in one step is J_i = h_i^T R^-1 h_i with h_i = dz / d mu_i
    (``jacobian`` (3, 4)) and R diagonal. Under the exact Dugoff model h_i vanishes while the
    tyre is in its linear range: then mu_i is not observable (ERRATA).
    """
    flags = 0
    for w in range(4):
        information = 0.0
        for k in range(3):
            information += jacobian[k, w] ** 2 / r_cov[k, k]
        if information < information_min:
            flags |= _NOT_EXCITED[w]
    return flags


@numba.njit(cache=True, nogil=True)
def assess_update(
    x: NDArray[np.float64],
    covariance: NDArray[np.float64],
    at_bound: NDArray[np.bool_],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    c: NDArray[np.float64],
    r_cov: NDArray[np.float64],
    x_eval: NDArray[np.float64],
    jacobian: NDArray[np.float64],
    std_out: NDArray[np.float64],
    reference: NDArray[np.float64],
) -> int:
    """After an update: the NOT_EXCITED_* and AT_BOUND bits, and the std per wheel.

    The information is taken at ``reference`` (4,), a running maximum of each wheel's upper
    side, mu + std, capped at ``mu_max``, that falls by no more than
    :data:`REFERENCE_DECAY_PER_S`: a tyre counts as excited only if it would be near its
    limit on the grippier side of what the estimate has lately held plausible. Judged at the
    estimate's own upper side, a falling estimate would raise the tyre's utilisation, look
    excited and vouch for itself within steps; the reference follows it down no faster than
    the decay. Starting from zero, the first step sets the reference to the prior's upper
    side.
    """
    mu_max = c[C_MU_MAX]
    decay = REFERENCE_DECAY_PER_S / c[C_RATE_HZ]
    flags = 0
    for i in range(x.shape[0]):
        x_eval[i] = x[i]
    for w in range(4):
        std_out[w] = math.sqrt(covariance[w, w])
        upper = min(x[w] + std_out[w], mu_max)
        reference[w] = max(reference[w] - decay, upper)
        x_eval[w] = reference[w]
        if at_bound[w]:
            flags |= _AT_BOUND
    mu_sensitivity(x_eval, p, u, c[C_NORMALISED] != 0.0, int(c[C_VY_INDEX]), jacobian)
    return flags | not_excited_flags(jacobian, r_cov, c[C_INFORMATION_MIN])


@numba.njit(cache=True, nogil=True)
def gate_unexcited(
    x: NDArray[np.float64],
    covariance: NDArray[np.float64],
    bounds: NDArray[np.float64],
    points: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    c: NDArray[np.float64],
    r_cov: NDArray[np.float64],
    calibration: NDArray[np.float64],
    speed_variance: float,
    x_eval: NDArray[np.float64],
    jacobian: NDArray[np.float64],
    gated: NDArray[np.float64],
) -> int:
    """Before an update: copy ``points`` into ``gated`` (same shape), each wheel that the
    step cannot inform holding its mean mu at every point; returns those wheels' bits
    (NOT_EXCITED_*).

    A wheel's information is judged two sigma below its predicted mean (``x``,
    ``covariance``; no lower than its bound, ``bounds`` (2, n)), where the points of a
    sigma-point filter reach and a tyre saturates soonest, with each slip ratio taken as
    close to free rolling as its uncertainty allows: two sigma of what the wheel's radius
    factor (``calibration``, :mod:`~mu_can.estimator.wheel_calibration`), its reading's
    noise and v_x (``speed_variance`` [m^2/s^2]) leave of it. Otherwise a slip
    residue of that size (a radius not yet learnt, a reference a tenth of a percent off)
    reads as a force the accelerometers do not see, which only a mu low enough to saturate
    the tyre explains; step by step the estimate walks there, where the same residue keeps
    it. The model evaluated at ``gated`` does not depend on a gated wheel's mu: the update
    moves it only through its correlation with what the step observes. A tyre that the
    slips' worst case still leaves informed, by a hundredth of the information that counts
    as excitation (:data:`_GATE_SHARE`), keeps its evidence: a wheel locking on ice, a slip
    angle at the limit.
    """
    vy_index = int(c[C_VY_INDEX])
    for i in range(x.shape[0]):
        x_eval[i] = x[i]
    for w in range(4):
        x_eval[w] = max(x[w] - SLIP_SIGMA * math.sqrt(covariance[w, w]), bounds[0, w])
    readings = (u[U_WHEEL_SPEED], u[U_WHEEL_SPEED + 1], u[U_WHEEL_SPEED + 2],
                u[U_WHEEL_SPEED + 3])
    for w in range(4):
        rolling = rolling_speed_at_step(c, p, u, x, w)
        variance = (slip_variance(c, calibration, w)
                    + (c[C_WHEEL_SPEED_VAR] + speed_variance) / (rolling * rolling))
        pull_reading(u, w, rolling, SLIP_SIGMA * math.sqrt(variance) * rolling)
    mu_sensitivity(x_eval, p, u, c[C_NORMALISED] != 0.0, vy_index, jacobian)
    restore_readings(u, readings)
    flags = not_excited_flags(jacobian, r_cov, _GATE_SHARE * c[C_INFORMATION_MIN])
    for k in range(points.shape[0]):
        for i in range(points.shape[1]):
            gated[k, i] = points[k, i]
        for w in range(4):
            if flags & _NOT_EXCITED[w]:
                gated[k, w] = x[w]
    return flags
