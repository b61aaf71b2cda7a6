"""The compiled formatting of a run of the estimate table's rows into their text's bytes.

Replay writes the estimate table (:mod:`mu_can.loop.estimate_table`) a run of steps at a
time. Rather than format each value printf-style in Python, :func:`format_rows` writes a
run's rows as ASCII into a preallocated buffer in one pass.
It lives beside the other compiled sources (:data:`mu_can.kernels.SOURCES`) so that the
build compiles it ahead of time with the kernels.

It only writes a row where it can prove the text of the Python path (``"%.5f" % x``, which
rounds the double's exact binary value correctly, halves to even): it rounds the scaled
value ``x * 1e5`` to the nearest integer, right unless the exact product lies within the
multiplication's rounding error of a half. A row with a value near a half, a NaN, an
infinity, a -0.0, a magnitude of 2**51 / 1e5 (about 2.3e10) or more (where every fraction
is that near a half), or the one time or status an int64 cannot negate, is left for the
caller to format in Python.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba

ROW_VALUES = 15
"""Columns of ``rows``: the 8 mu and std, then the 7 levels; the status goes between."""

_INT64_MIN = -(2**63)
_SCALE = 100000.0  # five decimals
_SCALE_DIGITS = 5
_MICROS_PER_S = 1_000_000
_MICRO_DIGITS = 6
# Below 2**52 the scaled value's fraction is exact, and its rounding error, at most half an
# ulp (2**-53 of it), is half the margin kept from a half.
_SCALED_LIMIT = 2.0**52
_HALF_MARGIN = 2.0**-52
_MAX_VALUE_BYTES = 1 + 11 + 1 + _SCALE_DIGITS  # sign, digits below 2**52 / 1e5, dot, decimals
_MAX_TIME_BYTES = 1 + 10 + 1 + _MICRO_DIGITS  # an int64 of ns has at most 10 digits of s
_MAX_STATUS_BYTES = 20  # sign and the 19 digits of an int64

MAX_ROW_BYTES = (_MAX_TIME_BYTES + ROW_VALUES * _MAX_VALUE_BYTES + _MAX_STATUS_BYTES
                 + ROW_VALUES + 2)
"""The longest row :func:`format_rows` writes, its 16 commas and newline included [bytes]."""

_MINUS, _DOT, _COMMA, _NEWLINE, _ZERO = 45, 46, 44, 10, 48
_TEN = np.uint64(10)
_STATUS_COLUMN = 8  # the status's place among the values: after the 8 mu and std


@numba.njit(cache=True, nogil=True)
def _put_digits(out: NDArray[np.uint8], at: int, value: int, width: int) -> int:
    """Write the decimal digits of ``value`` >= 0 at ``out[at]``, zero-padded to ``width``;
    return the position after them."""
    # unsigned: numba's int64 // and % round towards -inf as Python's do, and the sign
    # fix-ups that costs are a large share of a row's formatting
    digits = np.uint64(value)
    n = 1
    probe = digits
    while probe >= _TEN:
        probe //= _TEN
        n += 1
    n = max(n, width)
    for i in range(n - 1, -1, -1):
        out[at + i] = _ZERO + np.uint8(digits % _TEN)
        digits //= _TEN
    return at + n


@numba.njit(cache=True, nogil=True)
def _put_value(out: NDArray[np.uint8], at: int, x: float) -> int:
    """Write ``"%.5f" % x`` at ``out[at]``; return the position after it, or -1 where the
    text is Python's to decide (nothing meaningful written)."""
    magnitude = math.fabs(x)
    scaled = magnitude * _SCALE
    if not scaled < _SCALED_LIMIT or (x == 0.0 and math.copysign(1.0, x) < 0.0):
        return -1  # NaN, an infinity, too large for an exact fraction, or -0.0
    whole = math.floor(scaled)
    fraction = scaled - whole
    if math.fabs(fraction - 0.5) <= scaled * _HALF_MARGIN:
        return -1  # the exact product may be a half, or on the other side of one
    units = int(whole) + (1 if fraction > 0.5 else 0)
    if x < 0.0:
        out[at] = _MINUS
        at += 1
    at = _put_digits(out, at, units // 100000, 1)
    out[at] = _DOT
    at = _put_digits(out, at + 1, units % 100000, _SCALE_DIGITS)
    return at


@numba.njit(cache=True, nogil=True)
def _put_row(t_ns: int, status: int, values: NDArray[np.float64], out: NDArray[np.uint8],
             at: int) -> int:
    """Write one row at ``out[at]``; return the position after it, or -1 if it is Python's."""
    if t_ns == _INT64_MIN or status == _INT64_MIN:
        return -1
    # the time as format_time_s: the sign, then the whole microseconds of its magnitude
    if t_ns < 0:
        out[at] = _MINUS
        at += 1
    micros = abs(t_ns) // 1000
    at = _put_digits(out, at, micros // _MICROS_PER_S, 1)
    out[at] = _DOT
    at = _put_digits(out, at + 1, micros % _MICROS_PER_S, _MICRO_DIGITS)
    for k in range(ROW_VALUES):
        if k == _STATUS_COLUMN:
            out[at] = _COMMA
            at += 1
            if status < 0:
                out[at] = _MINUS
                at += 1
            at = _put_digits(out, at, abs(status), 1)
        out[at] = _COMMA
        at = _put_value(out, at + 1, values[k])
        if at < 0:
            return -1
    out[at] = _NEWLINE
    return at + 1


@numba.njit(cache=True, nogil=True)
def format_rows(t_ns: NDArray[np.int64], status: NDArray[np.int64],
                rows: NDArray[np.float64], out: NDArray[np.uint8],
                ends: NDArray[np.int64]) -> int:
    """Write the rows of ``n`` steps as the estimate table's ASCII text into ``out``, one
    after the other: the times ``t_ns`` (n,) [ns], status bits (n,) and ``rows`` (n, 15).

    ``ends[i]`` is where row ``i`` ends in ``out``; a row left to Python ends where it starts
    (nothing of it is written, a written row is never empty). Returns the number of rows
    left to Python, or -1 (nothing written) if ``out`` holds fewer than
    ``n * MAX_ROW_BYTES`` bytes, ``status``, ``rows`` or ``ends`` fewer than ``n`` entries,
    or ``rows`` not 15 columns.
    """
    n = t_ns.shape[0]
    if (out.shape[0] < n * MAX_ROW_BYTES or ends.shape[0] < n or status.shape[0] < n
            or rows.shape[0] < n or rows.shape[1] != ROW_VALUES):
        return -1
    unsure = 0
    at = 0
    for i in range(n):
        end = _put_row(t_ns[i], status[i], rows[i], out, at)
        if end < 0:
            unsure += 1
        else:
            at = end
        ends[i] = at
    return unsure
