"""The steering's compliance as an input of the measurement, and its uncertainty.

The steering-angle sensor reads the angle the rack commands; the road wheels give way under
their lateral force (kingpin offset, bushings, column torsion) by ``c_s F_y,front``. Read as
commanded, the angle makes the front slip look too large near the limit for the force the car
shows, and that reads as low friction. ``c_s`` is rarely on a spec sheet: the step takes the
settings' compliance, where known, off the angle (:func:`road_wheel_angle`) and carries a car's
departure from it as an error of the angle input, its std growing with the front axle's force,
added to R through the model's sensitivity to the angle (:func:`add_compliance_uncertainty`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import C_STEER_COMPLIANCE, C_STEER_COMPLIANCE_STD
from mu_can.vehicle.kernels import U_ROAD_WHEEL_ANGLE, add_input_variance
from mu_can.vehicle.parameters import P_CG_TO_FRONT, P_CG_TO_REAR, P_MASS

_STEP_RAD = 1e-3
"""The central difference's step on the angle [rad]: well inside a tyre's linear range."""


@numba.njit(cache=True, nogil=True)
def front_lateral_force(p: NDArray[np.float64], ay_mps2: float) -> float:
    """The front axle's share of the car's lateral force [N], ``m a_y l_r / L`` (steady
    cornering: the yaw moment balances)."""
    wheelbase = p[P_CG_TO_FRONT] + p[P_CG_TO_REAR]
    return p[P_MASS] * ay_mps2 * p[P_CG_TO_REAR] / wheelbase


@numba.njit(cache=True, nogil=True)
def road_wheel_angle(
    c: NDArray[np.float64], p: NDArray[np.float64], commanded_rad: float, ay_mps2: float
) -> float:
    """The road wheels' angle [rad]: the ``commanded_rad`` one less the settings' compliance
    under the front axle's force at the measured ``ay_mps2``."""
    return commanded_rad - c[C_STEER_COMPLIANCE] * front_lateral_force(p, ay_mps2)


@numba.njit(cache=True, nogil=True)
def add_compliance_uncertainty(
    c: NDArray[np.float64],
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    normalised: bool,
    vy_index: int,
    ay_mps2: float,
    point: NDArray[np.float64],
    z_work: NDArray[np.float64],
    r_cov: NDArray[np.float64],
) -> None:
    """R += var(delta) J J^T with J = dz / d delta at ``x``, var(delta) the compliance's
    (module docstring) at the measured ``ay_mps2``; ``point`` (2, n) and ``z_work`` (2, 3)
    are scratch."""
    std = c[C_STEER_COMPLIANCE_STD] * front_lateral_force(p, ay_mps2)
    variance = std * std
    if variance == 0.0:
        return
    add_input_variance(x, p, u, normalised, vy_index, U_ROAD_WHEEL_ANGLE, _STEP_RAD, variance,
                       point, z_work, r_cov)
