"""Read a YAML configuration file and validate it as a whole against its DBC files."""

from __future__ import annotations

import os
import re
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from mu_can.config import schema, sections, signals, yaml_file
from mu_can.config.checks import Problems, known_keys, mapping, number
from mu_can.config.model import Config, default_config_path
from mu_can.decoding.e2e import E2ESettings
from mu_can.decoding.errors import DbcError
from mu_can.decoding.layout_cache import load_layout
from mu_can.vehicle.parameters import TyreParameters


def load_config(path: str | os.PathLike[str] | None = None) -> Config:
    """Load and validate a configuration, reporting every problem at once.

    Parameters
    ----------
    path
        The YAML file; None: the packaged default (:func:`default_config_path`). Paths in it
        are relative to its folder.

    Returns
    -------
    Config
        The configuration with its database loaded and every signal binding resolved.

    Raises
    ------
    ConfigError
        Listing every problem found, each with the file, the key path and what is wrong:
        unreadable file or YAML, a FIFO, device or directory instead of a file, keys written
        twice, unknown or missing keys, wrong types, values outside their limits
        (:mod:`mu_can.limits`), DBC files missing, broken or not regular files (at ``dbc``),
        messages, signals, units or E2E declarations that do not resolve (at
        ``signals.<input>.<key>``).
    """
    path = default_config_path() if path is None else Path(path)
    problems = Problems(os.fspath(path))
    top = _read_top(path, problems)
    known_keys(top, schema.TOP_KEYS, "", problems, required=schema.REQUIRED_TOP_KEYS)

    dbc_paths = sections.dbc_paths(top["dbc"], path.parent, problems) if "dbc" in top else None
    bus = sections.bus(top.get("bus", {}), problems)
    rate_hz = number(
        top.get("rate_hz", schema.DEFAULT_RATE_HZ), "rate_hz", schema.RATE_HZ, problems
    )
    vehicle = sections.vehicle(top["vehicle"], problems) if "vehicle" in top else None
    # no tyre data is what a spec sheet gives: the generic stiffnesses, as a wide prior
    tyre = sections.tyre(top["tyre"], problems) if "tyre" in top else TyreParameters()
    estimator = sections.estimator(top.get("filter"), problems, rate_hz=rate_hz)
    e2e = sections.e2e(top.get("e2e"), problems)
    output = sections.output(top.get("output"), problems)
    entries: list[signals.SignalEntry] = []
    complete = False
    if "signals" in top:
        need_vy = estimator is not None and not estimator.estimate_lateral_velocity
        entries, complete = signals.entries(top["signals"], problems, need_lateral_velocity=need_vy)

    database = None
    if dbc_paths is not None:
        try:
            database = load_layout(dbc_paths)
        except DbcError as error:
            problems.add("dbc", _dbc_problem(error, top["dbc"], dbc_paths))
    bindings = None
    if database is not None:
        if e2e is not None:
            signals.check_overrides(e2e, database, problems)
        bindings = signals.resolve(
            entries,
            database,
            e2e if e2e is not None else E2ESettings(),
            problems,
            complete=complete and e2e is not None,
            wheel_radius_m=vehicle.wheel_radius_m if vehicle else None,
            steering_ratio=vehicle.steering_ratio if vehicle else None,
        )
    # In the order of the file's sections, so the list reads alongside the file.
    order = {name: i for i, name in enumerate(top)}
    problems.items.sort(key=lambda p: order.get(re.split(r"[.\[]", p.key)[0], len(order)))
    problems.raise_if_any()
    assert (  # every part is set once no problem was recorded
        dbc_paths is not None
        and database is not None
        and bus is not None
        and rate_hz is not None
        and vehicle is not None
        and tyre is not None
        and bindings is not None
        and estimator is not None
        and e2e is not None
        and output is not None
    )
    return Config(
        path=path,
        dbc_paths=dbc_paths,
        database=database,
        bus=MappingProxyType(bus),
        rate_hz=rate_hz,
        vehicle=vehicle,
        tyre=tyre,
        bindings=bindings,
        estimator=estimator,
        e2e=e2e,
        output=output,
    )


def _read_top(path: Path, problems: Problems) -> dict[str, Any]:
    """Return the YAML document's top-level mapping.

    Raises
    ------
    ConfigError
        The file cannot be read, is not a regular file, is not YAML, is empty or not a
        mapping: nothing else can be checked then.
    """
    try:
        text = yaml_file.read_text(path)
    except FileNotFoundError:
        problems.add("", "no such file")
    except yaml_file.NotRegularFileError as error:
        problems.add("", str(error))
    except (OSError, UnicodeDecodeError, ValueError) as error:
        problems.add("", f"cannot read: {getattr(error, 'strerror', None) or error}")
    else:
        try:
            raw, duplicates = yaml_file.parse(text)
        except yaml.YAMLError as error:
            mark = getattr(error, "problem_mark", None)
            where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
            what = getattr(error, "problem", None) or str(error).splitlines()[0]
            problems.add("", f"not valid YAML: {where}{what}")
        except RecursionError:
            problems.add("", "not valid YAML: nested too deeply")
        else:
            for duplicate in duplicates:
                problems.add(
                    duplicate.key,
                    f"written twice, at lines {duplicate.first_line} and "
                    f"{duplicate.second_line} (YAML would keep only the second)",
                )
            top = mapping(raw, "", problems) if raw is not None else None
            if top is not None:
                return top
            if raw is None:
                problems.add("", "is empty")
    problems.raise_if_any()
    raise AssertionError("unreachable: a problem was recorded")


def _dbc_problem(error: DbcError, written: object, paths: tuple[Path, ...]) -> str:
    """Say which DBC failed as the file wrote it, not as resolved against its folder."""
    listed = written if isinstance(written, list) else [written]
    for text, resolved in zip(listed, paths, strict=True):
        if os.fspath(resolved) == error.path:
            return f"{text}: {error.problem}"
    return str(error)
