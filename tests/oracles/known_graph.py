"""An oracle for the shortest known path, rebuilt from the definition (seed-algorithm.md 4, 5).

Nothing here reads the link graph (`colony.explorer.links`), its tables or the planner: the
graph is rebuilt from what the memory's public API says it knows (its vertex nodes, its cut
nodes and its capsules) and from the terrain's shapely polygons, and searched with networkx.

The definition (section 4, with the trail nodes the code's docstring adds as a decided
deviation):

- the **memory nodes** are the vertex nodes (at their vertices) and the live cut nodes (at the
  memory's points on their edges); two of them are linked when the segment between them is
  free of the terrain's obstacles and lies in the union of the explorer's capsules; two cut nodes
  are never linked;
- the **trail nodes** are the capsules' spine ends; each spine (walked) is a link when it is
  free; a trail node at a vertex node's point is that node (nodes are keyed by their points);
  trail nodes are not linked to memory nodes otherwise;
- the temporary **end nodes** (section 5: the start node at the pickup point, the goal node at
  the nest; the way home is walked through known ground, so the goal node's links pass both link
  tests, as the start node's do) are linked to every memory node passing both tests, to every
  trail node within the view radius passing both (the disc around a spine end is explored), and
  to each other by the direct segment when it passes both. The start node of the explorer that
  stands there also has the open leg back to its last turning point (walked), when free.

With ``all_points`` the restriction on trail nodes is lifted: every two known points (memory
nodes and trail nodes, two cut nodes excepted) are linked when both tests pass, and the end nodes
link to trail nodes at any distance. That is the plain reading of "a segment links two known
points when it is free and explored"; its optimum is never longer than the code's, and the tests
report by how much it is shorter.

Both tests are made with shapely, and shapely's geometry is not exact: a capsule is a polygon
(``quad_segs`` segments per quarter circle) and a point on an edge (a cut node) is a rounding
off its line. So the oracle answers with two graphs that bracket the definition's:

- ``generous``: capsules grown to contain the true ones (the polygon circumscribed, plus a
  slack), obstacles shrunk by a slack, the view radius grown by a slack. Its links include every
  link of the definition, so its optimum is a **lower bound**.
- ``strict``: capsules shrunk by a slack, obstacles shrunk by a much smaller slack (below any
  real crossing, above the rounding of a point on an edge). Its links are links of the
  definition, so its optimum is an **upper bound**.

When the two agree (most states), the definition's optimum is known to the slack.
"""

from __future__ import annotations

import math
from typing import Any

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import LineString

__all__ = ["KnownGraph", "known_optimum"]

QUAD_SEGS = 64


class KnownGraph:
    """The known graph of one memory, rebuilt from scratch in one of the two forms.

    Args:
        memory: A `TerrainMemory` (read through its public API only).
        view_radius: The explorer's view radius (the strict form's reach for trail nodes).
        generous: Which form (see the module docstring).
        all_points: Link trail nodes like memory nodes (see the module docstring).
    """

    def __init__(
        self, memory: Any, view_radius: float, *, generous: bool, all_points: bool = False
    ) -> None:
        terrain = memory.terrain
        size = max(float(terrain.width), float(terrain.height), 1.0)
        self.generous = generous
        self.all_points = all_points
        self.tol = 1e-6 * size  # the slack of the tests; path lengths agree to a few of these
        self.reach = math.inf if all_points else float(view_radius) + (self.tol if generous else 0)
        caps = np.asarray(memory.all_capsules(), dtype=np.float64).reshape(-1, 5)
        half_step = math.pi / (4 * QUAD_SEGS)
        if generous:
            radii = caps[:, 4] / math.cos(half_step) + self.tol
            erode = self.tol
        else:
            radii = caps[:, 4] - self.tol
            erode = 1e-9 * size
        spines = [
            LineString([(a, b), (c, d)]) if (a, b) != (c, d) else shapely.Point(a, b)
            for a, b, c, d in caps[:, :4].tolist()
        ]
        self.explored = shapely.union_all(
            shapely.buffer(np.array(spines, dtype=object), radii, quad_segs=QUAD_SEGS)
        )
        obstacles = shapely.union_all(list(terrain.obstacles))
        self.blocked = obstacles.buffer(-erode)
        shapely.prepare(self.explored)
        shapely.prepare(self.blocked)
        vertex = np.asarray(memory.vertex_nodes(), dtype=np.int64)
        cut = np.asarray(memory.cut_node_ids(), dtype=np.int64)
        points = [tuple(map(float, terrain.vertices[v])) for v in vertex.tolist()]
        cuts = [tuple(map(float, q)) for q in memory.node_positions(cut).tolist()]
        self.memory_nodes = points + cuts
        self.is_cut = [False] * len(points) + [True] * len(cuts)
        self.trail = sorted(
            {(a, b) for a, b, *_ in caps.tolist()} | {(c, d) for _, _, c, d, _ in caps.tolist()}
        )
        oc = memory.open_capsule
        self.turn = None if oc is None else (float(oc[0]), float(oc[1]))
        g = nx.Graph()
        g.add_nodes_from(self.memory_nodes)
        g.add_nodes_from(self.trail)
        known = list(self.memory_nodes)
        cut_flags = list(self.is_cut)
        if all_points:
            extra = sorted(set(self.trail) - set(known))
            known += extra
            cut_flags += [False] * len(extra)
        n = len(known)
        i, j = np.triu_indices(n, k=1)
        cut_arr = np.array(cut_flags, dtype=bool)
        keep = ~(cut_arr[i] & cut_arr[j]) if n else np.zeros(0, dtype=bool)
        ia, ib = i[keep].tolist(), j[keep].tolist()
        pairs = [(known[a], known[b]) for a, b in zip(ia, ib, strict=True)]
        for (a, b), ok in zip(pairs, self.links_ok(pairs), strict=True):
            if ok:
                g.add_edge(a, b, weight=math.dist(a, b))
        spine_pairs = [((a, b), (c, d)) for a, b, c, d, _ in caps.tolist() if (a, b) != (c, d)]
        for (a, b), ok in zip(spine_pairs, self.free(spine_pairs), strict=True):
            if ok:
                g.add_edge(a, b, weight=math.dist(a, b))
        self.graph = g

    def free(self, pairs: list[tuple[Any, Any]]) -> np.ndarray:
        """Test (a) of each segment: it meets no obstacle (shrunk by the form's slack)."""
        if not pairs:
            return np.zeros(0, dtype=bool)
        lines = shapely.linestrings(np.array(pairs, dtype=np.float64))
        return ~shapely.intersects(self.blocked, lines)

    def links_ok(self, pairs: list[tuple[Any, Any]]) -> np.ndarray:
        """Both tests of each segment: free, and inside the union of the capsules."""
        ok = self.free(pairs)
        if ok.any():
            lines = shapely.linestrings(np.array(pairs, dtype=np.float64)[ok])
            ok[ok] = shapely.covered_by(lines, self.explored)
        return ok

    def end_links(
        self, p: tuple[float, float], *, standing: bool = False
    ) -> dict[tuple[float, float], float]:
        """The links of a temporary end node at ``p`` (section 5, both tests).

        ``standing``: the explorer stands at ``p`` (its open leg ends there).
        """
        cands = list(self.memory_nodes)
        cands += [q for q in self.trail if math.dist(p, q) <= self.reach]
        cands = [q for q in dict.fromkeys(cands) if q != p]
        ok = self.links_ok([(p, q) for q in cands])
        out = {q: math.dist(p, q) for q, good in zip(cands, ok.tolist(), strict=True) if good}
        if standing and self.turn is not None and self.turn != p:
            # The explorer standing here: the open leg back to its last turn was walked.
            if self.free([(p, self.turn)])[0]:
                out[self.turn] = math.dist(p, self.turn)
        if p in self.graph:  # the end node stands on a node: joined to it at no cost
            out[p] = 0.0
        return out

    def optimum(self, a: Any, b: Any) -> float:
        """The shortest known path from ``a`` (where the explorer stands) to ``b`` (networkx
        Dijkstra); inf when none."""
        pa = (float(a[0]), float(a[1]))
        pb = (float(b[0]), float(b[1]))
        if pa == pb:
            return 0.0
        g = self.graph.copy()
        start = self.end_links(pa, standing=True)
        g.add_weighted_edges_from(("start", q, w) for q, w in start.items())
        g.add_weighted_edges_from((q, "goal", w) for q, w in self.end_links(pb).items())
        if self.links_ok([(pa, pb)])[0]:
            g.add_edge("start", "goal", weight=math.dist(pa, pb))
        try:
            return float(nx.dijkstra_path_length(g, "start", "goal", weight="weight"))
        except nx.NetworkXNoPath:
            return math.inf


def known_optimum(
    memory: Any, view_radius: float, a: Any, b: Any, *, all_points: bool = False
) -> tuple[float, float, float]:
    """``(lower, upper, tol)``: the definition's shortest known path from a (where the explorer
    stands) to b lies between ``lower`` and ``upper``, to ``tol`` per link."""
    lo = KnownGraph(memory, view_radius, generous=True, all_points=all_points)
    hi = KnownGraph(memory, view_radius, generous=False, all_points=all_points)
    return lo.optimum(a, b), hi.optimum(a, b), lo.tol
