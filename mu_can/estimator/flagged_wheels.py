"""Wheels whose slip is unknown learn nothing: those WHEEL_RADIUS_MISMATCH flags, and those
whose factor is not yet learnt while they read farther off free rolling than a radius may be.

A wheel far off its radius reads as a slip no force made until its factor gets there; the
model at that wheel's reading would teach its mu a falsehood, directly and through the
correlations the filter holds, within the first tenths of a second of a drive, seconds
before the calibration has seen enough free rolling to raise the flag. While its slip is
unknown the wheel's mu is cut loose from the
other states and held in the points, as :func:`~mu_can.estimator.excitation.gate_unexcited`
holds an unexcited wheel's: the update then moves neither its mean nor its std.

Holding a wheel's mu does not hold its force. The model puts at the held wheel's reading the
force of its mean mu, and every body row (a_x, a_y, the yaw acceleration) sums it with the
other wheels' forces; what it gets wrong the update lays on the wheels it may move, step
after step. A reading farther from free rolling than :data:`RADIUS_GAP_MAX` is a wheel
locking or spinning, whose force (a sliding one, below the peak) the model cannot put
right at any mu it holds: while such a wheel's gap is not yet judged, no wheel learns from
the rows (:func:`held_wheels`): on a split road after a climb, where the calibration is
still young when the slippery side's wheels brake into locking, holding only those wheels
at their mu leaves the force of a locked tyre at that mu in the rows, and the update drives
the grippy side's free wheels down by what is missing. A smaller gap is as likely a radius, at
which the model's force is near the truth's, and the other wheels keep learning beside it;
so do they beside a wheel flagged mismatched, whose reading its learnt factor corrects.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import C_RADIUS_VAR
from mu_can.estimator.wheel_calibration import (
    CONVERGED_SHARE,
    K_VARIANCE,
    MISMATCH_SIGMA,
    mismatched_wheels,
    rolling_speed_at_step,
)
from mu_can.vehicle.kernels import (
    U_WHEEL_SPEED,
)

RADIUS_GAP_MAX = 0.2
"""The largest gap between a wheel's reading and its free rolling that a radius may make
[1, of free rolling]: a wheel 20 % off rolls on another tyre (the calibration's own bound on
a single ratio); a reading farther off is the wheel locking or spinning."""


@numba.njit(cache=True, nogil=True)
def unknown_slip_wheels(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    x: NDArray[np.float64],
    calibration: NDArray[np.float64],
) -> int:
    """Bit w set for each wheel w whose slip ratio the step cannot know.

    Those :func:`mismatched_wheels` flags, and each wheel whose factor is not yet learnt
    (its variance above the prior's over ``CONVERGED_SHARE`` squared) while its reading lies
    farther from free rolling than ``MISMATCH_SIGMA`` prior sigma of radius: until the
    calibration has judged it, such a gap is as likely a radius as a force.
    """
    mask = mismatched_wheels(c, calibration)
    prior = c[C_RADIUS_VAR]
    if prior == 0.0:
        return mask
    limit = MISMATCH_SIGMA * math.sqrt(prior)
    for w in range(4):
        if calibration[K_VARIANCE + w] <= prior / CONVERGED_SHARE**2:
            continue
        rolling = rolling_speed_at_step(c, p, u, x, w)
        if rolling > 0.0 and abs(u[U_WHEEL_SPEED + w] / rolling - 1.0) > limit:
            mask |= 1 << w
    return mask


@numba.njit(cache=True, nogil=True)
def isolate_flagged_wheels(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    x: NDArray[np.float64],
    calibration: NDArray[np.float64],
    covariance: NDArray[np.float64],
) -> int:
    """Zero the covariance between each flagged wheel's mu and every other state; returns
    the wheels' mask (bit w for wheel w, :func:`unknown_slip_wheels`).

    Dropping a correlation only forgets: each mu keeps its variance, and the covariance
    stays positive definite (its blocks are). The caller redraws the points if the mask is
    not zero.
    """
    mask = unknown_slip_wheels(c, p, u, x, calibration)
    if mask == 0:
        return 0
    n = covariance.shape[0]
    for w in range(4):
        if mask & (1 << w):
            for i in range(n):
                if i != w:
                    covariance[w, i] = 0.0
                    covariance[i, w] = 0.0
    return mask


@numba.njit(cache=True, nogil=True)
def held_wheels(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    x: NDArray[np.float64],
    calibration: NDArray[np.float64],
    flagged: int,
) -> int:
    """The wheels to hold in the update's points: all four while some wheel of ``flagged``
    (:func:`unknown_slip_wheels`) not flagged mismatched reads farther from free rolling than
    :data:`RADIUS_GAP_MAX` (module docstring), else the flagged ones."""
    gap = flagged & ~mismatched_wheels(c, calibration)
    if gap == 0:
        return flagged
    for w in range(4):
        if gap & (1 << w):
            rolling = rolling_speed_at_step(c, p, u, x, w)
            if rolling > 0.0 and abs(u[U_WHEEL_SPEED + w] / rolling - 1.0) > RADIUS_GAP_MAX:
                return 0xF
    return flagged


@numba.njit(cache=True, nogil=True)
def hold_flagged_wheels(
    mask: int, x: NDArray[np.float64], gated: NDArray[np.float64]
) -> None:
    """Hold each wheel of ``mask`` at its mean mu ``x[w]`` in every row of ``gated``."""
    for w in range(4):
        if mask & (1 << w):
            for k in range(gated.shape[0]):
                gated[k, w] = x[w]
