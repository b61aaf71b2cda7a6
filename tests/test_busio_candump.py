"""candump reader and writer: round trips, every odd line kind, python-can agreement."""

from __future__ import annotations

import gzip
import io
import random
from pathlib import Path

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.busio import CandumpWriter, Frame, format_candump_line, read_candump
from mu_can.busio._candump_lines import LineClassifier, frames_by_line
from mu_can.busio.summary import SKIP_REASONS, LogSummary

T0_NS = 1_700_000_000_000_000_000


def data_frame(t_ns: int, can_id: int, extended: bool, data: bytes, channel: str = "can0") -> Frame:
    return Frame(t_ns, can_id, extended, data, False, False, False, channel)


def random_frames(rng: random.Random, n: int) -> list[Frame]:
    frames = []
    t_ns = T0_NS
    for _ in range(n):
        t_ns += rng.randrange(1, 5000) * 1000
        extended = rng.random() < 0.3
        can_id = rng.randrange(0x20000000 if extended else 0x800)
        frames.append(data_frame(t_ns, can_id, extended, rng.randbytes(rng.randrange(9))))
    return frames


def read_all(source: object, wanted: object = None) -> tuple[list[Frame], LogSummary]:
    frames, summary = read_candump(source, wanted)  # type: ignore[arg-type]
    return list(frames), summary


def test_writer_output_is_candump_text() -> None:
    assert (
        format_candump_line(
            data_frame(T0_NS + 123_456_000, 0x123, False, bytes.fromhex("DEADBEEF"))
        )
        == "(1700000000.123456) can0 123#DEADBEEF\n"
    )
    line = format_candump_line(data_frame(1_500, 0x1ABCDEF, True, b""), channel="vcan1")
    assert line == "(0.000002) vcan1 01ABCDEF#\n"  # 1.5 us rounds half up


@pytest.mark.parametrize(
    "frame",
    [
        Frame(0, 0x123, False, b"", True, False, False, "can0"),
        Frame(0, 0x123, False, b"", False, True, False, "can0"),
        Frame(-1, 0x123, False, b"", False, False, False, "can0"),
        Frame(0, 0x800, False, b"", False, False, False, "can0"),
        Frame(0, 0x20000000, True, b"", False, False, False, "can0"),
        Frame(0, 0x123, False, bytes(9), False, False, False, "can0"),
    ],
)
def test_writer_rejects_what_candump_cannot_say(frame: Frame) -> None:
    with pytest.raises(ValueError):
        format_candump_line(frame)


def test_round_trip_is_exact_and_bytes_are_reproducible(tmp_path: Path) -> None:
    frames = random_frames(random.Random(1), 5000)
    paths = [tmp_path / "a.log", tmp_path / "b.log"]
    for path in paths:
        with CandumpWriter(path) as writer:
            assert writer.write_all(frames) == len(frames)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    back, summary = read_all(paths[0])
    assert back == frames
    assert summary.complete and summary.records == summary.frames == len(frames)
    assert summary.skipped == 0


ODD_LOG = """\
(1700000000.000100) can0 123#DEADBEEF
(1700000000.000200) can0 00000123#0102

(1700000000.000300) can0 123#R
(1700000000.000400) can0 12345678#R5
(1700000000.000500) can0 123##1DEADBEEF
(1700000000.000600) can0 20000080#0000000000000000
(1700000000.000700) can0 321#1122334455667788_C
DROPCOUNT: dropped 3 CAN frames on 'can0' socket (total drops 3)
(1700000000.000800) can0 123#ABC
(1700000000.000900) can0 123#ZZ
this is not a candump line
(1700000000.001000) can0 1234#00
(1700000000.001100) can0 800#00
(1700000000.001200) can0 123#112233445566778899
(1700000000.001300) can0 123#1122_C
   \t
(1700000000.001400) can0 456#01 R
(1700000000.001500) can0 12345#10:00:00000000#00
(1700000000.001600) can0 40000000#00
(1700000000.0016 can0 123#00
(1700000000.001700) can0 123#CAFE"""


def test_every_odd_line_kind_is_counted_at_its_line() -> None:
    frames, summary = read_all(io.StringIO(ODD_LOG + "\n(1700000000.0018"))
    assert frames == [
        data_frame(T0_NS + 100_000, 0x123, False, bytes.fromhex("DEADBEEF")),
        data_frame(T0_NS + 200_000, 0x123, True, bytes.fromhex("0102")),
        data_frame(T0_NS + 700_000, 0x321, False, bytes.fromhex("1122334455667788")),
        data_frame(T0_NS + 1_400_000, 0x456, False, b"\x01"),
        data_frame(T0_NS + 1_700_000, 0x123, False, bytes.fromhex("CAFE")),
    ]
    assert summary.first_records == {
        "blank": [3, 17],
        "remote": [4, 5],
        "fd": [6],
        "error_frame": [7],
        "raw_dlc": [8],
        "dropcount": [9],
        "malformed": [10, 11, 12, 13, 14],
        "xl": [19],
        "truncated": [23],
    }
    # Only the first five line numbers are kept: malformed are lines 10-16, 20 and 21.
    assert summary.counts == {
        "blank": 2,
        "remote": 2,
        "fd": 1,
        "error_frame": 1,
        "raw_dlc": 1,
        "dropcount": 1,
        "malformed": 9,
        "xl": 1,
        "truncated": 1,
    }
    assert summary.dropped_frames == 3
    assert summary.records == 23
    assert summary.records == summary.frames + summary.skipped
    assert summary.complete
    assert "incomplete" not in summary.describe()


@pytest.mark.parametrize(
    "line",
    [
        "(1.0) can0 123",
        "(1.0) can0 123#00 extra words",
        "(1.0) (2.0) can0 123#00",
        "(1.0) c(0 1#0",
        "(1.0) can0 5D:D#00",
        "(1.0) can0 0x1#00",
        "(1.0) can0 +12#00",
    ],
)
def test_chunks_of_one_odd_line_kind_are_all_counted(line: str) -> None:
    frames, summary = read_all(io.StringIO((line + "\n") * 3000))
    assert frames == []
    assert summary.counts == {"malformed": 3000}


def test_unterminated_last_line_is_used_when_whole() -> None:
    frames, summary = read_all(io.StringIO("(1.5) can0 7FF#01\n(2.25) can0 7FF#02"))
    assert [f.t_ns for f in frames] == [1_500_000_000, 2_250_000_000]
    assert summary.records == 2 and summary.skipped == 0


def test_timestamps_of_any_layout_are_exact_integer_ns() -> None:
    text = (
        "(8999999999.999999) can0 123#00\n(0.5) can0 123#00\n(12.123456789) can0 123#00\n"
        "(1700000000) can0 123#00\n(-1.0) can0 123#00\n(1.0000000001) can0 123#00\n"
        "(9000000000.000000) can0 123#00\n"  # beyond an int64 of ns, near enough
    )
    frames, summary = read_all(io.StringIO(text))
    assert [f.t_ns for f in frames] == [
        8_999_999_999_999_999_000,
        500_000_000,
        12_123_456_789,
        1_700_000_000_000_000_000,
    ]
    assert summary.first_records == {"malformed": [5, 6, 7]}


def test_frame_format_comes_from_the_text() -> None:
    text = "(1.0) can0 001#00\n(1.0) can0 00000001#00\n(1.0) can0 1FFFFFFF#00\n(1.0) can0 7ff#00\n"
    frames, _ = read_all(io.StringIO(text))
    assert [(f.arbitration_id, f.is_extended_id) for f in frames] == [
        (1, False),
        (1, True),
        (0x1FFFFFFF, True),
        (0x7FF, False),
    ]


def test_wanted_ids_filter_counts_the_rest_as_unused(tmp_path: Path) -> None:
    frames = random_frames(random.Random(2), 3000)
    path = tmp_path / "bus.log"
    with CandumpWriter(path) as writer:
        writer.write_all(frames)
    wanted = {(f.arbitration_id, f.is_extended_id) for f in frames[:10]}
    got, summary = read_all(path, wanted)
    assert got == [f for f in frames if (f.arbitration_id, f.is_extended_id) in wanted]
    assert summary.counts["unused"] == len(frames) - len(got)
    assert summary.records == summary.frames + summary.skipped
    with pytest.raises(ValueError, match="0x800"):
        read_candump(path, [(0x800, False)])


@pytest.mark.parametrize("n_wanted", [5, 50])  # 5: the sparse search, 50: column-wise
def test_batch_and_line_paths_agree_on_a_dirty_log(n_wanted: int) -> None:
    rng = random.Random(3)
    odd = ODD_LOG.splitlines()
    lines = [format_candump_line(f) for f in random_frames(rng, 20_000)]
    for _ in range(60):
        lines.insert(rng.randrange(len(lines)), rng.choice(odd) + "\n")
    text = "".join(lines)
    wanted = {(f.arbitration_id, f.is_extended_id)
              for f in random_frames(random.Random(3), 50)[:n_wanted]}
    for wanted_ids in (None, wanted):
        fast, fast_summary = read_all(io.StringIO(text), wanted_ids)
        reference = LogSummary("reference")
        classifier = LineClassifier(reference, None if wanted_ids is None else frozenset(wanted))
        slow = list(frames_by_line(text.splitlines(), 1, classifier))
        assert fast == slow
        assert fast_summary.records == reference.records == len(lines)
        assert fast_summary.frames == reference.frames
        # the sparse search counts a damaged line of an unwanted ID as unused, not malformed
        coarse = ("unused", "malformed") if n_wanted <= 16 and wanted_ids else ("unused",)
        skipped = {k: v for k, v in fast_summary.counts.items() if k not in coarse}
        assert skipped == {k: v for k, v in reference.counts.items() if k not in coarse}
        assert sum(fast_summary.counts.get(k, 0) for k in coarse) == sum(
            reference.counts.get(k, 0) for k in coarse)


@pytest.mark.parametrize("odd_line", [
    "(1.5) can0 1a0#0102\n",  # a wanted ID in lower case
    "(1.5) 1A0#x 1A0#0102\n",  # a channel word that the search finds too
    "(1.5) can0 20000080#0000000000000000\n",  # an error frame, found in the same search
    "(1700000003.719100) 20000 1A0#0102\n",  # a channel the error-frame search finds
])
def test_the_sparse_search_agrees_with_the_line_path(odd_line: str) -> None:
    lines = [format_candump_line(f) for f in random_frames(random.Random(5), 3000)]
    lines[1500] = odd_line
    text = "".join(lines)
    wanted = frozenset({(0x1A0, False), (0x0C4, False), (0x130, False)})
    fast, fast_summary = read_all(io.StringIO(text), set(wanted))
    reference = LogSummary("reference")
    slow = list(frames_by_line(text.splitlines(), 1, LineClassifier(reference, wanted)))
    assert fast == slow
    assert fast_summary.counts == reference.counts


def test_gzip_and_overlong_garbage(tmp_path: Path) -> None:
    frames = random_frames(random.Random(4), 100)
    text = "".join(map(format_candump_line, frames))
    path = tmp_path / "x.log.gz"
    with gzip.open(path, "wt", encoding="ascii") as out:
        out.write(text[: len(text) // 2] + "x" * (3 << 20) + "\n" + text[len(text) // 2 :])
    got, summary = read_all(path)
    # The line cut in two by the garbage is lost: its head with the garbage, then its tail.
    assert got == frames[:49] + frames[50:]
    assert summary.first_records == {"malformed": [50, 51]}
    assert summary.records == len(frames) + 1


frame_st = st.builds(
    lambda extended, std_id, ext_id, data, dt_us: (
        extended,
        ext_id if extended else std_id,
        data,
        dt_us,
    ),
    st.booleans(),
    st.integers(0, 0x7FF),
    st.integers(0, 0x1FFFFFFF),
    st.binary(max_size=8),
    st.integers(0, 10**7),
)


@settings(max_examples=60)
@given(st.lists(frame_st, min_size=1, max_size=60), st.integers(0, 2**32))
def test_python_can_writer_output_reads_back_like_python_can_reads_it(
    specs: list[tuple[bool, int, bytes, int]], seed: int
) -> None:
    t_us = 1_700_000_000_000_000 + seed
    expected = []
    buffer = io.StringIO()
    writer = can.CanutilsLogWriter(buffer, channel="vcan0")
    for extended, can_id, data, dt_us in specs:
        t_us += dt_us
        message = can.Message(
            timestamp=t_us / 1e6, arbitration_id=can_id, is_extended_id=extended, data=data
        )
        writer.on_message_received(message)
        expected.append(data_frame(t_us * 1000, can_id, extended, data, "vcan0"))
    text = buffer.getvalue()
    ours, summary = read_all(io.StringIO(text))
    assert ours == expected
    assert summary.skipped == 0
    theirs = list(can.CanutilsLogReader(io.StringIO(text)))
    assert [(m.arbitration_id, m.is_extended_id, bytes(m.data)) for m in theirs] == [
        (f.arbitration_id, f.is_extended_id, f.data) for f in ours
    ]
    assert all(abs(m.timestamp * 1e9 - f.t_ns) < 1000 for m, f in zip(theirs, ours, strict=True))


@settings(max_examples=60)
@given(
    st.lists(frame_st, min_size=0, max_size=40),
    st.lists(st.tuples(st.integers(0, 40), st.text(max_size=40)), max_size=10),
)
def test_garbage_lines_are_counted_never_fatal(
    specs: list[tuple[bool, int, bytes, int]], garbage: list[tuple[int, str]]
) -> None:
    expected = [
        data_frame(T0_NS + i * 1000, can_id, extended, data)
        for i, (extended, can_id, data, _) in enumerate(specs)
    ]
    lines = [format_candump_line(frame) for frame in expected]
    for position, junk in garbage:
        lines.insert(min(position, len(lines)), junk.replace("\n", " ").replace("\r", " ") + "\n")
    frames, summary = read_all(io.StringIO("".join(lines)))
    assert summary.complete
    assert summary.records == len(lines)
    assert summary.records == summary.frames + summary.skipped
    assert set(summary.counts) <= SKIP_REASONS | {"raw_dlc"}
    # Garbage may itself parse as a frame, but never hides a good line's frame.
    remaining = iter(frames)
    assert all(any(frame == got for got in remaining) for frame in expected)
