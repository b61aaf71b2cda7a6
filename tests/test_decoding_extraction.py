"""The decoder's bit-field extraction against cantools on every signal of both DBC styles."""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.decoding import OUTPUT_DBC, REFERENCE_DBC
from mu_can.decoding.extraction import bit_field, extract, frame_fields

OTHER_STYLE_DBC = Path(__file__).parent / "data" / "dbc" / "other_style.dbc"
MESSAGES = [
    message
    for path in (REFERENCE_DBC, OUTPUT_DBC, OTHER_STYLE_DBC)
    for message in cantools.database.load_file(path).messages
]


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.name)
@settings(max_examples=60)
@given(data=st.data())
def test_extraction_equals_cantools(message, data):
    payload = data.draw(st.binary(min_size=message.length, max_size=message.length))
    expected = message.decode_simple(payload, decode_choices=False, scaling=True)
    signals = [s for s in message.signals if bit_field(message, s) is not None]
    out = [0.0] * len(signals)
    extract(frame_fields([bit_field(message, s) for s in signals]), payload, out)
    for signal, value in zip(signals, out, strict=True):
        assert value == pytest.approx(expected[signal.name], rel=1e-12, abs=1e-12), signal.name


def test_every_integer_signal_of_the_project_dbcs_is_extracted_directly():
    for message in MESSAGES:
        for signal in message.signals:
            assert (bit_field(message, signal) is None) == signal.is_float, signal.name
