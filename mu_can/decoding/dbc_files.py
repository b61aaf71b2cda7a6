"""Which DBC files are loaded: the project's own, and a list of them without duplicates."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

PROJECT_DBC_DIR = Path(__file__).parents[1] / "dbc"
"""The project's own DBC files: ``dbc/`` at the top of the source tree, shipped inside the
package through the link ``mu_can/dbc``."""

OUTPUT_DBC = PROJECT_DBC_DIR / "mu_can_output.dbc"
"""mu_can's output messages; always part of the loaded database."""

REFERENCE_DBC = PROJECT_DBC_DIR / "reference_vehicle.dbc"
"""The reference vehicle of the default configuration."""

PathLike = str | os.PathLike[str]


def files_to_load(paths: PathLike | Sequence[PathLike]) -> list[str]:
    """:data:`OUTPUT_DBC`, then ``paths`` (one or a sequence), each file once, in order."""
    listed = [paths] if isinstance(paths, str | os.PathLike) else list(paths)
    files: list[str] = []
    for path in [OUTPUT_DBC, *listed]:
        if not any(_same_file(path, seen) for seen in files):
            files.append(os.fspath(path))
    return files


def _same_file(a: PathLike, b: PathLike) -> bool:
    """Tell whether two paths name one file (so the output DBC is never loaded twice)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)
