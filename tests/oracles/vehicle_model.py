"""Plain-numpy oracle of the measurement model, written straight from the ERRATA's equations.

Deliberately literal and vectorised, sharing no code with the compiled kernels: the
dimensional Dugoff form with C = c F_z and mu F_z inside lambda, slip angles from the
wheel-centre velocity vector, the yaw moment as the cross product r x F.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicHermiteSpline

from mu_can.vehicle.force_curves import MAX_KNOTS, pack_curve
from mu_can.vehicle.parameters import (
    AIR_DENSITY_KGPM3,
    GRAVITY_MPS2,
    TyreParameters,
    VehicleParameters,
)

Array = NDArray[np.float64]


def wheel_positions(v: VehicleParameters) -> tuple[Array, Array]:
    """x_i = +a / -b, y_j = +T/2 / -T/2 in the order FL, FR, RL, RR."""
    a, b = v.cg_to_front_axle_m, v.cg_to_rear_axle_m
    return (
        np.array([a, a, -b, -b]),
        np.array([v.track_front_m, -v.track_front_m, v.track_rear_m, -v.track_rear_m]) / 2,
    )


def vertical_loads(v: VehicleParameters, ax: float, ay: float) -> Array:
    """ERRATA eq. 5; with a roll-stiffness share k_f the lateral transfer m a_y h splits into
    k_f m a_y h / T_f at the front and (1 - k_f) m a_y h / T_r at the rear (eq. 5: k_f = b/l)."""
    m, g, h = v.mass_kg, GRAVITY_MPS2, v.cg_height_m
    a, b = v.cg_to_front_axle_m, v.cg_to_rear_axle_m
    ll = a + b
    tf, tr = v.track_front_m, v.track_rear_m
    kf = b / ll if v.roll_stiffness_share_front is None else v.roll_stiffness_share_front
    static = np.array([m * g / 2 * b / ll] * 2 + [m * g / 2 * a / ll] * 2)
    pitch = np.array([-1.0, -1.0, 1.0, 1.0]) * m * ax * h / (2 * ll)
    roll = np.array([-kf / tf, kf / tf, -(1 - kf) / tr, (1 - kf) / tr]) * m * ay * h
    return static + pitch + roll


def slips(
    v: VehicleParameters, vx: float, vy: Array, r: float, delta: float, wheel_speed: Array
) -> tuple[Array, Array]:
    """Slip angles and slip ratios, (n_points, 4), for an array of vy values (n_points,)."""
    x, y = wheel_positions(v)
    steer = np.array([delta, delta, 0.0, 0.0])
    vy = np.asarray(vy, dtype=float)[:, None]
    centre_x = vx - y * r + 0 * vy
    centre_y = vy + x * r
    heading = np.stack([np.cos(steer), np.sin(steer)])
    v_wheel = centre_x * heading[0] + centre_y * heading[1]
    alpha = steer - np.arctan2(centre_y, centre_x)
    kappa = (wheel_speed - v_wheel) / np.maximum(wheel_speed, v_wheel)
    return alpha, kappa


def stiffnesses(
    t: TyreParameters, fz: Array, scales: tuple[Array, Array] = (1.0, 1.0)
) -> tuple[Array, Array]:
    """c_x, c_y per unit load at ``fz``: c (1 - q (F_z - F_z0) / F_z0), at least 0.3 c, times
    the factors ``scales`` (s_x, s_y) broadcast against ``fz``."""
    dfz = (fz - t.nominal_load_n) / t.nominal_load_n
    share_x = np.maximum(1 - t.longitudinal_load_sensitivity * dfz, 0.3)
    share_y = np.maximum(1 - t.cornering_load_sensitivity * dfz, 0.3)
    return (t.longitudinal_stiffness_per_load * share_x * scales[0],
            t.cornering_stiffness_per_load * share_y * scales[1])


def dugoff(
    mu: Array, fz: Array, alpha: Array, kappa: Array, t: TyreParameters, normalised: bool,
    scales: tuple[Array, Array] = (1.0, 1.0),
) -> tuple[Array, Array]:
    """Dugoff forces (eqs. 2-4) in the wheel frame; broadcasting over any leading shape;
    ``scales`` the factors on the stiffnesses (:func:`stiffnesses`)."""
    if normalised:
        fx1, fy1 = dugoff(np.ones_like(mu), fz, alpha, kappa, t, False, scales)
        return mu * fx1, mu * fy1
    c_x, c_y = stiffnesses(t, fz, scales)
    cx = c_x * fz
    cy = c_y * fz
    s = np.abs(kappa)
    tan_a = np.tan(alpha)
    with np.errstate(divide="ignore", invalid="ignore"):  # no slip at all: lambda = inf
        lam = mu * fz * (1 - s) / (2 * np.sqrt((cx * s) ** 2 + (cy * tan_a) ** 2))
    f = np.where(lam < 1, lam * (2 - lam), 1.0)
    fx = np.sign(kappa) * cx * s / (1 - s) * f
    fy = cy * tan_a / (1 - s) * f
    return fx, fy


def _curve(points: tuple[tuple[float, float], ...]) -> Callable[[Array], Array]:
    """The tabulated curve through the origin, flat beyond its last knot."""
    packed = pack_curve(points)
    n = int(packed[0])
    slopes = packed[1 + 2 * (MAX_KNOTS + 1) : 1 + 2 * (MAX_KNOTS + 1) + n]
    d = np.array([0.0, *(p[0] for p in points)])
    g = np.array([0.0, *(p[1] for p in points)])
    spline = CubicHermiteSpline(d, g, slopes)
    return lambda x: np.where(x < d[-1], spline(np.minimum(x, d[-1])), g[-1])


def curve_tyre(
    mu: Array, fz: Array, alpha: Array, kappa: Array, t: TyreParameters, normalised: bool,
    scales: tuple[Array, Array] = (1.0, 1.0),
) -> tuple[Array, Array]:
    """Forces of the tabulated curves: F = mu F_z g(rho) d / rho over the demand vector
    d = (c_x kappa_ISO, c_y tan alpha) / mu, rho = |d|; normalised: mu times F at mu = 1."""
    if normalised:
        fx1, fy1 = curve_tyre(np.ones_like(mu), fz, alpha, kappa, t, False, scales)
        return mu * fx1, mu * fy1
    assert t.longitudinal_curve is not None and t.lateral_curve is not None  # has_curves
    c_x, c_y = stiffnesses(t, fz, scales)
    kappa_iso = np.where(kappa > 0, kappa / (1 - kappa), kappa)
    with np.errstate(divide="ignore", invalid="ignore"):
        dx, dy = c_x * kappa_iso / mu, c_y * np.tan(alpha) / mu
        rho = np.hypot(dx, dy)
        gx, gy = _curve(t.longitudinal_curve)(rho), _curve(t.lateral_curve)(rho)
        fx = np.where(rho > 0, mu * fz * gx * dx / rho, 0.0)
        fy = np.where(rho > 0, mu * fz * gy * dy / rho, 0.0)
    return np.where(mu > 0, fx, 0.0), np.where(mu > 0, fy, 0.0)


def measure(
    v: VehicleParameters,
    t: TyreParameters,
    points: Array,
    vx: float,
    r: float,
    delta: float,
    wheel_speed: Array,
    ax: float,
    ay: float,
    normalised: bool = False,
    vy: float = 0.0,
    scales: Array | None = None,
) -> Array:
    """(n_points, 3) predicted (a_x, a_y, r') for state points (mu x4 [, vy]), eq. 1; with
    ``scales`` (4,), factors on the stiffnesses per load (longitudinal front, rear; cornering
    front, rear)."""
    return measure_at_loads(v, t, points, vx, r, delta, wheel_speed,
                            vertical_loads(v, ax, ay), normalised, vy, scales)


def measure_at_loads(
    v: VehicleParameters,
    t: TyreParameters,
    points: Array,
    vx: float,
    r: float,
    delta: float,
    wheel_speed: Array,
    fz: Array,
    normalised: bool = False,
    vy: float = 0.0,
    scales: Array | None = None,
) -> Array:
    """:func:`measure` for given vertical loads ``fz`` (4,) [N]."""
    points = np.atleast_2d(points)
    vys = points[:, 4] if points.shape[1] > 4 else np.full(points.shape[0], vy)
    alpha, kappa = slips(v, vx, vys, r, delta, wheel_speed)
    factors: tuple[Array, Array] = (1.0, 1.0)
    if scales is not None:
        axle = np.array([0, 0, 1, 1])
        factors = (np.asarray(scales)[axle], np.asarray(scales)[2 + axle])
    tyre_model = curve_tyre if t.has_curves else dugoff
    fx, fy = tyre_model(np.maximum(points[:, :4], 0.0), fz, alpha, kappa, t, normalised,
                        factors)
    steer = np.array([delta, delta, 0.0, 0.0])
    body_x = fx * np.cos(steer) - fy * np.sin(steer)
    body_y = fx * np.sin(steer) + fy * np.cos(steer)
    x, y = wheel_positions(v)
    moment = x * body_y - y * body_x
    drag = 0.5 * AIR_DENSITY_KGPM3 * v.drag_area_m2 * vx * abs(vx)
    return np.stack(
        [(body_x.sum(1) - drag) / v.mass_kg, body_y.sum(1) / v.mass_kg,
         moment.sum(1) / v.yaw_inertia_kgm2],
        axis=1,
    )
