"""One demo run: the daemon, the bench simulator and an output consumer in threads of one process.

All three meet on a python-can ``virtual`` channel of a unique name, so concurrent demos and
tests never hear each other. The simulator sends its frames at absolute deadlines (real time);
the calling thread prints one line a second at absolute deadlines of its own. Scenario time is
the simulator's clock: 0 at the start of its drive, mapped onto the monotonic clock at the
moment the first frame is due.
"""

from __future__ import annotations

import dataclasses
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import TextIO

import can
import numpy as np
from numpy.typing import NDArray

from mu_can.config import Config
from mu_can.daemon.health import Counters
from mu_can.daemon.loop import Clock, Daemon
from mu_can.decoding import REJECT_REASONS
from mu_can.demo.consumer import Estimate, OutputConsumer, receive_filters
from mu_can.demo.report import live_line
from mu_can.simulation import Simulation
from mu_can.simulation.output import send_realtime

CHANNEL_PREFIX = "mu-can-demo-"
"""Start of the virtual channel names the demo opens."""

LINE_INTERVAL_NS = 1_000_000_000
"""Time between two live lines [ns]."""

JOIN_TIMEOUT_S = 5.0
"""Longest wait for a thread to end once told to [s]: the daemon's last step and send."""


@dataclass(frozen=True)
class DemoResult:
    """What one run saw.

    Attributes
    ----------
    elapsed_s
        Scenario time reached [s] (short of the duration when stopped early).
    latest
        The consumer's last decoded state, None if no output frame arrived.
    t_s, mu
        ``(n,)`` scenario times [s] and ``(n, 4)`` values of the valid estimate frames
        received after the traffic began.
    counters
        The daemon's totals.
    decoder_counts
        The daemon's decoder counts by :data:`~mu_can.decoding.COUNT_NAMES`.
    output_frames
        Output frames the consumer decoded.
    """

    elapsed_s: float
    latest: Estimate | None
    t_s: NDArray[np.float64]
    mu: NDArray[np.float64]
    counters: Counters
    decoder_counts: dict[str, int]
    output_frames: int

    @property
    def rejected(self) -> int:
        """Input frames the daemon's decoder rejected, all reasons."""
        return sum(self.decoder_counts[reason] for reason in REJECT_REASONS)


class _Worker(threading.Thread):
    """A thread that keeps its target's exception for :meth:`check` to re-raise."""

    def __init__(self, target: Callable[[], object], name: str) -> None:
        super().__init__(name=name, daemon=True)
        self._run = target
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self._run()
        except BaseException as error:  # re-raised on the caller's thread by check()
            self.error = error

    def check(self) -> None:
        """Join the thread and re-raise its error.

        Raises
        ------
        RuntimeError
            It did not end within :data:`JOIN_TIMEOUT_S`.
        BaseException
            Whatever its target raised.
        """
        self.join(JOIN_TIMEOUT_S)
        if self.is_alive():
            raise RuntimeError(f"the demo's {self.name} thread did not stop")
        if self.error is not None:
            raise self.error


def unique_channel() -> str:
    """A virtual channel name no other demo or test in this process uses."""
    return f"{CHANNEL_PREFIX}{uuid.uuid4().hex[:12]}"


def on_virtual_bus(config: Config, channel: str) -> Config:
    """Return ``config`` with its bus replaced by the python-can virtual ``channel``."""
    return dataclasses.replace(config, bus={"interface": "virtual", "channel": channel})


def run_demo(config: Config, simulation: Simulation, stop: threading.Event, out: TextIO, *,
             clock: Clock = time.monotonic_ns, channel: str | None = None) -> DemoResult:
    """Run ``simulation`` through the daemon in real time, printing a line a second to ``out``.

    Returns when the simulator has sent its last frame, or early when ``stop`` is set; either
    way every thread has ended and every bus is shut down.

    Parameters
    ----------
    config
        The daemon's configuration; its bus is replaced by the virtual ``channel``.
    simulation
        The drive and its frames.
    stop
        Set (by a signal handler) to end the run early.
    out
        Where the live lines go, each flushed.
    clock
        Monotonic time [ns] of the daemon, the simulator's deadlines and the lines.
    channel
        The virtual channel (default: a fresh unique name).

    Raises
    ------
    can.CanError, OSError
        A bus cannot be opened or failed.
    RuntimeError
        A thread did not stop.
    """
    channel = channel if channel is not None else unique_channel()
    daemon_stop, feed_stop, consumer_stop = threading.Event(), threading.Event(), threading.Event()
    daemon = Daemon(on_virtual_bus(config, channel), daemon_stop, clock=clock)
    frames = simulation.frames
    # The first frame is due at the origin; the scenario time of the origin is its offset.
    offset_ns = frames[0].t_ns - simulation.settings.start_ns if frames else 0
    origin_ns: int | None = None
    elapsed_s = 0.0
    # Left in reverse order: simulator, then daemon (its last frames still reach the
    # consumer), then the consumer, then the buses.
    with ExitStack() as stack:
        # The simulated car and the ECU reading the output are one bus node: python-can's
        # virtual bus copies every frame into each other node's queue, so a second node
        # would queue every output frame unread (and the ECU every input frame), copies
        # that cost the process's CPU while the daemon's loop needs it.
        bench_bus = stack.enter_context(_virtual_bus(channel, receive_filters()))
        consumer = OutputConsumer(bench_bus, clock)
        stack.enter_context(_running(_Worker(lambda: consumer.run(consumer_stop), "consumer"),
                                     consumer_stop))
        daemon_thread = stack.enter_context(_running(_Worker(daemon.run, "daemon"), daemon_stop))
        if _wait_open(daemon, daemon_thread, stop):
            origin_ns = clock()
            feed = _Worker(lambda: send_realtime(bench_bus, frames, clock, feed_stop.wait,
                                                 feed_stop), "simulator")
            with _running(feed, feed_stop):
                elapsed_s = _print_lines(out, simulation, consumer, stop, feed, clock,
                                         origin_ns - offset_ns)
    return _result(daemon, consumer, origin_ns, offset_ns, elapsed_s)


@contextmanager
def _virtual_bus(channel: str, can_filters: list[dict[str, int | bool]]) -> Iterator[can.BusABC]:
    with can.Bus(interface="virtual", channel=channel, can_filters=can_filters) as bus:
        yield bus


@contextmanager
def _running(worker: _Worker, stop: threading.Event) -> Iterator[_Worker]:
    """Start ``worker``; on leaving, set ``stop`` and join it (re-raising its error)."""
    worker.start()
    try:
        yield worker
    finally:
        stop.set()
        worker.check()


def _wait_open(daemon: Daemon, thread: _Worker, stop: threading.Event) -> bool:
    """Wait until the daemon's bus is open (after its warm-up); False if stopped first.

    Raises
    ------
    BaseException
        The daemon's error, if it failed at start.
    """
    while not daemon.bus_is_open:
        if not thread.is_alive():
            thread.check()
            raise RuntimeError("the daemon ended before it opened its bus")
        if stop.wait(0.01):
            return False
    return True


def _print_lines(out: TextIO, simulation: Simulation, consumer: OutputConsumer,
                 stop: threading.Event, feed: _Worker, clock: Clock, zero_ns: int) -> float:
    """Print a line at each whole second of scenario time until the drive ends or ``stop``;
    return the scenario time reached [s]. ``zero_ns``: when scenario time is 0 [ns]."""
    drive = simulation.drive
    duration_ns = round(drive.n_steps * drive.step_s * 1e9)
    line_ns = LINE_INTERVAL_NS
    while line_ns <= duration_ns and feed.is_alive():
        wait_ns = zero_ns + line_ns - clock()
        if wait_ns > 0 and stop.wait(wait_ns / 1e9):
            break
        truth = truth_at(simulation, line_ns / 1e9).tolist()
        print(live_line(line_ns / 1e9, truth, consumer.latest), file=out, flush=True)
        line_ns += LINE_INTERVAL_NS
    # The last frames are due before the drive's end: wait for them unless stopped.
    while feed.is_alive() and not stop.wait(0.01):
        pass
    return min(clock() - zero_ns, duration_ns) / 1e9


def truth_at(simulation: Simulation, t_s: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """The true friction coefficient under each wheel at scenario time ``t_s`` [s], ``(..., 4)``."""
    drive = simulation.drive
    k = np.clip(np.round(np.asarray(t_s) / drive.step_s).astype(np.int64), 0, drive.n_steps - 1)
    return np.asarray(drive.mu[k], dtype=np.float64)


def _result(daemon: Daemon, consumer: OutputConsumer, origin_ns: int | None, offset_ns: int,
            elapsed_s: float) -> DemoResult:
    """Collect the totals once every thread has ended; ``origin_ns`` None: no traffic sent."""
    history = [] if origin_ns is None else [(t, m) for t, m in consumer.history if t >= origin_ns]
    zero_ns = (origin_ns or 0) - offset_ns
    t_s = np.array([(t_ns - zero_ns) / 1e9 for t_ns, _ in history], dtype=np.float64)
    mu = np.array([m for _, m in history], dtype=np.float64).reshape(-1, 4)
    return DemoResult(elapsed_s, consumer.latest, t_s, mu, daemon.health.counters,
                      daemon.pipeline.decoder.counts, consumer.frames)
