"""The systemd units: their hardening lines, and ``systemd-analyze verify`` and ``security``
(skipped without it)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

UNITS = Path(__file__).parents[1] / "systemd"
MAX_EXPOSURE = 1.5

analyze = shutil.which("systemd-analyze")
needs_analyze = pytest.mark.skipif(analyze is None, reason="systemd-analyze not installed")
BOTH = pytest.mark.parametrize("unit", ["mu-can.service", "mu-can@.service"])


def _installed_copy(unit: Path, folder: Path, name: str) -> Path:
    """``unit`` with ExecStart= and ExecStartPre= on this interpreter where /usr/bin/mu-can is
    not installed (verify checks that the command exists); everything else unchanged."""
    text = unit.read_text()
    if not Path("/usr/bin/mu-can").exists():
        text = text.replace("ExecStart=/usr/bin/mu-can ", f"ExecStart={sys.executable} -m mu_can ")
        text = text.replace("ExecStartPre=-/usr/bin/mu-can ",
                            f"ExecStartPre=-{sys.executable} -m mu_can ")
    path = folder / name
    path.write_text(text)
    return path


@needs_analyze
@pytest.mark.parametrize(("unit", "name"), [("mu-can.service", "mu-can.service"),
                                            ("mu-can@.service", "mu-can@can0.service")])
@pytest.mark.timeout(60)
def test_unit_verifies_clean_and_exposure_is_low(tmp_path, unit, name):
    path = _installed_copy(UNITS / unit, tmp_path, name)
    verify = subprocess.run([analyze, "verify", str(path)], capture_output=True, text=True)
    assert verify.returncode == 0 and not verify.stderr.strip(), verify.stderr
    security = subprocess.run([analyze, "security", "--offline=yes", str(path)],
                              capture_output=True, text=True)
    match = re.search(r"Overall exposure level for \S+: (\d+\.\d+)", security.stdout)
    assert match, security.stdout + security.stderr
    assert float(match.group(1)) <= MAX_EXPOSURE



def _directives(unit: str) -> dict[str, list[tuple[str, str]]]:
    """Each ``Key=value`` of ``unit`` with the comment lines right above it (joined)."""
    found: dict[str, list[tuple[str, str]]] = {}
    comment: list[str] = []
    for line in (UNITS / unit).read_text().splitlines():
        if line.startswith("#"):
            comment.append(line.lstrip("# "))
        elif "=" in line:
            key, value = line.split("=", 1)
            found.setdefault(key, []).append((value, " ".join(comment)))
            comment = []
        else:
            comment = []
    return found


@BOTH
@pytest.mark.parametrize(("key", "value"), [("LimitCORE", "0"), ("MemoryMax", "1G"),
                                            ("TasksMax", "32"), ("PrivateIPC", "yes")])
def test_resource_limits_are_set_each_with_what_it_may_break(unit, key, value):
    (set_to, comment), = _directives(unit)[key]
    assert set_to == value
    assert "break" in comment.lower()


@BOTH
def test_proc_subset_is_off_so_llvm_can_read_the_host_cpu(unit):
    assert "ProcSubset" not in _directives(unit)
    assert "NOT ProcSubset=pid" in (UNITS / unit).read_text()


def test_an_instance_lives_and_dies_with_its_can_interface():
    found = _directives("mu-can@.service")
    device = "sys-subsystem-net-devices-%i.device"
    assert [v for v, _ in found["BindsTo"]] == [device]
    assert device in [v for v, _ in found["After"]]
    assert "break" in found["BindsTo"][0][1].lower()


def test_the_documented_bridge_recipe_allows_loopback_ip():
    recipe = (UNITS.parent / "docs" / "operations.md").read_text()
    assert "IPAddressAllow=localhost" in recipe
