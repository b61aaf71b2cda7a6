"""Vehicle speed over ground v_x from the wheel speeds, bridged by a_x through slip.

A scalar Kalman filter: the time update integrates the accelerometer (v_x' = a_x + r v_y,
a_x with its offset taken off, which the conditioning learns where the wheels roll freely),
the measurement is the reference speed of the wheels least likely to slip — the non-driven
axle when driving, corrected for the slip of its rolling resistance
(``rolling_resistance_coefficient``; the slip stiffness is the tyre-model form's own, which
under the normalised form scales with the wheel's mu), the fastest wheel when braking (every
wheel is braked), the slowest when an all-wheel-drive car drives — or a configured
speed-over-ground signal. A reference that disagrees with the prediction by more than the
gate is a slip event: it is not used, and v_x rides on a_x until the wheels agree again.
While every wheel may slip — braking, or an all-wheel-drive car accelerating — even the best
wheel's slip biases the reference by as much as the slip the tyre model needs to see, so v_x
rides on a_x throughout, taking only references that prove it too low (braking) or too high
(driving); its variance grows meanwhile and the estimator weighs the slip-fed measurements
by it. The braking reference is corrected for the slip its own share of the braking gives it
(``braking_reference_share``). After more than ``max_gap_s`` without an update (inputs
stale, time jumped) the observer starts again from the reference: the car may have stopped
or sped up meanwhile, and a gate on the old speed would reject the true one for minutes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import (
    C_BRAKING_REFERENCE_SHARE,
    C_DRIVEN_AXLE,
    C_MAX_GAP_S,
    C_MU_MAX,
    C_NORMALISED,
    C_SPEED_GATE,
    C_SPEED_PROCESS_RATE,
    C_SPEED_SIGNAL_VAR,
    C_WHEEL_SPEED_VAR,
)
from mu_can.vehicle.parameters import (
    GRAVITY_MPS2,
    P_CX_PER_LOAD,
    P_ROLLING_RESISTANCE,
    P_WHEEL_X,
    P_WHEEL_Y,
)

# Slots of the observer's state array.
V_SPEED = 0  # v_x estimate [m/s]
V_VARIANCE = 1  # its variance [m^2/s^2]
V_LAST_T = 2  # time of the last update [s]; -inf before the first
V_SIZE = 3

# Braking harder than this [m/s^2] means every wheel may be slipping backwards (and
# accelerating harder than its opposite, every wheel of an all-wheel drive forwards).
BRAKING_MPS2 = -0.5
# While every wheel may slip, a reference must beat the prediction by this many sigma.
_NOISE_MARGIN = 2.0
# The braking reference's slip correction is a linear-range estimate: never beyond this.
_KAPPA_MIN = -0.2


def initial_speed_state() -> NDArray[np.float64]:
    """The observer's state before its first update: no time yet, so that the first
    reference starts it."""
    state = np.zeros(V_SIZE)
    state[V_LAST_T] = -math.inf
    return state


@numba.njit(cache=True, nogil=True)
def wheel_reference_speed(
    p: NDArray[np.float64],
    wheel: int,
    wheel_speed_mps: float,
    yaw_rate_radps: float,
    vy_mps: float,
    delta_rad: float,
) -> float:
    """The CG's v_x [m/s] that a freely rolling wheel at ``wheel_speed_mps`` implies.

    Inverts the wheel-centre speed v_w = (v_x - y r) cos(d) + (v_y + x r) sin(d) (ERRATA).
    """
    steer = delta_rad if wheel < 2 else 0.0
    lateral = (vy_mps + p[P_WHEEL_X + wheel] * yaw_rate_radps) * math.sin(steer)
    along = (wheel_speed_mps - lateral) / math.cos(steer)
    return float(along + p[P_WHEEL_Y + wheel] * yaw_rate_radps)


@numba.njit(cache=True, nogil=True)
def slip_stiffness_per_load(
    c: NDArray[np.float64], p: NDArray[np.float64], mu: NDArray[np.float64],
    mu_std: NDArray[np.float64], wheel: int
) -> float:
    """The wheel's longitudinal slip stiffness per load in the linear range [1 per unit
    slip]: the configured one under the exact form; under the normalised form, whose whole
    force curve scales with mu (eq. 4), that times the wheel's mu one sigma above its
    estimate (capped at ``mu_max``). The grippier side keeps the loop from v_x back to mu
    weak: the filter takes v_x as given, and an estimate that drifted low would otherwise
    raise v_x, lower the driven wheels' slip and drift lower still where nothing excites
    the tyres (cruise)."""
    if c[C_NORMALISED] != 0.0:
        return float(p[P_CX_PER_LOAD] * min(mu[wheel] + mu_std[wheel], c[C_MU_MAX]))
    return float(p[P_CX_PER_LOAD])


@numba.njit(cache=True, nogil=True)
def update_vehicle_speed(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    state: NDArray[np.float64],
    t_s: float,
    signals: NDArray[np.float64],
    ax_mps2: float,
    yaw_rate: float,
    vy_mps: float,
    speed_signal_mps: float,
    mu: NDArray[np.float64],
    mu_std: NDArray[np.float64],
) -> bool:
    """Advance the v_x observer to ``t_s`` [s]; returns True when the wheels were not used.

    ``signals`` holds the wheel speeds [m/s] in slots 0-3 and the road-wheel angle in slot 4
    (:class:`mu_can.estimator.signals.Signal`); ``ax_mps2`` and ``yaw_rate`` [rad/s] are
    slots 6 and 5 with the sensors' offsets taken off. ``mu`` (slots 0-3: the filter's
    estimate) and ``mu_std`` (4,: its one sigma) set the reference wheels' slip stiffness
    under the normalised form (:func:`slip_stiffness_per_load`).
    """
    delta = signals[4]
    if math.isfinite(speed_signal_mps):
        reference = speed_signal_mps
        reference_var = c[C_SPEED_SIGNAL_VAR]
        slip_direction = 0.0
    else:
        driven = int(c[C_DRIVEN_AXLE])
        braking = ax_mps2 < BRAKING_MPS2
        # the way a slipping reference wheel errs: slower when braked, faster when driven
        driving = driven == 2 and ax_mps2 > -BRAKING_MPS2
        slip_direction = -1.0 if braking else (1.0 if driving else 0.0)
        if braking:
            reference = -math.inf
        elif driven == 2:
            reference = math.inf
        else:
            reference = 0.0
        count = 0
        fastest = 0
        for w in range(4):
            v = wheel_reference_speed(p, w, signals[w], yaw_rate, vy_mps, delta)
            free = (driven == 0 and w >= 2) or (driven == 1 and w < 2)
            if braking:
                # a driven wheel may still spin from the drive as the brake comes on (a
                # climb's drive near the limit, released): under front or rear drive the
                # free wheels, which no torque turns faster than the car, give the reference
                if v > reference and (free or driven == 2):
                    reference = v
                    fastest = w
            elif driven == 2:
                reference = min(reference, v)
            elif free:
                # a free wheel's tyre carries its rolling resistance, -f_r F_z: it rolls slow
                reference += v / (1.0 - p[P_ROLLING_RESISTANCE]
                                  / slip_stiffness_per_load(c, p, mu, mu_std, w))
                count += 1
        if count > 0:
            reference /= count
        if braking:
            # the fastest braked wheel still slips (linear range), kappa = v_w / v - 1 < 0:
            # its share of the deceleration, which includes every wheel's rolling resistance,
            # and the rest of its own
            share = c[C_BRAKING_REFERENCE_SHARE]
            kappa = (share * ax_mps2 / GRAVITY_MPS2 - (1.0 - share) * p[P_ROLLING_RESISTANCE]
                     ) / slip_stiffness_per_load(c, p, mu, mu_std, fastest)
            reference /= 1.0 + max(kappa, _KAPPA_MIN)
        reference_var = c[C_WHEEL_SPEED_VAR]
    dt_s = t_s - state[V_LAST_T]  # inf at the first update
    state[V_LAST_T] = t_s
    if not 0.0 < dt_s <= c[C_MAX_GAP_S]:
        state[V_SPEED] = reference
        state[V_VARIANCE] = reference_var
        return False
    # time update: v_x' = a_x + r v_y (a_x is the accelerometer's specific force)
    state[V_SPEED] += dt_s * (ax_mps2 + yaw_rate * vy_mps)
    state[V_VARIANCE] += c[C_SPEED_PROCESS_RATE] * dt_s
    innovation = reference - state[V_SPEED]
    if slip_direction != 0.0:
        # Every reference wheel may slip: braked wheels roll slower than the car, driven ones
        # (all-wheel drive) faster, by a slip no wheel speed tells. Only a reference on the
        # far side of the prediction, beyond its noise, is certain to be closer to the truth.
        if innovation * slip_direction > -_NOISE_MARGIN * math.sqrt(reference_var):
            return True
    elif innovation * innovation > c[C_SPEED_GATE] ** 2 * (state[V_VARIANCE] + reference_var):
        return True
    innovation_var = state[V_VARIANCE] + reference_var
    gain = state[V_VARIANCE] / innovation_var
    state[V_SPEED] += gain * innovation
    state[V_VARIANCE] *= 1.0 - gain
    return False
