"""The explorer: one decision per step (the paper's IE, section 6), going to goals and home.

One iteration (`Explorer.step`), as the paper lists it:

1. If the goal is within one step (closer than the speed) and the segment to it is free, the
   step ends exactly on it: the goal is reached.
2. The memory is updated from the current position (`TerrainMemory.update`).
3. If the segment from the explorer to the goal crosses no known obstacle part, head straight for
   the goal (the path manager is inactive). **(decided)** Not while the path manager pushes a
   chain for a goal that may lie inside an obstacle (figure 15), unless the explorer is nearer to
   the goal than wherever the straight way proved blocked during that push
   (`PathManager.holds_straight`; why: the planner's module docstring).
4. Otherwise the path manager (`colony.explorer.planner.PathManager`) gives the point to head for,
   planning if it was inactive or its path is no longer usable.

The velocity has the constant magnitude ``speed``, except that a step that would pass the current
point ends exactly on it, so a trajectory never cuts an obstacle's corner. Every step is checked
with `Terrain.is_free` before it is taken; a point computed part-way along a segment that runs
along an edge may round a hair into the obstacle, so a failing step is nudged sideways by a few
ulps (both the step and, when the point is one step away, the rest of the way must be free). A
turning point is recorded (`TerrainMemory.record_position`) whenever the direction of motion
changes, so that the capsules are exactly the straight legs walked.

When a step cannot be made free
===============================

With the view radius above the speed this only happens where the memory holds nothing of what is
in the way: standing exactly on a vertex whose far edge it cannot see from there (every sight
line from a vertex grazes its edges), or in front of an edge the memory's rules do not record
(its end vertex in view is hidden, its other end out of view). Then, in order:

- the straight way to the goal is treated as blocked from here for ``R / speed`` steps (the path
  manager drives), no memory node standing here links to the goal any more, and, if it is free,
  the explorer steps on half a step along its last heading (round the corner: the edge beyond
  comes into view);
- otherwise the path manager plans again from here (a link that proved not walkable is dropped);
- more than 12 blocked steps with nothing learnt in between, or the explorer back at a position
  it already stood on with nothing learnt since (a loop that would repeat for ever), give the leg
  up for now: a goal leg *searches* (below), a frontier point is dropped. Each such give-up takes
  at least one frontier point away, so it ends.

Goals
=====

``go_to(goal)``
    Steps 1-4 until the goal is reached (`ExplorerStatus.REACHED`) or declared unreachable
    (`ExplorerStatus.UNREACHABLE`). **Unreachable rule:** (a) the goal lies strictly inside an
    obstacle whose ring the explorer has closed (figure 15, see the planner; bound: about the
    obstacle's perimeter plus ``2 pi R`` over the speed, after reaching it); or (b) no plan can be
    made and the explorer has **searched** the reachable terrain without finding one: it goes to
    frontier points (as `explore` does), trying again to plan to the goal when a frontier point is
    done and the memory has new structure (or after every 8 points), and gives up when no
    frontier point is left (bound: the steps of exploring the reachable terrain, about its area
    over ``2 R speed``; the enclosed-goal test checks ``3 A / (2 R speed) + 4 P / speed + 200``).
    (On a valid terrain the free space is connected, so (b) only ends in "unreachable" on
    terrains built without validation, e.g. a ring of overlapping obstacles.) A goal outside the
    terrain rectangle is unreachable at once (the explorer never leaves it).
``return_home(home)``
    The shortest path from the current position to ``home`` through the link graph: a temporary
    start node joined to every node it links to and a temporary home node joined to every node
    that links to it, both with **both** link tests (home is known ground), plus the direct
    segment when it passes both tests. The explorer walks exactly that path, with no step 3 and no
    replanning (it lies in explored terrain, so it stays valid): the length walked equals the
    returned known-optimal length. When no known path exists (it always does for a home the
    explorer walked from, through its trail; see `colony.explorer.links`), it goes there as
    `go_to` does and returns ``inf``.
``explore()``
    **Rule (decided):** the terrain is covered by a lattice of points ``view_radius`` apart (cell
    centres). The next goal is the open lattice point nearest to the explorer (Euclidean), open
    meaning outside every capsule (the paper's "a point outside every capsule") and not known to
    be unreachable. A goal is done as soon as it lies inside the explored area (it need not be
    walked to), or when it is declared unreachable; a goal inside an obstacle whose ring is closed
    takes every lattice point inside that ring with it, and so does any fully known obstacle
    (every edge fully explored). When no lattice point is open the status becomes
    `ExplorerStatus.EXPLORED`: every reachable point of the terrain is within about ``0.7
    view_radius`` of the explored area.

Events
======

`Explorer.events` holds the last `EVENTS_KEPT` `Event` ``(step, kind, detail)`` (a deque, so that a
long run's memory stays flat; issue 21), which the caller may read and clear:
``goal`` (a goal was set), ``planned`` (a Dijkstra plan; detail: the reason), ``goal_reached``,
``unreachable`` (detail: why), ``home_path`` (detail: the known-optimal length), ``searching``
(no plan: going to frontier points), ``explore_goal`` (a frontier point), ``explored``,
``blocked`` (a step that could not be made free).
"""

from __future__ import annotations

import math
import time
import weakref
from collections import deque
from enum import Enum
from typing import TYPE_CHECKING, Any, NamedTuple

import networkx as nx
import numpy as np

from colony.explorer.links import LinkGraph, coverage_of_segments
from colony.explorer.memory import TerrainMemory
from colony.explorer.planner import (
    NO_ROUTE,
    REPLAN_POLICIES,
    ROUND_CORNER,
    UNREACHABLE,
    KnownParts,
    PathManager,
    shortest_verified,
)
from colony.geometry.pip import points_in_ring
from colony.terrain.collision import kernel_tables
from colony.terrain.kernels import FREE, UNSURE, free_kernel

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = ["EVENTS_KEPT", "Event", "Explorer", "ExplorerStatus", "Frontier"]

# Events an explorer keeps (the oldest go first): a list nobody clears grew by one every few
# steps of a long run (issue 21 item 7).
EVENTS_KEPT = 64

_ULP = 2.0**-52
# Largest sideways nudge tried, as a power of two of the coordinates' ulp.
_NUDGE_STEPS = 40
# Blocked steps allowed with nothing learnt in between before the leg is given up for now (see
# `Explorer._stuck`).
_MAX_BLOCKED = 12


class ExplorerStatus(Enum):
    """What the explorer is doing about its current goal."""

    IDLE = "idle"
    MOVING = "moving"
    REACHED = "reached"
    UNREACHABLE = "unreachable"
    EXPLORED = "explored"


_MOVING = ExplorerStatus.MOVING


class Event(NamedTuple):
    """Something the explorer did, for callers: ``(step, kind, detail)``."""

    step: int
    kind: str
    detail: Any = None


_LATTICES: weakref.WeakKeyDictionary[
    Any, dict[tuple[int, int], tuple[np.ndarray, list[list[float]]]]
] = weakref.WeakKeyDictionary()


class Frontier:
    """The lattice of points `Explorer.explore` visits (see the module docstring).

    The lattice is terrain-sized, so it is made only when an explorer explores or searches; its
    points are shared by every explorer of the terrain (same spacing), and each explorer keeps
    one byte per point.

    Args:
        terrain: The terrain.
        spacing: Lattice spacing (the view radius).

    Attributes:
        points: ``(k, 2)`` the lattice points (cell centres; shared, read-only).
        open: ``(k,)`` whether each point is still to be explored.
    """

    def __init__(self, terrain: Terrain, spacing: float) -> None:
        self.terrain = terrain
        nx_ = max(1, math.ceil(terrain.width / spacing))
        ny_ = max(1, math.ceil(terrain.height / spacing))
        self._nx, self._ny = nx_, ny_
        self._cw, self._ch = terrain.width / nx_, terrain.height / ny_
        key = (nx_, ny_)
        shared = _LATTICES.setdefault(terrain, {})
        got = shared.get(key)
        if got is None:  # the points are shared by every explorer of the terrain
            xs = (np.arange(nx_) + 0.5) * self._cw
            ys = (np.arange(ny_) + 0.5) * self._ch
            gx, gy = np.meshgrid(xs, ys)  # row-major: index = iy * nx + ix
            points = np.stack([gx.ravel(), gy.ravel()], axis=1)
            points.setflags(write=False)
            got = (points, points.tolist())
            shared[key] = got
        self.points, self._xy = got
        # One byte per point per explorer, seen both ways: bytes for the scalar marking loop,
        # a numpy view for the vectorised queries.
        self._open_b = bytearray(b"\x01") * len(self.points)
        self.open = np.frombuffer(self._open_b, dtype=np.bool_)
        self._open_marked: tuple[float, float, float, float] | None = None
        self._caps = 0
        self._n_full = 0
        self._closed: set[int] = set()

    def _mark(self, caps: list[list[float]]) -> None:
        """Close the open points inside the capsules (few points each: plain Python)."""
        nx_, cw, ch = self._nx, self._cw, self._ch
        open_, pts = self._open_b, self._xy
        for ax, ay, bx, by, r in caps:
            x0 = max(0, math.floor((min(ax, bx) - r) / cw - 0.5))
            x1 = min(nx_ - 1, math.ceil((max(ax, bx) + r) / cw - 0.5))
            y0 = max(0, math.floor((min(ay, by) - r) / ch - 0.5))
            y1 = min(self._ny - 1, math.ceil((max(ay, by) + r) / ch - 0.5))
            dx, dy = bx - ax, by - ay
            dd = dx * dx + dy * dy
            rr = r * r
            for row in range(y0, y1 + 1):
                for i in range(row * nx_ + x0, row * nx_ + x1 + 1):
                    if not open_[i]:
                        continue
                    px, py = pts[i]
                    t = 0.0 if dd == 0.0 else ((px - ax) * dx + (py - ay) * dy) / dd
                    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                    ex, ey = px - ax - t * dx, py - ay - t * dy
                    if ex * ex + ey * ey <= rr:
                        open_[i] = False

    def update(self, memory: TerrainMemory) -> None:
        """Close the points now inside the explored area, or inside fully known obstacles."""
        caps = memory.capsules
        if self._caps < len(caps):
            rows = caps[self._caps :].tolist()
            # A closed capsule that is the open one already marked needs no second look.
            self._mark([c for c in rows if (c[0], c[1], c[2], c[3]) != self._open_marked])
            self._caps = len(caps)
        oc = memory.open_capsule
        if oc is not None:
            ax, ay, bx, by, r = oc.tolist()
            start = self._open_marked
            if start is not None and (start[0], start[1]) == (ax, ay):
                # The open capsule only grew along its line: the new part is from its old end.
                self._mark([[start[2], start[3], bx, by, r]])
            else:
                self._mark([[ax, ay, bx, by, r]])
            self._open_marked = (ax, ay, bx, by)
        terrain = self.terrain
        full = memory.fully_explored_edges()
        if len(full) != self._n_full:
            self._n_full = len(full)
            counts = np.bincount(terrain.vertex_polygon[full], minlength=terrain.n_obstacles)
            for poly in np.flatnonzero(counts == np.diff(terrain.ring_start)).tolist():
                if poly not in self._closed:
                    self.kill_inside(poly)

    def kill_inside(self, poly: int) -> None:
        """Close every point strictly inside obstacle ``poly`` (its ring is fully known)."""
        self._closed.add(poly)
        t = self.terrain
        ring = t.vertices[t.ring_start[poly] : t.ring_start[poly + 1]]
        lo, hi = ring.min(axis=0), ring.max(axis=0)
        idx = np.flatnonzero(self.open & np.all((self.points >= lo) & (self.points <= hi), axis=1))
        if idx.size:
            self.open[idx[points_in_ring(self.points[idx], ring)]] = False

    def kill(self, i: int) -> None:
        """Close one point (declared unreachable)."""
        self.open[i] = False

    def nearest(self, p: Any) -> int | None:
        """The open point nearest to ``p``, or None when none is open."""
        idx = np.flatnonzero(self.open)
        if idx.size == 0:
            return None
        d = self.points[idx] - np.asarray(p, dtype=np.float64)
        return int(idx[int(np.argmin(np.einsum("ij,ij->i", d, d)))])

    @property
    def n_open(self) -> int:
        """Points still open."""
        return int(np.count_nonzero(self.open))


class Explorer:
    """The paper's explorer: memory, links, path manager and one decision per `step`.

    No Mesa inside: `colony.community` drives it.

    Args:
        terrain: The terrain (the truth it moves in).
        position: ``(x, y)`` start; must be in the terrain rectangle, not inside an obstacle.
        speed: Step length (the velocity's magnitude), > 0.
        view_radius: Radius R of the view circle, > speed (the paper's condition: what is in the
            way of one step has been seen).
        replan: ``"eager"`` or ``"lazy"`` (`colony.explorer.planner`).
        memory: A memory to continue from (e.g. a forager's), or None for a new one.

    Attributes:
        terrain: The terrain.
        memory: The explorer's `TerrainMemory` (the paper's POT).
        links: Its `LinkGraph` (kept beside the memory; `link_graph` gives the networkx graph).
        path_manager: Its `PathManager`.
        speed: Step length.
        view_radius: View radius R.
        distance_walked: Total length of all steps.
        status: `ExplorerStatus`.
        events: The last `EVENTS_KEPT` `Event` (a deque; read and clear at will).
        steps: Steps taken.
        timers: Seconds spent: ``memory`` (`TerrainMemory.update`), ``planning`` (the path
            manager's answers: plans with their link updates, checks, edge following; and
            known-path queries), ``links`` (link updates of known-path queries), ``step`` (whole
            steps). All link updates: ``links.stats["seconds"]``.
    """

    def __init__(
        self,
        terrain: Terrain,
        position: Any,
        *,
        speed: float,
        view_radius: float,
        replan: str = "eager",
        memory: TerrainMemory | None = None,
    ) -> None:
        speed = float(speed)
        view_radius = float(view_radius)
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed: must be a positive number, got {speed!r}")
        if not (math.isfinite(view_radius) and view_radius > speed):
            raise ValueError(f"view_radius: must exceed the speed ({speed}), got {view_radius!r}")
        if replan not in REPLAN_POLICIES:
            raise ValueError(f"replan: must be one of {REPLAN_POLICIES}, got {replan!r}")
        p = (float(position[0]), float(position[1]))
        if not (math.isfinite(p[0]) and math.isfinite(p[1]) and terrain.in_bounds(p)):
            raise ValueError(f"position: must lie in the terrain rectangle, got {p}")
        if terrain.contains(p):
            raise ValueError(f"position: lies inside an obstacle: {p}")
        self.terrain = terrain
        self.speed = speed
        self.view_radius = view_radius
        self.replan = replan
        self.memory = memory if memory is not None else TerrainMemory(terrain)
        self.links = LinkGraph(self.memory)
        self.known = KnownParts(self.memory)
        self.path_manager = PathManager(
            self.memory,
            self.links,
            self.known,
            replan=replan,
            view_radius=view_radius,
            edge_follow_limit=max(16, math.ceil(8 * view_radius / speed)),
        )
        self._p = p
        self.distance_walked = 0.0
        self.status = ExplorerStatus.IDLE
        self.events: deque[Event] = deque(maxlen=EVENTS_KEPT)
        self.steps = 0
        self.timers = {"memory": 0.0, "links": 0.0, "planning": 0.0, "step": 0.0}
        self._mode = "idle"
        self._final: tuple[float, float] | None = None  # the goal of go_to / return_home
        self._leg: tuple[float, float] | None = None  # what steps 1-4 head for now
        self._leg_index: int | None = None  # frontier point of the leg (explore, search)
        self._route: list[tuple[float, float]] = []
        self._heading: tuple[float, float] | None = None
        self._nudged = False
        self._last_step: tuple[float, float] | None = None
        self._straight: tuple[tuple[float, float], int] | None = None  # (goal, version) clear
        self._blocker: tuple[Any, ...] | None = None
        self._blocked_at: tuple[float, float] | None = None
        self._no_straight_until = -1
        self._leg_blocked = 0
        self._frontier: Frontier | None = None
        self._search_structure: tuple[int, ...] | None = None
        self._search_count = 0
        self._visited: set[tuple[float, float]] = set()
        self._return_blocked_at: tuple[float, float] | None = None
        self._foreign = True
        # The packed collision tables, for `_free` (shared by the terrain's explorers).
        self._ktab = kernel_tables(terrain)
        self.memory.update(p, view_radius)
        self._my_version = self.memory.version

    # ------------------------------------------------------------------ state

    @property
    def position(self) -> np.ndarray:
        """``(2,)`` the current position (a copy)."""
        return np.array(self._p)

    @property
    def mode(self) -> str:
        """What the explorer is doing: ``"goto"``, ``"return"``, ``"explore"``, ``"search"`` or
        ``"idle"``."""
        return self._mode

    @property
    def route(self) -> list[tuple[float, float]]:
        """On the way home (`mode` ``"return"``): the points of the known path still ahead."""
        return list(self._route)

    @property
    def goal(self) -> tuple[float, float] | None:
        """The current goal of `go_to` / `return_home`, or None (exploring)."""
        return self._final

    def _event(self, kind: str, detail: Any = None) -> None:
        self.events.append(Event(self.steps, kind, detail))

    def link_graph(self) -> nx.Graph:
        """The link graph (a networkx copy, ``weight`` = length), brought up to date first."""
        self.links.update()
        return self.links.graph()

    @property
    def frontier(self) -> Frontier:
        """The exploration lattice (made on first use)."""
        if self._frontier is None:
            self._frontier = Frontier(self.terrain, self.view_radius)
        return self._frontier

    # ------------------------------------------------------------------ goals

    def go_to(self, goal: Any) -> None:
        """Head for ``goal`` through unknown terrain (steps 1-4; see the module docstring)."""
        g = (float(goal[0]), float(goal[1]))
        self._final = g
        self._route = []
        self._event("goal", g)
        if not (math.isfinite(g[0]) and math.isfinite(g[1]) and self.terrain.in_bounds(g)):
            self._mode = "idle"
            self.status = ExplorerStatus.UNREACHABLE
            self._event("unreachable", "outside the terrain")
            return
        self._start_leg("goto", g)
        if g == self._p:
            self._arrive()

    def _start_leg(self, mode: str, target: tuple[float, float], index: int | None = None) -> None:
        self._mode = mode
        self._leg = target
        self._leg_index = index
        self._straight = None
        self._blocker = None
        self._blocked_at = None
        self._no_straight_until = -1
        self._leg_blocked = 0
        self._visited.clear()
        self.path_manager.set_goal(target)
        self.status = ExplorerStatus.MOVING

    def end_links(self, point: Any) -> dict[int, float]:
        """Links of a temporary node at ``point`` (both link tests; call after `link_graph`).

        At the current position the open leg back to the last turning point counts too.
        """
        p = (float(point[0]), float(point[1]))
        if p == self._p:
            return self.path_manager.start_links(p)
        return self.links.end_links(p, near=self.view_radius)

    def direct_link(self, a: Any, b: Any) -> float | None:
        """Length of segment a-b if it passes both link tests (free, explored), else None.

        With `link_graph` and `end_links`, what `known_shortest_path` searches: the direct
        segment between the two temporary nodes.
        """
        a = (float(a[0]), float(a[1]))
        b = (float(b[0]), float(b[1]))
        seg = np.array([[a[0], a[1], b[0], b[1]]])
        covered, _ = coverage_of_segments(seg, self.memory.all_capsules())
        if covered[0] and self.terrain.is_free(a, b):
            return math.dist(a, b)
        return None

    def known_shortest_path(self, a: Any, b: Any) -> tuple[float, list[tuple[float, float]]]:
        """The shortest path from ``a`` to ``b`` through the link graph and temporary end links.

        Returns:
            ``(length, points)`` from ``a`` to ``b``, or ``(inf, [])`` when there is none.
        """
        pa = (float(a[0]), float(a[1]))
        pb = (float(b[0]), float(b[1]))
        if pa == pb:
            return 0.0, [pa, pb]
        clock = time.perf_counter()
        self.links.update()
        self.timers["links"] += time.perf_counter() - clock
        clock = time.perf_counter()
        start = self.end_links(pa)
        goal = self.end_links(pb)
        direct = self.direct_link(pa, pb)
        length, nodes = shortest_verified(self.links, start, goal, direct)
        self.timers["planning"] += time.perf_counter() - clock
        if not nodes:
            return math.inf, []
        points = [pa, *(self.links.position(u) for u in nodes[1:-1]), pb]
        return length, points

    def return_home(self, home: Any) -> float:
        """Start the way home; returns its known-optimal length (see the module docstring)."""
        h = (float(home[0]), float(home[1]))
        self._final = h
        self._event("goal", h)
        if h == self._p:
            self._mode = "return"
            self._route = []
            self._arrive()
            return 0.0
        if not (math.isfinite(h[0]) and math.isfinite(h[1]) and self.terrain.in_bounds(h)):
            self._mode = "idle"
            self.status = ExplorerStatus.UNREACHABLE
            self._event("unreachable", "outside the terrain")
            return math.inf
        length, points = self.known_shortest_path(self._p, h)
        if not points:
            self._event("home_path", math.inf)
            self._start_leg("goto", h)
            return math.inf
        self._mode = "return"
        self._route = points[1:]
        self._leg = h
        self.status = ExplorerStatus.MOVING
        self._event("home_path", length)
        return length

    def explore(self) -> None:
        """Visit frontier points one after another until the terrain is explored."""
        self._final = None
        self._route = []
        self._event("goal", "explore")
        self._next_frontier("explore")

    # ------------------------------------------------------------------ frontier legs

    def _next_frontier(self, mode: str, *, try_goal: bool = True) -> None:
        """Start the leg to the next open frontier point (or finish exploring / searching)."""
        frontier = self.frontier
        frontier.update(self.memory)
        if mode == "search" and try_goal and self._search_retry():
            # First: can the real goal be planned to now? (Then the goal leg resumes.)
            assert self._final is not None
            self._start_leg("goto", self._final)
            got = self._leg_target(self._p)
            if not isinstance(got, str):
                return
            if got == UNREACHABLE:
                self._give_up("inside an obstacle")
                return
        i = frontier.nearest(self._p)
        if i is None:
            if mode == "explore":
                self._mode = "idle"
                self.status = ExplorerStatus.EXPLORED
                self._event("explored")
            else:
                self._give_up("no route: the reachable terrain is explored")
            return
        point = (float(frontier.points[i, 0]), float(frontier.points[i, 1]))
        self._start_leg(mode, point, i)
        self._event("explore_goal" if mode == "explore" else "searching", point)

    def _search_retry(self) -> bool:
        """Whether to try planning to the real goal again while searching.

        Only when the memory has learnt new structure since the last try (a new node or a newly
        explored edge: what a new route needs), or after every 8 frontier points otherwise (new
        links through the grown explored area).
        """
        mem = self.memory
        structure = (len(mem.vertex_nodes()), len(mem.fully_explored_edges()), mem.n_nodes)
        self._search_count += 1
        if structure != self._search_structure or self._search_count >= 8:
            self._search_structure = structure
            self._search_count = 0
            return True
        return False

    def _give_up(self, why: str) -> None:
        self._mode = "idle"
        self.status = ExplorerStatus.UNREACHABLE
        self._event("unreachable", why)

    def _arrive(self) -> None:
        self._mode = "idle"
        self.status = ExplorerStatus.REACHED
        self._event("goal_reached", self._p)

    # ------------------------------------------------------------------ one step

    def _straight_blocked(self, p: tuple[float, float], g: tuple[float, float]) -> bool:
        """Step 3's test: does segment p-g cross a known obstacle part (cached, see below)?"""
        if self._blocked_at == p or self.steps < self._no_straight_until:
            # A step straight on proved blocked by a part the memory has not recorded (e.g. an
            # edge whose end in view is hidden): the path manager drives for a while.
            return True
        version = self.memory.parts_version  # the verdict depends on the known parts only
        straight_on = self._straight is not None and self._straight[0] == g and self._heading == g
        # Moving straight on towards g with nothing new learnt: p-g lies on the segment that was
        # clear, so it still is.
        if straight_on and self._straight == (g, version):
            return False
        if self._blocker is not None and self.known.still_blocks(self._blocker, p, g):
            return True
        if straight_on and not self._foreign:
            # Clear at the last step, and since then only this step's update added known parts:
            # all within the view radius of p, so only that much of p-g can meet them.
            d = math.dist(p, g)
            reach = self.view_radius * 1.001 + self.speed
            if d > reach:
                f = reach / d
                q = (p[0] + (g[0] - p[0]) * f, p[1] + (g[1] - p[1]) * f)
                self._blocker = self.known.blocker(p, q)
                if self._blocker is None:
                    self._straight = (g, version)
                    return False
                return True
        self._foreign = False
        self._blocker = self.known.blocker(p, g)
        if self._blocker is None:
            self._straight = (g, version)
            return False
        return True

    def _leg_target(self, p: tuple[float, float]) -> tuple[float, float] | str:
        """Steps 1, 3 and 4 for the current leg: the point to head for, or a verdict."""
        g = self._leg
        assert g is not None
        if math.dist(p, g) <= self.speed and self._free(p, g):
            return g  # step 1: this step ends on the goal
        pm = self.path_manager
        if not self._straight_blocked(p, g) and not pm.holds_straight(p):
            pm.deactivate()
            return g
        before = pm.plans
        clock = time.perf_counter()
        got = pm.target(p)
        self.timers["planning"] += time.perf_counter() - clock
        if got == ROUND_CORNER:
            corner = self._round_corner(p)
            if corner is not None:
                return corner
            pm.corner_failed()
            got = pm.target(p)
        if pm.plans != before:
            self._event("planned", next(reversed(pm.reasons)) if pm.reasons else None)
        return got

    def step(self) -> np.ndarray:
        """One iteration (module docstring); returns the velocity (the displacement made)."""
        if self.status is not _MOVING:
            return np.zeros(2)
        clock = time.perf_counter
        start = clock()
        self.steps += 1
        p = self._p
        mem = self.memory
        foreign = mem.version != self._my_version  # merged from another memory
        learnt = mem.update(p, self.view_radius)  # step 2
        timers = self.timers
        timers["memory"] += clock() - start
        if foreign:
            self._foreign = True  # known parts may have appeared anywhere
        if learnt or foreign:
            self._visited.clear()
            self._leg_blocked = 0
        elif self._mode != "return":
            # Back where it already stood with nothing learnt since: a loop that would repeat
            # for ever (the memory cannot learn what blocks it here). Give the leg up for now.
            if p in self._visited and self._mode != "idle":
                self._event("blocked", "loop")
                self._stuck()
            self._visited.add(p)
        target = self._decide(p)
        v = self._move(p, target) if target is not None else np.zeros(2)
        self._my_version = mem.version
        timers["step"] += clock() - start
        return v

    def _free(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """`Terrain.is_free` of segment a-b: its compiled kernel called directly (the same
        answers; `Terrain.is_free` decides where the kernel is unsure), as this runs a few times
        a step."""
        tables = self._ktab
        if tables is None:
            return True  # no obstacles
        code = free_kernel(a[0], a[1], b[0], b[1], tables)
        if code == UNSURE:
            return self.terrain.is_free(a, b)
        return code == FREE

    def _decide(self, p: tuple[float, float]) -> tuple[float, float] | None:
        """The point to head for this step, after handling reached / unreachable legs."""
        for _ in range(8):  # a leg may end and the next start within one step
            mode = self._mode
            if mode == "return":
                while self._route and self._route[0] == p:
                    self._route.pop(0)
                if not self._route:
                    self._arrive()
                    return None
                return self._route[0]
            if mode == "idle":
                return None
            if mode in ("explore", "search"):
                frontier = self.frontier
                frontier.update(self.memory)
                i = self._leg_index
                if i is not None and not frontier.open[i]:
                    self._next_frontier(mode)
                    continue
            got = self._leg_target(p)
            if got == UNREACHABLE:
                self._leg_unreachable(p)
                continue
            if got == NO_ROUTE:
                self._leg_no_route(p)
                continue
            assert not isinstance(got, str)
            return got
        return None

    def _leg_unreachable(self, p: tuple[float, float]) -> None:
        mode = self._mode
        if mode == "goto":
            self._give_up("inside an obstacle")
            return
        frontier = self.frontier
        if self._leg_index is not None:
            frontier.kill(self._leg_index)
        frontier.update(self.memory)
        self._next_frontier(mode)

    def _leg_no_route(self, p: tuple[float, float]) -> None:
        mode = self._mode
        if mode == "goto":
            self._event("searching", self._final)
            self._next_frontier("search", try_goal=False)
            return
        if self._leg_index is not None:
            self.frontier.kill(self._leg_index)
        self._next_frontier(mode)

    def _advance(
        self, p: tuple[float, float], w: tuple[float, float]
    ) -> tuple[tuple[float, float], bool] | None:
        """One free step from p towards w: ``(new position, nudged)``, or None if none is free."""
        is_free = self._free
        dx, dy = w[0] - p[0], w[1] - p[1]
        d = math.hypot(dx, dy)
        if d <= self.speed:
            return ((w, False) if is_free(p, w) else None) if d > 0 else (w, False)
        f = self.speed / d
        q = (p[0] + dx * f, p[1] + dy * f)
        # The step after this one ends on w: when w is an obstacle vertex (a corner of the path,
        # where segments graze the boundary), check that step now, so that rounding at q never
        # leaves the explorer short of w. Elsewhere (a goal, a cut node's point just off its
        # edge) the next step's own check suffices: a failure there is nudged or re-planned.
        last = d - self.speed <= self.speed and w in self.links._vertex_at
        if is_free(p, q) and (not last or is_free(q, w)):
            return q, False
        nx_, ny_ = -dy / d, dx / d
        scale = max(abs(q[0]), abs(q[1]), 1.0) * _ULP
        width, height = self.terrain.width, self.terrain.height
        for k in range(_NUDGE_STEPS):
            eps = scale * (1 << k)
            for sign in (1.0, -1.0):
                r = (
                    min(max(q[0] + sign * eps * nx_, 0.0), width),
                    min(max(q[1] + sign * eps * ny_, 0.0), height),
                )
                if is_free(p, r) and (not last or is_free(r, w)):
                    return r, True
        return None

    def _move(self, p: tuple[float, float], target: tuple[float, float]) -> np.ndarray:
        got = self._advance(p, target)
        if got is None and self._mode != "return":
            self._event("blocked", target)
            self._leg_blocked += 1
            if self._leg_blocked > _MAX_BLOCKED:
                self._stuck()
                return np.zeros(2)
            # The straight way (or the way to this point) is blocked by what is not known yet.
            if target == self._leg:
                self._blocked_at = p
                self._no_straight_until = self.steps + math.ceil(self.view_radius / self.speed)
                self.path_manager.forbid_at(p)
                corner = self._round_corner(p)
                if corner is not None:
                    target, got = corner, (corner, False)
            if got is None:
                alt = self._decide(p) if target == self._leg else self._replan_blocked(p)
                got = self._advance(p, alt) if alt is not None else None
                if got is not None:
                    target = alt  # type: ignore[assignment]
        if got is None:
            if self._mode == "return":
                # Cannot happen on a free known path; plan the way home again from here, and if
                # that is blocked too, go home as `go_to` does.
                self._event("blocked", target)
                assert self._final is not None
                if self._return_blocked_at == p:
                    self._start_leg("goto", self._final)
                else:
                    self._return_blocked_at = p
                    self.return_home(self._final)
            else:
                self._stuck()
            return np.zeros(2)
        q, nudged = got
        if target != self._heading or nudged or self._nudged:
            self.memory.record_position(p)  # a turning point: the direction changes here
        self._heading = target
        self._nudged = nudged
        dx, dy = q[0] - p[0], q[1] - p[1]
        self._last_step = (float(dx), float(dy))
        self.distance_walked += math.hypot(dx, dy)
        self._p = q
        if q == self._final and self._mode in ("goto", "return"):
            self.memory.update(q, self.view_radius)
            self._route = []
            self._arrive()
        return np.array((dx, dy))

    def _stuck(self) -> None:
        """No free step on this leg (or too many blocked ones): give the leg up for now.

        A goal leg goes searching (frontier points, trying the goal again from elsewhere); a
        frontier leg's point is dropped. Either way something finite shrinks, so this ends.
        """
        if self._mode == "goto":
            self._event("searching", self._final)
            self._next_frontier("search", try_goal=False)
        elif self._mode in ("explore", "search"):
            if self._leg_index is not None:
                self.frontier.kill(self._leg_index)
            self._next_frontier(self._mode)

    def _round_corner(self, p: tuple[float, float]) -> tuple[float, float] | None:
        """Half a step on along the last heading, when the way straight on from here is blocked.

        Standing exactly on a chain-end vertex, the explorer cannot see the vertex's edge that
        faces away from where it came (every sight line grazes it), so that edge cannot be learnt
        from here; going on a little round the corner (the direction it came in leaves a convex
        vertex outside its obstacle) brings it into view. Only when that half step is free.
        """
        if self._heading is None or self._last_step is None:
            return None
        dx, dy = self._last_step
        d = math.hypot(dx, dy)
        if d == 0.0:
            return None
        f = 0.5 * self.speed / d
        q = (p[0] + dx * f, p[1] + dy * f)
        if not self.terrain.in_bounds(q) or not self._free(p, q):
            return None
        return q

    def _replan_blocked(self, p: tuple[float, float]) -> tuple[float, float] | None:
        got = self.path_manager.blocked(p)
        if isinstance(got, str):
            return None
        return got
