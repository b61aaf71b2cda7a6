"""The estimate table's rows formatted by one compiled call: the same text as printf-style
``%.5f`` on every double, ties to even, NaN, infinities, -0.0, subnormals and huge values
among them, and the rows it cannot prove left to Python."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.loop.estimate_table import HEADER, EstimateTableWriter
from mu_can.table_text import MAX_ROW_BYTES, ROW_VALUES, format_rows

INT64 = st.integers(-(2**63), 2**63 - 1)


def _near(x: float, ulps: int) -> float:
    """The double ``ulps`` steps from ``x`` in its binade (towards +inf for positive ``ulps``)."""
    return x + ulps * math.ulp(x)


# the doubles nearest a half of the last decimal, and their neighbours either side of the
# margin within which the kernel leaves a value to Python
near_halves = st.builds(lambda j, ulps: _near((j + 0.5) / 1e5, ulps),
                        st.integers(-(10**12), 10**12),
                        st.integers(-40, 40) | st.integers(-2000, 2000))
# ordinary values, which the kernel formats but within its margin of a half (the margin is
# relative: from 2**51 / 1e5 on it leaves every value to Python); -0.0 made 0.0
plain = st.one_of(
    st.floats(-2.0, 2.0),
    st.floats(-1e-300, 1e-300),  # subnormals among them
    st.floats(-1e6, 1e6),
    st.floats(-2e10, 2e10),
    st.integers(-(10**14), 10**14).map(lambda k: k / 1e5),
).map(lambda x: x + 0.0)
values = st.one_of(
    plain,
    near_halves,
    st.floats(),  # NaN, infinities, -0.0, subnormals and huge values among them
    # a five-decimal value is an exact tie only as an odd multiple of 1/64: to even
    st.integers(-(2**36), 2**36).map(lambda q: (2 * q + 1) / 64),
    # either side of where the scaled value's fraction stops being exact
    st.builds(lambda ulps: _near(2.0**52 / 1e5, ulps), st.integers(-(10**6), 10**6)),
    st.floats(-1e13, 1e13),
)
times_ns = st.one_of(INT64, st.integers(-(10**10), 10**10),
                     st.integers(1_700_000_000 * 10**9, 1_800_000_000 * 10**9))
statuses = st.one_of(st.integers(0, 1 << 20), INT64)
plain_row = st.lists(plain, min_size=ROW_VALUES, max_size=ROW_VALUES)
row_values = st.one_of(
    plain_row,
    st.builds(lambda row, k, x: [*row[:k], x, *row[k + 1 :]], plain_row,
              st.integers(0, ROW_VALUES - 1), near_halves),
    st.lists(values, min_size=ROW_VALUES, max_size=ROW_VALUES),
)
rows = st.lists(st.tuples(times_ns, statuses, row_values), min_size=1, max_size=12)


def _tables(steps: list[tuple[int, int, list[float]]]) -> tuple[str, str]:
    """The table of ``steps`` written a row at a time (printf-style) and as one run."""
    one_by_one, at_once = io.StringIO(), io.StringIO()
    table = EstimateTableWriter(one_by_one)
    for t_ns, status, row in steps:
        table.write(t_ns, np.array(row[:4]), np.array(row[4:8]), status, np.array(row[8:]))
    t_column, status_column, value_rows = zip(*steps, strict=True)
    EstimateTableWriter(at_once).write_rows(np.array(t_column, dtype=np.int64),
                                            np.array(status_column, dtype=np.int64),
                                            np.array(value_rows))
    return one_by_one.getvalue(), at_once.getvalue()


@settings(max_examples=150, deadline=None)
@given(rows)
def test_a_run_of_rows_is_the_printf_text_of_each(steps) -> None:
    printf, compiled = _tables(steps)
    assert compiled == printf


def test_the_ties_round_to_even_and_the_odd_values_keep_python_s_text():
    steps = [(-999, 0, [0.015625, 0.046875, -0.015625, 1.000005, 2.5e-06, 7.5e-06,
                        float("nan"), float("inf"), -math.inf, -0.0, 0.0, 5e-324,
                        -1e-7, 1e300, 2.0**52 / 1e5])]
    printf, compiled = _tables(steps)
    assert compiled == printf
    fields = printf.splitlines()[1].split(",")
    assert fields[:9] == ["-0.000000", "0.01562", "0.04688", "-0.01562", "1.00001", "0.00000",
                          "0.00001", "nan", "inf"]
    assert fields[10:14] == ["-inf", "-0.00000", "0.00000", "0.00000"]
    assert fields[14] == "-0.00000" and fields[16] == "45035996273.70496"
    assert fields[15] == f"{1e300:.5f}"  # all of the double's 301 digits


def _format(t_ns: list[int], status: list[int], values: list[list[float]]
            ) -> tuple[int, np.ndarray, bytes]:
    n = len(t_ns)
    out = np.zeros(n * MAX_ROW_BYTES, dtype=np.uint8)
    ends = np.zeros(n, dtype=np.int64)
    unsure = format_rows(np.array(t_ns, dtype=np.int64), np.array(status, dtype=np.int64),
                         np.array(values), out, ends)
    return unsure, ends, out[: ends[-1]].tobytes()


def test_the_kernel_writes_the_rows_it_can_prove_and_leaves_the_others_empty():
    plain = [0.8, 0.81234, 0.7, 0.69999, 0.1, 0.2, 0.3, 0.4, 0.75, 0.76, 0.5, 0.05, 0.06,
             0.07, 0.6]
    tie = [*plain[:5], 0.015625, *plain[6:]]
    unsure, ends, text = _format([10**9, 2 * 10**9, 3 * 10**9, -(2**63), 5 * 10**9],
                                 [1, 2, -(2**63), 4, -5],
                                 [plain, tie, plain, plain, [-x for x in plain]])
    assert unsure == 3
    lines = text.decode("ascii").splitlines()
    assert lines[0].startswith("1.000000,0.80000,0.81234,0.70000,0.69999,0.10000,")
    assert lines[0].split(",")[9] == "1"
    assert lines[1].startswith("5.000000,-0.80000,") and lines[1].split(",")[9] == "-5"
    assert ends[1] == ends[2] == ends[3] == ends[0]  # the rows left to Python take no bytes
    assert len(lines) == 2


def test_buffers_too_small_for_the_run_are_refused_untouched():
    row = [[0.5] * ROW_VALUES] * 3
    out = np.zeros(3 * MAX_ROW_BYTES - 1, dtype=np.uint8)
    ends = np.zeros(3, dtype=np.int64)
    times = np.array([1, 2, 3], dtype=np.int64)
    assert format_rows(times, times, np.array(row), out, ends) == -1
    assert not out.any() and not ends.any()
    table = EstimateTableWriter(io.StringIO())
    with pytest.raises(ValueError, match=r"expected 3 statuses and \(3, 15\) values"):
        table.write_rows(times, times, np.zeros((3, 14)))


def test_the_buffer_grown_for_a_longer_run_serves_a_shorter_one():
    stream = io.StringIO()
    table = EstimateTableWriter(stream)
    values = np.full((4, ROW_VALUES), 0.25)
    times = np.arange(4, dtype=np.int64) * 10**7
    table.write_rows(times, times, values)
    table.write_rows(times[:2], times[:2], values[:2] * 2)
    assert stream.getvalue().splitlines() == [
        HEADER, *(f"0.0{k}0000," + ",".join(["0.25000"] * 8) + f",{k * 10**7}," +
                  ",".join(["0.25000"] * 7) for k in range(4)),
        *(f"0.0{k}0000," + ",".join(["0.50000"] * 8) + f",{k * 10**7}," +
          ",".join(["0.50000"] * 7) for k in range(2))]
