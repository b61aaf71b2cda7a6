"""The signs of the wheel speeds and the speed signal, judged against each other.

While the car moves, its four wheels roll forward with it: a wheel speed that reads the
negative of the others is sent with the opposite sign, not off in radius (a radius is a few
percent, never the reading's sign), and a speed signal that reads the negative of the wheels
likewise. A field of the DBC that carries no sign saturates such a reading at 0. The
calibration of :mod:`~mu_can.estimator.wheel_calibration` would take either for a factor far
off and flag WHEEL_RADIUS_MISMATCH or SPEED_SIGNAL_MISMATCH, which do not name the fix.

A wheel reads 0 legitimately only when it locks, and it locks only under braking: evidence
is taken where the car is not braking and moves well beyond a wheel speed sensor's
resolution. A reading at or below :data:`_STILL_MPS` there disagrees, one of at least half
the reference agrees; their running mean over about a second beyond 0.5 flags the sign, and
only agreement clears it, as the other signs' checks in
:mod:`~mu_can.estimator.conditioning` do.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.signals import Signal
from mu_can.estimator.status import Status
from mu_can.estimator.vehicle_speed import BRAKING_MPS2

# Slots of the sign check's array; reading slots 0-3 are the wheels FL FR RL RR, 4 the speed
# signal.
S_DISSENT = 0  # each reading's running mean disagreement with the others, in [-1, 1], 5 slots
S_FLIPPED = 5  # 1 from that mean's exceeding _FLIP_ON until it falls below 0, 5 slots
S_SIZE = 10
SPEED_SIGNAL = 4

# Evidence needs the reference beyond this [m/s] (a wheel speed sensor's count is then far
# finer than the reading), a reading at or below this [m/s] is against it, one of at least
# this share of it agrees.
_EVIDENCE_MPS = 5.0
_STILL_MPS = 1.0
_AGREE_SHARE = 0.5
_DISSENT_STEPS_S = 1.0
_FLIP_ON = 0.5

_SPEED = int(Signal.SPEED)
_AX = int(Signal.ACCEL_X)
_SIGN_SUSPECT = int(Status.SIGN_SUSPECT)
_RADIUS_MISMATCH = int(Status.WHEEL_RADIUS_MISMATCH)
_SPEED_MISMATCH = int(Status.SPEED_SIGNAL_MISMATCH)


@numba.njit(cache=True, nogil=True)
def _median_of_three(a: float, b: float, c: float) -> float:
    """The middle one of three values (NaN if any is NaN)."""
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return math.nan
    return max(min(a, b), min(max(a, b), c))


@numba.njit(cache=True, nogil=True)
def _judge(s: NDArray[np.float64], slot: int, reading: float, reference: float,
           gain: float) -> None:
    """Average one step's disagreement of ``reading`` with ``reference`` into slot ``slot``
    (no evidence unless the reference moves and the reading is finite)."""
    if not (reference >= _EVIDENCE_MPS and math.isfinite(reading)):
        return
    if reading <= _STILL_MPS:
        dissent = 1.0
    elif reading >= _AGREE_SHARE * reference:
        dissent = -1.0
    else:
        return
    s[S_DISSENT + slot] += (dissent - s[S_DISSENT + slot]) * gain
    if s[S_DISSENT + slot] > _FLIP_ON:
        s[S_FLIPPED + slot] = 1.0
    elif s[S_DISSENT + slot] < 0.0:
        s[S_FLIPPED + slot] = 0.0


@numba.njit(cache=True, nogil=True)
def judge_speed_signs(s: NDArray[np.float64], signals: NDArray[np.float64],
                      rate_hz: float) -> int:
    """Judge each wheel speed of ``signals`` against the median of the other three, and the
    speed signal against the wheels not flipped, into the sign check's array ``s``
    (``S_SIZE``,); returns the mask of the readings flipped: bit w for wheel w, bit
    :data:`SPEED_SIGNAL` for the speed signal."""
    gain = min(1.0, 1.0 / (_DISSENT_STEPS_S * rate_hz))
    if signals[_AX] > BRAKING_MPS2:  # not braking: no wheel can lock (NaN: no evidence)
        for w in range(4):
            # the other three, in order: wheels w+1, w+2, w+3 modulo 4
            reference = _median_of_three(signals[(w + 1) % 4], signals[(w + 2) % 4],
                                         signals[(w + 3) % 4])
            _judge(s, w, signals[w], reference, gain)
    total = 0.0
    count = 0
    for w in range(4):
        if s[S_FLIPPED + w] == 0.0 and math.isfinite(signals[w]):
            total += signals[w]
            count += 1
    if count >= 2:
        _judge(s, SPEED_SIGNAL, signals[_SPEED], total / count, gain)
    mask = 0
    for i in range(5):
        if s[S_FLIPPED + i] != 0.0:
            mask |= 1 << i
    return mask


@numba.njit(cache=True, nogil=True)
def speed_sign_in_doubt(s: NDArray[np.float64]) -> bool:
    """True while some reading's mean disagreement leans to a flipped sign (above 0)."""
    for i in range(5):
        if s[S_DISSENT + i] > 0.0:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def speed_sign_flags(mask: int) -> int:
    """The status bits of a :func:`judge_speed_signs` mask: SIGN_SUSPECT for any flipped
    reading, with WHEEL_RADIUS_MISMATCH for a wheel and SPEED_SIGNAL_MISMATCH for the speed
    signal, as neither reading can be calibrated (those bits' consumers, the flagged wheel's
    hold and v_x's choice of reference, then leave it out)."""
    flags = 0
    if mask & 0xF:
        flags |= _SIGN_SUSPECT | _RADIUS_MISMATCH
    if mask & (1 << SPEED_SIGNAL):
        flags |= _SIGN_SUSPECT | _SPEED_MISMATCH
    return flags
