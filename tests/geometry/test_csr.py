"""CSR helpers: range expansion and row gathers."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from colony.geometry.csr import expand_ranges, gather_rows, offsets_from_owners


def test_expand_ranges_small_case():
    owner, values = expand_ranges(np.array([5, 0, 9]), np.array([2, 0, 3]))
    assert owner.tolist() == [0, 0, 2, 2, 2]
    assert values.tolist() == [5, 6, 9, 10, 11]


@given(st.lists(st.tuples(st.integers(-50, 50), st.integers(0, 6)), max_size=20))
def test_expand_ranges_matches_a_loop(ranges):
    starts = np.array([s for s, _ in ranges], dtype=np.int64)
    counts = np.array([c for _, c in ranges], dtype=np.int64)
    owner, values = expand_ranges(starts, counts)
    expected = [(i, s + j) for i, (s, c) in enumerate(ranges) for j in range(c)]
    assert list(zip(owner.tolist(), values.tolist(), strict=True)) == expected


def test_gather_rows_and_offsets():
    rows = [[3, 4], [], [7], [1, 2, 9]]
    owners = np.repeat(np.arange(4), [len(r) for r in rows])
    offsets = offsets_from_owners(owners, 4)
    values = np.array([v for r in rows for v in r])
    assert offsets.tolist() == [0, 2, 2, 3, 6]
    owner, position, value = gather_rows(offsets, values, np.array([3, 0, 1, 3]))
    assert owner.tolist() == [0, 0, 0, 1, 1, 3, 3, 3]
    assert value.tolist() == [1, 2, 9, 3, 4, 1, 2, 9]
    np.testing.assert_array_equal(values[position], value)
    # Trailing empty rows still get their offsets.
    assert offsets_from_owners(np.array([0, 0]), 3).tolist() == [0, 2, 2, 2]
