"""Which form of each kernel Python calls: compiled ahead of time at install, or numba's JIT.

The package's build (``setup.py``) compiles the kernels of :data:`ENTRY_POINTS`, with the
kernels they call, into the extension module ``mu_can._aot_kernels`` with ``numba.pycc``,
from the same Python functions the JIT compiles. It imports in a fraction of a second and
needs no numba; the JIT compiles for a minute on the first start after an install and
imports numba (and SciPy, when installed) on every start. A kernel called from Python
(:class:`~mu_can.lazy_numba.LazyKernel`) runs the extension's function when
:func:`aot_function` has one for it, else its numba dispatcher.

The extension is used only if it was built from the kernel sources beside it
(:func:`sources_hash`): a development tree whose kernels were edited since the last
``pip install -e .`` runs them through the JIT, never the stale build.
``MU_CAN_KERNELS=jit`` forces the JIT, ``aot`` the extension (an error if it is missing or
stale), ``auto`` (the default) takes the extension when it is usable.
"""

from __future__ import annotations

import hashlib
import importlib
import logging
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

_log = logging.getLogger(__name__)

EXTENSION = "mu_can._aot_kernels"
"""The extension module the build writes."""

MODE_VARIABLE = "MU_CAN_KERNELS"
MODES = ("auto", "aot", "jit")

HASH_FUNCTION = "sources_hash"
"""The extension's function returning :func:`sources_hash` of the sources it was built from."""

SOURCES = ("decoding", "errors.py", "estimator", "filters", "limits.py", "table_text.py",
           "vehicle")
"""The subpackages and modules of mu_can the kernels are compiled from, constants included:
the build checks that the entry points import nothing else of mu_can (but this module and
:mod:`mu_can.lazy_numba`)."""

Arg = str | tuple[str, int] | tuple[str, int, bool]
"""A scalar's numba type; an array's ``(dtype, ndim)``, C-contiguous, read-only if flagged."""

_F1, _F2, _F3 = ("float64", 1), ("float64", 2), ("float64", 3)
_I1, _B1 = ("int64", 1), ("bool", 1)
_READ_ONLY_F1 = ("float64", 1, True)
_REDRAW: tuple[str, tuple[Arg, ...]] = ("int64", (_F1, _F2, _F2, "float64", _F2))

# the step's buffers after its time and inputs: the estimator's (from the excitation
# reference to the levels: those of the excitation, the floor and the levels), then the
# filter's kernel_state, then the learnt stiffness factors' buffer, the gated points and
# the shape's reach
_STEP_STATE: tuple[Arg, ...] = (
    _F1, _F1, _F2, _F1, _F1, _F1, _F1, _F1, _F1, _F2, _F2, _F2, _F1, _F2, _F1, _F1, _F1, _F2,
    _F1, _F1, _F1, _F2, _F2, _F1, _F1, _F1,
    "int64", "float64", _F1, _F2, _F2, _F2, _F1, _F2, _B1, _F2, _F2, _F2, _F3, _F2, _F2, _F2,
    _F2, _F3, _F1, _F2, _F1,
)

ENTRY_POINTS: Mapping[str, tuple[str, tuple[Arg, ...]]] = {
    # the step: time and inputs, then its buffers
    "mu_can.estimator.step.estimate_step": (
        "Tuple((int64, float64, float64, int64, int64))", ("float64", _F1, *_STEP_STATE),
    ),
    # replay's runs of steps: from where, the steps' times and inputs, v_y's index, what the
    # run carries and returns, the steps' statuses, log-likelihoods and rows, the step's
    # buffers; then the two forms' runs mixed
    "mu_can.estimator.step_runs.estimate_steps": (
        "int64", ("int64", _F1, _F2, "int64", _I1, _F1, _I1, _F1, _F2, *_STEP_STATE),
    ),
    "mu_can.estimator.multiple_model.combine_forms": (
        "none", ("float64", "float64", "float64", _F1, _I1, _F1, _F2, _I1, _F1, _F2, _I1, _F2),
    ),
    # the daemon's step after the compiled one: its status bits, then the forms' evidence
    # from their statuses and log-likelihoods, and their mixture (the forms' mu are read-only)
    "mu_can.estimator.step_runs.settle_status": ("int64", ("int64", "boolean")),
    "mu_can.estimator.multiple_model.weigh_forms": (
        "int64", ("float64", "float64", "float64", _F1, "int64", "float64", "int64", "float64"),
    ),
    "mu_can.estimator.multiple_model.mix_forms": (
        "none", ("float64", _READ_ONLY_F1, _F1, _F1, _READ_ONLY_F1, _F1, _F1, _F1, _F1, _F1),
    ),
    # the estimator's construction: the static load split and the prior's levels
    "mu_can.vehicle.kernels.vertical_loads": (
        "UniTuple(float64, 4)", (_F1, "float64", "float64"),
    ),
    "mu_can.estimator.levels.write_levels": ("none", (_F1, _F1, _F1, "float64", _F2, _F1)),
    "mu_can.decoding.compiled_fields.store_fields": (
        "int64", (("uint8", 1), ("uint64", 2), _F2, _I1, _F1, _I1, "int64"),
    ),
    "mu_can.decoding.decoder._fresh_inputs": ("int64", ("int64", _F1, _I1, _I1, _B1, _F1)),
    # replay's decoding of a run of frames, with the inputs of the steps due between them
    "mu_can.decoding.frame_runs.decode_frames": (
        "int64", ("int64", _I1, _I1, ("uint8", 1), _I1, _I1, ("int64", 2), ("uint8", 2),
                  ("int64", 2), ("uint64", 2), _F2, _I1, _F1, _I1, _I1, _I1, _I1, _I1, _F2,
                  _I1, _I1),
    ),
    # the candump reader's scan of a chunk's bytes for the lines of the wanted IDs
    "mu_can.decoding.candump_kernel.scan_sparse_chunk": (
        "int64", (("uint8", 1, True), ("int64", 2), ("bool", 2), ("int64", 2), ("uint8", 1),
                  _I1),
    ),
    # replay's estimate table: a run of steps' times, statuses and rows into text and row ends
    "mu_can.table_text.format_rows": ("int64", (_I1, _I1, _F2, ("uint8", 1), _I1)),
    # a filter's construction, and discard_learnt's restart
    "mu_can.filters.extended.extended_redraw": _REDRAW,
    "mu_can.filters._sigma_points.redraw_sigma_points": _REDRAW,
    "mu_can.filters.compiled.redraw": ("int64", ("int64", "float64", _F1, _F2, _F2, _F2)),
}
"""The kernels Python calls on the daemon's, replay's and demo's paths, by
``module.function``: their return type and the types of their callers' arguments. Any other
kernel called from Python (a filter's own ``predict``, the observability analyses') runs
through the JIT."""


def numba_signature(qualified: str) -> str:
    """The signature of the entry point ``module.function`` in numba's notation."""
    result, args = ENTRY_POINTS[qualified]

    def render(arg: Arg) -> str:
        if isinstance(arg, str):
            return arg
        dtype = "boolean" if arg[0] == "bool" else arg[0]
        if len(arg) == 3 and arg[2]:
            return f"Array({dtype}, {arg[1]}, 'C', readonly=True)"
        return f"{dtype}[{', '.join([':'] * (arg[1] - 1) + ['::1'])}]"

    return f"{result}({', '.join(render(arg) for arg in args)})"


def matches(qualified: str, args: tuple[Any, ...]) -> bool:
    """True if ``args`` are arrays of the dtype, dimensions and layout the entry point
    ``module.function`` was compiled for, where it takes arrays: the extension reads them
    without checking (numba's JIT would compile another specialisation)."""
    import numpy as np

    specs = ENTRY_POINTS[qualified][1]
    if len(args) != len(specs):
        return False
    for spec, arg in zip(specs, args, strict=True):
        if isinstance(spec, str):
            if isinstance(arg, np.ndarray):
                return False
        elif not (isinstance(arg, np.ndarray) and arg.dtype == spec[0] and arg.ndim == spec[1]
                  and arg.flags.c_contiguous):
            return False
    return True


def export_name(qualified: str) -> str:
    """The extension's name for the kernel ``module.function`` of :data:`ENTRY_POINTS`."""
    return qualified.replace(".", "_")


def sources_hash(root: Path | None = None) -> int:
    """A 60-bit hash of every source of :data:`SOURCES` in the package at ``root`` (this
    one's by default), by path and content, and of :data:`ENTRY_POINTS`: what the kernels
    were compiled from."""
    root = Path(__file__).parent if root is None else root
    digest = hashlib.sha256(repr(sorted(ENTRY_POINTS.items())).encode())
    for source in SOURCES:
        paths = [root / source] if source.endswith(".py") else (root / source).rglob("*.py")
        for path in sorted(paths):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(b"\0")
            digest.update(path.read_bytes())
            digest.update(b"\0")
    return int(digest.hexdigest()[:15], 16)


def kernel_mode(environ: Mapping[str, str] | None = None) -> str:
    """The mode :data:`MODE_VARIABLE` asks for (``auto`` when unset)."""
    environ = os.environ if environ is None else environ
    mode = environ.get(MODE_VARIABLE, "auto").strip().lower() or "auto"
    if mode not in MODES:
        raise ValueError(f"{MODE_VARIABLE}={mode!r}: expected one of {', '.join(MODES)}")
    return mode


def load_extension(mode: str) -> Any | None:
    """The extension module if ``mode`` allows it and it matches the sources, else None
    (``aot`` raises instead)."""
    if mode == "jit":
        return None
    try:
        extension = importlib.import_module(EXTENSION)
    except ImportError as error:
        if mode == "aot":
            raise ImportError(f"{MODE_VARIABLE}=aot, but {EXTENSION} is not built") from error
        return None
    if getattr(extension, HASH_FUNCTION)() != sources_hash():
        if mode == "aot":
            raise ImportError(f"{MODE_VARIABLE}=aot, but {EXTENSION} was built from other "
                              "kernel sources: reinstall the package to rebuild it")
        _log.info("the kernel sources changed since %s was built: compiling them with numba",
                  EXTENSION)
        return None
    return extension


_extension: list[Any] = []  # the loaded extension or None, once resolved


def aot_function(qualified: str) -> Callable[..., Any] | None:
    """The extension's compiled ``module.function``, or None where the JIT runs it."""
    if not _extension:
        _extension.append(load_extension(kernel_mode()))
    extension = _extension[0]
    if extension is None or qualified not in ENTRY_POINTS:
        return None
    function: Callable[..., Any] = getattr(extension, export_name(qualified))
    return function


def checked_aot_function(qualified: str, fallback: Callable[..., Any]
                         ) -> Callable[..., Any] | None:
    """:func:`aot_function`, checking each call's arrays (:func:`matches`) and running
    ``fallback`` (the JIT) on any other; None where the JIT runs the kernel anyway."""
    function = aot_function(qualified)
    if function is None:
        return None

    def call(*args: Any) -> Any:
        if matches(qualified, args):
            return function(*args)
        return fallback(*args)

    return call


def uses_aot(qualified: str) -> bool:
    """True if a call of the kernel ``module.function`` runs the extension's function."""
    return aot_function(qualified) is not None


def active_path() -> str:
    """``aot`` if the kernels of :data:`ENTRY_POINTS` run the extension's functions, else
    ``jit`` (for reports)."""
    return "aot" if uses_aot(next(iter(ENTRY_POINTS))) else "jit"
