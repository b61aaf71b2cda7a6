"""Vehicle signals generated from the estimator's own 3-DOF Dugoff model, for core tests.

This is a consistency check of the estimator against the model it assumes; the accuracy
claim against a different tyre model belongs to the bench simulator. The body states
(v_x, v_y, r) are integrated with the measurement kernel at the true mu; the wheels roll at
a prescribed slip ratio.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np
from numpy.typing import NDArray

from mu_can.estimator.signals import N_SIGNALS, Signal
from mu_can.vehicle.kernels import (
    U_FZ,
    U_ROAD_WHEEL_ANGLE,
    U_SIZE,
    U_VX,
    U_WHEEL_SPEED,
    U_YAW_RATE,
    measure_points,
    vertical_loads,
)
from mu_can.vehicle.parameters import (
    P_WHEEL_X,
    P_WHEEL_Y,
    TyreParameters,
    VehicleParameters,
    pack_parameters,
)

Profile = Callable[[float], float]


def sine_steer(amplitude_rad: float, frequency_hz: float) -> Profile:
    """A road-wheel steer angle delta(t) = A sin(2 pi f t)."""
    return lambda t: amplitude_rad * math.sin(2 * math.pi * frequency_hz * t)


def drive(
    mu: NDArray[np.float64],
    duration_s: float,
    steer: Profile,
    slip: Profile = lambda t: 0.0,
    speed_mps: float = 16.7,
    rate_hz: float = 100.0,
    vehicle: VehicleParameters | None = None,
    tyre: TyreParameters | None = None,
    substeps: int = 10,
    normalised: bool = False,
) -> Iterator[tuple[int, NDArray[np.float64], NDArray[np.float64]]]:
    """Yield ``(t_ns, signals, truth)`` per step; truth is (vx, vy, r).

    ``slip(t)`` is the slip ratio (SAE, (omega R - v) / v): when driving (> 0) of the front,
    driven, wheels; when braking (< 0) of all four. ``normalised`` drives the tyres on the
    model's normalised form (the whole force curve scales with mu) instead of the exact one.
    """
    p = pack_parameters(vehicle or VehicleParameters(), tyre or TyreParameters())
    mu_point = np.array([[*mu, 0.0]])
    u = np.zeros(U_SIZE)
    z = np.zeros((1, 3))
    vx, vy, r = speed_mps, 0.0, 0.0
    ax = ay = 0.0
    dt = 1.0 / (rate_hz * substeps)
    signals = np.full(N_SIGNALS, np.nan)
    for k in range(int(duration_s * rate_hz)):
        for j in range(substeps):
            t = (k * substeps + j) * dt
            delta = steer(t)
            kappa = slip(t)
            u[U_VX], u[U_YAW_RATE], u[U_ROAD_WHEEL_ANGLE] = vx, r, delta
            for w in range(4):
                steer_w = delta if w < 2 else 0.0
                v_w = (vx - p[P_WHEEL_Y + w] * r) * math.cos(steer_w) + (
                    vy + p[P_WHEEL_X + w] * r
                ) * math.sin(steer_w)
                # braking slips every wheel, driving the front (driven) axle only
                slipping = kappa < 0 or w < 2
                u[U_WHEEL_SPEED + w] = v_w * (1 + kappa) if slipping else v_w
            # loads from the accelerations of the previous substep (quasi-static transfer)
            u[U_FZ : U_FZ + 4] = vertical_loads(p, ax, ay)
            mu_point[0, 4] = vy
            measure_points(mu_point, p, u, normalised, 4, z)
            ax, ay, r_dot = z[0]
            vx += dt * (ax + r * vy)
            vy += dt * (ay - r * vx)
            r += dt * r_dot
        signals[: Signal.WHEEL_SPEED_RR + 1] = u[U_WHEEL_SPEED : U_WHEEL_SPEED + 4]
        signals[Signal.ROAD_WHEEL_ANGLE] = delta
        signals[Signal.YAW_RATE] = r
        signals[Signal.ACCEL_X] = ax
        signals[Signal.ACCEL_Y] = ay
        yield round((k + 1) * 1e9 / rate_hz), signals, np.array([vx, vy, r])
