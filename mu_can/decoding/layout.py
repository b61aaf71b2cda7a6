"""The messages of the loaded DBC files as plain data: what the pipeline decodes and encodes by.

A replay's start-up is mostly imports, and cantools' costs about 0.25 s (it imports all of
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
from functools import cached_property
from typing import Any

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

    @cached_property
    def _codecs(self) -> tuple[_Codec, ...]:
        """Each signal's field and conversion, worked out once (at the first use, so that
        loading a DBC of thousands of messages costs nothing for the unused ones)."""
        return tuple(_codec(signal, self.signal_shift(signal)) for signal in self.signals)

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
        for name, kind, scale, offset, fmt, big_endian, shift, mask, sign_bit, _, _ in (
                self._codecs):
            raw: int | float = ((big if big_endian else little) >> shift) & mask
            if fmt is not None:
                raw = struct.unpack(fmt, raw.to_bytes(struct.calcsize(fmt), "big"))[0]
            elif raw & sign_bit:
                raw -= sign_bit << 1
            values[name] = raw if kind == _IDENTITY else raw * scale + offset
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
        for name, kind, scale, offset, fmt, big_endian, shift, mask, _, low, high in (
                self._codecs):
            value = data[name]
            # cantools' conversions, by kind: none, whole numbers (exact where the division
            # is), or linear.
            if kind == _IDENTITY:
                raw = value
            elif kind == _INTEGER:
                raw = value - offset
                quotient, remainder = divmod(raw, scale)
                raw = quotient if remainder == 0 else raw / scale
            else:
                raw = (value - offset) / scale
            if fmt is not None:
                bits = int.from_bytes(struct.pack(fmt, raw), "big")
            else:
                bits = round(raw)
                if not low <= bits <= high:
                    raise ValueError(
                        f"message {self.name}: {name} raw {bits} does not fit its field"
                    )
                bits &= mask
            if big_endian:
                big |= bits << shift
            else:
                little |= bits << shift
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


_IDENTITY, _INTEGER, _LINEAR = range(3)

_Codec = tuple[str, int, Any, Any, str | None, bool, int, int, int, int, int]
"""name, conversion kind, scale, offset, IEEE format (None for integers), big-endian, shift,
mask, sign bit (0 unsigned), lowest and highest raw value."""


def _codec(signal: SignalLayout, shift: int) -> _Codec:
    """The :data:`_Codec` of ``signal`` at ``shift``, by cantools' choice of conversion: none
    for scale 1 and offset 0, in integers where both are whole (the raw being an integer)."""
    scale, offset = signal.scale, signal.offset
    if scale == 1 and offset == 0:
        kind = _IDENTITY
    elif not signal.is_float and float(scale).is_integer() and float(offset).is_integer():
        kind, scale, offset = _INTEGER, int(scale), int(offset)
    else:
        kind = _LINEAR
    fmt = ">" + _FLOAT_FORMATS[signal.length] if signal.is_float else None
    sign_bit = 1 << (signal.length - 1) if signal.is_signed else 0
    low = -sign_bit
    return (signal.name, kind, scale, offset, fmt, signal.byte_order == BIG_ENDIAN, shift,
            (1 << signal.length) - 1, sign_bit, low, low + (1 << signal.length) - 1)
