"""Parameter sweeps: a grid of scenarios over seeds, on local processes or a Dask cluster.

A *sweep file* is TOML. Its ``[sweep]`` table names a base scenario (a path relative to the
sweep file), the seeds (a list, or a count ``N`` for seeds ``0 .. N-1``) and, in
``[sweep.grid]``, parameter lists in the scenario's dotted form; the grid is their product, and
every grid point runs once per seed. Any other top-level table (``[terrain]``, ``[colony]``,
``[food]``, ``[run]``, or ``name``) changes the base scenario for every run, as if it were
written there::

    [sweep]
    scenario = "../quickstart.toml"
    seeds = 3

    [sweep.grid]
    colony.foragers = [5, 10]
    colony.strategy = ["explorer", "random"]

    [run]
    steps = 500

Runs are numbered in *grid order*: the grid keys in the order TOML reads them (the first varies
slowest), the seeds innermost. Run ``i`` is called ``r<i>`` (zero-padded). Every run's scenario
is validated (pydantic, then `colony.scenario.check_scenario`) before any run starts (on a
resume: every run still to do); a problem is reported like a scenario's, naming its field
(``sweep.grid.colony.foragers: ...``).

Where runs run: in this process (``--workers 1``), on ``N`` local processes, or on a Dask
cluster (``--scheduler tcp://HOST:PORT``, or ``local:N`` for a LocalCluster of ``N`` worker
processes on loopback). Local workers, and a LocalCluster's, are forks of a fork server that
imported colony once. Workers get plain data (`SweepPlan.spec`) and return bytes (`run_point`);
this process writes.

The output folder::

    DIR/sweep.json              what the sweep is (its digest, grid, seeds, base settings)
    DIR/sweep.toml              a copy of the sweep file as first run
    DIR/sweep.csv               one summary row per finished run, in grid order
    DIR/runs/<run id>/          summary.csv (the row), summary.json, model.csv, trips.csv,
                                manifest.json (colony's marker: each file's size and SHA-256)

Every file and every run folder is written atomically (`colony.output`) by the process that
gathers the results, as soon as a run ends; ``sweep.csv`` is rewritten as runs finish (at most
about once a second) and at the end. Running the same command again resumes: runs whose folder
is complete (its manifest lists every run file, and each is there at the listed size) are
skipped, runs that were in flight are redone, leftover hidden temporary files
are removed. A different sweep (other grid, seeds or base settings; comments do not count) into
the same folder is refused.

A row depends only on the run's scenario and seed, never on where it ran: ``sweep.csv`` is the
same, byte for byte, sequentially, on local processes and on a Dask cluster (wall time is only
in ``summary.json``).

This module's top level imports only what ``colony --help`` needs; Dask, tqdm and the model are
imported where they are used.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import hashlib
import json
import math
import os
import re
import shutil
import sys
import time
import tomllib
from collections import OrderedDict
from collections.abc import Callable, Collection, Iterator
from pathlib import Path
from typing import Any

from colony.outdir import MANIFEST, check_can_make, check_replaceable, is_complete, write_folder
from colony.output import csv_bytes, csv_value, json_safe, write_bytes
from colony.scenario import Scenario, ScenarioError, parse_scenario

__all__ = [
    "DESCRIPTION",
    "METRICS",
    "RUN_FILES",
    "SweepPlan",
    "add_arguments",
    "check_points",
    "check_sweep",
    "is_sweep_file",
    "load_sweep",
    "run_point",
    "set_field",
    "sweep_command",
]

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130

FORMAT = 1
"""Version of the output folder's layout; part of the digest, so a new layout starts afresh."""

MAX_RUNS = 1_000_000
MAX_WORKERS = 1024

METRICS: tuple[str, ...] = (
    "food_delivered",
    "trips",
    "distance_walked",
    "food_per_distance",
    "food_per_forager_step",
    "coverage",
    "mean_return_ratio",
    "steps",
    "food_initial",
    "food_regrown",
    "food_remaining",
    "food_carried",
    "unreachable_patch_draws",
)
"""The metric columns of a summary row, after ``run_id``, ``seed`` and the grid parameters."""

RUN_FILES: tuple[str, ...] = ("summary.csv", "summary.json", "model.csv", "trips.csv")
"""The files of a finished run's folder."""

DESCRIPTION = """\
Run every point of a sweep file's grid for every seed, and write one folder per run and a
summary table, sweep.csv, into --out. Locally on --workers processes (1: in this process), or on
a Dask cluster with --scheduler. Run the same command again to resume an interrupted sweep.

A sweep file:

  [sweep]
  scenario = "../quickstart.toml"   # the base scenario, relative to this file
  seeds = 3                         # seeds 0, 1, 2; or a list: [7, 11]

  [sweep.grid]                      # the grid: the product of these lists
  colony.foragers = [5, 10, 20]
  colony.strategy = ["explorer", "random"]

  [run]                             # optional: changes to the base scenario, for every run
  steps = 500

Output: DIR/sweep.csv (run_id, seed, the grid parameters, then the metrics: one row per run in
grid order), DIR/runs/<run id>/ (summary.csv, summary.json, model.csv, trips.csv), and
DIR/sweep.json, DIR/sweep.toml (what was swept; a different sweep into DIR is refused).
"""

_TCP = re.compile(r"^(?:(tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$")
_LOCAL = re.compile(r"^local:(.*)$")


# ---------------------------------------------------------------------- the sweep file


@dataclasses.dataclass(frozen=True, eq=False)
class SweepPlan:
    """A validated sweep: every run it makes, and how to name and describe each.

    Attributes:
        path: The sweep file.
        text: Its bytes (copied into the output folder as ``sweep.toml``).
        scenario_path: The base scenario file.
        base: The base scenario's tables with the sweep file's own tables merged in.
        keys: Grid parameters, dotted, in grid order (the first varies slowest).
        values: Each parameter's values as given in the file.
        canonical: Each parameter's values as validated (``4`` for a float field is ``4.0``).
        seeds: The seeds, innermost in grid order.
        digest: SHA-256 of what the runs are (grid, seeds, base settings, format); two sweep
            files with the same digest make the same runs.
        name: Default name of every run's scenario (the base file's stem).
    """

    path: Path
    text: bytes
    scenario_path: Path
    base: dict[str, Any]
    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]
    canonical: tuple[tuple[Any, ...], ...]
    seeds: tuple[int, ...]
    digest: str
    name: str
    _points: OrderedDict[int, str] = dataclasses.field(
        default_factory=OrderedDict, repr=False, compare=False
    )

    @property
    def n_points(self) -> int:
        """Number of grid points."""
        return math.prod(len(v) for v in self.values)

    @property
    def n_runs(self) -> int:
        """Number of runs: grid points times seeds."""
        return self.n_points * len(self.seeds)

    @property
    def columns(self) -> list[str]:
        """The header of ``sweep.csv`` and of every run's ``summary.csv``."""
        return ["run_id", "seed", *self.keys, *METRICS]

    def run_id(self, index: int) -> str:
        """The name of run `index` (its folder under ``runs/``)."""
        width = max(4, len(str(self.n_runs - 1)))
        return f"r{index:0{width}d}"

    def point_indices(self, point: int) -> tuple[int, ...]:
        """Index into each parameter's values of grid point `point`."""
        out = []
        for vals in reversed(self.values):
            point, j = divmod(point, len(vals))
            out.append(j)
        return tuple(reversed(out))

    def point(self, index: int) -> tuple[tuple[str, Any], ...]:
        """``(key, canonical value)`` of each grid parameter of run `index`."""
        js = self.point_indices(index // len(self.seeds))
        # While the plan is validated, before the canonical values are known: the file's.
        values = self.canonical or self.values
        return tuple((k, vals[j]) for k, vals, j in zip(self.keys, values, js, strict=True))

    def seed(self, index: int) -> int:
        """The seed of run `index`."""
        return self.seeds[index % len(self.seeds)]

    def scenario(self, index: int) -> dict[str, Any]:
        """The validated scenario of run `index`, as plain data (``Scenario.model_dump``)."""
        data = copy.deepcopy(_point_settings(self, index // len(self.seeds)))
        data["run"]["seed"] = self.seed(index)
        return data

    def spec(self, index: int) -> dict[str, Any]:
        """Everything `run_point` needs for run `index`, as plain (picklable) data."""
        return {
            "run_id": self.run_id(index),
            "index": index,
            "sweep": self.digest,
            "point": [list(kv) for kv in self.point(index)],
            "columns": self.columns,
            "scenario": self.scenario(index),
        }

    def describe(self, index: int, *, seed: bool = True, skip: str = "") -> str:
        """Run `index` in words: ``seed 2, colony.foragers = 4`` (without grid key `skip`)."""
        parts = [f"seed {self.seed(index)}"] if seed else []
        parts += [f"{k} = {_show(v)}" for k, v in self.point(index) if k != skip]
        return ", ".join(parts)

    def record(self) -> dict[str, Any]:
        """What ``sweep.json`` holds: enough to tell whether another sweep file is this one."""
        return {
            "format": FORMAT,
            "digest": self.digest,
            "sweep_file": str(self.path),
            "scenario_file": str(self.scenario_path),
            "runs": self.n_runs,
            "seeds": list(self.seeds),
            "grid": {k: list(v) for k, v in zip(self.keys, self.canonical, strict=True)},
            "base": _base_settings(self),
            "columns": self.columns,
        }


def _point_settings(plan: SweepPlan, point: int) -> dict[str, Any]:
    """Grid point `point`'s validated scenario as plain data (seed: the first seed).

    Raises:
        ScenarioError: the point's problems, as `parse_scenario` words them.
    """
    # Seeds are innermost, so the runs of one grid point come together: a few recent points
    # are kept, validated once each, never the whole grid.
    cache = plan._points
    text = cache.get(point)
    if text is None:
        data = copy.deepcopy(plan.base)
        for key, vals, j in zip(plan.keys, plan.values, plan.point_indices(point), strict=True):
            _set_path(data, key.split("."), vals[j])
        if isinstance(data.setdefault("run", {}), dict):
            data["run"]["seed"] = plan.seeds[0]
        scenario = parse_scenario(data, name=plan.name, base=plan.scenario_path.parent)
        text = json.dumps(scenario.model_dump(mode="json"))
        cache[point] = text
        while len(cache) > 16:
            cache.popitem(last=False)
    return json.loads(text)


def _base_settings(plan: SweepPlan) -> dict[str, Any]:
    """The settings every run shares: grid point 0 without the grid keys and the seed."""
    data = _point_settings(plan, 0)
    for key in plan.keys:
        *head, last = key.split(".")
        table = data
        for part in head:
            table = table[part]
        table.pop(last, None)
    data["run"].pop("seed", None)
    return data


def _show(value: Any) -> str:
    return json.dumps(value) if isinstance(value, str | list | dict) else csv_value(value)


def _set_path(data: dict[str, Any], parts: list[str], value: Any) -> None:
    for part in parts[:-1]:
        child = data.get(part)
        if not isinstance(child, dict):
            child = {}
            data[part] = child
        data = child
    data[parts[-1]] = value


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """`base` with `extra` merged in, table by table (`extra` wins); neither is changed."""
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _read_toml(path: Path, field: str) -> tuple[bytes, dict[str, Any]]:
    """A TOML file's bytes and tables; problems name `field` (``sweep`` or ``sweep.scenario``)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError([f"{field}: file not found: {path}"]) from None
    except IsADirectoryError:
        raise ScenarioError([f"{field}: {path} is a folder, not a TOML file"]) from None
    except OSError as exc:
        raise ScenarioError([f"{field}: cannot read {path}: {exc.strerror}"]) from None
    try:
        return raw, tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ScenarioError([f"{field}: {path} is not UTF-8 text"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"{field}: TOML syntax error in {path}: {exc}"]) from None


def _stem(path: Path) -> str:
    # The same default name as `colony.scenario.load_scenario` gives a scenario file.
    return "".join(c if c.isalnum() or c in "_.-" else "_" for c in path.stem) or "scenario"


def _kind(parts: list[str]) -> str | None:
    """``"table"``, ``"leaf"`` or None (no such field) for a dotted path into `Scenario`."""
    from pydantic import BaseModel

    model: type[BaseModel] = Scenario
    for i, part in enumerate(parts):
        info = model.model_fields.get(part)
        if info is None:
            return None
        ann = info.annotation
        last = i == len(parts) - 1
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            if last:
                return "table"
            model = ann
        else:
            return "leaf" if last else None
    return None


def set_field(data: dict[str, Any], key: str, value: Any) -> str | None:
    """Set the scenario field named by the dotted `key` in plain scenario data, as a grid point
    does; the problem (naming `key`) when it names no field, or a table, or the problem is None.

    The value is not checked here: validate the data afterwards (`parse_scenario`), which names
    the field of a bad value.
    """
    parts = key.split(".")
    kind = _kind(parts) if all(parts) else None
    if kind is None:
        return f"{key}: unknown field"
    if kind == "table":
        return f"{key}: a table of settings; set one of them, as {key}.NAME=VALUE"
    _set_path(data, parts, value)
    return None


def _grid(table: Any, problems: list[str]) -> list[tuple[str, list[Any]]]:
    """The grid's ``(dotted key, values)`` in file order, checking each key and list."""
    if not isinstance(table, dict):
        problems.append(f"sweep.grid: must be a table of parameter lists (got {table!r})")
        return []
    out: list[tuple[str, list[Any]]] = []

    def walk(node: dict[str, Any], prefix: list[str]) -> None:
        for raw_key, value in node.items():
            # A quoted key ("colony.foragers" = [...]) means the same as a dotted one.
            parts = prefix + raw_key.split(".")
            key = ".".join(parts)
            where = f"sweep.grid.{key}"
            kind = _kind(parts)
            if kind is None:
                problems.append(f"{where}: unknown key")
            elif parts == ["run", "seed"]:
                problems.append(f"{where}: give the seeds as sweep.seeds, not in the grid")
            elif kind == "table":
                if isinstance(value, dict):
                    walk(value, parts)
                else:
                    problems.append(
                        f"{where}: a table of settings; give each as {key}.NAME = [values]"
                    )
            elif not isinstance(value, list):
                problems.append(f"{where}: must be a list of values (got {value!r})")
            elif not value:
                problems.append(f"{where}: must list at least one value")
            else:
                out.append((key, value))

    walk(table, [])
    return out


def _seeds(value: Any, problems: list[str]) -> tuple[int, ...]:
    top = 2**63 - 1
    if value is None:
        problems.append(
            "sweep.seeds: missing; give a list of seeds, e.g. [1, 2, 3], or a count, e.g. 4 "
            "for seeds 0 to 3"
        )
        return ()
    if isinstance(value, int) and not isinstance(value, bool):
        if not 1 <= value <= MAX_RUNS:
            problems.append(f"sweep.seeds: a count must be from 1 to {MAX_RUNS} (got {value})")
            return ()
        return tuple(range(value))
    if not isinstance(value, list):
        problems.append(f"sweep.seeds: must be a list of seeds or a count (got {value!r})")
        return ()
    if not value:
        problems.append("sweep.seeds: must list at least one seed")
        return ()
    seeds: list[int] = []
    seen: set[int] = set()
    for i, s in enumerate(value):
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= top:
            problems.append(
                f"sweep.seeds[{i}]: must be a whole number from 0 to 2**63-1 (got {s!r})"
            )
        elif s in seen:
            problems.append(f"sweep.seeds[{i}]: {s} is listed twice")
        else:
            seen.add(s)
            seeds.append(s)
    return tuple(seeds)


def _source(field: str, keys: Collection[str], overrides: dict[str, Any]) -> str:
    """Where a scenario field was set: ``grid``, ``file`` (the sweep file's tables) or ``base``."""
    path = re.sub(r"\[\d+\]", "", field).split(".")
    for n in range(len(path), 0, -1):
        if ".".join(path[:n]) in keys:
            return "grid"
    node: Any = overrides
    for part in path:
        if not isinstance(node, dict) or part not in node:
            return "base"
        node = node[part]
    return "file"


class _Problems:
    """Problems found at many runs, each reported once: where it was first found, and how often.

    A problem found at every run (or grid point) is reported bare; one found at some names the
    first of them (``at seed 2, colony.speed = 5.0; and 3 more runs``). A problem on a grid
    parameter names the parameter (``sweep.grid.colony.foragers: ...``), one on a setting of
    the base scenario names that file.

    Args:
        plan: The sweep (its grid keys, and how to describe a run).
        overrides: The sweep file's own scenario tables.
        seeds: Whether the problems depend on the seed (those of `check_scenario` do).
    """

    def __init__(self, plan: SweepPlan, overrides: dict[str, Any], *, seeds: bool):
        self.plan = plan
        self.overrides = overrides
        self.seeds = seeds
        self.found: dict[str, tuple[int, int]] = {}

    def add(self, line: str, index: int) -> None:
        """Problem `line` (``field: message``) found at run `index`."""
        first, count = self.found.get(line, (index, 0))
        self.found[line] = (first, count + 1)

    def lines(self, total: int, unit: str) -> list[str]:
        """One line per problem, of `total` runs or grid points (`unit`) examined."""
        out = []
        for line, (index, count) in self.found.items():
            field, sep, message = line.partition(": ")
            if not sep:
                field, message = "scenario", line
            source = _source(field, self.plan.keys, self.overrides)
            if source == "grid":
                text = f"sweep.grid.{field}: {message}"
            elif source == "file":
                text = f"{field}: {message}"
            else:
                text = f"{field}: {message} (in the base scenario {self.plan.scenario_path})"
            if count < total:
                # The field's own value is in the message already; name the rest of the point.
                own = re.sub(r"\[\d+\]", "", field)
                where = self.plan.describe(index, seed=self.seeds, skip=own)
                more = f"; and {count - 1} more {unit}" if count > 1 else ""
                if where:
                    text += f" (at {where}{more})"
                elif more:
                    text += f" ({count} of {total} {unit})"
            out.append(text)
        return out


def load_sweep(path: str | Path) -> SweepPlan:
    """Read and validate a sweep file, and every grid point's scenario (pydantic).

    What needs the terrain (`colony.scenario.check_scenario`) is checked per run by
    `check_points`, which ``colony sweep`` runs before any run starts.

    Args:
        path: The sweep TOML file.

    Returns:
        The plan.

    Raises:
        ScenarioError: one message per problem, each naming its field (``sweep.seeds: ...``,
            ``sweep.grid.colony.foragerz: unknown key``).
    """
    path = Path(path)
    text, data = _read_toml(path, "sweep")
    problems: list[str] = []
    table = data.pop("sweep", None)
    if not isinstance(table, dict):
        got = "" if table is None else f" (got {table!r})"
        raise ScenarioError(
            [
                "sweep: missing; a sweep file needs a [sweep] table with scenario, seeds and "
                f"[sweep.grid]{got}"
            ]
        )
    for key in table:
        if key not in ("scenario", "seeds", "grid"):
            problems.append(f"sweep.{key}: unknown key")
    where = table.get("scenario")
    scenario_path: Path | None = None
    if where is None:
        problems.append(
            "sweep.scenario: missing; give the base scenario file, relative to the sweep file"
        )
    elif not isinstance(where, str) or not where:
        problems.append(f"sweep.scenario: must be a path to a scenario file (got {where!r})")
    else:
        scenario_path = path.parent / where
    seeds = _seeds(table.get("seeds"), problems)
    grid = _grid(table.get("grid", {}), problems)
    keys = [k for k, _ in grid]
    overrides = data
    if isinstance(overrides.get("run"), dict) and "seed" in overrides["run"]:
        problems.append("run.seed: the seeds are given by sweep.seeds")
    for key in keys:
        if _source(key, (), overrides) == "file":
            problems.append(f"sweep.grid.{key}: also set in the sweep file's own tables")
    base_data: dict[str, Any] | None = None
    if scenario_path is not None:
        try:
            _, base_data = _read_toml(scenario_path, "sweep.scenario")
        except ScenarioError as exc:
            problems += exc.problems
    n_runs = math.prod(len(v) for _, v in grid) * max(len(seeds), 1)
    if n_runs > MAX_RUNS:
        problems.append(f"sweep.grid: the grid and seeds make {n_runs} runs; at most {MAX_RUNS}")
    if base_data is None or scenario_path is None or n_runs > MAX_RUNS:
        raise ScenarioError(problems)
    # Go on with what is usable, so that the grid points' problems are reported too.
    seeds = seeds or (0,)

    base = _merge(base_data, overrides)
    plan = SweepPlan(
        path=path,
        text=text,
        scenario_path=scenario_path,
        base=base,
        keys=tuple(keys),
        values=tuple(tuple(v) for _, v in grid),
        canonical=(),
        seeds=seeds,
        digest="",
        name=_stem(scenario_path),
    )
    # Validate every grid point, and learn each value's canonical form from the first point
    # that has it.
    found = _Problems(plan, overrides, seeds=False)
    canonical: list[dict[int, Any]] = [{} for _ in keys]
    for point in range(plan.n_points):
        try:
            settings = _point_settings(plan, point)
        except ScenarioError as exc:
            for line in exc.problems:
                found.add(line, point * len(seeds))
            continue
        for n, (key, j) in enumerate(zip(keys, plan.point_indices(point), strict=True)):
            if j not in canonical[n]:
                node: Any = settings
                for part in key.split("."):
                    node = node[part]
                canonical[n][j] = node
    problems += found.lines(plan.n_points, "grid points")
    if problems:
        raise ScenarioError(problems)
    canon = tuple(tuple(c[j] for j in range(len(c))) for c in canonical)
    for key, vals in zip(keys, canon, strict=True):
        seen: set[str] = set()
        for v in vals:
            text_v = json.dumps(v, sort_keys=True)
            if text_v in seen:
                problems.append(f"sweep.grid.{key}: lists {_show(v)} twice")
            seen.add(text_v)
    if problems:
        raise ScenarioError(problems)
    plan = dataclasses.replace(plan, canonical=canon)
    identity = {
        "format": FORMAT,
        "grid": [[k, list(v)] for k, v in zip(keys, canon, strict=True)],
        "seeds": list(seeds),
        "base": _base_settings(plan),
    }
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    return dataclasses.replace(plan, digest=digest)


def is_sweep_file(path: str | Path) -> bool:
    """Whether `path` is a readable TOML file with a ``[sweep]`` table (else: treat it as a
    scenario, whose loading reports any problem of reading it)."""
    try:
        return isinstance(tomllib.loads(Path(path).read_text("utf-8")).get("sweep"), dict)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False


def check_sweep(path: str | Path) -> tuple[int, list[str]]:
    """``(runs, problems)``: every check ``colony sweep`` makes of a sweep file before any run
    starts (the file, every grid point, and `check_scenario` of every run, in this process).

    Problems are worded as ``colony sweep`` words them, each naming its field.
    """
    try:
        plan = load_sweep(path)
    except ScenarioError as exc:
        return 0, exc.problems
    return plan.n_runs, _check_runs(plan, list(range(plan.n_runs)), _Backend, math.inf)


# ---------------------------------------------------------------------- what a worker runs


def check_points(scenarios: list[dict[str, Any]]) -> list[list[str]]:
    """`colony.scenario.check_scenario` of each scenario (plain data); one problem list each.

    Top level and plain data in and out, so that it runs on any worker. Scenarios that share a
    terrain and seed should come together: the terrain is generated once per process for them.
    """
    from colony.scenario import check_scenario

    return [check_scenario(Scenario.model_validate(s)) for s in scenarios]


def _cell(value: Any) -> str:
    """A grid value as one CSV cell: numbers exactly, lists as compact JSON, quoted if needed."""
    if value is None:
        return ""
    text = (
        json.dumps(value, separators=(",", ":"))
        if isinstance(value, list | dict)
        else csv_value(value)
    )
    if any(c in text for c in ',"\n\r'):
        text = '"' + text.replace('"', '""') + '"'
    return text


def _versions() -> dict[str, str]:
    import platform
    from importlib.metadata import PackageNotFoundError, version

    import colony

    # Python to the minor version: a patch release does not change a run's numbers.
    out = {"python": ".".join(platform.python_version_tuple()[:2]), "colony": colony.__version__}
    for name in ("mesa", "numpy", "shapely", "scipy", "networkx", "pydantic"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "missing"
    return out


def run_point(spec: dict[str, Any]) -> dict[str, bytes]:
    """Run one run of a sweep and render its files in memory (no drawing: PNGs are slow).

    Top level, and plain data in and out, so that it pickles to any worker: the caller, which
    gathers the results, writes them.

    Args:
        spec: `SweepPlan.spec` of the run: ``run_id``, ``index``, ``sweep`` (the digest),
            ``point`` (``[key, value]`` pairs), ``columns`` and ``scenario`` (a scenario as
            plain data, seed included).

    Returns:
        File name -> bytes: ``summary.csv`` (the header and the run's row), ``summary.json``,
        ``model.csv`` and ``trips.csv``. Everything but ``summary.json``'s ``wall_time_s`` is
        the same, byte for byte, in any process.
    """
    from colony.community.metrics import TRIP_COLUMNS
    from colony.community.model import ColonyModel

    scenario = Scenario.model_validate(spec["scenario"])
    start = time.perf_counter()
    model = ColonyModel.from_scenario(scenario)
    while model.running:
        model.step()
    wall = time.perf_counter() - start

    metrics = {
        "food_delivered": model.food_delivered,
        "trips": len(model.trips),
        "distance_walked": model.distance_walked,
        "food_per_distance": model.food_per_distance,
        "food_per_forager_step": model.food_per_forager_step,
        "coverage": model.coverage,
        "mean_return_ratio": model.mean_return_ratio,
        "steps": model.steps,
        "food_initial": model.food.initial,
        "food_regrown": model.food.regrown,
        "food_remaining": model.food.remaining,
        "food_carried": model.food_carried,
        "unreachable_patch_draws": len(model.food.unreachable),
    }
    point = [(k, v) for k, v in spec["point"]]
    row = [
        spec["run_id"],
        scenario.run.seed,
        *(_cell(v) for _, v in point),
        *(metrics[m] for m in METRICS),
    ]
    dc = model.datacollector
    names = list(dc.model_vars)
    n_rows = len(dc.model_vars[names[0]])
    model_rows = [[step, *(dc.model_vars[k][step] for k in names)] for step in range(n_rows)]
    summary = {
        "run_id": spec["run_id"],
        "index": spec["index"],
        "sweep": spec["sweep"],
        "point": dict(point),
        "scenario": scenario.name,
        "settings": scenario.model_dump(mode="json"),
        "seed": scenario.run.seed,
        "versions": _versions(),
        "nest": list(model.nest),
        **metrics,
        "wall_time_s": wall,
    }
    text = json.dumps(json_safe(summary), indent=1, sort_keys=True, allow_nan=False) + "\n"
    return {
        "summary.csv": csv_bytes(spec["columns"], [row]),
        "summary.json": text.encode(),
        "model.csv": csv_bytes(["step", *names], model_rows),
        "trips.csv": csv_bytes(TRIP_COLUMNS, [t.row() for t in model.trips]),
    }


def _worker_init(parent: int) -> None:
    """Start of a local worker process: leave Ctrl-C to the parent, and die with it.

    The parent handles Ctrl-C (it cancels and ends the workers). A parent killed outright
    (SIGKILL) cannot, so each worker watches for it and exits instead of waiting forever.
    """
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    server = os.getppid()  # the fork server, which ends when the parent does

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != server:
                os._exit(1)
            try:
                os.kill(parent, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # the pid taken by another user's process: parent gone
                os._exit(1)

    threading.Thread(target=watch, name="colony-sweep-parent-watch", daemon=True).start()


# ---------------------------------------------------------------------- where runs run


def _forkserver(*, dask: bool = False) -> Any:
    """The multiprocessing context that local workers (and LocalCluster's) start from.

    A fork server: one fresh process that imports colony (and Dask, for `dask`) once, of which
    every worker is a fork. Workers start in a fraction of the time a spawned interpreter takes
    to import colony, and none is a fork of this process, whose threads would make that unsafe.
    """
    import multiprocessing
    from multiprocessing import forkserver

    ctx = multiprocessing.get_context("forkserver")
    # The preload list counts only when the server starts: start it now, with ours, so that
    # Dask's own list (set when its first worker starts) does not replace it.
    preload = ["colony.sweep", "colony.community.model"] + (["distributed"] if dask else [])
    ctx.set_forkserver_preload(preload)
    # Started with Ctrl-C ignored, the server and every worker forked from it leave Ctrl-C to
    # this process, which stops them (a Dask worker would print a traceback instead).
    import signal
    import threading

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        forkserver.ensure_running()
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
    return ctx


class _Backend:
    """Runs top-level functions on plain data somewhere; the sweep loop drives it."""

    label = "in this process"

    def window(self) -> int:
        """How many tasks to keep submitted at once."""
        return 1

    def submit(self, fn: Callable[[Any], Any], arg: Any) -> Any:
        """Start ``fn(arg)``; returns a handle."""
        import concurrent.futures as cf

        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(arg))
        except Exception as exc:  # a failed run is reported, the others go on
            fut.set_exception(exc)
        return fut

    def wait(self, handles: Collection[Any]) -> list[Any]:
        """Block until at least one handle is done; returns the done ones."""
        import concurrent.futures as cf

        done, _ = cf.wait(list(handles), return_when=cf.FIRST_COMPLETED)
        return list(done)

    def result(self, handle: Any) -> Any:
        """The value of a done handle (raises what the task raised)."""
        return handle.result()

    def close(self, *, abort: bool = False) -> None:
        """Release the workers; `abort` stops tasks still running."""


class _BackendLost(Exception):
    """The workers are gone (a local process died): nothing more can run."""


class _Processes(_Backend):
    """``N`` local worker processes."""

    def __init__(self, n: int):
        import concurrent.futures as cf

        self.n = n
        self.label = f"on {n} local processes"
        self.pool = cf.ProcessPoolExecutor(
            max_workers=n,
            mp_context=_forkserver(),
            initializer=_worker_init,
            initargs=(os.getpid(),),
        )

    def window(self) -> int:
        return 2 * self.n

    def submit(self, fn: Callable[[Any], Any], arg: Any) -> Any:
        from concurrent.futures.process import BrokenProcessPool

        try:
            return self.pool.submit(fn, arg)
        except BrokenProcessPool as exc:
            raise _BackendLost(f"a worker process died ({exc})") from None

    def close(self, *, abort: bool = False) -> None:
        if abort:
            # ProcessPoolExecutor has no public way to stop running tasks before Python 3.14.
            for proc in list(getattr(self.pool, "_processes", {}).values()):
                proc.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Dask(_Backend):
    """A Dask distributed cluster: one we connect to, or a LocalCluster we own."""

    def __init__(self, client: Any, cluster: Any = None, label: str = "on Dask"):
        from distributed import as_completed

        self.client = client
        self.cluster = cluster
        self.label = label
        self._threads = 0
        self._asked = -math.inf
        # Tracks every submitted future (on this client's loop: it is not the default client).
        self._done = as_completed(loop=client.loop)

    def window(self) -> int:
        # Keep every worker thread busy with some queued behind, as workers come and go.
        now = time.monotonic()
        if now - self._asked > 5.0:
            self._threads = sum(self.client.nthreads().values())
            self._asked = now
        return max(4, 2 * self._threads)

    def submit(self, fn: Callable[[Any], Any], arg: Any) -> Any:
        future = self.client.submit(fn, arg, pure=False)
        self._done.add(future)
        return future

    def wait(self, handles: Collection[Any]) -> list[Any]:
        first = next(self._done)
        return [first, *self._done.next_batch(block=False)]

    def close(self, *, abort: bool = False) -> None:
        # Closing the client releases its futures: the scheduler forgets their tasks.
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _connect(scheduler: str, timeout: float) -> _Dask:
    """A client of the scheduler at `scheduler` (``tcp://HOST:PORT``), or a new LocalCluster.

    Raises:
        ScenarioError: naming ``--scheduler`` when it cannot be reached or its workers cannot
            run colony's code, or run other versions of it.
    """
    import logging

    from distributed import Client

    local = _LOCAL.match(scheduler)
    if local:
        import dask
        from distributed import LocalCluster

        n = int(local.group(1))
        _forkserver(dask=True)
        with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                scheduler_port=0,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        client = Client(cluster, set_as_default=False)
        return _Dask(client, cluster, f"on a LocalCluster of {n} workers")
    address = scheduler if "://" in scheduler else f"tcp://{scheduler}"
    try:
        client = Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ScenarioError([f"--scheduler: cannot reach {address}: {exc}"]) from None
    backend = _Dask(client, None, f"on the Dask cluster at {address}")
    try:
        theirs = client.run(_versions)
    except Exception as exc:
        backend.close()
        raise ScenarioError(
            [f"--scheduler: the workers at {address} cannot run colony (is it installed?): {exc}"]
        ) from None
    ours = _versions()
    problems = []
    for worker, versions in sorted(theirs.items()):
        differ = [
            f"{k} {versions.get(k)} (here {v})" for k, v in ours.items() if versions.get(k) != v
        ]
        if differ:
            problems.append(
                f"--scheduler: worker {worker} has {', '.join(differ)}; its rows could differ "
                "from this machine's"
            )
    if problems:
        backend.close()
        raise ScenarioError(problems)
    if not theirs:
        print(f"note: {address} has no workers yet; runs start when some join", file=sys.stderr)
    return backend


def _drive(
    backend: _Backend,
    fn: Callable[[Any], Any],
    items: Iterator[tuple[Any, Any]],
    on_done: Callable[[Any, Any, BaseException | None], None],
) -> None:
    """Run ``fn(arg)`` for every ``(tag, arg)`` of `items` on `backend`, a window at a time.

    Tasks are submitted lazily, so that only a window of arguments and results is held however
    long the sweep; ``on_done(tag, value, error)`` is called in this process as each ends.
    """
    pending: dict[Any, Any] = {}
    exhausted = False
    while True:
        while not exhausted and len(pending) < backend.window():
            nxt = next(items, None)
            if nxt is None:
                exhausted = True
                break
            tag, arg = nxt
            pending[backend.submit(fn, arg)] = tag
        if not pending:
            return
        for handle in backend.wait(pending):
            tag = pending.pop(handle)
            try:
                value = backend.result(handle)
            except Exception as exc:
                on_done(tag, None, exc)
            else:
                on_done(tag, value, None)


# ---------------------------------------------------------------------- the output folder


class _Refused(Exception):
    """The output folder cannot take this sweep; `problems` says why (``--out: ...``)."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


def _hidden_temp(name: str) -> bool:
    # The names `colony.output` gives its temporary files and folders.
    return name.startswith(".") and (name.endswith(".tmp") or name.endswith(".old"))


def _inspect_out(out: Path, plan: SweepPlan) -> bool:
    """Whether `out` holds this sweep already (False: absent or empty, a new sweep).

    Raises:
        _Refused: `out` is a file, a folder of something else, or of a different sweep.
    """
    if not out.exists():
        return False
    if not out.is_dir():
        raise _Refused([f"--out: {out} exists and is not a folder"])
    record_path = out / "sweep.json"
    if not record_path.exists():
        if any(not _hidden_temp(p.name) for p in out.iterdir()):
            raise _Refused(
                [f"--out: {out} is not empty and holds no sweep.json; give another --out"]
            )
        return False
    try:
        record = json.loads(record_path.read_text(encoding="utf-8"))
        digest = record["digest"]
    except (OSError, ValueError, KeyError, TypeError):
        raise _Refused([f"--out: {record_path} cannot be read as a sweep record"]) from None
    if digest == plan.digest:
        return True
    mine = plan.record()
    if record.get("format") != FORMAT:
        what = "it was written by another version of colony sweep"
    else:
        differ = [
            label
            for label, key in (("grid", "grid"), ("seeds", "seeds"), ("base settings", "base"))
            if record.get(key) != mine[key]
        ]
        plural = len(differ) > 1 or differ[:1] != ["grid"]
        what = f"its {' and '.join(differ) or 'runs'} differ{'' if plural else 's'}"
    raise _Refused(
        [
            f"--out: {out} holds a different sweep ({what}; it was made from "
            f"{record.get('sweep_file', '?')}, see {out / 'sweep.toml'}); give another --out, or "
            "remove the folder to start over"
        ]
    )


def _finished_row(out: Path, plan: SweepPlan, index: int) -> str | None:
    """The summary row of run `index` when its folder is complete and is this run's, else None."""
    folder = out / "runs" / plan.run_id(index)
    try:
        if not is_complete(folder, RUN_FILES):
            return None
        lines = (folder / "summary.csv").read_text(encoding="utf-8").split("\n")
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if len(lines) != 3 or lines[2] != "" or lines[0] != ",".join(plan.columns):
        return None
    if not isinstance(summary, dict):
        return None
    if summary.get("sweep") != plan.digest or summary.get("run_id") != plan.run_id(index):
        return None
    return lines[1]


def _unreplaceable(out: Path, plan: SweepPlan, todo: list[int]) -> list[str]:
    """Problems with the run folders to redo: any holding what colony did not write."""
    problems: list[str] = []
    for i in todo:
        folder = out / "runs" / plan.run_id(i)
        if os.path.lexists(folder):
            if folder.is_symlink() or not folder.is_dir():
                problems.append(f"--out: {folder} is not a folder; move it away")
            else:
                names = {*RUN_FILES, MANIFEST}
                problems += check_replaceable(
                    folder, option="--out", legacy=names, proof=False, flag=""
                )
    return problems


def _clean(out: Path) -> int:
    """Remove the hidden temporary files and folders an interrupted sweep left; how many."""
    n = 0
    for folder in (out, out / "runs"):
        if not folder.is_dir():
            continue
        for entry in folder.iterdir():
            if _hidden_temp(entry.name):
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry, ignore_errors=True)
                else:
                    entry.unlink(missing_ok=True)
                n += 1
    return n


def _lock(out: Path) -> int:
    """An exclusive lock on the folder `out`, held until this process ends (or the fd closes).

    Two sweeps writing into one folder would redo each other's runs and race on sweep.csv.
    """
    import fcntl

    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise _Refused([f"--out: another colony sweep is writing into {out}"]) from None
    return fd


def _sweep_csv(plan: SweepPlan, rows: list[str | None]) -> bytes:
    lines = [",".join(plan.columns), *(r for r in rows if r is not None)]
    return ("\n".join(lines) + "\n").encode()


# ---------------------------------------------------------------------- the command


def _positive_int(text: str, flag: str, top: int) -> tuple[int | None, str | None]:
    try:
        n = int(text)
    except ValueError:
        return None, f"{flag}: must be a whole number (got {text!r})"
    if not 1 <= n <= top:
        return None, f"{flag}: must be from 1 to {top} (got {n})"
    return n, None


def _check_flags(args: argparse.Namespace) -> tuple[list[str], int]:
    """Problems with the flags, and the number of local workers."""
    problems: list[str] = []
    workers = 1
    if args.workers is not None:
        n, problem = _positive_int(args.workers, "--workers", MAX_WORKERS)
        if problem:
            problems.append(problem)
        elif n is not None:
            workers = n
        if args.scheduler is not None:
            problems.append(
                "--workers: not used with --scheduler (the cluster's workers run the sweep); "
                "give one of them"
            )
    if args.scheduler is not None:
        local = _LOCAL.match(args.scheduler)
        if local:
            _, problem = _positive_int(local.group(1), "--scheduler local:N", MAX_WORKERS)
            if problem:
                problems.append(problem)
        else:
            m = _TCP.match(args.scheduler)
            if not m or not 1 <= int(m.group(3)) <= 65535:
                problems.append(
                    "--scheduler: must be tcp://HOST:PORT (a Dask scheduler) or local:N (a new "
                    f"LocalCluster of N workers) (got {args.scheduler!r})"
                )
    t = args.connect_timeout
    if not (math.isfinite(t) and 0 < t <= 3600):
        problems.append(f"--connect-timeout: must be from 0 to 3600 seconds (got {t})")
    return problems, workers


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``colony sweep`` arguments to `parser`."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("sweep", help="sweep TOML file")
    parser.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="output folder (the same one again resumes the sweep)",
    )
    parser.add_argument(
        "--workers",
        default=None,
        metavar="N",
        help="local processes to run on (default 1: sequentially, in this process)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster: tcp://HOST:PORT of its scheduler, or local:N to start a "
        "LocalCluster of N workers on this machine",
    )
    parser.add_argument(
        "--connect-timeout",
        type=float,
        default=10.0,
        metavar="SECONDS",
        help="give up reaching the --scheduler after this long (default 10)",
    )


def _fail(problems: list[str]) -> int:
    for line in problems:
        print(f"error: {line}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _check_runs(
    plan: SweepPlan, todo: list[int], backend: Callable[[], _Backend], budget: float = 2.0
) -> list[str]:
    """`check_points` of every run in `todo`; the problems as report lines (none: all can run).

    Checks run in this process for up to `budget` seconds, which is all a small sweep needs
    while its workers start (the fork server imports colony meanwhile); what is left goes to
    ``backend()``.
    """
    from tqdm import tqdm

    # Runs that share a terrain and seed go in one task, so that it is generated once.
    groups: dict[str, list[int]] = {}
    for i in todo:
        s = plan.scenario(i)
        groups.setdefault(json.dumps([s["terrain"], s["run"]["seed"]]), []).append(i)
    batches = [g[k : k + 32] for g in groups.values() for k in range(0, len(g), 32)]
    found = _Problems(plan, _overrides(plan), seeds=True)
    failures: list[str] = []
    with tqdm(
        total=len(todo), desc="checking", unit="run", file=sys.stderr, leave=False, delay=1.0
    ) as bar:

        def done(batch: list[int], value: Any, error: BaseException | None) -> None:
            if error is not None:
                failures.append(f"sweep: checking runs failed: {type(error).__name__}: {error}")
            else:
                for i, lines in zip(batch, value, strict=True):
                    for line in lines:
                        found.add(line, i)
            bar.update(len(batch))

        start = time.monotonic()
        k = 0
        while k < len(batches) and time.monotonic() - start < budget:
            try:
                value = check_points([plan.scenario(i) for i in batches[k]])
            except Exception as exc:  # a bug, not a bad sweep: say so, run nothing
                done(batches[k], None, exc)
            else:
                done(batches[k], value, None)
            k += 1
        if k < len(batches):
            items = ((b, [plan.scenario(i) for i in b]) for b in batches[k:])
            _drive(backend(), check_points, items, done)
    return failures[:1] + found.lines(len(todo), "runs")


def _overrides(plan: SweepPlan) -> dict[str, Any]:
    # The sweep file's own tables, for naming where a problem's field was set.
    try:
        data = tomllib.loads(plan.text.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        return {}
    data.pop("sweep", None)
    return data


def sweep_command(args: argparse.Namespace) -> int:
    """Run ``colony sweep``; returns the exit status (0, 1 if runs failed, 2 for bad input)."""
    problems, workers = _check_flags(args)
    plan: SweepPlan | None = None
    try:
        plan = load_sweep(args.sweep)
    except ScenarioError as exc:
        problems += exc.problems
    if problems or plan is None:
        return _fail(problems)
    out: Path = args.out
    problems = check_can_make(out, option="--out")
    if problems:
        return _fail(problems)
    try:
        resuming = _inspect_out(out, plan)
    except _Refused as exc:
        return _fail(exc.problems)
    rows: list[str | None] = [None] * plan.n_runs
    if resuming:
        for i in range(plan.n_runs):
            rows[i] = _finished_row(out, plan, i)
    todo = [i for i, r in enumerate(rows) if r is None]
    if resuming:
        problems = _unreplaceable(out, plan, todo)
        if problems:
            return _fail(problems)

    backend: _Backend | None = None
    status = EXIT_FAILED
    local = args.scheduler is not None and _LOCAL.match(args.scheduler) is not None

    def start_backend() -> _Backend:
        nonlocal backend
        if backend is None:
            if args.scheduler is not None:
                backend = _connect(args.scheduler, args.connect_timeout)
            elif workers > 1 and len(todo) > 1:
                backend = _Processes(min(workers, len(todo)))
            else:
                backend = _Backend()
        return backend

    try:
        if todo:
            if args.scheduler is not None and not local:
                start_backend()  # an unreachable scheduler is refused before anything else
            elif local or (workers > 1 and len(todo) > 1):
                _forkserver(dask=local)  # the workers' imports start now, beside the checks
            bad = _check_runs(plan, todo, start_backend)
            if bad:
                return _fail(bad)
            start_backend()
        status = _sweep(plan, out, rows, backend)
        return status
    except (ScenarioError, _Refused) as exc:
        return _fail(exc.problems)
    except OSError as exc:
        print(f"error: --out: cannot write into {out}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        if backend is not None:
            # Only a sweep that ended normally lets its workers finish; otherwise stop them.
            backend.close(abort=status != 0)


def _sweep(plan: SweepPlan, out: Path, rows: list[str | None], backend: _Backend | None) -> int:
    """Run the runs not yet finished (rows None), writing each as it ends; the exit status."""
    from tqdm import tqdm

    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        # Under the lock, look again: another sweep may have finished runs in the meantime.
        resumed = _inspect_out(out, plan)
        for i in range(plan.n_runs):
            rows[i] = _finished_row(out, plan, i) if resumed else None
        _clean(out)
        if not resumed:
            write_bytes(out / "sweep.toml", plan.text)
            record = json.dumps(json_safe(plan.record()), indent=1, sort_keys=True) + "\n"
            write_bytes(out / "sweep.json", record.encode())
        todo = [i for i, r in enumerate(rows) if r is None]
        before = plan.n_runs - len(todo)
        if resumed:
            print(f"resuming {out}: {before} of {plan.n_runs} runs finished before")
        failed: list[int] = []
        written_at, write_cost = time.monotonic(), 0.0

        def flush() -> None:
            nonlocal written_at, write_cost
            t = time.monotonic()
            write_bytes(out / "sweep.csv", _sweep_csv(plan, rows))
            written_at = time.monotonic()
            write_cost = written_at - t

        with tqdm(
            total=plan.n_runs,
            initial=before,
            desc=plan.path.stem,
            unit="run",
            file=sys.stderr,
            mininterval=0.2,
        ) as bar:

            def done(index: int, files: Any, error: BaseException | None) -> None:
                if error is not None:
                    failed.append(index)
                    bar.write(
                        f"error: run {plan.run_id(index)} ({plan.describe(index)}) failed: "
                        f"{type(error).__name__}: {error}",
                        file=sys.stderr,
                    )
                    return
                write_folder(out / "runs" / plan.run_id(index), files, command="sweep run")
                rows[index] = files["summary.csv"].decode().split("\n")[1]
                bar.update()
                # Rewriting sweep.csv costs its size: often for small sweeps, rarely for big.
                if time.monotonic() - written_at >= max(1.0, 20 * write_cost):
                    flush()

            try:
                if todo and backend is not None:
                    items = ((i, plan.spec(i)) for i in todo)
                    # Looked up here, not bound earlier, so that tests can count the runs.
                    _drive(backend, run_point, items, done)
            except _BackendLost as exc:
                flush()
                bar.close()
                print(
                    f"error: {exc}; {sum(r is not None for r in rows)} of {plan.n_runs} runs are "
                    f"in {out}; run the same command again to resume",
                    file=sys.stderr,
                )
                return EXIT_FAILED
            except KeyboardInterrupt:
                flush()
                n = sum(r is not None for r in rows)
                bar.close()
                print(
                    f"colony sweep: interrupted; {n} of {plan.n_runs} runs are in {out}; run the "
                    "same command again to resume",
                    file=sys.stderr,
                )
                return EXIT_INTERRUPTED
        flush()
    finally:
        os.close(lock)
    ran = len(todo) - len(failed)
    where = f" {backend.label}" if backend is not None and todo else ""
    print(
        f"wrote {out / 'sweep.csv'}: {plan.n_runs} runs, {before} finished before, {ran} run "
        f"now{where}, {len(failed)} failed; {time.perf_counter() - start:.1f} s"
    )
    if failed:
        print(
            f"error: {len(failed)} runs failed; run the same command again to retry them",
            file=sys.stderr,
        )
        return EXIT_FAILED
    return 0
