"""Every value a configuration may hold constructs; the YAML reader survives hostile files.

The limits table is checked against the parameter classes, then each hardening case is
run where a user meets it: ``mu-can check-config`` and ``mu-can replay`` on real files.
"""

from __future__ import annotations

import ast
import importlib.metadata
import os
import re
import sys
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from mu_can import limits
from mu_can.busio import CandumpWriter
from mu_can.cli.main import main
from mu_can.config import schema, yaml_file
from mu_can.estimator import make_estimator
from mu_can.estimator.settings import EstimatorSettings
from mu_can.estimator.signals import N_SIGNALS
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames
from tests.test_config import default_document, write_config

ROOT = Path(__file__).parents[1]

CLASSES = {
    VehicleParameters: limits.VEHICLE | limits.VEHICLE_OPTIONAL,
    TyreParameters: limits.TYRE | limits.TYRE_OPTIONAL,
    EstimatorSettings: limits.ESTIMATOR,
}

EDGES = [
    (cls, name, limit)
    for cls, table in CLASSES.items()
    for name, limit in table.items()
]


def check_config(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    """Run ``mu-can check-config``; return its exit code and its ``error:`` lines."""
    code = main(["check-config", "--config", str(path)])
    err = capsys.readouterr().err
    return code, [line for line in err.splitlines() if line.startswith("error:")]


def with_filter(**values: object) -> Any:
    return lambda d: d.setdefault("filter", {}).update(values)


def companions(cls: type, name: str, value: float) -> dict[str, float]:
    """Arguments that keep the cross-checks of ``cls`` satisfied beside ``name = value``."""
    if cls is not EstimatorSettings or not name.startswith("mu_"):
        return {}
    if name == "mu_min":
        return {"mu_initial": value, "mu_max": max(value * 2, 1.3)}
    if name == "mu_max":
        return {"mu_initial": value, "mu_min": min(0.05, value / 2)}
    if name == "mu_initial":
        return {"mu_min": min(0.05, value), "mu_max": max(1.3, value)}
    return {}


# --- the table ---------------------------------------------------------------------------


@pytest.mark.parametrize("cls", list(CLASSES))
def test_every_numeric_parameter_has_a_limit_that_holds_its_default(cls: type) -> None:
    numeric = {
        f.name for f in fields(cls)
        if isinstance(f.default, int | float) and not isinstance(f.default, bool)
        or f.name in ("roll_stiffness_share_front", "stiffness_std", "shape_error_share")
    }
    assert numeric == set(CLASSES[cls])
    for f in fields(cls):
        if f.name in CLASSES[cls] and f.default is not None:
            assert CLASSES[cls][f.name].contains(f.default), f.name


def test_the_schema_reads_the_limits_table_itself() -> None:
    assert schema.VEHICLE is limits.VEHICLE and schema.VEHICLE_OPTIONAL is limits.VEHICLE_OPTIONAL
    assert schema.TYRE is limits.TYRE and schema.TYRE_OPTIONAL is limits.TYRE_OPTIONAL
    assert schema.FILTER_NUMBERS is limits.ESTIMATOR and schema.RATE_HZ is limits.RATE_HZ
    assert schema.TIMEOUT_S is limits.SIGNAL_TIMEOUT_S


def test_the_limits_module_imports_nothing_of_the_package() -> None:
    tree = ast.parse((ROOT / "mu_can" / "limits.py").read_text(encoding="utf-8"))
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names}
    imported |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert imported <= {"__future__", "math", "reprlib", "dataclasses"}


@pytest.mark.parametrize(("cls", "name", "limit"), EDGES, ids=[e[1] for e in EDGES])
def test_each_limit_constructs_at_its_edges_and_refuses_beyond(
    cls: type, name: str, limit: limits.Limit
) -> None:
    for edge in (limit.low, limit.high):
        cls(**{name: edge, **companions(cls, name, edge)})
    step = max(abs(limit.high - limit.low) * 1e-3, 1e-9)
    for outside in (limit.low - step, limit.high + step, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=f"^{name} must be {re.escape(limit.describe())}"):
            cls(**{name: outside, **companions(cls, name, limit.low)})


@pytest.mark.parametrize("method", schema.FILTER_CHOICES["method"])
def test_every_edge_of_the_table_builds_each_filter(method: str) -> None:
    vehicle, tyre = VehicleParameters(), TyreParameters()
    built = 0
    for cls, name, limit in EDGES:
        for edge in (limit.low, limit.high):
            arguments = {name: edge, **companions(cls, name, edge)}
            if cls is EstimatorSettings:
                settings = EstimatorSettings(method=method, **arguments)
                car, tyres = vehicle, tyre
            else:
                settings = EstimatorSettings(method=method)
                car = cls(**arguments) if cls is VehicleParameters else vehicle
                tyres = cls(**arguments) if cls is TyreParameters else tyre
            for rate_hz in (limits.RATE_HZ.low, limits.RATE_HZ.high):
                if settings.max_gap_s < limits.MAX_GAP_STEPS / rate_hz:
                    continue  # refused by check_rate, as the loader does
                estimator = make_estimator(car, tyres, settings, rate_hz)
                estimator.step(0, np.full(N_SIGNALS, np.nan))
                built += 1
    assert built > 4 * len(EDGES) - 4


def test_a_limit_refuses_booleans_text_and_non_integers_where_integers_are_due() -> None:
    assert not limits.RATE_HZ.contains(True) and not limits.RATE_HZ.contains("100")
    assert not limits.RATE_HZ.contains(10**400) and not limits.RATE_HZ.contains(-(10**400))
    assert limits.E2E_MAX_DELTA_COUNTER.contains(3)
    assert not limits.E2E_MAX_DELTA_COUNTER.contains(3.0)
    with pytest.raises(ValueError, match="must be an integer 1 to 14"):
        limits.E2E_MAX_DELTA_COUNTER.check("max_delta_counter", 2.5)


# --- point 5: what check-config accepts, run and replay construct ----------------------


@pytest.fixture(scope="module")
def tiny_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("logs") / "tiny.log"
    with CandumpWriter(path) as writer:
        writer.write_all(reference_frames(np.full(4, 0.8), 1.0, sine_steer(0.05, 0.5)))
    return path


def test_ukf_alpha_zero_fails_check_config_naming_the_key(tmp_path, capsys) -> None:
    path = write_config(tmp_path, with_filter(method="ukf", model="exact", ukf_alpha=0))
    code, errors = check_config(path, capsys)
    assert code == 2
    assert errors == [f"error: {path}: at 'filter.ukf_alpha': must be 0.0001 to 1, not 0"]


@pytest.mark.parametrize("command", ["run", "replay"])
def test_ukf_alpha_zero_exits_2_from_run_and_replay_not_1(command, tiny_log, tmp_path,
                                                           capsys) -> None:
    path = write_config(tmp_path, with_filter(method="ukf", model="exact", ukf_alpha=0))
    argv = [command, "--config", str(path)] + ([str(tiny_log)] if command == "replay" else [])
    assert main(argv) == 2
    # run logs its start first; the refusal itself is one line
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert errors == [f"error: {path}: at 'filter.ukf_alpha': must be 0.0001 to 1, not 0"]


@pytest.mark.parametrize("alpha", [limits.UKF_ALPHA.low, limits.UKF_ALPHA.high])
def test_ukf_alpha_at_its_limits_checks_and_replays(alpha, tiny_log, tmp_path, capsys) -> None:
    path = write_config(tmp_path, with_filter(method="ukf", model="exact", ukf_alpha=alpha))
    assert check_config(path, capsys) == (0, [])
    out = tmp_path / "estimate.csv"
    assert main(["replay", str(tiny_log), "--config", str(path), "--out", str(out)]) == 0
    assert len(out.read_text(encoding="utf-8").splitlines()) > 50


# --- point 2: no degenerate gap --------------------------------------------------------


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (with_filter(max_gap_s=0), "must be 0.01 to 10 [s], not 0"),
        (lambda d: (d.update(rate_hz=10), d["filter"].update(max_gap_s=0.15)),
         "max_gap_s must be at least 2 loop periods (0.2 s at 10 Hz), not 0.15"),
        (with_filter(speed_gate_sigma=0), "must be 1 to 100 [sigma], not 0"),
        (with_filter(divergence_nis_limit=1), "must be 3.2 to 1000, not 1"),
        (with_filter(min_speed_mps=0), "must be 0.5 to 20 [m/s], not 0"),
        (with_filter(yaw_acceleration_window_s=1e9), "must be 0.01 to 1 [s], not 1000000000.0"),
    ],
    ids=["gap zero", "gap of one period", "gate zero", "nis below consistent", "speed zero",
         "huge window"],
)
def test_degenerate_rates_windows_and_gaps_fail_check_config(edit, message, tmp_path,
                                                             capsys) -> None:
    path = write_config(tmp_path, edit)
    code, errors = check_config(path, capsys)
    assert code == 2 and len(errors) == 1
    assert "at 'filter." in errors[0] and errors[0].endswith(message)


def test_a_timeout_shorter_than_the_message_cycle_is_warned_of(tmp_path, capsys) -> None:
    path = write_config(tmp_path, lambda d: d["signals"]["yaw_rate"].update(timeout_s=0.005))
    assert main(["check-config", "--config", str(path)]) == 0
    warnings = [line for line in capsys.readouterr().out.splitlines()
                if line.startswith("warning: signals.")]
    assert warnings == ["warning: signals.yaw_rate.timeout_s: 5 ms is shorter than IMU's cycle "
                        "time of 10 ms in the DBC: the input goes stale between its frames"]


# --- point 3: the YAML reader ----------------------------------------------------------

DUPLICATED = """\
vehicle:
  mass_kg: 1650
  mass_kg: 1700
filter: {method: ekf, model: auto}
filter: {method: ckf, model: exact}
"""


@pytest.mark.parametrize("loader", [yaml_file.PURE_LOADER, yaml_file.FAST_LOADER])
def test_both_parsers_find_duplicates_and_read_yaml_1_2_floats(loader) -> None:
    text = DUPLICATED + "rate: 5e-2\nbig: 1E3\nhalf: .5e1\nquoted: '5e-2'\nnan: .nan\n"
    data, duplicates = yaml_file.parse(text, loader)
    assert [(d.key, d.first_line, d.second_line) for d in duplicates] == [
        ("vehicle.mass_kg", 2, 3), ("filter", 4, 5)]
    assert (data["rate"], data["big"], data["half"], data["quoted"]) == (0.05, 1000.0, 5.0, "5e-2")
    assert np.isnan(data["nan"])


def test_merge_keys_overriding_an_anchor_are_not_duplicates() -> None:
    text = "base: &b {x: 1, y: 2}\nderived:\n  <<: *b\n  x: 3\n"
    for loader in (yaml_file.PURE_LOADER, yaml_file.FAST_LOADER):
        assert yaml_file.parse(text, loader) == (
            {"base": {"x": 1, "y": 2}, "derived": {"x": 3, "y": 2}}, [])


@pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML built without libyaml")
def test_libyaml_parses_where_installed() -> None:
    assert issubclass(yaml_file.FAST_LOADER, yaml.CSafeLoader)


def test_a_second_filter_section_fails_check_config_with_both_lines(tmp_path, capsys) -> None:
    path = write_config(tmp_path)
    text = path.read_text(encoding="utf-8")
    lines = text.count("\n")
    path.write_text(text + "filter: {method: ckf}\n", encoding="utf-8")
    first = next(i for i, line in enumerate(text.splitlines(), 1) if line.startswith("filter:"))
    code, errors = check_config(path, capsys)
    assert code == 2
    assert errors == [f"error: {path}: at 'filter': written twice, at lines {first} and "
                      f"{lines + 1} (YAML would keep only the second)"]


def test_exponent_floats_configure_as_numbers(tmp_path, capsys) -> None:
    path = write_config(tmp_path)
    text = path.read_text(encoding="utf-8").replace("mass_kg: 1650", "mass_kg: 1.65e3")
    path.write_text(text + "  ukf_alpha: 5e-1\n", encoding="utf-8")
    assert check_config(path, capsys) == (0, [])


def laughs(levels: int) -> str:
    """A ``bus:`` key whose aliases expand to 9 ** levels strings."""
    lines = ['  l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for k in range(1, levels + 1):
        lines.append(f"  l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def with_bus_text(tmp_path: Path, text: str) -> Path:
    document = default_document()
    del document["bus"]
    path = tmp_path / "mu-can.yaml"
    body = yaml.safe_dump(document, sort_keys=False)
    path.write_text("bus:\n  interface: socketcan\n  channel: can0\n" + text + body,
                    encoding="utf-8")
    return path


@pytest.mark.timeout(60)
def test_a_billion_laughs_under_bus_fails_check_config_at_once(tmp_path, capsys) -> None:
    path = with_bus_text(tmp_path, laughs(9))
    code, errors = check_config(path, capsys)
    assert code == 2
    assert errors[-1] == (f"error: {path}: at 'bus.l9': too large: more than 1000 values "
                          "once its aliases are expanded")
    assert {e.split("'")[1] for e in errors} == {f"bus.l{k}" for k in range(3, 10)}


def test_check_config_prints_bus_values_bounded(tmp_path, capsys) -> None:
    path = with_bus_text(tmp_path, laughs(2) + f"  app_name: {'x' * 5000}\n")
    assert main(["check-config", "--config", str(path)]) == 0
    bus_line = next(line for line in capsys.readouterr().out.splitlines()
                    if line.startswith("bus:"))
    assert "interface=socketcan, channel=can0, l0=['lol', 'lol', 'lol', 'lol', ...]" in bus_line
    assert "x" * 100 not in bus_line and len(bus_line) < 1000


@pytest.mark.timeout(60)
def test_a_fifo_as_config_fails_with_one_line(tmp_path, capsys) -> None:
    fifo = tmp_path / "mu-can.yaml"
    os.mkfifo(fifo)
    assert check_config(fifo, capsys) == (
        2, [f"error: {fifo}: is a FIFO, not a regular file"])


@pytest.mark.timeout(60)
def test_a_fifo_as_dbc_fails_with_one_line(tmp_path, capsys) -> None:
    os.mkfifo(tmp_path / "car.dbc")
    path = write_config(tmp_path, lambda d: d.update(dbc=[d["dbc"], "car.dbc"]))
    assert check_config(path, capsys) == (
        2, [f"error: {path}: at 'dbc[1]': car.dbc: is a FIFO, not a regular file"])


@pytest.mark.parametrize(
    ("dbc", "why"),
    [("a\0b.dbc", "embedded null byte"), ("~no-such-user-x/car.dbc", "home directory")],
    ids=["NUL byte", "unknown user"],
)
def test_a_dbc_path_that_cannot_be_a_path_fails_with_one_line(dbc, why, tmp_path,
                                                               capsys) -> None:
    path = write_config(tmp_path, lambda d: d.update(dbc=dbc))
    code, errors = check_config(path, capsys)
    assert code == 2 and len(errors) == 1
    assert errors[0].startswith(f"error: {path}: at 'dbc': {dbc!r}: not a usable path (")
    assert why in errors[0]


def test_an_integer_beyond_any_float_fails_check_config_naming_its_key(tmp_path,
                                                                       capsys) -> None:
    def edit(d: dict[str, Any]) -> None:
        d["tyre"]["lateral_curve"][0] = [10**400, 0.5]
        d["vehicle"]["mass_kg"] = -(10**400)

    path = write_config(tmp_path, edit)
    code, errors = check_config(path, capsys)
    assert code == 2
    assert errors == [
        f"error: {path}: at 'vehicle.mass_kg': must be 300 to 4500 [kg], not "
        f"-{'1'.ljust(17, '0')}...{'0' * 19}",
        f"error: {path}: at 'tyre.lateral_curve': demands and force ratios must be finite",
    ]


def test_a_directory_as_config_fails_with_one_line(tmp_path, capsys) -> None:
    assert check_config(tmp_path, capsys) == (
        2, [f"error: {tmp_path}: is a directory, not a regular file"])


def test_an_integer_beyond_python_s_digit_limit_is_a_yaml_error(tmp_path, capsys) -> None:
    path = write_config(tmp_path)
    path.write_text(path.read_text(encoding="utf-8") + "rate_hz: " + "1" * 5000 + "\n",
                    encoding="utf-8")
    code, errors = check_config(path, capsys)
    assert code == 2 and len(errors) == 1
    assert errors[0].startswith(f"error: {path}: not valid YAML: line ")
    assert "integer too long" in errors[0]


# --- point 4: the test extra declares what the tests import ------------------------------


def test_the_test_extra_declares_every_package_the_tests_import() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    declared = {
        re.split(r"[<>=!~\[; ]", requirement, maxsplit=1)[0].lower().replace("_", "-")
        for requirement in (*project["dependencies"], *project["optional-dependencies"]["test"])
    }
    distributions = importlib.metadata.packages_distributions()
    local = {"mu_can", "tests", "benchmarks"}
    missing = set()
    for source in (ROOT / "tests").rglob("*.py"):
        for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top in local:
                    continue
                owners = {d.lower().replace("_", "-") for d in distributions.get(top, [top])}
                if not owners & declared:
                    missing.add(f"{source.name}: {top}")
    assert not missing
