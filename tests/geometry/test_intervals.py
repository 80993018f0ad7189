"""Sorted interval sets on [0, 1] (`colony.geometry.intervals`)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from colony.geometry import intervals as iv

interval = st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)).map(lambda t: (min(t), max(t)))
interval_lists = st.lists(interval, max_size=12)


def brute_covered(items: list[tuple[float, float]], t: float) -> bool:
    return any(lo <= t <= hi for lo, hi in items)


def test_union_joins_overlapping_and_touching():
    s = iv.union(iv.empty(), 0.2, 0.4)
    s = iv.union(s, 0.6, 0.8)
    np.testing.assert_array_equal(s, [[0.2, 0.4], [0.6, 0.8]])
    s = iv.union(s, 0.4 + iv.TOL / 2, 0.5)  # touching within the tolerance: joined
    np.testing.assert_array_equal(s, [[0.2, 0.5], [0.6, 0.8]])
    s = iv.union(s, 0.45, 0.65)
    np.testing.assert_array_equal(s, [[0.2, 0.8]])
    assert not iv.is_full(s)
    s = iv.union(s, 0.0, 1.0)
    assert iv.is_full(s)


def test_complement_covers_contains():
    s = np.array([[0.1, 0.3], [0.5, 0.7]])
    np.testing.assert_array_equal(iv.complement(s), [[0.0, 0.1], [0.3, 0.5], [0.7, 1.0]])
    assert iv.covers(s, 0.15, 0.25) and not iv.covers(s, 0.25, 0.55)
    assert iv.contains(s, [0.0, 0.1, 0.2, 0.4, 0.7, 0.9]).tolist() == [
        False,
        True,
        True,
        False,
        True,
        False,
    ]
    assert abs(iv.length(s) - 0.4) < 1e-12
    assert iv.complement(np.array([[0.0, 1.0]])).shape == (0, 2)


def test_ends_survive_bit_for_bit():
    lo, hi = 0.1 + 1e-17, 0.3000000000000001
    s = iv.union(iv.empty(), lo, hi)
    s = iv.union(s, 0.2, 0.25)
    assert s[0, 0] == lo and s[0, 1] == hi
    assert iv.insert(((lo, hi),), 0.2, 0.25) == ((lo, hi),)


@settings(max_examples=200, deadline=None)
@given(items=interval_lists, probes=st.lists(st.floats(0.0, 1.0), max_size=20))
def test_normalize_is_a_canonical_union(items, probes):
    s = iv.normalize(items)
    assert np.all(s[:, 1] >= s[:, 0])
    assert np.all(s[1:, 0] > s[:-1, 1] + iv.TOL)
    for t in probes:
        if brute_covered(items, t):
            assert iv.contains(s, t)
    # Any point of the result is covered by the input, up to joined gaps of at most TOL.
    for lo, hi in s.tolist():
        assert brute_covered(items, lo) and brute_covered(items, hi)
    # Order independence.
    rev = iv.normalize(items[::-1])
    np.testing.assert_array_equal(s, rev)


@settings(max_examples=200, deadline=None)
@given(a=interval_lists, b=interval_lists)
def test_union_sets_commutative_idempotent(a, b):
    sa, sb = iv.normalize(a), iv.normalize(b)
    ab = iv.union_sets(sa, sb)
    np.testing.assert_array_equal(ab, iv.union_sets(sb, sa))
    np.testing.assert_array_equal(iv.union_sets(ab, sa), ab)
    np.testing.assert_array_equal(ab, iv.normalize(a + b))


@settings(max_examples=300, deadline=None)
@given(items=interval_lists, new=interval)
def test_insert_matches_numpy_union(items, new):
    base = iv.as_pairs(iv.normalize(items))
    got = iv.insert(base, *new)
    want = iv.as_pairs(iv.union(iv.as_array(base), *new))
    assert got == want
