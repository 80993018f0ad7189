"""The explorer's memory of the terrain: the paper's POT ("podaci o terenu", section 3).

One `TerrainMemory` per explorer. It remembers what the explorer has seen of the obstacles, as
chains of memory nodes (the paper's PNOD), and where it has looked, as capsules. The terrain is the
truth; the memory only ever holds true things that the explorer has seen.

What is remembered
==================

- **Vertex nodes** (OPNOD). The first time the explorer sees a terrain vertex (inside the view
  circle, on a free sight line) a vertex node is made for it. A vertex node is identified by its
  vertex index ``v`` (``0 <= v < n``, ``n`` the terrain's vertex count). It has a *previous* link
  (along the edge ``vertex_prev[v] -> v``) and a *next* link (along the edge ``v ->
  vertex_next[v]``); either may be empty.
- **Edge states**: *unexplored*, *partly explored*, *fully explored* (`EdgeState`).
- **Explored stretches** of the edges (**decided**, design page section 3): every partly explored
  edge ``e`` keeps a sorted interval set of the explored parts of ``t in [0, 1]``, ``t = 0`` at
  ``terrain.edges[e, 0]``, ``t = 1`` at ``terrain.edges[e, 1]`` (`colony.geometry.intervals`).
  What the explorer sees of an edge in one update (a *seen stretch*) is united in; stretches that
  touch are joined; a set equal to ``[0, 1]`` makes the edge fully explored and its record is
  dropped (the edge state table says it all).
- **Cut nodes** (PPNOD) are the ends of the stretches strictly inside ``(0, 1)``. A cut node's id
  is an int ``>= n``, never reused; it lives while its end of the stretch does not move. When a
  stretch grows, the end cut node disappears and a new one (a new id) appears further on; the
  path manager finds it on the same edge in the same direction (`cut_nodes_on_edge`,
  `CutNode.direction`, paper figure 16).
- **Links** follow from the stretches, so they are never stored: a stretch ``[lo, hi]`` links the
  node at ``lo`` (vertex node ``edges[e, 0]`` if ``lo == 0``, else a cut node) with the node at
  ``hi``. A vertex node's next link is the node at the far end of the stretch that starts at it on
  its outgoing edge; its previous link the node at the near end of the stretch that ends at it on
  its incoming edge. A cut node has exactly one link. Two vertex nodes are linked exactly when the
  edge between them is fully explored (the paper's step 6/7, "every edge whose two vertex nodes are
  linked is fully explored", read both ways).
- **Explored area**: the capsules of the explorer's path (`record_position`), as a growing
  ``(k, 5)`` array of rows ``(ax, ay, bx, by, r)``, plus the *open capsule* from the last turning
  point to the current position (**decided**: the stretch walked since the last velocity change
  has been looked at too; it is tested anew every time, since it grows).

The update (paper, "Ažuriranje PNOD-ova")
=========================================

The paper's steps, numbered as on the design page, and how they map to stretches:

1. Edges in the view circle come from the grid (only those not fully explored matter; see *Speed*).
2. Vertices in the circle are tested for visibility (free sight line, `Terrain.segments_free`)
   if they were never seen, or if they are *chain ends*. The paper's vertex node has two links to
   *vertex nodes* (OPNOD-OPNOD links; a cut node's link points at it, not back), so in the paper's
   sense a chain end is a vertex node with an adjacent edge that is not fully explored. That is
   the set tested here; it is what lets a stretch grow from a vertex whose edge already carries a
   cut node (figure 8, case 1).
3. A newly visible, never-seen vertex becomes a vertex node (its first-seen position is kept).
4. A new vertex node links to its ring neighbours' nodes that passed the visibility test in this
   update: the seen stretch is the whole edge ``[0, 1]``.
5. Visible chain ends that are **not tangent** w.r.t. the explorer: the boundary runs on out of
   view.
6. An edge whose two vertex nodes are linked is fully explored (the stretch ``[0, 1]``).
7. An edge in view, not fully explored, with one visible vertex of step 5 and its other vertex
   outside the circle: the seen stretch runs from that vertex to the circle crossing.
8. An edge in view, not fully explored, with no visible vertex, crossing the circle twice: the seen
   stretch runs between the two crossings.

Figure 8 (a partly explored edge) is then the union of the seen stretch with the stored ones:
cut nodes swallowed by the union vanish (the paper's "marked, deleted at the end"), a stretch end
outside the view that the union reaches becomes the far end of a joined stretch (the paper's
"substitute", "its link is linked to the visible vertex node"), and new ends inside ``(0, 1)`` are
the new cut nodes. See the tests named after figure 8 for each case.

The *changed* flag (`changed`, returned by `update`) is cleared at the start of each update and
set by a new vertex node, a new cut node, or an edge newly fully explored (the paper), and also
(**deviation**) when cut nodes vanish because two stretches were joined without a new node (the
paper's case 2 with two cut-node substitutes): the chains changed, so a path manager must know.

Deviations from the paper's text, and why
-----------------------------------------

- **Front edges of tangent vertices** (``tangent_front_edges=True``, the default). The paper's
  step 5 drops a visible chain end that is tangent w.r.t. the explorer. A tangent visible vertex
  has one edge facing the explorer (the explorer is strictly on its outer side) and one edge
  facing away; the paper's rule then never records the facing edge from that vertex, so an
  explorer sliding along an edge whose start vertex is in view and tangent (the normal case when
  walking along a polygon's side, figure 16) would remember nothing of it until the vertex leaves
  the circle, and a gap next to the vertex would stay unexplored for good. With the default, step
  7 applies per edge: the edge at a visible chain end is followed out to the circle when the
  explorer is strictly on the edge's outer side. For a non-tangent visible vertex both edges face
  the explorer, so this is exactly the paper's rule there; it only adds the facing edge of a
  tangent vertex. ``tangent_front_edges=False`` gives the paper's literal rule.
- **Two old visible chain ends** that are ring neighbours but were never visible in the same
  update are linked (the edge becomes fully explored) when both are visible; the paper links only
  *new* nodes (step 4), which would leave such an edge unlinked for ever.
- **Visibility of edges.** As in the paper, the crossings of the view circle are taken as seen
  (the paper's "taj presek je vidljiv entitetu"); only vertices are tested for a free sight line.
  So a stretch may have been partly hidden behind another obstacle: it is still true (it lies on
  the true edge, within the view radius), which is what the memory promises.

Speed
=====

`update` runs every step for every explorer, so it has a fast path (the default), and the full
update beside it (``fast_update=False``, and always for ``tangent_front_edges=False`` or an
infinite radius), which the fast one is tested against (`tests/explorer/test_memory_fast.py`, on
random terrains and walks: the same memory after every update).

*Full update.* A per-explorer byte per grid tile (*done*: every edge the tile lists is fully
explored) skips the finished tiles of the view circle's bounding square; the edges of the others
that are not fully explored and meet the closed disc go through steps 2-8 in plain Python over
per-terrain lists shared by all memories (numpy's per-call cost would dominate for a handful of
edges).

*Fast update* (issue 8: a step where nothing new can be in view must cost next to nothing).

- Step 1 from a shared lattice (`_NearEdges`, kept in the grid's memo, one per view radius):
  square cells of half the radius, each listing the edges within ``r`` of any point of it (a
  superset of what any view disc centred in the cell can meet), with what steps 2-8 read of
  each edge precomputed (its box, end points, direction, the neighbours of its ends). The memory
  keeps the list of its cell without the fully explored edges (`_rewindow`) while the explorer
  stays in the cell and no edge becomes fully explored. An explorer in a cell with none left (all
  round it is known, or there are no obstacles near) pays a few comparisons and returns: the
  open capsule's end is all that moves.
- Steps 2-8 only where an answer can change the memory (`_update_fast`): an edge whose box misses
  the disc's bounding square is dropped at once; a sight line is tested only for a never-seen
  vertex in the circle, for the ends of an edge wholly in the circle (linked when both are
  visible), or for the end of an edge facing the explorer whose stretch out to the circle is not
  remembered yet; each vertex once an update. The exact local test at the vertex comes first and
  shares its orientation with the edge's facing test; the grid test calls the compiled collision
  kernel directly. Crossings are computed only where a stretch needs them.

Neither path's cost depends on the terrain's size or on how much the memory holds: the cells are
a fixed size around the explorer, and what is looked up per edge is a table entry. Measured costs:
`benchmarks.memory_bench`; on the reference run (valley.toml, 50 foragers, 2,000 steps) the fast
update costs under half of the full one per call in the run (about a third replayed alone, where
the caches stay warm).

Queries (for the path manager)
==============================

Node ids are ints: a vertex node is its vertex index (below `TerrainMemory.n_vertices`), a cut
node an id at or above it (`is_cut_node`). `vertex_nodes`, `cut_node_ids`, `nodes`,
`node_position(s)`; `links`, `prev_link`, `next_link`, `cut_node` (edge, t, position, link,
direction of growth), `cut_nodes_on_edge`; `chain` (ring order, closed or not) and `chain_ends`,
`is_chain_end`; `edge_state`, `stretches`; `is_tangent` (a chain end is always tangent: the
paper's optimist), `crosses_known`; `covers_segment` / `SegmentCoverage` (link check 2);
`merge` and `snapshot` for sharing; `version` to notice any change.

Memory
======

Per explorer, terrain-sized tables are bytes only: ``uint8`` per vertex (seen) and per edge
(state), and, made only if the full update runs, per grid tile (done). Everything else grows with
what was seen: a dict per partly explored edge, a dict of live cut nodes, growing arrays of the
vertex nodes in creation order (with the index of the position they were first seen from), of
fully explored edges, and of capsules (``(k, 5)`` float64, 40 bytes a turning point), plus the
coverage records of asked segments (`forget_segment`, `clear_coverage`) and the fast update's
window (one cell's list). `nbytes` estimates the total. Terrain tables that the scalar update reads
as Python lists, and the fast update's cells, are built once per terrain and shared by every
memory.
"""

from __future__ import annotations

import math
import sys
from array import array
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from colony.geometry.capsule import points_in_capsules, segment_capsule_params
from colony.geometry.intervals import TOL, Pairs, covers, insert, union
from colony.geometry.primitives import _ERRBOUND_A, _TINY, orient2d_scalar
from colony.terrain.collision import kernel_tables
from colony.terrain.grid import TileType
from colony.terrain.kernels import FREE, UNSURE, free_kernel
from colony.terrain.tables import scalar_tables
from colony.terrain.tangent import tangent_mask

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = [
    "Chain",
    "CutNode",
    "EdgeState",
    "MemorySnapshot",
    "SegmentCoverage",
    "TerrainMemory",
    "build_view_cells",
]

# Crossing parameters are kept strictly inside (0, 1): 0 and 1 mean "at the vertex", which only a
# visible vertex may anchor.
_T_MIN = 1e-300
_T_MAX = float(np.nextafter(1.0, 0.0))
_FULL: Pairs = ((0.0, 1.0),)
# Up to this many sight lines are tested one by one (the terrain's scalar path is faster than its
# vectorised one for a few segments).
_SCALAR_SIGHT_LINES = 8
# The fast update's shared lattice of cells (`_NearEdges`) is made in blocks of this many cells
# squared.
_BLOCK_BITS = 3
_BLOCK = 1 << _BLOCK_BITS
_BLOCK_MASK = _BLOCK - 1
# Dead band of `crosses_known`, relative to the terrain's size.
_EPS_REL = 1e-9


class EdgeState(IntEnum):
    """State of an edge in one memory (the paper's edge table)."""

    UNEXPLORED = 0
    PARTLY = 1
    FULLY = 2


_UNEXPLORED = int(EdgeState.UNEXPLORED)
_PARTLY = int(EdgeState.PARTLY)
_FULLY = int(EdgeState.FULLY)


class CutNode(NamedTuple):
    """A cut node (PPNOD): one end of an explored stretch, strictly inside its edge.

    Attributes:
        id: The node id (``>= terrain.n_vertices``), stable for the node's lifetime.
        edge: The edge it lies on.
        t: Its parameter on the edge (0 at ``edges[edge, 0]``, 1 at ``edges[edge, 1]``).
        position: ``(2,)`` its point.
        link: The node at the other end of its stretch (vertex index or cut node id).
        direction: ``+1`` if the stretch grows from it towards ``t = 1``, ``-1`` towards ``t = 0``
            (away from its link: the direction of growth, paper figure 16).
        growth: ``(2,)`` unit vector of that direction in the plane.
    """

    id: int
    edge: int
    t: float
    position: np.ndarray
    link: int
    direction: int
    growth: np.ndarray


class Chain(NamedTuple):
    """A chain of linked memory nodes, in ring order (along the edges' direction).

    Attributes:
        nodes: The nodes from the back end to the front end (for a ring: starting anywhere).
        closed: True when the chain is a whole obstacle ring (no ends).
    """

    nodes: tuple[int, ...]
    closed: bool

    @property
    def ends(self) -> tuple[int, int] | None:
        """The two end nodes (equal for a lone node), or None for a closed ring."""
        return None if self.closed else (self.nodes[0], self.nodes[-1])


@dataclass(frozen=True)
class MemorySnapshot:
    """A canonical record of what a memory remembers, for comparisons (merge tests).

    Attributes:
        vertices: Sorted indices of the vertices that have vertex nodes.
        stretches: ``(edge, pairs)`` for every explored edge, sorted by edge; a fully explored edge
            has ``((0.0, 1.0),)``.
        capsules: The capsules, as a set of 5-tuples (the open capsule included).
    """

    vertices: tuple[int, ...]
    stretches: tuple[tuple[int, Pairs], ...]
    capsules: frozenset[tuple[float, ...]]


class _Grow:
    """A growing numpy array (amortised: grows by half), rows of a fixed trailing shape."""

    __slots__ = ("data", "size")

    def __init__(self, shape: tuple[int, ...], dtype: Any, capacity: int = 8) -> None:
        self.data = np.empty((capacity, *shape), dtype=dtype)
        self.size = 0

    def extend(self, rows: np.ndarray) -> None:
        rows = np.asarray(rows, dtype=self.data.dtype).reshape(-1, *self.data.shape[1:])
        need = self.size + len(rows)
        if need > len(self.data):
            cap = max(need, len(self.data) + len(self.data) // 2 + 8)
            grown = np.empty((cap, *self.data.shape[1:]), dtype=self.data.dtype)
            grown[: self.size] = self.data[: self.size]
            self.data = grown
        self.data[self.size : need] = rows
        self.size = need

    def view(self) -> np.ndarray:
        return self.data[: self.size]

    def copy(self) -> _Grow:
        other = _Grow.__new__(_Grow)
        other.data = self.data.copy()
        other.size = self.size
        return other


class SegmentCoverage:
    """Incremental test "does segment a-b lie in the explored area" (paper, link check 2).

    Keeps the covered stretches of the segment and how many of the memory's (closed) capsules were
    already tested, so that each later test only tests the capsules added since. The open capsule
    grows, so it is tested every time and never stored. A path manager may hold one per candidate
    link; `TerrainMemory.covers_segment` keeps them in a dict keyed by the segment.

    Attributes:
        a: ``(2,)`` segment start.
        b: ``(2,)`` segment end.
        covered: ``(k, 2)`` covered parameter intervals (by tested closed capsules).
        tested: Number of the memory's closed capsules already tested.
    """

    __slots__ = ("a", "b", "covered", "tested")

    def __init__(self, a: Any, b: Any) -> None:
        self.a = np.array(a, dtype=np.float64).reshape(2)
        self.b = np.array(b, dtype=np.float64).reshape(2)
        self.covered = np.zeros((0, 2), dtype=np.float64)
        self.tested = 0

    @property
    def complete(self) -> bool:
        """Whether the tested closed capsules already cover the whole segment."""
        return covers(self.covered)

    def update(self, capsules: np.ndarray, open_capsule: np.ndarray | None = None) -> bool:
        """Test the capsules not tested yet (and the open one); whether the segment is covered.

        Args:
            capsules: All the memory's closed capsules, ``(k, 5)``, append-only.
            open_capsule: The open capsule ``(5,)``, or None.

        Returns:
            Whether the segment lies wholly in the union of the capsules.
        """
        if self.tested < len(capsules):
            lo, hi = segment_capsule_params(self.a, self.b, capsules[self.tested :])
            keep = hi > lo  # a tangent (a single point) counts as none
            if keep.any():
                self.covered = union(self.covered, lo[keep], hi[keep])
            self.tested = len(capsules)
        if covers(self.covered):
            return True
        if open_capsule is None:
            return False
        lo, hi = segment_capsule_params(self.a, self.b, open_capsule.reshape(1, 5))
        return bool(hi[0] > lo[0]) and covers(union(self.covered, lo, hi))

    def nbytes(self) -> int:
        """Bytes held."""
        return sys.getsizeof(self) + self.a.nbytes + self.b.nbytes + self.covered.nbytes + 3 * 112


class TerrainMemory:
    """What one explorer knows of the terrain (the paper's POT); see the module docstring.

    Args:
        terrain: The terrain (the shared truth; the memory reads it through its grid).
        tangent_front_edges: Follow the edge facing the explorer at a visible tangent chain end
            (default, a deviation explained in the module docstring); False: the paper's
            literal step 5.
        fast_update: Take the fast path of `update` (default; module docstring, *Speed*).
            False: the full update every step, which remembers exactly the same (the fast
            path's reference in the tests). The paper's literal rule always takes the full one.

    Attributes:
        terrain: The terrain.
        changed: The paper's *changed* flag of the last `update`.
        version: Incremented whenever the remembered content changes (update or merge, and a
            turning point: a new closed capsule).
        parts_version: Incremented when the known obstacle parts change (nodes, stretches, edge
            states: an update or merge that changed something), not at a turning point: what
            the known-part tests cache keys on.
    """

    def __init__(
        self, terrain: Terrain, *, tangent_front_edges: bool = True, fast_update: bool = True
    ) -> None:
        self.terrain = terrain
        self.tangent_front_edges = bool(tangent_front_edges)
        # The fast update (see *Speed*) implements the default rule only; the paper's literal
        # step 5 (``tangent_front_edges=False``) always takes the full update.
        self._fast = bool(fast_update) and self.tangent_front_edges
        n = terrain.n_vertices
        self._n = n
        grid = terrain.grid
        self._grid = grid
        self._lists = scalar_tables(terrain)
        self._ncols = grid.ncols
        self._nrows = grid.nrows
        self._inv_tw = 1.0 / grid.tile_w
        self._inv_th = 1.0 / grid.tile_h
        self._eps = _EPS_REL * max(1.0, terrain.width, terrain.height)
        # Per-terrain byte tables (the only terrain-sized state): bytearrays for fast scalar
        # access, with numpy views over the same bytes for vectorised reads.
        self._seen = bytearray(n)
        self._estate = bytearray(n)
        # The full update's per-tile *done* bytes, made when it first runs (the fast update
        # needs none).
        self._done: bytearray | None = None
        # Grows with what was seen.
        self._stretch: dict[int, tuple[Pairs, tuple[tuple[int, int], ...]]] = {}
        self._cuts: dict[int, tuple[int, float, int]] = {}
        self._next_id = n
        # Compact growing arrays (stdlib array: fast appends, 4 or 8 bytes an item): the vertex
        # nodes in creation order, the index of the position each was first seen from, those
        # positions (x, y flattened), and the fully explored edges in order.
        self._node_order = array("i")
        self._node_from = array("i")
        self._from_pos = array("d")
        self._full_order = array("i")
        self._caps = _Grow((5,), np.float64)
        self._coverage: dict[tuple[float, float, float, float], SegmentCoverage | None] = {}
        # The fast update's window (`_rewindow`): the cell's box, the radius, the number of
        # fully explored edges when it was made, and its edge records.
        self._w: tuple[Any, ...] = (math.inf, -math.inf, math.inf, -math.inf, -1.0, -1, ())
        self._near: _NearEdges | None = None
        self._ktab = kernel_tables(terrain)
        # Path state.
        self._turn: tuple[float, float] | None = None
        self._pos: tuple[float, float] | None = None
        self._radius: float | None = None
        self._open_radius: float | None = None
        self.changed = False
        self.version = 0
        self.parts_version = 0

    # ================================================================== update (paper's steps)

    def update(self, position: Any, radius: float) -> bool:
        """One memory update from the explorer's position and view radius (paper's steps 1-8).

        Also moves the open capsule's end to ``position`` (the first call starts the path there).

        Args:
            position: ``(2,)`` the explorer's position.
            radius: The view radius R.

        Returns:
            The *changed* flag: a new vertex node, a new cut node, an edge newly fully explored
            (or cut nodes gone by a join).
        """
        px, py, r = float(position[0]), float(position[1]), float(radius)
        # The open capsule's end.
        if self._turn is None:
            self._turn = (px, py)
            self._open_radius = r
        elif self._open_radius is None or r < self._open_radius:
            self._open_radius = r
        self._pos = (px, py)
        self._radius = r
        self.changed = False
        if self._n == 0 or not r >= 0.0:
            return False
        if self._fast and r < math.inf:
            # Step 1 for the cell the explorer is in (see `_rewindow`).
            x0, x1, y0, y1, wr, n_full, edges = self._w
            if not (
                x0 <= px <= x1 and y0 <= py <= y1 and wr == r and n_full == len(self._full_order)
            ):
                edges = self._rewindow(px, py, r)
            if not edges:
                return False  # nothing but fully explored edges near: nothing to learn
            changed = self._update_fast(px, py, r, edges)
        else:
            # The tile range of the view circle's bounding square, widened by a hair so that
            # rounding never drops a tile the square touches.
            nc = self._ncols
            c0 = min(max(math.floor((px - r) * self._inv_tw - 1e-9), 0), nc - 1)
            c1 = min(max(math.floor((px + r) * self._inv_tw + 1e-9), 0), nc - 1)
            r0 = min(max(math.floor((py - r) * self._inv_th - 1e-9), 0), self._nrows - 1)
            r1 = min(max(math.floor((py + r) * self._inv_th + 1e-9), 0), self._nrows - 1)
            done = self._done_tiles()
            undone: list[int] = []
            for row in range(r0 * nc, r1 * nc + 1, nc):
                if 0 in done[row + c0 : row + c1 + 1]:
                    undone.extend(t for t in range(row + c0, row + c1 + 1) if not done[t])
            if not undone:
                return False
            changed = self._update_slow(px, py, r, undone)
        if changed:
            self.changed = True
            self.version += 1
            self.parts_version += 1
        return changed

    def _rewindow(self, px: float, py: float, r: float) -> tuple[tuple[Any, ...], ...]:
        """Step 1 of the fast update: the edges near the explorer that are not fully explored.

        The records of the shared cell of ``(px, py)`` (`_NearEdges`: every edge that a view
        circle of radius ``r`` centred in the cell can meet), without the fully explored ones
        (only those can still teach something, paper section 3); kept (`_w`) while the explorer
        stays in the cell, the radius stays and no edge becomes fully explored.
        """
        near = self._near
        if near is None or near.r != r:
            near = self._near = _near_edges(self.terrain, r)
        x0, x1, y0, y1, recs = near.cell(px, py)
        estate = self._estate
        edges = tuple([rec for rec in recs if estate[rec[4]] != _FULLY])
        self._w = (x0, x1, y0, y1, r, len(self._full_order), edges)
        return edges

    def _update_fast(
        self, px: float, py: float, r: float, win: tuple[tuple[Any, ...], ...]
    ) -> bool:
        """Steps 2-8 of the update (paper section 3, "Ažuriranje PNOD-ova") over a window's
        edges, testing only what can change the memory.

        The same memory as `_update_slow` (the full update: a property test checks it), with
        less work. A sight line (step 2) is tested only where its answer matters: a never-seen
        vertex in the circle (it may become a vertex node), both ends of an edge wholly in the
        circle (linked when both are visible; the second only if the first is, or if it was never
        seen), and the one end in the circle of an edge that faces the explorer when the stretch
        from it to the circle is not remembered yet (step 7). The full update tests more
        vertices, but their answers cannot change what it stores. Each vertex is tested at most
        once an update, and the crossings of the circle are only computed where a stretch needs
        them. Edges are united in increasing index order, as the full update does, so new cut
        nodes get the same ids.
        """
        rr = r * r
        seen, stretch = self._seen, self._stretch
        vis: dict[int, bool] = {}
        new_nodes: list[int] = []
        changed = False
        # The disc's bounding square, grown by a margin far above rounding: an edge whose
        # bounding box misses it is farther than r, so the exact test below would drop it too.
        grow = r + self._near.margin  # type: ignore[union-attr]
        xl, xr, yl, yr = px - grow, px + grow, py - grow, py + grow
        for rec in win:
            if rec[0] > xr or rec[1] < xl or rec[2] > yr or rec[3] < yl:
                continue
            _, _, _, _, e, b, ax, ay, bx, by, dx, dy, qa, ends = rec
            fx, fy = ax - px, ay - py
            qb = fx * dx + fy * dy
            # Closest point of the edge to the explorer: is the edge in the closed disc?
            s = -qb / qa
            s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
            cx, cy = fx + s * dx, fy + s * dy
            if cx * cx + cy * cy > rr:
                continue
            fa = fx * fx + fy * fy
            gx, gy = bx - px, by - py
            a_in = fa <= rr
            b_in = gx * gx + gy * gy <= rr
            if a_in or b_in:
                # The sign of orient(a, b, p) (`orient2d_scalar`'s filter written out): whether
                # the edge faces the explorer (< 0), and half of both end vertices' local tests.
                left, right = fx * gy, fy * gx
                det, bound = left - right, _ERRBOUND_A * (abs(left) + abs(right))
                if bound >= _TINY and (det > bound or -det > bound):
                    o_ab = 1 if det > 0.0 else -1
                else:
                    o_ab = orient2d_scalar(ax, ay, bx, by, px, py)
            else:
                o_ab = 0
            if a_in and b_in:
                # Steps 3, 4 and 6: new nodes; the edge is linked when both ends are visible.
                a_vis = vis.get(e)
                if a_vis is None:
                    a_vis = vis[e] = self._sees_start(px, py, ax, ay, fx, fy, o_ab, ends)
                    if a_vis and not seen[e]:
                        new_nodes.append(e)
                if a_vis or not seen[b]:
                    b_vis = vis.get(b)
                    if b_vis is None:
                        b_vis = vis[b] = self._sees_end(px, py, bx, by, gx, gy, o_ab, ends)
                        if b_vis and not seen[b]:
                            new_nodes.append(b)
                    if a_vis and b_vis and self._unite(e, 0.0, 1.0):
                        changed = True
                continue
            if a_in or b_in:
                # Steps 3, 5 and 7: the one end in the circle (v), a node if never seen and
                # visible; the stretch from it out to the circle when the edge faces the explorer.
                v = e if a_in else b
                v_vis = vis.get(v)
                if v_vis is None and not seen[v]:
                    if a_in:
                        v_vis = self._sees_start(px, py, ax, ay, fx, fy, o_ab, ends)
                    else:
                        v_vis = self._sees_end(px, py, bx, by, gx, gy, o_ab, ends)
                    vis[v] = v_vis
                    if v_vis:
                        new_nodes.append(v)
                if (v_vis is not None and not v_vis) or o_ab >= 0:
                    continue
                # The crossing of the edge's line with the circle, stable roots (citardauq).
                qc = fa - rr
                disc = qb * qb - qa * qc
                root = math.sqrt(disc) if disc > 0.0 else 0.0
                q = -(qb + math.copysign(root, qb))
                r1_ = q / qa
                r2_ = qc / q if q != 0.0 else 0.0
                if a_in:
                    lo, hi = 0.0, min(max(max(r1_, r2_), _T_MIN), _T_MAX)
                else:
                    lo, hi = min(max(min(r1_, r2_), _T_MIN), _T_MAX), 1.0
                if not hi - lo > TOL:
                    continue  # a vertex on the circle: nothing seen along the edge
                if e in stretch and _pairs_cover(stretch[e][0], lo, hi):
                    continue  # remembered already: the sight line cannot change anything
                if v_vis is None:
                    if a_in:
                        v_vis = self._sees_start(px, py, ax, ay, fx, fy, o_ab, ends)
                    else:
                        v_vis = self._sees_end(px, py, bx, by, gx, gy, o_ab, ends)
                    vis[v] = v_vis
                    if not v_vis:
                        continue
            else:
                # Step 8: no vertex in view, the stretch between the two crossings (as above).
                qc = fa - rr
                disc = qb * qb - qa * qc
                root = math.sqrt(disc) if disc > 0.0 else 0.0
                q = -(qb + math.copysign(root, qb))
                r1_ = q / qa
                r2_ = qc / q if q != 0.0 else 0.0
                lo = min(max(min(r1_, r2_), _T_MIN), _T_MAX)
                hi = min(max(max(r1_, r2_), _T_MIN), _T_MAX)
                if not hi - lo > TOL:
                    continue  # a tangent: nothing seen along the edge
            if self._unite(e, lo, hi):
                changed = True
        if new_nodes:
            new_nodes.sort()
            self._add_nodes(new_nodes, (px, py))
            changed = True
        return changed

    def _sees_start(
        self, px: float, py: float, x: float, y: float, ux: float, uy: float, o_ab: int, ends
    ) -> bool:
        """Step 2's sight-line test of an edge's start vertex a: the exact local test, then the
        grid (the answers of `_visible`).

        The local test: the sight line enters the obstacle at the vertex when the explorer is
        strictly left of both of its edges (a convex vertex) or of one (a reflex one). The
        outgoing edge is the record's own (``o_ab``, the sign of ``orient(a, b, p)``), the
        incoming one from ``ends`` (`_NearEdges`); ``(ux, uy) = a - p``.
        """
        pax, pay, convex = ends[0], ends[1], ends[2]
        if convex if o_ab > 0 else not convex:
            # Left of the outgoing edge and convex, or not left of it and reflex: the
            # incoming edge decides (orient(prev, a, p) > 0, the filter written out).
            wx, wy = pax - px, pay - py
            left, right = wx * uy, wy * ux
            det, bound = left - right, _ERRBOUND_A * (abs(left) + abs(right))
            if bound >= _TINY and (det > bound or -det > bound):
                left_in = det > 0.0
            else:
                left_in = orient2d_scalar(pax, pay, x, y, px, py) > 0
            if left_in:
                return False
        elif not convex:
            return False  # reflex, left of its outgoing edge
        return self._free_to(px, py, x, y)

    def _sees_end(
        self, px: float, py: float, x: float, y: float, ux: float, uy: float, o_ab: int, ends
    ) -> bool:
        """`_sees_start` for an edge's end vertex b: its incoming edge is the record's own, its
        outgoing one from ``ends``; ``(ux, uy) = b - p``."""
        nbx, nby, convex = ends[3], ends[4], ends[5]
        if convex if o_ab > 0 else not convex:
            wx, wy = nbx - px, nby - py
            left, right = ux * wy, uy * wx
            det, bound = left - right, _ERRBOUND_A * (abs(left) + abs(right))
            if bound >= _TINY and (det > bound or -det > bound):
                left_out = det > 0.0
            else:
                left_out = orient2d_scalar(x, y, nbx, nby, px, py) > 0
            if left_out:
                return False
        elif not convex:
            return False
        return self._free_to(px, py, x, y)

    def _free_to(self, px: float, py: float, x: float, y: float) -> bool:
        """Whether the sight line from the explorer to a vertex is free: the compiled collision
        kernel called directly (`Terrain.is_free` where it is unsure)."""
        code = free_kernel(px, py, x, y, self._ktab)
        if code == UNSURE:
            return self.terrain.is_free((px, py), (x, y))
        return code == FREE

    def _done_tiles(self) -> bytearray:
        """The full update's byte per grid tile: 1 when every edge it lists is fully explored
        (tiles without edges start so), made on first use."""
        if self._done is None:
            grid = self._grid
            tiles = (grid.tile_type != TileType.CROSSED).astype(np.uint8)
            self._done = bytearray(tiles.tobytes())
        return self._done

    def _update_slow(self, px: float, py: float, r: float, undone: list[int]) -> bool:
        """Steps 1-8 on the tiles of the view square that are not done (pure Python: few items).

        The full update: every step on every edge in view, as the module docstring lists them.
        The paper's literal rule (``tangent_front_edges=False``) runs it, and it is the reference
        the fast update (`_update_fast`) is tested against.
        """
        lists = self._lists
        offsets, tile_edges = lists.offsets, lists.tile_edges
        estate, done = self._estate, self._done_tiles()
        # Step 1: the edges of those tiles that are not fully explored; a tile left with none is
        # done from now on.
        cand: set[int] = set()
        for t in undone:
            k0, k1 = offsets[t], offsets[t + 1]
            open_here = False
            for k in range(k0, k1):
                e = tile_edges[k]
                if estate[e] != 2:
                    open_here = True
                    cand.add(e)
            if not open_here:
                done[t] = 1
        if not cand:
            return False
        vx, vy, nxt = lists.vx, lists.vy, lists.nxt
        rr = r * r
        seen = self._seen
        stretch = self._stretch
        strict = not self.tangent_front_edges
        # Per edge in view: (e, a, b, a_in, b_in, t0, t1, front).
        view: list[tuple[int, int, int, bool, bool, float, float, bool]] = []
        want: set[int] = set()
        for e in sorted(cand):
            b = nxt[e]
            ax, ay, bx, by = vx[e], vy[e], vx[b], vy[b]
            dx, dy = bx - ax, by - ay
            fx, fy = ax - px, ay - py
            qa = dx * dx + dy * dy
            if qa == 0.0:
                continue  # a repeated vertex: no edge to see
            qb = fx * dx + fy * dy
            fa = fx * fx + fy * fy
            # Closest point of the edge to the explorer: is the edge in the closed disc?
            s = -qb / qa
            s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
            cx, cy = fx + s * dx, fy + s * dy
            if cx * cx + cy * cy > rr:
                continue
            gx, gy = bx - px, by - py
            a_in = fa <= rr
            b_in = gx * gx + gy * gy <= rr
            # Crossings of the line with the circle, stable roots (citardauq).
            qc = fa - rr
            disc = qb * qb - qa * qc
            root = math.sqrt(disc) if disc > 0.0 else 0.0
            q = -(qb + math.copysign(root, qb))
            r1_ = q / qa
            r2_ = qc / q if q != 0.0 else 0.0
            t0 = min(max(min(r1_, r2_), _T_MIN), _T_MAX)
            t1 = min(max(max(r1_, r2_), _T_MIN), _T_MAX)
            front = orient2d_scalar(ax, ay, bx, by, px, py) < 0
            view.append((e, e, b, a_in, b_in, t0, t1, front))
            # Step 2: which vertices in the circle need the sight-line test. A never-seen one
            # always; a seen one (a chain end in the paper's sense, since this edge is not fully
            # explored) only when the test could change something.
            if a_in and not seen[e]:
                want.add(e)
            if b_in and not seen[b]:
                want.add(b)
            if a_in and b_in:
                want.add(e)  # both may be visible: the edge would be linked (steps 4, 6)
                want.add(b)
            elif a_in or b_in:
                pairs = stretch[e][0] if e in stretch else ()
                if a_in and (strict or front) and not _pairs_cover(pairs, 0.0, t1):
                    want.add(e)
                elif b_in and (strict or front) and not _pairs_cover(pairs, t0, 1.0):
                    want.add(b)
        if not view:
            return False
        visible = self._visible(px, py, want) if want else set()
        tangent: dict[int, bool] = {}
        if strict and visible:
            vis = sorted(visible)
            mask = tangent_mask(self.terrain, np.tile([px, py], (len(vis), 1)), np.array(vis))
            tangent = dict(zip(vis, mask.tolist(), strict=True))

        # Step 3: new vertex nodes.
        changed = False
        new_nodes = sorted(v for v in visible if not seen[v])
        if new_nodes:
            self._add_nodes(new_nodes, (px, py))
            changed = True

        # Steps 4-8 as seen stretches, united with what the edge already has (figure 8).
        for e, a, b, a_in, b_in, t0, t1, front in view:
            a_vis = a in visible
            b_vis = b in visible
            if a_vis and b_vis:
                lo, hi = 0.0, 1.0  # steps 4 and 6: the two vertex nodes are linked
            elif a_vis and not b_in:  # steps 5 and 7, from vertex a out to the circle
                if not (not tangent[a] if strict else front):
                    continue
                lo, hi = 0.0, t1
            elif b_vis and not a_in:  # steps 5 and 7, from vertex b
                if not (not tangent[b] if strict else front):
                    continue
                lo, hi = t0, 1.0
            elif not (a_in or b_in):  # step 8: no vertex in view, two crossings
                lo, hi = t0, t1
            else:
                continue
            if not hi - lo > TOL:
                continue  # a tangent or a vertex on the circle: nothing seen along the edge
            if self._unite(e, lo, hi):
                changed = True
        return changed

    def _visible(self, px: float, py: float, want: set[int]) -> set[int]:
        """Step 2's sight-line test for the given vertices (exact local test, then the grid).

        The sight line enters the obstacle at the vertex itself when its direction towards the
        explorer points strictly into the interior angle there (the collision query's vertex rule,
        exact signs), so it cannot be free; only the others go to `Terrain.segments_free`.
        """
        lists = self._lists
        vx, vy, nxt, prv, convex = lists.vx, lists.vy, lists.nxt, lists.prv, lists.convex
        rest: list[int] = []
        for v in want:
            x, y = vx[v], vy[v]
            n_, p_ = nxt[v], prv[v]
            left_out = orient2d_scalar(x, y, vx[n_], vy[n_], px, py) > 0
            left_in = orient2d_scalar(vx[p_], vy[p_], x, y, px, py) > 0
            if not ((left_out and left_in) if convex[v] else (left_out or left_in)):
                rest.append(v)
        if not rest:
            return set()
        if len(rest) <= _SCALAR_SIGHT_LINES:
            is_free = self.terrain.is_free
            return {v for v in rest if is_free((px, py), (vx[v], vy[v]))}
        verts = np.array(rest, dtype=np.int64)
        free = self.terrain.segments_free(
            np.tile([px, py], (len(rest), 1)), self.terrain.vertices[verts]
        )
        return {v for v, f in zip(rest, free.tolist(), strict=True) if f}

    def _add_nodes(self, vertices: list[int], p: Any) -> None:
        """Step 3: make vertex nodes, remembering the position they were first seen from."""
        seen = self._seen
        for v in vertices:
            seen[v] = 1
        self._from_pos.extend((float(p[0]), float(p[1])))
        self._node_order.extend(vertices)
        self._node_from.extend([len(self._from_pos) // 2 - 1] * len(vertices))

    def _unite(self, e: int, lo: float, hi: float) -> int:
        """Unite the seen stretch ``[lo, hi]`` into edge ``e`` (figure 8 as an interval union).

        Returns:
            0 if nothing changed, 1 if the stretches changed, 2 if the edge became fully explored.
        """
        if self._estate[e] == _FULLY:
            return 0
        rec = self._stretch.get(e)
        if rec is None:
            return self._store(e, rec, ((lo, hi),))
        old_pairs: Pairs = rec[0]
        if len(old_pairs) == 1:
            # `insert` written out for the usual single stretch (the same pairs).
            a, b = pair = old_pairs[0]
            if b < lo - TOL:
                new_pairs: Pairs = (pair, (lo, hi))
            elif a > hi + TOL:
                new_pairs = ((lo, hi), pair)
            elif a <= lo and hi <= b:
                return 0
            else:
                new_pairs = ((a if a < lo else lo, b if b > hi else hi),)
        else:
            new_pairs = insert(old_pairs, lo, hi)
            if new_pairs == old_pairs:
                return 0
        return self._store(e, rec, new_pairs)

    def _store(self, e: int, rec, new_pairs: Pairs) -> int:
        """Store an edge's new stretches, keeping the ids of the cut nodes whose end survived."""
        cuts = self._cuts
        old_ids: dict[float, int] = {}
        if rec is not None:
            for (a, b), (ia, ib) in zip(rec[0], rec[1], strict=True):
                if ia >= 0:
                    old_ids[a] = ia
                if ib >= 0:
                    old_ids[b] = ib
        if new_pairs == _FULL:
            for cid in old_ids.values():
                del cuts[cid]
            self._stretch.pop(e, None)
            self._estate[e] = _FULLY
            self._full_order.append(e)
            return 2
        # The new ends strictly inside the edge keep the id of an old cut node at the same t
        # (growing the same way), else get new ids; the old ones left over vanish.
        ids: list[tuple[int, int]] = []
        next_id = self._next_id
        for a, b in new_pairs:
            if a == 0.0 or a == 1.0:
                ia = -1
            else:
                ia = old_ids.pop(a, -1)
                if ia < 0 or cuts[ia][2] != -1:
                    if ia >= 0:
                        del cuts[ia]
                    ia = next_id
                    next_id += 1
                    cuts[ia] = (e, a, -1)
            if b == 0.0 or b == 1.0:
                ib = -1
            else:
                ib = old_ids.pop(b, -1)
                if ib < 0 or cuts[ib][2] != 1:
                    if ib >= 0:
                        del cuts[ib]
                    ib = next_id
                    next_id += 1
                    cuts[ib] = (e, b, 1)
            ids.append((ia, ib))
        self._next_id = next_id
        for cid in old_ids.values():
            del cuts[cid]
        self._stretch[e] = (new_pairs, tuple(ids))
        self._estate[e] = _PARTLY
        return 1

    # ================================================================== explored area

    def record_position(self, position: Any, radius: float | None = None) -> None:
        """A turning point of the path: the velocity changes at ``position`` (paper, figure 10).

        Closes the open capsule from the previous turning point to ``position`` (radius: the
        smallest view radius passed to `update` since that turning point, or ``radius``), and
        starts a new open capsule there. A closed capsule equal to one already logged is not
        logged again (the explored area is their union; `version` still moves on). The first
        call (or first `update`) starts the path.

        Args:
            position: ``(2,)`` the turning point (normally the position of the last `update`).
            radius: View radius; default: as described above.
        """
        px, py = float(position[0]), float(position[1])
        r = self._open_radius if radius is None else float(radius)
        if r is None:
            r = self._radius
        if self._turn is not None and (px, py) != self._turn:
            if r is None:
                raise ValueError("record_position: no view radius known yet; pass radius")
            row = (*self._turn, px, py, r)
            # A capsule already logged (a forager shuttling the same planned legs makes the same
            # capsules again and again) is logged once: the explored area is their union, and
            # the log grew by 40 bytes per repeat for ever (issue 21 item 7).
            if not _logged(self._caps.view(), row):
                self._caps.extend(np.array([row]))
            self.version += 1
        self._turn = (px, py)
        self._pos = (px, py)
        self._open_radius = self._radius if radius is None else float(radius)

    @property
    def capsules(self) -> np.ndarray:
        """``(k, 5)`` the distinct closed capsules ``(ax, ay, bx, by, r)``, in the order first
        closed (read-only view)."""
        v = self._caps.view()
        v.setflags(write=False)
        return v

    @property
    def open_capsule(self) -> np.ndarray | None:
        """``(5,)`` the capsule from the last turning point to the current position, or None."""
        if self._turn is None or self._pos is None or self._open_radius is None:
            return None
        return np.array([*self._turn, *self._pos, self._open_radius])

    def all_capsules(self) -> np.ndarray:
        """``(k, 5)`` the closed capsules and the open one (the whole explored area)."""
        oc = self.open_capsule
        caps = self._caps.view()
        return caps.copy() if oc is None else np.concatenate([caps, oc[None, :]])

    @property
    def position(self) -> np.ndarray | None:
        """The position of the last `update` (or turning point), or None."""
        return None if self._pos is None else np.array(self._pos)

    def covers_points(self, points: Any) -> np.ndarray:
        """Whether each point lies in the explored area (the union of the capsules)."""
        return points_in_capsules(points, self.all_capsules())

    def covers_segment(self, a: Any, b: Any) -> bool:
        """Whether segment a-b lies wholly in the explored area (paper, link check 2).

        Incremental per asked segment: the covered stretches and the number of capsules tested are
        kept (`SegmentCoverage`), so a later ask tests only capsules added since, and the open
        capsule. Once covered, a segment stays covered (the area only grows) and only that fact is
        kept. `forget_segment` drops the record.
        """
        key = (float(a[0]), float(a[1]), float(b[0]), float(b[1]))
        rec = self._coverage.get(key, False)
        if rec is None:
            return True
        if rec is False:
            rec = SegmentCoverage(key[:2], key[2:])
        done = rec.update(self._caps.view(), self.open_capsule)
        self._coverage[key] = None if rec.complete else rec
        return done

    def forget_segment(self, a: Any, b: Any) -> None:
        """Drop the coverage record of one segment (see `covers_segment`)."""
        self._coverage.pop((float(a[0]), float(a[1]), float(b[0]), float(b[1])), None)

    def clear_coverage(self) -> None:
        """Drop every coverage record."""
        self._coverage.clear()

    # ================================================================== nodes and links

    @property
    def n_vertices(self) -> int:
        """The terrain's vertex count: vertex node ids are below it, cut node ids at or above."""
        return self._n

    def is_cut_node(self, node: int) -> bool:
        """Whether ``node`` is a cut node id (it may no longer exist; see `has_node`)."""
        return node >= self._n

    def has_node(self, node: int) -> bool:
        """Whether the node exists now (a seen vertex, or a live cut node)."""
        if node < 0:
            return False
        if node < self._n:
            return bool(self._seen[node])
        return node in self._cuts

    def has_vertex_node(self, vertex: int) -> bool:
        """Whether the vertex has been seen (has a vertex node)."""
        return bool(self._seen[vertex])

    def vertex_nodes(self) -> np.ndarray:
        """Sorted vertex indices of all vertex nodes."""
        return np.sort(np.array(self._node_order, dtype=np.int64))

    def cut_node_ids(self) -> np.ndarray:
        """Sorted ids of the live cut nodes."""
        return np.array(sorted(self._cuts), dtype=np.int64)

    def nodes(self) -> np.ndarray:
        """All node ids (vertex nodes, then cut nodes), sorted."""
        return np.concatenate([self.vertex_nodes(), self.cut_node_ids()])

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self._node_order) + len(self._cuts)

    def node_position(self, node: int) -> np.ndarray:
        """``(2,)`` position of a node."""
        if node < self._n:
            return self.terrain.vertices[node].copy()
        e, t, _ = self._cuts[node]
        s = self.terrain.edge_segments[e]
        return s[0] + t * (s[1] - s[0])

    def node_positions(self, nodes: Any) -> np.ndarray:
        """``(k, 2)`` positions of many nodes."""
        nodes = [int(x) for x in np.asarray(nodes).reshape(-1)]
        if not nodes:
            return np.zeros((0, 2))
        return np.stack([self.node_position(x) for x in nodes])

    def first_seen_from(self, vertex: int) -> np.ndarray:
        """``(2,)`` the explorer position from which the vertex was first seen."""
        if not self._seen[vertex]:
            raise KeyError(f"vertex {vertex} has no vertex node")
        k = self._node_from[self._node_order.index(vertex)]
        return np.array(self._from_pos[2 * k : 2 * k + 2])

    def cut_node(self, node: int) -> CutNode:
        """The record of a live cut node (KeyError if it no longer exists)."""
        e, t, side = self._cuts[node]
        s = self.terrain.edge_segments[e]
        d = s[1] - s[0]
        growth = side * d / float(np.hypot(d[0], d[1]))
        return CutNode(int(node), e, t, s[0] + t * d, self._cut_link(node), side, growth)

    def cut_nodes_on_edge(self, edge: int) -> list[CutNode]:
        """The live cut nodes of an edge, by increasing ``t``."""
        rec = self._stretch.get(int(edge))
        if rec is None:
            return []
        return [self.cut_node(c) for pair in rec[1] for c in pair if c >= 0]

    def _cut_link(self, node: int) -> int:
        e, t, side = self._cuts[node]
        pairs, ids = self._stretch[e]
        for (a, b), (ia, ib) in zip(pairs, ids, strict=True):
            if side > 0 and b == t:
                return int(self.terrain.edges[e, 0]) if a == 0.0 else ia
            if side < 0 and a == t:
                return int(self.terrain.edges[e, 1]) if b == 1.0 else ib
        raise AssertionError("cut node not found on its edge")  # pragma: no cover

    def next_link(self, vertex: int) -> int | None:
        """The next link of a vertex node (along the edge ``vertex -> vertex_next``), or None."""
        if not self._seen[vertex]:
            return None
        e = vertex
        if self._estate[e] == _FULLY:
            return int(self.terrain.vertex_next[vertex])
        rec = self._stretch.get(e)
        if rec is not None and rec[0][0][0] == 0.0:
            return rec[1][0][1]
        return None

    def prev_link(self, vertex: int) -> int | None:
        """The previous link of a vertex node (along ``vertex_prev -> vertex``), or None."""
        if not self._seen[vertex]:
            return None
        e = int(self.terrain.vertex_prev[vertex])
        if self._estate[e] == _FULLY:
            return e
        rec = self._stretch.get(e)
        if rec is not None and rec[0][-1][1] == 1.0:
            return rec[1][-1][0]
        return None

    def links(self, node: int) -> tuple[int, ...]:
        """The links of a node: a vertex node's (previous, next) that exist; a cut node's one."""
        if node >= self._n:
            return (self._cut_link(node),)
        return tuple(x for x in (self.prev_link(node), self.next_link(node)) if x is not None)

    def is_chain_end(self, node: int) -> bool:
        """Whether the node ends its chain: fewer than two links (every cut node does)."""
        if node >= self._n or not self._seen[node]:
            return True
        # `next_link` and `prev_link` written out: the planner asks this of many vertex nodes.
        estate, stretch = self._estate, self._stretch
        if estate[node] != _FULLY:
            rec = stretch.get(node)
            if rec is None or rec[0][0][0] != 0.0:
                return True
        e = self._lists.prv[node]
        if estate[e] != _FULLY:
            rec = stretch.get(e)
            if rec is None or rec[0][-1][1] != 1.0:
                return True
        return False

    def _forward(self, node: int) -> int | None:
        if node < self._n:
            return self.next_link(node)
        return self._cut_link(node) if self._cuts[node][2] < 0 else None

    def _backward(self, node: int) -> int | None:
        if node < self._n:
            return self.prev_link(node)
        return self._cut_link(node) if self._cuts[node][2] > 0 else None

    def chain(self, node: int) -> Chain:
        """The chain through a node, in ring order, and whether it is a closed ring."""
        if not self.has_node(node):
            raise KeyError(f"no node {node}")
        back = node
        while True:
            prev = self._backward(back)
            if prev is None:
                break
            if prev == node:
                ring = [node]
                nxt = self._forward(node)
                while nxt != node:
                    ring.append(nxt)
                    nxt = self._forward(nxt)
                return Chain(tuple(ring), True)
            back = prev
        out = [back]
        nxt = self._forward(back)
        while nxt is not None:
            out.append(nxt)
            nxt = self._forward(nxt)
        return Chain(tuple(out), False)

    def chain_ends(self, node: int) -> tuple[int, int] | None:
        """The two ends of the node's chain, or None when it is a closed ring."""
        return self.chain(node).ends

    # ================================================================== edges

    def edge_state(self, edge: int) -> EdgeState:
        """The state of an edge in this memory."""
        return EdgeState(int(self._estate[edge]))

    @property
    def edge_states(self) -> np.ndarray:
        """``(n,)`` uint8 `EdgeState` per edge (read-only view)."""
        v = np.frombuffer(bytes(self._estate), dtype=np.uint8)
        return v

    def stretches(self, edge: int) -> np.ndarray:
        """``(k, 2)`` the explored stretches of an edge in ``t``, sorted (``[[0, 1]]`` if full)."""
        if self._estate[edge] == _FULLY:
            return np.array([[0.0, 1.0]])
        rec = self._stretch.get(int(edge))
        return np.array(rec[0] if rec else (), dtype=np.float64).reshape(-1, 2)

    @property
    def n_fully_explored(self) -> int:
        """How many edges are fully explored."""
        return len(self._full_order)

    @property
    def n_partly_explored(self) -> int:
        """How many edges are partly explored."""
        return len(self._stretch)

    def fully_explored_edges(self) -> np.ndarray:
        """Sorted fully explored edges."""
        return np.sort(np.array(self._full_order, dtype=np.int64))

    def partly_explored_edges(self) -> np.ndarray:
        """Sorted partly explored edges."""
        return np.array(sorted(self._stretch), dtype=np.int64)

    def known_edges(self) -> np.ndarray:
        """Sorted edges with any explored stretch."""
        return np.union1d(self.fully_explored_edges(), self.partly_explored_edges())

    def _pairs_of(self, e: int) -> Pairs:
        if self._estate[e] == _FULLY:
            return _FULL
        rec = self._stretch.get(e)
        return rec[0] if rec else ()

    # ================================================================== queries for planning

    def is_tangent(self, node: int, point: Any) -> bool:
        """Whether a node counts as tangent w.r.t. ``point`` (paper, "KNOD" linking).

        A vertex node with both links: the terrain's tangent test of its vertex (both of its edges
        are known there, so their directions are). A chain end (a vertex node with fewer than two
        links, or any cut node) is always tangent: "in the explorer's head a chain end is tangent
        to anything", the optimist hoping for a straight way past the end of what it has seen.
        """
        if node >= self._n or self.is_chain_end(node):
            return True
        pt = np.asarray(point, dtype=np.float64).reshape(1, 2)
        return bool(tangent_mask(self.terrain, pt, np.array([node]))[0])

    def crosses_known(self, a: Any, b: Any) -> bool:
        """Whether segment a-b crosses a known obstacle part (a fully explored edge or a stretch).

        Each known stretch is taken as the piece of its edge between its end points (a vertex, or
        a cut node's point), the obstacle on its left. With "on" meaning within a small distance
        ``eps`` (``1e-9`` of the terrain's size; cut nodes are computed points, a hair off their
        edge's line, and the path manager asks about segments between nodes):

        - running along a stretch (both its ends on the line of a-b) does not count;
        - a proper crossing (a-b and the stretch cross at one point inside both) counts;
        - a-b touching a stretch at a point inside it, or at a cut-node end (the true edge runs
          on there), counts when a part of a-b leaves that point into the stretch's left side
          (the obstacle's interior);
        - a-b through or from a vertex end: if both of the vertex's edges are known there (the
          vertex node has both links), it counts when a part of a-b leaves the vertex into the
          obstacle's interior angle; if only one is, it does not count (optimistic: past the end
          of what was seen there may be a way round).

        Candidate edges come from the grid tiles the segment touches, filtered to known ones.
        """
        a = np.asarray(a, dtype=np.float64).reshape(2)
        b = np.asarray(b, dtype=np.float64).reshape(2)
        grid, terrain = self._grid, self.terrain
        if self._n == 0 or (a[0] == b[0] and a[1] == b[1]):
            return False
        _, tiles = grid.tiles_of_segments(a[None, :], b[None, :])
        tiles = tiles[grid.tile_type[tiles] == TileType.CROSSED]
        _, _, edge = grid.edges_of_tiles(tiles)
        edge = np.unique(edge)
        edge = edge[np.frombuffer(self._estate, dtype=np.uint8)[edge] != _UNEXPLORED]
        if edge.size == 0:
            return False
        e_rows, lo_t, hi_t = [], [], []
        for e in edge.tolist():
            for lo, hi in self._pairs_of(e):
                e_rows.append(e)
                lo_t.append(lo)
                hi_t.append(hi)
        e_arr = np.array(e_rows, dtype=np.int64)
        lo_t = np.array(lo_t)
        hi_t = np.array(hi_t)
        s = terrain.edge_segments[e_arr]
        d = s[:, 1] - s[:, 0]
        real = (d[:, 0] != 0.0) | (d[:, 1] != 0.0)
        if not real.all():
            e_arr, lo_t, hi_t, s, d = e_arr[real], lo_t[real], hi_t[real], s[real], d[real]
        big_p = np.where((lo_t == 0.0)[:, None], s[:, 0], s[:, 0] + lo_t[:, None] * d)
        big_q = np.where((hi_t == 1.0)[:, None], s[:, 1], s[:, 0] + hi_t[:, None] * d)
        eps = self._eps
        ab = b - a
        len_ab = float(np.hypot(*ab))
        len_e = np.hypot(d[:, 0], d[:, 1])
        # Signed distances: of the stretch ends from line a-b, of a and b from the edge's line.
        dist_p = (ab[0] * (big_p[:, 1] - a[1]) - ab[1] * (big_p[:, 0] - a[0])) / len_ab
        dist_q = (ab[0] * (big_q[:, 1] - a[1]) - ab[1] * (big_q[:, 0] - a[0])) / len_ab
        dist_a = (d[:, 0] * (a[1] - s[:, 0, 1]) - d[:, 1] * (a[0] - s[:, 0, 0])) / len_e
        dist_b = (d[:, 0] * (b[1] - s[:, 0, 1]) - d[:, 1] * (b[0] - s[:, 0, 0])) / len_e
        o_p, o_q, o_a, o_b = (_sign(x, eps) for x in (dist_p, dist_q, dist_a, dist_b))
        collinear = (o_p == 0) & (o_q == 0)
        if np.any(~collinear & (o_p * o_q < 0) & (o_a * o_b < 0)):
            return True
        # Parameters along the edge (of a and b) and along a-b (of the stretch ends).
        ta = ((a - s[:, 0]) * d).sum(axis=1) / (len_e * len_e)
        tb = ((b - s[:, 0]) * d).sum(axis=1) / (len_e * len_e)
        tol_e = eps / len_e
        inside_a = (ta > lo_t + tol_e) & (ta < hi_t - tol_e)
        inside_b = (tb > lo_t + tol_e) & (tb < hi_t - tol_e)
        # An end of a-b on the open stretch, the other end on the left.
        if np.any(
            ~collinear & (((o_a == 0) & inside_a & (o_b > 0)) | ((o_b == 0) & inside_b & (o_a > 0)))
        ):
            return True
        # A stretch end on a-b (within eps of the segment).
        a_away = lambda q: np.hypot(q[:, 0] - a[0], q[:, 1] - a[1]) > eps  # noqa: E731
        b_away = lambda q: np.hypot(q[:, 0] - b[0], q[:, 1] - b[1]) > eps  # noqa: E731
        tol_ab = eps / len_ab
        vertex_hits: set[int] = set()
        for end, o_end, t_end, at_vertex, col in (
            (big_p, o_p, lo_t, 0.0, 0),
            (big_q, o_q, hi_t, 1.0, 1),
        ):
            u = ((end - a) @ ab) / (len_ab * len_ab)
            on = ~collinear & (o_end == 0) & (u >= -tol_ab) & (u <= 1.0 + tol_ab)
            if not on.any():
                continue
            cut_end = on & (t_end != at_vertex)
            leaves_left = (a_away(end) & (o_a > 0)) | (b_away(end) & (o_b > 0))
            if np.any(cut_end & leaves_left):
                return True
            vertex_hits.update(terrain.edges[e_arr[on & (t_end == at_vertex)], col].tolist())
        return any(self.enters_at_vertex(v, a, b) for v in vertex_hits)

    def enters_at_vertex(self, v: int, a: Any, b: Any) -> bool:
        """Whether a-b, through vertex v, leaves it into the interior angle (both edges known).

        The vertex rule of `crosses_known` (shared with the planner's known-part tests): False
        while v is a chain end, since the angle is not known then.
        """
        if self.prev_link(v) is None or self.next_link(v) is None:
            return False
        lists, eps = self._lists, self._eps
        x, y = lists.vx[v], lists.vy[v]
        n_, p_ = lists.nxt[v], lists.prv[v]
        ox, oy = lists.vx[n_] - x, lists.vy[n_] - y  # along the outgoing edge
        ix, iy = x - lists.vx[p_], y - lists.vy[p_]  # along the incoming edge
        lo, li = math.hypot(ox, oy), math.hypot(ix, iy)
        convex = lists.convex[v]
        for tx, ty in ((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))):
            if math.hypot(tx - x, ty - y) <= eps:
                continue
            left_out = (ox * (ty - y) - oy * (tx - x)) / lo > eps
            left_in = (ix * (ty - y) - iy * (tx - x)) / li > eps
            if (left_out and left_in) if convex else (left_out or left_in):
                return True
        return False

    # ================================================================== sharing

    def merge(self, other: TerrainMemory) -> bool:
        """Unite another memory of the same terrain into this one (foragers sharing at the nest).

        Seen vertices are united (a vertex new here keeps the other's first-seen position), the
        stretches of every edge by interval union, and the other's capsules (its open capsule as a
        closed one) are appended unless already present. Commutative and idempotent on what is
        remembered (`snapshot`). The cut nodes of this memory whose ends survive keep their ids.

        Returns:
            Whether anything was added (``version`` is then incremented).
        """
        if other.terrain is not self.terrain and (
            other.terrain.n_vertices != self._n
            or not np.array_equal(other.terrain.vertices, self.terrain.vertices)
        ):
            raise ValueError("merge: the memories belong to different terrains")
        changed = False
        mine = np.frombuffer(self._seen, dtype=np.uint8)
        new_v = np.flatnonzero((np.frombuffer(other._seen, dtype=np.uint8) == 1) & (mine == 0))
        if new_v.size:
            where = {v: i for i, v in enumerate(other._node_order)}
            pos, index = other._from_pos, other._node_from
            for v in new_v.tolist():
                k = index[where[v]]
                self._add_nodes([v], pos[2 * k : 2 * k + 2])
            changed = True
        for e in other.fully_explored_edges().tolist():
            if self._estate[e] != _FULLY:
                self._store(e, self._stretch.get(e), _FULL)
                changed = True
        for e, (pairs, _) in list(other._stretch.items()):
            if self._estate[e] == _FULLY:
                continue
            rec = self._stretch.get(e)
            merged = rec[0] if rec else ()
            for lo, hi in pairs:
                merged = insert(merged, lo, hi)
            if merged != (rec[0] if rec else ()):
                self._store(e, rec, merged)
                changed = True
        caps = [other._caps.view()]
        oc = other.open_capsule
        if oc is not None:
            caps.append(oc[None, :])
        incoming = np.concatenate(caps)
        if len(incoming):
            have = set(map(tuple, self._caps.view().tolist()))
            rows = []
            for row in map(tuple, incoming.tolist()):
                if row not in have and row != _tuple_or_none(self.open_capsule):
                    have.add(row)
                    rows.append(row)
            if rows:
                self._caps.extend(np.array(rows))
                changed = True
        if other._done is not None and (self._done is not None or not self._fast):
            # A cache only (the fast update keeps none): tiles done in either are done.
            done = self._done_tiles()
            done[:] = (
                np.frombuffer(done, np.uint8) | np.frombuffer(other._done, np.uint8)
            ).tobytes()
        if changed:
            self.version += 1
            self.parts_version += 1
        return changed

    def snapshot(self) -> MemorySnapshot:
        """A canonical, comparable record of what is remembered (see `MemorySnapshot`)."""
        edges = sorted({*self.fully_explored_edges().tolist(), *self._stretch})
        caps = {tuple(row) for row in self._caps.view().tolist()}
        oc = self.open_capsule
        if oc is not None:
            caps.add(tuple(oc.tolist()))
        return MemorySnapshot(
            vertices=tuple(self.vertex_nodes().tolist()),
            stretches=tuple((e, self._pairs_of(e)) for e in edges),
            capsules=frozenset(caps),
        )

    def copy(self) -> TerrainMemory:
        """An independent copy (same terrain)."""
        new = TerrainMemory.__new__(TerrainMemory)
        new.__dict__.update(self.__dict__)
        new._seen = self._seen.copy()
        new._estate = self._estate.copy()
        new._done = None if self._done is None else self._done.copy()
        new._stretch = dict(self._stretch)
        new._cuts = dict(self._cuts)
        for name in ("_node_order", "_node_from", "_from_pos", "_full_order"):
            setattr(new, name, array(getattr(self, name).typecode, getattr(self, name)))
        new._caps = self._caps.copy()
        new._coverage = {}
        return new

    def nbytes(self) -> int:
        """An honest estimate of the bytes this memory holds (arrays, containers, contents)."""
        total = sys.getsizeof(self) + sys.getsizeof(self.__dict__)
        for arr in (self._seen, self._estate, self._done):  # sys.getsizeof(None) counts too
            total += sys.getsizeof(arr)
        for arr in (self._node_order, self._node_from, self._from_pos, self._full_order):
            total += sys.getsizeof(arr)
        total += self._caps.data.nbytes + 112 + sys.getsizeof(self._caps)
        total += sys.getsizeof(self._stretch)
        for e, (pairs, ids) in self._stretch.items():
            total += sys.getsizeof(e) + _deep_tuple_size(pairs) + _deep_tuple_size(ids) + 56
        total += sys.getsizeof(self._cuts)
        for cid, rec in self._cuts.items():
            total += sys.getsizeof(cid) + _deep_tuple_size(rec)
        total += sys.getsizeof(self._coverage)
        for key, rec in self._coverage.items():
            total += _deep_tuple_size(key) + (0 if rec is None else rec.nbytes())
        return int(total)


# ---------------------------------------------------------------------- helpers


class _NearEdges:
    """The edges near each cell of a square lattice, for one view radius (shared, lazy).

    The fast update's step 1 (see *Speed*; the paper's step 1, "find the edges inside the view
    circle", with the grid of section 2 replaced by cells sized to the circle). Cell ``(i, j)``
    is the closed box ``[i s, (i + 1) s] x [j s, (j + 1) s]``, ``s`` half the radius (at least an
    eighth of a grid tile); its entry holds the records (`_edge_records`) of every edge within
    ``r + s / sqrt(2)`` of the cell's centre (plus a margin far above rounding), by increasing
    index: a superset of the edges that the closed view disc of a point in the box can meet, so
    steps 2-8 over them decide exactly what the full update decides over its tiles' edges.
    Cells are made on first use, a block of `_BLOCK` x `_BLOCK` cells at a time in one numpy
    pass, and kept in the grid's memo, shared by every memory of the terrain.
    """

    __slots__ = (
        "_blocks",
        "_grid",
        "_lists",
        "_reach",
        "_recs",
        "_seg",
        "inv_s",
        "margin",
        "r",
        "s",
    )

    def __init__(self, terrain: Terrain, r: float) -> None:
        grid = terrain.grid
        self._grid = grid
        self._lists = scalar_tables(terrain)
        self.r = r
        self.s = max(0.5 * r, min(grid.tile_w, grid.tile_h) / 8.0)
        self.inv_s = 1.0 / self.s
        # Within this of a cell's centre: r, half the cell's diagonal, and a margin of 1e-7 of
        # the sizes involved, where rounding is below 1e-15 of them.
        scale = max(1.0, terrain.width, terrain.height)
        self.margin = 1e-7 * (r + self.s + scale)
        self._reach = r + 0.70710679 * self.s + self.margin
        self._recs = _edge_records(terrain)
        self._seg = terrain.edge_segments.reshape(-1, 4)
        self._blocks: dict[tuple[int, int], list[tuple[Any, ...]]] = {}

    def cell(self, px: float, py: float) -> tuple[Any, ...]:
        """``(x0, x1, y0, y1, records)`` of the cell whose closed box holds ``(px, py)``."""
        s = self.s
        i = math.floor(px * self.inv_s)
        j = math.floor(py * self.inv_s)
        # Rounding may put a point on a border into the next cell: step back into the box.
        i += (px > (i + 1) * s) - (px < i * s)
        j += (py > (j + 1) * s) - (py < j * s)
        key = (i >> _BLOCK_BITS, j >> _BLOCK_BITS)
        block = self._blocks.get(key)
        if block is None:
            block = self._blocks[key] = self._build(*key)
        recs = block[((j & _BLOCK_MASK) << _BLOCK_BITS) | (i & _BLOCK_MASK)]
        return (i * s, (i + 1) * s, j * s, (j + 1) * s, recs)

    def _build(self, bi: int, bj: int) -> list[tuple[Any, ...]]:
        """The records of the cells of block ``(bi, bj)``, row by row."""
        s, reach, grid, lists = self.s, self._reach, self._grid, self._lists
        i0, j0 = bi * _BLOCK, bj * _BLOCK
        # Candidates: the edges of the grid tiles round the block grown by the reach (one tile
        # more on each side against rounding), then the distance test.
        grow = reach
        nc, nr = grid.ncols, grid.nrows
        c0 = min(max(math.floor((i0 * s - grow) / grid.tile_w) - 1, 0), nc - 1)
        c1 = min(max(math.floor(((i0 + _BLOCK) * s + grow) / grid.tile_w) + 1, 0), nc - 1)
        r0 = min(max(math.floor((j0 * s - grow) / grid.tile_h) - 1, 0), nr - 1)
        r1 = min(max(math.floor(((j0 + _BLOCK) * s + grow) / grid.tile_h) + 1, 0), nr - 1)
        offsets, tile_edges = lists.offsets, lists.tile_edges
        got: set[int] = set()
        for row in range(r0, r1 + 1):
            k0, k1 = offsets[row * nc + c0], offsets[row * nc + c1 + 1]
            got.update(tile_edges[k0:k1])
        recs = self._recs
        cand = np.array(sorted(e for e in got if recs[e] is not None), dtype=np.int64)
        if cand.size == 0:
            return [()] * (_BLOCK * _BLOCK)
        seg = self._seg[cand]
        ax, ay = seg[:, 0], seg[:, 1]
        dx, dy = seg[:, 2] - ax, seg[:, 3] - ay
        k = np.arange(_BLOCK, dtype=np.float64)
        cx = np.tile((i0 + k + 0.5) * s, _BLOCK)[:, None]  # cell centres, row by row
        cy = np.repeat((j0 + k + 0.5) * s, _BLOCK)[:, None]
        t = np.clip(((cx - ax) * dx + (cy - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        near = np.hypot(ax + t * dx - cx, ay + t * dy - cy) <= reach
        # Each cell's edges in index order (np.nonzero walks the rows in order).
        rows, cols = np.nonzero(near)
        edges = cand[cols].tolist()
        out: list[tuple[Any, ...]] = []
        k = 0
        for count in np.bincount(rows, minlength=_BLOCK * _BLOCK).tolist():
            out.append(tuple([recs[e] for e in edges[k : k + count]]) if count else ())
            k += count
        return out


def _edge_records(terrain: Terrain) -> list[tuple[Any, ...] | None]:
    """Per edge, what the fast update's steps 2-8 read of it (shared, kept in the grid's memo).

    ``(xmin, xmax, ymin, ymax, e, b, ax, ay, bx, by, dx, dy, qa, ends)``: the edge's bounding
    box, the edge (its start vertex) ``e``, its end vertex ``b``, their coordinates, ``b - a`` and
    its squared length (the floats the full update computes), and for the local sight-line tests
    of its ends ``ends = (x, y, convex) of the vertex before a, (x, y, convex) of the one after
    b`` with a's and b's convexity. None for an edge of zero length (a repeated vertex), which
    the full update skips too.
    """
    memo = terrain.grid.memo
    got = memo.get("memory_edge_records")
    if got is None:
        lists = scalar_tables(terrain)
        vx, vy, nxt, prv, convex = lists.vx, lists.vy, lists.nxt, lists.prv, lists.convex
        got = []
        for e in range(terrain.n_vertices):
            b = nxt[e]
            ax, ay, bx, by = vx[e], vy[e], vx[b], vy[b]
            dx, dy = bx - ax, by - ay
            qa = dx * dx + dy * dy
            if qa == 0.0:
                got.append(None)
                continue
            box = (min(ax, bx), max(ax, bx), min(ay, by), max(ay, by))
            p_, n_ = prv[e], nxt[b]
            ends = (vx[p_], vy[p_], convex[e], vx[n_], vy[n_], convex[b])
            got.append((*box, e, b, ax, ay, bx, by, dx, dy, qa, ends))
        memo["memory_edge_records"] = got
    return got


def build_view_cells(terrain: Terrain, radius: float) -> None:
    """Build now every cell of the terrain's shared view-cell lattice for ``radius``.

    Memories build the blocks of cells they reach as they go (a run that explores a corner of a
    large terrain never pays for the rest); this builds the lot at once, as the benchmarks do
    with every shared table before they time any step.
    """
    cells = _near_edges(terrain, float(radius))
    last_i = math.floor(terrain.width * cells.inv_s) >> _BLOCK_BITS
    last_j = math.floor(terrain.height * cells.inv_s) >> _BLOCK_BITS
    for bi in range(last_i + 1):
        for bj in range(last_j + 1):
            if (bi, bj) not in cells._blocks:
                cells._blocks[bi, bj] = cells._build(bi, bj)


def _near_edges(terrain: Terrain, r: float) -> _NearEdges:
    """The terrain's `_NearEdges` for view radius ``r`` (kept in its grid's memo)."""
    memo = terrain.grid.memo
    key = f"memory_near_edges:{r!r}"
    got = memo.get(key)
    if got is None:
        got = memo[key] = _NearEdges(terrain, r)
    return got


def _pairs_cover(pairs: Pairs, lo: float, hi: float) -> bool:
    """Whether ``[lo, hi]`` lies within one stored stretch (no tolerance: nothing new at all)."""
    return any(a <= lo and hi <= b for a, b in pairs)


def _sign(x: np.ndarray, eps: float) -> np.ndarray:
    """-1, 0 or 1 with a dead band of ``eps``."""
    return (x > eps).astype(np.int8) - (x < -eps).astype(np.int8)


def _logged(caps: np.ndarray, row: tuple[float, ...]) -> bool:
    """Whether ``row`` is one of the rows of ``caps`` (compared by ``==``, as sets of tuples do)."""
    (hit,) = np.nonzero(caps[:, 0] == row[0])  # one column first: most rows fail there
    return bool(len(hit)) and bool((caps[hit] == np.array(row)).all(axis=1).any())


def _tuple_or_none(row: np.ndarray | None) -> tuple[float, ...] | None:
    return None if row is None else tuple(row.tolist())


def _deep_tuple_size(obj: Any) -> int:
    size = sys.getsizeof(obj)
    if isinstance(obj, tuple):
        size += sum(_deep_tuple_size(x) for x in obj)
    return size
