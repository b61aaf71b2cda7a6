"""Sign conventions and wheel corners judged from the decoded signals themselves.

Plain numpy over a sampled recording (:mod:`~mu_can.diagnosis.recording`). In a turn five
signals each say which way the car yaws, independently of each other: the yaw rate r, the
lateral acceleration over the speed a_y / v_x, the steering model v_x delta / l (sign only,
so the understeer gradient is left out; in the linear range), and on each axle the outer
wheel's excess speed (v_right - v_left) / track, with the share that the rolling radii give
on straight running taken off. Each is scaled to unit RMS over the turning samples and
compared with the mean of the others: with one of them flipped that mean still has the
true sign, and the flipped one alone correlates negatively. a_x is compared with the slope
of the undriven wheels' speed over acceleration and braking; the speed signal with the
wheels. Each wheel speed is first judged against the other three: one that reads backward
while they roll forward is flipped, one that reads 0 is flipped into a field that cannot
carry the sign (a sender saturates there) or dead; either is left out of, or for a flipped
one turned round in, what the other checks take from the wheels.
Correlations are uncentred (about 0, not the mean): a drive that turns one way only is
judged on its sign as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from mu_can.estimator.signals import Signal
from mu_can.vehicle.parameters import VehicleParameters

MIN_TURNING_S = 5.0
"""Turning needed for a verdict on the yaw-rate witnesses [s]."""

MIN_ACCELERATING_S = 2.0
"""Acceleration and braking needed for a verdict on a_x [s]."""

MIN_MOVING_S = 2.0
"""Driving needed for a verdict on the speed signal [s]."""

AGREEMENT = 0.5
"""|correlation| beyond which a sign is judged; between -0.5 and 0.5 it is undecided."""

_MIN_SPEED_MPS = 5.0
_TURN_YAW_RATE_RADPS = 0.04
_TURN_MIN_AY_MPS2 = 0.5
_LINEAR_MAX_AY_MPS2 = 4.0  # well below any tyre's limit: steering's sign still holds
_STRAIGHT_YAW_RATE_RADPS = 0.01
_STRAIGHT_AY_MPS2 = 0.3
_MOVING_MPS = 2.0  # below it, the wheel speed sensors' resolution dominates their slope
_SMOOTHING_S = 1.0  # low-pass of a_x and of the wheel speed before its slope
_ACCELERATING_MPS2 = 0.5
_FLIPPED_SPEED_RATIO = 0.0
_STILL_SPEED_RATIO = 0.1  # |speed over the wheels'| below this: it reads 0 while they move
_ROLLING_SLIP = 0.05  # wheel speed off the four's median beyond this: spinning or locked


class State(Enum):
    """A signal's sign verdict."""

    OK = "ok"
    FLIPPED = "flipped"
    SATURATED = "reads 0 while the car moves"
    SWAPPED = "swapped"
    UNDECIDED = "undecided"
    TOO_LITTLE = "too little evidence"
    NOT_CHECKED = "not checked"


@dataclass(frozen=True)
class Verdict:
    """The sign verdict of one input slot and the evidence for it, in words."""

    state: State
    evidence: str
    partner: Signal | None = None
    """The slot it looks swapped with (state SWAPPED)."""


_NO_VERDICT = Verdict(State.NOT_CHECKED, "no check covers it")

# The yaw-rate witnesses: the slots that a flipped witness names, and its words.
_YAW, _AY, _STEER, _FRONT, _REAR = range(5)
_WITNESS_WORDS = ("r", "a_y/v_x", "v_x·delta/l", "the front wheels' left-right difference",
                  "the rear wheels' left-right difference")
_WITNESS_SLOTS = (
    (Signal.YAW_RATE,),
    (Signal.ACCEL_Y,),
    (Signal.ROAD_WHEEL_ANGLE,),
    (Signal.WHEEL_SPEED_FL, Signal.WHEEL_SPEED_FR),
    (Signal.WHEEL_SPEED_RL, Signal.WHEEL_SPEED_RR),
)


def check_signs(
    signals: NDArray[np.float64], dt_s: float, vehicle: VehicleParameters
) -> dict[Signal, Verdict]:
    """Judge the sign (and the wheels' corners) of every slot of ``signals``.

    Parameters
    ----------
    signals
        (n, N_SIGNALS) input vectors sampled every ``dt_s`` [s], NaN where unavailable.
    dt_s
        Sampling period [s].
    vehicle
        Wheelbase and track widths for the steering and wheel witnesses.

    Returns
    -------
    dict
        A verdict for every slot; NOT_CHECKED for those no check covers.
    """
    s = np.array(signals, dtype=np.float64)
    wheel_verdicts = _wheel_sign_verdicts(s[:, Signal.WHEEL_SPEED_FL:Signal.WHEEL_SPEED_RR + 1],
                                          dt_s)
    for slot, verdict in wheel_verdicts.items():
        # what the other checks take from the wheels: a flipped one turned round, one that
        # reads 0 left out
        if verdict.state is State.FLIPPED:
            s[:, slot] = -s[:, slot]
        elif verdict.state is State.SATURATED:
            s[:, slot] = np.nan
    live = [w for w in range(4)
            if wheel_verdicts.get(Signal(Signal.WHEEL_SPEED_FL + w), _NO_VERDICT).state
            is not State.SATURATED]
    wheels = s[:, [Signal.WHEEL_SPEED_FL + w for w in live]]
    median = np.median(wheels, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        # a spinning or locked wheel says nothing of the car's speed
        rolling = (np.abs(wheels / median[:, None] - 1.0) <= _ROLLING_SLIP).all(axis=1)
    vx = np.where(rolling, median, np.nan)
    verdicts = {slot: _NO_VERDICT for slot in Signal}
    verdicts.update(_yaw_witness_verdicts(s, vx, dt_s, vehicle))
    # a wheel's own sign is the finding; its axle's witness, where bound, says more of the rest
    verdicts.update({slot: verdict for slot, verdict in wheel_verdicts.items()
                     if verdict.state in (State.FLIPPED, State.SATURATED)
                     or verdicts[slot].state is State.NOT_CHECKED})
    free = {"front": (2, 3), "rear": (0, 1)}.get(vehicle.driven_axle, (0, 1, 2, 3))
    free_live = [w for w in free if w in live] or live
    free_speed = s[:, [Signal.WHEEL_SPEED_FL + w for w in free_live]].mean(axis=1)
    verdicts[Signal.ACCEL_X] = _accel_x_verdict(s[:, Signal.ACCEL_X], free_speed, dt_s)
    verdicts[Signal.SPEED] = _speed_verdict(s[:, Signal.SPEED], vx, dt_s)
    return verdicts


def _wheel_sign_verdicts(wheels: NDArray[np.float64], dt_s: float) -> dict[Signal, Verdict]:
    """Each wheel speed of ``wheels`` (n, 4) against the median of the other three, over
    the samples where that median moves: the median of their ratio below 0 is a flipped
    sign, near 0 a reading stuck at 0 (a locked wheel reads 0 too, but for a moment)."""
    verdicts: dict[Signal, Verdict] = {}
    for w in range(4):
        others = np.delete(wheels, w, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            reference = np.median(others, axis=1)
            rows = (reference >= _MIN_SPEED_MPS) & np.isfinite(wheels[:, w])
        slot = Signal(Signal.WHEEL_SPEED_FL + w)
        seconds = float(rows.sum()) * dt_s
        if seconds < MIN_MOVING_S:
            continue  # the yaw-rate witnesses' verdict stands
        ratio = float(np.median(wheels[rows, w] / reference[rows]))
        evidence = (f"over the median of the other wheels: {ratio:.2f} over {seconds:.0f} s "
                    "of driving")
        if ratio < _FLIPPED_SPEED_RATIO:
            verdicts[slot] = Verdict(State.FLIPPED, evidence)
        elif ratio < _STILL_SPEED_RATIO:
            verdicts[slot] = Verdict(State.SATURATED, evidence)
        else:
            verdicts[slot] = Verdict(State.OK, evidence)
    return verdicts


def _yaw_witness_verdicts(
    s: NDArray[np.float64], vx: NDArray[np.float64], dt_s: float, vehicle: VehicleParameters
) -> dict[Signal, Verdict]:
    """Verdicts of the slots behind the five yaw-rate witnesses (module docstring)."""
    r = s[:, Signal.YAW_RATE]
    ay = s[:, Signal.ACCEL_Y]
    with np.errstate(invalid="ignore", divide="ignore"):
        moving = vx >= _MIN_SPEED_MPS
        straight = moving & (np.abs(r) <= _STRAIGHT_YAW_RATE_RADPS) & (
            np.abs(ay) <= _STRAIGHT_AY_MPS2)
        witnesses = np.stack([
            r,
            ay / vx,
            vx * s[:, Signal.ROAD_WHEEL_ANGLE] / vehicle.wheelbase_m,
            _axle_witness(s[:, Signal.WHEEL_SPEED_FL], s[:, Signal.WHEEL_SPEED_FR], vx,
                          vehicle.track_front_m, straight),
            _axle_witness(s[:, Signal.WHEEL_SPEED_RL], s[:, Signal.WHEEL_SPEED_RR], vx,
                          vehicle.track_rear_m, straight),
        ])
        turning = (moving & (np.abs(r) >= _TURN_YAW_RATE_RADPS)
                   & (np.abs(ay) >= _TURN_MIN_AY_MPS2) & (np.abs(ay) <= _LINEAR_MAX_AY_MPS2))
    bound = np.flatnonzero(np.isfinite(witnesses).any(axis=1))
    rows = turning & np.isfinite(witnesses[bound]).all(axis=0)
    turning_s = float(rows.sum()) * dt_s
    verdicts: dict[Signal, Verdict] = {}
    for i in bound:
        others = [k for k in bound if k != i]
        words = f"{_WITNESS_WORDS[i]} against " + _listed([_WITNESS_WORDS[k] for k in others])
        if turning_s < MIN_TURNING_S or len(others) < 2:
            verdict = Verdict(State.TOO_LITTLE,
                              f"not enough turning to judge ({turning_s:.0f} s of "
                              f"{MIN_TURNING_S:g} s needed, for {words})")
            for slot in _WITNESS_SLOTS[i]:
                verdicts[slot] = verdict
            continue
        scaled = witnesses[:, rows] / np.sqrt(np.mean(witnesses[:, rows] ** 2, axis=1))[:, None]
        consensus = scaled[others].mean(axis=0)
        correlation = _correlation(scaled[i], consensus)
        evidence = f"{words}: correlation {correlation:.2f} over {turning_s:.0f} s of turning"
        pair = _WITNESS_SLOTS[i]
        for slot in pair:
            partner = next((p for p in pair if p != slot), None)
            verdicts[slot] = Verdict(_state(correlation, partner is not None), evidence, partner)
    return verdicts


def _axle_witness(
    left: NDArray[np.float64],
    right: NDArray[np.float64],
    vx: NDArray[np.float64],
    track_m: float,
    straight: NDArray[np.bool_],
) -> NDArray[np.float64]:
    """The yaw rate one axle's wheels imply, (v_right - v_left) / track [rad/s], less the
    difference their rolling radii make, a share of v_x taken from straight running."""
    share = (right - left) / vx
    known = straight & np.isfinite(share)
    offset = float(np.median(share[known])) if known.any() else 0.0
    return (share - offset) * vx / track_m


def _accel_x_verdict(ax: NDArray[np.float64], v: NDArray[np.float64], dt_s: float) -> Verdict:
    """a_x against the slope of the low-passed speed ``v`` of the undriven wheels (of all
    four on an all-wheel-drive car): slipping while braking, they still slow down."""
    slope = np.gradient(_low_pass(v, dt_s), dt_s) if len(v) > 1 else np.full_like(v, np.nan)
    smooth_ax = _low_pass(ax, dt_s)
    with np.errstate(invalid="ignore"):
        rows = ((np.abs(slope) >= _ACCELERATING_MPS2) & (v >= _MOVING_MPS)
                & np.isfinite(smooth_ax))
    seconds = float(rows.sum()) * dt_s
    words = "a_x against the slope of the wheel speeds"
    if not np.isfinite(ax).any():
        return Verdict(State.NOT_CHECKED, "no value decoded")
    if seconds < MIN_ACCELERATING_S:
        return Verdict(State.TOO_LITTLE, f"not enough acceleration or braking to judge "
                       f"({seconds:.0f} s of {MIN_ACCELERATING_S:g} s needed, for {words})")
    correlation = _correlation(smooth_ax[rows], slope[rows])
    return Verdict(_state(correlation, False), f"{words}: correlation {correlation:.2f} over "
                   f"{seconds:.0f} s of acceleration and braking")


def _speed_verdict(speed: NDArray[np.float64], vx: NDArray[np.float64], dt_s: float) -> Verdict:
    """The speed signal against the wheels' mean speed: its sign and its scale."""
    if not np.isfinite(speed).any():
        return Verdict(State.NOT_CHECKED, "no value decoded")
    with np.errstate(invalid="ignore"):
        rows = (vx >= _MIN_SPEED_MPS) & np.isfinite(speed)
    seconds = float(rows.sum()) * dt_s
    if seconds < MIN_MOVING_S:
        return Verdict(State.TOO_LITTLE, f"not enough driving to judge ({seconds:.0f} s of "
                       f"{MIN_MOVING_S:g} s needed)")
    ratio = float(np.median(speed[rows] / vx[rows]))
    state = (State.FLIPPED if ratio < _FLIPPED_SPEED_RATIO
             else State.SATURATED if ratio < _STILL_SPEED_RATIO else State.OK)
    return Verdict(state, f"speed over the wheels' mean: {ratio:.4f} ({(ratio - 1) * 100:+.1f} %) "
                   f"over {seconds:.0f} s of driving")


def _low_pass(values: NDArray[np.float64], dt_s: float) -> NDArray[np.float64]:
    """Centred moving mean over about :data:`_SMOOTHING_S`; NaN wherever it spans a NaN."""
    n = max(1, int(round(_SMOOTHING_S / dt_s)))
    if len(values) < n:
        return np.full_like(values, np.nan)
    return np.convolve(values, np.ones(n) / n, mode="same")


def _correlation(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """Uncentred correlation (cosine) of two series: their sign agreement, in [-1, 1]."""
    norm = float(np.sqrt(np.dot(a, a) * np.dot(b, b)))
    return float(np.dot(a, b)) / norm if norm > 0.0 else 0.0


def _state(correlation: float, pair: bool) -> State:
    """The verdict of a correlation; a flipped wheel pair is a swapped one."""
    if correlation <= -AGREEMENT:
        return State.SWAPPED if pair else State.FLIPPED
    if correlation >= AGREEMENT:
        return State.OK
    return State.UNDECIDED


def _listed(words: list[str]) -> str:
    """``a, b and c``."""
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]
