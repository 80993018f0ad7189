"""The coverage tracker remembers the rows it united compactly (issue 21 item 7).

A forager without a memory (bug2, omniscient) gives the tracker a row per step of its track: each
distinct row it keeps (so as not to unite it twice) cost a tuple of five floats; kept as its 40
bytes it costs about half. A repeated row (``-0.0`` for ``0.0`` too) is still skipped:
the value is that of the rows given once (shapely's union is the oracle).
"""

from __future__ import annotations

import gc
import tracemalloc

import numpy as np
import shapely

from colony.community.metrics import CoverageTracker
from colony.terrain import Terrain


def _rows(n: int, rng: np.random.Generator) -> np.ndarray:
    a = rng.uniform(40.0, 160.0, (n, 2))
    b = a + rng.uniform(-3.0, 3.0, (n, 2))
    return np.concatenate([a, b, np.full((n, 1), 2.0)], axis=1)


def test_a_distinct_row_costs_well_under_a_tuple_of_floats():
    terrain = Terrain.from_polygons([], 200.0, 200.0)
    tracker = CoverageTracker(terrain)
    tracker.add(np.array([[0.0, 100.0, 200.0, 100.0, 150.0]]))  # the whole terrain, at once
    tracker.measure()
    rows = _rows(6000, np.random.default_rng(1))  # inside it: the union stays as it is
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for k in range(0, len(rows), 100):
            tracker.add(rows[k : k + 100])
        gc.collect()
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    # Its bytes (73) and a slot of the set; a tuple of five floats cost ~290 here.
    assert grown / len(rows) <= 200, grown / len(rows)


def test_repeated_rows_count_once_and_the_value_is_the_union():
    terrain = Terrain.from_polygons([[(90.0, 90.0), (110.0, 90.0), (110.0, 110.0)]], 200.0, 200.0)
    rng = np.random.default_rng(2)
    rows = _rows(40, rng)
    rows[:5, 0] = 0.0
    twice = rows.copy()
    twice[:5, 0] = -0.0  # equal to 0.0: the same row
    tracker = CoverageTracker(terrain)
    tracker.add(rows)
    tracker.add(twice)
    tracker.measure()
    once = CoverageTracker(terrain)
    once.add(rows)
    once.measure()
    assert tracker.value == once.value
    pieces = [shapely.LineString([r[:2], r[2:4]]).buffer(r[4]) for r in rows]
    explored = shapely.union_all(pieces).intersection(once.free).area
    assert abs(once.value - explored / once.free_area) < 1e-3
