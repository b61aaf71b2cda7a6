"""The status bit field of every estimate (0: inputs fresh, estimate informed by excitation)."""

from __future__ import annotations

from enum import IntFlag


class Status(IntFlag):
    """Bits of the ``status`` column of the estimate table and of the output frame."""

    INPUTS_STALE = 1 << 0
    """A required input is missing or stale: no measurement update this step."""
    NOT_EXCITED_FL = 1 << 1
    """Front-left tyre too far from saturation for the measurements to say anything of mu."""
    NOT_EXCITED_FR = 1 << 2
    NOT_EXCITED_RL = 1 << 3
    NOT_EXCITED_RR = 1 << 4
    LOW_SPEED = 1 << 5
    """Below the minimum speed: slips are ill-defined, no update, lateral speed reset."""
    SPEED_BRIDGED = 1 << 6
    """The reference wheels slip: vehicle speed is bridged by integrating a_x."""
    AT_BOUND = 1 << 7
    """An estimate was held at its physical bound (``filter.mu_min`` / ``filter.mu_max``)."""
    WARMING_UP = 1 << 8
    """The input window of the yaw-acceleration derivative is not full yet (start or gap)."""
    FILTER_RESET = 1 << 9
    """The filter diverged (its innovations inconsistent for a second) or failed numerically
    on this step's inputs, and restarted from its prior."""
    INPUT_INTEGRITY = 1 << 10
    """Input frames failed their E2E checks (CRC or alive counter) within the last second:
    corruption, replayed frames, or a second sender on an input ID."""
    INPUTS_IMPLAUSIBLE = 1 << 11
    """Yaw rate and lateral acceleration disagree beyond what any sideslip explains (a stuck
    or failing sensor): no measurement update while it lasts."""


NOT_EXCITED_ANY = (
    Status.NOT_EXCITED_FL | Status.NOT_EXCITED_FR | Status.NOT_EXCITED_RL | Status.NOT_EXCITED_RR
)

NO_UPDATE = (
    Status.INPUTS_STALE | Status.LOW_SPEED | Status.WARMING_UP | Status.INPUTS_IMPLAUSIBLE
)
"""The bits under which a step makes no measurement update (its z is not to be used)."""
