"""Opening a recorded CAN log of any supported format as one stream of frames.

candump ``.log`` files (and ``.log.gz``) go through our fast reader; the other formats python-
can reads (``.asc``, ``.blf``, ``.csv``, ``.db``, ``.mf4`` where asammdf is installed, ``.trc``,
and their ``.gz`` forms) go through ``can.LogReader``, wrapped into the same ``Frame`` stream
and ``LogSummary`` account.
"""

from __future__ import annotations

import gzip
import io
import math
import os
import zlib
from collections.abc import Iterable, Iterator
from itertools import chain
from pathlib import Path
from typing import TYPE_CHECKING

from mu_can.busio._candump_lines import MAX_SECONDS
from mu_can.busio.candump import read_candump
from mu_can.busio.errors import LogFormatError
from mu_can.busio.frames import MAX_CLASSIC_LEN, Frame, FrameKey, check_frame_keys
from mu_can.busio.summary import (
    BLANK,
    ERROR_FRAME,
    FD,
    MALFORMED,
    REMOTE,
    TRUNCATED,
    UNUSED,
    LogSummary,
)

if TYPE_CHECKING:
    import can

CANDUMP_SUFFIX = ".log"
PYTHON_CAN_SUFFIXES = frozenset({".asc", ".blf", ".csv", ".db", ".mf4", ".trc"})

# How much of a candump log is read up front to tell a log from some other file.
_PROBE_CHARS = 1 << 16


def open_log(
    path: str | os.PathLike[str], wanted_ids: Iterable[FrameKey] | None = None
) -> tuple[Iterator[Frame], LogSummary]:
    """Open a CAN log as a stream of classic data frames, and the account of what was skipped.

    Parameters
    ----------
    path
        The log; its suffix names the format, ``.gz`` after it means gzip-compressed.
    wanted_ids
        ``(arbitration_id, is_extended_id)`` pairs to yield, others are counted as ``unused``;
        None yields all.

    Returns
    -------
    frames
        Iterator of ``Frame`` in file order, timestamps in integer ns as the file states them.
    summary
        Filled while ``frames`` is consumed (see ``LogSummary``).

    Raises
    ------
    LogFormatError
        Here, if the file is missing, has an unknown suffix, or is not a log of its format;
        from ``frames``, if a candump log turns out unreadable further on. Odd records of a
        candump log never raise: they are counted. A log of another format that python-can
        cannot read beyond some message, or a BLF file shorter than its header says, ends
        there, noted in ``summary.problems``.
    ValueError
        If a wanted ID does not fit its format.
    """
    file = Path(path)
    wanted = None if wanted_ids is None else check_frame_keys(wanted_ids)
    if not file.exists():
        raise LogFormatError(file, "no such file")
    if not file.is_file():
        raise LogFormatError(file, "not a regular file")
    suffix = _format_suffix(file)
    if suffix == CANDUMP_SUFFIX:
        _probe_candump(file)
        return read_candump(file, wanted)
    if suffix in PYTHON_CAN_SUFFIXES:
        return _read_with_python_can(file, wanted)
    known = ", ".join(sorted(PYTHON_CAN_SUFFIXES | {CANDUMP_SUFFIX}))
    raise LogFormatError(file, f"unknown log format {suffix or '(no suffix)'!r}; known: {known}")


def _format_suffix(file: Path) -> str:
    """The suffix naming the format, looking through a trailing ``.gz``."""
    suffixes = [suffix.lower() for suffix in file.suffixes]
    if suffixes[-1:] == [".gz"]:
        return suffixes[-2] if len(suffixes) >= 2 else ""
    return suffixes[-1] if suffixes else ""


def _probe_candump(file: Path) -> None:
    """Raise LogFormatError unless the start of ``file`` holds some candump line.

    The reader itself never gives up on a line, so without this a binary or foreign file would
    replay as nothing but ``malformed`` lines. The format is told by the lines that parse: a
    NUL byte (a capture cut by a power loss) only makes its own line malformed.
    """
    try:
        if file.suffix.lower() == ".gz":
            with gzip.open(file, "rb") as compressed:
                head = compressed.read(_PROBE_CHARS)
        else:
            with file.open("rb") as plain:
                head = plain.read(_PROBE_CHARS)
    except EOFError:
        return  # a truncated gzip stream: the reader counts it, as for a truncated line
    except (OSError, zlib.error) as exc:
        raise LogFormatError(file, f"cannot read: {exc}") from exc
    lines = head.decode("ascii", "replace").splitlines(keepends=True)
    if len(head) == _PROBE_CHARS and len(lines) > 1:
        lines.pop()  # cut off by the probe, not by the writer
    frames, summary = read_candump(io.StringIO("".join(lines)))
    for _ in frames:
        return
    unrecognised = sum(summary.counts.get(reason, 0) for reason in (MALFORMED, TRUNCATED, BLANK))
    if summary.records and unrecognised == summary.records:
        # A power cut leaves NULs in a good log too: only a file with no line that parses is
        # refused, and a NUL then says why.
        if b"\0" in head:
            raise LogFormatError(file, "binary data, not a candump log")
        first = next((line.strip() for line in lines if line.strip()), "")
        raise LogFormatError(
            file, f"no candump line in the first {summary.records} lines (line 1: {first[:60]!r})"
        )


def _read_with_python_can(
    file: Path, wanted: frozenset[FrameKey] | None
) -> tuple[Iterator[Frame], LogSummary]:
    # Imported here: a candump log is read without python-can, which costs a start ~0.15 s.
    import can

    try:
        reader = can.LogReader(file)
    except Exception as exc:  # python-can raises whatever its format readers and parsers raise
        raise LogFormatError(file, f"cannot open: {type(exc).__name__}: {exc}") from exc
    messages = iter(reader)
    try:
        # Reading the first message here surfaces a file that is not of its format at all.
        first = list(_first(messages))
    except Exception as exc:
        reader.stop()
        raise LogFormatError(file, f"message 1: {type(exc).__name__}: {exc}") from exc
    summary = LogSummary(source=str(file))
    frames = _frames_from_messages(file, chain(first, messages), reader, summary, wanted)
    return frames, summary


def _first(messages: Iterator[can.Message]) -> Iterator[can.Message]:
    for message in messages:
        yield message
        return


def _frames_from_messages(
    file: Path,
    messages: Iterator[can.Message],
    reader: can.io.generic.MessageReader,
    summary: LogSummary,
    wanted: frozenset[FrameKey] | None,
) -> Iterator[Frame]:
    """Yield the classic data frames among python-can's messages, counting the others."""
    number = 0
    try:
        while True:
            try:
                message = next(messages)
            except StopIteration:
                break
            except Exception as exc:  # as in _read_with_python_can
                # What came before is good traffic (a cut or damaged capture): keep it, say so.
                summary.problems.append(
                    f"unreadable after message {number}: "
                    + " ".join(f"{type(exc).__name__}: {exc}".split())
                )
                break
            number += 1
            summary.records += 1
            reason = _skip_reason(message, wanted)
            if reason is not None:
                summary.note(reason, number)
                continue
            summary.frames += 1
            yield Frame(
                t_ns=seconds_to_ns(message.timestamp),
                arbitration_id=message.arbitration_id,
                is_extended_id=message.is_extended_id,
                data=bytes(message.data),
                is_fd=False,
                is_remote=False,
                is_error=False,
                channel="" if message.channel is None else str(message.channel),
            )
        size_problem = _blf_size_problem(file, reader)
        if size_problem:
            summary.problems.append(size_problem)
        summary.complete = True
    finally:
        reader.stop()


def _blf_size_problem(file: Path, reader: can.io.generic.MessageReader) -> str:
    """What is wrong with a BLF file's size against its header's, or "".

    python-can reads a BLF cut short (a copy interrupted, a disk full) as if it ended there;
    the header's file size, written when the writer closed, tells.
    """
    import can

    if not isinstance(reader, can.BLFReader) or file.suffix.lower() != ".blf":
        return ""
    expected = reader.file_size
    actual = file.stat().st_size
    if actual < expected:
        return f"truncated: {actual} bytes of the {expected} its header gives"
    if actual > expected:
        return f"not closed by its writer: {actual} bytes, its header gives {expected}"
    return ""


def _skip_reason(message: can.Message, wanted: frozenset[FrameKey] | None) -> str | None:
    if message.is_error_frame:
        return ERROR_FRAME
    if message.is_fd:
        return FD
    if message.is_remote_frame:
        return REMOTE
    if len(message.data) > MAX_CLASSIC_LEN:
        return MALFORMED
    if not -MAX_SECONDS < message.timestamp < MAX_SECONDS:  # also NaN; as for candump lines
        return MALFORMED
    if wanted is not None and (message.arbitration_id, message.is_extended_id) not in wanted:
        return UNUSED
    return None


def seconds_to_ns(seconds: float) -> int:
    """Return a float timestamp [s] as the nearest integer ns.

    The whole seconds are split off first: their difference is exact in floating point, and
    the fraction then rounds to the ns without the 1e18 product's ~100 ns granularity.
    """
    whole = math.floor(seconds)
    return whole * 1_000_000_000 + round((seconds - whole) * 1e9)
