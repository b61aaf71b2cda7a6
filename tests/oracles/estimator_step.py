"""The estimator step composed from its parts, each called on its own: the fused step's oracle.

Conditioning, the filter's public ``predict`` and ``update`` (with their argument checks
and exceptions), the model at the points and the assessment, in the order the ERRATA's
filter runs them, on the estimator's own buffers. :class:`MuEstimator` runs the same parts
as one compiled step; the two must agree bit for bit, but for the update's likelihood, which
the two compute by different formulas (to 1e-12).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can.estimator import MuEstimator
from mu_can.estimator.conditioning import (
    W_CALIBRATION,
    add_accel_bias,
    condition_step,
    sign_in_doubt,
)
from mu_can.estimator.excitation import assess_update, gate_unexcited
from mu_can.estimator.flagged_wheels import (
    held_wheels,
    hold_flagged_wheels,
    isolate_flagged_wheels,
)
from mu_can.estimator.floor import hold_above_floor, mu_in_use
from mu_can.estimator.levels import write_levels
from mu_can.estimator.radius_slip import discount_radius_slip
from mu_can.estimator.settings import C_DIVERGENCE_GAIN, C_DIVERGENCE_NIS_LIMIT
from mu_can.estimator.shape_error import hold_shape_floor, report_shape_bias
from mu_can.estimator.shape_reach import hold_shape_reach, report_shape_reach
from mu_can.estimator.status import (
    DISCARDS_LEARNT,
    NO_UPDATE,
    NOT_EXCITED_ANY,
    Status,
    informed,
)
from mu_can.estimator.stiffness import add_stiffness_uncertainty, learn_stiffness
from mu_can.estimator.vehicle_speed import V_VARIANCE
from mu_can.estimator.wheel_calibration import restore_readings
from mu_can.vehicle.kernels import measure_points_scaled


def known_speed_log_likelihood(innovation: NDArray[np.float64], covariance: NDArray[np.float64],
                               speed_jacobian: NDArray[np.float64], speed_variance: float
                               ) -> float:
    """ln N(nu; 0, S - var(v_x) J J^T) up to its constant, by numpy; NaN if not PD."""
    s = covariance - speed_variance * np.outer(speed_jacobian, speed_jacobian)
    try:
        factor = np.linalg.cholesky(s)
    except np.linalg.LinAlgError:
        return math.nan
    whitened = np.linalg.solve(factor, innovation)
    return float(-0.5 * (whitened @ whitened + 2.0 * np.log(np.diagonal(factor)).sum()))


def hold_floor(e: MuEstimator, floor: float) -> None:
    """Hold ``e``'s wheels at ``floor`` or above, through the filter's public ``x``."""
    f = e.filter
    x = f.x.copy()
    bounds = np.stack((f.lower, f.upper))
    if hold_above_floor(floor, x, f.P, bounds, e._floor_rows, e._floors, e._floor_dual):
        f.x = x  # redraws the points, as the step's own redraw does


def reference_step(e: MuEstimator, t_ns: int, signals: NDArray[np.float64]) -> int:
    """Advance ``e`` as :meth:`MuEstimator.step` does, one part at a time; the status bits."""
    if e._t0_ns is None:
        e._t0_ns = t_ns
    f = e.filter
    flags = condition_step(
        e._c, e._p, (t_ns - e._t0_ns) * 1e-9, signals, e._ring, e._ring_t, e._window,
        e._speed, f.x, e._u, e._z, f.R, f.Q, e._dx, e._speed_point, e._speed_z, e.std,
    )
    f.predict(e._dx)
    trusted = not flags & (Status.INPUTS_STALE | Status.INPUTS_IMPLAUSIBLE)
    floor = mu_in_use(e._c, e._p, signals, trusted, e._floor_state, e._load_weights)
    hold_shape_reach(e._c, signals, trusted, e._shape_reach)
    e.innovation_log_likelihood = math.nan
    if flags & NO_UPDATE or sign_in_doubt(e._window):
        flags |= NOT_EXCITED_ANY
        hold_floor(e, floor)
        e.std[:] = np.sqrt(np.diagonal(f.P)[:4])
        if flags & Status.LOW_SPEED and not e.status & Status.LOW_SPEED and e._vy_index >= 0:
            e._reset_lateral_velocity()
    else:
        normalised = e.settings.model == "normalised"
        add_stiffness_uncertainty(e._c, e._stiffness, f.x, e._p, e._u, f.R)
        covariance = f.P.copy()
        flagged = isolate_flagged_wheels(e._c, e._p, e._u, f.x,
                                         e._window[W_CALIBRATION:], covariance)
        if flagged:
            f.P = covariance
        gated = np.empty_like(f.points)
        gate_unexcited(f.x, f.P, np.stack([f.lower, f.upper]), f.points, e._p, e._u, e._c, f.R,
                       e._window[W_CALIBRATION:], e._speed[V_VARIANCE], e._x_eval,
                       e._jacobian, gated)
        held = held_wheels(e._c, e._p, e._u, f.x, e._window[W_CALIBRATION:], flagged)
        hold_flagged_wheels(held, f.x, gated)
        readings = discount_radius_slip(e._c, e._p, e._u, f.x, e.std, e._z[0],
                                        e._window[W_CALIBRATION:])
        measure_points_scaled(gated, e._p, e._u, normalised, e._vy_index, e._y,
                              e.stiffness_factors)
        restore_readings(e._u, readings)
        if e._bias_index >= 0:
            add_accel_bias(gated, e._bias_index, e._y)
        try:
            f.update(e._z, e._y)
            e.innovation_log_likelihood = known_speed_log_likelihood(
                f.innovation, f.innovation_covariance, e._speed_z[0], e._speed[V_VARIANCE])
            e._nis_mean[0] += (f.nis - e._nis_mean[0]) * e._c[C_DIVERGENCE_GAIN]
            learn_stiffness(e._c, e._stiffness, f.x, e._p, e._u, e._z)
            diverged = e._nis_mean[0] > e._c[C_DIVERGENCE_NIS_LIMIT]
        except (np.linalg.LinAlgError, ValueError):
            e.innovation_log_likelihood = math.nan
            diverged = True
        if diverged:  # restart from the prior
            f.P = e._p0
            f.x = e._x0
            e._nis_mean[0] = 0.0
            flags |= Status.FILTER_RESET
        covariance = f.P.copy()
        if hold_shape_floor(e._c, f.x, covariance, e._excitation_reference):
            f.P = covariance
        hold_floor(e, floor)
        flags |= assess_update(
            f.x, f.P, f.at_bound, e._p, e._u, e._c, f.R, e._x_eval, e._jacobian, e.std,
            e._excitation_reference,
        )
    report_shape_bias(e._c, f.x, f.P, e._excitation_reference, e.std)
    report_shape_reach(f.x, e._shape_reach, e.std)
    write_levels(f.x, e.std, e._load_weights, floor, e._axle_weights, e.levels)
    if flags & DISCARDS_LEARNT:  # inputs that may have taught it falsehoods
        e.discard_learnt()
    elif flags & Status.FILTER_RESET:
        e._relearning = True
    elif e._relearning and informed(flags):
        e._relearning = False
    if e._relearning:
        flags |= Status.RELEARNING
    e.status = int(flags)
    return e.status
