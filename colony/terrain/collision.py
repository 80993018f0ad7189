"""Collision queries on a terrain, through its grid (the paper's section 2).

- **Free segments** (`segments_free`, `is_free`): a segment is free when no point of it lies in the
  interior of an obstacle (product glossary). Touching a vertex, running along an edge, ending on
  the boundary are free.
- **Points** (`contains_points`, `contains`): strictly inside an obstacle; the boundary is outside.
- **Circles** (`edges_in_circles`, `vertices_in_circles` and their one-circle forms): the edges
  and vertices meeting a closed disc: the explorer's view.

Each query has implementations of one set of rules, with identical answers:

- *vectorised* (``_segments_free_vec``, ``_contains_points_vec``, ``_edges_in_circles_vec``,
  ``_vertices_in_circles_vec``): the grid's CSR lists are gathered for all queries at once, and
  the tests run as numpy passes over all (query, candidate edge) pairs;
- *compiled* (segments and points only; `colony.terrain.kernels`): the same tests one query at a
  time, compiled with numba, over packed copies of the grid's arrays (built once per grid and
  kept in `GridIndex.memo`);
- *scalar*: the same tests in plain Python over Python-list copies of the grid's arrays
  (``_Tables``, also kept in the memo), one query at a time. For segments and points this is the
  exact fallback of the compiled form (``_free_xy_py``, ``_contains_xy_py``), which answers
  "unsure" where its floating-point orientation filter cannot decide a sign (rare; see
  `colony.terrain.kernels`); for circles it is the small-query path.

A numpy pass costs a microsecond or so per numpy call whatever the size, and the vectorised forms
make a hundred or more of them, so small queries take the compiled or scalar path; the SCALAR_*
constants below hold the crossovers and what was measured. The one-query forms (`is_free`,
`contains`, `edges_in_circle`, `vertices_in_circle`) never take the vectorised path unless one
query is large. Segment and point decisions are exact (`colony.geometry.primitives.orient2d`);
circle decisions are floating point, the same floating-point operations in the same order on
every path.

How a segment is decided, exactly:

1. Its supercover. A *filled* tile touched means a point in an obstacle's interior: not free.
2. The candidate edges are those of its *crossed* tiles: every edge the segment touches is one.
   A proper crossing of a candidate means not free.
3. Without proper crossings, the segment can still enter an interior where it meets the boundary:
   at a vertex (the segment's direction, forwards or backwards, points strictly into the angle
   of the obstacle there), or with an end point on an edge's inside and the rest of the segment on
   the obstacle's side. Each is one or two orientation signs.
4. If none of that happens and the segment meets no edge at all, it lies wholly in one obstacle or
   wholly outside: outside if it touches a *free* tile, else decided by its first end point.

That is complete: where a segment's stretch inside an obstacle ends there is either an end point
of the segment strictly inside (case 4 or a crossing) or a boundary point of one of the kinds of
case 3. Collinear overlaps with edges need no special case: they are boundary, and where they end
the segment is at a vertex.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from colony.geometry.circle import segments_meet_disc
from colony.geometry.csr import expand_ranges, gather_rows, offsets_from_owners
from colony.geometry.primitives import orient2d_scalar, orient2d_xy
from colony.geometry.raster import (
    Lattice,
    box_cells_scalar,
    point_cell_scalar,
    supercover_many,
    supercover_tiles,
)
from colony.terrain.grid import TileType
from colony.terrain.kernels import (
    UNSURE,
    build_kernel_tables,
    contains_kernel,
    contains_many_kernel,
    free_kernel,
    free_many_kernel,
    segments_cost,
)

if TYPE_CHECKING:
    from colony.terrain.grid import GridIndex
    from colony.terrain.terrain import Terrain

__all__ = [
    "contains",
    "contains_points",
    "edges_in_circle",
    "edges_in_circles",
    "is_free",
    "kernel_tables",
    "segments_free",
    "vertices_in_circle",
    "vertices_in_circles",
]

# Segments per chunk are chosen so that one chunk rasterises to about this many tiles: enough to
# amortise numpy's per-call overhead, small enough to keep the pair arrays in cache-sized memory.
CHUNK_TILES = 1 << 16
_FILLED = np.int8(TileType.FILLED)
_CROSSED = np.int8(TileType.CROSSED)
_FREE = np.int8(TileType.FREE)


# Tile kinds as plain ints, for the scalar paths (comparing with numpy scalars is slow).
_FILLED_INT = int(TileType.FILLED)
_CROSSED_INT = int(TileType.CROSSED)
_FREE_INT = int(TileType.FREE)

# A query through numpy pays about a microsecond per numpy call, and the vectorised forms make
# a hundred or more of them whatever the number of queries (~130 us for points, ~150 us for a
# disc, ~250 us for segments). Small queries therefore run the same rules one at a time: for
# segments and points compiled (`colony.terrain.kernels`), for circles in plain Python, and the
# vectorised code takes over where it is faster. Every path gives identical answers, so the
# constants only move the cost. Measured (CPU time, the machine shared) on generated terrains of
# 500 and 5000 vertices (tiles of ~28 units, ~2 edges per crossed tile).
#
# `is_free` and `segments_free` run compiled, with no cut-over by candidate edges: the kernel
# costs ~0.5 us per call (most of it numba's dispatch) plus ~5-20 ns per tile walked, ~0.2-0.4
# us per segment in a batch, against ~1.5-6 us per segment for the vectorised pass even at 4096
# segments (its best case): the compiled path was faster at every batch size and segment length
# measured (1 to 65536 segments, lengths 4 to 2000, vertex-to-vertex segments). SCALAR_MAX_EDGES
# applies only to the pure-Python fallback (``_free_xy_py``): a segment gathering more candidate
# edges than this goes from there to the vectorised code.
SCALAR_MAX_EDGES = 256
# `segments_free`: every batch goes to the kernel (no crossover is left, see above). The limits
# of the former plain-Python path (8 segments always, up to 64 within a budget of 530 tiles
# walked) are lifted: that measured ~6 % less per forager-step on the reference run
# (valley.toml, 50 explorers: ~108-114 us against ~115-123 us) and 0.23 s instead of ~0.75 s of
# segments_free in the visibility build of a 5000-vertex terrain. The vectorised pass stays
# for non-finite input and as the kernel's test oracle.
SCALAR_ALWAYS_SEGMENTS = 8
SCALAR_MAX_SEGMENTS = math.inf
SCALAR_SEGMENT_TILES = 6.0
SCALAR_SEGMENTS_BUDGET = math.inf
# `contains_points`: every batch goes to the kernel (~0.07 us a point in a batch, ~0.4 us per
# call, against ~0.15-0.2 us a point for the vectorised pass at 4096 points, 100k included).
SCALAR_MAX_POINTS = math.inf
# `edges_in_circle`, `vertices_in_circle`: a disc gathering more candidates (the distinct edges of
# the crossed tiles of its bounding square) than this goes to the vectorised code. In Python an
# edge candidate costs ~0.5 us and a vertex candidate ~0.3 us; the vectorised form costs
# ~150 us plus ~0.6 us per candidate (it enumerates every tile of the square).
SCALAR_MAX_CIRCLE_EDGES = 768
SCALAR_MAX_CIRCLE_VERTICES = 1536
# `edges_in_circles`, `vertices_in_circles`: up to SCALAR_MAX_CIRCLES discs run one by one when
# their bounding squares hold at most SCALAR_CIRCLES_TILES tiles in all (~0.2 us per tile and
# ~3 us per disc in Python): about 32 discs of radius 30, 10 of radius 100, 3 of radius 200.
SCALAR_MAX_CIRCLES = 32
SCALAR_CIRCLES_TILES = 800.0


@dataclass(frozen=True, eq=False)
class _Tables:
    """The grid and terrain arrays the scalar queries read, as Python lists and tuples.

    Attributes:
        lattice: The grid's lattice.
        ncols: Grid columns.
        width: Terrain width.
        height: Terrain height.
        inv_tile_w: ``1 / tile_w`` (cost estimates only).
        inv_tile_h: ``1 / tile_h``.
        tile_type: Per tile, its `TileType` as an int.
        tile_edges: Per tile, its edges (``()`` unless crossed).
        ray_edges: Per tile, its edges that are not listed in the tile to its left as well
            (`GridIndex.entry_left_dup`).
        ray_stop: `GridIndex.ray_stop`.
        ray_stop_inside: `GridIndex.ray_stop_inside`.
        seg: Per edge ``(ux, uy, wx, wy, xmin, xmax, ymin, ymax)``: end points and bounding box.
        disc: Per edge ``(mid_x, mid_y, half, ux, uy, dx, dy, dd)``: bounding circle, start,
            direction ``w - u`` and its squared length, as `point_segment_distance_sq`
            computes them (the same operations, so the same floats).
        vx: Vertex x.
        vy: Vertex y.
        prv: Previous vertex of each vertex on its ring.
        convex: `GridIndex.vertex_convex`.
    """

    lattice: Lattice
    ncols: int
    width: float
    height: float
    inv_tile_w: float
    inv_tile_h: float
    tile_type: list[int]
    tile_edges: list[tuple[int, ...]]
    ray_edges: list[tuple[int, ...]]
    ray_stop: list[int]
    ray_stop_inside: list[bool]
    seg: list[tuple[float, float, float, float, float, float, float, float]]
    disc: list[tuple[float, float, float, float, float, float, float, float]]
    vx: list[float]
    vy: list[float]
    prv: list[int]
    convex: list[bool]


def _tables(terrain: Terrain) -> _Tables:
    """The terrain's `_Tables`, kept in its grid's `GridIndex.memo`."""
    grid = terrain.grid
    tables = grid.memo.get("collision")
    if tables is None:
        tables = _build_tables(terrain, grid)
        grid.memo["collision"] = tables
    return tables


def _kernel_tables(terrain: Terrain) -> np.ndarray | None:
    """The terrain's packed kernel tables (`build_kernel_tables`), kept in its grid's
    `GridIndex.memo`; None for a terrain without obstacles (every query is then trivial)."""
    grid = terrain.grid
    tables = grid.memo.get("collision_kernels")
    if tables is None and terrain.n_vertices:
        tables = build_kernel_tables(terrain, grid)
        grid.memo["collision_kernels"] = tables
    return tables


def kernel_tables(terrain: Terrain) -> np.ndarray | None:
    """The packed tables the compiled kernels read (`colony.terrain.kernels`), or None.

    Built once per terrain and shared (kept in its grid's memo). A caller deciding many single
    segments on Python floats may call ``free_kernel(ax, ay, bx, by, tables)`` itself, saving
    `is_free`'s conversions; where that answers `UNSURE` it must ask `is_free` (the exact
    fallback). None for a terrain without obstacles (every segment is free).
    """
    return _kernel_tables(terrain)


def _build_tables(terrain: Terrain, grid: GridIndex) -> _Tables:
    offsets = grid.tile_offsets.tolist()
    edges = grid.tile_edges.tolist()
    left_dup = grid.entry_left_dup.tolist()
    tile_edges = [tuple(edges[s:e]) for s, e in itertools.pairwise(offsets)]
    ray_edges = [
        tuple(edges[k] for k in range(s, e) if not left_dup[k]) if e - s else ()
        for s, e in itertools.pairwise(offsets)
    ]
    ux, uy, wx, wy = (row.tolist() for row in grid.edge_coords)
    seg = [
        (a, b, c, d, min(a, c), max(a, c), min(b, d), max(b, d))
        for a, b, c, d in zip(ux, uy, wx, wy, strict=True)
    ]
    disc = []
    for mx, my, h, a, b, c, d in zip(
        grid.edge_mid[:, 0].tolist(),
        grid.edge_mid[:, 1].tolist(),
        grid.edge_half.tolist(),
        ux,
        uy,
        wx,
        wy,
        strict=True,
    ):
        dx, dy = c - a, d - b
        disc.append((mx, my, h, a, b, dx, dy, dx * dx + dy * dy))
    return _Tables(
        lattice=grid.lattice,
        ncols=grid.ncols,
        width=float(terrain.width),
        height=float(terrain.height),
        inv_tile_w=1.0 / grid.tile_w,
        inv_tile_h=1.0 / grid.tile_h,
        tile_type=grid.tile_type.tolist(),
        tile_edges=tile_edges,
        ray_edges=ray_edges,
        ray_stop=grid.ray_stop.tolist(),
        ray_stop_inside=grid.ray_stop_inside.tolist(),
        seg=seg,
        disc=disc,
        vx=terrain.vertices[:, 0].tolist(),
        vy=terrain.vertices[:, 1].tolist(),
        prv=terrain.vertex_prev.tolist(),
        convex=grid.vertex_convex.tolist(),
    )


def _as_points(points: np.ndarray) -> np.ndarray:
    return np.asarray(points, dtype=np.float64).reshape(-1, 2)


# ---------------------------------------------------------------------- points


def contains_points(terrain: Terrain, points: np.ndarray) -> np.ndarray:
    """Whether each point lies strictly inside an obstacle (on the boundary is False).

    Args:
        terrain: The terrain.
        points: ``(k, 2)`` points; points outside the terrain rectangle give False.

    Returns:
        ``(k,)`` boolean array.
    """
    p = _as_points(points)
    if terrain.n_vertices == 0 or len(p) == 0:
        return np.zeros(len(p), dtype=bool)
    if len(p) <= SCALAR_MAX_POINTS:
        codes = contains_many_kernel(np.ascontiguousarray(p), _kernel_tables(terrain))
        out = codes == 1
        unsure = (codes == UNSURE).nonzero()[0]
        if unsure.size:  # an orientation the filter could not decide: exactly, in Python
            t = _tables(terrain)
            for i in unsure.tolist():
                out[i] = _contains_xy_py(t, float(p[i, 0]), float(p[i, 1]))
        return out
    return _contains_points_vec(terrain, p)


def _contains_points_vec(terrain: Terrain, p: np.ndarray) -> np.ndarray:
    out = np.zeros(len(p), dtype=bool)
    grid = terrain.grid
    in_rect = (p[:, 0] >= 0) & (p[:, 0] <= terrain.width)
    in_rect &= (p[:, 1] >= 0) & (p[:, 1] <= terrain.height)
    idx = in_rect.nonzero()[0]
    col, row = grid.tile_of(p[idx])
    tile = row * grid.ncols + col
    kind = grid.tile_type[tile]
    out[idx[kind == _FILLED]] = True
    crossed = kind == _CROSSED
    if crossed.any():
        out[idx[crossed]] = _inside_crossed(
            terrain, grid, p[idx[crossed]], col[crossed], tile[crossed]
        )
    return out


def contains(terrain: Terrain, point: np.ndarray) -> bool:
    """Whether one point lies strictly inside an obstacle (see `contains_points`)."""
    px, py = float(point[0]), float(point[1])
    tables = _kernel_tables(terrain)
    if tables is None:
        return False
    code = contains_kernel(px, py, tables)
    if code == UNSURE:  # in the rectangle, an orientation the filter could not decide
        return _contains_xy_py(_tables(terrain), px, py)
    return code == 1


def _contains_xy_py(t: _Tables, px: float, py: float) -> bool:
    """`contains` for a point of the terrain rectangle, in Python (`_inside_crossed`'s rule).

    The exact reference of `contains_kernel`, and its fallback where that one is unsure.
    """
    col, row = point_cell_scalar(px, py, t.lattice)
    tile = row * t.ncols + col
    kind = t.tile_type[tile]
    if kind != _CROSSED_INT:
        return kind == _FILLED_INT
    seg = t.seg
    parity = t.ray_stop_inside[tile]
    # The point's own tile: every edge, and a point on one of them is on the boundary.
    for e in t.tile_edges[tile]:
        ux, uy, wx, wy, xlo, xhi, ylo, yhi = seg[e]
        side = orient2d_scalar(ux, uy, wx, wy, px, py)
        if side == 0:
            if xlo <= px <= xhi and ylo <= py <= yhi:
                return False  # on the boundary
            continue
        w_above = wy > py
        if (uy > py) != w_above and (side > 0) == w_above:
            parity = not parity
    # The rest of the ray: each edge once; one that does not straddle the ray's line cannot
    # cross it (the half-open rule), whatever its orientation sign.
    ray_edges = t.ray_edges
    for j in range(tile + 1, tile + t.ray_stop[tile] - col):
        for e in ray_edges[j]:
            ux, uy, wx, wy = seg[e][:4]
            w_above = wy > py
            if (uy > py) == w_above:
                continue
            side = orient2d_scalar(ux, uy, wx, wy, px, py)
            if side != 0 and (side > 0) == w_above:
                parity = not parity
    return parity


def _inside_crossed(
    terrain: Terrain, grid: GridIndex, p: np.ndarray, col: np.ndarray, tile: np.ndarray
) -> np.ndarray:
    """Point-in-obstacle for points in crossed tiles, by a short ray along the tile row.

    The ray runs towards +x to the first tile of the row that is not crossed, whose status is
    known (`GridIndex.ray_stop`); every edge the ray crosses before it is listed in one of the
    tiles on the way, and no edge listed there crosses the ray beyond it (that edge would have to
    touch the stop tile). So the status is the stop tile's, flipped by the parity of the crossings
    counted over those tiles, each edge once (`GridIndex.entry_left_dup`). The crossing test is
    the exact half-open rule of `colony.geometry.pip.ray_crosses`; a point on an edge is caught in
    its own tile, where all edges through it are listed.
    """
    stop = grid.ray_stop[tile]
    point_of_tile, ray_tiles = expand_ranges(tile, stop - col)
    owner, entry, edge = gather_rows(grid.tile_offsets, grid.tile_edges, ray_tiles)
    pt = point_of_tile[owner]
    first = ray_tiles[owner] == tile[pt]
    keep = first | ~grid.entry_left_dup[entry]
    pt, edge, first = pt[keep], edge[keep], first[keep]
    coords = grid.edge_coords
    ux, uy, wx, wy = coords[0][edge], coords[1][edge], coords[2][edge], coords[3][edge]
    qx, qy = p[:, 0][pt], p[:, 1][pt]
    # Inlined pip.ray_crosses, sharing the orientation sign with the on-boundary test.
    side = orient2d_xy(ux, uy, wx, wy, qx, qy)
    w_above = wy > qy
    crosses = ((uy > qy) != w_above) & np.where(w_above, side > 0, side < 0)
    parity = np.bincount(pt[crosses], minlength=len(p)) & 1
    on = first & (side == 0)
    on[on] = _in_box_xy(qx[on], qy[on], ux[on], uy[on], wx[on], wy[on])
    boundary = np.zeros(len(p), dtype=bool)
    boundary[pt[on]] = True
    return ((parity == 1) ^ grid.ray_stop_inside[tile]) & ~boundary


# ---------------------------------------------------------------------- segments


def segments_free(
    terrain: Terrain, a: np.ndarray, b: np.ndarray, *, chunk_tiles: int = CHUNK_TILES
) -> np.ndarray:
    """Whether each segment a[i]-b[i] is free: no point of it in an obstacle's interior.

    Args:
        terrain: The terrain.
        a: ``(k, 2)`` segment starts.
        b: ``(k, 2)`` segment ends (``a[i] == b[i]`` is a point: free unless strictly inside).
        chunk_tiles: Approximate tiles rasterised per numpy pass (memory/speed trade-off).

    Returns:
        ``(k,)`` boolean array.
    """
    a = _as_points(a)
    b = _as_points(b)
    if a.shape != b.shape:
        raise ValueError(f"a and b must have the same shape, got {a.shape} and {b.shape}")
    k = len(a)
    if terrain.n_vertices == 0 or k == 0:
        return np.ones(k, dtype=bool)
    if k <= SCALAR_MAX_SEGMENTS:
        free = _segments_free_scalar(terrain, a, b)
        if free is not None:
            return free
    return _segments_free_vec(terrain, a, b, chunk_tiles)


def _segments_free_scalar(terrain: Terrain, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """`segments_free` one segment at a time, compiled (`free_many_kernel`), or None where the
    vectorised pass is to take the batch (see SCALAR_MAX_SEGMENTS) or a coordinate sum is not
    finite (left to the vectorised code, whose behaviour on those is its own)."""
    seg = np.concatenate([a, b], axis=1)
    if len(seg) > SCALAR_ALWAYS_SEGMENTS:
        grid = terrain.grid
        start = SCALAR_SEGMENT_TILES * len(seg)
        cost = segments_cost(seg, start, 1.0 / grid.tile_w, 1.0 / grid.tile_h)
        if not cost <= SCALAR_SEGMENTS_BUDGET:  # NaN included
            return None
    codes = free_many_kernel(seg, _kernel_tables(terrain))
    out = codes == 1
    unsure = (codes >= UNSURE).nonzero()[0]
    if unsure.size:
        if codes[unsure].max() > UNSURE:  # a non-finite sum (also huge finite values)
            return None
        t = _tables(terrain)
        for i in unsure.tolist():  # a sign the kernel's filter could not decide: in Python
            ax, ay, bx, by = seg[i].tolist()
            out[i] = _free_xy_py(terrain, t, ax, ay, bx, by)
    return out


def _segments_free_vec(
    terrain: Terrain, a: np.ndarray, b: np.ndarray, chunk_tiles: int = CHUNK_TILES
) -> np.ndarray:
    """`segments_free` in numpy passes (a and b ``(k, 2)`` float arrays, k > 0)."""
    k = len(a)
    grid = terrain.grid
    out = np.empty(k, dtype=bool)
    # A zero-length segment is a point: free unless strictly inside (and its orientation tests
    # would all be degenerate zeros, the slow exact case).
    point = (a[:, 0] == b[:, 0]) & (a[:, 1] == b[:, 1])
    if point.any():
        out[point] = ~_contains_points_vec(terrain, a[point])
        rest = (~point).nonzero()[0]
        if rest.size:
            out[rest] = _segments_free_vec(terrain, a[rest], b[rest], chunk_tiles)
        return out
    # Expected tiles per segment (columns plus rows crossed, plus end tiles), to cut chunks.
    d = np.abs(b - a)
    cols = np.minimum(d[:, 0] / grid.tile_w, grid.ncols)  # a segment walks at most the grid
    rows = np.minimum(d[:, 1] / grid.tile_h, grid.nrows)
    cost = (cols + rows + 3.0).cumsum()
    if cost[-1] <= chunk_tiles:  # one chunk (a NaN goes on to arange, which rejects it)
        return _free_chunk(terrain, grid, a, b)
    cuts = np.searchsorted(cost, np.arange(chunk_tiles, cost[-1], chunk_tiles))
    bounds = np.unique(np.concatenate([[0], cuts, [k]]))
    for s, e in itertools.pairwise(bounds):
        out[s:e] = _free_chunk(terrain, grid, a[s:e], b[s:e])
    return out


def is_free(terrain: Terrain, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether one segment is free (see `segments_free`; same rules, compiled)."""
    tables = _kernel_tables(terrain)
    if tables is None:
        return True
    ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
    code = free_kernel(ax, ay, bx, by, tables)
    if code == UNSURE:
        return _free_xy_py(terrain, _tables(terrain), ax, ay, bx, by)
    return code == 1


def _free_xy_py(terrain: Terrain, t: _Tables, ax: float, ay: float, bx: float, by: float) -> bool:
    """`is_free` on Python floats (the numbered rules of the module docstring), in Python.

    The exact reference of `free_kernel`, and its fallback where that one is unsure (an
    orientation its floating-point filter cannot decide, or huge or non-finite coordinates).
    """
    if ax == bx and ay == by:
        return not (0.0 <= ax <= t.width and 0.0 <= ay <= t.height and _contains_xy_py(t, ax, ay))
    tiles = supercover_tiles(ax, ay, bx, by, t.lattice)
    kinds = list(map(t.tile_type.__getitem__, tiles))
    if _FILLED_INT in kinds:
        return False
    candidates: set[int] = set()
    candidates.update(*map(t.tile_edges.__getitem__, tiles))
    if len(candidates) > SCALAR_MAX_EDGES:
        a = np.array([[ax, ay]])
        b = np.array([[bx, by]])
        return bool(_segments_free_vec(terrain, a, b)[0])
    touched = False
    seg = t.seg
    xlo, xhi = (ax, bx) if ax <= bx else (bx, ax)
    ylo, yhi = (ay, by) if ay <= by else (by, ay)
    for e in candidates:
        ux, uy, wx, wy, exlo, exhi, eylo, eyhi = seg[e]
        if exlo > xhi or exhi < xlo or eylo > yhi or eyhi < ylo:
            continue  # bounding boxes apart: no contact (the vectorised code's first filter)
        o_u = orient2d_scalar(ax, ay, bx, by, ux, uy)
        o_w = orient2d_scalar(ax, ay, bx, by, wx, wy)
        if o_u == o_w and o_u != 0:
            continue  # both ends strictly on one side
        o_a = orient2d_scalar(ux, uy, wx, wy, ax, ay)
        o_b = orient2d_scalar(ux, uy, wx, wy, bx, by)
        if o_u == -o_w and o_u != 0 and o_a == -o_b and o_a != 0:
            return False  # proper crossing
        if o_a == 0 and _strictly_inside_edge(ax, ay, ux, uy, wx, wy):
            touched = True
            if o_b > 0:
                return False  # starts on the edge and goes into the obstacle
        if o_b == 0 and _strictly_inside_edge(bx, by, ux, uy, wx, wy):
            touched = True
            if o_a > 0:
                return False
        if o_u == 0 and xlo <= ux <= xhi and ylo <= uy <= yhi:
            touched = True
            p = t.prv[e]
            px, py = t.vx[p], t.vy[p]
            convex = t.convex[e]
            for tx, ty, o_t in ((bx, by, o_b), (ax, ay, o_a)):
                if tx == ux and ty == uy:
                    continue
                left_out = o_t > 0  # orient(u, next, target), next being w
                left_in = orient2d_scalar(px, py, ux, uy, tx, ty) > 0
                if (left_out and left_in) if convex else (left_out or left_in):
                    return False  # through the vertex into the obstacle's angle
    if touched or _FREE_INT in kinds or not tiles:
        return True
    if not (0.0 <= ax <= t.width and 0.0 <= ay <= t.height):
        return True
    return not _contains_xy_py(t, ax, ay)


def _in_box(px: float, py: float, ux: float, uy: float, wx: float, wy: float) -> bool:
    """p lies in the closed bounding box of u and w."""
    return min(ux, wx) <= px <= max(ux, wx) and min(uy, wy) <= py <= max(uy, wy)


def _strictly_inside_edge(px: float, py: float, ux: float, uy: float, wx: float, wy: float) -> bool:
    """For p collinear with u-w: p lies on the edge and is neither end point."""
    if (px == ux and py == uy) or (px == wx and py == wy):
        return False
    return _in_box(px, py, ux, uy, wx, wy)


def _free_chunk(terrain: Terrain, grid: GridIndex, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    k = len(a)
    seg, col, row = supercover_many(a, b, grid.lattice)
    tile = row * grid.ncols + col
    kind = grid.tile_type[tile]
    filled = np.zeros(k, dtype=bool)
    filled[seg[kind == _FILLED]] = True
    touches_free = np.zeros(k, dtype=bool)
    touches_free[seg[kind == _FREE]] = True
    has_tile = np.zeros(k, dtype=bool)
    has_tile[seg] = True

    crossed = (kind == _CROSSED) & ~filled[seg]
    cand_seg, cand_tile = seg[crossed], tile[crossed]
    owner, _, edge = gather_rows(grid.tile_offsets, grid.tile_edges, cand_tile)
    blocked, touched = _segment_edge_pairs(terrain, grid, a, b, cand_seg[owner], edge)

    free = ~filled & ~blocked
    # No contact with any edge: the segment is wholly inside one obstacle or wholly outside.
    uniform = free & ~touched & has_tile & ~touches_free
    if uniform.any():
        free[uniform] = ~contains_points(terrain, a[uniform])
    return free


def _segment_edge_pairs(
    terrain: Terrain,
    grid: GridIndex,
    a: np.ndarray,
    b: np.ndarray,
    pair_seg: np.ndarray,
    edge: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Per segment: does it enter an interior at a candidate edge, does it touch any candidate.

    Works on separate coordinate arrays: gathers and arithmetic on contiguous 1-D arrays are
    several times faster than on ``(p, 2)`` slices.

    Returns:
        ``(blocked, touched)`` boolean arrays of length ``len(a)``.
    """
    k = len(a)
    blocked = np.zeros(k, dtype=bool)
    touched = np.zeros(k, dtype=bool)
    if len(edge) == 0:
        return blocked, touched
    coords = grid.edge_coords
    ux, uy, wx, wy = coords[0][edge], coords[1][edge], coords[2][edge], coords[3][edge]
    ax, ay = a[:, 0][pair_seg], a[:, 1][pair_seg]
    bx, by = b[:, 0][pair_seg], b[:, 1][pair_seg]
    # Bounding boxes apart: no contact. Cheaper than the orientations, and most pairs end here.
    near = (np.minimum(ux, wx) <= np.maximum(ax, bx)) & (np.maximum(ux, wx) >= np.minimum(ax, bx))
    near &= (np.minimum(uy, wy) <= np.maximum(ay, by)) & (np.maximum(uy, wy) >= np.minimum(ay, by))
    sel = near.nonzero()[0]
    pair_seg, edge = pair_seg[sel], edge[sel]
    ux, uy, wx, wy = ux[sel], uy[sel], wx[sel], wy[sel]
    ax, ay, bx, by = ax[sel], ay[sel], bx[sel], by[sel]
    o_u = orient2d_xy(ax, ay, bx, by, ux, uy)
    o_w = orient2d_xy(ax, ay, bx, by, wx, wy)
    # Both edge ends strictly on one side of the segment's line: no contact either.
    sel = ((o_u != o_w) | (o_u == 0)).nonzero()[0]
    if sel.size == 0:
        return blocked, touched
    pair_seg, edge, o_u, o_w = pair_seg[sel], edge[sel], o_u[sel], o_w[sel]
    ux, uy, wx, wy = ux[sel], uy[sel], wx[sel], wy[sel]
    ax, ay, bx, by = ax[sel], ay[sel], bx[sel], by[sel]
    o_a = orient2d_xy(ux, uy, wx, wy, ax, ay)
    o_b = orient2d_xy(ux, uy, wx, wy, bx, by)

    crossing = (o_u == -o_w) & (o_u != 0) & (o_a == -o_b) & (o_a != 0)
    # Contacts: the bounding boxes overlap already, so a collinear point lies on the other
    # segment iff it lies in that segment's box.
    u_on = (o_u == 0) & _in_box_xy(ux, uy, ax, ay, bx, by)
    a_inner = (o_a == 0) & _in_box_xy(ax, ay, ux, uy, wx, wy)
    a_inner &= ~(((ax == ux) & (ay == uy)) | ((ax == wx) & (ay == wy)))
    b_inner = (o_b == 0) & _in_box_xy(bx, by, ux, uy, wx, wy)
    b_inner &= ~(((bx == ux) & (by == uy)) | ((bx == wx) & (by == wy)))
    # An end point inside an edge: the obstacle lies left of its (counter-clockwise) edges.
    enter = crossing | (a_inner & (o_b > 0)) | (b_inner & (o_a > 0))

    at = u_on.nonzero()[0]
    if at.size:
        # The edge's start vertex lies on the segment: look along the segment from it, forwards
        # (towards b) and backwards (towards a), for a direction strictly inside the obstacle's
        # angle at that vertex. The outgoing edge is this edge (u -> w), so the side of the
        # target with respect to it is o_b or o_a already.
        vertex = terrain.edges[edge[at], 0]
        vx, vy = ux[at], uy[at]
        prev = terrain.vertex_prev[vertex]
        px, py = coords[0][prev], coords[1][prev]
        convex = grid.vertex_convex[vertex]
        into = np.zeros(at.size, dtype=bool)
        for tx, ty, o_t in ((bx[at], by[at], o_b[at]), (ax[at], ay[at], o_a[at])):
            valid = (tx != vx) | (ty != vy)
            left_out = o_t > 0
            left_in = orient2d_xy(px, py, vx, vy, tx, ty) > 0
            inside = np.where(convex, left_out & left_in, left_out | left_in)
            into |= valid & inside
        enter[at] |= into

    blocked[pair_seg[enter]] = True
    touched[pair_seg[crossing | u_on | a_inner | b_inner]] = True
    return blocked, touched


def _in_box_xy(
    px: np.ndarray, py: np.ndarray, ux: np.ndarray, uy: np.ndarray, wx: np.ndarray, wy: np.ndarray
) -> np.ndarray:
    """Whether p lies in the closed bounding box of u and w (coordinate arrays)."""
    return (
        (np.minimum(ux, wx) <= px)
        & (px <= np.maximum(ux, wx))
        & (np.minimum(uy, wy) <= py)
        & (py <= np.maximum(uy, wy))
    )


# ---------------------------------------------------------------------- circles


def _circle_candidates(
    terrain: Terrain, centers: np.ndarray, radius: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(circle, edge) pairs from the crossed tiles of each circle's bounding square.

    An edge listed in several of those tiles comes several times: the callers filter first and
    remove repeats from the (much smaller) set of hits, which is cheaper than sorting all pairs.
    """
    grid = terrain.grid
    box, tile = grid.tiles_of_boxes(centers - radius[:, None], centers + radius[:, None])
    crossed = (grid.tile_type[tile] == _CROSSED) & (radius[box] >= 0)
    box, tile = box[crossed], tile[crossed]
    owner, _, edge = grid.edges_of_tiles(tile)
    return box[owner], edge


def _distinct_csr(owner: np.ndarray, value: np.ndarray, n_owners: int, n_values: int):
    """Sorted distinct (owner, value) pairs as CSR ``(offsets, values)``."""
    n = max(n_values, 1)
    key = owner * n + value
    key.sort()
    keep = np.empty(len(key), dtype=bool)
    keep[:1] = True
    np.not_equal(key[1:], key[:-1], out=keep[1:])  # np.unique's rule, without its overhead
    owner, value = np.divmod(key[keep], n)
    return offsets_from_owners(owner, n_owners), value


def _circle_args(centers: np.ndarray, radius: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    c = _as_points(centers)
    r = np.asarray(radius, dtype=np.float64)
    # A negative or NaN radius is an empty disc: -1, dropped by _circle_candidates.
    if r.ndim == 0:  # the common case, without broadcast_to's cost
        value = float(r)
        return c, np.full(len(c), value if value >= 0 else -1.0)
    r = np.broadcast_to(r, (len(c),)).copy()
    r[~(r >= 0)] = -1.0
    return c, r


def _circles_scalar(terrain: Terrain, c: np.ndarray, r: np.ndarray, one) -> tuple | None:
    """A many-disc query as CSR, one disc at a time by ``one(tables, cx, cy, r)``; None where
    the vectorised code is cheaper (see SCALAR_MAX_CIRCLES) or a centre is not finite."""
    t = _tables(terrain)
    discs = list(zip(c.tolist(), r.tolist(), strict=True))
    iw, ih = 2.0 * t.inv_tile_w, 2.0 * t.inv_tile_h
    tiles = 0.0
    for _, cr in discs:
        if cr >= 0:
            tiles += (cr * iw + 2.0) * (cr * ih + 2.0)
    if not tiles <= SCALAR_CIRCLES_TILES:  # an infinite radius included
        return None
    offsets = [0]
    values: list[int] = []
    isfinite = math.isfinite
    for (cx, cy), cr in discs:
        if not isfinite(cx + cy):
            return None
        if cr >= 0:
            hits = one(t, cx, cy, cr)
            if hits is None:
                return None
            values += hits
        offsets.append(len(values))
    return np.array(offsets, dtype=np.int64), np.array(values, dtype=np.int64)


def edges_in_circles(
    terrain: Terrain, centers: np.ndarray, radius: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """The edges meeting each closed disc, as CSR.

    The paper's circle query: all tiles of the disc's bounding square, their distinct edges, then
    the edge's own bounding circle against the disc (cheap, not final), then the exact distance
    from the centre to the edge only for the edges left.

    Args:
        terrain: The terrain.
        centers: ``(k, 2)`` disc centres.
        radius: Radii, scalar or ``(k,)``.

    Returns:
        ``(offsets, edges)``: disc ``i`` meets edges ``edges[offsets[i]:offsets[i + 1]]``,
        ascending; ``offsets`` has ``k + 1`` entries.
    """
    c, r = _circle_args(centers, radius)
    if terrain.n_vertices == 0 or len(c) == 0:
        return np.zeros(len(c) + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if len(c) <= SCALAR_MAX_CIRCLES:
        out = _circles_scalar(terrain, c, r, _disc_edges)
        if out is not None:
            return out
    return _edges_in_circles_vec(terrain, c, r)


def _edges_in_circles_vec(
    terrain: Terrain, c: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    grid = terrain.grid
    circle, edge = _circle_candidates(terrain, c, r)
    cx, cy, cr = c[:, 0][circle], c[:, 1][circle], r[circle]
    # Bounding-circle prefilter, padded by a relative 1e-12 so that it never rejects what the
    # final test would keep.
    reach = (cr + grid.edge_half[edge]) * (1.0 + 1e-12)
    mx = grid.edge_mid[:, 0][edge] - cx
    my = grid.edge_mid[:, 1][edge] - cy
    near = (mx * mx + my * my <= reach * reach).nonzero()[0]
    circle, edge = circle[near], edge[near]
    coords = grid.edge_coords
    hit = segments_meet_disc(
        np.stack([coords[0][edge], coords[1][edge]], axis=1),
        np.stack([coords[2][edge], coords[3][edge]], axis=1),
        c[circle],
        r[circle],
    )
    return _distinct_csr(circle[hit], edge[hit], len(c), terrain.n_vertices)


def edges_in_circle(terrain: Terrain, center: np.ndarray, radius: float) -> np.ndarray:
    """The edges meeting one closed disc, ascending (see `edges_in_circles`; run in Python)."""
    cx, cy, r = float(center[0]), float(center[1]), float(radius)
    if terrain.n_vertices == 0 or not r >= 0:
        return np.zeros(0, dtype=np.int64)
    hits = _disc_edges(_tables(terrain), cx, cy, r)
    if hits is None:
        c, rr = _circle_args((cx, cy), r)
        return _edges_in_circles_vec(terrain, c, rr)[1]
    return np.array(hits, dtype=np.int64)


def _square_candidates(t: _Tables, cx: float, cy: float, r: float) -> set[int]:
    """Distinct edges of the crossed tiles of the disc's bounding square."""
    c0, c1, r0, r1 = box_cells_scalar(cx - r, cy - r, cx + r, cy + r, t.lattice)
    out: set[int] = set()
    if c0 <= c1:
        lists, ncols = t.tile_edges, t.ncols
        update = out.update
        for base in range(r0 * ncols + c0, r1 * ncols + c0 + 1, ncols):
            update(*lists[base : base + c1 - c0 + 1])
    return out


def _disc_edges(t: _Tables, cx: float, cy: float, r: float) -> list[int] | None:
    """`edges_in_circle` for a non-negative radius, as a sorted list; None past the crossover.

    The bounding-circle prefilter and `point_segment_distance_sq` of the vectorised code, on
    Python floats with the same operations in the same order, so the same decisions.
    """
    candidates = _square_candidates(t, cx, cy, r)
    if len(candidates) > SCALAR_MAX_CIRCLE_EDGES:
        return None
    disc = t.disc
    r2 = r * r
    pad = 1.0 + 1e-12
    hits = []
    for e in candidates:
        mx, my, half, ux, uy, dx, dy, dd = disc[e]
        reach = (r + half) * pad
        mx -= cx
        my -= cy
        if mx * mx + my * my > reach * reach:
            continue  # the edge's bounding circle misses the disc
        qx = cx - ux
        qy = cy - uy
        s = (qx * dx + qy * dy) / dd if dd > 0 else 0.0
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        ex = cx - (ux + s * dx)
        ey = cy - (uy + s * dy)
        if ex * ex + ey * ey <= r2:
            hits.append(e)
    hits.sort()
    return hits


def vertices_in_circles(
    terrain: Terrain, centers: np.ndarray, radius: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """The vertices in each closed disc, as CSR (layout of `edges_in_circles`).

    A vertex in the disc lies in a tile of the bounding square, and the edge that starts at it
    is listed there, so the candidates are the start vertices of the square's edges.
    """
    c, r = _circle_args(centers, radius)
    if terrain.n_vertices == 0 or len(c) == 0:
        return np.zeros(len(c) + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if len(c) <= SCALAR_MAX_CIRCLES:
        out = _circles_scalar(terrain, c, r, _disc_vertices)
        if out is not None:
            return out
    return _vertices_in_circles_vec(terrain, c, r)


def _vertices_in_circles_vec(
    terrain: Terrain, c: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    circle, edge = _circle_candidates(terrain, c, r)
    vertex = terrain.edges[edge, 0]
    dx = terrain.vertices[:, 0][vertex] - c[:, 0][circle]
    dy = terrain.vertices[:, 1][vertex] - c[:, 1][circle]
    cr = r[circle]
    hit = dx * dx + dy * dy <= cr * cr
    return _distinct_csr(circle[hit], vertex[hit], len(c), terrain.n_vertices)


def vertices_in_circle(terrain: Terrain, center: np.ndarray, radius: float) -> np.ndarray:
    """The vertices in one closed disc, ascending (see `vertices_in_circles`; run in Python)."""
    cx, cy, r = float(center[0]), float(center[1]), float(radius)
    if terrain.n_vertices == 0 or not r >= 0:
        return np.zeros(0, dtype=np.int64)
    hits = _disc_vertices(_tables(terrain), cx, cy, r)
    if hits is None:
        c, rr = _circle_args((cx, cy), r)
        return _vertices_in_circles_vec(terrain, c, rr)[1]
    return np.array(hits, dtype=np.int64)


def _disc_vertices(t: _Tables, cx: float, cy: float, r: float) -> list[int] | None:
    """`vertices_in_circle` for a non-negative radius, as a sorted list; None past the crossover.

    Edge e starts at vertex e (Terrain's layout), so the candidate edges name the candidate
    vertices.
    """
    candidates = _square_candidates(t, cx, cy, r)
    if len(candidates) > SCALAR_MAX_CIRCLE_VERTICES:
        return None
    vx, vy = t.vx, t.vy
    r2 = r * r
    hits = []
    for v in candidates:
        dx = vx[v] - cx
        dy = vy[v] - cy
        if dx * dx + dy * dy <= r2:
            hits.append(v)
    hits.sort()
    return hits
