"""The `Terrain`: the shared truth every explorer moves in (paper, sections 1-3).

A terrain is a rectangle ``[0, width] x [0, height]`` holding disjoint simple polygons (the
obstacles). Besides the shapely polygons it keeps the flat arrays the explorer's algorithms run
on, as the paper stores them: every vertex and every edge of the terrain in one global array each,
an index being the position in its array, and the doubly linked ring of each obstacle as two index
arrays (``vertex_prev``, ``vertex_next``).

The terrain never knows that explorers exist. Terrain-wide structures that explorers share (the
uniform grid, the visibility tables) are built lazily, once, and cached on the terrain.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from colony.terrain import collision as _collision
from colony.terrain import geojson
from colony.terrain.errors import TerrainError

if TYPE_CHECKING:
    from colony.terrain.construction import Construction

__all__ = ["Terrain", "TerrainError"]


@dataclass(frozen=True, eq=False)
class Terrain:
    """Obstacles on a rectangle, with the paper's vertex/edge arrays.

    Build one with `Terrain.from_polygons` (hand-made terrains), `Terrain.from_geojson`, or
    `colony.terrain.generate_terrain` (the paper's generator). Rings are stored counter-clockwise,
    without the closing vertex; edge ``i`` joins vertex ``i`` to vertex ``vertex_next[i]``, so there
    are as many edges as vertices (paper, section 3).

    Attributes:
        width: Extent of the terrain along x.
        height: Extent of the terrain along y.
        obstacles: The obstacles as shapely Polygons, in id order.
        vertices: ``(n, 2)`` float64 coordinates of every obstacle vertex.
        edges: ``(n, 2)`` int64 vertex indices; ``edges[i] == (i, vertex_next[i])``.
        vertex_polygon: ``(n,)`` obstacle id of each vertex.
        vertex_prev: ``(n,)`` previous vertex in its ring.
        vertex_next: ``(n,)`` next vertex in its ring.
        edge_polygon: ``(n,)`` obstacle id of each edge (equal to ``vertex_polygon``).
        ring_start: ``(m + 1,)`` offsets: obstacle ``p`` owns vertices
            ``ring_start[p]:ring_start[p + 1]``.
        enclosing_circles: ``(m, 3)`` smallest enclosing circle ``(cx, cy, r)`` of each obstacle.
        construction: The generator's record (circles, chains, points), or None for hand-made
            terrains.
    """

    width: float
    height: float
    obstacles: tuple[Polygon, ...]
    vertices: np.ndarray
    edges: np.ndarray
    vertex_polygon: np.ndarray
    vertex_prev: np.ndarray
    vertex_next: np.ndarray
    edge_polygon: np.ndarray
    ring_start: np.ndarray
    enclosing_circles: np.ndarray
    construction: Construction | None = field(default=None, repr=False)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_polygons(
        cls,
        polygons: list[Polygon] | list[Any],
        width: float,
        height: float,
        *,
        construction: Construction | None = None,
    ) -> Terrain:
        """Build a terrain from polygons (shapely Polygons or sequences of ``(x, y)``).

        Args:
            polygons: The obstacles. Each must be a valid simple polygon without holes, inside
                ``[0, width] x [0, height]``; no two may intersect (touching counts).
            width: Terrain width, > 0.
            height: Terrain height, > 0.
            construction: Optional generator record kept for tests and figures.

        Raises:
            TerrainError: naming the first obstacle that breaks a rule.
        """
        if not (np.isfinite(width) and width > 0):
            raise TerrainError(f"width: must be a positive number, got {width!r}")
        if not (np.isfinite(height) and height > 0):
            raise TerrainError(f"height: must be a positive number, got {height!r}")
        rings: list[np.ndarray] = []
        polys: list[Polygon] = []
        for i, raw in enumerate(polygons):
            poly = raw if isinstance(raw, Polygon) else Polygon(raw)
            if poly.is_empty or len(poly.interiors) > 0:
                raise TerrainError(f"obstacles[{i}]: must be a non-empty polygon without holes")
            if not poly.is_valid:
                raise TerrainError(
                    f"obstacles[{i}]: not a valid simple polygon ({shapely.is_valid_reason(poly)})"
                )
            poly = orient(poly, sign=1.0)
            ring = np.asarray(poly.exterior.coords, dtype=np.float64)[:-1]
            if len(ring) < 3:
                raise TerrainError(f"obstacles[{i}]: needs at least 3 vertices")
            if ring[:, 0].min() < 0 or ring[:, 1].min() < 0:
                raise TerrainError(f"obstacles[{i}]: lies outside the terrain bounds")
            if ring[:, 0].max() > width or ring[:, 1].max() > height:
                raise TerrainError(f"obstacles[{i}]: lies outside the terrain bounds")
            rings.append(ring)
            polys.append(Polygon(ring))
        if len(polys) > 1:
            tree = shapely.STRtree(polys)
            pairs = tree.query(polys, predicate="intersects")
            clash = pairs[:, pairs[0] < pairs[1]]
            if clash.shape[1]:
                a, b = clash[:, 0]
                raise TerrainError(f"obstacles[{a}] and obstacles[{b}]: obstacles must not meet")
        return cls._from_rings(rings, polys, float(width), float(height), construction)

    @classmethod
    def _from_rings(
        cls,
        rings: list[np.ndarray],
        polys: list[Polygon],
        width: float,
        height: float,
        construction: Construction | None,
    ) -> Terrain:
        counts = np.array([len(r) for r in rings], dtype=np.int64)
        ring_start = np.zeros(len(rings) + 1, dtype=np.int64)
        np.cumsum(counts, out=ring_start[1:])
        n = int(ring_start[-1])
        vertices = np.concatenate(rings) if rings else np.zeros((0, 2))
        vertex_polygon = np.repeat(np.arange(len(rings), dtype=np.int64), counts)
        index = np.arange(n, dtype=np.int64)
        first = ring_start[:-1][vertex_polygon] if n else index
        size = counts[vertex_polygon] if n else index
        local = index - first
        vertex_next = first + (local + 1) % size
        vertex_prev = first + (local - 1) % size
        edges = np.stack([index, vertex_next], axis=1)
        circles = np.array([_enclosing_circle(r) for r in rings]).reshape(-1, 3)
        for arr in (vertices, edges, vertex_polygon, vertex_prev, vertex_next, ring_start, circles):
            arr.setflags(write=False)
        return cls(
            width=width,
            height=height,
            obstacles=tuple(polys),
            vertices=vertices,
            edges=edges,
            vertex_polygon=vertex_polygon,
            vertex_prev=vertex_prev,
            vertex_next=vertex_next,
            edge_polygon=vertex_polygon,
            ring_start=ring_start,
            enclosing_circles=circles,
            construction=construction,
        )

    # ------------------------------------------------------------------ basic facts

    @property
    def n_vertices(self) -> int:
        """Number of vertices (equal to the number of edges)."""
        return int(self.vertices.shape[0])

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles."""
        return len(self.obstacles)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the terrain rectangle."""
        return (0.0, 0.0, self.width, self.height)

    @cached_property
    def edge_segments(self) -> np.ndarray:
        """``(n, 2, 2)`` end points of every edge."""
        seg = self.vertices[self.edges]
        seg.setflags(write=False)
        return seg

    @cached_property
    def free_area(self) -> float:
        """Area of the terrain not covered by obstacles."""
        return self.width * self.height - float(sum(p.area for p in self.obstacles))

    def in_bounds(self, point: Any) -> bool:
        """Whether a point lies in the closed terrain rectangle."""
        x, y = float(point[0]), float(point[1])
        return 0.0 <= x <= self.width and 0.0 <= y <= self.height

    # ------------------------------------------------------------------ GeoJSON

    def to_geojson_dict(self, extra_features: list[dict[str, Any]] | None = None) -> dict:
        """The terrain as a GeoJSON FeatureCollection (a dict).

        Obstacles are Polygon features with properties ``{"kind": "obstacle", "id": i}``. The
        terrain size is a foreign member ``"colony": {"width": w, "height": h}``. Other features
        (a nest, food patches) may be appended, numbered on from ``m`` so that every feature
        has its own ``id``; `from_geojson` skips them.
        """
        features: list[dict[str, Any]] = []
        for i in range(self.n_obstacles):
            ring = self.vertices[self.ring_start[i] : self.ring_start[i + 1]].tolist()
            ring.append(ring[0])
            features.append(
                {
                    "type": "Feature",
                    "properties": {"kind": "obstacle", "id": i},
                    "geometry": {"type": "Polygon", "coordinates": [ring]},
                }
            )
        features.extend(extra_features or [])
        return {
            "type": "FeatureCollection",
            "colony": {"width": self.width, "height": self.height},
            "features": features,
        }

    def to_geojson(self, extra_features: list[dict[str, Any]] | None = None) -> str:
        """The terrain as GeoJSON text; floats are written so that they read back exactly."""
        return json.dumps(self.to_geojson_dict(extra_features), indent=1) + "\n"

    @classmethod
    def from_geojson(cls, text: str | bytes | dict) -> Terrain:
        """Read a terrain from GeoJSON, such as `to_geojson` writes (round-trips exactly).

        The rules (what an obstacle is, MultiPolygons, holes, ids, order) are those of
        `colony.terrain.geojson`.

        Raises:
            TerrainError: one line ``geojson: <where>: <problem>`` naming the feature, for every
                malformed input.
        """
        data = geojson.load(text)
        width, height = geojson.read_size(data)
        sources = geojson.read_obstacles(data)
        try:
            return cls.from_polygons([s.ring for s in sources], width, height)
        except TerrainError as exc:
            # from_polygons counts obstacles; the reader of a file wants its features.
            message = re.sub(
                r"obstacles\[(\d+)\]", lambda m: sources[int(m.group(1))].name, str(exc)
            )
            raise TerrainError(f"geojson: {message}") from None

    @classmethod
    def from_geojson_file(cls, path: str | os.PathLike) -> Terrain:
        """`from_geojson` of a file.

        Raises:
            TerrainError: ``geojson: ...`` for a file that cannot be read or a malformed terrain.
        """
        try:
            raw = Path(path).read_bytes()
        except FileNotFoundError:
            raise TerrainError("geojson: file not found") from None
        except OSError as exc:
            raise TerrainError(f"geojson: cannot read it ({exc.strerror})") from None
        return cls.from_geojson(raw)

    # ------------------------------------------------------------------ shared tables

    @cached_property
    def grid(self):  # -> GridIndex
        """The uniform grid (the paper's MBP), built on first use and shared."""
        from colony.terrain.grid import GridIndex

        return GridIndex.build(self)

    # ------------------------------------------------------------------ collision queries
    # Thin wrappers over colony.terrain.collision, which holds the algorithms.

    def is_free(self, a: Any, b: Any) -> bool:
        """Whether the segment a-b is free: no point of it in an obstacle's interior."""
        return _collision.is_free(self, a, b)

    def segments_free(self, a: Any, b: Any) -> np.ndarray:
        """`is_free` for many segments: ``(k, 2)`` starts and ends -> ``(k,)`` bool."""
        return _collision.segments_free(self, a, b)

    def contains(self, point: Any) -> bool:
        """Whether a point lies strictly inside an obstacle (the boundary is outside)."""
        return _collision.contains(self, point)

    def contains_points(self, points: Any) -> np.ndarray:
        """`contains` for many points: ``(k, 2)`` -> ``(k,)`` bool."""
        return _collision.contains_points(self, points)

    def edges_in_circle(self, center: Any, radius: float) -> np.ndarray:
        """Indices of the edges meeting the closed disc, ascending."""
        return _collision.edges_in_circle(self, center, radius)

    def edges_in_circles(self, centers: Any, radius: Any) -> tuple[np.ndarray, np.ndarray]:
        """`edges_in_circle` for many discs, as CSR ``(offsets (k + 1,), edges)``."""
        return _collision.edges_in_circles(self, centers, radius)

    def vertices_in_circle(self, center: Any, radius: float) -> np.ndarray:
        """Indices of the vertices in the closed disc, ascending."""
        return _collision.vertices_in_circle(self, center, radius)

    def vertices_in_circles(self, centers: Any, radius: Any) -> tuple[np.ndarray, np.ndarray]:
        """`vertices_in_circle` for many discs, as CSR ``(offsets (k + 1,), vertices)``."""
        return _collision.vertices_in_circles(self, centers, radius)

    @cached_property
    def visibility(self):  # -> Visibility
        """The vertex visibility graph (TPN) and vertex-edge table (TPI), built once and shared.

        See `colony.terrain.visibility`.
        """
        from colony.terrain.visibility import build_visibility

        return build_visibility(self)

    def shortest_path(self, a: Any, b: Any) -> tuple[float, list[tuple[float, float]]]:
        """The exact Euclidean shortest path between two points among the obstacles.

        Returns ``(length, points)`` from ``a`` to ``b``, or ``(math.inf, [])`` when there is no
        path (an end point outside the bounds or strictly inside an obstacle). See
        `colony.terrain.shortest`.
        """
        from colony.terrain.shortest import shortest_path

        return shortest_path(self, a, b)


def _enclosing_circle(ring: np.ndarray) -> tuple[float, float, float]:
    """Smallest enclosing circle of a ring (GEOS's exact algorithm through shapely).

    The radius is padded by a few ulps of the terrain scale so that every vertex tests inside.
    """
    points = shapely.multipoints(ring)
    circle = shapely.minimum_bounding_circle(points)
    radius = float(shapely.minimum_bounding_radius(points))
    c = shapely.centroid(circle)
    cx, cy = float(c.x), float(c.y)
    reach = float(np.sqrt(((ring - (cx, cy)) ** 2).sum(axis=1)).max())
    scale = float(np.abs(ring).max()) + 1.0
    return cx, cy, max(radius, reach) + 1e-12 * scale
