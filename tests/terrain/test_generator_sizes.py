"""The generator at the sizes the schema allows (issue 21, item 4): memory bounded by blocks,
the same circles as the whole table gives."""

from __future__ import annotations

import tracemalloc
from unittest.mock import patch

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from colony.terrain import generator
from colony.terrain.generator import first_acceptable


def first_by_definition(candidates, radius, circles, required, width, height) -> int:
    """The first candidate centre inside the bounds keeping every required gap, one by one."""
    for k, (x, y) in enumerate(candidates.tolist()):
        if not (0.0 <= x <= width and 0.0 <= y <= height):
            continue
        gaps = np.hypot(circles[:, 0] - x, circles[:, 1] - y) - radius - circles[:, 2]
        if (gaps >= required).all():
            return k
    return -1


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), tries=st.integers(1, 40), m=st.integers(0, 30))
def test_blocks_give_the_first_acceptable_candidate(seed, tries, m):
    rng = np.random.default_rng(seed)
    circles = np.column_stack([rng.uniform(0, 100, (m, 2)), rng.uniform(1, 8, m)])
    required = rng.choice([0.0, 2.0, -np.inf], m)
    candidates = rng.uniform(-5, 105, (tries, 2))
    expected = first_by_definition(candidates, 3.0, circles, required, 100.0, 100.0)
    for block in (1, 7, 1 << 18):
        with patch.object(generator, "_GAP_TABLE", block):
            assert first_acceptable(candidates, 3.0, circles, required, 100.0, 100.0) == expected


def test_many_tries_and_circles_stay_small_in_memory():
    # placement_tries = 20000 against 2000 circles: the whole table is 40 million gaps (> 600 MB).
    rng = np.random.default_rng(1)
    circles = np.column_stack([rng.uniform(0, 1e4, (2000, 2)), np.full(2000, 400.0)])
    candidates = rng.uniform(0, 1e4, (20_000, 2))
    tracemalloc.start()
    found = first_acceptable(candidates, 300.0, circles, np.full(2000, 20.0), 1e4, 1e4)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert found == -1  # the terrain is full: every candidate is tried
    assert peak < 60e6, peak
