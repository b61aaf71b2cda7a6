"""The estimator core: one ``step(t_ns, signals)`` per loop period, no I/O, no allocation."""

from __future__ import annotations

import math
from typing import cast

import numpy as np
from numpy.typing import NDArray

from mu_can.estimator.conditioning import (
    W_AX_OFFSET,
    W_AX_OFFSET_SAMPLES,
    W_SIZE,
    W_SLOPE,
    W_YAW_OFFSET,
    W_YAW_OFFSET_SAMPLES,
)
from mu_can.estimator.floor import initial_floor_state
from mu_can.estimator.levels import L_MU_IN_USE, L_SIZE, axle_weights, write_levels
from mu_can.estimator.road_slope import R_BANK, R_GRADE, R_GRADE_VAR
from mu_can.estimator.settings import (
    C_NORMALISED,
    C_SHAPE_ERROR_SHARE,
    C_STIFFNESS_BOUND,
    C_STIFFNESS_VAR,
    EstimatorSettings,
    pack_settings,
)
from mu_can.estimator.shape_reach import initial_shape_reach
from mu_can.estimator.signals import N_SIGNALS
from mu_can.estimator.status import (
    DISCARDS_LEARNT,
    NO_UPDATE,
    NOT_EXCITED_ANY,
    Status,
)
from mu_can.estimator.step import estimate_step
from mu_can.estimator.step_runs import (
    CARRIED_RELEARNING,
    CARRIED_SIZE,
    CARRIED_STATUS,
    RESULT_FLAGS,
    RESULT_LOG_LIKELIHOOD,
    RESULT_NIS,
    RESULT_PREDICTED,
    RESULT_SIZE,
    RESULT_STEP_NIS,
    RESULT_UPDATED,
    ROW_LEVELS,
    ROW_MU,
    ROW_STD,
    estimate_steps,
    settle_status,
)
from mu_can.estimator.stiffness import K_SCALES, initial_stiffness, stiffness_buffer_size
from mu_can.estimator.vehicle_speed import V_SPEED, initial_speed_state
from mu_can.filters import (
    CubatureKalmanFilter,
    ExtendedKalmanFilter,
    UnscentedKalmanFilter,
    compiled,
)
from mu_can.vehicle.kernels import (
    S_SIZE,
    U_SIZE,
    U_VY,
    mu_sensitivity_scaled,
    vertical_loads,
)
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters, pack_parameters

STIFFNESS_BOUND_SIGMA = 2.5
"""Bound of each learnt log-stiffness factor in prior sigmas: beyond it, the data speak of
some force the model lacks (drag, a slipping speed reference), not of the tyre."""
_NO_UPDATE = int(NO_UPDATE)
_LOW_SPEED = int(Status.LOW_SPEED)
_DISCARDS_LEARNT = int(DISCARDS_LEARNT)
_RELEARNING = int(Status.RELEARNING)

Filter = CubatureKalmanFilter | UnscentedKalmanFilter | ExtendedKalmanFilter


class MuEstimator:
    """Per-wheel tyre-road adhesion estimator (Ji & Wu, with the ERRATA applied).

    The state is x = (mu_FL, mu_FR, mu_RL, mu_RR, v_y, b_ax, b_ay) — v_y only while
    ``settings.estimate_lateral_velocity``, the acceleration biases only while
    ``settings.estimate_accel_bias`` — with a random-walk process model (eq. 11) and the
    measurement z = (a_x, a_y, r') of the 3-DOF body model driven by Dugoff tyre forces, or
    the tyre's tabulated ones (eqs. 1-10, 12), plus the biases on a_x and a_y. The biases
    take up what the model does not explain at steady state (sensor offset, body roll,
    unconfigured drag), which the mu states would otherwise absorb by drifting low. Every call of
    :meth:`step` writes its results in place:

    - ``mu`` (4,): the estimate per wheel (a view of the filter state),
    - ``std`` (4,): its one-sigma uncertainty,
    - ``levels`` (:data:`~mu_can.estimator.levels.L_SIZE`,): the front and rear axles' and
      the road's mu, their stds, and ``mu_in_use``, the floor every estimate is held to
      (:mod:`~mu_can.estimator.levels`, :mod:`~mu_can.estimator.floor`), in the slots
      ``L_*``,
    - ``status``: the :class:`~mu_can.estimator.status.Status` bits of the step (RELEARNING
      from the start, a restart or :meth:`discard_learnt` until a step informs a wheel),
    - ``vx_mps``, ``vy_mps``: the speeds the model used,
    - ``yaw_rate_offset_radps``: the yaw-rate sensor's offset, learnt while driving straight,
    - ``accel_x_offset_mps2``: the a_x offset of the v_x integration, learnt likewise,
    - ``innovation_log_likelihood``: ln N(nu; 0, S) of the step's update with v_x taken as
      known (:func:`~mu_can.estimator.step.known_speed_log_likelihood`), up to its constant.

    Parameters
    ----------
    vehicle, tyre
        Physical parameters of the car.
    settings
        Filter method, tyre-model form (exact or normalised) and tuning.
    rate_hz
        The rate at which :meth:`step` will be called [Hz].
    """

    def __init__(
        self,
        vehicle: VehicleParameters,
        tyre: TyreParameters,
        settings: EstimatorSettings | None = None,
        rate_hz: float = 100.0,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, not {rate_hz!r}")
        self.settings = settings = settings or EstimatorSettings()
        if settings.model == "auto":
            raise ValueError(
                "model auto runs both tyre-model forms: build it with make_estimator() or "
                "MultipleModelEstimator"
            )
        self.rate_hz = rate_hz
        self._p = pack_parameters(vehicle, tyre)
        self._c = pack_settings(settings, rate_hz, vehicle.driven_axle)
        # the configured stiffnesses are a prior: a factor on each, per axle, is learnt beside
        # the filter (:mod:`~mu_can.estimator.stiffness`), within 2.5 sigma of the prior
        stiffness_log_std = math.log1p(tyre.stiffness_prior_std)
        self._c[C_STIFFNESS_VAR] = stiffness_log_std**2
        self._c[C_STIFFNESS_BOUND] = STIFFNESS_BOUND_SIGMA * stiffness_log_std
        self._c[C_SHAPE_ERROR_SHARE] = tyre.shape_error_prior
        n = settings.n_states
        self._stiffness = np.zeros(stiffness_buffer_size(n))
        initial_stiffness(self._c, self._stiffness)
        self.stiffness_factors: NDArray[np.float64] = self._stiffness[K_SCALES : K_SCALES + S_SIZE]
        """The learnt factors on the configured stiffnesses per load (slots
        :data:`~mu_can.vehicle.kernels.S_LONGITUDINAL` front, rear, then
        :data:`~mu_can.vehicle.kernels.S_CORNERING`), a view into the step's buffer."""
        self._vy_index = settings.vy_index
        self._bias_index = settings.bias_index

        n_window = settings.window_length(rate_hz)
        self._ring = np.full((n_window, N_SIGNALS), np.nan)
        self._ring_t = np.zeros(n_window)
        self._window = np.zeros(W_SIZE)
        self._speed = initial_speed_state()
        self._u = np.zeros(U_SIZE)
        self._z = np.zeros(3)
        self._dx = np.zeros(n)
        self._jacobian = np.zeros((3, 4))
        self._x_eval = np.zeros(n)
        self._speed_point = np.zeros((2, n))
        self._speed_z = np.zeros((2, 3))

        x0 = np.full(n, settings.mu_initial)
        p0_diag = np.full(n, settings.mu_initial_std**2)
        lower = np.full(n, settings.mu_min)
        upper = np.full(n, settings.mu_max)
        unbounded = slice(4, n)
        x0[unbounded] = 0.0
        lower[unbounded], upper[unbounded] = -np.inf, np.inf
        if self._vy_index >= 0:
            p0_diag[self._vy_index] = settings.vy_initial_std_mps**2
        if self._bias_index >= 0:
            p0_diag[self._bias_index : self._bias_index + 2] = (
                settings.accel_bias_initial_std_mps2**2
            )
        self._p0 = np.diag(p0_diag)
        self._x0 = x0
        self.filter = self._make_filter(x0, self._p0, lower, upper, p0_diag, tyre.has_curves)
        self._y = np.zeros((self.filter.n_points, 3))
        # the filter's points with the wheels not excited at their reference held there
        self._gated_points = np.zeros_like(self.filter.points)

        self.mu: NDArray[np.float64] = self.filter.x[:4]
        self.std = np.sqrt(p0_diag[:4])
        # the mu excitation is judged at: from zero, the first update lifts it to mu + std
        self._excitation_reference = np.zeros(4)
        # how high the truth may lie over an estimate the tyre's shape read low
        self._shape_reach = initial_shape_reach()
        self._floor_state = initial_floor_state()
        self._load_weights = np.array(vertical_loads(self._p, 0.0, 0.0))
        self._load_weights /= self._load_weights.sum()
        self._axle_weights = axle_weights()
        self._floor_rows = np.zeros((4, n))
        self._floor_rows[:, :4] = np.eye(4)
        self._floors = np.zeros(4)
        self._floor_dual = np.zeros(4)
        self.levels = np.zeros(L_SIZE)
        write_levels(x0, self.std, self._load_weights, 0.0, self._axle_weights, self.levels)
        self._levels0 = self.levels.copy()
        self.status = int(Status.WARMING_UP | NOT_EXCITED_ANY | Status.RELEARNING)
        # nothing learnt from the road yet: RELEARNING until some wheel is excited
        self._relearning = True
        # running mean of the NIS, the innovation consistency test of divergence
        self._nis_mean = np.zeros(1)
        self._t0_ns: int | None = None
        # bound once, unchecked: the buffers below are of the types the step was built for
        self._estimate_step = estimate_step.unchecked
        self._estimate_steps = estimate_steps.unchecked
        self._settle_status = settle_status.unchecked
        self._carried = np.zeros(CARRIED_SIZE, dtype=np.int64)
        self._results = np.zeros(RESULT_SIZE)
        self._log_likelihoods = np.zeros(0)
        # estimate_step's arguments after the step's time and inputs, all written in place
        self._step_state = (
            self._c, self._p, self._ring, self._ring_t, self._window, self._speed, self._u,
            self._z, self._dx, self._speed_point, self._speed_z, self._y, self._x_eval,
            self._jacobian, self.std, self._nis_mean, self._x0, self._p0,
            self._excitation_reference, self._floor_state, self._load_weights,
            self._axle_weights, self._floor_rows, self._floors, self._floor_dual, self.levels,
            *self.filter.kernel_state, self._stiffness, self._gated_points, self._shape_reach,
        )
        # what discard_learnt restores, in place: the step's own restart, without allocating
        state = dict(zip(compiled.KERNEL_STATE_FIELDS, self.filter.kernel_state, strict=True))
        self._restart = cast(
            tuple[int, float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                  NDArray[np.float64]],
            tuple(state[name] for name in ("kind", "point_parameter", "x", "P", "factor",
                                           "points")),
        )
        self._speed0 = self._speed.copy()
        self._std0 = self.std.copy()
        self.innovation_log_likelihood = math.nan
        """ln N(nu; 0, S) of the last step's measurement update with v_x taken as known, up
        to its constant; NaN after a step without one."""

    def _make_filter(
        self,
        x0: NDArray[np.float64],
        p0: NDArray[np.float64],
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        variance_cap: NDArray[np.float64],
        shape_known: bool,
    ) -> Filter:
        s = self.settings
        q = np.eye(x0.shape[0]) * 1e-12
        r = np.eye(3)
        if s.method == "ckf":
            # h at the mean where the force shape is the tyre's own. On Dugoff's shape the
            # points' mean stays: Dugoff reads mu low below the limit (shape_error), an error
            # the filter's gain is not told of, and the mean's term against the concave force
            # near the limit offsets it (docs/accuracy.md).
            return CubatureKalmanFilter(
                x0, p0, q, r, lower=lower, upper=upper, variance_cap=variance_cap,
                predict_at_mean=shape_known,
            )
        if s.method == "ukf":
            return UnscentedKalmanFilter(
                x0, p0, q, r, alpha=s.ukf_alpha, beta=s.ukf_beta, kappa=s.ukf_kappa,
                lower=lower, upper=upper, variance_cap=variance_cap,
            )
        return ExtendedKalmanFilter(
            x0, p0, q, r, lower=lower, upper=upper, variance_cap=variance_cap
        )

    @property
    def vx_mps(self) -> float:
        """Vehicle speed over ground used by the model in the last step [m/s]."""
        return float(self._speed[V_SPEED])

    @property
    def vy_mps(self) -> float:
        """Lateral speed of the CG used by the model in the last step [m/s]."""
        if self._vy_index >= 0:
            return float(self.filter.x[self._vy_index])
        return float(self._u[U_VY])

    @property
    def yaw_rate_offset_radps(self) -> float:
        """Offset of the yaw-rate sensor learnt on straight running, taken off its reading
        [rad/s]."""
        return float(self._window[W_YAW_OFFSET])

    @property
    def accel_x_offset_mps2(self) -> float:
        """Offset of a_x against the free-rolling wheels' v_x' (the sensor's plus the road
        grade's), learnt on straight unbraked running and taken off the v_x integration
        [m/s^2]."""
        return float(self._window[W_AX_OFFSET])

    @property
    def road_slope_mps2(self) -> tuple[float, float]:
        """The road's grade and bank as the accelerometers feel them, (g sin(theta), g sin(phi)
        cos(theta)) with the sensors' offsets [m/s^2] (:mod:`~mu_can.estimator.road_slope`)."""
        slope = self._window[W_SLOPE:]
        return (float(self._window[W_AX_OFFSET] + slope[R_GRADE]), float(slope[R_BANK]))

    def measurement_sensitivity(
        self, mu: NDArray[np.float64], jacobian_out: NDArray[np.float64]
    ) -> None:
        """d(a_x, a_y, yaw acceleration) / d mu_i of the last step's measurement model at the
        wheels' ``mu`` (4,), the other states at the estimate, into ``jacobian_out`` (3, 4).

        With the step's measurement covariance ``filter.R``, what that step could tell any
        estimator about each wheel: the Fisher information H^T R^-1 H (observability
        analyses). Not part of the step; allocates nothing.
        """
        x = self._x_eval
        x[:] = self.filter.x
        x[:4] = mu
        mu_sensitivity_scaled(x, self._p, self._u, self._c[C_NORMALISED] != 0.0,
                              self._vy_index, jacobian_out, self.stiffness_factors)

    def step(self, t_ns: int, signals: NDArray[np.float64]) -> int:
        """Advance the estimate to time ``t_ns`` with the inputs of this step.

        Parameters
        ----------
        t_ns
            Time of the step [ns] on any monotonic clock (the log's, the loop's).
        signals
            (N_SIGNALS,) inputs in SI units, slots :class:`~mu_can.estimator.signals.Signal`,
            NaN where an input is stale or missing.

        Returns
        -------
        int
            The status bits of the step, also left in ``status``.
        """
        if self._t0_ns is None:
            self._t0_ns = t_ns
        return self._finish_step(*self._estimate_step((t_ns - self._t0_ns) * 1e-9, signals,
                                                      *self._step_state))

    def run_steps(
        self,
        t_ns: NDArray[np.int64],
        signals: NDArray[np.float64],
        statuses: NDArray[np.int64],
        rows: NDArray[np.float64],
        log_likelihoods: NDArray[np.float64] | None = None,
    ) -> None:
        """:meth:`step` at each of the times ``t_ns`` (n,) [ns] with the inputs ``signals``
        (n, N_SIGNALS), bit for bit, in few compiled calls
        (:func:`~mu_can.estimator.step_runs.estimate_steps`).

        Each step's status bits go to ``statuses`` (n,), its ``mu``, ``std`` and ``levels``
        to ``rows`` (n, :data:`~mu_can.estimator.step_runs.ROW_SIZE`), its
        ``innovation_log_likelihood`` to ``log_likelihoods`` (n,) if given; the attributes
        are those of the last step.
        """
        n = t_ns.shape[0]
        if n == 0:
            return
        if log_likelihoods is None:
            if self._log_likelihoods.shape[0] < n:
                self._log_likelihoods = np.zeros(n)
            log_likelihoods = self._log_likelihoods[:n]
        if self._t0_ns is None:
            self._t0_ns = int(t_ns[0])
        t_s = (t_ns - self._t0_ns) * 1e-9
        carried = self._carried
        results = self._results
        carried[CARRIED_STATUS] = self.status
        carried[CARRIED_RELEARNING] = self._relearning
        results[RESULT_NIS] = self.filter.nis
        k = 0
        while k < n:
            k = self._estimate_steps(k, t_s, signals, self._vy_index, carried, results,
                                     statuses, log_likelihoods, rows, *self._step_state)
            self.status = int(carried[CARRIED_STATUS])
            self._relearning = bool(carried[CARRIED_RELEARNING])
            self.filter.nis = float(results[RESULT_NIS])
            if k == n:
                self.innovation_log_likelihood = float(log_likelihoods[n - 1])
                break
            # a step the run leaves to Python: finished as step() finishes it
            statuses[k] = self._finish_step(
                int(results[RESULT_FLAGS]), float(results[RESULT_STEP_NIS]),
                float(results[RESULT_LOG_LIKELIHOOD]), int(results[RESULT_PREDICTED]),
                int(results[RESULT_UPDATED]))
            log_likelihoods[k] = self.innovation_log_likelihood
            row = rows[k]
            row[ROW_MU : ROW_MU + 4] = self.mu
            row[ROW_STD : ROW_STD + 4] = self.std
            row[ROW_LEVELS:] = self.levels
            carried[CARRIED_STATUS] = self.status
            carried[CARRIED_RELEARNING] = self._relearning
            results[RESULT_NIS] = self.filter.nis
            k += 1

    def _finish_step(self, flags: int, nis: float, log_likelihood: float, predicted: int,
                     updated: int) -> int:
        """What :meth:`step` does with the compiled step's results; the status bits."""
        self.innovation_log_likelihood = log_likelihood
        f = self.filter
        f.account_predict(predicted)  # raises on a failed time update, as predict() does
        if not flags & _NO_UPDATE:
            if updated >= 0:  # a failed update changed nothing the filter keeps count of
                f.account_update(nis, updated)
        elif flags & _LOW_SPEED and not self.status & _LOW_SPEED and self._vy_index >= 0:
            self._reset_lateral_velocity()
        if flags & _DISCARDS_LEARNT:
            self.discard_learnt()
        flags = self._settle_status(flags, self._relearning)
        self._relearning = flags & _RELEARNING != 0
        self.status = flags
        return flags

    def discard_learnt(self) -> None:
        """Forget what the inputs taught: the state and its covariance back to the prior, the
        learnt yaw-rate and a_x offsets, the v_x observer; RELEARNING until a wheel is
        excited again.

        The learnt stiffness factors go back to the configured stiffnesses too. For inputs
        that may have been false (an E2E integrity event, implausible sensors):
        a biased yaw rate drives the mu states to a bound with a small std, forged frames
        anything at all, and the offsets and v_x take up the same error. Kept: the input
        window and the plausibility check's running means, which judge the inputs to come.
        """
        kind, point_parameter, x, covariance, factor, points = self._restart
        x[:] = self._x0
        covariance[:, :] = self._p0
        # the prior was checked positive definite at construction: its redraw cannot fail
        compiled.redraw(kind, point_parameter, x, covariance, factor, points)
        self._nis_mean[0] = 0.0
        for slot in (W_YAW_OFFSET, W_YAW_OFFSET_SAMPLES, W_AX_OFFSET, W_AX_OFFSET_SAMPLES,
                     W_SLOPE + R_GRADE_VAR):  # the slopes start again from their prior
            self._window[slot] = 0.0
        self._speed[:] = self._speed0
        initial_stiffness(self._c, self._stiffness)
        self.std[:] = self._std0
        self.levels[:L_MU_IN_USE] = self._levels0[:L_MU_IN_USE]
        self._relearning = True
        self.status |= _RELEARNING

    def _reset_lateral_velocity(self) -> None:
        """On entering standstill or creep, where v_y is 0: restart its state from the prior."""
        f = self.filter
        i = self._vy_index
        x = f.x.copy()
        x[i] = 0.0
        covariance = f.P.copy()
        covariance[i, :] = covariance[:, i] = 0.0
        covariance[i, i] = self._p0[i, i]
        f.x = x
        f.P = covariance
