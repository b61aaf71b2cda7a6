"""E2E-protected inputs under attack: wrong CRCs, replayed counters, a second sender."""

from __future__ import annotations

import numpy as np

from mu_can.busio import Frame
from mu_can.config import load_config
from mu_can.decoding import REFERENCE_DBC, load_database
from mu_can.decoding.database import message_layout
from mu_can.decoding.e2e import message_e2e, protect
from mu_can.estimator.status import Status
from mu_can.loop.pipeline import Pipeline
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames

CONFIG = load_config(None)
IMU = load_database([REFERENCE_DBC]).get_message_by_name("IMU")
DRIVE = reference_frames(np.full(4, 0.6), 4.0, sine_steer(0.05, 0.5))
PERIOD_NS = round(1e9 / CONFIG.rate_hz)


def run(frames: list[Frame]) -> tuple[Pipeline, list[int]]:
    """Frames through a pipeline stepped at the loop rate; the status of every step."""
    pipeline = Pipeline(CONFIG)
    statuses = []
    next_step = frames[0].t_ns
    for frame in frames:
        while next_step < frame.t_ns:
            statuses.append(pipeline.step(next_step))
            next_step += PERIOD_NS
        pipeline.receive(frame.t_ns, frame.arbitration_id, frame.is_extended_id, frame.data)
    return pipeline, statuses


def imu_frame(t_ns: int, counter: int, yaw_rate_degps: float) -> Frame:
    """An IMU frame another sender would put on the bus, correctly protected."""
    values = {signal.name: 0 for signal in IMU.signals} | {"YAW_RATE": yaw_rate_degps}
    data = bytearray(IMU.encode(values, strict=False))
    protect(message_e2e(message_layout(IMU)), data, counter)
    return Frame(t_ns, IMU.frame_id, False, bytes(data), False, False, False, "can0")


def test_clean_traffic_raises_no_integrity_flag():
    pipeline, statuses = run(DRIVE)
    assert pipeline.decoder.integrity_rejections == 0
    assert not any(status & Status.INPUT_INTEGRITY for status in statuses)


def test_a_second_sender_on_an_input_id_is_detected_and_flagged():
    # from 2 s on, a second IMU with its own alive counter, half a cycle after the real one
    start = DRIVE[0].t_ns + 2 * 10**9
    spoofed = [imu_frame(f.t_ns + 5_000_000, 7 + k, 40.0)
               for k, f in enumerate(f for f in DRIVE
                                     if f.arbitration_id == IMU.frame_id and f.t_ns > start)]
    pipeline, statuses = run(sorted(DRIVE + spoofed, key=lambda f: f.t_ns))
    steps_before = (start - DRIVE[0].t_ns) // PERIOD_NS
    assert not any(s & Status.INPUT_INTEGRITY for s in statuses[: steps_before - 10])
    flagged = [s & Status.INPUT_INTEGRITY for s in statuses[steps_before + 10 :]]
    assert all(flagged)
    assert pipeline.decoder.counts["counter"] > len(spoofed) // 2
    # and the output frames carry the flag to the consumers
    assert pipeline.status & Status.INPUT_INTEGRITY


def test_frames_with_a_wrong_crc_are_rejected_and_flagged():
    corrupted = [f._replace(data=bytes([f.data[0] ^ 0x5A, *f.data[1:]]))
                 if f.arbitration_id == IMU.frame_id and k % 7 == 0 else f
                 for k, f in enumerate(DRIVE)]
    pipeline, statuses = run(corrupted)
    assert pipeline.decoder.counts["crc"] > 0
    assert sum(bool(s & Status.INPUT_INTEGRITY) for s in statuses) > len(statuses) // 2


def test_replayed_frames_are_rejected_by_their_counters():
    imu = [f for f in DRIVE if f.arbitration_id == IMU.frame_id]
    replayed = [f._replace(t_ns=f.t_ns + 2_500_000) for f in imu[100:150]]  # recorded, resent
    pipeline, _ = run(sorted(DRIVE + replayed, key=lambda f: f.t_ns))
    assert pipeline.decoder.counts["counter"] >= len(replayed) * 0.9
