"""SIGINT and SIGTERM as an orderly stop of a command that writes files (replay, simulate).

The daemon has its own handlers (:mod:`mu_can.daemon.signals`); these are for the commands
that run to an end and must, when stopped early, leave their outputs as they were.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

# The stop signal received inside the current block. Python runs a signal handler wherever the
# main thread happens to be, and where that is a gc or weakref callback or a ``__del__``, the
# exception it raises is printed and dropped; :func:`raise_if_interrupted` raises it again.
_pending: list[int] = []


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived; unwinds the command so that its outputs are discarded.

    A BaseException, like KeyboardInterrupt, so that no ``except Exception`` on the way (a
    log reader's, say) takes it for a failure of its own.

    Parameters
    ----------
    signum
        The signal.

    Attributes
    ----------
    signum
        As given.
    progress
        What was done before the signal, for the message (``after 1200 steps``); set by the
        command as the exception passes, empty if it did not.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.progress = ""

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process ended by it (130, 143)."""
        return 128 + self.signum

    def message(self) -> str:
        """``interrupted`` and the progress, one line."""
        return f"interrupted {self.progress}" if self.progress else "interrupted"


@contextmanager
def interruptible() -> Iterator[None]:
    """Within the block, the first SIGINT or SIGTERM raises :class:`Interrupted`.

    Call :func:`raise_if_interrupted` before putting outputs in place: the first raise can be
    lost. Later signals are ignored while the first unwinds, so that removing the temporary files
    cannot itself be cut short. A signal the process inherited as ignored (``nohup``, a
    background job) stays ignored. The previous handlers are restored on exit. Off the main
    thread, where Python allows no handlers, the block runs without them.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set handlers; a caller elsewhere keeps its own
        return

    def on_stop(signum: int, frame: FrameType | None) -> None:
        if not _pending:
            _pending.append(signum)
            raise Interrupted(signum)

    previous = {}
    for signum in STOP_SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            previous[signum] = signal.signal(signum, on_stop)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _pending.clear()


def raise_if_interrupted() -> None:
    """Raise :class:`Interrupted` again for a stop whose first raise was lost.

    Raises
    ------
    Interrupted
        If a stop signal arrived in the current :func:`interruptible` block.
    """
    if _pending:
        raise Interrupted(_pending[0])
