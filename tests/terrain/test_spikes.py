"""Hair-thin spikes of k-NN hulls are kept, as the paper's generator makes them (issue 17.13).

The decision and its reasons are in `colony.terrain.hull`'s docstring. These tests pin what it
means: the quickstart terrain still holds the needle (minimum clearance far below MRT) that every
map of it shows, and the collision queries are exact on it (shapely is the oracle).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely

from colony.scenario import load_scenario
from colony.terrain import generate_terrain

QUICKSTART = Path(__file__).resolve().parents[2] / "scenarios" / "quickstart.toml"


def _quickstart():
    scenario = load_scenario(QUICKSTART)
    return scenario, generate_terrain(scenario.terrain, scenario.run.seed)


def test_the_quickstart_needle_is_kept():
    scenario, terrain = _quickstart()
    clearance = np.array([shapely.minimum_clearance(o) for o in terrain.obstacles])
    mrt = scenario.terrain.min_point_distance
    assert clearance.min() < mrt / 8  # 0.68 against MRT = 8: not cleaned after the hull
    assert all(o.is_valid and o.exterior.is_simple for o in terrain.obstacles)


def test_segments_across_and_past_the_needle_are_exact():
    _, terrain = _quickstart()
    k = int(np.argmin([shapely.minimum_clearance(o) for o in terrain.obstacles]))
    poly = terrain.obstacles[k]
    x0, y0, x1, y1 = poly.bounds
    rng = np.random.default_rng(17)
    a = rng.uniform((x0 - 5, y0 - 5), (x1 + 5, y1 + 5), (4000, 2))
    b = a + rng.normal(0.0, 6.0, (4000, 2))
    keep = ~terrain.contains_points(a)
    a, b = a[keep], b[keep]
    got = terrain.segments_free(a, b)
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    obstacles = np.array(terrain.obstacles, dtype=object)
    li, pi = shapely.STRtree(obstacles).query(lines, predicate="intersects")
    rel = shapely.relate(lines[li], obstacles[pi]).astype("U9")
    # A segment is free when it has no point in an obstacle's interior (DE-9IM: first cell F).
    blocked = np.zeros(len(a), dtype=bool)
    blocked[li[np.array([r[0] != "F" for r in rel.tolist()], dtype=bool)]] = True
    assert np.array_equal(got, ~blocked)
    # The needle: the part of the obstacle within 30 of its sharpest vertex. Segments cut it,
    # and others pass its tip within a unit, free.
    xy = np.asarray(poly.exterior.coords)[:-1]
    u, v = np.roll(xy, 1, axis=0) - xy, np.roll(xy, -1, axis=0) - xy
    cos = (u * v).sum(axis=1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
    tip = xy[int(np.argmax(cos))]
    needle = poly.intersection(shapely.Point(tip).buffer(30.0))
    assert np.count_nonzero(blocked & shapely.intersects(lines, needle)) >= 10
    near_tip = shapely.distance(lines, shapely.Point(tip)) < 1.0
    assert np.count_nonzero(near_tip & ~blocked) >= 1
