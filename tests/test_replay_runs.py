"""Replay runs its steps in runs when nothing waits on each: the table must stay what the
daemon's step-by-step path writes, bit for bit, through every rare path of a step."""

from __future__ import annotations

import io
from pathlib import Path

import cantools
import numpy as np
import pytest
import yaml

from mu_can.busio import CandumpWriter, Frame
from mu_can.cli.main import main
from mu_can.config import default_config_path
from mu_can.decoding import REFERENCE_DBC
from mu_can.decoding.database import message_layout
from mu_can.decoding.e2e import message_e2e, protect
from mu_can.estimator.status import Status
from mu_can.loop.estimate_table import EstimateTableWriter
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames

HOUR_NS = 3600 * 10**9
_IMU = cantools.database.load_file(REFERENCE_DBC).get_message_by_name("IMU")


@pytest.fixture(scope="module")
def eventful_log(tmp_path_factory) -> Path:
    """A drive through what makes a step rare: a corrupted frame (CRC), repeated frames
    (alive counter, RELEARNING), a dropout (stale inputs), a yaw rate of the wrong sign
    (implausible inputs: what was learnt discarded), time running backwards and an hour's
    jump, after a crawl at the start (LOW_SPEED, v_y restarted)."""
    mu = np.full(4, 0.6)
    frames = reference_frames(mu, 12.0, sine_steer(0.1, 0.5), other_ids=3)
    crawl = reference_frames(mu, 3.0, sine_steer(0.05, 0.5), speed_mps=1.0,
                             start_ns=frames[0].t_ns - 4 * 10**9, seed=2)
    n = len(frames)
    corrupted = frames[n // 10]._replace(
        data=bytes([frames[n // 10].data[0] ^ 0xFF, *frames[n // 10].data[1:]]))
    doubled = [f for frame in frames[n // 5 : n // 5 + 30] for f in (frame, frame)]
    dropout = [f for f in frames[n // 4 : n // 3] if f.t_ns < frames[n // 4].t_ns + 3 * 10**8
               or f.t_ns > frames[n // 4].t_ns + 6 * 10**8]
    flipped = [_flip_yaw_rate(f) for f in frames[n // 3 : n // 2]]
    log = [
        *crawl, *frames[: n // 10], corrupted, *frames[n // 10 + 1 : n // 5], *doubled,
        *frames[n // 5 + 30 : n // 4], *dropout, *flipped,
        *(f._replace(t_ns=f.t_ns - 2 * 10**9) for f in frames[n // 2 : 3 * n // 4]),
        *(f._replace(t_ns=f.t_ns + HOUR_NS) for f in frames[3 * n // 4 :]),
    ]
    path = tmp_path_factory.mktemp("logs") / "eventful.log"
    with CandumpWriter(path) as writer:
        writer.write_all(log)
    return path


def _flip_yaw_rate(frame: Frame) -> Frame:
    """The frame, its yaw rate negated if it is the IMU's, its E2E protection redone."""
    if frame.arbitration_id != _IMU.frame_id or frame.is_extended_id:
        return frame
    values = _IMU.decode(frame.data, decode_choices=False)
    values["YAW_RATE"] = -values["YAW_RATE"]
    data = bytearray(_IMU.encode(values, strict=False))
    protect(message_e2e(message_layout(_IMU)), data, frame.data[1] & 0x0F)
    return frame._replace(data=bytes(data))


@pytest.fixture(scope="module", params=["auto", "exact"])
def config(request, tmp_path_factory) -> Path:
    """The packaged configuration, with both tyre-model forms (auto) or one."""
    top = yaml.safe_load(default_config_path().read_text(encoding="utf-8"))
    top["dbc"] = str((default_config_path().parent / top["dbc"]).resolve())
    top["filter"]["model"] = request.param
    path = tmp_path_factory.mktemp("config") / f"{request.param}.yaml"
    path.write_text(yaml.safe_dump(top), encoding="utf-8")
    return path


def test_the_table_is_the_one_written_step_by_step(eventful_log, config, tmp_path, capsys):
    # with output frames asked for, every step runs on its own, as in the daemon
    alone = tmp_path / "alone.csv"
    assert main(["replay", str(eventful_log), "--config", str(config), "--out", str(alone),
                 "--out", str(tmp_path / "frames.log")]) == 0
    summary_alone = capsys.readouterr().err
    runs = tmp_path / "runs.csv"
    assert main(["replay", str(eventful_log), "--config", str(config), "--out", str(runs)]) == 0
    summary_runs = capsys.readouterr().err
    assert runs.read_bytes() == alone.read_bytes()
    assert summary_runs.splitlines() == [line for line in summary_alone.splitlines()
                                         if not line.startswith("output frames:")]
    statuses = [int(line.rsplit(",", 8)[1]) for line in runs.read_text().splitlines()[1:]]
    seen = 0
    for status in statuses:
        seen |= status
    for bit in (Status.INPUT_INTEGRITY, Status.RELEARNING, Status.INPUTS_STALE,
                Status.LOW_SPEED, Status.INPUTS_IMPLAUSIBLE | Status.SIGN_SUSPECT):
        assert seen & bit, bit.name  # the drive went through the rare path
    assert "time jumps: 2" in summary_runs


def test_rows_written_at_once_are_the_rows_written_one_by_one():
    rng = np.random.default_rng(3)
    n = 40
    t_ns = np.array([-1_500_000, -999, 0, 999, 1_000, *range(10**15, 10**15 + 35 * 10**7,
                                                                 10**7)], dtype=np.int64)
    statuses = rng.integers(0, 1 << 20, n)
    rows = rng.normal(0.5, 0.4, (n, 15))
    rows[0, 3] = np.nan
    one_by_one, at_once = io.StringIO(), io.StringIO()
    table = EstimateTableWriter(one_by_one)
    for k in range(n):
        table.write(int(t_ns[k]), rows[k, :4], rows[k, 4:8], int(statuses[k]), rows[k, 8:])
    EstimateTableWriter(at_once).write_rows(t_ns, statuses, rows)
    assert at_once.getvalue() == one_by_one.getvalue()
