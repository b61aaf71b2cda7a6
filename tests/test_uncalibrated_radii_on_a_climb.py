"""An all-wheel-drive car that starts on a climb with its four rolling radii off.

No axle of an all-wheel-drive car rolls freely on a climb, so nothing calibrates the radii
there (:mod:`mu_can.estimator.wheel_calibration`): a wheel 1 % small reads 1 % of slip that
no force made. Driven near the limit on a 6 % grade, with a 3 % bank and the radii as a
production car delivers them and no other effect, the two small wheels' mu fell from the
prior to 0.06-0.25 while the truth was 0.9 and the tyres used 0.2-0.3 g (2-sigma coverage
87-88 %, mu + 2 std below 0.6 in 2-4 % of the low-use steps). The
spec-sheet config, replayed through the CLI, must keep every wheel honest.
"""

from __future__ import annotations

import numpy as np
import pytest

from mu_can.cli.main import main
from mu_can.evaluation.honesty import (
    COLUMN_NAMES,
    read_level_table,
    read_level_truth,
    score_honesty,
)
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config

RADII = "wheel_radius=0.8%/-0.5%/0.3%/-1%"
"""FL/FR/RL/RR: the production sensor profile's radii, alone."""


@pytest.fixture(scope="module")
def climb(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple]:
    directory = tmp_path_factory.mktemp("climb")
    log = directory / "x.log"
    assert main(["simulate", "--scenario", "paper_dry", "--vehicle", "awd", "--tyre", "winter",
                 "--road", "grade=6%,bank=-3%", "--sensor-effect", RADII,
                 "--seed", "0", "--out", str(log)]) == 0
    config = write_config(BENCH_VEHICLES["awd"], directory / "spec.yaml", None, (0.3, -0.3))
    table = directory / "x.csv"
    assert main(["replay", str(log), "--config", str(config), "--out", str(table)]) == 0
    est = read_level_table(table)
    truth = read_level_truth(directory / "x.truth.csv", est.t)
    return {"scores": score_honesty(est, truth), "est": est, "truth": truth}


def test_every_wheel_covers_the_truth_while_its_radius_is_unlearnt(climb):
    wheels = climb["scores"]["wheel"]
    coverage = {COLUMN_NAMES[i]: round(c.coverage, 3) for i, c in enumerate(wheels)}
    assert all(c >= 0.95 for c in coverage.values()), coverage


def test_no_wheel_claims_a_slippery_road_at_low_use(climb):
    wheels = climb["scores"]["wheel"]
    assert all(np.isnan(c.low_use_low) or c.low_use_low == 0.0 for c in wheels)


def test_no_wheel_reads_its_radius_as_a_collapse(climb):
    """The truth is 0.9 on every wheel: a wheel at 0.3 or below reads a radius as friction."""
    est = climb["est"]
    assert est.mu[:, :4].min(axis=0).min() > 0.3, est.mu[:, :4].min(axis=0)
