"""The one table of the values mu_can accepts: every numeric parameter's range, unit and meaning.

The configuration schema checks the file against these limits, and the parameter classes
(:class:`~mu_can.vehicle.parameters.VehicleParameters`,
:class:`~mu_can.vehicle.parameters.TyreParameters`,
:class:`~mu_can.estimator.settings.EstimatorSettings`, the filters) check their arguments
against the same ones, so whatever a configuration may hold also constructs.

The vehicle and tyre ranges bound a passenger car or light commercial vehicle (up to
4.5 t): wide enough for any such vehicle, narrow enough to catch a wrong unit (a mass in lb,
a radius in mm) or a slipped digit. The estimator's ranges exclude what would construct but
never work: a zero noise level (a singular R), a zero gap or window (a filter that warms up
forever), a gate or divergence limit every consistent step exceeds.

This module sits at the bottom of the package: it imports nothing of mu_can's.
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass


@dataclass(frozen=True)
class Limit:
    """A number accepted within ``low .. high`` (both included), in ``unit``.

    Parameters
    ----------
    low, high
        The bounds, in ``unit``.
    unit
        The unit, or the kind of ratio, as printed in messages; empty for a pure number.
    meaning
        What the value is, one phrase (for the reader of the table).
    integer
        Only integers are accepted.
    """

    low: float
    high: float
    unit: str = ""
    meaning: str = ""
    integer: bool = False

    def describe(self) -> str:
        """Say the range and unit, e.g. ``300 to 4500 [kg]``."""
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{self.low:g} to {self.high:g}{unit}"

    def contains(self, value: object) -> bool:
        """True if ``value`` is a real number (not a boolean) within the limits."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        if self.integer and not isinstance(value, int):
            return False
        # An int is finite, and may be too large for math.isfinite; NaN fails both bounds.
        finite = isinstance(value, int) or math.isfinite(value)
        return finite and self.low <= value <= self.high

    def check(self, name: str, value: object) -> None:
        """Raise unless ``value`` is within the limits.

        Raises
        ------
        ValueError
            ``"<name> must be <low> to <high> [<unit>], not <value>"``.
        """
        if not self.contains(value):
            kind = "an integer " if self.integer else ""
            raise ValueError(
                f"{name} must be {kind}{self.describe()}, not {reprlib.repr(value)}"
            )


RATE_HZ = Limit(10, 2000, "Hz", "estimator loop rate")

VEHICLE = {
    "mass_kg": Limit(300, 4500, "kg", "vehicle mass"),
    "yaw_inertia_kgm2": Limit(100, 15000, "kg m^2", "yaw moment of inertia I_z"),
    "cg_to_front_axle_m": Limit(0.3, 3.5, "m", "a: centre of gravity to front axle"),
    "cg_to_rear_axle_m": Limit(0.3, 3.5, "m", "b: centre of gravity to rear axle"),
    "track_front_m": Limit(0.8, 2.2, "m", "front track width"),
    "track_rear_m": Limit(0.8, 2.2, "m", "rear track width"),
    "cg_height_m": Limit(0.2, 1.5, "m", "height of the centre of gravity"),
    "wheel_radius_m": Limit(0.15, 0.6, "m", "rolling radius"),
    "steering_ratio": Limit(5, 30, "steering-wheel angle / road-wheel angle",
                            "steering ratio"),
}
"""The vehicle's required numbers."""

VEHICLE_OPTIONAL = {
    "roll_stiffness_share_front": Limit(0.2, 0.8, "front share of the lateral load transfer",
                                        "roll stiffness share of the front axle"),
    "drag_area_m2": Limit(0, 3, "C_d A, m^2", "aerodynamic drag area"),
}
"""The vehicle's optional numbers: without them eq. 5's static split and no drag (eq. 1)."""

WHEELBASE_M = Limit(1.5, 4.5, "m", "cg_to_front_axle_m + cg_to_rear_axle_m")

YAW_INERTIA_INDEX = Limit(0.4, 2.0, "", "dynamic index I_z / (m a b)")
"""About 0.8 to 1.1 for real cars; outside this band the inertia or a lever arm is in the
wrong unit."""

TYRE = {
    "longitudinal_stiffness_per_load": Limit(2, 100, "1 per unit slip", "C_x / F_z"),
    "cornering_stiffness_per_load": Limit(2, 60, "1/rad", "C_y / F_z"),
}
"""The tyre's required numbers."""

TYRE_OPTIONAL = {
    "nominal_load_n": Limit(1000, 12000, "N", "load at which the stiffnesses per load hold"),
    "longitudinal_load_sensitivity": Limit(0, 0.9, "", "q_x: fall of c_x with the load"),
    "cornering_load_sensitivity": Limit(0, 0.9, "", "q_y: fall of c_y with the load"),
    "rolling_resistance_coefficient": Limit(0, 0.05, "", "f_r"),
    "stiffness_std": Limit(0, 1, "", "relative one-sigma of the stiffnesses per load"),
    "shape_error_share": Limit(0, 0.5, "", "one-sigma error of the force shape, per mu"),
}
"""The tyre's optional numbers; the defaults (load sensitivity and f_r 0) are the paper's."""

UKF_ALPHA = Limit(1e-4, 1, "", "UKF spread of the sigma points")
UKF_BETA = Limit(0, 10, "", "UKF prior-distribution weight (2: Gaussian)")
UKF_KAPPA = Limit(0, 10, "", "UKF secondary scaling")
"""The estimator's range of kappa; the filter itself takes any with ``n + kappa > 0``."""

ESTIMATOR = {
    "mu_initial": Limit(0.01, 3, "", "prior mu, within mu_min .. mu_max"),
    "mu_initial_std": Limit(0.001, 2, "", "prior one-sigma of mu"),
    "mu_min": Limit(0.01, 1, "", "lowest mu the filter may hold"),
    "mu_max": Limit(0.2, 3, "", "highest mu the filter may hold"),
    "mu_common_rate_per_s": Limit(1e-6, 1, "1/s", "variance growth of the road's mu"),
    "mu_wheel_rate_per_s": Limit(0, 1, "1/s", "variance growth of each wheel's deviation"),
    "accel_bias_initial_std_mps2": Limit(0.001, 5, "m/s^2", "prior one-sigma of the biases"),
    "accel_bias_rate_m2ps5": Limit(0, 1, "(m/s^2)^2/s", "variance growth of the biases"),
    "vy_initial_std_mps": Limit(0.001, 5, "m/s", "prior one-sigma of v_y"),
    "vy_rate_m2ps3": Limit(0, 10, "m^2/s^3", "variance growth of v_y"),
    "accel_noise_mps2": Limit(0.001, 10, "m/s^2", "a_x, a_y noise and model error"),
    "yaw_rate_noise_radps": Limit(1e-5, 1, "rad/s", "yaw-rate noise"),
    "yaw_rate_offset_time_s": Limit(0, 600, "s", "yaw-rate offset averaging; 0: not learnt"),
    "accel_x_offset_time_s": Limit(0, 600, "s", "a_x offset averaging; 0: not learnt"),
    "yaw_acceleration_model_error_radps2": Limit(0.001, 10, "rad/s^2",
                                                 "yaw-acceleration row's model error"),
    "steer_compliance_deg_per_kn": Limit(0, 2, "deg/kN", "steering compliance taken off"),
    "steer_compliance_std_deg_per_kn": Limit(0, 2, "deg/kN", "steering compliance's std"),
    "yaw_acceleration_window_s": Limit(0.01, 1, "s", "yaw-rate derivative window"),
    "min_speed_mps": Limit(0.5, 20, "m/s", "speed below which nothing is learnt"),
    "wheel_speed_noise_mps": Limit(0.001, 5, "m/s", "wheel-speed noise"),
    "speed_signal_noise_mps": Limit(0.001, 5, "m/s", "vehicle-speed signal noise"),
    "speed_process_noise_mps2": Limit(0.001, 10, "m/s^2/sqrt(Hz)", "v_x integration noise"),
    "speed_gate_sigma": Limit(1, 100, "sigma", "v_x reference gate"),
    "braking_reference_share": Limit(0, 1, "", "braking slip share of the v_x reference"),
    "wheel_radius_std": Limit(0, 0.1, "", "prior one-sigma of a wheel's rolling-radius factor"),
    "speed_signal_scale_std": Limit(0, 0.2, "", "prior one-sigma of the speed signal's scale"),
    "wheel_calibration_time_s": Limit(1, 600, "s", "time constant of the radius calibration"),
    "stiffness_rate_per_s": Limit(0, 1, "1/s", "variance growth of a log stiffness factor"),
    "max_gap_s": Limit(0.01, 10, "s", "step gap that restarts the input window"),
    "excitation_std": Limit(0.001, 1, "", "std an excited wheel reaches"),
    "excitation_time_s": Limit(0.01, 60, "s", "time in which it reaches it"),
    "divergence_nis_limit": Limit(3.2, 1000, "", "mean NIS of divergence (consistent: 3)"),
    "divergence_window_s": Limit(0.05, 60, "s", "window of that mean"),
    "plausibility_limit_mps2": Limit(0.1, 20, "m/s^2", "mean |a_y - v_x r| of implausible"),
    "plausibility_window_s": Limit(0.01, 60, "s", "window of that mean"),
    "form_prior_log_odds": Limit(0, 100, "", "evidence the normalised form must gather"),
    "form_evidence_limit": Limit(0.1, 1000, "", "largest evidence either form banks"),
    "ukf_alpha": UKF_ALPHA,
    "ukf_beta": UKF_BETA,
    "ukf_kappa": UKF_KAPPA,
}
"""The estimator's numeric tuning, by :class:`~mu_can.estimator.settings.EstimatorSettings`
field."""

MAX_GAP_STEPS = 2.0
"""``max_gap_s`` must span at least this many loop periods: a gap no longer than one period
restarts the input window at every step, and the estimator warms up forever."""

EKF_RELATIVE_STEP = Limit(1e-12, 0.1, "", "EKF finite-difference step relative to |x|")

SIGNAL_TIMEOUT_S = Limit(0.001, 10, "s", "age after which an input is stale")
SIGNAL_FACTOR_ABS = Limit(1e-6, 1e6, "", "magnitude of a signal's factor")
E2E_MAX_DELTA_COUNTER = Limit(1, 14, "frames", "largest accepted alive-counter step",
                              integer=True)
E2E_DATA_ID = Limit(0, 0xFFFF, "", "Profile 1 data ID", integer=True)
