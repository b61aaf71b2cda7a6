"""Tabulated tyre force curves: the pure-slip shape of a real tyre, in place of Dugoff's.

Dugoff's curve (eqs. 2-3) is linear up to half the friction force and then bends towards
mu F_z only as slip goes to infinity. A measured tyre bends earlier and peaks at a finite
slip; against it, Dugoff reads mu low at moderate use of the friction and high near the
limit. This model keeps the estimator's structure and replaces the shape by the tyre's own,
tabulated from rig data (a pure-slip sweep at the nominal load).

Each direction's curve is the force over the peak, ``g = F / (mu F_z)``, as a function of the
*normalised slip demand* ``d = c kappa / mu`` (longitudinal, ISO slip ``kappa``) or
``d = c tan(alpha) / mu`` (lateral), ``c`` the stiffness per load: the linear force over the
peak. So ``g(d) = d`` near zero, and ``g`` reaches 1 at the peak. Combined slip follows
Dugoff's rule: both directions see the resultant demand ``rho = |(d_x, d_y)|`` and keep the
direction of the demand vector::

    F_x = mu F_z g_x(rho) d_x / rho,    F_y = mu F_z g_y(rho) d_y / rho

Between knots the curve is a monotone cubic Hermite (Fritsch-Carlson slopes; slope 1 at
the origin, 0 at the last knot), beyond the last knot it stays at the last value (sliding).

The curve of one direction lives in a flat float64 array (:func:`pack_curve`): the knot
count, then the demands, the values and the slopes, each :data:`MAX_KNOTS` long with the
origin as knot 0. The kernels read a curve where it starts in a larger array (the vehicle's
packed parameters): a slice of it, made at each of the many calls of a step, would cost a
reference count's increment and decrement each time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba

MAX_KNOTS = 24
"""Most knots a curve may have, besides the origin."""

CURVE_SIZE = 1 + 3 * (MAX_KNOTS + 1)
"""Length of a packed curve: count, then demands, values and slopes with the origin."""

PEAK_TOLERANCE = 0.005
"""The largest force ratio of a curve must be 1 within this: mu means the peak friction."""

SLIP_MAX = 1.0 - 1e-9
"""The bounded slip ratio is held below 1, so that 1 - kappa (Dugoff's gain, the ISO slip)
never vanishes at wheel lock."""

_LINEAR_DEMAND = 1e-9  # below this resultant demand the tyre is linear: F = F_z c slip

_jit = numba.njit(cache=True, fastmath=False, nogil=True)
# compiled into their callers, as mu_can.vehicle.kernels compiles its per-wheel force
# functions, for the same reason: no reference counting of the parameters at each force
_jit_inline = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")


def check_curve(points: Sequence[Sequence[float]]) -> str | None:
    """Say what is wrong with a curve given as ``(demand, force_ratio)`` pairs, or None."""
    if not 2 <= len(points) <= MAX_KNOTS:
        return f"needs 2 to {MAX_KNOTS} [demand, force_ratio] pairs, has {len(points)}"
    demands = np.array([p[0] for p in points], dtype=float)
    ratios = np.array([p[1] for p in points], dtype=float)
    if not (np.all(np.isfinite(demands)) and np.all(np.isfinite(ratios))):
        return "demands and force ratios must be finite"
    if demands[0] <= 0.0 or np.any(np.diff(demands) <= 0.0):
        return "demands must be positive and strictly increasing"
    if np.any(ratios <= 0.0) or np.any(ratios > demands * (1.0 + 1e-3)):
        return "each force ratio must be positive and at most its demand (g(d) <= d)"
    if abs(ratios.max() - 1.0) > PEAK_TOLERANCE:
        return (f"the largest force ratio must be 1 (the peak, mu F_z), "
                f"within {PEAK_TOLERANCE:g}; it is {ratios.max():g}")
    return None


def pack_curve(points: Sequence[Sequence[float]] | None) -> NDArray[np.float64]:
    """Pack ``(demand, force_ratio)`` pairs for :func:`curve_value`; None packs no curve.

    Raises
    ------
    ValueError
        The pairs fail :func:`check_curve`.
    """
    packed = np.zeros(CURVE_SIZE)
    if points is None:
        return packed
    problem = check_curve(points)
    if problem is not None:
        raise ValueError(problem)
    d = np.concatenate([[0.0], [p[0] for p in points]])
    g = np.concatenate([[0.0], [p[1] for p in points]])
    n = d.size
    packed[0] = n
    packed[1 : 1 + n] = d
    packed[1 + (MAX_KNOTS + 1) : 1 + (MAX_KNOTS + 1) + n] = g
    packed[1 + 2 * (MAX_KNOTS + 1) : 1 + 2 * (MAX_KNOTS + 1) + n] = _monotone_slopes(d, g)
    return packed


def _monotone_slopes(d: NDArray[np.float64], g: NDArray[np.float64]) -> NDArray[np.float64]:
    """Knot slopes of a monotone cubic Hermite (Fritsch & Carlson 1980): harmonic means of
    the neighbouring secants where they agree in sign, 0 at extrema and at the last knot,
    1 at the origin (the tyre's slip stiffness)."""
    secant = np.diff(g) / np.diff(d)
    slopes = np.zeros_like(d)
    slopes[0] = 1.0
    for k in range(1, d.size - 1):
        left, right = secant[k - 1], secant[k]
        if left * right > 0.0:
            w_left = 2.0 * (d[k + 1] - d[k]) + (d[k] - d[k - 1])
            w_right = (d[k + 1] - d[k]) + 2.0 * (d[k] - d[k - 1])
            slopes[k] = (w_left + w_right) / (w_left / left + w_right / right)
    return slopes


@_jit_inline
def curve_value(curves: NDArray[np.float64], start: int, demand: float) -> tuple[float, float]:
    """``g(d)`` and ``g'(d)`` at ``demand`` >= 0 of the packed curve at ``curves[start:]``."""
    n = int(curves[start])
    base_d = start + 1
    base_g = start + 1 + (MAX_KNOTS + 1)
    base_s = start + 1 + 2 * (MAX_KNOTS + 1)
    if demand >= curves[base_d + n - 1]:
        return curves[base_g + n - 1], 0.0
    k = 1
    while curves[base_d + k] <= demand:
        k += 1
    # demand lies in [d_{k-1}, d_k)
    d0 = curves[base_d + k - 1]
    width = curves[base_d + k] - d0
    t = (demand - d0) / width
    g0 = curves[base_g + k - 1]
    g1 = curves[base_g + k]
    m0 = curves[base_s + k - 1] * width
    m1 = curves[base_s + k] * width
    t2 = t * t
    t3 = t2 * t
    value = ((2 * t3 - 3 * t2 + 1) * g0 + (t3 - 2 * t2 + t) * m0
             + (-2 * t3 + 3 * t2) * g1 + (t3 - t2) * m1)
    slope = ((6 * t2 - 6 * t) * g0 + (3 * t2 - 4 * t + 1) * m0
             + (-6 * t2 + 6 * t) * g1 + (3 * t2 - 2 * t) * m1) / width
    return value, slope


@_jit_inline
def iso_slip(kappa: float) -> float:
    """ISO slip ratio ``(omega R - v) / v`` from the bounded one (ERRATA, eq. 7)."""
    if kappa > 0.0:
        return kappa / (1.0 - kappa)
    return kappa


@_jit_inline
def curve_forces(
    mu: float,
    fz_n: float,
    alpha_rad: float,
    kappa: float,
    cx_per_load: float,
    cy_per_load: float,
    curves: NDArray[np.float64],
    start_x: int,
    start_y: int,
    normalised: bool,
) -> tuple[float, float, float, float]:
    """Forces ``(F_x, F_y)`` [N] in the wheel frame and their d/d mu (module docstring), on
    the packed curves at ``curves[start_x:]`` (longitudinal) and ``curves[start_y:]``.

    ``normalised=False``: the stiffness is the road's own, mu scales the peak alone.
    ``normalised=True``: F = mu F* with F* the force at mu = 1 (eq. 4, the whole curve
    scales with mu).
    """
    mu = max(mu, 0.0)
    dx1 = cx_per_load * iso_slip(min(kappa, SLIP_MAX))
    dy1 = cy_per_load * math.tan(alpha_rad)
    rho1 = math.hypot(dx1, dy1)
    if normalised:
        if rho1 < _LINEAR_DEMAND:
            return mu * fz_n * dx1, mu * fz_n * dy1, fz_n * dx1, fz_n * dy1
        gx, _ = curve_value(curves, start_x, rho1)
        gy, _ = curve_value(curves, start_y, rho1)
        fx = fz_n * gx * dx1 / rho1
        fy = fz_n * gy * dy1 / rho1
        return mu * fx, mu * fy, fx, fy
    if mu == 0.0 or rho1 == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    rho = rho1 / mu
    if rho < _LINEAR_DEMAND:
        return fz_n * dx1, fz_n * dy1, 0.0, 0.0
    gx, slope_x = curve_value(curves, start_x, rho)
    gy, slope_y = curve_value(curves, start_y, rho)
    # F = mu F_z g(rho) d1 / rho1 with rho = rho1 / mu: dF/dmu = F_z d1 / rho1 (g - rho g')
    ux = fz_n * dx1 / rho1
    uy = fz_n * dy1 / rho1
    return (mu * gx * ux, mu * gy * uy,
            (gx - rho * slope_x) * ux, (gy - rho * slope_y) * uy)
