"""A forager shuttling the same legs keeps what is distinct, not what it walked (issue 21 item 7).

- the memory's capsule log lists a repeated capsule once (its explored area, the union, is that
  of every capsule walked: shapely is the oracle);
- an explorer keeps its last `EVENTS_KEPT` events only.
"""

from __future__ import annotations

import itertools

import numpy as np
import shapely

from colony.explorer import TerrainMemory
from colony.explorer import explorer as explorer_module
from colony.explorer.explorer import Explorer
from colony.terrain import Terrain

SQUARE = [(80.0, 80.0), (120.0, 80.0), (120.0, 120.0), (80.0, 120.0)]


def test_a_shuttling_memory_logs_each_capsule_once():
    terrain = Terrain.from_polygons([SQUARE], 200.0, 200.0)
    memory = TerrainMemory(terrain)
    legs = [(10.0, 10.0), (150.0, 20.0), (180.0, 170.0), (150.0, 20.0), (10.0, 10.0)]
    radius = 15.0
    walked = []
    memory.update(legs[0], radius)  # the path starts at the nest
    for _ in range(6):  # nest -> patch -> nest, six times over the same turning points
        for a, b in itertools.pairwise(legs):
            n = 20
            for i in range(1, n + 1):
                memory.update((a[0] + (b[0] - a[0]) * i / n, a[1] + (b[1] - a[1]) * i / n), radius)
            memory.record_position(b)
            walked.append((*a, *b, radius))
    caps = memory.capsules
    distinct = list(dict.fromkeys(walked))  # first-closed order
    assert len(walked) == 24 and len(distinct) == 4
    assert caps.tolist() == [list(row) for row in distinct]
    # The explored area is still the union of every capsule walked.
    union = shapely.union_all(
        [shapely.LineString([row[:2], row[2:4]]).buffer(row[4]) for row in walked]
    )
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.0, 200.0, (2000, 2))
    inside = shapely.contains_xy(union, pts[:, 0], pts[:, 1])
    near = shapely.distance(union.boundary, shapely.points(pts)) < 1e-6
    got = memory.covers_points(pts)
    assert np.array_equal(got[~near], inside[~near])


def test_an_explorer_keeps_its_last_events_only(monkeypatch):
    monkeypatch.setattr(explorer_module, "EVENTS_KEPT", 5)
    terrain = Terrain.from_polygons([SQUARE], 200.0, 200.0)
    ex = Explorer(terrain, (10.0, 10.0), speed=4.0, view_radius=20.0)
    goals = [(180.0, 180.0), (10.0, 10.0)] * 4
    for g in goals:
        ex.go_to(g)
        for _ in range(2000):
            if ex.mode == "idle":
                break
            ex.step()
        assert tuple(ex.position) == g
    assert len(ex.events) == 5  # far more were made: a goal and its arrival per trip
    assert ex.events[-1].kind == "goal_reached" and ex.events[-1].step == ex.steps
    ex.events.clear()
    assert not ex.events
