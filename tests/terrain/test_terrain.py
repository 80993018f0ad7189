"""`Terrain`: arrays, validation of hand-made polygons, GeoJSON round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from colony.terrain import Terrain, TerrainError

SQUARE = [(1, 1), (3, 1), (3, 3), (1, 3)]
CW_TRIANGLE = [(5, 5), (6, 8), (7, 5)]  # clockwise on purpose
CONCAVE = [(10, 1), (14, 1), (14, 5), (12, 2), (10, 5)]


def make() -> Terrain:
    return Terrain.from_polygons([SQUARE, CW_TRIANGLE, CONCAVE], 20, 10)


def test_arrays_describe_the_rings():
    t = make()
    assert t.n_vertices == 12 and t.n_obstacles == 3
    assert t.ring_start.tolist() == [0, 4, 7, 12]
    assert t.vertex_polygon.tolist() == [0] * 4 + [1] * 3 + [2] * 5
    np.testing.assert_array_equal(t.edges[:, 0], np.arange(12))
    np.testing.assert_array_equal(t.edges[:, 1], t.vertex_next)
    np.testing.assert_array_equal(t.vertex_prev[t.vertex_next], np.arange(12))
    np.testing.assert_array_equal(t.edge_polygon, t.vertex_polygon)
    for p in range(3):
        ring = t.vertices[t.ring_start[p] : t.ring_start[p + 1]]
        assert Polygon(ring).equals(t.obstacles[p])
        # counter-clockwise: positive signed area (shoelace)
        x, y = ring[:, 0], ring[:, 1]
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


def test_enclosing_circles_are_smallest_and_enclose():
    t = make()
    for p, (cx, cy, r) in enumerate(t.enclosing_circles):
        ring = t.vertices[t.ring_start[p] : t.ring_start[p + 1]]
        assert np.hypot(*(ring - (cx, cy)).T).max() <= r
        assert r == pytest.approx(shapely.minimum_bounding_radius(t.obstacles[p]), rel=1e-9)
    assert t.enclosing_circles[0].tolist() == pytest.approx([2, 2, np.sqrt(2)])


def test_arrays_are_read_only():
    t = make()
    with pytest.raises(ValueError):
        t.vertices[0, 0] = 99.0


def test_geojson_round_trips_exactly():
    # Random float coordinates: the round trip must keep every bit.
    rng = np.random.default_rng(3)
    tri = np.array([(0.0, 0.0), (3.0, 0.0), (1.5, 3.0)])
    polys = [Polygon(tri + (4 * i + 1, 1) + rng.random(2) * 0.3) for i in range(4)]
    t = Terrain.from_polygons(polys, 20.0, 7.5)
    text = t.to_geojson()
    back = Terrain.from_geojson(text)
    assert back.width == t.width and back.height == t.height
    np.testing.assert_array_equal(back.vertices, t.vertices)
    np.testing.assert_array_equal(back.edges, t.edges)
    assert back.to_geojson() == text
    data = json.loads(text)
    assert data["type"] == "FeatureCollection"
    assert [f["properties"]["id"] for f in data["features"]] == [0, 1, 2, 3]


def test_geojson_ignores_other_features():
    t = make()
    nest = {
        "type": "Feature",
        "properties": {"kind": "nest"},
        "geometry": {"type": "Point", "coordinates": [8.0, 8.0]},
    }
    back = Terrain.from_geojson(t.to_geojson([nest]))
    np.testing.assert_array_equal(back.vertices, t.vertices)


def test_bad_geojson_is_a_clear_error():
    with pytest.raises(TerrainError, match="geojson"):
        Terrain.from_geojson("{not json")


@pytest.mark.parametrize(
    ("polygons", "message"),
    [
        ([[(1, 1), (3, 3), (3, 1), (1, 3)]], r"obstacles\[0\]: not a valid"),
        ([[(1, 1), (30, 1), (3, 3)]], r"obstacles\[0\]: lies outside"),
        ([SQUARE, [(2, 2), (4, 2), (4, 4)]], r"obstacles\[0\] and obstacles\[1\]"),
        ([SQUARE, [(3, 3), (4, 3), (4, 4)]], "must not meet"),
    ],
)
def test_from_polygons_rejects_bad_obstacles(polygons, message):
    with pytest.raises(TerrainError, match=message):
        Terrain.from_polygons(polygons, 20, 10)


@pytest.mark.parametrize("size", [(0, 10), (10, -1), (float("nan"), 10)])
def test_from_polygons_rejects_bad_size(size):
    with pytest.raises(TerrainError, match=r"width|height"):
        Terrain.from_polygons([], *size)


def test_empty_terrain():
    t = Terrain.from_polygons([], 10, 10)
    assert t.n_vertices == 0
    assert t.free_area == 100.0
