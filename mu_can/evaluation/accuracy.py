"""Scores of one estimate table against the truth table of the same simulated drive.

Definitions (all per wheel, FL FR RL RR; times in seconds from the truth table's first row):

Alignment
    Every estimate row is compared with the truth row at or just before its ``t`` (zero-order
    hold: the truth is a 100 Hz table of a piecewise-constant mu, so interpolating would
    invent in-between friction values at a step). No shift for the estimator's input delay:
    the lag of its inputs (the yaw-acceleration derivative, CAN cycle times) is part of the
    latency being scored.
Excitation (the settling clock)
    A wheel is *physically* excited from the first row whose truth friction utilisation
    ``|F| / (mu F_z)`` reaches ``util_threshold`` (default 0.5: where a Dugoff tyre's force
    demand reaches ``mu F_z / 2`` and mu becomes observable, see ERRATA). The truth is used
    here, not the estimator's own NOT_EXCITED bit, so a late excitation detector costs
    settling time instead of hiding it. The bit is scored separately, as availability.
Segments
    The truth of a wheel is cut where its mu changes (``mu_step``); each segment is scored on
    its own, its settling clock starting at the first excitation at or after its start.
Settling time
    From the clock start to the first row from which the estimate stays within
    ``band * truth`` (default 5 %) until the segment ends; 0 if it is within from the clock
    start on, ``inf`` if it is outside at the segment's last row, NaN if the segment never
    sees excitation.
Steady-state error
    Mean ``|estimate - truth| / truth`` from the settling row to the segment's end; if it never
    settles, over the last third of the segment after the clock start (flagged
    ``settled=False``). ``band_abs`` is the largest ``|estimate - truth|`` over the same rows,
    for comparison with the paper's bands (+-0.02 / +-0.03 / +-0.01).
Coverage
    Share of all rows with ``|estimate - truth| <= 2 std``.
Availability
    Share of all rows whose NOT_EXCITED bit of the wheel is clear (the estimator says the
    measurements inform it; the estimator sets every bit while it does not update).
Confidently wrong
    Rows with ``std < 0.05`` and ``|estimate - truth| > 0.1``; their share of all rows, and of
    the physically unexcited rows (utilisation below the threshold).
Split friction (per axle)
    ``d = mu_left - mu_right`` against the truth's, with ``std_d = hypot(std_l, std_r)`` (the
    table has no cross-covariance, so this ignores correlation between the two wheels).
    Scored over the rows where the car moves (truth ``vx >= min_speed``) after the axle's
    first excitation: told apart if ``|d_err| <= 0.1``; honest if ``|d_err| <= 2 std_d`` (the
    uncertainty says the difference is not resolved that well); met if either holds, at the
    mean of the window's last ``final_s`` seconds.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mu_can.estimator.status import Status

WHEEL_NAMES = ("fl", "fr", "rl", "rr")
_NOT_EXCITED = (
    int(Status.NOT_EXCITED_FL),
    int(Status.NOT_EXCITED_FR),
    int(Status.NOT_EXCITED_RL),
    int(Status.NOT_EXCITED_RR),
)

BAND = 0.05
"""The paper's criterion: within +-5 % of the truth."""
UTIL_THRESHOLD = 0.5
CONFIDENT_STD = 0.05
WRONG_ERROR = 0.1
SPLIT_TOLERANCE = 0.1

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EstimateSeries:
    """The estimate table: ``t`` (n,) [s], ``mu`` and ``std`` (n, 4), ``status`` (n,) bits."""

    t: FloatArray
    mu: FloatArray
    std: FloatArray
    status: NDArray[np.int64]

    def informed(self) -> NDArray[np.bool_]:
        """(n, 4): the wheel's NOT_EXCITED bit is clear."""
        bits = np.array(_NOT_EXCITED, dtype=np.int64)
        informed: NDArray[np.bool_] = (self.status[:, None] & bits[None, :]) == 0
        return informed


@dataclass(frozen=True)
class TruthSeries:
    """The truth table's columns used in scoring: ``t`` (n,), ``mu``, ``util`` (n, 4), ``vx``."""

    t: FloatArray
    mu: FloatArray
    util: FloatArray
    vx: FloatArray


def _read_csv(path: str | os.PathLike[str]) -> tuple[list[str], FloatArray]:
    with open(path, encoding="ascii") as stream:
        header = stream.readline().strip().split(",")
        data = np.loadtxt(stream, delimiter=",", ndmin=2)
    if data.size == 0:
        data = np.empty((0, len(header)))
    return header, data


def read_estimate_table(path: str | os.PathLike[str]) -> EstimateSeries:
    """Read the ``t,mu_fl,...,std_rr,status`` table that ``mu-can replay --out x.csv`` writes."""
    header, data = _read_csv(path)
    col = {name: i for i, name in enumerate(header)}
    mu = data[:, [col[f"mu_{w}"] for w in WHEEL_NAMES]]
    std = data[:, [col[f"std_{w}"] for w in WHEEL_NAMES]]
    return EstimateSeries(data[:, col["t"]].copy(), mu, std,
                          data[:, col["status"]].astype(np.int64))


def read_truth_table(path: str | os.PathLike[str]) -> TruthSeries:
    """Read the ``<stem>.truth.csv`` that ``mu-can simulate --out <stem>.log`` writes."""
    header, data = _read_csv(path)
    col = {name: i for i, name in enumerate(header)}
    return TruthSeries(
        data[:, col["t"]].copy(),
        data[:, [col[f"mu_{w}"] for w in WHEEL_NAMES]],
        data[:, [col[f"util_{w}"] for w in WHEEL_NAMES]],
        data[:, col["vx_mps"]].copy(),
    )


def truth_at(truth: TruthSeries, t: FloatArray) -> TruthSeries:
    """The truth rows at or just before each of ``t`` (zero-order hold; the first before it)."""
    index = np.searchsorted(truth.t, t, side="right") - 1
    index = np.clip(index, 0, max(truth.t.size - 1, 0))
    return TruthSeries(np.asarray(t, dtype=float).copy(), truth.mu[index], truth.util[index],
                       truth.vx[index])


def first_time(t: FloatArray, mask: NDArray[np.bool_], start: float = -math.inf) -> float:
    """The first ``t`` at or after ``start`` where ``mask`` holds; NaN if none."""
    hits = np.flatnonzero(mask & (t >= start))
    return float(t[hits[0]]) if hits.size else math.nan


def truth_segments(t: FloatArray, truth: FloatArray) -> list[tuple[float, float]]:
    """``(start, end)`` of each stretch of constant ``truth``; the last ends at ``inf``."""
    if t.size == 0:
        return []
    changes = np.flatnonzero(np.abs(np.diff(truth)) > 1e-9) + 1
    starts = [float(t[0]), *(float(t[i]) for i in changes)]
    return list(zip(starts, [*starts[1:], math.inf], strict=True))


def settling_time(t: FloatArray, estimate: FloatArray, truth: FloatArray, clock_start: float,
                  end: float = math.inf, band: float = BAND) -> float:
    """Seconds from ``clock_start`` until ``estimate`` enters ``band * |truth|`` for good.

    "For good" means until ``end`` (exclusive). 0 if within from ``clock_start`` on; ``inf``
    if outside at the last row before ``end``; NaN if ``clock_start`` is NaN or no row lies in
    ``[clock_start, end)``.
    """
    if math.isnan(clock_start):
        return math.nan
    window = np.flatnonzero((t >= clock_start) & (t < end))
    if window.size == 0:
        return math.nan
    outside = np.abs(estimate[window] - truth[window]) > band * np.abs(truth[window])
    if outside[-1]:
        return math.inf
    out = np.flatnonzero(outside)
    if out.size == 0:
        return 0.0
    return max(0.0, float(t[window[out[-1] + 1]]) - clock_start)


def steady_state_error(t: FloatArray, estimate: FloatArray, truth: FloatArray, start: float,
                       end: float = math.inf) -> tuple[float, float]:
    """``(mean |e| / truth, max |e|)`` over the rows in ``[start, end)``; NaNs for none."""
    window = (t >= start) & (t < end)
    if not window.any():
        return math.nan, math.nan
    error = np.abs(estimate[window] - truth[window])
    return float(np.mean(error / np.abs(truth[window]))), float(np.max(error))


def coverage(error: FloatArray, std: FloatArray, k: float = 2.0) -> float:
    """Share of rows with ``|error| <= k std``; NaN for no rows."""
    return float(np.mean(np.abs(error) <= k * std)) if error.size else math.nan


def confidently_wrong(error: FloatArray, std: FloatArray, std_max: float = CONFIDENT_STD,
                      error_min: float = WRONG_ERROR) -> NDArray[np.bool_]:
    """Rows where the estimate claims ``std < std_max`` while ``|error| > error_min``."""
    return (std < std_max) & (np.abs(error) > error_min)


@dataclass(frozen=True)
class SegmentScore:
    """One stretch of constant truth of one wheel (times from the truth's first row) [s]."""

    start: float
    end: float
    truth: float
    clock_start: float
    """First physical excitation in the segment (NaN: none)."""
    settle_s: float
    """From clock_start (inf: never settled; NaN: never excited)."""
    steady_error: float
    """Mean |error| / truth after settling (or over the last third, see ``settled``)."""
    band_abs: float
    """Largest |error| over the same rows."""
    settled: bool


@dataclass(frozen=True)
class WheelScore:
    """Every score of one wheel over one run."""

    segments: tuple[SegmentScore, ...]
    onset: float
    """First physical excitation [s] (NaN: none)."""
    first_informed: float
    """First row whose NOT_EXCITED bit is clear [s] (NaN: none)."""
    coverage: float
    availability: float
    confidently_wrong: float
    confidently_wrong_unexcited: float
    """Share of the physically unexcited rows (NaN: there are none)."""


@dataclass(frozen=True)
class SplitScore:
    """Left minus right of one axle against the truth, at the end of the moving window."""

    truth_difference: float
    estimate_difference: float
    std_difference: float
    told_apart: bool
    honest: bool
    share_met: float
    """Share of the window's rows where told apart or honest (NaN: empty window)."""

    @property
    def met(self) -> bool:
        return self.told_apart or self.honest


@dataclass(frozen=True)
class RunScore:
    """The scores of one run: four wheels and two axles."""

    wheels: tuple[WheelScore, WheelScore, WheelScore, WheelScore]
    splits: tuple[SplitScore, SplitScore]
    duration_s: float
    road: tuple[SegmentScore, ...]
    """The segments of the road's mu: the mean of the four estimates against the mean of the
    four truths, the clock started by the first excitation of any wheel. What the wheels
    share, free of the left-right difference a drive may barely inform."""

    def worst_settle(self) -> float:
        """Largest settling time of the wheels' first segments (after the first excitation).

        inf if a wheel never settles; a wheel never excited is left out (NaN if all are).
        """
        values = [w.segments[0].settle_s for w in self.wheels if w.segments]
        values = [v for v in values if not math.isnan(v)]
        return max(values) if values else math.nan

    def worst_resettle(self) -> float:
        """Largest settling time over every segment after a change of the truth (NaN: none)."""
        values = [s.settle_s for w in self.wheels for s in w.segments[1:]]
        values = [v for v in values if not math.isnan(v)]
        return max(values) if values else math.nan

    def worst(self, attribute: str, segment: int = -1) -> float:
        """Largest value of a segment attribute (``steady_error``, ``band_abs``) over wheels."""
        values = [getattr(w.segments[segment], attribute) for w in self.wheels if w.segments]
        values = [v for v in values if not math.isnan(v)]
        return max(values) if values else math.nan


def _segment_scores(t: FloatArray, estimate: FloatArray, truth: FloatArray,
                    excited: NDArray[np.bool_], band: float) -> tuple[SegmentScore, ...]:
    out = []
    for start, end in truth_segments(t, truth):
        clock = first_time(t, excited & (t < end), start)
        settle = settling_time(t, estimate, truth, clock, end, band)
        settled = math.isfinite(settle)
        if settled:
            ss_start = clock + settle
        else:
            window_start = clock if not math.isnan(clock) else start
            last = float(t[t < end][-1])
            ss_start = window_start + (last - window_start) * 2.0 / 3.0
        ss, band_abs = steady_state_error(t, estimate, truth, ss_start, end)
        value = float(truth[np.searchsorted(t, start)])
        out.append(SegmentScore(start, end, value, clock, settle, ss, band_abs, settled))
    return tuple(out)


def split_score(t: FloatArray, est: EstimateSeries, truth: TruthSeries, left: int, right: int,
                start: float, min_speed: float = 3.0, final_s: float = 1.0,
                tolerance: float = SPLIT_TOLERANCE) -> SplitScore:
    """Left/right difference of one axle (``left``, ``right``: wheel indices), see module doc."""
    d_true = truth.mu[:, left] - truth.mu[:, right]
    d_est = est.mu[:, left] - est.mu[:, right]
    std_d = np.hypot(est.std[:, left], est.std[:, right])
    window = truth.vx >= min_speed
    if not math.isnan(start):
        window &= t >= start
    rows = np.flatnonzero(window)
    if rows.size == 0:
        nan = math.nan
        return SplitScore(nan, nan, nan, False, False, nan)
    err = np.abs(d_est[rows] - d_true[rows])
    share = float(np.mean((err <= tolerance) | (err <= 2.0 * std_d[rows])))
    final = rows[t[rows] >= t[rows[-1]] - final_s]
    dt, de, sd = (float(np.mean(x[final])) for x in (d_true, d_est, std_d))
    final_err = abs(de - dt)
    return SplitScore(dt, de, sd, final_err <= tolerance, final_err <= 2.0 * sd, share)


def score_run(est: EstimateSeries, truth: TruthSeries, *, band: float = BAND,
              util_threshold: float = UTIL_THRESHOLD, min_speed: float = 3.0) -> RunScore:
    """Score an estimate table against the truth of its drive (module docstring)."""
    if est.t.size == 0 or truth.t.size == 0:
        raise ValueError("empty estimate or truth table")
    origin = float(truth.t[0])
    t = est.t - origin
    aligned = truth_at(TruthSeries(truth.t - origin, truth.mu, truth.util, truth.vx), t)
    informed = est.informed()
    error = est.mu - aligned.mu
    wheels = []
    for w in range(4):
        excited = aligned.util[:, w] >= util_threshold
        wrong = confidently_wrong(error[:, w], est.std[:, w])
        unexcited = ~excited
        wheels.append(WheelScore(
            segments=_segment_scores(t, est.mu[:, w], aligned.mu[:, w], excited, band),
            onset=first_time(t, excited),
            first_informed=first_time(t, informed[:, w]),
            coverage=coverage(error[:, w], est.std[:, w]),
            availability=float(np.mean(informed[:, w])),
            confidently_wrong=float(np.mean(wrong)),
            confidently_wrong_unexcited=(float(np.mean(wrong[unexcited]))
                                         if unexcited.any() else math.nan),
        ))
    splits = []
    for left, right in ((0, 1), (2, 3)):
        onsets = [wheels[left].onset, wheels[right].onset]
        onsets = [o for o in onsets if not math.isnan(o)]
        start = min(onsets) if onsets else math.nan
        splits.append(split_score(t, est, aligned, left, right, start, min_speed))
    any_excited = np.any(aligned.util >= util_threshold, axis=1, keepdims=False)
    road = _segment_scores(t, est.mu.mean(axis=1), aligned.mu.mean(axis=1), any_excited, band)
    return RunScore(tuple(wheels), tuple(splits),  # type: ignore[arg-type]
                    float(t[-1] - t[0]), road)
