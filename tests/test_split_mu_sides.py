"""Split-mu braking from a spec-sheet config: the slippery side's locking is not laid on the
grippy side.

``mu-can simulate --scenario split_mu`` brakes straight at 0.45 g with the left wheels on
0.9 and the right on 0.3; the right wheels lock. After a climb the wheel calibration is still
young when they do, and a locking wheel is held for its unjudged gap: the update once blamed
its modelled force on the left side's free wheel, driven from 0.8 to 0.05 over a true 0.9.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mu_can.cli.main import main
from mu_can.evaluation.honesty import (
    COLUMN_NAMES,
    LevelTable,
    LevelTruth,
    read_level_table,
    read_level_truth,
    score_honesty,
)
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config

GRIPPY = (0, 2)
"""FL and RL: the left side, on 0.9."""
STIFFNESS_ERROR = (0.3, -0.3)
"""The honesty grid's configured stiffness error: longitudinal 30 % high, cornering low."""


def _drive(tmp_path: Path, vehicle: str, road: str | None) -> tuple[LevelTable, LevelTruth]:
    """Simulate and replay one split-mu braking of ``vehicle`` on a winter tyre."""
    log = tmp_path / "x.log"
    argv = ["simulate", "--scenario", "split_mu", "--vehicle", vehicle, "--tyre", "winter",
            "--sensors", "ideal", "--seed", "0", "--out", str(log)]
    if road is not None:
        argv += ["--road", road]
    assert main(argv) == 0
    config = write_config(BENCH_VEHICLES[vehicle], tmp_path / "spec.yaml", None,
                          STIFFNESS_ERROR)
    table = tmp_path / "x.csv"
    assert main(["replay", str(log), "--config", str(config), "--out", str(table)]) == 0
    est = read_level_table(table)
    return est, read_level_truth(tmp_path / "x.truth.csv", est.t)


def test_locking_after_a_climb_leaves_the_grippy_side_honest(tmp_path: Path) -> None:
    est, truth = _drive(tmp_path, "rwd", "grade=6%,bank=-3%")
    wheels = score_honesty(est, truth)["wheel"]
    for w, column in enumerate(wheels):
        assert column.coverage >= 0.95, (COLUMN_NAMES[w], column)
    for w in GRIPPY:
        assert wheels[w].below_use == 0.0, (COLUMN_NAMES[w], wheels[w])


def test_calibrated_wheels_still_tell_the_sides_apart(tmp_path: Path) -> None:
    # on the flat the calibration has learnt the radii before the braking: the locking
    # wheels' gaps are judged, and the front axle's two sides come apart
    est, truth = _drive(tmp_path, "sedan", None)
    braked = np.flatnonzero(truth.in_use[:, GRIPPY[0]] > 0.3)
    end = braked[-1]
    assert est.mu[end, 0] - est.mu[end, 1] > 0.3, est.mu[end, :4]
    assert est.mu[end, 0] >= truth.in_use[braked, 0].max() - 0.02
