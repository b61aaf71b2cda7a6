"""The status bit field of every estimate (0: inputs fresh, estimate informed by excitation),
and which of its bits forbid a consumer to act on the estimate."""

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
    """Yaw rate and lateral acceleration disagree beyond what any sideslip explains (a stuck,
    failing or biased sensor): no measurement update while it lasts, and what was learnt
    from the inputs is discarded (RELEARNING)."""
    RELEARNING = 1 << 12
    """The estimate holds nothing learnt from the road: at start, after FILTER_RESET, and
    after INPUTS_IMPLAUSIBLE or alive-counter rejections (INPUT_INTEGRITY from a second
    sender or a replay), whose false inputs it may have absorbed (mu, its covariance, the
    learnt sensor offsets and v_x were discarded). Set until a step informs some wheel by
    excitation."""
    WHEEL_RADIUS_MISMATCH = 1 << 13
    """A wheel's rolling radius, learnt against the others where the wheels roll freely, is
    off by more than wear and pressure make (over 4 % with the default
    ``filter.wheel_radius_std``): a wrong tyre, a flat or a wheel-speed fault. That wheel is
    left out of the calibration's reference, and the update learns nothing from its slip;
    VALID 0, as that wheel's estimate took the slip it read before the flag."""
    SPEED_SIGNAL_MISMATCH = 1 << 14
    """The speed signal disagrees with the wheels beyond its calibratable scale (over 6 %
    with the default ``filter.speed_signal_scale_std``): v_x is taken from the wheels."""
    SIGN_SUSPECT = 1 << 15
    """a_y, the yaw rate or a_x looks sent with the opposite sign to ISO 8855: a_y against
    v_x r over a second of turning, or a_x against the wheels' slope over acceleration and
    braking; or a wheel speed or the speed signal reads backward (or 0, where its field
    carries no sign) over a second while the other wheels roll forward unbraked, with
    WHEEL_RADIUS_MISMATCH or SPEED_SIGNAL_MISMATCH beside it. No measurement update while it
    lasts, and what was learnt is discarded (RELEARNING); ``check-config --log`` names the
    signal and the fix."""
    ROAD_SLOPE = 1 << 16
    """The road's grade or bank, as a_x against the wheels and a_y against v_x r read it, is
    beyond what the model carries (over 10 %), or the grade changes faster than its estimate
    follows: no measurement update while it lasts (the status word is 32 bits wide; a
    consumer of the 16-bit MU_STATUS of older DBCs does not see this bit)."""


NOT_EXCITED_ANY = (
    Status.NOT_EXCITED_FL | Status.NOT_EXCITED_FR | Status.NOT_EXCITED_RL | Status.NOT_EXCITED_RR
)

NO_UPDATE = (
    Status.INPUTS_STALE | Status.LOW_SPEED | Status.WARMING_UP | Status.INPUTS_IMPLAUSIBLE
    | Status.SIGN_SUSPECT | Status.ROAD_SLOPE
)
"""The bits under which a step makes no measurement update (its z is not to be used)."""


DISCARDS_LEARNT = Status.INPUTS_IMPLAUSIBLE | Status.SIGN_SUSPECT
"""The bits under which what was learnt is discarded: it rests on inputs that were false."""

_NO_UPDATE = int(NO_UPDATE)
_NOT_EXCITED_ANY = int(NOT_EXCITED_ANY)


def informed(status: int) -> bool:
    """True if the step of ``status`` updated the estimate with some wheel excited."""
    return not status & _NO_UPDATE and status & _NOT_EXCITED_ANY != _NOT_EXCITED_ANY


NOT_ACTIONABLE = (
    Status.INPUTS_STALE | Status.WARMING_UP | Status.FILTER_RESET | Status.INPUT_INTEGRITY
    | Status.INPUTS_IMPLAUSIBLE | Status.RELEARNING | Status.WHEEL_RADIUS_MISMATCH
    | Status.SIGN_SUSPECT
)
"""The bits under which the output frames say VALID = 0: the estimate is the prior's, or
rests on inputs that are missing or may be false (a wheel far off its radius reads as slip
until its factor gets there). SPEED_SIGNAL_MISMATCH is not among them: v_x then comes from
the wheels. ROAD_SLOPE neither: nothing is learnt on such a slope, so the estimate is what
was learnt before it. NOT_EXCITED alone is not among them: once
learnt, the estimate is the road's last known friction and its std grows honestly while
nothing informs it; LOW_SPEED likewise (a stop does not change the road)."""


_NOT_ACTIONABLE = int(NOT_ACTIONABLE)


def consumer_may_act(status: int) -> bool:
    """True if a consumer (a stability control) may act on the estimate of ``status``."""
    return not status & _NOT_ACTIONABLE
