"""Terrain-wide tables over TPN pairs and TPI columns for the explorers' link graphs (shared).

Every explorer's `colony.explorer.links.LinkGraph` keeps its links between vertex nodes as one
bit per TPN pair and finds the candidates a new capsule may complete through a grid of the TPN
segments. Both need tables of the terrain alone, built here once per terrain, kept in its grid's
`GridIndex.memo` and shared read-only by every explorer:

- the pair index of each TPN CSR entry (both directions) and each pair's length as `math.dist`
  computes it (the explorer's link lengths are exactly those);
- a uniform grid listing, per cell, the TPN pairs whose segments pass through it, as their two
  vertices (CSR over cells; a padded supercover walk per segment, so every cell a segment meets
  lists it). Each entry holds the pair's two vertices and its index, so that a query reads what
  it tests in one row rather than searching TPN for the pair (random reads, which dominate on a
  large terrain whose tables outgrow the caches);
- the inverse of that grid: per pair, its entries in the grid as (cell, index in the cell)
  (CSR over pairs; read in a row when an explorer sets or clears a pair's bits), so that an
  explorer can keep bits over the entries of the cells it needs (its pairs with both vertices
  seen and no link) and a query reads only the entries whose bit is set (`colony.explorer.links`);
- per edge, the bounding box of its end points and of the vertices in its TPI column (a cut
  node's candidate segments all lie in it, up to the cut node's offset off the edge);
- the vertex coordinates and ring neighbours as contiguous arrays, and a dict from a vertex's
  point to its index (several indices where polygons share a point);
- scratch stamps (one int64 per pair) that the compiled kernels use to list each pair once per
  query; they hold no state between calls (every query takes a fresh stamp value).

`math_dist` is `math.dist` of two points, compiled: the same algorithm as CPython 3.11's
``vector_norm`` (scaled, with Dekker's exact products and a final correction step), step for
step, so it returns the same bits (checked in the tests). Lengths recomputed from points in the
compiled kernels are thereby exactly the lengths the explorer computes in Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from colony.geometry.jit import njit

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = ["PairIndex", "math_dist", "pair_index"]

# Cells of the TPN segment grid: about this many times sqrt(area / vertices) wide. A capsule's
# query then reads the segments crossing its box once or twice (a flat optimum: smaller cells
# list each long segment more often, larger ones list more segments that miss the box).
_CELL_FACTOR = 2.0
_MAX_SIDE = 1024  # at most this many cells along either side
_T27 = 134217729.0  # 2**27 + 1, Dekker's splitter


@njit
def math_dist(ax, ay, bx, by):  # pragma: no cover - compiled
    """``math.dist((ax, ay), (bx, by))``, bit for bit (CPython 3.11's ``vector_norm``)."""
    x0 = abs(ax - bx)
    x1 = abs(ay - by)
    if math.isnan(x0) or math.isnan(x1):
        return math.nan
    mx = max(x0, x1)
    if math.isinf(mx):
        return mx
    if mx == 0.0:
        return 0.0
    _, e = math.frexp(mx)
    if e < -1021:  # subnormal differences (never between terrain points): hypot is as exact
        return math.hypot(x0, x1)
    return _norm2(x0, x1)


@njit
def _norm2(x0, x1):  # pragma: no cover - compiled
    """CPython 3.11's ``vector_norm`` of two finite non-negative numbers, not both zero."""
    _, e = math.frexp(max(x0, x1))
    scale = math.ldexp(1.0, -e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    frac3 = 0.0
    for k in range(2):
        x = (x0 if k == 0 else x1) * scale  # lossless scaling
        t = x * _T27
        hi = t - (t - x)
        lo = x - hi
        x = hi * hi
        old = csum
        csum += x
        frac1 += (old - csum) + x
        x = 2.0 * hi * lo
        old = csum
        csum += x
        frac2 += (old - csum) + x
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    t = h * _T27
    hi = t - (t - h)
    lo = h - hi
    x = -hi * hi
    old = csum
    csum += x
    frac1 += (old - csum) + x
    x = -2.0 * hi * lo
    old = csum
    csum += x
    frac2 += (old - csum) + x
    x = -lo * lo
    old = csum
    csum += x
    frac3 += (old - csum) + x
    x = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + x / (2.0 * h)) / scale  # differential correction


@dataclass(frozen=True, eq=False)
class PairIndex:
    """The shared tables of one terrain (see the module docstring). Read-only except the stamps.

    Attributes:
        n: Vertices (and edges).
        indptr: TPN CSR offsets (int64).
        indices: TPN CSR neighbours (int32).
        pairs: ``(m, 2)`` int32 TPN pairs ``i < j``.
        entry_pair: ``(2 m,)`` int32: the pair of each CSR entry.
        lengths: ``(m,)`` each pair's `math.dist`.
        vx: ``(n,)`` vertex x.
        vy: ``(n,)`` vertex y.
        vprev: ``(n,)`` int64 previous vertex on the ring.
        vnext: ``(n,)`` int64 next vertex on the ring.
        edge_indptr: TPI CSR offsets by edge (int64).
        edge_vertices: TPI CSR vertices (int32, ascending per edge).
        edge_box: ``(n, 4)`` ``(xlo, ylo, xhi, yhi)`` of each edge and its column's vertices.
        ncols: Segment grid columns.
        nrows: Segment grid rows.
        cw: Cell width.
        ch: Cell height.
        pad: Padding of the walks (a hair, against rounding at cell borders).
        cell_ptr: ``(ncols * nrows + 1,)`` int64 CSR offsets of the cells.
        cell_ij: ``(entries, 3)`` int32: the two vertices and the index of each pair listed in
            each cell.
        pair_ptr: ``(m + 1,)`` int64 CSR offsets of the pairs into ``pair_cells``.
        pair_cells: ``(entries, 2)`` int32: each pair's entries of ``cell_ij`` (in its walk's
            order) as their cell and their index in the cell.
        at: Point ``(x, y)`` -> vertex index, or a tuple of indices where several share it.
        take_stamp: ``(m,)`` int64 scratch.
    """

    n: int
    indptr: np.ndarray
    indices: np.ndarray
    pairs: np.ndarray
    entry_pair: np.ndarray
    lengths: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vprev: np.ndarray
    vnext: np.ndarray
    edge_indptr: np.ndarray
    edge_vertices: np.ndarray
    edge_box: np.ndarray
    ncols: int
    nrows: int
    cw: float
    ch: float
    pad: float
    cell_ptr: np.ndarray
    cell_ij: np.ndarray
    pair_ptr: np.ndarray
    pair_cells: np.ndarray
    at: dict[tuple[float, float], Any]
    take_stamp: np.ndarray

    @property
    def n_pairs(self) -> int:
        """Number of TPN pairs."""
        return int(self.pairs.shape[0])

    def live_args(self) -> tuple[Any, ...]:
        """The grid and its inverse for the live bits' kernels: ``(cell_ptr, pair_ptr,
        pair_cells)``."""
        return (self.cell_ptr, self.pair_ptr, self.pair_cells)

    def kernel_args(self) -> tuple[Any, ...]:
        """The TPN tables as one argument of the link graph's kernels: ``(indptr, indices,
        entry_pair, pairs, vx, vy, cell_ptr, cell_ij, ncols, nrows, cw, ch, pad, take_stamp)``."""
        return (
            self.indptr,
            self.indices,
            self.entry_pair,
            self.pairs,
            self.vx,
            self.vy,
            self.cell_ptr,
            self.cell_ij,
            self.ncols,
            self.nrows,
            self.cw,
            self.ch,
            self.pad,
            self.take_stamp,
        )


def pair_index(terrain: Terrain) -> PairIndex:
    """The terrain's `PairIndex`, kept in its grid's memo (built on first use)."""
    memo = terrain.grid.memo
    got = memo.get("pair_index")
    if got is None:
        got = _build(terrain)
        memo["pair_index"] = got
    return got


def _build(terrain: Terrain) -> PairIndex:
    vis = terrain.visibility
    n = int(terrain.n_vertices)
    indptr = np.ascontiguousarray(vis.indptr, dtype=np.int64)
    indices = np.ascontiguousarray(vis.indices, dtype=np.int32)
    pairs = np.ascontiguousarray(vis.pairs, dtype=np.int32).reshape(-1, 2)
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    cols = indices.astype(np.int64)
    keys = np.minimum(rows, cols) * n + np.maximum(rows, cols)
    pair_keys = pairs[:, 0].astype(np.int64) * n + pairs[:, 1]  # ascending (lexicographic)
    entry_pair = np.searchsorted(pair_keys, keys).astype(np.int32)
    vx = np.ascontiguousarray(terrain.vertices[:, 0], dtype=np.float64)
    vy = np.ascontiguousarray(terrain.vertices[:, 1], dtype=np.float64)
    lengths = _pair_lengths(pairs, vx, vy)
    edge_indptr = np.ascontiguousarray(vis.edge_indptr, dtype=np.int64)
    edge_vertices = np.ascontiguousarray(vis.edge_vertices, dtype=np.int32)
    edges = np.ascontiguousarray(terrain.edges, dtype=np.int64).reshape(-1, 2)
    edge_box = _edge_boxes(edges, edge_indptr, edge_vertices, vx, vy)
    width, height = float(terrain.width), float(terrain.height)
    cell = _CELL_FACTOR * math.sqrt(max(width * height, 1e-300) / max(n, 1))
    ncols = max(1, min(_MAX_SIDE, math.ceil(width / cell))) if cell > 0 else 1
    nrows = max(1, min(_MAX_SIDE, math.ceil(height / cell))) if cell > 0 else 1
    cw, ch = max(width, 1e-300) / ncols, max(height, 1e-300) / nrows
    pad = 1e-9 * max(1.0, width, height)
    cell_ptr, cell_ij, pair_ptr, pair_cells = _segment_grid(
        pairs, vx, vy, ncols, nrows, cw, ch, pad
    )
    at: dict[tuple[float, float], Any] = {}
    for v, p in enumerate(zip(vx.tolist(), vy.tolist(), strict=True)):
        old = at.get(p)
        at[p] = v if old is None else (*((old,) if isinstance(old, int) else old), v)
    for arr in (
        indptr,
        indices,
        pairs,
        entry_pair,
        lengths,
        vx,
        vy,
        edge_box,
        cell_ptr,
        cell_ij,
        pair_ptr,
        pair_cells,
    ):
        arr.setflags(write=False)
    m = int(pairs.shape[0])
    return PairIndex(
        n=n,
        indptr=indptr,
        indices=indices,
        pairs=pairs,
        entry_pair=entry_pair,
        lengths=lengths,
        vx=vx,
        vy=vy,
        vprev=np.ascontiguousarray(terrain.vertex_prev, dtype=np.int64),
        vnext=np.ascontiguousarray(terrain.vertex_next, dtype=np.int64),
        edge_indptr=edge_indptr,
        edge_vertices=edge_vertices,
        edge_box=edge_box,
        ncols=ncols,
        nrows=nrows,
        cw=cw,
        ch=ch,
        pad=pad,
        cell_ptr=cell_ptr,
        cell_ij=cell_ij,
        pair_ptr=pair_ptr,
        pair_cells=pair_cells,
        at=at,
        take_stamp=np.zeros(m, dtype=np.int64),
    )


@njit
def _pair_lengths(pairs, vx, vy):  # pragma: no cover - compiled
    m = pairs.shape[0]
    out = np.empty(m)
    for p in range(m):
        i, j = pairs[p, 0], pairs[p, 1]
        out[p] = math_dist(vx[i], vy[i], vx[j], vy[j])
    return out


@njit
def _edge_boxes(edges, edge_indptr, edge_vertices, vx, vy):  # pragma: no cover - compiled
    k = edges.shape[0]
    out = np.empty((k, 4))
    for e in range(k):
        a, b = edges[e, 0], edges[e, 1]
        xlo, xhi = min(vx[a], vx[b]), max(vx[a], vx[b])
        ylo, yhi = min(vy[a], vy[b]), max(vy[a], vy[b])
        for q in range(edge_indptr[e], edge_indptr[e + 1]):
            v = edge_vertices[q]
            xlo, xhi = min(xlo, vx[v]), max(xhi, vx[v])
            ylo, yhi = min(ylo, vy[v]), max(yhi, vy[v])
        out[e, 0], out[e, 1], out[e, 2], out[e, 3] = xlo, ylo, xhi, yhi
    return out


@njit
def _clamp_cell(x, size, count):  # pragma: no cover - compiled
    return min(max(math.floor(x / size), 0), count - 1)


@njit
def segment_cells(x0, y0, x1, y1, ncols, nrows, cw, ch, pad, out):  # pragma: no cover
    """Write the cells a padded segment may meet into ``out``; returns how many (each once).

    Column by column (left to right), the rows of the segment's y range in that column band,
    padded by ``pad``: a superset of the cells the segment meets. ``out`` needs room for
    ``3 * (ncols + nrows) + 8`` cells.
    """
    if x0 > x1:
        x0, y0, x1, y1 = x1, y1, x0, y0
    c0 = _clamp_cell(x0 - pad, cw, ncols)
    c1 = _clamp_cell(x1 + pad, cw, ncols)
    dx = x1 - x0
    m = 0
    for col in range(c0, c1 + 1):
        if dx > 0.0:
            xa = max(x0, col * cw)
            xb = min(x1, (col + 1) * cw)
            if xb < xa:
                xa, xb = x0, x1  # rounding at the ends: take the whole segment
            ya = y0 + (y1 - y0) * ((xa - x0) / dx)
            yb = y0 + (y1 - y0) * ((xb - x0) / dx)
        else:
            ya, yb = y0, y1
        r0 = _clamp_cell(min(ya, yb) - pad, ch, nrows)
        r1 = _clamp_cell(max(ya, yb) + pad, ch, nrows)
        for row in range(r0, r1 + 1):
            out[m] = row * ncols + col
            m += 1
    return m


@njit
def _segment_grid(pairs, vx, vy, ncols, nrows, cw, ch, pad):  # pragma: no cover - compiled
    """``(cell_ptr, cell_ij, pair_ptr, pair_cells)``: the grid's CSR over cells and its inverse
    (each pair's entries as (cell, index in the cell), in its walk's order)."""
    m = pairs.shape[0]
    ncell = ncols * nrows
    buf = np.empty(3 * (ncols + nrows) + 8, dtype=np.int64)
    count = np.zeros(ncell + 1, dtype=np.int64)
    pair_ptr = np.zeros(m + 1, dtype=np.int64)
    for p in range(m):
        i, j = pairs[p, 0], pairs[p, 1]
        k = segment_cells(vx[i], vy[i], vx[j], vy[j], ncols, nrows, cw, ch, pad, buf)
        pair_ptr[p + 1] = pair_ptr[p] + k
        for q in range(k):
            count[buf[q] + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    fill = count[:ncell].copy()
    out = np.empty((count[ncell], 3), dtype=np.int32)
    pair_cells = np.empty((count[ncell], 2), dtype=np.int32)
    for p in range(m):
        i, j = pairs[p, 0], pairs[p, 1]
        k = segment_cells(vx[i], vy[i], vx[j], vy[j], ncols, nrows, cw, ch, pad, buf)
        for q in range(k):
            out[fill[buf[q]], 0] = i
            out[fill[buf[q]], 1] = j
            out[fill[buf[q]], 2] = p
            pair_cells[pair_ptr[p] + q, 0] = buf[q]
            pair_cells[pair_ptr[p] + q, 1] = fill[buf[q]] - count[buf[q]]
            fill[buf[q]] += 1
    return count, out, pair_ptr, pair_cells
