"""One step of input conditioning: the input window, yaw acceleration, v_x, loads, z, R, Q.

Turns the raw input vector of a step into what the filter needs: the model inputs ``u``
(:mod:`mu_can.vehicle.kernels`), the measurement z = (a_x, a_y, r') with its covariance R
(eq. 12, three rows: ERRATA), the process noise Q of the exact random-walk time update
(eq. 11) for this step's dt, and the drift dx of the lateral-speed state.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba
from mu_can.estimator.road_slope import (
    R_BANK,
    R_GRADE,
    R_SIZE,
    STEADY_AX_BAND_MPS2,
    STEADY_SPEED_SLOPE_MPS2,
    integration_variance_rate,
    observe_bank,
    observe_grade,
    predict_slope,
    slope_flags,
    start_slope,
)
from mu_can.estimator.settings import (
    C_ACCEL_VAR,
    C_AX_OFFSET_SAMPLES,
    C_BIAS_INDEX,
    C_BIAS_RATE,
    C_DRIVEN_AXLE,
    C_MAX_GAP_S,
    C_MIN_SPEED,
    C_MU_COMMON_RATE,
    C_MU_WHEEL_RATE,
    C_NORMALISED,
    C_PLAUSIBILITY_GAIN,
    C_PLAUSIBILITY_LIMIT,
    C_RATE_HZ,
    C_SPEED_SIGNAL_VAR,
    C_VY_INDEX,
    C_VY_RATE,
    C_WHEEL_SPEED_VAR,
    C_YAW_ACCEL_MODEL_VAR,
    C_YAW_OFFSET_SAMPLES,
    C_YAW_RATE_VAR,
)
from mu_can.estimator.signals import Signal
from mu_can.estimator.speed_signs import (
    S_SIZE,
    SPEED_SIGNAL,
    judge_speed_signs,
    speed_sign_flags,
    speed_sign_in_doubt,
)
from mu_can.estimator.status import Status
from mu_can.estimator.steer_compliance import add_compliance_uncertainty, road_wheel_angle
from mu_can.estimator.vehicle_speed import (
    BRAKING_MPS2,
    V_LAST_T,
    V_SPEED,
    V_VARIANCE,
    update_vehicle_speed,
)
from mu_can.estimator.wheel_calibration import (
    K_SIZE,
    K_VARIANCE,
    SPEED_FACTOR,
    add_calibration_uncertainty,
    calibration_flags,
    corrected,
    learn_calibration,
    speed_signal_usable,
    start_calibration,
)
from mu_can.estimator.yaw_acceleration import windowed_slope
from mu_can.vehicle.kernels import (
    U_FZ,
    U_ROAD_WHEEL_ANGLE,
    U_VX,
    U_VY,
    U_WHEEL_SPEED,
    U_YAW_RATE,
    add_input_variance,
    vertical_loads,
)
from mu_can.vehicle.parameters import P_CG_TO_FRONT, P_CG_TO_REAR

# Slots of the window bookkeeping array.
W_CURSOR = 0  # next ring slot to write
W_COUNT = 1  # samples in the ring
W_LAST_T = 2  # time of the previous step [s]
W_SIDESLIP_ACCEL = 3  # running mean of |a_y - v_x r| [m/s^2], the plausibility check
W_IMPLAUSIBLE = 4  # 1 from the mean's exceeding the limit until it falls below half of it
W_YAW_OFFSET = 5  # the yaw-rate sensor's offset, averaged over straight running [rad/s]
W_YAW_OFFSET_SAMPLES = 6  # samples in that average, up to C_YAW_OFFSET_SAMPLES
W_AX_OFFSET = 7  # the a_x offset of the v_x integration, averaged over free rolling [m/s^2]
W_AX_OFFSET_SAMPLES = 8  # samples in that average, up to C_AX_OFFSET_SAMPLES
W_SIDESLIP_DRIFT = 9  # slow running mean of a_y - v_x r, signed [m/s^2], the bias check
W_CALIBRATION = 10  # the wheel and speed-signal calibration (wheel_calibration.K_*) from here
# the sign check's slots follow the calibration's; its two means lie in [-1, 1]
W_AY_DISSENT = W_CALIBRATION + K_SIZE  # running mean of a_y's disagreement with v_x r in turns
W_AY_FLIPPED = W_AY_DISSENT + 1  # 1 from that mean's exceeding _FLIP_ON until it falls below 0
W_AX_DISSENT = W_AY_DISSENT + 2  # running mean of a_x's disagreement with the wheels' slope
W_AX_FLIPPED = W_AY_DISSENT + 3  # likewise
W_SLOPE = W_AY_DISSENT + 4  # the road's grade and bank (road_slope.R_*) from here
W_STEER_DISSENT = W_SLOPE + R_SIZE  # mean disagreement of v_x^2 delta / l with v_x r in turns
W_STEER_FLIPPED = W_STEER_DISSENT + 1  # likewise
W_SPEED_SIGNS = W_STEER_FLIPPED + 1  # the speeds' sign check (speed_signs.S_*) from here
W_SIZE = W_SPEED_SIGNS + S_SIZE

# The sideslip acceleration v_y' = a_y - v_x r averages to nothing over a few seconds, as v_y
# itself stays within a few m/s; a yaw-rate or a_y bias does not average out. Its mean over
# this window may reach 0.5 m/s^2 from road bank (5 %) or a hard transient, not 1 m/s^2: a
# 5 deg/s yaw-rate bias at 60 km/h makes 1.45 m/s^2 and passes the |a_y - v_x r| check.
_DRIFT_WINDOW_S = 4.0
_DRIFT_LIMIT_MPS2 = 1.0

# A flipped a_y or yaw rate makes a_y read -v_x r in a turn, a flipped a_x -v_x' wherever the
# wheels' slope says v_x'. Evidence is taken where v_x r, or that slope, is beyond what bank
# or grade (6 %: 0.6 m/s^2) and sensor offsets could turn in sign; a mean disagreement over
# about a second of such steps beyond _FLIP_ON flags the sign, and only agreement clears it.
_EVIDENCE_MPS2 = 1.0
_DISSENT_STEPS_S = 1.0
_FLIP_ON = 0.5
# A turn whose |a_y| passes this [m/s^2] has rows that hang on the signs. Below it the
# tyres are far from saturation, and straight braking on split mu, steered against its yaw
# (|a_y| under 0.45 m/s^2, v_x r up to 1 m/s^2), keeps the yaw row that tells its sides.
_TURNING_MPS2 = 0.5
# The variance of a row that carries nothing [(m/s^2)^2, (rad/s^2)^2]: against the model's
# sensitivities (some 10 m/s^2 per unit of mu) it informs no state, and S, wide in those
# rows and uncorrelated across them, stays positive definite.
_UNKNOWN_SIGN_VAR = 1e8
# The steering says the sign of the turn only in the tyres' linear range: beyond it a car may
# be steered against its yaw (countersteer at the limit).
_STEER_LINEAR_MAX_AY_MPS2 = 4.0

# Straight running, where the yaw rate is 0: road-wheel angle [rad], a_y [m/s^2] and yaw
# rate [rad/s] all within these (the last bounds a sensor offset far beyond any real one).
_STRAIGHT_STEER_RAD = 0.004
_STRAIGHT_AY_MPS2 = 0.3
_STRAIGHT_YAW_RATE_RADPS = 0.01

# Free rolling, where the wheel radii are learnt: |a_x| within this [m/s^2] (the drive slip
# it needs, 0.2 % at most, is modelled; its stiffness error is not), faster than this
# [m/s], where a wheel-speed count's quantisation is far below a radius error, and straight
# or in a turn of |a_y| up to this [m/s^2]. In a turn each wheel's speed is its own path's,
# v_x - y r along its heading (the wheel-speed difference of an axle is track x yaw rate),
# which the implied speeds invert; a sine steer that never runs straight still teaches the
# left/right radii. Below 0.2 g the tyres' slip angles, the cornering drag the driven wheels
# make up and the load transfer between their stiffnesses move no slip by 0.05 %.
_FREE_ROLLING_AX_MPS2 = 0.3
# Or a steady climb (or descent): |a_x| up to this [m/s^2], a 10 % grade's g sin(theta) and
# some drag, while a_x less the grade the car feels (the learnt offset and the grade
# filter's excess: :mod:`~mu_can.estimator.road_slope`) is within _FREE_ROLLING_AX_MPS2 and
# a_x holds steady over the input window (slip lags a change of force). A drive and a brake
# force at once look alike; they load the axles apart but an axle's two wheels alike, so
# only each axle's left/right split is learnt there
# (:func:`~mu_can.estimator.wheel_calibration.learn_calibration`); without it a car that
# climbs from its start would read its radius errors as slip on the whole climb.
_CLIMB_AX_MPS2 = 1.0
_CALIBRATION_MIN_SPEED_MPS = 8.0
_CALIBRATION_AY_MPS2 = 2.0

_YAW = int(Signal.YAW_RATE)
_DELTA = int(Signal.ROAD_WHEEL_ANGLE)
_AX = int(Signal.ACCEL_X)
_AY = int(Signal.ACCEL_Y)
_SPEED = int(Signal.SPEED)
_VY_SIGNAL = int(Signal.LATERAL_VELOCITY)
_N_REQUIRED = _AY + 1

_STALE = int(Status.INPUTS_STALE)
_LOW_SPEED = int(Status.LOW_SPEED)
_BRIDGED = int(Status.SPEED_BRIDGED)
_WARMING_UP = int(Status.WARMING_UP)
_IMPLAUSIBLE = int(Status.INPUTS_IMPLAUSIBLE)
_SIGN_SUSPECT = int(Status.SIGN_SUSPECT)
_ROAD_SLOPE = int(Status.ROAD_SLOPE)


@numba.njit(cache=True, nogil=True)
def _process_noise(c: NDArray[np.float64], dt_s: float, q: NDArray[np.float64]) -> None:
    """Q of the random walk over dt (eq. 11): a road mu shared by the wheels plus each wheel's
    own deviation, the lateral-speed state's unmodelled drift, the acceleration biases'."""
    common = c[C_MU_COMMON_RATE] * dt_s
    own = c[C_MU_WHEEL_RATE] * dt_s
    n = q.shape[0]
    for i in range(n):
        for j in range(n):
            q[i, j] = 0.0
    for i in range(4):
        for j in range(4):
            q[i, j] = common
        q[i, i] += own
    vy_index = int(c[C_VY_INDEX])
    if vy_index >= 0:
        q[vy_index, vy_index] = c[C_VY_RATE] * dt_s
    bias_index = int(c[C_BIAS_INDEX])
    if bias_index >= 0:
        q[bias_index, bias_index] = c[C_BIAS_RATE] * dt_s
        q[bias_index + 1, bias_index + 1] = c[C_BIAS_RATE] * dt_s


@numba.njit(cache=True, nogil=True)
def condition_step(
    c: NDArray[np.float64],
    p: NDArray[np.float64],
    t_s: float,
    signals: NDArray[np.float64],
    ring: NDArray[np.float64],
    ring_t: NDArray[np.float64],
    window: NDArray[np.float64],
    speed: NDArray[np.float64],
    x: NDArray[np.float64],
    u: NDArray[np.float64],
    z: NDArray[np.float64],
    r_cov: NDArray[np.float64],
    q: NDArray[np.float64],
    dx: NDArray[np.float64],
    point_work: NDArray[np.float64],
    z_work: NDArray[np.float64],
    mu_std: NDArray[np.float64],
) -> int:
    """Condition the inputs of the step at ``t_s`` [s]; returns the status bits it found.

    Writes ``u``, ``z`` (3,), ``r_cov`` (3, 3), ``q`` (n, n) and ``dx`` (n,) in place; ``x``
    is the filter's mean before the step and ``mu_std`` (4,) its per-wheel std, ``point_work``
    (2, n) and ``z_work`` (2, 3) are scratch. Every input is taken at the centre of the
    window, where the yaw-rate slope is unbiased. With INPUTS_STALE, LOW_SPEED, WARMING_UP,
    INPUTS_IMPLAUSIBLE or SIGN_SUSPECT among the bits, z is not to be used. The wheel speeds
    and the speed signal enter the ring over their calibration factors
    (:mod:`~mu_can.estimator.wheel_calibration`), learnt on free-rolling steps.
    """
    n_window = ring.shape[0]
    rate = c[C_RATE_HZ]
    dt = t_s - window[W_LAST_T] if window[W_COUNT] > 0 else 1.0 / rate
    if dt <= 0.0 or dt > c[C_MAX_GAP_S]:
        window[W_COUNT] = 0.0  # time went backwards or jumped: start the window again
        dt = min(max(dt, 0.0), c[C_MAX_GAP_S])
    window[W_LAST_T] = t_s
    _process_noise(c, dt, q)
    for i in range(dx.shape[0]):
        dx[i] = 0.0

    calibration = window[W_CALIBRATION:W_CALIBRATION + K_SIZE]
    start_calibration(c, calibration)
    slope = window[W_SLOPE:W_SLOPE + R_SIZE]
    start_slope(slope)
    predict_slope(slope, dt)
    cursor = int(window[W_CURSOR])
    for i in range(signals.shape[0]):
        ring[cursor, i] = signals[i]
    for w in range(4):
        ring[cursor, w] = corrected(calibration, w, signals[w])
    ring[cursor, _SPEED] = corrected(calibration, SPEED_FACTOR, signals[_SPEED])
    ring_t[cursor] = t_s
    cursor = (cursor + 1) % n_window
    window[W_CURSOR] = cursor
    window[W_COUNT] = min(window[W_COUNT] + 1.0, n_window)
    # a wheel or speed signal of the wrong sign is not a radius or a scale: flagged as such,
    # and neither calibrated nor taken for v_x
    flipped = judge_speed_signs(window[W_SPEED_SIGNS:W_SPEED_SIGNS + S_SIZE], signals, rate)
    flags = calibration_flags(c, calibration) | speed_sign_flags(flipped)
    if window[W_COUNT] < n_window:
        return flags | _WARMING_UP

    for k in range(n_window):
        if not math.isfinite(ring[k, _YAW]):
            return flags | _STALE
    centre = ring[(cursor + n_window // 2) % n_window]
    for i in range(_N_REQUIRED):
        if not math.isfinite(centre[i]):
            return flags | _STALE
    vy_index = int(c[C_VY_INDEX])
    vy = x[vy_index] if vy_index >= 0 else centre[_VY_SIGNAL]
    if not math.isfinite(vy):
        return flags | _STALE

    # a speed signal whose scale is not yet learnt, beyond its calibratable scale or of the
    # wrong sign is not used: v_x and the reference of a_x's slope come from the wheels, as
    # if no speed signal were bound
    use_speed = (speed_signal_usable(c, calibration) and not flipped & (1 << SPEED_SIGNAL)
                 and math.isfinite(centre[_SPEED]))
    speed_signal = centre[_SPEED] if use_speed else math.nan
    yaw_rate = centre[_YAW] - window[W_YAW_OFFSET]
    ax = centre[_AX]
    ay = centre[_AY]
    straight = _straight(centre[_DELTA], ay, centre[_YAW])
    # v_x' = a_x + r v_y - g sin(theta): the offset and the grade's change off a_x, and the
    # grade's uncertainty on the integration (in at most max_gap_s: longer restarts it)
    ax_kinematic = ax - window[W_AX_OFFSET] - slope[R_GRADE]
    speed[V_VARIANCE] += integration_variance_rate(slope, True) * min(
        max(t_s - speed[V_LAST_T], 0.0), c[C_MAX_GAP_S])
    if update_vehicle_speed(c, p, speed, t_s, centre, ax_kinematic, yaw_rate, vy,
                            speed_signal, x, mu_std):
        flags |= _BRIDGED
    vx = speed[V_SPEED]
    if vx < c[C_MIN_SPEED]:
        return flags | _LOW_SPEED

    yaw_acceleration, sxx = windowed_slope(ring_t, ring, _YAW)
    observe_bank(slope, ay - vx * yaw_rate, yaw_rate, yaw_acceleration)
    # a_x - v_x' = g sin(theta) - r v_y
    _observe_grade(c, slope, ring, ring_t, centre,
                   ax - window[W_AX_OFFSET] + yaw_rate * vy, flags & _BRIDGED != 0, sxx,
                   use_speed)
    if straight:
        # driving straight the yaw rate is 0: the sensor reads its offset
        _running_mean(window, W_YAW_OFFSET, W_YAW_OFFSET_SAMPLES, c[C_YAW_OFFSET_SAMPLES],
                      centre[_YAW])
        if not flags & _BRIDGED:
            _learn_accel_x_offset(c, window, ring, ring_t, centre, use_speed)
    # plausibility: a_y - v_x r is the sideslip acceleration v_y', small on any road car; a
    # stuck or failing yaw-rate or lateral sensor makes it large and lasting
    # and the signed mean of the same over seconds: a biased sensor, below that check
    sideslip_accel = ay - vx * yaw_rate
    window[W_SIDESLIP_ACCEL] += (abs(sideslip_accel) - window[W_SIDESLIP_ACCEL]) * c[
        C_PLAUSIBILITY_GAIN
    ]
    window[W_SIDESLIP_DRIFT] += (sideslip_accel - window[W_SIDESLIP_DRIFT]) * min(
        1.0, 1.0 / (_DRIFT_WINDOW_S * rate)
    )
    drift = abs(window[W_SIDESLIP_DRIFT])
    if window[W_SIDESLIP_ACCEL] > c[C_PLAUSIBILITY_LIMIT] or drift > _DRIFT_LIMIT_MPS2:
        window[W_IMPLAUSIBLE] = 1.0
    elif (window[W_SIDESLIP_ACCEL] < 0.5 * c[C_PLAUSIBILITY_LIMIT]
          and drift < 0.5 * _DRIFT_LIMIT_MPS2):
        window[W_IMPLAUSIBLE] = 0.0  # hysteresis: a sensor that failed once must prove itself
    flags |= _sign_suspect(c, window, ring, ring_t, centre, ay, vx * yaw_rate,
                           flags & _BRIDGED != 0, p, vx, use_speed)
    # the a_y and r' rows of a turn hang on the signs of a_y, r and the steering: neither is
    # learnt from before some evidence has confirmed them (their means below 0)
    lateral_unconfirmed = abs(ay) >= _TURNING_MPS2 and not (
        window[W_AY_DISSENT] < 0.0 and window[W_STEER_DISSENT] < 0.0)
    if window[W_IMPLAUSIBLE] != 0.0:
        return flags | _IMPLAUSIBLE
    if flags & _SIGN_SUSPECT:
        return flags  # nor are the radii learnt from an input that may be false
    flags |= slope_flags(slope, window[W_AX_OFFSET])
    if flags & _ROAD_SLOPE:
        return flags  # a slope beyond the model: nothing is learnt from the step
    free_rolling = abs(ax) <= _FREE_ROLLING_AX_MPS2
    climbing = (not free_rolling and abs(ax) <= _CLIMB_AX_MPS2
                and abs(ax_kinematic) <= _FREE_ROLLING_AX_MPS2 and _steady_ax(ring))
    if (abs(ay) <= _CALIBRATION_AY_MPS2 and not flags & _BRIDGED
            and (free_rolling or climbing) and vx >= _CALIBRATION_MIN_SPEED_MPS):
        learn_calibration(c, p, calibration, centre, ax, yaw_rate, vy, vx, x, mu_std, climbing)
    u[U_VX] = vx
    u[U_VY] = vy
    u[U_YAW_RATE] = yaw_rate
    u[U_ROAD_WHEEL_ANGLE] = road_wheel_angle(c, p, centre[_DELTA], ay)
    for w in range(4):
        u[U_WHEEL_SPEED + w] = centre[w]
    fz = vertical_loads(p, ax, ay)
    for w in range(4):
        u[U_FZ + w] = fz[w]

    # z = (a_x, a_y, r'): eq. 12 has three rows, so R is 3 x 3 (ERRATA)
    z[0] = ax
    z[1] = ay
    z[2] = yaw_acceleration
    for i in range(3):
        for j in range(3):
            r_cov[i, j] = 0.0
    r_cov[0, 0] = c[C_ACCEL_VAR]
    r_cov[1, 1] = c[C_ACCEL_VAR]
    r_cov[2, 2] = c[C_YAW_RATE_VAR] / sxx + c[C_YAW_ACCEL_MODEL_VAR]
    normalised = c[C_NORMALISED] != 0.0
    add_calibration_uncertainty(c, calibration, x, p, u, normalised, vy_index, point_work,
                                z_work, r_cov)
    speed_var = speed[V_VARIANCE]
    if math.isfinite(speed_signal):
        # v_x rides on the speed signal, and on the error of its learnt scale
        speed_var += calibration[K_VARIANCE + SPEED_FACTOR] * vx * vx
    # slip, and so every tyre force, hangs on v_x: while v_x is bridged on a_x (braking) its
    # variance grows, and the rows it feeds lose their weight accordingly
    add_input_variance(x, p, u, normalised, vy_index, U_VX, 0.01 * max(1.0, u[U_VX]),
                       speed_var, point_work, z_work, r_cov)
    add_compliance_uncertainty(c, x, p, u, normalised, vy_index, ay, point_work, z_work,
                               r_cov)
    if vy_index >= 0:
        # lateral kinematics: v_y' = a_y - r v_x - g sin(phi) cos(theta), the bank (with the
        # a_y offset) as its filter has it, its uncertainty on v_y's random walk
        dx[vy_index] = dt * (ay - yaw_rate * vx - slope[R_BANK])
        q[vy_index, vy_index] += integration_variance_rate(slope, False) * dt
    if lateral_unconfirmed:
        _drop_lateral_rows(r_cov)
    return flags


@numba.njit(cache=True, nogil=True)
def _drop_lateral_rows(r_cov: NDArray[np.float64]) -> None:
    """Make the a_y and r' rows of R carry nothing: their noise far beyond any model error
    (:data:`_UNKNOWN_SIGN_VAR`), uncorrelated with the a_x row.

    The sign evidence needs |v_x r| of :data:`_EVIDENCE_MPS2`, and a turn's entry comes
    before it: a flipped r there already reads as slip angle the tyres do not have, and r' as
    a yaw moment of the wrong side. Once a_y's and the steering's means have fallen below 0
    the rows count again; a step below :data:`_TURNING_MPS2` needs no sign.
    """
    for i in (1, 2):
        for j in range(3):
            r_cov[i, j] = 0.0
            r_cov[j, i] = 0.0
        r_cov[i, i] = _UNKNOWN_SIGN_VAR


@numba.njit(cache=True, nogil=True)
def _steady_ax(ring: NDArray[np.float64]) -> bool:
    """a_x holds within :data:`~mu_can.estimator.road_slope.STEADY_AX_BAND_MPS2` over the
    input window: the drive or brake force, and with it every wheel's slip, is steady."""
    low = math.inf
    high = -math.inf
    for k in range(ring.shape[0]):
        low = min(low, ring[k, _AX])
        high = max(high, ring[k, _AX])
    return bool(high - low <= STEADY_AX_BAND_MPS2)


@numba.njit(cache=True, nogil=True)
def _observe_grade(
    c: NDArray[np.float64],
    slope: NDArray[np.float64],
    ring: NDArray[np.float64],
    ring_t: NDArray[np.float64],
    centre: NDArray[np.float64],
    ax_mps2: float,
    bridged: bool,
    sxx: float,
    use_speed: bool,
) -> None:
    """Update the grade with a_x (``ax_mps2``: offset off, r v_y on) against the slope of
    the reference speed (:func:`_reference_slope`; ``bridged``: the observer rode on a_x).

    Only where a_x holds steady over the window: slip follows force, so in a force's change
    no wheel's slope is the car's. The wheels, as they may slip, only where that slope is
    small too (:data:`~mu_can.estimator.road_slope.STEADY_SPEED_SLOPE_MPS2`), and where the
    four are the reference, only where they agree on it (one spinning up would not). The
    speed signal only where ``use_speed``: once its scale is learnt (its std below a third
    of its prior's), as the ring holds it over the scale of each sample's step and a scale
    still being learnt (2.5 % within the first two seconds) changes its slope by half a
    m/s^2, and while neither its scale nor its sign is mismatched; else the wheels are the
    reference, as without the signal. Each wheel speed or the speed signal is a sample of
    its noise in the windowed slope, whose noise gain is ``sxx`` [s^2]
    (:func:`~mu_can.estimator.yaw_acceleration.windowed_slope`).
    """
    if c[C_AX_OFFSET_SAMPLES] == 0.0:
        return  # a_x's excess over v_x' is not to be learnt (accel_x_offset_time_s 0)
    if not _steady_ax(ring):
        return
    driven = int(c[C_DRIVEN_AXLE])
    if use_speed:
        noise_var = c[C_SPEED_SIGNAL_VAR]
    elif driven == 2 or bridged:
        low = math.inf
        high = -math.inf
        for w in range(4):
            wheel_slope = windowed_slope(ring_t, ring, w)[0]
            low = min(low, wheel_slope)
            high = max(high, wheel_slope)
        if not high - low <= STEADY_AX_BAND_MPS2:
            return
        noise_var = 0.25 * c[C_WHEEL_SPEED_VAR]  # the mean of four
    else:
        noise_var = 0.5 * c[C_WHEEL_SPEED_VAR]  # the mean of the free axle's two
    reference_slope = _reference_slope(c, ring, ring_t, centre, bridged, use_speed)
    if not (use_speed or abs(reference_slope) <= STEADY_SPEED_SLOPE_MPS2):
        return
    observe_grade(slope, ax_mps2 - reference_slope, noise_var / sxx, c[C_RATE_HZ],
                  ring.shape[0])


@numba.njit(cache=True, nogil=True)
def _sign_suspect(
    c: NDArray[np.float64],
    window: NDArray[np.float64],
    ring: NDArray[np.float64],
    ring_t: NDArray[np.float64],
    centre: NDArray[np.float64],
    ay_mps2: float,
    vx_yaw_rate_mps2: float,
    bridged: bool,
    p: NDArray[np.float64],
    vx_mps: float,
    use_speed: bool,
) -> int:
    """SIGN_SUSPECT if a_y, the yaw rate, a_x or the steering looks sent with the opposite
    sign, else 0.

    In a turn a_y is v_x r but for the small sideslip acceleration; with a_y or r flipped it
    is -v_x r. A bias leaves the sign alone in any turn its size does not exceed (a larger
    one the plausibility check flags). a_x likewise follows the slope s of the reference
    speed over acceleration and braking (:func:`_reference_slope`). The steering model's
    v_x^2 delta / l (``p``'s wheelbase l; sign only, the understeer gradient left out) has
    the sign of v_x r while |a_y| stays in the tyres' linear range. ``use_speed``: as
    :func:`_reference_slope`'s.
    """
    rate = c[C_RATE_HZ]
    _dissent(window, W_AY_DISSENT, W_AY_FLIPPED, ay_mps2, vx_yaw_rate_mps2, rate)
    _dissent(window, W_AX_DISSENT, W_AX_FLIPPED, centre[_AX],
             _reference_slope(c, ring, ring_t, centre, bridged, use_speed), rate)
    if abs(ay_mps2) <= _STEER_LINEAR_MAX_AY_MPS2:
        wheelbase = p[P_CG_TO_FRONT] + p[P_CG_TO_REAR]
        _dissent(window, W_STEER_DISSENT, W_STEER_FLIPPED,
                 vx_mps * vx_mps * centre[_DELTA] / wheelbase, vx_yaw_rate_mps2, rate)
    flipped = (window[W_AY_FLIPPED] != 0.0 or window[W_AX_FLIPPED] != 0.0
               or window[W_STEER_FLIPPED] != 0.0)
    return _SIGN_SUSPECT if flipped else 0


@numba.njit(cache=True, nogil=True)
def sign_in_doubt(window: NDArray[np.float64]) -> bool:
    """True while a_y's, a_x's, the steering's or a wheel speed's or the speed signal's
    (:mod:`~mu_can.estimator.speed_signs`) mean disagreement leans to a flipped sign
    (above 0) before it is certain enough to raise SIGN_SUSPECT: the step then makes no
    measurement update (the radii, learnt driving straight, still are).

    The mean takes about a second of turns to pass :data:`_FLIP_ON`; a flipped yaw rate
    drives every wheel's mu to its bound within a tenth of that. A sign that is right
    disagrees in few steps, and its mean falls below 0 with its first agreeing evidence.
    """
    return (window[W_AY_DISSENT] > 0.0 or window[W_AX_DISSENT] > 0.0
            or window[W_STEER_DISSENT] > 0.0
            or speed_sign_in_doubt(window[W_SPEED_SIGNS:W_SPEED_SIGNS + S_SIZE]))


@numba.njit(cache=True, nogil=True)
def _dissent(
    window: NDArray[np.float64],
    mean_slot: int,
    flag_slot: int,
    measured: float,
    expected: float,
    rate_hz: float,
) -> None:
    """Average the sign disagreement of ``measured`` with ``expected`` into the window.

    Only where |expected| passes :data:`_EVIDENCE_MPS2`: a step's disagreement,
    (|m - e| - |m + e|) / 2|e|, is -1 for m = e, +1 for m = -e; its mean beyond
    :data:`_FLIP_ON` sets ``window[flag_slot]``, below 0 clears it.
    """
    if not abs(expected) >= _EVIDENCE_MPS2:  # NaN included
        return
    dissent = (abs(measured - expected) - abs(measured + expected)) / (2.0 * abs(expected))
    if not math.isfinite(dissent):
        return
    window[mean_slot] += (dissent - window[mean_slot]) * min(1.0, 1.0 / (_DISSENT_STEPS_S
                                                                         * rate_hz))
    if window[mean_slot] > _FLIP_ON:
        window[flag_slot] = 1.0
    elif window[mean_slot] < 0.0:
        window[flag_slot] = 0.0


@numba.njit(cache=True, nogil=True)
def _reference_slope(
    c: NDArray[np.float64],
    ring: NDArray[np.float64],
    ring_t: NDArray[np.float64],
    centre: NDArray[np.float64],
    bridged: bool,
    use_speed: bool,
) -> float:
    """The slope over the window of the speed over ground (if ``use_speed``: bound, its
    scale learnt, and neither its scale nor its sign mismatched), else of the undriven axle's mean
    wheel speed, else (all-wheel drive, or ``bridged``: the reference wheels slip) of the
    four's [m/s^2]: braked or spinning, wheels still slow down or speed up with the car."""
    if use_speed:
        return windowed_slope(ring_t, ring, _SPEED)[0]
    driven = int(c[C_DRIVEN_AXLE])
    if driven == 2 or bridged:
        total = 0.0
        for w in range(4):
            total += windowed_slope(ring_t, ring, w)[0]
        return 0.25 * total
    first = 2 if driven == 0 else 0  # the non-driven axle
    return 0.5 * (windowed_slope(ring_t, ring, first)[0]
                  + windowed_slope(ring_t, ring, first + 1)[0])


@numba.njit(cache=True, nogil=True)
def _straight(delta_rad: float, ay_mps2: float, yaw_rate_radps: float) -> bool:
    """Straight running, where the yaw rate is 0 (the raw reading's bound leaves room for any
    real sensor offset)."""
    return (abs(delta_rad) <= _STRAIGHT_STEER_RAD and abs(ay_mps2) <= _STRAIGHT_AY_MPS2
            and abs(yaw_rate_radps) <= _STRAIGHT_YAW_RATE_RADPS)


@numba.njit(cache=True, nogil=True)
def _running_mean(
    window: NDArray[np.float64], value_slot: int, count_slot: int, limit: float, sample: float
) -> None:
    """Average ``sample`` into ``window[value_slot]``: a running mean over the first ``limit``
    samples, an exponential one of that length after them; ``limit`` 0 learns nothing."""
    if limit == 0.0:
        return
    count = min(window[count_slot] + 1.0, limit)
    window[count_slot] = count
    window[value_slot] += (sample - window[value_slot]) / count


@numba.njit(cache=True, nogil=True)
def _learn_accel_x_offset(
    c: NDArray[np.float64],
    window: NDArray[np.float64],
    ring: NDArray[np.float64],
    ring_t: NDArray[np.float64],
    centre: NDArray[np.float64],
    use_speed: bool,
) -> None:
    """Average the accelerometer's excess over the reference's slope into the a_x offset.

    Called on straight steps whose reference the v_x observer took. Unbraked over the whole
    window, the reference wheels (or the speed-over-ground signal) roll freely, so the slope
    of their speed is v_x' = a_x - offset (r v_y is 0 driving straight). An all-wheel-drive
    car without a speed signal (or with one ``use_speed`` rules out) has no free wheel: its
    offset is not learnt.
    """
    for k in range(ring.shape[0]):
        # braking as the observer judges it, on a_x with the offset learnt so far taken off
        if not ring[k, _AX] - window[W_AX_OFFSET] > BRAKING_MPS2:
            return
    if use_speed:
        slope = windowed_slope(ring_t, ring, _SPEED)[0]
    else:
        driven = int(c[C_DRIVEN_AXLE])
        if driven == 2:
            return
        first = 2 if driven == 0 else 0  # the non-driven axle
        slope = 0.5 * (windowed_slope(ring_t, ring, first)[0]
                       + windowed_slope(ring_t, ring, first + 1)[0])
    if math.isfinite(slope):
        _running_mean(window, W_AX_OFFSET, W_AX_OFFSET_SAMPLES, c[C_AX_OFFSET_SAMPLES],
                      centre[_AX] - slope)


@numba.njit(cache=True, nogil=True)
def add_accel_bias(points: NDArray[np.float64], bias_index: int, z: NDArray[np.float64]) -> None:
    """z_ax += b_ax and z_ay += b_ay at every point: the biases enter the measurement linearly."""
    for k in range(points.shape[0]):
        z[k, 0] += points[k, bias_index]
        z[k, 1] += points[k, bias_index + 1]
