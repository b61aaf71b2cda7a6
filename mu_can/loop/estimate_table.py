"""The estimate table of INTERFACE section 3: one CSV row per estimator step."""

from __future__ import annotations

from typing import TextIO

import numpy as np
from numpy.typing import NDArray

HEADER = (
    "t,mu_fl,mu_fr,mu_rl,mu_rr,std_fl,std_fr,std_rl,std_rr,status,"
    "mu_front,mu_rear,mu_road,std_front,std_rear,std_road,mu_in_use"
)
# One row: printf-style on the arrays' Python floats, which formats them faster than an
# f-string does numpy's scalars, to the same text.
_ROW = "%s" + ",%.5f" * 8 + ",%d" + ",%.5f" * 7 + "\n"
# The same row from the time's sign, seconds and microseconds (format_time_s's text).
_SPLIT_TIME_ROW = "%s%d.%06d" + _ROW[2:]
_ROW_FIELDS = 19


def format_time_s(t_ns: int) -> str:
    """``t_ns`` as seconds with six decimals, from the integer (no float rounding) [s]."""
    sign = "-" if t_ns < 0 else ""
    micros = abs(t_ns) // 1000
    return f"{sign}{micros // 1_000_000}.{micros % 1_000_000:06d}"


class EstimateTableWriter:
    """Write ``t,mu_fl,...,std_rr,status,mu_front,...,mu_in_use`` rows to a text stream,
    header first.

    Rows are complete lines written in one call each, or a run of them in one call
    (:meth:`write_rows`), so a reader never sees half a row.
    mu and std carry five decimals, far below the uncertainty of any estimate.
    """

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream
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
        self._stream.write(
            _ROW % (format_time_s(t_ns), *mu.tolist(), *std.tolist(), status, *levels.tolist())
        )

    def write_rows(self, t_ns: NDArray[np.int64], status: NDArray[np.int64],
                   rows: NDArray[np.float64]) -> None:
        """Append the rows of a run of steps at once, the text :meth:`write` gives each: the
        steps' times ``t_ns`` (n,) [ns], status bits (n,) and ``rows`` (n, 15), the mu, std
        and levels of each (:data:`~mu_can.estimator.step_runs.ROW_SIZE`)."""
        n = t_ns.shape[0]
        if n == 0:
            return
        micros = np.abs(t_ns) // 1000
        fields = np.empty((n, _ROW_FIELDS), dtype=object)
        fields[:, 0] = np.where(t_ns < 0, "-", "")
        fields[:, 1] = micros // 1_000_000
        fields[:, 2] = micros % 1_000_000
        fields[:, 3:11] = rows[:, :8]
        fields[:, 11] = status
        fields[:, 12:] = rows[:, 8:]
        self._stream.write((_SPLIT_TIME_ROW * n) % tuple(fields.ravel().tolist()))
