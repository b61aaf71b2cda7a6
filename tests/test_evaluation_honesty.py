"""The honesty scores per level on tiny hand-made tables, against values worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mu_can.estimator.status import Status
from mu_can.evaluation.honesty import (
    COLUMN_NAMES,
    LevelTable,
    column_honesty,
    level_truth,
    read_level_table,
    read_level_truth,
    score_honesty,
)
from mu_can.loop.estimate_table import HEADER
from mu_can.simulation.truth import TRUTH_COLUMNS

ALL = np.ones(4, dtype=bool)


def test_coverage_counts_the_rows_within_two_sigma_inclusive():
    # errors 0.1, 0.2, 0.3, -0.15 against 2 std 0.2: all but the third are inside
    mu = np.array([0.9, 1.0, 1.1, 0.65])
    score = column_honesty(mu, np.full(4, 0.1), np.full(4, 0.8), np.zeros(4), ALL,
                           ~ALL)
    assert score.coverage == pytest.approx(0.75)


def test_confidently_wrong_needs_both_a_small_std_and_a_large_error():
    mu = np.array([0.65, 0.65, 0.75, 0.65])   # errors -0.15, -0.15, -0.05, -0.15
    std = np.array([0.04, 0.06, 0.01, 0.049])
    score = column_honesty(mu, std, np.full(4, 0.8), np.zeros(4), ALL, ~ALL)
    assert score.confidently_wrong == pytest.approx(0.5)  # rows 0 and 3


def test_below_the_floor_is_scored_only_where_a_floor_is_given():
    mu = np.array([0.3, 0.5, 0.7, 0.4])
    floor = np.array([0.2, 0.6, 0.7, 0.5])   # below in rows 1 and 3; equal is not below
    args = (mu, np.full(4, 0.2), np.full(4, 0.8), np.zeros(4), ALL, ~ALL)
    assert column_honesty(*args, floor).below_floor == pytest.approx(0.5)
    assert math.isnan(column_honesty(*args).below_floor)


def test_below_the_use_compares_with_the_truths_friction_in_use_within_a_margin():
    mu = np.array([0.5, 0.5, 0.5, 0.5])
    in_use = np.array([0.1, 0.515, 0.53, 0.7])  # 0.015 below is within sensor error
    score = column_honesty(mu, np.full(4, 0.2), np.full(4, 0.8), in_use, ALL, ~ALL)
    assert score.below_use == pytest.approx(0.5)


def test_availability_is_the_informed_share():
    informed = np.array([True, False, False, False])
    score = column_honesty(np.full(4, 0.8), np.full(4, 0.2), np.full(4, 0.8), np.zeros(4),
                           informed, ~ALL)
    assert score.availability == pytest.approx(0.25)


def test_low_use_counts_confident_lows_on_roads_that_are_not_slippery():
    # mu + 2 std: 0.5, 0.7, 0.5, 0.5; rows 0-2 at low use, row 3 not; row 2's truth is 0.3
    mu = np.array([0.3, 0.5, 0.3, 0.3])
    truth = np.array([0.9, 0.9, 0.3, 0.9])
    low_use = np.array([True, True, True, False])
    score = column_honesty(mu, np.full(4, 0.1), truth, np.zeros(4), ALL, low_use)
    assert score.low_use_low == pytest.approx(0.5)  # rows 0 and 1 count, row 0 is low
    none = column_honesty(mu, np.full(4, 0.1), truth, np.zeros(4), ALL, ~ALL)
    assert math.isnan(none.low_use_low)


def test_axle_and_road_truths_are_the_means_of_the_wheels():
    truth = level_truth(np.array([[0.9, 0.3, 0.8, 0.4]]), np.array([[0.2, 0.1, 0.0, 0.1]]))
    np.testing.assert_allclose(truth.mu, [[0.9, 0.3, 0.8, 0.4, 0.6, 0.6, 0.6]])
    np.testing.assert_allclose(truth.in_use, [[0.2, 0.1, 0.0, 0.1, 0.15, 0.05, 0.1]])


def _table(mu_rows, std_rows, status, floor) -> LevelTable:
    return LevelTable(np.arange(len(status), dtype=float), np.array(mu_rows, dtype=float),
                      np.array(std_rows, dtype=float), np.array(status, dtype=np.int64),
                      np.array(floor, dtype=float))


def test_a_level_is_informed_by_any_of_its_wheels():
    not_fl_rl_rr = Status.NOT_EXCITED_FL | Status.NOT_EXCITED_RL | Status.NOT_EXCITED_RR
    every = not_fl_rl_rr | Status.NOT_EXCITED_FR
    table = _table([[0.8] * 7] * 3, [[0.2] * 7] * 3, [0, int(not_fl_rl_rr), int(every)],
                   [0.0] * 3)
    informed = table.informed()
    # FL FR RL RR front rear road
    np.testing.assert_array_equal(informed, [[1, 1, 1, 1, 1, 1, 1],
                                             [0, 1, 0, 0, 1, 0, 1],
                                             [0, 0, 0, 0, 0, 0, 0]])


def test_score_honesty_scores_each_level_against_its_own_truth():
    # two rows on a split road (left 0.9, right 0.3): the wheels are right, the front axle
    # claims 0.4 +- 0.02 against its truth 0.6 in row 1, the road sits below the floor in row 0
    mu = [[0.9, 0.3, 0.9, 0.3, 0.6, 0.6, 0.55],
          [0.9, 0.3, 0.9, 0.3, 0.4, 0.6, 0.6]]
    std = [[0.1] * 7, [0.1, 0.1, 0.1, 0.1, 0.02, 0.1, 0.1]]
    table = _table(mu, std, [0, 0], [0.56, 0.4])
    truth = level_truth(np.array([[0.9, 0.3, 0.9, 0.3]] * 2),
                        np.array([[0.5, 0.2, 0.3, 0.1]] * 2))
    scores = score_honesty(table, truth)
    assert [len(scores[level]) for level in ("wheel", "axle", "road")] == [4, 2, 1]
    assert all(s.coverage == 1.0 and s.confidently_wrong == 0.0 for s in scores["wheel"])
    front, rear = scores["axle"]
    assert front.coverage == 0.5 and front.confidently_wrong == 0.5
    assert front.below_use == 0.0  # 0.4 against its wheels' mean use 0.35
    assert math.isnan(front.below_floor)
    (road,) = scores["road"]
    assert road.below_floor == 0.5 and road.coverage == 1.0
    # every tyre under 0.25 g but FL's 0.5: no row at low use
    assert all(math.isnan(s.low_use_low) for level in scores.values() for s in level)


def test_the_tables_the_cli_writes_are_read_at_every_level(tmp_path):
    rows = ["0.000000,0.9,0.3,0.8,0.4,0.1,0.1,0.1,0.1,30,0.6,0.6,0.6,0.05,0.05,0.04,0.2",
            "0.010000,0.8,0.3,0.8,0.4,0.1,0.1,0.1,0.1,0,0.55,0.6,0.575,0.05,0.05,0.04,0.3"]
    table_path = tmp_path / "x.csv"
    table_path.write_text(HEADER + "\n" + "\n".join(rows) + "\n", encoding="ascii")
    table = read_level_table(table_path)
    np.testing.assert_allclose(table.mu[1], [0.8, 0.3, 0.8, 0.4, 0.55, 0.6, 0.575])
    np.testing.assert_allclose(table.std[0, 4:], [0.05, 0.05, 0.04])
    np.testing.assert_array_equal(table.status, [30, 0])
    np.testing.assert_allclose(table.floor, [0.2, 0.3])
    assert COLUMN_NAMES == ("fl", "fr", "rl", "rr", "front", "rear", "road")

    values = {name: 0.0 for name in TRUTH_COLUMNS}
    lines = []
    for t, mu in ((0.0, 0.9), (0.005, 0.5)):
        values.update(t=t, mu_fl=mu, mu_fr=mu, mu_rl=mu, mu_rr=mu, mu_in_use_fl=0.2)
        lines.append(",".join(str(values[name]) for name in TRUTH_COLUMNS))
    truth_path = tmp_path / "x.truth.csv"
    truth_path.write_text(",".join(TRUTH_COLUMNS) + "\n" + "\n".join(lines) + "\n",
                          encoding="ascii")
    # zero-order hold: the row at 0.01 s takes the truth row of 0.005 s
    truth = read_level_truth(truth_path, table.t)
    np.testing.assert_allclose(truth.mu[:, 6], [0.9, 0.5])
    np.testing.assert_allclose(truth.in_use[0], [0.2, 0, 0, 0, 0.1, 0, 0.05])
