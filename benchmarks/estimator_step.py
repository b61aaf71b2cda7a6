"""One full estimator step against filterpy's CKF and UKF doing the same update, same process.

Run from the repository root: ``python -m benchmarks.estimator_step``.

mu_can's step is everything the daemon does per period: input window and yaw-rate
derivative, v_x observer, loads, kinematics and Dugoff at every cubature point, the CKF
update and the status bits; it is timed again with the default config's tabulated tyre
curves in place of Dugoff's, and with the default config itself (curves, the EKF and model
auto: both tyre-model forms side by side). filterpy's filters get the already conditioned
inputs of the same steps and only do their predict + update, with the measurement function a
filterpy user would write — the same model in plain numpy, one point per call — and again
with mu_can's compiled model as their measurement function, which leaves only the filter
machinery to compare. The steps over 1 ms are counted, with those in which the process was
preempted (another process ran). Then tracemalloc watches 100k steps for net memory growth.
"""

from __future__ import annotations

import argparse
import gc
import resource
import time
import tracemalloc

import numpy as np
from filterpy.kalman import CubatureKalmanFilter as FilterpyCKF
from filterpy.kalman import MerweScaledSigmaPoints
from filterpy.kalman import UnscentedKalmanFilter as FilterpyUKF

from mu_can.config import load_config
from mu_can.estimator import EstimatorSettings, MuEstimator, MultipleModelEstimator, make_estimator
from mu_can.estimator.status import NO_UPDATE
from mu_can.vehicle.kernels import (
    U_FZ,
    U_ROAD_WHEEL_ANGLE,
    U_VX,
    U_WHEEL_SPEED,
    U_YAW_RATE,
    measure_points,
)
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters, pack_parameters
from tests.oracles import vehicle_model as numpy_model
from tests.own_model_drive import drive, sine_steer

VEHICLE = VehicleParameters()
TYRE = TyreParameters()
RATE_HZ = 100.0
SLOW_STEP_US = 1000.0  # far beyond any step's own cost: what the machine, not the step, did

ConditionedStep = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(u, z, R, Q, dx) of one step that made a measurement update."""


def record_drive(duration_s: float) -> tuple[list[int], list[np.ndarray]]:
    """Signals of a growing sine steer at mu 0.7 that takes the tyres near their limit."""
    times, signals = [], []
    for t_ns, s, _ in drive(np.full(4, 0.7), duration_s, sine_steer(0.06, 0.5), rate_hz=RATE_HZ):
        times.append(t_ns)
        signals.append(s.copy())
    return times, signals


def time_mu_can(times: list[int], signals: list[np.ndarray], repeats: int,
                tyre: TyreParameters = TYRE,
                settings: EstimatorSettings | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-step wall time [us] of the estimator's step over ``repeats`` passes of the drive,
    and for each step whether the process was preempted in it (an involuntary context
    switch: the machine ran something else)."""
    samples, preempted = [], []
    period_ns = times[1] - times[0]
    span_ns = times[-1] + period_ns
    estimator: MuEstimator | MultipleModelEstimator = make_estimator(
        VEHICLE, tyre, settings or EstimatorSettings(), RATE_HZ)
    clock = time.perf_counter_ns
    for r in range(repeats):
        offset = r * span_ns
        for t_ns, s in zip(times, signals, strict=True):
            switches = _involuntary_switches()
            start = clock()
            estimator.step(t_ns + offset, s)
            samples.append(clock() - start)
            preempted.append(_involuntary_switches() > switches)
    return np.array(samples) / 1e3, np.array(preempted)


def _involuntary_switches() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_nivcsw


def conditioned_steps(times: list[int], signals: list[np.ndarray]) -> list[ConditionedStep]:
    """(u, z, R, Q, dx) of every step that made a measurement update, as mu_can made them."""
    estimator = MuEstimator(VEHICLE, TYRE, EstimatorSettings(), RATE_HZ)
    steps: list[ConditionedStep] = []
    for t_ns, s in zip(times, signals, strict=True):
        if not estimator.step(t_ns, s) & NO_UPDATE:
            f = estimator.filter
            steps.append((estimator._u.copy(), estimator._z.copy(), f.R.copy(), f.Q.copy(),
                          estimator._dx.copy()))
    return steps


def time_filterpy(kind: str, steps: list[ConditionedStep], repeats: int, compiled_h: bool
                  ) -> np.ndarray:
    """Per-step wall time [us] of filterpy's predict + update on the same conditioned steps."""
    p = pack_parameters(VEHICLE, TYRE)
    point = np.zeros((1, 5))
    z_point = np.zeros((1, 3))
    current = {"u": steps[0][0], "dx": steps[0][4]}

    def hx_compiled(x: np.ndarray) -> np.ndarray:
        point[0] = x
        measure_points(point, p, current["u"], False, 4, z_point)
        return z_point[0, :].copy()

    def hx_numpy(x: np.ndarray) -> np.ndarray:
        u = current["u"]
        return numpy_model.measure_at_loads(
            VEHICLE, TYRE, x[None, :], u[U_VX], u[U_YAW_RATE], u[U_ROAD_WHEEL_ANGLE],
            u[U_WHEEL_SPEED : U_WHEEL_SPEED + 4], u[U_FZ : U_FZ + 4],
        )[0, :]

    hx = hx_compiled if compiled_h else hx_numpy

    def fx(x: np.ndarray, dt: float) -> np.ndarray:
        return x + current["dx"]

    if kind == "ckf":
        f = FilterpyCKF(dim_x=5, dim_z=3, dt=1 / RATE_HZ, hx=hx, fx=fx)
    else:
        sigmas = MerweScaledSigmaPoints(5, alpha=1.0, beta=2.0, kappa=0.0)
        f = FilterpyUKF(dim_x=5, dim_z=3, dt=1 / RATE_HZ, hx=hx, fx=fx, points=sigmas)
    # filterpy's CKF keeps x and z as column vectors; its UKF as flat ones
    column = kind == "ckf"
    x0 = np.array([0.8, 0.8, 0.8, 0.8, 0.0])
    f.x = x0[:, None] if column else x0
    f.P = np.diag([0.35**2] * 4 + [0.3**2])
    samples = []
    clock = time.perf_counter_ns
    for _ in range(repeats):
        for u, z, r, q, dx in steps:
            current["u"], current["dx"] = u, dx
            f.Q, f.R = q, r
            start = clock()
            f.predict()
            f.update(z[:, None] if column else z)
            samples.append(clock() - start)
    return np.array(samples) / 1e3


def memory_growth(times: list[int], signals: list[np.ndarray], n_steps: int) -> int:
    """Net bytes that allocations in mu_can's code still hold after ``n_steps`` more steps."""
    estimator = MuEstimator(VEHICLE, TYRE, EstimatorSettings(), RATE_HZ)
    period_ns = times[1] - times[0]
    n = len(signals)
    for k in range(n):
        estimator.step(k * period_ns, signals[k])
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for k in range(n, n + n_steps):
        estimator.step(k * period_ns, signals[k % n])
    gc.collect()
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    in_package = [tracemalloc.Filter(True, "*/mu_can/*")]
    diff = after.filter_traces(in_package).compare_to(before.filter_traces(in_package), "filename")
    return sum(stat.size_diff for stat in diff)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="drive length [s]")
    parser.add_argument("--repeats", type=int, default=3, help="passes over the drive")
    parser.add_argument("--memory-steps", type=int, default=100_000)
    args = parser.parse_args()

    times, signals = record_drive(args.duration)
    time_mu_can(times[:200], signals[:200], 1)  # load the compiled kernels
    ours, ours_preempted = time_mu_can(times, signals, args.repeats)
    default = load_config(None)
    ours_curves, curves_preempted = time_mu_can(times, signals, args.repeats, default.tyre)
    ours_default, default_preempted = time_mu_can(times, signals, args.repeats, default.tyre,
                                                  default.estimator)
    steps = conditioned_steps(times, signals)
    peers = [
        (f"filterpy {kind.upper()}, {h} h", time_filterpy(kind, steps, 1, h == "compiled"))
        for h in ("numpy", "compiled")
        for kind in ("ckf", "ukf")
    ]

    print(f"estimator step, 4 wheels + v_y (n=5, m=3), exact Dugoff, {RATE_HZ:.0f} Hz drive")
    print(f"{'':30s}{'median us':>10s}{'p99 us':>10s}{'x mu_can step':>15s}")
    base = float(np.median(ours))
    rows = (("mu_can MuEstimator.step", ours), ("mu_can, tabulated tyre curves", ours_curves),
            ("mu_can, default config", ours_default), *peers)
    for name, samples in rows:
        median = float(np.median(samples))
        print(f"{name:30s}{median:10.1f}{np.percentile(samples, 99):10.1f}{median / base:14.1f}x")
    for name, samples, preempted in (("exact Dugoff", ours, ours_preempted),
                                     ("tabulated curves", ours_curves, curves_preempted),
                                     ("default config", ours_default, default_preempted)):
        slow = samples > SLOW_STEP_US
        print(f"mu_can, {name}: {int(slow.sum())} of {slow.size} steps over "
              f"{SLOW_STEP_US / 1e3:g} ms, {int((slow & preempted).sum())} of them preempted")
    for n_steps in (args.memory_steps // 10, args.memory_steps):
        growth = memory_growth(times, signals, n_steps)
        print(f"tracemalloc, mu_can's allocations still held after {n_steps} steps: {growth} B")


if __name__ == "__main__":
    main()
