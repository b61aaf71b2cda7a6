"""``replay`` and ``simulate`` never destroy a file, and fail loudly, in one line, safely."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import numpy as np
import pytest

from mu_can.busio import CandumpWriter, open_log
from mu_can.cli.main import main
from mu_can.cli.replay import _realtime_pacer
from mu_can.config import load_config
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames

OLD_TABLE = b"t,mu_fl\n1.0,0.5\n"  # what an earlier run left, to be kept byte for byte
REPOSITORY = Path(__file__).parent.parent


@pytest.fixture(scope="module")
def frames():
    return reference_frames(np.full(4, 0.6), 4.0, sine_steer(0.1, 0.5), other_ids=3)


@pytest.fixture(scope="module")
def drive_log(frames, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("logs") / "drive.log"
    with CandumpWriter(path) as writer:
        writer.write_all(frames)
    return path


@pytest.fixture(scope="module")
def long_log(tmp_path_factory) -> Path:
    """30 s of traffic: long enough that a signal always lands mid-replay under --realtime."""
    path = tmp_path_factory.mktemp("logs") / "long.log"
    with CandumpWriter(path) as writer:
        writer.write_all(reference_frames(np.full(4, 0.6), 30.0, sine_steer(0.1, 0.5)))
    return path


def leftovers(folder: Path) -> list[str]:
    """Temporary files an output left behind."""
    return sorted(p.name for p in folder.iterdir() if ".part" in p.name)


def _default_sigint() -> None:
    """A shell's background job inherits SIGINT ignored, and Python then keeps it so."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def mu_can_process(*args: str, **kwargs: object) -> subprocess.Popen[str]:
    """``mu-can ARGS`` as a process of its own, with SIGINT as at a terminal."""
    return subprocess.Popen([sys.executable, "-m", "mu_can", *args], cwd=REPOSITORY,
                            text=True, preexec_fn=_default_sigint,
                            **kwargs)  # type: ignore[call-overload]


# --- outputs that are inputs -------------------------------------------------------------


@pytest.mark.parametrize("spelling", ["same", "symlink", "hard link", "dotted", "second input"])
def test_an_output_that_is_an_input_is_refused_in_one_line(drive_log, tmp_path, capsys,
                                                           spelling):
    log = tmp_path / "victim.log"
    log.write_bytes(drive_log.read_bytes())
    inputs = [str(log)]
    out = log
    if spelling == "symlink":
        out = tmp_path / "alias.log"
        out.symlink_to(log)
    elif spelling == "hard link":
        out = tmp_path / "alias.log"
        os.link(log, out)
    elif spelling == "dotted":
        (tmp_path / "sub").mkdir()
        out = tmp_path / "sub" / ".." / "victim.log"
    elif spelling == "second input":
        inputs = [str(drive_log), str(log)]
    assert main(["replay", *inputs, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --out") and str(out) in err[0]
    assert log.read_bytes() == drive_log.read_bytes()


# --- outputs appear only when the run ends well ------------------------------------------


def test_a_failed_replay_leaves_the_existing_table_untouched(tmp_path, capsys):
    out = tmp_path / "r.csv"
    out.write_bytes(OLD_TABLE)
    assert main(["replay", str(tmp_path / "nope.log"), "--out", str(out)]) == 1
    assert "nope.log" in capsys.readouterr().err
    assert out.read_bytes() == OLD_TABLE
    assert leftovers(tmp_path) == []


def test_a_good_replay_replaces_both_outputs_and_keeps_their_mode(drive_log, tmp_path):
    table, frames_log = tmp_path / "r.csv", tmp_path / "r.log"
    table.write_bytes(OLD_TABLE)
    table.chmod(0o640)
    assert main(["replay", str(drive_log), "--out", str(table), "--out", str(frames_log)]) == 0
    assert table.read_text().startswith("t,mu_fl,mu_fr") and table.stat().st_mode & 0o777 == 0o640
    assert frames_log.read_text().startswith("(")
    assert leftovers(tmp_path) == []


@pytest.mark.timeout(120)
@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_replay_leaves_the_old_file_and_says_so(long_log, tmp_path, signum,
                                                               code):
    out = tmp_path / "r.csv"
    out.write_bytes(OLD_TABLE)
    process = mu_can_process("replay", str(long_log), "--realtime", "--out", str(out),
                             stderr=subprocess.PIPE)
    # Rows reach the temporary file once its buffer fills: the replay is then under way.
    while not any(tmp_path.glob(".r.*.part.csv")) or not next(
            tmp_path.glob(".r.*.part.csv")).stat().st_size:
        assert process.poll() is None, process.communicate()
        time.sleep(0.02)
    process.send_signal(signum)
    _, err = process.communicate(timeout=60)
    assert process.returncode == code
    assert re.fullmatch(r"interrupted after [1-9][0-9]* steps", err.strip().splitlines()[-1])
    assert out.read_bytes() == OLD_TABLE
    assert leftovers(tmp_path) == []


# --- damaged and empty logs ----------------------------------------------------------------


def test_a_log_with_a_nul_near_its_start_replays(drive_log, tmp_path, capsys):
    lines = drive_log.read_text().splitlines(keepends=True)
    lines.insert(1, "\0" * 512 + lines[1])
    log = tmp_path / "power_cut.log"
    log.write_text("".join(lines))
    out = tmp_path / "r.csv"
    assert main(["replay", str(log), "--out", str(out)]) == 0
    assert "1 malformed (at 2)" in capsys.readouterr().err
    assert len(out.read_text().splitlines()) > 300


def test_an_oversized_timestamp_is_one_malformed_line(drive_log, tmp_path, capsys):
    lines = drive_log.read_text().splitlines(keepends=True)
    lines.insert(5, "(1700000000000.284086) can0 130#0000000000000000\n")
    log = tmp_path / "far.log"
    log.write_text("".join(lines))
    out = tmp_path / "r.csv"
    assert main(["replay", str(log), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "1 malformed (at 6)" in err and "error" not in err
    assert len(out.read_text().splitlines()) > 300


def write_asc(path: Path, frames) -> None:
    writer = can.ASCWriter(path)
    for f in frames:
        writer.on_message_received(can.Message(timestamp=f.t_ns / 1e9,
                                               arbitration_id=f.arbitration_id,
                                               is_extended_id=f.is_extended_id, data=f.data))
    writer.stop()


def nothing_configured(frames, tmp_path: Path) -> Path:
    path = tmp_path / "other.log"
    with CandumpWriter(path) as writer:
        writer.write_all(f._replace(arbitration_id=0x7F0) for f in frames)
    return path


@pytest.mark.parametrize(("make", "warning"), [
    (lambda frames, tmp: tmp / "empty.log", "no CAN record in it"),
    (nothing_configured, "not one configured frame in its"),
    (lambda frames, tmp: tmp / "garbage.asc", "no CAN record in it"),
], ids=["empty", "no configured frame", "garbage asc"])
def test_a_replay_that_reads_no_configured_frame_warns_and_exits_1(frames, tmp_path, capsys,
                                                                    make, warning):
    (tmp_path / "empty.log").write_text("")
    (tmp_path / "garbage.asc").write_text("this is\nno ASC log at all\n")
    log = make(frames, tmp_path)
    out = tmp_path / "r.csv"
    out.write_bytes(OLD_TABLE)
    assert main(["replay", str(log), "--out", str(out)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert f"warning: {log}: {warning}" in "\n".join(err)
    assert err[-1].startswith("error: not one configured frame")
    assert out.read_bytes() == OLD_TABLE
    assert leftovers(tmp_path) == []


def test_a_truncated_blf_replays_what_it_holds_and_warns(frames, tmp_path, capsys):
    whole = tmp_path / "whole.blf"
    with can.BLFWriter(whole) as writer:
        for f in frames:
            writer.on_message_received(can.Message(
                timestamp=f.t_ns / 1e9, arbitration_id=f.arbitration_id,
                is_extended_id=f.is_extended_id, data=f.data))
    cut = tmp_path / "cut.blf"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size * 2 // 3])
    empty = tmp_path / "empty.log"
    empty.write_text("")
    out = tmp_path / "r.csv"
    assert main(["replay", str(cut), str(empty), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert f"warning: {cut}: truncated: " in err
    assert f"warning: {empty}: no CAN record" in err
    assert len(out.read_text().splitlines()) > 100


# --- --realtime through a jump --------------------------------------------------------------


def jumped_log(frames, tmp_path: Path) -> Path:
    """0.3 s of traffic, an hour's gap, 0.3 s more."""
    t0 = frames[0].t_ns
    head = [f for f in frames if f.t_ns - t0 < 300_000_000]
    tail = [f._replace(t_ns=f.t_ns + 3600 * 10**9 - 300_000_000) for f in frames
            if 300_000_000 <= f.t_ns - t0 < 600_000_000]
    path = tmp_path / "jump.log"
    with CandumpWriter(path) as writer:
        writer.write_all([*head, *tail])
    return path


def test_realtime_pacing_takes_the_jump_out_of_the_clock(frames, tmp_path):
    log = jumped_log(frames, tmp_path)
    now = [0]
    slept: list[float] = []

    def sleep(seconds: float) -> None:  # a clock that moves only while the pacer sleeps
        slept.append(seconds)
        now[0] += round(seconds * 1e9)

    replayer = Replayer(Pipeline(load_config(None)), pace=_realtime_pacer(lambda: now[0], sleep))
    stream, summary = open_log(log)
    replayer.feed(stream, summary)
    assert replayer.finish().time_jumps == 1
    assert max(slept) < 0.1
    assert sum(slept) == pytest.approx(0.6, abs=0.05)  # the log's own time, less the hour


@pytest.mark.timeout(60)  # before the fix, this slept through the hour
def test_a_realtime_replay_does_not_sleep_through_a_jump(frames, tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["replay", str(jumped_log(frames, tmp_path)), "--realtime", "--out", str(out)]) == 0
    assert "time jumps: 1" in capsys.readouterr().err


# --- errors that name their file, and quiet pipes -----------------------------------------


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize("name", ["full.csv", "full.log"])
def test_a_full_disk_names_the_output(drive_log, tmp_path, capsys, name):
    out = tmp_path / name
    out.symlink_to("/dev/full")  # every write there fails with ENOSPC
    assert main(["replay", str(drive_log), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {out}: cannot write: No space left on device"]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.timeout(120)
def test_a_full_stdout_is_named(drive_log):
    with open("/dev/full", "w") as full:
        result = subprocess.run([sys.executable, "-m", "mu_can", "replay", str(drive_log)],
                                cwd=REPOSITORY, stdout=full, stderr=subprocess.PIPE,
                                text=True, timeout=100)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "error: stdout: cannot write: No space left on device"]


def test_a_missing_output_folder_is_named_before_the_replay(drive_log, tmp_path, capsys):
    out = tmp_path / "no" / "such" / "r.csv"
    assert main(["replay", str(drive_log), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {out}: cannot create: No such file or directory"]


@pytest.mark.timeout(120)
def test_a_closed_pipe_on_stdout_ends_the_replay_quietly(long_log):
    process = mu_can_process("replay", str(long_log), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
    assert process.stdout is not None and process.stderr is not None
    assert process.stdout.readline().startswith("t,mu_fl")  # like `| head -1`
    process.stdout.close()
    err = process.stderr.read()
    assert process.wait(timeout=60) == 141
    assert "Traceback" not in err and "Broken pipe" not in err and "error" not in err


@pytest.mark.timeout(120)
def test_a_closed_stdout_is_a_usage_error(drive_log):
    result = subprocess.run(["sh", "-c", 'exec "$0" "$@" >&-', sys.executable, "-m", "mu_can",
                             "replay", str(drive_log)],
                            cwd=REPOSITORY, capture_output=True, text=True, timeout=100)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "error: stdout is closed: give --out FILE.csv for the estimate table"]


# --- simulate -------------------------------------------------------------------------------


def test_an_absurd_duration_is_a_usage_error(tmp_path, capsys):
    out = tmp_path / "x.log"
    assert main(["simulate", "--scenario", "cruise", "--duration", "1e12",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --duration 1e+12: at most 3600 s")
    assert not out.exists()


def test_simulate_puts_log_and_truth_in_place_together(tmp_path, capsys):
    out = tmp_path / "x.log"
    out.write_bytes(b"an earlier log\n")
    (tmp_path / "x.truth.csv").mkdir()  # the truth table cannot be written
    argv = ["simulate", "--scenario", "cruise", "--duration", "0.5", "--out", str(out)]
    assert main(argv) == 1
    assert "x.truth.csv: cannot create" in capsys.readouterr().err
    assert out.read_bytes() == b"an earlier log\n"
    assert leftovers(tmp_path) == []
    (tmp_path / "x.truth.csv").rmdir()
    assert main(argv) == 0
    assert out.read_text().startswith("(") and (tmp_path / "x.truth.csv").exists()
    assert leftovers(tmp_path) == []


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_simulate_names_a_full_output(tmp_path, capsys):
    out = tmp_path / "full.blf"
    out.symlink_to("/dev/full")
    assert main(["simulate", "--scenario", "cruise", "--duration", "0.5", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {out}: cannot write: No space left on device"]


@pytest.mark.timeout(120)
def test_an_interrupted_simulate_leaves_log_and_truth_as_they_were(tmp_path, capsys):
    out, truth = tmp_path / "x.log", tmp_path / "x.truth.csv"
    out.write_bytes(b"an earlier log\n")
    truth.write_bytes(b"its truth\n")
    running = threading.Event()
    running.set()

    def interrupt() -> None:  # SIGINT, so that a late one could only stop the test run
        if running.is_set():
            os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.5, interrupt)  # the 300 s drive takes seconds to simulate
    # SIGINT as at a terminal, also where the test run inherited it ignored
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer.start()
    try:
        code = main(["simulate", "--scenario", "cruise", "--duration", "300", "--out", str(out)])
    finally:
        running.clear()
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert code == 130
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith("interrupted while ")
    assert out.read_bytes() == b"an earlier log\n" and truth.read_bytes() == b"its truth\n"
    assert leftovers(tmp_path) == []
