"""The messages of the loaded DBC files as plain data: what the pipeline decodes and encodes by.

A replay's start-up is mostly imports, and cantools' costs about 0.3 s (it imports all of
python-can). The pipeline needs of a DBC only where each signal sits and how it scales, so
that is held here as plain values, built from cantools once and cached as JSON (see
:mod:`~mu_can.decoding.layout_cache`). The attribute names are cantools' own, so code reading
a message reads it the same way; decode and encode follow cantools' arithmetic step by step
(its conversions' types included), so their values and bytes are cantools' bit for bit.
Multiplexed messages are described (the decoder refuses them) but not decoded.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

LITTLE_ENDIAN = "little_endian"
BIG_ENDIAN = "big_endian"

_FLOAT_FORMATS = {32: "f", 64: "d"}


@dataclass(frozen=True)
class SignalLayout:
    """Where one signal sits in its message and how its raw value scales (DBC units).

    ``scale`` and ``offset`` keep the type the DBC gave them (int or float): cantools scales
    whole numbers in integers, and the values' types follow.
    """

    name: str
    start: int
    length: int
    byte_order: str
    is_signed: bool
    is_float: bool
    scale: int | float
    offset: int | float
    minimum: float | None
    maximum: float | None
    unit: str | None
    is_multiplexer: bool = False
    multiplexer_ids: tuple[int, ...] | None = None


@dataclass(frozen=True)
class MessageLayout:
    """One message: its frame, its E2E attributes as the DBC gives them, and its signals.

    ``e2e_profile`` is the ``E2E_Profile`` attribute (an enum's choice name, or the value
    as written), ``e2e_data_id`` and ``e2e_data_id_list`` the other two; None where absent.
    """

    name: str
    frame_id: int
    is_extended_frame: bool
    length: int
    is_fd: bool
    cycle_time: int | float | None
    signals: tuple[SignalLayout, ...]
    multiplexed: bool = False
    e2e_profile: str | int | None = None
    e2e_data_id: int | str | None = None
    e2e_data_id_list: str | None = None
    _by_name: dict[str, SignalLayout] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_name", {s.name: s for s in self.signals})

    def is_multiplexed(self) -> bool:
        """Whether the message has a multiplexer signal (as cantools' method)."""
        return self.multiplexed

    def get_signal_by_name(self, name: str) -> SignalLayout:
        """The signal ``name``; KeyError if there is none."""
        return self._by_name[name]

    def signal_shift(self, signal: SignalLayout) -> int:
        """The LSB's position of ``signal`` in the payload read as one integer, little-endian
        for Intel and big-endian for Motorola signals; may be out of the frame."""
        if signal.byte_order == BIG_ENDIAN:
            # A Motorola start bit is the MSB in "sawtooth" numbering; counted from the
            # payload's first bit (the MSB of the big-endian integer) it is this position.
            msb = 8 * (signal.start // 8) + (7 - signal.start % 8)
            return 8 * self.length - msb - signal.length
        return signal.start

    def decode_simple(self, data: bytes | bytearray, decode_choices: bool = False
                      ) -> dict[str, int | float]:
        """Every signal's scaled value in ``data`` (of at least :attr:`length` bytes).

        ``decode_choices`` is accepted for cantools' signature and must be False: the
        layout holds no choices.

        Raises
        ------
        ValueError
            ``data`` is too short, ``decode_choices`` is true, or the message is
            multiplexed.
        """
        if decode_choices or self.multiplexed:
            raise ValueError(f"message {self.name}: only plain values of a plain message")
        if len(data) < self.length:
            raise ValueError(f"message {self.name}: {len(data)} bytes, needs {self.length}")
        payload = bytes(data[: self.length])
        little = int.from_bytes(payload, "little")
        big = int.from_bytes(payload, "big")
        values: dict[str, int | float] = {}
        for signal in self.signals:
            mask = (1 << signal.length) - 1
            word = big if signal.byte_order == BIG_ENDIAN else little
            raw: int | float = (word >> self.signal_shift(signal)) & mask
            if signal.is_float:
                raw = struct.unpack(">" + _FLOAT_FORMATS[signal.length],
                                    raw.to_bytes(signal.length // 8, "big"))[0]
            elif signal.is_signed and raw >> (signal.length - 1):
                raw -= 1 << signal.length
            values[signal.name] = _raw_to_scaled(signal, raw)
        return values

    def encode(self, data: Mapping[str, int | float], scaling: bool = True,
               strict: bool = False) -> bytes:
        """The payload holding each signal's value from ``data`` (DBC units), unused bits 0.

        ``scaling`` and ``strict`` are accepted for cantools' signature; values are always
        scaled, and not checked against the DBC's range (as cantools' ``strict=False``).

        Raises
        ------
        KeyError
            A signal has no value in ``data``.
        ValueError
            A raw value does not fit its field, or ``scaling`` is false.
        """
        if not scaling:
            raise ValueError(f"message {self.name}: only scaled values")
        little = big = 0
        for signal in self.signals:
            raw = _scaled_to_raw(signal, data[signal.name])
            if signal.is_float:
                bits = int.from_bytes(struct.pack(">" + _FLOAT_FORMATS[signal.length], raw),
                                      "big")
            else:
                bits = int(raw)
                low = -(1 << (signal.length - 1)) if signal.is_signed else 0
                if not low <= bits < low + (1 << signal.length):
                    raise ValueError(
                        f"message {self.name}: {signal.name} raw {bits} does not fit "
                        f"{signal.length} bits"
                    )
                bits &= (1 << signal.length) - 1
            if signal.byte_order == BIG_ENDIAN:
                big |= bits << self.signal_shift(signal)
            else:
                little |= bits << signal.start
        length = self.length
        return (little | int.from_bytes(big.to_bytes(length, "big"), "little")).to_bytes(
            length, "little"
        )


@dataclass(frozen=True)
class Layout:
    """All messages of the loaded DBC files (see :func:`~mu_can.decoding.load_layout`)."""

    messages: tuple[MessageLayout, ...]
    _by_name: dict[str, MessageLayout] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_name", {m.name: m for m in self.messages})

    def get_message_by_name(self, name: str) -> MessageLayout:
        """The message ``name``; KeyError if there is none."""
        return self._by_name[name]

    def to_json(self) -> dict[str, Any]:
        """The layout as JSON values (:meth:`from_json` reads them back exactly)."""
        return {"messages": [_message_json(m) for m in self.messages]}

    @classmethod
    def from_json(cls, value: Mapping[str, Any]) -> Layout:
        """The layout :meth:`to_json` gave; TypeError or KeyError if ``value`` is not one."""
        messages = []
        for m in value["messages"]:
            signals = tuple(
                SignalLayout(**{**s, "multiplexer_ids": None if s["multiplexer_ids"] is None
                                else tuple(s["multiplexer_ids"])})
                for s in m["signals"]
            )
            messages.append(MessageLayout(**{**m, "signals": signals}))
        return cls(tuple(messages))


def _message_json(message: MessageLayout) -> dict[str, Any]:
    """One message as JSON values."""
    signals = [
        {name: getattr(s, name) for name in SignalLayout.__dataclass_fields__}
        for s in message.signals
    ]
    values = {name: getattr(message, name) for name in MessageLayout.__dataclass_fields__
              if not name.startswith("_")}
    return {**values, "signals": signals}


def _integer_scaling(signal: SignalLayout) -> tuple[int, int] | None:
    """Scale and offset as ints where cantools scales in integers (both whole, raw integer)."""
    if signal.is_float or not (float(signal.scale).is_integer()
                               and float(signal.offset).is_integer()):
        return None
    return int(signal.scale), int(signal.offset)


def _raw_to_scaled(signal: SignalLayout, raw: int | float) -> int | float:
    """cantools' scaled value of a raw one: by its conversion, which the scaling's type picks."""
    if signal.scale == 1 and signal.offset == 0:
        return raw
    integer = _integer_scaling(signal)
    if integer is not None:
        return raw * integer[0] + integer[1]
    return raw * signal.scale + signal.offset


def _scaled_to_raw(signal: SignalLayout, value: int | float) -> int | float:
    """cantools' raw value of a scaled one, by the same conversion."""
    if signal.scale == 1 and signal.offset == 0:
        raw = value
    elif (integer := _integer_scaling(signal)) is not None:
        # As cantools' integer conversion: exact where the division is.
        scale, offset = integer
        raw = value - offset
        quotient, remainder = divmod(raw, scale)
        raw = quotient if remainder == 0 else raw / scale
    else:
        raw = (value - signal.offset) / signal.scale
    return raw if signal.is_float else round(raw)
