"""Scoring of estimate tables against the bench's ground truth (pure numpy, no plotting).

:mod:`.accuracy` reads the estimate table of ``mu-can replay`` and the truth table of
``mu-can simulate``, aligns them on ``t`` and scores each wheel: settling into the +-5 % band
after excitation (and again after every change of the truth), steady-state error, 2-sigma
coverage, availability, the confidently-wrong rate and, for split friction, whether left and
right are told apart. :mod:`.goals` states the issue's accuracy goals against those scores.
:mod:`.honesty` scores the table's every level (wheels, axles, road) for honesty: coverage,
confident errors, the floor, the friction in use and confident lows at low use.
"""

from mu_can.evaluation.accuracy import (
    EstimateSeries,
    RunScore,
    SegmentScore,
    SplitScore,
    TruthSeries,
    WheelScore,
    confidently_wrong,
    coverage,
    first_time,
    read_estimate_table,
    read_truth_table,
    score_run,
    settling_time,
    split_score,
    steady_state_error,
    truth_at,
    truth_segments,
)
from mu_can.evaluation.goals import GoalResult, check_goals

__all__ = [
    "EstimateSeries",
    "GoalResult",
    "RunScore",
    "SegmentScore",
    "SplitScore",
    "TruthSeries",
    "WheelScore",
    "check_goals",
    "confidently_wrong",
    "coverage",
    "first_time",
    "read_estimate_table",
    "read_truth_table",
    "score_run",
    "settling_time",
    "split_score",
    "steady_state_error",
    "truth_at",
    "truth_segments",
]
