"""Reading a terrain's obstacles from GeoJSON, with an error that names the feature for every
malformed input.

`Terrain.to_geojson` writes a FeatureCollection with a foreign member ``"colony": {"width",
"height"}`` and one Polygon feature per obstacle (``properties: {"kind": "obstacle", "id": i}``),
then the nest and food patches. `read_obstacles` reads any such collection back, and files made
elsewhere (QGIS, shapely) that follow the same rules:

- a feature is an obstacle when its ``properties.kind`` is ``"obstacle"`` or absent (also when
  it has no ``properties`` at all); ``"nest"`` and ``"food"`` features are a run's record and are
  not part of the terrain; any other kind is refused, so nothing is ignored without a word;
- an obstacle is a Polygon, or a MultiPolygon, which gives one obstacle per part, in order;
- a polygon with a hole (more than one ring) is refused: obstacles have no holes yet;
- positions are ``[x, y]`` of two finite numbers; rings may be closed or not;
- obstacles are ordered by ``properties.id`` (integers, unique among obstacles) when every
  obstacle has one, else in the file's order; some with an id and some without is refused.

Every problem raises `TerrainError` with one line starting ``geojson: `` and naming where it is
(``geojson: features[3].geometry.coordinates[0][2]: ...``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from colony.terrain.errors import TerrainError

__all__ = ["ObstacleSource", "load", "read_obstacles", "read_size"]

KINDS = ("obstacle", "nest", "food")


@dataclass(frozen=True)
class ObstacleSource:
    """One obstacle read from a file: its ring and where it came from.

    Attributes:
        ring: ``[(x, y), ...]`` without the closing position.
        name: Where it is in the file (``features[3]`` or ``features[3] part 1``), for messages.
    """

    ring: list[tuple[float, float]]
    name: str


def _fail(where: str, message: str) -> TerrainError:
    return TerrainError(f"geojson: {where}: {message}")


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _kind_of(value: Any) -> str:
    return {dict: "object", list: "array", str: "string", bool: "boolean"}.get(
        type(value), "null" if value is None else type(value).__name__
    )


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def load(text: str | bytes | dict) -> dict[str, Any]:
    """The parsed collection (a dict), checked to be a JSON object of type FeatureCollection."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise TerrainError("geojson: not UTF-8 text") from None
    if isinstance(text, str):

        def no_constant(name: str) -> None:
            raise ValueError(f"{name} is not a JSON number")

        try:
            data = json.loads(text, parse_constant=no_constant)
        except (json.JSONDecodeError, ValueError, RecursionError) as exc:
            raise TerrainError(f"geojson: not JSON ({exc})") from None
    else:
        data = text
    if not isinstance(data, dict):
        raise TerrainError(
            f"geojson: must be a JSON object (a FeatureCollection), got {_kind_of(data)}"
        )
    if data.get("type") != "FeatureCollection":
        raise _fail("type", f"must be 'FeatureCollection' (got {_describe(data.get('type'))})")
    return data


def read_size(data: dict[str, Any]) -> tuple[float, float]:
    """``(width, height)`` from the collection's ``colony`` member."""
    if "colony" not in data:
        raise _fail("colony", 'missing: the terrain size {"width": w, "height": h}')
    size = data["colony"]
    if not isinstance(size, dict):
        raise _fail("colony", f"must be an object {{width, height}} (got {_kind_of(size)})")
    out = []
    for key in ("width", "height"):
        if key not in size:
            raise _fail(f"colony.{key}", "missing")
        value = size[key]
        if not (_number(value) and value > 0):
            raise _fail(f"colony.{key}", f"must be a positive finite number (got {value!r})")
        out.append(float(value))
    return out[0], out[1]


def _position(value: Any, where: str) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2 and all(_number(c) for c in value)):
        raise _fail(where, f"a position is [x, y] of two finite numbers (got {_describe(value)})")
    return float(value[0]), float(value[1])


def _polygon(coords: Any, where: str, name: str) -> list[tuple[float, float]]:
    """The outer ring of a Polygon's coordinates (rings of positions); holes are refused."""
    if not isinstance(coords, list):
        raise _fail(where, f"must be an array of rings (got {_kind_of(coords)})")
    if not coords:
        raise _fail(where, "a Polygon needs its outer ring (got no ring)")
    for k, raw in enumerate(coords):
        if not isinstance(raw, list) or (raw and not isinstance(raw[0], list)):
            raise _fail(f"{where}[{k}]", f"a ring is an array of positions (got {_describe(raw)})")
    if len(coords) > 1:
        raise _fail(
            name,
            f"has a hole (a polygon of {len(coords)} rings); holes are not supported yet: give "
            "the outer ring only, or split the obstacle around the hole",
        )
    raw = coords[0]
    ring = [_position(p, f"{where}[0][{j}]") for j, p in enumerate(raw)]
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring = ring[:-1]  # the closing position GeoJSON repeats
    for j in range(1, len(ring)):
        if ring[j] == ring[j - 1]:  # a zero-length edge: no obstacle of ours has one
            raise _fail(f"{where}[0][{j}]", f"repeats the position before it ({list(ring[j])})")
    if len(set(ring)) < 3:
        raise _fail(f"{where}[0]", f"a ring needs at least 3 distinct positions (got {len(ring)})")
    return ring


def _geometry(feature: dict[str, Any], i: int) -> list[ObstacleSource]:
    where = f"features[{i}].geometry"
    geometry = feature.get("geometry")
    if not isinstance(geometry, dict):
        raise _fail(where, f"an obstacle needs a Polygon geometry (got {_kind_of(geometry)})")
    kind = geometry.get("type")
    if "coordinates" not in geometry and kind in ("Polygon", "MultiPolygon"):
        raise _fail(f"{where}.coordinates", "missing")
    coords = geometry.get("coordinates")
    name = f"features[{i}]"
    if kind == "Polygon":
        return [ObstacleSource(_polygon(coords, f"{where}.coordinates", name), name)]
    if kind == "MultiPolygon":
        if not isinstance(coords, list) or not coords:
            raise _fail(f"{where}.coordinates", "must be a non-empty array of polygons")
        return [
            ObstacleSource(
                _polygon(part, f"{where}.coordinates[{k}]", f"{where}.coordinates[{k}]"),
                f"{name} part {k}",
            )
            for k, part in enumerate(coords)
        ]
    raise _fail(where, f"an obstacle is a Polygon or MultiPolygon (got {_describe(kind)})")


def read_obstacles(data: dict[str, Any]) -> list[ObstacleSource]:
    """The obstacles of a loaded collection, in terrain order (see the module docstring).

    Raises:
        TerrainError: naming the feature and the place in it for the first problem found.
    """
    if "features" not in data:
        raise _fail("features", "missing: an array of Feature objects")
    features = data["features"]
    if not isinstance(features, list):
        raise _fail("features", f"must be an array of Feature objects (got {_kind_of(features)})")
    found: list[tuple[int, Any, list[ObstacleSource]]] = []  # (feature index, id, parts)
    for i, feature in enumerate(features):
        if not isinstance(feature, dict) or feature.get("type") != "Feature":
            raise _fail(f"features[{i}]", f"must be a Feature object (got {_describe(feature)})")
        props = feature.get("properties")
        if props is None:
            props = {}
        if not isinstance(props, dict):
            raise _fail(f"features[{i}].properties", f"must be an object (got {_kind_of(props)})")
        kind = props.get("kind", "obstacle")
        if kind not in KINDS:
            raise _fail(f"features[{i}]", f"unknown kind {_describe(kind)} (one of {KINDS})")
        if kind != "obstacle":
            continue  # a run's nest and patches: not part of the terrain
        ident = props.get("id")
        if "id" in props and not (isinstance(ident, int) and not isinstance(ident, bool)):
            raise _fail(f"features[{i}].properties.id", f"must be an integer (got {ident!r})")
        found.append((i, ident if "id" in props else None, _geometry(feature, i)))
    with_id = [f for f in found if f[1] is not None]
    if with_id and len(with_id) < len(found):
        i = next(f[0] for f in found if f[1] is None)
        raise _fail(
            f"features[{i}].properties.id",
            f"missing: other obstacles have ids (features[{with_id[0][0]}]); give every "
            "obstacle an id or none",
        )
    if with_id:
        seen: dict[int, int] = {}
        for i, ident, _ in found:
            if ident in seen:
                raise TerrainError(
                    f"geojson: features[{seen[ident]}] and features[{i}]: two obstacles with "
                    f"id {ident}"
                )
            seen[ident] = i
        found.sort(key=lambda f: f[1])
    return [part for _, _, parts in found for part in parts]
