"""Key sentinels and table layout shared by the scan kernels and their NumPy path (private).

Kept apart from :mod:`depthnav.perception._scan_kernels` so that the tables, the NumPy
reference and the NumPy kernels (:mod:`depthnav.perception._scan_numpy`) never import numba.
Every pixel is reduced to one float32 *key*: its range when it is an obstacle within
[range_min, range_max], else one of the sentinels below, ordered so that a plain minimum
gives REP 117's priority: a finite range beats "too close" (-Inf) beats "only floor / far"
(+Inf) beats "no data" (NaN).
"""

from __future__ import annotations

import numpy as np

KEY_CLOSE = np.float32(1.0e36)
KEY_FAR = np.float32(2.0e36)
KEY_NONE = np.float32(3.0e36)
KEY_NONE_BITS = np.uint32(KEY_NONE.view(np.uint32))  # the same key as an unsigned integer

#: a flush pair packs (column << PAIR_SHIFT) | bin into one uint32 (one load, not two)
PAIR_SHIFT = 17
PAIR_BIN_MASK = (1 << PAIR_SHIFT) - 1

#: a run end packs (column << RUN_COL_SHIFT) | (keep << RUN_KEEP_SHIFT)
#: | (second bin << RUN_SPAN_SHIFT) | first bin into one uint32: the column's minimum goes
#: to the first bin and, when its bit is set, to the next one too; then the column
#: restarts, unless ``keep`` is set (a run over more than two bins hands its minimum over
#: in several entries); a run whose pixels cover no bin names the guard bin (``n_bins``)
RUN_COL_SHIFT = 19
RUN_KEEP_SHIFT = 18
RUN_SPAN_SHIFT = 17
RUN_BIN_MASK = (1 << RUN_SPAN_SHIFT) - 1

#: a +Inf depth ("too far") is taken at this depth (m): its ray saw nothing up to range_max
FAR_DEPTH_M = np.float32(1.0e6)


def expand_counts(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``counts[i]`` entries per item -> ``(owner, rank)``, one element per entry: the item
    it belongs to and its place among that item's entries (0, 1, ...), both int64."""
    counts = np.asarray(counts, dtype=np.int64)
    owner = np.repeat(np.arange(counts.size, dtype=np.int64), counts)
    rank = np.arange(owner.size, dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, rank


def csr_ptr(row: np.ndarray, n_rows: int) -> np.ndarray:
    """Row pointers (``n_rows + 2`` of them) of entries sorted by their ``row`` in
    ``[0, n_rows]``: the entries of row ``i`` are ``ptr[i] .. ptr[i + 1] - 1``."""
    return np.concatenate(([0], np.cumsum(np.bincount(row, minlength=n_rows + 1))))
