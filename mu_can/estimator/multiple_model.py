"""Both tyre-model forms side by side, weighed by how well each explains the tyre near its limit.

Whether the whole force curve scales with mu (the normalised form, eq. 4) or only its peak
does (the exact form) is a property of tyre and road the car cannot be told in advance.
Under the wrong form the estimate is biased by tens of percent; the two forms differ in what
they predict only where a tyre is near its limit, and there the measurements tell them apart.
A multiple-model estimator (Magill's adaptive estimator, with two models) runs one
:class:`~mu_can.estimator.mu_estimator.MuEstimator` per form on the same inputs and banks
the log-likelihood ratio of their innovations, ln N(nu_n; 0, S_n) - ln N(nu_e; 0, S_e), on
the steps where the exact form counts some tyre as excited. Elsewhere it banks nothing: at
low slip the normalised form's mu rests on the stiffness alone, and the noise in the slip
biases that fit (errors in variables), so its likelihood there is no evidence. Both
likelihoods take v_x as known
(:func:`~mu_can.estimator.step.known_speed_log_likelihood`): its variance, grown while
v_x is bridged, would otherwise favour the form whose tyres need the slip least.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.levels import L_MU_IN_USE, L_SIZE, N_LEVELS
from mu_can.estimator.mu_estimator import MuEstimator
from mu_can.estimator.settings import EstimatorSettings
from mu_can.estimator.status import DISCARDS_LEARNT, NO_UPDATE, NOT_EXCITED_ANY, Status
from mu_can.estimator.step_runs import ROW_LEVELS, ROW_MU, ROW_SIZE, ROW_STD
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters

_FILTER_RESET = int(Status.FILTER_RESET)
# a step that updated neither form, or restarted one, is no evidence either way
_NO_EVIDENCE = int(NO_UPDATE) | _FILTER_RESET
_NOT_EXCITED_ANY = int(NOT_EXCITED_ANY)
_DISCARDS_LEARNT = int(DISCARDS_LEARNT)


@numba.njit(cache=True, nogil=True)
def mix_estimates(
    weight: float,
    mu_a: NDArray[np.float64],
    std_a: NDArray[np.float64],
    mu_b: NDArray[np.float64],
    std_b: NDArray[np.float64],
    mu_out: NDArray[np.float64],
    std_out: NDArray[np.float64],
) -> None:
    """Mean and std of the mixture (1 - weight) N(mu_a, std_a^2) + weight N(mu_b, std_b^2),
    per wheel: the spread between the two means is part of the uncertainty."""
    for w in range(mu_out.shape[0]):
        mean = (1.0 - weight) * mu_a[w] + weight * mu_b[w]
        da = mu_a[w] - mean
        db = mu_b[w] - mean
        variance = ((1.0 - weight) * (std_a[w] ** 2 + da * da)
                    + weight * (std_b[w] ** 2 + db * db))
        mu_out[w] = mean
        std_out[w] = math.sqrt(variance)


@numba.njit(cache=True, nogil=True)
def mix_forms(
    weight: float,
    mu_a: NDArray[np.float64],
    std_a: NDArray[np.float64],
    levels_a: NDArray[np.float64],
    mu_b: NDArray[np.float64],
    std_b: NDArray[np.float64],
    levels_b: NDArray[np.float64],
    mu_out: NDArray[np.float64],
    std_out: NDArray[np.float64],
    levels_out: NDArray[np.float64],
) -> None:
    """The forms' estimates (a: exact, b: normalised) mixed with the normalised form's
    probability ``weight``: mu and std per wheel, each axle's and the road's levels
    (:mod:`~mu_can.estimator.levels`), and the floor both forms share (the same inputs give
    both the same)."""
    mix_estimates(weight, mu_a, std_a, mu_b, std_b, mu_out, std_out)
    mix_estimates(weight, levels_a[:N_LEVELS], levels_a[N_LEVELS:L_MU_IN_USE],
                  levels_b[:N_LEVELS], levels_b[N_LEVELS:L_MU_IN_USE], levels_out[:N_LEVELS],
                  levels_out[N_LEVELS:L_MU_IN_USE])
    levels_out[L_MU_IN_USE] = levels_a[L_MU_IN_USE]


@numba.njit(cache=True, nogil=True)
def weigh_forms(
    prior_log_odds: float,
    limit: float,
    prior_probability: float,
    evidence: NDArray[np.float64],
    exact_status: int,
    exact_log_likelihood: float,
    normalised_status: int,
    normalised_log_likelihood: float,
) -> int:
    """Bank a step's evidence between the forms, from their statuses and known-speed
    log-likelihoods, into ``evidence`` (2,): the banked evidence and the normalised form's
    probability, from step to step. Return the mixture's status bits: the likelier form's,
    and a restart of either form, which is worth knowing."""
    either = exact_status | normalised_status
    if either & _DISCARDS_LEARNT:
        # banked on inputs that were false, as the forms' states
        evidence[0] = 0.0
        evidence[1] = prior_probability
    if not either & _NO_EVIDENCE and exact_status & _NOT_EXCITED_ANY != _NOT_EXCITED_ANY:
        gain = normalised_log_likelihood - exact_log_likelihood
        if math.isfinite(gain):  # NaN where a likelihood's covariance was not PD
            evidence[0] = min(max(evidence[0] + gain, -limit), limit)
            evidence[1] = 1.0 / (1.0 + math.exp(prior_log_odds - evidence[0]))
    likely_status = exact_status if evidence[1] < 0.5 else normalised_status
    return likely_status | either & _FILTER_RESET


@numba.njit(cache=True, nogil=True)
def combine_forms(
    prior_log_odds: float,
    limit: float,
    prior_probability: float,
    evidence: NDArray[np.float64],
    exact_statuses: NDArray[np.int64],
    exact_log_likelihoods: NDArray[np.float64],
    exact_rows: NDArray[np.float64],
    normalised_statuses: NDArray[np.int64],
    normalised_log_likelihoods: NDArray[np.float64],
    normalised_rows: NDArray[np.float64],
    statuses: NDArray[np.int64],
    rows: NDArray[np.float64],
) -> None:
    """What :meth:`MultipleModelEstimator.step` does after its forms' steps, over a run of
    steps: the forms' statuses, log-likelihoods and rows
    (:data:`~mu_can.estimator.step_runs.ROW_SIZE`) in, the mixture's into ``statuses`` and
    ``rows``; ``evidence`` as :func:`weigh_forms` keeps it."""
    for k in range(statuses.shape[0]):
        statuses[k] = weigh_forms(prior_log_odds, limit, prior_probability, evidence,
                                  exact_statuses[k], exact_log_likelihoods[k],
                                  normalised_statuses[k], normalised_log_likelihoods[k])
        a = exact_rows[k]
        b = normalised_rows[k]
        out = rows[k]
        mix_forms(evidence[1], a[ROW_MU:ROW_STD], a[ROW_STD:ROW_LEVELS], a[ROW_LEVELS:],
                  b[ROW_MU:ROW_STD], b[ROW_STD:ROW_LEVELS], b[ROW_LEVELS:],
                  out[ROW_MU:ROW_STD], out[ROW_STD:ROW_LEVELS], out[ROW_LEVELS:])


class MultipleModelEstimator:
    """The exact and the normalised tyre-model form side by side (module docstring).

    Same interface as :class:`~mu_can.estimator.mu_estimator.MuEstimator`: each
    :meth:`step` writes ``mu`` and ``std`` (the mixture of the two forms' estimates by
    their probabilities), ``levels`` (each axle's and the road's mixed likewise, mixture
    mean and mixture std, and the floor both forms share), ``status`` (that of the more
    probable form) and ``normalised_probability``. The prior favours the exact form, the
    physical case, by ``settings.form_prior_log_odds``; the banked evidence is bounded by
    ``settings.form_evidence_limit``.
    """

    def __init__(
        self,
        vehicle: VehicleParameters,
        tyre: TyreParameters,
        settings: EstimatorSettings | None = None,
        rate_hz: float = 100.0,
    ) -> None:
        self.settings = settings = settings or EstimatorSettings(model="auto")
        if settings.model != "auto":
            raise ValueError(f"MultipleModelEstimator runs model auto, not {settings.model!r}")
        self.rate_hz = rate_hz
        self.exact = MuEstimator(vehicle, tyre, dataclasses.replace(settings, model="exact"),
                                 rate_hz)
        self.normalised = MuEstimator(
            vehicle, tyre, dataclasses.replace(settings, model="normalised"), rate_hz
        )
        self._prior = settings.form_prior_log_odds
        self._limit = settings.form_evidence_limit
        self._prior_probability = 1.0 / (1.0 + math.exp(self._prior))
        # the banked evidence and the normalised form's probability (weigh_forms)
        self._evidence = np.array([0.0, self._prior_probability])
        self.mu = np.empty(4)
        self.std = np.empty(4)
        self.levels = np.empty(L_SIZE)
        # bound once, unchecked: the forms' mu, std and levels and these are the kernels'
        # types (1-D contiguous float64)
        self._mix_forms = mix_forms.unchecked
        self._weigh_forms = weigh_forms.unchecked
        self._combine_forms = combine_forms.unchecked
        # the forms' statuses, log-likelihoods and rows of a run of steps (run_steps)
        self._run: tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64],
                         NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]] | None = None
        self.status = self.exact.status
        self._mix()

    @property
    def evidence(self) -> float:
        """Banked ln-likelihood ratio, normalised over exact, within +-form_evidence_limit."""
        return float(self._evidence[0])

    @property
    def normalised_probability(self) -> float:
        """The normalised form's probability, from the prior odds and the banked evidence."""
        return float(self._evidence[1])

    @property
    def vx_mps(self) -> float:
        """Vehicle speed over ground used by the model in the last step [m/s]."""
        return self.exact.vx_mps

    @property
    def vy_mps(self) -> float:
        """Lateral speed of the CG of the more probable form in the last step [m/s]."""
        return self._likely().vy_mps

    @property
    def yaw_rate_offset_radps(self) -> float:
        """Offset of the yaw-rate sensor learnt on straight running [rad/s]."""
        return self.exact.yaw_rate_offset_radps

    @property
    def accel_x_offset_mps2(self) -> float:
        """Offset of a_x taken off the v_x integration [m/s^2]."""
        return self.exact.accel_x_offset_mps2

    @property
    def road_slope_mps2(self) -> tuple[float, float]:
        """The road's grade and bank as the accelerometers feel them [m/s^2] (both forms see
        the same inputs; the exact form's)."""
        return self.exact.road_slope_mps2

    def step(self, t_ns: int, signals: NDArray[np.float64]) -> int:
        """Advance both forms to ``t_ns`` with the inputs of this step; see
        :meth:`MuEstimator.step <mu_can.estimator.mu_estimator.MuEstimator.step>`."""
        exact_status = self.exact.step(t_ns, signals)
        normalised_status = self.normalised.step(t_ns, signals)
        self.status = self._weigh_forms(self._prior, self._limit, self._prior_probability,
                                        self._evidence, exact_status,
                                        self.exact.innovation_log_likelihood,
                                        normalised_status,
                                        self.normalised.innovation_log_likelihood)
        self._mix()
        return self.status

    def run_steps(
        self,
        t_ns: NDArray[np.int64],
        signals: NDArray[np.float64],
        statuses: NDArray[np.int64],
        rows: NDArray[np.float64],
    ) -> None:
        """:meth:`step` at each of the times ``t_ns`` (n,) [ns] with the inputs ``signals``
        (n, N_SIGNALS), bit for bit, in few compiled calls; see
        :meth:`MuEstimator.run_steps <mu_can.estimator.mu_estimator.MuEstimator.run_steps>`
        (each step's status bits to ``statuses``, its mu, std and levels to ``rows``)."""
        n = t_ns.shape[0]
        if n == 0:
            return
        if self._run is None or self._run[0].shape[0] < n:
            self._run = (np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros((n, ROW_SIZE)),
                         np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros((n, ROW_SIZE)))
        run = self._run
        e_statuses, e_ll, e_rows = run[0][:n], run[1][:n], run[2][:n]
        n_statuses, n_ll, n_rows = run[3][:n], run[4][:n], run[5][:n]
        self.exact.run_steps(t_ns, signals, e_statuses, e_rows, e_ll)
        self.normalised.run_steps(t_ns, signals, n_statuses, n_rows, n_ll)
        self._combine_forms(self._prior, self._limit, self._prior_probability, self._evidence,
                            e_statuses, e_ll, e_rows, n_statuses, n_ll, n_rows, statuses, rows)
        last = rows[n - 1]
        self.mu[:] = last[ROW_MU:ROW_STD]
        self.std[:] = last[ROW_STD:ROW_LEVELS]
        self.levels[:] = last[ROW_LEVELS:]
        self.status = int(statuses[n - 1])

    def discard_learnt(self) -> None:
        """Forget what the inputs taught both forms
        (:meth:`MuEstimator.discard_learnt
        <mu_can.estimator.mu_estimator.MuEstimator.discard_learnt>`) and the evidence banked
        between them."""
        self.exact.discard_learnt()
        self.normalised.discard_learnt()
        self._forget_evidence()
        self._mix()
        self.status = self._likely().status

    def _forget_evidence(self) -> None:
        """Back to the prior odds of the two forms."""
        self._evidence[0] = 0.0
        self._evidence[1] = self._prior_probability

    def _likely(self) -> MuEstimator:
        """The form the evidence favours."""
        return self.exact if self.normalised_probability < 0.5 else self.normalised

    def _mix(self) -> None:
        """Write ``mu`` and ``std``: the two forms' estimates mixed by their probabilities."""
        exact = self.exact
        normalised = self.normalised
        self._mix_forms(self._evidence[1], exact.mu, exact.std, exact.levels, normalised.mu,
                        normalised.std, normalised.levels, self.mu, self.std, self.levels)


def make_estimator(
    vehicle: VehicleParameters,
    tyre: TyreParameters,
    settings: EstimatorSettings | None = None,
    rate_hz: float = 100.0,
) -> MuEstimator | MultipleModelEstimator:
    """The estimator ``settings.model`` asks for: one form, or both with model auto."""
    if settings is not None and settings.model == "auto":
        return MultipleModelEstimator(vehicle, tyre, settings, rate_hz)
    return MuEstimator(vehicle, tyre, settings, rate_hz)
