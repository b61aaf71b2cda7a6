"""Replay of a full-bus log end to end, against a baseline built from the usual parts.

Run from the repository root: ``python -m benchmarks.replay_speed [--duration 600]``.

The log: a drive of the reference vehicle (wheel speeds, steering, IMU at 100 Hz, E2E
protected) among ~50 other IDs, about 3,000 frames/s as on a real car, written as a candump
log. mu_can replays it with ``Replayer`` (its own reader, configured IDs only, the estimator
at 100 Hz on the log's clock, the estimate table written to a file). The baseline, in the same
process: python-can's ``LogReader``, cantools decoding every frame of the DBC, and filterpy's
``CubatureKalmanFilter`` stepped at the same rate on the latest values, its measurement
function the same model in plain numpy. Times are CPU seconds of this process, which a
shared machine disturbs less than wall time; mu_can's run includes loading the
configuration and the compiled kernels. mu_can replays twice: with the packaged
configuration (model auto, both tyre-model forms side by side; this run loads the kernels)
and with its one-form variant (model exact), which shows what the second form costs. Last,
``mu-can replay LOG --out TABLE`` as a process of its own, start-up included, in wall time:
the best of three runs, what a user waits for. The header names the kernels' path
(``MU_CAN_KERNELS``: compiled at install, or numba's JIT).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import cast

import can
import cantools
import numpy as np
from filterpy.kalman import CubatureKalmanFilter

from mu_can.busio import CandumpWriter, open_log
from mu_can.config import load_config
from mu_can.decoding import REFERENCE_DBC
from mu_can.estimator.settings import TyreModelForm
from mu_can.kernels import active_path
from mu_can.loop.estimate_table import EstimateTableWriter
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from tests.oracles import vehicle_model as numpy_model
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames

RATE_HZ = 100
OTHER_IDS = 54  # at ~50 Hz each: about 2,700 frames/s of traffic mu_can does not use


def write_log(path: Path, duration_s: float) -> int:
    """Write the full-bus candump log; return its frame count."""
    frames = reference_frames(np.full(4, 0.7), duration_s, sine_steer(0.06, 0.25),
                              other_ids=OTHER_IDS, seed=1)
    with CandumpWriter(path) as writer:
        writer.write_all(frames)
    return len(frames)


def replay_mu_can(log: Path, table: Path, model: TyreModelForm | None = None) -> float:
    """CPU time [s] of mu_can's replay of ``log`` with the estimate table to ``table``, on
    the packaged configuration, its tyre-model form replaced by ``model`` if given."""
    start = time.process_time()
    config = load_config(None)
    if model is not None:
        config = dataclasses.replace(
            config, estimator=dataclasses.replace(config.estimator, model=model))
    pipeline = Pipeline(config)
    with table.open("w", newline="") as stream:
        replayer = Replayer(pipeline, EstimateTableWriter(stream))
        frames, summary = open_log(log, wanted_ids=pipeline.decoder.frame_keys)
        replayer.feed(frames, summary)
        replayer.finish()
    return time.process_time() - start


def replay_whole_process(log: Path, table: Path, runs: int = 3) -> float:
    """Least wall time [s] of ``mu-can replay log --out table`` as a process of its own,
    with the bytecode cache written as an install leaves it (``benchmarks.startup``)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "mu_can", "replay", str(log), "--out", str(table)],
                       env=env, check=True, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return min(times)


def replay_baseline(log: Path) -> float:
    """CPU time [s] of the baseline: LogReader, cantools on every frame, filterpy's CKF."""
    start = time.process_time()
    config = load_config(None)
    vehicle, tyre = config.vehicle, config.tyre
    db = cantools.database.load_file(REFERENCE_DBC)
    assert isinstance(db, cantools.database.can.Database)  # a .dbc file loads as one
    # cantools decodes any bytes-like data (python-can's is a bytearray) and, the DBC having no
    # container messages, returns one dict per frame: its annotations can say neither. Its
    # values are numbers but for the SNA choices, which the drive never sends.
    decode = cast(Callable[[int, bytearray], Mapping[str, float]], db.decode_message)
    latest: dict[str, float] = {}
    ckf = CubatureKalmanFilter(dim_x=4, dim_z=3, dt=1 / RATE_HZ,
                               hx=lambda x: x, fx=lambda x, dt: x)
    ckf.x = np.full((4, 1), 0.8)
    ckf.P = np.eye(4) * 0.35**2
    ckf.Q = np.eye(4) * 0.02 / RATE_HZ
    ckf.R = np.diag([0.09, 0.09, 0.3])
    period_s = 1 / RATE_HZ
    next_step = None
    previous_yaw_rate = 0.0
    for message in can.LogReader(log):
        if next_step is None:
            next_step = message.timestamp
        while next_step < message.timestamp and "YAW_RATE" in latest:
            yaw_rate = math.radians(latest["YAW_RATE"])
            ws = np.array([latest[f"WHEEL_SPEED_{w}"] / 3.6 for w in ("FL", "FR", "RL", "RR")])
            delta = math.radians(latest["STEER_ANGLE"]) / vehicle.steering_ratio
            ax, ay = latest["ACCEL_X"], latest["ACCEL_Y"]
            vx = float(ws[2:].mean())

            def hx(x: np.ndarray, vx: float = vx, yaw_rate: float = yaw_rate,
                   delta: float = delta, ws: np.ndarray = ws, ax: float = ax, ay: float = ay
                   ) -> np.ndarray:
                return numpy_model.measure(vehicle, tyre, x.ravel()[None, :], vx, yaw_rate,
                                           delta, ws, ax, ay)[0, :]

            ckf.hx = hx
            ckf.predict()
            z = np.array([ax, ay, (yaw_rate - previous_yaw_rate) / period_s])
            ckf.update(z[:, None])
            previous_yaw_rate = yaw_rate
            next_step += period_s
        try:
            latest.update(decode(message.arbitration_id, message.data))
        except KeyError:
            continue
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0, help="log length [s]")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "full_bus.log"
        n_frames = write_log(log, args.duration)
        print(f"log: {args.duration:.0f} s, {n_frames} frames "
              f"({n_frames / args.duration:.0f} frames/s, {OTHER_IDS + 3} IDs); "
              f"kernels: {active_path()}; load average {os.getloadavg()[0]:.1f} "
              f"on {os.cpu_count()} CPUs")
        ours = replay_mu_can(log, Path(tmp) / "estimate.csv")
        one_form = replay_mu_can(log, Path(tmp) / "estimate_exact.csv", "exact")
        baseline = replay_baseline(log)
        process = replay_whole_process(log, Path(tmp) / "estimate_process.csv")
    print(f"{'':34s}{'CPU s':>10s}{'x real time':>14s}")
    print(f"{'mu_can replay (default, auto)':34s}{ours:10.2f}{args.duration / ours:14.0f}")
    print(f"{'mu_can replay, model exact':34s}{one_form:10.2f}{args.duration / one_form:14.0f}")
    name = "LogReader + cantools + filterpy"
    print(f"{name:34s}{baseline:10.2f}{args.duration / baseline:14.0f}")
    name = "mu-can replay, whole process, wall"
    print(f"{name:34s}{process:10.2f}{args.duration / process:14.0f}")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    print(f"mu_can is {baseline / ours:.1f}x faster than the baseline "
          f"({baseline / process:.1f}x with its whole process in wall time)")


if __name__ == "__main__":
    main()
