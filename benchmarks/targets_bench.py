"""The performance targets of issue 8 (item 3), each measured as a ratio in one process.

``python -m benchmarks targets [--quick]`` prints one table, *measure | value | target | met*,
and a table of the numbers behind it. The reference workload is ``scenarios/valley.toml`` as
``colony run`` runs it (its terrain, food, speed 4, view radius 40, patch sharing, coverage
every 10 steps), explorer strategy, 50 foragers, 2,000 steps (`reference_model`).

How costs are timed
===================

This machine is shared, so every cost is **CPU time of this process** (``time.process_time``:
time slices taken by other processes do not count), and every colony cost is moreover expressed
in units of a **Boids metronome** run interleaved with it: Mesa's BoidFlockers example (200
boids), a fresh flock (seed 1) stepped 5 steps untimed and then 100 timed steps (exactly the
workload of ``colony_bench``), over and over, in *ticks* of `TICK` steps. Models under test run
in lockstep with it, `CHUNK` steps of each model between two ticks, every step timed. A step's
cost is divided by the Boids cost per agent-step of the ticks around it (a rolling mean over one
whole flock cycle, 20 ticks, so every stage of the flock weighs the same), which cancels what
load does to both. A small colony runs once before anything is timed (`warm_up`: compiled kernels
loaded, first calls made), and what the process holds then (the models built, their terrains and
shared tables) is frozen out of Python's garbage collector (``gc.freeze``) for the lockstep: a full
collection then scans the run's own objects, not every model's setup. Each measure is then a ratio
of mean costs in those units. The reference and 16 x runs are made `AREA_RUNS` times afresh (5: one
run's ratios move by about 0.1 from run to run here), and measures 1, 2 and 4 are each the median
run's; every run's values are printed below the table:

1. **Boids.** The reference workload's mean cost per forager-step, in Boids agent-steps
   (target <= 1.0).
2. **Area.** The same 50 foragers (speed, view radius) on a terrain of 16 x the area at the same
   density: the reference terrain tiled 4 x 4 (`tiled_model`: every obstacle copied into each
   tile), the food patches likewise (16 x as many, same quantity each) and the nest at its place
   in tile (2, 2), so the density of obstacles and of food is exactly the reference's and so is
   the ground round the nest; only the area grows. Mean cost per forager-step at 16 x over at
   1 x, both over the steps both ran (target <= 1.3). The 1 x run is the reference run (the runs
   go in lockstep). Printed beside it, not the target: the same ratio for a *generated* 16 x
   terrain (width and height x 4, the generator's ``circles`` and ``max_failures`` x 16, as
   ``terrain_bench`` makes its 16 x terrains; food patches x 16 with the least nest distance kept
   at its 1 x value), with both terrains' obstacle shares: that terrain is another draw, and
   on valley.toml a denser one (obstacles cover 13.5 % of it against 11.3 % of the reference),
   so it measures a different terrain as much as a larger one.
3. **Foragers.** The reference workload with 200 foragers over the same with 10, run in lockstep,
   over the steps both ran (the 200 deliver all the food sooner and stop: the common steps are
   the 200-forager run's) (target <= 1.2).
4. **Memory filling.** In the reference run, the mean cost per forager-step over the last tenth
   of the steps run over that of the first tenth (target <= 2).
5. **Tables.** On a generated terrain of about 500 vertices (`TerrainParams` defaults, seed 1), a
   cold build of everything the terrain builds lazily for shortest paths, from the polygons on:
   `Terrain.from_polygons`, the grid (`Terrain.grid`), TPN and TPI (`Terrain.visibility`) and the
   reduced path graph (`colony.terrain.shortest.path_graph`), on a fresh `Terrain` each time;
   against pyvisgraph's ``VisGraph.build`` on the same polygons (one worker). Speed ratio, median
   over rounds of (pyvisgraph once, ours median of 3) (target >= 20). And 20 random free
   start/goal pairs: `Terrain.shortest_path` lengths against pyvisgraph's ``shortest_path``
   lengths, equal within 1e-6 relative; the value is the share that agree (target 1: all).
6. **Bytes per forager.** On ``memory_bench``'s terrain of about 10,000 vertices (4,500 x 4,500,
   1,250 circles, seed 7), one explorer's memory is filled by ``memory_bench``'s lawnmower walk
   over the lower half (rows 1.8 R apart, view radius R = 30, steps of 5, round the obstacles);
   **half coverage** means that: its explored area (the union of its capsules) then covers about
   half the free area (measured with `CoverageTracker`, printed). An `Explorer` (same R and speed)
   then takes that memory, builds its link graph of everything known (`LinkGraph.update`), plans
   and walks the known way back to the walk's start (up to 300 steps) and then heads 300 steps
   for a point in the unexplored upper half (path manager planning). Counted: everything
   reachable from the explorer that is not shared terrain-wide (the terrain with its grid and
   tables, and the module-level shared caches of ``colony``), by ``sys.getsizeof`` over the
   object graph, numpy buffers included (component shares printed); cross-checked by tracemalloc:
   the bytes allocated by a clone of the explorer that keeps every shared object (unpickled from
   a pickle that refers to them): what one more such forager costs. The value is the larger of
   the two (target <= 2 MB, read as 2 MiB). Why a scripted walk: an `Explorer` exploring on its
   own (``explore()``) needs some 40,000 steps to cover half of this terrain, and its steps grew
   to about 13 ms by step 14,000 when this was written, far past this section's time budget. So
   the link graph is built in one go over the walked memory, where a forager builds it bit by
   bit; by their definition the links are the same, the bookkeeping of pending candidates may
   differ.

Run alone with ``python -m benchmarks targets``; the functions here (one per measure) are also
what ``tests/test_benchmarks.py`` runs at a tiny size.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import gc
import io
import itertools
import math
import pickle
import statistics
import sys
import time
import tracemalloc
import types
import weakref
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from mesa.examples.basic.boid_flockers.model import BoidFlockers

from benchmarks import Table
from colony.community.metrics import CoverageTracker
from colony.community.model import ColonyModel
from colony.explorer import Explorer, ExplorerStatus, TerrainMemory
from colony.explorer.memory import build_view_cells
from colony.scenario import Scenario, load_scenario
from colony.terrain import Terrain, TerrainParams, generate_terrain
from colony.terrain.pair_index import pair_index
from colony.terrain.shortest import path_graph

__all__ = [
    "FORAGERS",
    "STEPS",
    "BoidsClock",
    "Target",
    "Trace",
    "bytes_per_forager",
    "lockstep",
    "measure_area",
    "measure_boids_and_fill",
    "measure_bytes",
    "measure_foragers",
    "measure_tables",
    "reference_model",
    "run_steps",
    "scaled_params",
    "targets_section",
    "tiled_model",
    "warm_up",
]

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "valley.toml"
FORAGERS = 50
STEPS = 2000
STRATEGY = "explorer"

BOIDS = 200
TICK = 5
"""Boids steps per metronome tick."""
CYCLE = 100
"""Timed Boids steps of one flock before a fresh one (after `BOIDS_WARMUP` untimed steps)."""
BOIDS_WARMUP = 5
CHUNK = 20
"""Colony steps of each model between two metronome ticks."""

AREA_SCALE = 4
"""Tiles (and generator scale) per side of the 16 x area terrain."""
AREA_RUNS = 5
"""Times the reference and 16 x runs are made afresh; each of targets 1, 2 and 4 is the median
run's (one run's area ratio moves by about 0.1 from run to run on this shared machine: five runs
of the same code gave 1.24 to 1.35)."""
FEW, MANY = 10, 200
HALF_PARAMS = TerrainParams(width=4500.0, height=4500.0, circles=1250, max_failures=5000)
"""``memory_bench``'s terrain of about 10,000 vertices (seed `HALF_SEED`)."""
HALF_SEED = 7
MIB = 2**20

clock = time.process_time
"""CPU time of this process: the clock of every cost here (see the module docstring)."""


# ---------------------------------------------------------------------------- rows


@dataclass
class Target:
    """One row of the targets table."""

    measure: str
    value: float
    bound: float
    op: str  # "<=" or ">="
    detail: str = ""
    unit: str = ""

    @property
    def met(self) -> bool:
        ok = self.value <= self.bound if self.op == "<=" else self.value >= self.bound
        return bool(math.isfinite(self.value) and ok)

    @property
    def target(self) -> str:
        return f"{self.op} {self.bound:g}{self.unit}"

    @property
    def verdict(self) -> str:
        return "met" if self.met else "NOT met"

    def row(self) -> list[Any]:
        return [self.measure, float(self.value), self.target, self.verdict]


# ---------------------------------------------------------------------------- workloads


def _scenario() -> Scenario:
    return load_scenario(SCENARIO)


def scaled_params(params: TerrainParams, scale: float) -> TerrainParams:
    """Generator parameters of ``scale**2`` times the area at the same obstacle density."""
    area = scale * scale
    return params.model_copy(
        update={
            "width": params.width * scale,
            "height": params.height * scale,
            "circles": round(params.circles * area),
            "max_failures": round(params.max_failures * area),
        }
    )


def _prepared(model: ColonyModel) -> ColonyModel:
    """``model`` with its terrain's shared tables built (so that no timed step pays for them):
    grid, TPN and TPI, the pair index, and the view-cell lattice for its view radius."""
    _ = model.terrain.grid, model.terrain.visibility, pair_index(model.terrain)
    build_view_cells(model.terrain, model.view_radius)
    return model


def tiled_model(model: ColonyModel, tiles: int, *, steps: int = STEPS) -> ColonyModel:
    """``model``'s workload on its terrain tiled ``tiles`` x ``tiles``: ``tiles**2`` x the area
    at exactly its density.

    Every obstacle and food patch is copied into each tile (patches with their initial
    quantity), the nest is put at its place in tile ``(tiles // 2, tiles // 2)``; the foragers,
    their strategy, sharing and seed are the model's. The shared tables are built here.
    """
    t = model.terrain
    w, h = float(t.width), float(t.height)
    shifts = [(i * w, j * h) for i in range(tiles) for j in range(tiles)]
    obstacles = np.asarray(t.obstacles, dtype=object)
    polygons = [
        g
        for shift in shifts
        for g in shapely.transform(obstacles, functools.partial(np.add, shift))
    ]
    terrain = Terrain.from_polygons(polygons, tiles * w, tiles * h)
    k = tiles // 2
    nest = (model.nest[0] + k * w, model.nest[1] + k * h)
    food = [
        (p.position[0] + dx, p.position[1] + dy) for dx, dy in shifts for p in model.food.patches
    ]
    return _prepared(
        ColonyModel.from_scenario(
            _scenario(),
            foragers=model.n_foragers,
            strategy=STRATEGY,
            max_steps=steps,
            terrain=terrain,
            nest=nest,
            food_positions=food,
        )
    )


def reference_model(
    *, foragers: int = FORAGERS, steps: int = STEPS, scale: float = 1.0
) -> ColonyModel:
    """The reference workload (valley.toml, explorer), ``scale**2`` times the area if asked.

    At ``scale != 1`` the terrain is `scaled_params`, the food patches are multiplied by the area
    factor and their least distance from the nest is kept at its 1 x value. The terrain's shared
    tables (grid, TPN, TPI, the pair index, the view-cell lattice) are built here (`_prepared`),
    so the steps do not pay for them.
    """
    scenario = _scenario()
    extra: dict[str, Any] = {}
    if scale != 1.0:
        colony, food, t = scenario.colony, scenario.food, scenario.terrain
        extra = {
            "terrain": scaled_params(t, scale),
            "food_patches": round(food.patches * scale * scale),
            "food_min_distance": (
                food.min_distance
                if food.min_distance is not None
                else max(2.0 * colony.view_radius, 0.1 * min(t.width, t.height))
            ),
        }
    return _prepared(
        ColonyModel.from_scenario(
            scenario, foragers=foragers, strategy=STRATEGY, max_steps=steps, **extra
        )
    )


@functools.cache
def warm_up() -> None:
    """Run a small colony once per process before anything is timed, so that one-off costs
    (numba compiling or loading compiled kernels, first calls into numpy, scipy, shapely) land
    in no measured step."""
    run_steps(reference_model(foragers=5, steps=100), 100)


def run_steps(model: ColonyModel, steps: int) -> int:
    """Step a model until ``steps`` steps or until it stops; the steps done."""
    done = 0
    while model.running and done < steps:
        model.step()
        done += 1
    return done


# ---------------------------------------------------------------------------- the metronome


class BoidsClock:
    """Mesa's BoidFlockers as a metronome: the same work over and over, timed in ticks.

    A fresh flock (``seed``) is stepped ``warmup`` steps untimed, then ``cycle`` timed steps in
    ticks of ``tick`` steps; then a fresh flock again. ``ticks`` holds the CPU µs per agent-step
    of every tick.
    """

    def __init__(
        self,
        agents: int = BOIDS,
        tick: int = TICK,
        cycle: int = CYCLE,
        warmup: int = BOIDS_WARMUP,
        seed: int = 1,
    ) -> None:
        self.agents, self.tick_steps, self.warmup, self.seed = agents, tick, warmup, seed
        self.per_cycle = max(1, cycle // tick)
        self.ticks: list[float] = []
        self._model: BoidFlockers | None = None
        self._left = 0

    def tick(self) -> float:
        """Run one tick; its CPU µs per agent-step."""
        if self._left == 0:
            self._model = BoidFlockers(
                population_size=self.agents, width=100, height=100, seed=self.seed
            )
            for _ in range(self.warmup):
                self._model.step()
            self._left = self.per_cycle
        model = self._model
        assert model is not None
        start = clock()
        for _ in range(self.tick_steps):
            model.step()
        us = (clock() - start) / (self.tick_steps * self.agents) * 1e6
        self._left -= 1
        self.ticks.append(us)
        return us

    def reference(self, k: int) -> float:
        """µs per agent-step around the chunk that ran after tick ``k``: the mean of one whole
        cycle of ticks centred there (the first or last cycle at the ends)."""
        n, w = len(self.ticks), self.per_cycle
        if n <= w:
            return statistics.fmean(self.ticks)
        lo = min(max(0, k + 1 - w // 2), n - w)
        return statistics.fmean(self.ticks[lo : lo + w])

    @property
    def median(self) -> float:
        return statistics.median(self.ticks)


@dataclass
class Trace:
    """Per-step costs of one model in a lockstep run."""

    name: str
    foragers: int
    seconds: list[float] = field(default_factory=list)  # CPU s of each step
    tick_of: list[int] = field(default_factory=list)  # the metronome tick before each step
    boids: list[float] = field(default_factory=list)  # Boids µs per agent-step for each step
    food_delivered: int = 0
    stopped: bool = False  # the model stopped itself before the steps asked

    @property
    def steps(self) -> int:
        return len(self.seconds)

    def us(self, lo: int = 0, hi: int | None = None) -> float:
        """CPU µs per forager-step over steps ``[lo, hi)``."""
        s = self.seconds[lo:hi]
        return sum(s) / (len(s) * self.foragers) * 1e6

    def rel(self, lo: int = 0, hi: int | None = None) -> float:
        """Mean cost per forager-step over steps ``[lo, hi)``, in Boids agent-steps."""
        pairs = list(zip(self.seconds[lo:hi], self.boids[lo:hi], strict=True))
        return statistics.fmean(s / self.foragers * 1e6 / b for s, b in pairs)


def lockstep(
    models: dict[str, ColonyModel], steps: int, boids: BoidsClock, chunk: int = CHUNK
) -> dict[str, Trace]:
    """Run models in lockstep, ``chunk`` steps of each between two metronome ticks, each until
    ``steps`` steps or until it stops; every step timed (CPU)."""
    warm_up()
    traces = {name: Trace(name, m.n_foragers) for name, m in models.items()}
    # A full collection scans every object the process holds: the models' terrains and shared
    # tables, and every model of the lockstep. Frozen before the run, they are left out, so a
    # step pays for the collection of the run's own objects only (about 90 ms a full collection
    # otherwise, charged to whichever model or tick happens to trigger it).
    gc.collect()
    gc.freeze()
    try:
        boids.tick()
        while True:
            live = [n for n, m in models.items() if m.running and traces[n].steps < steps]
            if not live:
                break
            for name in live:
                model, trace = models[name], traces[name]
                k = len(boids.ticks) - 1
                for _ in range(chunk):
                    if not model.running or trace.steps >= steps:
                        break
                    start = clock()
                    model.step()
                    trace.seconds.append(clock() - start)
                    trace.tick_of.append(k)
                boids.tick()
    finally:
        gc.unfreeze()
    for name, trace in traces.items():
        trace.boids = [boids.reference(k) for k in trace.tick_of]
        trace.food_delivered = models[name].food_delivered
        trace.stopped = not models[name].running and trace.steps < steps
    return traces


def _ended(trace: Trace) -> str:
    return "stopped itself: all food delivered or all idle" if trace.stopped else "ran all"


# ---------------------------------------------------------------------------- measures 1, 2, 4


def measure_boids_and_fill(trace: Trace, boids: BoidsClock) -> tuple[list[Target], list[list]]:
    """Targets 1 (a forager-step vs a Boids agent-step) and 4 (last tenth vs first tenth)."""
    n = trace.steps
    tenth = max(1, n // 10)
    ratio = trace.rel()
    fill = trace.rel(n - tenth, n) / trace.rel(0, tenth)
    rows = [
        Target(
            f"forager-step / Boids agent-step ({trace.foragers} foragers)",
            ratio,
            1.0,
            "<=",
            f"{trace.us():.1f} CPU µs per forager-step over {n} steps ({_ended(trace)}); Boids "
            f"median tick {boids.median:.1f} µs per agent-step over {len(boids.ticks)} ticks",
        ),
        Target(
            "cost per forager-step, last tenth / first tenth",
            fill,
            2.0,
            "<=",
            f"steps {n - tenth}-{n} vs 0-{tenth}: {trace.us(n - tenth, n):.1f} vs "
            f"{trace.us(0, tenth):.1f} CPU µs per forager-step (raw)",
        ),
    ]
    details = [
        ["reference: steps run, food delivered", f"{n}, {trace.food_delivered}"],
        ["reference: CPU µs per forager-step (raw)", f"{trace.us():.1f}"],
        [
            "reference: raw µs / median Boids tick µs (unnormalised check)",
            f"{trace.us() / boids.median:.2f}",
        ],
        [
            "Boids ticks: median, 10th-90th percentile µs per agent-step",
            f"{boids.median:.1f}, {np.percentile(boids.ticks, 10):.1f}-"
            f"{np.percentile(boids.ticks, 90):.1f}",
        ],
        [
            "reference: cost per forager-step in Boids units, by tenth",
            " ".join(f"{trace.rel(k * tenth, (k + 1) * tenth):.2f}" for k in range(n // tenth)),
        ],
    ]
    return rows, details


def _by_tenth(big: Trace, small: Trace | None, s: int) -> str:
    tenth = max(1, s // 10)
    ks = range(s // tenth)
    if small is None:
        return " ".join(f"{big.rel(k * tenth, (k + 1) * tenth):.2f}" for k in ks)
    return " ".join(
        f"{big.rel(k * tenth, (k + 1) * tenth) / small.rel(k * tenth, (k + 1) * tenth):.2f}"
        for k in ks
    )


def measure_area(
    small: Trace, big: Trace, scale: float, generated: Trace | None = None
) -> tuple[list[Target], list[list]]:
    """Target 2: cost per forager-step at ``scale**2`` x the area (the tiled terrain) over at
    1 x; ``generated``: the run on a generated terrain of that area, printed beside it."""
    s = min(small.steps, big.steps)
    ratio = big.rel(0, s) / small.rel(0, s)
    area = round(scale * scale)
    rows = [
        Target(
            f"cost per forager-step, {area}x area / 1x",
            ratio,
            1.3,
            "<=",
            f"terrain tiled {round(scale)} x {round(scale)}; over steps 0-{s}; raw CPU µs "
            f"{big.us(0, s):.1f} vs {small.us(0, s):.1f}; food delivered {big.food_delivered} vs "
            f"{small.food_delivered}",
        )
    ]
    details = [
        [f"{area}x area: steps run, food delivered", f"{big.steps}, {big.food_delivered}"],
        [f"{area}x area: CPU µs per forager-step (raw)", f"{big.us():.1f}"],
        [f"{area}x area: cost per forager-step in Boids units, by tenth", _by_tenth(big, None, s)],
        [f"{area}x area / 1x, by tenth", _by_tenth(big, small, s)],
    ]
    if generated is not None:
        g = min(small.steps, generated.steps)
        details += [
            [
                f"{area}x area, generated terrain instead (not the target) / 1x",
                f"{generated.rel(0, g) / small.rel(0, g):.2f} over steps 0-{g}; raw CPU µs "
                f"{generated.us(0, g):.1f}; food delivered {generated.food_delivered}",
            ],
            [f"{area}x area, generated terrain / 1x, by tenth", _by_tenth(generated, small, g)],
        ]
    return rows, details


def area_runs(
    foragers: int, steps: int, boids: BoidsClock, scale: float = AREA_SCALE, chunk: int = CHUNK
) -> tuple[Trace, Trace, Trace, list[list]]:
    """The reference run, the run on its terrain tiled ``scale`` x ``scale`` (`tiled_model`) and
    the run on a generated terrain of that area (`reference_model` at ``scale``), in lockstep."""
    start = time.perf_counter()
    small = reference_model(foragers=foragers, steps=steps)
    big = tiled_model(small, round(scale), steps=steps)
    drawn = reference_model(foragers=foragers, steps=steps, scale=scale)
    built = time.perf_counter() - start
    traces = lockstep({"1x": small, "tiled": big, "generated": drawn}, steps, boids, chunk)

    def share(t: Terrain) -> str:
        return f"{1 - t.free_area / (t.width * t.height):.3f}"

    def size(t: Terrain) -> str:
        return f"{t.n_vertices:,} ({t.n_obstacles})"

    details = [
        [
            "terrains: vertices (obstacles) at 1x, tiled, generated",
            f"{size(small.terrain)}, {size(big.terrain)}, {size(drawn.terrain)}",
        ],
        [
            "terrains: obstacle share of the area at 1x, tiled, generated",
            f"{share(small.terrain)}, {share(big.terrain)}, {share(drawn.terrain)}",
        ],
        ["terrains and shared tables built (wall s)", f"{built:.1f}"],
    ]
    return traces["1x"], traces["tiled"], traces["generated"], details


# ---------------------------------------------------------------------------- measure 3


def measure_foragers(
    steps: int, boids: BoidsClock, few: int = FEW, many: int = MANY, chunk: int = CHUNK
) -> tuple[list[Target], list[list]]:
    """Target 3: cost per forager-step with ``many`` foragers over with ``few``."""
    models = {
        "few": reference_model(foragers=few, steps=steps),
        "many": reference_model(foragers=many, steps=steps),
    }
    t = lockstep(models, steps, boids, chunk)
    s = min(t["few"].steps, t["many"].steps)
    ratio = t["many"].rel(0, s) / t["few"].rel(0, s)
    rows = [
        Target(
            f"cost per forager-step, {many} foragers / {few}",
            ratio,
            1.2,
            "<=",
            f"over steps 0-{s}; raw CPU µs {t['many'].us(0, s):.1f} vs {t['few'].us(0, s):.1f}; "
            f"{many} foragers: {_ended(t['many'])} after {t['many'].steps} steps",
        )
    ]
    details = [
        [
            f"{few} / {many} foragers: steps run, food delivered",
            f"{t['few'].steps}, {t['few'].food_delivered} / "
            f"{t['many'].steps}, {t['many'].food_delivered}",
        ]
    ]
    return rows, details


# ---------------------------------------------------------------------------- measure 5


def _pyvisgraph():
    try:
        import pyvisgraph
    except ImportError as exc:  # pragma: no cover - the bench extra is missing
        raise RuntimeError(
            "the targets section needs pyvisgraph (the 'bench' extra: make bench)"
        ) from exc
    return pyvisgraph


def _cold_build(polygons: list, width: float, height: float) -> tuple[Terrain, dict[str, float]]:
    """Everything shortest paths need, from the polygons, on a fresh terrain; CPU s by stage."""
    times: dict[str, float] = {}
    start = clock()
    terrain = Terrain.from_polygons(polygons, width, height)
    times["terrain"] = clock() - start
    start = clock()
    _ = terrain.grid
    times["grid"] = clock() - start
    start = clock()
    _ = terrain.visibility
    times["visibility"] = clock() - start
    start = clock()
    path_graph(terrain)
    times["path graph"] = clock() - start
    times["total"] = sum(times.values())
    return terrain, times


def _free_points(terrain: Terrain, k: int, rng: np.random.Generator) -> np.ndarray:
    out = np.zeros((0, 2))
    while out.shape[0] < k:
        p = rng.uniform((0.0, 0.0), (terrain.width, terrain.height), size=(4 * k, 2))
        out = np.concatenate([out, p[~terrain.contains_points(p)]])
    return out[:k]


def measure_tables(
    params: TerrainParams | None = None,
    seed: int = 1,
    *,
    rounds: int = 2,
    builds: int = 3,
    queries: int = 20,
    rel_tol: float = 1e-6,
) -> tuple[list[Target], list[list]]:
    """Target 5: the terrain-wide tables against pyvisgraph's ``VisGraph.build``."""
    vg = _pyvisgraph()
    params = params if params is not None else TerrainParams()
    source = generate_terrain(params, seed)
    polygons = [np.asarray(o.exterior.coords)[:-1].tolist() for o in source.obstacles]
    vg_polygons = [[vg.Point(x, y) for x, y in ring] for ring in polygons]
    _cold_build(  # warm-up on another terrain: first calls of numpy, scipy, shapely
        [np.asarray(o.exterior.coords)[:-1] for o in generate_terrain(params, seed + 1).obstacles],
        params.width,
        params.height,
    )
    ratios, ours_all, theirs_all = [], [], []
    terrain: Terrain | None = None
    graph = None
    stages: dict[str, list[float]] = {}
    for _ in range(rounds):
        ours = []
        for _ in range(builds):
            terrain, times = _cold_build(polygons, source.width, source.height)
            ours.append(times["total"])
            for k, v in times.items():
                stages.setdefault(k, []).append(v)
        graph = vg.VisGraph()
        start = clock()
        graph.build(vg_polygons, workers=1, status=False)
        theirs = clock() - start
        ratios.append(theirs / statistics.median(ours))
        ours_all += ours
        theirs_all.append(theirs)
    assert terrain is not None and graph is not None
    pts = _free_points(terrain, 2 * queries, np.random.default_rng(seed + 100))
    agree, worst = 0, 0.0
    for a, b in zip(pts[0::2], pts[1::2], strict=True):
        ours_len, _ = terrain.shortest_path(a, b)
        path = graph.shortest_path(vg.Point(*a.tolist()), vg.Point(*b.tolist()))
        theirs_len = sum(math.dist((p.x, p.y), (q.x, q.y)) for p, q in itertools.pairwise(path))
        err = abs(ours_len - theirs_len) / max(abs(theirs_len), 1e-300)
        worst = max(worst, err if math.isfinite(err) else math.inf)
        agree += bool(err <= rel_tol)
    speed = statistics.median(ratios)
    n = terrain.n_vertices
    rows = [
        Target(
            "tables build: pyvisgraph time / ours",
            speed,
            20.0,
            ">=",
            f"{n} vertices; ours {statistics.median(ours_all) * 1e3:.0f} ms (cold, median), "
            f"pyvisgraph VisGraph.build {statistics.median(theirs_all):.2f} s (median of "
            f"{rounds})",
        ),
        Target(
            f"shortest path lengths equal to pyvisgraph's (share of {queries})",
            agree / queries,
            1.0,
            ">=",
            f"{agree} of {queries} agree within {rel_tol:g} relative; worst {worst:.1e}",
        ),
    ]
    details = [
        [
            "tables: ours, CPU ms by stage (median)",
            ", ".join(f"{k} {statistics.median(v) * 1e3:.1f}" for k, v in stages.items()),
        ],
        ["tables: speed ratio of each round", " ".join(f"{r:.1f}" for r in ratios)],
        [
            "tables: TPN pairs, reduced path-graph pairs, MB",
            f"{terrain.visibility.n_pairs:,}, {path_graph(terrain).pairs.shape[0]:,}, "
            f"{terrain.visibility.nbytes / MIB:.2f}",
        ],
    ]
    return rows, details


# ---------------------------------------------------------------------------- measure 6

_ATOMIC = (type, types.ModuleType, types.FunctionType, types.BuiltinFunctionType,
           types.CodeType, types.MethodWrapperType, types.WrapperDescriptorType,
           types.MethodDescriptorType, types.GetSetDescriptorType, enum.Enum,
           weakref.ref)  # fmt: skip


def _shared_roots(terrain: Terrain) -> list[Any]:
    """What is shared terrain-wide: the terrain (with its cached tables), and every module-level
    object and class attribute of ``colony`` (the shared caches are WeakKeyDictionaries there)."""
    roots: list[Any] = [terrain]
    for name, module in list(sys.modules.items()):
        if not (name == "colony" or name.startswith("colony.")) or module is None:
            continue
        for value in list(vars(module).values()):
            if isinstance(value, weakref.WeakKeyDictionary | weakref.WeakValueDictionary):
                roots += list(value.values())
                roots += list(value.keys())
            elif isinstance(value, type) and value.__module__ == name:
                roots += list(vars(value).values())
            elif not isinstance(value, _ATOMIC):
                roots.append(value)
    return roots


def _referents(obj: Any) -> Iterable[Any]:
    if isinstance(obj, np.ndarray):  # numpy does not report its base (nor, here, its items)
        items = obj.ravel().tolist() if obj.dtype == object else []
        return items if obj.base is None else [*items, obj.base]
    return gc.get_referents(obj)


def _walk(roots: Iterable[Any], skip: set[int]) -> dict[int, Any]:
    """Every object reachable from ``roots`` whose id is not in ``skip`` (atomic kinds such as
    classes, modules, functions, enum members are neither counted nor entered)."""
    seen: dict[int, Any] = {}
    stack = list(roots)
    while stack:
        obj = stack.pop()
        i = id(obj)
        if i in seen or i in skip or isinstance(obj, _ATOMIC) or obj is None:
            continue
        seen[i] = obj
        stack.extend(_referents(obj))
    return seen


class _SharedPickler(pickle.Pickler):
    """Pickles an object graph, writing the shared objects as references to the originals."""

    def __init__(self, file: io.BytesIO, shared: dict[int, Any]) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self.shared = shared

    def persistent_id(self, obj: Any) -> int | None:
        return id(obj) if id(obj) in self.shared else None


class _SharedUnpickler(pickle.Unpickler):
    def __init__(self, file: io.BytesIO, shared: dict[int, Any]) -> None:
        super().__init__(file)
        self.shared = shared

    def persistent_load(self, pid: int) -> Any:
        return self.shared[pid]


def _traced_clone(obj: Any, shared: dict[int, Any]) -> int:
    """Bytes tracemalloc sees allocated by a clone of ``obj`` that keeps the shared objects.

    The clone is unpickled from a pickle in which the shared objects are references to the
    originals, so everything else (numbers, tuples and strings too, unlike ``copy.deepcopy``,
    which keeps immutables) is allocated anew while tracemalloc traces.
    """
    buf = io.BytesIO()
    _SharedPickler(buf, shared).dump(obj)
    data = io.BytesIO(buf.getvalue())
    del buf
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        clone = _SharedUnpickler(data, shared).load()
        gc.collect()
        traced = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    del clone
    return int(traced)


def bytes_per_forager(explorer: Explorer) -> dict[str, Any]:
    """Bytes an explorer holds that are not shared terrain-wide (see the module docstring).

    Returns ``reachable`` (getsizeof over its own object graph), ``parts`` (the same split by
    component, in the order memory, links, planner, frontier, the rest), ``traced`` (tracemalloc
    of a clone that keeps the shared objects, `_traced_clone`), and the components' own
    estimates.
    """
    gc.collect()
    shared = _walk(_shared_roots(explorer.terrain), set())
    if id(explorer) in shared or id(explorer.memory) in shared:
        raise RuntimeError("the explorer is reachable from what counts as shared")
    skip = set(shared)
    parts: dict[str, int] = {}
    counted: set[int] = set()
    components = [
        ("memory", explorer.memory),
        ("links", explorer.links),
        ("planner", (explorer.path_manager, explorer.known)),
        ("frontier", explorer._frontier),
        ("rest of the explorer", explorer),
    ]
    for label, root in components:
        got = _walk([root], skip | counted)
        parts[label] = sum(sys.getsizeof(o) for o in got.values())
        counted |= set(got)
    reachable = sum(parts.values())
    traced: float = math.nan
    try:
        traced = _traced_clone(explorer, shared)
    except (pickle.PicklingError, TypeError, AttributeError):  # pragma: no cover
        traced = math.nan  # something not picklable: no cross-check
    return {
        "reachable": reachable,
        "parts": parts,
        "traced": traced,
        "memory_nbytes": explorer.memory.nbytes(),
        "links_nbytes": explorer.links.nbytes(),
        "shared_objects": len(shared),
    }


def measure_bytes(
    params: TerrainParams = HALF_PARAMS,
    seed: int = HALF_SEED,
    *,
    half: bool = True,
    max_walk: int = 60_000,
    walk_back: int = 300,
    walk_on: int = 300,
) -> tuple[list[Target], list[list]]:
    """Target 6: bytes held by one explorer on a large terrain at half coverage."""
    from benchmarks import memory_bench

    radius, speed = memory_bench.RADIUS, memory_bench.STEP
    start = time.perf_counter()
    terrain = generate_terrain(params, seed)
    _ = terrain.grid, terrain.visibility
    built = time.perf_counter() - start
    y_max = terrain.height / 2 if half else terrain.height
    path = memory_bench._lawnmower_path(terrain, y_max)
    start = time.perf_counter()
    memory = TerrainMemory(terrain)
    _, walked, _ = memory_bench._walk_polyline(terrain, memory, path, max_walk)
    pos = memory.position
    here = (float(pos[0]), float(pos[1])) if pos is not None else tuple(path[0])
    explorer = Explorer(terrain, here, speed=speed, view_radius=radius, memory=memory)
    explorer.links.update()
    explorer.return_home(tuple(path[0]))
    for _ in range(walk_back):
        if explorer.status is not ExplorerStatus.MOVING:
            break
        explorer.step()
    rng = np.random.default_rng(seed)
    goals = _free_points(terrain, 64, rng)
    far = goals[np.argmax(goals[:, 1])]
    explorer.go_to((float(far[0]), float(far[1])))
    for _ in range(walk_on):
        if explorer.status is not ExplorerStatus.MOVING:
            break
        explorer.step()
    walk_s = time.perf_counter() - start
    cov = CoverageTracker(terrain)
    cov.add(memory.all_capsules())
    coverage = cov.measure()
    got = bytes_per_forager(explorer)
    value = max(got["reachable"], got["traced"]) if math.isfinite(got["traced"]) else math.inf
    links = explorer.links
    rows = [
        Target(
            f"MiB held per forager ({terrain.n_vertices:,} vertices, "
            f"{'half' if half else 'full'} coverage)",
            value / MIB,
            2.0,
            "<=",
            f"{terrain.n_vertices:,} vertices, coverage {coverage:.2f}; reachable "
            f"{got['reachable'] / MIB:.2f} MiB, tracemalloc of a clone "
            f"{got['traced'] / MIB:.2f} MiB",
            " MiB",
        )
    ]
    details = [
        [
            "bytes: terrain vertices, walk updates, explorer steps, coverage",
            f"{terrain.n_vertices:,}, {walked:,}, {explorer.steps:,}, {coverage:.3f}",
        ],
        [
            "bytes: MiB reachable by component",
            ", ".join(f"{k} {v / MIB:.2f}" for k, v in got["parts"].items()),
        ],
        [
            "bytes: own estimates, MiB (memory.nbytes, links.nbytes)",
            f"{got['memory_nbytes'] / MIB:.2f}, {got['links_nbytes'] / MIB:.2f}",
        ],
        [
            "bytes: memory nodes / link graph nodes, links",
            f"{memory.vertex_nodes().size:,} vertex + {memory.cut_node_ids().size:,} cut / "
            f"{links.n_nodes:,}, {links.n_links:,}",
        ],
        [
            "bytes: terrain + tables built, walk and explorer (wall s)",
            f"{built:.1f}, {walk_s:.1f}",
        ],
    ]
    return rows, details


# ---------------------------------------------------------------------------- the section


def _table(rows: Sequence[Target], details: list[list], notes: list[str]) -> list[Table]:
    main = Table(
        "Targets of issue 8 (item 3): ratios measured in this process",
        ["measure", "value", "target", "met"],
        [r.row() for r in rows],
    )
    main.notes += [f"{r.measure}: {r.detail}" for r in rows if r.detail]
    main.notes += notes
    return [main, Table("Targets: the numbers behind them", ["measure", "value"], details)]


def _median_run(runs: list[tuple[Any, ...]], k: int) -> tuple[Any, ...]:
    """The run whose ``k``-th target value is the median (the upper one of an even count)."""
    return sorted(runs, key=lambda run: run[k].value)[len(runs) // 2]


def targets_section(quick: bool = False) -> list[Table]:
    """The targets table (and its details); ``quick``: fewer steps, smaller terrains."""
    wall = time.perf_counter()
    steps = 200 if quick else STEPS
    rows: list[Target] = []
    details: list[list] = []
    timings: list[str] = []

    def timed(label: str, fn: Callable[[], tuple[list[Target], list[list]]]) -> None:
        start = time.perf_counter()
        r, d = fn()
        rows.extend(r)
        details.extend(d)
        timings.append(f"{label} {time.perf_counter() - start:.0f} s")

    boids = BoidsClock()
    start = time.perf_counter()
    runs = []  # (Boids row, area row, filling row, details) of each run
    for _ in range(1 if quick else AREA_RUNS):
        small, big, drawn, d_area = area_runs(FORAGERS, steps, boids)
        (boids_row, fill_row), d1 = measure_boids_and_fill(small, boids)
        (area_row,), d2 = measure_area(small, big, AREA_SCALE, drawn)
        runs.append((boids_row, area_row, fill_row, d1 + d2 + d_area))
    timings.append(f"{len(runs)} x (reference + two 16x runs) {time.perf_counter() - start:.0f} s")
    picked = [_median_run(runs, k) for k in range(3)]
    boids_row, area_row, fill_row = (
        dataclasses.replace(
            run[k],
            detail=f"median of {len(runs)} runs; {run[k].detail}"
            if len(runs) > 1
            else run[k].detail,
        )
        for k, run in enumerate(picked)
    )
    rows += [boids_row, area_row]
    details += picked[1][3]  # the details of the run with the median area ratio
    details.append(
        [
            "each run: forager-step / Boids; 16x area / 1x; last / first tenth",
            "; ".join(f"{b.value:.2f}, {a.value:.2f}, {f.value:.2f}" for b, a, f, _ in runs),
        ]
    )
    timed("10 vs 200 foragers", lambda: measure_foragers(100 if quick else steps, BoidsClock()))
    rows.append(fill_row)  # the order of the issue: Boids, area, foragers, memory filling
    timed("tables", lambda: measure_tables(rounds=1 if quick else 2))
    if quick:
        timed(
            "bytes",
            lambda: measure_bytes(
                scaled_params(HALF_PARAMS, 0.5), HALF_SEED, max_walk=15_000, walk_on=100
            ),
        )
    else:
        timed("bytes", measure_bytes)
    notes = [
        "costs: CPU time of this process; colony costs in units of an interleaved Boids "
        "agent-step (benchmarks/targets_bench.py explains)",
        f"time taken: {', '.join(timings)}; whole section {time.perf_counter() - wall:.0f} s "
        "wall"
        + (" (--quick: fewer steps, smaller terrains; targets not meaningful)" if quick else ""),
    ]
    return _table(rows, details, notes)


if __name__ == "__main__":
    from benchmarks import format_table

    for table in targets_section("--quick" in sys.argv):
        print(format_table(table), end="\n\n")
