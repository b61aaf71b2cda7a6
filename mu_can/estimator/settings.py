"""Tuning of the estimator, in physical units, and its packed form for the kernels."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from mu_can import limits

FilterMethod = Literal["ckf", "ukf", "ekf"]
TyreModelForm = Literal["exact", "normalised", "auto"]

# Slots of the packed settings array read by the conditioning kernels.
C_RATE_HZ = 0
C_MIN_SPEED = 1
C_ACCEL_VAR = 2
C_YAW_RATE_VAR = 3
C_YAW_ACCEL_MODEL_VAR = 4
C_WHEEL_SPEED_VAR = 5
C_SPEED_SIGNAL_VAR = 6
C_SPEED_PROCESS_RATE = 7
C_SPEED_GATE = 8
C_MU_COMMON_RATE = 9
C_MU_WHEEL_RATE = 10
C_VY_RATE = 11
C_MAX_GAP_S = 12
C_DRIVEN_AXLE = 13  # 0 front, 1 rear, 2 all
C_INFORMATION_MIN = 14
C_VY_INDEX = 15  # state index of v_y, -1 when v_y is an input
C_BIAS_INDEX = 16  # state index of the a_x bias (a_y bias next to it), -1 without biases
C_BIAS_RATE = 17
C_NORMALISED = 18  # 1: the paper's normalised Dugoff form, 0: the exact one
C_MU_MAX = 19
C_PLAUSIBILITY_LIMIT = 20
C_PLAUSIBILITY_GAIN = 21
C_YAW_OFFSET_SAMPLES = 22  # straight-running samples the yaw-rate offset averages over
C_DIVERGENCE_GAIN = 23  # gain of the running mean of the NIS, the divergence test
C_DIVERGENCE_NIS_LIMIT = 24
C_BRAKING_REFERENCE_SHARE = 25
C_AX_OFFSET_SAMPLES = 26  # free-rolling samples the a_x offset averages over
C_RADIUS_VAR = 27  # prior variance of each wheel's rolling-radius factor, 0: not calibrated
C_SPEED_SCALE_VAR = 28  # prior variance of the speed signal's scale
C_CALIBRATION_MEASUREMENT_VAR = 29  # variance of one qualifying step's ratio, per prior variance
C_CALIBRATION_PROCESS_VAR = 30  # variance growth per qualifying step, per prior variance
C_STIFFNESS_VAR = 31  # prior variance of each log-stiffness factor, 0: stiffnesses as given
C_STIFFNESS_RATE = 32  # variance growth of each factor per second
C_STIFFNESS_BOUND = 33  # bound of each log factor
C_SHAPE_ERROR_SHARE = 34  # the force shape's one-sigma error, per mu
C_STEER_COMPLIANCE = 35  # typical road-wheel angle given way per front lateral force [rad/N]
C_STEER_COMPLIANCE_STD = 36  # the std of a car's compliance about it [rad/N]
C_SIZE = 37

_DRIVEN_AXLE_CODE = {"front": 0.0, "rear": 1.0, "all": 2.0}


@dataclass(frozen=True)
class EstimatorSettings:
    """How the estimator filters: method, tyre-model form, noise levels and bounds.

    Rates are variance growth per second, so the filter behaves the same at any loop rate;
    noise levels are one-sigma values of the signals as they reach the estimator.
    """

    method: FilterMethod = "ckf"
    model: TyreModelForm = "exact"
    """exact: only the peak friction follows the road (the stiffness is the tyre's own);
    normalised: the whole force curve scales with mu (eq. 4); auto: both side by side, the
    estimate of the form the tyre's near-limit measurements favour
    (:class:`~mu_can.estimator.multiple_model.MultipleModelEstimator`)."""
    mu_initial: float = 0.8
    mu_initial_std: float = 0.25
    mu_min: float = 0.05
    mu_max: float = 1.3
    mu_common_rate_per_s: float = 0.005
    """Variance growth of the road's mu, shared by all four wheels [1/s]."""
    mu_wheel_rate_per_s: float = 0.002
    """Variance growth of each wheel's own deviation from the shared mu [1/s]."""
    estimate_lateral_velocity: bool = True
    """True: vy is a filter state; False: vy comes from the LATERAL_VELOCITY signal."""
    estimate_accel_bias: bool = False
    """True: a_x and a_y carry bias states (sensor offset, body roll) in the filter.
    Off by default until the accuracy benchmark shows it pays: with it, the own-model drives
    converge a few percent high."""
    accel_bias_initial_std_mps2: float = 1.0
    accel_bias_rate_m2ps5: float = 0.002
    """Variance growth of each acceleration bias [(m/s^2)^2 / s]."""
    vy_initial_std_mps: float = 0.3
    vy_rate_m2ps3: float = 0.05
    """Variance growth of vy beyond the integrated a_y - r vx (bank, roll, bias) [m^2/s^3]."""
    accel_noise_mps2: float = 1.0
    """a_x, a_y: sensor noise and tyre-model error together [m/s^2]."""
    yaw_rate_noise_radps: float = 0.003
    yaw_rate_offset_time_s: float = 10.0
    """Straight running over which the yaw-rate offset is averaged [s]; 0: not learnt.
    Driving straight, the yaw rate is 0 and the sensor reads its offset; left in, the
    offset integrates into v_y (v_y' = a_y - r v_x) and from there into every slip angle."""
    accel_x_offset_time_s: float = 10.0
    """Straight, unbraked running over which the a_x offset of the v_x integration is
    averaged [s]; 0: not learnt. There the reference wheels roll freely, so their speed's
    slope is v_x' and the accelerometer's excess over it is its offset plus the road's grade
    (g sin theta). Left in, the offset integrates into v_x wherever v_x is bridged on a_x:
    0.03 m/s^2 over a 5 s stop is 0.15 m/s, a slip of 3 % at 5 m/s. 0 also stops the faster
    grade estimate (:mod:`~mu_can.estimator.road_slope`), which learns the same excess."""
    yaw_acceleration_model_error_radps2: float = 0.6
    steer_compliance_deg_per_kn: float = 0.0
    """Road-wheel angle the steering gives way by per kN of front lateral force, taken off
    the angle read (production racks give 0-0.15); 0: not on the spec sheet."""
    steer_compliance_std_deg_per_kn: float = 1.2
    """Its std, carried in R. Far wider than the racks' spread: the error is a bias that
    lasts through a corner, which R's white noise covers only when wide (on the bench's
    near-limit drives 0.3 leaves the front confidently low, a typical compliance taken off
    makes the rear overconfident on a rack with none)."""
    yaw_acceleration_window_s: float = 0.08
    """Length of the centred least-squares derivative of yaw rate; inputs lag by half of it."""
    min_speed_mps: float = 3.0
    wheel_speed_noise_mps: float = 0.05
    speed_signal_noise_mps: float = 0.05
    speed_process_noise_mps2: float = 0.3
    """Noise density of the a_x integration that bridges wheel slip [m/s^2 / sqrt(Hz)]."""
    speed_gate_sigma: float = 4.0
    braking_reference_share: float = 0.5
    """While braking: the share of its load's part of the deceleration that the fastest
    wheel, v_x's reference, is taken to carry. That wheel still slips, by about
    share * a_x / (g c_x) in the linear range, and the reference is corrected for it; 0 takes
    it as rolling freely. Uncorrected, v_x rides 0.2 % low through a brake pulse, a tenth of
    the slip the braking force is read from."""
    wheel_radius_std: float = 0.02
    """Prior one-sigma of each wheel's effective rolling radius over the four wheels' mean
    [1] (tyre wear, pressure, load); 0: not calibrated. The radii are learnt where the
    wheels roll freely (straight or below 0.2 g in turns, above 8 m/s, |a_x| below
    0.3 m/s^2): a wheel 1 % small reads as 1 % slip, a tyre force nobody applied. Until
    learnt, their uncertainty is the slip's, and an unconverged calibration reads as
    uncertain, not as friction. A learnt factor beyond two sigma is more than wear or
    pressure make (WHEEL_RADIUS_MISMATCH)."""
    speed_signal_scale_std: float = 0.03
    """Prior one-sigma of the speed signal's scale over the wheels' [1] (speedometers read
    a few percent high), learnt likewise; beyond two sigma: SPEED_SIGNAL_MISMATCH."""
    wheel_calibration_time_s: float = 20.0
    """Qualifying running after which a learnt factor's std is a tenth of its prior's, and
    the time constant over which it follows a slow change after that [s]."""
    stiffness_rate_per_s: float = 1e-4
    """Variance growth of each axle's learnt log longitudinal-stiffness factor [1/s], up to
    its prior's, where the tyre's prior has a stiffness std
    (:class:`~mu_can.vehicle.parameters.TyreParameters`, :mod:`~mu_can.estimator.stiffness`):
    tyre temperature and wear move the stiffness, and on snow it falls with the friction."""
    max_gap_s: float = 0.5
    """A step gap longer than this restarts the input window (status WARMING_UP)."""
    excitation_std: float = 0.05
    excitation_time_s: float = 1.0
    """A wheel counts as excited when its information would bring its std to
    ``excitation_std`` within ``excitation_time_s`` [s]."""
    divergence_nis_limit: float = 3.76
    """Mean normalised innovation squared over ``divergence_window_s`` beyond which the filter
    counts as diverged and restarts from its prior (FILTER_RESET). Consistent innovations
    of the three-row z average 3; 3.76 is the 99.9 % quantile of that mean over 100 steps."""
    divergence_window_s: float = 1.0
    plausibility_limit_mps2: float = 3.0
    """Mean |a_y - v_x r| over ``plausibility_window_s`` beyond which yaw rate and lateral
    acceleration cannot both be right: that is the sideslip acceleration v_y', which no
    road car sustains at this level (INPUTS_IMPLAUSIBLE, until the mean is back below half)."""
    plausibility_window_s: float = 0.5
    form_prior_log_odds: float = 3.0
    """With model auto: the log-likelihood by which the near-limit measurements must favour
    the normalised form before it is as probable as the exact one (the physical case)."""
    form_evidence_limit: float = 20.0
    """With model auto: the largest log-likelihood ratio either form can bank, so that the
    other can win the car back within a few seconds near the limit when the road changes."""
    ukf_alpha: float = 1.0
    ukf_beta: float = 2.0
    ukf_kappa: float = 0.0

    def __post_init__(self) -> None:
        if self.method not in ("ckf", "ukf", "ekf"):
            raise ValueError(f"method must be ckf, ukf or ekf, not {self.method!r}")
        if self.model not in ("exact", "normalised", "auto"):
            raise ValueError(f"model must be exact, normalised or auto, not {self.model!r}")
        for name, limit in limits.ESTIMATOR.items():
            limit.check(name, getattr(self, name))
            # An int (mu_max=2) would make the filter's bound arrays integer arrays.
            object.__setattr__(self, name, float(getattr(self, name)))
        if not self.mu_min < self.mu_max:
            raise ValueError(f"mu_max must exceed mu_min = {self.mu_min:g}, not {self.mu_max!r}")
        if not self.mu_min <= self.mu_initial <= self.mu_max:
            raise ValueError("mu_initial must lie within [mu_min, mu_max]")

    def check_rate(self, rate_hz: float) -> None:
        """Check the settings against the loop rate they will run at [Hz].

        Raises
        ------
        ValueError
            ``max_gap_s`` spans fewer than :data:`~mu_can.limits.MAX_GAP_STEPS` loop periods
            (every step would restart the input window, and the estimator would warm up
            forever).
        """
        shortest_s = limits.MAX_GAP_STEPS / rate_hz
        if self.max_gap_s < shortest_s:
            raise ValueError(
                f"max_gap_s must be at least {limits.MAX_GAP_STEPS:g} loop periods "
                f"({shortest_s:g} s at {rate_hz:g} Hz), not {self.max_gap_s!r}"
            )

    @property
    def vy_index(self) -> int:
        """State index of v_y, or -1 where v_y comes from the LATERAL_VELOCITY input."""
        return 4 if self.estimate_lateral_velocity else -1

    @property
    def bias_index(self) -> int:
        """State index of the a_x bias (the a_y bias follows), or -1 without bias states."""
        if not self.estimate_accel_bias:
            return -1
        return 5 if self.estimate_lateral_velocity else 4

    @property
    def n_states(self) -> int:
        """Length of the filter state: 4 mu, then v_y and the two biases where estimated."""
        return 4 + int(self.estimate_lateral_velocity) + 2 * int(self.estimate_accel_bias)

    def window_length(self, rate_hz: float) -> int:
        """Number of samples (odd, >= 3) in the yaw-acceleration derivative window."""
        half = max(1, round(self.yaw_acceleration_window_s * rate_hz / 2))
        return 2 * half + 1


def pack_settings(
    settings: EstimatorSettings, rate_hz: float, driven_axle: str
) -> NDArray[np.float64]:
    """Pack the settings the kernels read into a flat array (slots ``C_*``)."""
    c = np.zeros(C_SIZE)
    c[C_RATE_HZ] = rate_hz
    c[C_MIN_SPEED] = settings.min_speed_mps
    c[C_ACCEL_VAR] = settings.accel_noise_mps2**2
    c[C_YAW_RATE_VAR] = settings.yaw_rate_noise_radps**2
    c[C_YAW_ACCEL_MODEL_VAR] = settings.yaw_acceleration_model_error_radps2**2
    c[C_WHEEL_SPEED_VAR] = settings.wheel_speed_noise_mps**2
    c[C_SPEED_SIGNAL_VAR] = settings.speed_signal_noise_mps**2
    c[C_SPEED_PROCESS_RATE] = settings.speed_process_noise_mps2**2
    c[C_SPEED_GATE] = settings.speed_gate_sigma
    c[C_MU_COMMON_RATE] = settings.mu_common_rate_per_s
    c[C_MU_WHEEL_RATE] = settings.mu_wheel_rate_per_s
    c[C_VY_RATE] = settings.vy_rate_m2ps3
    c[C_MAX_GAP_S] = settings.max_gap_s
    c[C_DRIVEN_AXLE] = _DRIVEN_AXLE_CODE[driven_axle]
    c[C_VY_INDEX] = settings.vy_index
    c[C_BIAS_INDEX] = settings.bias_index
    c[C_BIAS_RATE] = settings.accel_bias_rate_m2ps5
    c[C_NORMALISED] = 1.0 if settings.model == "normalised" else 0.0
    c[C_MU_MAX] = settings.mu_max
    c[C_PLAUSIBILITY_LIMIT] = settings.plausibility_limit_mps2
    c[C_PLAUSIBILITY_GAIN] = min(1.0, 1.0 / (settings.plausibility_window_s * rate_hz))
    c[C_YAW_OFFSET_SAMPLES] = round(settings.yaw_rate_offset_time_s * rate_hz)
    c[C_AX_OFFSET_SAMPLES] = round(settings.accel_x_offset_time_s * rate_hz)
    c[C_DIVERGENCE_GAIN] = min(1.0, 1.0 / (settings.divergence_window_s * rate_hz))
    c[C_DIVERGENCE_NIS_LIMIT] = settings.divergence_nis_limit
    c[C_BRAKING_REFERENCE_SHARE] = settings.braking_reference_share
    # the tyre's stiffness prior and shape error: the estimator sets them, from its tyre
    c[C_STIFFNESS_VAR] = 0.0
    c[C_STIFFNESS_RATE] = settings.stiffness_rate_per_s
    c[C_SHAPE_ERROR_SHARE] = 0.0
    c[C_STEER_COMPLIANCE] = math.radians(settings.steer_compliance_deg_per_kn) / 1000.0
    c[C_STEER_COMPLIANCE_STD] = math.radians(settings.steer_compliance_std_deg_per_kn) / 1000.0
    # The factors are scalar Kalman filters: a qualifying step's ratio has the variance that
    # brings the prior's down to a hundredth in wheel_calibration_time_s (one tenth of the
    # std), and the process noise lets it drift by that tenth over the same time.
    calibration_steps = settings.wheel_calibration_time_s * rate_hz
    c[C_RADIUS_VAR] = settings.wheel_radius_std**2
    c[C_SPEED_SCALE_VAR] = settings.speed_signal_scale_std**2
    c[C_CALIBRATION_MEASUREMENT_VAR] = calibration_steps / 99.0
    c[C_CALIBRATION_PROCESS_VAR] = 0.01 / calibration_steps
    # information per step whose accumulation over excitation_time_s gives excitation_std
    c[C_INFORMATION_MIN] = 1.0 / (
        settings.excitation_std**2 * settings.excitation_time_s * rate_hz
    )
    return c
