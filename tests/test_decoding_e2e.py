"""AUTOSAR E2E Profile 1 / 2: reference vectors, DBC declarations and the counter check."""

from __future__ import annotations

import cantools
import pytest

from mu_can.decoding.database import REFERENCE_DBC, database_layout
from mu_can.decoding.e2e import (
    CounterMonitor,
    E2EConfig,
    E2EProfile,
    E2ESettings,
    crc_check,
    header_signals,
    message_e2e,
    protect,
    signal_bits,
)
from mu_can.decoding.errors import E2EConfigError
from mu_can.decoding.layout import Layout


def load_layout_string(text: str) -> Layout:
    return database_layout(cantools.database.load_string(text))

# Reference vectors of the autosar-e2e test suite (AUTOSAR E2E protocol specification
# examples): Profile 1, data ID 0x123, mode BOTH, 8 zero bytes; Profile 2, data ID list 0..15.
P01_REF = E2EConfig(E2EProfile.P01, data_id=0x123)
P02_ZERO = E2EConfig(E2EProfile.P02, data_id_list=bytes(16))
P02_RAMP = E2EConfig(E2EProfile.P02, data_id_list=bytes(range(16)))


@pytest.mark.parametrize(
    ("config", "payload", "counter", "expected"),
    [
        (P01_REF, bytes(8), 0, "cc00000000000000"),
        (P01_REF, bytes(8), 1, "9101000000000000"),
        (P02_ZERO, bytes(8), 1, "4501000000000000"),
        (P02_RAMP, bytes(range(8)), 1, "6101020304050607"),
        (P02_RAMP, bytes(range(8)), 2, "bc02020304050607"),
    ],
)
def test_reference_vectors(config: E2EConfig, payload: bytes, counter: int, expected: str) -> None:
    frame = bytearray(payload)
    protect(config, frame, counter)
    assert frame.hex() == expected
    check = crc_check(config)
    assert check(bytearray.fromhex(expected))
    corrupted = bytearray.fromhex(expected)
    corrupted[5] ^= 0x01
    assert not check(corrupted)


def test_crc_depends_on_the_data_id() -> None:
    frame = bytearray(8)
    protect(P01_REF, frame, 3)
    assert not crc_check(E2EConfig(E2EProfile.P01, data_id=0x124))(frame)


def test_profile_counter_ranges() -> None:
    assert P01_REF.counter_modulus == 15
    assert P02_ZERO.counter_modulus == 16
    frame = bytearray(8)
    protect(P01_REF, frame, 15)
    assert frame[1] & 0x0F == 0


def test_config_validation() -> None:
    with pytest.raises(E2EConfigError, match="0..0xFFFF"):
        E2EConfig(E2EProfile.P01, data_id=0x10000)
    with pytest.raises(E2EConfigError, match="16 bytes"):
        E2EConfig(E2EProfile.P02, data_id_list=b"\x01\x02")
    with pytest.raises(E2EConfigError, match="max_delta_counter"):
        E2ESettings(max_delta_counter=0)


def test_dbc_attributes_are_read() -> None:
    db = database_layout(cantools.database.load_file(REFERENCE_DBC))
    imu = message_e2e(db.get_message_by_name("IMU"))
    assert imu == E2EConfig(E2EProfile.P01, data_id=0x0B30)
    wheels = message_e2e(db.get_message_by_name("WHEEL_SPEEDS"))
    assert wheels.profile is E2EProfile.P02
    assert wheels.data_id_list == bytes.fromhex("3A1F5C7E92B4D60816284A6C8EA0C2E4")
    assert message_e2e(db.get_message_by_name("VEHICLE_SPEED")).profile is E2EProfile.NONE
    override = E2EConfig(E2EProfile.NONE)
    assert message_e2e(db.get_message_by_name("IMU"), {"IMU": override}) is override
    assert header_signals(db.get_message_by_name("IMU")) == ("IMU_CRC", "IMU_COUNTER")


def test_header_layout_is_checked() -> None:
    db = load_layout_string(
        'VERSION ""\nNS_ :\nBS_:\nBU_: ECU\n'
        "BO_ 16 SHIFTED: 8 ECU\n"
        ' SG_ CRC : 8|8@1+ (1,0) [0|255] "" Vector__XXX\n'
        ' SG_ X : 16|8@1+ (1,0) [0|255] "" Vector__XXX\n'
        'BA_DEF_ BO_ "E2E_Profile" ENUM "NONE","P01","P02";\n'
        'BA_DEF_ BO_ "E2E_DataID" HEX 0 65535;\n'
        'BA_DEF_DEF_ "E2E_Profile" "NONE";\nBA_DEF_DEF_ "E2E_DataID" 0;\n'
        'BA_ "E2E_Profile" BO_ 16 1;\nBA_ "E2E_DataID" BO_ 16 7;\n'
    )
    with pytest.raises(E2EConfigError, match="SHIFTED.*CRC signal in byte 0 and a counter"):
        message_e2e(db.get_message_by_name("SHIFTED"))


def test_motorola_signal_bits() -> None:
    db = load_layout_string(
        'VERSION ""\nNS_ :\nBS_:\nBU_: ECU\nBO_ 1 M: 8 ECU\n'
        ' SG_ A : 7|8@0+ (1,0) [0|0] "" Vector__XXX\n'
        ' SG_ B : 11|4@0+ (1,0) [0|0] "" Vector__XXX\n'
        ' SG_ C : 23|16@0+ (1,0) [0|0] "" Vector__XXX\n'
    )
    message = db.get_message_by_name("M")
    assert signal_bits(message.get_signal_by_name("A")) == frozenset(range(8))
    assert signal_bits(message.get_signal_by_name("B")) == frozenset(range(8, 12))
    assert signal_bits(message.get_signal_by_name("C")) == frozenset(range(16, 32))


def test_counter_monitor() -> None:
    monitor = CounterMonitor(modulus=15, max_delta=2, resync_ns=30_000_000)
    t = 0
    assert monitor.accept(5, t)  # first frame syncs
    assert monitor.accept(6, t := t + 10_000_000)
    assert not monitor.accept(6, t := t + 10_000_000)  # repeat
    assert monitor.accept(8, t := t + 10_000_000)  # one frame lost: within max_delta
    assert not monitor.accept(12, t := t + 10_000_000)  # jump
    assert monitor.accept(13, t := t + 10_000_000)  # in sequence after the jump
    assert monitor.accept(0, t := t + 10_000_000)  # 13 -> (14 lost) -> 0: Profile 1 wraps after 14
    assert not monitor.accept(15, t := t + 10_000_000)  # outside Profile 1's range
    assert monitor.accept(0, t + 100_000_000)  # after a reception gap: re-sync, even a repeat
