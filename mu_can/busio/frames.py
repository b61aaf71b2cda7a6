"""The CAN frame record that log readers yield and replay consumes.

A ``Frame`` is a plain tuple so that building millions of them while reading a log stays cheap;
timestamps are integer nanoseconds, like every time below the daemon.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from itertools import repeat
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

MAX_STANDARD_ID = 0x7FF
MAX_EXTENDED_ID = 0x1FFFFFFF
MAX_CLASSIC_LEN = 8

# A wanted ID as ``(arbitration_id, is_extended_id)``: the same number is a different frame in
# the two formats, so the format is part of the key.
FrameKey = tuple[int, bool]


class Frame(NamedTuple):
    """One CAN frame as recorded: receive time [ns], identifier, payload and flags.

    Attributes
    ----------
    t_ns
        Receive timestamp [ns] as the log states it (epoch or relative, per the log).
    arbitration_id
        The 11-bit or 29-bit identifier, without any format flag bits.
    is_extended_id
        True for the 29-bit format, as the log writes the frame, whatever the ID's value.
    data
        Payload bytes; ``len(data)`` is the frame's length.
    is_fd, is_remote, is_error
        Frame kind flags; the readers yield classic data frames only, so these are False there.
    channel
        Interface name as the log states it, ``""`` when the log has none.
    """

    t_ns: int
    arbitration_id: int
    is_extended_id: bool
    data: bytes
    is_fd: bool
    is_remote: bool
    is_error: bool
    channel: str


def frames_from_columns(t_ns: Iterable[int], arbitration_ids: Iterable[int],
                        extended: Iterable[bool], payloads: Iterable[bytes],
                        channels: Iterable[str]) -> Iterator[Frame]:
    """Classic data frames (not remote, error or FD) from their columns, as ``Frame`` tuples."""
    no = repeat(False)
    rows = zip(t_ns, arbitration_ids, extended, payloads, no, no, no, channels, strict=False)
    # Built without NamedTuple.__new__, a Python-level call per frame.
    return map(tuple.__new__, repeat(Frame), rows)


class FrameBatch(NamedTuple):
    """Classic data frames of a log held column-wise, in file order: what the candump reader's
    compiled scan found in a chunk, for a consumer that takes them as arrays.

    Attributes
    ----------
    t_ns
        (n,) each frame's receive time [ns].
    key
        (n,) each frame's row in ``keys``.
    keys
        The frame keys the rows of ``key`` name.
    data
        The payloads, one after the other; frame ``i``'s is ``data[data_start[i]:data_stop[i]]``.
    data_start, data_stop
        (n,) each frame's span in ``data``.
    channels
        The interface name of every frame, or of each frame.
    """

    t_ns: NDArray[np.int64]
    key: NDArray[np.int64]
    keys: tuple[FrameKey, ...]
    data: NDArray[np.uint8]
    data_start: NDArray[np.int64]
    data_stop: NDArray[np.int64]
    channels: str | list[str]

    def frames(self) -> Iterator[Frame]:
        """The batch's frames as ``Frame`` tuples."""
        ids = np.array([can_id for can_id, _ in self.keys], dtype=np.int64)[self.key]
        extended = np.array([ext for _, ext in self.keys], dtype=bool)[self.key]
        blob = self.data.tobytes()
        payloads = map(blob.__getitem__, map(slice, self.data_start.tolist(),
                                             self.data_stop.tolist()))
        channels = repeat(self.channels) if isinstance(self.channels, str) else self.channels
        return frames_from_columns(self.t_ns.tolist(), ids.tolist(), extended.tolist(),
                                   payloads, channels)


def check_frame_keys(wanted_ids: Iterable[FrameKey]) -> frozenset[FrameKey]:
    """Return ``wanted_ids`` as a frozenset, having checked that each ID fits its format.

    Parameters
    ----------
    wanted_ids
        ``(arbitration_id, is_extended_id)`` pairs.

    Raises
    ------
    ValueError
        If an ID is negative or too large for its format.
    """
    keys = frozenset((int(can_id), bool(extended)) for can_id, extended in wanted_ids)
    for can_id, extended in keys:
        limit = MAX_EXTENDED_ID if extended else MAX_STANDARD_ID
        if not 0 <= can_id <= limit:
            kind = "extended" if extended else "standard"
            raise ValueError(f"wanted ID 0x{can_id:X} does not fit the {kind} format")
    return keys
