"""The path manager (the paper's MP, section 5) and the known-obstacle crossing test it uses.

The path manager is *inactive* while the goal is in straight sight through known terrain (the
segment from the explorer to the goal crosses no known obstacle part), and *active* otherwise.
It plans when it becomes active and again when its path is no longer usable; planning starts by
updating the links (`LinkGraph.update`).

Planning (paper, "Generisanje nove putanje")
===========================================

Dijkstra on the link graph with two temporary nodes (`LinkGraph.shortest_through`: a compiled
bidirectional Dijkstra over the link graph's compact links, the same search step for step as
networkx's ``bidirectional_dijkstra``, so the same lengths):

- the **start node** (ENOD) at the explorer's position, made anew at every plan, linked to every
  node that passes both link tests from there (`LinkGraph.end_links`);
- the **goal node** (KNOD), kept while the goal stays: a memory node links to it when it is
  tangent w.r.t. the goal and the segment to the goal crosses no *known* obstacle part. A chain
  end needs not be tangent (`TerrainMemory.is_tangent`): the explorer is an optimist and hopes for
  a straight way past the end of what it has seen. **(decided)** For a cut node that optimism also
  covers its own stretch: the segment from a cut node leaving into its edge's obstacle side
  "crosses" the true edge right there (`TerrainMemory.crosses_known` counts it), but the explorer
  only knows the edge up to the cut node, so that contact is ignored for goal links. The goal
  node's verdicts that can never change are cached (a vertex node with both links that is not
  tangent w.r.t. the goal; a segment that crosses a known part, since known parts only grow).

The plan is ``start, n1, ..., nk, goal``; the explorer heads for the first node not yet reached.
The **next-to-last node** ``nk`` is remembered, since the stretch from it to the goal is only
assumed, and checked after every memory update that changed something:

- a vertex node that is no longer tangent w.r.t. the goal (it was a chain end and now has two
  links, and the obstacle runs on towards the goal) → plan again;
- a cut node that no longer exists → **edge following** (figure 16): its edge, position and
  direction of growth were remembered; the live cut node on that edge, in that direction from that
  position, nearest to it, becomes the next-to-last node, with no new plan, and the explorer
  steers towards it (provided the segment there is free: it lies inside the view circle, so that
  is both link tests). When the stretch reached the edge's end vertex instead (the edge is fully
  explored), that vertex node is the successor (the paper's node 9 of figure 16) and is checked
  as above. No successor → plan again.

Any other node of the path that vanishes (a cut node) makes the path unusable, and so does a path
used up (the explorer stands on ``nk`` and the goal is still not in straight sight).

Replan policies (``replan``)
============================

``"lazy"`` (the paper's "fast", for games)
    Plans only when the path manager becomes active and when the path is unusable: the checks
    above (``not_tangent``, ``cut_vanished``, ``node_vanished``), the path used up
    (``used_up``), or a step towards the path's current point that is not free (``blocked``).
``"eager"`` (the paper's "as often as possible", for simulation; the default)
    As lazy, and also: (1) ``new_structure``: after a memory update that learnt new *structure*
    while following a path, i.e. the number of memory nodes, of fully or of partly explored edges
    changed (a cut node replaced by its successor, as in edge following or a view circle sliding
    along an edge, changes none of these); (2) ``edge_too_long``: after ``edge_follow_limit``
    successors on one edge (the explorer sets ``max(16, 8 R / speed)``). **(decided)** Such a plan
    replaces the current one only when it is shorter than 0.9 times what is left of the current
    one (hysteresis; `PathManager.kept` counts the others): optimistic lengths of two chain ends
    can cross over as the explorer pushes one of them, and switching at every crossing makes it
    swing between them.

Resuming. When the path manager is re-activated for the same goal while its last plan is still
usable (the explorer went straight for a while, e.g. past the end of a stretch, and is blocked
again), it resumes that plan instead of planning anew: the current waypoint is the plan's first
node not reached, provided the segment there crosses no known part.

Goal inside an obstacle, or behind what the explorer knows (figure 15)
=====================================================================

If no memory node can link to the goal node (or none of those that can is reachable), take the
known obstacle part closest to the goal that the segment from the goal to the explorer crosses,
and link both ends of that part's node chain to the goal. The explorer walks towards one end,
*pushing* it forward (discovering the boundary beyond), until the chain closes into a whole
obstacle ring. The paper picks the chain once and pushes it "until the chain closes"; what it
leaves open is decided here so that the explorer walks round the obstacle once:

- **(decided) The chain is kept.** The chain chosen first (remembered by a point on one of its
  known stretches, which stays on it as it grows and merges) is pushed by every later plan for
  the same goal, whatever the reason for planning, until its ring closes or neither end can be
  reached; the normal goal links are not asked meanwhile (`PathManager.pushing`). Choosing
  anew from the explorer's position would pick whichever chain the goal-explorer segment crosses
  from there, often another piece of the same obstacle whose far end lies behind the explorer,
  reached the long way round (the reproducer of issue 16 walked four perimeters so).
- **(decided) The end chosen first is kept** (the nearer by known path) for as long as it can be
  reached; re-plans link only that end, so the explorer never swings between the two ends.
- **(decided) No darts while pushing.** Step 3 (head straight for a goal in straight sight) is
  held back while a chain is pushed, unless the explorer is nearer to the goal than at every
  point where, during this push, the straight way proved blocked (`PathManager.holds_straight`;
  the leave rule of the Bug algorithms). From a bay of the obstacle the goal inside it is in
  straight sight through the bay's unknown far wall, so without this the explorer darts across
  the bay, learns a few units of that wall, comes back to push, and darts again (a fan of 17
  darts in the reproducer). A free goal behind the obstacle still ends the push as soon as the
  explorer, going round, is nearer to it than where it was blocked, and at the latest when the
  ring closes (then it is only in the way, and the normal goal links are asked again).
- **(decided) Keep the side, before figure 15 applies** (`PathManager._keep_side`). While the
  normal goal links drive, a re-plan can head for the *other* end of the chain whose end the
  explorer was pushing (the end it followed lost its goal link, e.g. round the inner corner of a
  bay, and the only link left is the far end), so it turns back along all it has walked. When
  the goal looks enclosed by that chain (every node linking to the goal lies on the chain's
  obstacle, and the goal lies inside the ring of the chain's nodes closed by the segment between
  its ends), the chain is pushed on the side followed instead, by the rules above (the Bug
  algorithms: keep the side until the leave condition). If the explorer leaves by the leave rule
  and is then blocked by another obstacle, that side is let go (it was only in the way). On the
  runs of scenarios/quickstart.toml and valley.toml the conditions never hold together, so their
  outputs are unchanged.

Standing on the pushed end when it is a vertex, the
explorer cannot see the vertex's edge beyond (every sight line from a vertex grazes its edges),
so the manager asks it to step on a little round the corner (`ROUND_CORNER`); an end that still
does not move is dropped and the other end is used. When the chain is a closed ring: if the goal
lies strictly inside it, the goal is **unreachable** (`UNREACHABLE`); otherwise the ring is only
in the way (it is fully known now) and the next crossing part is used. When nothing is left, the
plan fails (`NO_ROUTE`); the explorer then searches (`colony.explorer.explorer`).

In practice the normal goal links already do most of this: a cut node at a chain end links to the
goal by optimism, so the explorer heads for it and edge following pushes the chain round the
obstacle; when it closes, no node links any more and the rule above finds the closed ring.

Bound: walking round an obstacle of perimeter ``L`` while pushing a chain end takes about
``(L + 2 pi R) / speed`` steps (the explorer stays within the view radius ``R`` of the boundary),
plus the way to the obstacle. Measured (tests/explorer/test_enclosed.py, 45 goals inside
generated obstacles at ``R`` = 1.5, 5 and 20 times the speed): from the first figure-15 plan to
the verdict the walk is at most ``1.25 L + 2 pi R``. Counted from the first contact with the
obstacle (the issue's target), it exceeded ``1.25 L + 2 pi R`` on 7 of those 45 goals at 1.5
times the speed and 3 at 5 times (at most 1.56 times it) before keeping the side; with it, on 2
at 1.5 times (goals 21 and 27 of the test's list: 1.56 and 1.25 times it) and 1 at 5 times (goal
27: 1.02 times), none at 20 times. What remains is walked while the goal does not look enclosed
yet (the chain known is too short to hold it), so the normal goal links still turn the explorer
back along the boundary (goals 21 and 27), or it goes back to a chain end left in a bay it
darted across, the bay's far wall unseen (goal 21).

Dijkstra: the links are held as bits and small tables (`colony.explorer.links`), not as a
networkx graph, so the search runs over them directly instead of over a networkx copy built per
plan (`LinkGraph.nx_graph` is costly to build). Per query it costs about what networkx costs on a
ready-made graph: on the explorer benchmark's final link graphs (median 30 nodes), 0.13 ms for
`LinkGraph.shortest_through`, 0.12 ms for networkx's ``bidirectional_dijkstra`` and 0.57 ms for
scipy's ``csgraph.dijkstra`` with the CSR built per query (one run of ``python -m benchmarks
explorer`` on a loaded machine). `shortest_through` (`colony.explorer.search`) still takes a
networkx graph too.
"""

from __future__ import annotations

import itertools
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from colony.explorer.known import KnownParts
from colony.explorer.links import LinkGraph, cut_point
from colony.explorer.memory import EdgeState
from colony.explorer.search import shortest_through, shortest_verified
from colony.geometry.pip import points_in_ring
from colony.geometry.primitives import orient2d_scalar
from colony.terrain.tangent import tangent_mask

if TYPE_CHECKING:
    from colony.explorer.memory import TerrainMemory

__all__ = [
    "NO_ROUTE",
    "REPLAN_POLICIES",
    "ROUND_CORNER",
    "UNREACHABLE",
    "KnownParts",
    "PathManager",
    "Plan",
    "shortest_through",
    "shortest_verified",
]

REPLAN_POLICIES = ("eager", "lazy")


class _Verdict(str):
    """A named result of `PathManager.target` that is not a point."""


NO_ROUTE = _Verdict("no_route")
"""`PathManager.target`: no plan could be made (the explorer has to search)."""

UNREACHABLE = _Verdict("unreachable")
"""`PathManager.target`: the goal lies inside a fully known obstacle ring (figure 15)."""

ROUND_CORNER = _Verdict("round_corner")
"""`PathManager.target`: standing on the pushed chain end, a vertex, which cannot grow from here
(every sight line from a vertex grazes its own edges): step on a little round the corner, then
ask again (`PathManager.corner_failed` if that is not possible)."""

# Replan reasons that do not mean the path is unusable (eager mode), and how much shorter their
# new plan must be to replace the current one.
_OPTIONAL = frozenset({"new_structure", "edge_too_long"})
_SWITCH = 0.9


# ====================================================================== node marks

_TANGENT, _NOT_TANGENT = 1, 2


class _NodeMarks:
    """A small value per memory node: a byte per vertex, a dict for the other ids (cut nodes,
    few and short-lived). As a set: `add` and ``in`` (value non-zero). A set of ints costs some
    100 bytes an entry; the path manager marks most vertex nodes for every goal."""

    __slots__ = ("_n", "_other", "_v")

    def __init__(self, n: int) -> None:
        self._n = n
        self._v = bytearray(n)
        self._other: dict[int, int] = {}

    def get(self, i: int) -> int:
        return self._v[i] if 0 <= i < self._n else self._other.get(i, 0)

    def set(self, i: int, value: int) -> None:
        if 0 <= i < self._n:
            self._v[i] = value
        else:
            self._other[i] = value

    def add(self, i: int) -> None:
        self.set(i, 1)

    def __contains__(self, i: int) -> bool:
        return bool(self._v[i] if 0 <= i < self._n else self._other.get(i, 0))

    def marks(self) -> np.ndarray:
        """The vertices' bytes as a ``uint8`` view (no copy)."""
        return np.frombuffer(self._v, dtype=np.uint8)


# ====================================================================== the path manager


@dataclass
class Plan:
    """A plan: the nodes between the temporary start and goal nodes.

    Attributes:
        nodes: Node ids from the first to the next-to-last (memory or trail nodes).
        points: Their positions.
        length: Planned length from the start through the nodes to the goal.
        pushing: For a figure-15 plan: ``(edge, t, side)`` of the chain being pushed (the
            anchor point on a known stretch, and which end: ``0`` back, ``1`` front).
        follows: Successors found on the current edge (edge following).
        index: The first node not reached yet.
    """

    nodes: list[int]
    points: list[tuple[float, float]]
    length: float
    pushing: tuple[int, float, int] | None = None
    follows: int = 0
    index: int = 0

    @property
    def last(self) -> int:
        """The next-to-last node of the plan (the last memory node before the goal)."""
        return self.nodes[-1]


@dataclass
class _Cutinfo:
    edge: int
    t: float
    position: tuple[float, float]
    direction: int


@dataclass
class PathManager:
    """The paper's MP for one explorer (see the module docstring).

    Args:
        memory: The explorer's memory.
        links: Its link graph.
        known: Its known-part tests.
        replan: ``"eager"`` or ``"lazy"`` (module docstring).
        view_radius: The explorer's view radius (temporary nodes link to trail nodes this near).
        edge_follow_limit: Eager mode: successors on one edge before a replan.

    Attributes:
        active: Whether the path manager drives the explorer.
        plan: The current plan, or None.
        plans: Number of Dijkstra plans made.
        reasons: Why each plan was made (``activated``, ``not_tangent``, ``cut_vanished``,
            ``node_vanished``, ``used_up``, ``blocked``, ``new_structure``, ``edge_too_long``).
        follows: Successors taken in edge following (no plan), in total.
        resumed: Re-activations that resumed the last plan.
        kept: Optional plans (eager mode) that did not replace the current plan (hysteresis).
        skipped: Of those, the ones not even computed: the current plan is within the
            hysteresis of the straight line to the goal, so nothing could replace it.
        seconds: Time spent planning (links update included).
        link_seconds: Of which in `LinkGraph.update`.
    """

    memory: TerrainMemory
    links: LinkGraph
    known: KnownParts
    replan: str = "eager"
    view_radius: float = 0.0
    edge_follow_limit: int = 64
    active: bool = False
    plan: Plan | None = None
    plans: int = 0
    follows: int = 0
    resumed: int = 0
    kept: int = 0
    skipped: int = 0
    seconds: float = 0.0
    link_seconds: float = 0.0
    reasons: Counter = field(default_factory=Counter)
    goal: tuple[float, float] | None = None
    _no_goal_link: _NodeMarks = field(default_factory=lambda: _NodeMarks(0))
    _cut: _Cutinfo | None = None
    _checked_version: int = -1
    _signature: tuple[int, ...] | None = None
    _stuck: set[int] = field(default_factory=set)
    _push_side: dict[tuple[int, ...], int] = field(default_factory=dict)
    _pushed: tuple[int, float, int] | None = None
    _hit: float = math.inf
    _early: bool = False
    _closed: set[int] = field(default_factory=set)
    _bad_start: set[tuple[tuple[float, float], int]] = field(default_factory=set)
    _cornered: set[int] = field(default_factory=set)
    _tangency: _NodeMarks = field(default_factory=lambda: _NodeMarks(0))

    def __post_init__(self) -> None:
        if self.replan not in REPLAN_POLICIES:
            raise ValueError(f"replan: must be one of {REPLAN_POLICIES}, got {self.replan!r}")
        self._no_goal_link = _NodeMarks(self.memory.n_vertices)
        self._tangency = _NodeMarks(self.memory.n_vertices)

    # ------------------------------------------------------------------ goal

    def set_goal(self, goal: Any) -> None:
        """A new goal: a new goal node (its cached verdicts go), and the manager is inactive."""
        g = (float(goal[0]), float(goal[1]))
        if g != self.goal:
            self.goal = g
            self._no_goal_link = _NodeMarks(self.memory.n_vertices)
            self._stuck = set()
            self._push_side = {}
            self._pushed = None
            self._hit = math.inf
            self._early = False
            self._closed = set()
            self._bad_start = set()
            self._cornered = set()
            self._tangency = _NodeMarks(self.memory.n_vertices)
        self.active = False
        self.plan = None
        self._cut = None

    @property
    def pushing(self) -> tuple[int, float, int] | None:
        """The chain kept for figure 15, as ``(edge, t, side)`` (a point on one of its known
        stretches, and the end pushed: ``0`` back, ``1`` front), or None when none is."""
        return self._pushed

    def holds_straight(self, position: Any) -> bool:
        """Whether the manager keeps driving though the goal is in straight sight (figure 15).

        True while a chain is being pushed and ``position`` is no nearer to the goal than every
        point where, during this push, the straight way proved blocked.
        """
        if self._pushed is None or self.goal is None:
            return False
        return math.dist((float(position[0]), float(position[1])), self.goal) >= self._hit

    def deactivate(self) -> None:
        """The goal is in straight sight: the manager stops driving (its plan is kept)."""
        self.active = False

    # ------------------------------------------------------------------ the step's question

    def target(self, position: Any) -> tuple[float, float] | _Verdict:
        """The point to head for now (paper's step 4), planning when needed.

        Call after the memory update of this step, when the goal is not in straight sight.

        Returns:
            A point, or `NO_ROUTE`, `UNREACHABLE` or `ROUND_CORNER` (see their docs).
        """
        p = (float(position[0]), float(position[1]))
        reason: str | None = None
        if not self.active:
            self.active = True
            if self._pushed is not None and self.goal is not None:
                self._hit = min(self._hit, math.dist(p, self.goal))
                if self._early and not self._blocked_by_pushed(p):
                    # Left by the leave rule and now blocked by another chain: the one kept
                    # early was only in the way.
                    self._pushed, self._hit, self._early = None, math.inf, False
                    self.plan = None
            if self.plan is None or not self._resumable(p):
                reason = "activated"
            else:
                self.resumed += 1
        if reason is None and self.plan is None:
            reason = "activated"
        if reason is None:
            reason = self._check(p)
        if reason is not None:
            got = self._make_plan(p, reason)
            if isinstance(got, _Verdict):
                return got
        plan = self.plan
        assert plan is not None
        while plan.index < len(plan.nodes) and plan.points[plan.index] == p:
            plan.index += 1
        if plan.index >= len(plan.nodes):
            # Used up: on the next-to-last node and the goal still not in straight sight.
            if plan.pushing is not None and plan.nodes:
                last = plan.last
                if 0 <= last < self.memory.n_vertices and last not in self._cornered:
                    self._cornered.add(last)
                    return ROUND_CORNER
                self._stuck.add(last)  # a chain end that did not move when reached
            got = self._make_plan(p, "used_up")
            if isinstance(got, _Verdict):
                return got
            plan = self.plan
            assert plan is not None
            while plan.index < len(plan.nodes) and plan.points[plan.index] == p:
                plan.index += 1
            if plan.index >= len(plan.nodes):
                assert self.goal is not None
                return self.goal  # the plan says: straight on from here
        return plan.points[plan.index]

    def blocked(self, position: Any) -> tuple[float, float] | _Verdict:
        """The step towards the current point was not free: plan again from here."""
        p = (float(position[0]), float(position[1]))
        plan = self.plan
        if plan is not None and plan.index < len(plan.nodes):
            i = plan.index
            node = plan.nodes[i]
            if i > 0 and plan.points[i - 1] == p:
                self.links.drop_link(plan.nodes[i - 1], node)  # a link that is not walkable
            else:
                self._bad_start.add((p, node))
        elif plan is not None and plan.nodes:
            self._no_goal_link.add(plan.last)
        got = self._make_plan(p, "blocked")
        if isinstance(got, _Verdict):
            return got
        assert self.plan is not None
        plan = self.plan
        while plan.index < len(plan.nodes) and plan.points[plan.index] == p:
            plan.index += 1
        if plan.index >= len(plan.nodes):
            assert self.goal is not None
            return self.goal
        return plan.points[plan.index]

    def corner_failed(self) -> None:
        """No step round the corner was possible: the pushed chain end counts as stuck."""
        if self.plan is not None and self.plan.nodes:
            self._stuck.add(self.plan.last)

    def forbid_at(self, p: tuple[float, float]) -> None:
        """The straight way to the goal from ``p`` proved blocked: no goal link from there."""
        v = self.links._vertex_at.get(p)
        if v is not None:
            self._no_goal_link.add(v)
        plan = self.plan
        if plan is not None and plan.nodes and plan.points[-1] == p:
            self._no_goal_link.add(plan.last)

    def forbid_goal_link(self, node: int) -> None:
        """Never link ``node`` to the current goal again (its straight way proved blocked)."""
        self._no_goal_link.add(node)

    # ------------------------------------------------------------------ checks

    def _structure(self) -> tuple[int, ...]:
        """Counts that change with new structure, not when a cut node is replaced by a successor:
        memory nodes (vertex and cut), fully and partly explored edges."""
        mem = self.memory
        return (mem.n_nodes, mem.n_fully_explored, mem.n_partly_explored)

    def _resumable(self, p: tuple[float, float]) -> bool:
        plan = self.plan
        if plan is None or plan.index >= len(plan.nodes):
            return False
        if self._check(p) is not None:
            return False
        plan = self.plan
        assert plan is not None
        if plan.index >= len(plan.nodes):
            return False
        return not self.known.crosses(p, plan.points[plan.index])

    def _check(self, p: tuple[float, float]) -> str | None:
        """Checks after a memory update (paper: the next-to-last node): why to plan, or None."""
        mem = self.memory
        plan = self.plan
        assert plan is not None and self.goal is not None
        if mem.version == self._checked_version:
            return None
        self._checked_version = mem.version
        structure = None
        if self.replan == "eager":
            structure = self._structure()
        # Nodes of the path other than the next-to-last one must still exist.
        for node in plan.nodes[plan.index : -1]:
            if not mem.has_node(node) and node >= 0:
                return "node_vanished"
        last = plan.last
        if last >= mem.n_vertices and not mem.has_node(last):
            if not self._follow_edge(p):
                return "cut_vanished"
            last = plan.last
            if plan.follows > self.edge_follow_limit and self.replan == "eager":
                plan.follows = 0
                return "edge_too_long"
            if structure is not None:
                self._signature = self._structure()  # the successor is not new structure
                structure = self._signature
        if plan.pushing is not None:
            got = self._push_update(p)
            if got is not None:
                return got
        elif 0 <= last < mem.n_vertices and not self._tangent(last):
            return "not_tangent"
        if structure is not None and structure != self._signature:
            self._signature = structure
            return "new_structure"
        return None

    def _tangent(self, v: int) -> bool:
        """`TerrainMemory.is_tangent` of a vertex node w.r.t. the goal, cached once it has both
        links (then the answer is the terrain's, and never changes)."""
        got = self._tangency.get(v)
        if got:
            return got == _TANGENT
        mem = self.memory
        if mem.is_chain_end(v):
            return True
        assert self.goal is not None
        ok = bool(mem.is_tangent(v, self.goal))
        self._tangency.set(v, _TANGENT if ok else _NOT_TANGENT)
        return ok

    def _follow_edge(self, p: tuple[float, float]) -> bool:
        """Edge following (figure 16): the successor of the vanished next-to-last cut node."""
        plan = self.plan
        info = self._cut
        assert plan is not None
        if info is None:
            return False
        mem = self.memory
        best = None
        for c in mem.cut_nodes_on_edge(info.edge):
            if c.direction != info.direction:
                continue
            ahead = (c.t - info.t) * info.direction
            if ahead > 0 and (best is None or ahead < best[0]):
                best = (ahead, c)
        node: int | None = None
        if best is not None:
            c = best[1]
            node = c.id
            raw = (float(c.position[0]), float(c.position[1]))
            point = cut_point(mem.terrain, info.edge, raw)
            self._cut = _Cutinfo(info.edge, c.t, raw, info.direction)
        else:
            end = int(self.memory.terrain.edges[info.edge, 1 if info.direction > 0 else 0])
            if mem.edge_state(info.edge) != EdgeState.FULLY or not mem.has_vertex_node(end):
                return False
            node = end
            x, y = self.memory.terrain.vertices[end]
            point = (float(x), float(y))
            self._cut = None
        if not self._reachable(p, point):
            return False
        plan.nodes[-1] = node
        plan.points[-1] = point
        plan.index = min(plan.index, len(plan.nodes) - 1)
        plan.follows += 1
        self.follows += 1
        return True

    def _reachable(self, p: tuple[float, float], q: tuple[float, float]) -> bool:
        """Whether the explorer may steer straight from ``p`` to a new node ``q``.

        A successor (edge following) or a pushed chain end was just seen from ``p``, so it lies
        within the view radius: the segment is inside the view disc, hence explored, and both
        link tests reduce to test (a). Beyond the view radius only the known parts are asked.
        """
        if math.dist(p, q) <= self.view_radius:
            return bool(self.memory.terrain.is_free(p, q))
        return not self.known.crosses(p, q)

    # ------------------------------------------------------------------ planning

    def _goal_links(self) -> dict[int, float]:
        """Memory nodes linked to the goal node (tangent, and no known part crossed)."""
        mem = self.memory
        g = self.goal
        assert g is not None
        no_link, tangency = self._no_goal_link, self._tangency
        verts = mem.vertex_nodes()
        if verts.size:
            verts = verts[no_link.marks()[verts] == 0]
        out: dict[int, float] = {}
        # Tangency is known for vertices with both links (it never changes); of the others,
        # only those that have both links by now need the test.
        fresh = verts[tangency.marks()[verts] == 0] if verts.size else verts
        two = [v for v in fresh.tolist() if not mem.is_chain_end(v)]
        if two:
            tangent = tangent_mask(
                self.memory.terrain, np.broadcast_to(np.array(g), (len(two), 2)), np.array(two)
            )
            for v, ok in zip(two, tangent.tolist(), strict=True):
                # Both links known: the verdict is the terrain's and never changes.
                tangency.set(v, _TANGENT if ok else _NOT_TANGENT)
                if not ok:
                    no_link.add(v)
            verts = verts[no_link.marks()[verts] == 0]
        known = self.known
        vx, vy = known._t.vx, known._t.vy
        for v in verts.tolist():
            if known.crosses((vx[v], vy[v]), g):
                self._no_goal_link.add(v)  # known parts only grow
            else:
                out[v] = math.dist((vx[v], vy[v]), g)
        for c in mem.cut_node_ids().tolist():
            if c in self._no_goal_link:
                continue
            pos, raw = self._cut_points(c)
            if known.crosses(pos, g, skip=raw):
                self._no_goal_link.add(c)
            else:
                out[c] = math.dist(pos, g)
        return out

    def _cut_points(self, c: int) -> tuple[tuple[float, float], tuple[float, float]]:
        """A live cut node's planner point (`cut_point`) and memory point."""
        if c in self.links._cuts:
            return self.links.position(c), self.links.raw_position(c)
        rec = self.memory.cut_node(c)
        raw = (float(rec.position[0]), float(rec.position[1]))
        return cut_point(self.memory.terrain, rec.edge, raw), raw

    def _node_point(self, node: int) -> tuple[float, float]:
        """The planner's point of a live memory node."""
        if node >= self.memory.n_vertices:
            return self._cut_points(node)[0]
        x, y = self.memory.terrain.vertices[node]
        return (float(x), float(y))

    def start_links(self, p: tuple[float, float]) -> dict[int, float]:
        """Links of the start node at ``p`` (both tests), plus the open leg to the last turn."""
        links = self.links
        extra: dict[int, float] = {}
        oc = self.memory.open_capsule
        if oc is not None:
            turn = (float(oc[0]), float(oc[1]))
            node = links._trail_at.get(turn, links._vertex_at.get(turn))
            if node is not None and turn != p and self.memory.terrain.is_free(p, turn):
                extra[node] = math.dist(p, turn)
        out = links.end_links(p, near=self.view_radius, extra=extra)
        for q, node in self._bad_start:
            if q == p:
                out.pop(node, None)
        return out

    def _remaining(self, p: tuple[float, float]) -> float:
        """Planned length left from ``p`` along the current plan to the goal."""
        plan = self.plan
        assert plan is not None and self.goal is not None
        pts = [p, *plan.points[plan.index :], self.goal]
        return sum(math.dist(a, b) for a, b in itertools.pairwise(pts))

    def _make_plan(self, p: tuple[float, float], reason: str) -> Plan | _Verdict:
        clock = time.perf_counter()
        try:
            old = self.plan if reason in _OPTIONAL else None
            if old is not None and old.index < len(old.nodes):
                before = self._remaining(p)
                assert self.goal is not None
                if old.pushing is None and _SWITCH * before < math.dist(p, self.goal):
                    # No path is shorter than the straight line, so none could be clearly
                    # shorter than this one: the hysteresis below would keep it. Skip the work.
                    self.kept += 1
                    self.skipped += 1
                    return old
                cut = self._cut
                got = self._plan(p, reason)
                # Hysteresis (decided): a plan made for a reason other than an unusable path
                # replaces the current one only when clearly shorter; otherwise the explorer
                # could swing between two chain ends whose optimistic lengths cross over.
                if isinstance(got, _Verdict) or got.length > _SWITCH * before:
                    self.plan, self._cut = old, cut
                    self.kept += 1
                    return old
                return got
            return self._plan(p, reason)
        finally:
            self.seconds += time.perf_counter() - clock

    def _plan(self, p: tuple[float, float], reason: str) -> Plan | _Verdict:
        mem = self.memory
        g = self.goal
        assert g is not None
        clock = time.perf_counter()
        self.links.update()
        self.link_seconds += time.perf_counter() - clock
        self.plans += 1
        self.reasons[reason] += 1
        self._checked_version = mem.version
        if self.replan == "eager":
            self._signature = self._structure()
        start = self.start_links(p)
        pushing: tuple[int, float, int] | None = None
        length, nodes = math.inf, []
        before = self._pursued()
        if self._pushed is not None:
            # Committed to a chain (figure 15): push it on; the goal links are not asked.
            got = self._push_committed(start)
            if isinstance(got, _Verdict):
                self.plan = None
                return got
            if got is not None:
                length, nodes, pushing = got
        if not nodes:
            goal_links = self._goal_links()
            length, nodes = shortest_verified(self.links, start, goal_links)
            if nodes and before is not None:
                got = self._keep_side(p, start, before, int(nodes[-2]), goal_links)
                if isinstance(got, _Verdict):
                    self.plan = None
                    return got
                if got is not None:
                    length, nodes, pushing = got
        if not nodes:
            got = self._fig15(p, start)
            if isinstance(got, _Verdict):
                self.plan = None
                return got
            length, nodes, pushing = got
        inner = [int(u) for u in nodes[1:-1]]
        points = [self.links.position(u) for u in inner]
        plan = Plan(inner, points, length, pushing)
        if not inner:  # direct (cannot happen with a memory node in between, kept for safety)
            self.plan = None
            return NO_ROUTE
        self.plan = plan
        last = plan.last
        if last >= mem.n_vertices and mem.has_node(last):
            c = mem.cut_node(last)
            self._cut = _Cutinfo(
                c.edge, c.t, (float(c.position[0]), float(c.position[1])), c.direction
            )
        else:
            self._cut = None
        return plan

    def _fig15(
        self, p: tuple[float, float], start: dict[int, float]
    ) -> tuple[float, list[Any], tuple[int, float, int]] | _Verdict:
        """Figure 15: link the ends of the chain of the part nearest the goal on goal-explorer."""
        g = self.goal
        assert g is not None
        for edge, t in self._crossings(g, p):
            chain = self._chain_at(edge, t)
            if chain is None:
                continue
            if chain.closed:
                poly = int(self.memory.terrain.vertex_polygon[edge])
                if poly in self._closed:
                    continue
                self._closed.add(poly)
                ring = self.memory.terrain.vertices[
                    self.memory.terrain.ring_start[poly] : self.memory.terrain.ring_start[poly + 1]
                ]
                if bool(points_in_ring(np.array([g]), ring)[0]):
                    return UNREACHABLE
                continue
            ends = [n for n in (chain.nodes[0], chain.nodes[-1]) if n not in self._stuck]
            key = (int(self.memory.terrain.vertex_polygon[edge]),)
            side = self._push_side.get(key)
            order = [0, 1] if side is None else [side, 1 - side]
            tried: list[tuple[float, list[Any], int]] = []
            for s in order:
                end = chain.nodes[0] if s == 0 else chain.nodes[-1]
                if end not in ends:
                    continue
                if not self.links.has_node(end):
                    continue
                pos = self.links.position(end)
                length, nodes = shortest_verified(self.links, start, {end: math.dist(pos, g)})
                if nodes:
                    tried.append((length, nodes, s))
                    if side is not None:
                        break
            if not tried:
                continue
            length, nodes, s = min(tried, key=lambda x: x[0])
            self._push_side[key] = s
            self._pushed = (edge, t, s)
            self._hit = math.dist(p, g)
            self._early = False
            return length, nodes, (edge, t, s)
        return NO_ROUTE

    def _blocked_by_pushed(self, p: tuple[float, float]) -> bool:
        """Whether the known part nearest the explorer on its segment to the goal lies on the
        obstacle of the chain being pushed (`_keep_side`'s side is let go when it does not)."""
        assert self.goal is not None and self._pushed is not None
        crossings = self._crossings(self.goal, p)
        if not crossings:
            return False
        poly = self.memory.terrain.vertex_polygon
        return int(poly[crossings[-1][0]]) == int(poly[self._pushed[0]])

    def _node_polygon(self, node: int) -> int:
        """The obstacle a live memory node lies on (a cut node: its edge's)."""
        mem = self.memory
        if node >= mem.n_vertices:
            node = int(mem.cut_node(node).edge)
        return int(mem.terrain.vertex_polygon[node])

    def _pursued(self) -> tuple[tuple[int, ...], int] | None:
        """The chain whose end the current (normal) plan heads for, and that end's node.

        ``(chain nodes, node)``, or None when the plan is a figure-15 one or its next-to-last
        node is on no chain. A vanished cut node is found again through its remembered edge
        point (the stretch it ended now runs past it).
        """
        plan = self.plan
        if plan is None or plan.pushing is not None or not plan.nodes:
            return None
        mem = self.memory
        last = plan.last
        if last < 0:
            return None
        if mem.has_node(last):
            return mem.chain(last).nodes, last
        info = self._cut
        if info is None or last < mem.n_vertices:
            return None
        chain = self._chain_at(info.edge, info.t)
        return None if chain is None else (chain.nodes, last)

    def _keep_side(
        self,
        p: tuple[float, float],
        start: dict[int, float],
        before: tuple[tuple[int, ...], int],
        new_last: int,
        goal_links: dict[int, float],
    ) -> tuple[float, list[Any], tuple[int, float, int]] | _Verdict | None:
        """**(decided)** Keep the side of a chain round a goal (figure 15 applied early).

        Applies when the plan made before headed for one end of an open chain and the new,
        normal plan heads for its *other* end (the explorer would turn back along the boundary
        it knows), and the goal looks enclosed by that chain: every node that links to the goal
        lies on the chain's obstacle, and the goal lies inside the ring of the chain's nodes
        closed by the segment between its ends. Then the chain is pushed on the
        side the explorer was following (the Bug algorithms' rule: keep the side until the leave
        condition), with figure 15's rules (`PathManager.pushing`).

        Returns:
            The figure-15 plan, or None when the rule does not apply or the side followed
            cannot be pushed (then the new plan stands).
        """
        nodes_before, node_before = before
        mem = self.memory
        if new_last < 0 or new_last == node_before or not mem.has_node(new_last):
            return None
        chain = mem.chain(new_last)
        if chain.closed or len(chain.nodes) < 2:
            return None
        ends = (chain.nodes[0], chain.nodes[-1])
        if new_last not in ends:
            return None
        # The end the plan before was heading for: the one nearer along the chain to its
        # next-to-last node, or (a vanished cut node) the end now on that cut node's edge.
        if node_before in chain.nodes:
            i = chain.nodes.index(node_before)
            far = len(chain.nodes) - 1 - i
            if i == far:
                return None
            side = 0 if i < far else 1
        else:
            info = self._cut
            if info is None or tuple(nodes_before) != tuple(chain.nodes):
                return None
            on_edge = [
                k
                for k, n in enumerate(ends)
                if n >= mem.n_vertices and int(mem.cut_node(n).edge) == info.edge
            ]
            if len(on_edge) != 1:
                return None
            side = on_edge[0]
        if ends[side] == new_last:
            return None  # the same side: no turning back
        poly = self._node_polygon(new_last)
        if any(self._node_polygon(n) != poly for n in goal_links):
            return None  # another obstacle offers a way to the goal
        g = self.goal
        assert g is not None
        hits = []
        for edge, t in self._crossings(g, p):
            crossed = self._chain_at(edge, t)
            if crossed is not None and crossed.nodes[0] == ends[0] and crossed.nodes[-1] == ends[1]:
                hits.append((edge, t))
        ring = np.array([self._node_point(n) for n in chain.nodes])
        anchors = hits or [(v, 0.0) for v in chain.nodes[:-1] if v < mem.n_vertices][:1]
        if anchors and bool(points_in_ring(np.array([g]), ring)[0]):
            edge, t = anchors[0]
            key = (int(mem.terrain.vertex_polygon[edge]),)
            kept = self._push_side.get(key)
            self._pushed = (edge, t, side)
            self._push_side[key] = side
            self._hit = math.dist(p, g)
            self._early = True
            got = self._push_committed(start)
            if got is not None and not isinstance(got, _Verdict) and got[2][2] == side:
                return got
            # The side followed cannot be pushed: the plan made normally stands.
            self._pushed, self._hit, self._early = None, math.inf, False
            if kept is None:
                self._push_side.pop(key, None)
            else:
                self._push_side[key] = kept
            return None
        return None

    def _push_committed(
        self, start: dict[int, float]
    ) -> tuple[float, list[Any], tuple[int, float, int]] | _Verdict | None:
        """Figure 15 on the chain chosen before: push its end on, or the verdict on its ring.

        None when that chain can no longer be pushed (its ring closed round a point that is not
        the goal, or neither end can be reached): then a chain is chosen anew.
        """
        g = self.goal
        assert g is not None and self._pushed is not None
        edge, t, side = self._pushed
        chain = self._chain_at(edge, t)
        terrain = self.memory.terrain
        poly = int(terrain.vertex_polygon[edge])
        if chain is None or chain.closed:
            self._pushed, self._hit = None, math.inf
            if chain is not None and poly not in self._closed:
                self._closed.add(poly)
                ring = terrain.vertices[terrain.ring_start[poly] : terrain.ring_start[poly + 1]]
                if bool(points_in_ring(np.array([g]), ring)[0]):
                    return UNREACHABLE
            return None
        for s in (side, 1 - side):
            end = chain.nodes[0] if s == 0 else chain.nodes[-1]
            if end in self._stuck or not self.links.has_node(end):
                continue
            pos = self.links.position(end)
            length, nodes = shortest_verified(self.links, start, {end: math.dist(pos, g)})
            if nodes:
                self._pushed = (edge, t, s)
                self._push_side[(poly,)] = s
                return length, nodes, (edge, t, s)
        self._pushed, self._hit = None, math.inf
        return None

    def _crossings(self, g: tuple[float, float], p: tuple[float, float]) -> list[tuple[int, float]]:
        """Known stretches that segment g-p crosses: ``(edge, t on the edge)``, nearest g first."""
        known = self.known
        gx, gy, px, py = g[0], g[1], p[0], p[1]
        dx, dy = px - gx, py - gy
        out: list[tuple[float, int, float]] = []
        for e in known._edges_along(gx, gy, px, py):
            for s in known.stretches(e):
                sx, sy, qx, qy = s[0], s[1], s[2], s[3]
                o1 = orient2d_scalar(gx, gy, px, py, sx, sy)
                o2 = orient2d_scalar(gx, gy, px, py, qx, qy)
                o3 = orient2d_scalar(sx, sy, qx, qy, gx, gy)
                o4 = orient2d_scalar(sx, sy, qx, qy, px, py)
                if o1 * o2 > 0 or o3 * o4 > 0 or (o1 == 0 and o2 == 0):
                    continue
                ex, ey = qx - sx, qy - sy
                den = dx * ey - dy * ex
                if den == 0.0:
                    continue
                u = ((sx - gx) * ey - (sy - gy) * ex) / den  # along g-p
                cx, cy = gx + u * dx, gy + u * dy
                ox, oy, edx, edy, len_e = s[8], s[9], s[10], s[11], s[12]
                t = ((cx - ox) * edx + (cy - oy) * edy) / (len_e * len_e)  # along the edge
                out.append((u, e, min(max(t, s[6]), s[7])))
        out.sort()
        return [(e, t) for _, e, t in out]

    def _chain_at(self, edge: int, t: float):
        """The memory chain through the known stretch of ``edge`` containing ``t``."""
        mem = self.memory
        terrain = mem.terrain
        if mem.edge_state(edge) == EdgeState.FULLY:
            return mem.chain(int(terrain.edges[edge, 0]))
        st = mem.stretches(edge)
        for lo, hi in st.tolist():
            if lo - 1e-9 <= t <= hi + 1e-9:
                if lo == 0.0:
                    return mem.chain(int(terrain.edges[edge, 0]))
                for c in mem.cut_nodes_on_edge(edge):
                    if c.t == lo:
                        return mem.chain(c.id)
        return None

    def _push_update(self, p: tuple[float, float]) -> str | None:
        """Figure 15: keep the pushed chain end current; a reason to plan, or None."""
        plan = self.plan
        assert plan is not None and plan.pushing is not None
        edge, t, side = plan.pushing
        chain = self._chain_at(edge, t)
        if chain is None:
            return "node_vanished"
        if chain.closed:
            return "chain_closed"
        end = chain.nodes[0] if side == 0 else chain.nodes[-1]
        if end == plan.last:
            return None
        if end in self._stuck:
            return "stuck"
        pos = self._node_point(end)
        if not self._reachable(p, pos):
            return "pushed"
        plan.nodes[-1] = end
        plan.points[-1] = pos
        plan.index = min(plan.index, len(plan.nodes) - 1)
        plan.follows += 1
        self.follows += 1
        return None
