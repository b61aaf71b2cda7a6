"""Physical parameters of the vehicle and its tyres, and their packed form for the kernels.

The compiled kernels take one flat float64 array instead of a dataclass; the ``P_*`` indices
below name its slots. Wheel order everywhere is FL, FR, RL, RR (the paper's 11, 12, 21, 22).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from mu_can import limits
from mu_can.vehicle.force_curves import CURVE_SIZE, check_curve, pack_curve

GRAVITY_MPS2 = 9.80665
AIR_DENSITY_KGPM3 = 1.225
"""ISO standard atmosphere at sea level, 15 degC."""

WHEELS = ("fl", "fr", "rl", "rr")
FL, FR, RL, RR = range(4)

DrivenAxle = Literal["front", "rear", "all"]

SPEC_SHEET_STIFFNESS_STD = 0.35
"""Relative one-sigma of stiffnesses per load not measured on this tyre [1]: across
published tyres they spread by about +-35 % around the generic 20 and 18."""

DUGOFF_SHAPE_ERROR_SHARE = 0.1
"""One-sigma error of mu read through Dugoff's curve from a tyre of another shape, per mu
[1]: on the bench's Magic Formula tyres near their limit it reads 8-25 % high."""

# Slots of the packed parameter array.
P_MASS = 0
P_YAW_INERTIA = 1
P_CG_TO_FRONT = 2
P_CG_TO_REAR = 3
P_TRACK_FRONT = 4
P_TRACK_REAR = 5
P_CG_HEIGHT = 6
P_CX_PER_LOAD = 7
P_CY_PER_LOAD = 8
# Wheel-centre positions relative to the CG (ISO 8855: x forward, y left), 4 + 4 slots.
P_WHEEL_X = 9
P_WHEEL_Y = 13
P_ROLL_SHARE_FRONT = 17  # front axle's share of the lateral load transfer
P_DRAG_HALF = 18  # rho / 2 * C_d A [kg/m]
P_FZ_NOMINAL = 19  # load at which the stiffnesses per load hold [N]
P_LOAD_SENS_X = 20  # fall of the stiffness per load with the load increment [1]
P_LOAD_SENS_Y = 21
P_ROLLING_RESISTANCE = 22  # f_r: rolling-resistance torque f_r F_z R per wheel [1]
# Packed force curves, CURVE_SIZE slots each; the first slot, the knot count, is 0 without
# curves (Dugoff's shape).
P_CURVE_X = 23
P_CURVE_Y = P_CURVE_X + CURVE_SIZE
P_SIZE = P_CURVE_Y + CURVE_SIZE


@dataclass(frozen=True)
class VehicleParameters:
    """Rigid-body parameters of the 3-DOF model (eqs. 1, 5) [SI units].

    ``roll_stiffness_share_front`` is the front axle's share of the lateral load transfer;
    ``None`` splits it by the static loads, b / l, as eq. 5 does. A real car's anti-roll bars
    set it elsewhere (front-heavy, 0.55-0.65, on most sedans). ``drag_area_m2`` is C_d A; the
    drag it gives is part of what the accelerometer reads but not of any tyre force, so
    leaving it out (0, as eq. 1 does) biases the a_x row by about 0.07 m/s^2 at 60 km/h.
    """

    mass_kg: float = 1650.0
    yaw_inertia_kgm2: float = 3234.0
    cg_to_front_axle_m: float = 1.40
    cg_to_rear_axle_m: float = 1.65
    track_front_m: float = 1.57
    track_rear_m: float = 1.57
    cg_height_m: float = 0.53
    wheel_radius_m: float = 0.353
    steering_ratio: float = 16.0
    driven_axle: DrivenAxle = "front"
    roll_stiffness_share_front: float | None = None
    drag_area_m2: float = 0.0

    def __post_init__(self) -> None:
        for name, limit in (limits.VEHICLE | limits.VEHICLE_OPTIONAL).items():
            value = getattr(self, name)
            if not (name == "roll_stiffness_share_front" and value is None):
                limit.check(name, value)
        if self.driven_axle not in ("front", "rear", "all"):
            raise ValueError(f"driven_axle must be front, rear or all, not {self.driven_axle!r}")

    @property
    def wheelbase_m(self) -> float:
        """Distance between the axles, l = a + b [m]."""
        return self.cg_to_front_axle_m + self.cg_to_rear_axle_m

    @property
    def front_roll_share(self) -> float:
        """Front axle's share of the lateral load transfer [1]: as configured, else b / l."""
        if self.roll_stiffness_share_front is None:
            return self.cg_to_rear_axle_m / self.wheelbase_m
        return self.roll_stiffness_share_front


ForceCurve = tuple[tuple[float, float], ...]
"""``(demand, force_ratio)`` pairs of a tabulated force curve (:mod:`force_curves`)."""


@dataclass(frozen=True)
class TyreParameters:
    """Tyre stiffnesses per unit vertical load (eqs. 2-3): C_x = c_x F_z, C_y = c_y F_z.

    Without curves the force shape is Dugoff's; with both ``longitudinal_curve`` and
    ``lateral_curve`` it is the tabulated shape of :mod:`mu_can.vehicle.force_curves`.

    The stiffnesses per load hold at ``nominal_load_n``; a real tyre's fall as the load
    grows, ``c (1 - q dfz)`` with ``dfz = (F_z - F_z0) / F_z0`` and ``q`` the load
    sensitivity (Pacejka's ``p_Ky`` family, 0.1-0.3 laterally). The paper's C = c F_z has
    ``q = 0``.

    ``rolling_resistance_coefficient`` is f_r, the rolling-resistance torque f_r F_z R: a
    free-rolling wheel's tyre carries -f_r F_z and so rolls slow by f_r / c_x. Taken as
    rolling freely it holds v_x low by that slip, which at the driven wheels reads as more
    drive force than they give: f_r g in a_x (0.12 m/s^2 at f_r = 0.012). 0: not modelled.

    ``stiffness_std`` is the relative one-sigma of both stiffnesses per load [1]: the
    configured ones are a prior, and the estimator learns a factor on each per axle
    (longitudinal and cornering, front and rear) and carries what it does not know of them
    into its std. ``None`` takes :data:`SPEC_SHEET_STIFFNESS_STD` for Dugoff's curve (a
    spec-sheet guess, or no tyre data at all) and 0 with rig curves (the rig measured the
    stiffness with the shape); 0 holds the stiffnesses as configured.

    ``shape_error_share`` is the one-sigma error of the force shape, as a share of mu [1]:
    a floor under the estimate's std (:mod:`~mu_can.estimator.shape_error`). ``None`` takes
    :data:`DUGOFF_SHAPE_ERROR_SHARE` for Dugoff's curve and 0 with rig curves.
    """

    longitudinal_stiffness_per_load: float = 20.0
    cornering_stiffness_per_load: float = 18.0
    longitudinal_curve: ForceCurve | None = None
    lateral_curve: ForceCurve | None = None
    nominal_load_n: float = 4000.0
    longitudinal_load_sensitivity: float = 0.0
    cornering_load_sensitivity: float = 0.0
    rolling_resistance_coefficient: float = 0.0
    stiffness_std: float | None = None
    shape_error_share: float | None = None

    def __post_init__(self) -> None:
        for name, limit in (limits.TYRE | limits.TYRE_OPTIONAL).items():
            value = getattr(self, name)
            if value is not None or name not in ("stiffness_std", "shape_error_share"):
                limit.check(name, value)
        if (self.longitudinal_curve is None) != (self.lateral_curve is None):
            raise ValueError("give both longitudinal_curve and lateral_curve, or neither")
        for name in ("longitudinal_curve", "lateral_curve"):
            curve = getattr(self, name)
            problem = None if curve is None else check_curve(curve)
            if problem is not None:
                raise ValueError(f"{name}: {problem}")

    @property
    def has_curves(self) -> bool:
        """True when the force shape is tabulated rather than Dugoff's."""
        return self.lateral_curve is not None

    @property
    def stiffness_prior_std(self) -> float:
        """The relative one-sigma of the stiffnesses in use [1] (``stiffness_std``)."""
        if self.stiffness_std is not None:
            return self.stiffness_std
        return 0.0 if self.has_curves else SPEC_SHEET_STIFFNESS_STD

    @property
    def shape_error_prior(self) -> float:
        """The force shape's one-sigma error in use, per mu [1] (``shape_error_share``)."""
        if self.shape_error_share is not None:
            return self.shape_error_share
        return 0.0 if self.has_curves else DUGOFF_SHAPE_ERROR_SHARE


def pack_parameters(vehicle: VehicleParameters, tyre: TyreParameters) -> NDArray[np.float64]:
    """Pack vehicle and tyre parameters into the flat array the kernels read (slots ``P_*``)."""
    p = np.zeros(P_SIZE)
    p[P_MASS] = vehicle.mass_kg
    p[P_YAW_INERTIA] = vehicle.yaw_inertia_kgm2
    p[P_CG_TO_FRONT] = vehicle.cg_to_front_axle_m
    p[P_CG_TO_REAR] = vehicle.cg_to_rear_axle_m
    p[P_TRACK_FRONT] = vehicle.track_front_m
    p[P_TRACK_REAR] = vehicle.track_rear_m
    p[P_CG_HEIGHT] = vehicle.cg_height_m
    p[P_CX_PER_LOAD] = tyre.longitudinal_stiffness_per_load
    p[P_CY_PER_LOAD] = tyre.cornering_stiffness_per_load
    a, b = vehicle.cg_to_front_axle_m, vehicle.cg_to_rear_axle_m
    half_tf, half_tr = vehicle.track_front_m / 2, vehicle.track_rear_m / 2
    p[P_WHEEL_X : P_WHEEL_X + 4] = (a, a, -b, -b)
    p[P_WHEEL_Y : P_WHEEL_Y + 4] = (half_tf, -half_tf, half_tr, -half_tr)
    p[P_ROLL_SHARE_FRONT] = vehicle.front_roll_share
    p[P_DRAG_HALF] = 0.5 * AIR_DENSITY_KGPM3 * vehicle.drag_area_m2
    p[P_FZ_NOMINAL] = tyre.nominal_load_n
    p[P_LOAD_SENS_X] = tyre.longitudinal_load_sensitivity
    p[P_LOAD_SENS_Y] = tyre.cornering_load_sensitivity
    p[P_ROLLING_RESISTANCE] = tyre.rolling_resistance_coefficient
    p[P_CURVE_X : P_CURVE_X + CURVE_SIZE] = pack_curve(tyre.longitudinal_curve)
    p[P_CURVE_Y : P_CURVE_Y + CURVE_SIZE] = pack_curve(tyre.lateral_curve)
    return p
