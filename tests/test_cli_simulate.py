"""``mu-can simulate`` end to end: logs, truth, replay, determinism, bus and usage errors."""

from __future__ import annotations

import csv
import threading
import uuid

import can
import pytest

from mu_can.busio import Frame
from mu_can.cli.main import main
from mu_can.simulation.output import send_realtime
from mu_can.simulation.scenarios import SCENARIOS
from mu_can.simulation.truth import TRUTH_COLUMNS


def simulate(tmp_path, name="drive.log", *extra):
    out = tmp_path / name
    args = ["simulate", "--scenario", "paper_wet", "--duration", "6", "--out", str(out), *extra]
    assert main(args) == 0
    return out


def test_log_and_truth_are_accepted_by_replay(tmp_path, capsys):
    log = simulate(tmp_path)
    truth = tmp_path / "drive.truth.csv"
    with truth.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert tuple(rows[0]) == TRUTH_COLUMNS
    assert len(rows) == 600
    assert float(rows[0]["t"]) == 1_700_000_000.0
    assert {float(r["mu_fl"]) for r in rows} == {0.6}
    assert max(float(r["util_fl"]) for r in rows) <= 1.0
    capsys.readouterr()
    table = tmp_path / "estimate.csv"
    assert main(["replay", str(log), "--out", str(table)]) == 0
    assert "rejected: none" in capsys.readouterr().err
    assert len(table.read_text().splitlines()) > 590


def test_same_arguments_give_identical_bytes(tmp_path):
    runs = []
    for k in range(2):
        (tmp_path / str(k)).mkdir()
        runs.append(simulate(tmp_path / str(k), "d.log", "--seed", "7",
                             "--friction-scaling", "similar"))
    assert runs[0].read_bytes() == runs[1].read_bytes()
    truths = [p.with_name("d.truth.csv").read_bytes() for p in runs]
    assert truths[0] == truths[1]
    other = simulate(tmp_path, "other.log", "--seed", "8", "--friction-scaling", "similar")
    assert other.read_bytes() != runs[0].read_bytes()


def test_bench_tyre_changes_the_plant_and_reference_is_the_default(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    default = simulate(tmp_path / "a", "d.log")
    reference = simulate(tmp_path / "b", "d.log", "--bench-tyre", "reference")
    assert default.read_bytes() == reference.read_bytes()
    peaky = simulate(tmp_path, "peaky.log", "--bench-tyre", "peaky")
    assert peaky.read_bytes() != default.read_bytes()
    # same road, other tyre: the friction used differs for the same manoeuvre
    util = [[float(r["util_fl"]) for r in csv.DictReader(path.with_name(
        path.stem + ".truth.csv").open(newline=""))] for path in (default, peaky)]
    assert util[0] != util[1]


def test_python_can_formats_are_written(tmp_path):
    log = simulate(tmp_path, "drive.asc")
    with can.LogReader(str(log)) as reader:
        messages = list(reader)
    assert len(messages) > 1000
    assert not any(m.is_extended_id for m in messages)


@pytest.mark.parametrize("args, message", [
    (["--scenario", "moon"], "unknown"),
    (["--scenario", "cruise"], "--out"),
    (["--scenario", "cruise", "--out", "x.xyz"], "unknown log format"),
    (["--scenario", "cruise", "--bus", "virtual"], "INTERFACE:CHANNEL"),
    (["--scenario", "cruise", "--out", "x.log", "--duration", "-1"], "positive"),
    (["--scenario", "cruise", "--out", "x.log", "--fault", "melt:IMU:1"], "kind"),
    (["--scenario", "cruise", "--out", "x.log", "--fault", "stuck:NOPE:1"], "no signal"),
])
def test_usage_errors_exit_2_with_one_line(args, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and message in err[0]


def test_help_lists_every_scenario(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["simulate", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert all(name in text for name in SCENARIOS)


def test_cli_sends_onto_a_virtual_bus():
    channel = f"sim-{uuid.uuid4().hex}"
    with can.Bus(interface="virtual", channel=channel) as receiver:
        assert main(["simulate", "--scenario", "cruise", "--duration", "0.2",
                     "--bus", f"virtual:{channel}"]) == 0
        received = []
        while (message := receiver.recv(timeout=0.1)) is not None:
            received.append(message)
    assert len(received) == 70  # 3 x 20 frames at 10 ms, 10 at 20 ms


def test_realtime_sender_keeps_absolute_deadlines():
    frames = [Frame(1_000_000_000 + k * 10_000_000, 0x123, False, b"\x01", False, False, False,
                    "can0") for k in range(5)]
    now = [0]
    sleeps = []

    def clock():
        return now[0]

    def sleep(seconds):
        sleeps.append(seconds)
        now[0] += round(seconds * 1e9) + 2_000_000  # every wake-up 2 ms late

    class Bus:
        sent: list[can.Message] = []

        def send(self, message):
            self.sent.append(message)

    bus = Bus()
    assert send_realtime(bus, frames, clock, sleep) == 5  # type: ignore[arg-type]
    # late wake-ups shorten the next sleep instead of delaying every later frame
    assert sleeps == pytest.approx([0.01, 0.008, 0.008, 0.008])
    stop = threading.Event()
    stop.set()
    assert send_realtime(bus, frames, clock, sleep, stop) == 0  # type: ignore[arg-type]
