"""Decoder, estimator and encoder of one configuration, driven with time as an argument.

Replay and the daemon both push received frames into :meth:`Pipeline.receive` and call
:meth:`Pipeline.step` at the loop rate; only the caller knows which clock that is.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mu_can.config import Config
from mu_can.encoding.encoder import OutputFrame
from mu_can.estimator.signals import N_SIGNALS
from mu_can.estimator.status import Status, consumer_may_act
from mu_can.estimator.step_runs import ROW_LEVELS, ROW_MU, ROW_STD

_STALE = int(Status.INPUTS_STALE)
_INTEGRITY = int(Status.INPUT_INTEGRITY)
_RELEARNING = int(Status.RELEARNING)

INTEGRITY_HOLD_NS = 1_000_000_000
"""How long INPUT_INTEGRITY stays set after the last E2E rejection [ns], and the estimator
discards what it learns after the last alive-counter rejection."""


class Pipeline:
    """One configured decode -> estimate -> encode chain; no I/O, no clock.

    Parameters
    ----------
    config
        A validated configuration; the decoder, estimator and encoder are built from it.

    Attributes
    ----------
    steps, stale_steps
        Steps made, and those among them without fresh required inputs.
    status
        The status bits of the last step: the estimator's, and INPUT_INTEGRITY while E2E
        rejections are recent. While alive-counter rejections are recent the estimator
        keeps nothing it learns (RELEARNING): beside the frames refused, a second sender's
        or a replay's were taken. A CRC rejection alone discards nothing: the corrupted
        frame never reached the estimator.
    valid
        Whether a consumer may act on the last step's estimate
        (:func:`~mu_can.estimator.status.consumer_may_act`): the output frames' VALID bit.
    """

    def __init__(self, config: Config) -> None:
        self.config = config
        self.decoder = config.make_decoder()
        self.estimator = config.make_estimator()
        self.encoder = config.make_encoder()
        self._send = tuple(key in config.output_frame_keys for key in self.encoder.frame_keys)
        cycle_s = self.encoder.cycle_time_s or 1.0 / config.rate_hz
        self.output_period_ns = round(cycle_s * 1e9)
        self._next_output_ns: int | None = None
        self._signals = np.full(N_SIGNALS, np.nan)
        self.steps = 0
        self.stale_steps = 0
        self.status = self.estimator.status
        self.valid = consumer_may_act(self.status)
        self._integrity_rejections = 0
        self._integrity_until_ns: int | None = None
        self._counter_rejections = 0
        self._discard_until_ns: int | None = None

    def receive(self, t_ns: int, arbitration_id: int, is_extended_id: bool, data: bytes) -> bool:
        """Decode one received frame at ``t_ns`` [ns]; True if its values were taken."""
        return self.decoder.decode(t_ns, arbitration_id, is_extended_id, data)

    def step(self, t_ns: int) -> int:
        """Run the estimator on the inputs fresh at ``t_ns`` [ns]; return the status bits."""
        self.decoder.inputs_at(t_ns, self._signals)
        return self.step_with(t_ns, self._signals, self.decoder.integrity_rejections,
                              self.decoder.counter_rejections)

    def step_with(self, t_ns: int, signals: NDArray[np.float64], integrity_rejections: int,
                  counter_rejections: int) -> int:
        """:meth:`step` on inputs taken at ``t_ns`` [ns] beforehand (:meth:`SignalDecoder.
        inputs_at <mu_can.decoding.decoder.SignalDecoder.inputs_at>`), with the decoder's
        E2E rejection counts as they were then; the status bits."""
        status = self.estimator.step(t_ns, signals)
        rejections = integrity_rejections
        if rejections > self._integrity_rejections:
            self._integrity_until_ns = t_ns + INTEGRITY_HOLD_NS
        self._integrity_rejections = rejections
        if self._integrity_until_ns is not None and t_ns < self._integrity_until_ns:
            status |= _INTEGRITY
        if counter_rejections > self._counter_rejections:
            self._discard_until_ns = t_ns + INTEGRITY_HOLD_NS
        self._counter_rejections = counter_rejections
        if self._discard_until_ns is not None and t_ns < self._discard_until_ns:
            self.estimator.discard_learnt()
            status |= _RELEARNING
        self.steps += 1
        if status & _STALE:
            self.stale_steps += 1
        self.status = status
        self.valid = consumer_may_act(status)
        return status

    def run_steps(
        self,
        t_ns: NDArray[np.int64],
        signals: NDArray[np.float64],
        integrity_rejections: NDArray[np.int64],
        counter_rejections: NDArray[np.int64],
        statuses: NDArray[np.int64],
        rows: NDArray[np.float64],
    ) -> None:
        """:meth:`step_with` at each of the times ``t_ns`` (n,) [ns], bit for bit, each
        step's status bits into ``statuses`` (n,) and its mu, std and levels into ``rows``
        (n, :data:`~mu_can.estimator.step_runs.ROW_SIZE`).

        While no E2E rejection is recent or new, in few compiled calls (the estimator's
        ``run_steps``); else one step at a time.
        """
        n = t_ns.shape[0]
        if n == 0:
            return
        first_ns = int(t_ns[0])
        if (int(integrity_rejections[n - 1]) == self._integrity_rejections
                and int(counter_rejections[n - 1]) == self._counter_rejections
                and (self._integrity_until_ns is None or self._integrity_until_ns <= first_ns)
                and (self._discard_until_ns is None or self._discard_until_ns <= first_ns)):
            self.estimator.run_steps(t_ns, signals, statuses, rows)
            self.steps += n
            self.stale_steps += int(np.count_nonzero(statuses & _STALE))
            self.status = status = int(statuses[n - 1])
            self.valid = consumer_may_act(status)
            return
        e = self.estimator
        for k in range(n):
            statuses[k] = self.step_with(int(t_ns[k]), signals[k], int(integrity_rejections[k]),
                                         int(counter_rejections[k]))
            row = rows[k]
            row[ROW_MU:ROW_STD] = e.mu
            row[ROW_STD:ROW_LEVELS] = e.std
            row[ROW_LEVELS:] = e.levels

    def frames_due(self, t_ns: int) -> list[OutputFrame]:
        """The output frames to send after the step at ``t_ns``, at the DBC's cycle time.

        Empty between cycles and when output is disabled; every call that sends advances
        the alive counters. Their VALID bit is :attr:`valid`.
        """
        if self._next_output_ns is not None and t_ns < self._next_output_ns:
            return []
        self._next_output_ns = t_ns + self.output_period_ns
        return self.current_frames(valid=self.valid)

    def current_frames(self, valid: bool) -> list[OutputFrame]:
        """The output frames of the current estimate now; ``valid=False`` marks them invalid."""
        e = self.estimator
        frames = self.encoder.encode(e.mu, e.std, self.status, valid, e.levels)
        return [frame for frame, send in zip(frames, self._send, strict=True) if send]

    def restart(self) -> None:
        """Forget received values and E2E counters (a time jump, a reopened bus)."""
        self.decoder.reset()
        self._next_output_ns = None
        self._integrity_until_ns = None
        self._discard_until_ns = None
