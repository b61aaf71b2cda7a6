"""One estimator step compiled whole: conditioning, time update, model at the points, update.

Each compiled call from Python costs about 60 ns an array argument, and a step calls five
kernels; run as one, the step costs a quarter less. The kernels are those the parts use on their
own (:func:`~mu_can.estimator.conditioning.condition_step`, the filter's
:func:`~mu_can.filters.compiled.predict` and :func:`~mu_can.filters.compiled.update`,
:func:`~mu_can.vehicle.kernels.measure_points_scaled`,
:func:`~mu_can.estimator.excitation.assess_update`), then the floor held, the levels
written and the shape's mid-range error and reach added to the reported stds
(:mod:`~mu_can.estimator.floor`, :mod:`~mu_can.estimator.levels`,
:func:`~mu_can.estimator.shape_error.report_shape_bias`,
:mod:`~mu_can.estimator.shape_reach`), called in the
same order on the same buffers, so the result is theirs bit for bit. A filter that fails or
diverges restarts from its prior inside the step too: a rare path that called a kernel from
Python would load it from the cache at its first use, inside some later loop period. Raising
on a failed time update stays with the caller.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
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
from mu_can.estimator.settings import (
    C_BIAS_INDEX,
    C_DIVERGENCE_GAIN,
    C_DIVERGENCE_NIS_LIMIT,
    C_NORMALISED,
    C_VY_INDEX,
)
from mu_can.estimator.shape_error import hold_shape_floor, report_shape_bias
from mu_can.estimator.shape_reach import hold_shape_reach, report_shape_reach
from mu_can.estimator.status import NO_UPDATE, NOT_EXCITED_ANY, Status
from mu_can.estimator.stiffness import K_SCALES, add_stiffness_uncertainty, learn_stiffness
from mu_can.estimator.vehicle_speed import V_VARIANCE
from mu_can.estimator.wheel_calibration import restore_readings
from mu_can.filters import compiled
from mu_can.filters._kernels import ROW_WHITENED, SLICE_PYY_FACTOR
from mu_can.filters.linalg import solve_lower_inplace
from mu_can.vehicle.kernels import S_SIZE, measure_points_scaled

_NO_UPDATE = int(NO_UPDATE)
_NOT_EXCITED_ANY = int(NOT_EXCITED_ANY)
_FILTER_RESET = int(Status.FILTER_RESET)
# inputs the floor may not rest on: missing, or judged possibly false
_UNTRUSTED = int(Status.INPUTS_STALE | Status.INPUTS_IMPLAUSIBLE)


@numba.njit(cache=True, nogil=True)
def known_speed_log_likelihood(
    nis: float,
    vectors: NDArray[np.float64],
    matrices: NDArray[np.float64],
    speed_jacobian: NDArray[np.float64],
    speed_variance: float,
    work: NDArray[np.float64],
) -> float:
    """ln N(nu; 0, S - var(v_x) J J^T) of the last update, up to its constant; NaN if that
    covariance is not positive definite.

    The update's S carries v_x's variance through J = dz / dv_x (``speed_jacobian``, (3,)),
    the same input for both tyre-model forms but not the same J: while v_x is bridged its
    variance grows far beyond its error, to keep the update off the slip, and that term
    alone would favour whichever form puts the tyres where force hangs least on slip. The
    forms are compared with v_x taken as known.

    The update's own factor L of S and whitened innovation w = L^-1 nu serve: with
    a = L^-1 J (written to ``work``, (3,)) and v = var(v_x), the matrix determinant lemma and
    Sherman-Morrison give ln det(S - v J J^T) = ln det S + ln(1 - v a'a) and
    nu' (S - v J J^T)^-1 nu = ``nis`` + v (a'w)^2 / (1 - v a'a).
    """
    factor = matrices[SLICE_PYY_FACTOR]
    whitened = vectors[ROW_WHITENED]
    m = work.shape[0]
    work[:] = speed_jacobian
    solve_lower_inplace(factor, work.reshape((m, 1)))
    aa = 0.0
    aw = 0.0
    log_det = 0.0
    for k in range(m):
        aa += work[k] * work[k]
        aw += work[k] * whitened[k]
        log_det += 2.0 * math.log(factor[k, k])
    shrink = 1.0 - speed_variance * aa
    if not shrink > 0.0:
        return math.nan
    return -0.5 * (nis + speed_variance * aw * aw / shrink + log_det + math.log(shrink))


@numba.njit(cache=True, nogil=True)
def estimate_step(
    t_s: float,
    signals: NDArray[np.float64],
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    ring: NDArray[np.float64],
    ring_t: NDArray[np.float64],
    window: NDArray[np.float64],
    speed: NDArray[np.float64],
    u: NDArray[np.float64],
    z: NDArray[np.float64],
    dx: NDArray[np.float64],
    speed_point: NDArray[np.float64],
    speed_z: NDArray[np.float64],
    y: NDArray[np.float64],
    x_eval: NDArray[np.float64],
    mu_jacobian: NDArray[np.float64],
    std: NDArray[np.float64],
    nis_mean: NDArray[np.float64],
    x_prior: NDArray[np.float64],
    covariance_prior: NDArray[np.float64],
    excitation_reference: NDArray[np.float64],
    floor_state: NDArray[np.float64],
    load_weights: NDArray[np.float64],
    axle_weights: NDArray[np.float64],
    floor_rows: NDArray[np.float64],
    floors: NDArray[np.float64],
    floor_dual: NDArray[np.float64],
    levels: NDArray[np.float64],
    kind: int,
    point_parameter: float,
    x: NDArray[np.float64],
    covariance: NDArray[np.float64],
    q: NDArray[np.float64],
    r_cov: NDArray[np.float64],
    variance_cap: NDArray[np.float64],
    bounds: NDArray[np.float64],
    at_bound: NDArray[np.bool_],
    factor: NDArray[np.float64],
    points: NDArray[np.float64],
    vectors: NDArray[np.float64],
    matrices: NDArray[np.float64],
    pxy_t: NDArray[np.float64],
    gain_t: NDArray[np.float64],
    weights: NDArray[np.float64],
    jacobian: NDArray[np.float64],
    square: NDArray[np.float64],
    stiffness: NDArray[np.float64],
    gated_points: NDArray[np.float64],
    shape_reach: NDArray[np.float64],
) -> tuple[int, float, float, int, int]:
    """Advance the estimate to ``t_s`` [s]; returns ``(flags, nis, log_likelihood, predicted,
    updated)``.

    The arguments from ``excitation_reference`` to ``levels`` are those of the excitation's
    reference (:func:`~mu_can.estimator.excitation.assess_update`), the floor
    (:func:`~mu_can.estimator.floor.mu_in_use`, :func:`~mu_can.estimator.floor.hold_above_floor`)
    and the levels (:func:`~mu_can.estimator.levels.write_levels`), which every step writes
    into ``levels``; those after them are the filter's ``kernel_state``, the learnt
    stiffness factors' buffer (:mod:`~mu_can.estimator.stiffness`) and
    ``gated_points``, the shape of its points, the model is evaluated at
    (:func:`~mu_can.estimator.excitation.gate_unexcited`: a wheel whose slips' worst case
    leaves it uninformed learns nothing from the step's measurements; nor does a wheel
    flagged WHEEL_RADIUS_MISMATCH, :mod:`~mu_can.estimator.flagged_wheels`), with each
    wheel's slip that its unlearnt radius could make taken off the readings it sees
    (:mod:`~mu_can.estimator.radius_slip`); the last,
    ``shape_reach``, the state of the highest truth the shape's misreading leaves open
    (:mod:`~mu_can.estimator.shape_reach`), held from step to step. ``flags`` are
    the step's status bits; ``nis`` and ``log_likelihood`` (:func:`known_speed_log_likelihood`)
    those of the measurement update, NaN without one;
    ``predicted`` and ``updated`` the statuses of the filter's time and measurement update,
    for its ``account_predict`` and ``account_update`` (``updated`` is 0 on a step without a
    measurement update). A negative ``predicted`` ends the step there. With FILTER_RESET among
    the flags the update failed (``updated`` < 0) or the running mean of the NIS, kept in
    ``nis_mean`` (1,), passed its limit (divergence): the filter then restarted from
    ``x_prior`` and ``covariance_prior``, and the step was assessed on the restarted filter.
    """
    flags = condition_step(c, p, t_s, signals, ring, ring_t, window, speed, x, u, z, r_cov, q,
                           dx, speed_point, speed_z, std)
    predicted = compiled.predict(kind, point_parameter, x, covariance, q, dx, variance_cap,
                                 bounds, at_bound, factor, points)
    if predicted < 0:
        return flags, math.nan, math.nan, predicted, 0
    trusted = not flags & _UNTRUSTED
    floor = mu_in_use(c, p, signals, trusted, floor_state, load_weights)
    hold_shape_reach(c, signals, trusted, shape_reach)
    if flags & _NO_UPDATE or sign_in_doubt(window):
        if hold_above_floor(floor, x, covariance, bounds, floor_rows, floors, floor_dual):
            compiled.redraw(kind, point_parameter, x, covariance, factor, points)
        for w in range(4):
            std[w] = math.sqrt(covariance[w, w])
        report_shape_bias(c, x, covariance, excitation_reference, std)
        report_shape_reach(x, shape_reach, std)
        write_levels(x, std, load_weights, floor, axle_weights, levels)
        return flags | _NOT_EXCITED_ANY, math.nan, math.nan, predicted, 0
    normalised = c[C_NORMALISED] != 0.0
    vy_index = int(c[C_VY_INDEX])
    bias_index = int(c[C_BIAS_INDEX])
    add_stiffness_uncertainty(c, stiffness, x, p, u, r_cov)
    flagged = isolate_flagged_wheels(c, p, u, x, window[W_CALIBRATION:],
                                     covariance)
    if flagged:
        compiled.redraw(kind, point_parameter, x, covariance, factor, points)
    gate_unexcited(x, covariance, bounds, points, p, u, c, r_cov, window[W_CALIBRATION:],
                   speed[V_VARIANCE], x_eval, mu_jacobian, gated_points)
    held = held_wheels(c, p, u, x, window[W_CALIBRATION:], flagged)
    hold_flagged_wheels(held, x, gated_points)
    readings = discount_radius_slip(c, p, u, x, std, z[0], window[W_CALIBRATION:])
    measure_points_scaled(gated_points, p, u, normalised, vy_index, y,
                          stiffness[K_SCALES : K_SCALES + S_SIZE])
    restore_readings(u, readings)
    if bias_index >= 0:
        add_accel_bias(gated_points, bias_index, y)
    nis, updated = compiled.update(kind, point_parameter, x, covariance, points, y, z, r_cov,
                                   bounds, at_bound, vectors, matrices, pxy_t, gain_t, weights,
                                   jacobian, square, factor)
    log_likelihood = math.nan
    if updated >= 0:
        log_likelihood = known_speed_log_likelihood(nis, vectors, matrices, speed_z[0],
                                                    speed[V_VARIANCE], speed_z[1])
        nis_mean[0] += (nis - nis_mean[0]) * c[C_DIVERGENCE_GAIN]
        learn_stiffness(c, stiffness, x, p, u, z)
    if updated < 0 or nis_mean[0] > c[C_DIVERGENCE_NIS_LIMIT]:
        # an estimate that cannot be trusted restarts from the prior, and says so; the prior
        # was checked positive definite at construction, so its redraw cannot fail
        x[:] = x_prior
        covariance[:, :] = covariance_prior
        compiled.redraw(kind, point_parameter, x, covariance, factor, points)
        nis_mean[0] = 0.0
        flags |= _FILTER_RESET
    # the shape's floor first: the physics floor's projection must see the wider covariance
    shape_held = hold_shape_floor(c, x, covariance, excitation_reference)
    if hold_above_floor(floor, x, covariance, bounds, floor_rows, floors, floor_dual) or shape_held:
        compiled.redraw(kind, point_parameter, x, covariance, factor, points)
    flags |= assess_update(x, covariance, at_bound, p, u, c, r_cov, x_eval, mu_jacobian, std,
                           excitation_reference)
    report_shape_bias(c, x, covariance, excitation_reference, std)
    report_shape_reach(x, shape_reach, std)
    write_levels(x, std, load_weights, floor, axle_weights, levels)
    return flags, nis, log_likelihood, predicted, updated
