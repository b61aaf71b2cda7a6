"""``mu-can check-config``: validate a configuration and print what will be decoded and sent."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mu_can.config import Config
    from mu_can.decoding.bindings import SignalBinding
    from mu_can.decoding.decoder import ResolvedBinding

# By the name of each mu_can.decoding.units.Quantity: building the parser must not import the
# units module, which loads numba through the vehicle parameters.
_SI_UNIT = {
    "WHEEL_SPEED": "m/s",
    "SPEED": "m/s",
    "ANGLE": "rad",
    "ANGULAR_RATE": "rad/s",
    "ACCELERATION": "m/s^2",
}

_BUS_VALUE_CHARS = 80

_FORMS = {
    "exact": "exact tyre model",
    "normalised": "normalised tyre model",
    "auto": "exact and normalised tyre models weighed by the data (auto)",
}


def add_subparser(subparsers: Any) -> None:
    """Register ``check-config`` with the ``mu-can`` sub-command parsers."""
    parser = subparsers.add_parser(
        "check-config",
        help="validate a config against its DBC files; print what will be decoded and sent",
        description="Validate a configuration against its DBC files and print what will be "
        "decoded and sent. Exit status 2 lists every problem, one line each. With --log, "
        "also decode the recorded traffic and print each bound signal's frame rate, range "
        "and sign verdict; exit status 1 if a sign looks flipped or two wheels swapped (the "
        "fix is printed), or if the log holds no bound frame.",
    )
    parser.add_argument(
        "--config",
        metavar="FILE",
        help="the YAML configuration (default: the packaged one, for the project's dbc/)",
    )
    parser.add_argument(
        "--log",
        action="append",
        default=[],
        metavar="LOG",
        help="a recorded drive of the car (candump -l .log or any format python-can reads) "
        "to check the bindings' signs against; may be repeated (one recording, in order)",
    )
    parser.set_defaults(func=_check_config)


def _check_config(args: argparse.Namespace) -> int:
    """Load the configuration (raising ConfigError on problems) and print its summary, and
    with ``--log`` what the recorded traffic says of the bindings (1 on a finding)."""
    from mu_can.config import load_config

    config = load_config(args.config)
    print(describe(config))
    if not args.log:
        return 0
    from mu_can.diagnosis.report import log_report

    text, found = log_report(config, args.log)
    print(text)
    return 1 if found else 0


def describe(config: Config) -> str:
    """Return the human-readable summary of a valid configuration, as ``check-config`` prints."""
    decoder = config.make_decoder()
    v = config.vehicle
    lines = [
        f"config: {config.path}",
        "dbc: " + ", ".join(str(p) for p in config.dbc_paths) + " (+ the mu_can output DBC)",
        "bus: "
        + (
            ", ".join(f"{k}={_bus_value(val)}" for k, val in config.bus.items())
            or "python-can's own configuration"
        ),
        f"estimator: {config.estimator.method} filter, {_FORMS[config.estimator.model]}, "
        f"{config.rate_hz:g} Hz; {v.mass_kg:g} kg, {v.driven_axle}-wheel drive",
        "tyre: " + ("tabulated force curves" if config.tyre.has_curves else "Dugoff's curve")
        + f", load sensitivity {config.tyre.longitudinal_load_sensitivity:g} / "
        f"{config.tyre.cornering_load_sensitivity:g}, rolling resistance "
        f"{config.tyre.rolling_resistance_coefficient:g}; stiffness prior "
        f"{config.tyre.longitudinal_stiffness_per_load:g} / "
        f"{config.tyre.cornering_stiffness_per_load:g} per load "
        + (f"+-{config.tyre.stiffness_prior_std:.0%}, learnt per axle"
           if config.tyre.stiffness_prior_std > 0 else "as configured")
        + f"; roll share front "
        f"{v.front_roll_share:.2f}, drag area {v.drag_area_m2:g} m^2",
        f"e2e checks: crc {'on' if config.e2e.check_crc else 'off'}, counter "
        f"{'on' if config.e2e.check_counter else 'off'} "
        f"(max delta {config.e2e.max_delta_counter})",
        "",
        "decoded:",
        *_table(
            (
                "input",
                "message",
                "frame ID",
                "signal",
                "DBC unit",
                "unit -> SI",
                "gain",
                "factor",
                "timeout",
                "E2E",
            ),
            [_input_row(config, entry) for entry in decoder.resolved],
        ),
        "",
    ]
    if config.output.enabled:
        send_rows = [_output_row(config, name) for name in config.output.messages]
        lines += ["sent:", *_table(("message", "frame ID", "cycle", "E2E"), send_rows)]
    else:
        lines.append("sent: nothing (output.enabled: false)")
    lines += [f"warning: {w}" for w in decoder.warnings]
    lines += [f"warning: {w}" for w in _status_warning(config)]
    lines += [f"warning: {w}" for w in _timeout_warnings(config, decoder.resolved)]
    if config.estimator.method == "ekf" and not config.tyre.has_curves:
        lines.append(
            "warning: filter.method ekf on Dugoff's curve (no tyre curves): its Jacobian "
            "vanishes while the estimate puts every tyre in the linear range, and nothing "
            "is learnt there; configure tyre.longitudinal_curve and lateral_curve, or use ckf"
        )
    return "\n".join(lines)


def _status_warning(config: Config) -> list[str]:
    """The warning for estimates sent without the status message that qualifies them."""
    from mu_can.encoding.encoder import STATUS_MESSAGE

    if not config.output.enabled or STATUS_MESSAGE in config.output.messages:
        return []
    return [
        f"output.messages leaves out {STATUS_MESSAGE}: a consumer sees the estimates "
        "without the status bits that say why one is invalid (stale, warming up, integrity, "
        "implausible, relearning) or which wheels are not excited"
    ]


def _timeout_warnings(config: Config, resolved: Sequence[ResolvedBinding]) -> list[str]:
    """Name the inputs whose timeout expires between two of their frames: always stale."""
    warnings = []
    for entry in resolved:
        binding = entry.binding
        cycle_ms = config.database.get_message_by_name(binding.message).cycle_time
        if cycle_ms and entry.timeout_s * 1000 < cycle_ms:
            warnings.append(
                f"signals.{_config_key(binding)}.timeout_s: {entry.timeout_s * 1000:g} ms is "
                f"shorter than {binding.message}'s cycle time of {cycle_ms:g} ms in the DBC: "
                "the input goes stale between its frames"
            )
    return warnings


def _bus_value(value: object) -> str:
    """Format a ``bus:`` value as written, bounded in length (and in depth, for aliases)."""
    if isinstance(value, str) and len(value) <= _BUS_VALUE_CHARS:
        return value
    from mu_can.config.checks import shown

    return shown(value)


def _input_row(config: Config, entry: ResolvedBinding) -> Sequence[str]:
    """One line of the ``decoded`` table."""
    from mu_can.decoding.units import SLOT_QUANTITY, canonical_unit

    binding = entry.binding
    dbc_signal = config.database.get_message_by_name(binding.message).get_signal_by_name(
        binding.signal
    )
    unit = canonical_unit(binding.unit) or binding.unit
    conversion = entry.gain / binding.factor
    steering = f" / {config.vehicle.steering_ratio:g}" if binding.steering_wheel else ""
    return (
        _config_key(binding),
        binding.message,
        _format_id(entry.frame_id, entry.is_extended_id),
        binding.signal,
        dbc_signal.unit or "-",
        f"{unit} -> {_SI_UNIT[SLOT_QUANTITY[binding.slot].name]}{steering}",
        f"{conversion:.6g}",
        f"{binding.factor:g}",
        f"{entry.timeout_s * 1000:g} ms",
        str(entry.e2e_profile),
    )


def _config_key(binding: SignalBinding) -> str:
    """Return the ``signals:`` key of a binding: its slot's name, or the steering-wheel key."""
    return "steering_wheel_angle" if binding.steering_wheel else binding.slot.name.lower()


def _output_row(config: Config, name: str) -> Sequence[str]:
    """One line of the ``sent`` table."""
    from mu_can.decoding import e2e

    message = config.database.get_message_by_name(name)
    protection = e2e.message_e2e(message)
    if protection.profile is e2e.E2EProfile.P01:
        detail = f"P01 data ID 0x{protection.data_id:04X}"
    elif protection.profile is e2e.E2EProfile.P02:
        detail = f"P02 data ID list {protection.data_id_list.hex().upper()}"
    else:
        detail = "NONE"
    return (
        name,
        _format_id(message.frame_id, message.is_extended_frame),
        f"{message.cycle_time:g} ms" if message.cycle_time else "-",
        detail,
    )


def _format_id(frame_id: int, extended: bool) -> str:
    """Format a frame ID with its format as the DBC defines it, e.g. ``0x1A0 std``."""
    return f"0x{frame_id:08X} ext" if extended else f"0x{frame_id:03X} std"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """Format rows as left-aligned columns under a header, indented by two spaces."""
    widths = [max(len(r[i]) for r in (header, *rows)) for i in range(len(header))]
    return [
        "  " + "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
        for row in (header, *rows)
    ]
