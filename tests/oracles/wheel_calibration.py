"""The wheel-radius and speed-scale calibration in plain Python: the compiled kernel's oracle.

Written from the model, not from the kernel: the wheel's implied v_x inverts the wheel-centre
speed (ERRATA), its expected slip is the model's drive or rolling-resistance force over the
linear slip stiffness, and each factor is a scalar Kalman filter. Same operations in the same
order, so the two agree bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can.estimator.settings import (
    C_CALIBRATION_MEASUREMENT_VAR,
    C_CALIBRATION_PROCESS_VAR,
    C_DRIVEN_AXLE,
    C_MU_MAX,
    C_NORMALISED,
    C_RADIUS_VAR,
    C_RATE_HZ,
    C_SPEED_SCALE_VAR,
)
from mu_can.vehicle.parameters import (
    GRAVITY_MPS2,
    P_CG_TO_FRONT,
    P_CG_TO_REAR,
    P_CX_PER_LOAD,
    P_DRAG_HALF,
    P_MASS,
    P_ROLLING_RESISTANCE,
    P_WHEEL_X,
    P_WHEEL_Y,
)


def _prior(c: NDArray[np.float64], factor: int) -> float:
    return float(c[C_RADIUS_VAR] if factor < 4 else c[C_SPEED_SCALE_VAR])


def mismatched(c: NDArray[np.float64], deviation: NDArray[np.float64],
               moving: NDArray[np.float64], factor: int) -> bool:
    """The factor, or its recent mean innovation, lies beyond two sigma of its prior."""
    limit = 4.0 * _prior(c, factor)
    return bool(deviation[factor] ** 2 > limit or moving[factor] ** 2 > limit)


def _stiffness(c: NDArray[np.float64], p: NDArray[np.float64], mu: NDArray[np.float64],
               mu_std: NDArray[np.float64], wheel: int) -> float:
    if c[C_NORMALISED] != 0.0:
        return float(p[P_CX_PER_LOAD] * min(mu[wheel] + mu_std[wheel], c[C_MU_MAX]))
    return float(p[P_CX_PER_LOAD])


def expected_slip(c: NDArray[np.float64], p: NDArray[np.float64], mu: NDArray[np.float64],
                  mu_std: NDArray[np.float64], wheel: int, ax_mps2: float, vx_mps: float
                  ) -> float:
    """Free wheel: -f_r / c_x; driven: the axle's share of m a_x + drag (+ the free axle's
    rolling resistance) over c_x times its static load."""
    m = p[P_MASS]
    stiffness = _stiffness(c, p, mu, mu_std, wheel)
    driven = int(c[C_DRIVEN_AXLE])
    front = wheel < 2
    force = m * ax_mps2 + p[P_DRAG_HALF] * vx_mps * abs(vx_mps)
    if driven == 2:
        return float(force / (stiffness * m * GRAVITY_MPS2))
    if (driven == 0) != front:
        return float(-p[P_ROLLING_RESISTANCE] / stiffness)
    front_share = p[P_CG_TO_REAR] / (p[P_CG_TO_FRONT] + p[P_CG_TO_REAR])
    axle_share = front_share if front else 1.0 - front_share
    force += p[P_ROLLING_RESISTANCE] * (m * GRAVITY_MPS2 * (1.0 - axle_share))
    return float(force / (stiffness * m * GRAVITY_MPS2 * axle_share))


def implied_speed(c: NDArray[np.float64], p: NDArray[np.float64], signals: NDArray[np.float64],
                  wheel: int, ax_mps2: float, yaw_rate: float, vy_mps: float, vx_mps: float,
                  mu: NDArray[np.float64], mu_std: NDArray[np.float64]) -> float:
    """v_x from one wheel: v_w = (v_x - y r) cos d + (v_y + x r) sin d inverted, slip off."""
    steer = signals[4] if wheel < 2 else 0.0
    lateral = (vy_mps + p[P_WHEEL_X + wheel] * yaw_rate) * math.sin(steer)
    along = (signals[wheel] - lateral) / math.cos(steer) + p[P_WHEEL_Y + wheel] * yaw_rate
    return float(along / (1.0 + expected_slip(c, p, mu, mu_std, wheel, ax_mps2, vx_mps)))


def learn(c: NDArray[np.float64], p: NDArray[np.float64], deviation: NDArray[np.float64],
          variance: NDArray[np.float64], moving: NDArray[np.float64],
          signals: NDArray[np.float64], ax_mps2: float, yaw_rate: float, vy_mps: float,
          vx_mps: float, mu: NDArray[np.float64],
          mu_std: NDArray[np.float64], climbing: bool = False) -> None:
    """One free-rolling step: ``deviation`` (factor - 1), ``variance`` and ``moving`` (the
    innovation's running mean over 0.2 s) (5,) in place. ``climbing``: each free wheel
    against its axle's mean, the driven wheels and the speed signal not at all, no factor's
    variance below a quarter of the prior's (the axle's common part, unseen) unless it was
    already."""
    speeds = [implied_speed(c, p, signals, w, ax_mps2, yaw_rate, vy_mps, vx_mps, mu, mu_std)
              for w in range(4)]
    if climbing:
        axles = [0.5 * (speeds[0] + speeds[1]), 0.5 * (speeds[2] + speeds[3])]
        if not (axles[0] > 0.0 and axles[1] > 0.0):
            return
        # the free axle only: one torque drives both driven wheels, whose slips may differ
        driven = int(c[C_DRIVEN_AXLE])
        ratios = [math.nan if driven == 2 or (driven == 0) == (w < 2) else s / axles[w // 2]
                  for w, s in enumerate(speeds)]
        unseen = 0.25 * c[C_RADIUS_VAR]
    else:
        good = [w for w in range(4) if not mismatched(c, deviation, moving, w)] or [0, 1, 2, 3]
        reference = 0.0
        for w in good:
            reference += speeds[w]
        reference /= len(good)
        if not reference > 0.0:
            return
        ratios = [s / reference for s in speeds] + [signals[8] / reference]
        unseen = 0.0
    for i, ratio in enumerate(ratios):
        prior = _prior(c, i)
        if prior == 0.0 or not math.isfinite(ratio):
            continue
        before = variance[i]
        var = before + c[C_CALIBRATION_PROCESS_VAR] * prior
        gain = var / (var + c[C_CALIBRATION_MEASUREMENT_VAR] * prior)
        innovation = min(max(ratio - 1.0, -0.2), 0.2)
        moving[i] += (innovation - moving[i]) * min(1.0, 1.0 / (0.2 * c[C_RATE_HZ]))
        deviation[i] = (1.0 + deviation[i]) * (1.0 + gain * innovation) - 1.0
        variance[i] = max(var * (1.0 - gain), min(before, unseen))
