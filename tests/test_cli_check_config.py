"""``mu-can check-config``: exit 2 and one line per problem naming file, key and problem."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from mu_can.cli.main import main
from mu_can.errors import ConfigError
from tests.test_config import OTHER_STYLE_CONFIG, write_config

Edit = Callable[[dict[str, Any]], object]


def vehicle(**values: object) -> Edit:
    return lambda d: d["vehicle"].update(values)


def signal(key: str, **values: object) -> Edit:
    return lambda d: d["signals"][key].update(values)


def unitless(key: str, signal_name: str) -> Edit:
    def edit(d: dict[str, Any]) -> None:
        d["signals"][key]["signal"] = signal_name
        del d["signals"][key]["unit"]

    return edit


def drop(section: str, key: str) -> Edit:
    return lambda d: d[section].pop(key)


def add(section: str, **values: object) -> Edit:
    return lambda d: d.setdefault(section, {}).update(values)


# (edit of the default config, key path reported, words of the message)
ERROR_CASES: dict[str, tuple[Edit, str, str]] = {
    "mass out of range": (
        vehicle(mass_kg=16500),
        "vehicle.mass_kg",
        "must be 300 to 4500 [kg], not 16500",
    ),
    "mass as text": (vehicle(mass_kg="1650 kg"), "vehicle.mass_kg", "must be a number"),
    "yaw inertia unit": (
        vehicle(yaw_inertia_kgm2=900),
        "vehicle.yaw_inertia_kgm2",
        "implausible for this mass",
    ),
    "wheel radius in mm": (
        vehicle(wheel_radius_m=353),
        "vehicle.wheel_radius_m",
        "must be 0.15 to 0.6 [m], not 353",
    ),
    "steering ratio": (vehicle(steering_ratio=1), "vehicle.steering_ratio", "must be 5 to 30"),
    "cg height": (vehicle(cg_height_m=2.5), "vehicle.cg_height_m", "must be 0.2 to 1.5 [m]"),
    "track": (vehicle(track_rear_m=0.2), "vehicle.track_rear_m", "must be 0.8 to 2.2 [m]"),
    "wheelbase": (
        vehicle(cg_to_front_axle_m=3.2, cg_to_rear_axle_m=3.4),
        "vehicle.cg_to_rear_axle_m",
        "the wheelbase",
    ),
    "driven axle": (
        vehicle(driven_axle="middle"),
        "vehicle.driven_axle",
        "must be one of front | rear | all, not 'middle'",
    ),
    "vehicle key missing": (drop("vehicle", "cg_height_m"), "vehicle.cg_height_m", "is required"),
    "tyre stiffness": (
        add("tyre", cornering_stiffness_per_load=0.18),
        "tyre.cornering_stiffness_per_load",
        "must be 2 to 60 [1/rad]",
    ),
    "roll stiffness share": (
        vehicle(roll_stiffness_share_front=60),
        "vehicle.roll_stiffness_share_front",
        "must be 0.2 to 0.8",
    ),
    "drag area": (vehicle(drag_area_m2=-0.6), "vehicle.drag_area_m2", "must be 0 to 3"),
    "load sensitivity": (
        add("tyre", cornering_load_sensitivity=2),
        "tyre.cornering_load_sensitivity",
        "must be 0 to 0.9",
    ),
    "rolling resistance in per cent": (
        add("tyre", rolling_resistance_coefficient=1.2),
        "tyre.rolling_resistance_coefficient",
        "must be 0 to 0.05",
    ),
    "one force curve without the other": (
        drop("tyre", "longitudinal_curve"),
        "tyre.longitudinal_curve",
        "required with tyre.lateral_curve: give both or neither",
    ),
    "force curve not pairs": (
        add("tyre", lateral_curve=[0.5, 1.0]),
        "tyre.lateral_curve",
        "must be a list of [demand, force_ratio] number pairs",
    ),
    "force curve without its peak": (
        add("tyre", lateral_curve=[[0.5, 0.45], [2.0, 0.9]]),
        "tyre.lateral_curve",
        "the largest force ratio must be 1",
    ),
    "rate": (lambda d: d.update(rate_hz=5000), "rate_hz", "must be 10 to 2000 [Hz], not 5000"),
    "unknown top key": (
        lambda d: d.update(filtre={}),
        "filtre",
        "unknown key (did you mean 'filter'?)",
    ),
    "unknown vehicle key": (
        vehicle(mass=1650),
        "vehicle.mass",
        "unknown key (did you mean 'mass_kg'?)",
    ),
    "section missing": (lambda d: d.pop("vehicle"), "vehicle", "is required"),
    "bus not a mapping": (lambda d: d.update(bus="can0"), "bus", "must be a mapping"),
    "dbc missing": (lambda d: d.update(dbc="nowhere.dbc"), "dbc", "nowhere.dbc: no such file"),
    "no such signal": (
        signal("yaw_rate", signal="YAW_RAT"),
        "signals.yaw_rate.signal",
        "no signal YAW_RAT in message IMU (it has: IMU_CRC, IMU_COUNTER, YAW_RATE",
    ),
    "no such message": (
        signal("accel_x", message="IMU2"),
        "signals.accel_x.message",
        "no message IMU2 in the database (similar: IMU",
    ),
    "wrong unit kind": (
        signal("yaw_rate", unit="km/h"),
        "signals.yaw_rate.unit",
        "'km/h' is not an angular rate unit (accepted: deg/s, rad/s)",
    ),
    "unknown unit": (
        signal("wheel_speed_fl", unit="furlong/fortnight"),
        "signals.wheel_speed_fl.unit",
        "unknown unit 'furlong/fortnight'",
    ),
    "no unit, none in the DBC": (
        unitless("yaw_rate", "IMU_COUNTER"),
        "signals.yaw_rate.unit",
        "is required: the DBC's unit '' of IMU.IMU_COUNTER is not one mu_can knows",
    ),
    "zero factor": (signal("yaw_rate", factor=0), "signals.yaw_rate.factor", "magnitude"),
    "negative timeout": (
        signal("accel_y", timeout_s=-1),
        "signals.accel_y.timeout_s",
        "must be 0.001 to 10 [s], not -1",
    ),
    "unknown entry key": (
        signal("accel_y", timeout=1),
        "signals.accel_y.timeout",
        "did you mean 'timeout_s'?",
    ),
    "unknown signal key": (
        lambda d: d["signals"].update(yaw=d["signals"].pop("yaw_rate")),
        "signals.yaw",
        "unknown signal key (did you mean 'yaw_rate'?)",
    ),
    "required signal missing": (
        drop("signals", "wheel_speed_rr"),
        "signals.wheel_speed_rr",
        "is required",
    ),
    "both steering angles": (
        lambda d: d["signals"].update(road_wheel_angle=d["signals"]["steering_wheel_angle"]),
        "signals.road_wheel_angle",
        "give exactly one of steering_wheel_angle or road_wheel_angle, not both",
    ),
    "lateral velocity needed": (
        add("filter", estimate_lateral_velocity=False),
        "signals.lateral_velocity",
        "is required with filter.",
    ),
    "filter method": (
        add("filter", method="kf"),
        "filter.method",
        "must be one of ckf | ukf | ekf, not 'kf'",
    ),
    "filter unknown key": (add("filter", mu_start=0.5), "filter.mu_start", "unknown key"),
    "filter bounds": (
        add("filter", mu_initial=2.0),
        "filter.mu_initial",
        "must lie within [mu_min, mu_max]",
    ),
    "e2e delta": (
        add("e2e", max_delta_counter=0),
        "e2e.max_delta_counter",
        "must be 1 to 14 [frames], not 0",
    ),
    "e2e override of no message": (
        add("e2e", overrides={"IMUX": {"profile": "NONE"}}),
        "e2e.overrides.IMUX",
        "no message IMUX in the database",
    ),
    "e2e override without header": (
        add("e2e", overrides={"VEHICLE_SPEED": {"profile": "P01", "data_id": 1}}),
        "e2e.overrides.VEHICLE_SPEED",
        "lacks a CRC signal in byte 0",
    ),
    "e2e data id list": (
        add("e2e", overrides={"WHEEL_SPEEDS": {"profile": "P02", "data_id_list": "3A1F"}}),
        "e2e.overrides.WHEEL_SPEEDS.data_id_list",
        "32 hex digits",
    ),
    "e2e data id for P02": (
        add("e2e", overrides={"WHEEL_SPEEDS": {"profile": "P02", "data_id": 1}}),
        "e2e.overrides.WHEEL_SPEEDS.data_id",
        "does not apply to profile P02",
    ),
    "output message": (
        add("output", messages=["MU_ESTIMATE", "MU_FOO"]),
        "output.messages[1]",
        "must be one of MU_ESTIMATE | MU_UNCERTAINTY | MU_STATUS | MU_LEVELS | "
        "MU_LEVELS_UNCERTAINTY, not 'MU_FOO'",
    ),
    "output enabled": (add("output", enabled="yes"), "output.enabled", "must be true or false"),
}


def check_config(path: Path | str, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(["check-config", "--config", str(path)])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("case", ERROR_CASES)
def test_each_error_exits_2_naming_file_key_and_problem(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    edit, key, words = ERROR_CASES[case]
    path = write_config(tmp_path, edit)
    code, out, err = check_config(path, capsys)
    assert code == 2
    assert out == ""
    assert f"error: {path}: at '{key}': " in err
    line = next(line for line in err.splitlines() if f"at '{key}'" in line)
    assert words in line
    assert "Traceback" not in err


def test_several_errors_are_reported_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cases = (
        "mass out of range",
        "no such signal",
        "unknown unit",
        "filter method",
        "unknown top key",
        "output message",
        "e2e delta",
        "required signal missing",
    )

    def edit_all(d: dict[str, Any]) -> None:
        for case in cases:
            ERROR_CASES[case][0](d)

    code, _, err = check_config(write_config(tmp_path, edit_all), capsys)
    assert code == 2
    lines = err.splitlines()
    assert all(line.startswith("error: ") for line in lines)
    assert sorted(line.split("'")[1] for line in lines) == sorted(
        ERROR_CASES[case][1] for case in cases
    )


def test_broken_dbc_is_a_problem_at_dbc(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "broken.dbc").write_text("BO_ this is not a DBC\n", encoding="utf-8")
    path = write_config(tmp_path, lambda d: d.update(dbc=["broken.dbc"]))
    code, _, err = check_config(path, capsys)
    assert code == 2
    assert f"error: {path}: at 'dbc': broken.dbc: cannot parse" in err


@pytest.mark.parametrize(
    ("text", "words"),
    [
        # libyaml says "did not find expected ',' or ']'", PyYAML "expected ',' or ']'"
        ("vehicle: [1, 2\n", "not valid YAML: line 2, column 1: "),
        ("- a list\n", "must be a mapping, not a list"),
        ("", "is empty"),
    ],
)
def test_unreadable_files_exit_2(
    text: str, words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    code, _, err = check_config(path, capsys)
    assert code == 2
    assert err.startswith(f"error: {path}: {words}") and err.count("\n") == 1


def test_missing_config_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "nowhere.yaml"
    assert check_config(path, capsys) == (2, "", f"error: {path}: no such file\n")


def test_debug_shows_the_exception(tmp_path: Path) -> None:
    path = write_config(tmp_path, vehicle(mass_kg=16500))
    with pytest.raises(ConfigError):
        main(["--debug", "check-config", "--config", str(path)])


def test_default_config_prints_what_is_decoded_and_sent(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["check-config"]) == 0
    out = capsys.readouterr().out
    assert "ekf filter, exact and normalised tyre models weighed by the data (auto), 100 Hz" in out
    assert ("tyre: tabulated force curves, load sensitivity 0.05 / 0.2, rolling resistance "
            "0.012; stiffness prior 20 / 18 per load as configured; roll share front 0.60, "
            "drag area 0.65 m^2") in out
    decoded, sent = out.split("decoded:")[1].split("sent:")
    for row in (
        (
            "wheel_speed_fl",
            "WHEEL_SPEEDS",
            "0x1A0 std",
            "WHEEL_SPEED_FL",
            "km/h -> m/s",
            "0.277778",
            "30 ms",
            "P02",
        ),
        ("steering_wheel_angle", "STEERING", "0x0C4 std", "deg -> rad / 16", "0.00109083"),
        ("yaw_rate", "IMU", "0x130 std", "deg/s -> rad/s", "0.0174533", "P01"),
    ):
        line = next(line for line in decoded.splitlines() if line.split()[:1] == [row[0]])
        assert all(cell in line for cell in row), line
    for name, frame_id, data_id in (
        ("MU_ESTIMATE", "0x6A0", "0x0A60"),
        ("MU_UNCERTAINTY", "0x6A1", "0x0A61"),
        ("MU_STATUS", "0x6A2", "0x0A62"),
    ):
        line = next(line for line in sent.splitlines() if name in line)
        assert f"{frame_id} std" in line and "20 ms" in line and f"P01 data ID {data_id}" in line


def test_other_style_config_shows_extended_id_and_flipped_signs(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, _ = check_config(OTHER_STYLE_CONFIG, capsys)
    assert code == 0
    wheel = next(line for line in out.splitlines() if "wheel_speed_fl" in line)
    assert "0x0CF00A21 ext" in wheel and "1/min" in wheel and "rpm -> m/s" in wheel
    yaw = next(line for line in out.splitlines() if line.strip().startswith("yaw_rate"))
    assert " -1 " in yaw
    assert "MU_UNCERTAINTY" not in out.split("sent:")[1]


def test_disabled_output_sends_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = check_config(write_config(tmp_path, add("output", enabled=False)), capsys)
    assert code == 0
    assert "sent: nothing (output.enabled: false)" in out


def test_help_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as caught:
        main(["check-config", "--help"])
    assert caught.value.code == 0
    assert "--config FILE" in capsys.readouterr().out


def test_the_ekf_without_tyre_curves_is_warned_of(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def dugoff(d: dict[str, Any]) -> None:
        del d["tyre"]["longitudinal_curve"], d["tyre"]["lateral_curve"]

    code, out, _ = check_config(write_config(tmp_path, dugoff), capsys)
    assert code == 0 and "warning: filter.method ekf on Dugoff's curve" in out
    # the packaged config (curves) and the CKF on Dugoff's curve are fine
    assert "filter.method ekf" not in check_config(write_config(tmp_path), capsys)[1]

    def dugoff_ckf(d: dict[str, Any]) -> None:
        dugoff(d)
        d["filter"]["method"] = "ckf"

    assert "filter.method ekf" not in check_config(write_config(tmp_path, dugoff_ckf),
                                                   capsys)[1]


def test_sending_the_estimates_without_the_status_message_is_warned_of(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    estimates_only = add("output", messages=["MU_ESTIMATE", "MU_UNCERTAINTY"])
    code, out, _ = check_config(write_config(tmp_path, estimates_only), capsys)
    assert code == 0 and "warning: output.messages leaves out MU_STATUS" in out
    # all three sent, or nothing sent at all: nothing to warn of
    assert "MU_STATUS:" not in check_config(write_config(tmp_path), capsys)[1]
    silent = add("output", enabled=False, messages=["MU_ESTIMATE"])
    assert "MU_STATUS:" not in check_config(write_config(tmp_path, silent), capsys)[1]
