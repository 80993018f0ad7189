"""Terrains as GeoJSON for the reader's tests, and a hypothesis strategy that breaks them."""

from __future__ import annotations

from hypothesis import strategies as st

from colony.terrain import Terrain

SQUARE = [(1.0, 1.0), (3.0, 1.0), (3.0, 3.0), (1.0, 3.0)]
TRIANGLE = [(5.0, 5.0), (7.0, 5.0), (6.0, 8.0)]
CONCAVE = [(10.0, 1.0), (14.0, 1.0), (14.0, 5.0), (12.0, 2.0), (10.0, 5.0)]


def valid() -> dict:
    return Terrain.from_polygons([SQUARE, TRIANGLE, CONCAVE], 20, 10).to_geojson_dict()


JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-5, 30)
    | st.floats(allow_nan=False, allow_infinity=False, width=32)
    | st.text(max_size=3)
    | st.sampled_from(["Polygon", "MultiPolygon", "Feature", "obstacle", "nest", "food"]),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=3), kids),
    max_leaves=12,
)
KEYS = ["type", "colony", "features", "properties", "geometry", "coordinates", "id", "kind"]


def _paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*path, i))


@st.composite
def mutated(draw):
    data = valid()
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))
        path = draw(st.sampled_from(paths))
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if not path:
            if action == "replace":
                data = draw(JSON)
            continue
        parent = data
        for p in path[:-1]:
            parent = parent[p]
        key = path[-1]
        if action == "replace":
            parent[key] = draw(JSON)
        elif action == "delete":
            del parent[key]
        elif isinstance(parent[key], dict):
            parent[key][draw(st.sampled_from(KEYS))] = draw(JSON)
        elif isinstance(parent[key], list):
            parent[key].append(draw(JSON))
        if not isinstance(data, dict | list):
            break
    return data
