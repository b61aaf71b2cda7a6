"""The part of a wheel's slip that its radius, as far as the calibration knows it, could make
is no evidence of a force.

A wheel whose factor is not yet learnt reads its radius error as slip. The calibration's
variance enters R as white noise
(:func:`~mu_can.estimator.wheel_calibration.add_calibration_uncertainty`), so the same
residue is counted afresh at every step and adds up to certainty, and the update gate
(:func:`~mu_can.estimator.excitation.gate_unexcited`) passes a wheel that its slip angle
informs with its reading as it is: a radius 1 % small then reads as a drive force nobody
applied, which only a saturated tyre explains, and the wheel's mu collapses.

While a wheel's factor is not yet learnt (its variance above the prior's over
``CONVERGED_SHARE`` squared), the model is therefore evaluated with its reading moved
toward the speed its expected slip gives it (the drive slip the measured a_x asks of it:
on a climb that slip is force, not radius) by two sigma of what its calibration leaves open
of its slip (:func:`~mu_can.estimator.wheel_calibration.slip_variance`), as the gate judges
it: only slip beyond what a radius could make reads as force. The target is the expected
slip, not free rolling, so that a climb's real drive slip stays modelled; a learnt factor's
reading is left as it is, so that a braking wheel keeps its slip's force.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import C_RADIUS_VAR, C_VY_INDEX
from mu_can.estimator.wheel_calibration import (
    CONVERGED_SHARE,
    K_VARIANCE,
    expected_slip,
    slip_variance,
)
from mu_can.vehicle.kernels import (
    U_ROAD_WHEEL_ANGLE,
    U_VX,
    U_VY,
    U_WHEEL_SPEED,
    U_YAW_RATE,
    free_rolling_speed,
)

RADIUS_SLIP_SIGMA = 2.0
"""How many sigma of a wheel's calibration its reading is moved toward its expected slip by."""


@numba.njit(cache=True, nogil=True)
def discount_radius_slip(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    x: NDArray[np.float64],
    mu_std: NDArray[np.float64],
    ax_mps2: float,
    calibration: NDArray[np.float64],
) -> tuple[float, float, float, float]:
    """Move each wheel's reading in ``u`` toward the speed its expected slip gives it by
    :data:`RADIUS_SLIP_SIGMA` sigma of its calibration's slip (no farther); returns the
    readings as they were, for :func:`restore_readings`.

    The expected slip is the one the accelerometer's ``ax_mps2`` asks of the wheel at the
    estimate ``x`` (std ``mu_std``, :func:`~mu_can.estimator.wheel_calibration.expected_slip`):
    on a climb the driven wheels' drive slip is real force, not a radius.
    """
    readings = (u[U_WHEEL_SPEED], u[U_WHEEL_SPEED + 1], u[U_WHEEL_SPEED + 2],
                u[U_WHEEL_SPEED + 3])
    vy_index = int(c[C_VY_INDEX])
    vy = x[vy_index] if vy_index >= 0 else u[U_VY]
    converged = c[C_RADIUS_VAR] / CONVERGED_SHARE**2
    for w in range(4):
        if calibration[K_VARIANCE + w] <= converged:
            continue
        rolling = free_rolling_speed(p, w, u[U_VX], vy, u[U_YAW_RATE], u[U_ROAD_WHEEL_ANGLE])
        expected = rolling * (1.0 + expected_slip(c, p, x, mu_std, w, ax_mps2, u[U_VX]))
        margin = RADIUS_SLIP_SIGMA * math.sqrt(slip_variance(c, calibration, w)) * abs(rolling)
        excess = readings[w] - expected
        u[U_WHEEL_SPEED + w] = expected + math.copysign(max(abs(excess) - margin, 0.0), excess)
    return readings


@numba.njit(cache=True, nogil=True)
def restore_readings(u: NDArray[np.float64], readings: tuple[float, float, float, float]) -> None:
    """Put the wheel readings :func:`discount_radius_slip` returned back into ``u``."""
    for w in range(4):
        u[U_WHEEL_SPEED + w] = readings[w]
