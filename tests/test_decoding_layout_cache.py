"""The cache of DBC layouts: a warm start reuses it without cantools, and never trusts it over
the files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mu_can.busio import CandumpWriter
from mu_can.decoding.database import OUTPUT_DBC, REFERENCE_DBC, database_layout, load_database
from mu_can.decoding.layout_cache import cache_dir, load_layout
from tests.own_model_drive import sine_steer
from tests.reference_traffic import reference_frames

# Replays in a fresh process; prints which of the two libraries the replay imported.
REPLAY = (
    "import sys\n"
    "from mu_can.cli.main import main\n"
    "code = main(sys.argv[1:])\n"
    "print(' '.join(m for m in ('cantools', 'can') if m in sys.modules) or '-')\n"
    "sys.exit(code)\n"
)


@pytest.fixture(scope="module")
def short_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("logs") / "drive.log"
    with CandumpWriter(path) as writer:
        writer.write_all(reference_frames(np.full(4, 0.8), 1.0, sine_steer(0.1, 0.5),
                                          other_ids=2))
    return path


def replay(log: Path, outputs: list[Path], cache_home: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "CACHE_DIRECTORY"}
    env["XDG_CACHE_HOME"] = str(cache_home)
    argv = ["replay", str(log)] + [f"--out={path}" for path in outputs]
    return subprocess.run([sys.executable, "-c", REPLAY, *argv], env=env, capture_output=True,
                          text=True, check=False)


def entries(cache_home: Path) -> list[Path]:
    return sorted((cache_home / "mu-can" / "dbc").glob("*.layout.json"))


def test_a_warm_replay_imports_neither_cantools_nor_python_can(short_log, tmp_path):
    cache_home = tmp_path / "cache"
    runs = [[tmp_path / f"t{k}.csv", tmp_path / f"t{k}.log"] for k in range(3)]
    cold = replay(short_log, runs[0], cache_home)
    assert cold.returncode == 0, cold.stderr
    assert cold.stdout.split() == ["cantools", "can"]  # the layout built from cantools
    (entry,) = entries(cache_home)
    warm = replay(short_log, runs[1], cache_home)
    assert warm.returncode == 0, warm.stderr
    assert warm.stdout.split() == ["-"]
    entry.write_text('{"messages": [{"name": "cut')
    corrupt = replay(short_log, runs[2], cache_home)
    assert corrupt.returncode == 0, corrupt.stderr
    assert corrupt.stdout.split() == ["cantools", "can"]  # rebuilt
    for k in range(2):  # the table and the frame log, byte for byte
        assert runs[0][k].read_bytes() == runs[1][k].read_bytes() == runs[2][k].read_bytes()
    assert json.loads(entry.read_text())["messages"]  # the corrupt entry was replaced


def test_an_edited_dbc_is_loaded_afresh(tmp_path):
    dbc = tmp_path / "vehicle.dbc"
    dbc.write_text(REFERENCE_DBC.read_text(encoding="cp1252"), encoding="cp1252")
    environ = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    assert load_layout([dbc], environ).get_message_by_name("IMU")
    dbc.write_text(dbc.read_text(encoding="cp1252").replace(" IMU:", " IMU_RENAMED:"),
                   encoding="cp1252")
    names = {m.name for m in load_layout([dbc], environ).messages}
    assert "IMU_RENAMED" in names and "IMU" not in names
    assert len(entries(tmp_path / "cache")) == 2


def test_the_cached_layout_is_the_one_built_from_cantools(tmp_path):
    environ = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    built = load_layout([REFERENCE_DBC], environ)
    assert load_layout([REFERENCE_DBC], environ) == built == database_layout(
        load_database([REFERENCE_DBC]))


@pytest.mark.parametrize("planted", ["world-writable", "foreign"])
def test_an_entry_others_could_have_written_is_not_trusted(tmp_path, planted):
    environ = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    expected = load_layout([], environ)
    (entry,) = entries(tmp_path / "cache")
    # Planted: the reference vehicle's layout under the output DBC's key.
    entry.write_text(json.dumps(load_layout([REFERENCE_DBC], {}).to_json()))
    if planted == "world-writable":
        entry.chmod(0o666)
    elif os.geteuid() == 0:
        os.chown(entry, 65534, 65534)
    else:
        pytest.skip("only root can give a file away")
    assert load_layout([], environ) == expected
    info = entry.stat()
    assert info.st_mode & 0o077 == 0 and info.st_uid == os.geteuid()  # replaced by our own


def test_a_cache_that_cannot_be_written_changes_nothing(tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    layout = load_layout([OUTPUT_DBC], {"XDG_CACHE_HOME": str(blocker)})
    assert layout == load_layout([OUTPUT_DBC], {})


def test_the_cache_folder_follows_systemd_then_xdg_then_home():
    assert cache_dir({"CACHE_DIRECTORY": "/var/cache/mu-can:/other", "HOME": "/root"}) == Path(
        "/var/cache/mu-can/dbc")
    assert cache_dir({"XDG_CACHE_HOME": "/x", "HOME": "/h"}) == Path("/x/mu-can/dbc")
    assert cache_dir({"XDG_CACHE_HOME": "relative", "HOME": "/h"}) == Path(
        "/h/.cache/mu-can/dbc")
    assert cache_dir({}) is None


def test_the_key_names_the_installed_cantools():
    import cantools

    from mu_can.decoding.layout_cache import _cantools_version

    assert _cantools_version() == cantools.__version__
