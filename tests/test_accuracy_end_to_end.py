"""The accuracy benchmark's reduced scenario set, with loose thresholds, through the full path.

``mu-can simulate`` -> candump log + truth -> ``mu-can replay`` with a configuration whose
``filter:`` is set -> estimate table -> scores. The thresholds are far from the issue's goals
(``python -m benchmarks.accuracy`` reports those); they catch an estimator that has gone
wrong, not one that is merely untuned.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from benchmarks.accuracy import Cell, cell_config, format_seed_summary, median_over_seeds, run_grid
from mu_can.config import default_config_path, load_config
from mu_can.evaluation import EstimateSeries, read_estimate_table, read_truth_table, score_run

END_TOLERANCE = 0.25  # estimate over the last second within +-25 % of the truth, every wheel
COVERAGE_MIN = 0.50


def test_cell_config_sets_the_filter_and_keeps_the_rest_loadable(tmp_path) -> None:
    path = cell_config(default_config_path(), tmp_path, "ukf", "normalised")
    top = yaml.safe_load(path.read_text(encoding="utf-8"))
    assert top["filter"]["method"] == "ukf" and top["filter"]["model"] == "normalised"
    config = load_config(path)
    assert config.estimator.method == "ukf" and config.estimator.model == "normalised"
    assert config.vehicle == load_config(None).vehicle


@pytest.mark.parametrize(("scaling", "model"), [
    ("peak", "exact"),
    # a road whose whole curve scales: the exact form alone ends 20-50 % off there; model
    # auto, the default config's, finds the normalised form in the near-limit data
    ("similar", "auto"),
])
def test_paper_wet_ends_near_the_truth_with_honest_uncertainty(tmp_path, scaling, model) -> None:
    cell = Cell("paper_wet", scaling, "ckf", model)
    [result], _ = run_grid([cell], tmp_path, duration_s=10.0)
    assert result.score is not None, result.error
    est = read_estimate_table(tmp_path / f"{cell.stem}.csv")
    truth = read_truth_table(tmp_path / f"paper_wet_{scaling}.truth.csv")
    assert est.t.size >= 990  # 10 s at 100 Hz through replay
    last = est.t >= est.t[-1] - 1.0
    final = est.mu[last].mean(axis=0)
    true = truth.mu[-1]
    assert np.all(np.abs(final - true) <= END_TOLERANCE * true), (final, true)
    coverages = [w.coverage for w in result.score.wheels]
    assert min(coverages) > COVERAGE_MIN, coverages


def test_the_cubature_filter_does_not_read_the_rear_wheels_high_on_the_tyres_own_curves(
        tmp_path) -> None:
    # The rear tyres of paper_wet stay weakly informed, their std near the prior's: a
    # cubature filter predicting its points' mean force, below the force at its mean where
    # the force bends over the limit, ended them 0.11-0.13 high over the last third
    cell = Cell("paper_wet", "peak", "ckf", "auto")
    [result], _ = run_grid([cell], tmp_path)
    assert result.score is not None, result.error
    est = read_estimate_table(tmp_path / f"{cell.stem}.csv")
    truth = read_truth_table(tmp_path / "paper_wet_peak.truth.csv")
    last = est.t >= est.t[0] + 2.0 * (est.t[-1] - est.t[0]) / 3.0
    error = est.mu[last].mean(axis=0) - truth.mu[-1]
    assert np.all(np.abs(error) < 0.06), error


def test_split_mu_braking_tells_the_sides_apart_despite_an_accelerometer_offset(tmp_path
                                                                              ) -> None:
    # seed 3 draws the bench's largest a_x offset of the first six, +0.10 m/s^2: integrated
    # over the 5 s stop it would hold v_x 0.3 m/s high, and the slip so added read the grippy
    # side as slippery as the other
    cell = Cell("split_mu", "peak", "ekf", "auto")
    [result], _ = run_grid([cell], tmp_path, seed=3)
    assert result.score is not None, result.error
    goals = {goal.name: goal for goal in result.goals}
    assert goals["split"].met, goals["split"].detail
    # every wheel's truth inside its two sigma from the brake onset (4 s) on. Before it
    # nothing is excited and the estimate is the prior, 0.8 +- 2 x 0.25, whose lower edge is
    # the low side's 0.3 itself: there the coverage is the prior's, not the stop's
    est = read_estimate_table(tmp_path / f"{cell.stem}.csv")
    truth = read_truth_table(tmp_path / "split_mu_peak.truth.csv")
    braking = est.t - truth.t[0] >= 4.0
    stop = score_run(EstimateSeries(est.t[braking], est.mu[braking], est.std[braking],
                                    est.status[braking]), truth)
    assert min(w.coverage for w in stop.wheels) >= 0.9, [w.coverage for w in stop.wheels]


def test_the_seed_summary_keeps_never_settled_runs_in_its_median() -> None:
    never = math.inf
    assert median_over_seeds([3.0, 1.0, 2.0]) == 2.0
    assert median_over_seeds([1.0, 2.0, 3.0, 4.0]) == 2.5
    # two of four seeds never settle: the median is "never", not the mean of 2 and inf
    assert median_over_seeds([1.0, 2.0, never, never]) == never
    assert median_over_seeds([never, 1.0, 2.0]) == 2.0
    assert math.isnan(median_over_seeds([math.nan, math.nan]))


def test_the_seed_summary_has_one_row_per_cell(tmp_path) -> None:
    cells = [Cell("cruise", "peak", "ckf", "exact")]
    runs = []
    for seed in (0, 1):
        directory = tmp_path / f"seed{seed}"
        directory.mkdir()
        runs.append(run_grid(cells, directory, seed=seed, duration_s=5.0)[0])
    lines = format_seed_summary(runs)
    # header, rule, the paper's three rows and a blank line, then one row per cell
    assert len(lines) == 6 + len(cells)
    assert lines[2].split()[:2] == ["paper_dry", "paper"]
    assert lines[-1].split()[:4] == ["cruise", "peak", "ckf", "exact"]
    assert lines[-1].endswith("2/2")
