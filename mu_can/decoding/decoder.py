"""Decode configured CAN frames into the estimator's SI input vector, with freshness.

The decoder is resolved once against the database; the per-frame path then does one dict
lookup, the DLC / E2E checks and one compiled call that extracts, checks and stores the bound
signals (:mod:`~mu_can.decoding.compiled_fields`); CAN FD payloads, 64-bit fields and IEEE
float signals go through :mod:`~mu_can.decoding.extraction` or the layout's general decode.
Frames on IDs that are not configured are only counted as ``ignored``. A configured frame
is either used or rejected for exactly one reason, checked in this order:

``wrong_dlc``
    payload length differs from the DBC's.
``crc``
    the E2E CRC does not match.
``counter``
    the E2E alive counter repeats, jumps too far, or is out of range.
``nan``
    a bound signal decodes to NaN or infinity (IEEE float signals).
``out_of_range``
    a bound signal lies outside its DBC [min|max] (transmitters send e.g. 0x8000 as "not
    available").

A frame is rejected as a whole: every signal bound in the reference messages is a required
input, so keeping the rest of a frame would not let the estimator update anyway.
"""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.decoding import e2e as e2e_
from mu_can.decoding import units
from mu_can.decoding.bindings import SignalBinding
from mu_can.decoding.compiled_fields import field_table, store_fields
from mu_can.decoding.errors import BindingError, E2EConfigError, UnitError
from mu_can.decoding.extraction import bit_field, extract, frame_fields
from mu_can.decoding.frame_runs import RunMessage, RunTables, decode_frames, fresh_inputs
from mu_can.decoding.layout import Layout, MessageLayout, SignalLayout
from mu_can.estimator.signals import N_SIGNALS, REQUIRED_SIGNALS, Signal

REJECT_REASONS = ("wrong_dlc", "crc", "counter", "nan", "out_of_range")
"""Why a configured frame can be rejected."""

COUNT_NAMES = ("used", *REJECT_REASONS, "ignored")
"""Keys of :attr:`SignalDecoder.counts`; ``ignored`` counts frames on unconfigured IDs."""

_USED, _WRONG_DLC, _CRC, _COUNTER, _NAN, _OUT_OF_RANGE, _IGNORED = range(len(COUNT_NAMES))

DEFAULT_TIMEOUT_S = 0.1
"""Signal timeout when neither the binding nor the DBC's ``GenMsgCycleTime`` gives one [s]."""

TIMEOUT_CYCLES = 3
"""Default timeout in cycle times of the message: tolerates two lost frames."""

_NEVER_NS = -(2**62)  # "never received": far in the past, yet t_ns - _NEVER_NS fits int64
_MAX_FLOAT = sys.float_info.max
_STANDARD_MASK = 0x7FF
_EXTENDED_MASK = 0x1FFFFFFF


@dataclass(frozen=True)
class ResolvedBinding:
    """A binding as resolved against the database (what ``check-config`` prints).

    Parameters
    ----------
    binding
        The binding as configured.
    frame_id, is_extended_id
        The message's arbitration ID and frame format, as the DBC defines them.
    gain
        DBC-scaled value -> SI value of the slot (unit, factor, steering ratio) [SI / unit].
    minimum, maximum
        Accepted range of the DBC-scaled value (DBC [min|max], else the raw range) [unit].
    timeout_s
        Age beyond which the value is stale [s].
    e2e_profile
        The message's E2E protection.
    """

    binding: SignalBinding
    frame_id: int
    is_extended_id: bool
    gain: float
    minimum: float
    maximum: float
    timeout_s: float
    e2e_profile: e2e_.E2EProfile


class _Frame:
    """Everything the per-frame path needs for one configured message, precomputed."""

    __slots__ = ("decode", "fields", "values", "length", "items", "ranges", "slots", "crc",
                 "scratch", "counter", "table", "payload", "run_message")

    def __init__(
        self,
        message: MessageLayout,
        items: tuple[tuple[str, int, float, float, float], ...],
        protection: e2e_.E2EConfig,
        settings: e2e_.E2ESettings,
        resync_ns: int,
    ) -> None:
        self.decode = message.decode_simple
        fields = [bit_field(message, message.get_signal_by_name(item[0])) for item in items]
        # The bound signals' bit fields, or None: then the message's general decode.
        self.fields = None if None in fields else frame_fields([f for f in fields if f is not None])
        self.values = [0.0] * len(items)
        self.length = message.length
        self.items = items  # (signal name, slot, gain, minimum, maximum)
        self.ranges = tuple((minimum, maximum) for _, _, _, minimum, maximum in items)
        self.slots = tuple((slot, gain) for _, slot, gain, _, _ in items)
        protected = protection.profile is not e2e_.E2EProfile.NONE
        self.crc = e2e_.crc_check(protection) if protected and settings.check_crc else None
        self.scratch = bytearray(message.length)
        # The compiled path's view of the scratch bytes, and its table (None: Python path).
        self.payload = np.frombuffer(self.scratch, dtype=np.uint8)
        self.table = (None if self.fields is None
                      else field_table(self.fields.fields, self.ranges, self.slots, self.length))
        self.counter = (
            e2e_.CounterMonitor(protection.counter_modulus, settings.max_delta_counter, resync_ns)
            if protected and settings.check_counter
            else None
        )
        # the message as a run of frames decodes it in one compiled call (None: per frame)
        self.run_message = None if self.table is None else RunMessage(
            (message.frame_id, message.is_extended_frame), message.length, protection,
            settings.check_crc, self.counter, settings.max_delta_counter, resync_ns,
            *self.table)


class SignalDecoder:
    """Decode the bound signals of CAN frames and hold their latest SI values.

    Parameters
    ----------
    database
        The loaded database (see :func:`mu_can.decoding.database.load_database`).
    bindings
        One binding per input slot; a slot may be bound once.
    wheel_radius_m
        Rolling radius for wheel angular speeds (``rad/s``, ``rpm``) [m].
    steering_ratio
        Steering-wheel angle / road-wheel angle for steering-wheel bindings [-].
    e2e
        How E2E protection declared in the DBC is checked; None: all checks on.

    Raises
    ------
    BindingError
        Listing every problem at once: unknown messages or signals, units, factors, timeouts,
        slots bound twice, multiplexed messages, malformed E2E declarations.
    """

    def __init__(
        self,
        database: Layout,
        bindings: Iterable[SignalBinding],
        *,
        wheel_radius_m: float,
        steering_ratio: float,
        e2e: e2e_.E2ESettings | None = None,
    ) -> None:
        settings = e2e if e2e is not None else e2e_.E2ESettings()
        bindings = tuple(bindings)
        problems: list[str] = []
        warnings: list[str] = []
        for name, value in (("wheel_radius_m", wheel_radius_m), ("steering_ratio", steering_ratio)):
            if not (math.isfinite(value) and value > 0):
                problems.append(f"{name} must be a positive finite number, not {value!r}")

        resolved: list[ResolvedBinding] = []
        by_message: dict[str, list[ResolvedBinding]] = {}
        protections: dict[str, e2e_.E2EConfig] = {}
        seen_slots: dict[Signal, SignalBinding] = {}
        for binding in bindings:
            where = f"{binding.message}.{binding.signal}"
            first = seen_slots.setdefault(binding.slot, binding)
            if first is not binding:
                problems.append(
                    f"{binding.slot.name.lower()} bound twice: {first.message}.{first.signal} "
                    f"and {where}"
                )
                continue
            message = _find_message(database, binding.message, problems)
            if message is None:
                continue
            signal = _find_signal(message, binding.signal, problems)
            if signal is None:
                continue
            if message.is_multiplexed():
                problems.append(f"{where}: multiplexed messages are not supported")
                continue
            if binding.message not in protections:
                try:
                    protections[binding.message] = e2e_.message_e2e(message, settings.overrides)
                except E2EConfigError as error:
                    problems.append(str(error))
                    protections[binding.message] = e2e_.UNPROTECTED
            try:
                gain = units.si_gain(
                    binding.slot,
                    binding.unit,
                    wheel_radius_m=wheel_radius_m,
                    steering_ratio=steering_ratio,
                    steering_wheel=binding.steering_wheel,
                )
            except UnitError as error:
                problems.append(f"{where}: {error}")
                continue
            if not (math.isfinite(binding.factor) and binding.factor != 0):
                problems.append(
                    f"{where}: factor must be finite and non-zero, not {binding.factor!r}"
                )
                continue
            timeout_s = _timeout_s(binding, message)
            if not (math.isfinite(timeout_s) and timeout_s > 0):
                problems.append(f"{where}: timeout_s must be positive, not {timeout_s!r}")
                continue
            dbc_unit = units.canonical_unit(signal.unit or "")
            if dbc_unit is not None and dbc_unit != units.canonical_unit(binding.unit):
                warnings.append(
                    f"{where}: the DBC says {signal.unit!r} but the binding says {binding.unit!r}"
                )
            minimum, maximum = _value_range(signal)
            entry = ResolvedBinding(
                binding=binding,
                frame_id=message.frame_id,
                is_extended_id=message.is_extended_frame,
                gain=gain * binding.factor,
                minimum=minimum,
                maximum=maximum,
                timeout_s=timeout_s,
                e2e_profile=protections[binding.message].profile,
            )
            resolved.append(entry)
            by_message.setdefault(binding.message, []).append(entry)
        if problems:
            raise BindingError(problems)

        self.resolved: tuple[ResolvedBinding, ...] = tuple(resolved)
        """The bindings as resolved, in the order given."""
        self.warnings: tuple[str, ...] = tuple(warnings)
        """Suspicious but accepted settings, e.g. a unit differing from the DBC's."""

        self._standard: dict[int, _Frame] = {}
        self._extended: dict[int, _Frame] = {}
        for name, entries in by_message.items():
            message = database.get_message_by_name(name)
            items = tuple(
                (e.binding.signal, int(e.binding.slot), e.gain, e.minimum, e.maximum)
                for e in entries
            )
            resync_ns = round(min(e.timeout_s for e in entries) * 1e9)
            table = self._extended if message.is_extended_frame else self._standard
            table[message.frame_id] = _Frame(message, items, protections[name], settings, resync_ns)

        self._values = np.full(N_SIGNALS, np.nan)
        self._t_ns = np.full(N_SIGNALS, _NEVER_NS, dtype=np.int64)
        self._timeout_ns = np.full(N_SIGNALS, -1, dtype=np.int64)  # unbound: never fresh
        for entry in resolved:
            self._timeout_ns[entry.binding.slot] = round(entry.timeout_s * 1e9)
        self._required = np.zeros(N_SIGNALS, dtype=bool)
        self._required[list(REQUIRED_SIGNALS)] = True
        self._counts = [0] * len(COUNT_NAMES)
        # bound once, unchecked: the buffers are these, of the types the kernels were built for
        self._store_fields = store_fields.unchecked
        self._fresh_inputs = _fresh_inputs.unchecked
        self._decode_frames = decode_frames.unchecked
        self._runs: RunTables | None = None
        self._run_counts = np.zeros(len(COUNT_NAMES), dtype=np.int64)
        # Load the compiled path now, with no fields to store: numba loads a kernel at its
        # first call, which must not be a frame inside some loop period.
        for frame in (*self._standard.values(), *self._extended.values()):
            if frame.table is not None:
                layout, scaling, slots = frame.table
                self._store_fields(frame.payload, layout[:0], scaling[:0], slots[:0], self._values,
                             self._t_ns, 0)
                break

    def decode(self, t_ns: int, arbitration_id: int, is_extended_id: bool, data: bytes) -> bool:
        """Check and decode one received frame; return whether its values were taken.

        Parameters
        ----------
        t_ns
            Reception time [ns], on the clock later passed to :meth:`inputs_at`.
        arbitration_id, is_extended_id
            The frame's ID and format; an extended frame never matches a standard-ID message.
        data
            The payload (any bytes-like object).

        Returns
        -------
        bool
            True if the frame was used; False if rejected (counted by reason) or not configured
            (counted as ``ignored``).
        """
        frame = (self._extended if is_extended_id else self._standard).get(arbitration_id)
        counts = self._counts
        if frame is None:
            counts[_IGNORED] += 1
            return False
        if len(data) != frame.length:
            counts[_WRONG_DLC] += 1
            return False
        # A private copy: the CRC library needs a writable buffer, and the caller may reuse
        # its buffer.
        payload = frame.scratch
        payload[:] = data
        if frame.crc is not None and not frame.crc(payload):
            counts[_CRC] += 1
            return False
        if frame.counter is not None and not frame.counter.accept(payload[1] & 0x0F, t_ns):
            counts[_COUNTER] += 1
            return False
        table = frame.table
        if table is not None:
            # unpacked first: a call with *table costs a third more than the call itself
            layout, scaling, slots = table
            if self._store_fields(frame.payload, layout, scaling, slots, self._values,
                                  self._t_ns, t_ns):
                counts[_OUT_OF_RANGE] += 1
                return False
            counts[_USED] += 1
            return True
        decoded = frame.values
        if frame.fields is not None:
            extract(frame.fields, payload, decoded)
        else:
            by_name = frame.decode(payload, decode_choices=False)
            for i, item in enumerate(frame.items):
                decoded[i] = by_name[item[0]]
        for value, (minimum, maximum) in zip(decoded, frame.ranges, strict=True):
            if not minimum <= value <= maximum:
                counts[_OUT_OF_RANGE if math.isfinite(value) else _NAN] += 1
                return False
        values = self._values
        stamps = self._t_ns
        for value, (slot, gain) in zip(decoded, frame.slots, strict=True):
            values[slot] = value * gain
            stamps[slot] = t_ns
        counts[_USED] += 1
        return True

    def run_tables(self) -> RunTables | None:
        """The configured messages as :meth:`decode_run` decodes them, or None where one
        takes the per-frame path's general decode (CAN FD, 64-bit or IEEE float fields)."""
        if self._runs is None:
            messages = [frame.run_message
                        for frame in (*self._standard.values(), *self._extended.values())]
            if not messages or None in messages:
                return None
            self._runs = RunTables(cast("list[RunMessage]", messages))
        return self._runs

    def decode_run(
        self, first: int, t_ns: NDArray[np.int64], message: NDArray[np.int64],
        data: NDArray[np.uint8], data_start: NDArray[np.int64], data_stop: NDArray[np.int64],
        clock: NDArray[np.int64], queue_t_ns: NDArray[np.int64],
        queue_signals: NDArray[np.float64], queue_integrity: NDArray[np.int64],
        queue_counter: NDArray[np.int64],
    ) -> int:
        """:meth:`decode` of frames ``first`` on, in one compiled call, each after queueing
        the steps due before it (:func:`~mu_can.decoding.frame_runs.decode_frames`, whose
        parameters these are); stops where the caller must act (``clock``).

        ``message`` holds each frame's row in :meth:`run_tables` (-1: not configured). The
        values, counts and counter references are this decoder's, as :meth:`decode` leaves
        and finds them.
        """
        runs = self.run_tables()
        if runs is None:
            raise ValueError("a message of this decoder has no field table to decode runs by")
        counts = self._run_counts
        counts[:] = self._counts
        runs.load_counters()
        go_on = int(self._decode_frames(
            first, t_ns, message, data, data_start, data_stop, runs.messages,
            runs.data_id_lists, runs.counters, runs.layout, runs.scaling, runs.slots,
            self._values, self._t_ns, self._timeout_ns, counts, clock, queue_t_ns,
            queue_signals, queue_integrity, queue_counter))
        self._counts[:] = counts.tolist()
        runs.store_counters()
        return go_on

    def inputs_at(self, t_ns: int, out: NDArray[np.float64]) -> int:
        """Write the estimator input vector at ``t_ns`` into ``out``; return the stale mask.

        Parameters
        ----------
        t_ns
            The estimator step's time [ns].
        out
            Length :data:`N_SIGNALS`, filled with the latest SI values, NaN where a value is
            stale (older than its timeout), never received or not bound.

        Returns
        -------
        int
            Bit ``s`` set for every required slot ``Signal(s)`` that is NaN in ``out``
            (0: all required inputs fresh); see :func:`stale_signals`.
        """
        return int(self._fresh_inputs(t_ns, self._values, self._t_ns, self._timeout_ns,
                                      self._required, out))

    @property
    def counts(self) -> dict[str, int]:
        """Frames counted since the last :meth:`reset_counts`, by :data:`COUNT_NAMES`."""
        return dict(zip(COUNT_NAMES, self._counts, strict=True))

    @property
    def integrity_rejections(self) -> int:
        """Frames rejected by their E2E protection (CRC or alive counter) since the last
        :meth:`reset_counts`: a second sender, a replay or corruption on a configured ID."""
        return self._counts[_CRC] + self._counts[_COUNTER]

    @property
    def counter_rejections(self) -> int:
        """Frames rejected by their alive counter since the last :meth:`reset_counts`: the
        mark of a second sender or a replay, whose frames with a valid counter were taken."""
        return self._counts[_COUNTER]

    def reset_counts(self) -> None:
        """Zero the frame counters."""
        self._counts[:] = [0] * len(COUNT_NAMES)

    def reset(self) -> None:
        """Forget every value and E2E counter reference (e.g. after the bus was reopened)."""
        self._values.fill(np.nan)
        self._t_ns.fill(_NEVER_NS)
        for frame in (*self._standard.values(), *self._extended.values()):
            if frame.counter is not None:
                frame.counter.reset()

    @property
    def frame_keys(self) -> frozenset[tuple[int, bool]]:
        """The configured ``(arbitration_id, is_extended_id)`` pairs."""
        return frozenset([(i, False) for i in self._standard] + [(i, True) for i in self._extended])

    def can_filters(self) -> list[dict[str, int | bool]]:
        """Return python-can receive filters passing exactly the configured frames."""
        return [
            {
                "can_id": frame_id,
                "can_mask": _EXTENDED_MASK if extended else _STANDARD_MASK,
                "extended": extended,
            }
            for frame_id, extended in sorted(self.frame_keys)
        ]


@numba.njit(cache=True, nogil=True)
def _fresh_inputs(
    t_ns: int,
    values: NDArray[np.float64],
    stamps_ns: NDArray[np.int64],
    timeout_ns: NDArray[np.int64],
    required: NDArray[np.bool_],
    out: NDArray[np.float64],
) -> int:
    """The latest values no older than their timeouts into ``out`` (NaN otherwise); the mask
    of required slots left NaN."""
    fresh_inputs(t_ns, values, stamps_ns, timeout_ns, out)
    mask = 0
    for slot in range(values.shape[0]):
        if required[slot] and not out[slot] == out[slot]:
            mask |= 1 << slot
    return mask


def stale_signals(mask: int) -> tuple[Signal, ...]:
    """Return the slots set in a mask returned by :meth:`SignalDecoder.inputs_at`."""
    return tuple(s for s in Signal if mask >> s & 1)


def _find_message(database: Layout, name: str, problems: list[str]) -> MessageLayout | None:
    """Return the message ``name``, or record a problem naming similar ones."""
    try:
        return database.get_message_by_name(name)
    except KeyError:
        names = [m.name for m in database.messages]
        close = difflib.get_close_matches(name, names, n=5, cutoff=0.5)
        hint = f"similar: {', '.join(close)}" if close else f"it has {len(names)} messages"
        problems.append(f"no message {name} in the database ({hint})")
        return None


def _find_signal(message: MessageLayout, name: str, problems: list[str]) -> SignalLayout | None:
    """Return the signal ``name`` of ``message``, or record a problem listing its signals."""
    try:
        return message.get_signal_by_name(name)
    except KeyError:
        have = ", ".join(s.name for s in message.signals)
        problems.append(f"no signal {name} in message {message.name} (it has: {have})")
        return None


def _timeout_s(binding: SignalBinding, message: MessageLayout) -> float:
    """Return the binding's timeout, else 3 cycle times of its message, else the default [s]."""
    if binding.timeout_s is not None:
        return float(binding.timeout_s)
    if message.cycle_time:
        return TIMEOUT_CYCLES * message.cycle_time / 1000.0
    return DEFAULT_TIMEOUT_S


def _value_range(signal: SignalLayout) -> tuple[float, float]:
    """Return the accepted range of the scaled value: DBC [min|max], else what the raw holds."""
    if signal.is_float:
        low, high = -_MAX_FLOAT, _MAX_FLOAT
    else:
        raw_low, raw_high = (
            (-(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1)
            if signal.is_signed
            else (0, (1 << signal.length) - 1)
        )
        low, high = sorted(
            (raw_low * signal.scale + signal.offset, raw_high * signal.scale + signal.offset)
        )
    minimum = low if signal.minimum is None else float(signal.minimum)
    maximum = high if signal.maximum is None else float(signal.maximum)
    return minimum, maximum
