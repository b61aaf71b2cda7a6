"""The :class:`~mu_can.decoding.layout.Layout` of a set of DBC files kept on disk as JSON, so
a warm start needs neither cantools nor python-can.

An entry is keyed by the files' bytes in load order, their formats (the suffixes), the version
of cantools and :data:`LAYOUT_VERSION`: an edited file, an upgraded cantools or a new layout is
a new key. cantools' version is read from its installed metadata, without importing it. Entries
are JSON, data only; still, one that is corrupt, not a regular file, not ours or writable by
others is built afresh from cantools and replaced, and a cache that cannot be written is left
alone. On a miss the files are loaded by :func:`~mu_can.decoding.database.load_database`, so
every problem with them is reported as it always was.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import tempfile
from collections.abc import Mapping, Sequence
from importlib.util import find_spec
from pathlib import Path

from mu_can.decoding.dbc_files import PathLike, files_to_load
from mu_can.decoding.layout import Layout

LAYOUT_VERSION = 1
"""Changes whenever what an entry holds or how it is built changes."""

_SUFFIX = ".layout.json"
_SUBFOLDER = "dbc"

def cache_dir(environ: Mapping[str, str]) -> Path | None:
    """The folder of the DBC layouts, from the environment; None if none can be named.

    systemd's ``CACHE_DIRECTORY`` (the unit's ``CacheDirectory=``) first, then
    ``$XDG_CACHE_HOME/mu-can``, then ``~/.cache/mu-can``; a ``dbc`` folder inside.
    """
    systemd = environ.get("CACHE_DIRECTORY", "").split(":")[0]
    if systemd:
        return Path(systemd) / _SUBFOLDER
    xdg = environ.get("XDG_CACHE_HOME", "")
    if xdg and os.path.isabs(xdg):
        return Path(xdg) / "mu-can" / _SUBFOLDER
    home = environ.get("HOME", "")
    if home and os.path.isabs(home):
        return Path(home) / ".cache" / "mu-can" / _SUBFOLDER
    return None


def load_layout(
    paths: PathLike | Sequence[PathLike], environ: Mapping[str, str] = os.environ
) -> Layout:
    """The layout of the DBC files ``paths`` and the output DBC, as
    :func:`~mu_can.decoding.database.load_database` merges them.

    Parameters
    ----------
    paths
        A DBC path or a sequence of them.
    environ
        Names the cache (:func:`cache_dir`).

    Raises
    ------
    DbcError
        As :func:`~mu_can.decoding.database.load_database`.
    """
    folder = cache_dir(environ)
    files = files_to_load(paths)
    key = _key(files) if folder is not None else None
    entry = None if folder is None or key is None else folder / f"{key}{_SUFFIX}"
    if entry is not None:
        layout = _read(entry)
        if layout is not None:
            return layout
    return _build(files, entry, key)


def _build(files: list[str], entry: Path | None, key: str | None) -> Layout:
    """Load ``files`` with cantools; store their layout at ``entry`` if they still hash to
    ``key`` (else the entry would hold another content than its key says)."""
    from mu_can.decoding.database import database_layout, load_database

    layout = database_layout(load_database(files))
    if entry is not None and _key(files) == key:
        _write(entry, layout)
    return layout


def _key(files: Sequence[str]) -> str | None:
    """The entry's name for ``files``; None if one cannot be read (loading reports it)."""
    digest = hashlib.sha256()
    digest.update(f"mu_can layout {LAYOUT_VERSION}\0{_cantools_version()}\0".encode())
    try:
        for path in files:
            content = Path(path).read_bytes()
            digest.update(f"{Path(path).suffix.lower()}\0{len(content)}\0".encode())
            digest.update(content)
    except OSError:
        return None
    return digest.hexdigest()


def _cantools_version() -> str:
    """cantools' installed version without importing it (0.3 s with python-can) or
    importlib.metadata (30 ms): the name of its dist-info folder beside the package
    (``cantools-45.1.0.dist-info``); importlib.metadata only where that is not one folder."""
    spec = find_spec("cantools")
    if spec is None or spec.origin is None:
        return "absent"  # loading reports it
    prefix, suffix = "cantools-", ".dist-info"
    found = [p.name for p in Path(spec.origin).parents[1].glob(f"{prefix}*{suffix}")]
    if len(found) == 1:
        return found[0][len(prefix) : -len(suffix)]
    from importlib.metadata import version

    return version("cantools")


def _read(entry: Path) -> Layout | None:
    """The layout stored at ``entry``; None if missing, corrupt or not safely ours."""
    try:
        with entry.open("rb") as file:
            info = os.fstat(file.fileno())
            if (info.st_uid != os.geteuid() or not stat.S_ISREG(info.st_mode)
                    or info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)):
                return None
            return Layout.from_json(json.load(file))
    except Exception:  # noqa: BLE001 - whatever a damaged entry raises, it is rebuilt
        return None


def _write(entry: Path, layout: Layout) -> None:
    """Store ``layout`` at ``entry`` atomically (a reader never sees half an entry)."""
    try:
        entry.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        descriptor, temporary = tempfile.mkstemp(dir=entry.parent, prefix=".", suffix=".tmp")
    except OSError:
        return
    try:
        with os.fdopen(descriptor, "w", encoding="utf-8") as file:
            json.dump(layout.to_json(), file, separators=(",", ":"))
        os.replace(temporary, entry)
    except Exception:  # noqa: BLE001 - a full disk: no cache
        try:
            os.unlink(temporary)
        except OSError:
            pass
