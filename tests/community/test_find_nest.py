"""`find_nest` (issue 21, item 4): the same nest as the definition, at a cost set by the obstacles
near the centre, not by the terrain's area."""

from __future__ import annotations

import math
import time
import tracemalloc

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from colony.community.model import find_nest
from colony.terrain import Terrain
from tests.terrain._random_terrain import random_terrain


def nest_by_definition(terrain: Terrain, clearance: float) -> tuple[float, float] | None:
    """The definition, by brute force: the lattice of spacing c / 2 centred on the terrain's
    centre, in order of distance (ties by i, then j), the first point inside ``[c, W - c] x [c,
    H - c]``, outside every obstacle, whose closed disc of radius c meets no edge (shapely);
    halve c (7 tries) when none has it."""
    cx, cy = terrain.width / 2, terrain.height / 2
    c = float(clearance)
    for _ in range(7):
        step = c / 2
        nx, ny = int(terrain.width / 2 // step), int(terrain.height / 2 // step)
        i, j = (a.ravel() for a in np.mgrid[-nx : nx + 1, -ny : ny + 1])
        order = np.lexsort((j, i, i * i + j * j))
        x, y = cx + i[order] * step, cy + j[order] * step
        ok = (c <= x) & (x <= terrain.width - c) & (c <= y) & (y <= terrain.height - c)
        points = shapely.points(x, y)
        for poly in terrain.obstacles:
            ok &= ~shapely.contains_xy(poly, x, y)
            ok &= shapely.distance(poly.exterior, points) > c
        if ok.any():
            k = int(np.argmax(ok))
            return (float(x[k]), float(y[k]))
        c /= 2
    return None


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    clearance=st.sampled_from([0.7, 1.5, 3.0, 6.0]),
    cells=st.integers(2, 8),
)
def test_the_nest_is_the_definitions(seed, clearance, cells):
    terrain = random_terrain(seed, width=60.0, height=40.0, cells=cells)
    assert find_nest(terrain, clearance) == nest_by_definition(terrain, clearance)


def test_a_centre_inside_a_big_obstacle_and_halving():
    # A disc over the centre: the nest is found outside it; a terrain with no room at all for
    # the first clearance makes the search halve it.
    disc = Point(30, 20).buffer(12, quad_segs=16)
    terrain = Terrain.from_polygons([Polygon(disc.exterior.coords)], 60.0, 40.0)
    for c in (1.0, 2.5, 7.0):
        assert find_nest(terrain, c) == nest_by_definition(terrain, c)
    ring = [(0.5, 0.5), (59.5, 0.5), (59.5, 39.5), (0.5, 39.5)]
    tight = Terrain.from_polygons([ring], 60.0, 40.0)  # no free point farther than 0.5
    for c in (30.0,):
        assert find_nest(tight, c) == nest_by_definition(tight, c)


def test_the_search_cost_does_not_grow_with_the_area():
    # width = height = 1e6 (the schema allows 1e7): the old lattice over the whole terrain asked
    # for 1e10 points (a MemoryError). Obstacles over the centre make it search a little.
    side = 1e6
    centre = Point(side / 2, side / 2)
    big = Polygon(centre.buffer(400.0, quad_segs=8).exterior.coords)
    small = [
        Polygon(Point(side / 2 + dx, side / 2 + dy).buffer(30.0, quad_segs=4).exterior.coords)
        for dx, dy in ((700, 0), (-650, 80), (0, 900))
    ]
    terrain = Terrain.from_polygons([big, *small], side, side)
    # The grid and its tables are the terrain's, built once for every query of a run (their
    # tile count is capped); build them first so that only the search is measured.
    terrain.contains((1.0, 1.0)), terrain.edges_in_circle((1.0, 1.0), 20.0)
    tracemalloc.start()
    start = time.perf_counter()
    nest = find_nest(terrain, 20.0)
    took = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert nest is not None
    p = Point(nest)
    assert all(not o.contains(p) and o.exterior.distance(p) > 20.0 for o in terrain.obstacles)
    assert math.dist(nest, (side / 2, side / 2)) == pytest.approx(420.0, abs=10.0)
    assert peak < 50e6, peak
    assert took < 5.0, took


def test_an_empty_huge_terrain_takes_its_centre():
    terrain = Terrain.from_polygons([], 1e7, 1e7)
    assert find_nest(terrain, 5.0) == (5e6, 5e6)
    assert np.isfinite(find_nest(terrain, 5.0)).all()
