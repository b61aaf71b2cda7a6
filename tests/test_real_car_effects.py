"""Each real-car effect of the hard bench, one at a time, on short seeded drives.

A user's spec-sheet configuration (no tyre data, the generic slip stiffnesses) replays what
``mu-can simulate`` makes of the reference sedan on a summer tyre with one effect switched on.
Every drive must be honest at every level (each wheel, each axle, the road): no step with
std < 0.05 and |error| > 0.1, and no "slippery road" (mu + 2 std < 0.6) claimed while every tyre
uses under 0.25 g on a road that is not slippery. Where the issue names a status bit for an
effect, the drive must raise it. Each effect is tried on a straight cruise, where nothing can be
learnt, and on a near-limit drive, where a wrong model shows.

Where today's estimator fails, the test is marked ``xfail(strict=True)`` with what was
measured, so that it fails the moment the estimator is fixed and the mark is left stale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

from mu_can.cli.main import main
from mu_can.estimator.status import Status
from mu_can.evaluation.honesty import (
    COLUMN_NAMES,
    LEVEL_COLUMNS,
    ColumnHonesty,
    read_level_table,
    read_level_truth,
    score_honesty,
)
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config

TYRE = "summer_touring"
"""A tuning tyre of the family: the effects' tests are not about the held-out tyres."""
CRUISE_S = 12.0
NEAR_LIMIT = "paper_dry"


@dataclass(frozen=True)
class Run:
    """One replayed drive: its honesty scores by level and the status of every step."""

    scores: dict[str, tuple[ColumnHonesty, ...]]
    status: np.ndarray
    t: np.ndarray

    def failures(self) -> list[str]:
        """What is dishonest in the run, one line per level and column (empty: honest)."""
        out = []
        for level, columns in self.scores.items():
            for i, c in zip(LEVEL_COLUMNS[level], columns, strict=True):
                if c.confidently_wrong > 0.0:
                    out.append(f"{COLUMN_NAMES[i]} confidently wrong {c.confidently_wrong:.1%}")
                if not math.isnan(c.low_use_low) and c.low_use_low > 0.0:
                    out.append(f"{COLUMN_NAMES[i]} mu+2std<0.6 at low use {c.low_use_low:.1%}")
        return out

    def raised(self, bit: int) -> np.ndarray:
        return (self.status & int(bit)) != 0


def _config(tmp_path: Path, vehicle: str = "sedan", stiffness_error: tuple[float, float] =
            (0.0, 0.0), speed_signal: bool = False, timeout_s: float | None = None) -> Path:
    """The spec-sheet config of ``vehicle``; with the speed signal bound if asked, and every
    signal's timeout set where the car's frames come slower than the DBC's cycle times."""
    path = write_config(BENCH_VEHICLES[vehicle], tmp_path / "spec.yaml", None, stiffness_error)
    top = yaml.safe_load(path.read_text(encoding="utf-8"))
    if speed_signal:
        top["signals"]["speed"] = {"message": "VEHICLE_SPEED", "signal": "SPEED",
                                   "unit": "km/h"}
    if timeout_s is not None:
        for entry in top["signals"].values():
            entry["timeout_s"] = timeout_s
    path.write_text(yaml.safe_dump(top, sort_keys=False), encoding="utf-8")
    return path


def _drive(directory: Path, scenario: str, options: tuple[str, ...], vehicle: str = "sedan",
           tyre: str = TYRE, seed: int = 1, **config: object) -> Run:
    """``mu-can simulate`` one drive and ``mu-can replay`` it with the spec-sheet config
    (``config``: :func:`_config`'s options)."""
    log = directory / "x.log"
    argv = ["simulate", "--scenario", scenario, "--vehicle", vehicle, "--tyre", tyre,
            "--seed", str(seed), "--out", str(log), *options]
    if scenario == "cruise":
        argv += ["--duration", str(CRUISE_S)]
    assert main(argv) == 0
    table = directory / "x.csv"
    spec = _config(directory, vehicle, **config)  # type: ignore[arg-type]
    assert main(["replay", str(log), "--config", str(spec), "--out", str(table)]) == 0
    est = read_level_table(table)
    truth = read_level_truth(directory / "x.truth.csv", est.t)
    return Run(score_honesty(est, truth), est.status, est.t - est.t[0])


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """``drive(effect, scenario)``: the run of :data:`EFFECTS`' ``effect``, each simulated and
    replayed once for the module (the flags' tests read the honesty tests' drives)."""
    runs: dict[tuple[str, str], Run] = {}

    def get(effect: str, scenario: str) -> Run:
        if (effect, scenario) not in runs:
            options, kwargs = EFFECTS[effect]
            runs[effect, scenario] = _drive(tmp_path_factory.mktemp("drive"), scenario,
                                            options, **kwargs)
        return runs[effect, scenario]

    return get


EFFECTS: dict[str, tuple[tuple[str, ...], dict[str, object]]] = {
    "none": ((), {}),
    "grade_6%": (("--road", "grade=6%"), {}),
    "bank_3%": (("--road", "bank=3%"), {}),
    # a production car's radii on a climb from the start, where |a_x| is beyond free rolling's
    "grade_6%_radii_1%": (("--road", "grade=6%", "--sensor-effect",
                           "wheel_radius=0.8%/-0.5%/0.3%/-1%"), {}),
    "speed_signal_2.5%_high": (("--sensor-effect", "speed_scale=1.025"),
                               {"speed_signal": True}),
    "speed_signal_8%_high": (("--sensor-effect", "speed_scale=1.08"), {"speed_signal": True}),
    "radii_2%": (("--sensor-effect", "wheel_radius=2%/-2%/1.5%/-1%"), {}),
    "radius_6%": (("--sensor-effect", "wheel_radius=0%/6%/0%/0%"), {}),
    "steer_steps_1.5deg": (("--sensor-effect", "steer_step=1.5"), {}),
    "steer_steps_0.1deg": (("--sensor-effect", "steer_step=0.1"), {}),
    "variable_ratio_6%": (("--sensor-effect", "steer_ratio_variation=6%"), {}),
    "steer_compliance": (("--sensor-effect", "steer_compliance=0.1"), {}),
    "imu_offsets": (("--sensor-effect", "accel_offset=0.15/-0.15,yaw_rate_offset=0.3"), {}),
    "imu_misalignment_1deg": (("--sensor-effect", "imu_misalignment=1/-1/1"), {}),
    # a car whose frames come at 10-100 Hz has a DBC saying so: its timeouts fit the rates
    "frames_10-100Hz_loss_blackout": (
        ("--sensor-effect", "rate=WHEEL_SPEEDS:100/STEERING:10/IMU:20/VEHICLE_SPEED:10,"
                            "frame_loss=15%,blackout=6:6.5"), {"timeout_s": 0.3}),
    **{f"flipped_{signal}": (("--sensor-effect", f"flip={signal}"), {})
       for signal in ("ACCEL_X", "ACCEL_Y", "YAW_RATE", "STEER_ANGLE", "WHEEL_SPEED_FL")},
    "flipped_SPEED": (("--sensor-effect", "flip=SPEED"), {"speed_signal": True}),
    "stiffness_+30%/-30%": ((), {"stiffness_error": (0.3, -0.3)}),
    "stiffness_-30%/+30%": ((), {"stiffness_error": (-0.3, 0.3)}),
    "held_out_vehicle_awd": ((), {"vehicle": "awd"}),
    **{f"held_out_tyre_{tyre}": ((), {"tyre": tyre})
       for tyre in ("all_season", "run_flat", "light_truck")},
}
"""Each effect of the hard bench, one at a time: the ``simulate`` options and the
config's (or the plant's vehicle and tyre)."""

XFAIL: dict[tuple[str, str], str] = {
}
"""What today's estimator fails, as measured (seed 1): (effect, scenario) -> the share of the
steps each level is dishonest in. ``none`` shows what the spec-sheet config does on the
near-limit drive without any effect."""


def _cases() -> list[object]:
    return [pytest.param(effect, scenario, id=f"{effect}-{scenario}",
                         marks=[pytest.mark.xfail(strict=True, reason=XFAIL[effect, scenario])]
                         if (effect, scenario) in XFAIL else [])
            for effect in EFFECTS for scenario in ("cruise", NEAR_LIMIT)]


@pytest.mark.parametrize(("effect", "scenario"), _cases())
def test_no_confident_false_mu(drive, effect, scenario):
    failures = drive(effect, scenario).failures()
    assert not failures, "; ".join(failures)


@pytest.mark.parametrize("scenario", ["cruise", NEAR_LIMIT])
def test_a_clean_drive_raises_no_fault_flag(drive, scenario):
    run = drive("none", scenario)
    faults = run.raised(Status.SIGN_SUSPECT | Status.WHEEL_RADIUS_MISMATCH
                        | Status.SPEED_SIGNAL_MISMATCH | Status.INPUTS_IMPLAUSIBLE
                        | Status.INPUTS_STALE)
    # the first frames of each message arrive apart: a step of stale inputs at the start
    assert not faults[run.t > 1.0].any()


@pytest.mark.parametrize("scenario", ["cruise", NEAR_LIMIT])
def test_a_speed_signal_2_5_percent_high_is_calibrated_without_a_flag(drive, scenario):
    assert not drive("speed_signal_2.5%_high", scenario).raised(
        Status.SPEED_SIGNAL_MISMATCH).any()


def test_a_speed_signal_disagreeing_with_the_wheels_raises_speed_signal_mismatch(drive):
    assert drive("speed_signal_8%_high", "cruise").raised(Status.SPEED_SIGNAL_MISMATCH)[
        -100:].all()


@pytest.mark.parametrize("scenario", ["cruise", NEAR_LIMIT])
def test_rolling_radii_2_percent_apart_are_calibrated_without_a_flag(drive, scenario):
    assert not drive("radii_2%", scenario).raised(Status.WHEEL_RADIUS_MISMATCH).any()


def test_a_radius_beyond_calibration_raises_wheel_radius_mismatch(drive):
    assert drive("radius_6%", "cruise").raised(Status.WHEEL_RADIUS_MISMATCH)[-100:].all()


@pytest.mark.parametrize("scenario", ["cruise", NEAR_LIMIT])
def test_a_blackout_raises_inputs_stale_and_slow_frames_do_not(drive, scenario):
    run = drive("frames_10-100Hz_loss_blackout", scenario)
    stale = run.raised(Status.INPUTS_STALE)
    assert stale[(run.t > 6.35) & (run.t < 6.5)].all()
    assert stale[run.t > 8.0].mean() < 0.05


@pytest.mark.parametrize("signal", [
    "ACCEL_X", "ACCEL_Y", "YAW_RATE",
    "STEER_ANGLE", "WHEEL_SPEED_FL", "SPEED",
])
def test_a_flipped_sign_raises_sign_suspect(drive, signal):
    assert drive(f"flipped_{signal}", NEAR_LIMIT).raised(Status.SIGN_SUSPECT).any()


@pytest.mark.parametrize(("signal", "bit"), [
    ("WHEEL_SPEED_FL", Status.WHEEL_RADIUS_MISMATCH),
    ("SPEED", Status.SPEED_SIGNAL_MISMATCH),
])
def test_a_flipped_wheel_or_speed_signal_raises_at_least_its_mismatch_flag(drive, signal, bit):
    assert drive(f"flipped_{signal}", NEAR_LIMIT).raised(bit)[-100:].all()


@pytest.mark.skipif(not hasattr(Status, "ROAD_SLOPE"),
                    reason="status bit ROAD_SLOPE (grade or bank beyond the model) not built yet")
def test_a_grade_and_bank_beyond_the_model_raise_road_slope(tmp_path):
    # the steepest the bench builds: 30 % grade, 15 % bank
    run = _drive(tmp_path, "cruise", ("--road", "grade=30%,bank=15%"))
    assert run.raised(Status.ROAD_SLOPE).any()  # type: ignore[attr-defined]
    failures = run.failures()
    assert not failures, "; ".join(failures)
