"""Accuracy of the estimate against the bench's ground truth, through the full CLI path.

Run from the repository root::

    python -m benchmarks.accuracy            # the grid: 8 scenarios x 2 scalings x 3 x 2
    python -m benchmarks.accuracy --quick    # the configuration's own cell, both scalings
    python -m benchmarks.accuracy --scenario paper_wet --method ukf --plots plots/ --jobs 2
    python -m benchmarks.accuracy --quick --seeds 6 --jobs 2   # spread over sensor draws

Every scenario x friction scaling (peak, similar) is simulated once with
``mu-can simulate --out <tmp>/x.log`` (log + ``x.truth.csv``), then replayed for every filter
method (ckf, ukf, ekf) x tyre-model form (exact, normalised, auto: both weighed) with
``mu-can replay x.log --config <cell.yaml> --out x.csv``, both called in-process through
``mu_can.cli.main.main``; ``cell.yaml`` is a temporary copy of the configuration (the packaged
default, or ``--config``) with ``filter: {method, model}`` set and every other key kept. The
tables are scored by :mod:`mu_can.evaluation` (definitions there) and printed as one table,
with the paper's figures above it. ``--plots DIR`` writes a PNG per run when matplotlib is
importable. ``--seeds N`` repeats the grid over N simulator seeds (sensor noise, the
sensors' biases, traffic jitter) and prints, per cell, the median and worst over the seeds
and how many of them meet every goal: one seed's figures can be luckier than the car's. The
exit code is 0 whatever the goals say (it is a measurement, not a test).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import yaml

from mu_can.cli.main import main as cli_main
from mu_can.config import default_config_path, load_config
from mu_can.evaluation import (
    GoalResult,
    RunScore,
    check_goals,
    read_estimate_table,
    read_truth_table,
    score_run,
)
from mu_can.evaluation.accuracy import UTIL_THRESHOLD
from mu_can.simulation import SCENARIOS
from mu_can.simulation.tyre import BENCH_TYRES

SCALINGS = ("peak", "similar")
METHODS = ("ckf", "ukf", "ekf")
MODELS = ("exact", "normalised", "auto")

PAPER_ROWS = (
    # scenario, mu, settling [s], band [+-]: Ji & Wu section 4 (CarSim, 60 km/h, manoeuvre
    # not stated, settling presumably from the start of the run)
    ("paper_dry", 0.9, 15.0, 0.02),
    ("paper_wet", 0.6, 10.0, 0.03),
    ("paper_rain", 0.3, 7.0, 0.01),
)


@dataclass(frozen=True)
class Cell:
    """One grid cell."""

    scenario: str
    scaling: str
    method: str
    model: str

    @property
    def stem(self) -> str:
        return f"{self.scenario}_{self.scaling}_{self.method}_{self.model}"


@dataclass(frozen=True)
class CellResult:
    cell: Cell
    score: RunScore | None
    goals: tuple[GoalResult, ...]
    seconds: float
    error: str = ""
    plot: str = ""


def _run_cli(argv: Sequence[str]) -> tuple[int, str]:
    """``mu-can ARGV`` in-process; its exit code and what it printed to stderr."""
    captured = io.StringIO()
    with contextlib.redirect_stderr(captured):
        code = cli_main(list(argv))
    return code, captured.getvalue()


def cell_config(base: Path, directory: Path, method: str, model: str) -> Path:
    """Write ``base`` with ``filter.method`` / ``filter.model`` set into ``directory``.

    The DBC paths are made absolute (the copy lives elsewhere than ``base``); every other key,
    including any tuning already in ``filter:``, is kept.
    """
    top = yaml.safe_load(base.read_text(encoding="utf-8"))
    dbc = top["dbc"]
    listed = dbc if isinstance(dbc, list) else [dbc]
    resolved = [os.fspath((base.parent / Path(p).expanduser()).resolve()) for p in listed]
    top["dbc"] = resolved if isinstance(dbc, list) else resolved[0]
    section = dict(top.get("filter") or {})
    section.update(method=method, model=model)
    top["filter"] = section
    path = directory / f"config_{method}_{model}.yaml"
    path.write_text(yaml.safe_dump(top, sort_keys=False), encoding="utf-8")
    return path


def simulate_log(directory: Path, scenario: str, scaling: str, seed: int,
                 duration_s: float | None, bench_tyre: str = "reference") -> Path:
    """``mu-can simulate`` into ``directory``; the log's path (truth beside it)."""
    log = directory / f"{scenario}_{scaling}.log"
    argv = ["simulate", "--scenario", scenario, "--friction-scaling", scaling,
            "--seed", str(seed), "--bench-tyre", bench_tyre, "--out", os.fspath(log)]
    if duration_s is not None:
        argv += ["--duration", repr(duration_s)]
    code, err = _run_cli(argv)
    if code != 0:
        raise RuntimeError(f"mu-can {' '.join(argv)} failed ({code}): {err.strip()}")
    return log


def run_cell(cell: Cell, log: Path, config: Path, plots: Path | None = None,
             util_threshold: float = UTIL_THRESHOLD) -> CellResult:
    """Replay ``log`` with ``config`` (``mu-can replay``), score it, plot it if asked.

    ``util_threshold`` is the friction utilisation at which a wheel's settling clock starts.
    """
    start = time.perf_counter()
    table = log.with_name(cell.stem + ".csv")
    code, err = _run_cli(["replay", os.fspath(log), "--config", os.fspath(config),
                          "--out", os.fspath(table)])
    if code != 0:
        return CellResult(cell, None, (), time.perf_counter() - start,
                          f"replay exit {code}: {err.strip().splitlines()[-1:]}")
    est = read_estimate_table(table)
    truth = read_truth_table(log.with_name(log.stem + ".truth.csv"))
    score = score_run(est, truth, util_threshold=util_threshold)
    goals = tuple(check_goals(cell.scenario, score))
    plot = ""
    if plots is not None:
        from benchmarks.accuracy_plots import plot_run

        verdict = "goals met" if all(g.met for g in goals) else "missed: " + ", ".join(
            g.name for g in goals if not g.met)
        title = f"{cell.scenario}, {cell.scaling} scaling, {cell.method}/{cell.model} ({verdict})"
        plot = os.fspath(plot_run(est, truth, title, plots / f"{cell.stem}.png"))
    return CellResult(cell, score, goals, time.perf_counter() - start, plot=plot)


def _run_cell_args(args: tuple[Cell, Path, Path, Path | None, float]) -> CellResult:
    return run_cell(*args)


def _simulate_args(args: tuple[Path, str, str, int, float | None, str]) -> Path:
    return simulate_log(*args)


# --- the table ---------------------------------------------------------------------------

_COLUMNS = (
    ("scenario", 18), ("scaling", 7), ("method", 6), ("model", 10), ("settle s", 8),
    ("resettle", 8), ("ss err%", 7), ("band +-", 7), ("road%", 5), ("cov%", 5),
    ("avail%", 6), ("cw%", 5), ("cw-unex%", 8), ("goal", 4),
)


def _s(value: float, digits: int = 1) -> str:
    if math.isnan(value):
        return "-"
    if math.isinf(value):
        return "never"
    return f"{value:.{digits}f}"


def _row(values: Sequence[str], columns: Sequence[tuple[str, int]] = _COLUMNS) -> str:
    return "  ".join(v.rjust(w) if i >= 4 else v.ljust(w)
                     for i, (v, (_, w)) in enumerate(zip(values, columns, strict=True)))


def _head(columns: Sequence[tuple[str, int]]) -> list[str]:
    """Header, rule and the paper's rows of a table of ``columns``, then a blank line."""
    header = _row([name for name, _ in columns], columns)
    lines = [header, "-" * len(header)]
    for scenario, mu, settle_s, band in PAPER_ROWS:
        known = {"scenario": scenario, "scaling": "paper", "method": "ckf", "model": "(CarSim)",
                 "settle s": f"{settle_s:.0f}", "settle med": f"{settle_s:.0f}",
                 "ss err%": f"<={100 * band / mu:.1f}", "ss err% med": f"<={100 * band / mu:.1f}",
                 "band +-": f"{band:.2f}"}
        values = [known.get(name, "-") for name, _ in columns[:-1]] + [""]
        lines.append(_row(values, columns)
                     + f"  mu {mu}: paper section 4, settling from the start")
    return [*lines, ""]


def format_table(results: Sequence[CellResult]) -> list[str]:
    """The table's lines: header, the paper's rows, one row per result with the failed goals."""
    lines = _head(_COLUMNS)
    for r in results:
        c = r.cell
        if r.score is None:
            lines.append(_row([c.scenario, c.scaling, c.method, c.model, *["-"] * 9, "ERR"])
                         + f"  {r.error}")
            continue
        s = r.score
        wheels = s.wheels
        ok = all(g.met for g in r.goals)
        cw_unexcited = [w.confidently_wrong_unexcited for w in wheels]
        cw_unexcited = [v for v in cw_unexcited if not math.isnan(v)]
        values = [
            c.scenario, c.scaling, c.method, c.model,
            _s(s.worst_settle()), _s(s.worst_resettle()),
            _s(100 * s.worst("steady_error")), _s(s.worst("band_abs"), 2),
            _s(100 * s.road[-1].steady_error),
            _s(100 * min(w.coverage for w in wheels), 0),
            _s(100 * min(w.availability for w in wheels), 0),
            _s(100 * max(w.confidently_wrong for w in wheels)),
            _s(100 * max(cw_unexcited, default=0.0)),
            "ok" if ok else "MISS",
        ]
        missed = ", ".join(f"{g.name} [{g.detail}]" for g in r.goals if not g.met)
        lines.append(_row(values) + (f"  {missed}" if missed else ""))
    return lines


_SEED_COLUMNS = (
    ("scenario", 18), ("scaling", 7), ("method", 6), ("model", 10), ("settle med", 10),
    ("worst", 6), ("ss err% med", 11), ("worst", 6), ("road% med", 9), ("cov% min", 8),
    ("cw% max", 7), ("goals met", 9),
)


def median_over_seeds(values: Sequence[float]) -> float:
    """Median that keeps inf (never settled) as the largest value; NaN if none is a number."""
    ordered = sorted(v for v in values if not math.isnan(v))
    if not ordered:
        return math.nan
    mid = len(ordered) // 2
    if len(ordered) % 2:
        return ordered[mid]
    low, high = ordered[mid - 1], ordered[mid]
    return high if math.isinf(high) else 0.5 * (low + high)


def format_seed_summary(runs: Sequence[Sequence[CellResult]]) -> list[str]:
    """One row per cell over the seeds' results (``runs[k]`` the grid of seed k, cells in
    the same order): median and worst settling and steady-state error, the lowest coverage,
    the highest confidently-wrong rate and the seeds that meet every goal."""
    lines = _head(_SEED_COLUMNS)
    for per_seed in zip(*runs, strict=True):
        cell = per_seed[0].cell
        scores = [r.score for r in per_seed if r.score is not None]
        settle = [s.worst_settle() for s in scores]
        steady = [100 * s.worst("steady_error") for s in scores]
        road = [100 * s.road[-1].steady_error for s in scores]
        coverage = [100 * min(w.coverage for w in s.wheels) for s in scores]
        wrong = [100 * max(w.confidently_wrong for w in s.wheels) for s in scores]
        met = sum(1 for r in per_seed if r.score is not None and all(g.met for g in r.goals))
        lines.append(_row([
            cell.scenario, cell.scaling, cell.method, cell.model,
            _s(median_over_seeds(settle)), _s(max(settle, default=math.nan)),
            _s(median_over_seeds(steady)), _s(max(steady, default=math.nan)),
            _s(median_over_seeds(road)), _s(min(coverage, default=math.nan), 0),
            _s(max(wrong, default=math.nan)),
            f"{met}/{len(per_seed)}",
        ], _SEED_COLUMNS))
    return lines


LEGEND = """\
settle s: worst wheel, from its first physical excitation (truth util >= {util:g}) to staying within
+-5 % of the truth (never: outside at the end); resettle: the same after mu_step's change.
ss err% / band +-: mean relative / largest absolute error after settling, worst wheel, last
segment (not settled: the last third). road%: the same of the four wheels' mean against the
mean of their truths (the road's mu, free of the left-right difference). cov%: 2-sigma
coverage, worst wheel. avail%: share with
the wheel's NOT_EXCITED bit clear, worst wheel. cw%: std < 0.05 and |error| > 0.1, worst
wheel; cw-unex%: the same on physically unexcited rows. Goals: mu_can/evaluation/goals.py."""


SEED_LEGEND = """\
Over {n} seeds: settle / ss err% as above, the median and the worst seed; cov% min: lowest
coverage of any wheel and seed; cw% max: highest confidently-wrong rate; goals met: seeds
whose run meets every goal of the cell."""


# --- main --------------------------------------------------------------------------------


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.accuracy",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="only the configuration's own filter method and tyre-model "
                        "form (the packaged config's: ekf, auto), both scalings")
    parser.add_argument("--scenario", action="append", choices=list(SCENARIOS),
                        help="scenario(s) to run (repeatable; default all)")
    parser.add_argument("--scaling", action="append", choices=SCALINGS,
                        help="friction scaling(s) (repeatable; default both)")
    parser.add_argument("--method", action="append", choices=METHODS,
                        help="filter method(s) (repeatable; default all)")
    parser.add_argument("--model", action="append", choices=MODELS,
                        help="tyre-model form(s) (repeatable; default both)")
    parser.add_argument("--config", type=Path, default=None,
                        help="base configuration (default: the packaged one)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="shorten/stretch every scenario to S seconds (default: its own)")
    parser.add_argument("--seed", type=int, default=0, help="simulator seed (default 0)")
    parser.add_argument("--seeds", type=int, default=1, metavar="N",
                        help="run the grid for N seeds from --seed on and print the median "
                        "and worst over them (default 1)")
    parser.add_argument("--plots", type=Path, default=None, metavar="DIR",
                        help="write a PNG per run into DIR (needs matplotlib)")
    parser.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="worker processes (default 1)")
    parser.add_argument("--keep", type=Path, default=None, metavar="DIR",
                        help="keep the logs, truth and estimate tables in DIR")
    parser.add_argument("--bench-tyre", choices=list(BENCH_TYRES), default="reference",
                        help="the plant's tyre (default reference, whose rig sweep is the "
                        "default config's force curves)")
    parser.add_argument("--excitation-util", type=float, default=UTIL_THRESHOLD, metavar="U",
                        help="friction utilisation that starts a wheel's settling clock "
                        f"(default {UTIL_THRESHOLD:g}, the goals' definition)")
    return parser.parse_args(argv)


def grid(args: argparse.Namespace) -> list[Cell]:
    scenarios = args.scenario or list(SCENARIOS)
    scalings = args.scaling or list(SCALINGS)
    own = load_config(args.config).estimator
    methods = args.method or ([own.method] if args.quick else list(METHODS))
    models = args.model or ([own.model] if args.quick else list(MODELS))
    return [Cell(s, sc, me, mo) for s in scenarios for sc in scalings for me in methods
            for mo in models]


def run_grid(cells: Sequence[Cell], directory: Path, *, base_config: Path | None = None,
             seed: int = 0, duration_s: float | None = None, plots: Path | None = None,
             jobs: int = 1, util_threshold: float = UTIL_THRESHOLD,
             bench_tyre: str = "reference") -> tuple[list[CellResult], float]:
    """Simulate, replay and score ``cells`` in ``directory``; results and simulation time [s]."""
    base = base_config or default_config_path()
    keys = list(dict.fromkeys((c.method, c.model) for c in cells))
    configs = {key: cell_config(base, directory, *key) for key in keys}
    drives = list(dict.fromkeys((c.scenario, c.scaling) for c in cells))
    start = time.perf_counter()
    sim_args = [(directory, s, sc, seed, duration_s, bench_tyre) for s, sc in drives]

    def cell_args(logs: dict[tuple[str, str], Path],
                  ) -> list[tuple[Cell, Path, Path, Path | None, float]]:
        return [(c, logs[(c.scenario, c.scaling)], configs[(c.method, c.model)], plots,
                 util_threshold) for c in cells]

    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            logs = dict(zip(drives, pool.map(_simulate_args, sim_args), strict=True))
            sim_s = time.perf_counter() - start
            results = list(pool.map(_run_cell_args, cell_args(logs)))
    else:
        logs = dict(zip(drives, map(_simulate_args, sim_args), strict=True))
        sim_s = time.perf_counter() - start
        results = [_run_cell_args(a) for a in cell_args(logs)]
    return results, sim_s


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    cells = grid(args)
    plots = args.plots
    if plots is not None:
        from benchmarks.accuracy_plots import available

        if not available():
            print("--plots: matplotlib is not installed (pip install matplotlib); no plots")
            plots = None
    seeds = range(args.seed, args.seed + max(1, args.seeds))
    started = time.perf_counter()
    runs: list[list[CellResult]] = []
    sim_s = 0.0
    with contextlib.ExitStack() as stack:
        if args.keep is not None:
            args.keep.mkdir(parents=True, exist_ok=True)
            directory = args.keep
        else:
            directory = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="mu_acc_")))
        for seed in seeds:
            seed_directory = directory if len(seeds) == 1 else directory / f"seed{seed}"
            seed_directory.mkdir(exist_ok=True)
            seed_plots = plots if plots is None or len(seeds) == 1 else plots / f"seed{seed}"
            results, seconds = run_grid(
                cells, seed_directory, base_config=args.config, seed=seed,
                duration_s=args.duration, plots=seed_plots, jobs=max(1, args.jobs),
                util_threshold=args.excitation_util, bench_tyre=args.bench_tyre)
            runs.append(results)
            sim_s += seconds
    wall = time.perf_counter() - started
    every = [r for results in runs for r in results]
    lines = format_table(every) if len(runs) == 1 else format_seed_summary(runs)
    for line in lines:
        print(line)
    print()
    print(LEGEND.format(util=args.excitation_util))
    if len(runs) > 1:
        print(SEED_LEGEND.format(n=len(runs)))
    met = sum(1 for r in every if r.score is not None and all(g.met for g in r.goals))
    print(f"\n{len(every)} runs ({len(runs)} seed(s)), {met} meet every goal; {len(every)} "
          f"replays of {len(runs) * len({(c.scenario, c.scaling) for c in cells})} simulated "
          f"drives in {wall:.1f} s wall ({sim_s:.1f} s simulating, {args.jobs} job(s), "
          f"{sum(r.seconds for r in every):.1f} s replay+score summed over runs)")
    if plots is not None:
        print(f"plots: {sum(1 for r in every if r.plot)} PNG in {plots}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
