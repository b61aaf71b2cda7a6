"""What ``check-config --log`` prints: each bound signal's traffic, range and sign verdict."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from mu_can.config import Config
from mu_can.decoding.bindings import CONFIG_KEYS, SignalBinding
from mu_can.decoding.units import SLOT_QUANTITY, Quantity
from mu_can.diagnosis.recording import Recording, read_recording
from mu_can.diagnosis.signs import State, Verdict, check_signs
from mu_can.estimator.signals import Signal

_SI_UNIT = {
    Quantity.WHEEL_SPEED: "m/s",
    Quantity.SPEED: "m/s",
    Quantity.ANGLE: "rad",
    Quantity.ANGULAR_RATE: "rad/s",
    Quantity.ACCELERATION: "m/s^2",
}

_FLIPPED_SENSE = {
    Signal.ACCEL_X: "positive backward",
    Signal.ACCEL_Y: "positive to the right",
    Signal.YAW_RATE: "positive clockwise",
    Signal.ROAD_WHEEL_ANGLE: "positive to the right",
    Signal.SPEED: "negative forward",
    **{slot: "negative forward" for slot in (Signal.WHEEL_SPEED_FL, Signal.WHEEL_SPEED_FR,
                                             Signal.WHEEL_SPEED_RL, Signal.WHEEL_SPEED_RR)},
}
"""What a flipped signal's sign means, against ISO 8855 (:class:`Signal`)."""

FINDINGS = (State.FLIPPED, State.SATURATED, State.SWAPPED)
"""The verdicts that say the configuration is wrong for the recorded car."""


def log_report(config: Config, paths: Sequence[str | os.PathLike[str]]) -> tuple[str, bool]:
    """Decode the logs at ``paths`` with ``config`` and judge its bindings.

    Returns
    -------
    text
        One line of traffic and range and one of sign for each bound signal.
    found
        True if some sign looks flipped or some wheels swapped, or no bound frame was read.
    """
    recording = read_recording(config, paths)
    verdicts = check_signs(recording.signals, recording.dt_s, config.vehicle)
    lines = [f"log: {len(paths)} file(s), sampled at {config.rate_hz:g} Hz"]
    found = False
    for entry in config.make_decoder().resolved:
        binding = entry.binding
        lines.append(_traffic_line(config, recording, binding))
        verdict = verdicts[binding.slot]
        lines.append(_sign_line(binding, verdict))
        found |= verdict.state in FINDINGS
    if not any(t.frames for t in recording.traffic.values()):
        lines.append("error: not one bound frame in the log(s): the bindings are not this "
                     "car's, or the log is of another bus")
        found = True
    return "\n".join(lines), found


def config_key(binding: SignalBinding) -> str:
    """The ``signals:`` key a binding was configured under."""
    return next(key for key, value in CONFIG_KEYS.items()
                if value == (binding.slot, binding.steering_wheel))


def _traffic_line(config: Config, recording: Recording, binding: SignalBinding) -> str:
    """``signals.KEY: rate, losses, range``."""
    traffic = recording.traffic[binding.message]
    cycle_ms = config.database.get_message_by_name(binding.message).cycle_time
    if traffic.lost is None:
        losses = "no cycle time in the DBC"
    else:
        losses = f"{traffic.lost} lost against the DBC's {cycle_ms:g} ms cycle"
    values = recording.signals[:, binding.slot]
    values = values[np.isfinite(values)]
    unit = _SI_UNIT[SLOT_QUANTITY[binding.slot]]
    span = (f"range {values.min():.4g} .. {values.max():.4g} {unit}" if values.size
            else "no value")
    return (f"signals.{config_key(binding)}: {traffic.rate_hz:.1f} frames/s over "
            f"{traffic.duration_s:.0f} s ({losses}), {span}")


def _sign_line(binding: SignalBinding, verdict: Verdict) -> str:
    """``signals.KEY: sign: ok (...)``, or the finding with its fix."""
    key = config_key(binding)
    if verdict.state is State.FLIPPED:
        return (f"signals.{key}: looks flipped, {_FLIPPED_SENSE[binding.slot]} "
                f"({verdict.evidence}): set factor: {-binding.factor:g}")
    if verdict.state is State.SATURATED:
        return (f"signals.{key}: reads 0 while the car moves ({verdict.evidence}): looks "
                "flipped at a sender that saturates a sign its field cannot carry, or dead: "
                f"make the DBC signal {binding.signal} signed and set factor: "
                f"{-binding.factor:g}, or bind the live signal")
    if verdict.state is State.SWAPPED:
        partner = next(k for k, (slot, _) in CONFIG_KEYS.items() if slot == verdict.partner)
        return (f"signals.{key}: looks swapped with {partner} ({verdict.evidence}): "
                "exchange their message and signal")
    if verdict.state is State.TOO_LITTLE:
        return f"signals.{key}: sign: {verdict.evidence}"
    return f"signals.{key}: sign: {verdict.state.value} ({verdict.evidence})"
