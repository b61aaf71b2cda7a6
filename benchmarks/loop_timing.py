"""Timing of the daemon loop under full traffic on a virtual bus: misses, lateness, CPU, latency.

Runs :class:`mu_can.daemon.Daemon` at 100 Hz and 1 kHz, each for ``--duration`` seconds, fed by
a thread replaying reference-vehicle traffic plus frames on unused IDs in real time. The traffic
thread shares the process (the virtual bus is in-process), so its GIL time inflates lateness:
the figures are pessimistic for socketcan, where the kernel filters unused IDs.

Goals: 100 Hz p99 lateness < 1 ms, misses < 0.1 %, CPU < 10 % of a core; 1 kHz misses < 1 %.
With ``--other-ids 154`` the bus carries about 8,000 frames/s, a saturated 1 Mbit/s classic
CAN bus, mostly IDs the daemon does not use: ``inputs_lost`` then counts the configured frames
sent that the decoder never saw (neither used nor rejected).

``rss_growth_mb`` is the resident memory the process gained over the measured span: with
``--duration 3600 --rates 100`` it is the real-time soak of an hour on the bus.

Usage: ``python -m benchmarks.loop_timing [--duration 60] [--rates 100 1000] [--other-ids N]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from mu_can.busio import Frame
from mu_can.config import load_config
from mu_can.daemon import Daemon, StepRecord
from mu_can.daemon.realtime import setup_realtime
from tests.daemon_support import channel_name, play, write_config
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames

OTHER_IDS = 20
"""Unused IDs on the bus besides the three inputs (about 1,300 frames/s in all)."""

LOOP_S = 24.0
"""Length of the traffic that repeats for as long as a rate runs [s]: 2,400 frames of each
100 Hz input, a whole number of turns of both alive counters (0-14 and 0-15) and of the
0.5 Hz steering sine, so the repeats join without a counter jump the E2E checks reject."""


def resident_bytes() -> int:
    """Resident set size of this process [bytes]."""
    with open("/proc/self/statm", encoding="ascii") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class StepLog:
    """The loop's step records in preallocated arrays: the benchmark must not itself keep a
    growing heap of objects for the garbage collector to walk inside the loop's periods."""

    def __init__(self, capacity: int) -> None:
        # Filled, not zeroed: zeroed pages only become resident when first written, and the
        # records of an hour (14 MB) would then show as the process's memory growth.
        self.times_ns = np.full((capacity, 4), -1, dtype=np.int64)  # deadline, start, end, input
        self.frames = np.full(capacity, -1, dtype=np.int64)
        self.count = 0

    def record(self, record: StepRecord) -> None:
        """Store one step (the observer hook of the daemon); drops steps beyond capacity."""
        k = self.count
        if k < self.frames.shape[0]:
            first_input = -1 if record.first_input_ns is None else record.first_input_ns
            self.times_ns[k] = (record.deadline_ns, record.start_ns, record.end_ns, first_input)
            self.frames[k] = record.frames
            self.count = k + 1


def measure(rate_hz: float, duration_s: float, frames: list[Frame]) -> dict[str, float]:
    """Run the daemon at ``rate_hz`` for ``duration_s`` [s] under ``frames``; the figures."""
    channel = channel_name()
    with tempfile.TemporaryDirectory() as folder:
        config = load_config(write_config(Path(folder), channel, rate_hz=rate_hz))
    log = StepLog(round((duration_s + 5.0) * rate_hz))
    cpu: list[float] = []
    stop, traffic_stop = threading.Event(), threading.Event()
    daemon = Daemon(config, stop, observer=log.record)
    setup_realtime()  # as `mu-can run` does: once the daemon is built, freeze its heap

    def run() -> None:
        cpu.append(time.thread_time())
        daemon.run()
        cpu.append(time.thread_time())

    thread = threading.Thread(target=run, name="daemon")
    thread.start()
    while not daemon.bus_is_open:
        time.sleep(0.01)
    sent_ids: dict[tuple[int, bool], int] = {}
    traffic = play(channel, frames, traffic_stop, repeat=True, sent_ids=sent_ids)
    time.sleep(1.0)  # settle: inputs fresh, filter past its start
    process_cpu0, wall0, first = time.process_time(), time.monotonic(), log.count
    rss0 = resident_bytes()
    overruns0 = daemon.health.counters.overruns
    time.sleep(duration_s)
    process_cpu, wall = time.process_time() - process_cpu0, time.monotonic() - wall0
    rss_growth = resident_bytes() - rss0
    overruns = daemon.health.counters.overruns - overruns0
    last = log.count
    traffic_stop.set()
    traffic.check()
    time.sleep(0.1)  # the last frames sent reach the decoder before the loop stops
    stop.set()
    thread.join()
    counts = daemon.pipeline.decoder.counts
    configured = daemon.pipeline.decoder.frame_keys
    seen = sum(n for reason, n in counts.items() if reason != "ignored")
    deadline, start, end, first_input = log.times_ns[first:last].T
    lateness_ms = (start - deadline) / 1e6
    latency_ms = (end - first_input)[first_input >= 0] / 1e6
    deadlines = last - first + overruns
    return {
        "steps": last - first,
        "misses_pct": 100.0 * overruns / max(deadlines, 1),
        "late_p50_ms": float(np.percentile(lateness_ms, 50)),
        "late_p99_ms": float(np.percentile(lateness_ms, 99)),
        "late_max_ms": float(lateness_ms.max()),
        "latency_p50_ms": float(np.percentile(latency_ms, 50)),
        "latency_p99_ms": float(np.percentile(latency_ms, 99)),
        "cpu_process_pct": 100.0 * process_cpu / wall,
        "cpu_loop_thread_pct": 100.0 * (cpu[1] - cpu[0]) / (wall + 1.0),
        "frames_per_s": float(log.frames[first:last].sum()) / wall,
        "inputs_lost": sum(n for key, n in sent_ids.items() if key in configured) - seen,
        "rss_growth_mb": rss_growth / 1e6,
    }


def main(argv: list[str] | None = None) -> int:
    """Print one table row per rate."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds per rate")
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0])
    parser.add_argument("--other-ids", type=int, default=OTHER_IDS,
                        help="unused IDs on the bus at ~50 frames/s each (154: ~8,000 frames/s)")
    args = parser.parse_args(argv)
    frames = reference_frames(np.full(4, 0.6), LOOP_S, sine_steer(0.06, 0.5),
                              other_ids=args.other_ids)
    header = None
    for rate in args.rates:
        result = measure(rate, args.duration, frames)
        if header is None:
            header = "rate_hz " + " ".join(f"{k:>14}" for k in result)
            print(header)
        print(f"{rate:7g} " + " ".join(f"{v:14.3f}" for v in result.values()), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
