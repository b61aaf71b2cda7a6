"""A run of frames decoded in one compiled call is decoded as the per-frame path does, whose
E2E checks are the ``e2e`` library's: the same accepted and rejected frames, the same values,
the same steps' inputs and tables."""

from __future__ import annotations

import io
from pathlib import Path

import e2e
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mu_can.busio import Frame, LogSummary, format_candump_line
from mu_can.busio.candump import FrameStream
from mu_can.busio.frames import FrameBatch
from mu_can.cli.main import main
from mu_can.config import load_config
from mu_can.decoding import REFERENCE_DBC, load_database
from mu_can.decoding.database import message_layout
from mu_can.decoding.decoder import COUNT_NAMES
from mu_can.decoding.e2e import E2EProfile, message_e2e
from mu_can.decoding.frame_runs import p01_crc, p02_crc
from mu_can.estimator.signals import N_SIGNALS
from mu_can.loop.estimate_table import EstimateTableWriter
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames

CONFIG = load_config(None)
DRIVE = reference_frames(np.full(4, 0.8), 1.0, sine_steer(0.06, 0.5))
# the configured messages' frames of a drive, to vary: two of Profile 1, one of Profile 2
TEMPLATES = {(f.arbitration_id, f.is_extended_id): f.data for f in DRIVE[:3]}
UNCONFIGURED = (0x300, False)


E2E_CONFIGS = {
    (m.frame_id, m.is_extended_frame): message_e2e(message_layout(m))
    for m in load_database([REFERENCE_DBC]).messages
    if (m.frame_id, m.is_extended_frame) in TEMPLATES
}


def payload_of(key: tuple[int, bool], kind: int, counter: int, noise: bytes) -> bytes:
    """A payload of the message ``key``: protected with ``counter`` by the e2e library (its
    signals the drive's or ``noise``), random, one byte short, or with a bit flipped."""
    if key == UNCONFIGURED:
        return noise[:8]
    template = TEMPLATES[key]
    data = bytearray(template if kind % 2 == 0 else noise[: len(template)].ljust(len(template),
                                                                                  b"\0"))
    config = E2E_CONFIGS[key]
    data[1] = (data[1] & 0xF0) | counter  # 15 too: Profile 1 rejects it even with its CRC
    if config.profile is E2EProfile.P01:
        e2e.p01.e2e_p01_protect(data, config.data_id, increment_counter=False)
    else:
        e2e.p02.e2e_p02_protect(data, config.data_id_list, increment_counter=False)
    if kind == 2:
        return bytes(data[:-1])
    if kind == 3:
        data[len(data) - 1] ^= 0x10
    if kind == 4:
        return noise[: len(template)].ljust(len(template), b"\0")
    return bytes(data)


frame_specs = st.lists(
    st.tuples(st.sampled_from([*sorted(TEMPLATES), UNCONFIGURED]),
              st.sampled_from([0, 0, 0, 0, 1, 1, 2, 3, 4]), st.integers(0, 15),
              st.binary(min_size=8, max_size=8),
              st.sampled_from([0, 1_000, 3_300_000, 9_000_000, 40_000_000, 2 * 10**9,
                               -3 * 10**9])),
    min_size=1, max_size=300)


def frames_of(specs: list[tuple[tuple[int, bool], int, int, bytes, int]]) -> list[Frame]:
    t_ns = 1_700_000_000 * 10**9
    frames = []
    for key, kind, counter, noise, dt_ns in specs:
        t_ns += dt_ns
        frames.append(Frame(t_ns, key[0], key[1], payload_of(key, kind, counter, noise), False,
                            False, False, "can0"))
    return frames


def batch_of(frames: list[Frame]) -> FrameBatch:
    keys = tuple(sorted({(f.arbitration_id, f.is_extended_id) for f in frames}))
    stops = np.cumsum([len(f.data) for f in frames], dtype=np.int64)
    return FrameBatch(
        np.array([f.t_ns for f in frames], dtype=np.int64),
        np.array([keys.index((f.arbitration_id, f.is_extended_id)) for f in frames],
                 dtype=np.int64),
        keys, np.frombuffer(b"".join(f.data for f in frames), dtype=np.uint8).copy(),
        stops - [len(f.data) for f in frames], stops, "can0")


def replay(chunks: list[list[Frame]], batches: bool) -> tuple[str, list[str], dict[str, int],
                                                              np.ndarray]:
    """The table, summary, decoder counts and final inputs of a replay of ``chunks``, as
    batches or frame by frame."""
    pipeline = Pipeline(CONFIG)
    table = io.StringIO()
    replayer = Replayer(pipeline, EstimateTableWriter(table))
    for chunk in chunks:
        replayer.feed(FrameStream(iter([batch_of(chunk)])) if batches else iter(chunk),
                      LogSummary("log"))
    summary = replayer.finish()
    inputs = np.empty(N_SIGNALS)
    pipeline.decoder.inputs_at(chunks[-1][-1].t_ns, inputs)
    return table.getvalue(), summary.lines(), pipeline.decoder.counts, inputs


@settings(max_examples=60, deadline=None)
@given(frame_specs, st.integers(1, 3))
def test_a_run_accepts_rejects_and_decodes_as_the_per_frame_path(specs, n_chunks: int) -> None:
    frames = frames_of(specs)
    cut = max(1, len(frames) // n_chunks)
    chunks = [frames[k : k + cut] for k in range(0, len(frames), cut)]
    table, lines, counts, inputs = replay(chunks, batches=True)
    table_ref, lines_ref, counts_ref, inputs_ref = replay(chunks, batches=False)
    assert counts == counts_ref
    assert np.array_equal(inputs, inputs_ref, equal_nan=True)
    assert lines == lines_ref
    assert table == table_ref


@settings(max_examples=300)
@given(st.binary(min_size=2, max_size=8), st.integers(0, 0xFFFF), st.binary(min_size=16,
                                                                         max_size=16))
def test_the_compiled_crcs_are_the_e2e_library_s(payload: bytes, data_id: int,
                                                 data_id_list: bytes) -> None:
    p01, p02 = bytearray(payload), bytearray(payload)
    e2e.p01.e2e_p01_protect(p01, data_id, increment_counter=False)
    e2e.p02.e2e_p02_protect(p02, data_id_list, increment_counter=False)
    assert p01_crc(np.frombuffer(bytes(p01), dtype=np.uint8), data_id) == p01[0]
    assert p02_crc(np.frombuffer(bytes(p02), dtype=np.uint8),
                   np.frombuffer(data_id_list, dtype=np.uint8)) == p02[0]


def test_the_runs_see_every_reason_and_a_full_queue() -> None:
    specs = [(key, kind, (7 * k) % 16, bytes([k % 256] * 8), 3_300_000)
             for k in range(4000) for key, kind in [(sorted(TEMPLATES)[k % 3], k % 5)]]
    frames = frames_of(specs)
    table, lines, counts, _ = replay([frames], batches=True)
    assert (table, lines, counts) == replay([frames], batches=False)[:3]
    assert all(counts[name] for name in ("used", "wrong_dlc", "crc", "counter"))
    assert len(table.splitlines()) > 1024  # more steps than the queue holds
    assert set(counts) == set(COUNT_NAMES)


def test_a_log_with_odd_chunks_among_clean_ones_replays_as_step_by_step(tmp_path: Path,
                                                                        capsys) -> None:
    frames = reference_frames(np.full(4, 0.6), 30.0, sine_steer(0.1, 0.5), other_ids=3)
    lines = [format_candump_line(f) for f in frames]
    for at in range(2000, len(lines), 4000):  # an error frame or garbage every few chunks
        lines.insert(at, "(1700000000.5) can0 20000080#0000000000000000\n" if at % 8000
                     else "garbage\n")
    n = len(frames)
    lines[n // 2 : n // 2] = [format_candump_line(f._replace(t_ns=f.t_ns + 10**12))
                              for f in frames[n // 2 : n // 2 + 900]]  # a jump and back
    log = tmp_path / "odd.log"
    log.write_text("".join(lines), encoding="ascii")
    runs, alone = tmp_path / "runs.csv", tmp_path / "alone.csv"
    assert main(["replay", str(log), "--out", str(runs)]) == 0
    summary_runs = capsys.readouterr().err
    # with output frames asked for, every step runs on its own and every frame alone
    assert main(["replay", str(log), "--out", str(alone), "--out",
                 str(tmp_path / "frames.log")]) == 0
    summary_alone = capsys.readouterr().err
    assert runs.read_bytes() == alone.read_bytes()
    assert summary_runs.splitlines() == [line for line in summary_alone.splitlines()
                                         if not line.startswith("output frames:")]
    assert "time jumps: 2" in summary_runs and "error_frame" in summary_runs


def test_a_batch_iterates_as_the_frames_it_holds() -> None:
    frames = [*DRIVE[:50], Frame(5, 0x1ABCDEF, True, b"", False, False, False, "can0")]
    assert list(FrameStream(iter([batch_of(frames)]))) == frames
