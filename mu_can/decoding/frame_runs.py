"""A run of received frames decoded in one compiled call, with the steps due between them.

Replay decodes every configured frame of a log: through :meth:`SignalDecoder.decode
<mu_can.decoding.decoder.SignalDecoder.decode>` that is a dict look-up, the E2E library's
CRC, the alive counter in Python and the compiled field store, each a call from Python, and
the replay's loop around them. :func:`decode_frames` does the same per frame in one
call for a run of frames the candump reader found column-wise: the E2E Profile 1 and 2 CRCs
(reimplemented here; the ``e2e`` library is their oracle in the tests), the counter check of
:class:`~mu_can.decoding.e2e.CounterMonitor`, the field store, and, before each frame, the
inputs of every estimator step due (what :meth:`SignalDecoder.inputs_at
<mu_can.decoding.decoder.SignalDecoder.inputs_at>` gives), queued for a run of steps. The
decoder's state (values, stamps, counts, counter references) is the daemon's per-frame
path's, so both paths may take turns on one log.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.decoding.compiled_fields import store_fields
from mu_can.decoding.e2e import CounterMonitor, E2EConfig, E2EProfile

# Columns of a message's integer row.
(LENGTH, PROFILE, DATA_ID, CHECK_CRC, CHECK_COUNTER, MODULUS, MAX_DELTA, RESYNC_NS,
 FIELDS_START, FIELDS_STOP) = range(10)
MESSAGE_COLUMNS = 10

PROFILE_CODES = {E2EProfile.NONE: 0, E2EProfile.P01: 1, E2EProfile.P02: 2}

# A counter reference's columns: the last counter (-1: none) and its frame's time [ns].
LAST, LAST_T_NS = 0, 1

# The clock's entries: the next step's time [ns], whether it is set, the step period and the
# gap that re-anchors [ns], the steps queued, and why the last call stopped.
NEXT_STEP, STARTED, PERIOD, RESYNC_GAP, QUEUED, STOPPED = range(6)
CLOCK_SIZE = 6

# Why decode_frames stopped: every frame done; the step queue full; a time jump at the frame.
DONE, QUEUE_FULL, JUMP = range(3)

# The decoder's counts, in the order of mu_can.decoding.decoder.COUNT_NAMES.
_USED, _WRONG_DLC, _CRC, _COUNTER, _NAN, _OUT_OF_RANGE, _IGNORED = range(7)


def _crc8_table(polynomial: int) -> NDArray[np.uint8]:
    """The byte-at-a-time table of the MSB-first CRC-8 of ``polynomial``."""
    table = np.zeros(256, dtype=np.uint8)
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ polynomial) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table[byte] = crc
    return table


# Profile 1: CRC-8 SAE J1850 (0x1D); Profile 2: CRC-8H2F (0x2F). Module constants, which
# numba compiles in.
_SAE_J1850 = _crc8_table(0x1D)
_H2F = _crc8_table(0x2F)


@numba.njit(cache=True, nogil=True)
def p01_crc(payload: NDArray[np.uint8], data_id: int) -> int:
    """The E2E Profile 1 CRC of ``payload`` (data ID mode BOTH, CRC in byte 0): over the
    data ID's low and high byte, then every byte but the CRC's, from 0 without final XOR."""
    crc = _SAE_J1850[data_id & 0xFF]
    crc = _SAE_J1850[crc ^ ((data_id >> 8) & 0xFF)]
    for i in range(1, payload.shape[0]):
        crc = _SAE_J1850[crc ^ payload[i]]
    return int(crc)


@numba.njit(cache=True, nogil=True)
def p02_crc(payload: NDArray[np.uint8], data_id_list: NDArray[np.uint8]) -> int:
    """The E2E Profile 2 CRC of ``payload`` (CRC in byte 0, counter in the low nibble of
    byte 1): over every byte but the CRC's, then the data ID the counter selects, from 0xFF
    with final XOR 0xFF."""
    crc = np.uint8(0xFF)
    for i in range(1, payload.shape[0]):
        crc = _H2F[crc ^ payload[i]]
    crc = _H2F[crc ^ data_id_list[payload[1] & 0x0F]]
    return int(crc ^ np.uint8(0xFF))


@numba.njit(cache=True, nogil=True)
def _counter_accepts(reference: NDArray[np.int64], counter: int, t_ns: int, modulus: int,
                     max_delta: int, resync_ns: int) -> bool:
    """:meth:`CounterMonitor.accept <mu_can.decoding.e2e.CounterMonitor.accept>` on the
    reference ``(last, last_t_ns)``, updated in place."""
    if counter >= modulus:
        return False
    gap_ns = t_ns - reference[LAST_T_NS]
    reference[LAST_T_NS] = t_ns
    if reference[LAST] < 0 or gap_ns > resync_ns:
        reference[LAST] = counter
        return True
    delta = (counter - reference[LAST]) % modulus
    if delta == 0:
        return False
    reference[LAST] = counter
    return bool(delta <= max_delta)


@numba.njit(cache=True, nogil=True)
def fresh_inputs(t_ns: int, values: NDArray[np.float64], stamps_ns: NDArray[np.int64],
                 timeout_ns: NDArray[np.int64], out: NDArray[np.float64]) -> None:
    """The latest values no older than their timeouts into ``out`` (NaN otherwise): the
    inputs of a step at ``t_ns``."""
    for slot in range(values.shape[0]):
        out[slot] = values[slot] if t_ns - stamps_ns[slot] <= timeout_ns[slot] else np.nan


@numba.njit(cache=True, nogil=True)
def _decode(t_ns: int, m: int, payload: NDArray[np.uint8], messages: NDArray[np.int64],
            data_id_lists: NDArray[np.uint8], counters: NDArray[np.int64],
            layout: NDArray[np.uint64], scaling: NDArray[np.float64], slots: NDArray[np.int64],
            values: NDArray[np.float64], stamps: NDArray[np.int64]) -> int:
    """The count one frame of message ``m`` adds to: used, or the reason it is rejected."""
    if m < 0:
        return _IGNORED
    message = messages[m]
    if payload.shape[0] != message[LENGTH]:
        return _WRONG_DLC
    if message[CHECK_CRC]:
        if message[PROFILE] == 1:
            ok = p01_crc(payload, message[DATA_ID]) == payload[0] and payload[1] & 0x0F != 0x0F
        else:
            ok = p02_crc(payload, data_id_lists[m]) == payload[0]
        if not ok:
            return _CRC
    if message[CHECK_COUNTER] and not _counter_accepts(
            counters[m], payload[1] & 0x0F, t_ns, message[MODULUS], message[MAX_DELTA],
            message[RESYNC_NS]):
        return _COUNTER
    start, stop = message[FIELDS_START], message[FIELDS_STOP]
    if store_fields(payload, layout[start:stop], scaling[start:stop], slots[start:stop], values,
                    stamps, t_ns):
        return _OUT_OF_RANGE
    return _USED


@numba.njit(cache=True, nogil=True)
def decode_frames(
    first: int, t_ns: NDArray[np.int64], message: NDArray[np.int64], data: NDArray[np.uint8],
    data_start: NDArray[np.int64], data_stop: NDArray[np.int64],
    messages: NDArray[np.int64], data_id_lists: NDArray[np.uint8], counters: NDArray[np.int64],
    layout: NDArray[np.uint64], scaling: NDArray[np.float64], slots: NDArray[np.int64],
    values: NDArray[np.float64], stamps: NDArray[np.int64], timeout_ns: NDArray[np.int64],
    counts: NDArray[np.int64], clock: NDArray[np.int64], queue_t_ns: NDArray[np.int64],
    queue_signals: NDArray[np.float64], queue_integrity: NDArray[np.int64],
    queue_counter: NDArray[np.int64],
) -> int:
    """Decode frames ``first`` on, each after queueing the steps due before it; stop early
    where Python must act.

    Parameters
    ----------
    first
        The frame to start at.
    t_ns, message, data, data_start, data_stop
        (n,) each frame's time [ns], its message's row in ``messages`` (-1: not configured),
        and its payload ``data[data_start:data_stop]``.
    messages, data_id_lists, counters
        Per configured message: its :data:`MESSAGE_COLUMNS` integers, its Profile 2 data ID
        list (16 bytes), its counter reference (updated).
    layout, scaling, slots
        The messages' field tables (:mod:`~mu_can.decoding.compiled_fields`), one after the
        other, each message's rows from ``FIELDS_START`` to ``FIELDS_STOP``.
    values, stamps, timeout_ns
        The decoder's latest values and their times [ns] (updated), and their timeouts [ns].
    counts
        The decoder's counts (updated).
    clock
        :data:`CLOCK_SIZE` entries (updated): the step clock, the queue's length, and why
        the call stopped (:data:`DONE`, :data:`QUEUE_FULL`, :data:`JUMP`).
    queue_t_ns, queue_signals, queue_integrity, queue_counter
        The step queue: each step's time, inputs and the E2E rejections counted before it.

    Returns
    -------
    int
        The frame to go on from: ``n`` when done; at a jump the frame that jumped, not yet
        decoded; with the queue full the next frame, maybe with more steps due before it.
    """
    period = clock[PERIOD]
    gap = clock[RESYNC_GAP]
    next_step = clock[NEXT_STEP]
    queued = clock[QUEUED]
    capacity = queue_t_ns.shape[0]
    for i in range(first, t_ns.shape[0]):
        t = t_ns[i]
        if not clock[STARTED]:
            clock[STARTED] = 1
            next_step = t
        elif t < next_step - period or t - next_step > gap:
            clock[NEXT_STEP] = next_step
            clock[QUEUED] = queued
            clock[STOPPED] = JUMP
            return i
        while next_step < t:
            fresh_inputs(next_step, values, stamps, timeout_ns, queue_signals[queued])
            queue_t_ns[queued] = next_step
            queue_integrity[queued] = counts[_CRC] + counts[_COUNTER]
            queue_counter[queued] = counts[_COUNTER]
            queued += 1
            next_step += period
            if queued == capacity:
                clock[NEXT_STEP] = next_step
                clock[QUEUED] = queued
                clock[STOPPED] = QUEUE_FULL
                return i
        payload = data[data_start[i] : data_stop[i]]
        counts[_decode(t, message[i], payload, messages, data_id_lists, counters, layout,
                       scaling, slots, values, stamps)] += 1
    clock[NEXT_STEP] = next_step
    clock[QUEUED] = queued
    clock[STOPPED] = DONE
    return int(t_ns.shape[0])


class RunMessage(NamedTuple):
    """One configured message as :class:`RunTables` takes it."""

    key: tuple[int, bool]
    length: int
    protection: E2EConfig
    check_crc: bool
    counter: CounterMonitor | None
    max_delta: int
    resync_ns: int
    layout: NDArray[np.uint64]
    scaling: NDArray[np.float64]
    slots: NDArray[np.int64]


class RunTables:
    """The configured messages as :func:`decode_frames` reads them, and their counter
    references, which the per-frame path's :class:`CounterMonitor` objects share by copy.

    Parameters
    ----------
    messages
        Every configured message, each with a field table.
    """

    def __init__(self, messages: Sequence[RunMessage]) -> None:
        self.index = {m.key: k for k, m in enumerate(messages)}
        """Message key -> row."""
        rows = []
        start = 0
        for m in messages:
            stop = start + m.slots.shape[0]
            protected = m.protection.profile is not E2EProfile.NONE
            rows.append((m.length, PROFILE_CODES[m.protection.profile], m.protection.data_id,
                         int(protected and m.check_crc), int(m.counter is not None),
                         m.protection.counter_modulus, m.max_delta, m.resync_ns, start, stop))
            start = stop
        self.messages = np.array(rows, dtype=np.int64).reshape(len(messages), MESSAGE_COLUMNS)
        self.data_id_lists = np.zeros((len(messages), 16), dtype=np.uint8)
        for k, m in enumerate(messages):
            if m.protection.profile is E2EProfile.P02:
                self.data_id_lists[k] = np.frombuffer(m.protection.data_id_list, dtype=np.uint8)
        self.layout = np.ascontiguousarray(
            np.concatenate([m.layout for m in messages]).reshape(start, 4), dtype=np.uint64)
        self.scaling = np.ascontiguousarray(
            np.concatenate([m.scaling for m in messages]).reshape(start, 6), dtype=np.float64)
        self.slots = np.ascontiguousarray(np.concatenate([m.slots for m in messages]),
                                          dtype=np.int64)
        self.counters = np.zeros((len(messages), 2), dtype=np.int64)
        self._monitors = [(k, m.counter) for k, m in enumerate(messages) if m.counter is not None]

    def load_counters(self) -> None:
        """Copy the per-frame path's counter references in."""
        for k, monitor in self._monitors:
            self.counters[k] = monitor.reference

    def store_counters(self) -> None:
        """Copy the counter references back to the per-frame path."""
        for k, monitor in self._monitors:
            last, last_t_ns = self.counters[k].tolist()
            monitor.reference = (last, last_t_ns)
