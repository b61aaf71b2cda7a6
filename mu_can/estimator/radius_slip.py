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
from mu_can.estimator.excitation import SLIP_SIGMA
from mu_can.estimator.settings import C_RADIUS_VAR
from mu_can.estimator.wheel_calibration import (
    CONVERGED_SHARE,
    K_VARIANCE,
    expected_slip,
    pull_reading,
    rolling_speed_at_step,
    slip_variance,
)
from mu_can.vehicle.kernels import U_VX, U_WHEEL_SPEED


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
    :data:`~mu_can.estimator.excitation.SLIP_SIGMA` sigma of its calibration's slip (no
    farther); returns the readings as they were, for
    :func:`~mu_can.estimator.wheel_calibration.restore_readings`.

    The expected slip is the one the accelerometer's ``ax_mps2`` asks of the wheel at the
    estimate ``x`` (std ``mu_std``, :func:`~mu_can.estimator.wheel_calibration.expected_slip`):
    on a climb the driven wheels' drive slip is real force, not a radius.
    """
    readings = (u[U_WHEEL_SPEED], u[U_WHEEL_SPEED + 1], u[U_WHEEL_SPEED + 2],
                u[U_WHEEL_SPEED + 3])
    converged = c[C_RADIUS_VAR] / CONVERGED_SHARE**2
    for w in range(4):
        if calibration[K_VARIANCE + w] <= converged:
            continue
        rolling = rolling_speed_at_step(c, p, u, x, w)
        expected = rolling * (1.0 + expected_slip(c, p, x, mu_std, w, ax_mps2, u[U_VX]))
        margin = SLIP_SIGMA * math.sqrt(slip_variance(c, calibration, w)) * abs(rolling)
        pull_reading(u, w, expected, margin)
    return readings
