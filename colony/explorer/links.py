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
  explored; *exists*.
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
point is rounded, see `cut_point`). A cut node's link changes only when the node at the other
end of its stretch vanishes (that end can only move by swallowing it), so the chain links are
looked at for the new cut nodes and for those on an edge where a cut node appeared or vanished.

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

Test (b), from scratch where something changed
==============================================

Nothing is kept per pending (*possible-2*) candidate but bits: a vertex pair is pending when both
vertices are seen, TPN holds it, and it is neither linked nor failed; a cut-node pair when its
vertex is seen and its byte in the cut node's column says neither linked nor failed. A pending
segment's coverage can only change when a capsule that meets it arrives, so an update tests (b),
from scratch against all the explorer's capsules, exactly the candidates that

- became pending since the last update (a vertex seen, a cut node made), or
- meet one of the capsules closed since the last update, or the open capsule (from the last
  turning point to the current position; it grows, so it is tested every update).

The second kind are found through a terrain-wide grid of the TPN segments (cell -> pairs,
`colony.terrain.pair_index`) for vertex pairs, reading only the entries whose *live* bit is set
(both vertices seen, no link: the explorer's own bits over the grid's entries, set when a vertex
becomes seen, cleared when the pair is linked). Why: a cell lists every pair whose sight line
crosses it, and sight lines grow with the terrain (on 16 times the reference area a cell lists
about 1,000 pairs, 97 % of them with a vertex not seen), so a scan of whole cells would cost with
the terrain's size, not with what the explorer saw. Cut-node pairs come through the cut nodes'
columns (skipping a cut node whose edge's column box misses the capsule). Each is kept only if the
capsule really meets its segment (`pair_params`' closed form). The test itself walks the explorer's
capsule grid (`_CapsuleGrid`) along the segment from its start, collects the capsules' parameter
intervals in order and joins them as `cover_pairs` does (sorted, gaps up to ``TOL`` closed); it
stops early when the run from ``t = 0`` has a gap that no capsule further on can close or already
reaches ``t = 1``. The union of sets with gaps up to ``TOL`` closed does not depend on the order in
which capsules are added, so this gives bit for bit what the former incremental test (covered
stretches kept per candidate, each new capsule united in) gave: the same links, in the same update.
Per update the work is (new capsules) x (nearby candidates) x (capsules near each), whatever the
terrain's size. Covered cut-node pairs then pass test (a) before they become links.

Shortcut (exact): a candidate whose segment one capsule alone spans (its interval reaches from
``TOL`` to ``1 - TOL``) is covered whatever the other capsules give, since that interval joins
the first run; so the walk is skipped for a candidate that the capsule which found it (a new one)
spans, and `end_links` first tries the open capsule and the capsules holding its point (a
capsule is convex: the common case of a node seen from where the explorer stands).

Storage (compact, per explorer)
===============================

Why: the issue 8 budget is 2 MiB per forager on a 10,000-vertex terrain at half coverage, and
the former storage (per pending candidate a dict entry, a key tuple and its covered stretches;
columns copied per cut node; dicts per trail node and per link) held 56 MiB there, almost all of
it for the 52,000 pending candidates. So the links and everything kept to update them are flat
arrays, bytes and bits, with no Python object per link, candidate or trail node (0.50 MiB there):

- links between vertex nodes: one bit per TPN pair (``m / 8`` bytes; every vertex-vertex link is
  a TPN pair, chain links along edges too), found from either end through the shared map from
  TPN CSR entry to pair (`colony.terrain.pair_index.PairIndex`), whose lengths are `math.dist`'s;
- per vertex one byte (seen, a node of the graph) and the seen vertices in registration order;
  per edge one byte (its chain link looked at);
- per live cut node its id, edge and points (planner's and memory's) in `array` columns sorted by
  id, and one byte per entry of its edge's TPI column (the column itself is read from TPI, not
  copied): pending, linked or failed. Its links are the entries marked linked;
- per closed capsule the nodes at its two ends and a flag byte: whether it holds a trail link
  (its spine), made a link stored elsewhere, or has a link not verified yet. A trail node is the
  capsule end where it first appeared (one int). Trail links and their lengths are implied by
  the capsules (the memory's, append-only);
- the capsule grid (cells of three view radii): per cell the latest run of consecutive capsules
  listed there (runs of ids, linked per cell), about one run per capsule; a capsule that repeats
  an earlier one bit for bit (a forager walking the same legs again) is not listed, so walks and
  scans cost what is near, not what was walked (issue 21); per listed capsule its row's bytes
  (to tell repeats), per repeat its id;
- the live bits over the entries of the shared TPN segment grid (see above), only in the cells
  where some pair ever had both vertices seen (per grid cell an offset into the words, or -1):
  about 0.15 MiB at the budget's size;
- a small dict of dicts for the few links of any other kind (a trail node at a vertex seen later,
  and, defensively, a vertex pair outside TPN or a length other than the implied one).

Lengths that are not stored are recomputed with `colony.terrain.pair_index.math_dist`, which is
`math.dist` bit for bit, so a link's length is exactly the one the explorer computed. Points are
looked up without per-node dicts: a vertex through the terrain's shared point map, a trail node
through the capsule grid (its point is a capsule end there). `graph` and `nx_graph` build a
networkx graph on demand; the planner's search (`LinkGraph.shortest_through`) runs over the bits
and a CSR of the other links built for the call (not kept: it would cost about 0.9 MiB per
forager at the budget's size, and the links change between most searches); its per-node state
is shared scratch reset per node as the search reaches it (stamps), so the search itself costs
what it visits, not the terrain's vertex count. Terrain-wide tables (TPN, TPI, the pair index) and
scratch are shared by every explorer and not counted (`nbytes`).
"""

from __future__ import annotations

import bisect
import itertools
import math
import sys
import time
from array import array
from enum import IntEnum
from typing import TYPE_CHECKING, Any

import networkx as nx
import numpy as np

from colony.geometry.capsule import _pair, cover_pairs, pair_params
from colony.geometry.intervals import TOL, Pairs
from colony.geometry.jit import njit
from colony.geometry.primitives import orient2d_scalar
from colony.terrain.pair_index import PairIndex, math_dist, pair_index
from colony.terrain.tables import scalar_tables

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

# Labels of the temporary end nodes in the paths `LinkGraph.shortest_through` returns (the same
# ones `colony.explorer.search` uses).
START = "start"
GOAL = "goal"

# Vertex flags (one byte per vertex).
_SEEN = 1  # a vertex node, registered
_IN_GRAPH = 2  # a node of the graph (linked once, or a start link's end), as networkx had it
# Capsule flags (one byte per closed capsule).
_HELD = 1  # the capsule holds the trail link along its spine (implied length)
_MADE = 2  # its spine made a link stored elsewhere (a vertex bit, or the dict)
_UNVERIFIED = 4  # that link is not checked with `Terrain.is_free` yet
# States of a cut node's column entry (one byte each).
_PENDING = 0
_LINKED = 1
_FAILED = 2
_ANY = 1 << 40  # "any node" for `_caps_at`
_GROW = 1.25  # growth factor of the grid's run arrays
# Parameter margin of the early exits of `_seg_covered`: far above the rounding of a segment's
# parameters at cell borders and of capsule intervals (segments long enough to span two cells).
_EXIT_MARGIN = 1e-6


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


# ---------------------------------------------------------------------- the capsule grid


class _CapsuleGrid:
    """A coarse uniform grid listing, per cell, the explorer's distinct capsules whose box meets
    it.

    Test (b) needs the capsules a segment can meet. A capsule meeting the segment meets it at a
    point of some cell the segment passes through, and it is listed in that cell, so the
    capsules of the cells along the segment are all the candidates. Consecutive capsules of a
    walk mostly share cells, so a cell lists *runs* of consecutive capsule ids: per cell the
    latest run (``head``), each run ``[lo, hi]`` pointing at the cell's previous one (``nxt``);
    a capsule extends its cell's latest run when that run ends at the capsule before it. Cells
    are three view radii wide (at least 1/128 of the terrain): about one run per capsule.

    **Repeats are not listed.** A capsule whose row ``(ax, ay, bx, by, r)`` is bit for bit one
    listed before is left out (`is_repeat`): a forager that walks the same planned legs again
    and again (to a patch and home) makes the same capsules again, and listing them made every
    walk of a cell cost what the forager had walked, not what is near (issue 21: step cost 1.2
    -> 4.3 ms over 40,000 steps). Leaving them out changes no answer: a repeat gives any
    segment the same interval (`_pair` of the same numbers), and the union of intervals does
    not change when one is added twice; a trail node is first met at a capsule end that is no
    repeat (a repeat's ends are nodes already). A repeat is found in
    the grid itself (the capsules listed in the cell of its first spine end, compared bit for
    bit), so nothing is kept per capsule but the ids of the repeats.
    """

    def __init__(self, width: float, height: float, radius: float) -> None:
        cell = max(3.0 * radius, max(width, height) / 128.0, 1e-300)
        self.ncols = max(1, min(128, math.ceil(width / cell)))
        self.nrows = max(1, min(128, math.ceil(height / cell)))
        self.cw = max(width, 1e-300) / self.ncols
        self.ch = max(height, 1e-300) / self.nrows
        self.pad = 1e-9 * max(1.0, width, height)  # a hair wider: rounding never drops a cell
        self.head = np.full(self.ncols * self.nrows, -1, dtype=np.int32)
        self.lo = np.zeros(16, dtype=np.int32)
        self.hi = np.zeros(16, dtype=np.int32)
        self.nxt = np.zeros(16, dtype=np.int32)
        self.n_runs = 0
        self.n = 0  # capsules looked at (listed, or repeats)
        self.n_listed = 0  # distinct capsules listed
        self._repeats = array("q")  # the ids of the repeats, ascending
        self._args: tuple[Any, ...] | None = None

    def is_repeat(self, k: int) -> bool:
        """Whether capsule ``k`` (looked at already) repeats one listed before."""
        i = bisect.bisect_left(self._repeats, k)
        return i < len(self._repeats) and self._repeats[i] == k

    def repeats(self) -> np.ndarray:
        """The ids of the repeats, ascending (a copy)."""
        return np.array(self._repeats, dtype=np.int64)

    def listed(self, k0: int, k1: int) -> np.ndarray:
        """The listed (not repeated) capsule ids of ``k0 .. k1 - 1``, ascending."""
        ids = np.arange(k0, k1, dtype=np.int64)
        if self._repeats and k0 < k1:
            rep = np.frombuffer(self._repeats, np.int64)
            lo, hi = np.searchsorted(rep, (k0, k1))
            if hi > lo:
                ids = np.setdiff1d(ids, rep[lo:hi], assume_unique=True)
        return ids

    def add(self, caps: np.ndarray) -> None:
        """Index the capsules from ``self.n`` on (capsules are append-only)."""
        if len(caps) <= self.n:
            return
        data = np.ascontiguousarray(caps, dtype=np.float64)
        args = (self.ncols, self.nrows, self.cw, self.ch, self.pad)
        need = self.n_runs + int(_count_cells(data, self.n, len(data), *args))
        if need > self.lo.shape[0]:  # grown here, so that numpy owns (and counts) the arrays
            cap = max(need, int(self.lo.shape[0] * _GROW) + 16)
            for name in ("lo", "hi", "nxt"):
                old = getattr(self, name)
                new = np.zeros(cap, dtype=np.int32)
                new[: self.n_runs] = old[: self.n_runs]
                setattr(self, name, new)
        rep = np.zeros(len(data) - self.n, dtype=np.uint8)
        self.n_runs = int(
            _grid_add(
                data,
                data.view(np.int64),
                self.n,
                len(data),
                rep,
                self.head,
                self.lo,
                self.hi,
                self.nxt,
                self.n_runs,
                *args,
            )
        )
        found = np.flatnonzero(rep) + self.n
        self._repeats.extend(found.tolist())
        self.n_listed += len(rep) - len(found)
        self.n = len(caps)
        self._args = None
        if self.lo.shape[0] > 2 * self.n_runs + 64:  # the bound was loose (many capsules at once)
            cap = int(self.n_runs * _GROW) + 16
            self.lo, self.hi, self.nxt = (x[:cap].copy() for x in (self.lo, self.hi, self.nxt))

    def args(self) -> tuple[Any, ...]:
        """The grid as one kernel argument: ``(head, lo, hi, nxt, ncols, nrows, cw, ch, pad)``."""
        if self._args is not None:
            return self._args
        self._args = (
            self.head,
            self.lo,
            self.hi,
            self.nxt,
            self.ncols,
            self.nrows,
            self.cw,
            self.ch,
            self.pad,
        )
        return self._args


@njit
def _cell(x, size, count):  # pragma: no cover - compiled
    return min(max(math.floor(x / size), 0), count - 1)


@njit
def _cell_box(caps, k, ncols, nrows, cw, ch, pad):  # pragma: no cover - compiled
    """The cells ``(c0, c1, r0, r1)`` of capsule ``k``'s box (padded by ``pad``)."""
    r = caps[k, 4] + pad
    c0 = _cell(min(caps[k, 0], caps[k, 2]) - r, cw, ncols)
    c1 = _cell(max(caps[k, 0], caps[k, 2]) + r, cw, ncols)
    r0 = _cell(min(caps[k, 1], caps[k, 3]) - r, ch, nrows)
    r1 = _cell(max(caps[k, 1], caps[k, 3]) + r, ch, nrows)
    return c0, c1, r0, r1


@njit
def _count_cells(caps, k0, k1, ncols, nrows, cw, ch, pad):  # pragma: no cover - compiled
    """Cells of the boxes of capsules ``k0 .. k1 - 1`` (a bound on the runs they add)."""
    total = 0
    for k in range(k0, k1):
        c0, c1, r0, r1 = _cell_box(caps, k, ncols, nrows, cw, ch, pad)
        total += (c1 - c0 + 1) * (r1 - r0 + 1)
    return total


@njit
def _repeat_of(bits, k, head, lo, hi, nxt, cell):  # pragma: no cover - compiled
    """Whether capsule ``k``'s row is bit for bit that of one listed in ``cell``."""
    r = head[cell]
    while r >= 0:
        for c in range(lo[r], hi[r] + 1):
            if (
                bits[c, 0] == bits[k, 0]
                and bits[c, 1] == bits[k, 1]
                and bits[c, 2] == bits[k, 2]
                and bits[c, 3] == bits[k, 3]
                and bits[c, 4] == bits[k, 4]
            ):
                return True
        r = nxt[r]
    return False


@njit
def _grid_add(
    caps, bits, k0, k1, rep, head, lo, hi, nxt, n_runs, ncols, nrows, cw, ch, pad
):  # pragma: no cover - compiled
    """`_CapsuleGrid.add`, compiled: list capsules ``k0 .. k1 - 1`` in the cells of their boxes
    (the run arrays have room for one run per cell), except a repeat of one listed (``bits``:
    the rows' bits). A listed capsule is listed in the cell of its first spine end, so its
    repeat is found there; ``rep[k - k0]`` is set for it. Returns the number of runs. A run
    holds consecutive ids only, so a repeat left out ends the runs it would have joined."""
    for k in range(k0, k1):
        start = _cell(caps[k, 1], ch, nrows) * ncols + _cell(caps[k, 0], cw, ncols)
        if _repeat_of(bits, k, head, lo, hi, nxt, start):
            rep[k - k0] = 1
            continue
        c0, c1, r0, r1 = _cell_box(caps, k, ncols, nrows, cw, ch, pad)
        for row in range(r0, r1 + 1):
            for col in range(c0, c1 + 1):
                cell = row * ncols + col
                h = head[cell]
                if h >= 0 and hi[h] == k - 1:
                    hi[h] = k  # the cell's latest run goes on
                    continue
                lo[n_runs] = k
                hi[n_runs] = k
                nxt[n_runs] = h
                head[cell] = n_runs
                n_runs += 1
    return n_runs


@njit
def _first_run(buf_lo, buf_hi, k, tol):  # pragma: no cover - compiled
    """``(start, reach)`` of the first joined run of ``k`` sorted intervals (as `cover_pairs`)."""
    if k == 0:
        return math.inf, -math.inf
    reach = buf_hi[0]
    for q in range(1, k):
        if buf_lo[q] > reach + tol:
            break
        if buf_hi[q] > reach:
            reach = buf_hi[q]
    return buf_lo[0], reach


@njit
def _seg_covered(  # pragma: no cover - compiled
    ax, ay, bx, by, caps, limit, oc, has_oc, g, stamp, gen, tol, buf_lo, buf_hi
):
    """Test (b) for one segment: whether it lies in the union of capsules ``0 .. limit - 1`` (of
    the grid ``g``, `_CapsuleGrid.args`) and the open capsule ``oc`` (if ``has_oc``).

    The same answer as `cover_pairs` over every capsule: the parameter intervals (``hi > lo``:
    a tangent counts as none) sorted by ``(lo, hi)``, runs with gaps up to ``tol`` joined, and
    covered when a run spans ``[tol, 1 - tol]`` (only the first run can start by ``tol``). The
    walk goes band by band (columns, or rows for a steep segment) from ``a`` to ``b``; after a
    band, every capsule meeting the segment before the band's far border has been seen, so the
    first run is final when it already reaches ``1 - tol`` or ends (plus ``tol``) before that
    border, or when nothing starts by ``tol``. ``stamp`` (one per capsule) with the fresh value
    ``gen`` lists each capsule once; ``buf_lo``, ``buf_hi`` need ``limit + 1`` rows.

    Returns:
        ``(covered, capsule intervals computed)``.
    """
    head, glo, ghi, gnx, ncols, nrows, cw, ch, pad = g
    k = 0
    n_pairs = 0
    sxlo, sxhi = min(ax, bx), max(ax, bx)
    sylo, syhi = min(ay, by), max(ay, by)
    if has_oc:
        lo, hi = _pair(ax, ay, bx, by, oc[0], oc[1], oc[2], oc[3], oc[4])
        n_pairs += 1
        if hi > lo:
            buf_lo[0], buf_hi[0] = lo, hi
            k = 1
    dx, dy = bx - ax, by - ay
    xmajor = abs(dx) >= abs(dy)
    if xmajor:
        u0, v0, u1, dv = ax, ay, bx, dy
        us, vs, nu, nv = cw, ch, ncols, nrows
    else:
        u0, v0, u1, dv = ay, ax, by, dx
        us, vs, nu, nv = ch, cw, nrows, ncols
    du = u1 - u0
    if du >= 0.0:
        j, j1, step = _cell(u0 - pad, us, nu), _cell(u1 + pad, us, nu), 1
    else:
        j, j1, step = _cell(u0 + pad, us, nu), _cell(u1 - pad, us, nu), -1
    while True:
        # The segment's parameter range inside band j (the outer bands reach to infinity).
        if du != 0.0:
            lo_u = -math.inf if j == 0 else j * us
            hi_u = math.inf if j == nu - 1 else (j + 1) * us
            ta = min(max((lo_u - u0) / du, 0.0), 1.0)
            tb = min(max((hi_u - u0) / du, 0.0), 1.0)
            va, vb = v0 + dv * min(ta, tb), v0 + dv * max(ta, tb)
            far = hi_u if step > 0 else lo_u
            bound = (far - u0) / du - _EXIT_MARGIN if math.isfinite(far) else math.inf
        else:
            va, vb = v0, v0 + dv
            bound = math.inf
        for i in range(_cell(min(va, vb) - pad, vs, nv), _cell(max(va, vb) + pad, vs, nv) + 1):
            r = head[i * ncols + j if xmajor else j * ncols + i]
            while r >= 0:
                for c in range(glo[r], min(ghi[r] + 1, limit)):
                    if stamp[c] == gen:
                        continue
                    stamp[c] = gen
                    x0, y0, x1, y1, rr = caps[c, 0], caps[c, 1], caps[c, 2], caps[c, 3], caps[c, 4]
                    if (
                        min(x0, x1) - rr > sxhi
                        or max(x0, x1) + rr < sxlo
                        or min(y0, y1) - rr > syhi
                        or max(y0, y1) + rr < sylo
                    ):
                        continue  # the boxes miss: so does the capsule
                    lo, hi = _pair(ax, ay, bx, by, x0, y0, x1, y1, rr)
                    n_pairs += 1
                    if hi > lo:  # a tangent (one point) counts as none (paper)
                        w = k - 1  # insert, sorted by (lo, hi)
                        while w >= 0 and (buf_lo[w] > lo or (buf_lo[w] == lo and buf_hi[w] > hi)):
                            buf_lo[w + 1] = buf_lo[w]
                            buf_hi[w + 1] = buf_hi[w]
                            w -= 1
                        buf_lo[w + 1] = lo
                        buf_hi[w + 1] = hi
                        k += 1
                r = gnx[r]
        if j == j1:
            break
        start, reach = _first_run(buf_lo, buf_hi, k, tol)
        if start <= tol and reach >= 1.0 - tol:
            return True, n_pairs
        if bound > tol and start > tol:
            return False, n_pairs
        if start <= tol and reach + tol < bound:
            return False, n_pairs
        j += step
    start, reach = _first_run(buf_lo, buf_hi, k, tol)
    return start <= tol and reach >= 1.0 - tol, n_pairs


@njit
def _cover_many(seg, caps, limit, oc, has_oc, g, stamp, gen, tol):  # pragma: no cover
    """`_seg_covered` for rows ``(ax, ay, bx, by)``; ``gen[0]`` is advanced."""
    k = seg.shape[0]
    out = np.zeros(k, dtype=np.bool_)
    buf_lo = np.empty(limit + 1)
    buf_hi = np.empty(limit + 1)
    t = gen[0]
    for s in range(k):
        t += 1
        out[s], _ = _seg_covered(
            seg[s, 0],
            seg[s, 1],
            seg[s, 2],
            seg[s, 3],
            caps,
            limit,
            oc,
            has_oc,
            g,
            stamp,
            t,
            tol,
            buf_lo,
            buf_hi,
        )
    gen[0] = t
    return out


# ---------------------------------------------------------------------- compiled queries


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
def _in_sorted(arr, lo, hi, x):  # pragma: no cover - compiled
    """Index of ``x`` in the sorted ``arr[lo:hi]``, or ``-1``."""
    end = hi
    while lo < hi:
        mid = (lo + hi) // 2
        if arr[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo if lo < end and arr[lo] == x else -1


@njit
def _bit(bits, p):  # pragma: no cover - compiled
    return (bits[p >> 3] >> (p & 7)) & 1


@njit
def _set_pairs(bits, indptr, indices, entry_pair, lengths, v):  # pragma: no cover - compiled
    """``(neighbours, lengths)`` of the vertex-vertex links of vertex ``v`` (row order)."""
    lo, hi = indptr[v], indptr[v + 1]
    nb = np.empty(hi - lo, dtype=np.int64)
    ln = np.empty(hi - lo, dtype=np.float64)
    k = 0
    for e in range(lo, hi):
        p = entry_pair[e]
        if _bit(bits, p):
            nb[k] = indices[e]
            ln[k] = lengths[p]
            k += 1
    return nb[:k], ln[:k]


@njit
def _meets(sxlo, sylo, sxhi, syhi, bxlo, bylo, bxhi, byhi):  # pragma: no cover - compiled
    return sxlo <= bxhi and sxhi >= bxlo and sylo <= byhi and syhi >= bylo


# The live bits (`LinkGraph._live_at`, `LinkGraph._live`): per cell of the shared TPN segment
# grid that any bit was ever set in, one bit per entry of the cell (uint64 words from the cell's
# offset); a cell with none set yet holds no words (offset -1), so the bits grow with what the
# explorer saw, not with the terrain. A word's set bits are found by de Bruijn multiplication.
_ONE = np.uint64(1)
_DE_BRUIJN = np.uint64(0x03F79D71B4CB0A89)
_DB_SHIFT = np.uint64(58)
_DB_TABLE = np.zeros(64, dtype=np.int64)
for _k in range(64):
    _DB_TABLE[(((1 << _k) * 0x03F79D71B4CB0A89) & 0xFFFFFFFFFFFFFFFF) >> 58] = _k
del _k


@njit
def _low_bit(word):  # pragma: no cover - compiled
    """Index of the lowest set bit of a nonzero uint64 ``word``."""
    low = word & (~word + _ONE)
    return _DB_TABLE[(low * _DE_BRUIJN) >> _DB_SHIFT]


@njit
def _live_pair(live_at, pool, grid, p, on):  # pragma: no cover - compiled
    """Set (``on``) or clear the live bits of TPN pair ``p``'s grid entries; returns the pool
    (a new one when it had to grow). ``live_at``: per cell its words' offset in ``pool`` or -1,
    then the words used; ``grid``: `PairIndex.live_args`."""
    cell_ptr, pair_ptr, pair_cells = grid
    for k in range(pair_ptr[p], pair_ptr[p + 1]):
        c, b = pair_cells[k, 0], pair_cells[k, 1]
        off = live_at[c]
        if off < 0:
            if not on:
                continue  # no bit of this cell was ever set
            need = (cell_ptr[c + 1] - cell_ptr[c] + 63) >> 6
            off = live_at[-1]
            if off + need > pool.shape[0]:
                grown = np.zeros(max(off + need, int(pool.shape[0] * _GROW) + 16), np.uint64)
                grown[:off] = pool[:off]
                pool = grown
            live_at[c] = off
            live_at[-1] = off + need
        bit = _ONE << np.uint64(b & 63)
        if on:
            pool[off + (b >> 6)] |= bit
        else:
            pool[off + (b >> 6)] &= ~bit
    return pool


@njit
def _live_pairs(live_at, pool, grid, ps, on):  # pragma: no cover - compiled
    """`_live_pair` for every pair of ``ps``."""
    for k in range(ps.shape[0]):
        pool = _live_pair(live_at, pool, grid, ps[k], on)
    return pool


@njit
def _live_seen(
    live_at, pool, grid, new, vflags, bits, indptr, indices, entry_pair
):  # pragma: no cover - compiled
    """Set the live bits of the pairs that vertices ``new`` (flagged seen already) make: a TPN
    pair of a new vertex and a seen one, not linked (its bit). Returns the pool."""
    for q in range(new.shape[0]):
        v = new[q]
        for e in range(indptr[v], indptr[v + 1]):
            p = entry_pair[e]
            if vflags[indices[e]] & 1 and not _bit(bits, p):
                pool = _live_pair(live_at, pool, grid, p, True)
    return pool


@njit
def _live_flat(live_at, pool, cell_ptr):  # pragma: no cover - compiled
    """The live bits as one flag per grid entry (for the tests)."""
    ncell = cell_ptr.shape[0] - 1
    out = np.zeros(cell_ptr[ncell], dtype=np.uint8)
    for c in range(ncell):
        off = live_at[c]
        if off >= 0:
            for b in range(cell_ptr[c + 1] - cell_ptr[c]):
                out[cell_ptr[c] + b] = (pool[off + (b >> 6)] >> np.uint64(b & 63)) & _ONE
    return out


@njit
def _live_recount(live_at, pool, grid, vflags, bits, pairs):  # pragma: no cover - compiled
    """Whether the live bits are exactly those of the entries of the pairs whose two vertices
    are seen and that are not linked (their bit): the invariant, recomputed (for the tests)."""
    cell_ptr, pair_ptr, pair_cells = grid
    want = np.zeros(cell_ptr[-1], dtype=np.uint8)
    for p in range(pairs.shape[0]):
        if vflags[pairs[p, 0]] & 1 and vflags[pairs[p, 1]] & 1 and not _bit(bits, p):
            for k in range(pair_ptr[p], pair_ptr[p + 1]):
                want[cell_ptr[pair_cells[k, 0]] + pair_cells[k, 1]] = 1
    return np.array_equal(want, _live_flat(live_at, pool, cell_ptr))


@njit
def _find_covered(
    caps,
    n_caps,
    oc,
    has_oc,
    trig,
    g,
    cstamp,
    tpn,
    vflags,
    bits,
    failed,
    new_verts,
    cuts,
    new_cuts,
    gen,
    tol,
    live,
):  # pragma: no cover - compiled
    """The pending candidates to test, and their test (b) (see the module docstring).

    Candidates: the pending pairs of the new vertices and new cut nodes, and every pending pair
    whose segment meets a trigger capsule (the closed ones ``trig``: those closed since the last
    call that repeat no capsule before them, see `_CapsuleGrid`; and ``oc``). A repeat is no
    trigger: each pending pair is not covered by the capsules of the last call (or it would be a
    link, or failed), a repeat adds nothing to them, and a pair meeting it met the capsule it
    repeats, so its walk would answer "not covered" again.
    Vertex pairs come from the shared TPN segment grid (``tpn``, `PairIndex.kernel_args`; each
    listed once: ``ptake`` stamps those taken) where the live bits (``live``, ``(offsets,
    words, grid, pairs linked since)``, see `_live_pair`) are set: the entries of the pairs with
    both vertices seen and no link (every other test stays, so more bits set only cost time: all
    set is the full scan). The bits of the pairs linked since the last call are cleared first,
    and the new vertices' pairs get theirs where their rows are read anyway (`_live_seen`'s
    work, in the same loop); cut-node pairs come from the live cut nodes' columns (``cuts``,
    `LinkGraph._cut_arrays`; ``mark`` per column entry).

    Returns:
        ``(pairs covered, column entries covered, their cut slots, their vertices, candidates
        tested, capsule intervals computed, live words)`` (the words: a new array if they grew).
    """
    indptr, indices, entry_pair, pairs, vx, vy = tpn[:6]
    cell_ptr, cell_ij, tncols, tnrows, tcw, tch, tpad, ptake = tpn[6:]
    cut_edge, cut_xy, cut_off, pool, edge_indptr, edge_vertices, edge_box = cuts
    live_at, live_pool, live_grid, unlive = live
    live_pool = _live_pairs(live_at, live_pool, live_grid, unlive, False)
    n_cut = cut_edge.shape[0]
    t = gen[0] + 1
    take = t
    n_pairs = 0
    vv = np.empty(64, dtype=np.int64)
    nvv = 0
    mark = np.zeros(pool.shape[0], dtype=np.uint8)
    cq = np.empty(64, dtype=np.int64)
    cs = np.empty(64, dtype=np.int64)
    ncq = 0
    # Per candidate: whether one trigger capsule alone spans ``[tol, 1 - tol]`` of its segment.
    # Then it is covered and its walk is skipped: that interval joins the first run whatever
    # the other capsules give (`_seg_covered`; intervals lie in [0, 1]).
    vspan = np.zeros(64, dtype=np.uint8)
    cspan = np.zeros(64, dtype=np.uint8)
    # The new vertices' pairs: TPN rows, and the live cut nodes whose column holds them.
    for q in range(new_verts.shape[0]):
        v = new_verts[q]
        for e in range(indptr[v], indptr[v + 1]):
            p = entry_pair[e]
            if vflags[indices[e]] & 1 and not _bit(bits, p):
                # Both seen, no link: live (as `_live_seen`; a pair of two new vertices twice).
                live_pool = _live_pair(live_at, live_pool, live_grid, p, True)
                if ptake[p] != take and _in_sorted(failed, 0, failed.shape[0], p) < 0:
                    ptake[p] = take
                    vv, vspan = _grow1(vv, nvv), _grow1(vspan, nvv)
                    vv[nvv] = p
                    vspan[nvv] = 0
                    nvv += 1
        for s in range(n_cut):
            e = cut_edge[s]
            lo = edge_indptr[e]
            idx = _in_sorted(edge_vertices, lo, edge_indptr[e + 1], v)
            w = cut_off[s] + idx - lo
            if idx >= 0 and pool[w] == 0 and mark[w] == 0:
                mark[w] = 1
                cq, cs, cspan = _grow1(cq, ncq), _grow1(cs, ncq), _grow1(cspan, ncq)
                cq[ncq], cs[ncq] = w, s
                cspan[ncq] = 0
                ncq += 1
    # The new cut nodes' pairs: their columns' seen vertices.
    for q in range(new_cuts.shape[0]):
        s = new_cuts[q]
        e = cut_edge[s]
        lo = edge_indptr[e]
        for idx in range(lo, edge_indptr[e + 1]):
            w = cut_off[s] + idx - lo
            if vflags[edge_vertices[idx]] & 1 and pool[w] == 0 and mark[w] == 0:
                mark[w] = 1
                cq, cs, cspan = _grow1(cq, ncq), _grow1(cs, ncq), _grow1(cspan, ncq)
                cq[ncq], cs[ncq] = w, s
                cspan[ncq] = 0
                ncq += 1
    # The pending pairs each trigger capsule meets.
    n_closed = trig.shape[0]
    for ti in range(n_closed + (1 if has_oc else 0)):
        if ti < n_closed:
            c = trig[ti]
            x0, y0, x1, y1, rr = caps[c, 0], caps[c, 1], caps[c, 2], caps[c, 3], caps[c, 4]
        else:
            x0, y0, x1, y1, rr = oc[0], oc[1], oc[2], oc[3], oc[4]
        bxlo, bxhi = min(x0, x1) - rr, max(x0, x1) + rr
        bylo, byhi = min(y0, y1) - rr, max(y0, y1) + rr
        for row in range(_cell(bylo - tpad, tch, tnrows), _cell(byhi + tpad, tch, tnrows) + 1):
            for col in range(_cell(bxlo - tpad, tcw, tncols), _cell(bxhi + tpad, tcw, tncols) + 1):
                cell = row * tncols + col
                off = live_at[cell]
                if off < 0:
                    continue  # no pair here ever had both vertices seen
                q0 = cell_ptr[cell]
                # The cell's entries in order, a word of live bits at a time: most cells list
                # far more pairs with a vertex not seen than pending ones (long sight lines).
                for wi in range((cell_ptr[cell + 1] - q0 + 63) >> 6):
                    word = live_pool[off + wi]
                    while word:
                        q = q0 + (wi << 6) + _low_bit(word)
                        word &= word - _ONE
                        i, j = cell_ij[q, 0], cell_ij[q, 1]
                        if not (vflags[i] & 1) or not (vflags[j] & 1):
                            continue
                        ax, ay, bx, by = vx[i], vy[i], vx[j], vy[j]
                        if not _meets(
                            min(ax, bx),
                            min(ay, by),
                            max(ax, bx),
                            max(ay, by),
                            bxlo,
                            bylo,
                            bxhi,
                            byhi,
                        ):
                            continue
                        p = cell_ij[q, 2]
                        if ptake[p] == take or _bit(bits, p):
                            continue
                        if _in_sorted(failed, 0, failed.shape[0], p) >= 0:
                            continue
                        lo, hi = _pair(ax, ay, bx, by, x0, y0, x1, y1, rr)
                        n_pairs += 1
                        if hi > lo:
                            ptake[p] = take
                            vv, vspan = _grow1(vv, nvv), _grow1(vspan, nvv)
                            vv[nvv] = p
                            vspan[nvv] = lo <= tol and hi >= 1.0 - tol
                            nvv += 1
        for s in range(n_cut):
            e = cut_edge[s]
            px, py = cut_xy[4 * s], cut_xy[4 * s + 1]
            if not _meets(
                min(edge_box[e, 0], px),
                min(edge_box[e, 1], py),
                max(edge_box[e, 2], px),
                max(edge_box[e, 3], py),
                bxlo,
                bylo,
                bxhi,
                byhi,
            ):
                continue  # no segment of this cut node's column comes near the capsule
            lo = edge_indptr[e]
            for idx in range(lo, edge_indptr[e + 1]):
                w = cut_off[s] + idx - lo
                u = edge_vertices[idx]
                if pool[w] != 0 or mark[w] != 0 or not (vflags[u] & 1):
                    continue
                ax, ay = vx[u], vy[u]
                if not _meets(
                    min(ax, px), min(ay, py), max(ax, px), max(ay, py), bxlo, bylo, bxhi, byhi
                ):
                    continue
                lo2, hi2 = _pair(ax, ay, px, py, x0, y0, x1, y1, rr)
                n_pairs += 1
                if hi2 > lo2:
                    mark[w] = 1
                    cq, cs, cspan = _grow1(cq, ncq), _grow1(cs, ncq), _grow1(cspan, ncq)
                    cq[ncq], cs[ncq] = w, s
                    cspan[ncq] = lo2 <= tol and hi2 >= 1.0 - tol
                    ncq += 1
    # Test (b) from scratch for every candidate (vertex pairs i -> j, cut pairs vertex -> cut).
    buf_lo = np.empty(n_caps + 1)
    buf_hi = np.empty(n_caps + 1)
    out_vv = np.empty(nvv, dtype=np.int64)
    m_vv = 0
    for q in range(nvv):
        p = vv[q]
        if vspan[q]:
            out_vv[m_vv] = p
            m_vv += 1
            continue
        i, j = pairs[p, 0], pairs[p, 1]
        t += 1
        cov, k = _seg_covered(
            vx[i],
            vy[i],
            vx[j],
            vy[j],
            caps,
            n_caps,
            oc,
            has_oc,
            g,
            cstamp,
            t,
            tol,
            buf_lo,
            buf_hi,
        )
        n_pairs += k
        if cov:
            out_vv[m_vv] = p
            m_vv += 1
    out_q = np.empty(ncq, dtype=np.int64)
    out_s = np.empty(ncq, dtype=np.int64)
    out_u = np.empty(ncq, dtype=np.int64)
    m_c = 0
    for q in range(ncq):
        w, s = cq[q], cs[q]
        u = edge_vertices[edge_indptr[cut_edge[s]] + w - cut_off[s]]
        if cspan[q]:
            out_q[m_c], out_s[m_c], out_u[m_c] = w, s, u
            m_c += 1
            continue
        t += 1
        cov, k = _seg_covered(
            vx[u],
            vy[u],
            cut_xy[4 * s],
            cut_xy[4 * s + 1],
            caps,
            n_caps,
            oc,
            has_oc,
            g,
            cstamp,
            t,
            tol,
            buf_lo,
            buf_hi,
        )
        n_pairs += k
        if cov:
            out_q[m_c], out_s[m_c], out_u[m_c] = w, s, u
            m_c += 1
    gen[0] = t
    return out_vv[:m_vv], out_q[:m_c], out_s[:m_c], out_u[:m_c], nvv + ncq, n_pairs, live_pool


@njit
def _grow1(arr, n):  # pragma: no cover - compiled
    """``arr`` with room for one more item after ``n`` (doubled when full)."""
    if n < arr.shape[0]:
        return arr
    out = np.empty(2 * arr.shape[0] + 8, dtype=arr.dtype)
    out[:n] = arr[:n]
    return out


@njit
def _end_candidates(
    px,
    py,
    near,
    seen,
    vx,
    vy,
    vprev,
    vnext,
    cut_id,
    cut_xy,
    caps,
    n_caps,
    oc,
    has_oc,
    g,
    n_reg,
    cap_a,
    cap_b,
    trail_ref,
    skip,
    stamp,
    gen,
    tol,
):  # pragma: no cover - compiled
    """The nodes whose segment from ``(px, py)`` passes test (b), for `LinkGraph.end_links`.

    Candidates, in this order: the seen vertices passing the wedge test (it is
    `colony.terrain.tangent.enters_interior` of the direction from the vertex to the point, the
    same products, so the same signs; a vertex at the point passes), the live cut nodes, and the
    trail nodes within ``near`` (`math_dist`; each found at its first capsule end), in creation
    order; the ids in ``skip`` (sorted) are left out. Returns ``(ids, x, y)``.
    """
    head, glo, ghi, gnx, ncols, nrows, cw, ch, pad = g
    n_seen, n_cut = seen.shape[0], cut_id.shape[0]
    ids = np.empty(n_seen + n_cut + 8, dtype=np.int64)
    xs = np.empty(ids.shape[0])
    ys = np.empty(ids.shape[0])
    m = 0
    for q in range(n_seen):
        v = seen[q]
        dx, dy = px - vx[v], py - vy[v]
        if dx != 0.0 or dy != 0.0:
            a, b = vprev[v], vnext[v]
            tpx, tpy = vx[a] - vx[v], vy[a] - vy[v]
            tnx, tny = vx[b] - vx[v], vy[b] - vy[v]
            convex = (tnx * tpy - tny * tpx) > 0.0
            p_ = (tnx * dy - tny * dx) > 0.0
            q_ = (dx * tpy - dy * tpx) > 0.0
            if (p_ and q_) if convex else (p_ or q_):
                continue
        ids[m], xs[m], ys[m] = v, vx[v], vy[v]
        m += 1
    for s in range(n_cut):
        ids[m], xs[m], ys[m] = cut_id[s], cut_xy[4 * s], cut_xy[4 * s + 1]
        m += 1
    first = m
    if near > 0.0 and trail_ref.shape[0] > 0:
        r0 = _cell(py - near - pad, ch, nrows)
        r1 = _cell(py + near + pad, ch, nrows)
        c0 = _cell(px - near - pad, cw, ncols)
        c1 = _cell(px + near + pad, cw, ncols)
        for row in range(r0, r1 + 1):
            for col in range(c0, c1 + 1):
                r = head[row * ncols + col]
                while r >= 0:
                    for k in range(glo[r], min(ghi[r] + 1, n_reg)):
                        for end in range(2):
                            t = cap_a[k] if end == 0 else cap_b[k]
                            if t >= 0 or trail_ref[-1 - t] != 2 * k + end:
                                continue  # a vertex, or not where the trail node first appeared
                            qx, qy = caps[k, 2 * end], caps[k, 2 * end + 1]
                            lim = near * 1.000001  # a cheap box first (far outside it)
                            if abs(qx - px) > lim or abs(qy - py) > lim:
                                continue
                            if math_dist(px, py, qx, qy) <= near:
                                ids = _grow1(ids, m)
                                xs = _grow1(xs, m)
                                ys = _grow1(ys, m)
                                ids[m], xs[m], ys[m] = t, qx, qy
                                m += 1
                    r = gnx[r]
        order = np.argsort(-ids[first:m])  # -1 first: creation order
        ids[first:m] = ids[first:m][order]
        xs[first:m] = xs[first:m][order]
        ys[first:m] = ys[first:m][order]
    # The capsules holding the point: a segment from it lying in one of them (a capsule is
    # convex) is covered, and so is one whose interval in any single capsule spans
    # ``[tol, 1 - tol]``, since that interval joins the first run (`_seg_covered`).
    here = _caps_holding(px, py, caps, n_caps, g)
    buf_lo = np.empty(n_caps + 1)
    buf_hi = np.empty(n_caps + 1)
    keep = 0
    t = gen[0]
    for q in range(m):
        if skip.shape[0] and _in_sorted(skip, 0, skip.shape[0], ids[q]) >= 0:
            continue
        qx, qy = xs[q], ys[q]
        cov = False
        if has_oc:
            lo, hi = _pair(px, py, qx, qy, oc[0], oc[1], oc[2], oc[3], oc[4])
            cov = lo <= tol and hi >= 1.0 - tol
        for i in range(here.shape[0]):
            if cov:
                break
            c = here[i]
            lo, hi = _pair(
                px, py, qx, qy, caps[c, 0], caps[c, 1], caps[c, 2], caps[c, 3], caps[c, 4]
            )
            cov = lo <= tol and hi >= 1.0 - tol
        if not cov:  # the walk over every capsule (the same answer when one capsule spans it)
            t += 1
            cov, _ = _seg_covered(
                px, py, qx, qy, caps, n_caps, oc, has_oc, g, stamp, t, tol, buf_lo, buf_hi
            )
        if cov:
            ids[keep], xs[keep], ys[keep] = ids[q], xs[q], ys[q]
            keep += 1
    gen[0] = t
    return ids[:keep], xs[:keep], ys[:keep]


@njit
def _caps_holding(px, py, caps, limit, g):  # pragma: no cover - compiled
    """Capsules ``< limit`` holding the point ``(px, py)`` (within their radius of the spine;
    a shortlist for `_end_candidates`, whose answers do not depend on it)."""
    glo, ghi, gnx = g[1], g[2], g[3]
    out = np.empty(8, dtype=np.int64)
    m = 0
    r = _cell_runs(px, py, g)
    while r >= 0:
        for k in range(glo[r], min(ghi[r] + 1, limit)):
            x0, y0, x1, y1, rr = caps[k, 0], caps[k, 1], caps[k, 2], caps[k, 3], caps[k, 4]
            ux, uy = x1 - x0, y1 - y0
            uu = ux * ux + uy * uy
            s = 0.0 if uu == 0.0 else min(max(((px - x0) * ux + (py - y0) * uy) / uu, 0.0), 1.0)
            ex, ey = px - (x0 + s * ux), py - (y0 + s * uy)
            if ex * ex + ey * ey <= rr * rr:
                out = _grow1(out, m)
                out[m] = k
                m += 1
        r = gnx[r]
    return out[:m]


@njit
def _cell_runs(px, py, g):  # pragma: no cover - compiled
    """The first run of the cell of point ``(px, py)``."""
    head, _, _, _, ncols, nrows, cw, ch, _ = g
    return head[_cell(py, ch, nrows) * ncols + _cell(px, cw, ncols)]


@njit
def _trail_at_point(px, py, caps, limit, cap_a, cap_b, g):  # pragma: no cover - compiled
    """The trail node at ``(px, py)`` among capsules ``0 .. limit - 1`` (``0``: none).

    A trail node is a capsule end; every capsule ending at a point is listed in its cell.
    """
    glo, ghi, gnx = g[1], g[2], g[3]
    r = _cell_runs(px, py, g)
    while r >= 0:
        for k in range(glo[r], min(ghi[r] + 1, limit)):
            if cap_a[k] < 0 and caps[k, 0] == px and caps[k, 1] == py:
                return cap_a[k]
            if cap_b[k] < 0 and caps[k, 2] == px and caps[k, 3] == py:
                return cap_b[k]
        r = gnx[r]
    return 0


@njit
def _caps_at(  # pragma: no cover - compiled
    node, other, want, limit, caps, cap_a, cap_b, cap_flag, trail_ref, vx, vy, g
):
    """Capsules ``< limit`` with ``flag & want``, an end node ``node`` (a vertex or a trail node)
    and the other end ``other`` (``_ANY``: any), each once (ascending)."""
    glo, ghi, gnx = g[1], g[2], g[3]
    if node >= 0:
        px, py = vx[node], vy[node]
    else:
        ref = trail_ref[-1 - node]
        px, py = caps[ref >> 1, 2 * (ref & 1)], caps[ref >> 1, 2 * (ref & 1) + 1]
    out = np.empty(8, dtype=np.int64)
    m = 0
    r = _cell_runs(px, py, g)
    while r >= 0:
        for k in range(glo[r], min(ghi[r] + 1, limit)):
            if not (cap_flag[k] & want):
                continue
            a, b = cap_a[k], cap_b[k]
            if (a == node and (other == _ANY or b == other)) or (
                b == node and (other == _ANY or a == other)
            ):
                out = _grow1(out, m)
                out[m] = k
                m += 1
        r = gnx[r]
    return np.sort(out[:m])


@njit
def _other_csr(
    n, n_trail, caps, n_reg, cap_a, cap_b, cap_flag, cuts, vx, vy, ex_src, ex_dst, ex_w
):  # pragma: no cover - compiled
    """The links that are not vertex bits as a CSR over compact ids (see `shortest_through`).

    Compact ids: vertex ``v``; trail node ``t`` -> ``n - 1 - t``; cut slot ``s`` ->
    ``n + n_trail + s``. A node's row lists its dict links, then its capsule (trail) links by
    capsule, then its cut-node links by slot and column. Returns ``(offsets, neighbours,
    lengths)``.
    """
    cut_edge, cut_xy, cut_off, pool, edge_indptr, edge_vertices, _ = cuts
    n_cut = cut_edge.shape[0]
    total = n + n_trail + n_cut
    deg = np.zeros(total + 1, dtype=np.int64)
    for q in range(ex_src.shape[0]):
        deg[ex_src[q] + 1] += 1
    for k in range(n_reg):
        if cap_flag[k] & 1:
            a, b = cap_a[k], cap_b[k]
            deg[(a if a >= 0 else n - 1 - a) + 1] += 1
            deg[(b if b >= 0 else n - 1 - b) + 1] += 1
    for s in range(n_cut):
        e = cut_edge[s]
        lo = edge_indptr[e]
        for idx in range(lo, edge_indptr[e + 1]):
            if pool[cut_off[s] + idx - lo] == 1:
                deg[n + n_trail + s + 1] += 1
                deg[edge_vertices[idx] + 1] += 1
    for i in range(total):
        deg[i + 1] += deg[i]
    fill = deg[:total].copy()
    nbr = np.empty(deg[total], dtype=np.int64)
    wt = np.empty(deg[total], dtype=np.float64)
    for q in range(ex_src.shape[0]):
        u = ex_src[q]
        nbr[fill[u]] = ex_dst[q]
        wt[fill[u]] = ex_w[q]
        fill[u] += 1
    for k in range(n_reg):
        if cap_flag[k] & 1:
            a, b = cap_a[k], cap_b[k]
            ia = a if a >= 0 else n - 1 - a
            ib = b if b >= 0 else n - 1 - b
            d = math_dist(caps[k, 0], caps[k, 1], caps[k, 2], caps[k, 3])
            nbr[fill[ia]] = ib
            wt[fill[ia]] = d
            fill[ia] += 1
            nbr[fill[ib]] = ia
            wt[fill[ib]] = d
            fill[ib] += 1
    for s in range(n_cut):
        e = cut_edge[s]
        lo = edge_indptr[e]
        ic = n + n_trail + s
        for idx in range(lo, edge_indptr[e + 1]):
            if pool[cut_off[s] + idx - lo] == 1:
                v = edge_vertices[idx]
                d = math_dist(vx[v], vy[v], cut_xy[4 * s], cut_xy[4 * s + 1])
                nbr[fill[ic]] = v
                wt[fill[ic]] = d
                fill[ic] += 1
                nbr[fill[v]] = ic
                wt[fill[v]] = d
                fill[v] += 1
    return deg, nbr, wt


@njit
def _count_pending(
    seen, vflags, bits, failed, indptr, indices, entry_pair, cuts
):  # pragma: no cover
    """Number of candidates in state possible-2."""
    cut_edge, _, cut_off, pool, edge_indptr, edge_vertices, _ = cuts
    k = 0
    for q in range(seen.shape[0]):
        v = seen[q]
        for e in range(indptr[v], indptr[v + 1]):
            u = indices[e]
            if u > v and vflags[u] & 1:
                p = entry_pair[e]
                if not _bit(bits, p) and _in_sorted(failed, 0, failed.shape[0], p) < 0:
                    k += 1
    for s in range(cut_edge.shape[0]):
        e = cut_edge[s]
        lo = edge_indptr[e]
        for idx in range(lo, edge_indptr[e + 1]):
            if pool[cut_off[s] + idx - lo] == 0 and vflags[edge_vertices[idx]] & 1:
                k += 1
    return k


# Scratch shared by every link graph (no state between calls): one stamp per capsule for the
# coverage walks, and the counter the stamps take their fresh values from.
_SCRATCH: dict[str, np.ndarray] = {
    "caps": np.zeros(1024, dtype=np.int64),
    "gen": np.ones(1, dtype=np.int64),
}
_NO_CAPSULE = np.zeros(5)
_NO_INT = np.zeros(0, dtype=np.int64)
_NO_WORDS = np.zeros(0, dtype=np.uint64)
_NO_FLOAT = np.zeros(0)
_DIST_EXACT: list[bool] = []


def _implied(length: float, implied: float) -> bool:
    """Whether a link of ``length`` may be stored with its length implied (``implied``, its
    `math.dist` from the points the kernels recompute it from with `math_dist`).

    Only when the two agree, and only if `math_dist` is `math.dist` on this interpreter (checked
    once on a sample): otherwise lengths computed in Python and in the kernels could differ in
    the last bit, and every such link goes to the dict with its own length.
    """
    if not _DIST_EXACT:
        rng = np.random.default_rng(0)
        pts = (rng.uniform(0.0, 1e4, (512, 4)) * rng.uniform(0.0, 1.0, (512, 1))).tolist()
        _DIST_EXACT.append(all(math_dist(*r) == math.dist(r[:2], r[2:]) for r in pts))
    return _DIST_EXACT[0] and length == implied


def _owned(arr: np.ndarray) -> np.ndarray:
    """``arr``, or a copy that numpy owns if a kernel allocated it (grown): numpy then counts
    its bytes (``sys.getsizeof``), as the memory benchmarks expect."""
    return arr if arr.base is None else arr.copy()


def _cap_stamp(n: int) -> np.ndarray:
    """The shared capsule stamps, with room for ``n`` capsules."""
    got = _SCRATCH["caps"]
    if got.shape[0] < n:
        got = np.zeros(max(n, 2 * got.shape[0]), dtype=np.int64)
        _SCRATCH["caps"] = got
    return got


class _PointView:
    """``point -> node`` for the planner (``get``, ``in``), without a dict per node."""

    __slots__ = ("_find", "_values")

    def __init__(self, find: Any, values: Any) -> None:
        self._find = find
        self._values = values

    def get(self, point: Any, default: Any = None) -> Any:
        got = self._find((float(point[0]), float(point[1])))
        return default if got is None else got

    def __contains__(self, point: Any) -> bool:
        return self.get(point) is not None

    def __getitem__(self, point: Any) -> int:
        got = self.get(point)
        if got is None:
            raise KeyError(point)
        return got

    def values(self) -> list[int]:
        return self._values()

    def __len__(self) -> int:
        return len(self._values())


class _CutView:
    """The live cut node ids (``in``, iteration, ``len``)."""

    __slots__ = ("_links",)

    def __init__(self, links: LinkGraph) -> None:
        self._links = links

    def __contains__(self, node: Any) -> bool:
        return self._links._cut_slot(node) is not None

    def __iter__(self) -> Any:
        return iter(list(self._links._cut_id))

    def __len__(self) -> int:
        return len(self._links._cut_id)


# ---------------------------------------------------------------------- the link graph


class _Column:
    """A growing numpy column: appended from Python, read by the kernels (`view`, `data`).

    Numpy arrays rather than `array.array`: a kernel's argument may outlive the call for a while
    (numba keeps it in a frame of a caught exception while it compiles), and a buffer with a
    view alive cannot be resized; a numpy column is replaced when it grows, never resized.
    """

    def __init__(self, dtype: Any) -> None:
        self.data = np.zeros(16, dtype=dtype)
        self.n = 0

    def append(self, value: int) -> None:
        if self.n == self.data.shape[0]:
            grown = np.zeros(int(self.n * _GROW) + 16, dtype=self.data.dtype)
            grown[: self.n] = self.data
            self.data = grown
        self.data[self.n] = value
        self.n += 1

    @property
    def view(self) -> np.ndarray:
        return self.data[: self.n]

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, k: int) -> int:
        return int(self.data[k])

    def __setitem__(self, k: int, value: int) -> None:
        self.data[k] = value

    def tolist(self) -> list[int]:
        return self.view.tolist()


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
        self._n = int(self.terrain.n_vertices)
        self._pi: PairIndex | None = None  # the shared tables (first update)
        self._scalar: Any = None  # the terrain's shared `ScalarTables` (first use)
        self._vflag = bytearray(self._n)  # _SEEN | _IN_GRAPH per vertex
        self._seen = _Column(np.int32)  # vertex nodes, in registration order
        self._n_in_graph = 0
        self._bits = bytearray()  # one bit per TPN pair: linked (first update)
        # The live bits (`_live_pair`): one per entry of the shared TPN segment grid, in the cells
        # that need them: its pair's vertices are both seen and the pair is not linked (its bit).
        # Exactly so once `_unlive` is cleared (`_live_recount`); `_find_covered` reads those set.
        self._live_at = _NO_INT  # per grid cell its words' offset or -1, then the words used
        self._live = _NO_WORDS
        # Pairs linked since the bits were last cleared: cleared together by the next
        # `_find_covered` (or `_flush_live`), not one kernel call per link. Bits left set a while
        # only cost scan time.
        self._unlive = array("q")
        self._full = bytearray()  # one byte per edge: its chain link was looked at
        self._n_full = 0
        self._failed: set[tuple[int, int]] = set()  # vertex and trail pairs whose test (a) failed
        self._failed_ids: np.ndarray | None = None  # their TPN pairs, sorted (cached)
        self._extra: dict[Any, dict[Any, float]] = {}  # links of other kinds, both directions
        self._dup_at: dict[tuple[float, float], int] = {}  # a point several vertices share
        self._ghosts: set[Any] = set()  # other ids a start link made nodes (networkx did)
        self._n_links = 0
        # Live cut nodes, sorted by id: edge, points (planner x, y, memory x, y), column offset.
        self._cut_id = array("q")
        self._cut_edge = array("q")
        self._cut_xy = array("d")
        self._cut_off = array("q")
        self._pool = bytearray()  # column entries: _PENDING, _LINKED or _FAILED
        self._pool_dead = 0
        self._cut_lost: dict[int, set[int]] = {}  # failed chain links outside the column
        # Closed capsules: the nodes at their ends and a flag; trail node t's first capsule end.
        self._cap_a = _Column(np.int32)
        self._cap_b = _Column(np.int32)
        self._cap_flag = _Column(np.uint8)
        self._trail_ref = _Column(np.int32)  # 2 k + end
        self._tested_caps = 0
        self._flag_repeats = array("q")  # repeated capsules holding a link (see `_caps_at`)
        self._grid: _CapsuleGrid | None = None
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
        flags = np.frombuffer(bytes(self._vflag), np.uint8)
        nodes: list[Any] = [int(v) for v in np.flatnonzero(flags & _IN_GRAPH)]
        nodes += list(self._cut_id)
        nodes += list(range(-1, self._next_trail, -1))
        nodes += sorted(self._ghosts)
        if pos:
            g.add_nodes_from((u, {"pos": self.position(u)}) for u in nodes)
        else:
            g.add_nodes_from(nodes)
        g.add_weighted_edges_from(self.edges(data=True))
        return g

    @property
    def _next_trail(self) -> int:
        return -1 - len(self._trail_ref)

    def has_node(self, node: Any) -> bool:
        """Whether ``node`` is a node of the graph (`nx_graph`'s nodes, without building it)."""
        if not isinstance(node, int | np.integer):
            return False
        node = int(node)
        if 0 <= node < self._n:
            return bool(self._vflag[node] & _IN_GRAPH)
        if node < 0 and node > self._next_trail:
            return True
        return self._cut_slot(node) is not None or node in self._ghosts

    @property
    def n_nodes(self) -> int:
        """Number of nodes (`has_node`), without building a graph."""
        return self._n_in_graph + len(self._cut_id) + len(self._trail_ref) + len(self._ghosts)

    @property
    def n_links(self) -> int:
        """Number of links (as of the last `update`)."""
        return self._n_links

    def edges(self, data: bool = False) -> Any:
        """Iterate over the links: ``(u, w)``, or ``(u, w, length)`` with ``data``.

        Vertex-vertex bits first (``u < w``), then the dict's links, the trail links along the
        capsules and the cut nodes' links (each once, ``u < w``).
        """
        pi = self._pi
        if self._bits and pi is not None:
            bits = np.unpackbits(np.frombuffer(bytes(self._bits), np.uint8), bitorder="little")
            idx = np.flatnonzero(bits[: pi.n_pairs])
            pairs = pi.pairs[idx].tolist()
            if data:
                for (u, w), d in zip(pairs, pi.lengths[idx].tolist(), strict=True):
                    yield u, w, d
            else:
                for u, w in pairs:
                    yield u, w
        for u, row in list(self._extra.items()):
            for w, d in list(row.items()):
                if u < w:  # both directions are held: each link once
                    yield (u, w, d) if data else (u, w)
        held = np.flatnonzero(self._cap_flag.view & _HELD).tolist()
        if held:
            rows = self.memory.capsules[held].tolist()
            for k, row in zip(held, rows, strict=True):
                a, b = self._cap_a[k], self._cap_b[k]
                u, w = (a, b) if a < b else (b, a)
                yield (u, w, float(math_dist(*row[:4]))) if data else (u, w)
        for s, c in enumerate(list(self._cut_id)):
            for v in self._cut_linked(s):
                yield (v, c, self._cut_length(s, v)) if data else (v, c)

    def raw_position(self, node: int) -> tuple[float, float]:
        """A live cut node's point as the memory computes it (other nodes: `position`)."""
        s = self._cut_slot(node)
        if s is not None:
            return (self._cut_xy[4 * s + 2], self._cut_xy[4 * s + 3])
        return self.position(node)

    def position(self, node: int) -> tuple[float, float]:
        """``(x, y)`` of a node of the graph (a vertex, a live cut node or a trail node).

        For a cut node, the planner's point (`cut_point`).
        """
        if 0 <= node < self._n:
            t = self._tables()
            return (t.vx[node], t.vy[node])
        if node < 0 and node > self._next_trail:
            ref = self._trail_ref[-1 - node]
            row = self.memory.capsules[ref >> 1]
            end = 2 * (ref & 1)
            return (float(row[end]), float(row[end + 1]))
        s = self._cut_slot(node)
        if s is not None:
            return (self._cut_xy[4 * s], self._cut_xy[4 * s + 1])
        raise KeyError(f"no node {node} in the link graph")

    def has_link(self, a: int, b: int) -> bool:
        """Whether a link exists (as of the last `update`)."""
        if a == b:
            return False
        n = self._n
        if self._bits and 0 <= a < n and 0 <= b < n:
            p = self._pair(a, b)
            if p >= 0 and self._bits[p >> 3] & (1 << (p & 7)):
                return True
        row = self._extra.get(a)
        if row is not None and b in row:
            return True
        if a >= n or b >= n:
            c, v = (a, b) if a >= n else (b, a)
            if 0 <= v < n:
                s = self._cut_slot(c)
                if s is not None:
                    q = self._entry(s, v)
                    return q >= 0 and self._pool[q] == _LINKED
            return False
        if a < 0 or b < 0:
            return len(self._caps_at(a, b, _HELD)) > 0
        return False

    def links(self, node: int) -> dict[int, float]:
        """The nodes linked to ``node`` and the lengths (as of the last `update`)."""
        out: dict[int, float] = {}
        n = self._n
        pi = self._pi
        if self._bits and pi is not None and 0 <= node < n:
            nb, ln = _set_pairs(
                np.frombuffer(self._bits, np.uint8),
                pi.indptr,
                pi.indices,
                pi.entry_pair,
                pi.lengths,
                node,
            )
            out = dict(zip(nb.tolist(), ln.tolist(), strict=True))
        row = self._extra.get(node)
        if row:
            out.update(row)
        if node < n:
            ks = self._caps_at(node, _ANY, _HELD)
            if len(ks):
                rows = self.memory.capsules[ks].tolist()
                for k, r in zip(ks.tolist(), rows, strict=True):
                    a, b = self._cap_a[k], self._cap_b[k]
                    out[b if a == node else a] = float(math_dist(*r[:4]))
            if 0 <= node < n:
                for s, c in enumerate(list(self._cut_id)):
                    q = self._entry(s, node)
                    if q >= 0 and self._pool[q] == _LINKED:
                        out[c] = self._cut_length(s, node)
        else:
            s = self._cut_slot(node)
            if s is not None:
                for v in self._cut_linked(s):
                    out[v] = self._cut_length(s, v)
        return out

    def _pair(self, a: int, b: int) -> int:
        """TPN pair index of two vertices (``-1``: not a pair)."""
        pi = self._pi
        assert pi is not None
        return int(_find_pair(pi.indptr, pi.indices, pi.entry_pair, a, b))

    @property
    def n_pending(self) -> int:
        """Candidates in state possible-2 (waiting for test (b))."""
        pi = self._pi
        if pi is None or not self._seen:
            return 0
        return int(
            _count_pending(
                self._seen.view,
                np.frombuffer(self._vflag, np.uint8),
                np.frombuffer(self._bits, np.uint8),
                self._failed_pairs(),
                pi.indptr,
                pi.indices,
                pi.entry_pair,
                self._cut_arrays(),
            )
        )

    def state(self, a: int, b: int) -> LinkState:
        """The state of the candidate link between two nodes (as of the last `update`)."""
        if a == b:
            return LinkState.IMPOSSIBLE
        if self.has_link(a, b):
            return LinkState.EXISTS
        i, j = (a, b) if a < b else (b, a)
        if i < 0 or (i >= self._n and j >= self._n):
            return LinkState.IMPOSSIBLE  # trail nodes link only along spines; cut-cut never
        if not self._n:
            return LinkState.IMPOSSIBLE
        seen_i = bool(self._vflag[i] & _SEEN)
        if j < self._n:  # two vertex nodes
            vis = self.terrain.visibility
            if not vis.visible(i, j) or (i, j) in self._failed:
                return LinkState.IMPOSSIBLE
            if seen_i and self._vflag[j] & _SEEN:
                return LinkState.POSSIBLE_2  # both seen: only test (b) left
            return LinkState.POSSIBLE_1
        s = self._cut_slot(j)
        if s is None:
            return LinkState.IMPOSSIBLE
        q = self._entry(s, i)
        if q < 0 or self._pool[q] == _FAILED:
            return LinkState.IMPOSSIBLE
        return LinkState.POSSIBLE_2 if seen_i else LinkState.POSSIBLE_1

    # ---- cut nodes, trail nodes and points

    def _cut_slot(self, node: Any) -> int | None:
        """Slot of a live cut node (its rank by id), or None."""
        ids = self._cut_id
        if not ids or not isinstance(node, int | np.integer):
            return None
        s = bisect.bisect_left(ids, node)
        return s if s < len(ids) and ids[s] == node else None

    def _entry(self, s: int, v: int) -> int:
        """Pool index of vertex ``v`` in cut slot ``s``'s column (``-1``: not in it)."""
        pi = self._pi
        assert pi is not None
        e = self._cut_edge[s]
        lo, hi = int(pi.edge_indptr[e]), int(pi.edge_indptr[e + 1])
        k = int(_in_sorted(pi.edge_vertices, lo, hi, v))
        return -1 if k < 0 else self._cut_off[s] + k - lo

    def _cut_linked(self, s: int) -> list[int]:
        """The vertices linked to cut slot ``s`` through its column, in column order."""
        pi = self._pi
        assert pi is not None
        e = self._cut_edge[s]
        lo, hi = int(pi.edge_indptr[e]), int(pi.edge_indptr[e + 1])
        off = self._cut_off[s]
        states = self._pool[off : off + hi - lo]
        if _LINKED not in states:
            return []
        col = pi.edge_vertices[lo:hi].tolist()
        return [v for v, st in zip(col, states, strict=True) if st == _LINKED]

    def _cut_length(self, s: int, v: int) -> float:
        """Length of the link between cut slot ``s`` and vertex ``v`` (as the kernels have it)."""
        t = self._tables()
        return float(math_dist(t.vx[v], t.vy[v], self._cut_xy[4 * s], self._cut_xy[4 * s + 1]))

    def _cut_arrays(self) -> tuple[np.ndarray, ...]:
        """The live cut nodes for the kernels: ``(edge, xy, offset, pool)`` as numpy copies (a
        few kilobytes; not views, since these buffers are resized, see `_Column`), and TPI's
        ``(edge_indptr, edge_vertices, edge_box)``."""
        pi = self._pi
        pool = np.frombuffer(self._pool, np.uint8).copy() if self._pool else np.zeros(1, np.uint8)
        if pi is None:
            return (_NO_INT, np.zeros(0), _NO_INT, pool, _NO_INT, _NO_INT, np.zeros((0, 4)))
        return (
            np.array(self._cut_edge, dtype=np.int64),
            np.array(self._cut_xy, dtype=np.float64),
            np.array(self._cut_off, dtype=np.int64),
            pool,
            pi.edge_indptr,
            pi.edge_vertices,
            pi.edge_box,
        )

    def _tables(self) -> Any:
        """The terrain's shared `ScalarTables` (vertex coordinates as lists)."""
        got = self._scalar
        if got is None:
            got = self._scalar = scalar_tables(self.terrain)
        return got

    def _vertex_lookup(self, p: tuple[float, float]) -> int | None:
        """The seen vertex at point ``p`` (the one registered last where several share it)."""
        pi = self._pi
        if pi is None:
            return None
        v = pi.at.get(p)
        if v is None:
            return None
        if isinstance(v, int):
            return v if self._vflag[v] & _SEEN else None
        return self._dup_at.get(p)

    def _trail_lookup(self, p: tuple[float, float], limit: int) -> int | None:
        """The trail node at point ``p`` among the first ``limit`` capsules, or None."""
        grid = self._grid
        if grid is None or limit <= 0 or not self._trail_ref:
            return None
        t = _trail_at_point(
            p[0],
            p[1],
            self.memory.capsules,
            min(limit, len(self._cap_a)),
            self._cap_a.data,
            self._cap_b.data,
            grid.args(),
        )
        return int(t) if t < 0 else None

    def _caps_at(self, node: int, other: int, want: int) -> np.ndarray:
        """Registered capsules with ``flag & want`` between ``node`` and ``other`` (`_ANY`)."""
        grid = self._grid
        if grid is None or not self._cap_a:
            return _NO_INT
        if not (self._next_trail < node < self._n):
            return _NO_INT  # neither a trail node nor a vertex: no capsule ends there
        pi = self._pi
        got = _caps_at(
            node,
            other,
            want,
            len(self._cap_a),
            self.memory.capsules,
            self._cap_a.data,
            self._cap_b.data,
            self._cap_flag.data,
            self._trail_ref.data,
            pi.vx if pi is not None else _NO_FLOAT,
            pi.vy if pi is not None else _NO_FLOAT,
            grid.args(),
        )
        # The grid lists no repeat (`_CapsuleGrid`); the few repeats that hold a link are here.
        more = [
            k
            for k in self._flag_repeats
            if self._cap_flag[k] & want
            and (
                (self._cap_a[k] == node and other in (_ANY, self._cap_b[k]))
                or (self._cap_b[k] == node and other in (_ANY, self._cap_a[k]))
            )
        ]
        if more:
            got = np.union1d(got, np.array(more, dtype=np.int64))
        return got

    @property
    def _vertex_at(self) -> _PointView:
        """``point -> seen vertex`` (``get``, ``in``), as the planner reads it."""
        return _PointView(self._vertex_lookup, self._seen.tolist)

    @property
    def _trail_at(self) -> _PointView:
        """``point -> trail node`` (``get``, ``in``), as the planner reads it."""
        return _PointView(
            lambda p: self._trail_lookup(p, len(self._cap_a)), lambda: self.trail_nodes
        )

    @property
    def _cuts(self) -> _CutView:
        """The live cut node ids (``in``), as the planner reads them."""
        return _CutView(self)

    def _failed_pairs(self) -> np.ndarray:
        """The TPN pairs of the failed vertex pairs, sorted (kernel input)."""
        if self._failed_ids is None:
            n = self._n
            ids = [self._pair(i, j) for i, j in self._failed if 0 <= i < n and 0 <= j < n]
            self._failed_ids = np.array(sorted(p for p in ids if p >= 0), dtype=np.int64)
        return self._failed_ids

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
        new_v = new_c = _NO_INT
        if self._n:
            if self._pi is None:
                self._pi = pair_index(self.terrain)
                self._bits = bytearray((self._pi.n_pairs + 7) // 8)
                self._live_at = np.full(self._pi.ncols * self._pi.nrows + 1, -1, np.int64)
                self._live_at[-1] = 0
                self._full = bytearray(self._n)
            live = mem.cut_node_ids()
            new_v = self._sync_vertices(len(live))
            new_c = self._sync_cuts(live)
            self._sync_full()
        self._index_capsules(caps, oc)
        self._sync_trail(caps)
        self._test_pending(caps, oc, new_v, new_c)
        self.stats["seconds"] += time.perf_counter() - clock
        return True

    # ---- nodes

    def _sync_vertices(self, n_live_cuts: int) -> np.ndarray:
        """Register the new vertex nodes; returns them (ascending)."""
        mem = self.memory
        if mem.n_nodes - n_live_cuts == len(self._seen):
            return _NO_INT
        vn = mem.vertex_nodes()
        flags = np.frombuffer(self._vflag, np.uint8)
        new = vn[(flags[vn] & _SEEN) == 0]
        del flags
        pi = self._pi
        assert pi is not None
        t = self._tables()
        for v in new.tolist():
            self._vflag[v] |= _SEEN
            self._seen.append(v)
            p = (t.vx[v], t.vy[v])
            if not isinstance(pi.at.get(p), int):
                self._dup_at[p] = v
            trail = self._trail_lookup(p, len(self._cap_a))
            if trail is not None:  # the explorer stood here before it saw the vertex
                self._add_link(trail, v, 0.0)
        return new

    def _sync_cuts(self, live: np.ndarray) -> np.ndarray:
        """Drop the vanished cut nodes, register the new ones, look at chain links; returns the
        new cut nodes' slots."""
        ids = live.tolist()
        if ids == self._cut_id.tolist():
            return _NO_INT
        have, want = set(self._cut_id), set(ids)
        touched: set[int] = set()
        for c in sorted(have - want):
            touched.add(self._cut_edge[bisect.bisect_left(self._cut_id, c)])
            self._drop_cut(c)
        new_ids = sorted(want - have)
        mem = self.memory
        pi = self._pi
        assert pi is not None
        recs = {}
        for c in new_ids:
            rec = mem.cut_node(c)
            recs[c] = rec
            raw = (float(rec.position[0]), float(rec.position[1]))
            p = cut_point(self.terrain, rec.edge, raw)
            e = int(rec.edge)
            size = int(pi.edge_indptr[e + 1] - pi.edge_indptr[e])
            s = bisect.bisect_left(self._cut_id, c)  # ids only grow: normally the end
            self._cut_id.insert(s, c)
            self._cut_edge.insert(s, e)
            self._cut_xy[4 * s : 4 * s] = array("d", (p[0], p[1], raw[0], raw[1]))
            self._cut_off.insert(s, len(self._pool))
            self._pool.extend(bytes(size))
            touched.add(e)
        if self._pool_dead > len(self._pool) // 2:
            self._compact_pool()
        # Chain links: new cut nodes, and those whose stretch's other end may have changed.
        check = [c for c, e in zip(self._cut_id, self._cut_edge, strict=True) if e in touched]
        n = self._n
        for c in check:
            rec = recs.get(c)
            link = int(rec.link) if rec is not None else mem.links(c)[0]
            if not (0 <= link < n and self._vflag[link] & _SEEN):
                continue
            s = self._cut_slot(c)
            assert s is not None
            q = self._entry(s, link)
            failed = self._pool[q] == _FAILED if q >= 0 else link in self._cut_lost.get(c, ())
            linked = (q >= 0 and self._pool[q] == _LINKED) or link in self._extra.get(c, ())
            if failed or linked:
                continue
            self.stats["free_tests"] += 1
            here = (self._cut_xy[4 * s], self._cut_xy[4 * s + 1])
            there = self.position(link)
            if self.terrain.is_free(here, there):
                self._add_link(c, link, math.dist(here, there), slot=s, entry=q, fresh=True)
            elif q >= 0:  # only on terrains whose obstacles overlap (an edge inside another)
                self._pool[q] = _FAILED
            else:
                self._cut_lost.setdefault(c, set()).add(link)
        return np.array([self._cut_slot(c) for c in new_ids], dtype=np.int64)

    def _compact_pool(self) -> None:
        """Drop the column bytes of vanished cut nodes."""
        pi = self._pi
        assert pi is not None
        pool = bytearray()
        for s in range(len(self._cut_id)):
            e = self._cut_edge[s]
            size = int(pi.edge_indptr[e + 1] - pi.edge_indptr[e])
            off = self._cut_off[s]
            self._cut_off[s] = len(pool)
            pool += self._pool[off : off + size]
        self._pool = pool
        self._pool_dead = 0

    def _sync_full(self) -> None:
        fe = self.memory.fully_explored_edges()
        if len(fe) == self._n_full:
            return
        new = fe[np.frombuffer(self._full, np.uint8)[fe] == 0]
        edges = self.terrain.edges
        for e in new.tolist():
            a, b = int(edges[e, 0]), int(edges[e, 1])
            if not (self._vflag[a] & _SEEN and self._vflag[b] & _SEEN):
                continue  # picked up once both vertex nodes are registered
            self._full[e] = 1
            self._n_full += 1
            self.stats["free_tests"] += 1
            pa, pb = self.position(a), self.position(b)
            if self.terrain.is_free(pa, pb):
                self._add_link(a, b, math.dist(pa, pb))
            else:  # only on terrains whose obstacles overlap (an edge inside another)
                self._failed.add((min(a, b), max(a, b)))
                self._failed_ids = None

    def _drop_cut(self, c: int) -> None:
        """A cut node vanished: its links go, and its record."""
        s = self._cut_slot(c)
        if s is None:
            return
        pi = self._pi
        assert pi is not None
        e = self._cut_edge[s]
        size = int(pi.edge_indptr[e + 1] - pi.edge_indptr[e])
        off = self._cut_off[s]
        self._n_links -= self._pool[off : off + size].count(_LINKED)
        for w in self._extra.pop(c, {}):
            row = self._extra[w]
            del row[c]
            if not row:
                del self._extra[w]
            self._n_links -= 1
        del self._cut_id[s]
        del self._cut_edge[s]
        del self._cut_xy[4 * s : 4 * s + 4]
        del self._cut_off[s]
        self._pool_dead += size
        self._cut_lost.pop(c, None)

    def _index_capsules(self, caps: np.ndarray, oc: np.ndarray | None) -> _CapsuleGrid | None:
        """The capsule grid, brought up to date (None while there is no capsule at all)."""
        if self._grid is None:
            if len(caps) == 0 and oc is None:
                return None
            t = self.terrain
            r = float(caps[0, 4]) if len(caps) else float(oc[4])  # type: ignore[index]
            self._grid = _CapsuleGrid(float(t.width), float(t.height), r)
        self._grid.add(caps)
        return self._grid

    def _sync_trail(self, caps: np.ndarray) -> None:
        k0 = len(self._cap_a)
        if k0 >= len(caps):
            return
        prev = caps[k0 - 1, 2:4].tolist() if k0 else None
        for k, row in enumerate(caps[k0:].tolist(), start=k0):
            a, b = (row[0], row[1]), (row[2], row[3])
            # A walk's capsule starts where the one before ended: the same node (unless a vertex
            # seen since stands there, which takes precedence).
            if prev is not None and a == (prev[0], prev[1]) and self._cap_b[k - 1] < 0:
                ia = self._vertex_lookup(a)
                if ia is None:
                    ia = self._cap_b[k - 1]
                fresh_a = False
            else:
                ia, fresh_a = self._trail_node(caps, a, k, 0)
            if b == a:
                ib, fresh_b = ia, False
            else:
                ib, fresh_b = self._trail_node(caps, b, k, 1)
            prev = row[2:4]
            self._cap_a.append(ia)
            self._cap_b.append(ib)
            self._cap_flag.append(0)
            # A new trail node has no links yet; otherwise look (the walk may go back and forth).
            if ia == ib or (not (fresh_a or fresh_b) and self.has_link(ia, ib)):
                continue
            # Walked, so free up to rounding: checked when a path uses it (`verify_path`).
            self._add_link(ia, ib, math.dist(a, b), capsule=k, fresh=True)

    def _trail_node(
        self, caps: np.ndarray, p: tuple[float, float], k: int, end: int
    ) -> tuple[int, bool]:
        """The node at spine end ``end`` of capsule ``k``, and whether it is a new trail node."""
        v = self._vertex_lookup(p)
        if v is not None:
            return v, False
        grid = self._grid
        if self._trail_ref and k > 0 and grid is not None:
            t = int(
                _trail_at_point(
                    p[0], p[1], caps, k, self._cap_a.data, self._cap_b.data, grid.args()
                )
            )
            if t < 0:
                return t, False
        t = self._next_trail
        self._trail_ref.append(2 * k + end)
        return t, True

    def verify_path(self, nodes: list[Any]) -> bool:
        """Check the trail links a path uses (test (a), once each); drop those that fail.

        Returns:
            Whether every link of the path is verified (False: some were dropped; plan again).
        """
        ok = True
        n = self._n
        for u, w in itertools.pairwise(nodes):
            if not (u < 0 or w < 0 or (u < n and w < n)):
                continue  # cut-node links are checked when made
            ks = self._caps_at(u, w, _UNVERIFIED)
            if not len(ks):
                continue
            for k in ks.tolist():
                self._cap_flag[k] = self._cap_flag[k] & ~_UNVERIFIED
            self.stats["free_tests"] += 1
            if not self.terrain.is_free(self.position(u), self.position(w)):
                self.drop_link(u, w)
                ok = False
        return ok

    def verify_all(self) -> None:
        """Check every trail link not checked yet."""
        ks = np.flatnonzero(self._cap_flag.view & _UNVERIFIED)
        todo = list(zip(self._cap_a.view[ks].tolist(), self._cap_b.view[ks].tolist(), strict=True))
        for u, w in dict.fromkeys(todo):
            self.verify_path([u, w])

    @property
    def trail_nodes(self) -> list[int]:
        """The trail node ids (spine ends that are not vertex nodes)."""
        return list(range(-1, self._next_trail, -1))

    # ---- links

    def drop_link(self, a: int, b: int) -> None:
        """Remove a link that proved not walkable (never re-added)."""
        self._remove_link(a, b)
        i, j = (a, b) if a < b else (b, a)
        s = self._cut_slot(j) if j >= self._n else None
        if s is not None:
            q = self._entry(s, i) if 0 <= i < self._n else -1
            if q >= 0:
                self._pool[q] = _FAILED
            else:
                self._cut_lost.setdefault(j, set()).add(i)
        else:
            self._failed.add((i, j))
            self._failed_ids = None

    def _add_link(
        self,
        a: int,
        b: int,
        length: float,
        capsule: int | None = None,
        *,
        pair: int = -1,
        slot: int = -1,
        entry: int = -1,
        fresh: bool = False,
    ) -> None:
        """Add a link unless it exists (the first length stays, as networkx's add-if-absent).

        Stored where its kind goes (module docstring); a length other than the implied one (not
        expected) goes to the dict. ``capsule``: the capsule whose spine this trail link is.
        Hints from callers that know them: ``pair``, the TPN pair of two vertices; ``slot`` and
        ``entry``, the cut slot and column entry of a cut-node pair; ``fresh``, the caller
        checked that it is no link yet.
        """
        if not fresh and self.has_link(a, b):
            return
        length = float(length)
        self.stats["links"] += 1
        self._n_links += 1
        n = self._n
        for u in (a, b):
            if 0 <= u < n and not self._vflag[u] & _IN_GRAPH:
                self._vflag[u] |= _IN_GRAPH
                self._n_in_graph += 1
        if capsule is not None:
            grid = self._grid
            if grid is not None and grid.is_repeat(capsule):  # found by `_caps_at` apart
                self._flag_repeats.append(capsule)
            row = self.memory.capsules[capsule].tolist()
            if (a < 0 or b < 0) and _implied(length, math.dist(row[0:2], row[2:4])):
                self._cap_flag[capsule] = self._cap_flag[capsule] | _HELD | _UNVERIFIED
                return
            self._cap_flag[capsule] = self._cap_flag[capsule] | _MADE | _UNVERIFIED
        pi = self._pi
        if pi is not None and 0 <= a < n and 0 <= b < n:
            p = pair if pair >= 0 else self._pair(a, b)
            if p >= 0 and length == float(pi.lengths[p]):
                self._bits[p >> 3] |= 1 << (p & 7)
                self._unlive.append(p)
                return
        if capsule is None and (a >= n or b >= n):
            c, v = (a, b) if a >= n else (b, a)
            s = slot if slot >= 0 else self._cut_slot(c)
            if s is not None and 0 <= v < n:
                q = entry if entry >= 0 else self._entry(s, v)
                t = self._tables()
                cx, cy = self._cut_xy[4 * s], self._cut_xy[4 * s + 1]
                if q >= 0 and _implied(length, math.dist((t.vx[v], t.vy[v]), (cx, cy))):
                    self._pool[q] = _LINKED
                    return
        self._extra.setdefault(a, {})[b] = length
        self._extra.setdefault(b, {})[a] = length

    def _unlive_ids(self) -> np.ndarray:
        """The pairs linked since their live bits were last cleared (a view: replace
        ``_unlive`` after use, do not resize it)."""
        return np.frombuffer(self._unlive, np.int64) if self._unlive else _NO_INT

    def _flush_live(self) -> None:
        """Clear the live bits of the pairs linked since they were last cleared."""
        pi = self._pi
        if self._unlive and pi is not None:
            ps = self._unlive_ids()
            self._unlive = array("q")  # a fresh one: ``ps`` holds the old one's buffer
            self._live = _owned(_live_pairs(self._live_at, self._live, pi.live_args(), ps, False))

    def _remove_link(self, a: int, b: int) -> None:
        """Remove a link if it exists (its end nodes stay nodes, as in networkx)."""
        n = self._n
        if self._bits and 0 <= a < n and 0 <= b < n:
            p = self._pair(a, b)
            if p >= 0 and self._bits[p >> 3] & (1 << (p & 7)):
                self._bits[p >> 3] &= ~(1 << (p & 7)) & 0xFF
                self._n_links -= 1
                if self._vflag[a] & self._vflag[b] & _SEEN:  # pending again (unless failed)
                    pi = self._pi
                    assert pi is not None
                    self._flush_live()  # first: p may wait there to be cleared
                    live = _live_pair(self._live_at, self._live, pi.live_args(), p, True)
                    self._live = _owned(live)
                return
        row = self._extra.get(a)
        if row is not None and b in row:
            for u, w in ((a, b), (b, a)):
                r = self._extra[u]
                del r[w]
                if not r:
                    del self._extra[u]
            self._n_links -= 1
            return
        if a >= n or b >= n:
            c, v = (a, b) if a >= n else (b, a)
            s = self._cut_slot(c)
            if s is not None and 0 <= v < n:
                q = self._entry(s, v)
                if q >= 0 and self._pool[q] == _LINKED:
                    self._pool[q] = _PENDING
                    self._n_links -= 1
            return
        if a < 0 or b < 0:
            for k in self._caps_at(a, b, _HELD).tolist():
                self._cap_flag[k] = self._cap_flag[k] & ~_HELD
                self._n_links -= 1

    # ---- test (b)

    def _test_pending(
        self, caps: np.ndarray, oc: np.ndarray | None, new_v: np.ndarray, new_c: np.ndarray
    ) -> None:
        """Test (b) of the candidates that became pending or meet a new capsule."""
        n_caps = len(caps)
        grid = self._grid
        pi = self._pi
        if pi is None or grid is None or not self._seen:
            self._tested_caps = n_caps
            if pi is not None and len(new_v):  # their live bits, which the kernel sets else
                self._live = _owned(
                    _live_seen(
                        self._live_at,
                        self._live,
                        pi.live_args(),
                        new_v,
                        np.frombuffer(self._vflag, np.uint8),
                        np.frombuffer(self._bits, np.uint8),
                        pi.indptr,
                        pi.indices,
                        pi.entry_pair,
                    )
                )
            return
        if not len(new_v) and not len(new_c) and self._tested_caps >= n_caps and oc is None:
            return
        vv, cq, cs, cu, tested, n_pairs, live = _find_covered(
            caps,
            n_caps,
            _NO_CAPSULE if oc is None else oc,
            oc is not None,
            grid.listed(min(self._tested_caps, n_caps), n_caps),
            grid.args(),
            _cap_stamp(n_caps),
            pi.kernel_args(),
            np.frombuffer(self._vflag, np.uint8),
            np.frombuffer(self._bits, np.uint8),
            self._failed_pairs(),
            new_v,
            self._cut_arrays(),
            new_c,
            _SCRATCH["gen"],
            TOL,
            (self._live_at, self._live, pi.live_args(), self._unlive_ids()),
        )
        self._unlive = array("q")
        self._live = _owned(live)
        self._tested_caps = n_caps
        self.stats["candidates_tested"] += int(tested)
        self.stats["capsule_pairs"] += int(n_pairs)
        if len(vv) or len(cq):
            self._promote(vv, cq, cs, cu)

    def _promote(self, vv: np.ndarray, cq: np.ndarray, cs: np.ndarray, cu: np.ndarray) -> None:
        """Covered candidates become links; cut-node pairs first pass test (a)."""
        pi = self._pi
        assert pi is not None
        bits, vflag, extra = self._bits, self._vflag, self._extra
        added = 0
        # `_add_link(i, j, lengths[p], pair=p)` inlined (why: a dozen per update): the length is
        # the implied one, so the link is the pair's bit unless it is a link already.
        for p, (i, j) in zip(vv.tolist(), pi.pairs[vv].tolist(), strict=True):
            if bits[p >> 3] & (1 << (p & 7)):
                continue
            row = extra.get(i)
            if row is not None and j in row:
                continue  # linked already, in the dict
            bits[p >> 3] |= 1 << (p & 7)
            added += 1
            self._unlive.append(p)
            for u in (i, j):
                if not vflag[u] & _IN_GRAPH:
                    vflag[u] |= _IN_GRAPH
                    self._n_in_graph += 1
        self._n_links += added
        self.stats["links"] += added
        if not len(cq):
            return
        order = np.argsort(cq, kind="stable")
        cq, cs, cu = cq[order].tolist(), cs[order].tolist(), cu[order].tolist()
        ids, xy, t = self._cut_id, self._cut_xy, self._tables()
        a = [(t.vx[u], t.vy[u]) for u in cu]
        b = [(xy[4 * s], xy[4 * s + 1]) for s in cs]
        self.stats["free_tests"] += len(cq)
        if len(cq) > 1:
            ok = self.terrain.segments_free(np.array(a), np.array(b)).tolist()
        else:
            ok = [self.terrain.is_free(a[0], b[0])]
        for q, s, u, f, pa, pb in zip(cq, cs, cu, ok, a, b, strict=True):
            if f:
                c = ids[s]
                fresh = c not in self._extra.get(u, ())  # the entry was pending: no column link
                self._add_link(u, c, math.dist(pa, pb), slot=s, entry=q, fresh=fresh)
            else:
                self._pool[q] = _FAILED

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
        mem = self.memory
        caps = mem.capsules
        oc = mem.open_capsule
        grid = self._index_capsules(caps, oc)
        if grid is None:
            return out
        pi = self._pi
        n_caps = len(caps)
        ids, xs, ys = _end_candidates(
            p[0],
            p[1],
            float(near),
            self._seen.view,
            pi.vx if pi is not None else _NO_FLOAT,
            pi.vy if pi is not None else _NO_FLOAT,
            pi.vprev if pi is not None else _NO_INT,
            pi.vnext if pi is not None else _NO_INT,
            np.array(self._cut_id, dtype=np.int64),
            np.array(self._cut_xy, dtype=np.float64),
            caps,
            n_caps,
            _NO_CAPSULE if oc is None else oc,
            oc is not None,
            grid.args(),
            len(self._cap_a),
            self._cap_a.data,
            self._cap_b.data,
            self._trail_ref.view,
            np.array(sorted(k for k in out if isinstance(k, int)), dtype=np.int64),
            _cap_stamp(n_caps),
            _SCRATCH["gen"],
            TOL,
        )
        if not len(ids):
            return out
        self.stats["free_tests"] += len(ids)
        ends = np.column_stack((xs, ys))
        free = self.terrain.segments_free(np.broadcast_to(np.array(p), ends.shape), ends)
        for c, x, y, f in zip(ids.tolist(), xs.tolist(), ys.tolist(), free.tolist(), strict=True):
            if f:
                out[c] = math.dist(p, (x, y))
        return out

    # ------------------------------------------------------------------ shortest paths

    def _other_links(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The links that are not vertex bits, as a CSR over compact ids (`_other_csr`)."""
        n, n_trail = self._n, len(self._trail_ref)
        ex_src: list[int] = []
        ex_dst: list[int] = []
        ex_w: list[float] = []
        for u, row in self._extra.items():
            for w, d in row.items():
                ex_src.append(self._compact(u))
                ex_dst.append(self._compact(w))
                ex_w.append(d)
        pi = self._pi
        return _other_csr(
            n,
            n_trail,
            self.memory.capsules,
            len(self._cap_a),
            self._cap_a.data,
            self._cap_b.data,
            self._cap_flag.data,
            self._cut_arrays(),
            pi.vx if pi is not None else np.zeros(0),
            pi.vy if pi is not None else np.zeros(0),
            np.array(ex_src, dtype=np.int64),
            np.array(ex_dst, dtype=np.int64),
            np.array(ex_w, dtype=np.float64),
        )

    def _compact(self, u: Any) -> int:
        """Compact id of a node of the graph (see `_other_csr`); -1 for others."""
        if isinstance(u, int | np.integer):
            u = int(u)
            if 0 <= u < self._n:
                return u
            if self._next_trail < u < 0:
                return self._n - 1 - u
            s = self._cut_slot(u)
            if s is not None:
                return self._n + len(self._trail_ref) + s
        return -1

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
        which a node's links are looked at differs). It runs over the link bits and a CSR of the
        other links made for the call (`_bidirectional`); nothing is added to the graph,
        except that, as with networkx, a start link's end that was not a node becomes one.

        Returns:
            ``(length, nodes)`` with ``nodes`` from `START` to `GOAL`, or ``(inf, [])``.
        """
        if not (start_links or direct is not None) or not (goal_links or direct is not None):
            return math.inf, []
        n = self._n
        for u in start_links:  # networkx's add_edge made them nodes, for good
            if not self.has_node(u):
                if isinstance(u, int | np.integer) and 0 <= u < n:
                    self._vflag[int(u)] |= _IN_GRAPH
                    self._n_in_graph += 1
                else:
                    self._ghosts.add(u)
        goal = [(u, w) for u, w in goal_links.items() if self.has_node(u)]
        dyn_counts, dyn_nbr, dyn_w = self._other_links()
        base = len(dyn_counts) - 1
        n_trail = len(self._trail_ref)
        ids = self._cut_id
        extra: dict[Any, int] = {}

        def ix(u: Any) -> int:  # `_compact`, inlined for the common ids, else an extra id
            if isinstance(u, int):
                if 0 <= u < n:
                    return u
                if -1 - n_trail < u < 0:
                    return n - 1 - u
            c = self._compact(u)
            if c >= 0:
                return c
            if u not in extra:
                extra[u] = base + len(extra)
            return extra[u]

        s_nodes = np.array([ix(u) for u in start_links], dtype=np.int64)
        s_w = np.array(list(start_links.values()), dtype=np.float64)
        g_nodes = np.array([ix(u) for u, _ in goal], dtype=np.int64)
        g_w = np.array([w for _, w in goal], dtype=np.float64)
        k = len(extra)
        s_idx, g_idx = base + k, base + k + 1
        pi = self._pi
        if self._bits and pi is not None:
            indptr, indices = pi.indptr, pi.indices
            entry_pair, lengths = pi.entry_pair, pi.lengths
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
            dyn_counts,
            dyn_nbr,
            dyn_w,
            s_nodes,
            s_w,
            g_nodes,
            g_w,
            math.nan if direct is None else float(direct),
            s_idx,
            g_idx,
            _dijkstra_scratch(g_idx + 1),
        )
        if path.size == 0:
            return math.inf, []
        back = {i: u for u, i in extra.items()}
        back[s_idx], back[g_idx] = START, GOAL

        def node(i: int) -> Any:
            if i < n:
                return i
            if i < n + n_trail:
                return n - 1 - i
            if i < base:
                return ids[i - n - n_trail]
            return back[i]

        return float(length), [node(i) for i in path.tolist()]

    # ------------------------------------------------------------------ sizes

    def nbytes(self) -> int:
        """Bytes held, counted: every container and array this graph owns, deeply (the memory,
        the terrain and its shared tables excluded). Walks the objects: for reports, not loops.
        """
        shared = {id(self.memory), id(self.terrain), id(self._pi), id(self._scalar)}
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
            if isinstance(obj.base, np.ndarray):
                stack.append(obj.base)
            elif obj.base is not None:  # a buffer numpy does not count (numba's, bytes, ...)
                total += obj.nbytes
        elif isinstance(obj, dict):
            stack.extend(obj.keys())
            stack.extend(obj.values())
        elif isinstance(obj, list | tuple | set | frozenset):
            stack.extend(obj)
        elif hasattr(obj, "__dict__") and not callable(obj):
            stack.append(vars(obj))
    return total


@njit
def _touch(i, stamp, st, to_s, to_g, seen, done, pred):  # pragma: no cover - compiled
    """Reset node ``i``'s search state unless this search (``stamp``) already did."""
    if st[i] != stamp:
        st[i] = stamp
        to_s[i] = np.inf
        to_g[i] = np.inf
        seen[0, i] = np.inf
        seen[1, i] = np.inf
        done[0, i] = False
        done[1, i] = False
        pred[0, i] = -1
        pred[1, i] = -1


# Per-node state of `_bidirectional`, shared by every link graph (no state between calls; see
# `_touch`): grown, never shrunk, so a search allocates nothing of the graph's size.
_DIJKSTRA: list[tuple[np.ndarray, ...]] = []


def _dijkstra_scratch(size: int) -> tuple[np.ndarray, ...]:
    """`_bidirectional`'s scratch with room for ``size`` nodes."""
    if not _DIJKSTRA or _DIJKSTRA[0][2].shape[0] < size:
        cap = max(size, 2 * _DIJKSTRA[0][2].shape[0] if _DIJKSTRA else 1024)
        gen = _DIJKSTRA[0][1] if _DIJKSTRA else np.zeros(1, dtype=np.int64)
        _DIJKSTRA[:] = [
            (
                np.zeros(cap, dtype=np.int64),  # stamps: 0 is never a search's
                gen,
                np.empty(cap),
                np.empty(cap),
                np.empty((2, cap)),
                np.empty((2, cap), dtype=np.bool_),
                np.empty((2, cap), dtype=np.int64),
            )
        ]
    return _DIJKSTRA[0]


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
    scratch,
):  # pragma: no cover - compiled
    """``networkx.bidirectional_dijkstra`` from ``s_idx`` to ``g_idx``, over compact ids.

    A node's links: for a vertex, its TPN row masked by ``bits``; then its row of the dicts'
    CSR; then START and GOAL when it is linked to them (``s_nodes``, ``g_nodes``); START's and
    GOAL's links are those lists (and ``direct`` between them unless NaN). The control flow is
    networkx's: alternate directions, a shared push counter breaking ties in the heaps, stop when
    a node is settled from both sides; the best meeting seen so far is the answer. Nodes from
    ``dyn_ptr.shape[0] - 1`` on have no CSR row (the extra ids, START and GOAL).

    ``scratch`` (`_dijkstra_scratch`, at least ``g_idx + 1`` long) holds the per-node state; a
    node's entries are reset when the search first reaches it (its stamp is not this call's),
    so a search costs what it visits, not the number of nodes (the terrain's vertices).

    Returns:
        ``(length, path)``: the path as compact ids from START to GOAL (empty: none).
    """
    st, gen, to_s, to_g, seen, done, pred = scratch
    stamp = gen[0] + 1
    gen[0] = stamp
    inf = np.inf
    n_rows = dyn_ptr.shape[0] - 1
    _touch(s_idx, stamp, st, to_s, to_g, seen, done, pred)
    _touch(g_idx, stamp, st, to_s, to_g, seen, done, pred)
    for q in range(s_nodes.shape[0]):
        _touch(s_nodes[q], stamp, st, to_s, to_g, seen, done, pred)
        to_s[s_nodes[q]] = s_w[q]
    for q in range(g_nodes.shape[0]):
        _touch(g_nodes[q], stamp, st, to_s, to_g, seen, done, pred)
        to_g[g_nodes[q]] = g_w[q]
    has_direct = not np.isnan(direct)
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
            row_lo = dyn_ptr[v] if v < n_rows else 0
            row_hi = dyn_ptr[v + 1] if v < n_rows else 0
            need = row_hi - row_lo + 2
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
            for e in range(row_lo, row_hi):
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
            _touch(w, stamp, st, to_s, to_g, seen, done, pred)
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
