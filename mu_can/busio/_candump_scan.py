"""The frames of a chunk where wanted IDs are few, found and decoded by one compiled call.

:func:`~mu_can.decoding.candump_kernel.scan_sparse_chunk` searches the chunk's bytes for the
`` ID#`` of the wanted IDs and decodes the lines found; this module turns its rows into
``Frame`` tuples. Where the kernel cannot prove the Python path's answer (odd lines, a
non-ASCII character), it says so and the caller runs that path (``decode_sparse_chunk``),
so that both give the same frames and counts.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mu_can.busio._candump_lines import IdCache
from mu_can.busio.frames import FrameBatch, FrameKey
from mu_can.decoding.candump_kernel import (
    CASE,
    CHANNEL_START,
    CHANNEL_STOP,
    DATA_START,
    DATA_STOP,
    INFO_SIZE,
    KEY,
    N_LINES,
    NEW_CASE,
    ROW_COLUMNS,
    SAME_CHANNEL,
    T_NS,
    scan_sparse_chunk,
)

# The case patterns an ID text can have: one bit a digit, up to 8 digits.
_CASES = 1 << 8


class CompiledSparseScan:
    """The compiled search and decoding of the chunks of one reader, for its wanted IDs.

    Parameters
    ----------
    wanted
        The reader's wanted IDs (up to a few dozen: each found ID is looked up among them).
    """

    def __init__(self, wanted: frozenset[FrameKey]) -> None:
        keys = sorted(wanted)
        self._keys = tuple(keys)
        self._empty = FrameBatch(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64),
                                 self._keys, np.zeros(0, dtype=np.uint8),
                                 np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), "")
        self._wanted = np.array(keys, dtype=np.int64).reshape(len(keys), 2)
        self._ids = self._wanted[:, 0].copy()
        self._extended = self._wanted[:, 1].astype(bool)
        self._rows = np.zeros((0, ROW_COLUMNS), dtype=np.int64)
        self._blob = np.zeros(0, dtype=np.uint8)
        self._info = np.zeros(INFO_SIZE, dtype=np.int64)
        self._known = np.zeros((len(keys), _CASES), dtype=bool)
        # the reader's own arrays, of the types the kernel was built for
        self._scan = scan_sparse_chunk.unchecked

    def decode(
        self, text: str, ids: IdCache, resolve: Callable[[str], object]
    ) -> tuple[FrameBatch, int] | None:
        """The frames of the whole lines ``text`` as ``decode_sparse_chunk`` gives them, and
        the number of lines; None where the kernel cannot tell. The lines not found are
        unused.

        ``ids`` gets the texts of the IDs found, through ``resolve``, as the Python path
        fills it.
        """
        try:
            raw = text.encode("ascii")
        except UnicodeEncodeError:
            return None  # a byte the reader replaced: the Python path keeps the replacement
        # a found line takes 13 bytes at the least: "(0.0) c 000#\n"
        if self._rows.shape[0] < len(raw) // 13 + 1:
            self._rows = np.zeros((len(raw) // 13 + 1, ROW_COLUMNS), dtype=np.int64)
            self._blob = np.zeros(8 * self._rows.shape[0], dtype=np.uint8)
        info = self._info
        info.fill(0)
        n = int(self._scan(np.frombuffer(raw, dtype=np.uint8), self._wanted, self._known,
                           self._rows, self._blob, info))
        if n < 0:
            return None
        n_lines = int(info[N_LINES])
        if n == 0:
            return self._empty, n_lines
        found = self._rows[:n]
        keys = found[:, KEY]
        if info[NEW_CASE]:
            self._cache_id_texts(keys, found[:, CASE], ids, resolve)
        if info[SAME_CHANNEL]:
            channels: str | list[str] = raw[found[0, CHANNEL_START] : found[0, CHANNEL_STOP]
                                            ].decode()
        else:
            channels = list(map(bytes.decode, map(raw.__getitem__, map(
                slice, found[:, CHANNEL_START].tolist(), found[:, CHANNEL_STOP].tolist()))))
        # copies: the buffers are the next chunk's
        batch = FrameBatch(found[:, T_NS].copy(), keys.copy(), self._keys,
                           self._blob[: found[-1, DATA_STOP]].copy(), found[:, DATA_START].copy(),
                           found[:, DATA_STOP].copy(), channels)
        return batch, n_lines

    def _cache_id_texts(
        self, keys: np.ndarray, cases: np.ndarray, ids: IdCache,
        resolve: Callable[[str], object],
    ) -> None:
        """Resolve each distinct ID text found that ``ids`` lacks: the cache holds a bounded
        number of texts, and which it holds decides how later odd lines are counted."""
        for variant in np.unique(keys * _CASES + cases).tolist():
            key, case = divmod(variant, _CASES)
            self._known[key, case] = True
            can_id = int(self._ids[key])
            id_text = f"{can_id:08X}" if self._extended[key] else f"{can_id:03X}"
            id_text = "".join(c.lower() if case >> i & 1 else c for i, c in enumerate(id_text))
            if id_text not in ids:
                resolve(id_text)
