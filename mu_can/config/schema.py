"""What the configuration file may hold: its keys, which are required, and plausible ranges.

The ranges bound a passenger car or light commercial vehicle (up to 4.5 t). They are wide
enough for any such vehicle and narrow enough to catch a wrong unit (a mass in lb, a radius
in mm) or a slipped digit before the estimator runs on it.
"""

from __future__ import annotations

from typing import get_args

from mu_can.config.checks import Number
from mu_can.decoding.e2e import E2EProfile
from mu_can.encoding.encoder import ESTIMATE_MESSAGE, STATUS_MESSAGE, UNCERTAINTY_MESSAGE
from mu_can.estimator.settings import FilterMethod, TyreModelForm
from mu_can.vehicle.parameters import DrivenAxle

TOP_KEYS = ("dbc", "bus", "rate_hz", "vehicle", "tyre", "signals", "filter", "e2e", "output")
REQUIRED_TOP_KEYS = ("dbc", "vehicle", "tyre", "signals")
"""The sections every configuration must write; the others have defaults throughout."""

RATE_HZ = Number(10, 2000, "Hz")
DEFAULT_RATE_HZ = 100.0

VEHICLE = {
    "mass_kg": Number(300, 4500, "kg"),
    "yaw_inertia_kgm2": Number(100, 15000, "kg m^2"),
    "cg_to_front_axle_m": Number(0.3, 3.5, "m"),
    "cg_to_rear_axle_m": Number(0.3, 3.5, "m"),
    "track_front_m": Number(0.8, 2.2, "m"),
    "track_rear_m": Number(0.8, 2.2, "m"),
    "cg_height_m": Number(0.2, 1.5, "m"),
    "wheel_radius_m": Number(0.15, 0.6, "m"),
    "steering_ratio": Number(5, 30, "steering-wheel angle / road-wheel angle"),
}
"""Numeric ``vehicle:`` keys; all are required, and so is ``driven_axle``."""

VEHICLE_OPTIONAL = {
    "roll_stiffness_share_front": Number(0.2, 0.8, "front share of the lateral load transfer"),
    "drag_area_m2": Number(0, 3, "C_d A, m^2"),
}
"""Optional ``vehicle:`` keys; without them eq. 5's static split and no drag (eq. 1)."""

DRIVEN_AXLES: tuple[str, ...] = get_args(DrivenAxle)

WHEELBASE_M = Number(1.5, 4.5, "m")
"""cg_to_front_axle_m + cg_to_rear_axle_m."""

YAW_INERTIA_INDEX = Number(0.4, 2.0)
"""Dynamic index I_z / (m a b): about 0.8 to 1.1 for real cars; outside this band the inertia
or a lever arm is in the wrong unit."""

TYRE = {
    "longitudinal_stiffness_per_load": Number(2, 100, "1 per unit slip"),
    "cornering_stiffness_per_load": Number(2, 60, "1/rad"),
}
"""Numeric ``tyre:`` keys (C_x / F_z, C_y / F_z); both are required."""

TYRE_OPTIONAL = {
    "nominal_load_n": Number(1000, 12000, "N"),
    "longitudinal_load_sensitivity": Number(0, 0.9),
    "cornering_load_sensitivity": Number(0, 0.9),
    "rolling_resistance_coefficient": Number(0, 0.05),
}
"""Optional numeric ``tyre:`` keys: the load at which the stiffnesses hold, how they fall
with load (default 0: C = c F_z, as the paper), and the rolling resistance f_r (default 0)."""

TYRE_CURVES = ("longitudinal_curve", "lateral_curve")
"""Optional ``tyre:`` keys, both or neither: tabulated force shapes instead of Dugoff's."""

SIGNAL_KEYS = ("message", "signal", "unit", "factor", "timeout_s")
REQUIRED_SIGNAL_KEYS = ("message", "signal")
"""``unit`` defaults to the DBC signal's unit where that is one mu_can knows."""

TIMEOUT_S = Number(0.001, 10, "s")
FACTOR_ABS = Number(1e-6, 1e6)

WHEEL_SPEED_KEYS = ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr")
STEERING_KEYS = ("steering_wheel_angle", "road_wheel_angle")
REQUIRED_SIGNALS = (*WHEEL_SPEED_KEYS, "yaw_rate", "accel_x", "accel_y")
"""Besides these, exactly one of :data:`STEERING_KEYS` is required."""

FILTER_CHOICES: dict[str, tuple[str, ...]] = {
    "method": get_args(FilterMethod),
    "model": get_args(TyreModelForm),
}

E2E_KEYS = ("check_crc", "check_counter", "max_delta_counter", "overrides")
MAX_DELTA_COUNTER = Number(1, 14, "frames", integer=True)
E2E_PROFILES = tuple(p.value for p in E2EProfile)
OVERRIDE_KEYS = ("profile", "data_id", "data_id_list")
DATA_ID = Number(0, 0xFFFF, integer=True)
DATA_ID_LIST_HEX_DIGITS = 32

OUTPUT_KEYS = ("enabled", "messages")
OUTPUT_MESSAGES = (ESTIMATE_MESSAGE, UNCERTAINTY_MESSAGE, STATUS_MESSAGE)
"""mu_can's output messages (``dbc/mu_can_output.dbc``), in send order."""
