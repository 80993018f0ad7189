"""The uniform grid over the terrain: the paper's MBP ("matrica za brz pristup", section 2).

Rows x columns of equal closed tiles cover ``[0, width] x [0, height]``. The tile of a point is
``(floor(x / tile_w), floor(y / tile_h))``, corrected against the exact borders and clamped into
the grid for points on the far border. Each tile lists every obstacle edge that touches it (its
border and corners included), found by rasterising each edge with the supercover walk
(`colony.geometry.raster`). Each tile then has a type:

- *crossed*: its edge list is not empty;
- *filled*: no edge touches it and its centre lies inside an obstacle (bounding circles first,
  then ray-casting point-in-polygon), so the whole closed tile lies in that obstacle's interior;
- *free*: no edge touches it and its centre lies outside every obstacle, so the whole closed tile
  is outside.

Storage is CSR (`colony.geometry.csr`): tile ``t = row * ncols + col`` owns
``tile_edges[tile_offsets[t]:tile_offsets[t + 1]]``, ascending edge indices.

For the point-in-obstacle query the grid also keeps, per tile, where a ray cast towards +x along
its row first reaches a tile that is not crossed (whose inside/outside status is known), and per
CSR entry whether the same edge is listed in the tile to the left; `colony.terrain.collision`
uses both to count ray crossings over a few tiles instead of the whole terrain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from colony.geometry.circle import points_in_disc
from colony.geometry.csr import expand_ranges, gather_rows, offsets_from_owners
from colony.geometry.pip import points_in_ring
from colony.geometry.primitives import orient2d
from colony.geometry.raster import Lattice, cell_index, cell_index_low, supercover_many

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = ["DEFAULT_TILE_FACTOR", "GridIndex", "TileType"]

# Default tile side as a multiple of the mean edge length. Measured on three generated terrains
# (see the docstring of tests/terrain/test_grid.py): smaller tiles walk more tiles per segment,
# larger ones gather more edges per tile; 1.0-2.0 is a flat optimum whose best point depends on
# the terrain (many small obstacles favour ~1, one long chain ~2). 1.25 lost at most ~20 % to the
# best factor on any workload measured.
DEFAULT_TILE_FACTOR = 1.25
# Upper bound on the number of tiles, so that a terrain of very short edges stays in memory.
MAX_TILES = 1 << 22
# Budget of point x edge predicate evaluations per numpy pass when classifying tile centres.
_PIP_BATCH = 1 << 21


class TileType(IntEnum):
    """Kind of a tile (values stored in `GridIndex.tile_type`)."""

    FREE = 0
    CROSSED = 1
    FILLED = 2


@dataclass(frozen=True, eq=False)
class GridIndex:
    """Tiles over the terrain, each listing the edges that touch it (paper's MBP).

    Build with `GridIndex.build`; a terrain caches one as `Terrain.grid`.

    Attributes:
        lattice: Column and row borders (``xs[-1] == width``, ``ys[-1] == height``).
        tile_w: Tile width (``width / ncols``).
        tile_h: Tile height (``height / nrows``).
        tile_offsets: ``(ncols * nrows + 1,)`` int64 CSR offsets; tile ``t = row * ncols + col``.
        tile_edges: ``(e,)`` int64 edge indices, ascending within each tile.
        tile_type: ``(ncols * nrows,)`` int8 `TileType` values.
        entry_left_dup: ``(e,)`` bool, per CSR entry: the same edge is listed in the tile to the
            left (same row). Lets a ray along a row count each edge once without sorting.
        ray_stop: ``(ncols * nrows,)`` int64: the first column at or right of the tile's column,
            in its row, whose tile is not crossed; ``ncols`` if there is none.
        ray_stop_inside: ``(ncols * nrows,)`` bool: that tile is filled (False past the row end).
        vertex_convex: ``(n,)`` bool: the interior angle at the vertex is at most 180 degrees.
        edge_mid: ``(n, 2)`` midpoint of each edge (centre of its bounding circle).
        edge_half: ``(n,)`` half the length of each edge (radius of its bounding circle).
        edge_coords: ``(4, n)`` rows ``ux, uy, wx, wy``: start and end of every edge as contiguous
            coordinate arrays (edge ``i`` starts at vertex ``i``, so rows 0-1 are the vertices).
    """

    lattice: Lattice
    tile_w: float
    tile_h: float
    tile_offsets: np.ndarray
    tile_edges: np.ndarray
    tile_type: np.ndarray
    entry_left_dup: np.ndarray
    ray_stop: np.ndarray
    ray_stop_inside: np.ndarray
    vertex_convex: np.ndarray
    edge_mid: np.ndarray
    edge_half: np.ndarray
    edge_coords: np.ndarray

    # ------------------------------------------------------------------ construction

    @staticmethod
    def default_tile_size(terrain: Terrain) -> float:
        """`DEFAULT_TILE_FACTOR` times the mean edge length (a 16th of the larger side if none)."""
        if terrain.n_vertices == 0:
            return max(terrain.width, terrain.height) / 16.0
        seg = terrain.edge_segments
        mean = float(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1).mean())
        return DEFAULT_TILE_FACTOR * mean

    @classmethod
    def build(cls, terrain: Terrain, tile_size: float | None = None) -> GridIndex:
        """Rasterise every edge of the terrain and classify the tiles.

        Args:
            terrain: The terrain.
            tile_size: Wanted tile side; the grid takes ``ceil(width / tile_size)`` columns and
                ``ceil(height / tile_size)`` rows, so tiles are at most this big (and slightly
                rectangular). Default: `default_tile_size`. The tile count is capped at
                `MAX_TILES` by growing the tiles.

        Returns:
            The grid.
        """
        size = cls.default_tile_size(terrain) if tile_size is None else float(tile_size)
        if not (math.isfinite(size) and size > 0):
            raise ValueError(f"tile_size: must be a positive number, got {tile_size!r}")
        w, h = terrain.width, terrain.height
        size = max(size, math.sqrt(w * h / MAX_TILES))
        ncols = max(1, math.ceil(w / size))
        nrows = max(1, math.ceil(h / size))
        while ncols * nrows > MAX_TILES:  # ceil may overshoot the cap by a row or a column
            ncols, nrows = max(1, ncols - 1), max(1, nrows - 1)
        lattice = Lattice.uniform(w, h, ncols, nrows)
        ntiles = ncols * nrows

        seg = terrain.edge_segments
        edge, col, row = supercover_many(seg[:, 0], seg[:, 1], lattice)
        tile = row * ncols + col
        order = np.lexsort((edge, tile))
        tile_edges = edge[order]
        tile_of_entry = tile[order]
        offsets = offsets_from_owners(tile_of_entry, ntiles)

        # Same edge in the left neighbour: in (row, edge, col) order an edge's tiles in one row are
        # one run of consecutive columns (a segment meets a row band in one piece).
        by_row_edge = np.lexsort((col, edge, row))
        r_s, e_s, c_s = row[by_row_edge], edge[by_row_edge], col[by_row_edge]
        dup_sorted = np.zeros(len(edge), dtype=bool)
        dup_sorted[1:] = (r_s[1:] == r_s[:-1]) & (e_s[1:] == e_s[:-1]) & (c_s[1:] == c_s[:-1] + 1)
        dup = np.empty_like(dup_sorted)
        dup[by_row_edge] = dup_sorted
        entry_left_dup = dup[order]

        tile_type = np.full(ntiles, TileType.FREE, dtype=np.int8)
        tile_type[np.diff(offsets) > 0] = TileType.CROSSED
        empty = np.nonzero(tile_type == TileType.FREE)[0]
        inside = _centres_inside(terrain, lattice, empty)
        tile_type[empty[inside]] = TileType.FILLED

        # First non-crossed column at or right of each tile, per row (a reversed running minimum).
        grid_types = tile_type.reshape(nrows, ncols)
        cols = np.broadcast_to(np.arange(ncols), (nrows, ncols))
        stop_here = np.where(grid_types != TileType.CROSSED, cols, ncols)
        ray_stop = np.minimum.accumulate(stop_here[:, ::-1], axis=1)[:, ::-1]
        stop_type = np.take_along_axis(
            np.concatenate([grid_types, np.full((nrows, 1), TileType.FREE, np.int8)], axis=1),
            ray_stop,
            axis=1,
        )
        ray_stop_inside = stop_type == TileType.FILLED

        v = terrain.vertices
        if len(v):
            turn = orient2d(v[terrain.vertex_prev], v, v[terrain.vertex_next])
        else:
            turn = np.zeros(0, dtype=np.int8)
        edge_mid = 0.5 * (seg[:, 0] + seg[:, 1])
        edge_half = 0.5 * np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)

        arrays = {
            "tile_offsets": offsets,
            "tile_edges": tile_edges,
            "tile_type": tile_type,
            "entry_left_dup": entry_left_dup,
            "ray_stop": np.ascontiguousarray(ray_stop.reshape(-1), dtype=np.int64),
            "ray_stop_inside": np.ascontiguousarray(ray_stop_inside.reshape(-1)),
            "vertex_convex": turn >= 0,
            "edge_mid": edge_mid.reshape(-1, 2),
            "edge_half": edge_half,
            "edge_coords": np.ascontiguousarray(seg.reshape(-1, 4).T),
        }
        for arr in arrays.values():
            arr.setflags(write=False)
        return cls(lattice=lattice, tile_w=w / ncols, tile_h=h / nrows, **arrays)

    # ------------------------------------------------------------------ geometry

    @property
    def ncols(self) -> int:
        """Number of columns."""
        return self.lattice.ncols

    @property
    def nrows(self) -> int:
        """Number of rows."""
        return self.lattice.nrows

    @cached_property
    def memo(self) -> dict[str, Any]:
        """Per-grid store for tables derived from the grid, built once by their users.

        `colony.terrain.collision` keeps its Python-list copies of the arrays here (its scalar
        queries read them on every call); an attribute of the grid is cheaper to reach than a
        weak dictionary keyed by it, and it lives and dies with the grid.
        """
        return {}

    @property
    def n_tiles(self) -> int:
        """Number of tiles."""
        return self.lattice.ncols * self.lattice.nrows

    def tile_of(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Column and row of the (half-open) tile of each point, clamped into the grid.

        Args:
            points: ``(k, 2)`` points (or one ``(2,)`` point).

        Returns:
            ``(col, row)`` int64 arrays of shape ``(k,)`` (or 0-d for one point).
        """
        p = np.asarray(points, dtype=np.float64)
        lat = self.lattice
        col = np.minimum(np.maximum(cell_index(p[..., 0], lat.xs, lat.xs_pad), 0), lat.ncols - 1)
        row = np.minimum(np.maximum(cell_index(p[..., 1], lat.ys, lat.ys_pad), 0), lat.nrows - 1)
        return col, row

    def tile_id(self, col: np.ndarray, row: np.ndarray) -> np.ndarray:
        """Flat tile index ``row * ncols + col``."""
        return np.asarray(row) * self.lattice.ncols + np.asarray(col)

    def tile_centres(self) -> np.ndarray:
        """``(n_tiles, 2)`` centre of every tile, in flat tile order."""
        return _centres(self.lattice, np.arange(self.n_tiles))

    def tile_edges_of(self, tile: int) -> np.ndarray:
        """The edges listed in one tile (flat index), ascending."""
        return self.tile_edges[self.tile_offsets[tile] : self.tile_offsets[tile + 1]]

    def edges_of_tiles(self, tiles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gather the edge lists of many tiles: ``(owner, entry, edge)`` (see `gather_rows`)."""
        return gather_rows(self.tile_offsets, self.tile_edges, tiles)

    def tiles_of_segments(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tiles touched by many segments: ``(seg, tile)`` sorted by segment then tile."""
        seg, col, row = supercover_many(a, b, self.lattice)
        return seg, row * self.lattice.ncols + col

    def tiles_of_boxes(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tiles meeting closed axis-aligned boxes (the circle query's bounding squares).

        Args:
            lo: ``(k, 2)`` lower-left corners.
            hi: ``(k, 2)`` upper-right corners.

        Returns:
            ``(box, tile)`` int64 arrays, sorted by box then tile.
        """
        lat = self.lattice
        lo = np.asarray(lo, dtype=np.float64).reshape(-1, 2)
        hi = np.asarray(hi, dtype=np.float64).reshape(-1, 2)
        c0 = np.maximum(cell_index_low(lo[:, 0], lat.xs, lat.xs_pad), 0)
        c1 = np.minimum(cell_index(hi[:, 0], lat.xs, lat.xs_pad), lat.ncols - 1)
        r0 = np.maximum(cell_index_low(lo[:, 1], lat.ys, lat.ys_pad), 0)
        r1 = np.minimum(cell_index(hi[:, 1], lat.ys, lat.ys_pad), lat.nrows - 1)
        nc = np.maximum(c1 - c0 + 1, 0)
        nr = np.maximum(r1 - r0 + 1, 0)
        box, local = expand_ranges(np.zeros_like(nc), nc * nr)
        width = nc[box]
        return box, (r0[box] + local // width) * lat.ncols + c0[box] + local % width


def _centres(lattice: Lattice, tiles: np.ndarray) -> np.ndarray:
    col = tiles % lattice.ncols
    row = tiles // lattice.ncols
    cx = 0.5 * (lattice.xs[col] + lattice.xs[col + 1])
    cy = 0.5 * (lattice.ys[row] + lattice.ys[row + 1])
    return np.stack([cx, cy], axis=1)


def _centres_inside(terrain: Terrain, lattice: Lattice, tiles: np.ndarray) -> np.ndarray:
    """Whether each tile's centre lies strictly inside an obstacle.

    The paper's order: only obstacles whose smallest enclosing circle holds the centre are tested,
    by ray casting (`colony.geometry.pip`), in batches of at most ``_PIP_BATCH`` predicate
    evaluations.
    """
    inside = np.zeros(len(tiles), dtype=bool)
    if len(tiles) == 0 or terrain.n_obstacles == 0:
        return inside
    centres = _centres(lattice, tiles)
    # Position of each candidate tile in `tiles`, to pick those under a circle by tile block.
    lookup = np.full(lattice.ncols * lattice.nrows, -1, dtype=np.int64)
    lookup[tiles] = np.arange(len(tiles))
    for p, (cx, cy, r) in enumerate(terrain.enclosing_circles):
        c0 = max(int(cell_index_low(cx - r, lattice.xs, lattice.xs_pad)), 0)
        c1 = min(int(cell_index(cx + r, lattice.xs, lattice.xs_pad)), lattice.ncols - 1)
        r0 = max(int(cell_index_low(cy - r, lattice.ys, lattice.ys_pad)), 0)
        r1 = min(int(cell_index(cy + r, lattice.ys, lattice.ys_pad)), lattice.nrows - 1)
        if c0 > c1 or r0 > r1:
            continue
        block = (np.arange(r0, r1 + 1)[:, None] * lattice.ncols + np.arange(c0, c1 + 1)).ravel()
        cand = lookup[block]
        cand = cand[cand >= 0]
        cand = cand[points_in_disc(centres[cand], (cx, cy), r)]
        if cand.size == 0:
            continue
        ring = terrain.vertices[terrain.ring_start[p] : terrain.ring_start[p + 1]]
        step = max(1, _PIP_BATCH // len(ring))
        for s in range(0, len(cand), step):
            part = cand[s : s + step]
            inside[part] |= points_in_ring(centres[part], ring)
    return inside
