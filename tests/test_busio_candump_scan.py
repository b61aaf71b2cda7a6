"""The compiled scan of candump chunks gives the Python reader's frames and counts exactly."""

from __future__ import annotations

import io
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.busio import Frame, format_candump_line, read_candump
from mu_can.busio._candump_batch import decode_sparse_chunk, sparse_search
from mu_can.busio._candump_lines import LineClassifier
from mu_can.busio._candump_scan import CompiledSparseScan
from mu_can.busio.candump import FrameStream, _frame_runs
from mu_can.busio.summary import LogSummary

WANTED = frozenset({(0x1A0, False), (0x0C4, False), (0x130, False), (0x18DAF1AB, True)})
OTHER_IDS = ("123", "7FF", "000", "00000123", "1FFFFFFF")

stamps = st.one_of(
    st.just("(1700000000.123456)"),
    st.builds(lambda sec, frac: f"({sec}.{frac})",
              st.integers(0, 10**11).map(str), st.integers(0, 10**10).map(str)),
    st.sampled_from(["(1.5)", "(12)", "(1.0", "(-1.0)", "(1.2.3)", "((1.0)", "(8999999999.9)",
                     "(9000000000.0)", "(00001.000000001)"]),
)
channels = st.sampled_from(["can0", "can0", "vcan1", "c(0", "x#y", "20000", "1A0#x", "\u00e9"])
ids = st.one_of(
    st.sampled_from(["1A0", "1a0", "0C4", "0c4", "130", "18DAF1AB", "18daf1Ab"]),
    st.sampled_from(OTHER_IDS),
    st.sampled_from(["20000080", "1234", "12345", "800", "1a", "G12"]),
)
datas = st.one_of(
    st.binary(max_size=9).map(lambda b: b.hex().upper()),
    st.binary(max_size=8).map(lambda b: b.hex()),
    st.sampled_from(["R", "R5", "#1DEADBEEF", "ZZ", "ABC", "1122334455667788_C", "1122_C",
                     "00#00", "10:00:00000000#00"]),
)
suffixes = st.sampled_from(["", "", "", " R", " T", " r", " X", " R R", " extra", "\r", "  ",
                            "\x1c", "\t", "\0", " 1A0#00"])
good_or_odd_line = st.builds(lambda stamp, sep, channel, can_id, data, suffix:
                             f"{stamp}{sep}{channel} {can_id}#{data}{suffix}",
                             stamps, st.sampled_from([" ", " ", "  ", "\x1f"]), channels, ids,
                             datas, suffixes)
other_line = st.sampled_from([
    "", "   ", "DROPCOUNT: dropped 3 CAN frames on 'can0' socket (total drops 3)",
    "this is not a candump line", " (1.0) can0 1A0#00", "(1.0)\tcan0 1A0#00",
    "(1.0) can0 130#00\0", "(1.0) can0 20000004#0000000000000000",
])
clean_line = st.builds(lambda usec, channel, can_id, data, suffix:
                       f"(1700000000.{usec:06d}) {channel} {can_id}#{data}{suffix}",
                       st.integers(0, 999_999), st.sampled_from(["can0", "vcan1"]),
                       st.sampled_from(["1A0", "0c4", "130", "18DAF1AB", "123", "7FF"]),
                       st.binary(max_size=8).map(bytes.hex), st.sampled_from(["", "\r", " "]))
unwanted_line = good_or_odd_line.filter(lambda line: not any(
    f" {i}#" in line.upper() for i in ("1A0", "0C4", "130", "18DAF1AB")))
lines = st.one_of(
    st.lists(st.one_of(good_or_odd_line, good_or_odd_line, good_or_odd_line, other_line),
             min_size=1, max_size=40),
    st.lists(st.one_of(clean_line, clean_line, clean_line, unwanted_line), min_size=1,
             max_size=40),
)


def python_sparse(text: str) -> tuple[list[Frame], int, dict[str, object]] | None:
    """The Python path's answer for one chunk: frames, unused lines, ID cache."""
    classifier = LineClassifier(LogSummary("python"), WANTED)
    chunk = decode_sparse_chunk(text, text.count("\n"), sparse_search(WANTED), classifier.ids,
                                classifier.resolve_id)
    if chunk is None:
        return None
    return list(chunk.frames), chunk.n_unused, dict(classifier.ids)


def compiled_sparse(text: str) -> tuple[list[Frame], int, dict[str, object], int] | None:
    """The compiled scan's answer for one chunk, with its count of lines."""
    classifier = LineClassifier(LogSummary("compiled"), WANTED)
    scanned = CompiledSparseScan(WANTED).decode(text, classifier.ids, classifier.resolve_id)
    if scanned is None:
        return None
    batch, n_lines = scanned
    return list(batch.frames()), n_lines - len(batch.t_ns), dict(classifier.ids), n_lines


def read_both(text: str) -> tuple[tuple[list[Frame], LogSummary], tuple[list[Frame], LogSummary]]:
    """The whole reader on ``text`` with the compiled scan, and with the Python path only."""
    results = []
    for compiled in (True, False):
        summary = LogSummary("<stream>")
        runs = _frame_runs(io.StringIO(text), "<stream>", LineClassifier(summary, WANTED),
                           compiled)
        results.append((list(FrameStream(runs)), summary))
    return results[0], results[1]


@settings(max_examples=250, deadline=None)
@given(lines)
def test_the_scan_answers_only_as_the_python_path_does(chunk_lines: list[str]) -> None:
    text = "".join(line + "\n" for line in chunk_lines)
    compiled = compiled_sparse(text)
    if compiled is not None:
        frames, n_unused, cache, n_lines = compiled
        assert n_lines == text.count("\n")
        assert python_sparse(text) == (frames, n_unused, cache)


@settings(max_examples=150, deadline=None)
@given(lines, st.booleans())
def test_the_reader_counts_every_line_as_the_python_reader(chunk_lines: list[str],
                                                          terminated: bool) -> None:
    text = "\n".join(chunk_lines) + ("\n" if terminated else "")
    (fast, fast_summary), (slow, slow_summary) = read_both(text)
    assert fast == slow
    assert fast_summary == slow_summary


def drive_lines(rng: random.Random, n: int) -> list[str]:
    """Candump lines of the wanted IDs among others, as a recorder writes them."""
    t_ns = 1_700_000_000_000_000_000
    keys = sorted(WANTED) + [(int(i, 16), len(i) == 8) for i in OTHER_IDS]
    out = []
    for _ in range(n):
        t_ns += rng.randrange(1, 400) * 1000
        can_id, extended = rng.choice(keys)
        frame = Frame(t_ns, can_id, extended, rng.randbytes(rng.randrange(9)), False, False,
                      False, "can0")
        out.append(format_candump_line(frame))
    return out


def test_the_scan_answers_for_clean_chunks_and_damaged_unwanted_lines() -> None:
    rng = random.Random(7)
    clean = drive_lines(rng, 1500)
    damaged = list(clean)
    for at in range(10, 1500, 97):  # lines of unwanted IDs the search never looks at
        damaged[at] = "(1.0) can0 123#00 extra words\n"
    damaged[20] = "(1700000000.123456) vcan1 1a0#0102\n"  # lower case, another channel
    for chunk in ("".join(clean), "".join(damaged)):
        compiled = compiled_sparse(chunk)
        assert compiled is not None
        frames, n_unused, cache, _ = compiled
        assert frames and (frames, n_unused, cache) == python_sparse(chunk)


def test_a_log_of_many_chunks_reads_the_same_with_odd_chunks_among_clean_ones() -> None:
    rng = random.Random(11)
    log = drive_lines(rng, 12_000)
    for at in rng.sample(range(len(log)), 12):
        log[at] = rng.choice(["(1.0) can0 20000080#0000000000000000\n", "\n", "garbage\n",
                              "(1.0) can0 1A0#ZZ\n", "(1.0) can0 1A0#00\0\n",
                              "(1.0) can\u00e9 0C4#00\n", "(1.5) can0 130#R\n"])
    text = "".join(log)
    (fast, fast_summary), (slow, slow_summary) = read_both(text)
    assert len(fast) > 4000
    assert fast == slow
    assert fast_summary == slow_summary
    frames, summary = read_candump(io.StringIO(text), WANTED)
    assert list(frames) == fast
    assert summary == fast_summary
