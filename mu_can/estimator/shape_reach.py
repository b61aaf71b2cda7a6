"""How high the truth may lie above an estimate that Dugoff's shape read low: the std reaches it.

Below the limit Dugoff's curve reads a Magic Formula tyre's mu low
(:mod:`~mu_can.estimator.shape_error`): 33-37 % low at 40 % of the peak force, 48-51 % at
30 %. The share is of the true mu, but :func:`~mu_can.estimator.shape_error.report_shape_bias`
can size it only at the estimate (or the excitation's reference, which follows the estimate
down): once the estimate has fallen by the error, the reported std is a share of the fallen
estimate, and its two sigma no longer reach the truth (an all-wheel-drive car at 0.35-0.45 g
on a road of 0.9 read 0.38-0.52 with a std of 0.14-0.18).

What the measurements do bound is the use: the accelerometer's specific force is the tyres'
force over the mass, |a| / g their load-weighted friction in use. A tyre that works at
:data:`REACH_UTILISATION` of its peak or more, the least at which the update lets it pull the
estimate down, has a peak of at most |a| / (g :data:`REACH_UTILISATION`): that is the highest
truth the shape's error leaves open, the reach U. The reported std of each wheel is raised so that
its two sigma reach it::

    std_w >= (U - mu_w) / 2,    U = min(|a_lp| / (g rho), mu_max)

with |a_lp| the accelerometer's reading low-passed over :data:`REACH_TIME_CONSTANT_S` and rho
:data:`REACH_UTILISATION`. U is held as the excitation's reference is, falling by no more than
:data:`~mu_can.estimator.excitation.REFERENCE_DECAY_PER_S`: what the use showed possible stays
so for a few seconds after the use ends. Where the estimate already lies at or above U (the
road is known to be near its use, or nothing was used), nothing changes. Like the shape's
mid-range error it is not in P: the filter's gain and the excitation do not see it, the
axles' and the road's std carry it (:mod:`~mu_can.estimator.levels`), and so does the std the
next step's conditioning reads (the normalised form's reference slip stiffness at mu + std,
the expected slip of :mod:`~mu_can.estimator.radius_slip`). With rig curves (no
shape error) there is no misreading to reach over, and nothing is added.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.excitation import REFERENCE_DECAY_PER_S
from mu_can.estimator.settings import C_MU_MAX, C_RATE_HZ, C_SHAPE_ERROR_SHARE
from mu_can.estimator.signals import Signal
from mu_can.vehicle.parameters import GRAVITY_MPS2

REACH_UTILISATION = 1.0 / 3.0
"""The least share of its peak force at which a tyre's use is taken to bound its peak [1].
The update gate (:func:`~mu_can.estimator.excitation.gate_unexcited`) lets a tyre inform
the estimate where it would be near its limit two sigma below it: from the prior,
0.8 - 2 x 0.25, a tyre at a third of a peak of 0.9. There Dugoff's curve reads 48-51 % low
at the tyre's own stiffness, and 60 % low with a stiffness configured 30 % above it (at 40 %
of the peak, 33-37 % and 47-48 %)."""
REACH_TIME_CONSTANT_S = 0.1
"""Time constant of the low-pass on a_x and a_y that the use is read from [s]: a single
wild sample moves it by a tenth at 100 Hz, while a sine steer of 0.5 Hz keeps 95 % of its
peak (the floor's 0.3 s, made to hold a bound, keeps 73 %)."""

S_REACH = 0  # U, the reach [1]
S_AX = 1  # low-passed a_x [m/s^2]
S_AY = 2  # low-passed a_y [m/s^2]
S_STARTED = 3  # 0 until the low-pass has its first sample
S_SIZE = 4
"""Slots of the reach's state."""

_AX = int(Signal.ACCEL_X)
_AY = int(Signal.ACCEL_Y)


def initial_shape_reach() -> NDArray[np.float64]:
    """The reach's state before the first step: nothing used, the low-pass empty."""
    return np.zeros(S_SIZE)


@numba.njit(cache=True, nogil=True)
def hold_shape_reach(
    c: NDArray[np.float64], signals: NDArray[np.float64], trusted: bool,
    state: NDArray[np.float64],
) -> None:
    """Advance the reach U in ``state`` (S_SIZE,) by this step's a_x and a_y (module
    docstring); 0 without a shape error. A missing sample, or inputs not ``trusted``
    (stale, or judged implausible), leave the low-pass where it was and only let U fall."""
    if c[C_SHAPE_ERROR_SHARE] == 0.0:
        state[:] = 0.0
        return
    state[S_REACH] = max(state[S_REACH] - REFERENCE_DECAY_PER_S / c[C_RATE_HZ], 0.0)
    ax = signals[_AX]
    ay = signals[_AY]
    if not trusted or math.isnan(ax) or math.isnan(ay):
        return
    # no tyre carries more than mu_max g: a spike beyond it moves the low-pass no further
    limit = c[C_MU_MAX] * GRAVITY_MPS2
    ax = min(max(ax, -limit), limit)
    ay = min(max(ay, -limit), limit)
    if state[S_STARTED] == 0.0:
        state[S_AX] = ax
        state[S_AY] = ay
        state[S_STARTED] = 1.0
    else:
        gain = 1.0 - math.exp(-1.0 / (REACH_TIME_CONSTANT_S * c[C_RATE_HZ]))
        state[S_AX] += (ax - state[S_AX]) * gain
        state[S_AY] += (ay - state[S_AY]) * gain
    use = math.hypot(state[S_AX], state[S_AY]) / GRAVITY_MPS2
    state[S_REACH] = max(state[S_REACH], min(use / REACH_UTILISATION, c[C_MU_MAX]))


@numba.njit(cache=True, nogil=True)
def report_shape_reach(
    x: NDArray[np.float64], state: NDArray[np.float64], std: NDArray[np.float64]
) -> None:
    """Raise each wheel's reported ``std`` (4,) so that mu_w + 2 std_w reaches U, the reach
    in ``state`` (S_SIZE,), from the wheels' estimates ``x`` (module docstring)."""
    for w in range(4):
        gap = 0.5 * (state[S_REACH] - x[w])
        if gap > std[w]:
            std[w] = gap
