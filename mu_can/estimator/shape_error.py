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

Near the limit Dugoff reads high; below it, low, and by more. Its force is linear in slip up
to half the peak, a Magic Formula tyre's bends from the start: the slip a measured tyre needs
for a force is more than Dugoff's line gives, which Dugoff explains only as a tyre saturating
at a lower mu. Fitted to each of the bench's family tyres at its own stiffness, in pure
longitudinal and pure lateral slip, Dugoff reads mu 48-51 % low at 30 % of the peak force,
33-37 % at 40 %, 20-25 % at half the peak, 9-14 % at 60 %, and 4-18 % high from 80 % to the
peak. The filter learns through the near-limit error only (in P, above): with the mid-range
one in P too, its common part couples the wheels, and on a split road the low side follows
the high side down.
The mid-range error is reported instead (:func:`report_shape_bias`): the std and the levels'
std carry it (and the next step's conditioning, which reads the reported std), the filter's
gain does not. Sized at the estimate, it shrinks as the estimate
falls by it; :mod:`~mu_can.estimator.shape_reach` keeps the truth the measured use leaves
open within the reported two sigma.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import C_SHAPE_ERROR_SHARE

MID_RANGE_RATIO = 2.5
"""The one-sigma shape error below the limit over that near it, per mu [1]: 0.25 with the
generic share's 0.1 puts the error from 40 % of the peak force up (33-37 % low there) within
two sigma, and nearly all of it at 30 % (48-51 % low)."""


@numba.njit(cache=True, nogil=True)
def _shape_deficit(
    share: float, x: NDArray[np.float64], covariance: NDArray[np.float64],
    reference: NDArray[np.float64],
) -> float:
    """max_w((share max(mu_w, ref_w))^2 - P_ww): what every wheel's variance must gain in
    common for each to reach the floor (not positive where each does)."""
    deficit = 0.0
    for w in range(4):
        floor_std = share * max(x[w], reference[w])
        deficit = max(deficit, floor_std * floor_std - covariance[w, w])
    return deficit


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
    deficit = _shape_deficit(share, x, covariance, reference)
    if deficit <= 0.0:
        return False
    for i in range(4):
        for j in range(4):
            covariance[i, j] += deficit
    return True


@numba.njit(cache=True, nogil=True)
def report_shape_bias(
    c: NDArray[np.float64], x: NDArray[np.float64], covariance: NDArray[np.float64],
    reference: NDArray[np.float64], std: NDArray[np.float64],
) -> None:
    """Widen the reported ``std`` (4,) (module docstring): the wheels' variance raised by
    d = max_w((r share max(mu_w, ref_w))^2 - P_ww, 0) in common, r =
    :data:`MID_RANGE_RATIO`; the levels, written from ``std``, carry it too. ``std`` must
    hold the filter's own (``covariance``'s) on entry."""
    share = MID_RANGE_RATIO * c[C_SHAPE_ERROR_SHARE]
    if share == 0.0:
        return
    deficit = _shape_deficit(share, x, covariance, reference)
    if deficit <= 0.0:
        return
    for w in range(4):
        std[w] = math.sqrt(covariance[w, w] + deficit)
