"""Honest outputs: VALID only where a consumer may act, nothing kept from inputs that lied.

The drives are the bench's (Magic Formula tyres, mu 0.9 on every wheel), short and seeded;
the output frames are read back with the output DBC as a consumer reads them.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path

import can
import cantools
import numpy as np

from mu_can.busio import Frame
from mu_can.cli.main import main
from mu_can.config import load_config
from mu_can.decoding import OUTPUT_DBC, REFERENCE_DBC, load_database
from mu_can.decoding.database import message_layout
from mu_can.decoding.e2e import message_e2e, protect
from mu_can.estimator.status import NOT_ACTIONABLE, Status, consumer_may_act
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from mu_can.simulation import simulate

SCENARIO = "paper_dry"
TRUE_MU = 0.9
OUTPUT = cantools.database.load_file(OUTPUT_DBC)
IMU = load_database([REFERENCE_DBC]).get_message_by_name("IMU")
WHEELS = ("fl", "fr", "rl", "rr")


def simulate_log(tmp_path: Path, duration_s: float, *faults: str) -> Path:
    """``mu-can simulate`` of the scenario into a candump log, with ``--fault`` each."""
    log = tmp_path / "drive.log"
    argv = ["simulate", "--scenario", SCENARIO, "--duration", str(duration_s), "--out", str(log)]
    for fault in faults:
        argv += ["--fault", fault]
    assert main(argv) == 0
    return log


def replay(tmp_path: Path, log: Path) -> tuple[list[dict[str, str]], list[dict[str, dict]]]:
    """``mu-can replay`` of ``log``: the estimate table, and the output frames of each send
    (message name -> decoded signals), in time order."""
    table, frames_log = tmp_path / "estimate.csv", tmp_path / "frames.log"
    assert main(["replay", str(log), "--out", str(table), "--out", str(frames_log)]) == 0
    with table.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return rows, sends((m.timestamp, m.arbitration_id, bytes(m.data))
                       for m in can.LogReader(frames_log))


def sends(frames: Iterable[tuple[float, int, bytes]]) -> list[dict[str, dict]]:
    """Output frames ``(time, arbitration_id, data)`` grouped by send time, each decoded with
    the output DBC (message name -> signals)."""
    grouped: dict[float, dict[str, dict]] = {}
    for t, arbitration_id, data in frames:
        name = OUTPUT.get_message_by_frame_id(arbitration_id).name
        grouped.setdefault(t, {})[name] = OUTPUT.decode_message(arbitration_id, data,
                                                                decode_choices=False)
    return [grouped[t] for t in sorted(grouped)]


def valid(send: dict[str, dict]) -> int:
    """The VALID bit of one send, the same in its three frames."""
    bits = {send["MU_ESTIMATE"]["MU_EST_VALID"], send["MU_UNCERTAINTY"]["MU_UNC_VALID"],
            send["MU_STATUS"]["MU_STS_VALID"]}
    assert len(bits) == 1, send
    return bits.pop()


def status(send: dict[str, dict]) -> int:
    return int(send["MU_STATUS"]["MU_STATUS"])


def assert_not_confidently_wrong(mu: np.ndarray, std: np.ndarray) -> None:
    """The truth within two sigma of every wheel's estimate."""
    assert np.all(np.abs(mu - TRUE_MU) <= 2.0 * std), (mu, std)


def test_valid_is_the_bits_a_consumer_cannot_act_under():
    may_not = {Status.INPUTS_STALE, Status.WARMING_UP, Status.FILTER_RESET,
               Status.INPUT_INTEGRITY, Status.INPUTS_IMPLAUSIBLE, Status.RELEARNING,
               Status.WHEEL_RADIUS_MISMATCH, Status.SIGN_SUSPECT}
    for bit in Status:
        assert consumer_may_act(bit) == (bit not in may_not), bit
    assert consumer_may_act(0)
    assert set(Status(NOT_ACTIONABLE)) == may_not


def test_valid_is_0_until_informed_and_while_inputs_are_stale(tmp_path):
    # the IMU falls silent for a second once the drive has excited the tyres
    rows, sent = replay(tmp_path, simulate_log(tmp_path, 16.0, "dropout:IMU:13:14"))
    assert all(valid(s) == consumer_may_act(status(s)) for s in sent)
    first = sent[0]
    assert valid(first) == 0 and status(first) & Status.WARMING_UP and status(first) & (
        Status.RELEARNING)
    first_valid = next(k for k, s in enumerate(sent) if valid(s))
    # warmed up, fresh inputs, but the prior (0.8 +- 0.25) is not a measurement: not valid
    prior = [s for s in sent[:first_valid]
             if not status(s) & (Status.WARMING_UP | Status.INPUTS_STALE)]
    assert len(prior) > 50 and all(status(s) & Status.RELEARNING for s in prior)
    # the dropout, after the estimate was informed: 13 to 14 s, 50 sends a second
    stale = [k for k, s in enumerate(sent) if k > first_valid and status(s) & Status.INPUTS_STALE]
    assert len(stale) > 40 and 13 * 50 <= stale[0] < stale[-1] < 14.5 * 50
    assert not any(valid(sent[k]) for k in stale)
    # once the IMU is back the learnt estimate is valid again: a gap teaches nothing false
    assert valid(sent[-1]) and not status(sent[-1]) & Status.RELEARNING
    assert all(int(r["status"]) & Status.INPUTS_STALE for r in rows
               if 13.05 < float(r["t"]) - float(rows[0]["t"]) < 14.0)


def spoofed(frames: list[Frame], start_s: float, end_s: float) -> list[Frame]:
    """``frames`` with an attacker's IMU frame 1 ms after each real one from ``start_s`` to
    ``end_s``: a valid CRC and the real counter + 1, so that the real frames are the ones
    refused, and a car with 60 % of the real yaw rate and lateral acceleration (a_y = v_x r
    still holds: no plausibility check can tell)."""
    protection = message_e2e(message_layout(IMU))
    t0 = frames[0].t_ns
    out = []
    for f in frames:
        out.append(f)
        if f.arbitration_id == IMU.frame_id and start_s * 1e9 <= f.t_ns - t0 < end_s * 1e9:
            values = IMU.decode(f.data, decode_choices=False)
            values["YAW_RATE"] *= 0.6
            values["ACCEL_Y"] *= 0.6
            data = bytearray(IMU.encode(values, strict=False))
            protect(protection, data, (f.data[1] & 0x0F) + 1)
            out.append(f._replace(t_ns=f.t_ns + 1_000_000, data=bytes(data)))
    return sorted(out, key=lambda f: f.t_ns)


def run_pipeline(frames: list[Frame]) -> tuple[Pipeline, list[int], list[dict[str, dict]]]:
    """Frames through the replay's pipeline: the status of every step, the output sends."""
    pipeline = Pipeline(load_config(None))
    table = _Statuses()
    out: list[Frame] = []
    Replayer(pipeline, table, out.append).feed(frames)
    return pipeline, table.seen, sends((f.t_ns, f.arbitration_id, f.data) for f in out)


class _Statuses:
    """An estimate table that keeps the status column."""

    def __init__(self) -> None:
        self.seen: list[int] = []

    def write(self, t_ns: int, mu: object, std: object, status: int, levels: object) -> None:
        self.seen.append(status)


def test_a_crc_valid_spoof_is_not_learnt():
    # the attacker stays on the bus to the end of the drive: the estimate is the prior's
    frames = simulate(SCENARIO, 16.0).frames
    pipeline, statuses, sent = run_pipeline(spoofed(frames, 8.0, 16.0))
    attacked = statuses[round(8.1 * 100):]
    assert all(s & Status.INPUT_INTEGRITY and s & Status.RELEARNING for s in attacked)
    assert valid(sent[-1]) == 0 and status(sent[-1]) & Status.INPUT_INTEGRITY
    e = pipeline.estimator
    assert_not_confidently_wrong(e.mu, e.std)


def test_what_a_spoof_taught_is_discarded_when_it_ends():
    frames = simulate(SCENARIO, 18.0).frames
    pipeline, statuses, sent = run_pipeline(spoofed(frames, 8.0, 12.0))
    last_integrity = max(k for k, s in enumerate(statuses) if s & Status.INPUT_INTEGRITY)
    assert last_integrity > 12 * 100  # the hold: a second after the last refused frame
    after = statuses[last_integrity + 1 :]
    # it relearns from the prior, says so and is not valid meanwhile ...
    assert after[0] & Status.RELEARNING and not after[0] & Status.INPUT_INTEGRITY
    relearning = [k for k, s in enumerate(sent) if status(s) & Status.RELEARNING]
    assert relearning and not any(valid(sent[k]) for k in relearning)
    # ... and ends where the clean drive says, not where the forged car put it
    e = pipeline.estimator
    assert_not_confidently_wrong(e.mu, e.std)


def test_a_yaw_rate_bias_below_the_plausibility_limit_is_caught_and_not_learnt(tmp_path):
    # 5 deg/s from 8 s on: |a_y - v_x r| about 1.45 m/s^2 at 60 km/h, under the 3 m/s^2 limit
    rows, sent = replay(tmp_path, simulate_log(tmp_path, 18.0, "bias_step:YAW_RATE:8::5"))
    t0 = float(rows[0]["t"])
    assert not any(int(r["status"]) & Status.INPUTS_IMPLAUSIBLE for r in rows
                   if float(r["t"]) - t0 < 8.0)
    last = rows[-1]
    assert int(last["status"]) & Status.INPUTS_IMPLAUSIBLE
    assert int(last["status"]) & Status.RELEARNING
    assert valid(sent[-1]) == 0
    assert_not_confidently_wrong(np.array([float(last[f"mu_{w}"]) for w in WHEELS]),
                                 np.array([float(last[f"std_{w}"]) for w in WHEELS]))


def test_a_corrupted_frame_is_not_valid_for_a_second_and_discards_nothing():
    # one IMU frame with a broken CRC at 13 s, once the estimate is informed: refused, so
    # nothing false reached the estimator; a consumer is told for a second, then all is as it was
    frames = simulate(SCENARIO, 16.0).frames
    t0 = frames[0].t_ns
    k = next(i for i, f in enumerate(frames)
             if f.arbitration_id == IMU.frame_id and f.t_ns - t0 >= 13 * 10**9)
    frames[k] = frames[k]._replace(data=bytes([frames[k].data[0] ^ 0x5A, *frames[k].data[1:]]))
    pipeline, statuses, sent = run_pipeline(frames)
    assert pipeline.decoder.counts["crc"] == 1
    flagged = [i for i, s in enumerate(sent) if status(s) & Status.INPUT_INTEGRITY]
    assert 13 * 50 <= flagged[0] and len(flagged) == 50  # one second, at 50 sends a second
    assert not any(valid(sent[i]) for i in flagged)
    assert not any(s & Status.RELEARNING for s in statuses[12 * 100 :])
    assert valid(sent[flagged[-1] + 1])
