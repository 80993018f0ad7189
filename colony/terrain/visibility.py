"""The terrain-wide visibility tables TPN and TPI (paper, section 4), built once per terrain.

Both tables are computed once, cached on the terrain (`Terrain.visibility`) and shared read-only
by every explorer. They are stored sparsely and built with vectorised numpy.

**TPN, the vertex visibility graph.** Vertices ``i != j`` are *visible* when the segment between
them is free (`Terrain.segments_free`: no point of it in an obstacle's interior; touching a vertex
or running along an edge is free). For two vertices of one polygon the paper also asks that the
segment's midpoint lie outside that polygon; a free segment always satisfies that, and the build
verifies it (`Terrain.contains_points` on the midpoints of the same-polygon pairs that are not
ring neighbours; the count of violations is ``stats["midpoint_inside"]``, zero in every test).
Ring neighbours are always visible (the segment is their edge).

Before any segment is tested, pairs are pruned with an exact local test: a segment leaving vertex
``i`` can be free only if its direction is outside the open interior wedge at ``i``
(`colony.terrain.tangent.enters_interior`), and likewise at ``j``. On generated terrains this drops
roughly 70 % of the pairs (the wedge is 180 degrees on average). Of the rest, most are blocked
far from their ends; a cheap early-exit walk over a private edge grid (`clearly_blocked`) drops
those that clearly cross an edge (a proper crossing away from any degeneracy, which certainly
enters an obstacle), and ``Terrain.segments_free`` decides everything left, in chunks of at most
``chunk`` segments. On the benchmark terrains the walk leaves exactly the visible pairs, so the
grid query sees each pair it has to (5-20 % of the wedge survivors) and no other.

Storage: CSR adjacency (``indptr (n + 1,) int64``, ``indices int32`` sorted within each row, both
directions), and the undirected edge list ``pairs (m, 2) int32`` with ``i < j`` in lexicographic
order and their ``lengths (m,) float64``.

**TPI, the vertex-edge visibility table.** For vertex ``v`` and edge ``e = (a, b)`` one of
`NONE`, `PARTIAL`, `WHOLE`:

* `WHOLE` (the paper's definition): ``a`` and ``b`` are both visible from ``v`` (an end equal to
  ``v`` counts as visible) and the segment from ``v`` to the midpoint of ``e`` is free. Note this
  is the paper's test, not a proof that every point of ``e`` is visible: a small obstacle can hide
  a stretch of ``e`` away from its ends and midpoint.
* `PARTIAL`, the paper's ray rule: for every vertex ``t`` visible from ``v`` and tangent w.r.t.
  ``v`` (`colony.terrain.tangent`), cast the ray from ``v`` through ``t``, beyond ``t``; the first
  edge it meets (the edges at ``t`` excepted) is partial unless it is whole.
* `PARTIAL`, the completion rule (decided): every edge with an end vertex visible from ``v`` is at
  least partial, unless ``v`` lies strictly on the edge's inner side (the side of its obstacle),
  from where no point of it can be seen.

Why the completion rule: the explorer needs the table to be conservative, every edge of which some
point is visible from ``v`` must be partial or whole (a cut node on an edge marked `NONE` would
never link to ``v``). The two rules together guarantee that in general position: a maximal
visible stretch of an edge ends either at a visible end vertex (completion rule) or at a shadow
boundary, where the sight line from ``v`` grazes a vertex ``t``; that ``t`` is visible and
tangent w.r.t. ``v``, and the ray through it meets the edge first (ray rule). The paper's ray rule
alone misses stretches that end at a visible end vertex, and with its strict "same side" test a
ring neighbour ``t`` of ``v`` (one neighbour of ``t`` on the line) is never tangent, so the shadow
of ``v``'s own edge is never cast; the tangent rule used here counts it. The completion rule
over-approximates a little (an edge facing ``v`` but hidden right after its visible end vertex is
partial: about 1 % of the stored pairs on the test terrains); that is harmless, since the
explorer tests a partial pair with a real segment query before using it. A midpoint rule ("an
edge whose midpoint is visible is at least partial") adds nothing in general position: a visible
midpoint lies on a visible stretch, whose ends the two rules find.

Storage, indexed by edge (the explorer seeds a cut node's states from its edge's column): CSR
``edge_indptr (n + 1,) int64``, ``edge_vertices int32`` sorted within each edge, ``edge_states
int8`` (`PARTIAL` or `WHOLE`); every pair not stored is `NONE`.

The rays are cast with a vectorised grid walk (Amanatides-Woo) over a uniform grid of the edges
private to this module (`first_hits`); each ray stops at the first cell whose exit lies beyond the
nearest hit found so far.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import IntEnum
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from colony.terrain.tangent import _wedge, tangent_mask

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = [
    "NONE",
    "PARTIAL",
    "WHOLE",
    "EdgeView",
    "Visibility",
    "build_visibility",
    "first_hits",
]

CHUNK = 1_000_000
"""Most segments handed to ``Terrain.segments_free`` in one call."""

_PRUNE_BLOCK = 1 << 16
"""Most vertex pairs held at once while pruning (a few float64 arrays of this size)."""

_RAY_CHUNK = 50_000
"""Most rays walked through the grid at once (small batches stay in cache: measured fastest)."""


class EdgeView(IntEnum):
    """How much of an edge a vertex sees (the TPI states)."""

    NONE = 0
    PARTIAL = 1
    WHOLE = 2


NONE = EdgeView.NONE
PARTIAL = EdgeView.PARTIAL
WHOLE = EdgeView.WHOLE


@dataclass(frozen=True, eq=False)
class Visibility:
    """The TPN and TPI tables of one terrain (see the module docstring for their meaning).

    Attributes:
        n_vertices: Vertices (and edges) of the terrain.
        indptr: ``(n + 1,)`` TPN CSR offsets: the vertices visible from ``i`` are
            ``indices[indptr[i]:indptr[i + 1]]``.
        indices: ``(2 m,)`` int32, ascending within each row; a vertex is not its own neighbour.
        pairs: ``(m, 2)`` int32 visible pairs ``i < j`` in lexicographic order.
        lengths: ``(m,)`` Euclidean length of each pair's segment.
        edge_indptr: ``(n + 1,)`` TPI CSR offsets by edge.
        edge_vertices: ``(p,)`` int32 vertices that see edge ``e`` at all, ascending, in
            ``edge_vertices[edge_indptr[e]:edge_indptr[e + 1]]``.
        edge_states: ``(p,)`` int8, `PARTIAL` or `WHOLE` for each stored vertex.
        stats: Counts and timings of the build (for benchmarks and reports).
    """

    n_vertices: int
    indptr: np.ndarray
    indices: np.ndarray
    pairs: np.ndarray
    lengths: np.ndarray
    edge_indptr: np.ndarray
    edge_vertices: np.ndarray
    edge_states: np.ndarray
    stats: dict[str, float] = field(default_factory=dict, repr=False)

    # ---------------------------------------------------------------- TPN

    @property
    def n_pairs(self) -> int:
        """Number of visible vertex pairs (undirected)."""
        return int(self.pairs.shape[0])

    def neighbours(self, i: int) -> np.ndarray:
        """The vertices visible from vertex ``i``, ascending (a read-only view)."""
        return self.indices[self.indptr[i] : self.indptr[i + 1]]

    def degree(self) -> np.ndarray:
        """``(n,)`` number of vertices visible from each vertex."""
        return np.diff(self.indptr)

    @cached_property
    def _keys(self) -> np.ndarray:
        """Sorted ``i * n + j`` of every directed visible pair (for vectorised look-ups)."""
        rows = np.repeat(np.arange(self.n_vertices, dtype=np.int64), self.degree())
        keys = rows * self.n_vertices + self.indices
        keys.setflags(write=False)
        return keys

    def visible(self, i: int, j: int) -> bool:
        """Whether vertices ``i`` and ``j`` see each other (a vertex sees itself)."""
        if i == j:
            return True
        row = self.neighbours(i)
        k = int(np.searchsorted(row, j))
        return k < row.shape[0] and int(row[k]) == j

    def visible_many(self, i: Any, j: Any) -> np.ndarray:
        """Vectorised `visible` over index arrays of one shape."""
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        return _member(self._keys, i * self.n_vertices + j) | (i == j)

    # ---------------------------------------------------------------- TPI

    def edge_column(self, e: int) -> tuple[np.ndarray, np.ndarray]:
        """``(vertices, states)`` of edge ``e``: the vertices that see it at all, and how."""
        lo, hi = self.edge_indptr[e], self.edge_indptr[e + 1]
        return self.edge_vertices[lo:hi], self.edge_states[lo:hi]

    @cached_property
    def _edge_keys(self) -> np.ndarray:
        rows = np.repeat(np.arange(self.n_vertices, dtype=np.int64), np.diff(self.edge_indptr))
        keys = rows * self.n_vertices + self.edge_vertices
        keys.setflags(write=False)
        return keys

    def edge_state(self, v: int, e: int) -> EdgeView:
        """How much of edge ``e`` vertex ``v`` sees."""
        vertices, states = self.edge_column(e)
        k = int(np.searchsorted(vertices, v))
        if k < vertices.shape[0] and int(vertices[k]) == v:
            return EdgeView(int(states[k]))
        return NONE

    def edge_states_many(self, v: Any, e: Any) -> np.ndarray:
        """Vectorised `edge_state`: int8 array of the shape of ``v`` and ``e``."""
        v = np.asarray(v, dtype=np.int64)
        e = np.asarray(e, dtype=np.int64)
        keys = e * self.n_vertices + v
        pos = np.searchsorted(self._edge_keys, keys)
        pos = np.minimum(pos, max(self._edge_keys.shape[0] - 1, 0))
        out = np.zeros(keys.shape, dtype=np.int8)
        if self._edge_keys.shape[0]:
            hit = self._edge_keys[pos] == keys
            out[hit] = self.edge_states[pos[hit]]
        return out

    def edge_table(self) -> np.ndarray:
        """The dense ``(n_vertices, n_edges)`` TPI as int8 (for tests and small terrains)."""
        n = self.n_vertices
        table = np.zeros((n, n), dtype=np.int8)
        cols = np.repeat(np.arange(n), np.diff(self.edge_indptr))
        table[self.edge_vertices, cols] = self.edge_states
        return table

    @property
    def nbytes(self) -> int:
        """Bytes held by the stored arrays."""
        arrays = (
            self.indptr,
            self.indices,
            self.pairs,
            self.lengths,
            self.edge_indptr,
            self.edge_vertices,
            self.edge_states,
        )
        return int(sum(a.nbytes for a in arrays))


def _member(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Whether each key occurs in a sorted key array."""
    if sorted_keys.shape[0] == 0:
        return np.zeros(keys.shape, dtype=bool)
    pos = np.minimum(np.searchsorted(sorted_keys, keys), sorted_keys.shape[0] - 1)
    return sorted_keys[pos] == keys


# -------------------------------------------------------------------------------- build


def build_visibility(terrain: Terrain, *, chunk: int = CHUNK) -> Visibility:
    """Compute TPN and TPI for a terrain (vectorised; see the module docstring).

    Args:
        terrain: The terrain; its ``segments_free`` decides every segment.
        chunk: Most segments per ``segments_free`` call (bounds the memory of one call).
    """
    stats: dict[str, float] = {}
    clock = time.perf_counter()
    n = terrain.n_vertices
    pts = terrain.vertices

    # ---- TPN: prune with the local wedge test, then ask the grid.
    cand = candidate_pairs(terrain)
    stats["pairs_total"] = n * (n - 1) / 2
    stats["pairs_tested"] = float(cand.shape[0])
    stats["time_prune"] = time.perf_counter() - clock

    clock = time.perf_counter()
    grid = _EdgeGrid.build(terrain)
    open_ = np.empty(cand.shape[0], dtype=bool)
    for lo in range(0, cand.shape[0], chunk):  # gathers of at most `chunk` pairs at a time
        c = cand[lo : lo + chunk]
        open_[lo : lo + chunk] = ~clearly_blocked(terrain, pts[c[:, 0]], pts[c[:, 1]], grid)
    cand = cand[open_]
    stats["pairs_to_grid"] = float(cand.shape[0])
    stats["time_prefilter"] = time.perf_counter() - clock
    clock = time.perf_counter()
    free = _segments_free(terrain, pts[cand[:, 0]], pts[cand[:, 1]], chunk)
    pairs = cand[free]
    # The paper's rule for two vertices of one polygon: the midpoint lies outside it. A free
    # segment always satisfies it, so it is verified, not applied: the count of violations is
    # kept in the stats (tests require 0). Applying it would be wrong in degenerate cases: the
    # rounded midpoint of a diagonal running along collinear edges may fall a hair inside.
    i, j = pairs[:, 0], pairs[:, 1]
    same = terrain.vertex_polygon[i] == terrain.vertex_polygon[j]
    same &= (terrain.vertex_next[i] != j) & (terrain.vertex_prev[i] != j)
    mids = 0.5 * (pts[i[same]] + pts[j[same]])
    inside = np.asarray(terrain.contains_points(mids), dtype=bool) if mids.shape[0] else []
    stats["midpoint_inside"] = float(np.count_nonzero(inside))
    pairs = pairs.astype(np.int32)
    lengths = np.hypot(*(pts[pairs[:, 1]] - pts[pairs[:, 0]]).T)
    indptr, indices = _symmetric_csr(pairs, n)
    stats["time_tpn_segments"] = time.perf_counter() - clock
    stats["pairs_visible"] = float(pairs.shape[0])

    # ---- TPI
    clock = time.perf_counter()
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    cols = indices.astype(np.int64)
    keys = rows * n + cols  # sorted: rows ascending, columns ascending within a row
    v_list: list[np.ndarray] = []
    e_list: list[np.ndarray] = []
    s_list: list[np.ndarray] = []

    # Completion rule: an edge at a visible vertex is at least partial unless v lies strictly on
    # its inner side (then no point of it can be seen from v).
    for edge in (cols, terrain.vertex_prev[cols]):
        front = _not_behind(terrain, edge, rows)
        v_list.append(rows[front])
        e_list.append(edge[front])
        s_list.append(np.full(int(front.sum()), PARTIAL, dtype=np.int8))

    # Paper's ray rule: rays from v through each visible vertex t tangent w.r.t. v.
    tangent = tangent_mask(terrain, pts[rows], cols)
    rv, rt = rows[tangent], cols[tangent]
    hits = first_hits(terrain, pts[rt], pts[rt] - pts[rv], exclude=rt, grid=grid)
    got = hits >= 0
    v_list.append(rv[got])
    e_list.append(hits[got])
    s_list.append(np.full(int(got.sum()), PARTIAL, dtype=np.int8))
    stats["rays"] = float(rt.shape[0])
    stats["time_rays"] = time.perf_counter() - clock

    # Whole: edge a -> b with a and b in N(v) + {v}, and the segment v -> midpoint free.
    clock = time.perf_counter()
    wv = np.concatenate([rows, np.arange(n, dtype=np.int64)])
    wa = np.concatenate([cols, np.arange(n, dtype=np.int64)])
    wb = terrain.vertex_next[wa]
    ok = (wb == wv) | _member(keys, wv * n + wb)
    ok[ok] = _not_behind(terrain, wa[ok], wv[ok])  # from behind an edge its midpoint is hidden
    wv, wa, wb = wv[ok], wa[ok], wb[ok]
    incident = (wa == wv) | (wb == wv)  # the segment runs along the edge itself: free
    test = np.flatnonzero(~incident)
    whole = incident.copy()
    mids = 0.5 * (pts[wa[test]] + pts[wb[test]])
    whole[test] = _segments_free(terrain, pts[wv[test]], mids, chunk)
    v_list.append(wv[whole])
    e_list.append(wa[whole])
    s_list.append(np.full(int(whole.sum()), WHOLE, dtype=np.int8))
    stats["whole_tested"] = float(test.shape[0])
    stats["time_whole"] = time.perf_counter() - clock

    clock = time.perf_counter()
    edge_indptr, edge_vertices, edge_states = _edge_csr(
        np.concatenate(e_list), np.concatenate(v_list), np.concatenate(s_list), n
    )
    stats["time_tpi_csr"] = time.perf_counter() - clock
    stats["tpi_entries"] = float(edge_vertices.shape[0])
    stats["tpi_whole"] = float(np.count_nonzero(edge_states == WHOLE))

    for arr in (indptr, indices, pairs, lengths, edge_indptr, edge_vertices, edge_states):
        arr.setflags(write=False)
    return Visibility(
        n_vertices=n,
        indptr=indptr,
        indices=indices,
        pairs=pairs,
        lengths=lengths,
        edge_indptr=edge_indptr,
        edge_vertices=edge_vertices,
        edge_states=edge_states,
        stats=stats,
    )


def _not_behind(terrain: Terrain, edges: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Whether each vertex is not strictly on the inner side of each edge's line.

    Rings are counter-clockwise, so the inside is on the left of an edge. A relative tolerance
    keeps a vertex within rounding of the line (a grazing view) on the not-behind side.
    """
    seg = terrain.edge_segments[edges]
    ev = seg[:, 1] - seg[:, 0]
    w = terrain.vertices[vertices] - seg[:, 0]
    cross = ev[:, 0] * w[:, 1] - ev[:, 1] * w[:, 0]
    scale = np.hypot(ev[:, 0], ev[:, 1]) * np.hypot(w[:, 0], w[:, 1])
    return cross <= 1e-12 * scale


def candidate_pairs(terrain: Terrain) -> np.ndarray:
    """``(c, 2)`` int32 pairs ``i < j`` (lexicographic) that pass the local wedge test at both
    ends, plus every pair of ring neighbours.

    A pair that fails the test has a segment entering the interior of ``i``'s (or ``j``'s)
    obstacle right at the vertex, so it cannot be free: the pruning is exact.
    """
    n = terrain.n_vertices
    if n < 2:
        return np.zeros((0, 2), dtype=np.int32)
    x, y = terrain.vertices[:, 0], terrain.vertices[:, 1]
    all_v = np.arange(n)
    to_prev, to_next, convex = _wedge(terrain, all_v)
    npx, npy = to_next[:, 0], to_next[:, 1]
    ppx, ppy = to_prev[:, 0], to_prev[:, 1]
    reflex = ~convex
    block = max(1, _PRUNE_BLOCK // n)
    out: list[np.ndarray] = []
    for r0 in range(0, n - 1, block):
        r1 = min(n - 1, r0 + block)
        c0 = r0 + 1  # columns j > i >= r0
        ri = slice(r0, r1)
        dx = x[None, c0:] - x[ri, None]  # direction i -> j
        dy = y[None, c0:] - y[ri, None]
        # At i, direction d (see tangent._inside_wedge): P = cross(to_next, d), Q = cross(d,
        # to_prev); at j the direction is -d, which flips both signs.
        p = (npx[ri, None] * dy - npy[ri, None] * dx) > 0
        q = (dx * ppy[ri, None] - dy * ppx[ri, None]) > 0
        blocked = (p & q) | (reflex[ri, None] & (p | q))
        p = (npx[None, c0:] * dy - npy[None, c0:] * dx) < 0
        q = (dx * ppy[None, c0:] - dy * ppx[None, c0:]) < 0
        blocked |= (p & q) | (reflex[None, c0:] & (p | q))
        # Ring neighbours always see each other (the segment is their edge): keep them
        # whatever rounding said about a direction exactly along an edge.
        for nb in (terrain.vertex_next[ri], terrain.vertex_prev[ri]):
            rows = np.flatnonzero(nb > all_v[ri])
            blocked[rows, nb[rows] - c0] = False
        blocked |= np.tri(r1 - r0, n - c0, -1, dtype=bool)  # j <= i inside the block
        ii, jj = np.nonzero(~blocked)
        out.append(np.stack([ii + r0, jj + c0], axis=1).astype(np.int32))
    return np.concatenate(out)


def _segments_free(terrain: Terrain, a: np.ndarray, b: np.ndarray, chunk: int) -> np.ndarray:
    """``terrain.segments_free`` in chunks of at most ``chunk`` segments."""
    k = a.shape[0]
    out = np.empty(k, dtype=bool)
    for lo in range(0, k, chunk):
        hi = min(k, lo + chunk)
        out[lo:hi] = terrain.segments_free(a[lo:hi], b[lo:hi])
    return out


def _symmetric_csr(pairs: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR of the symmetric adjacency of lexicographically sorted pairs ``i < j``.

    Row ``r`` gets the ``i < r`` of pairs ``(i, r)`` (ascending, as the pairs are sorted) followed
    by the ``j > r`` of pairs ``(r, j)``; a stable sort by row keeps that order.
    """
    rows = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.int64)
    cols = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.int32)
    order = np.argsort(rows, kind="stable")
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return indptr, cols[order]


def _edge_csr(
    edges: np.ndarray, vertices: np.ndarray, states: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR by edge of (edge, vertex, state) triples, keeping the largest state of each pair."""
    if n * n <= 1 << 26:  # dense int8 scratch table (at most 64 MB): no sort needed
        table = np.zeros((n, n), dtype=np.int8)
        partial = states == PARTIAL
        table[edges[partial], vertices[partial]] = PARTIAL
        table[edges[~partial], vertices[~partial]] = states[~partial]
        e, v = np.nonzero(table)
        st = table[e, v]
    else:
        key = edges.astype(np.int64) * n + vertices
        order = np.lexsort((states, key))
        key, st = key[order], states[order]
        last = np.ones(key.shape[0], dtype=bool)
        last[:-1] = key[1:] != key[:-1]
        key, st = key[last], st[last]
        e, v = key // n, key % n
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(e, minlength=n), out=indptr[1:])
    return indptr, v.astype(np.int32), st.astype(np.int8)


# -------------------------------------------------------------------------------- rays


@dataclass(frozen=True, eq=False)
class _EdgeGrid:
    """A uniform grid of the terrain's edges (each edge in every cell of its bounding box)."""

    nx: int
    ny: int
    cell_w: float
    cell_h: float
    indptr: np.ndarray  # (nx * ny + 1,)
    edges: np.ndarray  # edge ids, grouped by cell (cell = iy * nx + ix)

    @classmethod
    def build(cls, terrain: Terrain, edges_per_cell: float = 1.0) -> _EdgeGrid:
        n = terrain.n_vertices
        w, h = terrain.width, terrain.height
        cell = np.sqrt(w * h * edges_per_cell / max(n, 1))
        nx = int(min(max(1, np.ceil(w / cell)), 4096))
        ny = int(min(max(1, np.ceil(h / cell)), 4096))
        cw, ch = w / nx, h / ny
        seg = terrain.edge_segments
        lo = seg.min(axis=1)
        hi = seg.max(axis=1)
        ix0 = np.clip(np.floor(lo[:, 0] / cw), 0, nx - 1).astype(np.int64)
        ix1 = np.clip(np.floor(hi[:, 0] / cw), 0, nx - 1).astype(np.int64)
        iy0 = np.clip(np.floor(lo[:, 1] / ch), 0, ny - 1).astype(np.int64)
        iy1 = np.clip(np.floor(hi[:, 1] / ch), 0, ny - 1).astype(np.int64)
        spanx = ix1 - ix0 + 1
        count = spanx * (iy1 - iy0 + 1)
        eid = np.repeat(np.arange(n, dtype=np.int64), count)
        start = np.cumsum(count) - count
        local = np.arange(eid.shape[0]) - np.repeat(start, count)
        cx = ix0[eid] + local % spanx[eid]
        cy = iy0[eid] + local // spanx[eid]
        cell_id = cy * nx + cx
        order = np.argsort(cell_id, kind="stable")
        indptr = np.zeros(nx * ny + 1, dtype=np.int64)
        np.cumsum(np.bincount(cell_id, minlength=nx * ny), out=indptr[1:])
        small = np.int32 if indptr[-1] < 2**31 - 1 else np.int64  # halves the walk's traffic
        return cls(nx, ny, cw, ch, indptr.astype(small), eid[order].astype(small))


def first_hits(
    terrain: Terrain,
    origins: Any,
    directions: Any,
    exclude: Any = None,
    grid: _EdgeGrid | None = None,
) -> np.ndarray:
    """The first edge each ray meets (vectorised grid walk).

    A ray ``origins[i] + s * directions[i]``, ``s > 0``, meets an edge when it crosses or touches
    it at a single point (an edge parallel to the ray is not met). Edges at vertex
    ``exclude[i]`` (the two edges of that vertex) are ignored, which is how a ray cast from a
    vertex leaves it.

    Args:
        terrain: The terrain.
        origins: ``(k, 2)`` ray origins, inside the terrain rectangle.
        directions: ``(k, 2)`` non-zero directions.
        exclude: ``(k,)`` vertex whose two edges each ray ignores, or None.
        grid: A prebuilt edge grid (built here when None).

    Returns:
        ``(k,)`` int64 edge index, -1 where the ray leaves the terrain without meeting an edge.
    """
    origins = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
    directions = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    k = origins.shape[0]
    if exclude is None:
        ex0 = ex1 = np.full(k, -1, dtype=np.int64)
    else:
        ex0 = np.asarray(exclude, dtype=np.int64).reshape(-1)
        ex1 = np.where(ex0 >= 0, terrain.vertex_prev[np.maximum(ex0, 0)], -1)
    out = np.full(k, -1, dtype=np.int64)
    if k == 0 or terrain.n_vertices == 0:
        return out
    grid = grid if grid is not None else _EdgeGrid.build(terrain)
    norm = np.hypot(directions[:, 0], directions[:, 1])
    unit = directions / norm[:, None]
    for lo in range(0, k, _RAY_CHUNK):
        hi = min(k, lo + _RAY_CHUNK)
        out[lo:hi] = _walk(terrain, grid, origins[lo:hi], unit[lo:hi], ex0[lo:hi], ex1[lo:hi])
    return out


def clearly_blocked(terrain: Terrain, a: Any, b: Any, grid: _EdgeGrid | None = None) -> np.ndarray:
    """Whether each segment ``a[i] b[i]`` clearly crosses an edge (a cheap, early-exit pre-test).

    True only for a *proper* crossing well away from degeneracy: the crossing point lies strictly
    inside both the segment and the edge by a relative margin, and the two are not nearly
    parallel. Such a segment passes from one side of an obstacle's boundary to the other, so it
    has points in an interior and is not free. False means "not decided here" (the segment may
    still be blocked, e.g. through a vertex): those go to ``Terrain.segments_free``. The walk
    over the grid stops at the first clear crossing, so blocked segments cost little however
    long they are.

    Args:
        terrain: The terrain.
        a: ``(k, 2)`` segment starts, inside the terrain rectangle.
        b: ``(k, 2)`` segment ends.
        grid: A prebuilt edge grid (built here when None).
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    k = a.shape[0]
    out = np.zeros(k, dtype=bool)
    if k == 0 or terrain.n_vertices == 0:
        return out
    grid = grid if grid is not None else _EdgeGrid.build(terrain)
    for lo in range(0, k, _RAY_CHUNK):
        hi = min(k, lo + _RAY_CHUNK)
        out[lo:hi] = _walk_segments(terrain, grid, a[lo:hi], b[lo:hi])
    return out


def _start_walk(grid: _EdgeGrid, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, ...]:
    """Amanatides-Woo set-up: start cell, steps, and the ray parameter of the next x/y borders."""
    nx, ny, cw, ch = grid.nx, grid.ny, grid.cell_w, grid.cell_h
    ix = np.clip(np.floor(o[:, 0] / cw), 0, nx - 1).astype(np.int64)
    iy = np.clip(np.floor(o[:, 1] / ch), 0, ny - 1).astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        stepx = np.where(d[:, 0] > 0, 1, -1)
        stepy = np.where(d[:, 1] > 0, 1, -1)
        tdx = np.where(d[:, 0] != 0, cw / np.abs(d[:, 0]), np.inf)
        tdy = np.where(d[:, 1] != 0, ch / np.abs(d[:, 1]), np.inf)
        tmx = np.where(d[:, 0] != 0, ((ix + (d[:, 0] > 0)) * cw - o[:, 0]) / d[:, 0], np.inf)
        tmy = np.where(d[:, 1] != 0, ((iy + (d[:, 1] > 0)) * ch - o[:, 1]) / d[:, 1], np.inf)
    return ix, iy, stepx, stepy, tdx, tdy, np.maximum(tmx, 0.0), np.maximum(tmy, 0.0)


def _cell_pairs(
    grid: _EdgeGrid, counts: np.ndarray, active: np.ndarray, ix: np.ndarray, iy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Every (ray, edge) pair of the active rays' current cells."""
    cells = iy[active] * grid.nx + ix[active]
    cnt = counts[cells]
    total = int(cnt.sum())
    rep = np.repeat(np.arange(active.shape[0]), cnt)
    start = np.cumsum(cnt) - cnt
    pos = grid.indptr[cells][rep] + np.arange(total) - start[rep]
    return active[rep], grid.edges[pos]


def _walk_segments(terrain: Terrain, grid: _EdgeGrid, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Grid walk of `clearly_blocked`.

    A clear crossing: both ends of the edge lie farther than ``tol`` from the segment's line, on
    opposite sides, and both ends of the segment farther than ``tol`` from the edge's line, on
    opposite sides (distances through unit normals, ``tol`` a billionth of the terrain size, far
    above the rounding error of these few products).
    """
    k = a.shape[0]
    edata = _edge_lines(terrain)
    full = b - a
    length = np.hypot(full[:, 0], full[:, 1])
    moving = length > 0
    d = np.zeros_like(full)
    d[moving] = full[moving] / length[moving, None]
    # Per ray: a, b, and the segment's line n . x = c with the unit normal n = (-dy, dx).
    rnx, rny = -d[:, 1], d[:, 0].copy()
    rc = rnx * a[:, 0] + rny * a[:, 1]
    ax, ay, bx, by = (np.ascontiguousarray(c) for c in (a[:, 0], a[:, 1], b[:, 0], b[:, 1]))
    tol = 1e-9 * max(terrain.width, terrain.height)
    ix, iy, stepx, stepy, tdx, tdy, tmx, tmy = _start_walk(grid, a, d)
    counts = np.diff(grid.indptr).astype(np.int32)
    blocked = np.zeros(k, dtype=bool)
    # The walk state of the active rays is kept compacted (one boolean selection per step)
    # rather than gathered and scattered through an index array.
    ids = np.flatnonzero(moving).astype(np.int32)
    state = [arr[ids] for arr in (ix, iy, stepx, stepy, tdx, tdy, tmx, tmy, length)]
    ix, iy, stepx, stepy, tdx, tdy, tmx, tmy, length = state
    ix = ix.astype(np.int32)
    iy = iy.astype(np.int32)
    stepx = stepx.astype(np.int32)
    stepy = stepy.astype(np.int32)
    while ids.shape[0]:
        cells = iy * grid.nx + ix
        cnt = counts[cells]
        total = int(cnt.sum())
        stop = np.zeros(ids.shape[0], dtype=bool)
        if total:
            first = grid.indptr[cells] - (np.cumsum(cnt) - cnt).astype(grid.indptr.dtype)
            e = grid.edges[np.repeat(first, cnt) + np.arange(total, dtype=grid.indptr.dtype)]
            local = np.repeat(np.arange(ids.shape[0], dtype=np.int32), cnt)
            owner = ids[local]
            # sides of the edge's ends w.r.t. the segment's line (most edges of a cell are
            # rejected here) ...
            nx_, ny_, c_ = rnx[owner], rny[owner], rc[owner]
            f0 = nx_ * edata.x0[e] + ny_ * edata.y0[e] - c_
            f1 = nx_ * edata.x1[e] + ny_ * edata.y1[e] - c_
            hit = (np.minimum(f0, f1) < -tol) & (np.maximum(f0, f1) > tol)
            # ... then of the segment's ends w.r.t. the edge's line, where still needed
            e, owner, local = e[hit], owner[hit], local[hit]
            enx, eny, ec = edata.nx[e], edata.ny[e], edata.c[e]
            fa = enx * ax[owner] + eny * ay[owner] - ec
            fb = enx * bx[owner] + eny * by[owner] - ec
            hit = (np.minimum(fa, fb) < -tol) & (np.maximum(fa, fb) > tol)
            stop[local[hit]] = True
            blocked[owner[hit]] = True
        stop |= np.minimum(tmx, tmy) >= length  # the segment ends in this cell
        alongx = tmx < tmy
        ix += np.where(alongx, stepx, 0)
        iy += np.where(alongx, 0, stepy)
        tmx += np.where(alongx, tdx, 0.0)
        tmy += np.where(alongx, 0.0, tdy)
        go = ~stop & (ix >= 0) & (ix < grid.nx) & (iy >= 0) & (iy < grid.ny)
        ids, ix, iy, stepx, stepy = ids[go], ix[go], iy[go], stepx[go], stepy[go]
        tdx, tdy, tmx, tmy, length = tdx[go], tdy[go], tmx[go], tmy[go], length[go]
    return blocked


@dataclass(frozen=True)
class _EdgeLines:
    """Per edge, as contiguous columns: end points and the line ``nx x + ny y = c``."""

    x0: np.ndarray
    y0: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    c: np.ndarray


def _edge_lines(terrain: Terrain) -> _EdgeLines:
    """The edges' end points and lines with unit normals (columns gather fast; rows do not)."""
    seg = terrain.edge_segments
    x0, y0 = seg[:, 0, 0].copy(), seg[:, 0, 1].copy()
    x1, y1 = seg[:, 1, 0].copy(), seg[:, 1, 1].copy()
    norm = np.hypot(x1 - x0, y1 - y0)
    nx, ny = -(y1 - y0) / norm, (x1 - x0) / norm
    return _EdgeLines(x0, y0, x1, y1, nx, ny, nx * x0 + ny * y0)


def _walk(
    terrain: Terrain,
    grid: _EdgeGrid,
    o: np.ndarray,
    d: np.ndarray,
    ex0: np.ndarray,
    ex1: np.ndarray,
) -> np.ndarray:
    """Grid walk of unit-direction rays; see `first_hits`."""
    k = o.shape[0]
    seg = terrain.edge_segments
    p0 = seg[:, 0, :]
    ev = seg[:, 1, :] - p0
    ix, iy, stepx, stepy, tdx, tdy, tmx, tmy = _start_walk(grid, o, d)
    best_s = np.full(k, np.inf)
    best_e = np.full(k, -1, dtype=np.int64)
    active = np.arange(k)
    counts = np.diff(grid.indptr)
    tol = 1e-12
    while active.shape[0]:
        r, e = _cell_pairs(grid, counts, active, ix, iy)
        if r.shape[0]:
            dd = d[r]
            evr = ev[e]
            w = p0[e] - o[r]
            den = dd[:, 0] * evr[:, 1] - dd[:, 1] * evr[:, 0]
            with np.errstate(divide="ignore", invalid="ignore"):
                s = (w[:, 0] * evr[:, 1] - w[:, 1] * evr[:, 0]) / den
                u = (w[:, 0] * dd[:, 1] - w[:, 1] * dd[:, 0]) / den
            ok = (den != 0) & (s > 0) & (u >= -tol) & (u <= 1 + tol) & (e != ex0[r]) & (e != ex1[r])
            if ok.any():
                r, s, e = r[ok], s[ok], e[ok]
                np.minimum.at(best_s, r, s)
                win = s == best_s[r]
                best_e[r[win]] = e[win]
        exit_s = np.minimum(tmx[active], tmy[active])
        going = best_s[active] > exit_s
        active = active[going]
        # step to the next cell along the ray
        alongx = tmx[active] < tmy[active]
        ax, ay = active[alongx], active[~alongx]
        ix[ax] += stepx[ax]
        tmx[ax] += tdx[ax]
        iy[ay] += stepy[ay]
        tmy[ay] += tdy[ay]
        inside = (ix[active] >= 0) & (ix[active] < grid.nx)
        inside &= (iy[active] >= 0) & (iy[active] < grid.ny)
        active = active[inside]
    return best_e
