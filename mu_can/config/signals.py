"""Check the ``signals:`` section and resolve it against the loaded DBC database.

Resolution is the decoder's own: each binding is tried alone in a :class:`SignalDecoder`, so
its problems are the decoder's words and can be placed at that binding's key
(``signals.yaw_rate.signal``); a last decoder of all bindings confirms they work together.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mu_can.config import schema
from mu_can.config.checks import (
    Problems,
    known_keys,
    mapping,
    number,
    shown,
    string,
    suggest,
    type_name,
)
from mu_can.decoding import units
from mu_can.decoding.bindings import CONFIG_KEYS, SignalBinding
from mu_can.decoding.decoder import SignalDecoder
from mu_can.decoding.e2e import E2ESettings, message_e2e
from mu_can.decoding.errors import BindingError, E2EConfigError
from mu_can.decoding.layout import Layout, MessageLayout

# Lets the bindings resolve while the vehicle section has its own problems: the gains then
# are wrong, but the load fails anyway and every signal problem is still reported.
_PLACEHOLDER_RADIUS_M = 0.3
_PLACEHOLDER_RATIO = 15.0


@dataclass(frozen=True)
class SignalEntry:
    """One ``signals:`` entry as written, type-checked but not yet resolved."""

    key: str
    message: str
    signal: str
    unit: str | None
    factor: float
    timeout_s: float | None


def entries(
    value: object, problems: Problems, *, need_lateral_velocity: bool
) -> tuple[list[SignalEntry], bool]:
    """Return the well-formed ``signals:`` entries, and whether the section is complete.

    The well-formed entries are returned even when others are not, so that they are resolved
    against the DBC and every problem is found in one pass.

    Parameters
    ----------
    need_lateral_velocity
        The filter does not estimate v_y, so ``lateral_velocity`` must be bound.
    """
    section = mapping(value, "signals", problems)
    if section is None:
        return [], False
    ok = True
    result = []
    for key, item in section.items():
        if key not in CONFIG_KEYS:
            problems.add(f"signals.{key}", f"unknown signal key{suggest(key, CONFIG_KEYS)}")
            ok = False
            continue
        entry = _entry(key, item, problems)
        ok = ok and entry is not None
        if entry is not None:
            result.append(entry)
    for key in schema.REQUIRED_SIGNALS:
        if key not in section:
            problems.add(f"signals.{key}", "is required")
            ok = False
    steering = [k for k in schema.STEERING_KEYS if k in section]
    if len(steering) != 1:
        either = " or ".join(schema.STEERING_KEYS)
        problems.add(
            f"signals.{steering[-1]}" if steering else "signals",
            f"give exactly one of {either}" + (", not both" if steering else ""),
        )
        ok = False
    if need_lateral_velocity and "lateral_velocity" not in section:
        problems.add(
            "signals.lateral_velocity",
            "is required with filter.estimate_lateral_velocity: false",
        )
        ok = False
    return result, ok


def _entry(key: str, value: object, problems: Problems) -> SignalEntry | None:
    """Return one entry ``{message, signal, unit, factor, timeout_s}``, type-checked."""
    where = f"signals.{key}"
    item = mapping(value, where, problems)
    if item is None:
        return None
    known_keys(item, schema.SIGNAL_KEYS, where, problems, required=schema.REQUIRED_SIGNAL_KEYS)
    message = string(item["message"], f"{where}.message", problems) if "message" in item else None
    signal = string(item["signal"], f"{where}.signal", problems) if "signal" in item else None
    unit = string(item["unit"], f"{where}.unit", problems) if "unit" in item else None
    factor = _factor(item.get("factor", 1.0), f"{where}.factor", problems)
    timeout_s = None
    if item.get("timeout_s") is not None:
        timeout_s = number(item["timeout_s"], f"{where}.timeout_s", schema.TIMEOUT_S, problems)
        if timeout_s is None:
            return None
    if message is None or signal is None or factor is None or ("unit" in item and unit is None):
        return None
    return SignalEntry(key, message, signal, unit, factor, timeout_s)


def _factor(value: object, key: str, problems: Problems) -> float | None:
    """Return a factor: a finite number, non-zero, negative to flip a sign convention."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        problems.add(key, f"must be a number (e.g. -1 to flip the sign), not {type_name(value)}")
        return None
    spec = schema.FACTOR_ABS
    if not spec.low <= abs(value) <= spec.high:  # also false for NaN
        problems.add(key, f"must have a magnitude of {spec.describe()}, not {shown(value)}")
        return None
    return float(value)


def resolve(
    found: list[SignalEntry],
    database: Layout,
    e2e: E2ESettings,
    problems: Problems,
    *,
    complete: bool,
    wheel_radius_m: float | None,
    steering_ratio: float | None,
) -> tuple[SignalBinding, ...] | None:
    """Resolve the entries against the database; return the bindings, or None on problems.

    Parameters
    ----------
    complete
        The section had no problems of its own: the bindings are checked together too.
    wheel_radius_m, steering_ratio
        From the vehicle section [m], [-]; None where that is invalid (placeholders are used,
        so signal problems are still found).
    """
    radius_m = wheel_radius_m if wheel_radius_m is not None else _PLACEHOLDER_RADIUS_M
    ratio = steering_ratio if steering_ratio is not None else _PLACEHOLDER_RATIO
    reported_messages: set[str] = set()
    bindings = []
    ok = True
    for entry in found:
        binding = _binding(entry, database, problems)
        if binding is None:
            ok = False
            continue
        try:
            SignalDecoder(
                database, [binding], wheel_radius_m=radius_m, steering_ratio=ratio, e2e=e2e
            )
        except BindingError as error:
            for text in error.problems:
                key, message, of_message = _place(text, entry, binding, database)
                if of_message:
                    # check_overrides reports on overridden messages; the DBC's declaration
                    # is reported once, not once per signal bound in the message.
                    if binding.message in e2e.overrides or binding.message in reported_messages:
                        continue
                    reported_messages.add(binding.message)
                problems.add(key, message)
            ok = False
            continue
        bindings.append(binding)
    if not (ok and complete):
        return None
    try:
        SignalDecoder(database, bindings, wheel_radius_m=radius_m, steering_ratio=ratio, e2e=e2e)
    except BindingError as error:
        for text in error.problems:
            problems.add("signals", text)
        return None
    return tuple(bindings)


def _binding(entry: SignalEntry, database: Layout, problems: Problems) -> SignalBinding | None:
    """Build the binding; a missing unit is taken from the DBC signal where mu_can knows it."""
    unit = entry.unit
    if unit is None:
        dbc_signal = _dbc_signal(database, entry.message, entry.signal)
        slot = CONFIG_KEYS[entry.key][0]
        if dbc_signal is None:
            # The decoder reports the missing message or signal; any unit lets it get there.
            unit = units.accepted_units(slot)[0]
        else:
            unit = units.canonical_unit(dbc_signal.unit or "")
            if unit is None:
                problems.add(
                    f"signals.{entry.key}.unit",
                    f"is required: the DBC's unit {dbc_signal.unit or ''!r} of "
                    f"{entry.message}.{entry.signal} is not one mu_can knows (accepted: "
                    f"{', '.join(units.accepted_units(slot))})",
                )
                return None
    return SignalBinding.from_config(
        entry.key,
        message=entry.message,
        signal=entry.signal,
        unit=unit,
        factor=entry.factor,
        timeout_s=entry.timeout_s,
    )


def _dbc_signal(database: Layout, message: str, signal: str) -> Any:
    """Return the DBC signal, or None if the message or signal does not exist."""
    try:
        return database.get_message_by_name(message).get_signal_by_name(signal)
    except KeyError:
        return None


def _place(
    text: str, entry: SignalEntry, binding: SignalBinding, database: Layout
) -> tuple[str, str, bool]:
    """Place a decoder problem of one binding: return its key path, message, and whether it
    concerns the DBC message as a whole (its multiplexing or E2E declaration).

    The decoder checks in this order and stops at the first failure of a binding: message,
    signal, (multiplexing, E2E declaration), unit; factor and timeout were checked here.
    """
    where = f"signals.{entry.key}"
    try:
        message: MessageLayout = database.get_message_by_name(binding.message)
    except KeyError:
        return f"{where}.message", text, False
    if binding.signal not in {s.name for s in message.signals}:
        return f"{where}.signal", text, False
    prefix = f"{binding.message}.{binding.signal}: "
    if text.startswith(prefix) and "unit" in text:
        detail = text.removeprefix(prefix).removeprefix(f"{binding.slot.name.lower()}: ")
        return f"{where}.unit", detail, False
    return f"{where}.message", text, True


def check_overrides(e2e: E2ESettings, database: Layout, problems: Problems) -> None:
    """Record overrides naming no message, an output message, or one without an E2E header."""
    for name, config in e2e.overrides.items():
        key = f"e2e.overrides.{name}"
        if name in schema.OUTPUT_MESSAGES:
            problems.add(key, "is an output message; its protection is set in the output DBC")
            continue
        try:
            message = database.get_message_by_name(name)
        except KeyError:
            names = [m.name for m in database.messages if m.name not in schema.OUTPUT_MESSAGES]
            problems.add(key, f"no message {name} in the database{suggest(name, names)}")
            continue
        try:
            message_e2e(message, {name: config})
        except E2EConfigError as error:
            problems.add(key, str(error))
