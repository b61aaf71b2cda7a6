"""Many steps of one estimator in one compiled call: replay's path through a recorded drive.

A step called from Python costs its compiled work plus about 60 ns an array argument and
the few lines :meth:`MuEstimator.step <mu_can.estimator.mu_estimator.MuEstimator.step>`
runs after it; replay knows its inputs for many steps ahead, so :func:`estimate_steps`
runs :func:`~mu_can.estimator.step.estimate_step` over a run of them, with those lines of
Python in the ordinary case, and writes each step's estimate into a row. A step whose
filter reports repairs or a failure, restarts v_y, or discards what was learnt stops the
run there: the caller finishes that step with the Python code the daemon runs, and calls
again after it. The rows are thus what stepping one by one gives, bit for bit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.levels import L_SIZE
from mu_can.estimator.status import DISCARDS_LEARNT, NO_UPDATE, NOT_EXCITED_ANY, Status
from mu_can.estimator.step import estimate_step

ROW_MU = 0
ROW_STD = 4
ROW_LEVELS = 8
ROW_SIZE = ROW_LEVELS + L_SIZE
"""A step's row: mu (4), std (4), then the levels in the slots of
:mod:`~mu_can.estimator.levels`, the estimate table's order."""

# The run's own state between calls, in ``carried`` (int64): the last step's status bits and
# whether nothing learnt is held yet (MuEstimator's ``status`` and ``_relearning``).
CARRIED_STATUS = 0
CARRIED_RELEARNING = 1
CARRIED_SIZE = 2
# ``results`` (float64): the filter's last NIS, and the stopping step's raw results.
RESULT_NIS = 0
RESULT_FLAGS = 1
RESULT_STEP_NIS = 2
RESULT_LOG_LIKELIHOOD = 3
RESULT_PREDICTED = 4
RESULT_UPDATED = 5
RESULT_SIZE = 6

_NO_UPDATE = int(NO_UPDATE)
_NOT_EXCITED_ANY = int(NOT_EXCITED_ANY)
_DISCARDS_LEARNT = int(DISCARDS_LEARNT)
_LOW_SPEED = int(Status.LOW_SPEED)
_FILTER_RESET = int(Status.FILTER_RESET)
_RELEARNING = int(Status.RELEARNING)


@numba.njit(cache=True, nogil=True)
def settle_status(flags: int, relearning: bool) -> int:
    """The status bits of a step whose compiled step returned ``flags``, RELEARNING among
    them while nothing learnt is held: set by a restart or a discard of what was learnt
    (``relearning`` is the last step's state), cleared by the first step that informs some
    wheel. Both the daemon's steps and the runs of :func:`estimate_steps` end here."""
    if flags & (_DISCARDS_LEARNT | _FILTER_RESET):
        relearning = True
    elif relearning and not flags & _NO_UPDATE and flags & _NOT_EXCITED_ANY != _NOT_EXCITED_ANY:
        relearning = False
    if relearning:
        return flags | _RELEARNING
    return flags


@numba.njit(cache=True, nogil=True)
def estimate_steps(
    start: int,
    t_s: NDArray[np.float64],
    signals: NDArray[np.float64],
    vy_index: int,
    carried: NDArray[np.int64],
    results: NDArray[np.float64],
    statuses: NDArray[np.int64],
    log_likelihoods: NDArray[np.float64],
    rows: NDArray[np.float64],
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
) -> int:
    """Step from index ``start`` through the steps at ``t_s`` [s] (the estimator's clock)
    with the inputs ``signals`` (n, N_SIGNALS); return the index the run stopped at.

    The arguments from ``c`` on are those of :func:`~mu_can.estimator.step.estimate_step`
    after its time and inputs; ``vy_index`` is the v_y state's index (-1: none).
    ``carried`` (:data:`CARRIED_SIZE`,) holds the status and the relearning flag from step
    to step and call to call; ``results[RESULT_NIS]`` the filter's last NIS. Each ordinary
    step ``k`` leaves its status bits in ``statuses[k]``, its known-speed log-likelihood in
    ``log_likelihoods[k]`` and its estimate in ``rows[k]`` (:data:`ROW_SIZE`). A step that is
    not ordinary stops the run, its index returned, with its raw results in ``results``
    from :data:`RESULT_FLAGS` on, for the caller to finish; ``len(t_s)`` if none did.
    """
    status = carried[CARRIED_STATUS]
    relearning = carried[CARRIED_RELEARNING] != 0
    for k in range(start, t_s.shape[0]):
        flags, nis, log_likelihood, predicted, updated = estimate_step(
            t_s[k], signals[k], c, p, ring, ring_t, window, speed, u, z, dx, speed_point,
            speed_z, y, x_eval, mu_jacobian, std, nis_mean, x_prior, covariance_prior,
            excitation_reference, floor_state, load_weights, axle_weights, floor_rows, floors,
            floor_dual, levels, kind, point_parameter, x, covariance, q, r_cov, variance_cap,
            bounds, at_bound, factor, points, vectors, matrices, pxy_t, gain_t, weights,
            jacobian, square, stiffness, gated_points, shape_reach,
        )
        no_update = flags & _NO_UPDATE != 0
        if (predicted != 0 or (not no_update and updated > 0) or flags & _DISCARDS_LEARNT
                or (no_update and flags & _LOW_SPEED and not status & _LOW_SPEED
                    and vy_index >= 0)):
            carried[CARRIED_STATUS] = status
            carried[CARRIED_RELEARNING] = relearning
            results[RESULT_FLAGS] = flags
            results[RESULT_STEP_NIS] = nis
            results[RESULT_LOG_LIKELIHOOD] = log_likelihood
            results[RESULT_PREDICTED] = predicted
            results[RESULT_UPDATED] = updated
            return k
        if not no_update and updated == 0:
            results[RESULT_NIS] = nis
        flags = settle_status(flags, relearning)
        relearning = flags & _RELEARNING != 0
        status = flags
        statuses[k] = flags
        log_likelihoods[k] = log_likelihood
        row = rows[k]
        for w in range(4):
            row[ROW_MU + w] = x[w]
            row[ROW_STD + w] = std[w]
        for slot in range(L_SIZE):
            row[ROW_LEVELS + slot] = levels[slot]
    carried[CARRIED_STATUS] = status
    carried[CARRIED_RELEARNING] = relearning
    return int(t_s.shape[0])
