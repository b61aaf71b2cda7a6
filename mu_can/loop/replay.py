"""Replay of recorded traffic through the daemon's pipeline, clocked by the log's timestamps.

The estimator steps at ``rate_hz`` on the log's clock, where the daemon would have stepped:
every frame received up to a step's time is decoded before that step. A frame stamped before
the step clock (time went backwards) or more than :data:`RESYNC_GAP_NS` after it (a gap, a
jump of hours) re-anchors the clock there and forgets the received values, so no flood of
steps is invented for time nobody recorded; each such jump is counted.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol, cast

import numpy as np
from numpy.typing import NDArray

from mu_can.busio.candump import FrameStream
from mu_can.busio.frames import Frame, FrameBatch
from mu_can.busio.summary import LogSummary
from mu_can.decoding.frame_runs import (
    CLOCK_SIZE,
    DONE,
    NEXT_STEP,
    PERIOD,
    QUEUE_FULL,
    QUEUED,
    RESYNC_GAP,
    STARTED,
    STOPPED,
)
from mu_can.estimator.signals import N_SIGNALS
from mu_can.estimator.step_runs import ROW_SIZE
from mu_can.loop.estimate_table import EstimateTableWriter, format_time_s
from mu_can.loop.pipeline import Pipeline

RESYNC_GAP_NS = 1_000_000_000
"""A frame this far beyond the step clock [ns] re-anchors it instead of stepping through."""

MAX_EXAMPLES = 5

QUEUE_STEPS = 1024
"""Steps run together where nothing waits on each (no pacing, no output frames)."""

FrameSink = Callable[[Frame], None]
Pacer = Callable[[int], None]


class StepSink(Protocol):
    """Receives each step's estimate: the estimate table's writer, or an analysis.

    ``levels`` holds the axle and road levels and ``mu_in_use``
    (:mod:`~mu_can.estimator.levels`); a sink takes what it needs.
    """

    def write(
        self,
        t_ns: int,
        mu: NDArray[np.float64],
        std: NDArray[np.float64],
        status: int,
        levels: NDArray[np.float64],
    ) -> None: ...


@dataclass
class ReplaySummary:
    """What a replay read, used, rejected and produced."""

    logs: list[LogSummary] = field(default_factory=list)
    frames_read: int = 0
    decoder_counts: dict[str, int] = field(default_factory=dict)
    steps: int = 0
    stale_steps: int = 0
    time_jumps: int = 0
    first_jumps: list[str] = field(default_factory=list)
    output_frames: int = 0

    def lines(self) -> list[str]:
        """The closing summary, one fact per line."""
        out = [log.describe() for log in self.logs]
        counts = self.decoder_counts
        rejected = {k: v for k, v in counts.items() if k not in ("used", "ignored") and v}
        rejected_text = ", ".join(f"{k} {v}" for k, v in rejected.items()) or "none"
        out.append(
            f"frames: {self.frames_read} read, {counts.get('used', 0)} used, "
            f"rejected: {rejected_text}"
        )
        out.append(f"steps: {self.steps}, {self.stale_steps} with stale inputs")
        if self.time_jumps:
            out.append(
                f"time jumps: {self.time_jumps} (clock re-anchored at "
                f"{', '.join(self.first_jumps)})"
            )
        if self.output_frames:
            out.append(f"output frames: {self.output_frames}")
        return out


class Replayer:
    """Feed frames through a :class:`Pipeline` on their own clock and write what it produces.

    Parameters
    ----------
    pipeline
        The pipeline of the configuration.
    table
        Receives each step's estimate (the estimate table's writer), or None.
    frame_sink
        Receives every output frame the daemon would have sent, or None.
    pace
        Called before each step with the step's time [ns] on the replay's own clock: the
        log's time with the jumps it re-anchored over taken out, so that it never leaps.
        ``--realtime`` sleeps in it; None runs as fast as possible.
    """

    def __init__(
        self,
        pipeline: Pipeline,
        table: StepSink | None = None,
        frame_sink: FrameSink | None = None,
        pace: Pacer | None = None,
    ) -> None:
        self.pipeline = pipeline
        self.summary = ReplaySummary()
        self._table = table
        self._frame_sink = frame_sink
        self._pace = pace
        self._period_ns = round(1e9 / pipeline.config.rate_hz)
        self._next_step_ns: int | None = None
        # Log time minus the replay's own clock [ns]: the sum of the jumps re-anchored over.
        self._jumped_ns = 0
        # Without pacing or output frames nothing waits on a step: the steps queue with their
        # inputs and run in runs (Pipeline.run_steps), the table written a run at a time.
        self._queue = (
            _StepQueue(pipeline, table)
            if pace is None and frame_sink is None and (table is None or _writes_rows(table))
            else None
        )
        # Queued steps also let the candump reader's batches decode in compiled calls.
        self._runs = None if self._queue is None else pipeline.decoder.run_tables()
        self._clock = np.zeros(CLOCK_SIZE, dtype=np.int64)
        self._clock[PERIOD] = self._period_ns
        self._clock[RESYNC_GAP] = RESYNC_GAP_NS

    def feed(self, frames: Iterable[Frame], log: LogSummary | None = None) -> None:
        """Replay ``frames`` (one log, or the next part of a log split across files)."""
        if log is not None:
            self.summary.logs.append(log)
        read = 0
        if isinstance(frames, FrameStream) and self._runs is not None:
            # the candump reader's batches in compiled calls, its other chunks frame by frame
            for chunk in frames.chunks():
                if isinstance(chunk, FrameBatch):
                    read = self._feed_batch(chunk, read, log)
                else:
                    read = self._feed_frames(chunk, read, log)
        else:
            read = self._feed_frames(frames, read, log)
        self.summary.frames_read += read

    def _feed_frames(self, frames: Iterable[Frame], read: int, log: LogSummary | None) -> int:
        """Replay ``frames`` one by one, after ``read`` frames of the log; return the count
        read then."""
        receive = self.pipeline.decoder.decode  # Pipeline.receive, one call layer less
        period = self._period_ns
        next_step = self._next_step_ns
        step = self._step if self._queue is None else self._queue.add
        # unpacked in the loop's header: cheaper than four attribute reads a frame
        for t_ns, arbitration_id, is_extended_id, data, _, _, _, _ in frames:
            read += 1
            if next_step is None:
                next_step = t_ns
            elif t_ns < next_step - period or t_ns - next_step > RESYNC_GAP_NS:
                self._next_step_ns = next_step
                self._jump(t_ns, read, log)
                next_step = t_ns
            while next_step < t_ns:
                step(next_step)
                next_step += period
            receive(t_ns, arbitration_id, is_extended_id, data)
        self._next_step_ns = next_step
        return read

    def _feed_batch(self, batch: FrameBatch, read: int, log: LogSummary | None) -> int:
        """Replay a batch of frames in compiled calls (:meth:`SignalDecoder.decode_run
        <mu_can.decoding.decoder.SignalDecoder.decode_run>`), after ``read`` frames of the
        log; return the count read then. Between the calls: a full step queue runs, a time
        jump re-anchors the clock."""
        runs, queue = self._runs, self._queue
        assert runs is not None and queue is not None  # as feed chose this path
        n = int(batch.t_ns.shape[0])
        if n == 0:
            return read
        rows = np.array([runs.index.get(key, -1) for key in batch.keys], dtype=np.int64)
        message = rows[batch.key]
        clock = self._clock
        clock[STARTED] = self._next_step_ns is not None
        clock[NEXT_STEP] = self._next_step_ns or 0
        decode_run = self.pipeline.decoder.decode_run
        at = 0
        while True:
            clock[QUEUED] = queue.n
            at = decode_run(at, batch.t_ns, message, batch.data, batch.data_start,
                            batch.data_stop, clock, *queue.buffers)
            queue.n = int(clock[QUEUED])
            self._next_step_ns = int(clock[NEXT_STEP])
            if clock[STOPPED] == DONE:
                return read + n
            if clock[STOPPED] == QUEUE_FULL:
                queue.run()
            else:
                t_ns = int(batch.t_ns[at])
                self._jump(t_ns, read + at + 1, log)
                clock[NEXT_STEP] = self._next_step_ns = t_ns

    def finish(self) -> ReplaySummary:
        """Close the replay: the steps still queued run, then the summary, with the
        decoder's counts."""
        if self._queue is not None:
            self._queue.run()
        self.summary.decoder_counts = self.pipeline.decoder.counts
        self.summary.steps = self.pipeline.steps
        self.summary.stale_steps = self.pipeline.stale_steps
        return self.summary

    def _step(self, t_ns: int) -> None:
        if self._pace is not None:
            self._pace(t_ns - self._jumped_ns)
        pipeline = self.pipeline
        status = pipeline.step(t_ns)
        if self._table is not None:
            e = pipeline.estimator
            self._table.write(t_ns, e.mu, e.std, status, e.levels)
        if self._frame_sink is not None:
            for out in pipeline.frames_due(t_ns):
                self._frame_sink(
                    Frame(t_ns, out.arbitration_id, out.is_extended_id, out.data,
                          False, False, False, "")
                )
                self.summary.output_frames += 1

    def _jump(self, t_ns: int, frame_number: int, log: LogSummary | None) -> None:
        """Re-anchor the step clock at the frame ``frame_number`` of ``log``, at ``t_ns``."""
        assert self._next_step_ns is not None  # a jump is from the clock's time
        self._jumped_ns += t_ns - self._next_step_ns
        self.summary.time_jumps += 1
        if len(self.summary.first_jumps) < MAX_EXAMPLES:
            where = f"frame {frame_number}" + (f" of {log.source}" if log is not None else "")
            self.summary.first_jumps.append(f"t={format_time_s(t_ns)} ({where})")
        if self._queue is not None:
            self._queue.run()  # on the E2E state they were queued in, which restart() clears
        self.pipeline.restart()


def _writes_rows(table: StepSink) -> bool:
    """Whether ``table`` takes a run of steps' rows at once (the estimate table's writer)."""
    return isinstance(table, EstimateTableWriter)


class _StepQueue:
    """Steps waiting to run, each with its inputs and the decoder's E2E counts as they were
    at its time: what :meth:`Pipeline.step` reads when it runs, read when it is queued."""

    def __init__(self, pipeline: Pipeline, table: StepSink | None) -> None:
        self._pipeline = pipeline
        self._table = table
        self._t_ns = np.zeros(QUEUE_STEPS, dtype=np.int64)
        self._signals = np.zeros((QUEUE_STEPS, N_SIGNALS))
        self._integrity = np.zeros(QUEUE_STEPS, dtype=np.int64)
        self._counter = np.zeros(QUEUE_STEPS, dtype=np.int64)
        self._statuses = np.zeros(QUEUE_STEPS, dtype=np.int64)
        self._rows = np.zeros((QUEUE_STEPS, ROW_SIZE))
        self.n = 0
        """Steps queued."""
        self.buffers = (self._t_ns, self._signals, self._integrity, self._counter)
        """The queue's times, inputs and E2E counts, for a compiled caller to fill."""

    def add(self, t_ns: int) -> None:
        """Queue the step at ``t_ns`` [ns] on the inputs fresh now; run the queue once full."""
        n = self.n
        decoder = self._pipeline.decoder
        decoder.inputs_at(t_ns, self._signals[n])
        self._t_ns[n] = t_ns
        self._integrity[n] = decoder.integrity_rejections
        self._counter[n] = decoder.counter_rejections
        self.n = n = n + 1
        if n == QUEUE_STEPS:
            self.run()

    def run(self) -> None:
        """Run the queued steps and write their rows."""
        n = self.n
        if n == 0:
            return
        self.n = 0
        t_ns, statuses, rows = self._t_ns[:n], self._statuses[:n], self._rows[:n]
        self._pipeline.run_steps(t_ns, self._signals[:n], self._integrity[:n],
                                 self._counter[:n], statuses, rows)
        if self._table is not None:
            cast(EstimateTableWriter, self._table).write_rows(t_ns, statuses, rows)
