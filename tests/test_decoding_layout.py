"""The DBC layout: its decode and encode are cantools' on every message of the project's DBCs."""

from __future__ import annotations

import json
from pathlib import Path

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.decoding.database import OUTPUT_DBC, REFERENCE_DBC, database_layout
from mu_can.decoding.layout import Layout

OTHER_STYLE_DBC = Path(__file__).parent / "data" / "dbc" / "other_style.dbc"
# What the project's DBCs lack: 64-bit IEEE signals of either byte order, whole-number scales
# written as floats, a float offset on a unit scale.
ODD_DBC = (
    'VERSION ""\nNS_ :\nBS_:\nBU_: ECU\nBO_ 1 ODD: 24 ECU\n'
    ' SG_ A : 0|64@1- (1,0) [0|0] "" Vector__XXX\n'
    ' SG_ B : 71|64@0- (0.5,1) [0|0] "" Vector__XXX\n'
    ' SG_ C : 128|12@1- (2.0,-3.0) [0|0] "" Vector__XXX\n'
    ' SG_ D : 151|20@0+ (1,0.5) [0|0] "" Vector__XXX\n'
    "SIG_VALTYPE_ 1 A : 2;\nSIG_VALTYPE_ 1 B : 2;\n"
)
PAIRS = [
    (message, database_layout(database).get_message_by_name(message.name))
    for database in [*(cantools.database.load_file(path)
                       for path in (REFERENCE_DBC, OUTPUT_DBC, OTHER_STYLE_DBC)),
                     cantools.database.load_string(ODD_DBC)]
    for message in database.messages
]
IDS = [message.name for message, _ in PAIRS]


def payloads(length: int) -> st.SearchStrategy[bytes]:
    return st.binary(min_size=length, max_size=length)


@pytest.mark.parametrize(("message", "layout"), PAIRS, ids=IDS)
@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_decode_is_cantools(message, layout, data):
    payload = data.draw(payloads(message.length))
    expected = message.decode_simple(payload, decode_choices=False)
    decoded = layout.decode_simple(payload)
    assert decoded.keys() == expected.keys()
    for name, value in expected.items():
        # Bit for bit and of the same type: NaN of a float signal is NaN on both sides.
        assert type(decoded[name]) is type(value), name
        assert repr(decoded[name]) == repr(value), name


@pytest.mark.parametrize(("message", "layout"), PAIRS, ids=IDS)
@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_encode_is_cantools(message, layout, data):
    values = {}
    for signal in message.signals:
        low = signal.minimum if signal.minimum is not None else None
        high = signal.maximum if signal.maximum is not None else None
        if signal.is_float:
            values[signal.name] = data.draw(st.floats(low, high, width=signal.length,
                                                      allow_nan=False, allow_infinity=False),
                                            label=signal.name)
        elif low is not None and high is not None and low < high and _fits(signal, low, high):
            # Any value of the DBC range: the rounding to a raw value is cantools'.
            whole = st.integers(int(low), int(high)).filter(lambda v, a=low, b=high: a <= v <= b)
            values[signal.name] = data.draw(st.one_of(st.floats(low, high), whole),
                                            label=signal.name)
        else:
            raw_low = -(1 << (signal.length - 1)) if signal.is_signed else 0
            raw = data.draw(st.integers(raw_low, raw_low + (1 << signal.length) - 1),
                            label=signal.name)
            values[signal.name] = signal.conversion.raw_to_scaled(raw, decode_choices=False)
    assert layout.encode(values, scaling=True, strict=False) == message.encode(
        values, scaling=True, strict=False)


def _fits(signal, low: float, high: float) -> bool:
    """Whether every value of [low, high] has a raw value in the signal's field."""
    raw_low = -(1 << (signal.length - 1)) if signal.is_signed else 0
    raw_high = raw_low + (1 << signal.length) - 1
    raws = sorted(signal.conversion.numeric_scaled_to_raw(v) for v in (low, high))
    return raw_low <= raws[0] and raws[1] <= raw_high


@pytest.mark.parametrize(("message", "layout"), PAIRS, ids=IDS)
def test_the_layout_describes_the_message(message, layout):
    assert (layout.frame_id, layout.is_extended_frame, layout.length, layout.is_fd,
            layout.cycle_time) == (message.frame_id, message.is_extended_frame, message.length,
                                   message.is_fd, message.cycle_time)
    for signal in message.signals:
        mine = layout.get_signal_by_name(signal.name)
        assert (mine.minimum, mine.maximum, mine.unit) == (signal.minimum, signal.maximum,
                                                           signal.unit)


def test_json_round_trips_exactly():
    layout = database_layout(cantools.database.load_file(OTHER_STYLE_DBC))
    again = Layout.from_json(json.loads(json.dumps(layout.to_json())))
    assert again == layout
    for message, copy in zip(layout.messages, again.messages, strict=True):
        for signal, signal_copy in zip(message.signals, copy.signals, strict=True):
            assert type(signal_copy.scale) is type(signal.scale)
            assert type(signal_copy.offset) is type(signal.offset)
