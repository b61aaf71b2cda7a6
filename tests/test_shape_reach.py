"""The shape's reach: an estimate that Dugoff's shape read low below the limit reports a std
whose two sigma reach the highest truth the measured use leaves open."""

from __future__ import annotations

import contextlib
import io
import math

import numpy as np
import pytest

from mu_can.cli.main import main
from mu_can.estimator.excitation import REFERENCE_DECAY_PER_S
from mu_can.estimator.settings import (
    C_MU_MAX,
    C_SHAPE_ERROR_SHARE,
    EstimatorSettings,
    pack_settings,
)
from mu_can.estimator.shape_reach import (
    REACH_UTILISATION,
    S_REACH,
    hold_shape_reach,
    initial_shape_reach,
    report_shape_reach,
)
from mu_can.estimator.signals import N_SIGNALS, Signal
from mu_can.evaluation.honesty import read_level_table, read_level_truth, score_honesty
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config
from mu_can.vehicle.parameters import DUGOFF_SHAPE_ERROR_SHARE, GRAVITY_MPS2

RATE_HZ = 100.0


def _settings(share: float = DUGOFF_SHAPE_ERROR_SHARE) -> np.ndarray:
    c = pack_settings(EstimatorSettings(), RATE_HZ, "front")
    c[C_SHAPE_ERROR_SHARE] = share
    return c


def _signals(ax_mps2: float, ay_mps2: float) -> np.ndarray:
    signals = np.full(N_SIGNALS, math.nan)
    signals[Signal.ACCEL_X] = ax_mps2
    signals[Signal.ACCEL_Y] = ay_mps2
    return signals


def _drive(c: np.ndarray, state: np.ndarray, ax_mps2: float, ay_mps2: float, seconds: float,
           trusted: bool = True) -> None:
    signals = _signals(ax_mps2, ay_mps2)
    for _ in range(round(seconds * RATE_HZ)):
        hold_shape_reach(c, signals, trusted, state)


def test_a_held_use_opens_the_truth_up_to_the_use_over_the_reach_utilisation():
    c, state = _settings(), initial_shape_reach()
    # 0.2 g braking with 0.2 g of cornering: 0.28 g in use
    use = math.hypot(0.2, 0.2)
    _drive(c, state, -0.2 * GRAVITY_MPS2, 0.2 * GRAVITY_MPS2, 1.0)
    reach = state[S_REACH]
    assert reach == pytest.approx(use / REACH_UTILISATION, rel=1e-3)
    # two wheels read low, one of them with a std that reaches already; two above the reach
    x = np.array([0.4, 0.5, reach, reach + 0.1, 0.0])
    std = np.array([0.1, 0.3, 0.1, 0.1])
    report_shape_reach(x, state, std)
    assert std[0] == pytest.approx((reach - 0.4) / 2)
    assert std[1] == 0.3
    np.testing.assert_array_equal(std[2:], [0.1, 0.1])


def test_the_reach_falls_as_the_excitation_reference_does_once_the_use_ends():
    c, state = _settings(), initial_shape_reach()
    _drive(c, state, 0.4 * GRAVITY_MPS2, 0.0, 1.0)
    held = state[S_REACH]
    _drive(c, state, 0.0, 0.0, 3.0)
    assert state[S_REACH] == pytest.approx(held - 3.0 * REFERENCE_DECAY_PER_S, abs=1e-9)
    _drive(c, state, 0.0, 0.0, 30.0)
    assert state[S_REACH] < 1e-12


def test_inputs_not_trusted_or_missing_teach_the_reach_nothing():
    c, state = _settings(), initial_shape_reach()
    _drive(c, state, 0.5 * GRAVITY_MPS2, 0.0, 1.0, trusted=False)
    assert state[S_REACH] == 0.0
    _drive(c, state, math.nan, 0.5 * GRAVITY_MPS2, 1.0)
    assert state[S_REACH] == 0.0


def test_a_wild_sample_moves_the_reach_by_a_tenth_of_the_friction_bound():
    c, state = _settings(), initial_shape_reach()
    _drive(c, state, 0.0, 0.0, 1.0)
    hold_shape_reach(c, _signals(1e3, 0.0), True, state)
    # clipped at mu_max g, then a tenth of it through the low-pass at 100 Hz
    assert 0.0 < state[S_REACH] <= 0.1 * c[C_MU_MAX] / REACH_UTILISATION


def test_without_a_shape_error_the_reach_adds_nothing():
    c, state = _settings(0.0), initial_shape_reach()
    _drive(c, state, 0.5 * GRAVITY_MPS2, 0.0, 1.0)
    std = np.full(4, 0.05)
    report_shape_reach(np.full(5, 0.2), state, std)
    np.testing.assert_array_equal(std, 0.05)


def _quiet(argv: list[str]) -> int:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(argv)


def test_a_drive_whose_mid_range_use_reads_low_keeps_the_truth_within_two_sigma(tmp_path):
    # the all-wheel-drive car accelerating through a sine steer on a road of 0.9, from a spec
    # sheet with the stiffnesses 30 % off: at 0.35-0.45 g every wheel read 0.4-0.5, and its
    # std, a share of that fallen estimate, left the truth 2.4-3.5 sigma away
    config = write_config(BENCH_VEHICLES["awd"], tmp_path / "c.yaml", None, (0.3, -0.3))
    log = tmp_path / "x.log"
    assert _quiet(["simulate", "--scenario", "paper_dry", "--duration", "14", "--vehicle",
                   "awd", "--tyre", "winter", "--sensors", "production",
                   "--out", str(log)]) == 0
    assert _quiet(["replay", str(log), "--config", str(config),
                   "--out", str(tmp_path / "x.csv")]) == 0
    table = read_level_table(tmp_path / "x.csv")
    truth = read_level_truth(tmp_path / "x.truth.csv", table.t)
    # the drive does read low: some wheel below 60 % of its truth
    assert np.any(table.mu[:, :4] < 0.6 * truth.mu[:, :4])
    for level, columns in score_honesty(table, truth).items():
        for column in columns:
            assert column.coverage >= 0.95, (level, column)
            assert column.confidently_wrong == 0.0, (level, column)
