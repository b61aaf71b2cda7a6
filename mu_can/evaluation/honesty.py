"""Honesty of one estimate table against the truth of its drive, per level: wheel, axle, road.

Definitions (every share is of the table's rows; times aligned as in :mod:`.accuracy`, the
truth row at or just before each estimate row):

Levels
    The seven estimates of the table: the four wheels (FL FR RL RR), the two axles (front,
    rear) and the road, each with its std. An axle's truth is the mean of its two wheels'
    true mu, the road's the mean of all four; likewise the friction in use, ``|F| / F_z`` of
    the truth table, at each level.
Coverage
    ``|estimate - truth| <= 2 std``.
Confidently wrong
    ``std < 0.05`` while ``|estimate - truth| > 0.1``.
Below the floor
    The estimate below the table's own ``mu_in_use``, the friction the estimator shows the
    tyres to be using. That floor bounds the road's load-weighted mean (a wheel on the slippery
    side of a split road may lie below it), so it is scored at the road only: NaN elsewhere.
Below the use
    The estimate below the friction the truth's tyres use at that level by more than
    ``0.02``, the sensor error the floor may carry (an accelerometer's offset of 0.15 m/s^2
    and a tilt of 1 deg are each 0.015-0.017 g): what no honest estimate may claim, however
    uncertain.
Availability
    The level is informed: its wheel's NOT_EXCITED bit clear; an axle with either of its
    wheels', the road with any wheel's.
Low use, confidently low
    Among the rows where every wheel of the truth uses less than ``0.25`` of its load
    (``|F| / F_z``, in g of use) and the level's truth is at least ``0.6``, the share with
    ``mu + 2 std < 0.6``: a "slippery road" claimed where nothing was measured and the road is
    not slippery. NaN where there are no such rows; on a road whose truth is below 0.6 a low
    estimate is no false alarm.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mu_can.evaluation.accuracy import (
    WHEEL_NAMES,
    EstimateSeries,
    FloatArray,
    confidently_wrong,
    coverage,
)

LEVEL_NAMES = ("wheel", "axle", "road")
COLUMN_NAMES = (*WHEEL_NAMES, "front", "rear", "road")
"""The seven estimates of a :class:`LevelTable`, in its columns' order."""
LEVEL_COLUMNS = {"wheel": (0, 1, 2, 3), "axle": (4, 5), "road": (6,)}

LOW_USE = 0.25
"""Friction in use [g] below which the tyres say nothing of a high mu."""
LOW_BOUND = 0.6
"""``mu + 2 std`` below this at low use is a confident "slippery road"."""
USE_MARGIN = 0.02
"""How far below the truth's friction in use an estimate may sit within sensor error [1]."""

# The level estimates as means of the wheels' (FL FR RL RR): front, rear, road.
_LEVEL_WEIGHTS = np.array([
    [0.5, 0.5, 0.0, 0.0],
    [0.0, 0.0, 0.5, 0.5],
    [0.25, 0.25, 0.25, 0.25],
])


@dataclass(frozen=True)
class LevelTable:
    """The estimate table at every level: ``t`` (n,) [s], ``mu`` and ``std`` (n, 7) in the
    order of :data:`COLUMN_NAMES`, ``status`` (n,) bits and ``floor`` (n,), its mu_in_use."""

    t: FloatArray
    mu: FloatArray
    std: FloatArray
    status: NDArray[np.int64]
    floor: FloatArray

    def informed(self) -> NDArray[np.bool_]:
        """(n, 7): the level is informed (module docstring)."""
        wheels = EstimateSeries(self.t, self.mu[:, :4], self.std[:, :4], self.status).informed()
        return np.hstack([wheels, wheels[:, :2].any(axis=1, keepdims=True),
                          wheels[:, 2:].any(axis=1, keepdims=True),
                          wheels.any(axis=1, keepdims=True)])


@dataclass(frozen=True)
class LevelTruth:
    """The truth at every level, aligned with a table's rows: ``mu`` and ``in_use`` (n, 7)."""

    mu: FloatArray
    in_use: FloatArray


def read_level_table(path: str | os.PathLike[str]) -> LevelTable:
    """Read every level of the table that ``mu-can replay --out x.csv`` writes."""
    with open(path, encoding="ascii") as stream:
        header = stream.readline().strip().split(",")
        data = np.loadtxt(stream, delimiter=",", ndmin=2)
    if data.size == 0:
        data = np.empty((0, len(header)))
    col = {name: i for i, name in enumerate(header)}
    return LevelTable(
        data[:, col["t"]].copy(),
        data[:, [col[f"mu_{c}"] for c in COLUMN_NAMES]],
        data[:, [col[f"std_{c}"] for c in COLUMN_NAMES]],
        data[:, col["status"]].astype(np.int64),
        data[:, col["mu_in_use"]].copy(),
    )


def read_level_truth(path: str | os.PathLike[str], t: FloatArray) -> LevelTruth:
    """Read ``<stem>.truth.csv`` and align it with the table rows at ``t`` [s, log clock]."""
    with open(path, encoding="ascii") as stream:
        header = stream.readline().strip().split(",")
        data = np.loadtxt(stream, delimiter=",", ndmin=2)
    col = {name: i for i, name in enumerate(header)}
    index = np.clip(np.searchsorted(data[:, col["t"]], t, side="right") - 1, 0,
                    max(data.shape[0] - 1, 0))
    rows = data[index]
    return level_truth(rows[:, [col[f"mu_{w}"] for w in WHEEL_NAMES]],
                       rows[:, [col[f"mu_in_use_{w}"] for w in WHEEL_NAMES]])


def level_truth(mu: FloatArray, in_use: FloatArray) -> LevelTruth:
    """The seven levels' truth from the wheels' true mu and friction in use, (n, 4) each."""
    return LevelTruth(np.hstack([mu, mu @ _LEVEL_WEIGHTS.T]),
                      np.hstack([in_use, in_use @ _LEVEL_WEIGHTS.T]))


def _share(mask: NDArray[np.bool_]) -> float:
    return float(np.mean(mask)) if mask.size else math.nan


@dataclass(frozen=True)
class ColumnHonesty:
    """The honesty scores of one estimate (a wheel, an axle or the road) over one run."""

    coverage: float
    confidently_wrong: float
    below_floor: float
    """NaN where the floor does not bound the estimate (wheels, axles)."""
    below_use: float
    availability: float
    low_use_low: float
    """NaN: no low-use rows on a road whose truth is at least :data:`LOW_BOUND`."""


def column_honesty(mu: FloatArray, std: FloatArray, truth: FloatArray, in_use: FloatArray,
                   informed: NDArray[np.bool_], low_use: NDArray[np.bool_],
                   floor: FloatArray | None = None) -> ColumnHonesty:
    """Score one estimate's rows (all (n,)); ``floor`` None: not bounded by the floor.

    ``low_use`` marks the rows where every wheel uses less than :data:`LOW_USE`.
    """
    error = mu - truth
    counted = low_use & (truth >= LOW_BOUND)
    low = (mu + 2.0 * std < LOW_BOUND)[counted]
    return ColumnHonesty(
        coverage=coverage(error, std),
        confidently_wrong=_share(confidently_wrong(error, std)),
        below_floor=math.nan if floor is None else _share(mu < floor),
        below_use=_share(mu < in_use - USE_MARGIN),
        availability=_share(informed),
        low_use_low=_share(low),
    )


def score_honesty(table: LevelTable, truth: LevelTruth) -> dict[str, tuple[ColumnHonesty, ...]]:
    """Every column's scores by level name (:data:`LEVEL_COLUMNS`), from aligned rows."""
    if table.t.size == 0:
        raise ValueError("empty estimate table")
    informed = table.informed()
    low_use = np.all(truth.in_use[:, :4] < LOW_USE, axis=1)
    road = COLUMN_NAMES.index("road")
    columns = [
        column_honesty(table.mu[:, c], table.std[:, c], truth.mu[:, c], truth.in_use[:, c],
                       informed[:, c], low_use, table.floor if c == road else None)
        for c in range(len(COLUMN_NAMES))
    ]
    return {level: tuple(columns[c] for c in index) for level, index in LEVEL_COLUMNS.items()}
