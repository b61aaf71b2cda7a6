"""Compiled kernels of the measurement model: loads, slips, Dugoff forces, body accelerations.

Everything here is nopython numba working on preallocated float64 arrays; nothing allocates.
Conventions (ERRATA): ISO 8855 axes, wheel order FL, FR, RL, RR, ``delta`` the road-wheel
steer angle of the front wheels. ``p`` is the packed parameter array
(:func:`mu_can.vehicle.parameters.pack_parameters`), ``u`` the per-step model inputs (slots
``U_*`` below).

The slip ratio is the one bounded definition the whole project uses (ERRATA, eq. 7):
``kappa = (omega R - v_w) / max(omega R, v_w)`` in (-1, 1), positive when driving. Dugoff's
``s`` is ``|kappa|`` and F_x takes the sign of ``kappa``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.vehicle.force_curves import SLIP_MAX, curve_forces
from mu_can.vehicle.parameters import (
    GRAVITY_MPS2,
    P_CG_HEIGHT,
    P_CG_TO_FRONT,
    P_CG_TO_REAR,
    P_CURVE_X,
    P_CURVE_Y,
    P_CX_PER_LOAD,
    P_CY_PER_LOAD,
    P_DRAG_HALF,
    P_FZ_NOMINAL,
    P_LOAD_SENS_X,
    P_LOAD_SENS_Y,
    P_MASS,
    P_ROLL_SHARE_FRONT,
    P_TRACK_FRONT,
    P_TRACK_REAR,
    P_WHEEL_X,
    P_WHEEL_Y,
    P_YAW_INERTIA,
)

# Slots of the per-step model input array ``u``.
U_VX = 0  # longitudinal speed of the CG [m/s]
U_VY = 1  # lateral speed of the CG [m/s]; read only when the state has no vy component
U_YAW_RATE = 2  # [rad/s]
U_ROAD_WHEEL_ANGLE = 3  # front road-wheel steer angle delta [rad]
U_WHEEL_SPEED = 4  # 4 slots: wheel circumferential speed omega R [m/s]
U_FZ = 8  # 4 slots: vertical loads [N]
U_SIZE = 12

# Below this speed [m/s] slip denominators are held, so a creeping wheel gives finite slips.
SPEED_FLOOR_MPS = 0.1
# However high the load, the stiffness per load keeps this share of its nominal value.
MIN_STIFFNESS_SHARE = 0.3

_jit = numba.njit(cache=True, fastmath=False, nogil=True)
# compiled into their callers, the per-wheel force functions: a call of a compiled function
# returns a status its caller checks, and across those checks numba keeps a reference on the
# caller's arrays, counted up and down at each of the step's hundreds of wheel forces
_jit_inline = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")


@_jit
def vertical_loads(
    p: NDArray[np.float64], ax_mps2: float, ay_mps2: float
) -> tuple[float, float, float, float]:
    """Quasi-static vertical loads (FL, FR, RL, RR) [N] with load transfer (eq. 5, per ERRATA).

    A positive a_y (left turn) moves load to the right wheels, a positive a_x to the rear.
    The lateral transfer m a_y h splits between the axles by the front roll-stiffness share
    ``k_f`` (eq. 5 takes ``k_f = b / l``, the static split). The four loads sum to m g for any
    a_x, a_y.
    """
    m = p[P_MASS]
    a = p[P_CG_TO_FRONT]
    b = p[P_CG_TO_REAR]
    h = p[P_CG_HEIGHT]
    share_front = p[P_ROLL_SHARE_FRONT]
    wheelbase = a + b
    lateral = m * ay_mps2 * h
    lateral_front = lateral * share_front / p[P_TRACK_FRONT]
    lateral_rear = lateral * (1.0 - share_front) / p[P_TRACK_REAR]
    pitch = 0.5 * m * ax_mps2 * h / wheelbase
    half_weight = 0.5 * m * GRAVITY_MPS2
    # eq. 5 with k_f = b / l: F_z11,12 = (m g / 2 -+ m a_y h / T_f) b / l - m a_x h / (2 l)
    # eq. 5 with k_f = b / l: F_z21,22 = (m g / 2 -+ m a_y h / T_r) a / l + m a_x h / (2 l)
    front = half_weight * b / wheelbase - pitch
    rear = half_weight * a / wheelbase + pitch
    return (
        front - lateral_front,
        front + lateral_front,
        rear - lateral_rear,
        rear + lateral_rear,
    )


@_jit
def free_rolling_speed(
    p: NDArray[np.float64],
    wheel: int,
    vx_mps: float,
    vy_mps: float,
    yaw_rate_radps: float,
    delta_rad: float,
) -> float:
    """The wheel speed omega R [m/s] at which :func:`wheel_slip` gives the wheel no slip
    ratio: its centre's speed along its own heading."""
    steer = delta_rad if wheel < 2 else 0.0
    v_body_x = max(vx_mps - p[P_WHEEL_Y + wheel] * yaw_rate_radps, SPEED_FLOOR_MPS)
    v_body_y = vy_mps + p[P_WHEEL_X + wheel] * yaw_rate_radps
    return float(v_body_x * math.cos(steer) + v_body_y * math.sin(steer))


@_jit_inline
def wheel_slip(
    p: NDArray[np.float64],
    wheel: int,
    vx_mps: float,
    vy_mps: float,
    yaw_rate_radps: float,
    delta_rad: float,
    wheel_speed_mps: float,
) -> tuple[float, float]:
    """Slip angle [rad] and slip ratio [-] of one wheel (eqs. 6-8, corrected per ERRATA).

    The wheel centre moves at (vx - y r, vy + x r) in the body frame; the front wheels are
    steered by ``delta``, the rear ones not. Returns ``(alpha, kappa)``.
    """
    steer = delta_rad if wheel < 2 else 0.0
    x = p[P_WHEEL_X + wheel]
    y = p[P_WHEEL_Y + wheel]
    v_body_x = max(vx_mps - y * yaw_rate_radps, SPEED_FLOOR_MPS)
    v_body_y = vy_mps + x * yaw_rate_radps
    # eq. 6: alpha = delta - atan((vy + x r) / (vx - y r)); the paper's "+-" is the y of the wheel
    alpha = steer - math.atan(v_body_y / v_body_x)
    # Exact form of eqs. 8-10: wheel-centre speed along the wheel's own heading.
    v_wheel = v_body_x * math.cos(steer) + v_body_y * math.sin(steer)
    # eq. 7, bounded for driving and braking: kappa = (omega R - v_w) / max(omega R, v_w)
    kappa = (wheel_speed_mps - v_wheel) / max(wheel_speed_mps, v_wheel, SPEED_FLOOR_MPS)
    return alpha, kappa


@_jit_inline
def dugoff_gain(mu: float, s: float, tan_alpha: float, cx: float, cy: float) -> float:
    """Dugoff's f(lambda) / (1 - s), written so that it stays finite as s -> 1 (eqs. 2-3).

    With per-load stiffness lambda = mu (1 - s) / (2 sqrt((c_x s)^2 + (c_y tan alpha)^2)),
    independent of F_z (ERRATA restores the mu F_z the paper's eq. 3 drops). For lambda < 1,
    f / (1 - s) = lambda (2 - lambda) / (1 - s) = mu (2 - lambda) / (2 D).
    """
    demand = math.sqrt((cx * s) ** 2 + (cy * tan_alpha) ** 2)
    one_minus_s = 1.0 - s
    if 2.0 * demand <= mu * one_minus_s:
        return 1.0 / one_minus_s  # lambda >= 1: linear range, f = 1
    lam = mu * one_minus_s / (2.0 * demand)
    return mu * (2.0 - lam) / (2.0 * demand)


@_jit_inline
def dugoff_gain_mu_derivative(mu: float, s: float, tan_alpha: float, cx: float, cy: float) -> float:
    """d/d mu of :func:`dugoff_gain`: (1 - lambda) / D for lambda < 1, else 0."""
    demand = math.sqrt((cx * s) ** 2 + (cy * tan_alpha) ** 2)
    one_minus_s = 1.0 - s
    if 2.0 * demand <= mu * one_minus_s:
        return 0.0
    lam = mu * one_minus_s / (2.0 * demand)
    return (1.0 - lam) / demand


@_jit_inline
def dugoff_forces(
    mu: float,
    fz_n: float,
    alpha_rad: float,
    kappa: float,
    cx_per_load: float,
    cy_per_load: float,
    normalised: bool,
) -> tuple[float, float]:
    """Longitudinal and lateral tyre force [N] in the wheel frame (eqs. 2-4).

    ``normalised=False``: the exact Dugoff form, mu inside lambda.
    ``normalised=True``: the paper's eq. 4, F = mu F* with F* the force at mu = 1; it assumes
    the whole force curve scales with mu (ERRATA, "normalised force").
    A negative mu is read as 0: a road gives no negative friction.
    """
    mu = max(mu, 0.0)
    s = min(abs(kappa), SLIP_MAX)
    tan_alpha = math.tan(alpha_rad)
    if normalised:
        gain = mu * dugoff_gain(1.0, s, tan_alpha, cx_per_load, cy_per_load)
    else:
        gain = dugoff_gain(mu, s, tan_alpha, cx_per_load, cy_per_load)
    fx = math.copysign(cx_per_load * s * fz_n * gain, kappa)
    fy = cy_per_load * tan_alpha * fz_n * gain
    return fx, fy


@_jit_inline
def stiffnesses_per_load(p: NDArray[np.float64], fz_n: float) -> tuple[float, float]:
    """Longitudinal and cornering stiffness per load at ``fz_n`` [1, 1/rad]: the nominal
    ones falling by the load sensitivity, ``c (1 - q dfz)``, ``dfz = (F_z - F_z0) / F_z0``."""
    dfz = (fz_n - p[P_FZ_NOMINAL]) / p[P_FZ_NOMINAL]
    share_x = max(1.0 - p[P_LOAD_SENS_X] * dfz, MIN_STIFFNESS_SHARE)
    share_y = max(1.0 - p[P_LOAD_SENS_Y] * dfz, MIN_STIFFNESS_SHARE)
    return p[P_CX_PER_LOAD] * share_x, p[P_CY_PER_LOAD] * share_y


@_jit
def wheel_forces(
    p: NDArray[np.float64], mu: float, fz_n: float, alpha_rad: float, kappa: float,
    normalised: bool, cx_scale: float, cy_scale: float,
) -> tuple[float, float]:
    """Tyre forces (F_x, F_y) [N] in the wheel frame, on the configured force shape:
    Dugoff's (:func:`dugoff_forces`) or the tabulated one (:mod:`force_curves`), with the
    stiffnesses per load times ``cx_scale`` and ``cy_scale`` [1]."""
    cx, cy = stiffnesses_per_load(p, fz_n)
    cx *= cx_scale
    cy *= cy_scale
    if p[P_CURVE_X] == 0.0:  # no knots: Dugoff
        return dugoff_forces(mu, fz_n, alpha_rad, kappa, cx, cy, normalised)
    fx, fy, _, _ = curve_forces(mu, fz_n, alpha_rad, kappa, cx, cy, p, P_CURVE_X, P_CURVE_Y,
                                normalised)
    return fx, fy


@_jit
def wheel_force_sensitivity(
    p: NDArray[np.float64], mu: float, fz_n: float, alpha_rad: float, kappa: float,
    normalised: bool, cx_scale: float, cy_scale: float,
) -> tuple[float, float]:
    """d(F_x, F_y) / d mu [N] of :func:`wheel_forces`, in the wheel frame."""
    cx, cy = stiffnesses_per_load(p, fz_n)
    cx *= cx_scale
    cy *= cy_scale
    if p[P_CURVE_X] != 0.0:  # knots: the tabulated shape
        _, _, dfx, dfy = curve_forces(mu, fz_n, alpha_rad, kappa, cx, cy, p, P_CURVE_X,
                                      P_CURVE_Y, normalised)
        return dfx, dfy
    s = min(abs(kappa), SLIP_MAX)
    tan_alpha = math.tan(alpha_rad)
    if normalised:
        d_gain = dugoff_gain(1.0, s, tan_alpha, cx, cy)
    else:
        d_gain = dugoff_gain_mu_derivative(max(mu, 0.0), s, tan_alpha, cx, cy)
    return math.copysign(cx * s * fz_n * d_gain, kappa), cy * tan_alpha * fz_n * d_gain


# Slots of the stiffness factors ``scales`` (4,) on the configured stiffnesses per load.
S_LONGITUDINAL = 0  # 2 slots: front, rear axle
S_CORNERING = 2  # 2 slots: front, rear axle
S_SIZE = 4
UNIT_SCALES = np.ones(S_SIZE)
"""The configured stiffnesses themselves."""


@_jit
def measure_points(
    points: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    normalised: bool,
    vy_index: int,
    z_out: NDArray[np.float64],
) -> None:
    """:func:`measure_points_scaled` on the configured stiffnesses."""
    measure_points_scaled(points, p, u, normalised, vy_index, z_out, UNIT_SCALES)


@_jit
def add_input_variance(
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    normalised: bool,
    vy_index: int,
    slot: int,
    step: float,
    variance: float,
    point: NDArray[np.float64],
    z_work: NDArray[np.float64],
    r_cov: NDArray[np.float64],
) -> None:
    """R += variance J J^T with J = dz / du[slot] at ``x``: an input's uncertainty carried
    into the measurement noise. J is a central difference of :func:`measure_points` over
    +-``step``; ``u[slot]`` is restored. ``point`` (2, n) is scratch, ``z_work`` (2, 3) too,
    and holds J in its first row on return."""
    for k in range(2):
        for i in range(x.shape[0]):
            point[k, i] = x[i]
    value = u[slot]
    u[slot] = value + step
    measure_points(point[:1], p, u, normalised, vy_index, z_work[:1])
    u[slot] = value - step
    measure_points(point[1:], p, u, normalised, vy_index, z_work[1:])
    u[slot] = value
    for i in range(3):
        z_work[0, i] = (z_work[0, i] - z_work[1, i]) / (2.0 * step)
    for i in range(3):
        for j in range(3):
            r_cov[i, j] += variance * z_work[0, i] * z_work[0, j]


@_jit
def measure_points_scaled(
    points: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    normalised: bool,
    vy_index: int,
    z_out: NDArray[np.float64],
    scales: NDArray[np.float64],
) -> None:
    """Predicted body measurements (a_x, a_y, yaw acceleration) at every state point (eq. 1).

    ``points`` is (n_points, n): columns 0-3 the per-wheel mu, column ``vy_index`` the
    lateral speed vy [m/s]; with ``vy_index`` < 0 vy is read from ``u``. Further columns are
    not read. ``z_out`` is (n_points, 3). ``scales`` (slots ``S_*``) are factors on the
    configured stiffnesses per load, longitudinal and cornering, per axle.
    The yaw row uses each wheel's own lever arms (x_i, y_i): the rear-wheel terms of the
    paper's J(3,3), J(3,4) lack the 1/2 and the sign (ERRATA, eq. 12).

    A wheel's slip depends on the point only through vy, its force through vy and its own
    mu: a point that shares vy with the first point takes that wheel's slip from it, and
    its force too if it shares the mu. The EKF's difference points then cost 20 wheel forces
    instead of 44, and 12 slips. The wheels are summed in the same order either way, so the
    result does not depend on the sharing.
    """
    m = p[P_MASS]
    iz = p[P_YAW_INERTIA]
    vx = u[U_VX]
    r = u[U_YAW_RATE]
    delta = u[U_ROAD_WHEEL_ANGLE]
    cos_d = math.cos(delta)
    sin_d = math.sin(delta)
    drag = p[P_DRAG_HALF] * vx * abs(vx)  # eq. 1 has none; the accelerometer feels it
    n_points = points.shape[0]
    # z_out holds the sums of body forces and moment over the wheels until the last wheel
    for k in range(n_points):
        z_out[k, 0] = 0.0
        z_out[k, 1] = 0.0
        z_out[k, 2] = 0.0
    for w in range(4):
        x_w = p[P_WHEEL_X + w]
        y_w = p[P_WHEEL_Y + w]
        axle = 0 if w < 2 else 1
        cx_scale = scales[S_LONGITUDINAL + axle]
        cy_scale = scales[S_CORNERING + axle]
        first_vy = first_mu = first_alpha = first_kappa = first_fx = first_fy = 0.0
        for k in range(n_points):
            vy = points[k, vy_index] if vy_index >= 0 else u[U_VY]
            mu = points[k, w]
            shares_vy = k > 0 and vy == first_vy
            if shares_vy and mu == first_mu:
                fx, fy = first_fx, first_fy
            else:
                if shares_vy:
                    alpha, kappa = first_alpha, first_kappa
                else:
                    alpha, kappa = wheel_slip(p, w, vx, vy, r, delta, u[U_WHEEL_SPEED + w])
                fx, fy = wheel_forces(p, mu, u[U_FZ + w], alpha, kappa, normalised, cx_scale,
                                      cy_scale)
                if w < 2:
                    # eq. 1: front forces rotate by the steer angle into the body frame
                    fx, fy = fx * cos_d - fy * sin_d, fx * sin_d + fy * cos_d
                if k == 0:
                    first_vy, first_mu, first_fx, first_fy = vy, mu, fx, fy
                    first_alpha, first_kappa = alpha, kappa
            z_out[k, 0] += fx
            z_out[k, 1] += fy
            z_out[k, 2] += x_w * fy - y_w * fx
    for k in range(n_points):
        z_out[k, 0] = (z_out[k, 0] - drag) / m
        z_out[k, 1] = z_out[k, 1] / m
        z_out[k, 2] = z_out[k, 2] / iz


@_jit
def mu_sensitivity(
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    normalised: bool,
    vy_index: int,
    jacobian_out: NDArray[np.float64],
) -> None:
    """:func:`mu_sensitivity_scaled` on the configured stiffnesses."""
    mu_sensitivity_scaled(x, p, u, normalised, vy_index, jacobian_out, UNIT_SCALES)


@_jit
def mu_sensitivity_scaled(
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    normalised: bool,
    vy_index: int,
    jacobian_out: NDArray[np.float64],
    scales: NDArray[np.float64],
) -> None:
    """Analytic d(a_x, a_y, yaw acceleration) / d mu_i at the state ``x``, into (3, 4), on
    the stiffnesses times ``scales`` (:func:`measure_points_scaled`).

    ``x`` is laid out as a row of :func:`measure_points`' ``points``.

    Zero for a tyre in Dugoff's linear range under the exact model: there the force does not
    depend on mu, and the measurement carries no information about it (ERRATA). A tabulated
    curve gives information from its first bend on.
    """
    m = p[P_MASS]
    iz = p[P_YAW_INERTIA]
    vx = u[U_VX]
    r = u[U_YAW_RATE]
    delta = u[U_ROAD_WHEEL_ANGLE]
    vy = x[vy_index] if vy_index >= 0 else u[U_VY]
    for w in range(4):
        alpha, kappa = wheel_slip(p, w, vx, vy, r, delta, u[U_WHEEL_SPEED + w])
        axle = 0 if w < 2 else 1
        dfx, dfy = wheel_force_sensitivity(p, x[w], u[U_FZ + w], alpha, kappa, normalised,
                                           scales[S_LONGITUDINAL + axle],
                                           scales[S_CORNERING + axle])
        if w < 2:
            c = math.cos(delta)
            sn = math.sin(delta)
            dfx, dfy = dfx * c - dfy * sn, dfx * sn + dfy * c
        jacobian_out[0, w] = dfx / m
        jacobian_out[1, w] = dfy / m
        jacobian_out[2, w] = (p[P_WHEEL_X + w] * dfy - p[P_WHEEL_Y + w] * dfx) / iz
