"""The project's DBC files and their loading into one database."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import cantools
import pytest

from mu_can.decoding.database import OUTPUT_DBC, REFERENCE_DBC, load_database, message_layout
from mu_can.decoding.e2e import E2EProfile, message_e2e
from mu_can.decoding.errors import DbcError

OTHER_STYLE_DBC = Path(__file__).parent / "data" / "dbc" / "other_style.dbc"


@pytest.mark.parametrize("path", [OUTPUT_DBC, REFERENCE_DBC, OTHER_STYLE_DBC])
def test_dbc_loads_strictly_and_dumps(path: Path) -> None:
    db = cantools.database.load_file(path, strict=True)
    assert db.messages
    result = subprocess.run(
        [sys.executable, "-m", "cantools", "dump", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr


def test_output_messages() -> None:
    db = cantools.database.load_file(OUTPUT_DBC)
    names = {m.name: m for m in db.messages}
    assert set(names) == {"MU_ESTIMATE", "MU_UNCERTAINTY", "MU_STATUS", "MU_LEVELS",
                          "MU_LEVELS_UNCERTAINTY"}
    data_ids = set()
    for message in names.values():
        assert not message.is_extended_frame
        assert 0x6A0 <= message.frame_id <= 0x6AF
        assert message.cycle_time == 20
        protection = message_e2e(message_layout(message))
        assert protection.profile is E2EProfile.P01
        data_ids.add(protection.data_id)
        assert all(s.byte_order == "little_endian" for s in message.signals)
    assert len(data_ids) == 5
    mu = names["MU_ESTIMATE"].get_signal_by_name("MU_FL")
    assert (mu.scale, mu.minimum, mu.maximum) == (0.001, 0.0, 2.0)
    status = names["MU_STATUS"].get_signal_by_name("MU_STATUS")
    assert (status.start, status.length) == (16, 32)  # bits 0-15 where the 16-bit word had them
    assert names["MU_STATUS"].length == 6


def test_reference_vehicle_matches_the_default_bindings() -> None:
    db = cantools.database.load_file(REFERENCE_DBC)
    expected = {
        "WHEEL_SPEEDS": ({f"WHEEL_SPEED_{w}" for w in ("FL", "FR", "RL", "RR")}, "km/h", 10),
        "STEERING": ({"STEER_ANGLE"}, "deg", 10),
        "IMU": ({"YAW_RATE"}, "deg/s", 10),
        "VEHICLE_SPEED": ({"SPEED"}, "km/h", 20),
    }
    for name, (signals, unit, cycle_ms) in expected.items():
        message = db.get_message_by_name(name)
        assert message.cycle_time == cycle_ms
        for signal_name in signals:
            signal = message.get_signal_by_name(signal_name)
            assert signal.unit == unit
            assert signal.minimum is not None and signal.maximum is not None
    imu = db.get_message_by_name("IMU")
    for name in ("ACCEL_X", "ACCEL_Y"):
        signal = imu.get_signal_by_name(name)
        assert signal.unit == "m/s^2" and signal.is_signed
    assert db.get_message_by_name("STEERING").get_signal_by_name("STEER_ANGLE").scale == 0.1
    assert message_e2e(message_layout(imu)).profile is E2EProfile.P01
    wheels = message_layout(db.get_message_by_name("WHEEL_SPEEDS"))
    assert message_e2e(wheels).profile is E2EProfile.P02


def test_load_database_always_adds_the_output_dbc() -> None:
    db = load_database(REFERENCE_DBC)
    names = {m.name for m in db.messages}
    assert {"MU_ESTIMATE", "IMU", "WHEEL_SPEEDS"} <= names
    merged = load_database([REFERENCE_DBC, OTHER_STYLE_DBC, OUTPUT_DBC])
    assert len(merged.messages) == len(db.messages) + 3


def test_identical_duplicate_message_is_accepted(tmp_path: Path) -> None:
    copy = tmp_path / "vehicle_with_our_messages.dbc"
    shutil.copy(OUTPUT_DBC, copy)
    db = load_database([copy])
    assert sorted(m.name for m in db.messages) == ["MU_ESTIMATE", "MU_LEVELS",
                                                   "MU_LEVELS_UNCERTAINTY", "MU_STATUS",
                                                   "MU_UNCERTAINTY"]


def test_frame_id_clash_is_an_error(tmp_path: Path) -> None:
    clash = tmp_path / "clash.dbc"
    clash.write_text(
        'VERSION ""\nNS_ :\nBS_:\nBU_: ECU\n'
        "BO_ 1696 BODY_STATUS: 8 ECU\n"
        ' SG_ DOOR : 0|1@1+ (1,0) [0|1] "" Vector__XXX\n'
    )
    with pytest.raises(DbcError, match=r"BODY_STATUS \(0x6A0 standard\) clashes with MU_ESTIMATE"):
        load_database(clash)


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (None, "no such file"),
        ("this is not a dbc\n", "cannot parse"),
        ('VERSION ""\nNS_ :\nBS_:\nBU_:\n', "defines no messages"),
    ],
)
def test_load_errors_name_file_and_problem(
    tmp_path: Path, content: str | None, problem: str
) -> None:
    path = tmp_path / "vehicle.dbc"
    if content is not None:
        path.write_text(content)
    with pytest.raises(DbcError) as info:
        load_database(path)
    assert info.value.path == str(path)
    assert problem in info.value.problem
    assert isinstance(info.value, ValueError)
