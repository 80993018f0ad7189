"""Exact Euclidean shortest paths among the obstacles (the trip's *true optimum*).

A shortest path between two free points is a chain of free segments whose inner corners are
obstacle vertices, so it is a shortest path in the vertex visibility graph (TPN) with the two
points joined to every vertex they see, plus the direct segment when that is free.

**Reduced graph (bitangent edges).** Only part of TPN is needed. Take a shortest path with the
fewest corners and a corner ``v`` between ``u`` and ``w`` (the angle ``u v w`` is below 180
degrees, or ``v`` could be dropped). The obstacle must block the little triangle at ``v`` inside
that angle, or cutting the corner would be shorter; its interior wedge at ``v`` therefore meets
the open angle, and it contains neither direction ``v -> u`` nor ``v -> w`` (both segments are
free), so the whole wedge lies inside the angle. Then neither the line ``u v`` nor the line ``v w``
enters the obstacle at ``v``: ``v`` is tangent w.r.t. ``u`` and w.r.t. ``w``
(`colony.terrain.tangent`). So every segment of the path is *bitangent* (tangent at each of its
vertex ends), the first corner is tangent w.r.t. the start and the last w.r.t. the goal. Reflex
vertices are never tangent w.r.t. a point that sees them, so they drop out by themselves. The
graph keeps the TPN pairs that are tangent at both ends, and a query joins the start and the goal
only to the visible vertices tangent w.r.t. them.

**Dijkstra.** ``scipy.sparse.csgraph.dijkstra`` from the start over the reduced graph, whose CSR
is cached per terrain; the start's edges are appended as one extra last row (no copy of the
matrix layout is re-sorted), and the goal is closed in afterwards as the minimum over the
vertices it sees of ``dist[u] + |u goal|``. Measured on a generated terrain of 1,907 vertices
(reduced graph: 5,958 of the 46,246 TPN pairs), mean over 200 random queries of the Dijkstra
step alone, the visible tangent vertices of both ends given: csgraph 0.4-1.0 ms, networkx
``bidirectional_dijkstra`` on a prebuilt ``nx.Graph`` (adding and removing the two end nodes)
3.9-5.3 ms, networkx ``single_source_dijkstra`` 7-9.5 ms (ranges over runs on a busy machine);
csgraph is kept. A whole query took 8-13 ms there, three quarters of it in finding the visible
tangent vertices of the two ends (``Terrain.segments_free`` on ~370 sight lines each).

**Reach.** So that a query costs what lies between its ends, not the whole terrain, the search
grows a reach, first 1.5 x the straight line: only vertices within it of an end are tested and
joined to that end, and Dijkstra stops beyond it (``limit``). Every vertex of a path no longer
than the reach lies within it of both ends, so a best total within the reach is the shortest
path; otherwise the reach doubles (at the last, every vertex). The ends' vertices are joined in
index order, as when all are tested, so ties resolve as they did: the same lengths and paths.
On the bench's 16 x terrain (6,000 vertices), 30 queries up to 1,000 from the nest: 2.7 ms a
query before, 1.0 ms after; 0.26 ms both on its 375-vertex reference terrain.

**Distance field.** Many queries to one goal (the nest: every trip's true optimum) share one
Dijkstra from the goal: `distance_field` keeps the length of the shortest path from every vertex
to it, and a query from ``p`` is then the least ``|p v| + to_goal[v]`` over the vertices ``v``
tangent w.r.t. ``p`` that ``p`` sees (the first corner of a shortest path is one of them, and
the rest of the path is the reduced graph's, so this is the shortest length), or ``|p goal|``
when that segment is free. Candidates are tested for sight in increasing order of that sum, so
the first one seen is the answer, usually after a handful of sight lines where a query from
scratch tests every vertex within its reach. Lengths equal `shortest_path`'s up to rounding
(the sums run the other way).

No path: ``(math.inf, [])`` when an end point is not finite, lies outside the terrain
rectangle or strictly inside an obstacle, or the goal cannot be reached. (On a valid terrain the
free space is connected: obstacles never touch, and their boundaries are free to walk along, so
the last case only arises on terrains built without validation, e.g. with overlapping
obstacles.)
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from colony.terrain.tangent import tangent_from, tangent_mask

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = ["DistanceField", "PathGraph", "distance_field", "path_graph", "shortest_path", "sight"]


@dataclass(frozen=True, eq=False)
class PathGraph:
    """The reduced visibility graph of a terrain, ready for Dijkstra.

    Attributes:
        n: Number of terrain vertices; node ``n`` is a query's start.
        pairs: ``(r, 2)`` int32 bitangent TPN pairs ``i < j``.
        lengths: ``(r,)`` their lengths.
        indptr: ``(n + 1,)`` CSR offsets of rows ``0 .. n - 1`` (both directions stored).
        indices: ``(2 r,)`` int32 column of each entry.
        data: ``(2 r,)`` float64 length of each entry.
    """

    n: int
    pairs: np.ndarray
    lengths: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray


_GRAPHS: weakref.WeakKeyDictionary[Terrain, PathGraph] = weakref.WeakKeyDictionary()


def path_graph(terrain: Terrain) -> PathGraph:
    """The reduced graph of a terrain, built from `Terrain.visibility` once and cached."""
    graph = _GRAPHS.get(terrain)
    if graph is None:
        graph = _build(terrain)
        _GRAPHS[terrain] = graph
    return graph


def _build(terrain: Terrain) -> PathGraph:
    vis = terrain.visibility
    n = terrain.n_vertices
    pts = terrain.vertices
    i = vis.pairs[:, 0].astype(np.int64)
    j = vis.pairs[:, 1].astype(np.int64)
    keep = tangent_mask(terrain, pts[j], i) & tangent_mask(terrain, pts[i], j)
    pairs = vis.pairs[keep]
    lengths = vis.lengths[keep]
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.int64)
    cols = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.int32)
    data = np.concatenate([lengths, lengths])
    order = np.lexsort((cols, rows))
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    graph = PathGraph(
        n=n,
        pairs=pairs,
        lengths=lengths,
        indptr=indptr,
        indices=cols[order],
        data=data[order],
    )
    for arr in (graph.pairs, graph.lengths, graph.indptr, graph.indices, graph.data):
        arr.setflags(write=False)
    return graph


def _usable(terrain: Terrain, p: np.ndarray) -> bool:
    """Finite, in the closed terrain rectangle, and not strictly inside an obstacle."""
    if p.shape != (2,) or not np.isfinite(p).all() or not terrain.in_bounds(p):
        return False
    return not bool(terrain.contains(p))


def sight(terrain: Terrain, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The vertices tangent w.r.t. ``point`` that it sees, and their distances to it."""
    cand = np.flatnonzero(tangent_from(terrain, point))
    if cand.shape[0]:
        start = np.broadcast_to(point, (cand.shape[0], 2))
        cand = cand[np.asarray(terrain.segments_free(start, terrain.vertices[cand]), dtype=bool)]
    dist = np.hypot(*(terrain.vertices[cand] - point).T)
    return cand, dist


def shortest_path(terrain: Terrain, a: Any, b: Any) -> tuple[float, list[tuple[float, float]]]:
    """The exact Euclidean shortest path from ``a`` to ``b`` among the obstacles.

    Args:
        terrain: The terrain.
        a: ``(x, y)`` start.
        b: ``(x, y)`` goal.

    Returns:
        ``(length, points)``: the points run from ``a`` to ``b`` (both included; ``[a, b]`` when
        the segment is free, also for ``a == b``, length 0), each consecutive pair a free
        segment. ``(math.inf, [])`` when there is no path (see the module docstring).
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    b = np.asarray(b, dtype=np.float64).reshape(-1)
    if not (_usable(terrain, a) and _usable(terrain, b)):
        return math.inf, []
    start, goal = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    if start == goal:
        return 0.0, [start, goal]
    if terrain.is_free(a, b):
        return float(np.hypot(*(b - a))), [start, goal]
    graph = path_graph(terrain)
    # The search grows a reach: only vertices within it of an end are joined to that end, and
    # Dijkstra stops beyond it. A path no longer than the reach has its first corner within it
    # of the start and its last within it of the goal, and every vertex on it within it of the
    # start, so a best total within the reach is the shortest path; otherwise the reach doubles.
    ends = []
    for p in (a, b):
        dist = np.hypot(*(terrain.vertices - p).T)
        ends.append((p, dist, np.zeros(dist.shape[0], dtype=bool), []))  # tested, seen
    reach = 1.5 * float(np.hypot(*(b - a)))
    farthest = max(float(dist.max(initial=0.0)) for _, dist, _, _ in ends)
    n = graph.n
    nnz = graph.indices.shape[0]
    while True:
        whole = reach >= farthest
        for p, dist, tested, seen in ends:
            new = (
                np.flatnonzero(~tested & (dist <= reach)) if not whole else np.flatnonzero(~tested)
            )
            tested[new] = True
            new = new[tangent_from(terrain, p, new)]
            if new.shape[0]:
                froms = np.broadcast_to(p, (new.shape[0], 2))
                free = np.asarray(terrain.segments_free(froms, terrain.vertices[new]), dtype=bool)
                seen.append(new[free])
        # In index order, as when every vertex is tested at once (the same ties, the same path).
        sa, sb = (np.sort(np.concatenate(e[3])) if e[3] else np.zeros(0, np.intp) for e in ends)
        da, db = ends[0][1][sa], ends[1][1][sb]
        if whole and (sa.shape[0] == 0 or sb.shape[0] == 0):
            return math.inf, []
        if sa.shape[0] and sb.shape[0]:
            matrix = csr_matrix(
                (
                    np.concatenate([graph.data, da]),
                    np.concatenate([graph.indices, sa.astype(np.int32)]),
                    np.concatenate([graph.indptr, [nnz + sa.shape[0]]]),
                ),
                shape=(n + 1, n + 1),
            )
            far, pred = dijkstra(
                matrix,
                directed=True,
                indices=n,
                return_predecessors=True,
                limit=np.inf if whole else reach,
            )
            total = far[sb] + db
            best = int(np.argmin(total))
            length = float(total[best])
            if length <= reach or whole:
                break
        reach *= 2.0
    if not math.isfinite(length):
        return math.inf, []
    corners: list[tuple[float, float]] = []
    u = int(sb[best])
    while u != n:
        corners.append((float(terrain.vertices[u, 0]), float(terrain.vertices[u, 1])))
        u = int(pred[u])
    return length, [start, *reversed(corners), goal]


@dataclass(frozen=True, eq=False)
class DistanceField:
    """Shortest path lengths to one goal from every vertex (see the module docstring).

    Attributes:
        terrain: The terrain.
        goal: ``(x, y)`` the goal.
        to_goal: ``(n,)`` length of the shortest path from each vertex to the goal (inf: none).
    """

    terrain: Terrain
    goal: tuple[float, float]
    to_goal: np.ndarray

    def length_from(self, point: Any) -> float:
        """The shortest path length from ``point`` to the goal (`shortest_path`'s, up to
        rounding; ``math.inf`` when there is none)."""
        terrain = self.terrain
        a = np.asarray(point, dtype=np.float64).reshape(-1)
        b = np.array(self.goal, dtype=np.float64)
        if not (_usable(terrain, a) and _usable(terrain, b)):
            return math.inf
        if float(a[0]) == self.goal[0] and float(a[1]) == self.goal[1]:
            return 0.0
        if terrain.is_free(a, b):
            return float(np.hypot(*(b - a)))
        cand = np.flatnonzero(tangent_from(terrain, a))
        cand = cand[np.isfinite(self.to_goal[cand])]
        total = np.hypot(*(terrain.vertices[cand] - a).T) + self.to_goal[cand]
        order = np.argsort(total, kind="stable")
        batch = 8
        for lo in range(0, order.shape[0], batch):
            at = order[lo : lo + batch]
            froms = np.broadcast_to(a, (at.shape[0], 2))
            free = np.asarray(terrain.segments_free(froms, terrain.vertices[cand[at]]), dtype=bool)
            if free.any():
                return float(total[at[int(np.argmax(free))]])
            batch *= 2
        return math.inf


def distance_field(terrain: Terrain, goal: Any) -> DistanceField:
    """The `DistanceField` to ``goal``: one Dijkstra from it over the reduced graph.

    Raises:
        ValueError: ``goal`` is not a free point of the terrain.
    """
    g = np.asarray(goal, dtype=np.float64).reshape(-1)
    if not _usable(terrain, g):
        raise ValueError(f"goal: not a free point of the terrain ({goal!r})")
    graph = path_graph(terrain)
    n = graph.n
    seen, dist = sight(terrain, g)
    nnz = graph.indices.shape[0]
    matrix = csr_matrix(
        (
            np.concatenate([graph.data, dist]),
            np.concatenate([graph.indices, seen.astype(np.int32)]),
            np.concatenate([graph.indptr, [nnz + seen.shape[0]]]),
        ),
        shape=(n + 1, n + 1),
    )
    far = dijkstra(matrix, directed=True, indices=n)[:n]
    far.setflags(write=False)
    return DistanceField(terrain, (float(g[0]), float(g[1])), far)
