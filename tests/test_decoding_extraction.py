"""The decoder's bit-field extraction against cantools on every signal of both DBC styles."""

from __future__ import annotations

import math
from pathlib import Path

import cantools
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.decoding import OUTPUT_DBC, REFERENCE_DBC
from mu_can.decoding.compiled_fields import MAX_PAYLOAD_BYTES, STORED, field_table, store_fields
from mu_can.decoding.database import database_layout
from mu_can.decoding.extraction import bit_field, extract, frame_fields

OTHER_STYLE_DBC = Path(__file__).parent / "data" / "dbc" / "other_style.dbc"
MESSAGES = [
    message
    for path in (REFERENCE_DBC, OUTPUT_DBC, OTHER_STYLE_DBC)
    for message in database_layout(cantools.database.load_file(path)).messages
]
CANTOOLS = {
    message.name: message
    for path in (REFERENCE_DBC, OUTPUT_DBC, OTHER_STYLE_DBC)
    for message in cantools.database.load_file(path).messages
}


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.name)
@settings(max_examples=60)
@given(data=st.data())
def test_extraction_equals_cantools(message, data):
    payload = data.draw(st.binary(min_size=message.length, max_size=message.length))
    expected = CANTOOLS[message.name].decode_simple(payload, decode_choices=False, scaling=True)
    signals = [s for s in message.signals if bit_field(message, s) is not None]
    out = [0.0] * len(signals)
    extract(frame_fields([bit_field(message, s) for s in signals]), payload, out)
    for signal, value in zip(signals, out, strict=True):
        assert value == pytest.approx(expected[signal.name], rel=1e-12, abs=1e-12), signal.name


def test_every_integer_signal_of_the_project_dbcs_is_extracted_directly():
    for message in MESSAGES:
        for signal in message.signals:
            assert (bit_field(message, signal) is None) == signal.is_float, signal.name


range_st = st.one_of(
    st.just((-math.inf, math.inf)),
    st.tuples(st.floats(-1e4, 1e4), st.floats(0.0, 2e4)).map(lambda t: (t[0], t[0] + t[1])),
)


@pytest.mark.parametrize("message", [m for m in MESSAGES if m.length <= MAX_PAYLOAD_BYTES],
                         ids=lambda m: m.name)
@settings(max_examples=60)
@given(data=st.data())
def test_the_compiled_path_stores_what_the_python_path_does(message, data):
    fields = [f for f in (bit_field(message, s) for s in message.signals)
              if f is not None and f.mask < 1 << 63]
    if not fields:
        return
    payload = bytearray(data.draw(st.binary(min_size=message.length, max_size=message.length)))
    ranges = [data.draw(range_st) for _ in fields]
    slots = [(2 * i + 1, data.draw(st.floats(-10.0, 10.0))) for i in range(len(fields))]
    decoded = [0.0] * len(fields)
    extract(frame_fields(fields), payload, decoded)
    in_range = all(low <= v <= high for v, (low, high) in zip(decoded, ranges, strict=True))

    table = field_table(fields, ranges, slots, message.length)
    assert table is not None
    values = np.full(2 * len(fields) + 1, np.nan)
    stamps = np.zeros(values.size, dtype=np.int64)
    status = store_fields(np.frombuffer(payload, dtype=np.uint8), *table, values, stamps, 7)
    assert (status == STORED) == in_range
    if in_range:
        expected = [v * gain for v, (_, gain) in zip(decoded, slots, strict=True)]
        assert values[1::2].tolist() == expected  # bit for bit
        assert np.all(stamps[1::2] == 7)
    else:
        assert np.all(np.isnan(values)) and not np.any(stamps)  # nothing of a rejected frame
