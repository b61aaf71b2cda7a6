"""The accuracy benchmark's reduced scenario set, with loose thresholds, through the full path.

``mu-can simulate`` -> candump log + truth -> ``mu-can replay`` with a configuration whose
``filter:`` is set -> estimate table -> scores. The thresholds are far from the issue's goals
(``python -m benchmarks.accuracy`` reports those); they catch an estimator that has gone
wrong, not one that is merely untuned.
"""

from __future__ import annotations

import numpy as np
import yaml

from benchmarks.accuracy import Cell, cell_config, run_grid
from mu_can.config import default_config_path, load_config
from mu_can.evaluation import read_estimate_table, read_truth_table

END_TOLERANCE = 0.25  # estimate over the last second within +-25 % of the truth, every wheel
COVERAGE_MIN = 0.50


def test_cell_config_sets_the_filter_and_keeps_the_rest_loadable(tmp_path) -> None:
    path = cell_config(default_config_path(), tmp_path, "ukf", "normalised")
    top = yaml.safe_load(path.read_text(encoding="utf-8"))
    assert top["filter"]["method"] == "ukf" and top["filter"]["model"] == "normalised"
    config = load_config(path)
    assert config.estimator.method == "ukf" and config.estimator.model == "normalised"
    assert config.vehicle == load_config(None).vehicle


def test_paper_wet_ends_near_the_truth_with_honest_uncertainty(tmp_path) -> None:
    cell = Cell("paper_wet", "peak", "ckf", "exact")
    [result], _ = run_grid([cell], tmp_path, duration_s=10.0)
    assert result.score is not None, result.error
    est = read_estimate_table(tmp_path / f"{cell.stem}.csv")
    truth = read_truth_table(tmp_path / "paper_wet_peak.truth.csv")
    assert est.t.size >= 990  # 10 s at 100 Hz through replay
    last = est.t >= est.t[-1] - 1.0
    final = est.mu[last].mean(axis=0)
    true = truth.mu[-1]
    assert np.all(np.abs(final - true) <= END_TOLERANCE * true), (final, true)
    coverages = [w.coverage for w in result.score.wheels]
    assert min(coverages) > COVERAGE_MIN, coverages
