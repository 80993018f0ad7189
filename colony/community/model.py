"""`ColonyModel`: the Mesa model of a foraging colony, the one place where terrain, explorer and
Mesa meet.

A colony of `Forager` agents lives at a nest on a terrain of polygon obstacles, with food patches
placed in free space reachable from the nest. Every parameter is a keyword argument with a
default, so ``mesa.batch_run(ColonyModel, parameters={...})`` works as it is::

    mesa.batch_run(ColonyModel, parameters={"foragers": [1, 4], "strategy": ["omniscient",
                   "random"]}, iterations=2, max_steps=300)

Randomness comes only from ``self.rng`` (Mesa's seeded ``numpy.random.Generator``), consumed in a
fixed order: food placement first, then one child generator per forager (``rng.spawn``), then the
activation order of every step (``rng.permutation``). Mesa's ``self.random`` is never used
(``AgentSet.shuffle_do`` would use it). The terrain is generated from ``terrain_seed`` (default:
``seed``), as ``colony terrain`` does, and cached per (parameters, seed) in this process.

The defaults are a colony that shows foraging within the first 200 steps, whatever the seed
(a Mesa user's first batch run): ten explorers of the quickstart scenario's speed (4) and view
radius (40) on `DEFAULT_TERRAIN`, a 600 x 600 terrain of the default obstacle density (22
circles, as 60 on the default 1000 x 1000), with five patches of 20 units.

One step: food regrows; every forager steps, in a random order; the foragers at the nest (within
``nest_radius`` of it, default the view radius) share (`share_at_nest`) whenever that group
changes; trajectories are recorded; coverage is updated every ``coverage_every`` steps
and at the end; the `DataCollector` collects. The run stops (``running = False``) when all food is
delivered (nothing left on the patches or carried, and no regrowth), when every forager is idle,
or at ``max_steps`` if one is given (by default none: the caller's loop, or `mesa.batch_run`'s
``max_steps``, is the limit; ``colony run`` gives the scenario's ``run.steps``).
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from pathlib import Path
from typing import Any

import mesa
import numpy as np

from colony.community.agents import Forager, ForagerState, share_at_nest
from colony.community.food import FoodSupply, Placement, check_positions, place_patches
from colony.community.metrics import (
    CoverageTracker,
    Trip,
    food_per_distance,
    food_per_forager_step,
)
from colony.community.nest import find_nest
from colony.community.recorder import AgentRecords, Column, Track
from colony.community.strategies import STRATEGIES, make_strategy
from colony.terrain import Terrain, TerrainParams, generate_terrain
from colony.terrain.shortest import DistanceField, distance_field

__all__ = [
    "DEFAULT_TERRAIN",
    "ColonyDataCollector",
    "ColonyModel",
    "ColonySetupError",
    "find_nest",
    "make_terrain",
    "setup_world",
]

SHARING = ("none", "patches", "maps")
PLACEMENTS = ("random", "clustered")
REPLANS = ("eager", "lazy")

DEFAULT_TERRAIN = TerrainParams(width=600.0, height=600.0, circles=22)
"""The terrain of ``ColonyModel()``: `TerrainParams`' defaults on a smaller square."""

_TERRAINS: OrderedDict[tuple[TerrainParams, int], Terrain] = OrderedDict()
_TERRAIN_CACHE = 8
_STATES = tuple(ForagerState)
_STATE_VALUES = tuple(s.value for s in _STATES)


class ColonyDataCollector(mesa.DataCollector):
    """Mesa's `DataCollector`, filled from one pass over the colony per step.

    The reporters are declared as for a plain collector, so ``model_reporters`` and
    ``agent_reporters`` name the columns, in order, that the data frames and `mesa.batch_run`
    see. `collect` does not call them one by one, though (a dozen model reporters, five
    attribute reporters per forager, each a chain of properties, every step): it takes the
    values from ``model._records()``, which computes the same values in one pass. The tests
    check that a plain `DataCollector` with the same reporters records the same.

    What it records is kept compactly (`colony.community.recorder`, issue 21): ``model_vars``
    holds a `Column` per reporter and ``_agent_records`` is an `AgentRecords` over the model's
    trajectories, each read as Mesa's lists and dict are.
    """

    def __init__(self, model_reporters: dict[str, Any], agent_reporters: dict[str, Any]):
        super().__init__(model_reporters=model_reporters, agent_reporters=agent_reporters)
        for name in self.model_reporters:
            self.model_vars[name] = Column()
        self._columns = [self.model_vars[name] for name in self.model_reporters]

    def collect(self, model: ColonyModel) -> None:
        """Record the model's values and its agents' values at this step."""
        row, agents = model._records()
        for column, value in zip(self._columns, row, strict=True):
            column.append(value)
        if not isinstance(self._agent_records, AgentRecords):
            self._agent_records = AgentRecords(model._track, [r[1] for r in agents])
        self._agent_records.add(model.steps, agents)

    def nbytes(self) -> int:
        """Bytes of what it recorded (the model columns and the agent records)."""
        records = self._agent_records
        held = records.nbytes() if isinstance(records, AgentRecords) else 0
        return held + sum(c.nbytes() for c in self._columns)


class ColonySetupError(ValueError):
    """A colony that cannot be set up; `problems` holds ``"field.path: message"`` lines."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def make_terrain(params: TerrainParams | None, seed: int) -> Terrain:
    """`generate_terrain`, cached per ``(params, seed)`` in this process (a few most recent)."""
    params = params if params is not None else TerrainParams()
    key = (params, int(seed))
    terrain = _TERRAINS.get(key)
    if terrain is None:
        if params.file is not None:  # a scenario's own terrain file (issue 17.10)
            terrain = Terrain.from_geojson_file(params.file)
        else:
            terrain = generate_terrain(params, int(seed))
        _TERRAINS[key] = terrain
        while len(_TERRAINS) > _TERRAIN_CACHE:
            _TERRAINS.popitem(last=False)
    else:
        _TERRAINS.move_to_end(key)
    return terrain


def setup_world(
    terrain: Terrain,
    *,
    rng: np.random.Generator,
    nest: Any = None,
    speed: float = 2.0,
    view_radius: float = 30.0,
    food_patches: int = 5,
    food_placement: str = "random",
    food_positions: Any = None,
    food_min_distance: float | None = None,
) -> tuple[tuple[float, float], Placement]:
    """The nest and the food patches of a colony (the model's first use of its generator).

    ``check_scenario`` calls this with ``np.random.default_rng(seed)`` to see exactly what the
    model will set up.

    Raises:
        ColonySetupError: naming ``colony.nest`` or ``food.*`` for each problem.
    """
    if nest is None:
        where = find_nest(terrain, max(2.0 * speed, 0.5 * view_radius))
        if where is None:
            raise ColonySetupError(
                ["colony.nest: no free point with clearance found near the centre; give one"]
            )
        nest_pt = where
    else:
        nest_pt = (float(nest[0]), float(nest[1]))
        if not (
            math.isfinite(nest_pt[0]) and math.isfinite(nest_pt[1]) and terrain.in_bounds(nest_pt)
        ):
            raise ColonySetupError([f"colony.nest: outside the terrain (got {list(nest_pt)})"])
        if terrain.contains(nest_pt):
            raise ColonySetupError([f"colony.nest: inside an obstacle (got {list(nest_pt)})"])
    if food_positions is not None:
        problems = check_positions(terrain, nest_pt, list(food_positions))
        if problems:
            raise ColonySetupError(problems)
        placement = Placement(tuple((float(x), float(y)) for x, y in food_positions), ())
    else:
        if food_min_distance is None:
            food_min_distance = max(2.0 * view_radius, 0.1 * min(terrain.width, terrain.height))
        placement = place_patches(
            terrain,
            nest_pt,
            int(food_patches),
            rng=rng,
            placement=food_placement,
            min_distance=float(food_min_distance),
        )
    return nest_pt, placement


class ColonyModel(mesa.Model):
    """A foraging colony on a procedurally generated terrain.

    Args:
        foragers: Number of foragers.
        speed: Longest step of a forager.
        view_radius: Radius of a forager's view (above ``speed``).
        strategy: ``"explorer"``, ``"random"``, ``"bug2"`` or ``"omniscient"``.
        sharing: ``"none"``, ``"patches"`` or ``"maps"`` (at the nest).
        capacity: Food units a forager carries per trip.
        replan: The explorer's replanning setting (``"eager"`` or ``"lazy"``).
        food_patches: Number of patches (ignored when ``food_positions`` is given).
        food_quantity: Initial units per patch.
        food_placement: ``"random"`` or ``"clustered"``.
        food_positions: Explicit patch points, or None to draw them.
        food_min_distance: Least distance of a drawn patch from the nest (default
            ``max(2 view_radius, 10 % of the shorter side)``).
        regrowth: Units per step each patch regrows (up to its initial quantity).
        terrain: A `Terrain`, `TerrainParams`, a scenario (its ``terrain`` table and run seed),
            or None for `DEFAULT_TERRAIN`.
        terrain_seed: Seed of the generated terrain (default: ``seed``, else 0).
        nest: The nest, or None for a free point near the centre with clearance.
        nest_radius: Foragers within this distance of the nest are *at the nest* for sharing
            (default: the view radius; 0: only those standing on it).
        max_steps: Step limit of the run, or None (the default) for none of the model's own:
            the caller's loop, or `mesa.batch_run`'s ``max_steps``, is the limit.
            `from_scenario` sets it to the scenario's ``run.steps`` (``colony run``). Give one
            for Mesa's ``run_model()``, which otherwise steps until the colony is done.
        coverage_every: Steps between coverage updates (also at the end).
        seed: Seed of ``self.rng`` (Mesa); give ``seed`` or ``rng``, not both.
        rng: As on `mesa.Model`: a seed or a `numpy.random.Generator` (or anything
            `numpy.random.default_rng` takes) for ``self.rng``. An integer ``rng`` is exactly
            ``seed`` (the same generator, the same terrain seed); for any other ``rng`` the
            terrain seed defaults to 0, as without a seed.
    """

    def __init__(
        self,
        *,
        foragers: int = 10,
        speed: float = 4.0,
        view_radius: float = 40.0,
        strategy: str = "explorer",
        sharing: str = "none",
        capacity: int = 1,
        replan: str = "eager",
        food_patches: int = 5,
        food_quantity: int = 20,
        food_placement: str = "random",
        food_positions: Any = None,
        food_min_distance: float | None = None,
        regrowth: float = 0.0,
        terrain: Any = None,
        terrain_seed: int | None = None,
        nest: Any = None,
        nest_radius: float | None = None,
        max_steps: int | None = None,
        coverage_every: int = 10,
        seed: int | None = None,
        rng: Any = None,
    ) -> None:
        super().__init__(seed=seed, rng=rng)
        if seed is None and isinstance(rng, int | np.integer) and not isinstance(rng, bool):
            seed = int(rng)  # mesa 3.3: rng=N and seed=N make the same generator
        _check_args(
            foragers,
            speed,
            view_radius,
            strategy,
            sharing,
            capacity,
            replan,
            food_quantity,
            food_placement,
            regrowth,
            max_steps,
            coverage_every,
        )
        self.n_foragers = int(foragers)
        self.speed = float(speed)
        self.view_radius = float(view_radius)
        self.strategy = strategy
        self.sharing = sharing
        self.capacity = int(capacity)
        self.replan = replan
        self.max_steps = None if max_steps is None else int(max_steps)
        self.coverage_every = int(coverage_every)
        self.nest_radius = self.view_radius if nest_radius is None else float(nest_radius)
        self._nest_group: tuple[int, ...] = ()
        self.terrain = self._terrain(terrain, terrain_seed, seed)
        self.nest, placement = setup_world(
            self.terrain,
            rng=self.rng,
            nest=nest,
            speed=self.speed,
            view_radius=self.view_radius,
            food_patches=food_patches,
            food_placement=food_placement,
            food_positions=food_positions,
            food_min_distance=food_min_distance,
        )
        self.food = FoodSupply(placement.positions, food_quantity, regrowth, placement.unreachable)
        self.food_delivered = 0
        self.trips: list[Trip] = []
        self._ratio_sum = 0.0
        self._ratio_n = 0
        self._trips_seen = 0
        rngs = self.rng.spawn(self.n_foragers)
        self.foragers: list[Forager] = []
        for child in rngs:
            nav = make_strategy(
                strategy,
                self.terrain,
                self.nest,
                speed=self.speed,
                view_radius=self.view_radius,
                rng=child,
                replan=replan,
            )
            self.foragers.append(Forager(self, nav, self.nest, self.capacity))
        self._paths: dict[tuple[tuple[float, float], tuple[float, float]], float] = {}
        self._nest_field: DistanceField | None = None
        self.coverage_tracker = CoverageTracker(self.terrain)
        self._cov_rows = [0] * self.n_foragers
        self._cov_step = 0
        # Every forager's position after every step, in float64 chunks (`Track`: 16 bytes per
        # forager-step; the agent records' x and y are read from it too).
        self._track = Track(self.n_foragers)
        self._track.append([f.xy for f in self.foragers])
        self._update_coverage()
        self.datacollector = ColonyDataCollector(
            model_reporters={
                "food_delivered": "food_delivered",
                "food_remaining": lambda m: m.food.remaining,
                "food_carried": lambda m: m.food_carried,
                "food_regrown": lambda m: m.food.regrown,
                "coverage": lambda m: m.coverage_tracker.value,
                "trips_completed": lambda m: len(m.trips),
                "mean_return_ratio": lambda m: m.mean_return_ratio,
                "distance_walked": lambda m: m.distance_walked,
                "food_per_distance": lambda m: m.food_per_distance,
                "food_per_forager_step": lambda m: m.food_per_forager_step,
                **{f"foragers_{s.value}": (lambda m, s=s: m.count_state(s)) for s in ForagerState},
            },
            agent_reporters={
                "x": "x",
                "y": "y",
                "state": "state_name",
                # Not the model reporters' names: batch_run merges a row's model and agent
                # values into one dict, where an agent's would overwrite the colony's total.
                "forager_distance_walked": "distance_walked",
                "forager_food_delivered": "food_delivered",
            },
        )
        self._collect()

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_scenario(cls, scenario: Any, **overrides: Any) -> ColonyModel:
        """A model with every setting of a `colony.scenario.Scenario` (keyword overrides win)."""
        return cls(**{**scenario_kwargs(scenario), **overrides})

    @staticmethod
    def _terrain(terrain: Any, terrain_seed: int | None, seed: int | None) -> Terrain:
        tseed = terrain_seed if terrain_seed is not None else (seed if seed is not None else 0)
        if isinstance(terrain, Terrain):
            return terrain
        if isinstance(terrain, str | os.PathLike):  # a terrain.geojson, e.g. of an earlier run
            return Terrain.from_geojson(Path(terrain).read_text(encoding="utf-8"))
        if terrain is None or isinstance(terrain, TerrainParams):
            return make_terrain(DEFAULT_TERRAIN if terrain is None else terrain, int(tseed))
        if hasattr(terrain, "terrain") and hasattr(terrain, "run"):  # a Scenario
            s = terrain_seed if terrain_seed is not None else terrain.run.seed
            return make_terrain(terrain.terrain, int(s))
        raise TypeError(
            f"terrain: a Terrain, TerrainParams, scenario or GeoJSON path (got {type(terrain)})"
        )

    # ------------------------------------------------------------------ one step

    def step(self) -> None:
        """One step of the colony (see the module docstring)."""
        self.food.regrow()
        foragers = self.foragers
        for i in self.rng.permutation(self.n_foragers).tolist():
            foragers[i].step()
        xys = [f.xy for f in foragers]
        self._share(xys)
        self._track.append(xys)
        if len(self.trips) > self._trips_seen:
            for trip in self.trips[self._trips_seen :]:
                ratio = trip.return_ratio
                if math.isfinite(ratio):
                    self._ratio_sum += ratio
                    self._ratio_n += 1
            self._trips_seen = len(self.trips)
        limit = self.max_steps is not None and self.steps >= self.max_steps
        done = limit or self.all_delivered or self.all_idle
        if done or self.steps - self._cov_step >= self.coverage_every:
            self._update_coverage()
        self._collect()
        if done:
            self.running = False

    def nest_group(self) -> list[Forager]:
        """The foragers at the nest now: within ``nest_radius`` of it, in creation order."""
        return self._at_nest([f.xy for f in self.foragers])

    def _at_nest(self, xys: list[tuple[float, float]]) -> list[Forager]:
        nx, ny = self.nest
        r = self.nest_radius
        hypot = math.hypot
        return [
            f for f, (x, y) in zip(self.foragers, xys, strict=True) if hypot(x - nx, y - ny) <= r
        ]

    def _share(self, xys: list[tuple[float, float]]) -> None:
        # Foragers share when the group at the nest changes (someone arrives or leaves): members
        # that stay together learn nothing from sharing again.
        group = self._at_nest(xys)
        key = tuple(int(f.unique_id) for f in group)
        if key != self._nest_group:
            share_at_nest(group, self.sharing)
        self._nest_group = key

    def true_return(self, point: tuple[float, float]) -> float:
        """The shortest path length from ``point`` to the nest (`Terrain.shortest_path`'s, up
        to rounding).

        From the nest's `colony.terrain.shortest.DistanceField`, made at the first call (one
        Dijkstra from the nest serves every trip), and cached: pickups happen exactly at the
        patches, so a run asks for a few points only.
        """
        key = (point, self.nest)
        length = self._paths.get(key)
        if length is None:
            if self._nest_field is None:
                self._nest_field = distance_field(self.terrain, self.nest)
            length = self._paths[key] = self._nest_field.length_from(point)
        return length

    def _update_coverage(self) -> None:
        groups: list[tuple[np.ndarray, np.ndarray | None]] = []
        track = None
        for i, f in enumerate(self.foragers):
            memory = f.navigator.memory
            if memory is not None:
                caps = memory.capsules
                groups.append((np.asarray(caps[self._cov_rows[i] :]), memory.open_capsule))
                self._cov_rows[i] = len(caps)
            else:
                if track is None:
                    track = self._track.array(self._cov_step)
                pts = track[:, i]
                if len(pts) == 1:
                    pts = np.concatenate([pts, pts])
                r = np.full((len(pts) - 1, 1), self.view_radius)
                groups.append((np.concatenate([pts[:-1], pts[1:], r], axis=1), None))
        self.coverage_tracker.add_groups(groups)
        self.coverage_tracker.measure()
        self._cov_step = self.steps

    # ------------------------------------------------------------------ reporters

    @property
    def food_carried(self) -> int:
        """Units carried by foragers now."""
        return sum(f.carrying for f in self.foragers)

    @property
    def all_delivered(self) -> bool:
        """Nothing left on the patches or carried, and nothing regrows."""
        return not self.food.regrows and self.food.remaining == 0 and self.food_carried == 0

    @property
    def all_idle(self) -> bool:
        """Every forager idle (nothing left for the colony to do)."""
        return all(f.state is ForagerState.IDLE for f in self.foragers)

    @property
    def coverage(self) -> float:
        """Coverage at the last update."""
        return self.coverage_tracker.value

    @property
    def distance_walked(self) -> float:
        """Distance walked by the whole colony."""
        return float(sum(f.distance_walked for f in self.foragers))

    @property
    def mean_return_ratio(self) -> float:
        """Mean over completed trips of return length / true optimum (NaN before any trip)."""
        return self._ratio_sum / self._ratio_n if self._ratio_n else math.nan

    @property
    def food_per_distance(self) -> float:
        """Food delivered per unit of distance walked."""
        return food_per_distance(self.food_delivered, self.distance_walked)

    @property
    def food_per_forager_step(self) -> float:
        """Food delivered per forager-step."""
        return food_per_forager_step(self.food_delivered, self.n_foragers, self.steps)

    def count_state(self, state: ForagerState) -> int:
        """Number of foragers in a state."""
        return sum(1 for f in self.foragers if f.state is state)

    def _collect(self) -> None:
        """Record this step's data (`ColonyDataCollector`)."""
        self.datacollector.collect(self)

    def _records(self) -> tuple[list[Any], list[tuple[Any, ...]]]:
        """This step's values of the model reporters, in order, and the agent records.

        What the reporters of the `datacollector` give, computed in one pass over the foragers.
        """
        step = self.steps
        counts = dict.fromkeys(_STATE_VALUES, 0)
        walked = []
        carried = 0
        agents = []
        for f in self.foragers:
            x, y = f.xy
            state = f.state._value_  # Enum.value is a slow descriptor
            counts[state] += 1
            distance = f.distance_walked
            walked.append(distance)
            carried += f.carrying
            agents.append((step, f.unique_id, x, y, state, distance, f.food_delivered))
        distance = float(sum(walked))  # the order of `distance_walked`: the same float
        delivered = self.food_delivered
        row = [
            delivered,
            self.food.remaining,
            carried,
            self.food.regrown,
            self.coverage_tracker.value,
            len(self.trips),
            self.mean_return_ratio,
            distance,
            food_per_distance(delivered, distance),
            food_per_forager_step(delivered, self.n_foragers, step),
            *counts.values(),
        ]
        return row, agents

    @property
    def trajectories(self) -> np.ndarray:
        """``(steps + 1, foragers, 2)`` every forager's position after every step (0: start)."""
        return self._track.array()

    @property
    def records_nbytes(self) -> int:
        """Bytes of what the run recorded: trajectories, model columns and agent records."""
        return self._track.nbytes() + self.datacollector.nbytes()

    def geojson_features(self) -> list[dict[str, Any]]:
        """GeoJSON features of the nest and the patches, for `Terrain.to_geojson`.

        Their ids follow the obstacles' (``0 .. m - 1``): the nest is ``m``, the patches
        ``m + 1 ...``, so that every feature of terrain.geojson has its own id.
        """
        m = self.terrain.n_obstacles
        nest = {
            "type": "Feature",
            "properties": {"kind": "nest", "id": m},
            "geometry": {"type": "Point", "coordinates": list(self.nest)},
        }
        return [nest, *self.food.features(first_id=m + 1)]


def scenario_kwargs(scenario: Any) -> dict[str, Any]:
    """`ColonyModel` keyword arguments from a scenario's tables."""
    colony, food, run = scenario.colony, scenario.food, scenario.run
    return {
        "foragers": colony.foragers,
        "speed": colony.speed,
        "view_radius": colony.view_radius,
        "strategy": colony.strategy,
        "sharing": colony.sharing,
        "capacity": colony.capacity,
        "replan": colony.replan,
        "nest": colony.nest,
        "nest_radius": colony.nest_radius,
        "food_patches": food.patches,
        "food_quantity": food.quantity,
        "food_placement": food.placement,
        "food_positions": food.positions,
        "food_min_distance": food.min_distance,
        "regrowth": food.regrowth,
        "terrain": scenario.terrain,
        "terrain_seed": run.seed,
        "max_steps": run.steps,
        "seed": run.seed,
    }


def _check_args(
    foragers,
    speed,
    view_radius,
    strategy,
    sharing,
    capacity,
    replan,
    quantity,
    placement,
    regrowth,
    max_steps,
    coverage_every,
) -> None:
    problems = []

    def need(ok: bool, msg: str) -> None:
        if not ok:
            problems.append(msg)

    need(isinstance(foragers, int | np.integer) and foragers >= 1, f"foragers: >= 1 ({foragers!r})")
    need(speed > 0 and math.isfinite(speed), f"speed: a positive number ({speed!r})")
    need(view_radius > speed, f"view_radius: must be above speed ({view_radius!r} <= {speed!r})")
    need(strategy in STRATEGIES, f"strategy: one of {sorted(STRATEGIES)} ({strategy!r})")
    need(sharing in SHARING, f"sharing: one of {list(SHARING)} ({sharing!r})")
    need(int(capacity) >= 1, f"capacity: >= 1 ({capacity!r})")
    need(replan in REPLANS, f"replan: one of {list(REPLANS)} ({replan!r})")
    need(int(quantity) >= 1, f"food_quantity: >= 1 ({quantity!r})")
    need(placement in PLACEMENTS, f"food_placement: one of {list(PLACEMENTS)} ({placement!r})")
    need(regrowth >= 0, f"regrowth: >= 0 ({regrowth!r})")
    need(max_steps is None or int(max_steps) >= 1, f"max_steps: >= 1 or None ({max_steps!r})")
    need(int(coverage_every) >= 1, f"coverage_every: >= 1 ({coverage_every!r})")
    if problems:
        raise ValueError("; ".join(problems))
