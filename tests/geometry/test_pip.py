"""Ray-casting point-in-polygon, against shapely."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from colony.geometry.pip import boundary_of_ring, locate_in_ring, points_in_ring, ray_crosses
from tests.terrain._random_terrain import random_polygons


def shapely_locate(poly: Polygon, pts: np.ndarray) -> np.ndarray:
    inside = shapely.contains_xy(poly, pts[:, 0], pts[:, 1])
    on = shapely.intersects_xy(poly.boundary, pts[:, 0], pts[:, 1])
    return np.where(on, 0, np.where(inside, 1, -1))


def test_locate_matches_shapely_on_random_polygons():
    rng = np.random.default_rng(4)
    checked = 0
    for snap in (None, 0.5):
        for poly in random_polygons(rng, 60, 60, cells=4, fill=1.0, snap=snap):
            ring = np.asarray(poly.exterior.coords)[:-1]
            lo, hi = ring.min(axis=0) - 1, ring.max(axis=0) + 1
            pts = rng.uniform(lo, hi, (400, 2))
            if snap:
                pts = np.round(pts / snap) * snap  # many points on axis-aligned edges/vertices
            pts = np.concatenate([pts, ring, 0.5 * (ring + np.roll(ring, -1, axis=0))])
            got = locate_in_ring(pts, ring)
            # Edge midpoints of sloped edges may be a rounding away from the edge: shapely is
            # exact too, so the two must still agree point by point.
            np.testing.assert_array_equal(got, shapely_locate(poly, pts))
            # Either orientation of the ring.
            np.testing.assert_array_equal(locate_in_ring(pts, ring[::-1]), got)
            checked += len(pts)
    assert checked > 10_000


def test_ray_through_vertices_counts_correctly():
    # A diamond: the ray from the centre's row passes exactly through the right vertex, and from
    # points level with the top vertex it grazes it.
    ring = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    pts = np.array([[0.0, 0.0], [-0.5, 0.0], [-2.0, 0.0], [-2.0, 1.0], [0.0, 1.0], [0.5, 0.0]])
    assert locate_in_ring(pts, ring).tolist() == [1, 1, -1, -1, 0, 1]
    # A horizontal edge on the ray's line and a reflex vertex touching the line.
    comb = np.array([[0, 0], [4, 0], [4, 2], [3, 2], [2, 1], [1, 2], [0, 2]], dtype=float)
    pts = np.array([[-1, 2], [0.5, 1], [1.5, 2], [2.5, 1.2], [2, 1], [-1, 1], [2, 0.5], [2.5, 1.8]])
    assert locate_in_ring(pts, comb).tolist() == [-1, 1, -1, 1, 0, -1, 1, -1]


def test_points_in_ring_is_strict():
    ring = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    pts = np.array([[0.5, 0.5], [0, 0.5], [1, 1], [2, 2]])
    assert points_in_ring(pts, ring).tolist() == [True, False, False, False]
    assert boundary_of_ring(pts, ring).tolist() == [False, True, True, False]


def test_ray_crosses_half_open_rule():
    p = np.zeros(2)
    # A vertex exactly on the ray's line counts as below it: the edge from below ending there
    # does not straddle, the edge from there upwards does.
    assert not bool(ray_crosses(p, (1, -1), (1, 0)))
    assert bool(ray_crosses(p, (1, 0), (1, 1)))
    # A vertex on the line between two edges going up and down is counted 0 or 2 times.
    down, up = ray_crosses(p, (1, 1), (2, 0)), ray_crosses(p, (2, 0), (3, 1))
    assert int(down) + int(up) in (0, 2)
    # Passing through (an edge below, then above): exactly once.
    below, above = ray_crosses(p, (1, -1), (2, 0)), ray_crosses(p, (2, 0), (3, 1))
    assert int(below) + int(above) == 1
    # Left of the point: never.
    assert not bool(ray_crosses(p, (-1, -1), (-1, 1)))
