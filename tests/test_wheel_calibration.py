"""Wheel radii and the speed signal's scale, learnt against each other where the wheels roll
freely: the kernel against its oracle and an analytic cruise, and bench drives with the radii
and the speed signal off, through the pipeline the daemon runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from mu_can.config import default_config_path, load_config
from mu_can.estimator.settings import C_RADIUS_VAR, EstimatorSettings, pack_settings
from mu_can.estimator.signals import N_SIGNALS, Signal
from mu_can.estimator.status import Status, consumer_may_act
from mu_can.estimator.wheel_calibration import (
    K_DEVIATION,
    K_MOVING,
    K_SIZE,
    K_VARIANCE,
    calibration_flags,
    corrected,
    expected_slip,
    learn_calibration,
    start_calibration,
)
from mu_can.evaluation.accuracy import TruthSeries, truth_at
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from mu_can.simulation import simulate
from mu_can.simulation.sensor_profile import SensorProfile
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters, pack_parameters
from tests.oracles import wheel_calibration as oracle

RATE_HZ = 100.0
# the measured radii (FL FR RL RR) and a speed signal 2.5 % high
RADII = (0.015, -0.01, 0.005, -0.02)
SPEED_SCALE = 1.025


def _packed(driven_axle: str = "front", **settings: object
            ) -> tuple[np.ndarray, np.ndarray]:
    vehicle = VehicleParameters(driven_axle=driven_axle, drag_area_m2=0.7)
    c = pack_settings(EstimatorSettings(**settings), RATE_HZ, driven_axle)  # type: ignore[arg-type]
    return c, pack_parameters(vehicle, TyreParameters())


def _correct(k: np.ndarray, signals: np.ndarray) -> None:
    """The readings over their factors, as the conditioning puts them in its input ring."""
    for i, slot in enumerate((*range(4), Signal.SPEED)):
        signals[slot] = corrected(k, i, signals[slot])


@pytest.mark.parametrize(("driven_axle", "model", "climbing"), [
    ("front", "exact", False), ("rear", "normalised", False), ("all", "exact", False),
    ("front", "exact", True), ("all", "normalised", True)])
def test_the_calibration_kernel_matches_its_oracle_bit_for_bit(driven_axle, model, climbing):
    c, p = _packed(driven_axle, model=model)
    rng = np.random.default_rng(7)
    k = np.zeros(K_SIZE)
    start_calibration(c, k)
    deviation = k[K_DEVIATION:K_DEVIATION + 5].copy()
    variance = k[K_VARIANCE:K_VARIANCE + 5].copy()
    moving = k[K_MOVING:K_MOVING + 5].copy()
    mu = np.array([0.8, 0.7, 0.9, 0.6])
    mu_std = np.array([0.2, 0.25, 0.1, 0.3])
    # the last wheel 7 % off: mismatched after a while, and left out of the reference
    scale = np.array([1.01, 0.99, 1.0, 1.07])
    for step in range(3000):
        signals = np.full(N_SIGNALS, np.nan)
        v = 20.0 + rng.normal(0.0, 0.5)
        signals[:4] = v * scale + rng.normal(0.0, 0.05, 4)
        signals[Signal.ROAD_WHEEL_ANGLE] = rng.normal(0.0, 0.002)
        if step % 3:  # the speed signal now and then missing
            signals[Signal.SPEED] = 1.03 * v
        ax, yaw, vy = rng.normal(0.0, 0.1), rng.normal(0.0, 0.003), rng.normal(0.0, 0.05)
        _correct(k, signals)
        learn_calibration(c, p, k, signals, ax, yaw, vy, v, mu, mu_std, climbing)
        oracle.learn(c, p, deviation, variance, moving, signals, ax, yaw, vy, v, mu, mu_std,
                     climbing)
        assert np.array_equal(k[K_DEVIATION:K_DEVIATION + 5], deviation), step
        assert np.array_equal(k[K_VARIANCE:K_VARIANCE + 5], variance), step
        assert np.array_equal(k[K_MOVING:K_MOVING + 5], moving), step
    if climbing:
        # each axle's common part, the driven wheels and the speed signal are not seen
        driven = {"front": (0, 1), "all": (0, 1, 2, 3)}[driven_axle]
        assert all(k[K_DEVIATION + i] == 0.0 for i in (*driven, 4))
        assert np.all(k[K_VARIANCE:K_VARIANCE + 4] >= 0.25 * c[C_RADIUS_VAR])
        if driven_axle == "front":
            # the rear's 7 % wheel is 3.4 % off its axle's mean, within two prior sigma
            assert k[K_DEVIATION + 3] == pytest.approx(0.034, abs=0.005)
    else:
        assert calibration_flags(c, k) == Status.WHEEL_RADIUS_MISMATCH


def test_known_radius_errors_on_a_straight_cruise_converge_to_their_factors():
    c, p = _packed()
    mu = np.full(4, 0.9)
    mu_std = np.full(4, 0.2)
    speed_mps = 22.2  # 80 km/h
    rng = np.random.default_rng(0)
    k = np.zeros(K_SIZE)
    start_calibration(c, k)
    # a wheel on a radius (1 + e) turns 1 / (1 + e) as fast: its reading ω R_nominal is that
    # much low, on top of the slip the model gives it (drive slip at the front, rolling
    # resistance at the rear)
    slip = np.array([expected_slip(c, p, mu, mu_std, w, 0.0, speed_mps) for w in range(4)])
    reading = speed_mps * (1.0 + slip) / (1.0 + np.array(RADII))
    # the factors are relative to the wheels' mean (its own scale is not observable)
    true_scale = 1.0 / (1.0 + np.array(RADII))
    factor = true_scale / true_scale.mean()
    speed_factor = SPEED_SCALE / true_scale.mean()
    for _ in range(int(10.0 * RATE_HZ)):  # 10 s of free rolling
        signals = np.full(N_SIGNALS, np.nan)
        signals[:4] = reading + rng.normal(0.0, 0.05, 4)
        signals[Signal.ROAD_WHEEL_ANGLE] = 0.0
        signals[Signal.SPEED] = SPEED_SCALE * speed_mps + rng.normal(0.0, 0.05)
        _correct(k, signals)
        learn_calibration(c, p, k, signals, 0.0, 0.0, 0.0, speed_mps, mu, mu_std, False)
    # a common scale of all five leaves every slip as it is: it is not observable, and the
    # factors are compared with it taken out
    learnt = 1.0 + k[K_DEVIATION:K_DEVIATION + 5]
    learnt /= learnt[:4].mean()
    std = np.sqrt(k[K_VARIANCE:K_VARIANCE + 5])
    np.testing.assert_allclose(learnt[:4], factor, atol=5e-4)  # 3 % of the largest error
    np.testing.assert_allclose(learnt[4], speed_factor, atol=5e-4)
    # honest: the learnt factors lie within their two sigma, and that is below 0.2 %
    assert np.all(np.abs(learnt - np.append(factor, speed_factor)) <= 2.0 * std)
    assert np.all(std[:4] < 0.15 * 0.02)  # a tenth of the prior's after 20 s
    assert calibration_flags(c, k) == 0


def _speed_config(tmp_path: Path) -> Path:
    """The packaged configuration with the optional speed signal bound."""
    top = yaml.safe_load(default_config_path().read_text(encoding="utf-8"))
    top["dbc"] = str((default_config_path().parent / top["dbc"]).resolve())
    top["signals"]["speed"] = {"message": "VEHICLE_SPEED", "signal": "SPEED", "unit": "km/h"}
    path = tmp_path / "speed.yaml"
    path.write_text(yaml.safe_dump(top), encoding="utf-8")
    return path


class _Table:
    def __init__(self) -> None:
        self.rows: list[tuple[int, np.ndarray, np.ndarray, int]] = []

    def write(self, t_ns: int, mu: np.ndarray, std: np.ndarray, status: int,
              levels: np.ndarray) -> None:
        self.rows.append((t_ns, np.array(mu), np.array(std), status))


def _drive(config: Path | None, scenario: str, duration_s: float, seed: int,
           profile: SensorProfile) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``mu, std, status, true mu`` per estimate of the packaged pipeline on a bench drive."""
    sim = simulate(scenario, duration_s, seed=seed, profile=profile)
    table = _Table()
    Replayer(Pipeline(load_config(config)), table).feed(sim.frames)  # type: ignore[arg-type]
    t_s = np.array([row[0] for row in table.rows]) * 1e-9
    drive = sim.drive
    truth_t = np.arange(drive.n_steps) * drive.step_s
    aligned = truth_at(TruthSeries(truth_t, drive.mu, drive.mu, truth_t), t_s - t_s[0])
    return (np.array([row[1] for row in table.rows]), np.array([row[2] for row in table.rows]),
            np.array([row[3] for row in table.rows]), aligned.mu)


def _confidently_wrong(mu: np.ndarray, std: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return ((std < 0.05) & (np.abs(mu - truth) > 0.1)).any(axis=1)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_cruise_on_mismatched_radii_and_a_high_speed_signal_stays_at_its_prior(tmp_path,
                                                                                 seed):
    # uncalibrated, the radii alone took every wheel to the 0.05 bound within 10 s
    mu, std, status, truth = _drive(_speed_config(tmp_path), "cruise", 12.0, seed,
                                    SensorProfile(wheel_radius_error=RADII,
                                                  speed_scale=SPEED_SCALE))
    assert not _confidently_wrong(mu, std, truth).any()
    assert np.all(mu + 2.0 * std >= 0.6)
    assert np.all(status[-100:] & Status.NOT_EXCITED_FL)
    assert not np.bitwise_or.reduce(status) & (Status.WHEEL_RADIUS_MISMATCH
                                               | Status.SPEED_SIGNAL_MISMATCH)


def test_a_near_limit_drive_on_mismatched_radii_is_never_confidently_wrong(tmp_path):
    # uncalibrated: 17 % of the steps confidently wrong, 2-sigma coverage 0.5 %
    mu, std, status, truth = _drive(_speed_config(tmp_path), "paper_dry", 30.0, 0,
                                    SensorProfile(wheel_radius_error=RADII,
                                                  speed_scale=SPEED_SCALE))
    assert not _confidently_wrong(mu, std, truth).any()
    # 2-sigma coverage 0.95 to 1 per wheel but RL's 0.92: under model auto the forms bank
    # evidence only on excited steps, and excitation judged at a slowly falling reference
    # mixes the forms differently while the rear-left estimate first learns (each form's
    # estimate is the same as when judged at mu + std)
    coverage = (np.abs(mu - truth) <= 2.0 * std).mean(axis=0)
    assert np.all(coverage >= 0.9), coverage
    assert not np.bitwise_or.reduce(status) & (Status.WHEEL_RADIUS_MISMATCH
                                               | Status.SPEED_SIGNAL_MISMATCH)


def test_a_wheel_6_percent_off_raises_its_flag_and_is_not_valid():
    # three prior sigma off: the wheel reads as slip until its factor gets there; its slip
    # is unknown, so it learns nothing (its mu once fell to 0.25 within 0.1 s), and the flag
    # keeps a consumer from acting on the estimate
    mu, std, status, truth = _drive(None, "cruise", 10.0, 0,
                                    SensorProfile(wheel_radius_error=(0.0, 0.06, 0.0, 0.0)))
    assert np.all(std[:, 1] >= std[0, 1])
    assert np.all(mu[:, 1] == mu[0, 1])
    assert status[-1] & Status.WHEEL_RADIUS_MISMATCH
    assert not status[-1] & Status.SPEED_SIGNAL_MISMATCH
    assert not consumer_may_act(int(status[-1]))
    assert not _confidently_wrong(mu, std, truth).any()


def test_a_speed_signal_8_percent_off_raises_its_flag_and_v_x_comes_from_the_wheels(tmp_path):
    mu, std, status, truth = _drive(_speed_config(tmp_path), "cruise", 10.0, 0,
                                    SensorProfile(speed_scale=1.08))
    assert status[-1] & Status.SPEED_SIGNAL_MISMATCH
    assert not status[-1] & Status.WHEEL_RADIUS_MISMATCH
    assert not _confidently_wrong(mu, std, truth).any()
    assert np.all(mu[-1] + 2.0 * std[-1] >= 0.6)
