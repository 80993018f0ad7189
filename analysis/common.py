"""Helpers shared by the notebooks of ``analysis/`` (kept here so the notebooks stay readable).

The notebooks import this module as ``common``: they run with ``analysis/`` as the working
directory (Jupyter's default for a notebook, and what ``python -m analysis`` does).

What is here:

- `AnalysisColony`, `ColonyModel` as `mesa.batch_run` needs it for a large sweep: model-level
  reporters only, plus the time to first find and the run's trips;
- `run_tables`: batch_run's rows as three tidy tables (one row per run, coverage and food over
  time, one row per trip);
- confidence intervals over seeds (`t_interval`, `summarise`, `bootstrap_mean`, `band`);
- one explorer's trip out to a goal and home again (`explorer_trip`), many of them on one
  generated terrain for a process pool (`explorer_trial`, replayed by `trial_terrain`), and the
  wall of the figure-16 illustration (`figure16_terrain`);
- figure helpers (`by_colony_size`, `colony_size_axis`, `plain_log_ticks`);
- `save`: a figure to ``OUT/<name>.png`` (deterministic bytes) and back as an image to display;
- findings computed from the data, never typed by hand: `compare` (a paired t-interval over seeds
  of the difference between two strategies, sizes or sharing modes, with a verdict per group that
  follows from it), `estimate` (a mean with its interval and seeds, in words), `seeds_needed`,
  and `Findings`, which shows them in the notebook and writes ``OUT/findings.md`` (laid out as
  the README's findings) and ``OUT/findings.csv``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mesa
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy import stats

from colony.community.metrics import TRIP_COLUMNS
from colony.community.model import ColonyModel, scenario_kwargs
from colony.explorer import Explorer, ExplorerStatus
from colony.output import write_bytes, write_text
from colony.scenario import load_scenario
from colony.terrain import Terrain, TerrainParams

__all__ = [
    "ABOVE",
    "BELOW",
    "FIGURE16_GOAL",
    "FIGURE16_START",
    "FIGURE16_WALL",
    "SHARING_ORDER",
    "SIZES",
    "STRATEGY_COLORS",
    "STRATEGY_ORDER",
    "UNRESOLVED",
    "AnalysisColony",
    "Comparison",
    "Findings",
    "assemble_findings",
    "band",
    "batch_parameters",
    "bootstrap_mean",
    "by_colony_size",
    "check_size",
    "colony_size_axis",
    "compare",
    "estimate",
    "explorer_trial",
    "explorer_trip",
    "figure16_terrain",
    "fmt",
    "obstacle_density",
    "paired_interval",
    "plain_log_ticks",
    "plural",
    "random_trip",
    "run_tables",
    "save",
    "scenario",
    "seeds_needed",
    "summarise",
    "t_interval",
    "trial_terrain",
    "verdict",
]

SIZES = ("small", "full")
ROOT = Path(__file__).resolve().parent.parent
STRATEGY_ORDER = ("explorer", "random", "bug2", "omniscient")
SHARING_ORDER = ("none", "patches", "maps")
STRATEGY_COLORS = {
    "explorer": "#1f77b4",
    "random": "#ff7f0e",
    "bug2": "#2ca02c",
    "omniscient": "#555555",
}


def check_size(size: str) -> str:
    """``size`` if it is one of `SIZES`, else a ValueError that says which are."""
    if size not in SIZES:
        raise ValueError(f"SIZE must be one of {', '.join(SIZES)} (got {size!r})")
    return size


def scenario(name: str) -> Any:
    """The validated scenario ``scenarios/<name>.toml`` of the repository."""
    return load_scenario(ROOT / "scenarios" / f"{name}.toml")


# ---------------------------------------------------------------------- the colony under batch_run


class AnalysisColony(ColonyModel):
    """`ColonyModel` with what a sweep of hundreds of runs needs from `mesa.batch_run`.

    - **Model-level reporters only.** With agent reporters, batch_run repeats every collected row
      once per forager (16 times the data at 16 foragers; `ColonyModel`'s own rows are right, its
      agent columns are named apart from the model's); the model's own reporters are kept and
      three are added: ``steps`` (the model's step count), ``first_find`` (the first step at which
      any forager saw a food patch; NaN until then) and ``trip_records`` (the run's completed
      trips so far, as tuples in `colony.community.metrics.TRIP_COLUMNS` order).
    - **No collection at step 0.** batch_run reads the row of index ``model.steps - 1`` as the
      last one, which is the final state only when the first row is collected after step 1 (a
      run that ends by itself, all food home, would lose its last row otherwise). So row ``i``
      is the state after step ``i + 1``; use the ``steps`` column as the time axis, and give
      the model the sweep's step limit (``max_steps``, as `batch_parameters` does) as well as
      batch_run, which steps once past its own ``max_steps``.

    Every keyword is `ColonyModel`'s; the behaviour of the colony is not changed.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.first_find = math.nan
        self._trip_records: tuple[tuple[Any, ...], ...] = ()
        self._note_find()  # a patch may be in view of the nest
        reporters = dict(self.datacollector.model_reporters)
        reporters.update(
            steps="steps",
            first_find=lambda m: m._note_find(),
            trip_records=lambda m: m._trips_now(),
        )
        self.datacollector = mesa.DataCollector(model_reporters=reporters)

    def _note_find(self) -> float:
        if math.isnan(self.first_find) and any(f.known for f in self.foragers):
            self.first_find = float(self.steps)
        return self.first_find

    def _trips_now(self) -> tuple[tuple[Any, ...], ...]:
        if len(self._trip_records) != len(self.trips):
            self._trip_records = tuple(t.row() for t in self.trips)
        return self._trip_records


def batch_parameters(scen: Any, **sweep: Sequence[Any]) -> dict[str, Any]:
    """`mesa.batch_run` parameters: the scenario's settings, with ``sweep`` lists over them.

    batch_run iterates every value that is iterable (a `TerrainParams` or a nest point too), so
    each fixed setting is wrapped in a one-element list.
    """
    fixed = scenario_kwargs(scen)
    params: dict[str, Any] = {k: [v] for k, v in fixed.items() if k not in sweep}
    for k, values in sweep.items():
        params[k] = list(values)
    return params


def run_tables(
    rows: list[dict[str, Any]], keys: Sequence[str] = ("strategy", "sharing", "foragers", "seed")
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """batch_run's rows as ``(runs, curves, trips)``.

    Returns:
        runs: One row per run (its last collected row): ``keys``, the model reporters,
            ``steps``, ``first_find``.
        curves: ``RunId``, ``keys``, ``steps``, ``coverage``, ``food_delivered``,
            ``food_per_distance``, one row per collected step.
        trips: One row per completed trip: ``RunId``, ``keys`` and `TRIP_COLUMNS`, with
            ``return_ratio`` (return length / true optimum) and ``known_ratio`` (return length
            / known optimum).
    """
    keys = list(keys)
    frame = pd.DataFrame(rows)
    frame = frame.sort_values(["RunId", "steps"], kind="stable")
    scalar = [c for c in frame.columns if c != "trip_records" and _scalar_column(frame[c])]
    runs = frame.groupby("RunId", sort=True).tail(1)
    trip_rows = []
    for run_id, records, *key_values in runs[["RunId", "trip_records", *keys]].itertuples(
        index=False
    ):
        for rec in records:
            trip_rows.append((run_id, *key_values, *rec))
    trips = pd.DataFrame(trip_rows, columns=["RunId", *keys, *TRIP_COLUMNS])
    true = trips["true_optimal_return"].where(trips["true_optimal_return"] > 0)
    trips["return_ratio"] = trips["return_length"] / true
    known = trips["known_optimal_return"].where(trips["known_optimal_return"] > 0)
    trips["known_ratio"] = trips["return_length"] / known
    runs = runs[scalar].reset_index(drop=True)
    curves = frame[
        ["RunId", *keys, "steps", "coverage", "food_delivered", "food_per_distance"]
    ].reset_index(drop=True)
    return runs, curves, trips


def _scalar_column(col: pd.Series) -> bool:
    first = col.iloc[0] if len(col) else None
    return first is None or isinstance(first, int | float | str | bool | np.number | np.bool_)


# ---------------------------------------------------------------------- intervals over seeds


def t_interval(values: Iterable[float], level: float = 0.95) -> tuple[float, float, float, int]:
    """``(mean, low, high, n)``: the Student-t interval of the mean of the finite values.

    One value gives a zero-width interval at it (nothing to estimate a spread from); none gives
    NaNs.
    """
    x = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=np.float64)
    n = len(x)
    if n == 0:
        return math.nan, math.nan, math.nan, 0
    mean = float(x.mean())
    if n == 1:
        return mean, mean, mean, 1
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * x.std(ddof=1) / math.sqrt(n))
    return mean, mean - half, mean + half, n


def summarise(
    frame: pd.DataFrame,
    by: Sequence[str],
    value: str,
    level: float = 0.95,
    bounds: tuple[float | None, float | None] = (None, None),
) -> pd.DataFrame:
    """Mean of ``value`` with its t-interval over the rows (seeds) of each ``by`` group.

    ``bounds`` clips the interval to the values possible (e.g. ``(0, None)`` for a count: a
    symmetric t-interval over few seeds may reach below zero).
    Returns a frame with ``by``, ``mean``, ``low``, ``high``, ``n``.
    """
    out = []
    for key, group in frame.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        out.append((*key, *t_interval(group[value], level)))
    table = pd.DataFrame(out, columns=[*by, "mean", "low", "high", "n"])
    return _clip(table, bounds)


def _clip(table: pd.DataFrame, bounds: tuple[float | None, float | None]) -> pd.DataFrame:
    low, high = bounds
    if low is not None or high is not None:
        table["low"] = table["low"].clip(low, high)
        table["high"] = table["high"].clip(low, high)
    return table


def bootstrap_mean(
    values: np.ndarray,
    clusters: np.ndarray,
    *,
    resamples: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """``(mean, low, high)``: mean of ``values`` and its cluster-bootstrap percentile interval.

    Whole clusters (runs: one seed each) are resampled with replacement, since the trips of one
    run are not independent of each other.
    """
    values = np.asarray(values, dtype=np.float64)
    clusters = np.asarray(clusters)
    ok = np.isfinite(values)
    values, clusters = values[ok], clusters[ok]
    if len(values) == 0:
        return math.nan, math.nan, math.nan
    ids, inverse = np.unique(clusters, return_inverse=True)
    sums = np.bincount(inverse, weights=values, minlength=len(ids))
    counts = np.bincount(inverse, minlength=len(ids)).astype(np.float64)
    mean = float(values.mean())
    if len(ids) == 1:
        return mean, mean, mean
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, len(ids), size=(resamples, len(ids)))
    boot = sums[pick].sum(axis=1) / counts[pick].sum(axis=1)
    low, high = np.quantile(boot, [(1 - level) / 2, (1 + level) / 2])
    return mean, float(low), float(high)


def band(
    curves: pd.DataFrame,
    by: Sequence[str],
    value: str,
    grid: np.ndarray,
    level: float = 0.95,
    bounds: tuple[float | None, float | None] = (None, None),
) -> pd.DataFrame:
    """Mean curve of ``value`` over seeds, with its t-interval, on a common step grid.

    Each run's curve is read at every step of ``grid`` as its last collected value at or before
    that step (a run that ended early keeps its final value: nothing happens after it ends).
    ``bounds`` clips the band as in `summarise`.
    Returns a frame with ``by``, ``steps``, ``mean``, ``low``, ``high``, ``n``.
    """
    grid = np.asarray(grid)
    parts = []
    for key, group in curves.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        per_run = []
        for _, run in group.groupby("RunId", sort=True):
            t = run["steps"].to_numpy()
            v = run[value].to_numpy(dtype=np.float64)
            i = np.searchsorted(t, grid, side="right") - 1
            per_run.append(np.where(i >= 0, v[np.clip(i, 0, None)], np.nan))
        table = np.array(per_run)
        for j, step in enumerate(grid.tolist()):
            parts.append((*key, step, *t_interval(table[:, j], level)))
    return _clip(pd.DataFrame(parts, columns=[*by, "steps", "mean", "low", "high", "n"]), bounds)


# ---------------------------------------------------------------------- one explorer


def obstacle_density(terrain: Terrain) -> float:
    """Fraction of the terrain rectangle covered by obstacles."""
    return 1.0 - terrain.free_area / (terrain.width * terrain.height)


def random_trip(
    terrain: Terrain, rng: np.random.Generator, min_distance: float, tries: int = 10_000
) -> tuple[tuple[float, float], tuple[float, float]]:
    """A start and a goal: free points at least ``min_distance`` apart, joined by a path."""
    size = np.array([terrain.width, terrain.height])
    for _ in range(tries):
        a, b = rng.random(2) * size, rng.random(2) * size
        if math.dist(a, b) < min_distance or terrain.contains(a) or terrain.contains(b):
            continue
        start, goal = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
        if math.isfinite(terrain.shortest_path(start, goal)[0]):
            return start, goal
    raise RuntimeError(f"no two free points {min_distance} apart found in {tries} draws")


def explorer_trip(
    terrain: Terrain,
    start: tuple[float, float],
    goal: tuple[float, float],
    *,
    speed: float,
    view_radius: float,
    replan: str = "eager",
    max_steps: int = 20_000,
) -> dict[str, Any]:
    """One explorer from ``start`` to ``goal`` through unknown terrain, then home again.

    Returns a dict: ``reached`` and ``home`` (bools), ``true`` (the true shortest path length),
    ``out`` and ``back`` (lengths walked), ``known`` (the known optimum of the way home),
    ``out_ratio`` = out / true, ``return_ratio`` = back / true, ``steps_out``, ``steps_back``,
    ``plans`` and ``follows`` (the path manager's Dijkstra plans and edge-following successors on
    the way out), ``out_path``, ``back_path`` (positions), ``following`` (per step of the way
    out: whether its next-to-last node was an edge-following successor), ``explorer``.
    """
    true, _ = terrain.shortest_path(start, goal)
    ex = Explorer(terrain, start, speed=speed, view_radius=view_radius, replan=replan)
    ex.go_to(goal)
    pm = ex.path_manager
    out_path = [start]
    following = []
    targets = []
    while ex.status is ExplorerStatus.MOVING and ex.steps < max_steps:
        before = pm.follows
        ex.step()
        out_path.append((float(ex.position[0]), float(ex.position[1])))
        following.append(pm.follows > before)
        plan = pm.plan if pm.active else None
        targets.append(plan.points[-1] if plan is not None and plan.points else (math.nan,) * 2)
    reached = ex.status is ExplorerStatus.REACHED
    out, steps_out, plans, follows = ex.distance_walked, ex.steps, pm.plans, pm.follows
    known = float(ex.return_home(start)) if reached else math.nan
    back_path = [out_path[-1]]
    while reached and ex.status is ExplorerStatus.MOVING and ex.steps < steps_out + max_steps:
        ex.step()
        back_path.append((float(ex.position[0]), float(ex.position[1])))
    home = reached and ex.status is ExplorerStatus.REACHED
    back = ex.distance_walked - out if home else math.nan
    return {
        "reached": reached,
        "home": home,
        "true": true,
        "out": out if reached else math.nan,
        "back": back,
        "known": known,
        "out_ratio": out / true if reached and true > 0 else math.nan,
        "return_ratio": back / true if home and true > 0 else math.nan,
        "steps_out": steps_out,
        "steps_back": ex.steps - steps_out,
        "plans": plans,
        "follows": follows,
        "out_path": np.array(out_path),
        "back_path": np.array(back_path),
        "following": np.array(following, dtype=bool),
        "targets": np.array(targets, dtype=np.float64).reshape(-1, 2),
        "explorer": ex,
    }


def trial_terrain(
    params: TerrainParams, seed: int, trip: int, min_distance: float
) -> tuple[Terrain, tuple[float, float], tuple[float, float]]:
    """The terrain, start and goal of trip ``trip`` of `explorer_trial` (replayed exactly)."""
    from colony.terrain import generate_terrain

    terrain = generate_terrain(params, seed)
    rng = np.random.default_rng(seed)
    for _ in range(trip + 1):
        start, goal = random_trip(terrain, rng, min_distance)
    return terrain, start, goal


def explorer_trial(args: tuple[TerrainParams, int, int, float, float, float]) -> list[dict]:
    """``trips`` explorer trips on one generated terrain: ``(params, seed, trips, min_distance,
    speed, view_radius)``; one summary dict per trip (no paths), for a process pool."""
    from colony.terrain import generate_terrain

    params, seed, trips, min_distance, speed, view_radius = args
    terrain = generate_terrain(params, seed)
    rng = np.random.default_rng(seed)
    density = obstacle_density(terrain)
    out = []
    for k in range(trips):
        start, goal = random_trip(terrain, rng, min_distance)
        got = explorer_trip(terrain, start, goal, speed=speed, view_radius=view_radius)
        out.append(
            {
                "circles": params.circles,
                "terrain_seed": seed,
                "trip": k,
                "obstacles": terrain.n_obstacles,
                "vertices": terrain.n_vertices,
                "density": density,
                **{
                    key: got[key]
                    for key in (
                        "reached",
                        "home",
                        "true",
                        "out",
                        "back",
                        "known",
                        "out_ratio",
                        "return_ratio",
                        "steps_out",
                        "steps_back",
                        "plans",
                        "follows",
                    )
                },
            }
        )
    return out


# The paper's figure 16: a long wall between the explorer and its goal (as in the planner tests).
FIGURE16_WALL = [(50.0, 100.0), (450.0, 100.0), (450.0, 120.0), (50.0, 120.0)]
FIGURE16_START = (100.0, 80.0)
FIGURE16_GOAL = (470.0, 200.0)


def figure16_terrain() -> Terrain:
    """The terrain of the figure-16 illustration: one wall on a 500 x 250 rectangle."""
    return Terrain.from_polygons([FIGURE16_WALL], 500.0, 250.0)


# ---------------------------------------------------------------------- figures


def save(fig: Figure, out: str | os.PathLike, name: str) -> Any:
    """Write ``fig`` to ``out/<name>.png`` (atomically) and return it as an image to display.

    The PNG carries no timestamp or software tag, so the same figure gives the same bytes.
    """
    import io

    from IPython.display import Image

    buf = io.BytesIO()
    fig.savefig(
        buf,
        format="png",
        dpi=110,
        bbox_inches="tight",
        pad_inches=0.12,
        metadata={"Software": None},
    )
    data = buf.getvalue()
    write_bytes(Path(out) / f"{name}.png", data)
    return Image(data=data, format="png")


def plain_log_ticks(axis: Any) -> None:
    """Label a log axis with plain numbers (1, 1.5, 2, 5, ...) instead of powers of ten."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 1.2, 1.5, 2.0, 3.0, 5.0)))
    axis.set_minor_locator(LogLocator(base=10, subs="auto", numticks=0))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))


def colony_size_axis(ax: Any, foragers: Sequence[int]) -> None:
    """A log-2 axis of colony sizes, labelled at the sizes swept."""
    ax.set_xscale("log", base=2)
    ax.set_xticks(list(foragers), labels=[str(f) for f in foragers])
    ax.minorticks_off()
    ax.set_xlabel("foragers")
    ax.grid(alpha=0.3)


def by_colony_size(
    table: pd.DataFrame,
    *,
    foragers: Sequence[int],
    sharing: Sequence[str],
    strategies: Sequence[str],
    ylabel: str,
    title: str,
    logy: bool = False,
    ylim: tuple[float | None, float | None] | None = None,
    into: Any = None,
) -> Any:
    """One panel per sharing mode: ``mean`` against colony size, a line per strategy, with the
    interval ``low``-``high`` as error bars (a `summarise` or `bootstrap_mean` table).

    Draws into ``into`` (a figure or subfigure) when given, else into a new figure; returns it.
    """
    fig = (
        into
        if into is not None
        else Figure(figsize=(4.2 * len(sharing), 3.9), layout="constrained")
    )
    axes = np.atleast_1d(fig.subplots(1, len(sharing), sharex=True, sharey=True))
    for ax, mode in zip(axes, sharing, strict=True):
        for k, strategy in enumerate(strategies):
            t = table[(table["sharing"] == mode) & (table["strategy"] == strategy)]
            t = t.sort_values("foragers")
            # Dodge the strategies a little sideways so that the error bars do not hide each other.
            x = t["foragers"].to_numpy() * 2.0 ** (0.05 * (k - (len(strategies) - 1) / 2))
            mean = t["mean"].to_numpy()
            yerr = np.array([mean - t["low"].to_numpy(), t["high"].to_numpy() - mean])
            ax.errorbar(
                x,
                mean,
                yerr=np.nan_to_num(yerr),
                marker="o",
                markersize=4,
                capsize=3,
                linewidth=1.4,
                linestyle="--" if strategy == "omniscient" else "-",
                color=STRATEGY_COLORS.get(strategy),
                label=strategy,
            )
        colony_size_axis(ax, foragers)
        ax.set_title(f"sharing: {mode}", fontsize=10)
        if logy:
            ax.set_yscale("log")
            plain_log_ticks(ax.yaxis)
        if ylim is not None:
            ax.set_ylim(*ylim)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


# ---------------------------------------------------------------------- findings, computed


ABOVE, BELOW, UNRESOLVED = "above", "below", "not resolved"


def paired_interval(
    a: Sequence[float], b: Sequence[float], level: float = 0.95
) -> tuple[float, float, float, int, float]:
    """``(mean, low, high, n, p)`` of the per-pair difference ``a - b``: its Student-t interval.

    The pairs are the seeds: for one seed every strategy (or colony size, or sharing mode) meets
    the same food, so the difference of a pair removes the seed's luck, and the interval of the
    mean difference is the paired t-test (`scipy.stats.ttest_rel`) turned into an interval. A
    pair with a non-finite value is dropped. Differences that are all equal give a zero-width
    interval at their value (p 0 when it is not zero, 1 when it is); fewer than two pairs give
    NaNs (no spread to estimate).
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.shape != y.shape:
        raise ValueError(f"paired values need equal lengths (got {x.shape} and {y.shape})")
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = len(x)
    if n < 2:
        return math.nan, math.nan, math.nan, n, math.nan
    d = x - y
    mean = float(d.mean())
    if np.ptp(d) == 0.0:  # no spread (scipy would warn and give NaN)
        return mean, mean, mean, n, 0.0 if mean != 0.0 else 1.0
    res = stats.ttest_rel(x, y)
    ci = res.confidence_interval(level)
    return mean, float(ci.low), float(ci.high), n, float(res.pvalue)


def verdict(low: float, high: float) -> str:
    """`ABOVE` when the interval of a difference lies above 0, `BELOW` under it, else
    `UNRESOLVED` (it holds 0, or is NaN)."""
    if low > 0.0:
        return ABOVE
    if high < 0.0:
        return BELOW
    return UNRESOLVED


def fmt(value: float, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits, without an exponent for everyday sizes."""
    if not math.isfinite(value):
        return "n/a"
    if value == 0.0:
        return "0"
    magnitude = math.floor(math.log10(abs(value)))
    decimals = max(0, digits - 1 - magnitude)
    if magnitude < -4 or magnitude >= digits + 3:
        return f"{value:.{digits - 1}e}"
    return f"{value:.{decimals}f}"


def estimate(
    mean: float,
    low: float,
    high: float,
    n: int,
    unit: str = "seeds",
    *,
    digits: int = 3,
    extra: str = "",
) -> str:
    """``"m (95 % CI lo to hi, n seeds)"``: a mean with its interval and sample size in words.

    With fewer than two in the sample there is no interval to give, and the words say so.
    ``unit`` is the plural (a trailing "s" is dropped for one); ``extra`` is added inside the
    parentheses; ``digits`` are significant digits (use more for ratios near 1).
    """
    size = f"{n} {unit.removesuffix('s') if n == 1 else unit}"
    inside = (
        f"95 % CI {fmt(low, digits)} to {fmt(high, digits)}, {size}"
        if n >= 2
        else (f"{size}: no interval")
    )
    return f"{fmt(mean, digits)} ({inside}{extra})"


@dataclass(frozen=True)
class Comparison:
    """A paired comparison of ``value`` between ``a`` and ``b`` (values of ``column``), per group.

    ``table`` has one row per group of ``by``: the group's keys, ``mean_a``, ``mean_b`` (over the
    paired seeds), ``diff``, ``low``, ``high`` (the mean of ``a - b`` and its interval), ``n``
    (seeds paired), ``p`` and ``verdict`` (`ABOVE`, `BELOW` or `UNRESOLVED`).
    """

    value: str
    column: str
    a: Any
    b: Any
    by: tuple[str, ...]
    level: float
    table: pd.DataFrame

    def count(self, word: str) -> int:
        """How many groups have the verdict ``word``."""
        return int((self.table["verdict"] == word).sum())

    def sentence(
        self,
        *,
        above: str = "above",
        below: str = "below",
        over: str = "colony sizes",
        unit: str = "",
    ) -> str:
        """The verdicts in words, one clause per group of ``by[:-1]``, counted over ``by[-1]``.

        E.g. ``"sharing none: explorer above random at 4 of 5 colony sizes (2, 4, 8, 16), not
        resolved at 1"``, then the test and the seeds. ``above``/``below`` name the two
        verdicts (e.g. "later"/"sooner" for a time); ``unit`` follows the values listed.
        """
        words = {ABOVE: above, BELOW: below}
        outer, inner = list(self.by[:-1]), self.by[-1]
        groups = self.table.groupby(outer, sort=False) if outer else [((), self.table)]
        clauses = []
        for key, group in groups:
            key = key if isinstance(key, tuple) else (key,)
            head = ", ".join(f"{k} {v}" for k, v in zip(outer, key, strict=True))
            m = len(group)
            parts = []
            for word in (ABOVE, BELOW, UNRESOLVED):
                at = group.loc[group["verdict"] == word, inner].tolist()
                if not at:
                    continue
                listed = ", ".join(str(v) for v in at) + (f" {unit}" if unit else "")
                if word == UNRESOLVED:
                    lead = "" if parts else f"{self.a} against {self.b} "
                    parts.append(f"{lead}not resolved at {listed}")
                else:
                    parts.append(
                        f"{self.a} {words[word]} {self.b} at {len(at)} of {m} {over} ({listed})"
                    )
            clauses.append((f"{head}: " if head else "") + ", ".join(parts))
        n = self.table["n"]
        seeds = f"{n.min()}" if n.min() == n.max() else f"{n.min()} to {n.max()}"
        return (
            "; ".join(clauses)
            + f" (paired {self.level:.0%} t-interval of the per-seed difference; {seeds} seeds)"
        ).replace("95%", "95 %")

    def rows(self) -> pd.DataFrame:
        """The table in the long layout of ``findings.csv``."""
        t = self.table
        group = t[list(self.by)].astype(str).agg("; ".join, axis=1) if len(t) else []
        return pd.DataFrame(
            {
                "quantity": self.value,
                "group": group,
                "compared": f"{self.column}: {self.a} - {self.b}",
                "mean_a": t["mean_a"],
                "mean_b": t["mean_b"],
                "mean": t["diff"],
                "low": t["low"],
                "high": t["high"],
                "n": t["n"],
                "p": t["p"],
                "verdict": t["verdict"],
            }
        )


def compare(
    runs: pd.DataFrame,
    value: str,
    a: Any,
    b: Any,
    *,
    column: str = "strategy",
    by: Sequence[str] = ("foragers",),
    pair: str = "seed",
    level: float = 0.95,
) -> Comparison:
    """`Comparison` of ``value`` for ``column == a`` against ``column == b``, paired on ``pair``.

    Within each group of ``by`` (e.g. sharing mode and colony size) the runs of ``a`` and ``b``
    are matched on ``pair`` (the seed; a seed missing on one side is left out) and
    `paired_interval` is taken of ``a - b``. Every other column of ``runs`` must be the same for
    the two rows of a pair, so there must be at most one run per ``(by, column, pair)``.

    Raises:
        ValueError: when a group has two runs of one side for one seed, or names no such column.
    """
    by = tuple(by)
    for name in (value, column, pair, *by):
        if name not in runs.columns:
            raise ValueError(f"compare: no column {name!r} in the runs")
    out = []
    for key, group in runs.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        sides = []
        for side in (a, b):
            s = group.loc[group[column] == side, [pair, value]]
            if s[pair].duplicated().any():
                raise ValueError(f"compare: two runs of {column}={side!r} for one {pair} at {key}")
            sides.append(s.set_index(pair)[value])
        both = sides[0].index.intersection(sides[1].index).sort_values()
        xa, xb = sides[0].reindex(both).to_numpy(float), sides[1].reindex(both).to_numpy(float)
        diff, low, high, n, p = paired_interval(xa, xb, level)
        ok = np.isfinite(xa) & np.isfinite(xb)
        mean_a = float(xa[ok].mean()) if ok.any() else math.nan
        mean_b = float(xb[ok].mean()) if ok.any() else math.nan
        out.append((*key, mean_a, mean_b, diff, low, high, n, p, verdict(low, high)))
    table = pd.DataFrame(
        out, columns=[*by, "mean_a", "mean_b", "diff", "low", "high", "n", "p", "verdict"]
    )
    table = table.sort_values(list(by), key=_in_order, kind="stable").reset_index(drop=True)
    return Comparison(value, column, a, b, by, level, table)


_ORDERS = {"strategy": STRATEGY_ORDER, "sharing": SHARING_ORDER}


def _in_order(col: pd.Series) -> pd.Series:
    """Sort key: strategies and sharing modes in their usual order, anything else as it is."""
    order = _ORDERS.get(str(col.name))
    if order is None:
        return col
    return col.map({v: i for i, v in enumerate(order)}).fillna(len(order))


def plural(n: int, word: str) -> str:
    """``"1 forager"``, ``"2 foragers"``."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def seeds_needed(comparison: Comparison, level: float = 0.95, cap: int = 10_000) -> pd.Series:
    """Per group: the seeds a paired t-interval needs to exclude 0 if the mean difference and
    its spread stay as estimated (the smallest n with t(n-1) s / sqrt(n) < |d|); ``cap`` when
    even that many would not (or the difference is 0), NaN with fewer than two seeds.

    A rough planning number, not a power analysis: with a noisy estimate of d, take more.
    """
    t = comparison.table
    spread = (t["high"] - t["low"]) / 2.0
    quantile = stats.t.ppf(0.5 + level / 2, t["n"] - 1)
    s = spread * np.sqrt(t["n"]) / quantile  # the standard deviation of the differences
    need = []
    for d, sd, n in zip(t["diff"].abs(), s, t["n"], strict=True):
        if n < 2 or not math.isfinite(sd):
            need.append(math.nan)
            continue
        if sd == 0.0:
            need.append(2 if d > 0 else cap)
            continue
        k = 2
        while k < cap and stats.t.ppf(0.5 + level / 2, k - 1) * sd / math.sqrt(k) >= d:
            k += 1
        need.append(k)
    return pd.Series(need, index=t.index, name="seeds_needed")


FINDINGS_PARTS = ("foraging_efficiency", "exploration")


class Findings:
    """The findings of one notebook, as they are computed: shown, then written with the others.

    `add` returns the finding as `IPython.display.Markdown` (to display in the notebook) and keeps
    its sentence and its numbers; `write` puts them in ``OUT/findings_<part>.md`` and ``.csv``
    and assembles ``OUT/findings.md`` and ``OUT/findings.csv`` from the parts present, in
    `FINDINGS_PARTS` order. ``findings.md`` is laid out as the README's findings (a bullet per
    finding), so refreshing the README is one copy.
    """

    def __init__(self, part: str, size: str) -> None:
        if part not in FINDINGS_PARTS:
            raise ValueError(f"Findings: part must be one of {', '.join(FINDINGS_PARTS)}")
        self.part, self.size = part, check_size(size)
        self.items: list[tuple[str, str]] = []
        self.tables: list[pd.DataFrame] = []

    def add(self, key: str, text: str, rows: pd.DataFrame | None = None) -> Any:
        """Keep finding ``key`` (``text``: markdown, one bullet) with its ``rows`` of numbers."""
        from IPython.display import Markdown

        if any(k == key for k, _ in self.items):
            raise ValueError(f"Findings: {key!r} added twice")
        self.items.append((key, text.strip()))
        if rows is not None:
            self.tables.append(rows.assign(finding=key))
        return Markdown(f"**Finding ({key}).** {text.strip()}")

    def write(self, out: str | os.PathLike) -> Path:
        """Write this part and reassemble the whole; returns the path of ``findings.md``."""
        out = Path(out)
        body = "\n".join(f"- {text}" for _, text in self.items) + "\n"
        write_text(out / f"findings_{self.part}.md", f"<!-- size: {self.size} -->\n{body}")
        cols = ["finding", "quantity", "group", "compared", "mean_a", "mean_b"]
        cols += ["mean", "low", "high", "n", "p", "verdict"]
        table = pd.concat(self.tables, ignore_index=True) if self.tables else pd.DataFrame()
        table = table.reindex(columns=cols).assign(part=self.part, size=self.size)
        write_text(out / f"findings_{self.part}.csv", table.to_csv(index=False))
        return assemble_findings(out)


def assemble_findings(out: str | os.PathLike) -> Path:
    """``OUT/findings.md`` and ``.csv`` from the parts written there (see `Findings`)."""
    out = Path(out)
    texts, tables, sizes = [], [], []
    for part in FINDINGS_PARTS:
        md, csv = out / f"findings_{part}.md", out / f"findings_{part}.csv"
        if md.is_file():
            head, _, body = md.read_text(encoding="utf-8").partition("\n")
            sizes.append(f"{part}: {head.removeprefix('<!-- size: ').removesuffix(' -->')}")
            texts.append(body.rstrip("\n"))
        if csv.is_file():
            tables.append(pd.read_csv(csv))
    intro = (
        "<!-- written by python -m analysis (" + "; ".join(sizes) + "); the README's findings "
        "are this file, copied between its findings markers -->\n"
    )
    write_text(out / "findings.md", intro + "\n".join(texts) + "\n")
    frame = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    write_text(out / "findings.csv", frame.to_csv(index=False))
    return out / "findings.md"
