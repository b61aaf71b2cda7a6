"""The honesty benchmark's grid and one cell of it run end to end through the CLI."""

from __future__ import annotations

from dataclasses import replace

import pytest
import yaml

from benchmarks.honesty import QUICK_TYRES, Cell, build_grid, main, parse_args, spec_config
from mu_can.config import load_config
from mu_can.estimator.settings import EstimatorSettings
from mu_can.simulation.tyre import HELD_OUT_TYRES


def test_the_quick_grid_holds_every_vehicle_and_road_and_the_held_out_tyres():
    cells = build_grid(parse_args(["--quick"]))
    assert len(cells) == len(QUICK_TYRES) * 4 * 4 * 2 * 2
    assert HELD_OUT_TYRES <= {c.tyre for c in cells}
    assert {c.vehicle for c in cells} == {"sedan", "suv", "rwd", "awd"}
    assert {c.held_out for c in cells} == {True, False}
    assert all(c.held_out for c in cells if c.vehicle == "awd")


def test_stiffness_errors_are_given_in_percent():
    cells = build_grid(parse_args(["--stiffness-error", "30/-30", "--scenario", "cruise"]))
    assert {c.stiffness_error for c in cells} == {(0.3, -0.3)}
    with pytest.raises(SystemExit):
        parse_args(["--stiffness-error", "30"])


def test_one_cell_is_simulated_replayed_and_summarised(capsys):
    code = main(["--vehicle", "sedan", "--tyre", "summer_touring", "--scenario", "cruise",
                 "--sensors", "ideal", "--road", "flat", "--scaling", "peak",
                 "--stiffness-error", "30/-30", "--cells"])
    out = capsys.readouterr().out
    assert code == 0
    assert "sedan/summer_touring/cruise/ideal/flat/peak/s0/c+30-30  wheel " in out
    assert "tuning: 1 cells" in out and "failed" not in out
    for level in ("wheel", "axle", "road"):
        assert any(line.startswith(f"{level} ") for line in out.splitlines())


def test_the_spec_config_times_each_signal_out_after_three_of_its_frames(tmp_path):
    harsh = Cell("sedan", "winter", "cruise", "harsh", "flat", "peak", 0, (0.3, -0.3))
    signals = yaml.safe_load(spec_config(harsh, tmp_path / "h.yaml").read_text())["signals"]
    assert signals["steering_wheel_angle"]["timeout_s"] == pytest.approx(3.0 / 13.0, abs=1e-6)
    assert signals["yaw_rate"]["timeout_s"] == pytest.approx(3.0 / 83.0, abs=1e-6)
    assert load_config(tmp_path / "h.yaml").vehicle == load_config(
        spec_config(replace(harsh, sensors="ideal"), tmp_path / "i.yaml")).vehicle
    ideal = yaml.safe_load((tmp_path / "i.yaml").read_text())["signals"]
    assert all("timeout_s" not in entry for entry in ideal.values())


def test_help_prints_every_option(capsys):
    with pytest.raises(SystemExit) as stop:
        parse_args(["--help"])
    assert stop.value.code == 0
    assert "grade=6%,bank=-3%" in capsys.readouterr().out


def test_method_names_the_filter_in_every_cells_config_and_none_leaves_the_keys_default(
        tmp_path):
    cells = build_grid(parse_args(["--method", "ekf", "--scenario", "cruise", "--tyre", "winter",
                                   "--vehicle", "sedan"]))
    assert {c.method for c in cells} == {"ekf"}
    assert load_config(spec_config(cells[0], tmp_path / "e.yaml")).estimator.method == "ekf"
    plain = replace(cells[0], method="")
    written = yaml.safe_load(spec_config(plain, tmp_path / "d.yaml").read_text())
    assert "filter" not in written
    assert load_config(tmp_path / "d.yaml").estimator == EstimatorSettings()
    with pytest.raises(SystemExit):
        parse_args(["--method", "kf"])
