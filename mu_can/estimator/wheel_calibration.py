"""Calibration of the wheels' rolling radii and the speed signal's scale against each other.

Tyre wear, pressure and load leave each wheel's effective rolling radius 1-2 % off the
nominal, and a speed signal reads a few percent high; a free-rolling wheel 1 % small reads
as 1 % slip, which at cruise is a stiffness-sized tyre force nobody applied. Where the
wheels roll freely (unbraked and steady, straight or turning below 0.2 g: the conditioning
judges it), each wheel's speed over the reference — the mean of the four wheels' implied
v_x, each with the slip the model expects of it taken off — measures its scale factor
(reading over truth), and the
speed signal's over the same reference measures its own. On a steady climb, where the driven
axle's slip hangs on a stiffness known to a third, only the free axle's left/right split is
learnt (:func:`learn_calibration`). Each factor is a scalar Kalman
filter in the calibration array (slots ``K_*``): its prior is 1 with the configured std, a
qualifying step's ratio has a variance that takes ``wheel_calibration_time_s`` of such
running to bring the prior's std to a tenth, and a small process noise lets it follow a
slow change (a tyre losing pressure). The factors divide the readings before anything else
sees them; their remaining variance enters the measurement covariance through the slips
(:func:`add_calibration_uncertainty`), so that an unconverged calibration reads as
uncertain, never as friction. The mean of the radii is not observable and is not learnt:
slips are ratios, which it leaves alone.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.settings import (
    C_CALIBRATION_MEASUREMENT_VAR,
    C_CALIBRATION_PROCESS_VAR,
    C_DRIVEN_AXLE,
    C_RADIUS_VAR,
    C_RATE_HZ,
    C_SPEED_SCALE_VAR,
    C_VY_INDEX,
)
from mu_can.estimator.signals import Signal
from mu_can.estimator.status import Status
from mu_can.estimator.vehicle_speed import slip_stiffness_per_load, wheel_reference_speed
from mu_can.vehicle.kernels import (
    U_ROAD_WHEEL_ANGLE,
    U_VX,
    U_VY,
    U_WHEEL_SPEED,
    U_YAW_RATE,
    free_rolling_speed,
    measure_points,
)
from mu_can.vehicle.parameters import (
    GRAVITY_MPS2,
    P_CG_TO_FRONT,
    P_CG_TO_REAR,
    P_DRAG_HALF,
    P_MASS,
    P_ROLLING_RESISTANCE,
)

# Slots of the calibration array; factor slots 0-3 are the wheels FL FR RL RR, 4 the speed
# signal.
K_DEVIATION = 0  # each factor minus 1 (reading over truth), 5 slots
K_VARIANCE = 5  # each factor's variance, 5 slots
K_STARTED = 10  # 0 until the priors are set
K_MOVING = 11  # each factor's recent innovation, a running mean over 0.2 s, 5 slots
K_SIZE = 16
SPEED_FACTOR = 4

# A ratio further than this from the factor learnt so far is taken at this distance: a
# wheel 20 % off rolls on another tyre or reads another wheel, and a single wild sample
# must not carry a factor there.
_MAX_INNOVATION = 0.2
# A factor beyond this many prior sigma is more than wear, pressure or a speedometer's
# allowance make: a wrong tyre, a flat, a wrong unit or a failing sensor.
MISMATCH_SIGMA = 2.0
# The window of the running mean of the innovation that tells a factor still moving [s].
_MOVING_TIME_S = 0.2
# A factor counts as learnt once its std is the prior's over this.
CONVERGED_SHARE = 3.0
# The relative step of the central difference that gives dz / d ln(wheel speed).
_SLIP_STEP = 1e-3

_SPEED = int(Signal.SPEED)
_DELTA = int(Signal.ROAD_WHEEL_ANGLE)
_RADIUS_MISMATCH = int(Status.WHEEL_RADIUS_MISMATCH)
_SPEED_MISMATCH = int(Status.SPEED_SIGNAL_MISMATCH)


@numba.njit(cache=True, nogil=True)
def start_calibration(c: NDArray[np.float64], k: NDArray[np.float64]) -> None:
    """Set every factor to its prior, 1 with the configured variance, unless already set."""
    if k[K_STARTED] != 0.0:
        return
    for i in range(5):
        k[K_DEVIATION + i] = 0.0
        k[K_MOVING + i] = 0.0
        k[K_VARIANCE + i] = c[C_RADIUS_VAR] if i < SPEED_FACTOR else c[C_SPEED_SCALE_VAR]
    k[K_STARTED] = 1.0


@numba.njit(cache=True, nogil=True)
def corrected(k: NDArray[np.float64], factor: int, reading: float) -> float:
    """The ``reading`` of wheel ``factor`` (0-3) or of the speed signal (4) over its factor."""
    return reading / (1.0 + k[K_DEVIATION + factor])


@numba.njit(cache=True, nogil=True)
def _mismatched(c: NDArray[np.float64], k: NDArray[np.float64], factor: int) -> bool:
    """The factor, or what it is still moving by, lies beyond two sigma of its prior."""
    prior = c[C_RADIUS_VAR] if factor < SPEED_FACTOR else c[C_SPEED_SCALE_VAR]
    limit = MISMATCH_SIGMA**2 * prior
    deviation = k[K_DEVIATION + factor]
    moving = k[K_MOVING + factor]
    return deviation * deviation > limit or moving * moving > limit


@numba.njit(cache=True, nogil=True)
def calibration_flags(c: NDArray[np.float64], k: NDArray[np.float64]) -> int:
    """WHEEL_RADIUS_MISMATCH if some wheel's factor, SPEED_SIGNAL_MISMATCH if the speed
    signal's, lies beyond two sigma of its prior, or is still moving by as much (a wheel far
    off at the start, before its factor gets there)."""
    flags = 0
    for w in range(4):
        if _mismatched(c, k, w):
            flags |= _RADIUS_MISMATCH
    if _mismatched(c, k, SPEED_FACTOR):
        flags |= _SPEED_MISMATCH
    return flags


@numba.njit(cache=True, nogil=True)
def speed_signal_usable(c: NDArray[np.float64], k: NDArray[np.float64]) -> bool:
    """False until the speed signal's scale is learnt (its std a third of the prior's, about
    a tenth of ``wheel_calibration_time_s`` of free rolling), and while the signal disagrees
    with the wheels beyond its calibratable scale. Uncalibrated, its 2-3 % error would add
    to every wheel's slip at once, and the wheels give v_x meanwhile."""
    converged = k[K_VARIANCE + SPEED_FACTOR] <= c[C_SPEED_SCALE_VAR] / CONVERGED_SHARE**2
    return converged and not _mismatched(c, k, SPEED_FACTOR)


@numba.njit(cache=True, nogil=True)
def expected_slip(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    mu: NDArray[np.float64],
    mu_std: NDArray[np.float64],
    wheel: int,
    ax_mps2: float,
    vx_mps: float,
) -> float:
    """The slip ratio the model gives ``wheel`` driving straight at ``ax_mps2`` (the
    accelerometer's specific force) and ``vx_mps``, in the linear range.

    A free wheel carries its rolling resistance, -f_r F_z. The driven axle carries the
    rest of the tyres' force, m a_x plus the drag the accelerometer does not feel; under
    front or rear drive that includes the free axle's rolling resistance. At cruise this is
    a slip of about 0.2 %, real drive slip that the radius factors must not absorb.
    """
    m = p[P_MASS]
    stiffness = slip_stiffness_per_load(c, p, mu, mu_std, wheel)
    driven = int(c[C_DRIVEN_AXLE])
    front = wheel < 2
    force = m * ax_mps2 + p[P_DRAG_HALF] * vx_mps * abs(vx_mps)
    if driven == 2:
        return force / (stiffness * m * GRAVITY_MPS2)
    if (driven == 0) != front:
        return -p[P_ROLLING_RESISTANCE] / stiffness
    wheelbase = p[P_CG_TO_FRONT] + p[P_CG_TO_REAR]
    front_share = p[P_CG_TO_REAR] / wheelbase
    axle_share = front_share if front else 1.0 - front_share
    free_load = m * GRAVITY_MPS2 * (1.0 - axle_share)
    force += p[P_ROLLING_RESISTANCE] * free_load
    return force / (stiffness * m * GRAVITY_MPS2 * axle_share)


@numba.njit(cache=True, nogil=True)
def _learn(
    c: NDArray[np.float64], k: NDArray[np.float64], factor: int, prior: float, ratio: float,
    unobserved_variance: float,
) -> None:
    """One scalar Kalman update of ``factor`` by a corrected reading's ``ratio`` to the
    reference (1 if the factor is right), and of its running mean innovation.

    ``unobserved_variance`` is the share of the factor's variance the ratio does not see
    (the axle's common part, on a climb: :func:`learn_calibration`): the update takes the
    variance no lower than that, nor raises it.
    """
    if prior == 0.0 or not math.isfinite(ratio):
        return
    before = k[K_VARIANCE + factor]
    variance = before + c[C_CALIBRATION_PROCESS_VAR] * prior
    gain = variance / (variance + c[C_CALIBRATION_MEASUREMENT_VAR] * prior)
    innovation = min(max(ratio - 1.0, -_MAX_INNOVATION), _MAX_INNOVATION)
    moving_gain = min(1.0, 1.0 / (_MOVING_TIME_S * c[C_RATE_HZ]))
    k[K_MOVING + factor] += (innovation - k[K_MOVING + factor]) * moving_gain
    # the reading over truth is (1 + deviation)(1 + innovation): the update in that space
    k[K_DEVIATION + factor] = (1.0 + k[K_DEVIATION + factor]) * (1.0 + gain * innovation) - 1.0
    k[K_VARIANCE + factor] = max(variance * (1.0 - gain), min(before, unobserved_variance))


@numba.njit(cache=True, nogil=True)
def learn_calibration(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    k: NDArray[np.float64],
    centre: NDArray[np.float64],
    ax_mps2: float,
    yaw_rate_radps: float,
    vy_mps: float,
    vx_mps: float,
    mu: NDArray[np.float64],
    mu_std: NDArray[np.float64],
    climbing: bool,
) -> None:
    """Learn the factors from one free-rolling step's corrected readings ``centre``.

    The caller judges the step free-rolling. ``ax_mps2`` is the accelerometer's specific
    force (what the tyres carry), ``yaw_rate_radps`` with its offset taken off. A wheel whose
    factor is mismatched is left out of the reference (its own factor still learns, so that
    the flag clears when the fault does); with every wheel mismatched all four make it.

    ``climbing``: a steady drive force beyond free rolling's, as up a grade. The driven
    axle's slip then hangs on the configured slip stiffness, a third off across tyres: on a
    6 % climb 0.5 % of drive slip known to 0.15 %, which the axles' factors would take up
    and every later slip carry. The free axle's two wheels roll alike, so each is taken
    against their mean only: their left/right split is learnt, the axles' common parts
    (a quarter of the prior variance each) and the speed signal's scale are not. Nor is the
    driven axle's split: an open differential drives both wheels with one torque, and on a
    split-mu climb the slippery side's slip would read as a radius.
    """
    if climbing:
        front = 0.5 * (
            _implied_speed(c, p, centre, 0, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu, mu_std)
            + _implied_speed(c, p, centre, 1, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu,
                             mu_std))
        rear = 0.5 * (
            _implied_speed(c, p, centre, 2, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu, mu_std)
            + _implied_speed(c, p, centre, 3, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu,
                             mu_std))
        if not (front > 0.0 and rear > 0.0):
            return
        common = 0.25 * c[C_RADIUS_VAR]
        driven = int(c[C_DRIVEN_AXLE])
        for w in range(4):
            if driven == 2 or (driven == 0) == (w < 2):
                continue
            axle = front if w < 2 else rear
            _learn(c, k, w, c[C_RADIUS_VAR], _implied_speed(
                c, p, centre, w, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu, mu_std) / axle,
                common)
        return
    implied = (
        _implied_speed(c, p, centre, 0, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu, mu_std),
        _implied_speed(c, p, centre, 1, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu, mu_std),
        _implied_speed(c, p, centre, 2, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu, mu_std),
        _implied_speed(c, p, centre, 3, ax_mps2, yaw_rate_radps, vy_mps, vx_mps, mu, mu_std),
    )
    reference = 0.0
    count = 0
    for w in range(4):
        if not _mismatched(c, k, w):
            reference += implied[w]
            count += 1
    if count == 0:
        for w in range(4):
            reference += implied[w]
        count = 4
    reference /= count
    if not reference > 0.0:
        return
    for w in range(4):
        _learn(c, k, w, c[C_RADIUS_VAR], implied[w] / reference, 0.0)
    _learn(c, k, SPEED_FACTOR, c[C_SPEED_SCALE_VAR], centre[_SPEED] / reference, 0.0)


@numba.njit(cache=True, nogil=True)
def _implied_speed(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    centre: NDArray[np.float64],
    wheel: int,
    ax_mps2: float,
    yaw_rate_radps: float,
    vy_mps: float,
    vx_mps: float,
    mu: NDArray[np.float64],
    mu_std: NDArray[np.float64],
) -> float:
    """The CG's v_x that ``wheel`` implies, its expected slip taken off [m/s]."""
    along = wheel_reference_speed(p, wheel, centre[wheel], yaw_rate_radps, vy_mps, centre[_DELTA])
    return along / (1.0 + expected_slip(c, p, mu, mu_std, wheel, ax_mps2, vx_mps))


@numba.njit(cache=True, nogil=True)
def rolling_speed_at_step(
    c: NDArray[np.float64], p: NDArray[np.float64], u: NDArray[np.float64],
    x: NDArray[np.float64], wheel: int,
) -> float:
    """The speed ``wheel`` reads when rolling freely at the step's inputs ``u`` and the
    estimate's v_y (the signal's where v_y is not a state) [m/s]."""
    vy_index = int(c[C_VY_INDEX])
    vy = x[vy_index] if vy_index >= 0 else u[U_VY]
    return free_rolling_speed(p, wheel, u[U_VX], vy, u[U_YAW_RATE], u[U_ROAD_WHEEL_ANGLE])


@numba.njit(cache=True, nogil=True)
def pull_reading(u: NDArray[np.float64], wheel: int, target: float, margin: float) -> None:
    """Move ``wheel``'s reading in ``u`` toward ``target`` by ``margin``, no farther."""
    excess = u[U_WHEEL_SPEED + wheel] - target
    u[U_WHEEL_SPEED + wheel] = target + math.copysign(max(abs(excess) - margin, 0.0), excess)


@numba.njit(cache=True, nogil=True)
def restore_readings(u: NDArray[np.float64], readings: tuple[float, float, float, float]) -> None:
    """Put the four wheel readings ``readings`` back into ``u``."""
    for w in range(4):
        u[U_WHEEL_SPEED + w] = readings[w]


@numba.njit(cache=True, nogil=True)
def slip_variance(c: NDArray[np.float64], k: NDArray[np.float64], wheel: int) -> float:
    """The variance that wheel ``wheel``'s calibration leaves on its slip ratio [1].

    Its factor's variance, plus the square of what it is still moving by (before a factor
    far off gets there, the gap is the slip's error). A mismatched wheel's whole correction
    counts as uncertain (at least its deviation squared): nothing is then learnt from the
    slip of a wheel the calibration cannot vouch for.
    """
    variance = k[K_VARIANCE + wheel] + k[K_MOVING + wheel] ** 2
    if _mismatched(c, k, wheel):
        variance = max(variance, k[K_DEVIATION + wheel] ** 2, k[K_MOVING + wheel] ** 2)
    return float(variance)


@numba.njit(cache=True, nogil=True)
def add_calibration_uncertainty(
    c: NDArray[np.float64],
    k: NDArray[np.float64],
    x: NDArray[np.float64],
    p: NDArray[np.float64],
    u: NDArray[np.float64],
    normalised: bool,
    vy_index: int,
    point: NDArray[np.float64],
    z_work: NDArray[np.float64],
    r_cov: NDArray[np.float64],
) -> None:
    """Add the wheel factors' uncertainty to R: R += sum_w var_w J_w J_w^T, J_w = dz / d ln
    v_w at ``x``.

    A factor's error is its wheel's slip error (:func:`slip_variance`). ``point`` (2, n)
    and ``z_work`` (2, 3) are scratch.
    """
    for w in range(4):
        variance = slip_variance(c, k, w)
        if variance == 0.0:
            continue
        for j in range(2):
            for i in range(x.shape[0]):
                point[j, i] = x[i]
        speed = u[U_WHEEL_SPEED + w]
        u[U_WHEEL_SPEED + w] = speed * (1.0 + _SLIP_STEP)
        measure_points(point[:1], p, u, normalised, vy_index, z_work[:1])
        u[U_WHEEL_SPEED + w] = speed * (1.0 - _SLIP_STEP)
        measure_points(point[1:], p, u, normalised, vy_index, z_work[1:])
        u[U_WHEEL_SPEED + w] = speed
        for i in range(3):
            z_work[0, i] = (z_work[0, i] - z_work[1, i]) / (2.0 * _SLIP_STEP)
        for i in range(3):
            for j in range(3):
                r_cov[i, j] += variance * z_work[0, i] * z_work[0, j]


@numba.njit(cache=True, nogil=True)
def mismatched_wheels(c: NDArray[np.float64], k: NDArray[np.float64]) -> int:
    """Bit w set for each wheel w (0-3) whose factor raises WHEEL_RADIUS_MISMATCH."""
    mask = 0
    for w in range(4):
        if _mismatched(c, k, w):
            mask |= 1 << w
    return mask
