"""Encode the per-wheel estimate and its axle and road levels into the E2E protected output
frames.

The output messages are mu_can's own (``dbc/mu_can_output.dbc``), so their signal names are
fixed here. Each send encodes every message from its layout with the DBC's scaling (cantools'
bit for bit), values clipped to the signal's DBC range (NaN is sent as the raw "SNA" all-ones
value), sets the message's alive counter and then its CRC per the message's E2E profile and
data ID.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from mu_can.decoding import e2e
from mu_can.decoding.errors import DbcError, E2EConfigError
from mu_can.decoding.layout import Layout, MessageLayout
from mu_can.estimator.levels import L_MU_IN_USE, L_SIZE, N_LEVELS
from mu_can.vehicle.parameters import WHEELS

ESTIMATE_MESSAGE = "MU_ESTIMATE"
UNCERTAINTY_MESSAGE = "MU_UNCERTAINTY"
STATUS_MESSAGE = "MU_STATUS"
LEVELS_MESSAGE = "MU_LEVELS"
LEVELS_UNCERTAINTY_MESSAGE = "MU_LEVELS_UNCERTAINTY"

_MU_SIGNALS = tuple(f"MU_{w.upper()}" for w in WHEELS)
_STD_SIGNALS = tuple(f"MU_STD_{w.upper()}" for w in WHEELS)
# in the slots of mu_can.estimator.levels: the three levels, then mu_in_use
_LEVEL_SIGNALS = ("MU_FRONT", "MU_REAR", "MU_ROAD", "MU_IN_USE")
_LEVEL_STD_SIGNALS = ("MU_STD_FRONT", "MU_STD_REAR", "MU_STD_ROAD")
_VALID_SIGNALS = {
    ESTIMATE_MESSAGE: "MU_EST_VALID",
    UNCERTAINTY_MESSAGE: "MU_UNC_VALID",
    STATUS_MESSAGE: "MU_STS_VALID",
    LEVELS_MESSAGE: "MU_LVL_VALID",
    LEVELS_UNCERTAINTY_MESSAGE: "MU_LVU_VALID",
}
_STATUS_SIGNAL = "MU_STATUS"
_STATUS_MAX = 0xFFFF_FFFF  # MU_STATUS is 32 bits; bits 0-15 where the 16-bit one had them


class OutputFrame(NamedTuple):
    """One frame to send: ``(arbitration_id, is_extended_id, data)``."""

    arbitration_id: int
    is_extended_id: bool
    data: bytes


class _Output:
    """One output message: its codec, E2E protection, counter and value template."""

    __slots__ = (
        "message",
        "protection",
        "counter_signal",
        "crc_signal",
        "counter",
        "values",
        "ranges",
    )

    def __init__(self, message: MessageLayout) -> None:
        self.message = message
        self.protection = e2e.message_e2e(message)
        protected = self.protection.profile is not e2e.E2EProfile.NONE
        self.crc_signal: str | None
        self.counter_signal: str | None
        self.crc_signal, self.counter_signal = (
            e2e.header_signals(message) if protected else (None, None)
        )
        self.counter = 0
        # Every signal is encoded; ones mu_can does not set stay 0.
        self.values: dict[str, float] = {s.name: 0 for s in message.signals}
        self.ranges = {
            s.name: (
                s.minimum if s.minimum is not None else -math.inf,
                s.maximum if s.maximum is not None else math.inf,
                (((1 << s.length) - 1) * s.scale + s.offset) if not s.is_signed else None,
            )
            for s in message.signals
        }

    def set_clipped(self, name: str, value: float) -> None:
        """Set a signal to ``value`` clipped to its DBC range; NaN to the raw all-ones SNA."""
        low, high, sna = self.ranges[name]
        if math.isnan(value):
            self.values[name] = sna if sna is not None else low
        else:
            self.values[name] = min(max(value, low), high)

    def frame(self) -> OutputFrame:
        """Encode, count and protect the message; return the frame."""
        if self.counter_signal is not None:
            self.values[self.counter_signal] = self.counter
        data = bytearray(self.message.encode(self.values, scaling=True, strict=False))
        if self.counter_signal is not None:
            e2e.protect(self.protection, data, self.counter)
            self.counter = (self.counter + 1) % self.protection.counter_modulus
        return OutputFrame(self.message.frame_id, self.message.is_extended_frame, bytes(data))


class EstimateEncoder:
    """Turn one estimate into the output frames ``MU_ESTIMATE``, ``MU_UNCERTAINTY``,
    ``MU_STATUS``, ``MU_LEVELS``, ``MU_LEVELS_UNCERTAINTY``.

    Parameters
    ----------
    database
        A database holding the output messages (every database from
        :func:`mu_can.decoding.load_layout` does).

    Raises
    ------
    DbcError
        An output message or one of its signals is missing, or its E2E declaration is
        ill-defined.
    """

    def __init__(self, database: Layout) -> None:
        outputs = []
        for name, signals in (
            (ESTIMATE_MESSAGE, _MU_SIGNALS),
            (UNCERTAINTY_MESSAGE, _STD_SIGNALS),
            (STATUS_MESSAGE, (_STATUS_SIGNAL,)),
            (LEVELS_MESSAGE, _LEVEL_SIGNALS),
            (LEVELS_UNCERTAINTY_MESSAGE, _LEVEL_STD_SIGNALS),
        ):
            try:
                message = database.get_message_by_name(name)
                output = _Output(message)
            except KeyError:
                raise DbcError("output DBC", f"no message {name}") from None
            except E2EConfigError as error:
                raise DbcError("output DBC", str(error)) from None
            missing = [s for s in (*signals, _VALID_SIGNALS[name]) if s not in output.values]
            if missing:
                raise DbcError("output DBC", f"message {name} lacks {', '.join(missing)}")
            outputs.append(output)
        self._outputs = tuple(outputs)
        self._estimate, self._uncertainty, self._status, self._levels, self._level_std = outputs
        cycle_times_ms = [o.message.cycle_time for o in outputs if o.message.cycle_time]
        self.cycle_time_s: float | None = min(cycle_times_ms) / 1000.0 if cycle_times_ms else None
        """Send period from the DBC's ``GenMsgCycleTime`` [s], None if the DBC gives none."""

    @property
    def frame_keys(self) -> tuple[tuple[int, bool], ...]:
        """The ``(arbitration_id, is_extended_id)`` of the output frames, in send order."""
        return tuple((o.message.frame_id, o.message.is_extended_frame) for o in self._outputs)

    def encode(
        self, mu: ArrayLike, std: ArrayLike, status: int, valid: bool, levels: ArrayLike
    ) -> list[OutputFrame]:
        """Encode one estimate; every call advances each message's alive counter.

        Parameters
        ----------
        mu
            Adhesion coefficient estimate per wheel FL, FR, RL, RR [-], shape (4,).
        std
            Its one-sigma uncertainty [-], shape (4,).
        status
            The :class:`~mu_can.estimator.status.Status` bit field, 0..0xFFFFFFFF.
        valid
            False marks every frame invalid (the last frame at shutdown, no estimate yet).
        levels
            The front and rear axles' and the road's mu, their stds, and ``mu_in_use``, in
            the slots of :mod:`~mu_can.estimator.levels` [-], shape (7,).

        Returns
        -------
        list of OutputFrame
            ``MU_ESTIMATE``, ``MU_UNCERTAINTY``, ``MU_STATUS``, ``MU_LEVELS``,
            ``MU_LEVELS_UNCERTAINTY``.

        Raises
        ------
        ValueError
            ``mu`` or ``std`` is not of shape (4,), ``levels`` not of shape (7,), or
            ``status`` does not fit 32 bits.
        """
        mu = np.asarray(mu, dtype=float)
        std = np.asarray(std, dtype=float)
        levels = np.asarray(levels, dtype=float)
        if mu.shape != (4,) or std.shape != (4,):
            raise ValueError(f"mu and std must have shape (4,), not {mu.shape} and {std.shape}")
        if levels.shape != (L_SIZE,):
            raise ValueError(f"levels must have shape ({L_SIZE},), not {levels.shape}")
        if not 0 <= status <= _STATUS_MAX:
            raise ValueError(f"status must fit 32 bits, not {status!r}")
        _set_all(self._estimate, _MU_SIGNALS, mu.tolist())
        _set_all(self._uncertainty, _STD_SIGNALS, std.tolist())
        self._status.values[_STATUS_SIGNAL] = int(status)
        values = levels.tolist()
        _set_all(self._levels, _LEVEL_SIGNALS, [*values[:N_LEVELS], values[L_MU_IN_USE]])
        _set_all(self._level_std, _LEVEL_STD_SIGNALS, values[N_LEVELS:L_MU_IN_USE])
        frames = []
        for output in self._outputs:
            output.values[_VALID_SIGNALS[output.message.name]] = 1 if valid else 0
            frames.append(output.frame())
        return frames


def _set_all(output: _Output, names: Sequence[str], values: Sequence[float]) -> None:
    """Set each named signal of ``output`` to its value, clipped."""
    for name, value in zip(names, values, strict=True):
        output.set_clipped(name, float(value))
