"""What the configuration file may hold: its keys, which are required, and their ranges.

The numeric ranges are those of :mod:`mu_can.limits`, the table the parameter classes check their
own arguments against, so every value the file may hold also constructs.
"""

from __future__ import annotations

from typing import get_args

from mu_can import limits
from mu_can.decoding.e2e import E2EProfile
from mu_can.encoding.encoder import (
    ESTIMATE_MESSAGE,
    LEVELS_MESSAGE,
    LEVELS_UNCERTAINTY_MESSAGE,
    STATUS_MESSAGE,
    UNCERTAINTY_MESSAGE,
)
from mu_can.estimator.settings import FilterMethod, TyreModelForm
from mu_can.vehicle.parameters import DrivenAxle

TOP_KEYS = ("dbc", "bus", "rate_hz", "vehicle", "tyre", "signals", "filter", "e2e", "output")
REQUIRED_TOP_KEYS = ("dbc", "vehicle", "signals")
"""The sections every configuration must write; the others have defaults throughout."""

RATE_HZ = limits.RATE_HZ
DEFAULT_RATE_HZ = 100.0

VEHICLE = limits.VEHICLE
"""Numeric ``vehicle:`` keys; all are required, and so is ``driven_axle``."""

VEHICLE_OPTIONAL = limits.VEHICLE_OPTIONAL
"""Optional ``vehicle:`` keys; without them eq. 5's static split and no drag (eq. 1)."""

DRIVEN_AXLES: tuple[str, ...] = get_args(DrivenAxle)

WHEELBASE_M = limits.WHEELBASE_M
YAW_INERTIA_INDEX = limits.YAW_INERTIA_INDEX

TYRE = limits.TYRE
"""Numeric ``tyre:`` keys (C_x / F_z, C_y / F_z); both are required in a ``tyre:`` section.
Without the section the generic ones hold, as a prior with ``stiffness_std``'s default."""

TYRE_OPTIONAL = limits.TYRE_OPTIONAL
"""Optional numeric ``tyre:`` keys: the load at which the stiffnesses hold, how they fall
with load (default 0: C = c F_z, as the paper), the rolling resistance f_r (default 0), and
``stiffness_std``, the relative one-sigma of the stiffnesses as a prior."""

TYRE_CURVES = ("longitudinal_curve", "lateral_curve")
"""Optional ``tyre:`` keys, both or neither: tabulated force shapes instead of Dugoff's."""

SIGNAL_KEYS = ("message", "signal", "unit", "factor", "timeout_s")
REQUIRED_SIGNAL_KEYS = ("message", "signal")
"""``unit`` defaults to the DBC signal's unit where that is one mu_can knows."""

TIMEOUT_S = limits.SIGNAL_TIMEOUT_S
FACTOR_ABS = limits.SIGNAL_FACTOR_ABS

WHEEL_SPEED_KEYS = ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr")
STEERING_KEYS = ("steering_wheel_angle", "road_wheel_angle")
REQUIRED_SIGNALS = (*WHEEL_SPEED_KEYS, "yaw_rate", "accel_x", "accel_y")
"""Besides these, exactly one of :data:`STEERING_KEYS` is required."""

FILTER_CHOICES: dict[str, tuple[str, ...]] = {
    "method": get_args(FilterMethod),
    "model": get_args(TyreModelForm),
}
FILTER_NUMBERS = limits.ESTIMATOR
"""Numeric ``filter:`` keys, by :class:`~mu_can.estimator.settings.EstimatorSettings` field."""

E2E_KEYS = ("check_crc", "check_counter", "max_delta_counter", "overrides")
MAX_DELTA_COUNTER = limits.E2E_MAX_DELTA_COUNTER
E2E_PROFILES = tuple(p.value for p in E2EProfile)
OVERRIDE_KEYS = ("profile", "data_id", "data_id_list")
DATA_ID = limits.E2E_DATA_ID
DATA_ID_LIST_HEX_DIGITS = 32

OUTPUT_KEYS = ("enabled", "messages")
OUTPUT_MESSAGES = (
    ESTIMATE_MESSAGE, UNCERTAINTY_MESSAGE, STATUS_MESSAGE, LEVELS_MESSAGE,
    LEVELS_UNCERTAINTY_MESSAGE,
)
"""mu_can's output messages (``dbc/mu_can_output.dbc``), in send order."""
