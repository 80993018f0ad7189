"""What a run measures: trips, coverage, foraging efficiency (product glossary).

**Trip.** One forager's journey from leaving the nest to arriving back with food (`Trip`). Its
*out length* is the distance walked from departure to pickup, its *return length* the distance
from pickup to the nest; the *known optimum* is what the forager's strategy reported as the
shortest return through what it knew at pickup (NaN for a strategy that keeps no map: Bug2),
the *true optimum* the length of `Terrain.shortest_path` from the pickup point to the nest (the
model reads it from the nest's distance field, `colony.terrain.shortest.DistanceField`). Its
*out route* says how the last leg to the patch went: ``known`` (by the shortest known path,
walked as planned) or ``optimistic`` (through the unknown: no path to the patch was known).

**Coverage.** Fraction of the terrain's free area inside the union of the explored areas of all
foragers. A forager's explored area is its memory's capsules (closed ones and the open one) when its
strategy keeps a `TerrainMemory`, else the capsules of its own trajectory with its view radius (what
it has looked at). `CoverageTracker` keeps the union incrementally with shapely: capsule rows it has
already united are remembered (a set of 5-tuples, so capsules merged into several memories by map
sharing are united once), new rows are grouped into chains (consecutive rows sharing an end point
and a radius), each chain is one ``LineString.buffer`` (the union of the capsules of a polyline of
one radius is its buffer). Chains lying wholly inside the union already (most of them once foragers
walk known ground: 81 % on valley.toml) are dropped by one prepared ``contains`` test instead of
being united; uniting them would change the union only by rounding (coverage equal to within an ulp
or so); a chain whose bounding box (widened by its radius) lies in the union is dropped before its
buffer is even made. A forager's open capsule grows along its line between two turning points: when
its start and radius are those of the open capsule united for the same group last time and that
one's end lies on it, only the stretch from that end on is united (`_open_stretch`; the two
capsules' union is the whole capsule), and so is only the last stretch of the closed capsule it
becomes at the next turning point. Uniting the whole capsule again would lay its sides over the last
one's, a rounding apart, and GEOS's floating-point noding then fails its check and redoes the
overlay with snapping, about 3 times the cost (most of the union's cost on a large terrain whose
foragers are still exploring). For the same reason the buffers' vertices are put on a grid of a
power of two near 1e-12 of the terrain's size: the corners of a stretch and the side ends of the
piece before it, computed from directions a rounding apart, are then one vertex (they move by half a
grid step at most). The union is kept as its *shell* (the union with its holes filled) less its
*holes* (the pockets of unexplored ground it encloses, as disjoint polygons): new pieces (those
meeting no other piece set aside, `_union_of`: 68 % of them on 16 x valley.toml, whose foragers
explore apart, 35 % on valley.toml) are united with the shell, whose outline is the exploration's
frontier only, and cut from the holes they meet; a hole the shell closes round is moved to the
holes. An overlay costs its inputs' size, and on a large terrain half the union's vertices lie on
its holes (uniting an update's pieces took 1.4 ms with the holes against 0.65 ms with the shell
alone, 16 x valley.toml). The explored free area is the shell's area inside the terrain's rectangle
(a rectangle clip) less its area inside each obstacle part (the obstacles within the rectangle, as
disjoint polygons) less the holes' free areas. Each part keeps what of it the shell does not cover
yet, cut like the holes by the pieces and filled holes that meet it, so its share is its area less
that remainder's, with no overlay against the shell (whose size grows with the explored area); a
part covered to within rounding (1e-12 of its area) is never cut again. A hole's area off the free
space is measured when it is made or cut (exactly 0 for a hole in the free space; a hole cut but not
split loses that of what was cut off, a small piece). Exact in real arithmetic, equal to
intersecting the union with the whole free space up to rounding (about 1e-15), at a cost that does
not grow with the number of obstacles. Buffers approximate each disc by a polygon of ``4 *
quad_segs`` sides (default 32), so coverage is low by at most about 0.6 % of the explored area. The
model updates it every ``coverage_every`` steps and at the end (reporting the last value in
between).

**Efficiency.** Food delivered per unit of distance walked by the colony, and per forager-step.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry import box

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = [
    "TRIP_COLUMNS",
    "CoverageTracker",
    "Trip",
    "coverage_of_capsules",
    "food_per_distance",
    "food_per_forager_step",
]


@dataclass(frozen=True)
class Trip:
    """One completed trip (see the module docstring).

    Attributes:
        agent_id: The forager's ``unique_id``.
        patch_id: The patch the food came from.
        depart_step: Step in which the forager left the nest.
        pickup_step: Step in which it reached the patch and took the food.
        home_step: Step in which it arrived back at the nest.
        out_length: Distance walked from departure to pickup.
        return_length: Distance walked from pickup to the nest.
        known_optimal_return: The strategy's known-optimal return length at pickup.
        true_optimal_return: The true shortest path from the pickup point to the nest.
        food: Units brought home.
        out_route: How the last leg to the patch was walked: ``"known"``, by the shortest known
            path (the strategy's memory; for ``omniscient`` the true path), exactly as planned;
            ``"optimistic"``, through the unknown, where no path to the patch was known (always
            so for Bug2, which keeps no map).
    """

    agent_id: int
    patch_id: int
    depart_step: int
    pickup_step: int
    home_step: int
    out_length: float
    return_length: float
    known_optimal_return: float
    true_optimal_return: float
    food: int
    out_route: str

    @property
    def return_ratio(self) -> float:
        """Return length over the true optimum (>= 1); NaN when the optimum is 0."""
        if self.true_optimal_return > 0:
            return self.return_length / self.true_optimal_return
        return math.nan

    def row(self) -> tuple[Any, ...]:
        """The trip as a row in `TRIP_COLUMNS` order."""
        return astuple(self)


TRIP_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(Trip))


def food_per_distance(food: float, distance: float) -> float:
    """Food delivered per unit distance walked (NaN before anyone has walked)."""
    return food / distance if distance > 0 else math.nan


def food_per_forager_step(food: float, foragers: int, steps: int) -> float:
    """Food delivered per forager-step (NaN before the first step)."""
    return food / (foragers * steps) if foragers > 0 and steps > 0 else math.nan


def _chains(rows: np.ndarray, starts: Any = ()) -> tuple[np.ndarray, np.ndarray]:
    """Split capsule rows into polylines: consecutive rows that share an end and a radius.

    Args:
        rows: ``(n, 5)`` capsule rows.
        starts: Rows where a new chain must start anyway (the first row of each forager's rows).

    Returns:
        ``(first, last)``: the first and the last row of each chain.
    """
    n = len(rows)
    joins = np.all(rows[1:, 0:2] == rows[:-1, 2:4], axis=1) & (rows[1:, 4] == rows[:-1, 4])
    cut = np.asarray(starts, dtype=np.intp)
    joins[cut[(cut > 0) & (cut < n)] - 1] = False
    breaks = np.flatnonzero(~joins) + 1
    return np.concatenate([[0], breaks]), np.concatenate([breaks, [n]]) - 1


def _chain_boxes(rows: np.ndarray, first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Each chain's bounding box widened by its radius and a margin far above rounding: a box
    holding the chain's buffer (whose vertices lie on the radius)."""
    lo = np.minimum.reduceat(np.minimum(rows[:, 0:2], rows[:, 2:4]), first, axis=0)
    hi = np.maximum.reduceat(np.maximum(rows[:, 0:2], rows[:, 2:4]), first, axis=0)
    scale = max(float(np.abs(rows[:, 0:4]).max()), 1.0)
    reach = (rows[first, 4] * (1 + 1e-9) + 1e-9 * scale)[:, None]
    lo, hi = lo - reach, hi + reach
    return shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])


def _keep_chains(
    rows: np.ndarray, first: np.ndarray, last: np.ndarray, keep: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows of the kept chains, with their chains' first and last rows renumbered."""
    lengths = (last - first + 1)[keep]
    rows = rows[np.repeat(keep, last - first + 1)]
    ends = np.cumsum(lengths)
    return rows, ends - lengths, ends - 1


def _buffers(rows: np.ndarray, first: np.ndarray, last: np.ndarray, quad_segs: int) -> np.ndarray:
    """The buffer of each chain (a polyline through its rows' ends; a point when it is one).

    One vectorised shapely call for all chains: the same GEOS geometries, coordinates and
    buffer parameters as ``LineString(points).buffer(r)`` (``Point(p).buffer(r)`` for a chain of
    one capsule whose ends coincide), without a Python object per chain.
    """
    k = len(first)
    lengths = last - first + 1  # rows per chain; its polyline has one point more
    chain = np.arange(k)
    coords = np.empty((len(rows) + k, 2))
    coords[np.arange(len(rows)) + np.repeat(chain, lengths)] = rows[:, 0:2]
    coords[last + chain + 1] = rows[last, 2:4]
    geoms = shapely.linestrings(coords, indices=np.repeat(chain, lengths + 1))
    dot = (lengths == 1) & np.all(rows[first, 0:2] == rows[first, 2:4], axis=1)
    if dot.any():
        geoms[dot] = shapely.points(rows[first[dot], 0:2])
    radii = rows[first, 4]
    if not np.isfinite(radii).all():
        raise ValueError("buffer distance must be finite")
    return shapely.buffer(geoms, radii, quad_segs=quad_segs)


def _open_stretch(
    last: tuple[float, ...] | None, row: tuple[float, ...]
) -> tuple[float, ...] | None:
    """What of an open capsule ``row`` is left to unite, ``last`` (or None) being the one united
    for the same forager the time before.

    The capsule from the last end on when both start at the same point with the same radius and
    the last end lies on ``row``'s segment (to within ``1e-9`` of the coordinates' scale): the
    union of the last capsule and that stretch is ``row``'s capsule. None when ``row`` is
    ``last``; ``row`` itself otherwise.
    """
    if last is None or last[0] != row[0] or last[1] != row[1] or last[4] != row[4]:
        return row
    if last == row:
        return None
    ax, ay, qx, qy, bx, by = row[0], row[1], last[2], last[3], row[2], row[3]
    ux, uy, vx, vy = bx - ax, by - ay, qx - ax, qy - ay
    length2 = ux * ux + uy * uy
    along = ux * vx + uy * vy
    scale = max(1.0, abs(ax), abs(ay), abs(bx), abs(by))
    off_line = abs(ux * vy - uy * vx)  # |u x v| = |u| * distance of the last end from the line
    if 0.0 <= along <= length2 and off_line <= 1e-9 * scale * math.sqrt(length2):
        return (qx, qy, bx, by, row[4])
    return row


class CoverageTracker:
    """The union of explored areas, kept incrementally (see the module docstring).

    Args:
        terrain: The terrain.
        quad_segs: Segments per quarter circle of the buffers.
    """

    def __init__(self, terrain: Terrain, quad_segs: int = 8) -> None:
        self.terrain = terrain
        self.quad_segs = int(quad_segs)
        rect = box(0.0, 0.0, terrain.width, terrain.height)
        obstacles = shapely.union_all(list(terrain.obstacles)) if terrain.n_obstacles else None
        self.free = rect if obstacles is None else rect.difference(obstacles)
        shapely.prepare(self.free)
        self.free_area = float(self.free.area)
        self._seen: set[bytes] = set()  # the closed rows united, as bytes
        self._open: dict[int, tuple[float, ...]] = {}  # group -> open capsule united last
        # The union is kept as its shell (its holes filled) less its holes: the overlays that
        # unite new pieces then cost the outline's size only, not that of every pocket left
        # unexplored inside it, and only the holes new pieces meet are cut again.
        self._shell: Any = None
        self._holes = np.empty(0, dtype=object)  # disjoint polygons inside the shell
        self._hole_blocked = np.zeros(0)  # each hole's area off the free space
        self._hole_tree = shapely.STRtree(self._holes)
        self.value = 0.0
        # The explored free area is measured as the shell's area in the rectangle less its area
        # in each obstacle part (obstacles within the rectangle, split into disjoint polygons)
        # less the holes' free areas: exact in real arithmetic, and a part's share changes only
        # where a united piece or a filled hole meets it, so only those parts are cut again
        # (cost flat in the terrain's size, where intersecting the union with the whole free
        # space grows with it).
        self._rect = (0.0, 0.0, float(terrain.width), float(terrain.height))
        blocked = rect.intersection(obstacles) if obstacles is not None else None
        parts = shapely.get_parts(blocked) if blocked is not None else np.empty(0, dtype=object)
        self._parts = parts[shapely.area(parts) > 0] if len(parts) else parts
        self._part_tree = shapely.STRtree(self._parts)
        self._part_area = np.zeros(len(self._parts))  # the shell's area in each part
        # A part the shell covers (to within rounding) stays covered, as the shell only grows:
        # it is never cut again.
        self._covered = np.zeros(len(self._parts), dtype=bool)
        self._full_area = shapely.area(self._parts)
        self._stale: set[int] = set()  # parts cut since the last measure
        self._part_left = self._parts.copy()  # what of each part the shell does not cover
        # Buffers' vertices go to a grid of a power of two near 1e-12 of the terrain's size:
        # vertices of two pieces meant to coincide (computed from directions a rounding apart)
        # then do, where a rounding apart they make GEOS redo the overlay by snapping.
        scale = max(1.0, float(terrain.width), float(terrain.height))
        self._grid = 2.0 ** round(math.log2(1e-12 * scale))
        self._united = False

    def _on_grid(self, coords: np.ndarray) -> np.ndarray:
        return np.round(coords / self._grid) * self._grid  # a power of two: exact scaling

    def add(self, capsules: np.ndarray, extra: list[np.ndarray] | None = None) -> None:
        """Unite capsule rows ``(k, 5)`` (those already united are skipped).

        Args:
            capsules: Closed capsules (remembered, never united twice).
            extra: Growing capsules (open ones): united now, not remembered.
        """
        self.add_groups([(capsules, None)] + [(np.zeros((0, 5)), row) for row in extra or []])

    def add_groups(self, groups: list[tuple[np.ndarray, np.ndarray | None]]) -> None:
        """Unite several foragers' capsules at once: ``(closed rows, open capsule or None)``.

        A forager's open capsule usually continues its last closed one, so it is chained with
        them (one buffer) but not remembered, since it grows; groups are matched by position from
        call to call (one per forager, in a fixed order), so that of an open capsule that only
        grew since the last call only the new stretch is united (`_open_stretch`).
        """
        fresh: list[tuple[float, ...]] = []
        starts = []
        for group, (capsules, open_row) in enumerate(groups):
            starts.append(len(fresh))
            rows = np.asarray(capsules, dtype=np.float64).reshape(-1, 5)
            # The first new closed capsule is usually the open one closing: its stretches up
            # to the last open end are united already.
            was_open = self._open.pop(group, None)
            # Rows are remembered by their 40 bytes (+ 0.0: -0.0 is 0.0, as for tuples), not as
            # tuples of five floats: a third of the bytes per distinct row (issue 21 item 7).
            keys = np.ascontiguousarray(rows + 0.0).view(np.dtype((np.void, 40))).ravel()
            for row, key in zip(map(tuple, rows.tolist()), keys.tolist(), strict=True):
                if key not in self._seen:
                    self._seen.add(key)
                    stretch = row if was_open is None else _open_stretch(was_open, row)
                    was_open = None
                    if stretch is not None:
                        fresh.append(stretch)
            if open_row is not None:
                row = tuple(np.asarray(open_row, dtype=np.float64).reshape(5).tolist())
                stretch = _open_stretch(was_open, row)
                self._open[group] = row
                if stretch is not None:
                    fresh.append(stretch)
        if not fresh:
            return
        rows = np.array(fresh, dtype=np.float64)
        first, last = _chains(rows, starts)
        if self._shell is not None:
            # A chain whose bounding box (a hair wider than its buffer's) lies in the union lies
            # in it too: no buffer made for it (a buffer costs far more than a box test).
            inside = self._inside(_chain_boxes(rows, first, last))
            if inside.all():
                return
            if inside.any():
                rows, first, last = _keep_chains(rows, first, last, ~inside)
        pieces = _buffers(rows, first, last, self.quad_segs)
        if rows[:, 4].min() > self._grid * 1e4:
            pieces = shapely.transform(pieces, self._on_grid)
        if self._shell is not None:
            # Most pieces lie wholly inside the union already (foragers walking known ground):
            # a prepared containment test is far cheaper than uniting them for nothing.
            pieces = pieces[~self._inside(pieces)]
            if not len(pieces):
                return
        new = _union_of(pieces)
        shell, born = _shell_and_holes(new if self._shell is None else self._shell.union(new))
        self._shell = shell
        holes, blocked = self._holes, self._hole_blocked
        if len(holes):
            # Holes the pieces meet lose what the pieces cover (the rest keep their areas).
            hit = np.unique(self._hole_tree.query(pieces, predicate="intersects")[1])
            if len(hit):
                keep = np.ones(len(holes), dtype=bool)
                keep[hit] = False
                cut, cut_blocked = self._cut_holes(holes[hit], blocked[hit], new)
                holes = np.concatenate([holes[keep], cut])
                blocked = np.concatenate([blocked[keep], cut_blocked])
        if len(born):
            holes = np.concatenate([holes, born])
            blocked = np.concatenate([blocked, self._blocked_areas(born)])
        if holes is not self._holes:
            self._holes, self._hole_blocked = holes, blocked
            self._hole_tree = shapely.STRtree(holes)
        self._united = True
        if len(self._parts):
            # Only the parts that the united pieces or the holes filled in the shell meet (not
            # just their boxes) can change: they lose what those cover.
            self._cut_parts(pieces, new)
            if len(born):
                self._cut_parts(born, born[0] if len(born) == 1 else shapely.union_all(born))

    def _cut_parts(self, by: np.ndarray, cut: Any) -> None:
        """The uncovered parts that geometries ``by`` meet lose ``cut`` (their union)."""
        near = np.unique(self._part_tree.query(by, predicate="intersects")[1])
        near = near[~self._covered[near]]
        if len(near):
            self._part_left[near] = shapely.difference(self._part_left[near], cut)
            self._stale.update(near.tolist())

    def _inside(self, geoms: np.ndarray) -> np.ndarray:
        """Which geometries lie in the union: in its shell, meeting none of its holes."""
        shapely.prepare(self._shell)
        inside = shapely.contains(self._shell, geoms)
        if len(self._holes) and inside.any():
            at = np.flatnonzero(inside)
            inside[at[self._hole_tree.query(geoms[at], predicate="intersects")[0]]] = False
        return inside

    def _cut_holes(
        self, holes: np.ndarray, blocked: np.ndarray, new: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """Holes less the new pieces' union, and their areas off the free space.

        A hole wholly in the free space stays so; another left in one piece keeps its blocked
        area less that of what was cut off (small, so cheap to measure); one split in several is
        measured anew.
        """
        left = shapely.difference(holes, new)
        n = shapely.get_num_geometries(left)
        one = (n == 1) & (shapely.area(left) > 0)
        free = one & (blocked == 0)
        out, out_blocked = [left[free]], [np.zeros(int(free.sum()))]
        part = np.flatnonzero(one & (blocked > 0))
        if len(part):
            bits = shapely.intersection(holes[part], new)
            out.append(left[part])
            out_blocked.append(np.maximum(blocked[part] - self._blocked_areas(bits), 0.0))
        many = np.flatnonzero(n > 1)
        if len(many):
            rest = shapely.get_parts(left[many])
            rest = rest[shapely.area(rest) > 0]
            out.append(rest)
            out_blocked.append(self._blocked_areas(rest))
        return np.concatenate(out), np.concatenate(out_blocked)

    def _blocked_areas(self, polys: np.ndarray) -> np.ndarray:
        """The area of each polygon off the free space: out of the rectangle or in an obstacle
        part (exactly 0 for one that meets neither)."""
        got = np.zeros(len(polys))
        lo = shapely.bounds(polys)
        w, h = self._rect[2], self._rect[3]
        out = (lo[:, 0] < 0) | (lo[:, 1] < 0) | (lo[:, 2] > w) | (lo[:, 3] > h)
        if out.any():
            got[out] = shapely.area(polys[out]) - shapely.area(
                shapely.clip_by_rect(polys[out], *self._rect)
            )
        if len(self._parts):
            i, j = self._part_tree.query(polys, predicate="intersects")
            if len(i):
                cut = shapely.area(shapely.intersection(polys[i], self._parts[j]))
                got += np.bincount(i, weights=cut, minlength=len(polys))
        return got

    def measure(self) -> float:
        """Coverage now: explored free area over free area (also stored in ``value``)."""
        if self._united and self.free_area > 0:
            stale = np.fromiter(self._stale, dtype=np.intp, count=len(self._stale))
            if len(stale):
                left = shapely.area(self._part_left[stale])
                self._part_area[stale] = self._full_area[stale] - left
                self._covered[stale] = left <= self._full_area[stale] * 1e-12
            self._stale.clear()
            inside = float(shapely.clip_by_rect(self._shell, *self._rect).area)
            blocked = math.fsum(self._part_area.tolist())
            holes = math.fsum((shapely.area(self._holes) - self._hole_blocked).tolist())
            measured = (inside - blocked - holes) / self.free_area
            self._united = False
            # The union only grows; shapely's rounding may shrink its area by an ulp or so.
            self.value = min(1.0, max(self.value, measured))
        return self.value

    @property
    def explored(self) -> Any:
        """The union of explored areas (a shapely geometry, or None): the shell less the holes,
        made when asked."""
        if self._shell is None or not len(self._holes):
            return self._shell
        return self._shell.difference(shapely.union_all(self._holes))


def _union_of(pieces: np.ndarray) -> Any:
    """``shapely.union_all`` of polygons, pieces that meet no other one set aside (they join the
    result as they are, with no overlay)."""
    if len(pieces) < 3:
        return shapely.union_all(pieces)
    i = shapely.STRtree(pieces).query(pieces, predicate="intersects")[0]
    alone = np.bincount(i, minlength=len(pieces)) == 1  # each meets itself
    if not alone.any():
        return shapely.union_all(pieces)
    rest = pieces[~alone]
    parts = [*pieces[alone]]
    if len(rest):
        parts.extend(shapely.get_parts(shapely.union_all(rest)))
    return shapely.multipolygons(parts)


def _shell_and_holes(geom: Any) -> tuple[Any, np.ndarray]:
    """A polygonal geometry as its shell (its holes filled) and its holes (disjoint polygons:
    the shell less the geometry)."""
    parts = shapely.get_parts(geom)
    rings = shapely.get_num_interior_rings(parts)
    if not rings.any():
        return geom, np.empty(0, dtype=object)
    if len(parts) == 1:
        n = int(rings[0])
        holes = shapely.polygons(shapely.get_interior_ring(np.repeat(parts, n), np.arange(n)))
        return shapely.polygons(shapely.get_exterior_ring(parts[0])), holes
    # Several parts: one may lie in another's hole, so the holes are found by an overlay.
    shell = shapely.union_all(shapely.polygons(shapely.get_exterior_ring(parts)))
    holes = shapely.get_parts(shell.difference(geom))
    return shell, holes[shapely.area(holes) > 0]


def coverage_of_capsules(terrain: Terrain, capsules: np.ndarray, quad_segs: int = 8) -> float:
    """Coverage of one set of capsules, from scratch (a check on `CoverageTracker`)."""
    tracker = CoverageTracker(terrain, quad_segs)
    tracker.add(capsules)
    return tracker.measure()
