"""How a forager moves: the navigation strategies a `Forager` drives.

A *strategy* (a forager's navigator) owns the forager's position, the distance it has walked and
whatever it knows of the terrain. The forager decides *where* to go (a patch, the nest, "explore");
the strategy decides *how*. Every strategy obeys one movement rule:

* each `step` moves at most ``speed``;
* when the current waypoint is at most ``speed`` away the step ends exactly on it, so a trajectory
  never cuts a corner (and a forager picks up food exactly at a patch, arrives exactly at the
  nest);
* every step is a free segment (`Terrain.is_free`): a forager never enters an obstacle.

The third rule needs care in floating point: a point computed part-way along a segment that runs
along an obstacle edge is rounded, and about half of such points land a hair inside the obstacle
(exact predicates see it). `advance` therefore checks each step and, when it fails, nudges the
intermediate point sideways by a few ulps until both the step and the rest of the way to the
waypoint (when that is within one step) are free.

The strategies
==============

``omniscient``
    Knows the terrain: walks `Terrain.shortest_path` to each goal. Its "explore" walks to random
    free points (drawn from the forager's generator). Its return length is the true optimum, the
    bound of every strategy's return; it knows the obstacles but not the food, so it bounds
    neither the time to find food nor food per distance.
``random``
    A correlated random walk of free steps, in straight legs: each leg lasts a geometric number
    of steps (mean ``mean_leg``), then the heading turns by a normal draw (``turn_sd``); a
    blocked or out-of-bounds step redraws the heading uniformly and starts a new leg. It builds a
    `TerrainMemory` as it walks (an update every step, a turning point where the heading changes,
    so the capsules are exactly the legs walked). Going to a goal and homing use the explorer's
    return rule, a shortest path through what it knows: the walker hands over to one
    `colony.explorer.Explorer` made on its own memory (kept for the walker's life, so that its
    link graph is updated incrementally) and walks its ``return_home`` route. Without the
    Explorer (it lives in another part), a **stand-in planner** is used (`TrailPlanner`, marked as
    such): Dijkstra on the walker's own trail.
``bug2``
    The classic Bug2 toward each goal: the m-line from where the goal was set to the goal; when a
    step is blocked, the hit point is kept and the obstacle boundary is followed (obstacle on the
    left, counter-clockwise along the ring) until the m-line is met closer to the goal than the hit
    point, where the direction to the goal leaves the obstacle. Coming back round to the hit point
    declares the goal unreachable. It keeps only the hit point and the m-line; of the true
    terrain it uses only its own collision test, the contact point of a blocked step and the
    outline of the obstacle it touches. It keeps no map, so its "known optimal return" is NaN.
``explorer``
    The paper's explorer (`colony.explorer.Explorer`), through a thin adapter at the end of this
    file; imported lazily.

The Strategy protocol
=====================

See `Strategy`. ``position``, ``distance_walked``, ``status`` and ``memory`` are read by the
forager and the model; ``go_to``, ``go_by_known``, ``explore`` and ``return_home`` set the current
goal; ``known_lengths`` ranks goals by the shortest known path (the forager's choice of a known
patch); ``step`` moves one step; ``share_map`` unites another forager's map into this one at the
nest.

Going to known food (issue 16): ``go_by_known`` walks the shortest known path to the goal when
one exists and returns its length, else goes as ``go_to`` does (through the unknown) and returns
``inf``. The explorer and the random walker know paths through their memory (the link graph the
way home uses); the omniscient walker knows the terrain (its path is the true one, so "known");
Bug2 knows none. ``known_lengths`` is None for the strategies that keep no memory (omniscient,
Bug2): the forager then ranks patches by straight-line distance, as before.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from colony.geometry.jit import njit

if TYPE_CHECKING:
    from colony.explorer.memory import TerrainMemory
    from colony.terrain.terrain import Terrain

__all__ = [
    "STRATEGIES",
    "Bug2Strategy",
    "ExplorerStrategy",
    "OmniscientStrategy",
    "RandomWalkStrategy",
    "Status",
    "Strategy",
    "StrategyUnavailableError",
    "TrailPlanner",
    "advance",
    "explorer_class",
    "make_strategy",
]

Point = tuple[float, float]

_ULP = 2.0**-52
# Largest sideways nudge tried, relative to the coordinates' scale (2**_NUDGE_STEPS ulps).
_NUDGE_STEPS = 40


class Status(Enum):
    """What a strategy is doing about its current goal (the explorer's status, by name)."""

    IDLE = "idle"
    MOVING = "moving"
    REACHED = "reached"
    UNREACHABLE = "unreachable"
    EXPLORED = "explored"


class StrategyUnavailableError(RuntimeError):
    """A strategy whose implementation is not installed (the explorer before it lands)."""


@runtime_checkable
class Strategy(Protocol):
    """The navigator a `Forager` drives (one object per forager, holding its own knowledge).

    Attributes:
        position: ``(2,)`` current position (a copy; the strategy moves it in `step`).
        distance_walked: Total length of all steps so far.
        status: `Status` of the current goal: ``MOVING`` while under way, ``REACHED`` once the
            last step ended on the goal, ``UNREACHABLE`` when the strategy gave the goal up (in
            bounded time), ``EXPLORED`` when `explore` has nothing left to explore, ``IDLE``
            before any goal.
        memory: The strategy's `TerrainMemory`, or None when it keeps no map (omniscient, bug2).
    """

    position: np.ndarray
    distance_walked: float
    status: Status
    memory: TerrainMemory | None

    def go_to(self, goal: Any) -> None:
        """Head for a point; `status` becomes ``MOVING`` (or ``REACHED``/``UNREACHABLE``)."""
        ...

    def go_by_known(self, goal: Any) -> float:
        """Head for a point by the shortest known path, or as `go_to` where none is known.

        Returns:
            The known path's length (it is walked exactly), or ``inf`` (it went optimistically).
        """
        ...

    def known_lengths(self, goals: list[Point]) -> list[float] | None:
        """Length of the shortest known path from here to each goal (``inf`` where none is
        known), or None when the strategy keeps no memory to know paths by."""
        ...

    def explore(self) -> None:
        """Wander in the strategy's own way until given another goal (or ``EXPLORED``)."""
        ...

    def return_home(self, home: Any) -> float:
        """Head for the nest; returns the known-optimal return length (NaN if it knows none)."""
        ...

    def step(self) -> np.ndarray:
        """Move one step (a free segment of length at most ``speed``); returns the velocity."""
        ...

    def share_map(self, other: Strategy) -> bool:
        """Unite another strategy's map into this one; whether anything was learned."""
        ...


# ====================================================================== movement


def advance(terrain: Terrain, p: Point, w: Point, speed: float) -> tuple[Point, bool] | None:
    """One step from ``p`` toward waypoint ``w`` under the movement rule.

    Args:
        terrain: The terrain (for the free-step test).
        p: Current position.
        w: Current waypoint.
        speed: Longest step.

    Returns:
        ``(new position, reached w)``, or None when no free step toward ``w`` exists (the
        segment ``p``-``w`` was not free to begin with).
    """
    dx, dy = w[0] - p[0], w[1] - p[1]
    d = math.hypot(dx, dy)
    if d <= speed:
        return (w, True) if terrain.is_free(p, w) else None
    f = speed / d
    q = (p[0] + dx * f, p[1] + dy * f)
    last = d - speed <= speed  # the step after this one ends on w: check it now
    if terrain.is_free(p, q) and (not last or terrain.is_free(q, w)):
        return q, False
    # Nudge q sideways (both ways, growing by powers of two from one ulp of the scale).
    nx, ny = -dy / d, dx / d
    scale = max(abs(q[0]), abs(q[1]), 1.0) * _ULP
    for k in range(_NUDGE_STEPS):
        eps = scale * (1 << k)
        for sign in (1.0, -1.0):
            r = (q[0] + sign * eps * nx, q[1] + sign * eps * ny)
            if terrain.is_free(p, r) and (not last or terrain.is_free(r, w)):
                return r, False
    return None


def random_free_point(terrain: Terrain, rng: np.random.Generator, tries: int = 10_000) -> Point:
    """A point uniform in the terrain rectangle, not inside an obstacle."""
    for _ in range(tries):
        x, y = rng.random(2)
        p = (float(x) * terrain.width, float(y) * terrain.height)
        if not terrain.contains(p):
            return p
    raise RuntimeError("random_free_point: no free point found (is the terrain all obstacle?)")


class _Walker:
    """Shared state and waypoint following of the built-in strategies."""

    def __init__(
        self,
        terrain: Terrain,
        position: Any,
        *,
        speed: float,
        view_radius: float,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.terrain = terrain
        self._p: Point = (float(position[0]), float(position[1]))
        self.speed = float(speed)
        self.view_radius = float(view_radius)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.distance_walked = 0.0
        self.status = Status.IDLE
        self.memory: TerrainMemory | None = None
        self._route: list[Point] = []
        self._goal: Point | None = None
        self._exploring = False

    @property
    def position(self) -> np.ndarray:
        """``(2,)`` the current position."""
        return np.array(self._p)

    @property
    def xy(self) -> Point:
        """The current position as a tuple (what the forager reads after every step)."""
        return self._p

    @property
    def goal(self) -> Point | None:
        """The current goal (None while exploring without one)."""
        return self._goal

    def share_map(self, other: Strategy) -> bool:
        """Unite the other's memory into this one (only strategies with a memory learn)."""
        if self.memory is None or other.memory is None or other.memory is self.memory:
            return False
        return bool(self.memory.merge(other.memory))

    def _move_to(self, q: Point) -> np.ndarray:
        v = np.array((q[0] - self._p[0], q[1] - self._p[1]))
        self.distance_walked += math.hypot(v[0], v[1])
        self._p = q
        return v

    def _follow(self) -> tuple[np.ndarray, bool] | None:
        """One step along the route; ``(velocity, reached a waypoint)`` or None if blocked."""
        if not self._route:
            return np.zeros(2), False
        res = advance(self.terrain, self._p, self._route[0], self.speed)
        if res is None:
            return None
        q, reached = res
        if reached:
            self._route.pop(0)
        return self._move_to(q), reached


# ====================================================================== omniscient


class OmniscientStrategy(_Walker):
    """Knows the terrain: true shortest paths to every goal (the bound of the return, not of food
    per distance: it does not know where the food is)."""

    name = "omniscient"

    def go_to(self, goal: Any) -> None:
        """Plan the true shortest path to ``goal``."""
        self._exploring = False
        self._plan(goal)

    def go_by_known(self, goal: Any) -> float:
        """As `go_to` (it knows the terrain); returns the true shortest path's length."""
        self._exploring = False
        return self._plan(goal)

    def known_lengths(self, goals: list[Point]) -> list[float] | None:
        """None: it keeps no memory (patches are ranked by straight-line distance)."""
        return None

    def _plan(self, goal: Any) -> float:
        g = (float(goal[0]), float(goal[1]))
        self._goal = g
        if g == self._p:
            self._route = []
            self.status = Status.REACHED
            return 0.0
        length, points = self.terrain.shortest_path(self._p, g)
        if not math.isfinite(length):
            self._route = []
            self.status = Status.UNREACHABLE
            return math.inf
        self._route = [(float(x), float(y)) for x, y in points[1:]]
        self._route[-1] = g
        self.status = Status.MOVING
        return float(length)

    def return_home(self, home: Any) -> float:
        """Plan the true shortest path home; returns its length (known = true here)."""
        self._exploring = False
        return self._plan(home)

    def explore(self) -> None:
        """Walk to random free points, one after another."""
        self._exploring = True
        self._next_random_goal()

    def _next_random_goal(self) -> None:
        for _ in range(100):
            if math.isfinite(self._plan(random_free_point(self.terrain, self.rng))):
                if self.status is Status.MOVING:
                    return
        self.status = Status.EXPLORED

    def step(self) -> np.ndarray:
        """One step along the planned path."""
        if self.status is not Status.MOVING:
            return np.zeros(2)
        res = self._follow()
        if res is None:  # cannot happen on a free path; replan once from here
            assert self._goal is not None
            self._plan(self._goal)
            res = self._follow() if self.status is Status.MOVING else None
            if res is None:
                self.status = Status.UNREACHABLE
                return np.zeros(2)
        v, _ = res
        if not self._route:
            if self._exploring:
                self._next_random_goal()
            else:
                self.status = Status.REACHED
        return v


# ====================================================================== random walk


class TrailPlanner:
    """**Stand-in** for the explorer's return rule until `colony.explorer.Explorer` exists.

    The known graph: the walker's own trail (its positions, thinned to every ``k``-th, with every
    position kept where the thinned link would not be free), plus the start and the goal. Two
    nodes are linked when they are at most the view radius apart and the segment is free. Every
    such segment lies in the explored area, because a trail point's whole view disc lies in its
    capsules; so a link passes both of the paper's link tests. Dijkstra (scipy) gives the known
    optimum; the walker walks exactly that path, so its return length equals it.

    Attributes:
        terrain: The terrain.
        radius: The view radius (the longest link).
    """

    def __init__(self, terrain: Terrain, radius: float, thin: int) -> None:
        self.terrain = terrain
        self.radius = float(radius)
        self.thin = max(1, int(thin))

    def route(self, trail: list[Point], start: Point, goal: Point) -> tuple[float, list[Point]]:
        """The shortest known path from ``start`` to ``goal``: ``(length, points after start)``.

        ``(inf, [])`` when the goal is not linked to the known graph.
        """
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import dijkstra
        from scipy.spatial import cKDTree

        if start == goal:
            return 0.0, []
        pts = np.asarray(trail, dtype=np.float64)
        keep = np.zeros(len(pts), dtype=bool)
        keep[:: self.thin] = True
        keep[-1] = True
        idx = np.flatnonzero(keep)
        if len(idx) > 1:
            ok = self.terrain.segments_free(pts[idx[:-1]], pts[idx[1:]])
            for a, b in zip(idx[:-1][~ok], idx[1:][~ok], strict=True):
                keep[a:b] = True
        nodes = np.concatenate([[start], pts[keep], [goal]])
        _, first = np.unique(nodes, axis=0, return_index=True)
        first.sort()  # distinct nodes, in order: start first
        nodes = nodes[first]
        if tuple(nodes[-1]) != goal:  # the goal is a trail point
            where = np.flatnonzero((nodes[:, 0] == goal[0]) & (nodes[:, 1] == goal[1]))
            nodes = np.concatenate([np.delete(nodes, where, axis=0), [goal]])
        n = len(nodes)
        pairs = cKDTree(nodes).query_pairs(self.radius, output_type="ndarray")
        if len(pairs) == 0:
            return math.inf, []
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        free = self.terrain.segments_free(nodes[pairs[:, 0]], nodes[pairs[:, 1]])
        pairs = pairs[free]
        lengths = np.hypot(*(nodes[pairs[:, 0]] - nodes[pairs[:, 1]]).T)
        graph = csr_matrix(
            (
                np.concatenate([lengths, lengths]),
                (np.r_[pairs[:, 0], pairs[:, 1]], np.r_[pairs[:, 1], pairs[:, 0]]),
            ),
            shape=(n, n),
        )
        s, g = 0, n - 1
        dist, pred = dijkstra(graph, directed=True, indices=s, return_predecessors=True)
        if not math.isfinite(dist[g]):
            return math.inf, []
        path = []
        u = g
        while u != s:
            path.append((float(nodes[u, 0]), float(nodes[u, 1])))
            u = int(pred[u])
        path.reverse()
        path[-1] = goal
        return float(dist[g]), path


class RandomWalkStrategy(_Walker):
    """A correlated random walk that learns a `TerrainMemory`; homes by the known shortest path.

    Args:
        terrain: The terrain.
        position: Start (the nest).
        speed: Step length of the walk (and longest step).
        view_radius: The view radius of its memory updates.
        rng: Its random generator (heading draws).
        replan: Passed to the Explorer it hands over to for goals.
        turn_sd: Standard deviation of the heading change between legs, radians.
        mean_leg: Mean number of steps of a straight leg.
    """

    name = "random"

    def __init__(
        self,
        terrain: Terrain,
        position: Any,
        *,
        speed: float,
        view_radius: float,
        rng: np.random.Generator | None = None,
        replan: str = "eager",
        turn_sd: float = 0.6,
        mean_leg: float = 6.0,
    ) -> None:
        super().__init__(terrain, position, speed=speed, view_radius=view_radius, rng=rng)
        from colony.explorer.memory import TerrainMemory

        self.replan = replan
        self.turn_sd = float(turn_sd)
        self.mean_leg = max(1.0, float(mean_leg))
        self.memory = TerrainMemory(terrain)
        self.memory.update(self._p, self.view_radius)
        self._heading = float(self.rng.uniform(0.0, 2.0 * math.pi))
        self._leg_left = 0
        self._dir: float | None = None  # heading of the last walked step (None: not walking)
        # The trail is the stand-in planner's known graph, read only when there is no Explorer:
        # kept then only, as it grew by a point per step for ever (issue 21 item 7).
        self._keep_trail = explorer_class() is None
        self._trail: list[Point] = [self._p]
        self._explorer: Any = None  # one Explorer on this memory, kept so its links stay up to date
        self._delegate: Any = None  # the Explorer while it walks a route for the walker
        self._planner = TrailPlanner(terrain, view_radius, max(1, int(view_radius / (2 * speed))))

    # ---------------------------------------------------------------- goals

    def explore(self) -> None:
        """Random-walk from here."""
        self._exploring = True
        self._goal = None
        self._route = []
        self._delegate = None
        self.status = Status.MOVING

    def go_to(self, goal: Any) -> None:
        """Go to ``goal`` by the shortest known path (explorer rule)."""
        self._head_for(goal)

    def go_by_known(self, goal: Any) -> float:
        """As `go_to` (which already takes the known path when there is one); its length."""
        return self._head_for(goal)

    def known_lengths(self, goals: list[Point]) -> list[float] | None:
        """The Explorer's shortest known paths from here (the stand-in planner's without it)."""
        explorer = self._planning_explorer()
        out = []
        for goal in goals:
            g = (float(goal[0]), float(goal[1]))
            if g == self._p:
                out.append(0.0)
            elif explorer is not None:
                out.append(float(explorer.known_shortest_path(self._p, g)[0]))
            else:
                out.append(float(self._planner.route(self._trail, self._p, g)[0]))
        return out

    def return_home(self, home: Any) -> float:
        """Home by the shortest known path; returns its length."""
        return self._head_for(home)

    def _planning_explorer(self) -> Any:
        """The Explorer on this memory, made or moved here (None when there is no Explorer)."""
        explorer = explorer_class()
        if explorer is None:
            return None
        if self._explorer is None:
            self._explorer = explorer(
                self.terrain,
                self.position,
                speed=self.speed,
                view_radius=self.view_radius,
                replan=self.replan,
                memory=self.memory,
            )
        else:
            _relocate(self._explorer, self._p)
        self.memory.record_position(self._p)  # the walk's direction changes here
        return self._explorer

    def _head_for(self, goal: Any) -> float:
        self._exploring = False
        g = (float(goal[0]), float(goal[1]))
        self._goal = g
        self._route = []
        self._delegate = None
        if g == self._p:
            self.status = Status.REACHED
            return 0.0
        explorer = self._planning_explorer()
        if explorer is not None:
            self._delegate = explorer
            length = float(self._delegate.return_home(g))
            self.status = _status_of(self._delegate.status)
            return length
        length, route = self._planner.route(self._trail, self._p, g)
        if not math.isfinite(length):
            self.status = Status.UNREACHABLE
            return math.inf
        self._route = route
        self.status = Status.MOVING
        return length

    # ---------------------------------------------------------------- moving

    def step(self) -> np.ndarray:
        """One step of the walk, of the route, or of the Explorer it handed over to."""
        if self.status is not Status.MOVING:
            return np.zeros(2)
        if self._exploring:
            v = self._walk_step()
            self.memory.update(self._p, self.view_radius)
            if self._keep_trail:
                self._trail.append(self._p)
            return v
        self._dir = None
        if self._delegate is not None:
            before = self._p
            self._delegate.step()
            q = tuple(float(c) for c in self._delegate.position)
            v = self._move_to((q[0], q[1]))
            self.status = _status_of(self._delegate.status)
            if self._keep_trail:
                self._trail.append(self._p)
            if before != self._p:
                self._heading = math.atan2(v[1], v[0])
            return v
        res = self._follow()
        if res is None:
            self.status = Status.UNREACHABLE
            return np.zeros(2)
        v, turned = res
        self.memory.update(self._p, self.view_radius)
        if turned:
            self.memory.record_position(self._p)
        if self._keep_trail:
            self._trail.append(self._p)
        if v[0] or v[1]:
            self._heading = math.atan2(v[1], v[0])
        if not self._route:
            self.status = Status.REACHED
        return v

    def _walk_step(self) -> np.ndarray:
        p = self._p
        heading = self._heading
        if self._leg_left <= 0:
            heading += float(self.rng.normal(0.0, self.turn_sd))
            self._leg_left = int(self.rng.geometric(1.0 / self.mean_leg))
        for _ in range(32):
            q = (p[0] + self.speed * math.cos(heading), p[1] + self.speed * math.sin(heading))
            if self.terrain.in_bounds(q) and self.terrain.is_free(p, q):
                break
            heading = float(self.rng.uniform(0.0, 2.0 * math.pi))
            self._leg_left = int(self.rng.geometric(1.0 / self.mean_leg))
        else:
            return np.zeros(2)  # boxed in for this step (never seen in practice)
        if heading != self._dir:
            self.memory.record_position(p)  # a turning point: the heading changes here
        self._heading = self._dir = heading
        self._leg_left -= 1
        return self._move_to(q)


# ====================================================================== Bug2


class Bug2Strategy(_Walker):
    """Bug2 toward each goal (Lumelsky and Stepanov): m-line, hit point, boundary following."""

    name = "bug2"

    def __init__(
        self,
        terrain: Terrain,
        position: Any,
        *,
        speed: float,
        view_radius: float,
        rng: np.random.Generator | None = None,
    ) -> None:
        super().__init__(terrain, position, speed=speed, view_radius=view_radius, rng=rng)
        self._start: Point = self._p
        self._following = False
        self._edge = -1  # edge being followed, towards edges[e, 1]
        self._hit: Point = self._p
        self._hit_edge = -1
        self._hit_dist = math.inf
        self._walked = 0  # edges fully walked since the hit
        self._leave: Point | None = None
        self._stuck = 0
        self._tol = 1e-9 * max(terrain.width, terrain.height)

    # ---------------------------------------------------------------- goals

    def go_to(self, goal: Any) -> None:
        """Start Bug2 toward ``goal`` (the m-line starts here)."""
        self._exploring = False
        self._set_goal(goal)

    def _set_goal(self, goal: Any) -> None:
        self._goal = (float(goal[0]), float(goal[1]))
        self._start = self._p
        self._following = False
        self._stuck = 0
        self.status = Status.REACHED if self._goal == self._p else Status.MOVING

    def go_by_known(self, goal: Any) -> float:
        """As `go_to`: Bug2 knows no path, so it always goes optimistically (``inf``)."""
        self.go_to(goal)
        return math.inf

    def known_lengths(self, goals: list[Point]) -> list[float] | None:
        """None: Bug2 keeps no memory."""
        return None

    def return_home(self, home: Any) -> float:
        """Bug2 toward the nest; Bug2 keeps no map, so the known optimum is NaN."""
        self.go_to(home)
        return math.nan

    def explore(self) -> None:
        """Bug2 toward random free points, one after another."""
        self._exploring = True
        self._set_goal(random_free_point(self.terrain, self.rng))

    # ---------------------------------------------------------------- moving

    def step(self) -> np.ndarray:
        """One Bug2 step."""
        if self.status is not Status.MOVING:
            return np.zeros(2)
        before = self._p
        outcome = self._boundary_step() if self._following else self._line_step()
        self._stuck = self._stuck + 1 if self._p == before and outcome is None else 0
        if self._stuck > 3:
            outcome = Status.UNREACHABLE
        if outcome is not None:
            if self._exploring:
                self._set_goal(random_free_point(self.terrain, self.rng))
            else:
                self.status = outcome
        return np.array((self._p[0] - before[0], self._p[1] - before[1]))

    def _line_step(self) -> Status | None:
        p, g = self._p, self._goal
        assert g is not None
        dx, dy = g[0] - p[0], g[1] - p[1]
        d = math.hypot(dx, dy)
        q = g if d <= self.speed else (p[0] + dx * self.speed / d, p[1] + dy * self.speed / d)
        if self.terrain.is_free(p, q):
            self._move_to(q)
            return Status.REACHED if q == g else None
        self._hit_obstacle(q)
        return None

    def _hit_obstacle(self, q: Point) -> None:
        """The step p-q is blocked: move to the contact point and start following."""
        p = self._p
        contact = _first_contact(self.terrain, p, q)
        if contact is None:
            return
        e, t = contact
        dx, dy = q[0] - p[0], q[1] - p[1]
        v_end = self.terrain.vertices[self.terrain.edges[e, 1]]
        end = (float(v_end[0]), float(v_end[1]))
        for f in (1.0, 1 - 1e-12, 1 - 1e-9, 1 - 1e-6, 1 - 1e-3, 0.5, 0.0):
            h = (p[0] + dx * t * f, p[1] + dy * t * f)
            if self.terrain.is_free(p, h) and self.terrain.is_free(h, end):
                break
        else:
            return
        self._move_to(h)
        self._following = True
        self._edge = e
        self._hit = h
        self._hit_edge = e
        assert self._goal is not None
        self._hit_dist = math.dist(h, self._goal)
        self._walked = 0
        self._leave = None

    def _boundary_step(self) -> Status | None:
        terrain = self.terrain
        g = self._goal
        assert g is not None
        e = self._edge
        v = int(terrain.edges[e, 1])
        vpt = (float(terrain.vertices[v, 0]), float(terrain.vertices[v, 1]))
        if self._walked > 0 and e == self._hit_edge:
            return Status.UNREACHABLE  # round the obstacle and back on the hit edge
        if self._walked > terrain.n_vertices + 2:
            return Status.UNREACHABLE  # a safety bound; the test above comes first
        if self._leave is None:
            self._leave = self._leave_point(e, vpt)
        leaving = self._leave is not None
        target = self._leave if self._leave is not None else vpt
        res = advance(terrain, self._p, target, self.speed)
        if res is None and leaving:  # the leave point cannot be walked to: follow on
            self._leave, leaving, target = None, False, vpt
            res = advance(terrain, self._p, target, self.speed)
        if res is None:
            return None
        q, reached = res
        self._move_to(q)
        if reached:
            self._leave = None
            if leaving:
                self._following = False
                return Status.REACHED if q == g else None
            self._edge = v  # edge v starts at vertex v
            self._walked += 1
        return None

    def _leave_point(self, e: int, vpt: Point) -> Point | None:
        """Where the rest of edge ``e`` (from here to ``vpt``) meets the m-line, if Bug2 leaves."""
        p, g, s = self._p, self._goal, self._start
        assert g is not None
        rx, ry = vpt[0] - p[0], vpt[1] - p[1]
        sx, sy = g[0] - s[0], g[1] - s[1]
        denom = rx * sy - ry * sx
        if denom == 0.0:
            return None
        qx, qy = s[0] - p[0], s[1] - p[1]
        t = (qx * sy - qy * sx) / denom
        u = (qx * ry - qy * rx) / denom
        if not (0.0 <= t <= 1.0 and 0.0 <= u <= 1.0):
            return None
        x = (p[0] + t * rx, p[1] + t * ry)
        if math.dist(x, g) >= self._hit_dist - self._tol:
            return None
        a = self.terrain.vertices[self.terrain.edges[e, 0]]
        ex, ey = vpt[0] - float(a[0]), vpt[1] - float(a[1])
        dgx, dgy = g[0] - x[0], g[1] - x[1]
        if ex * dgy - ey * dgx >= 0.0:
            return None  # the goal lies on the obstacle's side of the edge: cannot leave here
        # Step off the edge to its outer side by a hair, so the leave point is surely free.
        norm = math.hypot(ex, ey)
        off = self._tol
        return (x[0] + ey / norm * off, x[1] - ex / norm * off)


def _first_contact(terrain: Terrain, p: Point, q: Point) -> tuple[int, float] | None:
    """The first edge the segment p-q enters its obstacle through, and where (parameter t)."""
    rx, ry = q[0] - p[0], q[1] - p[1]
    length = math.hypot(rx, ry)
    mid = ((p[0] + q[0]) / 2, (p[1] + q[1]) / 2)
    cands = terrain.edges_in_circle(mid, length / 2 * (1 + 1e-9) + 1e-12)
    best: tuple[float, int] | None = None
    nearest: tuple[float, int] | None = None
    verts = terrain.vertices
    for e in cands.tolist():
        a = verts[terrain.edges[e, 0]]
        b = verts[terrain.edges[e, 1]]
        ax, ay = float(a[0]), float(a[1])
        sx, sy = float(b[0]) - ax, float(b[1]) - ay
        dist = _point_segment_distance(p, (ax, ay), (sx, sy))
        if nearest is None or (dist, e) < nearest:
            nearest = (dist, e)
        entering = sx * ry - sy * rx  # > 0: from the outer (right) side to the inner (left)
        if entering <= 0.0:
            continue
        denom = rx * sy - ry * sx
        wx, wy = ax - p[0], ay - p[1]
        t = (wx * sy - wy * sx) / denom
        u = (wx * ry - wy * rx) / denom
        if -1e-9 <= t <= 1 + 1e-9 and -1e-9 <= u <= 1 + 1e-9:
            t = min(max(t, 0.0), 1.0)
            if best is None or (t, e) < best:
                best = (t, e)
    if best is not None:
        return best[1], best[0]
    if nearest is not None:
        return nearest[1], 0.0
    return None


def _point_segment_distance(p: Point, a: Point, s: Point) -> float:
    ss = s[0] * s[0] + s[1] * s[1]
    t = 0.0 if ss == 0 else ((p[0] - a[0]) * s[0] + (p[1] - a[1]) * s[1]) / ss
    t = min(max(t, 0.0), 1.0)
    return math.hypot(p[0] - a[0] - t * s[0], p[1] - a[1] - t * s[1])


# ====================================================================== explorer adapter
#
# The paper's explorer lives in colony.explorer (issue 7); this adapter only translates. It is
# imported lazily, so the community runs without it; the strategy raises
# StrategyUnavailableError until the Explorer lands.


def explorer_class() -> Any:
    """``colony.explorer.Explorer`` if it exists, else None (imported lazily)."""
    try:
        from colony.explorer import Explorer  # type: ignore[attr-defined]
    except ImportError:
        try:
            from colony.explorer.explorer import Explorer  # type: ignore[no-redef]
        except ImportError:
            return None
    return Explorer


def _relocate(explorer: Any, p: Point) -> None:
    """Put an Explorer at ``p`` (where the random walk brought its memory's owner).

    The Explorer has no public way to be moved, so this sets its position field; everything else
    it keeps (links, path manager) follows the memory, which the walker updated all along.
    """
    if not hasattr(explorer, "_p"):
        raise StrategyUnavailableError("colony.explorer.Explorer changed: cannot relocate it")
    explorer._p = (float(p[0]), float(p[1]))


_STATUS_OF: dict[Any, Status] = {}


_REACHED = Status.REACHED
_UNREACHABLE = Status.UNREACHABLE


def _status_of(status: Any) -> Status:
    """Translate the explorer's status enum to `Status` (by name; cached, asked every step)."""
    got = _STATUS_OF.get(status)
    if got is None:
        name = getattr(status, "name", str(status))
        got = _STATUS_OF[status] = Status[str(name).upper()]
    return got


def _first_uncovered(
    points: np.ndarray, capsules: np.ndarray, extra: np.ndarray | None = None
) -> int | None:
    """The first of ``points`` outside every capsule, or None: `TerrainMemory.covers_points`
    (`points_in_capsules` on the memory's capsules), asked point by point, in order.

    Asked for the draws nearest first, of which the first or second is usually fresh, against
    all the memory's capsules: one compiled pass (`_first_fresh`) that stops at the first fresh
    point and tests a point only against the capsules whose bounding box, widened by the radius
    and a margin far above rounding, holds it (the others cannot cover it).

    Args:
        points: ``(m, 2)`` points, in the order asked.
        capsules: ``(k, 5)`` capsules.
        extra: More capsules ``(j, 5)`` (the open one), so that the closed ones, a view of the
            memory's store, need not be copied to join them.
    """
    if len(points) == 0:
        return None
    caps = np.ascontiguousarray(capsules, dtype=np.float64).reshape(-1, 5)
    more = np.ascontiguousarray(extra if extra is not None else _NO_CAPS, dtype=np.float64)
    if len(caps) == 0 and len(more) == 0:
        return 0
    j = _first_fresh(np.ascontiguousarray(points, dtype=np.float64), caps, more.reshape(-1, 5))
    return None if j < 0 else int(j)


_NO_CAPS = np.zeros((0, 5))


@njit
def _covers(caps: np.ndarray, x: float, y: float) -> bool:  # pragma: no cover
    """Whether a capsule covers ``(x, y)``: `point_capsule_distance`'s arithmetic, operation for
    operation (the projection clipped to the segment, a zero-length segment's at its start; the
    distance by ``sqrt``), so a point on a rim gets the verdict `points_in_capsules` gives."""
    for k in range(caps.shape[0]):
        ax = caps[k, 0]
        ay = caps[k, 1]
        bx = caps[k, 2]
        by = caps[k, 3]
        r = caps[k, 4]
        # Far above the rounding of the exact test, which is relative to these coordinates.
        size = max(1.0, abs(ax), abs(ay), abs(bx), abs(by), abs(x), abs(y))
        reach = r * (1.0 + 1e-9) + 1e-9 * size
        if x < min(ax, bx) - reach or x > max(ax, bx) + reach:
            continue
        if y < min(ay, by) - reach or y > max(ay, by) + reach:
            continue
        dx = bx - ax
        dy = by - ay
        dd = dx * dx + dy * dy
        t = (x - ax) * dx + (y - ay) * dy
        t = t / dd if dd > 0 else 0.0
        t = min(max(t, 0.0), 1.0)
        ex = x - (ax + t * dx)
        ey = y - (ay + t * dy)
        if math.sqrt(ex * ex + ey * ey) <= r:
            return True
    return False


@njit
def _first_fresh(points: np.ndarray, caps: np.ndarray, more: np.ndarray) -> int:  # pragma: no cover
    """Index of the first point in no capsule of either array, or -1 (`_first_uncovered`)."""
    for j in range(points.shape[0]):
        x = points[j, 0]
        y = points[j, 1]
        if not _covers(caps, x, y) and not _covers(more, x, y):
            return j
    return -1


class ExplorerStrategy:
    """Thin adapter: `colony.explorer.Explorer` as a `Strategy`.

    Exploring follows the paper's rule for a new goal (section 6, step 1: "a point outside every
    capsule"), drawn with the forager's own generator: foragers that leave one nest together
    spread out instead of walking the same deterministic frontier in lockstep. A draw is kept
    when it is free ground outside the explored area; when `GOAL_DRAWS` draws find none (the
    terrain is nearly explored), the explorer's own nearest-frontier exploration takes over and
    finishes the job.

    Args:
        terrain: The terrain.
        position: Start (the nest).
        speed: The explorer's speed.
        view_radius: Its view radius R.
        rng: The forager's generator, for its exploration goals.
        replan: The explorer's replanning setting.

    Raises:
        StrategyUnavailableError: when `colony.explorer.Explorer` does not exist yet.
    """

    name = "explorer"

    def __init__(
        self,
        terrain: Terrain,
        position: Any,
        *,
        speed: float,
        view_radius: float,
        rng: np.random.Generator | None = None,
        replan: str = "eager",
    ) -> None:
        cls = explorer_class()
        if cls is None:
            raise StrategyUnavailableError(
                "the 'explorer' strategy needs colony.explorer.Explorer, which is not available "
                "yet; use omniscient, random or bug2"
            )
        self.terrain = terrain
        self.speed = float(speed)
        self.view_radius = float(view_radius)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._x = cls(terrain, position, speed=speed, view_radius=view_radius, replan=replan)
        self._roaming = False  # exploring towards random goals (see the class docstring)
        self._raw_status: Any = None
        self._status = Status.IDLE

    @property
    def position(self) -> np.ndarray:
        """The explorer's position (a fresh array)."""
        return self._x.position

    @property
    def xy(self) -> Point:
        """The explorer's position as a tuple: its position field (see `_relocate`), read
        after every step without making an array."""
        return self._x._p

    @property
    def explorer(self) -> Any:
        """The `colony.explorer.Explorer` it adapts (for drawings and analysis)."""
        return self._x

    @property
    def distance_walked(self) -> float:
        """The explorer's distance walked."""
        return float(self._x.distance_walked)

    @property
    def status(self) -> Status:
        """The explorer's status, as a `Status` (read several times a step: the last
        translation is kept, since hashing an Enum member runs Python code)."""
        raw = self._x.status
        if raw is not self._raw_status:
            self._raw_status = raw
            self._status = _status_of(raw)
        return self._status

    @property
    def memory(self) -> TerrainMemory:
        """The explorer's memory."""
        return self._x.memory

    GOAL_DRAWS = 32

    def go_to(self, goal: Any) -> None:
        """Delegate."""
        self._roaming = False
        self._x.go_to(goal)

    def go_by_known(self, goal: Any) -> float:
        """The explorer's known path to ``goal`` when there is one, else its `go_to`.

        The known path is walked as the way home is (`Explorer.return_home`: exactly the path,
        no replanning; it lies in explored ground), so the walk equals the returned length.
        """
        self._roaming = False
        length = float(self._x.return_home(goal))
        if not math.isfinite(length):
            self._x.go_to(goal)  # none known: optimistically, through the unknown (section 6)
        return length

    def known_lengths(self, goals: list[Point]) -> list[float] | None:
        """The explorer's shortest known paths from here (`Explorer.known_shortest_path`)."""
        x = self._x
        here = self.xy
        return [float(x.known_shortest_path(here, g)[0]) for g in goals]

    def explore(self) -> None:
        """Head for a random unexplored point; the explorer's frontier rule when none is left."""
        self._roaming = True
        self._next_goal()

    def _next_goal(self) -> None:
        size = np.array([self.terrain.width, self.terrain.height])
        points = self.rng.random((self.GOAL_DRAWS, 2)) * size
        # The nearest draw that is fresh (free ground outside the explored area): random, so
        # foragers spread, but near, so little is walked through ground already known. Ties go
        # to the lower index, as with argmin.
        free = np.flatnonzero(~self.terrain.contains_points(points))
        near = np.hypot(*(points[free] - self._x.position).T)
        order = free[np.argsort(near, kind="stable")]
        memory = self.memory
        open_capsule = memory.open_capsule  # tested apart: no copy of all the closed ones
        extra = None if open_capsule is None else open_capsule[None, :]
        first = _first_uncovered(points[order], memory.capsules, extra)
        if first is not None:
            goal = points[order[first]]
            self._x.go_to((float(goal[0]), float(goal[1])))
            return
        self._roaming = False
        self._x.explore()

    def return_home(self, home: Any) -> float:
        """Delegate; the explorer returns the known-optimal length through its link graph."""
        self._roaming = False
        return float(self._x.return_home(home))

    def step(self) -> np.ndarray:
        """Delegate; while roaming, a goal reached or given up is replaced by a new one."""
        velocity = np.asarray(self._x.step(), dtype=np.float64)
        if self._roaming:
            status = self.status
            if status is _REACHED or status is _UNREACHABLE:  # members: no lookups on the class
                self._next_goal()
        return velocity

    def share_map(self, other: Strategy) -> bool:
        """Merge the other's memory into the explorer's."""
        if other.memory is None or other.memory is self.memory:
            return False
        return bool(self.memory.merge(other.memory))


# ====================================================================== factory

STRATEGIES: dict[str, Callable[..., Strategy]] = {
    "explorer": ExplorerStrategy,
    "random": RandomWalkStrategy,
    "bug2": Bug2Strategy,
    "omniscient": OmniscientStrategy,
}


def make_strategy(
    name: str,
    terrain: Terrain,
    position: Any,
    *,
    speed: float,
    view_radius: float,
    rng: np.random.Generator,
    replan: str = "eager",
) -> Strategy:
    """A new navigator of the named strategy, at ``position``.

    Raises:
        ValueError: for an unknown name.
        StrategyUnavailableError: for the explorer before it exists.
    """
    try:
        cls = STRATEGIES[name]
    except KeyError:
        raise ValueError(f"unknown strategy {name!r}; one of {sorted(STRATEGIES)}") from None
    kwargs: dict[str, Any] = {"speed": speed, "view_radius": view_radius, "rng": rng}
    if name in ("explorer", "random"):
        kwargs["replan"] = replan
    return cls(terrain, position, **kwargs)
