"""Whole-chunk decoding of candump lines that are all well-formed, column by column.

Per-line Python code costs about 1 us a line; this path instead runs C-level ``map``/``zip``
over a chunk of lines and parses all timestamps at once with numpy, at a fraction of that. It
only accepts a chunk it can prove clean: every line has the three fields (or four, with python-
can's direction suffix), every ID is a valid one, and every wanted frame has the chunk's one
timestamp layout and classic hex data. Otherwise it names a line that breaks this, for the
caller to classify on its own, so that both paths give the same frames.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Sequence
from functools import lru_cache
from itertools import compress
from operator import itemgetter
from typing import NamedTuple, cast

import numpy as np
from numpy.typing import NDArray

from mu_can.busio._candump_lines import MAX_DATA_CHARS, IdCache
from mu_can.busio.frames import Frame, FrameKey, frames_from_columns

_DIRECTIONS = frozenset({"R", "T", "r", "t"})

# Up to 10 seconds digits, the first at most 8: the seconds stay below the per-line path's
# MAX_SECONDS, and the nanosecond count fits an int64.
_MAX_SEC_DIGITS = 10
_MAX_FRAC_DIGITS = 9
_ZERO, _SPACE, _OPEN, _CLOSE, _DOT = (ord(c) for c in "0 ().")


class CleanChunk(NamedTuple):
    """The frames of a chunk whose lines are all usable or unwanted, and how many were unwanted."""

    frames: Iterator[Frame]
    n_unused: int


def decode_clean_chunk(
    text: str, n_lines: int, ids: IdCache, resolve: Callable[[str], object], careful: bool
) -> CleanChunk | int:
    """Return the frames of a chunk of well-formed lines, or the index of a line that is not.

    Parameters
    ----------
    text
        ``n_lines`` >= 1 whole lines, each ending in a newline.
    n_lines
        Number of lines in ``text``.
    ids
        The ID cache.
    resolve
        Called with each ID text missing from ``ids``, to validate and cache it.
    careful
        Whether to look for the mark of remote frames first: worth its cost where odd lines
        are expected (the chunk had some already), as it saves a doomed decode.

    Returns
    -------
    CleanChunk or int
        The chunk's frames if every line is provably a classic data frame of a wanted or an
        unwanted ID; otherwise the 0-based index of a line to decode on its own (the lines
        before it may still be clean or not).

    Notes
    -----
    The chunk is split into words in one call: per-line lists would cost more, and keep the
    cyclic garbage collector busy. With a space put before each ``#``, a line is the words
    stamp, channel, ID and ``#DATA`` (and python-can's direction). The words fall into lines of
    ``stride`` words each if every line starts with ``(``, there are ``stride`` words a line,
    and ``(`` starts no word but those in the stamp column: the IDs are cached texts, the data
    words start with ``#`` and the channels hold no ``(`` at all.
    """
    if not text.startswith("("):
        return 0
    if "\0" in text:
        # A NUL can hide in a channel name, which nothing else checks (power-cut captures).
        return text.count("\n", 0, text.index("\0"))
    if text.count("\n(") != n_lines - 1:
        return _line_of(text, _NOT_A_STAMP_START.search(text))
    marks = _ODD_MARKS if careful else _FD_MARK
    found = [at for at in map(text.find, marks) if at >= 0]
    if found:
        return text.count("\n", 0, min(found))
    words = text.replace("#", " #").split()
    stride = len(words) // n_lines
    if len(words) != stride * n_lines or stride not in (4, 5):
        return _first_line_of_other_length(text)
    channels = words[1::stride]
    if "(" in " ".join(channels):
        return _first_index(channels, lambda channel: "(" in channel)
    if stride == 5 and not _DIRECTIONS.issuperset(words[4::5]):
        return _first_index(words[4::5], lambda word: word not in _DIRECTIONS)
    # One '#' a data word, leading it: as many '#' as words, each word's first character.
    data_words = words[3::stride]
    joined_data = " ".join(data_words)
    if joined_data.count("#") != n_lines or joined_data.count(" #") != n_lines - 1:
        return _first_index(data_words, lambda word: word.count("#") != 1 or word[0] != "#")
    id_texts = words[2::stride]
    looked_up = list(map(ids.get, id_texts))
    if None in looked_up:
        for id_text in {text for text, key in zip(id_texts, looked_up, strict=True) if key is None}:
            resolve(id_text)
        looked_up = list(map(ids.get, id_texts))
        if None in looked_up:
            return looked_up.index(None)
    keys = cast("list[FrameKey | tuple[()]]", looked_up)
    stamps = words[0::stride]
    # split(" ") keeps the empty data texts of zero-length frames.
    data_texts = joined_data.replace("#", "").split(" ")
    selected: Sequence[FrameKey | tuple[()]] = keys
    lines_used: Sequence[int] = range(n_lines)
    n_unused = 0
    if not all(keys):
        used = list(map(bool, keys))
        n_unused = used.count(False)
        selected = list(compress(keys, used))
        if not selected:
            return CleanChunk(iter(()), n_unused)
        lines_used = list(compress(range(n_lines), used))
        stamps = list(compress(stamps, used))
        data_texts = list(compress(data_texts, used))
        channels = list(compress(channels, used))
    if max(map(len, data_texts)) > MAX_DATA_CHARS:
        return lines_used[_first_index(data_texts, lambda data: len(data) > MAX_DATA_CHARS)]
    t_ns = _parse_stamps(stamps)
    if isinstance(t_ns, int):
        return lines_used[t_ns]
    try:
        payloads = list(map(bytes.fromhex, data_texts))
    except ValueError:
        return lines_used[_first_index(data_texts, _not_hex)]
    # Not zip(*selected): that makes an iterator per frame, which the garbage collector tracks.
    arbitration_ids = map(itemgetter(0), selected)
    extended = map(itemgetter(1), selected)
    return CleanChunk(frames_from_columns(t_ns, arbitration_ids, extended, payloads, channels),
                      n_unused)


def sparse_search(wanted: frozenset[FrameKey]) -> re.Pattern[str]:
    """The search for the texts `` ID#`` that open the ID field of a wanted frame, hex digits
    in either case.

    One regular expression for all IDs scans the text once, where a ``str.find`` per ID and
    case scans it once each. It also finds :data:`_ERROR_FRAME_ID`, which a chunk must not
    hold, in the same scan rather than a second one. No match of one hides one of the other:
    both open with a space and hold none after it, and an ID text is followed by ``#`` where
    ``20000`` has a digit (no CAN ID's text opens with ``20000`` and has more than three
    digits).
    """
    texts = sorted({f"{can_id:08X}" if extended else f"{can_id:03X}"
                    for can_id, extended in wanted})
    alternatives = ("".join(f"[{c}{c.lower()}]" if c.isalpha() else c for c in t) for t in texts)
    return re.compile(f" (?:{'|'.join(alternatives)})#|{_ERROR_FRAME_ID}")


def decode_sparse_chunk(
    text: str, n_lines: int, search: re.Pattern[str], ids: IdCache,
    resolve: Callable[[str], object],
) -> CleanChunk | None:
    """The frames of a chunk where wanted IDs are few, found by substring search; None if unsure.

    When only a few IDs are wanted, most lines are unwanted and splitting every one into words
    is wasted: ``search`` (:func:`sparse_search`) finds the `` ID#`` of the lines that
    matter, and only those are decoded, column-wise. The other lines count as unused, as they
    would from their ID field — the full decoder too counts any line of an unwanted ID as
    unused, CAN FD and remote frames included. One difference is accepted: a line that opens
    with ``(`` but is damaged beyond its ID counts as unused here, not as malformed. Whenever
    the shortcut could differ otherwise — a line not opening with ``(``, a tab, a NUL, an
    error frame (IDs ``20000xxx``), a found line that is not a clean classic frame — this
    returns None and the caller decodes the chunk in full.
    """
    if not text.startswith("(") or text.count("\n(") != n_lines - 1 or "\t" in text:
        return None
    if "\0" in text:
        return None  # a NUL-bearing line is malformed, whatever its ID
    found = [match.start() for match in search.finditer(text)]
    if not found:
        return CleanChunk(iter(()), n_lines)
    rfind, index = text.rfind, text.index
    # A line found twice has a '#' outside its data word, which decode_clean_chunk rejects.
    lines = []
    for at in found:
        if text.startswith(_ERROR_FRAME_ID, at):
            return None
        lines.append(text[rfind("\n", 0, at) + 1 : index("\n", at) + 1])
    result = decode_clean_chunk("".join(lines), len(lines), ids, resolve, careful=True)
    if not isinstance(result, CleanChunk) or result.n_unused:
        return None
    return CleanChunk(result.frames, n_lines - len(lines))


# How the ID field of an error frame opens: CAN_ERR_FLAG 0x20000000 and an error class < 0x1000.
_ERROR_FRAME_ID = " 20000"

# Text that only odd lines hold: CAN FD (``##``) and remote (``#R``) frames.
_FD_MARK = ("##",)
_ODD_MARKS = ("##", "#R", "#r")
_NOT_A_STAMP_START = re.compile(r"\n[^(]")


def _line_of(text: str, match: re.Match[str] | None) -> int:
    """Index of the line after the newline ``match`` found (0 if none)."""
    return 0 if match is None else text.count("\n", 0, match.start()) + 1


def _first_line_of_other_length(text: str) -> int:
    """Index of the first line whose word count differs from the first line's, else 0."""
    lines = text.replace("#", " #").split("\n")
    lines.pop()  # the empty text after the last newline
    counts = list(map(len, map(str.split, lines)))
    return next((i for i, count in enumerate(counts) if count != counts[0]), 0)


def _first_index(items: Sequence[str], is_bad: Callable[[str], bool]) -> int:
    return next((i for i, item in enumerate(items) if is_bad(item)), 0)


def _not_hex(data: str) -> bool:
    try:
        bytes.fromhex(data)
    except ValueError:
        return True
    return False


def _parse_stamps(stamps: list[str]) -> list[int] | int:
    """Return the ``(SECONDS.FRACTION)`` timestamps in ns, or the index of one unlike the first.

    Joined with one space each, the stamps form a grid of ``width + 1`` characters a row whose
    last column is all spaces only if every stamp is ``width`` long (stamps hold no spaces), so
    the grid's columns can be checked and weighted at once.
    """
    first = stamps[0]
    width = len(first)
    dot = first.find(".")
    sec_digits = dot - 1
    frac_digits = width - dot - 2
    if not (1 <= sec_digits <= _MAX_SEC_DIGITS and 1 <= frac_digits <= _MAX_FRAC_DIGITS):
        return 0
    # Replacement keeps one byte a character; the '?' then fails the digit check.
    text = (" ".join(stamps) + " ").encode("ascii", "replace")
    if len(text) != len(stamps) * (width + 1):
        return next(i for i, stamp in enumerate(stamps) if len(stamp) != width)
    grid = np.frombuffer(text, dtype=np.uint8).reshape(len(stamps), width + 1)
    layout = _stamp_layout(width, dot)
    # uint8 arithmetic wraps below zero, so one comparison bounds each character from both sides.
    bad = (grid - layout.low) > layout.span
    if bad.any():
        return int(bad.any(axis=1).argmax())
    # float64 holds the up to 10 seconds and 9 fraction digits exactly, and BLAS sums them fast.
    parts = (grid @ layout.weights - layout.offset).astype(np.int64)
    scale = 10 ** (_MAX_FRAC_DIGITS - frac_digits)
    return (parts[:, 0] * 1_000_000_000 + parts[:, 1] * scale).tolist()  # type: ignore[no-any-return]


class _StampLayout(NamedTuple):
    """Per-column bounds ``low``, ``low + span`` of a stamp grid's characters, and its weights.

    ``weights`` turns a row of character codes into seconds and fraction, once ``offset`` (the
    weights times the code of ``0``) is taken off.
    """

    low: NDArray[np.uint8]
    span: NDArray[np.uint8]
    weights: NDArray[np.float64]
    offset: NDArray[np.float64]


@lru_cache(maxsize=16)
def _stamp_layout(width: int, dot: int) -> _StampLayout:
    """The layout of rows ``(``, seconds digits, ``.``, fraction digits, ``)`` and a space."""
    low = np.full(width + 1, _ZERO, dtype=np.uint8)
    span = np.full(width + 1, 9, dtype=np.uint8)
    for column, char in ((0, _OPEN), (dot, _DOT), (width - 1, _CLOSE), (width, _SPACE)):
        low[column] = char
        span[column] = 0
    if dot - 1 == _MAX_SEC_DIGITS:
        span[1] = 8
    weights = np.zeros((width + 1, 2))
    weights[1:dot, 0] = 10.0 ** np.arange(dot - 2, -1, -1)
    weights[dot + 1 : width - 1, 1] = 10.0 ** np.arange(width - dot - 3, -1, -1)
    return _StampLayout(low, span, weights, _ZERO * weights.sum(axis=0))
