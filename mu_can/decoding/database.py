"""Load the vehicle's DBC files and mu_can's output DBC into one cantools database."""

from __future__ import annotations

import os
from collections.abc import Sequence

import cantools
from cantools.database.can import Database, Message, Node, Signal
from cantools.errors import Error as CantoolsError

from mu_can.decoding.dbc_files import OUTPUT_DBC, REFERENCE_DBC, PathLike, files_to_load
from mu_can.decoding.errors import DbcError
from mu_can.decoding.layout import Layout, MessageLayout, SignalLayout

__all__ = ["OUTPUT_DBC", "REFERENCE_DBC", "database_layout", "load_database", "message_layout"]

def load_database(paths: PathLike | Sequence[PathLike]) -> Database:
    """Load one or more DBC files, plus :data:`OUTPUT_DBC`, into one database.

    Each file is parsed strictly (overlapping signals, signals beyond the frame are errors).
    A message defined in two files must be identical in both (a vehicle DBC that already
    carries mu_can's output messages is fine); any other clash of name or frame ID is an error,
    since two senders on one ID break the bus.

    Parameters
    ----------
    paths
        A DBC path or a sequence of them (any format cantools reads, by extension).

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
    files = files_to_load(paths)

    messages: list[Message] = []
    nodes: list[Node] = []
    by_name: dict[str, tuple[Message, str]] = {}
    by_id: dict[tuple[int, bool], tuple[Message, str]] = {}
    for path in files:
        db = _load_one(path)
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


def _load_one(path: str) -> Database:
    """Parse one file strictly; every failure a :class:`DbcError`."""
    if not os.path.isfile(path):
        raise DbcError(path, "no such file")
    try:
        db = _parse(path)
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


def database_layout(database: Database) -> Layout:
    """The :class:`~mu_can.decoding.layout.Layout` of ``database``: what the pipeline reads."""
    return Layout(tuple(message_layout(message) for message in database.messages))


def message_layout(message: Message) -> MessageLayout:
    """One cantools message as plain data, its E2E attributes as the DBC gives them."""
    attributes = message.dbc.attributes if message.dbc is not None else {}
    profile = attributes.get("E2E_Profile")
    profile_value = None if profile is None else profile.value
    if isinstance(profile_value, int):
        # An enum attribute's value is its choice's index.
        choices = profile.definition.choices or []
        if 0 <= profile_value < len(choices):
            profile_value = choices[profile_value]
    data_id = attributes.get("E2E_DataID")
    id_list = attributes.get("E2E_DataIDList")
    return MessageLayout(
        name=message.name,
        frame_id=message.frame_id,
        is_extended_frame=message.is_extended_frame,
        length=message.length,
        is_fd=message.is_fd,
        cycle_time=message.cycle_time,
        signals=tuple(_signal_layout(signal) for signal in message.signals),
        multiplexed=message.is_multiplexed(),
        e2e_profile=profile_value,
        e2e_data_id=None if data_id is None else data_id.value,
        e2e_data_id_list=None if id_list is None else str(id_list.value),
    )


def _signal_layout(signal: Signal) -> SignalLayout:
    """One signal as plain data."""
    return SignalLayout(
        name=signal.name,
        start=signal.start,
        length=signal.length,
        byte_order=signal.byte_order,
        is_signed=signal.is_signed,
        is_float=signal.is_float,
        scale=signal.scale,
        offset=signal.offset,
        minimum=signal.minimum,
        maximum=signal.maximum,
        unit=signal.unit,
        is_multiplexer=signal.is_multiplexer,
        multiplexer_ids=None if signal.multiplexer_ids is None else tuple(signal.multiplexer_ids),
    )
