"""SignalDecoder: resolution, SI values, rejections by reason, freshness, E2E, other DBC styles."""

from __future__ import annotations

import math
from pathlib import Path

import cantools
import e2e
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mu_can.decoding import (
    COUNT_NAMES,
    REFERENCE_BINDINGS,
    REFERENCE_DBC,
    BindingError,
    E2EConfig,
    E2EProfile,
    E2ESettings,
    SignalBinding,
    SignalDecoder,
    load_database,
    stale_signals,
)
from mu_can.decoding.database import database_layout
from mu_can.estimator.signals import N_SIGNALS, REQUIRED_SIGNALS, Signal

RADIUS_M = 0.353
RATIO = 16.0
MS = 1_000_000
OTHER_STYLE_DBC = Path(__file__).parent / "data" / "dbc" / "other_style.dbc"

# The reference DBC's E2E declarations, restated here so the tests check the attribute parsing.
IMU_DATA_ID = 0x0B30
STEERING_DATA_ID = 0x0BC4
WHEEL_SPEEDS_ID_LIST = bytes.fromhex("3A1F5C7E92B4D60816284A6C8EA0C2E4")

DB = load_database(REFERENCE_DBC)
OTHER_DB = load_database(OTHER_STYLE_DBC)


def make_decoder(bindings=REFERENCE_BINDINGS, db=DB, **kwargs) -> SignalDecoder:
    return SignalDecoder(database_layout(db), bindings, wheel_radius_m=RADIUS_M,
                         steering_ratio=RATIO, **kwargs)


def frame(name: str, counter: int = 0, *, db=DB, scaling: bool = True, **values) -> bytes:
    """Encode a message with cantools and protect it with the E2E library directly."""
    message = db.get_message_by_name(name)
    full = {s.name: 0 for s in message.signals} | values
    data = bytearray(message.encode(full, scaling=scaling, strict=False))
    if name in ("IMU", "STEERING", "WHEEL_SPEEDS", "Lenkwinkel"):
        data[1] = (data[1] & 0xF0) | counter
    if name == "IMU":
        e2e.p01.e2e_p01_protect(data, IMU_DATA_ID, increment_counter=False)
    elif name == "STEERING":
        e2e.p01.e2e_p01_protect(data, STEERING_DATA_ID, increment_counter=False)
    elif name == "WHEEL_SPEEDS":
        e2e.p02.e2e_p02_protect(data, WHEEL_SPEEDS_ID_LIST, increment_counter=False)
    elif name == "Lenkwinkel":
        e2e.p01.e2e_p01_protect(data, 0x1234, increment_counter=False)
    return bytes(data)


def feed_reference(decoder: SignalDecoder, t_ns: int, counter: int = 0) -> None:
    speeds = {f"WHEEL_SPEED_{w}": 36.0 for w in ("FL", "FR", "RL", "RR")}
    assert decoder.decode(t_ns, 0x1A0, False, frame("WHEEL_SPEEDS", counter, **speeds))
    assert decoder.decode(t_ns, 0xC4, False, frame("STEERING", counter % 15, STEER_ANGLE=160.0))
    imu = frame("IMU", counter % 15, YAW_RATE=-20.0, ACCEL_X=1.5, ACCEL_Y=-3.25)
    assert decoder.decode(t_ns, 0x130, False, imu)


def test_reference_bindings_resolve() -> None:
    decoder = make_decoder()
    assert decoder.frame_keys == {(0x1A0, False), (0xC4, False), (0x130, False)}
    assert decoder.warnings == ()
    for entry in decoder.resolved:
        assert entry.timeout_s == pytest.approx(0.03)  # 3 x 10 ms
        assert not entry.is_extended_id
    assert {e.e2e_profile for e in decoder.resolved} == {E2EProfile.P01, E2EProfile.P02}
    assert decoder.can_filters()[0] == {"can_id": 0xC4, "can_mask": 0x7FF, "extended": False}


def test_decoded_values_are_si() -> None:
    decoder = make_decoder()
    feed_reference(decoder, 1_000 * MS)
    out = np.empty(N_SIGNALS)
    assert decoder.inputs_at(1_005 * MS, out) == 0
    np.testing.assert_allclose(out[:4], 10.0)  # 36 km/h
    assert out[Signal.ROAD_WHEEL_ANGLE] == pytest.approx(math.radians(10.0), rel=1e-3)
    assert out[Signal.YAW_RATE] == pytest.approx(math.radians(-20.0))
    assert out[Signal.ACCEL_X] == pytest.approx(1.5)
    assert out[Signal.ACCEL_Y] == pytest.approx(-3.25)
    assert math.isnan(out[Signal.SPEED]) and math.isnan(out[Signal.LATERAL_VELOCITY])
    assert decoder.counts["used"] == 3


def test_optional_speed_binding() -> None:
    speed = SignalBinding.from_config("speed", message="VEHICLE_SPEED", signal="SPEED", unit="km/h")
    decoder = make_decoder((*REFERENCE_BINDINGS, speed))
    assert decoder.decode(0, 0x1A8, False, frame("VEHICLE_SPEED", SPEED=90.0))
    out = np.empty(N_SIGNALS)
    decoder.inputs_at(0, out)
    assert out[Signal.SPEED] == pytest.approx(25.0)
    assert next(e for e in decoder.resolved if e.binding is speed).timeout_s == pytest.approx(0.06)


def test_freshness_and_stale_mask() -> None:
    decoder = make_decoder()
    out = np.empty(N_SIGNALS)
    never = decoder.inputs_at(0, out)
    assert set(stale_signals(never)) == set(REQUIRED_SIGNALS)
    assert np.isnan(out).all()
    feed_reference(decoder, 100 * MS)
    assert decoder.inputs_at(130 * MS, out) == 0  # exactly the timeout: still fresh
    assert decoder.decode(131 * MS, 0x130, False, frame("IMU", 1, YAW_RATE=1.0))
    mask = decoder.inputs_at(131 * MS, out)
    assert set(stale_signals(mask)) == set(REQUIRED_SIGNALS[:5])
    assert np.isnan(out[:5]).all() and not np.isnan(out[5:8]).any()


def test_binding_timeout_overrides_the_cycle_time() -> None:
    bindings = [SignalBinding(Signal.YAW_RATE, "IMU", "YAW_RATE", "deg/s", timeout_s=0.5)]
    decoder = make_decoder(bindings)
    assert decoder.decode(0, 0x130, False, frame("IMU", YAW_RATE=1.0))
    out = np.empty(N_SIGNALS)
    decoder.inputs_at(400 * MS, out)
    assert not math.isnan(out[Signal.YAW_RATE])
    decoder.inputs_at(501 * MS, out)
    assert math.isnan(out[Signal.YAW_RATE])


def test_rejections_are_counted_by_reason() -> None:
    decoder = make_decoder()
    good = frame("IMU", 0, YAW_RATE=5.0)
    assert not decoder.decode(0, 0x130, False, good[:7])
    assert not decoder.decode(0, 0x130, False, good + b"\x00")
    corrupted = bytearray(good)
    corrupted[4] ^= 0x10
    assert not decoder.decode(0, 0x130, False, bytes(corrupted))
    assert decoder.decode(0, 0x130, False, good)
    assert not decoder.decode(10 * MS, 0x130, False, good)  # replayed: counter repeats
    sna = frame("IMU", 1, scaling=False, YAW_RATE=-32768)  # raw 0x8000: outside [-300|300]
    assert not decoder.decode(20 * MS, 0x130, False, sna)
    wheel_sna = frame("WHEEL_SPEEDS", 0, scaling=False, WHEEL_SPEED_FL=8191)
    assert not decoder.decode(20 * MS, 0x1A0, False, wheel_sna)
    assert decoder.counts == {
        "used": 1,
        "wrong_dlc": 2,
        "crc": 1,
        "counter": 1,
        "nan": 0,
        "out_of_range": 2,
        "ignored": 0,
    }
    out = np.empty(N_SIGNALS)
    decoder.inputs_at(20 * MS, out)
    assert out[Signal.YAW_RATE] == pytest.approx(math.radians(5.0))  # the good frame's value
    decoder.reset_counts()
    assert set(decoder.counts.values()) == {0}


def test_counter_jump_then_resync() -> None:
    decoder = make_decoder()
    assert decoder.decode(0, 0x130, False, frame("IMU", 3))
    assert not decoder.decode(10 * MS, 0x130, False, frame("IMU", 9))  # jump of 6
    assert decoder.decode(20 * MS, 0x130, False, frame("IMU", 10))
    assert decoder.decode(200 * MS, 0x130, False, frame("IMU", 10))  # after a gap: re-sync
    assert decoder.counts["counter"] == 1


def test_e2e_settings_and_overrides() -> None:
    replay = frame("IMU", 0, YAW_RATE=1.0)
    lenient = make_decoder(e2e=E2ESettings(check_counter=False))
    assert lenient.decode(0, 0x130, False, replay) and lenient.decode(1, 0x130, False, replay)
    off = make_decoder(e2e=E2ESettings(overrides={"IMU": E2EConfig(E2EProfile.NONE)}))
    assert off.decode(0, 0x130, False, bytes(8))
    assert make_decoder().decode(0, 0x130, False, bytes(8)) is False


def test_extended_twin_and_unknown_ids_are_ignored() -> None:
    decoder = make_decoder()
    imu = frame("IMU", 0, YAW_RATE=1.0)
    assert not decoder.decode(0, 0x130, True, imu)
    assert not decoder.decode(0, 0x7FF, False, imu)
    assert decoder.counts["ignored"] == 2
    assert sum(decoder.counts[r] for r in COUNT_NAMES if r not in ("ignored",)) == 0
    out = np.empty(N_SIGNALS)
    decoder.inputs_at(0, out)
    assert math.isnan(out[Signal.YAW_RATE])


def test_resolution_lists_every_problem() -> None:
    bindings = [
        SignalBinding(Signal.YAW_RATE, "ESP12", "YAW_RATE", "deg/s"),
        SignalBinding(Signal.ACCEL_X, "IMU", "ACCEL_LONG", "m/s^2"),
        SignalBinding(Signal.ACCEL_Y, "IMU", "ACCEL_Y", "deg"),
        SignalBinding(Signal.WHEEL_SPEED_FL, "WHEEL_SPEEDS", "WHEEL_SPEED_FL", "km/h", factor=0),
        SignalBinding(
            Signal.WHEEL_SPEED_FR, "WHEEL_SPEEDS", "WHEEL_SPEED_FR", "km/h", timeout_s=-1.0
        ),
        SignalBinding(Signal.WHEEL_SPEED_RL, "WHEEL_SPEEDS", "WHEEL_SPEED_RL", "km/h"),
        SignalBinding(Signal.WHEEL_SPEED_RL, "WHEEL_SPEEDS", "WHEEL_SPEED_RR", "km/h"),
        SignalBinding(Signal.SPEED, "WHEEL_SPEEDS", "WHEEL_SPEED_RR", "rpm"),
    ]
    with pytest.raises(BindingError) as info:
        make_decoder(bindings)
    problems = info.value.problems
    assert len(problems) == 7, problems
    text = str(info.value)
    assert "no message ESP12 in the database" in text
    assert "no signal ACCEL_LONG in message IMU (it has: IMU_CRC, IMU_COUNTER, YAW_RATE," in text
    assert "IMU.ACCEL_Y: accel_y: 'deg' is not an acceleration unit" in text
    assert "factor must be finite and non-zero" in text
    assert "timeout_s must be positive" in text
    assert "wheel_speed_rl bound twice" in text
    assert "'rpm' is not a speed unit" in text
    assert isinstance(info.value, ValueError)


def test_similar_message_names_are_suggested() -> None:
    with pytest.raises(BindingError, match=r"no message IMU_1 in the database \(similar: IMU"):
        make_decoder([SignalBinding(Signal.YAW_RATE, "IMU_1", "YAW_RATE", "deg/s")])


def test_unit_differing_from_the_dbc_is_a_warning() -> None:
    decoder = make_decoder(
        [SignalBinding(Signal.WHEEL_SPEED_FL, "WHEEL_SPEEDS", "WHEEL_SPEED_FL", "m/s")]
    )
    assert decoder.warnings == (
        "WHEEL_SPEEDS.WHEEL_SPEED_FL: the DBC says 'km/h' but the binding says 'm/s'",
    )


OTHER_BINDINGS = (
    *(
        SignalBinding.from_config(
            f"wheel_speed_{w}", message="ESP_Raddrehzahl", signal=f"Rad_{g}", unit="rpm"
        )
        for w, g in (("fl", "VL"), ("fr", "VR"), ("rl", "HL"), ("rr", "HR"))
    ),
    SignalBinding.from_config(
        "steering_wheel_angle", message="Lenkwinkel", signal="LW_Winkel", unit="deg", factor=-1
    ),
    SignalBinding.from_config(
        "yaw_rate", message="Gierrate", signal="Gier_Rate", unit="deg/s", factor=-1
    ),
    SignalBinding.from_config("accel_x", message="Gierrate", signal="Laengs_Beschl", unit="m/s^2"),
    SignalBinding.from_config("accel_y", message="Gierrate", signal="Quer_Beschl", unit="g"),
)


def test_other_style_dbc() -> None:
    decoder = make_decoder(OTHER_BINDINGS, OTHER_DB)
    assert decoder.frame_keys == {(0x0CF00A21, True), (0x101, False), (0x102, False)}
    timeouts = {e.binding.message: e.timeout_s for e in decoder.resolved}
    assert timeouts == pytest.approx({"ESP_Raddrehzahl": 0.06, "Lenkwinkel": 0.03, "Gierrate": 0.1})
    wheels = frame(
        "ESP_Raddrehzahl", db=OTHER_DB, Rad_VL=100.0, Rad_VR=-50.0, Rad_HL=600.0, Rad_HR=0.0
    )
    assert not decoder.decode(0, 0x0CF00A21, False, wheels)  # its standard twin
    assert decoder.decode(0, 0x0CF00A21, True, wheels)
    steering = frame("Lenkwinkel", 2, db=OTHER_DB, LW_Winkel=90.0)  # 90 deg to the right
    assert decoder.decode(0, 0x101, False, steering)
    imu = frame("Gierrate", db=OTHER_DB, Gier_Rate=10.0, Quer_Beschl=0.5, Laengs_Beschl=-2.5)
    assert decoder.decode(0, 0x102, False, imu)
    out = np.empty(N_SIGNALS)
    assert decoder.inputs_at(0, out) == 0
    omega = np.array([100.0, -50.0, 600.0, 0.0]) * 2 * math.pi / 60
    np.testing.assert_allclose(out[:4], omega * RADIUS_M, atol=0.1 * 2 * math.pi / 60 * RADIUS_M)
    assert out[Signal.ROAD_WHEEL_ANGLE] == pytest.approx(-math.radians(90.0) / RATIO, rel=1e-3)
    assert out[Signal.YAW_RATE] == pytest.approx(-math.radians(10.0), abs=math.radians(0.005))
    assert out[Signal.ACCEL_X] == pytest.approx(-2.5)
    assert out[Signal.ACCEL_Y] == pytest.approx(0.5 * 9.80665, abs=1e-3)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_float_signal_is_rejected_as_nan(value: float) -> None:
    decoder = make_decoder(OTHER_BINDINGS, OTHER_DB)
    imu = frame("Gierrate", db=OTHER_DB, Gier_Rate=0.0, Quer_Beschl=0.0, Laengs_Beschl=value)
    assert not decoder.decode(0, 0x102, False, imu)
    assert decoder.counts["nan"] == 1


CONFIGURED = [
    (0x1A0, False),
    (0xC4, False),
    (0x130, False),
    (0x130, True),
    (0x0CF00A21, True),
    (0x101, False),
    (0x102, False),
    (0x1A8, False),
]


@given(
    st.lists(
        st.tuples(
            st.sampled_from(CONFIGURED),
            st.integers(0, 12).flatmap(lambda n: st.binary(min_size=n, max_size=n)),
        ),
        max_size=60,
    )
)
def test_random_frames_never_raise_and_are_all_accounted_for(frames) -> None:
    decoder = make_decoder()
    other = make_decoder(OTHER_BINDINGS, OTHER_DB)
    used = 0
    for i, ((arbitration_id, extended), data) in enumerate(frames):
        for d in (decoder, other):
            used += d.decode(i * MS, arbitration_id, extended, data)
    total = sum(decoder.counts.values()) + sum(other.counts.values())
    assert total == 2 * len(frames)
    assert decoder.counts["used"] + other.counts["used"] == used
    out = np.empty(N_SIGNALS)
    for d in (decoder, other):
        d.inputs_at(len(frames) * MS, out)
        assert np.all(np.isnan(out) | (np.abs(out) < 1e6))


def test_reset_forgets_values_and_counters() -> None:
    decoder = make_decoder()
    feed_reference(decoder, 0)
    decoder.reset()
    out = np.empty(N_SIGNALS)
    assert decoder.inputs_at(0, out) != 0
    feed_reference(decoder, 1 * MS)  # the same counters again: accepted after the reset


def test_any_bytes_like_payload() -> None:
    decoder = make_decoder()
    assert decoder.decode(0, 0x130, False, bytearray(frame("IMU", 0)))
    assert decoder.decode(10 * MS, 0x130, False, memoryview(frame("IMU", 1)))


def test_cantools_stays_consistent_with_our_frames() -> None:
    imu = frame("IMU", 4, YAW_RATE=12.34)
    decoded = cantools.database.load_file(REFERENCE_DBC).decode_message("IMU", imu)
    assert decoded["IMU_COUNTER"] == 4 and decoded["YAW_RATE"] == pytest.approx(12.34)
