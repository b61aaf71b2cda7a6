"""The cache of parsed DBC files: a start reuses the parse, and never trusts it over the file."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mu_can.busio import CandumpWriter
from mu_can.decoding.database import OUTPUT_DBC, REFERENCE_DBC, load_database
from mu_can.decoding.layout_cache import cache_dir
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames


@pytest.fixture(scope="module")
def short_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("logs") / "drive.log"
    with CandumpWriter(path) as writer:
        writer.write_all(reference_frames(np.full(4, 0.8), 1.0, sine_steer(0.1, 0.5),
                                          other_ids=2))
    return path


def replay(log: Path, table: Path, cache_home: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "CACHE_DIRECTORY"}
    env["XDG_CACHE_HOME"] = str(cache_home)
    return subprocess.run([sys.executable, "-m", "mu_can", "replay", str(log), "--out",
                           str(table)], env=env, capture_output=True, text=True, check=False)


def test_replay_parses_each_dbc_once_and_survives_a_corrupt_cache(short_log, tmp_path):
    cache_home = tmp_path / "cache"
    tables = [tmp_path / f"t{k}.csv" for k in range(3)]
    first = replay(short_log, tables[0], cache_home)
    assert first.returncode == 0, first.stderr
    entries = sorted((cache_home / "mu-can" / "dbc").glob("*.pickle"))
    assert len(entries) == 2  # the packaged vehicle DBC and the output DBC
    assert replay(short_log, tables[1], cache_home).returncode == 0
    for entry in entries:
        entry.write_bytes(b"\x80\x05 not a pickle")
    third = replay(short_log, tables[2], cache_home)
    assert third.returncode == 0, third.stderr
    assert tables[0].read_bytes() == tables[1].read_bytes() == tables[2].read_bytes()
    # The corrupt entries were replaced by good ones.
    assert all(pickle.loads(entry.read_bytes()).messages for entry in entries)


def test_an_edited_dbc_is_parsed_afresh(tmp_path):
    dbc = tmp_path / "vehicle.dbc"
    dbc.write_text(REFERENCE_DBC.read_text(encoding="cp1252"), encoding="cp1252")
    environ = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    assert load_database([dbc], environ).get_message_by_name("IMU")
    dbc.write_text(dbc.read_text(encoding="cp1252").replace(" IMU:", " IMU_RENAMED:"),
                   encoding="cp1252")
    names = {m.name for m in load_database([dbc], environ).messages}
    assert "IMU_RENAMED" in names and "IMU" not in names


def test_an_entry_others_could_write_is_not_trusted(tmp_path):
    environ = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    expected = {m.name for m in load_database([], environ).messages}
    (entry,) = (tmp_path / "cache" / "mu-can" / "dbc").glob("*.pickle")
    # Planted: the reference vehicle's parse under the output DBC's key, writable by all.
    entry.write_bytes(pickle.dumps(load_database([REFERENCE_DBC], {})))
    entry.chmod(0o666)
    assert {m.name for m in load_database([], environ).messages} == expected
    assert entry.stat().st_mode & 0o077 == 0  # replaced by a private entry


def test_a_cache_that_cannot_be_written_changes_nothing(tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    database = load_database([OUTPUT_DBC], {"XDG_CACHE_HOME": str(blocker)})
    assert {m.name for m in database.messages} == {
        m.name for m in load_database([OUTPUT_DBC], {}).messages}


def test_the_cache_folder_follows_systemd_then_xdg_then_home():
    assert cache_dir({"CACHE_DIRECTORY": "/var/cache/mu-can:/other", "HOME": "/root"}) == Path(
        "/var/cache/mu-can/dbc")
    assert cache_dir({"XDG_CACHE_HOME": "/x", "HOME": "/h"}) == Path("/x/mu-can/dbc")
    assert cache_dir({"XDG_CACHE_HOME": "relative", "HOME": "/h"}) == Path(
        "/h/.cache/mu-can/dbc")
    assert cache_dir({}) is None
