"""The estimate table of INTERFACE section 3: one CSV row per estimator step."""

from __future__ import annotations

from typing import TextIO

import numpy as np
from numpy.typing import NDArray

from mu_can.table_text import MAX_ROW_BYTES, ROW_VALUES, format_rows

HEADER = (
    "t,mu_fl,mu_fr,mu_rl,mu_rr,std_fl,std_fr,std_rl,std_rr,status,"
    "mu_front,mu_rear,mu_road,std_front,std_rear,std_road,mu_in_use"
)
# One row: printf-style on the arrays' Python floats, which formats them faster than an
# f-string does numpy's scalars, to the same text.
_ROW = "%s" + ",%.5f" * 8 + ",%d" + ",%.5f" * 7 + "\n"


def format_time_s(t_ns: int) -> str:
    """``t_ns`` as seconds with six decimals, from the integer (no float rounding) [s]."""
    sign = "-" if t_ns < 0 else ""
    micros = abs(t_ns) // 1000
    return f"{sign}{micros // 1_000_000}.{micros % 1_000_000:06d}"


def _row_text(t_ns: int, values: list[float], status: int) -> str:
    """One row's text: the time, the eight wheel values (mu, std), the status, the levels."""
    return _ROW % (format_time_s(t_ns), *values[:8], status, *values[8:])


class EstimateTableWriter:
    """Write ``t,mu_fl,...,std_rr,status,mu_front,...,mu_in_use`` rows to a text stream,
    header first.

    Rows are complete lines written in one call each, or a run of them in one call
    (:meth:`write_rows`), so a reader never sees half a row.
    mu and std carry five decimals, far below the uncertainty of any estimate.
    """

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream
        # write_rows's text buffer and row ends, grown to the longest run written
        self._text = np.empty(0, dtype=np.uint8)
        self._ends = np.empty(0, dtype=np.int64)
        stream.write(HEADER + "\n")

    def write(
        self,
        t_ns: int,
        mu: NDArray[np.float64],
        std: NDArray[np.float64],
        status: int,
        levels: NDArray[np.float64],
    ) -> None:
        """Append the row of one step; ``levels`` in the slots of
        :mod:`~mu_can.estimator.levels`, the table's order."""
        self._stream.write(_row_text(t_ns, [*mu.tolist(), *std.tolist(), *levels.tolist()],
                                     status))

    def write_rows(self, t_ns: NDArray[np.int64], status: NDArray[np.int64],
                   rows: NDArray[np.float64]) -> None:
        """Append the rows of a run of steps at once, the text :meth:`write` gives each: the
        steps' times ``t_ns`` (n,) [ns], status bits (n,) and ``rows`` (n, 15), the mu, std
        and levels of each (:data:`~mu_can.estimator.step_runs.ROW_SIZE`).

        One compiled call formats them (:func:`~mu_can.table_text.format_rows`); the rare
        row it cannot prove the text of (a value within rounding of a half, NaN, inf, -0.0)
        is formatted here as :meth:`write` does.
        """
        n = t_ns.shape[0]
        if n == 0:
            return
        if self._text.shape[0] < n * MAX_ROW_BYTES:
            self._text = np.empty(n * MAX_ROW_BYTES, dtype=np.uint8)
            self._ends = np.empty(n, dtype=np.int64)
        ends = self._ends[:n]
        unsure = format_rows(t_ns, status, rows, self._text, ends)
        if unsure < 0:
            raise ValueError(f"rows of {n} steps: expected {n} statuses and ({n}, "
                             f"{ROW_VALUES}) values, got {status.shape} and {rows.shape}")
        text = self._text.data
        if unsure == 0:
            self._stream.write(str(text[: ends[-1]], "ascii"))
            return
        # a row left to Python ends where it starts; the written text around it is kept
        pieces = []
        start = 0
        for i in np.flatnonzero(ends == np.concatenate(([0], ends[:-1]))).tolist():
            pieces.append(str(text[start : ends[i]], "ascii"))
            pieces.append(_row_text(int(t_ns[i]), rows[i].tolist(), int(status[i])))
            start = ends[i]
        pieces.append(str(text[start : ends[-1]], "ascii"))
        self._stream.write("".join(pieces))
