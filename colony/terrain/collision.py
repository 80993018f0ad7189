"""Collision queries on a terrain, through its grid (the paper's section 2).

- **Free segments** (`segments_free`, `is_free`): a segment is free when no point of it lies in the
  interior of an obstacle (product glossary). Touching a vertex, running along an edge, ending on
  the boundary are free.
- **Points** (`contains_points`, `contains`): strictly inside an obstacle; the boundary is outside.
- **Circles** (`edges_in_circles`, `vertices_in_circles` and their one-circle forms): the edges
  and vertices meeting a closed disc: the explorer's view.

Everything is vectorised over the queries: the grid's CSR lists are gathered for all queries at
once, and the tests run as numpy passes over all (query, candidate edge) pairs. Segment and point
decisions are exact (`colony.geometry.primitives.orient2d`); circle decisions are floating point.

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
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from colony.geometry.circle import segments_meet_disc
from colony.geometry.csr import expand_ranges, gather_rows, offsets_from_owners
from colony.geometry.primitives import orient2d_scalar, orient2d_xy
from colony.geometry.raster import (
    cell_index_low_scalar,
    cell_index_scalar,
    supercover_cells,
    supercover_many,
)
from colony.terrain.grid import TileType

if TYPE_CHECKING:
    from colony.terrain.grid import GridIndex
    from colony.terrain.terrain import Terrain

__all__ = [
    "contains",
    "contains_points",
    "edges_in_circle",
    "edges_in_circles",
    "is_free",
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


# A single query through numpy pays a microsecond per numpy call, some two hundred of them. The
# one-query forms therefore run the same rules in plain Python over Python lists of the grid's
# arrays, built once per grid, and fall back to the vectorised code when a query gathers more
# candidate edges than Python handles faster (long segments).
SCALAR_MAX_EDGES = 96


@dataclass(frozen=True)
class _Lists:
    ncols: int
    tile_type: list[int]
    offsets: list[int]
    edges: list[int]
    left_dup: list[bool]
    ray_stop: list[int]
    ray_stop_inside: list[bool]
    convex: list[bool]
    vx: list[float]
    vy: list[float]
    nxt: list[int]
    prv: list[int]
    mid_x: list[float]
    mid_y: list[float]
    half: list[float]


_LISTS: weakref.WeakKeyDictionary[GridIndex, _Lists] = weakref.WeakKeyDictionary()


def _lists(terrain: Terrain, grid: GridIndex) -> _Lists:
    tables = _LISTS.get(grid)
    if tables is None:
        tables = _Lists(
            ncols=grid.ncols,
            tile_type=grid.tile_type.tolist(),
            offsets=grid.tile_offsets.tolist(),
            edges=grid.tile_edges.tolist(),
            left_dup=grid.entry_left_dup.tolist(),
            ray_stop=grid.ray_stop.tolist(),
            ray_stop_inside=grid.ray_stop_inside.tolist(),
            convex=grid.vertex_convex.tolist(),
            vx=terrain.vertices[:, 0].tolist(),
            vy=terrain.vertices[:, 1].tolist(),
            nxt=terrain.vertex_next.tolist(),
            prv=terrain.vertex_prev.tolist(),
            mid_x=grid.edge_mid[:, 0].tolist(),
            mid_y=grid.edge_mid[:, 1].tolist(),
            half=grid.edge_half.tolist(),
        )
        _LISTS[grid] = tables
    return tables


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
    out = np.zeros(len(p), dtype=bool)
    if terrain.n_vertices == 0 or len(p) == 0:
        return out
    grid = terrain.grid
    in_rect = (p[:, 0] >= 0) & (p[:, 0] <= terrain.width)
    in_rect &= (p[:, 1] >= 0) & (p[:, 1] <= terrain.height)
    idx = np.nonzero(in_rect)[0]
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
    if terrain.n_vertices == 0:
        return False
    if not (0.0 <= px <= terrain.width and 0.0 <= py <= terrain.height):
        return False
    grid = terrain.grid
    return _contains_scalar(grid, _lists(terrain, grid), px, py)


def _contains_scalar(grid: GridIndex, t: _Lists, px: float, py: float) -> bool:
    """`contains` for a point of the terrain rectangle, in Python (`_inside_crossed`'s rule)."""
    xs, ys, xp, yp = grid.lattice.lists
    col = min(max(cell_index_scalar(px, xs, xp), 0), len(xs) - 2)
    row = min(max(cell_index_scalar(py, ys, yp), 0), len(ys) - 2)
    tile = row * t.ncols + col
    kind = t.tile_type[tile]
    if kind != _CROSSED:
        return kind == _FILLED
    offsets, edges, left_dup = t.offsets, t.edges, t.left_dup
    vx, vy, nxt = t.vx, t.vy, t.nxt
    parity = t.ray_stop_inside[tile]
    for j in range(tile, tile + t.ray_stop[tile] - col):
        for k in range(offsets[j], offsets[j + 1]):
            if j != tile and left_dup[k]:
                continue
            e = edges[k]
            ux, uy, wx, wy = vx[e], vy[e], vx[nxt[e]], vy[nxt[e]]
            side = orient2d_scalar(ux, uy, wx, wy, px, py)
            if side == 0:
                if (
                    j == tile
                    and min(ux, wx) <= px <= max(ux, wx)
                    and min(uy, wy) <= py <= max(uy, wy)
                ):
                    return False  # on the boundary
                continue
            w_above = wy > py
            if (uy > py) != w_above and (side > 0) == w_above:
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
    grid = terrain.grid
    out = np.empty(k, dtype=bool)
    # A zero-length segment is a point: free unless strictly inside (and its orientation tests
    # would all be degenerate zeros, the slow exact case).
    point = (a[:, 0] == b[:, 0]) & (a[:, 1] == b[:, 1])
    if point.any():
        out[point] = ~contains_points(terrain, a[point])
        rest = np.nonzero(~point)[0]
        out[rest] = segments_free(terrain, a[rest], b[rest], chunk_tiles=chunk_tiles)
        return out
    # Expected tiles per segment (columns plus rows crossed, plus end tiles), to cut chunks.
    d = np.abs(b - a)
    cols = np.minimum(d[:, 0] / grid.tile_w, grid.ncols)  # a segment walks at most the grid
    rows = np.minimum(d[:, 1] / grid.tile_h, grid.nrows)
    cost = np.cumsum(cols + rows + 3.0)
    cuts = np.searchsorted(cost, np.arange(chunk_tiles, cost[-1], chunk_tiles))
    bounds = np.unique(np.concatenate([[0], cuts, [k]]))
    for s, e in itertools.pairwise(bounds):
        out[s:e] = _free_chunk(terrain, grid, a[s:e], b[s:e])
    return out


def is_free(terrain: Terrain, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether one segment is free (see `segments_free`; same rules, run in plain Python)."""
    if terrain.n_vertices == 0:
        return True
    ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
    if ax == bx and ay == by:
        return not contains(terrain, (ax, ay))
    grid = terrain.grid
    t = _lists(terrain, grid)
    ncols, kinds, offsets, edges = t.ncols, t.tile_type, t.offsets, t.edges
    candidates: set[int] = set()
    touches_free = False
    cells = supercover_cells(ax, ay, bx, by, grid.lattice)
    for col, row in cells:
        tile = row * ncols + col
        kind = kinds[tile]
        if kind == _FILLED:
            return False
        if kind == _FREE:
            touches_free = True
        else:
            candidates.update(edges[offsets[tile] : offsets[tile + 1]])
    if len(candidates) > SCALAR_MAX_EDGES:
        return bool(segments_free(terrain, [(ax, ay)], [(bx, by)])[0])
    touched = False
    vx, vy, nxt, prv, convex = t.vx, t.vy, t.nxt, t.prv, t.convex
    xlo, xhi = (ax, bx) if ax <= bx else (bx, ax)
    ylo, yhi = (ay, by) if ay <= by else (by, ay)
    for e in candidates:
        ux, uy = vx[e], vy[e]
        n = nxt[e]
        wx, wy = vx[n], vy[n]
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
            p = prv[e]
            px, py = vx[p], vy[p]
            for tx, ty, o_t in ((bx, by, o_b), (ax, ay, o_a)):
                if tx == ux and ty == uy:
                    continue
                left_out = o_t > 0  # orient(u, next, target), next being w
                left_in = orient2d_scalar(px, py, ux, uy, tx, ty) > 0
                if (left_out and left_in) if convex[e] else (left_out or left_in):
                    return False  # through the vertex into the obstacle's angle
    if touched or touches_free or not cells:
        return True
    if not (0.0 <= ax <= terrain.width and 0.0 <= ay <= terrain.height):
        return True
    return not _contains_scalar(grid, t, ax, ay)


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
    sel = np.nonzero(near)[0]
    pair_seg, edge = pair_seg[sel], edge[sel]
    ux, uy, wx, wy = ux[sel], uy[sel], wx[sel], wy[sel]
    ax, ay, bx, by = ax[sel], ay[sel], bx[sel], by[sel]
    o_u = orient2d_xy(ax, ay, bx, by, ux, uy)
    o_w = orient2d_xy(ax, ay, bx, by, wx, wy)
    # Both edge ends strictly on one side of the segment's line: no contact either.
    sel = np.nonzero((o_u != o_w) | (o_u == 0))[0]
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

    at = np.nonzero(u_on)[0]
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
    key = np.unique(owner * max(n_values, 1) + value)
    owner, value = np.divmod(key, max(n_values, 1))
    return offsets_from_owners(owner, n_owners), value


def _circle_args(centers: np.ndarray, radius: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    c = _as_points(centers)
    r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (len(c),)).copy()
    r[~(r >= 0)] = -1.0  # negative or NaN radius: an empty disc, dropped by _circle_candidates
    return c, r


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
    grid = terrain.grid
    circle, edge = _circle_candidates(terrain, c, r)
    cx, cy, cr = c[:, 0][circle], c[:, 1][circle], r[circle]
    # Bounding-circle prefilter, padded by a relative 1e-12 so that it never rejects what the
    # final test would keep.
    reach = (cr + grid.edge_half[edge]) * (1.0 + 1e-12)
    mx = grid.edge_mid[:, 0][edge] - cx
    my = grid.edge_mid[:, 1][edge] - cy
    near = np.nonzero(mx * mx + my * my <= reach * reach)[0]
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
    grid = terrain.grid
    t = _lists(terrain, grid)
    candidates = _square_edges(grid, t, cx, cy, r)
    if len(candidates) > 4 * SCALAR_MAX_EDGES:
        return edges_in_circles(terrain, (cx, cy), r)[1]
    vx, vy, nxt = t.vx, t.vy, t.nxt
    mid_x, mid_y, half = t.mid_x, t.mid_y, t.half
    r2 = r * r
    hits = []
    for e in candidates:
        reach = (r + half[e]) * (1.0 + 1e-12)
        dmx, dmy = mid_x[e] - cx, mid_y[e] - cy
        if dmx * dmx + dmy * dmy > reach * reach:
            continue  # the edge's bounding circle misses the disc
        ux, uy = vx[e], vy[e]
        n = nxt[e]
        if _point_segment_distance_sq(cx, cy, ux, uy, vx[n], vy[n]) <= r2:
            hits.append(e)
    hits.sort()
    return np.array(hits, dtype=np.int64)


def _square_edges(grid: GridIndex, t: _Lists, cx: float, cy: float, r: float) -> set[int]:
    """Distinct edges of the crossed tiles of the disc's bounding square."""
    xs, ys, xp, yp = grid.lattice.lists
    c0 = max(cell_index_low_scalar(cx - r, xs, xp), 0)
    c1 = min(cell_index_scalar(cx + r, xs, xp), t.ncols - 1)
    r0 = max(cell_index_low_scalar(cy - r, ys, yp), 0)
    r1 = min(cell_index_scalar(cy + r, ys, yp), len(ys) - 2)
    offsets, edges, kinds = t.offsets, t.edges, t.tile_type
    out: set[int] = set()
    for row in range(r0, r1 + 1):
        base = row * t.ncols
        for tile in range(base + c0, base + c1 + 1):
            if kinds[tile] == _CROSSED:
                out.update(edges[offsets[tile] : offsets[tile + 1]])
    return out


def _point_segment_distance_sq(
    px: float, py: float, ux: float, uy: float, wx: float, wy: float
) -> float:
    """`colony.geometry.circle.point_segment_distance_sq` on Python floats (same formula)."""
    dx, dy = wx - ux, wy - uy
    qx, qy = px - ux, py - uy
    dd = dx * dx + dy * dy
    s = (qx * dx + qy * dy) / dd if dd > 0 else 0.0
    s = min(max(s, 0.0), 1.0)
    ex, ey = px - (ux + s * dx), py - (uy + s * dy)
    return ex * ex + ey * ey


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
    grid = terrain.grid
    t = _lists(terrain, grid)
    vx, vy = t.vx, t.vy
    r2 = r * r
    # Edge e starts at vertex e (Terrain's layout), so candidate edges name candidate vertices.
    hits = [
        v
        for v in _square_edges(grid, t, cx, cy, r)
        if (vx[v] - cx) * (vx[v] - cx) + (vy[v] - cy) * (vy[v] - cy) <= r2
    ]
    hits.sort()
    return np.array(hits, dtype=np.int64)
