"""CAN input side: DBC loading, signal bindings, unit conversion, E2E checks and decoding.

cantools stays behind this package: callers see :class:`SignalDecoder`, the plain
:class:`Layout` of the DBC files and plain numbers.
The names below are imported at their first use, so that importing a light submodule (the
command line reads :mod:`mu_can.decoding.errors`) does not load cantools and numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mu_can.decoding.bindings import CONFIG_KEYS, REFERENCE_BINDINGS, SignalBinding
    from mu_can.decoding.database import load_database
    from mu_can.decoding.dbc_files import OUTPUT_DBC, REFERENCE_DBC
    from mu_can.decoding.decoder import (
        COUNT_NAMES,
        REJECT_REASONS,
        ResolvedBinding,
        SignalDecoder,
        stale_signals,
    )
    from mu_can.decoding.e2e import E2EConfig, E2EProfile, E2ESettings
    from mu_can.decoding.errors import (
        BindingError,
        CanLayerError,
        DbcError,
        E2EConfigError,
        UnitError,
    )
    from mu_can.decoding.layout import Layout
    from mu_can.decoding.layout_cache import load_layout

_EXPORTS = {
    **dict.fromkeys(("CONFIG_KEYS", "REFERENCE_BINDINGS", "SignalBinding"),
                    "mu_can.decoding.bindings"),
    "load_database": "mu_can.decoding.database",
    **dict.fromkeys(("OUTPUT_DBC", "REFERENCE_DBC"), "mu_can.decoding.dbc_files"),
    "Layout": "mu_can.decoding.layout",
    "load_layout": "mu_can.decoding.layout_cache",
    **dict.fromkeys(("COUNT_NAMES", "REJECT_REASONS", "ResolvedBinding", "SignalDecoder",
                     "stale_signals"), "mu_can.decoding.decoder"),
    **dict.fromkeys(("E2EConfig", "E2EProfile", "E2ESettings"), "mu_can.decoding.e2e"),
    **dict.fromkeys(("BindingError", "CanLayerError", "DbcError", "E2EConfigError", "UnitError"),
                    "mu_can.decoding.errors"),
}

__all__ = [
    "COUNT_NAMES",
    "CONFIG_KEYS",
    "OUTPUT_DBC",
    "REFERENCE_BINDINGS",
    "REFERENCE_DBC",
    "REJECT_REASONS",
    "BindingError",
    "CanLayerError",
    "DbcError",
    "E2EConfig",
    "E2EConfigError",
    "E2EProfile",
    "E2ESettings",
    "Layout",
    "ResolvedBinding",
    "SignalBinding",
    "SignalDecoder",
    "UnitError",
    "load_database",
    "load_layout",
    "stale_signals",
]


def __getattr__(name: str) -> object:
    """Import the export ``name`` from its module (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
