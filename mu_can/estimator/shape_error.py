"""The force shape's error, held in the mu covariance as a floor the data cannot talk down.

Dugoff's curve is not the tyre's: against a measured (Magic Formula) tyre it reads mu high
near the limit, by a share of mu that is the same on every wheel of the car and on every
step of the drive. An error that repeats does not average out: given as white noise in R,
each near-limit step would vouch again for the same biased mu, and the std would shrink
where the model is worst. Held as an unknown parameter of the model (a Schmidt "consider"
parameter: not estimated, its cross-covariance with mu kept), it sets a floor under the
wheels' covariance that no number of steps lowers: the shape's share of each wheel's mu, in
common to the four wheels, so the axles' and the road's std keep it too::

    P_mu += d 1 1^T,    d = max_w((share mu_w)^2 - P_ww, 0)

``share`` is :attr:`~mu_can.vehicle.parameters.TyreParameters.shape_error_share` (0 with rig
curves, which are the tyre's own shape).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import C_SHAPE_ERROR_SHARE


@numba.njit(cache=True, nogil=True)
def hold_shape_floor(
    c: NDArray[np.float64], x: NDArray[np.float64], covariance: NDArray[np.float64],
    reference: NDArray[np.float64],
) -> bool:
    """Raise the wheels' covariance to the shape's floor (module docstring); True if it was
    raised, and the filter's points need redrawing."""
    share = c[C_SHAPE_ERROR_SHARE]
    if share == 0.0:
        return False
    deficit = 0.0
    for w in range(4):
        floor_std = share * max(x[w], reference[w])
        deficit = max(deficit, floor_std * floor_std - covariance[w, w])
    if deficit <= 0.0:
        return False
    for i in range(4):
        for j in range(4):
            covariance[i, j] += deficit
    return True
