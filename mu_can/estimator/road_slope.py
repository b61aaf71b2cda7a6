"""The road's grade and bank as the accelerometers feel them, with their uncertainty.

The accelerometers read specific force, the tyres' forces over the mass, which is what the
measurement model predicts: there a slope needs no correction. What the estimator integrates
does: uphill by theta and banked by phi (left side high),

    v_x' = a_x + r v_y - g sin(theta)        v_y' = a_y - r v_x - g sin(phi) cos(theta)

so an unknown 6 % grade integrates into v_x at 0.59 m/s^2 wherever v_x is bridged on a_x (a
brake pulse uphill reads as 4 % of slip that no tyre has), and a 3 % bank into v_y at
0.29 m/s^2. Two scalar Kalman filters (random walks) follow what the kinematics leave over:

``grade``
    a_x's excess over v_x', the slope of the reference speed (the speed signal, else the
    free wheels), beyond the slowly learnt a_x offset (which holds the sensor's offset and
    the grade of the last ten seconds): the grade's change the offset has not caught up
    with. Observed where the reference wheels roll (not while braked or, all-wheel drive,
    driven hard).
``bank``
    a_y - v_x r in steady driving (small yaw acceleration), where v_y' averages to nothing:
    the bank's g sin(phi) and the a_y sensor's offset.

Their means are taken off the integrations and their variances added to the integrations'
process noise. A slope beyond :data:`SLOPE_LIMIT`, or a grade whose innovations say it
changes faster than the filter follows, is beyond the model: ROAD_SLOPE, under which the
step learns nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.status import Status
from mu_can.vehicle.parameters import GRAVITY_MPS2

# Slots of the slope state, a part of the conditioning's window array.
R_GRADE = 0  # a_x's excess over v_x' beyond the learnt a_x offset [m/s^2]
R_GRADE_VAR = 1  # its variance [(m/s^2)^2]
R_BANK = 2  # a_y - v_x r in steady driving: g sin(phi) cos(theta) and the a_y offset [m/s^2]
R_BANK_VAR = 3
R_GRADE_NIS = 4  # running mean of the grade filter's normalised innovation squared
R_FLAGGED = 5  # 1 while ROAD_SLOPE holds (hysteresis)
R_SIZE = 6

SLOPE_LIMIT = 0.10
"""The largest grade or bank (rise over run) the model carries: beyond public roads' 6 % and
3 %, where the loads' cos(theta) cos(phi) is still within 0.5 % of 1."""
_LIMIT_MPS2 = GRAVITY_MPS2 * math.sin(math.atan(SLOPE_LIMIT))
# A flag clears below this share of the limit, so a slope at it does not toggle the bit.
_CLEAR_SHARE = 0.8

# The grade's and the bank's prior std [m/s^2], and their std once nothing has observed
# them for long: those of public roads (6 %, 3 %), not the random walk's unbounded growth.
_GRADE_PRIOR_STD = 0.6
_BANK_PRIOR_STD = 0.3
# Random-walk rate of both [(m/s^2)^2 / s]: 6 % of grade (0.6 m/s^2) within a few
# seconds, as a crest or a dip brings it, and a road's crossfall turning over likewise.
_RATE_M2PS5 = 0.05
# The grade is observed only where the drive or brake force holds steady over the input
# window (a_x within this band [m/s^2]): as it changes, so does every wheel's slip, and the
# wheels' slope is no longer the car's.
STEADY_AX_BAND_MPS2 = 0.5
# Nor is a wheel speed's slope the car's where the wheel slips: at a steady slip kappa it is
# (1 + kappa) v_x'. The wheels are taken only where the car's speed changes by less than
# this [m/s^2]: 10 % of slip then errs by 0.1 m/s^2.
STEADY_SPEED_SLOPE_MPS2 = 1.0
# The grade filter's measurement beyond the windowed slope's own noise: slip changing with
# drive torque, r v_y, the accelerometer's noise [m/s^2].
_GRADE_MODEL_STD_MPS2 = 0.3
# The bank filter's measurement noise: sideslip acceleration of steady driving and the
# accelerometer's noise [m/s^2]. Steady is nearly straight (yaw rate within
# _STEADY_YAW_RATE) without yaw acceleration (within _STEADY_YAW_ACCEL): in a turn, even a
# steady one near the limit, the tyres' slide makes v_y' as large as a bank.
_BANK_MEASUREMENT_STD_MPS2 = 0.5
_STEADY_YAW_RATE_RADPS = 0.05
_STEADY_YAW_ACCEL_RADPS2 = 0.05
# The grade's innovations over about a second [s]: consistent ones average 1; beyond
# _NIS_LIMIT the grade changes faster than the random walk follows (a kerb, a ramp).
_NIS_WINDOW_S = 1.0
_NIS_LIMIT = 6.0
# The integrations' error from a slope error of variance P is carried as P tau per second:
# the slope filters' errors decorrelate over about this time [s].
_CORRELATION_S = 1.0

_ROAD_SLOPE = int(Status.ROAD_SLOPE)


@numba.njit(cache=True, nogil=True)
def start_slope(slope: NDArray[np.float64]) -> None:
    """Set the slope state (R_SIZE,) to its prior if it holds none yet (its grade variance
    0: a new estimator, or one whose slopes were forgotten)."""
    if slope[R_GRADE_VAR] == 0.0:
        slope[R_GRADE] = 0.0
        slope[R_GRADE_VAR] = _GRADE_PRIOR_STD**2
        slope[R_BANK] = 0.0
        slope[R_BANK_VAR] = _BANK_PRIOR_STD**2
        slope[R_GRADE_NIS] = 0.0
        slope[R_FLAGGED] = 0.0


@numba.njit(cache=True, nogil=True)
def predict_slope(slope: NDArray[np.float64], dt_s: float) -> None:
    """Time update of both random walks over ``dt_s`` [s]; a slope unobserved for long is
    as uncertain as its prior, no more."""
    slope[R_GRADE_VAR] = min(slope[R_GRADE_VAR] + _RATE_M2PS5 * dt_s, _GRADE_PRIOR_STD**2)
    slope[R_BANK_VAR] = min(slope[R_BANK_VAR] + _RATE_M2PS5 * dt_s, _BANK_PRIOR_STD**2)


@numba.njit(cache=True, nogil=True)
def integration_variance_rate(slope: NDArray[np.float64], grade: bool) -> float:
    """Variance growth [(m/s)^2 / s] the grade's (``grade``) or the bank's uncertainty adds to
    the integration of v_x or v_y."""
    return float((slope[R_GRADE_VAR] if grade else slope[R_BANK_VAR]) * _CORRELATION_S)


@numba.njit(cache=True, nogil=True)
def observe_grade(
    slope: NDArray[np.float64],
    excess_mps2: float,
    slope_variance: float,
    rate_hz: float,
    window_samples: int,
) -> None:
    """Measurement update of the grade filter with a_x's excess over the reference's slope.

    ``excess_mps2`` is a_x, less the learnt offset, less the windowed slope of the reference
    speed, whose variance for independent samples is ``slope_variance``; the windows of
    consecutive steps share all but one of their ``window_samples`` samples, so a step's
    slope is that many times less independent than its variance says.
    """
    if not math.isfinite(excess_mps2):
        return
    r = slope_variance * window_samples + _GRADE_MODEL_STD_MPS2**2
    innovation = excess_mps2 - slope[R_GRADE]
    s = slope[R_GRADE_VAR] + r
    slope[R_GRADE_NIS] += (innovation * innovation / s - slope[R_GRADE_NIS]) * min(
        1.0, 1.0 / (_NIS_WINDOW_S * rate_hz))
    gain = slope[R_GRADE_VAR] / s
    slope[R_GRADE] += gain * innovation
    slope[R_GRADE_VAR] *= 1.0 - gain


@numba.njit(cache=True, nogil=True)
def observe_bank(
    slope: NDArray[np.float64],
    sideslip_accel_mps2: float,
    yaw_rate_radps: float,
    yaw_acceleration_radps2: float,
) -> None:
    """Measurement update of the bank filter with a_y - v_x r, on steady steps only."""
    if not (abs(yaw_rate_radps) <= _STEADY_YAW_RATE_RADPS
            and abs(yaw_acceleration_radps2) <= _STEADY_YAW_ACCEL_RADPS2
            and math.isfinite(sideslip_accel_mps2)):
        return
    innovation = sideslip_accel_mps2 - slope[R_BANK]
    gain = slope[R_BANK_VAR] / (slope[R_BANK_VAR] + _BANK_MEASUREMENT_STD_MPS2**2)
    slope[R_BANK] += gain * innovation
    slope[R_BANK_VAR] *= 1.0 - gain


@numba.njit(cache=True, nogil=True)
def slope_flags(slope: NDArray[np.float64], ax_offset_mps2: float) -> int:
    """ROAD_SLOPE if the grade (the learnt a_x offset ``ax_offset_mps2`` and the filter's
    excess beyond it) or the bank lies beyond :data:`SLOPE_LIMIT` by two sigma, or the grade
    changes faster than its filter follows; else 0. Cleared only below :data:`_CLEAR_SHARE`
    of the limits. A slope merely unknown for a while (nothing observed it) is not flagged:
    its growing variance is carried instead."""
    grade = abs(ax_offset_mps2 + slope[R_GRADE]) - 2.0 * math.sqrt(slope[R_GRADE_VAR])
    bank = abs(slope[R_BANK]) - 2.0 * math.sqrt(slope[R_BANK_VAR])
    nis = slope[R_GRADE_NIS]
    if grade > _LIMIT_MPS2 or bank > _LIMIT_MPS2 or nis > _NIS_LIMIT:
        slope[R_FLAGGED] = 1.0
    elif (grade < _CLEAR_SHARE * _LIMIT_MPS2 and bank < _CLEAR_SHARE * _LIMIT_MPS2
          and nis < _CLEAR_SHARE * _NIS_LIMIT):
        slope[R_FLAGGED] = 0.0
    return _ROAD_SLOPE if slope[R_FLAGGED] != 0.0 else 0
