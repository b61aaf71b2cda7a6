"""Load the vehicle's DBC files and mu_can's output DBC into one cantools database."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import cantools
from cantools.database.can import Database, Message, Node
from cantools.errors import Error as CantoolsError

from mu_can.decoding.dbc_cache import cache_dir, load_cached
from mu_can.decoding.errors import DbcError

PROJECT_DBC_DIR = Path(__file__).parents[1] / "dbc"
"""The project's own DBC files: ``dbc/`` at the top of the source tree, shipped inside the
package through the link ``mu_can/dbc``."""

OUTPUT_DBC = PROJECT_DBC_DIR / "mu_can_output.dbc"
"""mu_can's output messages; always part of the loaded database."""

REFERENCE_DBC = PROJECT_DBC_DIR / "reference_vehicle.dbc"
"""The reference vehicle of the default configuration."""

PathLike = str | os.PathLike[str]


def load_database(
    paths: PathLike | Sequence[PathLike], environ: Mapping[str, str] = os.environ
) -> Database:
    """Load one or more DBC files, plus :data:`OUTPUT_DBC`, into one database.

    Each file is parsed strictly (overlapping signals, signals beyond the frame are errors).
    A message defined in two files must be identical in both (a vehicle DBC that already
    carries mu_can's output messages is fine); any other clash of name or frame ID is an error,
    since two senders on one ID break the bus.

    Parameters
    ----------
    paths
        A DBC path or a sequence of them (any format cantools reads, by extension).
    environ
        Names the cache of parsed files (:func:`~mu_can.decoding.dbc_cache.cache_dir`).

    Returns
    -------
    Database
        One database holding the messages of all files; of identical duplicates the output
        DBC's definition (with its E2E attributes) is kept.

    Raises
    ------
    DbcError
        A file is missing, unreadable, not parsable, holds no CAN messages, or clashes with an
        earlier one (the output DBC comes first); ``path`` names the file concerned.
    """
    listed = [paths] if isinstance(paths, str | os.PathLike) else list(paths)
    files: list[str] = []
    for path in [OUTPUT_DBC, *listed]:
        if not any(_same_file(path, seen) for seen in files):
            files.append(os.fspath(path))

    messages: list[Message] = []
    nodes: list[Node] = []
    by_name: dict[str, tuple[Message, str]] = {}
    by_id: dict[tuple[int, bool], tuple[Message, str]] = {}
    folder = cache_dir(environ)
    for path in files:
        db = _load_one(path, folder)
        nodes.extend(node for node in db.nodes if node.name not in {n.name for n in nodes})
        for message in db.messages:
            key = (message.frame_id, message.is_extended_frame)
            earlier = by_name.get(message.name) or by_id.get(key)
            if earlier is not None:
                first, first_path = earlier
                if _layout(first) != _layout(message):
                    raise DbcError(
                        path,
                        f"message {message.name} ({_format_id(message)}) clashes with "
                        f"{first.name} ({_format_id(first)}) from {first_path}",
                    )
                continue
            by_name[message.name] = by_id[key] = (message, path)
            messages.append(message)
    return Database(messages=messages, nodes=nodes, strict=True)


def _load_one(path: str, folder: Path | None) -> Database:
    """Parse one file strictly, or take its parse from ``folder``; every failure a
    :class:`DbcError`."""
    if not os.path.isfile(path):
        raise DbcError(path, "no such file")
    try:
        db = load_cached(path, _parse, folder)
    except OSError as error:
        raise DbcError(path, f"cannot read: {error.strerror or error}") from error
    except (CantoolsError, ValueError, KeyError) as error:
        problem = " ".join(str(error).split())
        raise DbcError(path, f"cannot parse: {problem}") from error
    if not isinstance(db, Database):
        raise DbcError(path, "not a CAN database")
    if not db.messages:
        raise DbcError(path, "defines no messages")
    return db


def _parse(path: str) -> Database:
    # cantools' annotation admits its other database kinds; _load_one refuses them.
    return cantools.database.load_file(path, strict=True)  # type: ignore[return-value]


def _same_file(a: PathLike, b: PathLike) -> bool:
    """Tell whether two paths name one file (so the output DBC is never loaded twice)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def _layout(message: Message) -> tuple[object, ...]:
    """Return what makes two definitions of a message interchangeable on the bus."""
    signals = tuple(
        (s.name, s.start, s.length, s.byte_order, s.is_signed, s.is_float, s.scale, s.offset)
        for s in message.signals
    )
    return (message.name, message.frame_id, message.is_extended_frame, message.length, signals)


def _format_id(message: Message) -> str:
    """Format a frame ID with its format, e.g. ``0x6A0 standard``."""
    kind = "extended" if message.is_extended_frame else "standard"
    return f"0x{message.frame_id:X} {kind}"
