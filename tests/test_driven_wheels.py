"""Low excitation holds the prior on every bench vehicle, all-wheel drive included: a slip
residue within what the radius calibration and the wheel speeds leave uncertain is no
evidence of friction. Short seeded drives through ``mu-can simulate`` and ``mu-can replay``
with the spec-sheet configuration a user writes (no tyre data, stiffnesses 30 % off)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from mu_can.cli.main import main
from mu_can.config import load_config
from mu_can.estimator.conditioning import W_CALIBRATION
from mu_can.estimator.status import NOT_EXCITED_ANY
from mu_can.estimator.wheel_calibration import K_DEVIATION, K_VARIANCE
from mu_can.evaluation import read_estimate_table, read_truth_table
from mu_can.evaluation.accuracy import TruthSeries, truth_at
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from mu_can.simulation import simulate
from mu_can.simulation.sensor_profile import SensorProfile
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config

LEVELS = ("front", "rear", "road")
# the issue's measured radii (FL FR RL RR) and a speed signal 2.5 % high
HARSH_RADII = "wheel_radius=1.5%/-1%/0.5%/-2%,speed_scale=1.025"


def _config(tmp_path: Path, vehicle: str, speed_signal: bool = False) -> Path:
    path = write_config(BENCH_VEHICLES[vehicle], tmp_path / f"{vehicle}.yaml", None,
                        (0.3, -0.3))
    if speed_signal:
        top = yaml.safe_load(path.read_text(encoding="utf-8"))
        top["signals"]["speed"] = {"message": "VEHICLE_SPEED", "signal": "SPEED",
                                   "unit": "km/h"}
        path.write_text(yaml.safe_dump(top, sort_keys=False), encoding="utf-8")
    return path


def _drive(tmp_path: Path, vehicle: str, scenario: str, duration_s: float,
           effects: str | None = None, speed_signal: bool = False
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``mu, std, status, true mu, levels`` of a production-sensor drive on all_season
    tyres; ``levels`` holds mu_front, mu_rear, mu_road and then their stds."""
    log = tmp_path / f"{vehicle}_{scenario}.log"
    table = tmp_path / f"{vehicle}_{scenario}.csv"
    argv = ["simulate", "--scenario", scenario, "--vehicle", vehicle, "--tyre", "all_season",
            "--sensors", "production", "--duration", str(duration_s), "--out", str(log)]
    if effects is not None:
        argv += ["--sensor-effect", effects]
    assert main(argv) == 0
    config = _config(tmp_path, vehicle, speed_signal)
    assert main(["replay", str(log), "--config", str(config), "--out", str(table)]) == 0
    estimate = read_estimate_table(table)
    truth = read_truth_table(log.with_suffix(".truth.csv"))
    start = truth.t[0]
    aligned = truth_at(TruthSeries(truth.t - start, truth.mu, truth.util, truth.vx),
                       estimate.t - start)
    header = table.read_text(encoding="utf-8").splitlines()[0].split(",")
    data = np.loadtxt(table, delimiter=",", skiprows=1, ndmin=2)
    columns = [header.index(f"mu_{level}") for level in LEVELS]
    columns += [header.index(f"std_{level}") for level in LEVELS]
    return estimate.mu, estimate.std, estimate.status, aligned.mu, data[:, columns]


class _NoTable:
    def write(self, t_ns: int, mu: np.ndarray, std: np.ndarray, status: int,
              levels: np.ndarray) -> None:
        pass


def _confidently_wrong(mu: np.ndarray, std: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return ((std < 0.05) & (np.abs(mu - truth) > 0.1)).any(axis=1)


@pytest.mark.parametrize("vehicle", ["sedan", "suv", "rwd", "awd"])
def test_a_production_cruise_stays_at_its_prior_and_says_not_excited(tmp_path, vehicle):
    # all-wheel drive before the gate: every wheel at the 0.05 bound within 7 s, while
    # every wheel said NOT_EXCITED
    mu, std, status, truth, levels = _drive(tmp_path, vehicle, "cruise", 10.0)
    assert np.all(mu + 2.0 * std >= 0.6)
    assert np.all(levels[:, :3] + 2.0 * levels[:, 3:] >= 0.6)
    assert np.all(status[-100:] & NOT_EXCITED_ANY == NOT_EXCITED_ANY)
    assert not _confidently_wrong(mu, std, truth).any()
    np.testing.assert_allclose(mu[-1], 0.8, atol=0.02)


@pytest.mark.parametrize(("scenario", "duration_s"), [("cruise", 10.0), ("paper_dry", 30.0)])
def test_all_wheel_drive_on_the_issues_radii_and_speed_signal_is_never_confidently_wrong(
        tmp_path, scenario, duration_s):
    mu, std, status, truth, _ = _drive(tmp_path, "awd", scenario, duration_s, HARSH_RADII,
                                       speed_signal=True)
    assert not _confidently_wrong(mu, std, truth).any()
    if scenario == "cruise":
        assert np.all(mu + 2.0 * std >= 0.6)


def test_the_radii_are_learnt_in_turns_and_converge_to_their_factors(tmp_path):
    # the sine steer of paper_dry runs straight for its first seconds only; learnt there
    # alone, each factor's std stayed at 0.6 % for the rest of the drive
    radii = np.array([0.015, -0.01, 0.005, -0.02])
    config = load_config(_config(tmp_path, "sedan"))
    sim = simulate("paper_dry", 20.0,
                   profile=SensorProfile(wheel_radius_error=tuple(radii)))
    pipeline = Pipeline(config)
    Replayer(pipeline, _NoTable()).feed(sim.frames)  # type: ignore[arg-type]
    k = pipeline.estimator._window[W_CALIBRATION:]
    learnt = 1.0 + k[K_DEVIATION:K_DEVIATION + 4]
    std = np.sqrt(k[K_VARIANCE:K_VARIANCE + 4])
    # a wheel on a radius (1 + e) reads 1 / (1 + e) of its speed; the factors are relative
    # to the wheels' mean, whose own scale is not observable
    truth = 1.0 / (1.0 + radii)
    truth /= truth.mean()
    learnt /= learnt.mean()
    assert np.all(std < 0.005)
    assert np.all(np.abs(learnt - truth) <= 2.0 * std), (learnt - truth, std)
    # each axle's left/right split, the part turns teach, within 0.1 %
    for left, right in ((0, 1), (2, 3)):
        split = learnt[left] / learnt[right] - truth[left] / truth[right]
        assert abs(split) < 1e-3, split


def test_wheels_locking_on_ice_still_teach_the_low_mu(tmp_path):
    # a wheel locked at 0.1 g is saturated whatever its mu: evidence the gate keeps
    mu, std, _, truth, _ = _drive(tmp_path, "sedan", "ice_braking", 8.0)
    fronts_low = np.all(mu[:, :2] + 2.0 * std[:, :2] < 0.6, axis=1)
    assert fronts_low.any()
    assert not _confidently_wrong(mu, std, truth).any()
