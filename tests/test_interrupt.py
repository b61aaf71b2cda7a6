"""A stop signal stops a command even where Python drops the exception its handler raised."""

from __future__ import annotations

import os
import signal
import sys

import pytest

from mu_can.cli.interrupt import Interrupted, interruptible, raise_if_interrupted


class _StopsWhenCollected:
    """Sends SIGTERM to this process from its finaliser, where a raised exception is dropped."""

    def __del__(self) -> None:
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):  # the handler runs at one of these bytecodes, inside __del__
            pass


def test_a_stop_raised_inside_a_finaliser_is_raised_again_at_the_next_check(monkeypatch):
    dropped: list[BaseException | None] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda report: dropped.append(report.exc_value))
    with pytest.raises(Interrupted) as stop:
        with interruptible():
            _StopsWhenCollected()  # collected at once, its reference count 0
            assert [type(error) for error in dropped] == [Interrupted]
            raise_if_interrupted()
    assert stop.value.exit_code == 128 + signal.SIGTERM


def test_after_the_block_no_stop_is_pending():
    with pytest.raises(Interrupted):
        with interruptible():
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):
                pass
    raise_if_interrupted()  # nothing left over from the stop above
