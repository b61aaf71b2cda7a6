"""The reference vehicle's CAN traffic: DBC encoding, cycle times, counters and E2E CRCs.

Each message goes out at its DBC ``GenMsgCycleTime`` (or the sensor profile's rate) from its
own phase, every frame shifted by a seeded jitter (the senders' task scheduling), carrying its
sender's alive counter and CRC from :func:`mu_can.decoding.e2e.protect`. The profile's random
frame loss and blackouts, like a dropout fault, suppress frames whose counter values the sender
has used all the same. cantools does the scaling and rounding (the quantisation);
values are first clipped to the signals' DBC ranges, as a sender saturates, since the raw
values beyond them mean "not available".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from cantools.database.can import Database, Message

from mu_can.busio import Frame
from mu_can.decoding import REFERENCE_DBC, load_database
from mu_can.decoding.database import message_layout
from mu_can.decoding.e2e import E2EProfile, header_signals, message_e2e, protect
from mu_can.decoding.layout import MessageLayout
from mu_can.simulation.drive import Drive
from mu_can.simulation.sensor_profile import SensorProfile
from mu_can.simulation.sensors import Fault, FaultKind, SensorModel, true_signals

EPOCH_NS = 1_700_000_000 * 10**9
"""Timestamp of the run's start [ns since 1970]: fixed, so that logs are reproducible."""

REFERENCE_MESSAGES = ("WHEEL_SPEEDS", "STEERING", "IMU", "VEHICLE_SPEED")
"""The reference vehicle's messages the bench sends."""

_JITTER_STREAM = 3
_LOSS_STREAM = 4


@dataclass(frozen=True)
class TrafficSettings:
    """How frames are timed and labelled.

    Parameters
    ----------
    start_ns
        Timestamp of the run's start [ns].
    jitter_s
        Largest deviation of a frame from its nominal send time [s]; below half the shortest
        cycle, so frames of one message stay in order.
    channel
        Interface name on every frame.
    messages
        Names of the messages to send.
    """

    start_ns: int = EPOCH_NS
    jitter_s: float = 0.0003
    channel: str = "can0"
    messages: Sequence[str] = REFERENCE_MESSAGES


def send_times_ns(message: Message, duration_ns: int, phase_ns: int, jitter_ns: int,
                  rng: np.random.Generator, rate_hz: float | None = None) -> np.ndarray:
    """Return a message's send times from the run's start [ns], before ``duration_ns``, at
    ``rate_hz`` [Hz] if given, else at its DBC cycle time.

    Raises
    ------
    ValueError
        The message has no ``GenMsgCycleTime`` and no rate is given, or the jitter is not
        below half of the cycle.
    """
    if rate_hz is not None:
        cycle_ns = round(1e9 / rate_hz)
    elif not message.cycle_time:
        raise ValueError(f"message {message.name} has no GenMsgCycleTime: cannot schedule it")
    else:
        cycle_ns = int(message.cycle_time) * 1_000_000
    if not 0 <= 2 * jitter_ns < cycle_ns:
        raise ValueError(f"jitter {jitter_ns} ns must be below half of {message.name}'s cycle")
    nominal = np.arange(phase_ns, duration_ns, cycle_ns, dtype=np.int64)
    # Whole microseconds, the resolution of a candump log, so that a log round-trips exactly.
    jitter_us = jitter_ns // 1000
    shifted: np.ndarray = nominal + 1000 * rng.integers(-jitter_us, jitter_us + 1,
                                                        size=nominal.size)
    return np.clip(shifted, 0, duration_ns - 1, out=shifted)


def reference_database() -> Database:
    """Return the reference vehicle's database (``dbc/reference_vehicle.dbc`` and outputs)."""
    return load_database([REFERENCE_DBC])


def encode_traffic(drive: Drive, sensors: SensorModel, settings: TrafficSettings | None = None,
                   database: Database | None = None,
                   faults: Sequence[Fault] = ()) -> list[Frame]:
    """Return the frames the reference vehicle's ECUs send during ``drive``, in time order.

    Parameters
    ----------
    drive
        The ground truth.
    sensors
        Noise, bias, stuck and bias-step faults.
    settings
        Timing and channel (default :class:`TrafficSettings`).
    database
        Where the messages are defined (default :func:`reference_database`).
    faults
        Dropout faults (other kinds are the sensors').

    Raises
    ------
    KeyError
        A message in ``settings.messages`` is not in the database.
    ValueError
        A message cannot be scheduled (see :func:`send_times_ns`).
    """
    settings = settings or TrafficSettings()
    database = database or reference_database()
    messages = [database.get_message_by_name(name) for name in settings.messages]
    _check_faults(faults, messages)
    _check_faults(sensors.faults, messages)
    _check_profile(sensors.profile, messages)
    truth = true_signals(drive, sensors.profile)
    duration_ns = round(drive.n_steps * drive.step_s * 1e9)
    jitter_ns = round(settings.jitter_s * 1e9)
    streams: list[tuple[np.ndarray, list[Frame]]] = []
    for k, message in enumerate(messages):
        rng = np.random.default_rng([sensors.seed, message.frame_id, _JITTER_STREAM])
        # Distinct phases, as unsynchronised ECUs start at different instants.
        t_ns = send_times_ns(message, duration_ns, (k + 1) * 1_300_000, jitter_ns, rng,
                             sensors.profile.frame_rate_hz(message.name))
        dropped = _dropped(message.name, t_ns, faults) | _lost(message, t_ns, sensors)
        frames = _encode_message(message, t_ns, truth, drive.step_s, sensors, settings, dropped)
        streams.append((np.array([f.t_ns for f in frames], dtype=np.int64), frames))
    all_t = np.concatenate([t for t, _ in streams])
    all_frames = [f for _, frames in streams for f in frames]
    # A stable sort keeps the messages' order at equal timestamps, so the output is fixed.
    return [all_frames[i] for i in np.argsort(all_t, kind="stable")]


def _check_faults(faults: Sequence[Fault], messages: Sequence[Message]) -> None:
    """Raise ValueError for a fault whose target is not among the sent messages' signals."""
    message_names = {m.name for m in messages}
    signal_names = {s.name for m in messages for s in m.signals}
    for fault in faults:
        known = message_names if fault.kind is FaultKind.DROPOUT else signal_names
        if fault.target not in known:
            what = "message" if fault.kind is FaultKind.DROPOUT else "signal"
            raise ValueError(f"fault {fault.kind.value}: no {what} {fault.target!r} is sent; "
                             f"known: {', '.join(sorted(known))}")


def _check_profile(profile: SensorProfile, messages: Sequence[Message]) -> None:
    """Raise ValueError for a rate of a message or a flip of a signal that is not sent (the
    E2E counters and CRCs are the protocol's, not signals to flip)."""
    message_names = {m.name for m in messages}
    signal_names = {s.name for m in messages for s in m.signals
                    if s.name not in _header(message_layout(m))}
    for name, _ in profile.frame_rates_hz:
        if name not in message_names:
            raise ValueError(f"frame rate: no message {name!r} is sent; "
                             f"known: {', '.join(sorted(message_names))}")
    for name in profile.flipped:
        if name not in signal_names:
            raise ValueError(f"sign flip: no signal {name!r} is sent; "
                             f"known: {', '.join(sorted(signal_names))}")


def _lost(message: Message, t_ns: np.ndarray, sensors: SensorModel) -> np.ndarray:
    """Return which frames of ``message`` the profile's random loss and blackouts take."""
    profile = sensors.profile
    lost = np.zeros(t_ns.size, dtype=bool)
    if profile.frame_loss > 0.0:
        rng = np.random.default_rng([sensors.seed, message.frame_id, _LOSS_STREAM])
        lost |= rng.random(t_ns.size) < profile.frame_loss
    t_s = t_ns / 1e9
    for start_s, end_s in profile.blackouts_s:
        lost |= (t_s >= start_s) & (t_s < end_s)
    return lost


def _header(message: MessageLayout) -> tuple[str, ...]:
    """The E2E CRC and counter signals of ``message``; none if it is unprotected."""
    if message_e2e(message).profile is E2EProfile.NONE:
        return ()
    return header_signals(message)


def _dropped(name: str, t_ns: np.ndarray, faults: Sequence[Fault]) -> np.ndarray:
    """Return which frames of message ``name`` a dropout fault suppresses."""
    dropped = np.zeros(t_ns.size, dtype=bool)
    t_s = t_ns / 1e9
    for fault in faults:
        if fault.kind is FaultKind.DROPOUT and fault.target == name:
            dropped |= (t_s >= fault.start_s) & (t_s < fault.end_s)
    return dropped


def _encode_message(message: Message, t_ns: np.ndarray, truth: Mapping[str, np.ndarray],
                    step_s: float, sensors: SensorModel, settings: TrafficSettings,
                    dropped: np.ndarray) -> list[Frame]:
    """Encode one message at its send times ``t_ns`` [ns from the start]."""
    layout = message_layout(message)
    protection = message_e2e(layout)
    header = _header(layout)
    payload_signals = [s for s in message.signals if s.name not in header]
    names = [s.name for s in payload_signals]
    measured = sensors.measure(truth, step_s, message.frame_id, names, t_ns / 1e9)
    for signal in payload_signals:
        low = signal.minimum if signal.minimum is not None else -np.inf
        high = signal.maximum if signal.maximum is not None else np.inf
        np.clip(measured[signal.name], low, high, out=measured[signal.name])
    columns = [measured[name].tolist() for name in names]
    base = dict.fromkeys(header, 0)
    frames = []
    extended = message.is_extended_frame
    for i, t in enumerate(t_ns.tolist()):
        if dropped[i]:
            continue
        values = {**base, **{name: column[i] for name, column in zip(names, columns,
                                                                      strict=True)}}
        data = bytearray(message.encode(values, strict=False))
        if protection.profile is not E2EProfile.NONE:
            # The counter runs on through a dropout: the sender kept counting.
            protect(protection, data, i)
        frames.append(Frame(settings.start_ns + t, message.frame_id, extended, bytes(data),
                            False, False, False, settings.channel))
    return frames
