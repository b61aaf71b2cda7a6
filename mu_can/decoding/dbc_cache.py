"""Parsed DBC files kept on disk, keyed by their content, so a start parses each file once.

cantools' parse of the two packaged DBC files costs a replay's start-up about 30 ms, and a
vehicle DBC of thousands of messages far more. The cache holds the parsed database pickled,
under a key of the file's bytes, its format (the suffix) and the versions of cantools and
this layout; an edited file, an upgraded cantools or another format is a new key. The cache is
an optimisation only: an unreadable, foreign or corrupt entry is parsed afresh and replaced,
and a cache that cannot be written is left alone.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path

import cantools
from cantools.database.can import Database

LAYOUT_VERSION = 1
"""Changes whenever what an entry holds changes, so that older entries are never read."""

def load_cached(path: str, parse: Callable[[str], Database], folder: Path | None) -> Database:
    """The database of the DBC file ``path``: from ``folder`` if parsed before, else
    ``parse(path)``, then stored there.

    Parameters
    ----------
    path
        The file; read once here for its key.
    parse
        Parses a path; what it raises passes through, and nothing is stored.
    folder
        The cache (see :func:`~mu_can.decoding.layout_cache.cache_dir`); None parses every time.

    Raises
    ------
    OSError
        ``path`` cannot be read.
    """
    if folder is None:
        return parse(path)
    content = Path(path).read_bytes()
    entry = folder / f"{_key(content, Path(path).suffix)}.pickle"
    database = _read(entry)
    if database is not None:
        return database
    database = parse(path)
    # Stored only if the file was not changed while it was parsed: else the entry would
    # hold another content than its key says.
    if Path(path).read_bytes() == content:
        _write(entry, database)
    return database


def _key(content: bytes, suffix: str) -> str:
    digest = hashlib.sha256()
    for part in (f"mu_can dbc {LAYOUT_VERSION}", cantools.__version__, suffix.lower()):
        digest.update(part.encode() + b"\0")
    digest.update(content)
    return digest.hexdigest()


def _read(entry: Path) -> Database | None:
    """The database stored at ``entry``; None if missing, corrupt or not safely ours.

    An entry anyone else could have written is not unpickled: unpickling runs code.
    """
    try:
        with entry.open("rb") as file:
            info = os.fstat(file.fileno())
            if (info.st_uid != os.geteuid() or not stat.S_ISREG(info.st_mode)
                    or info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)):
                return None
            database = pickle.load(file)
    except Exception:  # noqa: BLE001 - whatever a damaged pickle raises, the file is reparsed
        return None
    return database if isinstance(database, Database) else None


def _write(entry: Path, database: Database) -> None:
    """Store ``database`` at ``entry`` atomically (a reader never sees half an entry)."""
    try:
        entry.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        descriptor, temporary = tempfile.mkstemp(dir=entry.parent, prefix=".", suffix=".tmp")
    except OSError:
        return
    try:
        with os.fdopen(descriptor, "wb") as file:
            pickle.dump(database, file, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(temporary, entry)
    except Exception:  # noqa: BLE001 - a full disk or an unpicklable database: no cache
        try:
            os.unlink(temporary)
        except OSError:
            pass
