"""Honesty of the spec-sheet configuration over the hard bench, per level: wheel, axle, road.

Run from the repository root::

    python -m benchmarks.honesty --quick --jobs 2     # a small grid, a few minutes
    python -m benchmarks.honesty --jobs 2             # the full grid
    python -m benchmarks.honesty --vehicle awd --scenario cruise --sensors harsh --cells

Every cell is one drive: a family tyre (``mu_can.simulation.tyre.TYRE_FAMILY``) under one of
the bench vehicles, one scenario, sensor profile, road, friction scaling and seed, simulated
with ``mu-can simulate --vehicle V --tyre T --sensors S [--road R] --out <tmp>/x.log`` and
replayed with ``mu-can replay x.log --config <spec.yaml> --out x.csv``, both in-process through
``mu_can.cli.main.main``. ``spec.yaml`` is what a user writes from the spec sheet,
``mu_can.simulation.vehicles.write_config(vehicle, path, None, stiffness_error)``: no tyre
data, the generic slip stiffnesses off by the cell's error (default +30 % / -30 % and the
reverse), and the signals' timeouts fitted to the profile's frame rates (:func:`spec_config`);
no ``filter:`` section, so the keys' defaults, unless ``--method M`` names the filter method.
The tables are scored by :mod:`mu_can.evaluation.honesty` (definitions there).

Printed, per level and apart for the tuning cells and the held-out ones (an ``awd`` car or a
held-out tyre): the share of cells meeting each goal, with the worst cell of each score, and
the median availability; then the share of cells meeting every goal at every level per
scenario and sensor profile. ``--cells`` also prints one line per cell. The exit code is 0
whatever the figures say (it is a measurement, not a test).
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
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import get_args

import numpy as np
import yaml

from mu_can.cli.main import main as cli_main
from mu_can.estimator.settings import FilterMethod
from mu_can.evaluation.honesty import (
    LEVEL_NAMES,
    ColumnHonesty,
    read_level_table,
    read_level_truth,
    score_honesty,
)
from mu_can.simulation import SCENARIOS
from mu_can.simulation.sensor_profile import SENSOR_PROFILES
from mu_can.simulation.tyre import HELD_OUT_TYRES, TYRE_FAMILY
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config

SCALINGS = ("peak", "similar")
METHODS = get_args(FilterMethod)
SLOPED_ROAD = "grade=6%,bank=-3%"
ROADS = ("flat", SLOPED_ROAD)
STIFFNESS_ERRORS = ((0.3, -0.3), (-0.3, 0.3))
COVERAGE_MIN = 0.95

QUICK_TYRES = ("summer_touring", "winter", "all_season", "run_flat", "light_truck")
QUICK_SCENARIOS = ("paper_dry", "paper_wet", "split_mu", "cruise")
QUICK_SENSORS = ("ideal", "production")


@dataclass(frozen=True)
class Cell:
    """One drive of the grid and the configuration it is replayed with."""

    vehicle: str
    tyre: str
    scenario: str
    sensors: str
    road: str
    scaling: str
    seed: int
    stiffness_error: tuple[float, float]
    method: str = ""
    """The filter method the config names (``filter.method``); empty: none, the key's default,
    as a user who writes no ``filter:`` section gets."""

    @property
    def held_out(self) -> bool:
        return BENCH_VEHICLES[self.vehicle].held_out or self.tyre in HELD_OUT_TYRES

    @property
    def name(self) -> str:
        ex, ey = (f"{100 * e:+.0f}" for e in self.stiffness_error)
        road = "flat" if self.road == "flat" else "sloped"
        return (f"{self.vehicle}/{self.tyre}/{self.scenario}/{self.sensors}/{road}/"
                f"{self.scaling}/s{self.seed}/c{ex}{ey}")


@dataclass(frozen=True)
class CellResult:
    cell: Cell
    scores: dict[str, tuple[ColumnHonesty, ...]] | None
    seconds: float
    error: str = ""


def _run_cli(argv: Sequence[str]) -> tuple[int, str]:
    """``mu-can ARGV`` in-process; its exit code and what it printed to stderr."""
    captured = io.StringIO()
    with contextlib.redirect_stderr(captured), contextlib.redirect_stdout(io.StringIO()):
        code = cli_main(list(argv))
    return code, captured.getvalue()


def spec_config(cell: Cell, path: Path) -> Path:
    """Write the spec-sheet config of ``cell`` to ``path``, each signal's timeout fitted to
    the rate its profile sends the message at, and the cell's filter method if it names one.

    The bench's DBC gives every message its own cycle time (10-20 ms) whatever rate the
    profile sends it at; a car that sends at 13 Hz has a DBC saying so, from which the
    default timeout is 3 cycle times (INTERFACE section 2), and so does this config.
    """
    write_config(BENCH_VEHICLES[cell.vehicle], path, None, cell.stiffness_error)
    profile = SENSOR_PROFILES[cell.sensors]
    if profile.frame_rates_hz or cell.method:
        top = yaml.safe_load(path.read_text(encoding="utf-8"))
        for entry in top["signals"].values():
            rate_hz = profile.frame_rate_hz(entry["message"])
            if rate_hz is not None:
                entry["timeout_s"] = round(3.0 / rate_hz, 6)
        if cell.method:
            top["filter"] = {"method": cell.method}
        path.write_text(yaml.safe_dump(top, sort_keys=False), encoding="utf-8")
    return path


def run_cell(cell: Cell) -> CellResult:
    """Simulate, replay and score one cell in a directory of its own, removed after."""
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mu_honesty_") as tmp:
        directory = Path(tmp)
        config = spec_config(cell, directory / "spec.yaml")
        log = directory / "x.log"
        simulate = ["simulate", "--scenario", cell.scenario, "--vehicle", cell.vehicle,
                    "--tyre", cell.tyre, "--sensors", cell.sensors, "--friction-scaling",
                    cell.scaling, "--seed", str(cell.seed), "--out", os.fspath(log)]
        if cell.road != "flat":
            simulate += ["--road", cell.road]
        table = directory / "x.csv"
        for argv in (simulate, ["replay", os.fspath(log), "--config", os.fspath(config),
                                "--out", os.fspath(table)]):
            code, err = _run_cli(argv)
            if code != 0:
                last = (err.strip().splitlines() or [""])[-1]
                return CellResult(cell, None, time.perf_counter() - start,
                                  f"{argv[0]} exit {code}: {last}")
        est = read_level_table(table)
        truth = read_level_truth(directory / "x.truth.csv", est.t)
        scores = score_honesty(est, truth)
    return CellResult(cell, scores, time.perf_counter() - start)


def build_grid(args: argparse.Namespace) -> list[Cell]:
    """The cells the options select: every combination, quick's axes where not given."""
    quick = args.quick
    tyres = args.tyre or (QUICK_TYRES if quick else tuple(TYRE_FAMILY))
    vehicles = args.vehicle or tuple(BENCH_VEHICLES)
    scenarios = args.scenario or (QUICK_SCENARIOS if quick else tuple(SCENARIOS))
    sensors = args.sensors or (QUICK_SENSORS if quick else tuple(SENSOR_PROFILES))
    roads = args.road or ROADS
    scalings = args.scaling or (("peak",) if quick else SCALINGS)
    errors = args.stiffness_error or (STIFFNESS_ERRORS[:1] if quick else STIFFNESS_ERRORS)
    seeds = range(args.seed, args.seed + max(1, args.seeds))
    return [Cell(v, t, sc, se, r, sca, seed, e, args.method or "")
            for v in vehicles for t in tyres for sc in scenarios for se in sensors
            for r in roads for sca in scalings for seed in seeds for e in errors]


# --- the summary -------------------------------------------------------------------------

@dataclass(frozen=True)
class Goal:
    """A goal on one score of every column of a level: its column head, the score's
    attribute, whether a value meets it, and whether low (True) or high values are worse."""

    head: str
    attribute: str
    met: Callable[[float], bool]
    low_is_worse: bool


GOALS = (
    Goal("cov>=95%", "coverage", lambda v: v >= COVERAGE_MIN, True),
    Goal("cw=0", "confidently_wrong", lambda v: v == 0.0, False),
    Goal("floor", "below_floor", lambda v: v == 0.0, False),
    Goal("use", "below_use", lambda v: v == 0.0, False),
    Goal("lowuse", "low_use_low", lambda v: v == 0.0, False),
)
"""A NaN score (no rows it applies to) meets its goal and is no cell's worst."""


def _values(result: CellResult, level: str, attribute: str) -> list[float]:
    assert result.scores is not None
    return [getattr(c, attribute) for c in result.scores[level]]


def _worst(values: Sequence[float], low_is_worse: bool) -> float:
    numbers = [v for v in values if not math.isnan(v)]
    if not numbers:
        return math.nan
    return min(numbers) if low_is_worse else max(numbers)


def meets(result: CellResult, level: str, goal: Goal) -> bool:
    """Every column of ``level`` meets ``goal`` in the cell (NaN scores meet it)."""
    return all(math.isnan(v) or goal.met(v) for v in _values(result, level, goal.attribute))


def meets_all(result: CellResult) -> bool:
    return result.scores is not None and all(
        meets(result, level, goal) for level in LEVEL_NAMES for goal in GOALS)


def _pct(value: float) -> str:
    """A share as a whole percentage that is 0 or 100 only when exactly so."""
    if math.isnan(value):
        return "-"
    if 0.0 < value < 1.0:
        return f"{min(99.0, max(1.0, 100 * value)):.0f}"
    return f"{100 * value:.0f}"


def _pct_exact(value: float) -> str:
    """A share as a percentage that shows any non-zero share as non-zero."""
    if math.isnan(value):
        return "-"
    if value == 0.0:
        return "0"
    return f"{100 * value:.2g}" if value < 0.1 else f"{100 * value:.0f}"


def summary_lines(results: Sequence[CellResult], title: str) -> list[str]:
    """Per level: the share of cells meeting each goal, the median availability, and the
    worst cell of each score."""
    scored = [r for r in results if r.scores is not None]
    lines = [f"{title}: {len(scored)} cells"
             + (f" ({len(results) - len(scored)} failed to run)" if len(scored) < len(results)
                else "")]
    if not scored:
        return lines
    head = f"{'level':6s}" + "".join(f"{g.head:>10s}" for g in GOALS) + f"{'all':>6s}" \
        + f"{'avail med':>11s}"
    lines += ["share of cells meeting each goal [%]:", head, "-" * len(head)]
    for level in LEVEL_NAMES:
        shares = [float(np.mean([meets(r, level, g) for r in scored])) for g in GOALS]
        every = float(np.mean([all(meets(r, level, g) for g in GOALS) for r in scored]))
        availability = float(np.median([_worst(_values(r, level, "availability"), True)
                                        for r in scored]))
        lines.append(f"{level:6s}" + "".join(f"{_pct(s):>10s}" for s in shares)
                     + f"{_pct(every):>6s}" + f"{_pct(availability):>11s}")
    lines.append("worst cell of each score [%] (availability: the least available column):")
    for level in LEVEL_NAMES:
        for goal in (*GOALS, Goal("avail", "availability", lambda v: True, True)):
            worst = [(_worst(_values(r, level, goal.attribute), goal.low_is_worse), r)
                     for r in scored]
            worst = [(v, r) for v, r in worst if not math.isnan(v)]
            if not worst:
                continue
            value, cell = (min if goal.low_is_worse else max)(worst, key=lambda p: p[0])
            lines.append(f"  {level:6s} {goal.attribute:18s} {_pct_exact(value):>6s}  "
                         f"{cell.cell.name}")
    return lines


def breakdown_lines(results: Sequence[CellResult]) -> list[str]:
    """Per scenario and road, for each sensor profile, tuning and held-out apart: the cells
    never confidently wrong at any level, those meeting every goal at every level, and the
    cells in the group."""
    scored = [r for r in results if r.scores is not None]
    sensors = list(dict.fromkeys(r.cell.sensors for r in scored))
    head = f"{'scenario':20s}{'road':8s}" + "".join(f"{s + ' tune':>17s}{s + ' held':>17s}"
                                                   for s in sensors)
    lines = ["per scenario and road: cells never confidently wrong at any level / meeting every "
             "goal at every level / cells", head, "-" * len(head)]
    cw = GOALS[1]
    groups = dict.fromkeys((r.cell.scenario, r.cell.road) for r in scored)
    for scenario, road in groups:
        row = f"{scenario:20s}{'flat' if road == 'flat' else 'sloped':8s}"
        for profile in sensors:
            for held in (False, True):
                group = [r for r in scored if (r.cell.scenario, r.cell.road) == (scenario, road)
                         and r.cell.sensors == profile and r.cell.held_out == held]
                honest = sum(all(meets(r, level, cw) for level in LEVEL_NAMES) for r in group)
                text = f"{honest}/{sum(meets_all(r) for r in group)}/{len(group)}" if group \
                    else "-"
                row += f"{text:>17s}"
        lines.append(row)
    return lines


def cell_lines(results: Sequence[CellResult]) -> list[str]:
    """One line per cell: the worst column of each score per level."""
    lines = []
    for r in results:
        if r.scores is None:
            lines.append(f"{r.cell.name}  ERROR {r.error}")
            continue
        parts = []
        for level in LEVEL_NAMES:
            worst = [_pct_exact(_worst(_values(r, level, g.attribute), g.low_is_worse))
                     for g in (*GOALS, Goal("avail", "availability", lambda v: True, True))]
            parts.append(f"{level} " + "/".join(worst))
        lines.append(f"{r.cell.name}  " + "  ".join(parts))
    return lines


LEGEND = """\
Goals, per level (each wheel, each axle, the road), a cell meeting one if every column of the
level does: cov>=95%: 2-sigma coverage at least 95 %; cw=0: no row with std < 0.05 and
|error| > 0.1; floor: no row of the road below the table's own mu_in_use; use: no row below the
friction the truth's tyres use; lowuse: no row where every tyre uses under 0.25 g, the truth is
at least 0.6 and mu + 2 std < 0.6. all: every goal. avail med: the median over the cells of
the least available column's informed share. Definitions: mu_can/evaluation/honesty.py."""


# --- main --------------------------------------------------------------------------------

def _error_pair(text: str) -> tuple[float, float]:
    try:
        ex, ey = (float(v.strip().rstrip("%")) / 100.0 for v in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected EX/EY in %, e.g. 30/-30, not {text!r}"
                                         ) from None
    return ex, ey


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.honesty",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"a small grid: tyres {', '.join(QUICK_TYRES)}; scenarios "
                        f"{', '.join(QUICK_SCENARIOS)}; ideal and production sensors; peak "
                        "scaling; "
                        "stiffness +30/-30 (every vehicle and road)")
    parser.add_argument("--vehicle", action="append", choices=list(BENCH_VEHICLES))
    parser.add_argument("--tyre", action="append", choices=list(TYRE_FAMILY))
    parser.add_argument("--scenario", action="append", choices=list(SCENARIOS))
    parser.add_argument("--sensors", action="append", choices=list(SENSOR_PROFILES))
    parser.add_argument("--road", action="append", metavar="ROAD",
                        help="flat or grade=SLOPE,bank=SLOPE (default flat and "
                        f"{SLOPED_ROAD.replace('%', '%%')})")
    parser.add_argument("--scaling", action="append", choices=SCALINGS)
    parser.add_argument("--stiffness-error", action="append", type=_error_pair,
                        metavar="EX/EY", help="the configured stiffnesses' error in %% "
                        "(longitudinal/cornering; default 30/-30 and -30/30; a negative "
                        "first value after =, as --stiffness-error=-30/30)")
    parser.add_argument("--method", choices=METHODS,
                        help="the filter method every cell's config names (default: none, "
                        "the filter.method key's own default)")
    parser.add_argument("--seed", type=int, default=0, help="first simulator seed (default 0)")
    parser.add_argument("--seeds", type=int, default=1, metavar="N",
                        help="seeds from --seed on (default 1)")
    parser.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="worker processes (default 1)")
    parser.add_argument("--cells", action="store_true", help="print one line per cell too")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    cells = build_grid(args)
    started = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            results = list(pool.map(run_cell, cells, chunksize=4))
    else:
        results = [run_cell(c) for c in cells]
    wall = time.perf_counter() - started
    if args.cells:
        print(*cell_lines(results), sep="\n")
        print()
    for held, title in ((False, "tuning"), (True, "held out (awd, all_season, run_flat, "
                                                  "light_truck)")):
        print(*summary_lines([r for r in results if r.cell.held_out == held], title), sep="\n")
        print()
    print(*breakdown_lines(results), sep="\n")
    print()
    print(LEGEND)
    for r in results:
        if r.scores is None:
            print(f"failed: {r.cell.name}: {r.error}")
    print(f"\nfilter method: {args.method or 'the key default'}; "
          f"{len(results)} cells in {wall:.0f} s wall ({args.jobs} job(s), "
          f"{sum(r.seconds for r in results):.0f} s summed over cells)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
