"""Food: patches of food on the terrain, where they are put, how they regrow, who sees them.

A *patch* is a point of free space holding a whole number of food units. Foragers take units
from it (at most their capacity per trip) when they stand exactly on it. With ``regrowth > 0`` a
patch regrows that many units per step (fractions accumulate), never above its initial quantity.

Placement (`place_patches`) draws points uniformly in the terrain rectangle (``"random"``) or
around a few cluster centres (``"clustered"``: ``round(sqrt(count))`` centres placed like random
patches, each patch a normal draw of standard deviation ``spread`` around centre ``i % centres``).
A draw is kept when it lies in the rectangle, outside every obstacle, at least ``min_distance``
from the nest and *reachable* from the nest (`Terrain.shortest_path` is finite); unreachable draws
are reported (`Placement.unreachable`) and drawn again. Given positions are checked by the same
rules and reported as problems instead.

A forager at ``p`` *sees* a patch when the patch is within its view radius and the sight line is
free (`Terrain.is_free`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = [
    "FoodPatch",
    "FoodPlacementError",
    "FoodSupply",
    "Placement",
    "check_positions",
    "place_patches",
]

Point = tuple[float, float]


class FoodPlacementError(ValueError):
    """Patches that cannot be placed; `problems` holds ``"food.field: message"`` lines."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


@dataclass
class FoodPatch:
    """One food patch.

    Attributes:
        id: Index of the patch in its supply.
        position: Its point.
        initial: Units at the start (and the regrowth cap).
        quantity: Units left now.
        regrowth: Units regrown per step (fractions accumulate).
        regrown: Units regrown so far.
        taken: Units taken so far.
    """

    id: int
    position: Point
    initial: int
    quantity: int
    regrowth: float = 0.0
    regrown: int = 0
    taken: int = 0
    _growth: float = field(default=0.0, repr=False)
    # The supply's running totals ``[units left, units regrown]``, shared by its patches, so
    # that the totals the model reads every step cost nothing however many patches there are.
    _tally: list[int] | None = field(default=None, repr=False, compare=False)

    def regrow(self) -> int:
        """One step of regrowth; returns the units added."""
        if self.regrowth <= 0.0:
            return 0
        if self.quantity >= self.initial:
            self._growth = 0.0
            return 0
        self._growth += self.regrowth
        add = min(int(self._growth), self.initial - self.quantity)
        self._growth -= add
        if self.quantity + add >= self.initial:
            self._growth = 0.0
        self.quantity += add
        self.regrown += add
        if self._tally is not None:
            self._tally[0] += add
            self._tally[1] += add
        return add

    def take(self, amount: int) -> int:
        """Take up to ``amount`` units; returns the units taken."""
        got = max(0, min(int(amount), self.quantity))
        self.quantity -= got
        self.taken += got
        if self._tally is not None:
            self._tally[0] -= got
        return got


@dataclass(frozen=True)
class Placement:
    """Where the patches went, and the draws that were rejected as unreachable.

    Attributes:
        positions: The patch points.
        unreachable: Draws in free space from which the nest cannot be reached.
    """

    positions: tuple[Point, ...]
    unreachable: tuple[Point, ...]


def _acceptable(terrain: Terrain, nest: Point, p: Point, min_distance: float) -> tuple[bool, bool]:
    """``(usable, reachable)`` for a draw: in bounds, free, far enough; reachable from the nest."""
    if not (terrain.in_bounds(p) and math.isfinite(p[0]) and math.isfinite(p[1])):
        return False, False
    if terrain.contains(p) or math.dist(p, nest) < min_distance:
        return False, False
    length, _ = terrain.shortest_path(nest, p)
    return True, math.isfinite(length)


def place_patches(
    terrain: Terrain,
    nest: Point,
    count: int,
    *,
    rng: np.random.Generator,
    placement: str = "random",
    min_distance: float = 0.0,
    spread: float | None = None,
    max_tries: int | None = None,
) -> Placement:
    """Draw ``count`` patch points reachable from the nest (see the module docstring).

    Args:
        terrain: The terrain.
        nest: The nest.
        count: Number of patches.
        rng: The model's generator (consumed in a fixed order).
        placement: ``"random"`` or ``"clustered"``.
        min_distance: Least distance from the nest.
        spread: Standard deviation around a cluster centre (default 4 % of the shorter side).
        max_tries: Draws allowed in all (default ``1000 * (count + 1)``).

    Raises:
        FoodPlacementError: if the patches cannot all be placed within ``max_tries`` draws.
    """
    if placement not in ("random", "clustered"):
        raise ValueError(f"placement: one of 'random', 'clustered' (got {placement!r})")
    tries = max_tries if max_tries is not None else 1000 * (count + 1)
    unreachable: list[Point] = []
    used = 0

    def draw(around: Point | None, sd: float) -> Point | None:
        nonlocal used
        while used < tries:
            used += 1
            if around is None:
                x, y = rng.random(2)
                p = (float(x) * terrain.width, float(y) * terrain.height)
            else:
                dx, dy = rng.normal(0.0, sd, 2)
                p = (around[0] + float(dx), around[1] + float(dy))
            usable, reachable = _acceptable(terrain, nest, p, min_distance)
            if usable and reachable:
                return p
            if usable:
                unreachable.append(p)
        return None

    positions: list[Point] = []
    if placement == "random" or count == 0:
        centres: list[Point | None] = [None] * count
    else:
        n_centres = max(1, round(math.sqrt(count)))
        centres = []
        for _ in range(n_centres):
            c = draw(None, 0.0)
            if c is None:
                break
            centres.append(c)
        if len(centres) < n_centres:
            raise FoodPlacementError(
                [
                    f"food.patches: could not place {n_centres} cluster centres in free space "
                    f"reachable from the nest in {tries} draws"
                ]
            )
        centres = [centres[i % n_centres] for i in range(count)]
    sd = spread if spread is not None else 0.04 * min(terrain.width, terrain.height)
    for around in centres:
        p = draw(around, sd)
        if p is None:
            raise FoodPlacementError(
                [
                    f"food.patches: only {len(positions)} of {count} patches could be placed in "
                    f"free space reachable from the nest, at least {min_distance:g} from it, in "
                    f"{tries} draws"
                ]
            )
        positions.append(p)
    return Placement(tuple(positions), tuple(unreachable))


def check_positions(
    terrain: Terrain, nest: Point, positions: list[Any], *, field_name: str = "food.positions"
) -> list[str]:
    """Problems with given patch positions: outside, inside an obstacle, or unreachable."""
    problems = []
    for i, raw in enumerate(positions):
        p = (float(raw[0]), float(raw[1]))
        where = f"{field_name}[{i}]"
        if not terrain.in_bounds(p):
            problems.append(f"{where}: outside the terrain (got {list(p)})")
        elif terrain.contains(p):
            problems.append(f"{where}: inside an obstacle (got {list(p)})")
        elif not math.isfinite(terrain.shortest_path(nest, p)[0]):
            problems.append(f"{where}: not reachable from the nest (got {list(p)})")
    return problems


class FoodSupply:
    """All patches of a run, with the totals the model reports.

    Args:
        positions: The patch points.
        quantity: Initial units of each patch.
        regrowth: Units per step each patch regrows.
        unreachable: Rejected draws (reported in the summary).
    """

    def __init__(
        self,
        positions: list[Point] | tuple[Point, ...],
        quantity: int,
        regrowth: float = 0.0,
        unreachable: tuple[Point, ...] = (),
    ) -> None:
        self.patches = [
            FoodPatch(i, (float(p[0]), float(p[1])), int(quantity), int(quantity), float(regrowth))
            for i, p in enumerate(positions)
        ]
        self._tally = [sum(p.quantity for p in self.patches), 0]
        for p in self.patches:
            p._tally = self._tally
        # Only these regrow: a step of regrowth skips the rest (all of them, most often).
        self._regrowing = [p for p in self.patches if p.regrowth > 0.0]
        self.unreachable = tuple(unreachable)
        self._xy = np.array([p.position for p in self.patches], dtype=np.float64).reshape(-1, 2)
        self._xs = self._xy[:, 0].tolist()
        self._ys = self._xy[:, 1].tolist()
        # Per view radius: the cells (of side the radius) near each patch; see `visible_from`.
        self._cells: dict[float, dict[tuple[float, float], tuple[int, ...]] | None] = {}

    def __len__(self) -> int:
        return len(self.patches)

    def __getitem__(self, i: int) -> FoodPatch:
        return self.patches[i]

    @property
    def initial(self) -> int:
        """Units at the start, all patches."""
        return sum(p.initial for p in self.patches)

    @property
    def remaining(self) -> int:
        """Units left on the patches."""
        return self._tally[0]

    @property
    def regrown(self) -> int:
        """Units regrown so far."""
        return self._tally[1]

    @property
    def regrows(self) -> bool:
        """Whether any patch regrows."""
        return bool(self._regrowing)

    def regrow(self) -> int:
        """One step of regrowth of every patch; returns the units added."""
        return sum(p.regrow() for p in self._regrowing) if self._regrowing else 0

    def visible_from(self, terrain: Terrain, point: Any, radius: float) -> list[int]:
        """Ids of the patches seen from ``point``: within ``radius`` on a free sight line.

        Every forager asks this after every step, and most of the time no patch is near: the
        patches are looked up in a grid of cells of side ``radius`` (`_near`), and only those
        that may lie within the radius get the exact test (the same arithmetic, in id order).
        """
        px, py = float(point[0]), float(point[1])
        radius = float(radius)
        if radius in self._cells:
            cells = self._cells[radius]
        else:
            cells = self._cells[radius] = self._near(radius)
        if cells is None:  # no grid for this radius: test every patch
            near: Any = range(len(self._xs))
        else:
            near = cells.get((px // radius, py // radius))
            if not near:
                return []
        r2 = radius * radius
        xs, ys = self._xs, self._ys
        seen = []
        for i in near:
            x, y = xs[i], ys[i]
            dx, dy = x - px, y - py
            if dx * dx + dy * dy <= r2 and terrain.is_free((px, py), (x, y)):
                seen.append(i)
        return seen

    def _near(self, radius: float) -> dict[tuple[float, float], tuple[int, ...]] | None:
        """Cell ``(x // radius, y // radius)`` -> ids (ascending) of the patches that may be
        within ``radius`` of a point of it; None (no grid) for a radius that is not a positive
        number or is tiny against the coordinates.

        A cell lists every patch whose disc, widened by a margin far above rounding, meets it:
        a point that sees a patch lies in one of these cells even where ``//`` rounds.
        """
        coords = [radius, *map(abs, self._xs), *map(abs, self._ys)]
        if not (radius > 0 and all(map(math.isfinite, coords))):
            return None
        scale = max(coords)
        reach = radius + 1e-6 * scale
        if reach > 2.0 * radius:  # a radius tiny against the coordinates: too many cells
            return None
        cells: dict[tuple[float, float], list[int]] = {}
        for i, (x, y) in enumerate(zip(self._xs, self._ys, strict=True)):
            x0, x1 = (x - reach) // radius, (x + reach) // radius
            y0, y1 = (y - reach) // radius, (y + reach) // radius
            for cx in range(int(x0), int(x1) + 1):
                for cy in range(int(y0), int(y1) + 1):
                    cells.setdefault((float(cx), float(cy)), []).append(i)
        return {key: tuple(ids) for key, ids in cells.items()}

    def features(self, first_id: int = 0) -> list[dict[str, Any]]:
        """GeoJSON Point features of the patches (kind ``"food"``) with their counts.

        Args:
            first_id: Feature id of the first patch; the others follow. The ``id`` is the
                feature's, unique in its collection (GIS tools take it for the feature id);
                ``patch_id`` is the patch's, as in trips.csv.
        """
        return [
            {
                "type": "Feature",
                "properties": {
                    "kind": "food",
                    "id": first_id + k,
                    "patch_id": p.id,
                    "initial": p.initial,
                    "remaining": p.quantity,
                    "taken": p.taken,
                    "regrown": p.regrown,
                    "regrowth": p.regrowth,
                },
                "geometry": {"type": "Point", "coordinates": list(p.position)},
            }
            for k, p in enumerate(self.patches)
        ]
