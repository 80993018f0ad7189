"""Links between memory nodes: the graph the explorer plans on (paper, section 4).

Two memory nodes are **linked** when the straight segment between them

(a) is free in the true terrain (no point in an obstacle's interior), and
(b) lies wholly inside the explored area (the union of the explorer's capsules).

Test (a) gives nothing away, because (b) requires the segment to lie where the explorer has
already looked (paper, "Ažuriranje povezanosti PNOD-ova"). A link's weight is its length.

`LinkGraph` keeps the links of one `TerrainMemory` and updates them incrementally, only when asked
(`LinkGraph.update`; the path manager asks before it plans, as the paper does: "the links are
updated only when necessary, mostly before computing a path").

Link states (paper, "TPN"/"TPI" and the link tables)
====================================================

- **vertex node - vertex node**, seeded from TPN (`Terrain.visibility`, exact): *impossible* when
  TPN says the vertices do not see each other (never tested again); *possible-1* while one of the
  two vertices is not seen yet; *possible-2* once both are seen and the segment is not yet wholly
  explored (its covered stretches and the capsules already tested are kept); *exists*.
- **cut node - vertex node**, for the cut node's lifetime, seeded from the TPI column of its edge:
  *none* gives *impossible*; *whole* and *partial* give *possible-1*, then as above.
  **(deviation)** The paper runs test (a) for a *partial* pair when the cut node is made; here test
  (a) of every cut-node pair is deferred until test (b) passes, and is also run for *whole* pairs.
  The links are the same (a link exists exactly when both tests pass) but far fewer segment
  queries are made, since most cut nodes vanish (the stretch grows) long before any of their
  segments is wholly explored; and TPI's *whole* is the paper's midpoint test, not a proof that
  the whole edge is visible (`colony.terrain.visibility`), so it must not stand in for test (a).
- **cut node - cut node**: never linked (a cut node vanishes as soon as the explorer reaches it).

Chain links are links too: a fully explored edge links its two vertex nodes, and a cut node is
linked to the vertex node at the other end of its stretch (when that end is a vertex). Such a
segment runs along an obstacle edge and was seen from inside the view circle, so test (b) holds
by construction and is not run; test (a) is run once (an edge is free on a valid terrain, but not
where obstacles overlap, as on hand-made terrains built without validation, and a cut node's
point is rounded, see `cut_point`).

**Trail nodes (deviation, decided).** The paper's graph holds memory nodes only, and nothing makes
it connected: two nodes seen from different places need not see each other through explored
ground. The product promises that every return path equals the known optimum, so a known way
home must always exist. The explorer's own path is such a way: every capsule's spine (from one
turning point to the next) was walked, so it is free and explored. The graph therefore also holds
the capsules' spine ends as *trail nodes* (ids ``-1, -2, ...``; a spine end that is exactly a seen
vertex is that vertex node), linked along the spines (each spine is checked with
`Terrain.is_free` once, since a walked segment is free only up to rounding: lazily, when a
planned path uses it, `verify_path`). Trail nodes are not linked to memory nodes otherwise; the
temporary end nodes link to them (`end_links`).

Incremental test (b)
====================

Every pending (*possible-2*) candidate keeps the stretches of its segment already covered, as an
interval set in the segment parameter, and the number of the memory's closed capsules already
tested. An update tests each candidate only against the capsules added since, and of those only
the capsules whose bounding box meets the candidate's (a vectorised box test, then the exact
segment-capsule intersection for the pairs left, `pair_params`). The open capsule (from the last
turning point to the current position) grows, so it is tested every update and its stretches are
not stored, as `TerrainMemory.covers_segment` does. When a candidate is covered it becomes a link
(after test (a) for cut-node pairs) and its record is dropped.

Storage of the links (compact)
==============================

Every link between two vertex nodes is a TPN pair (test (a) is TPN, and the chain links along
edges are TPN pairs too), so the links between vertex nodes are one bit per TPN pair
(``m / 8`` bytes, allocated with the first such link), found from either end through a
terrain-wide map from TPN CSR entry to pair index (`_tpn_index`, shared by every explorer of the
terrain, with the pairs' lengths as `math.dist` gives them, so that a link's length is exactly the
one the explorer computed). Links with a cut node or a trail node at one end (and, defensively,
a vertex pair that is not in TPN or whose length differs) are kept in a small dict of dicts
``{u: {w: length}}`` holding both directions. `graph` and `nx_graph` build a networkx graph on
demand; the planner searches the bits and the dicts directly (`LinkGraph.shortest_through`).

State held (per explorer) grows with what was seen, except the ``m / 8`` bytes of link bits:
dicts keyed by node and by node pair, arrays of the pending candidates. The terrain-wide TPN and
TPI are shared.
"""

from __future__ import annotations

import itertools
import math
import sys
import time
import weakref
from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING, Any

import networkx as nx
import numpy as np

from colony.geometry.capsule import cover_pairs, pair_params
from colony.geometry.csr import expand_ranges
from colony.geometry.intervals import TOL, Pairs
from colony.geometry.jit import njit
from colony.geometry.primitives import orient2d_scalar
from colony.terrain.tangent import enters_interior

if TYPE_CHECKING:
    from colony.explorer.memory import TerrainMemory

__all__ = [
    "LinkGraph",
    "LinkState",
    "coverage_of_segments",
    "cut_point",
    "link_graph",
    "pair_params",
]

# Above this many capsules to test, candidates come from the capsule index, not box tests.
_INDEX_FROM = 64

# Labels of the temporary end nodes in the paths `LinkGraph.shortest_through` returns (the same
# as `colony.explorer.planner.START` and ``GOAL``).
START = "start"
GOAL = "goal"


# ---------------------------------------------------------------------- the shared TPN index


@dataclass(frozen=True)
class _TpnIndex:
    """Terrain-wide look-ups over TPN pairs, shared by every explorer (see `_tpn_index`).

    Attributes:
        entry_pair: ``(2 m,)`` int32: the pair index of each CSR entry (both directions).
        lengths: ``(m,)`` float64: each pair's length as `math.dist` of the vertices' points.
    """

    entry_pair: np.ndarray
    lengths: np.ndarray


# Keyed by the (immutable, identity-hashed) `Visibility`: built once per terrain, dropped with it.
_TPN_INDEX: weakref.WeakKeyDictionary[Any, _TpnIndex] = weakref.WeakKeyDictionary()


def _tpn_index(terrain: Any) -> _TpnIndex:
    """The shared `_TpnIndex` of a terrain's TPN, built on first use."""
    vis = terrain.visibility
    got = _TPN_INDEX.get(vis)
    if got is not None:
        return got
    n = int(vis.n_vertices)
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(vis.indptr))
    cols = vis.indices.astype(np.int64)
    keys = np.minimum(rows, cols) * n + np.maximum(rows, cols)
    pairs = vis.pairs.astype(np.int64)
    pair_keys = pairs[:, 0] * n + pairs[:, 1]  # ascending: the pairs are lexicographic
    entry_pair = np.searchsorted(pair_keys, keys).astype(np.int32)
    # The explorer's link lengths are `math.dist` of the float points; numpy's hypot may differ
    # in the last bit, and the planner must return today's lengths exactly.
    pts = terrain.vertices.tolist()
    dist = math.dist
    lengths = np.array([dist(pts[i], pts[j]) for i, j in vis.pairs.tolist()], dtype=np.float64)
    entry_pair.setflags(write=False)
    lengths.setflags(write=False)
    got = _TpnIndex(entry_pair, lengths)
    _TPN_INDEX[vis] = got
    return got


@njit
def _find_pair(indptr, indices, entry_pair, a, b):  # pragma: no cover - compiled
    """The TPN pair index of vertices ``a``, ``b`` (``-1``: not a TPN pair)."""
    lo, hi = indptr[a], indptr[a + 1]
    while lo < hi:
        mid = (lo + hi) // 2
        if indices[mid] < b:
            lo = mid + 1
        else:
            hi = mid
    if lo < indptr[a + 1] and indices[lo] == b:
        return entry_pair[lo]
    return -1


@njit
def _set_pairs(bits, indptr, indices, entry_pair, lengths, v):  # pragma: no cover - compiled
    """``(neighbours, lengths)`` of the vertex-vertex links of vertex ``v`` (row order)."""
    lo, hi = indptr[v], indptr[v + 1]
    nb = np.empty(hi - lo, dtype=np.int64)
    ln = np.empty(hi - lo, dtype=np.float64)
    k = 0
    for e in range(lo, hi):
        p = entry_pair[e]
        if bits[p >> 3] & (1 << (p & 7)):
            nb[k] = indices[e]
            ln[k] = lengths[p]
            k += 1
    return nb[:k], ln[:k]


class LinkState(IntEnum):
    """State of a candidate link (the paper's link tables)."""

    IMPOSSIBLE = 0
    POSSIBLE_1 = 1
    POSSIBLE_2 = 2
    EXISTS = 3


# ---------------------------------------------------------------------- geometry (vectorised)


def _box_pairs(seg: np.ndarray, caps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(segment row, capsule row)`` of every pair whose bounding boxes meet."""
    if len(seg) == 0 or len(caps) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return _box_pairs_kernel(
        np.ascontiguousarray(seg, dtype=np.float64), np.ascontiguousarray(caps, dtype=np.float64)
    )


@njit
def _push(out_s, out_c, n, s, c):  # pragma: no cover - compiled
    """Store pair ``(s, c)`` at row ``n`` of two growing arrays (doubled when full)."""
    if n == out_s.shape[0]:
        out_s = np.concatenate((out_s, np.empty(n, dtype=np.int64)))
        out_c = np.concatenate((out_c, np.empty(n, dtype=np.int64)))
    out_s[n] = s
    out_c[n] = c
    return out_s, out_c


@njit
def _box_pairs_kernel(seg, caps):  # pragma: no cover - compiled
    k, m = seg.shape[0], caps.shape[0]
    c_lo_x = np.empty(m)
    c_hi_x = np.empty(m)
    c_lo_y = np.empty(m)
    c_hi_y = np.empty(m)
    for j in range(m):
        r = caps[j, 4]
        c_lo_x[j] = min(caps[j, 0], caps[j, 2]) - r
        c_hi_x[j] = max(caps[j, 0], caps[j, 2]) + r
        c_lo_y[j] = min(caps[j, 1], caps[j, 3]) - r
        c_hi_y[j] = max(caps[j, 1], caps[j, 3]) + r
    out_s = np.empty(64, dtype=np.int64)
    out_c = np.empty(64, dtype=np.int64)
    n = 0
    for i in range(k):
        lo_x, hi_x = min(seg[i, 0], seg[i, 2]), max(seg[i, 0], seg[i, 2])
        lo_y, hi_y = min(seg[i, 1], seg[i, 3]), max(seg[i, 1], seg[i, 3])
        for j in range(m):
            if lo_x <= c_hi_x[j] and hi_x >= c_lo_x[j] and lo_y <= c_hi_y[j] and hi_y >= c_lo_y[j]:
                out_s, out_c = _push(out_s, out_c, n, i, j)
                n += 1
    return out_s[:n], out_c[:n]


def coverage_of_segments(
    seg: np.ndarray,
    capsules: np.ndarray,
    prior: list[Pairs] | None = None,
    pairs: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, list[Pairs]]:
    """Test (b) for many segments at once: which lie wholly inside the union of the capsules.

    Args:
        seg: ``(k, 4)`` segments ``(ax, ay, bx, by)``.
        capsules: ``(m, 5)`` capsules.
        prior: Per segment, stretches already known to be covered (or None).
        pairs: ``(segment row, capsule row)`` of the pairs to intersect (a superset of those that
            meet, e.g. from a spatial index); default: every pair whose bounding boxes meet.

    Returns:
        ``(covered, stretches)``: ``(k,)`` bool, and per segment its covered stretches (the
        union of ``prior`` and what these capsules cover), ``((0.0, 1.0),)`` when covered.
    """
    k = len(seg)
    stretches: list[Pairs] = list(prior) if prior is not None else [() for _ in range(k)]
    if k == 0:
        return np.zeros(0, dtype=bool), stretches
    si, ci = _box_pairs(seg, capsules) if pairs is None else pairs
    if si.size == 0:
        return np.zeros(k, dtype=bool), stretches
    # Prior stretches as flat arrays for the compiled sweep (`cover_pairs`).
    counts = [len(st) for st in stretches] if prior is not None else None
    if counts is not None and any(counts):
        off = np.zeros(k + 1, dtype=np.int64)
        np.cumsum(counts, out=off[1:])
        flat = [x for st in stretches for x in st]
        p_lo = np.array([a for a, _ in flat], dtype=np.float64)
        p_hi = np.array([b for _, b in flat], dtype=np.float64)
    else:
        off = np.zeros(k + 1, dtype=np.int64)
        p_lo = p_hi = np.zeros(0)
    touched, covered, o_off, o_lo, o_hi = cover_pairs(seg, capsules, si, ci, off, p_lo, p_hi, TOL)
    bounds = o_off.tolist()
    lo_list, hi_list = o_lo.tolist(), o_hi.tolist()
    cov = covered.tolist()
    for s in np.flatnonzero(touched).tolist():
        if cov[s]:
            stretches[s] = ((0.0, 1.0),)
        else:
            a0, a1 = bounds[s], bounds[s + 1]
            stretches[s] = tuple(zip(lo_list[a0:a1], hi_list[a0:a1], strict=True))
    return covered, stretches


class _CapsuleIndex:
    """A coarse uniform grid listing, per cell, the capsules whose bounding box meets it (sparse).

    Test (b) for a fresh segment (a temporary node's link, a new candidate) needs the capsules
    the segment can meet; with many capsules (a long walk, merged maps) testing every capsule's
    box costs segments x capsules. A capsule meeting the segment meets it at a point of some
    cell the segment passes through, and it is listed in that cell, so the capsules of the cells
    along the segment (a padded column walk on this grid, `_index_pairs`) are all the
    candidates. Cells are about two view radii wide (at least 1/256 of the terrain).
    """

    def __init__(self, width: float, height: float, radius: float) -> None:
        cell = max(2.0 * radius, max(width, height) / 256.0)
        self.ncols = max(1, min(512, math.ceil(width / cell)))
        self.nrows = max(1, min(512, math.ceil(height / cell)))
        self._cw = width / self.ncols
        self._ch = height / self.nrows
        self._pad = 1e-9 * max(1.0, width, height)
        self._cells: list[np.ndarray] = []
        self._caps: list[np.ndarray] = []
        self.n = 0
        self._csr: tuple[np.ndarray, np.ndarray] | None = None

    def add(self, caps: np.ndarray) -> None:
        """Index the next capsules (their ids follow the ones indexed so far)."""
        if len(caps) == 0:
            return
        r = caps[:, 4] + self._pad  # a hair wider: rounding never drops a cell the box meets
        lo_x = np.minimum(caps[:, 0], caps[:, 2]) - r
        hi_x = np.maximum(caps[:, 0], caps[:, 2]) + r
        lo_y = np.minimum(caps[:, 1], caps[:, 3]) - r
        hi_y = np.maximum(caps[:, 1], caps[:, 3]) + r
        c0 = np.clip(np.floor(lo_x / self._cw), 0, self.ncols - 1).astype(np.int64)
        c1 = np.clip(np.floor(hi_x / self._cw), 0, self.ncols - 1).astype(np.int64)
        r0 = np.clip(np.floor(lo_y / self._ch), 0, self.nrows - 1).astype(np.int64)
        r1 = np.clip(np.floor(hi_y / self._ch), 0, self.nrows - 1).astype(np.int64)
        nc = c1 - c0 + 1
        box, local = expand_ranges(np.zeros_like(nc), nc * (r1 - r0 + 1))
        cells = (r0[box] + local // nc[box]) * self.ncols + c0[box] + local % nc[box]
        self._cells.append(cells)
        self._caps.append(box + self.n)
        self.n += len(caps)
        self._csr = None

    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        """The ``(cell, capsule)`` entries sorted by cell (sparse: no table of all cells)."""
        if self._csr is None:
            cells = np.concatenate(self._cells) if self._cells else np.zeros(0, np.int64)
            caps = np.concatenate(self._caps) if self._caps else np.zeros(0, np.int64)
            order = np.argsort(cells, kind="stable")
            self._cells, self._caps = [cells[order]], [caps[order]]
            self._csr = (self._cells[0], self._caps[0])
        return self._csr

    def pairs(self, seg: np.ndarray, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """``(segment row, capsule id)`` of the indexed capsules (ids >= ``first``) each segment
        may meet, without repeats."""
        if len(seg) == 0 or self.n <= first:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        cells, caps = self._table()
        return _index_pairs(
            np.ascontiguousarray(seg, dtype=np.float64),
            cells,
            caps,
            self.ncols,
            self.nrows,
            self._cw,
            self._ch,
            self._pad,
            int(first),
            self.n,
        )


@njit
def _index_pairs(seg, cells, caps, ncols, nrows, cw, ch, pad, first, n):  # pragma: no cover
    """`_CapsuleIndex.pairs`, compiled: walk each segment's columns, list the cells' capsules.

    In each column band the segment's y range (padded by ``pad``) gives the rows; the cells
    visited are a superset of those the segment meets, so no capsule that meets it is missed.
    A stamp per capsule keeps each pair once.
    """
    k = seg.shape[0]
    stamp = np.full(n, -1, dtype=np.int64)
    out_s = np.empty(64, dtype=np.int64)
    out_c = np.empty(64, dtype=np.int64)
    m = 0
    for s in range(k):
        x0, y0, x1, y1 = seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3]
        if x0 > x1:
            x0, y0, x1, y1 = x1, y1, x0, y0
        c0 = min(max(math.floor((x0 - pad) / cw), 0), ncols - 1)
        c1 = min(max(math.floor((x1 + pad) / cw), 0), ncols - 1)
        dx = x1 - x0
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
            ylo = min(ya, yb) - pad
            yhi = max(ya, yb) + pad
            r0 = min(max(math.floor(ylo / ch), 0), nrows - 1)
            r1 = min(max(math.floor(yhi / ch), 0), nrows - 1)
            for row in range(r0, r1 + 1):
                cell = row * ncols + col
                lo = np.searchsorted(cells, cell, side="left")
                hi = np.searchsorted(cells, cell, side="right")
                for q in range(lo, hi):
                    c = caps[q]
                    if c >= first and stamp[c] != s:
                        stamp[c] = s
                        out_s, out_c = _push(out_s, out_c, m, s, c)
                        m += 1
    return out_s[:m], out_c[:m]


# ---------------------------------------------------------------------- cut node points

_ULP = 2.0**-52


# Offset of a cut node's planner point off its edge, relative to the terrain's size: a hundred
# times the memory's dead band for "on a line" (1e-9 of the size), far above rounding.
_CUT_OFFSET_REL = 1e-7


def cut_point(terrain: Any, edge: int, position: Any) -> tuple[float, float]:
    """A cut node's point as the planner uses it: just outside its edge.

    The memory computes a cut node's point as ``s0 + t (s1 - s0)``, which rounds a hair into the
    obstacle about half of the time; a segment ending there is then not free for the exact
    collision test, although the node is on the boundary. Worse, an explorer that heads for cut
    nodes ends up walking *on* the edge's line, and from there the memory cannot follow the edge
    past its end vertex (its "facing the explorer" test is an exact orientation, zero on the
    line). So the planner uses the point moved along the edge's outward normal by ``1e-7`` of the
    terrain's size (and at least until it is not strictly left of the edge, i.e. inside): the
    explorer then walks just outside the edge. (The memory's own point is kept for everything the
    memory compares, e.g. stretch ends.)
    """
    x, y = float(position[0]), float(position[1])
    a = int(terrain.edges[edge, 0])
    b = int(terrain.edges[edge, 1])
    ax, ay = float(terrain.vertices[a, 0]), float(terrain.vertices[a, 1])
    bx, by = float(terrain.vertices[b, 0]), float(terrain.vertices[b, 1])
    dx, dy = bx - ax, by - ay
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return (x, y)
    nx_, ny_ = dy / norm, -dx / norm  # right of a -> b: outside (rings are counter-clockwise)
    off = _CUT_OFFSET_REL * max(1.0, float(terrain.width), float(terrain.height))
    q = (x + off * nx_, y + off * ny_)
    eps = max(abs(x), abs(y), 1.0) * _ULP
    for _ in range(64):
        if orient2d_scalar(ax, ay, bx, by, q[0], q[1]) < 0:
            break
        off = 2.0 * off + eps
        q = (x + off * nx_, y + off * ny_)
    width, height = float(terrain.width), float(terrain.height)
    return (min(max(q[0], 0.0), width), min(max(q[1], 0.0), height))


# ---------------------------------------------------------------------- the link graph


@dataclass
class _Cut:
    """What the link graph keeps of a live cut node (for its lifetime)."""

    edge: int
    position: tuple[float, float]  # the planner's point (`cut_point`)
    raw: tuple[float, float]  # the memory's point
    column: dict[int, int]  # TPI column of its edge: vertex -> state (PARTIAL or WHOLE)
    failed: set[int] = field(default_factory=set)  # vertices for which test (a) failed


class LinkGraph:
    """The links of one explorer's memory, updated incrementally (paper, section 4).

    Nodes: vertex nodes (their vertex index), live cut nodes (their memory id, ``>= n``) and trail
    nodes (negative ids; see the module docstring). `graph` gives the links as a networkx graph
    with the lengths as ``weight``; the path manager plans on it with temporary end nodes
    (`end_links`).

    Args:
        memory: The explorer's memory (read through its public API; never modified).

    Attributes:
        memory: The memory.
        stats: Counters and seconds spent (``updates``, ``candidates_tested``, ``capsule_pairs``,
            ``free_tests``, ``links``, ``seconds``), for benchmarks.
    """

    def __init__(self, memory: TerrainMemory) -> None:
        self.memory = memory
        self.terrain = memory.terrain
        self._n = self.terrain.n_vertices
        self._vis = self.terrain.visibility if self._n else None
        self._tpn: _TpnIndex | None = None  # the shared TPN index (with the first vertex link)
        self._bits = bytearray()  # one bit per TPN pair: linked (allocated with the first link)
        self._dyn: dict[int, dict[int, float]] = {}  # other links, both directions
        self._dyn_version = 0  # bumped whenever _dyn changes (its CSR form is cached)
        self._dyn_csr: tuple[Any, ...] | None = None
        # Vertices that are nodes of the graph (networkx's: linked once, or a start link's end;
        # a vertex stays a node when its links are dropped), one byte each.
        self._in_graph = bytearray(self._n)
        self._ghosts: set[int] = set()  # other ids a start link made nodes (networkx did)
        self._n_links = 0
        self._pos: dict[int, tuple[float, float]] = {}
        self._vertices: set[int] = set()
        self._vertex_at: dict[tuple[float, float], int] = {}
        self._cuts: dict[int, _Cut] = {}
        self._full: set[int] = set()
        self._trail_at: dict[tuple[float, float], int] = {}
        self._next_trail = -1
        self._trail_caps = 0
        # Pending (possible-2) candidates in slots: key (i < j), segment, capsules tested, covered
        # stretches.
        self._slot: dict[tuple[int, int], int] = {}
        self._keys: list[tuple[int, int] | None] = []
        self._seg = np.zeros((16, 4))
        self._tested = np.full(16, -1, dtype=np.int64)
        self._cov: list[Pairs] = []
        self._free_slots: list[int] = []
        self._of_cut: dict[int, set[tuple[int, int]]] = {}
        self._failed: set[tuple[int, int]] = set()  # vertex pairs whose test (a) failed (none)
        self._unverified: set[tuple[int, int]] = set()  # trail links not checked yet
        self._index: _CapsuleIndex | None = None
        self._seen_key: tuple[Any, ...] | None = None
        self.stats: dict[str, float] = {
            "updates": 0,
            "candidates_tested": 0,
            "capsule_pairs": 0,
            "free_tests": 0,
            "links": 0,
            "seconds": 0.0,
        }

    # ------------------------------------------------------------------ queries

    @property
    def nx_graph(self) -> nx.Graph:
        """A networkx snapshot of the links (a copy, built on every access: costly).

        Trail links are not verified first (`graph` verifies them, and adds the positions).
        Changing it changes nothing here. For cheap queries use `has_node`, `has_link`,
        `links`, `edges` and `n_links`.
        """
        return self._to_nx(pos=False)

    def graph(self) -> nx.Graph:
        """A copy of the link graph: nodes as described above, ``weight`` = segment length.

        Node attribute ``pos`` holds each node's ``(x, y)``. Reflects the last `update`.
        """
        self.verify_all()
        return self._to_nx(pos=True)

    def _to_nx(self, *, pos: bool) -> nx.Graph:
        g = nx.Graph()
        nodes = [int(v) for v in np.flatnonzero(np.frombuffer(self._in_graph, np.uint8))]
        nodes += list(self._cuts)
        nodes += list(range(-1, self._next_trail, -1))
        nodes += sorted(self._ghosts)
        if pos:
            g.add_nodes_from((u, {"pos": self._pos[u]}) for u in nodes)
        else:
            g.add_nodes_from(nodes)
        g.add_weighted_edges_from(self.edges(data=True))
        return g

    def has_node(self, node: Any) -> bool:
        """Whether ``node`` is a node of the graph (`nx_graph`'s nodes, without building it)."""
        if not isinstance(node, int | np.integer):
            return False
        node = int(node)
        if 0 <= node < self._n:
            return bool(self._in_graph[node])
        if node < 0 and node > self._next_trail:
            return True
        return node in self._cuts or node in self._ghosts

    @property
    def n_nodes(self) -> int:
        """Number of nodes (`has_node`), without building a graph."""
        return (
            self._in_graph.count(1) + len(self._cuts) + (-1 - self._next_trail) + len(self._ghosts)
        )

    @property
    def n_links(self) -> int:
        """Number of links (as of the last `update`)."""
        return self._n_links

    def edges(self, data: bool = False) -> Any:
        """Iterate over the links: ``(u, w)``, or ``(u, w, length)`` with ``data``.

        Vertex-vertex links first (``u < w``), then the others (each once).
        """
        if self._bits and self._tpn is not None:
            vis = self._vis
            assert vis is not None
            bits = np.unpackbits(np.frombuffer(self._bits, np.uint8), bitorder="little")
            idx = np.flatnonzero(bits[: vis.n_pairs])
            pairs = vis.pairs[idx].tolist()
            if data:
                lengths = self._tpn.lengths[idx].tolist()
                for (u, w), d in zip(pairs, lengths, strict=True):
                    yield u, w, d
            else:
                for u, w in pairs:
                    yield u, w
        for u, row in self._dyn.items():
            for w, d in row.items():
                if u < w:  # both directions are held: each link once
                    yield (u, w, d) if data else (u, w)

    def raw_position(self, node: int) -> tuple[float, float]:
        """A live cut node's point as the memory computes it (other nodes: `position`)."""
        cut = self._cuts.get(node)
        return cut.raw if cut is not None else self.position(node)

    def position(self, node: int) -> tuple[float, float]:
        """``(x, y)`` of a node of the graph (a vertex, a live cut node or a trail node).

        For a cut node, the planner's point (`cut_point`).
        """
        if node in self._pos:
            return self._pos[node]
        if 0 <= node < self._n:
            x, y = self.terrain.vertices[node]
            return (float(x), float(y))
        raise KeyError(f"no node {node} in the link graph")

    def has_link(self, a: int, b: int) -> bool:
        """Whether a link exists (as of the last `update`)."""
        if self._bits and 0 <= a < self._n and 0 <= b < self._n:
            p = self._pair(a, b)
            if p >= 0 and self._bits[p >> 3] & (1 << (p & 7)):
                return True
        row = self._dyn.get(a)
        return row is not None and b in row

    def links(self, node: int) -> dict[int, float]:
        """The nodes linked to ``node`` and the lengths (as of the last `update`)."""
        out: dict[int, float] = {}
        if self._bits and 0 <= node < self._n:
            nb, ln = self._vertex_row(node)
            out = dict(zip(nb.tolist(), ln.tolist(), strict=True))
        row = self._dyn.get(node)
        if row:
            out.update(row)
        return out

    def _pair(self, a: int, b: int) -> int:
        """TPN pair index of two vertices (``-1``: not a pair)."""
        vis = self._vis
        assert vis is not None and self._tpn is not None
        return int(_find_pair(vis.indptr, vis.indices, self._tpn.entry_pair, a, b))

    def _vertex_row(self, v: int) -> tuple[np.ndarray, np.ndarray]:
        vis = self._vis
        assert vis is not None and self._tpn is not None
        bits = np.frombuffer(self._bits, np.uint8)
        return _set_pairs(bits, vis.indptr, vis.indices, self._tpn.entry_pair, self._tpn.lengths, v)

    @property
    def n_pending(self) -> int:
        """Candidates in state possible-2 (waiting for test (b))."""
        return len(self._slot)

    def state(self, a: int, b: int) -> LinkState:
        """The state of the candidate link between two nodes (as of the last `update`)."""
        if a == b:
            return LinkState.IMPOSSIBLE
        if self.has_link(a, b):
            return LinkState.EXISTS
        i, j = (a, b) if a < b else (b, a)
        if i < 0 or (i >= self._n and j >= self._n):
            return LinkState.IMPOSSIBLE  # trail nodes link only along spines; cut-cut never
        if (i, j) in self._slot:
            return LinkState.POSSIBLE_2
        vis = self._vis
        if vis is None:
            return LinkState.IMPOSSIBLE
        if j < self._n:  # two vertex nodes
            if not vis.visible(i, j) or (i, j) in self._failed:
                return LinkState.IMPOSSIBLE
            if i in self._vertices and j in self._vertices:
                return LinkState.POSSIBLE_2  # both seen: only test (b) left (not asked yet)
            return LinkState.POSSIBLE_1
        cut = self._cuts.get(j)
        if cut is None or i not in cut.column or i in cut.failed:
            return LinkState.IMPOSSIBLE
        return LinkState.POSSIBLE_2 if i in self._vertices else LinkState.POSSIBLE_1

    # ------------------------------------------------------------------ update

    def update(self) -> bool:
        """Bring the links up to date with the memory (new nodes, vanished cut nodes, capsules).

        Cheap when nothing changed since the last call (one tuple comparison).

        Returns:
            Whether anything was looked at (the memory or its capsules had changed).
        """
        mem = self.memory
        caps = mem.capsules
        oc = mem.open_capsule
        seen_key = (mem.version, len(caps), None if oc is None else tuple(oc.tolist()))
        if seen_key == self._seen_key:
            return False
        clock = time.perf_counter()
        self._seen_key = seen_key
        self.stats["updates"] += 1
        if self._n:
            self._sync_vertices()
            self._sync_cuts()
            self._sync_full()
        self._sync_trail(caps)
        self._test_pending(caps, oc)
        self.stats["seconds"] += time.perf_counter() - clock
        return True

    # ---- nodes

    def _sync_vertices(self) -> None:
        vn = self.memory.vertex_nodes()
        if len(vn) == len(self._vertices):
            return
        vis = self._vis
        assert vis is not None
        verts = self.terrain.vertices
        for v in vn.tolist():
            if v in self._vertices:
                continue
            self._vertices.add(v)
            p = (float(verts[v, 0]), float(verts[v, 1]))
            self._pos[v] = p
            self._vertex_at[p] = v
            trail = self._trail_at.get(p)
            if trail is not None:  # the explorer stood here before it saw the vertex
                self._add_link(trail, v, 0.0)
            for u in vis.neighbours(v).tolist():
                if u in self._vertices:
                    self._add_candidate(u, v)
            for c, cut in self._cuts.items():
                if v in cut.column:
                    self._add_candidate(v, c)

    def _sync_cuts(self) -> None:
        mem = self.memory
        live = set(mem.cut_node_ids().tolist())
        for c in [c for c in self._cuts if c not in live]:
            self._drop_cut(c)
        vis = self._vis
        assert vis is not None
        for c in live:
            cut = self._cuts.get(c)
            rec = mem.cut_node(c)
            if cut is None:
                verts, states = vis.edge_column(rec.edge)
                raw = (float(rec.position[0]), float(rec.position[1]))
                p = cut_point(self.terrain, rec.edge, raw)
                column = dict(zip(verts.tolist(), states.tolist(), strict=True))
                cut = _Cut(rec.edge, p, raw, column)
                self._cuts[c] = cut
                self._pos[c] = p
                self._of_cut[c] = set()
                for v in cut.column:
                    if v in self._vertices:
                        self._add_candidate(v, c)
            # Chain link: the other end of its stretch, when that end is a vertex node. The link
            # of a surviving cut node may change (stretches joined); an old chain link stays
            # valid (free along the edge, and the explored area only grows).
            link = rec.link
            if (
                0 <= link < self._n
                and link in self._vertices
                and link not in cut.failed
                and not self.has_link(c, link)
            ):
                self.stats["free_tests"] += 1
                if self.terrain.is_free(cut.position, self._pos[link]):
                    self._add_link(c, link, math.dist(cut.position, self._pos[link]))
                else:  # only on terrains whose obstacles overlap (an edge inside another)
                    cut.failed.add(link)
                    self._free_slot((link, c))

    def _sync_full(self) -> None:
        fe = self.memory.fully_explored_edges()
        if len(fe) == len(self._full):
            return
        edges = self.terrain.edges
        for e in fe.tolist():
            if e in self._full:
                continue
            a, b = int(edges[e, 0]), int(edges[e, 1])
            if a not in self._vertices or b not in self._vertices:
                continue  # picked up once both vertex nodes are registered
            self._full.add(e)
            self.stats["free_tests"] += 1
            if self.terrain.is_free(self._pos[a], self._pos[b]):
                self._add_link(a, b, math.dist(self._pos[a], self._pos[b]))
            else:  # only on terrains whose obstacles overlap (an edge inside another)
                self._failed.add((min(a, b), max(a, b)))
                self._free_slot((min(a, b), max(a, b)))

    def _drop_cut(self, c: int) -> None:
        for key in self._of_cut.pop(c, set()):
            self._free_slot(key)
        if c in self._dyn:
            self._dyn_version += 1
        for w in self._dyn.pop(c, {}):
            row = self._dyn[w]
            del row[c]
            if not row:
                del self._dyn[w]
            self._n_links -= 1
        self._cuts.pop(c, None)
        self._pos.pop(c, None)

    def _trail_node(self, p: tuple[float, float]) -> int:
        v = self._vertex_at.get(p)
        if v is not None:
            return v
        t = self._trail_at.get(p)
        if t is None:
            t = self._next_trail
            self._next_trail -= 1
            self._trail_at[p] = t
            self._pos[t] = p
        return t

    def _index_capsules(self, caps: np.ndarray) -> _CapsuleIndex | None:
        """The capsule index, brought up to date (None while there are no closed capsules)."""
        if len(caps) == 0:
            return None
        if self._index is None:
            t = self.terrain
            self._index = _CapsuleIndex(float(t.width), float(t.height), float(caps[0, 4]))
        if self._index.n < len(caps):
            self._index.add(caps[self._index.n :])
        return self._index

    def _pairs(
        self, seg: np.ndarray, caps: np.ndarray, first: int, oc: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Capsules each segment may meet: closed ones from ``first`` on (index or boxes), and
        the open capsule (as the last row of the returned capsule array)."""
        rows_l, cols_l = [], []
        if len(caps) - first > _INDEX_FROM:
            index = self._index_capsules(caps)
            assert index is not None
            si, ci = index.pairs(seg, first)
        else:
            si, ci = _box_pairs(seg, caps[first:])
            ci = ci + first
        rows_l.append(si)
        cols_l.append(ci)
        allcaps = caps
        if oc is not None:
            allcaps = np.concatenate([caps, oc.reshape(1, 5)])
            so, _ = _box_pairs(seg, oc.reshape(1, 5))
            rows_l.append(so)
            cols_l.append(np.full(len(so), len(caps), dtype=np.int64))
        return np.concatenate(rows_l), np.concatenate(cols_l), allcaps

    def _sync_trail(self, caps: np.ndarray) -> None:
        if self._trail_caps >= len(caps):
            return
        for row in caps[self._trail_caps :].tolist():
            a, b = (row[0], row[1]), (row[2], row[3])
            ia, ib = self._trail_node(a), self._trail_node(b)
            if ia == ib or self.has_link(ia, ib):
                continue
            # Walked, so free up to rounding: checked when a path uses it (`verify_path`).
            self._add_link(ia, ib, math.dist(a, b))
            self._unverified.add((ia, ib) if ia < ib else (ib, ia))
        self._trail_caps = len(caps)

    def verify_path(self, nodes: list[Any]) -> bool:
        """Check the trail links a path uses (test (a), once each); drop those that fail.

        Returns:
            Whether every link of the path is verified (False: some were dropped; plan again).
        """
        ok = True
        for u, w in itertools.pairwise(nodes):
            key = (u, w) if u < w else (w, u)
            if key not in self._unverified:
                continue
            self._unverified.discard(key)
            self.stats["free_tests"] += 1
            if not self.terrain.is_free(self._pos[u], self._pos[w]):
                self.drop_link(u, w)
                ok = False
        return ok

    def verify_all(self) -> None:
        """Check every trail link not checked yet."""
        for u, w in list(self._unverified):
            self.verify_path([u, w])

    @property
    def trail_nodes(self) -> list[int]:
        """The trail node ids (spine ends that are not vertex nodes)."""
        return list(self._trail_at.values())

    # ---- candidates

    def drop_link(self, a: int, b: int) -> None:
        """Remove a link that proved not walkable (never re-added)."""
        self._remove_link(a, b)
        i, j = (a, b) if a < b else (b, a)
        if j >= self._n and j in self._cuts:
            self._cuts[j].failed.add(i)
        else:
            self._failed.add((i, j))
        self._free_slot((i, j))

    def _add_link(self, a: int, b: int, length: float) -> None:
        key = (a, b) if a < b else (b, a)
        if key in self._slot:
            self._free_slot(key)
        if self.has_link(a, b):
            return  # the first length stays (as networkx's add-if-absent did)
        length = float(length)
        self.stats["links"] += 1
        self._n_links += 1
        n = self._n
        for u in (a, b):
            if 0 <= u < n:
                self._in_graph[u] = 1
        if 0 <= a < n and 0 <= b < n:
            if self._tpn is None:
                self._tpn = _tpn_index(self.terrain)
            p = self._pair(a, b)
            # A TPN pair whose length is the shared one is a bit; anything else (not expected:
            # every vertex-vertex link is a TPN pair of that length) goes to the dicts.
            if p >= 0 and length == float(self._tpn.lengths[p]):
                if not self._bits:
                    self._bits = bytearray((len(self._tpn.lengths) + 7) // 8)
                self._bits[p >> 3] |= 1 << (p & 7)
                return
        self._dyn.setdefault(a, {})[b] = length
        self._dyn.setdefault(b, {})[a] = length
        self._dyn_version += 1

    def _remove_link(self, a: int, b: int) -> None:
        """Remove a link if it exists (its end nodes stay nodes, as in networkx)."""
        if self._bits and 0 <= a < self._n and 0 <= b < self._n:
            p = self._pair(a, b)
            if p >= 0 and self._bits[p >> 3] & (1 << (p & 7)):
                self._bits[p >> 3] &= ~(1 << (p & 7)) & 0xFF
                self._n_links -= 1
                return
        row = self._dyn.get(a)
        if row is None or b not in row:
            return
        for u, w in ((a, b), (b, a)):
            r = self._dyn[u]
            del r[w]
            if not r:
                del self._dyn[u]
        self._dyn_version += 1
        self._n_links -= 1

    def _add_candidate(self, i: int, j: int) -> None:
        key = (i, j) if i < j else (j, i)
        if key in self._slot or key in self._failed or self.has_link(*key):
            return
        if key[1] >= self._n and key[0] in self._cuts[key[1]].failed:
            return
        if self._free_slots:
            s = self._free_slots.pop()
        else:
            s = len(self._keys)
            if s >= len(self._tested):
                cap = 2 * len(self._tested)
                seg = np.zeros((cap, 4))
                seg[: len(self._seg)] = self._seg
                tested = np.full(cap, -1, dtype=np.int64)
                tested[: len(self._tested)] = self._tested
                self._seg, self._tested = seg, tested
            self._keys.append(None)
            self._cov.append(())
        pi, pj = self._pos[key[0]], self._pos[key[1]]
        self._seg[s] = (pi[0], pi[1], pj[0], pj[1])
        self._tested[s] = 0
        self._keys[s] = key
        self._cov[s] = ()
        self._slot[key] = s
        if key[1] >= self._n:
            self._of_cut[key[1]].add(key)

    def _free_slot(self, key: tuple[int, int]) -> None:
        s = self._slot.pop(key, None)
        if s is None:
            return
        self._keys[s] = None
        self._cov[s] = ()
        self._tested[s] = -1
        self._free_slots.append(s)
        if key[1] >= self._n:
            of = self._of_cut.get(key[1])
            if of is not None:
                of.discard(key)

    def _test_pending(self, caps: np.ndarray, oc: np.ndarray | None) -> None:
        """Test (b) of the pending candidates against the capsules they have not met yet."""
        if not self._slot:
            return
        slots = np.fromiter(self._slot.values(), dtype=np.int64, count=len(self._slot))
        tested = self._tested[slots]
        done: list[int] = []
        n_caps = len(caps)
        for t0 in np.unique(tested).tolist():
            rows = slots[tested == t0]
            if t0 < n_caps:
                done.extend(self._cover_rows(rows, caps, t0, None, store=True))
        self._tested[slots] = n_caps
        if oc is not None:
            rest = np.array([s for s in slots.tolist() if self._keys[s] is not None], np.int64)
            # The open capsule grows: its stretches are not stored (tested again next time).
            done.extend(self._cover_rows(rest, caps, n_caps, oc, store=False))
        if done:
            self._promote(sorted(set(done)))

    def _cover_rows(
        self,
        rows: np.ndarray,
        caps: np.ndarray,
        first: int,
        oc: np.ndarray | None,
        *,
        store: bool,
    ) -> list[int]:
        """Cover candidate slots ``rows`` with the capsules from ``first`` on (and ``oc``);
        returns the slots now wholly covered."""
        if rows.size == 0:
            return []
        seg = self._seg[rows]
        self.stats["candidates_tested"] += len(rows)
        si, ci, allcaps = self._pairs(seg, caps, first, oc)
        self.stats["capsule_pairs"] += len(si)
        if si.size == 0:
            return []
        prior = [self._cov[s] for s in rows.tolist()]
        covered, stretches = coverage_of_segments(seg, allcaps, prior, (si, ci))
        out = []
        for k in np.unique(si).tolist():
            s = int(rows[k])
            if covered[k]:
                out.append(s)
            elif store:
                self._cov[s] = stretches[k]
        return out

    def _promote(self, slots: list[int]) -> None:
        """Covered candidates become links; cut-node pairs first pass test (a)."""
        keys = [self._keys[s] for s in slots]
        cut_keys = [k for k in keys if k is not None and k[1] >= self._n]
        free: dict[tuple[int, int], bool] = {}
        if cut_keys:
            a = np.array([self._pos[k[0]] for k in cut_keys])
            b = np.array([self._pos[k[1]] for k in cut_keys])
            self.stats["free_tests"] += len(cut_keys)
            ok = self.terrain.segments_free(a, b) if len(cut_keys) > 1 else None
            for n_, k in enumerate(cut_keys):
                free[k] = bool(ok[n_]) if ok is not None else self.terrain.is_free(a[0], b[0])
        for k in keys:
            if k is None:
                continue
            if k[1] >= self._n and not free[k]:
                self._cuts[k[1]].failed.add(k[0])
                self._free_slot(k)
                continue
            self._add_link(k[0], k[1], math.dist(self._pos[k[0]], self._pos[k[1]]))

    # ------------------------------------------------------------------ temporary end nodes

    def end_links(
        self,
        point: Any,
        *,
        near: float = 0.0,
        extra: dict[int, float] | None = None,
    ) -> dict[int, float]:
        """Links of a temporary node at ``point``: every node passing both tests from it.

        The paper's start node (ENOD): linked to every memory node for which the segment from the
        point is free (test (a), `Terrain.segments_free`) and wholly explored (test (b)). Trail
        nodes are candidates too when within ``near`` of the point (the disc around a spine end is
        explored). Vertex nodes are first pruned with the exact local wedge test (a segment
        leaving a vertex into its obstacle's interior angle is not free). Call `update` first.

        Args:
            point: ``(x, y)`` of the temporary node.
            near: Trail nodes within this distance are candidates.
            extra: Links to add as they are (e.g. the open leg to the last turning point).

        Returns:
            ``{node: length}``.
        """
        p = (float(point[0]), float(point[1]))
        out: dict[int, float] = dict(extra or {})
        verts = [v for v in self._vertices]
        cand: list[int] = []
        if verts:
            va = np.array(verts, dtype=np.int64)
            vp = self.terrain.vertices[va]
            d = np.array(p) - vp
            moved = (d[:, 0] != 0.0) | (d[:, 1] != 0.0)
            ok = ~enters_interior(self.terrain, va, d) | ~moved
            cand.extend(va[ok].tolist())
        cand.extend(self._cuts)
        if near > 0.0:
            for t, q in ((t, self._pos[t]) for t in self._trail_at.values()):
                if math.dist(p, q) <= near:
                    cand.append(t)
        cand = [c for c in cand if c not in out]
        if not cand:
            return out
        seg = np.array([(p[0], p[1], *self._pos[c]) for c in cand])
        mem = self.memory
        si, ci, allcaps = self._pairs(seg, mem.capsules, 0, mem.open_capsule)
        covered, _ = coverage_of_segments(seg, allcaps, None, (si, ci))
        idx = np.flatnonzero(covered)
        if idx.size == 0:
            return out
        a = np.broadcast_to(np.array(p), (idx.size, 2))
        b = seg[idx, 2:4]
        self.stats["free_tests"] += idx.size
        free = self.terrain.segments_free(a, b)
        for k, f in zip(idx.tolist(), free.tolist(), strict=True):
            if f:
                c = cand[k]
                out[c] = math.dist(p, self._pos[c])
        return out

    # ------------------------------------------------------------------ shortest paths

    def _dyn_arrays(self) -> tuple[dict[Any, int], np.ndarray, np.ndarray, np.ndarray]:
        """The dict links as a CSR over compact ids (vertices, then the dicts' other nodes in
        the dicts' order), rebuilt only when the dicts changed since the last call."""
        got = self._dyn_csr
        if got is not None and got[0] == self._dyn_version:
            return got[1], got[2], got[3], got[4]
        n = self._n
        extra: dict[Any, int] = {}
        for u in self._dyn:
            if not 0 <= u < n:
                extra[u] = n + len(extra)
        src: list[int] = []
        dst: list[int] = []
        wts: list[float] = []
        for u, row in self._dyn.items():
            iu = u if 0 <= u < n else extra[u]
            for w, d in row.items():
                src.append(iu)
                dst.append(w if 0 <= w < n else extra[w])
                wts.append(d)
        total = n + len(extra)
        src_a = np.array(src, dtype=np.int64)
        order = np.argsort(src_a, kind="stable")
        counts = np.zeros(total + 1, dtype=np.int64)
        np.cumsum(np.bincount(src_a, minlength=total), out=counts[1:])
        nbr = np.array(dst, dtype=np.int64)[order]
        w_a = np.array(wts, dtype=np.float64)[order]
        self._dyn_csr = (self._dyn_version, extra, counts, nbr, w_a)
        return extra, counts, nbr, w_a

    def shortest_through(
        self,
        start_links: dict[Any, float],
        goal_links: dict[Any, float],
        direct: float | None = None,
    ) -> tuple[float, list[Any]]:
        """Dijkstra from a temporary start node to a temporary goal node (paper, section 5).

        The same search as ``networkx.bidirectional_dijkstra`` on the graph with the two
        temporary nodes added (`START` linked to ``start_links``, `GOAL` to those of
        ``goal_links`` that are nodes, ``direct`` a start-goal link), step for step, so it
        returns the same length; among equally short paths it may pick another (the order in
        which a node's links are looked at differs). It runs over the link bits and the dicts
        (`_bidirectional`); nothing is added to the graph, except that, as with networkx, a
        start link's end that was not a node becomes one.

        Returns:
            ``(length, nodes)`` with ``nodes`` from `START` to `GOAL`, or ``(inf, [])``.
        """
        if not (start_links or direct is not None) or not (goal_links or direct is not None):
            return math.inf, []
        n = self._n
        # Compact ids: vertices are themselves; the dicts' other nodes follow (their CSR form is
        # kept until the dicts change), then the temporary ends' other nodes, START and GOAL.
        dyn_extra, dyn_counts, dyn_nbr, dyn_w = self._dyn_arrays()
        extra = dict(dyn_extra)
        for u in start_links:
            if not (isinstance(u, int | np.integer) and 0 <= u < n) and u not in extra:
                extra[u] = n + len(extra)
        for u in start_links:  # networkx's add_edge made them nodes, for good
            if not self.has_node(u):
                if isinstance(u, int | np.integer) and 0 <= u < n:
                    self._in_graph[int(u)] = 1
                else:
                    self._ghosts.add(u)
        goal = [(u, w) for u, w in goal_links.items() if self.has_node(u)]
        for u, _ in goal:
            if not (isinstance(u, int | np.integer) and 0 <= u < n) and u not in extra:
                extra[u] = n + len(extra)
        k = len(extra)
        s_idx, g_idx = n + k, n + k + 1
        total = n + k + 2

        def ix(u: Any) -> int:
            return int(u) if isinstance(u, int | np.integer) and 0 <= u < n else extra[u]

        counts = np.empty(total + 1, dtype=np.int64)
        counts[: len(dyn_counts)] = dyn_counts
        counts[len(dyn_counts) :] = dyn_counts[-1]  # the temporary nodes have no dict links
        s_nodes = np.array([ix(u) for u in start_links], dtype=np.int64)
        s_w = np.array([float(w) for w in start_links.values()], dtype=np.float64)
        g_nodes = np.array([ix(u) for u, _ in goal], dtype=np.int64)
        g_w = np.array([float(w) for _, w in goal], dtype=np.float64)
        vis = self._vis
        if self._bits and self._tpn is not None and vis is not None:
            indptr, indices = vis.indptr, vis.indices
            entry_pair, lengths = self._tpn.entry_pair, self._tpn.lengths
            bits = np.frombuffer(self._bits, np.uint8)
        else:
            indptr, indices = np.zeros(n + 1, np.int64), np.zeros(0, np.int32)
            entry_pair, lengths = np.zeros(0, np.int32), np.zeros(0)
            bits = np.zeros(0, np.uint8)
        length, path = _bidirectional(
            n,
            indptr,
            indices,
            entry_pair,
            lengths,
            bits,
            counts,
            dyn_nbr,
            dyn_w,
            s_nodes,
            s_w,
            g_nodes,
            g_w,
            math.nan if direct is None else float(direct),
            s_idx,
            g_idx,
        )
        if path.size == 0:
            return math.inf, []
        back = {i: u for u, i in extra.items()}
        back[s_idx], back[g_idx] = START, GOAL
        return float(length), [u if u < n else back[u] for u in path.tolist()]

    # ------------------------------------------------------------------ sizes

    def nbytes(self) -> int:
        """Bytes held, counted: every container and array this graph owns, deeply (the memory,
        the terrain and its shared tables excluded). Walks the objects: for reports, not loops.
        """
        shared = {id(self.memory), id(self.terrain), id(self._vis), id(self._tpn)}
        roots = [v for k, v in vars(self).items() if id(v) not in shared]
        return _deep_size(roots, shared) + sys.getsizeof(self)


def _deep_size(roots: list[Any], skip: set[int]) -> int:
    """`sys.getsizeof` summed over the objects reachable from ``roots`` (each once), with numpy
    arrays' data (views count their base) and without classes, functions and ``skip``."""
    seen = set(skip)
    stack = list(roots)
    total = 0
    while stack:
        obj = stack.pop()
        if id(obj) in seen or obj is None or isinstance(obj, type):
            continue
        seen.add(id(obj))
        total += sys.getsizeof(obj)
        if isinstance(obj, np.ndarray):
            if obj.base is not None:
                stack.append(obj.base)
        elif isinstance(obj, dict):
            stack.extend(obj.keys())
            stack.extend(obj.values())
        elif isinstance(obj, list | tuple | set | frozenset):
            stack.extend(obj)
        elif hasattr(obj, "__dict__") and not callable(obj):
            stack.append(vars(obj))
    return total


@njit
def _heap_push(hd, hc, hn, size, d, c, v):  # pragma: no cover - compiled
    """Push ``(d, c, v)`` on a binary min-heap ordered by ``(d, c)`` (arrays doubled when full)."""
    if size == hd.shape[0]:
        hd = np.concatenate((hd, np.empty(size, dtype=np.float64)))
        hc = np.concatenate((hc, np.empty(size, dtype=np.int64)))
        hn = np.concatenate((hn, np.empty(size, dtype=np.int64)))
    i = size
    while i > 0:
        parent = (i - 1) // 2
        if hd[parent] < d or (hd[parent] == d and hc[parent] < c):
            break
        hd[i], hc[i], hn[i] = hd[parent], hc[parent], hn[parent]
        i = parent
    hd[i], hc[i], hn[i] = d, c, v
    return hd, hc, hn, size + 1


@njit
def _heap_pop(hd, hc, hn, size):  # pragma: no cover - compiled
    """Pop the least ``(d, c)``; returns ``(d, v, size)``."""
    d0, v0 = hd[0], hn[0]
    size -= 1
    d, c, v = hd[size], hc[size], hn[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        r = child + 1
        if r < size and (hd[r] < hd[child] or (hd[r] == hd[child] and hc[r] < hc[child])):
            child = r
        if d < hd[child] or (d == hd[child] and c < hc[child]):
            break
        hd[i], hc[i], hn[i] = hd[child], hc[child], hn[child]
        i = child
    if size > 0:
        hd[i], hc[i], hn[i] = d, c, v
    return d0, v0, size


@njit
def _bidirectional(
    n,
    indptr,
    indices,
    entry_pair,
    lengths,
    bits,
    dyn_ptr,
    dyn_nbr,
    dyn_w,
    s_nodes,
    s_w,
    g_nodes,
    g_w,
    direct,
    s_idx,
    g_idx,
):  # pragma: no cover - compiled
    """``networkx.bidirectional_dijkstra`` from ``s_idx`` to ``g_idx``, over compact ids.

    A node's links: for a vertex, its TPN row masked by ``bits``; then its row of the dicts'
    CSR; then START and GOAL when it is linked to them (``s_nodes``, ``g_nodes``); START's and
    GOAL's links are those lists (and ``direct`` between them unless NaN). The control flow is
    networkx's: alternate directions, a shared push counter breaking ties in the heaps, stop when
    a node is settled from both sides; the best meeting seen so far is the answer.

    Returns:
        ``(length, path)``: the path as compact ids from START to GOAL (empty: none).
    """
    total = g_idx + 1
    inf = np.inf
    to_s = np.full(total, inf)
    to_g = np.full(total, inf)
    for q in range(s_nodes.shape[0]):
        to_s[s_nodes[q]] = s_w[q]
    for q in range(g_nodes.shape[0]):
        to_g[g_nodes[q]] = g_w[q]
    has_direct = not np.isnan(direct)
    seen = np.full((2, total), inf)
    done = np.zeros((2, total), dtype=np.bool_)
    pred = np.full((2, total), -1, dtype=np.int64)
    hd0 = np.empty(64, dtype=np.float64)
    hc0 = np.empty(64, dtype=np.int64)
    hn0 = np.empty(64, dtype=np.int64)
    hd1 = np.empty(64, dtype=np.float64)
    hc1 = np.empty(64, dtype=np.int64)
    hn1 = np.empty(64, dtype=np.int64)
    size0, size1 = 0, 0
    counter = 0
    seen[0, s_idx] = 0.0
    seen[1, g_idx] = 0.0
    hd0, hc0, hn0, size0 = _heap_push(hd0, hc0, hn0, size0, 0.0, counter, s_idx)
    counter += 1
    hd1, hc1, hn1, size1 = _heap_push(hd1, hc1, hn1, size1, 0.0, counter, g_idx)
    counter += 1
    nb = np.empty(64, dtype=np.int64)
    wt = np.empty(64, dtype=np.float64)
    finaldist = inf
    meet = -1
    direction = 1
    while size0 > 0 and size1 > 0:
        direction = 1 - direction
        if direction == 0:
            dist, v, size0 = _heap_pop(hd0, hc0, hn0, size0)
        else:
            dist, v, size1 = _heap_pop(hd1, hc1, hn1, size1)
        if done[direction, v]:
            continue
        done[direction, v] = True
        if done[1 - direction, v]:
            out = []
            u = meet
            while u != -1:
                out.append(u)
                u = pred[0, u]
            out.reverse()
            u = pred[1, meet]
            while u != -1:
                out.append(u)
                u = pred[1, u]
            return finaldist, np.array(out, dtype=np.int64)
        # The links of v, in a scratch list.
        m = 0
        if v == s_idx or v == g_idx:
            ends, ws = (s_nodes, s_w) if v == s_idx else (g_nodes, g_w)
            need = ends.shape[0] + 1
            if nb.shape[0] < need:
                nb = np.empty(2 * need, dtype=np.int64)
                wt = np.empty(2 * need, dtype=np.float64)
            for q in range(ends.shape[0]):
                nb[m] = ends[q]
                wt[m] = ws[q]
                m += 1
            if has_direct:
                nb[m] = g_idx if v == s_idx else s_idx
                wt[m] = direct
                m += 1
        else:
            need = dyn_ptr[v + 1] - dyn_ptr[v] + 2
            if v < n:
                need += indptr[v + 1] - indptr[v]
            if nb.shape[0] < need:
                nb = np.empty(2 * need, dtype=np.int64)
                wt = np.empty(2 * need, dtype=np.float64)
            if v < n and bits.shape[0] > 0:
                for e in range(indptr[v], indptr[v + 1]):
                    p = entry_pair[e]
                    if bits[p >> 3] & (1 << (p & 7)):
                        nb[m] = indices[e]
                        wt[m] = lengths[p]
                        m += 1
            for e in range(dyn_ptr[v], dyn_ptr[v + 1]):
                nb[m] = dyn_nbr[e]
                wt[m] = dyn_w[e]
                m += 1
            if to_s[v] < inf:
                nb[m] = s_idx
                wt[m] = to_s[v]
                m += 1
            if to_g[v] < inf:
                nb[m] = g_idx
                wt[m] = to_g[v]
                m += 1
        for q in range(m):
            w = nb[q]
            vw = dist + wt[q]
            if done[direction, w]:
                continue  # (networkx raises here on a negative weight; lengths are not)
            if vw < seen[direction, w]:
                seen[direction, w] = vw
                if direction == 0:
                    hd0, hc0, hn0, size0 = _heap_push(hd0, hc0, hn0, size0, vw, counter, w)
                else:
                    hd1, hc1, hn1, size1 = _heap_push(hd1, hc1, hn1, size1, vw, counter, w)
                counter += 1
                pred[direction, w] = v
                other = seen[1 - direction, w]
                if other < inf:
                    fw = vw + other
                    if meet == -1 or finaldist > fw:
                        finaldist = fw
                        meet = w
    return inf, np.zeros(0, dtype=np.int64)


def link_graph(memory: TerrainMemory) -> nx.Graph:
    """The link graph of a memory, from scratch (`LinkGraph` then `LinkGraph.graph`).

    The memory holds no links itself (they are the explorer's planning state, kept beside the
    memory in `colony.explorer.Explorer`, whose ``link_graph()`` is the incremental version).
    """
    links = LinkGraph(memory)
    links.update()
    return links.graph()
