"""Grade and bank: a slope must never read as friction, and one beyond the model is flagged.

Seeded bench drives on the held-out car and tyre with a spec-sheet config (stiffnesses
+30 % / -30 % off): the grade and bank are estimated, public roads' slopes raise nothing and
leave a cruise honest, a 15 % grade raises ROAD_SLOPE and nothing is learnt while it lasts,
and the 32-bit status word reaches the estimate table and the output frames alike.
"""

from __future__ import annotations

import math
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from mu_can.cli.main import main
from mu_can.config import load_config
from mu_can.decoding import OUTPUT_DBC
from mu_can.estimator.status import Status
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from mu_can.simulation import simulate
from mu_can.simulation.plant import O_UTIL
from mu_can.simulation.road import RoadProfile
from mu_can.simulation.tyre import TYRE_FAMILY
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config
from mu_can.vehicle.parameters import GRAVITY_MPS2

TYRE = "all_season"  # held out from tuning, as is the vehicle awd


class _Steps:
    """The estimate of every step, and the estimator's slopes after it."""

    def __init__(self, pipeline: Pipeline) -> None:
        self._estimator = pipeline.estimator
        self.t_s: list[float] = []
        self.mu: list[np.ndarray] = []
        self.std: list[np.ndarray] = []
        self.status: list[int] = []
        self.slope: list[tuple[float, float]] = []

    def write(self, t_ns, mu, std, status, levels) -> None:
        self.t_s.append(t_ns * 1e-9)
        self.mu.append(np.array(mu[:4], dtype=float))
        self.std.append(np.array(std[:4], dtype=float))
        self.status.append(int(status))
        self.slope.append(self._estimator.road_slope_mps2)


def _drive(tmp_path: Path, vehicle: str, scenario: str, road: str,
           duration_s: float = 20.0) -> tuple[_Steps, np.ndarray, float]:
    """Replay a seeded ideal-sensor drive; the steps, each step's highest tyre utilisation
    and the road's (uniform) mu."""
    bench = BENCH_VEHICLES[vehicle]
    config = write_config(bench, tmp_path / f"{vehicle}.yaml", None, (0.3, -0.3))
    sim = simulate(scenario, duration_s, seed=0, model=bench.model(TYRE_FAMILY[TYRE]),
                   road=RoadProfile.parse(road))
    pipeline = Pipeline(load_config(config))
    steps = _Steps(pipeline)
    Replayer(pipeline, steps).feed(sim.frames)  # type: ignore[arg-type]
    drive = sim.drive
    assert drive.mu.min() == drive.mu.max()
    t0 = steps.t_s[0]
    rows = np.clip(np.round((np.array(steps.t_s) - t0) / drive.step_s).astype(int), 0,
                   drive.n_steps - 1)
    utilisation = drive.rows[rows, O_UTIL:O_UTIL + 4].max(axis=1)
    return steps, utilisation, float(drive.mu[0, 0])


def _slope_mps2(slope: float) -> float:
    return GRAVITY_MPS2 * math.sin(math.atan(slope))


@pytest.mark.parametrize("road", ["grade=6%", "grade=-6%", "bank=3%", "bank=-3%", "hilly"])
def test_a_cruise_on_public_road_slopes_stays_honest(tmp_path, road) -> None:
    steps, utilisation, true_mu = _drive(tmp_path, "awd", "cruise", road)
    mu, std = np.array(steps.mu), np.array(steps.std)
    assert utilisation.max() < 0.25
    assert not any(s & Status.ROAD_SLOPE for s in steps.status)
    assert not np.any((std < 0.05) & (np.abs(mu - true_mu) > 0.1))  # never confidently wrong
    assert not np.any(mu + 2.0 * std < 0.6)  # below 0.25 g of use, no confident low mu
    coverage = np.mean(np.abs(mu - true_mu) <= 2.0 * std, axis=0)
    assert np.all(coverage >= 0.95), coverage


@pytest.mark.parametrize(("road", "grade", "bank"), [
    ("grade=6%", 0.06, 0.0), ("grade=-6%", -0.06, 0.0), ("bank=3%", 0.0, 0.03),
    ("bank=-3%", 0.0, -0.03),
])
@pytest.mark.parametrize("vehicle", ["sedan", "awd"])
def test_the_grade_and_the_bank_are_estimated(tmp_path, vehicle, road, grade, bank) -> None:
    # the all-wheel-drive car has no free wheel: its grade rests on the four wheels' slope
    steps, _, _ = _drive(tmp_path, vehicle, "cruise", road, duration_s=10.0)
    estimated = np.array(steps.slope[-100:])
    np.testing.assert_allclose(estimated.mean(axis=0),
                               [_slope_mps2(grade), _slope_mps2(bank)], atol=0.1)


@pytest.mark.parametrize("road", ["grade=6%", "grade=-6%", "bank=3%", "bank=-3%"])
def test_a_near_limit_drive_on_public_road_slopes_raises_nothing_and_is_not_confidently_wrong(
        tmp_path, road) -> None:
    # coverage is not asserted: near the limit the tyre model's own error (stiffness, shape)
    # leaves it below 95 % on the flat road as well
    steps, utilisation, true_mu = _drive(tmp_path, "sedan", "paper_dry", road)
    mu, std = np.array(steps.mu), np.array(steps.std)
    assert utilisation.max() > 0.75
    assert not any(s & Status.ROAD_SLOPE for s in steps.status)
    assert not np.any((std < 0.05) & (np.abs(mu - true_mu) > 0.1))
    low_use = utilisation < 0.25
    assert not np.any((mu + 2.0 * std < 0.6)[low_use])


def test_a_15_percent_grade_raises_road_slope_and_nothing_is_learnt_while_it_lasts(
        tmp_path) -> None:
    # flat for 4 s, then up to 15 % by 7 s: on a grade this steep the drive force alone
    # reads, through the configured stiffness, as friction far below the truth
    steps, _, _ = _drive(tmp_path, "sedan", "cruise", "grade=0:0/4:0/7:0.15")
    t = np.array(steps.t_s) - steps.t_s[0]
    flagged = np.array([bool(s & Status.ROAD_SLOPE) for s in steps.status])
    assert not flagged[t < 5.0].any()
    assert flagged[t > 9.0].all()
    mu, std = np.array(steps.mu), np.array(steps.std)
    first = int(np.argmax(flagged))
    assert all(s & Status.NOT_EXCITED_FL for s in np.array(steps.status)[flagged])
    np.testing.assert_array_equal(mu[flagged], np.broadcast_to(mu[first], mu[flagged].shape))
    assert np.all(np.diff(std[flagged], axis=0) >= 0.0)  # nothing informs it: std only grows


def test_the_32_bit_status_reaches_the_table_and_the_output_frames(tmp_path) -> None:
    log, table, frames = tmp_path / "in.log", tmp_path / "t.csv", tmp_path / "out.log"
    assert main(["simulate", "--scenario", "cruise", "--duration", "8", "--road",
                 "grade=15%", "--out", str(log)]) == 0
    assert main(["replay", str(log), "--out", str(table), "--out", str(frames)]) == 0
    lines = table.read_text(encoding="utf-8").splitlines()
    column = lines[0].split(",").index("status")
    status = {row.split(",")[0]: int(row.split(",")[column]) for row in lines[1:]}
    assert any(s & Status.ROAD_SLOPE for s in status.values())
    db = cantools.database.load_file(OUTPUT_DBC)
    seen = 0
    for message in can.LogReader(frames):
        if message.arbitration_id == 0x6A2:
            assert len(message.data) == 6
            value = db.decode_message(0x6A2, message.data)["MU_STATUS"]
            assert value == status[f"{message.timestamp:.6f}"]
            seen |= value
    assert seen & Status.ROAD_SLOPE
