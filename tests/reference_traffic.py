"""CAN traffic of the reference vehicle (``dbc/reference_vehicle.dbc``) for pipeline tests.

The signals come from :mod:`tests.own_model_drive`, on the default configuration's car and tyre
(what ``mu-can replay`` without ``--config`` assumes); each message is encoded with cantools at
its DBC cycle time, with alive counter and E2E CRC, its own phase offset, and optionally
traffic on IDs the configuration does not use, as on a real bus.
"""

from __future__ import annotations

import math
import random

import numpy as np

from mu_can.busio import Frame
from mu_can.config import load_config
from mu_can.decoding import REFERENCE_DBC, load_database
from mu_can.decoding.database import message_layout
from mu_can.decoding.e2e import message_e2e, protect
from mu_can.estimator.signals import Signal
from tests.own_model_drive import Profile, drive

MPS_TO_KPH = 3.6


def _physical(signals: np.ndarray, steering_ratio: float) -> dict[str, dict[str, float]]:
    """Message name -> signal values in the DBC's units."""
    return {
        "WHEEL_SPEEDS": {
            f"WHEEL_SPEED_{w}": signals[Signal.WHEEL_SPEED_FL + i] * MPS_TO_KPH
            for i, w in enumerate(("FL", "FR", "RL", "RR"))
        },
        "STEERING": {
            "STEER_ANGLE": math.degrees(signals[Signal.ROAD_WHEEL_ANGLE] * steering_ratio)
        },
        "IMU": {
            "YAW_RATE": math.degrees(signals[Signal.YAW_RATE]),
            "ACCEL_X": signals[Signal.ACCEL_X],
            "ACCEL_Y": signals[Signal.ACCEL_Y],
        },
    }


def reference_frames(
    mu: np.ndarray,
    duration_s: float,
    steer: Profile,
    *,
    start_ns: int = 1_700_000_000 * 10**9,
    other_ids: int = 0,
    seed: int = 0,
    **drive_kwargs: object,
) -> list[Frame]:
    """Frames of a drive, in time order, on the reference DBC's messages."""
    db = load_database([REFERENCE_DBC])
    config = load_config(None)
    drive_kwargs = {"vehicle": config.vehicle, "tyre": config.tyre, **drive_kwargs}
    vehicle = config.vehicle
    rng = random.Random(seed)
    messages = {name: db.get_message_by_name(name) for name in ("WHEEL_SPEEDS", "STEERING", "IMU")}
    protection = {name: message_e2e(message_layout(m)) for name, m in messages.items()}
    counters = dict.fromkeys(messages, 0)
    phase_ns = {name: (k + 1) * 1_300_000 for k, name in enumerate(messages)}
    frames: list[Frame] = []
    for t_ns, signals, _ in drive(mu, duration_s, steer, **drive_kwargs):  # type: ignore[arg-type]
        values = _physical(signals, vehicle.steering_ratio)
        for name, message in messages.items():
            # signals the estimator does not read (steering rate, ...) are sent as 0
            defaults = {signal.name: 0 for signal in message.signals}
            data = bytearray(message.encode({**defaults, **values[name]}, strict=False))
            protect(protection[name], data, counters[name])
            counters[name] += 1
            frames.append(Frame(start_ns + t_ns + phase_ns[name], message.frame_id, False,
                                bytes(data), False, False, False, "can0"))
        for k in range(other_ids):
            if rng.random() < 0.5:
                payload = bytes(rng.getrandbits(8) for _ in range(8))
                frames.append(Frame(start_ns + t_ns + 100_000 * k, 0x300 + k, k % 5 == 4,
                                    payload, False, False, False, "can0"))
    frames.sort(key=lambda f: f.t_ns)
    return frames
