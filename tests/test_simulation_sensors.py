"""The bench's sensors and traffic decode back through mu_can's own decoder."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mu_can.config import load_config
from mu_can.decoding.database import message_layout
from mu_can.decoding.e2e import message_e2e
from mu_can.estimator.signals import Signal
from mu_can.simulation.drive import run_scenario
from mu_can.simulation.scenarios import SCENARIOS
from mu_can.simulation.sensors import (
    Fault,
    FaultKind,
    SensorModel,
    SignalNoise,
    true_signals,
)
from mu_can.simulation.traffic import TrafficSettings, encode_traffic, reference_database

DB = reference_database()


@pytest.fixture(scope="module")
def drive():
    return run_scenario(SCENARIOS["paper_wet"], 6.0)


def by_id(frames, name):
    frame_id = DB.get_message_by_name(name).frame_id
    return [f for f in frames if f.arbitration_id == frame_id]


def test_frames_decode_with_no_rejections_and_match_the_truth(drive):
    frames = encode_traffic(drive, SensorModel({}))
    decoder = load_config(None).make_decoder()
    truth = true_signals(drive)
    out = np.empty(len(Signal))
    start = TrafficSettings().start_ns
    configured = decoder.frame_keys
    for frame in frames:
        used = decoder.decode(frame.t_ns, frame.arbitration_id, frame.is_extended_id, frame.data)
        assert used == ((frame.arbitration_id, frame.is_extended_id) in configured)
        if frame.arbitration_id == DB.get_message_by_name("IMU").frame_id:
            decoder.inputs_at(frame.t_ns, out)
            k = (frame.t_ns - start) // 1_000_000
            # exact sensors: the decoded values differ from the truth by the quantisation only
            assert math.degrees(out[Signal.YAW_RATE]) == pytest.approx(truth["YAW_RATE"][k],
                                                                       abs=0.005 + 1e-9)
            assert out[Signal.ACCEL_Y] == pytest.approx(truth["ACCEL_Y"][k], abs=0.0005 + 1e-9)
    counts = decoder.counts
    assert counts["used"] + counts["ignored"] == len(frames) and counts["used"] > 0
    assert sum(counts[k] for k in ("wrong_dlc", "crc", "counter", "nan", "out_of_range")) == 0


@pytest.mark.parametrize("name", ["WHEEL_SPEEDS", "STEERING", "IMU", "VEHICLE_SPEED"])
def test_cycle_times_jitter_and_counters(drive, name):
    message = DB.get_message_by_name(name)
    frames = by_id(encode_traffic(drive, SensorModel({}, seed=3)), name)
    t_ns = np.array([f.t_ns for f in frames])
    period = np.diff(t_ns)
    cycle_ns = message.cycle_time * 1_000_000
    assert period.mean() == pytest.approx(cycle_ns, rel=1e-3)
    assert np.all(np.abs(period - cycle_ns) <= 2 * 300_000)
    assert np.any(period != cycle_ns)  # jittered
    assert len(frames) == pytest.approx(6.0 / (message.cycle_time / 1000), abs=1)
    protection = message_e2e(message_layout(message))
    if protection.profile != "NONE":
        counters = np.array([f.data[1] & 0x0F for f in frames])
        expected = np.arange(len(frames)) % protection.counter_modulus
        np.testing.assert_array_equal(counters, expected)


def test_noise_is_seeded_and_per_signal(drive):
    noisy = {"YAW_RATE": SignalNoise(0.5)}
    first = encode_traffic(drive, SensorModel(noisy, seed=1))
    assert first == encode_traffic(drive, SensorModel(noisy, seed=1))
    assert first != encode_traffic(drive, SensorModel(noisy, seed=2))
    # noise on one signal leaves the others' frames as they were
    assert by_id(first, "STEERING") == by_id(encode_traffic(drive, SensorModel({}, seed=1)),
                                             "STEERING")


def test_dropout_skips_frames_and_the_counter_runs_on(drive):
    fault = Fault(FaultKind.DROPOUT, "IMU", 2.0, 2.5)
    frames = by_id(encode_traffic(drive, SensorModel({}), faults=[fault]), "IMU")
    t_s = np.array([(f.t_ns - TrafficSettings().start_ns) / 1e9 for f in frames])
    assert not np.any((t_s >= 2.0) & (t_s < 2.5))
    gap = np.argmax(np.diff(t_s) > 0.1)
    assert (frames[gap + 1].data[1] - frames[gap].data[1]) % 15 == 51 % 15


def test_stuck_and_bias_step_faults(drive):
    faults = [Fault(FaultKind.STUCK, "YAW_RATE", 2.0, 3.0),
              Fault(FaultKind.BIAS_STEP, "ACCEL_Y", 4.0, value=0.5)]
    clean = by_id(encode_traffic(drive, SensorModel({})), "IMU")
    faulty = by_id(encode_traffic(drive, SensorModel({}, faults)), "IMU")
    message = DB.get_message_by_name("IMU")
    start = TrafficSettings().start_ns
    for a, b in zip(clean, faulty, strict=True):
        t = (a.t_ns - start) / 1e9
        va, vb = message.decode(a.data), message.decode(b.data)
        assert vb["ACCEL_Y"] - va["ACCEL_Y"] == pytest.approx(0.5 if t >= 4.0 else 0.0,
                                                              abs=1e-6)
    stuck = [message.decode(b.data)["YAW_RATE"] for b in faulty
             if 2.0 <= (b.t_ns - start) / 1e9 < 3.0]
    assert len(set(stuck)) == 1


@pytest.mark.parametrize("text, match", [
    ("melt:IMU:1", "kind"), ("dropout:IMU", "expected"), ("stuck:YAW_RATE:x", "numbers"),
    ("stuck:YAW_RATE:3:2", "after"),
])
def test_bad_fault_texts(text, match):
    with pytest.raises(ValueError, match=match):
        Fault.parse(text)


def test_fault_on_an_unknown_signal_is_rejected(drive):
    with pytest.raises(ValueError, match="no signal"):
        encode_traffic(drive, SensorModel({}, [Fault(FaultKind.STUCK, "NOPE", 1.0)]))
