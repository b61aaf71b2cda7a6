"""Soak: an hour of simulated driving through the full pipeline, in accelerated time.

Run from the repository root: ``python -m benchmarks.soak [--minutes 60]``.

The bench simulator drives each scenario once; the drives are then fed, round after round,
through one :class:`~mu_can.loop.pipeline.Pipeline` on one continuous clock, as a replay
would, with the estimate table and the output frames produced and discarded, until the span
is covered. Simulating once keeps the simulator's own allocations out of the measurement.
Resident memory is read from ``/proc/self/statm`` after the first round of scenarios (every
code path run once, all kernels loaded) and at the end: the goal is less than 1 MB of growth.
Deadlines do not exist in accelerated time; what would overrun one is a step whose work takes
longer than its period, so every pipeline step is timed and the ones over the period are
counted (the goal is none). ``benchmarks.loop_timing`` measures overruns on the bus in real
time.
"""

from __future__ import annotations

import argparse
import io
import itertools
import os
import time
from collections.abc import Callable

from mu_can.config import load_config
from mu_can.daemon.realtime import setup_realtime
from mu_can.loop.estimate_table import EstimateTableWriter
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from mu_can.simulation import simulate

SCENARIOS = ("paper_dry", "paper_wet", "mu_step", "double_lane_change", "split_mu", "cruise")


def resident_bytes() -> int:
    """Resident set size of this process [bytes]."""
    with open("/proc/self/statm", encoding="ascii") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class StepTimer:
    """Wraps ``Pipeline.step``: the longest step and the steps longer than ``period_ns``."""

    def __init__(self, step: Callable[[int], int], period_ns: int) -> None:
        self._step = step
        self._period_ns = period_ns
        self.longest_ns = 0
        self.over_period = 0

    def __call__(self, t_ns: int) -> int:
        start = time.perf_counter_ns()
        status = self._step(t_ns)
        took = time.perf_counter_ns() - start
        if took > self.longest_ns:
            self.longest_ns = took
        if took > self._period_ns:
            self.over_period += 1
        return status


class _Discard(io.StringIO):
    """A text stream that keeps nothing."""

    def write(self, text: str) -> int:
        return len(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="simulated driving [min]")
    args = parser.parse_args()
    config = load_config(None)
    pipeline = Pipeline(config)
    timer = StepTimer(pipeline.step, round(1e9 / config.rate_hz))
    pipeline.step = timer  # type: ignore[method-assign]
    replayer = Replayer(pipeline, EstimateTableWriter(_Discard()), frame_sink=lambda _: None)
    span_ns = round(args.minutes * 60e9)
    offset_ns = 0
    baseline = 0
    start = time.process_time()
    drives = [simulate(scenario, None, seed=seed).frames for seed, scenario in
              enumerate(SCENARIOS)]
    setup_realtime()  # as `mu-can run` does once it is built: freeze the start-up heap
    for count, frames in enumerate(itertools.cycle(drives), start=1):
        shift = offset_ns - frames[0].t_ns
        replayer.feed(f._replace(t_ns=f.t_ns + shift) for f in frames)
        offset_ns = frames[-1].t_ns + shift + 10_000_000
        if count == len(drives):  # every scenario's code paths have run once
            baseline = resident_bytes()
            timer.longest_ns = timer.over_period = 0  # the first round compiled nothing new
        if offset_ns >= span_ns and count > len(drives):
            break  # a span shorter than the first round still measures a drive after it
    summary = replayer.finish()
    growth = resident_bytes() - baseline
    print(f"driven {offset_ns / 60e9:.1f} min: {summary.steps} steps, "
          f"{summary.frames_read} frames, {pipeline.decoder.counts}")
    print(f"CPU {time.process_time() - start:.1f} s (simulation included); resident memory "
          f"growth after the first round: {growth / 1e6:+.2f} MB (goal < 1 MB)")
    print(f"after the first round: longest step {timer.longest_ns / 1e6:.3f} ms of the "
          f"{1e3 / config.rate_hz:g} ms period; steps longer than the period: "
          f"{timer.over_period} (goal 0)")


if __name__ == "__main__":
    main()
