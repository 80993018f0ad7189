"""The terrain's tables as Python lists, for the scalar code of the explorers (shared, built once).

A memory update and a known-part test touch a handful of edges and tiles; indexing a numpy array
from Python costs far more than indexing a list, so those paths read list copies of the grid's
CSR table and of the vertex arrays. They are built once per terrain, kept in its grid's
`GridIndex.memo`, and shared read-only by every explorer of the terrain.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = ["ScalarTables", "scalar_tables"]


@dataclass(frozen=True, eq=False)
class ScalarTables:
    """Terrain and grid tables as Python lists (see the module docstring).

    Attributes:
        offsets: `GridIndex.tile_offsets`.
        tile_edges: `GridIndex.tile_edges`.
        tile_type: `GridIndex.tile_type` as ints.
        ncols: Grid columns.
        vx: Vertex x.
        vy: Vertex y.
        nxt: Next vertex on its ring (the end of the edge starting there).
        prv: Previous vertex on its ring.
        convex: `GridIndex.vertex_convex`.
        poly: Obstacle of each vertex.
    """

    offsets: list[int]
    tile_edges: list[int]
    tile_type: list[int]
    ncols: int
    vx: list[float]
    vy: list[float]
    nxt: list[int]
    prv: list[int]
    convex: list[bool]
    poly: list[int]


def scalar_tables(terrain: Terrain) -> ScalarTables:
    """The terrain's `ScalarTables`, kept in its grid's memo (built on first use)."""
    grid = terrain.grid
    got = grid.memo.get("scalar_tables")
    if got is None:
        got = ScalarTables(
            offsets=grid.tile_offsets.tolist(),
            tile_edges=grid.tile_edges.tolist(),
            tile_type=grid.tile_type.tolist(),
            ncols=grid.ncols,
            vx=terrain.vertices[:, 0].tolist(),
            vy=terrain.vertices[:, 1].tolist(),
            nxt=terrain.vertex_next.tolist(),
            prv=terrain.vertex_prev.tolist(),
            convex=grid.vertex_convex.tolist(),
            poly=terrain.vertex_polygon.tolist(),
        )
        grid.memo["scalar_tables"] = got
    return got
