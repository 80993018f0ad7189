"""Reading a terrain from GeoJSON (issue 21, item 5): every input gets a clear error naming the
feature, one exception type (`TerrainError`), and nothing is dropped without a word."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from shapely.geometry import MultiPolygon, Polygon

from colony.terrain import Terrain, TerrainError
from tests.terrain._geojson_cases import CONCAVE, SQUARE, TRIANGLE, mutated, valid


def ring(points) -> list[list[float]]:
    return [list(p) for p in [*points, points[0]]]


def refused(data, *, match: str) -> str:
    with pytest.raises(TerrainError) as info:
        Terrain.from_geojson(data)
    message = str(info.value)
    assert message.startswith("geojson: "), message
    assert match in message, message
    return message


def with_feature(i: int, **changes) -> dict:
    data = valid()
    for key, value in changes.items():
        if value is ...:
            del data["features"][i][key]
        else:
            data["features"][i][key] = value
    return data


# ------------------------------------------------------------------ each malformed input, named


def test_a_feature_without_properties_is_an_obstacle():
    data = valid()
    data["features"][0]["properties"] = None  # GeoJSON allows null properties
    del data["features"][1]["properties"]
    del data["features"][2]["properties"]["id"]
    t = Terrain.from_geojson(data)  # no ids at all: the file's order
    expected = [SQUARE, TRIANGLE, CONCAVE]
    assert all(o.equals(Polygon(p)) for o, p in zip(t.obstacles, expected, strict=True))


@pytest.mark.parametrize(
    ("coordinates", "match"),
    [
        ([], "features[1].geometry.coordinates: a Polygon needs its outer ring"),
        ([[]], "features[1].geometry.coordinates[0]: a ring needs at least 3 distinct"),
        ([[1.0, 2.0, 3.0, 4.0]], "features[1].geometry.coordinates[0]: a ring is an array"),
        ([[[1.0, 2.0], [3.0]]], "features[1].geometry.coordinates[0][1]: a position is"),
        ([1.0, 2.0], "features[1].geometry.coordinates[0]: a ring is an array"),
        ([[[1.0, 2.0], [3.0, "x"], [4.0, 5.0], [1.0, 2.0]]], "coordinates[0][1]"),
        ([[[1.0, 2.0], [3.0, True], [4.0, 5.0], [1.0, 2.0]]], "coordinates[0][1]"),
        ([[[1.0, 2.0, 0.5], [3.0, 2.0, 0.5], [4.0, 5.0, 0.5], [1.0, 2.0, 0.5]]], "[x, y]"),
        ([[[1.0, 2.0], [3.0, 2.0], [1.0, 2.0]]], "at least 3 distinct"),
        ("nope", "features[1].geometry.coordinates: must be an array"),
    ],
)
def test_bad_coordinates_name_the_feature_and_the_place(coordinates, match):
    data = valid()
    data["features"][1]["geometry"]["coordinates"] = coordinates
    refused(data, match=match)


def test_non_finite_coordinates_are_refused():
    text = valid()
    text["features"][0]["geometry"]["coordinates"][0][1][0] = 1e400  # json reads it as inf
    refused(json.dumps(text).replace("Infinity", "1e400"), match="features[0]")
    refused(json.dumps(text), match="not JSON")  # NaN and Infinity are not JSON


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.update(features={"a": 1}), "features: must be an array of Feature"),
        (lambda d: d.pop("features"), "features: missing"),
        (lambda d: d.pop("colony"), "colony: missing"),
        (lambda d: d.update(colony=[1, 2]), "colony: must be an object"),
        (lambda d: d["colony"].update(width="20"), "colony.width: must be a positive"),
        (lambda d: d["colony"].update(width=True), "colony.width: must be a positive"),
        (lambda d: d["colony"].update(height=-1), "colony.height: must be a positive"),
        (lambda d: d["colony"].pop("height"), "colony.height: missing"),
        (lambda d: d.update(type="Feature"), "type: must be 'FeatureCollection'"),
        (lambda d: d["features"].__setitem__(1, 7), "features[1]: must be a Feature object"),
        (lambda d: d["features"][1].update(type="Point"), "features[1]: must be a Feature"),
        (lambda d: d["features"][1].update(properties=[1]), "features[1].properties: must be"),
        (lambda d: d["features"][1].update(geometry=None), "features[1].geometry: an obstacle"),
        (lambda d: d["features"][1].pop("geometry"), "features[1].geometry: an obstacle"),
        (
            lambda d: d["features"][1].update(geometry={"type": "LineString", "coordinates": []}),
            "features[1].geometry: an obstacle is a Polygon or MultiPolygon (got 'LineString')",
        ),
        (lambda d: d["features"][1]["properties"].update(kind="lake"), "features[1]: unknown"),
        (lambda d: d["features"][1]["properties"].update(id="1"), "features[1].properties.id"),
        (lambda d: d["features"][1]["properties"].update(id=1.5), "features[1].properties.id"),
        (lambda d: d["features"][1]["properties"].update(id=True), "features[1].properties.id"),
        (lambda d: d["features"][1]["properties"].update(id=0), "features[0] and features[1]"),
        (lambda d: d["features"][1]["properties"].pop("id"), "features[1].properties.id: missing"),
    ],
)
def test_bad_structure_is_named(change, match):
    data = valid()
    change(data)
    refused(data, match=match)


def test_not_json_and_not_an_object():
    refused("{not json", match="not JSON")
    refused("[1, 2]", match="must be a JSON object")
    refused(b"\xff\xfe", match="not UTF-8")
    refused(json.dumps(valid())[:-20], match="not JSON")


def test_polygon_rules_are_named_by_feature():
    data = valid()
    data["features"][2]["geometry"]["coordinates"] = [ring([(1, 1), (3, 3), (3, 1), (1, 3)])]
    refused(data, match="features[2]: not a valid simple polygon")
    data = valid()
    data["features"][2]["geometry"]["coordinates"] = [ring([(2, 2), (4, 2), (4, 4)])]
    refused(data, match="features[0] and features[2]: obstacles must not meet")
    data = valid()
    data["features"][2]["geometry"]["coordinates"] = [ring([(30, 1), (31, 1), (31, 2)])]
    refused(data, match="features[2]: lies outside the terrain")


# ------------------------------------------------------------------ nothing dropped in silence


def test_a_polygon_with_a_hole_is_refused_with_a_message():
    outer, hole = [(10, 1), (18, 1), (18, 8), (10, 8)], [(12, 3), (14, 3), (14, 5), (12, 5)]
    data = valid()
    data["features"][2]["geometry"]["coordinates"] = [ring(outer), ring(hole)]
    message = refused(data, match="features[2]: has a hole")
    assert "not supported" in message


def test_a_multipolygon_obstacle_is_several_obstacles():
    data = valid()
    parts = [TRIANGLE, [(10, 1), (12, 1), (11, 3)], [(15, 6), (18, 6), (18, 9), (15, 9)]]
    data["features"][1]["geometry"] = shapely.geometry.mapping(
        MultiPolygon([Polygon(p) for p in parts])
    )
    data["features"][1]["geometry"] = json.loads(json.dumps(data["features"][1]["geometry"]))
    del data["features"][2]  # the concave one would meet the new parts
    t = Terrain.from_geojson(data)
    expected = [Polygon(SQUARE), *(Polygon(p) for p in parts)]
    assert t.n_obstacles == 4
    assert shapely.equals(shapely.union_all(t.obstacles), shapely.union_all(expected))
    assert all(o.equals(e) for o, e in zip(t.obstacles, expected, strict=True))  # in order


def test_a_multipolygon_part_with_a_hole_is_refused():
    data = valid()
    outer, hole = [(10, 1), (18, 1), (18, 8), (10, 8)], [(12, 3), (14, 3), (14, 5), (12, 5)]
    data["features"][2]["geometry"] = {
        "type": "MultiPolygon",
        "coordinates": [[ring(outer), ring(hole)]],
    }
    refused(data, match="features[2].geometry.coordinates[0]: has a hole")


def test_obstacles_are_ordered_by_id_and_file_order_without_ids():
    data = valid()
    data["features"].reverse()
    t = Terrain.from_geojson(data)
    assert t.obstacles[0].equals(Polygon(SQUARE))
    for f in data["features"]:
        del f["properties"]["id"]
    t = Terrain.from_geojson(data)
    assert t.obstacles[0].equals(Polygon(CONCAVE))


def test_round_trip_stays_exact():
    rng = np.random.default_rng(5)
    polys = [Polygon(np.array(TRIANGLE) + rng.random(2) * 0.1 + (i * 3, 0)) for i in range(3)]
    t = Terrain.from_polygons(polys, 20.0, 10.0)
    text = t.to_geojson()
    assert Terrain.from_geojson(text).to_geojson() == text
    np.testing.assert_array_equal(Terrain.from_geojson(text).vertices, t.vertices)


# ------------------------------------------------------------------ fuzz: one exception type


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_fuzz_malformed_geojson_gives_one_clean_error(data):
    before = copy.deepcopy(data)
    try:
        terrain = Terrain.from_geojson(data)
    except TerrainError as exc:
        assert str(exc).startswith("geojson: ")
        assert "\n" not in str(exc)
    else:
        assert isinstance(terrain, Terrain)
    assert data == before  # the input is not changed
    try:
        text = json.dumps(data)
    except ValueError:
        return
    try:
        Terrain.from_geojson(text)
    except TerrainError:
        pass
