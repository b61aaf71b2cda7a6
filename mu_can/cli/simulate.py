"""``mu-can simulate``: bench traffic from the simulator into a log file or onto a bus."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from mu_can.cli.interrupt import Interrupted, interruptible, raise_if_interrupted
from mu_can.cli.scenario_options import (
    add_scenario_options,
    bench_model,
    check_scenario_options,
    road_profile,
    sensor_profile,
)
from mu_can.errors import UsageError

if TYPE_CHECKING:
    from mu_can.simulation.bench import Simulation


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``simulate``."""
    parser = subparsers.add_parser(
        "simulate",
        help="generate vehicle traffic from the bench simulator",
        description=(
            "Simulate the reference sedan (Magic Formula tyres, not the estimator's tyre "
            "model) through a scenario and send what its ECUs would: into a log file (with "
            "the ground truth beside it as <stem>.truth.csv), or onto a python-can bus in "
            "real time."
        ),
        add_help=False,  # add_scenario_options adds -h, listing the scenarios
    )
    add_scenario_options(parser, None)
    parser.add_argument("--out", type=Path, metavar="LOG",
                        help="log file: .log (candump -l) or any suffix python-can writes "
                             "(.asc, .blf, .csv, .trc)")
    parser.add_argument("--bus", metavar="INTERFACE:CHANNEL",
                        help="send onto this python-can bus in real time, e.g. virtual:bench")
    parser.add_argument("--fault", action="append", default=[], metavar="KIND:TARGET:START",
                        help="KIND:TARGET:START[:END[:VALUE]] with KIND dropout (TARGET a "
                             "message), stuck or bias_step (TARGET a signal, VALUE in its DBC "
                             "unit); times in s; may be repeated")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Simulate ``args.scenario``; write the log and truth, and/or send onto the bus.

    SIGINT and SIGTERM stop it with :class:`Interrupted`, the files left as they were.
    """
    with interruptible():
        try:
            return _run(args)
        except Interrupted as stop:
            stop.progress = stop.progress or "while simulating"
            raise


def _run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: building the parser must not load numba.
    from mu_can.simulation.bench import simulate
    from mu_can.simulation.output import send_realtime
    from mu_can.simulation.sensors import Fault
    from mu_can.simulation.tyre import FrictionScaling

    check_scenario_options(args)
    if args.out is None and args.bus is None:
        raise UsageError("give --out LOG and/or --bus INTERFACE:CHANNEL")
    bus_spec = _bus_spec(args.bus) if args.bus is not None else None
    if args.out is not None:
        _check_log_suffix(args.out)
    try:
        faults = [Fault.parse(text) for text in args.fault]
    except ValueError as error:
        raise UsageError(f"--fault: {error}") from None
    try:
        simulation = simulate(args.scenario, args.duration,
                              FrictionScaling.from_name(args.friction_scaling), args.seed, faults,
                              model=bench_model(args), road=road_profile(args),
                              profile=sensor_profile(args))
    except ValueError as error:
        raise UsageError(str(error)) from None
    raise_if_interrupted()
    if args.out is not None:
        _write_outputs(args.out, simulation)
    if bus_spec is not None:
        import can

        interface, channel = bus_spec
        with can.Bus(interface=interface, channel=channel) as bus:
            try:
                sent = send_realtime(bus, simulation.frames)
            except Interrupted as stop:
                stop.progress = f"while sending onto {args.bus}"
                raise
        print(f"{args.bus}: {sent} frames sent", file=sys.stderr)
    return 0


def _write_outputs(out: Path, simulation: Simulation) -> None:
    """Write the log ``out`` and its truth table, both put in place only once both are whole."""
    from mu_can.busio.atomic import AtomicOutputs, naming_errors
    from mu_can.simulation.output import write_log
    from mu_can.simulation.truth import truth_path, write_truth

    truth = truth_path(out)
    try:
        with AtomicOutputs() as outputs:
            log_file = outputs.path(out)
            truth_stream = outputs.open_text(truth)
            with naming_errors(out):
                count = write_log(log_file, simulation.frames)
            rows = write_truth(truth_stream, simulation.drive, simulation.settings.start_ns)
            raise_if_interrupted()
            outputs.commit()
    except Interrupted as stop:
        stop.progress = f"while writing {out} ({out} and {truth} left as they were)"
        raise
    print(f"{out}: {count} frames; {truth}: {rows} rows", file=sys.stderr)


def _bus_spec(text: str) -> tuple[str, str]:
    """Split ``INTERFACE:CHANNEL``; UsageError if either part is missing."""
    interface, _, channel = text.partition(":")
    if not interface or not channel:
        raise UsageError(f"--bus {text}: expected INTERFACE:CHANNEL, e.g. virtual:bench")
    return interface, channel


def _check_log_suffix(path: Path) -> None:
    """UsageError unless python-can (or our candump writer) writes logs of this suffix."""
    from can.io.logger import MESSAGE_WRITERS

    # Compressed logs (.log.gz ...) are outside the bench: its logs are small and plain.
    known = {".log", *MESSAGE_WRITERS}
    suffix = path.suffix.lower()
    if suffix not in known:
        raise UsageError(f"--out {path}: unknown log format {suffix or '(no suffix)'}; "
                         f"use one of {', '.join(sorted(known))}")
