"""Sorted interval sets on ``[0, 1]``: the explored stretches along a segment.

The paper marks the explored parts of an obstacle edge with cut nodes (section 3, "POT", and
figure 8) and the parts of a candidate link that lie inside the explored area with the same
bookkeeping ("Ažuriranje povezanosti PNOD-ova", check 2). Both are sets of closed intervals of
the segment's parameter ``t`` (``0`` at its start, ``1`` at its end). This module keeps them
canonical:

- an interval set is sorted, its intervals are disjoint, and two intervals closer than ``tol``
  (a gap of at most ``tol``) are one interval: *stretches that touch are joined*;
- an end point survives a union bit for bit unless it is swallowed, so callers may recognise the
  surviving ends (the memory keeps its cut nodes' identities that way).

Two representations, one semantics:

- numpy ``(k, 2)`` float arrays, for many intervals at once (`normalize`, `union`, `union_sets`,
  `complement`, `covers`, `contains`), used for the coverage of links by capsules;
- tuples of ``(lo, hi)`` pairs with the pure-Python `insert`, for the one-or-two-interval sets of
  an edge, where numpy's per-call cost would dominate. `as_pairs` and `as_array` convert.

``normalize(concat(A, B))`` is the union of A and B whatever the order of its rows, so a union is
commutative and idempotent.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

__all__ = [
    "TOL",
    "Pairs",
    "as_array",
    "as_pairs",
    "complement",
    "contains",
    "covers",
    "empty",
    "insert",
    "is_full",
    "length",
    "normalize",
    "union",
    "union_sets",
]

TOL = 1e-9
"""Default joining tolerance in parameter units: a gap of at most this joins two intervals."""

Pairs = tuple[tuple[float, float], ...]
"""An interval set as a tuple of sorted, disjoint ``(lo, hi)`` pairs (the pure-Python form)."""


def empty() -> np.ndarray:
    """The empty interval set as a ``(0, 2)`` array."""
    return np.zeros((0, 2), dtype=np.float64)


def normalize(intervals: np.ndarray | Sequence[Sequence[float]], tol: float = TOL) -> np.ndarray:
    """Canonical form of any collection of closed intervals.

    Intervals with ``hi < lo`` are dropped (a single point ``lo == hi`` is kept). The rest are
    sorted and every run whose gaps are at most ``tol`` becomes one interval, from the run's
    smallest ``lo`` to its largest ``hi``; both are copied unchanged from the input.

    Args:
        intervals: ``(k, 2)`` rows ``(lo, hi)`` in any order.
        tol: Joining tolerance.

    Returns:
        ``(m, 2)`` sorted, disjoint intervals (a new array).
    """
    iv = np.asarray(intervals, dtype=np.float64).reshape(-1, 2)
    iv = iv[iv[:, 1] >= iv[:, 0]]
    if len(iv) <= 1:
        return iv.copy()
    iv = iv[np.lexsort((iv[:, 1], iv[:, 0]))]
    lo, hi = iv[:, 0], iv[:, 1]
    reach = np.maximum.accumulate(hi)
    starts = np.flatnonzero(np.concatenate([[True], lo[1:] > reach[:-1] + tol]))
    ends = np.concatenate([starts[1:], [len(iv)]]) - 1
    return np.stack([lo[starts], reach[ends]], axis=1)


def union(
    intervals: np.ndarray, lo: np.ndarray | float, hi: np.ndarray | float, tol: float = TOL
) -> np.ndarray:
    """Union of a canonical set with one or many new intervals ``[lo, hi]``."""
    new = np.stack(np.broadcast_arrays(np.asarray(lo, np.float64), np.asarray(hi, np.float64)), -1)
    return normalize(
        np.concatenate([np.asarray(intervals).reshape(-1, 2), new.reshape(-1, 2)]), tol
    )


def union_sets(a: np.ndarray, b: np.ndarray, tol: float = TOL) -> np.ndarray:
    """Union of two interval sets (commutative, idempotent)."""
    return normalize(
        np.concatenate([np.asarray(a).reshape(-1, 2), np.asarray(b).reshape(-1, 2)]), tol
    )


def complement(intervals: np.ndarray, tol: float = TOL) -> np.ndarray:
    """The uncovered parts of ``[0, 1]``: gaps longer than ``tol`` between and around the set."""
    iv = np.asarray(intervals, dtype=np.float64).reshape(-1, 2)
    lo = np.concatenate([[0.0], iv[:, 1]])
    hi = np.concatenate([iv[:, 0], [1.0]])
    keep = hi - lo > tol
    return np.stack([lo[keep], hi[keep]], axis=1)


def covers(intervals: np.ndarray, lo: float = 0.0, hi: float = 1.0, tol: float = TOL) -> bool:
    """Whether ``[lo, hi]`` lies in one interval of the set, up to ``tol`` at either end."""
    iv = np.asarray(intervals, dtype=np.float64).reshape(-1, 2)
    return bool(np.any((iv[:, 0] <= lo + tol) & (iv[:, 1] >= hi - tol)))


def is_full(intervals: np.ndarray, tol: float = TOL) -> bool:
    """Whether the set covers all of ``[0, 1]`` (up to ``tol`` at the ends)."""
    return covers(intervals, 0.0, 1.0, tol)


def contains(intervals: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Whether each parameter ``t`` lies in the (closed) set."""
    iv = np.asarray(intervals, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(t, dtype=np.float64)
    if len(iv) == 0:
        return np.zeros(t.shape, dtype=bool)
    i = np.searchsorted(iv[:, 0], t, side="right") - 1
    ok = i >= 0
    return ok & (t <= iv[np.maximum(i, 0), 1])


def length(intervals: np.ndarray) -> float:
    """Total length of the set."""
    iv = np.asarray(intervals, dtype=np.float64).reshape(-1, 2)
    return float((iv[:, 1] - iv[:, 0]).sum())


# ---------------------------------------------------------------------- pure-Python form


def insert(pairs: Pairs, lo: float, hi: float, tol: float = TOL) -> Pairs:
    """Union of a canonical pair tuple with one interval ``[lo, hi]`` (pure Python).

    Same result as ``as_pairs(union(as_array(pairs), lo, hi, tol))`` for a canonical input, in
    about a microsecond for the short sets of an edge.

    Args:
        pairs: Sorted, disjoint pairs with gaps above ``tol``.
        lo: Start of the new interval.
        hi: End of the new interval (``hi >= lo``).
        tol: Joining tolerance.

    Returns:
        The canonical union.
    """
    out: list[tuple[float, float]] = []
    placed = False
    for a, b in pairs:
        if b < lo - tol:
            out.append((a, b))
        elif a > hi + tol:
            if not placed:
                out.append((lo, hi))
                placed = True
            out.append((a, b))
        else:
            if a < lo:
                lo = a
            if b > hi:
                hi = b
    if not placed:
        out.append((lo, hi))
    return tuple(out)


def as_pairs(intervals: np.ndarray | Iterable[Sequence[float]]) -> Pairs:
    """An interval array as a tuple of ``(lo, hi)`` Python floats."""
    return tuple((float(a), float(b)) for a, b in np.asarray(intervals, np.float64).reshape(-1, 2))


def as_array(pairs: Pairs) -> np.ndarray:
    """A pair tuple as a ``(k, 2)`` array."""
    return np.asarray(pairs, dtype=np.float64).reshape(-1, 2)
