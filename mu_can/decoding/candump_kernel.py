"""The compiled scan of a chunk of candump text for the lines of a few wanted IDs.

The candump reader (:mod:`mu_can.busio.candump`) searches each chunk of a log for the
`` ID#`` of the wanted IDs when they are few, and decodes only the lines found. Done with a
regular expression and column-wise Python, that is several Python operations a line; this
kernel does the search and the decoding of the found lines in one pass over the chunk's bytes.
It lives among the compiled sources (:data:`mu_can.kernels.SOURCES`) so that the build
compiles it ahead of time with the other kernels.

It only answers where it can prove the answer of the reader's Python path
(``decode_sparse_chunk`` of :mod:`mu_can.busio._candump_batch`): every line opens with ``(``,
no tab or NUL anywhere, no error frame's ID, and every line found a clean classic data frame
(stamp ``(SECONDS.FRACTION)`` of one layout, a channel, the ID, ``#``, up to 8 bytes of hex
and python-can's optional direction). Anything else returns :data:`UNSURE`, and the caller
runs the Python path, which counts the odd lines by their reasons.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba

UNSURE = -1
""":func:`scan_sparse_chunk`'s answer where the Python path must decide."""

ROW_COLUMNS = 7
"""Columns of a found frame's row: :data:`T_NS` to :data:`CHANNEL_STOP`."""

T_NS, KEY, CASE, DATA_START, DATA_STOP, CHANNEL_START, CHANNEL_STOP = range(ROW_COLUMNS)

SAME_CHANNEL, N_LINES, NEW_CASE = range(3)
"""Indices in ``info``: 1 if every found frame's channel is the first one's (else 0), the
chunk's number of lines, and 1 if an ID text was found in a case ``known`` does not mark."""

INFO_SIZE = 6

# info's other entries: the found stamps' width and the position of their dot (0: no line
# yet), and the found lines' word count (4, or 5 with a direction)
_WIDTH, _DOT, _WORDS = 3, 4, 5

# Up to 10 seconds digits, the first at most 8, as the Python path: the ns count fits an int64.
_MAX_SEC_DIGITS = 10
_MAX_FRAC_DIGITS = 9
_MAX_DATA_CHARS = 16

_NUL, _TAB, _NEWLINE, _SPACE = 0, 9, 10, 32
_HASH, _OPEN, _CLOSE, _DOT_CHAR = 35, 40, 41, 46
_ZERO, _NINE, _TWO, _EIGHT = 48, 57, 50, 56


@numba.njit(cache=True, nogil=True)
def _is_space(c: int) -> bool:
    """Whether ``c`` is a separator of ``str.split()`` in a line: ASCII whitespace, the
    information separators 0x1C-0x1F included (the newline ends the line first)."""
    return c == _SPACE or 11 <= c <= 13 or 28 <= c <= 31


@numba.njit(cache=True, nogil=True)
def _hex_value(c: int) -> int:
    """The value of the hex digit ``c`` in either case, -1 if it is none."""
    if _ZERO <= c <= _NINE:
        return c - _ZERO
    if 65 <= c <= 70:
        return c - 55
    if 97 <= c <= 102:
        return c - 87
    return -1


@numba.njit(cache=True, nogil=True)
def _stamp_ns(text: NDArray[np.uint8], start: int, stop: int, info: NDArray[np.int64]) -> int:
    """The ns of the stamp ``text[start:stop]`` if it has the layout of the chunk's first
    found stamp (which sets it), else -1."""
    width = stop - start
    if info[_WIDTH] == 0:
        dot = -1
        for i in range(start, stop):
            if text[i] == _DOT_CHAR:
                dot = i - start
                break
        sec_digits = dot - 1
        frac_digits = width - dot - 2
        if not (1 <= sec_digits <= _MAX_SEC_DIGITS and 1 <= frac_digits <= _MAX_FRAC_DIGITS):
            return -1
        info[_WIDTH] = width
        info[_DOT] = dot
    dot = info[_DOT]
    if width != info[_WIDTH] or text[start] != _OPEN or text[start + dot] != _DOT_CHAR:
        return -1
    if text[stop - 1] != _CLOSE:
        return -1
    seconds = 0
    for i in range(start + 1, start + dot):
        c = text[i]
        if not _ZERO <= c <= _NINE:
            return -1
        seconds = seconds * 10 + (c - _ZERO)
    if dot - 1 == _MAX_SEC_DIGITS and text[start + 1] > _EIGHT:
        return -1
    fraction = 0
    scale = 1_000_000_000
    for i in range(start + dot + 1, stop - 1):
        c = text[i]
        if not _ZERO <= c <= _NINE:
            return -1
        fraction = fraction * 10 + (c - _ZERO)
        scale //= 10
    return seconds * 1_000_000_000 + fraction * scale


@numba.njit(cache=True, nogil=True)
def _scan_line(
    text: NDArray[np.uint8], start: int, space: int, hash_at: int, row: NDArray[np.int64],
    blob: NDArray[np.uint8], blob_at: int, info: NDArray[np.int64],
) -> int:
    """Decode the line from ``start`` whose ID opens after ``space`` and ends at the ``#`` at
    ``hash_at`` into ``row`` (time, data and channel columns) and its bytes into ``blob`` from
    ``blob_at``; return the blob's new end, or -1 if the line is not provably clean."""
    # stamp and channel: two words before the ID's space, no '#' among them
    i = start
    while i < space and not _is_space(text[i]):
        if text[i] == _HASH:
            return -1
        i += 1
    stamp_stop = i
    while i < space and _is_space(text[i]):
        i += 1
    channel_start = i
    while i < space and not _is_space(text[i]):
        c = text[i]
        if c == _HASH or c == _OPEN:
            return -1
        i += 1
    channel_stop = i
    if channel_start == channel_stop or stamp_stop == start:
        return -1
    while i < space and _is_space(text[i]):
        i += 1
    if i != space:
        return -1
    # the data: pairs of hex digits up to whitespace or the line's end
    i = hash_at + 1
    n_bytes = 0
    while True:
        c = text[i]
        if c == _NEWLINE or _is_space(c):
            break
        high = _hex_value(c)
        low = _hex_value(text[i + 1])
        if high < 0 or low < 0 or n_bytes * 2 >= _MAX_DATA_CHARS:
            return -1
        blob[blob_at + n_bytes] = high * 16 + low
        n_bytes += 1
        i += 2
    # then nothing, or python-can's one-letter direction, before the newline
    words = 4
    while text[i] != _NEWLINE:
        c = text[i]
        if _is_space(c):
            i += 1
            continue
        if words == 5 or not (c == 82 or c == 84 or c == 114 or c == 116):  # R T r t
            return -1
        if not (text[i + 1] == _NEWLINE or _is_space(text[i + 1])):
            return -1
        words = 5
        i += 1
    if info[_WORDS] == 0:
        info[_WORDS] = words
    elif info[_WORDS] != words:
        return -1
    t_ns = _stamp_ns(text, start, stamp_stop, info)
    if t_ns < 0:
        return -1
    row[T_NS] = t_ns
    row[DATA_START] = blob_at
    row[DATA_STOP] = blob_at + n_bytes
    row[CHANNEL_START] = channel_start
    row[CHANNEL_STOP] = channel_stop
    return blob_at + n_bytes


@numba.njit(cache=True, nogil=True)
def _same_bytes(text: NDArray[np.uint8], a: int, b: int, length: int) -> bool:
    for i in range(length):
        if text[a + i] != text[b + i]:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def scan_sparse_chunk(
    text: NDArray[np.uint8], wanted: NDArray[np.int64], known: NDArray[np.bool_],
    rows: NDArray[np.int64], blob: NDArray[np.uint8], info: NDArray[np.int64],
) -> int:
    """Find and decode the lines of the ``wanted`` IDs in the candump text ``text``.

    Parameters
    ----------
    text
        Whole lines of ASCII, the last one ending in a newline.
    wanted
        (k, 2): each wanted ID and 1 if it is extended (8 hex digits), else 0.
    known
        (k, 256): the cases of each ID's text (as ``rows`` gives them) the caller has seen.
    rows
        (n, :data:`ROW_COLUMNS`), at least one row a line: each found frame's time [ns], its
        ID's row in ``wanted``, the case of its ID text (bit i set: digit i is a lower-case
        letter), its data's span in ``blob`` and its channel's in ``text``.
    blob
        At least 8 bytes a line: the found frames' payloads, one after the other.
    info
        :data:`INFO_SIZE` entries, zeroed: :data:`SAME_CHANNEL` and the scan's state.

    Returns
    -------
    int
        The number of frames found, in text order; :data:`UNSURE` if the chunk holds a line
        only the Python path can account for (nothing in the outputs is then meaningful).
    """
    n = text.shape[0]
    if n == 0 or text[0] != _OPEN or text[n - 1] != _NEWLINE:
        return UNSURE
    info[SAME_CHANNEL] = 1
    n_found = 0
    blob_at = 0
    line_start = 0
    last_found = -1
    for i in range(n):
        c = text[i]
        if c == _NEWLINE:
            if i + 1 < n and text[i + 1] != _OPEN:
                return UNSURE
            line_start = i + 1
            info[N_LINES] += 1
            continue
        if c == _TAB or c == _NUL:
            return UNSURE
        if c != _SPACE:
            continue
        # an error frame's ID opens with 20000 (CAN_ERR_FLAG and an error class < 0x1000)
        if (i + 5 < n and text[i + 1] == _TWO and text[i + 2] == _ZERO
                and text[i + 3] == _ZERO and text[i + 4] == _ZERO and text[i + 5] == _ZERO):
            return UNSURE
        value = 0
        case = 0
        k = 0
        while i + 1 + k < n:
            digit = _hex_value(text[i + 1 + k])
            if digit < 0:
                break
            if text[i + 1 + k] >= 97:
                case |= 1 << k
            value = value * 16 + digit
            k += 1
            if k > 8:
                break
        if not (k == 3 or k == 8) or i + 1 + k >= n or text[i + 1 + k] != _HASH:
            continue
        extended = 1 if k == 8 else 0
        key = -1
        for w in range(wanted.shape[0]):
            if wanted[w, 0] == value and wanted[w, 1] == extended:
                key = w
                break
        if key < 0:
            continue
        if line_start == last_found:
            return UNSURE  # a second ID on one line: the Python path rejects the line
        last_found = line_start
        row = rows[n_found]
        blob_at = _scan_line(text, line_start, i, i + 1 + k, row, blob, blob_at, info)
        if blob_at < 0:
            return UNSURE
        row[KEY] = key
        row[CASE] = case
        if not known[key, case]:
            info[NEW_CASE] = 1
        first = rows[0]
        length = row[CHANNEL_STOP] - row[CHANNEL_START]
        if info[SAME_CHANNEL] and (
                length != first[CHANNEL_STOP] - first[CHANNEL_START]
                or not _same_bytes(text, row[CHANNEL_START], first[CHANNEL_START], length)):
            info[SAME_CHANNEL] = 0
        n_found += 1
    return n_found
