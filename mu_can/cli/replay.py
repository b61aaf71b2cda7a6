"""``mu-can replay``: recorded traffic through the daemon's pipeline, on the log's clock."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, TextIO, cast

from mu_can.cli.interrupt import Interrupted, interruptible, raise_if_interrupted
from mu_can.errors import UsageError

if TYPE_CHECKING:
    from mu_can.busio import Frame
    from mu_can.loop.replay import Pacer, Replayer, ReplaySummary

TABLE_SUFFIX = ".csv"
FRAMES_SUFFIX = ".log"


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``replay``."""
    parser = subparsers.add_parser(
        "replay",
        help="feed recorded CAN traffic through the estimator",
        description=(
            "Feed recorded traffic through the same pipeline as 'run', clocked by the log's "
            "timestamps. Several logs are one recording in the order given (a drive that "
            "candump split across files). Without --out the estimate table goes to stdout; "
            "the summary always goes to stderr."
        ),
    )
    parser.add_argument("logs", nargs="+", type=Path, metavar="LOG",
                        help="candump -l .log, or any format python-can reads (.asc, .blf, ...)")
    parser.add_argument("--config", type=Path, help="configuration (default: the packaged one)")
    parser.add_argument(
        "--out", action="append", type=Path, default=[], metavar="FILE",
        help="x.csv: the estimate table; x.log: the output frames as a candump log "
             "(may be given twice, once each)",
    )
    parser.add_argument("--realtime", action="store_true",
                        help="pace the replay at the log's own speed")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Replay ``args.logs``; print the summary and any warnings to stderr.

    The outputs appear only once the replay has ended well; 1 without them if not one
    configured frame was read.
    """
    # Imported here, not at the top: building the parser must not load numba and cantools.
    from mu_can.busio import CandumpWriter, open_log
    from mu_can.busio.atomic import AtomicOutputs
    from mu_can.config import load_config
    from mu_can.kernel_cache import compile_kernels, compile_notice
    from mu_can.loop.estimate_table import EstimateTableWriter
    from mu_can.loop.pipeline import Pipeline
    from mu_can.loop.replay import Replayer

    table_path, frames_path = _outputs(args.out)
    _refuse_overwriting_inputs([p for p in (table_path, frames_path) if p is not None],
                               args.logs)
    if table_path is None and sys.stdout is None:
        raise UsageError("stdout is closed: give --out FILE.csv for the estimate table")
    replayer: Replayer | None = None
    with interruptible(), AtomicOutputs() as outputs:
        try:
            table_stream = (_stdout() if table_path is None
                            else outputs.open_text(table_path))
            frames_stream = None if frames_path is None else outputs.open_text(frames_path)
            with compile_notice() as compiling:
                config = load_config(args.config)
                if compiling:
                    compile_kernels([config], simulator=False)
            pipeline = Pipeline(config)
            sink = None
            if frames_stream is not None:
                channel = str(config.bus.get("channel", "can0"))
                sink = CandumpWriter(frames_stream, channel=channel).write
            pacer = _realtime_pacer() if args.realtime else None
            replayer = Replayer(pipeline, EstimateTableWriter(table_stream), sink, pacer)
            for path in args.logs:
                frames, log = open_log(path, wanted_ids=pipeline.decoder.frame_keys)
                replayer.feed(_with_progress(frames, path), log)
                raise_if_interrupted()
            summary = replayer.finish()
            table_stream.flush()
        except Interrupted as stop:
            steps = 0 if replayer is None else replayer.pipeline.steps
            stop.progress = f"after {steps} steps"
            raise
        if not _report(summary, [p for p in (table_path, frames_path) if p is not None]):
            return 1
        raise_if_interrupted()
        outputs.commit()
    return 0


def _report(summary: ReplaySummary, outputs: list[Path]) -> bool:
    """Print the summary and each log's warnings to stderr; whether any configured frame
    was read (if not, an error line saying that ``outputs`` stay unwritten)."""
    for line in summary.lines():
        print(line, file=sys.stderr)
    for log in summary.logs:
        for warning in log.warnings():
            print(f"warning: {log.source}: {warning}", file=sys.stderr)
    if any(log.frames for log in summary.logs):
        return True
    unwritten = f"; {' '.join(map(str, outputs))} not written" if outputs else ""
    print(f"error: not one configured frame in {len(summary.logs)} log(s){unwritten}",
          file=sys.stderr)
    return False


def _stdout() -> TextIO:
    """stdout for the estimate table, its write failures (a full disk) naming it."""
    from mu_can.busio.atomic import NamedStream

    return cast("TextIO", NamedStream(sys.stdout, "stdout"))


def _refuse_overwriting_inputs(outputs: list[Path], logs: list[Path]) -> None:
    """UsageError for an output that is an input log or another output, by inode: through
    a symlink, a hard link or another spelling of the path as well."""
    for k, out in enumerate(outputs):
        if not out.is_file():
            continue
        for log in logs:
            if log.exists() and os.path.samefile(out, log):
                raise UsageError(f"--out {out}: is the input log {log}; write elsewhere")
        for other in outputs[k + 1 :]:
            if other.exists() and os.path.samefile(out, other):
                raise UsageError(f"--out {out}: is also --out {other}")


def _outputs(paths: list[Path]) -> tuple[Path | None, Path | None]:
    """The table and frame-log paths among ``--out``; UsageError for anything else."""
    table = frames = None
    for path in paths:
        suffix = path.suffix.lower()
        if suffix == TABLE_SUFFIX and table is None:
            table = path
        elif suffix == FRAMES_SUFFIX and frames is None:
            frames = path
        else:
            raise UsageError(
                f"--out {path}: give one {TABLE_SUFFIX} (estimate table) and/or one "
                f"{FRAMES_SUFFIX} (candump log of the output frames)"
            )
    return table, frames


def _realtime_pacer(
    clock_ns: Callable[[], int] = time.monotonic_ns,
    sleep: Callable[[float], object] = time.sleep,
) -> Pacer:
    """Sleep so that the replay's clock advances no faster than ``clock_ns``.

    The replay's clock is the log's with its jumps taken out (see :class:`Replayer`), so an
    hour-long gap in the log costs no hour of waiting. Deadlines are absolute, in integer ns
    from the first step, so late wake-ups never add up.
    """
    origin: list[int] = []

    def pace(t_ns: int) -> None:
        now = clock_ns()
        if not origin:
            origin.extend((now, t_ns))
            return
        ahead_ns = (t_ns - origin[1]) - (now - origin[0])
        if ahead_ns > 0:
            sleep(ahead_ns / 1e9)

    return pace


def _with_progress(frames: Iterator[Frame], path: Path) -> Iterator[Frame]:
    """``frames`` behind a progress bar when stderr is a terminal and tqdm is installed."""
    if not sys.stderr.isatty():
        return frames
    try:
        from tqdm import tqdm
    except ImportError:
        return frames
    return iter(tqdm(frames, desc=path.name, unit=" frames", unit_scale=True, leave=False,
                     mininterval=0.5))
