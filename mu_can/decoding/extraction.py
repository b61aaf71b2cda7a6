"""Signal values straight from a payload's bits, for the decoder's per-frame Python path.

cantools' general decode builds a dict of every signal of a message through several layers
(about 3 us a frame); the decoder needs only its bound signals. For integer signals the value
is a shift and a mask of the payload read as one integer — little-endian for Intel signals,
big-endian for Motorola — then the DBC's ``raw * scale + offset``. IEEE float signals and
anything unusual take the message's general decode.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from mu_can.decoding.layout import BIG_ENDIAN, MessageLayout, SignalLayout


class BitField(NamedTuple):
    """Where one integer signal sits in the payload and how it scales (DBC units)."""

    big_endian: bool
    shift: int
    mask: int
    sign_bit: int  # 0 for unsigned signals
    scale: float
    offset: float


def bit_field(message: MessageLayout, signal: SignalLayout) -> BitField | None:
    """The bit field of ``signal`` in ``message``, or None where the message's general decode
    must decode it."""
    if signal.is_float or signal.is_multiplexer or signal.multiplexer_ids:
        return None
    length = signal.length
    shift = message.signal_shift(signal)
    big_endian = signal.byte_order == BIG_ENDIAN
    if shift < 0 or shift + length > 8 * message.length:
        return None
    return BitField(
        big_endian=big_endian,
        shift=shift,
        mask=(1 << length) - 1,
        sign_bit=(1 << (length - 1)) if signal.is_signed else 0,
        scale=signal.scale,
        offset=signal.offset,
    )


class FrameFields(NamedTuple):
    """The bit fields of one message's bound signals, and whether any is big-endian."""

    fields: tuple[BitField, ...]
    big_endian: bool  # the payload is read as a big-endian integer only then


def frame_fields(fields: Sequence[BitField]) -> FrameFields:
    """The :class:`FrameFields` of ``fields``, in order."""
    return FrameFields(tuple(fields), any(f.big_endian for f in fields))


def extract(frame: FrameFields, payload: bytes | bytearray, out: list[float]) -> None:
    """Write the DBC-scaled value of each field of ``payload`` into ``out``, in order."""
    little = int.from_bytes(payload, "little")
    big = int.from_bytes(payload, "big") if frame.big_endian else 0
    i = 0
    for big_endian, shift, mask, sign_bit, scale, offset in frame.fields:
        raw = ((big if big_endian else little) >> shift) & mask
        if raw & sign_bit:
            raw -= sign_bit << 1
        out[i] = raw * scale + offset
        i += 1
