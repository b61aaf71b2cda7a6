"""``check-config --log``: each bound signal's rate, range and sign, judged from a bench drive.

Every flippable input is sent with its sign flipped by the bench; check-config names it and
the fix, and exits 1 (a finding about the config, for a script to act on). The same drive
unflipped says "sign: ok" for every judged signal and exits 0.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from mu_can.cli.main import main
from tests.test_config import write_config

_JUDGED = ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr",
           "steering_wheel_angle", "yaw_rate", "accel_x", "accel_y")


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Short seeded drives, clean and with one signal's sign flipped each."""
    folder = tmp_path_factory.mktemp("sign_logs")
    made = {}
    for flipped in ("", "ACCEL_Y", "ACCEL_X", "YAW_RATE", "STEER_ANGLE", "WHEEL_SPEED_FL",
                    "SPEED"):
        path = folder / f"dry_{flipped or 'clean'}.log"
        effect = ["--sensor-effect", f"flip={flipped}"] if flipped else []
        assert main(["simulate", "--scenario", "paper_dry", "--duration", "20", "--seed", "4",
                     "--sensors", "production", *effect, "--out", str(path)]) == 0
        made[flipped or "clean"] = path
    cruise = folder / "cruise.log"
    assert main(["simulate", "--scenario", "cruise", "--duration", "10",
                 "--out", str(cruise)]) == 0
    made["cruise"] = cruise
    return made


def _check(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, str]]:
    """Run check-config; its exit status and its sign line of each ``signals.`` key."""
    capsys.readouterr()
    status = main(["check-config", *argv])
    out = capsys.readouterr().out
    signs: dict[str, str] = {}
    for line in out.splitlines():
        key, _, rest = line.partition(": ")
        if key.startswith("signals.") and "frames/s" not in rest:
            signs[key.removeprefix("signals.")] = rest
    return status, signs


def test_clean_drive_says_sign_ok_for_every_judged_signal(logs, capsys) -> None:
    status, signs = _check(capsys, "--log", str(logs["clean"]))
    assert status == 0
    for key in _JUDGED:
        assert signs[key].startswith("sign: ok ("), (key, signs[key])


@pytest.mark.parametrize(("flipped", "key", "words"), [
    ("ACCEL_Y", "accel_y", "positive to the right (a_y/v_x against r"),
    ("ACCEL_X", "accel_x", "positive backward (a_x against the slope of the wheel speeds"),
    ("YAW_RATE", "yaw_rate", "positive clockwise (r against a_y/v_x"),
    ("STEER_ANGLE", "steering_wheel_angle", "positive to the right (v_x·delta/l against r"),
])
def test_a_flipped_sign_is_named_with_its_fix(logs, capsys, flipped, key, words) -> None:
    status, signs = _check(capsys, "--log", str(logs[flipped]))
    assert status == 1
    assert signs[key].startswith(f"looks flipped, {words}")
    assert signs[key].endswith("): set factor: -1")
    assert [k for k, line in signs.items() if line.startswith("looks")] == [key]


def _bind_speed(document: dict[str, Any]) -> None:
    document["signals"]["speed"] = {"message": "VEHICLE_SPEED", "signal": "SPEED",
                                    "unit": "km/h"}


@pytest.mark.parametrize(("flipped", "key"), [
    ("WHEEL_SPEED_FL", "wheel_speed_fl"),
    ("SPEED", "speed"),
])
def test_a_flipped_speed_in_a_field_without_sign_is_named_with_its_fix(
        logs, capsys, tmp_path, flipped, key) -> None:
    # the DBC's wheel and vehicle speeds are unsigned: a flipped sender saturates at 0
    config = write_config(tmp_path, _bind_speed)
    status, signs = _check(capsys, "--config", str(config), "--log", str(logs[flipped]))
    assert status == 1
    assert signs[key].startswith("reads 0 while the car moves (")
    assert signs[key].endswith(f"make the DBC signal {flipped} signed and set factor: -1, "
                               "or bind the live signal")
    assert [k for k, line in signs.items() if not line.startswith("sign: ok")] == [key]


def test_a_wheel_speed_read_backward_is_named_with_its_fix(logs, capsys, tmp_path) -> None:
    def flip_rear_right(document: dict[str, Any]) -> None:
        document["signals"]["wheel_speed_rr"]["factor"] = -1

    config = write_config(tmp_path, flip_rear_right)
    status, signs = _check(capsys, "--config", str(config), "--log", str(logs["clean"]))
    assert status == 1
    assert signs["wheel_speed_rr"].startswith(
        "looks flipped, negative forward (over the median of the other wheels: -1.00 over")
    assert signs["wheel_speed_rr"].endswith("): set factor: 1")
    assert [k for k, line in signs.items() if not line.startswith("sign: ok")] == [
        "wheel_speed_rr"]


def test_the_fix_undoes_a_configured_factor(logs, capsys, tmp_path) -> None:
    def flip_accel_y(document: dict[str, Any]) -> None:
        document["signals"]["accel_y"]["factor"] = -1

    config = write_config(tmp_path, flip_accel_y)
    status, signs = _check(capsys, "--config", str(config), "--log", str(logs["clean"]))
    assert status == 1
    assert signs["accel_y"].endswith("set factor: 1")
    # and the configured flip undoes the car's
    status, signs = _check(capsys, "--config", str(config), "--log", str(logs["ACCEL_Y"]))
    assert status == 0
    assert signs["accel_y"].startswith("sign: ok")


def test_swapped_front_wheels_are_named(logs, capsys, tmp_path) -> None:
    def swap_front(document: dict[str, Any]) -> None:
        s = document["signals"]
        s["wheel_speed_fl"]["signal"], s["wheel_speed_fr"]["signal"] = (
            s["wheel_speed_fr"]["signal"], s["wheel_speed_fl"]["signal"])

    config = write_config(tmp_path, swap_front)
    status, signs = _check(capsys, "--config", str(config), "--log", str(logs["clean"]))
    assert status == 1
    assert signs["wheel_speed_fl"].startswith("looks swapped with wheel_speed_fr (the front")
    assert signs["wheel_speed_fr"].startswith("looks swapped with wheel_speed_fl (the front")
    assert signs["wheel_speed_rl"].startswith("sign: ok")


def test_too_little_turning_is_said_not_judged(logs, capsys) -> None:
    status, signs = _check(capsys, "--log", str(logs["cruise"]))
    assert status == 0
    assert signs["accel_y"].startswith("sign: not enough turning to judge")
    assert signs["accel_x"].startswith("sign: not enough acceleration or braking to judge")


def test_rates_losses_and_ranges_are_printed(capsys, tmp_path) -> None:
    log = tmp_path / "slow_imu.log"
    assert main(["simulate", "--scenario", "cruise", "--duration", "5", "--sensor-effect",
                 "rate=IMU:50", "--out", str(log)]) == 0
    capsys.readouterr()
    assert main(["check-config", "--log", str(log), "--log", str(log)]) == 0
    out = capsys.readouterr().out
    lines = {line.split(": ", 1)[0]: line for line in out.splitlines() if "frames/s" in line}
    # two logs of 5 s each, the IMU at 50 Hz against its 10 ms cycle: one of two frames lost
    assert "signals.accel_y: 50.0 frames/s over 10 s (" in lines["signals.accel_y"]
    lost = int(lines["signals.accel_y"].split("(")[1].split(" lost")[0])
    assert 480 <= lost <= 500
    assert "100.0 frames/s" in lines["signals.wheel_speed_fl"]
    assert "(0 lost" in lines["signals.wheel_speed_fl"]
    span = lines["signals.wheel_speed_fl"].split("range ")[1].removesuffix(" m/s")
    low, high = span.split(" .. ")
    assert 16.0 < float(low) <= float(high) < 17.5  # 60 km/h


def test_a_log_without_a_bound_frame_is_a_finding(capsys, tmp_path) -> None:
    log = tmp_path / "other_bus.log"
    log.write_text("(1.000000) can0 7FF#00\n(1.010000) can0 7FF#00\n", encoding="utf-8")
    status = main(["check-config", "--log", str(log)])
    assert status == 1
    assert "error: not one bound frame" in capsys.readouterr().out


def test_a_speed_signal_is_judged_against_the_wheels(capsys, tmp_path) -> None:
    config = write_config(tmp_path, _bind_speed)
    log = tmp_path / "fast_speedometer.log"
    assert main(["simulate", "--scenario", "cruise", "--duration", "5", "--sensor-effect",
                 "speed_scale=1.025", "--out", str(log)]) == 0
    status, signs = _check(capsys, "--config", str(config), "--log", str(log))
    assert status == 0
    assert signs["speed"].startswith("sign: ok (speed over the wheels' mean: 1.02")
    assert "(+2.5 %)" in signs["speed"]
