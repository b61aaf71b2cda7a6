"""Helpers of the daemon tests (no tests here): a config on a virtual channel, threads."""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Generic, TypeVar, cast

import can

from mu_can.busio import Frame
from mu_can.config import default_config_path
from mu_can.decoding import REFERENCE_DBC

T = TypeVar("T")


def channel_name() -> str:
    """A virtual channel no other test uses."""
    return f"mu-can-test-{uuid.uuid4().hex}"


def write_config(folder: Path, channel: str, rate_hz: float = 100, name: str = "mu-can.yaml"
                 ) -> Path:
    """The packaged default configuration on the virtual ``channel``, written to ``folder``."""
    text = default_config_path().read_text()
    text = text.replace("dbc: ../dbc/reference_vehicle.dbc", f"dbc: {REFERENCE_DBC}")
    text = text.replace("interface: socketcan", "interface: virtual")
    text = text.replace("channel: can0", f"channel: {channel}")
    text = text.replace("rate_hz: 100 ", f"rate_hz: {rate_hz} ")
    path = folder / name
    path.write_text(text)
    return path


class Thread(threading.Thread, Generic[T]):
    """A thread that keeps the exception of its target for the test to re-raise."""

    def __init__(self, target: Callable[[], T], name: str) -> None:
        super().__init__(name=name, daemon=True)
        self._target_fn = target
        self.error: BaseException | None = None
        self.result: T | None = None

    def run(self) -> None:
        try:
            self.result = self._target_fn()
        except BaseException as error:  # handed to the test by check()
            self.error = error

    def check(self, timeout_s: float = 3.0) -> T:
        self.join(timeout_s)
        assert not self.is_alive(), f"{self.name} did not stop"
        if self.error is not None:
            raise self.error
        return cast(T, self.result)  # the target returned it


def play(channel: str, frames: Sequence[Frame], stop: threading.Event,
         repeat: bool = False, sent_ids: dict[tuple[int, bool], int] | None = None) -> Thread[int]:
    """Send ``frames`` on ``channel`` at their own timestamps, in real time, from a thread.

    ``sent_ids``, if given, counts the frames sent per ``(arbitration_id, is_extended_id)``.
    """

    def send() -> int:
        sent = 0
        with can.Bus(interface="virtual", channel=channel) as bus:
            while True:
                t0 = time.monotonic_ns()
                first = frames[0].t_ns
                for frame in frames:
                    wait_ns = (frame.t_ns - first) - (time.monotonic_ns() - t0)
                    if wait_ns > 0 and stop.wait(wait_ns / 1e9):
                        return sent
                    if stop.is_set():
                        return sent
                    bus.send(can.Message(arbitration_id=frame.arbitration_id,
                                         is_extended_id=frame.is_extended_id, data=frame.data))
                    sent += 1
                    # the daemon's output frames queue up on this bus too: drop them now and
                    # then, or the queue grows for as long as the traffic runs
                    if sent % 256 == 0:
                        while bus.recv(0.0) is not None:
                            pass
                    if sent_ids is not None:
                        key = (frame.arbitration_id, frame.is_extended_id)
                        sent_ids[key] = sent_ids.get(key, 0) + 1
                if not repeat:
                    return sent

    thread = Thread(send, "traffic")
    thread.start()
    return thread
