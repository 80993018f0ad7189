"""Compressed sparse rows (CSR): ragged lists as two flat arrays, and their vectorised gathers.

A CSR table of ``n`` rows is ``offsets`` (``n + 1`` int64, non-decreasing, ``offsets[0] == 0``)
and ``values``: row ``i`` is ``values[offsets[i]:offsets[i + 1]]``. The grid stores its
tile -> edges lists this way, and the many-query functions return their ragged results so,
because a Python list of arrays costs an object per row and cannot be gathered without a loop.
"""

from __future__ import annotations

import numpy as np

__all__ = ["expand_ranges", "gather_rows", "offsets_from_owners"]


def expand_ranges(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate the integer ranges ``starts[i] : starts[i] + counts[i]``.

    Args:
        starts: ``(k,)`` first value of each range.
        counts: ``(k,)`` non-negative length of each range.

    Returns:
        ``(owner, values)``: for every produced value, the index ``i`` of its range, and the value
        itself; ranges appear in order, each ascending.
    """
    starts = np.asarray(starts, dtype=np.int64)
    counts = np.asarray(counts, dtype=np.int64)
    # Array methods rather than the np.* wrappers: the same operations, without a microsecond
    # of Python dispatch each (this runs several times in every vectorised query).
    owner = np.arange(counts.shape[0], dtype=np.int64).repeat(counts)
    first = counts.cumsum() - counts
    values = np.arange(owner.shape[0], dtype=np.int64) + (starts - first).repeat(counts)
    return owner, values


def gather_rows(
    offsets: np.ndarray, values: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gather the entries of several CSR rows at once.

    Args:
        offsets: ``(n + 1,)`` CSR offsets.
        values: CSR values.
        rows: ``(k,)`` row indices to gather (repeats allowed).

    Returns:
        ``(owner, position, value)``: for every gathered entry, the index into ``rows`` it came
        from, its position in ``values`` (to look up per-entry side data), and the value.
    """
    rows = np.asarray(rows, dtype=np.int64)
    starts = offsets[rows]
    counts = offsets[rows + 1] - starts
    owner, position = expand_ranges(starts, counts)
    return owner, position, values[position]


def offsets_from_owners(owner: np.ndarray, n: int) -> np.ndarray:
    """CSR offsets for entries already sorted by their row.

    Args:
        owner: ``(e,)`` sorted row index of each entry.
        n: Number of rows.

    Returns:
        ``(n + 1,)`` int64 offsets.
    """
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner, minlength=n), out=offsets[1:])
    return offsets
