"""``mu-can demo`` end to end: daemon, simulator and consumer on a virtual bus, in real time."""

from __future__ import annotations

import math
import re
import threading

import numpy as np
import pytest
from can.interfaces import virtual

from mu_can.cli.main import main
from mu_can.config import load_config
from mu_can.demo.report import settle_times_s, status_text
from mu_can.demo.runner import CHANNEL_PREFIX, run_demo, unique_channel
from mu_can.estimator.status import Status
from mu_can.simulation import simulate
from mu_can.simulation.tyre import FrictionScaling

_NUMBER = r"(\d+\.\d\d| -- )"
_LEVEL = rf"{_NUMBER}±{_NUMBER}"
_LINE = re.compile(rf"^t=\s+(\d+\.\d) s  truth( \d\.\d\d){{4}} \| est"
                   rf"( {_NUMBER}±{_NUMBER}){{4}}( \(invalid\))? "
                   rf"\| axles {_LEVEL} {_LEVEL} road {_LEVEL} in use {_NUMBER} \| \S.*$")


@pytest.fixture(autouse=True)
def no_leaked_virtual_channels():
    """Fail a test that leaves a demo's virtual channel open."""
    yield
    leaked = [name for name in virtual.channels if str(name).startswith(CHANNEL_PREFIX)]
    assert not leaked, f"virtual channels left open: {leaked}"


# About 6 s warm; the margin is for a cold numba cache, compiled in the daemon's warm-up.
@pytest.mark.timeout(90)
def test_a_short_demo_prints_a_line_a_second_and_the_summary(capsys):
    assert main(["demo", "--duration", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("mu-can demo: paper_dry")
    lines = [line for line in out if line.startswith("t=")]
    assert [float(_LINE.match(line).group(1)) for line in lines] == [1.0, 2.0, 3.0, 4.0]
    estimates = [float(v) for line in lines[1:] for v in
                 re.findall(r"(\d+\.\d\d)±", line.split("| est")[1].split("|")[0])]
    assert len(estimates) == 12
    assert all(0.05 <= v <= 1.3 for v in estimates)  # filter.mu_min .. mu_max
    summary = out[out.index("summary after 4.0 s:"):]
    assert summary[1].split() == ["wheel", "truth", "estimate", "std", "error", "within", "±5",
                                  "%", "from"]
    assert [row.split()[0] for row in summary[2:6]] == ["FL", "FR", "RL", "RR"]
    assert all(row.split()[1] == "0.90" for row in summary[2:6])
    assert [row.split()[:2] for row in summary[6:9]] == [["FRONT", "0.90"], ["REAR", "0.90"],
                                                         ["ROAD", "0.90"]]
    road = summary[8].split()
    assert 0.05 <= float(road[2]) <= 1.3 and float(road[3]) > 0.0
    in_use = re.match(r"in use (\d\.\d\d): ", summary[9])
    assert in_use and float(in_use.group(1)) <= float(road[2])
    received, used, rejected = map(int, re.match(
        r"daemon: (\d+) frames received, (\d+) used, (\d+) rejected", summary[10]).groups())
    assert received == used > 1000 and rejected == 0
    assert re.match(r"daemon: \d+ steps, \d+ deadline misses, 0 send failures", summary[11])
    assert int(re.match(r"consumer: (\d+) output frames", summary[12]).group(1)) > 100


def test_an_unknown_scenario_exits_2_with_one_line(capsys):
    assert main(["demo", "--scenario", "moon_dust"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --scenario moon_dust: unknown; known:")


@pytest.mark.parametrize("duration", ["0", "-1", "nan"])
def test_a_bad_duration_exits_2(capsys, duration):
    assert main(["demo", "--duration", duration]) == 2
    assert "--duration" in capsys.readouterr().err


def test_help_lists_the_scenarios(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = capsys.readouterr().out
    assert "paper_dry" in out and "split_mu" in out and "--friction-scaling" in out


def test_settling_is_the_start_of_the_last_stay_inside_the_band():
    t_s = [0.0, 1.0, 2.0, 3.0]
    mu = [[0.5, 0.9, 0.9, math.nan], [0.9, 0.9, 0.5, 0.9], [0.88, 0.9, 0.9, 0.9],
          [0.92, 0.9, 0.5, 0.9]]
    settle = settle_times_s(np.array(t_s), np.array(mu), np.full((4, 4), 0.9))
    assert settle[0] == 1.0 and settle[1] == 0.0 and math.isnan(settle[2]) and settle[3] == 1.0


def test_status_names_group_the_wheels():
    assert status_text(0) == "ok"
    assert status_text(None) == "?"
    assert status_text(Status.INPUTS_STALE | Status.NOT_EXCITED_FL | Status.NOT_EXCITED_RL
                       | Status.AT_BOUND) == "INPUTS_STALE NOT_EXCITED_FL_RL AT_BOUND"
    assert status_text(int(Status.NOT_EXCITED_FL | Status.NOT_EXCITED_FR | Status.NOT_EXCITED_RL
                           | Status.NOT_EXCITED_RR)) == "NOT_EXCITED"


class _QueueWatch:
    """A demo's live-line stream that, at each line, notes the longest queue of any node on
    the demo's virtual channel: a node nobody reads would hold every frame sent so far."""

    def __init__(self, channel: str) -> None:
        self.channel = channel
        self.longest: list[int] = []

    def write(self, text: str) -> int:
        self.longest.append(max(q.qsize() for q in virtual.channels[self.channel]))
        return len(text)

    def flush(self) -> None:
        pass


@pytest.mark.timeout(90)
def test_no_demo_bus_node_piles_up_frames_unread():
    channel = unique_channel()
    watch = _QueueWatch(channel)
    simulation = simulate("paper_dry", 3.0, FrictionScaling.from_name("peak"), 0)
    result = run_demo(load_config(None), simulation, threading.Event(), watch, channel=channel)
    assert result.output_frames > 100
    # A second apart, over 500 frames cross the bus each second.
    assert len(watch.longest) >= 2 and max(watch.longest) < 50
