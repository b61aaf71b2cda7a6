"""While a fault bit is set, the rows it names teach the estimate nothing.

Each fault of the hard bench is simulated and replayed with the spec-sheet config, and the
estimate table is read where the fault's bit stands: SIGN_SUSPECT holds every level at the
prior (what was learnt from a false sign is discarded, and nothing new is learnt);
WHEEL_RADIUS_MISMATCH holds the mismatched wheel; a speed signal SPEED_SIGNAL_MISMATCH flags
leaves the estimate exactly as the same drive without a speed signal has it; ROAD_SLOPE
makes no update, so no level's mean moves while it stands.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mu_can.cli.main import main
from mu_can.estimator.status import Status
from mu_can.evaluation.honesty import LevelTable, read_level_table
from tests.test_real_car_effects import TYRE, _config


def _replay(directory: Path, scenario: str, effects: tuple[str, ...],
            speed_signal: bool = False, duration_s: float | None = 12.0) -> LevelTable:
    """``mu-can simulate`` a drive of the reference sedan with ``effects`` (its options),
    ``duration_s`` long (None: the scenario's own length), and ``mu-can replay`` it with the
    spec-sheet config; the estimate table."""
    log = directory / "x.log"
    if not log.exists():
        length = [] if duration_s is None else ["--duration", str(duration_s)]
        assert main(["simulate", "--scenario", scenario, "--vehicle", "sedan", "--tyre", TYRE,
                     "--seed", "1", *length, "--out", str(log), *effects]) == 0
    table = directory / f"x_{speed_signal}.csv"
    spec = _config(directory, "sedan", speed_signal=speed_signal)
    assert main(["replay", str(log), "--config", str(spec), "--out", str(table)]) == 0
    return read_level_table(table)


def _raised(table: LevelTable, bit: Status) -> np.ndarray:
    return (table.status & int(bit)) != 0


@pytest.mark.parametrize(("signal", "speed_signal"), [
    ("ACCEL_Y", False), ("YAW_RATE", False), ("WHEEL_SPEED_FL", False), ("SPEED", True),
])
def test_sign_suspect_holds_every_level_at_the_prior(tmp_path, signal, speed_signal):
    table = _replay(tmp_path, "paper_dry", ("--sensor-effect", f"flip={signal}"),
                    speed_signal)
    suspect = _raised(table, Status.SIGN_SUSPECT)
    assert suspect.sum() > 100
    # every such row the same, its mean the prior's, the first row's (the input window is
    # still filling there)
    assert table.status[0] & Status.WARMING_UP
    for values in (table.mu, table.std):
        np.testing.assert_array_equal(values[suspect], np.broadcast_to(
            values[suspect][0], values[suspect].shape))
    np.testing.assert_array_equal(table.mu[suspect][0], table.mu[0])


def test_a_wheel_radius_mismatch_holds_that_wheel(tmp_path):
    # the whole drive: its free rolling learns the factor before the turns
    table = _replay(tmp_path, "paper_dry", ("--sensor-effect", "wheel_radius=0%/6%/0%/0%"),
                    duration_s=None)
    flagged = _raised(table, Status.WHEEL_RADIUS_MISMATCH)
    held = flagged[1:] & flagged[:-1]
    assert held.sum() > 500
    step = np.diff(table.mu[:, :4], axis=0)[held]
    # the front right, 6 % off, is held; the others learn on (the drive does teach)
    np.testing.assert_array_equal(step[:, 1], 0.0)
    assert (step[:, [0, 2, 3]] != 0.0).mean() > 0.5
    # nor its std below the prior's: the floor's projection (the accelerometers' bound on the
    # four's load-weighted mean) trims it by a thousandth at most, its slip not at all
    assert table.std[1:, 1][held].min() >= table.std[0, 1]


def test_a_speed_signal_mismatch_leaves_the_estimate_as_without_the_signal(tmp_path):
    effects = ("--sensor-effect", "speed_scale=1.08")
    bound = _replay(tmp_path, "paper_dry", effects, speed_signal=True)
    assert _raised(bound, Status.SPEED_SIGNAL_MISMATCH)[100:].all()
    unbound = _replay(tmp_path, "paper_dry", effects, speed_signal=False)
    np.testing.assert_array_equal(bound.mu, unbound.mu)
    np.testing.assert_array_equal(bound.std, unbound.std)


def test_road_slope_moves_no_level(tmp_path):
    # the steepest the bench builds: 30 % grade, 15 % bank
    table = _replay(tmp_path, "cruise", ("--road", "grade=30%,bank=15%"))
    sloped = _raised(table, Status.ROAD_SLOPE)
    held = sloped[1:] & sloped[:-1]
    assert held.sum() > 100
    np.testing.assert_array_equal(np.diff(table.mu, axis=0)[held], 0.0)
    assert (np.diff(table.std, axis=0)[held] >= 0.0).all()
