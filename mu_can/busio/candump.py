"""Fast, forgiving reader and deterministic writer of ``candump -l`` logs.

A candump log line is ``(SECONDS.FRACTION) IFACE ID#DATA``; python-can's writer appends a
direction `` R`` or `` T``. ``ID`` is 3 hex digits for a standard (11-bit) frame and 8 for an
extended (29-bit) one, so the frame format is read from the text, never from the ID's value. The
data field is ``HEX`` for a classic data frame, optionally with a raw-DLC suffix ``_X`` after 8
bytes; ``R`` or ``R<len>`` for a remote frame; ``#<flags>HEX`` for a CAN FD frame. Error frames
have the CAN_ERR_FLAG bit in an 8-digit ID.

The reader yields the classic data frames and counts every other line in a ``LogSummary``. It
reads the file in chunks of whole lines. Where few IDs are wanted, a compiled scan finds and
decodes their lines (``_candump_scan``); else, and where the scan cannot tell, each chunk is
decoded column-wise at C speed (``_candump_batch``); a line that decoder rejects is set aside
and classified on its own (``_candump_lines``), and the lines around it go back to the
column-wise decoder.
"""

from __future__ import annotations

import gzip
import os
import re
import zlib
from collections.abc import Iterable, Iterator
from itertools import chain
from types import TracebackType
from typing import TextIO

import numpy as np

from mu_can.busio._candump_batch import (
    CleanChunk,
    decode_clean_chunk,
    decode_sparse_chunk,
    sparse_search,
)
from mu_can.busio._candump_lines import (
    LineClassifier,
    frames_by_line,
)
from mu_can.busio._candump_scan import CompiledSparseScan
from mu_can.busio.errors import LogFormatError
from mu_can.busio.frames import (
    MAX_CLASSIC_LEN,
    MAX_EXTENDED_ID,
    MAX_STANDARD_ID,
    Frame,
    FrameBatch,
    FrameKey,
    check_frame_keys,
)
from mu_can.busio.summary import MALFORMED, TRUNCATED, UNUSED, LogSummary

# Characters read per chunk, ~1600 lines: long enough to spread the column-wise decoder's fixed
# cost, short enough that a retry around an odd line redoes little.
_CHUNK_CHARS = 1 << 16
# A "line" longer than this is garbage (a binary file, say): it is skipped, not buffered.
_MAX_LINE_CHARS = 1 << 20

# Up to this many wanted IDs, chunks are searched for them instead of split into words.
_MAX_SPARSE_IDS = 16

# Odd lines a chunk may set aside one by one before the rest of it goes line by line.
_MAX_RETRIES = 8

Source = str | os.PathLike[str] | TextIO


def _count_chunk(summary: LogSummary, n_lines: int, n_unused: int) -> None:
    """Count a chunk read whole: its lines, its frames, and those of IDs not wanted."""
    summary.records += n_lines
    summary.frames += n_lines - n_unused
    summary.add_bulk(UNUSED, n_unused)


def _chunk_runs(
    text: str,
    n_lines: int,
    lineno: int,
    classifier: LineClassifier,
    retries: list[int],
    search: re.Pattern[str] | None = None,
) -> Iterator[Iterator[Frame]]:
    """Yield the frame iterators of whole lines ``text``, numbered from ``lineno``.

    With a ``search`` (few wanted IDs), the chunk first tries ``decode_sparse_chunk``. Clean
    runs of lines go through ``decode_clean_chunk``; each line it rejects goes alone
    through the per-line path, with the lines before it retried and those after it continued,
    until ``retries[0]`` is used up and the rest of the chunk goes line by line.
    """
    summary = classifier.summary
    if search is not None:
        sparse = decode_sparse_chunk(text, n_lines, search, classifier.ids, classifier.resolve_id)
        if sparse is not None:
            _count_chunk(summary, n_lines, sparse.n_unused)
            yield sparse.frames
            return
    while n_lines:
        careful = retries[0] < _MAX_RETRIES
        result = decode_clean_chunk(text, n_lines, classifier.ids, classifier.resolve_id, careful)
        if isinstance(result, CleanChunk):
            _count_chunk(summary, n_lines, result.n_unused)
            yield result.frames
            return
        retries[0] -= 1
        if retries[0] < 0:
            lines = text.split("\n")
            lines.pop()
            yield frames_by_line(lines, lineno, classifier)
            return
        bad = min(result, n_lines - 1)
        start = _nth_line_start(text, bad)
        stop = text.index("\n", start) + 1
        if bad:
            yield from _chunk_runs(text[:start], bad, lineno, classifier, retries)
        yield frames_by_line([text[start:stop]], lineno + bad, classifier)
        text = text[stop:]
        n_lines -= bad + 1
        lineno += bad + 1


def _nth_line_start(text: str, n: int) -> int:
    """Character offset of line ``n`` (0-based) of ``text``."""
    if n == 0:
        return 0
    # One byte a character, so byte offsets of the newlines are character offsets.
    newlines = np.flatnonzero(np.frombuffer(text.encode("ascii", "replace"), np.uint8) == 10)
    return int(newlines[n - 1]) + 1


def _open_text(path: str | os.PathLike[str]) -> TextIO:
    # ASCII with replacement keeps int() and str.isdigit() to ASCII digits in the hot loop.
    if os.fspath(path).lower().endswith(".gz"):
        return gzip.open(path, "rt", encoding="ascii", errors="replace")
    return open(path, encoding="ascii", errors="replace")


def _frame_runs(
    source: Source, path_name: str, classifier: LineClassifier, compiled: bool = True
) -> Iterator[FrameBatch | Iterator[Frame]]:
    """Yield the frames of each chunk of ``source``; I/O failures become LogFormatError.

    Where few IDs are wanted, each chunk first goes to the compiled scan (unless
    ``compiled`` is false), whose frames come as a batch, and to the Python path where the
    scan cannot tell; the frames and counts are the same either way.
    """
    summary = classifier.summary
    wanted = classifier.wanted
    search = scan = None
    if wanted and len(wanted) <= _MAX_SPARSE_IDS:
        search = sparse_search(wanted)
        scan = CompiledSparseScan(wanted) if compiled else None
    try:
        stream = _open_text(source) if isinstance(source, str | os.PathLike) else source
    except OSError as exc:
        raise LogFormatError(path_name, f"cannot open: {exc.strerror or exc}") from exc
    lineno = 1
    carry = ""
    overlong = False
    try:
        while block := stream.read(_CHUNK_CHARS):
            end = block.rfind("\n") + 1
            if overlong and end:
                summary.note(MALFORMED, lineno)
                summary.records += 1
                lineno += 1
                overlong = False
                block = block[block.find("\n") + 1 :]
                end = block.rfind("\n") + 1
            if not end:
                if not overlong:
                    carry += block
                if len(carry) > _MAX_LINE_CHARS:
                    carry = ""
                    overlong = True
                continue
            text = carry + block[:end] if carry else block[:end]
            carry = block[end:]
            scanned = None if scan is None else scan.decode(text, classifier.ids,
                                                            classifier.resolve_id)
            if scanned is not None:
                batch, n_lines = scanned
                _count_chunk(summary, n_lines, n_lines - batch.t_ns.shape[0])
                yield batch
            else:
                n_lines = text.count("\n")
                yield from _chunk_runs(text, n_lines, lineno, classifier, [_MAX_RETRIES], search)
            lineno += n_lines
        if overlong:
            summary.note(MALFORMED, lineno)
            summary.records += 1
        elif carry:
            summary.records += 1
            frame = classifier.classify(carry, lineno, complete=False)
            if frame is not None:
                summary.frames += 1
                yield iter((frame,))
        summary.complete = True
    except EOFError:
        # A compressed log whose writer was killed ends without its end-of-stream marker.
        summary.note(TRUNCATED, lineno)
        summary.records += 1
        summary.complete = True
    except (OSError, zlib.error) as exc:
        raise LogFormatError(path_name, f"cannot read: {exc}") from exc
    finally:
        if stream is not source:
            stream.close()


def read_candump(
    source: Source, wanted_ids: Iterable[FrameKey] | None = None
) -> tuple[Iterator[Frame], LogSummary]:
    """Stream the classic data frames of a ``candump -l`` log, and account for every other line.

    Parameters
    ----------
    source
        Path of a ``.log`` file (``.log.gz`` is decompressed), or an open text stream, which is
        left open.
    wanted_ids
        ``(arbitration_id, is_extended_id)`` pairs to yield; lines of other IDs are counted as
        ``unused`` from their ID field alone, without decoding the rest of the line. With up to
        16 wanted IDs the log is searched for them instead, and a damaged line of an unwanted ID
        may count as ``unused`` rather than ``malformed``. None yields every ID.

    Returns
    -------
    frames
        Iterator of ``Frame`` in file order; the file is opened on the first ``next()``. A
        :class:`FrameStream`, which also gives the frames chunk by chunk, column-wise where
        the compiled scan decoded them.
    summary
        Filled while ``frames`` is consumed; ``summary.complete`` once it is exhausted.

    Raises
    ------
    LogFormatError
        From ``frames``, if the file cannot be opened or read (never for a bad line).
    ValueError
        If a wanted ID does not fit its format.

    Notes
    -----
    Skipped lines are counted by reason: ``blank``, ``dropcount`` (recorder overruns, whose
    frame counts add up in ``summary.dropped_frames``), ``fd``, ``xl``, ``remote``,
    ``error_frame``, ``unused``, ``malformed``, and ``truncated`` for an unterminated last line
    that does not parse (one that parses is used, as it is indistinguishable from a whole line).
    Until ``summary.complete``, the counts run ahead of the frames consumed by up to a chunk.
    A stream should decode its bytes as ASCII with replacement, as the reader does for a path,
    so that non-ASCII digits cannot pass for timestamps.
    Frames with a raw-DLC suffix are yielded and also counted as ``raw_dlc``.
    """
    wanted = None if wanted_ids is None else check_frame_keys(wanted_ids)
    path_name = _source_name(source)
    summary = LogSummary(source=path_name)
    classifier = LineClassifier(summary, wanted)
    return FrameStream(_frame_runs(source, path_name, classifier)), summary


class FrameStream(Iterator[Frame]):
    """The frames of a candump log, or the same as the chunks the reader decoded them in.

    Iterated, it yields ``Frame`` tuples; :meth:`chunks` instead gives each chunk's frames
    as a :class:`~mu_can.busio.frames.FrameBatch` where the compiled scan found them, else
    as an iterator of frames, for a consumer that takes arrays. Use one or the other.
    """

    def __init__(self, chunks: Iterator[FrameBatch | Iterator[Frame]]) -> None:
        self._chunks = chunks
        self._frames = chain.from_iterable(map(_chunk_frames, chunks))

    def __iter__(self) -> Iterator[Frame]:
        # The chain itself: the frames of clean chunks reach the consumer without passing
        # through any Python-level call.
        return self._frames

    def __next__(self) -> Frame:
        return next(self._frames)

    def chunks(self) -> Iterator[FrameBatch | Iterator[Frame]]:
        """The frames chunk by chunk, as the reader decoded them."""
        return self._chunks


def _chunk_frames(chunk: FrameBatch | Iterator[Frame]) -> Iterator[Frame]:
    return chunk.frames() if isinstance(chunk, FrameBatch) else chunk


def _source_name(source: Source) -> str:
    if isinstance(source, str | os.PathLike):
        return os.fspath(source)
    return str(getattr(source, "name", "<stream>"))


def format_candump_line(frame: Frame, channel: str | None = None) -> str:
    """Return the ``candump -l`` line of a classic data frame, newline included.

    The timestamp is rounded half up to the microsecond and written with integer arithmetic, so
    that a given frame always gives the same bytes: ``(1700000000.123456) can0 123#DEADBEEF``.

    Parameters
    ----------
    frame
        A classic data frame with ``t_ns >= 0``.
    channel
        Interface name to write instead of ``frame.channel``; ``can0`` if both are empty.

    Raises
    ------
    ValueError
        For FD, remote or error frames (a ``Frame`` lacks their FD flags or remote length), a
        negative timestamp, an ID that does not fit its format or more than 8 data bytes.
    """
    if frame.is_fd or frame.is_remote or frame.is_error:
        raise ValueError("only classic data frames can be written")
    if frame.t_ns < 0:
        raise ValueError(f"negative timestamp {frame.t_ns} ns")
    if len(frame.data) > MAX_CLASSIC_LEN:
        raise ValueError(f"{len(frame.data)} data bytes in a classic frame")
    can_id = frame.arbitration_id
    if frame.is_extended_id:
        if not 0 <= can_id <= MAX_EXTENDED_ID:
            raise ValueError(f"extended ID 0x{can_id:X} out of range")
        id_text = f"{can_id:08X}"
    else:
        if not 0 <= can_id <= MAX_STANDARD_ID:
            raise ValueError(f"standard ID 0x{can_id:X} out of range")
        id_text = f"{can_id:03X}"
    t_us = (frame.t_ns + 500) // 1000
    name = channel or frame.channel or "can0"
    data_text = frame.data.hex().upper()
    return f"({t_us // 1_000_000}.{t_us % 1_000_000:06d}) {name} {id_text}#{data_text}\n"


class CandumpWriter:
    """Writes classic data frames as ``candump -l`` lines, byte-identical for identical frames.

    Parameters
    ----------
    target
        Path of the file to create (truncated if it exists), or an open text stream, which is
        left open.
    channel
        Interface name written on every line instead of each frame's own.
    """

    def __init__(self, target: Source, channel: str | None = None) -> None:
        self._owned = isinstance(target, str | os.PathLike)
        # newline="\n": the same bytes on every platform.
        self._stream: TextIO = (
            open(target, "w", encoding="ascii", newline="\n")
            if isinstance(target, str | os.PathLike)
            else target
        )
        self._channel = channel
        self.frames_written = 0

    def write(self, frame: Frame) -> None:
        """Append one frame's line; raises ValueError for a frame candump cannot express."""
        self._stream.write(format_candump_line(frame, self._channel))
        self.frames_written += 1

    def write_all(self, frames: Iterable[Frame]) -> int:
        """Append the lines of all ``frames``, and return how many were written."""
        before = self.frames_written
        for frame in frames:
            self.write(frame)
        return self.frames_written - before

    def close(self) -> None:
        """Flush, and close the file if this writer opened it."""
        if self._owned:
            self._stream.close()
        else:
            self._stream.flush()

    def __enter__(self) -> CandumpWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
