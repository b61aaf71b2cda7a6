"""Start-up as whole processes, each beside ``python -c pass`` on the same machine and run.

Run from the repository root: ``python -m benchmarks.startup [--runs 5] [--cold-runs 2]``.

Every figure is the wall time of a fresh process (min and median over the runs; a shared
machine disturbs the median more than the min): the interpreter alone; ``mu-can --help``; a
warm replay (kernels cached) of a log holding the first 10 ms of a bench drive, which is
start-up plus the first estimator step, and of the whole 30 s drive; a cold start, numba's
cache emptied (``NUMBA_CACHE_DIR`` a fresh folder), of that short replay and of ``mu-can run``
on a virtual bus until it sends ``READY=1`` to a notify socket; ``mu-can warm-up`` on an empty
cache and on a full one; beside each, the least CPU time of the process (user and system),
which a shared machine disturbs less than the wall time. The kernels' path is the environment's
(``MU_CAN_KERNELS``; the header names it): with the kernels compiled at install, an empty cache
compiles only the simulator's, for ``warm-up``. Warm runs share one cache of DBC layouts,
filled by the first; each cold run starts with an empty one. Python's bytecode cache is always
written (``PYTHONDONTWRITEBYTECODE`` is dropped), as an install leaves it: without it every
start would also compile the package's sources, about 0.2 s.
"""

from __future__ import annotations

import argparse
import os
import resource
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path

from mu_can.kernels import active_path
from tests.daemon_support import channel_name, write_config

MU_CAN = [sys.executable, "-m", "mu_can"]
FIRST_STEP_NS = 10_000_000  # the first 10 ms of the drive: one 100 Hz period of every input


def timed(argv: list[str], env: dict[str, str]) -> float:
    """Wall time [s] of the process ``argv`` to its exit (which must be 0)."""
    start = time.perf_counter()
    subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def time_to_ready(config: Path, env: dict[str, str]) -> float:
    """Wall time [s] from starting ``mu-can run`` to its ``READY=1``; then stop it."""
    name = f"mu-can-bench-{uuid.uuid4().hex}"
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as sock:
        sock.bind("\0" + name)
        sock.settimeout(900.0)
        start = time.perf_counter()
        process = subprocess.Popen([*MU_CAN, "run", "--config", str(config)],
                                   env={**env, "NOTIFY_SOCKET": "@" + name},
                                   stderr=subprocess.DEVNULL)
        try:
            while not sock.recv(4096).startswith(b"READY=1"):
                pass
            elapsed_s = time.perf_counter() - start
            process.send_signal(signal.SIGTERM)
            process.wait(timeout=30)
        finally:
            process.kill()
    return elapsed_s


def first_frames(log: Path, out: Path, until_ns: int) -> None:
    """Copy the candump lines of ``log`` up to ``until_ns`` after its first one to ``out``."""
    lines = log.read_text().splitlines(keepends=True)
    first_ns = round(float(lines[0][1:lines[0].index(")")]) * 1e9)
    kept = [line for line in lines
            if round(float(line[1:line.index(")")]) * 1e9) - first_ns < until_ns]
    out.write_text("".join(kept))


def children_cpu_s() -> float:
    """CPU time [s] of this process's children that have ended, user and system."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def measure(runs: int, run: Callable[[], float]) -> list[tuple[float, float]]:
    """``(wall, CPU)`` [s] of each of ``runs`` calls of ``run``: the wall time it returns,
    and the CPU time of the process it waited for."""
    samples = []
    for _ in range(runs):
        before_s = children_cpu_s()
        wall_s = run()
        samples.append((wall_s, children_cpu_s() - before_s))
    return samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs of each warm figure")
    parser.add_argument("--cold-runs", type=int, default=2, help="runs of each cold figure")
    args = parser.parse_args()
    rows: list[tuple[str, list[tuple[float, float]]]] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        env = {k: v for k, v in os.environ.items()
               if k not in ("PYTHONDONTWRITEBYTECODE", "CACHE_DIRECTORY")}
        env["XDG_CACHE_HOME"] = str(tmp / "user-cache")
        drive, first = tmp / "drive.log", tmp / "first_step.log"
        subprocess.run([*MU_CAN, "simulate", "--scenario", "paper_dry", "--out", str(drive)],
                       env=env, check=True, stderr=subprocess.DEVNULL)
        first_frames(drive, first, FIRST_STEP_NS)
        config = write_config(tmp, channel_name())
        subprocess.run([*MU_CAN, "warm-up"], env=env, check=True, stdout=subprocess.DEVNULL)

        def cold_env() -> dict[str, str]:
            cold = tempfile.mkdtemp(dir=tmp, prefix="cache-")
            return {**env, "NUMBA_CACHE_DIR": cold, "XDG_CACHE_HOME": cold}

        rows.append(("python -c pass", measure(args.runs, lambda: timed(
            [sys.executable, "-c", "pass"], env))))
        rows.append(("mu-can --help", measure(args.runs, lambda: timed([*MU_CAN, "--help"], env))))
        rows.append(("replay, warm, to the first step", measure(args.runs, lambda: timed(
            [*MU_CAN, "replay", str(first), "--out", str(tmp / "first.csv")], env))))
        rows.append(("replay 30 s drive, warm, to the end", measure(args.runs, lambda: timed(
            [*MU_CAN, "replay", str(drive), "--out", str(tmp / "drive.csv")], env))))
        rows.append(("run, warm, to READY=1", measure(args.runs, lambda: time_to_ready(
            config, env))))
        rows.append(("warm-up, cache full", measure(args.runs, lambda: timed(
            [*MU_CAN, "warm-up"], env))))
        rows.append(("replay, cold cache, to the first step", measure(args.cold_runs, lambda: timed(
            [*MU_CAN, "replay", str(first), "--out", str(tmp / "cold.csv")], cold_env()))))
        rows.append(("run, cold cache, to READY=1", measure(args.cold_runs, lambda: time_to_ready(
            config, cold_env()))))
        rows.append(("warm-up, cold cache", measure(args.cold_runs, lambda: timed(
            [*MU_CAN, "warm-up"], cold_env()))))
    base = min(wall for wall, _ in rows[0][1])
    print(f"whole processes, wall time over runs; load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} CPUs; kernels: {active_path()}")
    print(f"{'':40s}{'runs':>5s}{'min s':>9s}{'median s':>10s}{'min - python':>14s}"
          f"{'min CPU s':>11s}")
    for name, samples in rows:
        walls = [wall for wall, _ in samples]
        low = min(walls)
        print(f"{name:40s}{len(samples):5d}{low:9.2f}{statistics.median(walls):10.2f}"
              f"{low - base:14.2f}{min(cpu for _, cpu in samples):11.2f}")

if __name__ == "__main__":
    main()
