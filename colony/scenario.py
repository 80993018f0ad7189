"""Scenario files: TOML in, validated settings out, with errors that name the field.

A scenario is a TOML file of tables. Every table is a pydantic model that forbids unknown keys, so
a misspelt key is an error, not a silent default. `load_scenario` collects every problem of a file
and raises one `ScenarioError` carrying one line per problem, each starting with the dotted name of
the field (``terrain.min_diameter: ...``); the CLI prints them and exits with status 2.

Tables: ``[terrain]`` (`TerrainParams`), ``[colony]`` (`ColonySettings`), ``[food]``
(`FoodSettings`), ``[run]`` (`RunSettings`). Rules that need only the file are checked on load
(ranges, choices, view radius above speed, nest and patch positions inside the rectangle); rules
that need the terrain (nest not inside an obstacle, patches placeable and reachable from the nest)
are checked by `check_scenario`, which generates the terrain and sets up the colony's world
exactly as the model will.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator

from colony.limits import estimate_problems
from colony.terrain.params import Count, Finite, TerrainParams

__all__ = [
    "ColonySettings",
    "FoodSettings",
    "RunSettings",
    "Scenario",
    "ScenarioError",
    "check_scenario",
    "load_scenario",
    "override",
    "parse_scenario",
]

StrategyName = Literal["explorer", "random", "bug2", "omniscient"]
SharingMode = Literal["none", "patches", "maps"]
ReplanMode = Literal["eager", "lazy"]
PlacementMode = Literal["random", "clustered"]

#: Largest run seed (numpy takes any non-negative int; the bound keeps it a signed 64-bit int).
MAX_SEED = 2**63 - 1
#: Most foragers: 20,000 build in about 2 minutes and step in about 6 s (measured 5 ms and
#: 0.3 ms per forager); 100,000 took 8 GB and never reached step 5.
MAX_FORAGERS = 20_000


class ScenarioError(ValueError):
    """A scenario that cannot be used; `problems` holds one message per problem.

    Attributes:
        problems: Messages of the form ``"field.path: what is wrong"``.
    """

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class RunSettings(BaseModel):
    """The ``[run]`` table.

    Attributes:
        seed: Seed of the run's random generator; the same seed gives the same bytes out.
        steps: Most model steps of a run.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    seed: Count = Field(0, ge=0, le=MAX_SEED)
    steps: Count = Field(1000, ge=1, le=10_000_000)


class ColonySettings(BaseModel):
    """The ``[colony]`` table.

    Attributes:
        foragers: Number of foragers.
        speed: Longest step of a forager.
        view_radius: Radius of its view; must be above ``speed``.
        strategy: How foragers navigate: ``explorer``, ``random``, ``bug2`` or ``omniscient``.
        sharing: What foragers share at the nest: ``none``, ``patches`` or ``maps``.
        capacity: Food units carried per trip.
        replan: The explorer's replanning setting: ``eager`` or ``lazy``.
        nest: ``[x, y]`` of the nest, or absent for a free point near the centre.
        nest_radius: Foragers this close to the nest share at it (default: the view radius).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    foragers: Count = Field(10, ge=1, le=MAX_FORAGERS)
    speed: Finite = Field(2.0, gt=0, le=1e6)
    view_radius: Finite = Field(30.0, gt=0, le=1e7)
    strategy: StrategyName = "explorer"
    sharing: SharingMode = "none"
    capacity: Count = Field(1, ge=1, le=1_000_000)
    replan: ReplanMode = "eager"
    nest: tuple[Finite, Finite] | None = None
    nest_radius: Finite | None = Field(None, ge=0.0, le=1e7)

    @field_validator("view_radius")
    @classmethod
    def _view_above_speed(cls, value: float, info: ValidationInfo) -> float:
        speed = info.data.get("speed")
        if speed is not None and not value > speed:
            raise ValueError(f"must be above speed ({speed})")
        return value


class FoodSettings(BaseModel):
    """The ``[food]`` table.

    Attributes:
        patches: Number of patches (drawn in free space reachable from the nest).
        quantity: Initial food units per patch.
        placement: ``random`` (uniform) or ``clustered`` (around a few centres).
        regrowth: Units per step each patch regrows, up to its initial quantity.
        positions: ``[[x, y], ...]`` explicit patch points instead of drawn ones.
        min_distance: Least distance of a drawn patch from the nest (default: the larger of
            twice the view radius and a tenth of the terrain's shorter side).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    patches: Count = Field(5, ge=0, le=10_000)
    quantity: Count = Field(20, ge=1, le=1_000_000_000)
    placement: PlacementMode = "random"
    regrowth: Finite = Field(0.0, ge=0.0, le=1e6)
    positions: list[tuple[Finite, Finite]] | None = Field(None, max_length=10_000)
    min_distance: Finite | None = Field(None, ge=0.0, le=1e7)


class Scenario(BaseModel):
    """A whole scenario file.

    Attributes:
        name: Name used for the default output folder (the file's stem unless given).
        terrain: Generator parameters (`TerrainParams`).
        colony: The foragers (`ColonySettings`).
        food: The food patches (`FoodSettings`).
        run: Run settings.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field("scenario", min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.-]+$")
    terrain: TerrainParams = TerrainParams()
    colony: ColonySettings = ColonySettings()
    food: FoodSettings = FoodSettings()
    run: RunSettings = RunSettings()


def _field_name(loc: tuple[Any, ...]) -> str:
    return ".".join(str(part) for part in loc) or "scenario"


def _messages(exc: ValidationError) -> list[str]:
    problems = []
    for err in exc.errors():
        where = _field_name(err["loc"])
        if err["type"] == "extra_forbidden":
            problems.append(f"{where}: unknown key")
            continue
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] not in ("missing",) and "input" in err:
            given = err["input"]
            if not isinstance(given, dict | list):
                msg = f"{msg} (got {given!r})"
        problems.append(f"{where}: {msg}")
    return problems


def parse_scenario(
    data: dict[str, Any], *, name: str = "scenario", base: str | Path | None = None
) -> Scenario:
    """Validate an already-parsed scenario mapping.

    Args:
        data: The TOML tables as a dict.
        name: Default name when the mapping has no ``name`` key.
        base: The folder a relative ``terrain.file`` is relative to (the scenario file's).

    Raises:
        ScenarioError: with one message per problem.
    """
    if not data:
        raise ScenarioError(["scenario: the file is empty; it needs at least a [run] table"])
    try:
        scenario = Scenario.model_validate({"name": name, **_resolve_file(data, base)})
    except ValidationError as exc:
        raise ScenarioError(_messages(exc)) from None
    scenario, problems = _with_terrain_file(scenario)
    if problems:
        raise ScenarioError(problems)
    problems = _cross_checks(scenario) or estimate_problems(scenario)
    if problems:
        raise ScenarioError(problems)
    return scenario


def override(scenario: Scenario, field: str, value: Any, *, option: str | None = None) -> Scenario:
    """The scenario with one field set, validated as a file is (ranges, types, cross checks).

    Args:
        scenario: A validated scenario.
        field: The field's dotted name, ``table.key`` (``run.seed``).
        value: Its new value.
        option: The command-line option that gave the value (``--seed``); problems with the
            field are then reported under that name.

    Raises:
        ScenarioError: with one message per problem.
    """
    table, key = field.split(".")
    data = scenario.model_dump(exclude_unset=True)
    data[table] = {**data.get(table, {}), key: value}
    try:
        return parse_scenario(data, name=scenario.name)
    except ScenarioError as exc:
        if option is None:
            raise
        problems = [
            option + p[len(field) :] if p.startswith(field + ":") else p for p in exc.problems
        ]
        raise ScenarioError(problems) from None


def _resolve_file(data: dict[str, Any], base: str | Path | None) -> dict[str, Any]:
    """The mapping with a relative ``terrain.file`` made absolute against ``base``."""
    table = data.get("terrain")
    if base is None or not isinstance(table, dict):
        return data
    file = table.get("file")
    if not isinstance(file, str) or not file:
        return data
    return {**data, "terrain": {**table, "file": str((Path(base) / file).resolve())}}


def _with_terrain_file(scenario: Scenario) -> tuple[Scenario, list[str]]:
    """A scenario whose terrain is a file: the file checked, its size taken (issue 17.10)."""
    params = scenario.terrain
    if params.file is None:
        return scenario, []
    from colony.terrain import Terrain, TerrainError

    try:
        terrain = Terrain.from_geojson_file(params.file)
    except TerrainError as exc:
        return scenario, [f"terrain.file: {params.file}: {str(exc).removeprefix('geojson: ')}"]
    given = params.model_fields_set - {"file", "width", "height"}
    problems = [
        f"terrain.{key}: not used with terrain.file (the terrain comes from the file)"
        for key in TerrainParams.model_fields
        if key in given
    ]
    for key, value in (("width", terrain.width), ("height", terrain.height)):
        if key in params.model_fields_set and getattr(params, key) != value:
            problems.append(
                f"terrain.{key}: the file's terrain has {key} {value:g} (got "
                f"{getattr(params, key):g}); leave it out"
            )
    params = params.model_copy(update={"width": terrain.width, "height": terrain.height})
    return scenario.model_copy(update={"terrain": params}), problems


def _cross_checks(scenario: Scenario) -> list[str]:
    """Rules across tables that need no terrain: positions inside the rectangle, counts agree."""
    width, height = scenario.terrain.width, scenario.terrain.height
    problems = []

    def inside(p: tuple[float, float]) -> bool:
        return 0.0 <= p[0] <= width and 0.0 <= p[1] <= height

    nest = scenario.colony.nest
    if nest is not None and not inside(nest):
        problems.append(
            f"colony.nest: outside the terrain [0, {width:g}] x [0, {height:g}] (got {list(nest)})"
        )
    food = scenario.food
    if food.positions is not None:
        for i, p in enumerate(food.positions):
            if not inside(p):
                problems.append(
                    f"food.positions[{i}]: outside the terrain [0, {width:g}] x [0, {height:g}] "
                    f"(got {list(p)})"
                )
        if "patches" in food.model_fields_set and food.patches != len(food.positions):
            problems.append(
                f"food.patches: must equal the number of food.positions ({len(food.positions)}), "
                f"got {food.patches}"
            )
    return problems


def check_scenario(scenario: Scenario) -> list[str]:
    """Generate the scenario's terrain and check what needs it; one message per problem.

    Checks that the nest is not inside an obstacle (``colony.nest``; an automatic nest must be
    found), and that the food patches can be placed in free space reachable from the nest
    (``food.patches``) or, when given, that each position is free and reachable
    (``food.positions[i]``). The world is set up exactly as `ColonyModel` will set it up (same
    terrain, same generator draws).

    Returns:
        The problems (empty when the scenario can run).
    """
    import numpy as np

    from colony.community.food import FoodPlacementError
    from colony.community.model import ColonySetupError, make_terrain, setup_world

    terrain = make_terrain(scenario.terrain, scenario.run.seed)
    colony, food = scenario.colony, scenario.food
    try:
        setup_world(
            terrain,
            rng=np.random.default_rng(scenario.run.seed),
            nest=colony.nest,
            speed=colony.speed,
            view_radius=colony.view_radius,
            food_patches=food.patches,
            food_placement=food.placement,
            food_positions=food.positions,
            food_min_distance=food.min_distance,
        )
    except (ColonySetupError, FoodPlacementError) as exc:
        return list(exc.problems)
    return []


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Args:
        path: A TOML file.

    Returns:
        The validated `Scenario`; its name defaults to the file's stem.

    Raises:
        ScenarioError: for a missing or unreadable file, a TOML syntax error, or invalid values
            (one message per problem, each naming its field).
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError([f"scenario: file not found: {path}"]) from None
    except OSError as exc:
        raise ScenarioError([f"scenario: cannot read {path}: {exc.strerror}"]) from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ScenarioError([f"scenario: {path} is not UTF-8 text"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"scenario: TOML syntax error in {path}: {exc}"]) from None
    stem = "".join(c if c.isalnum() or c in "_.-" else "_" for c in path.stem) or "scenario"
    return parse_scenario(data, name=stem, base=path.parent)
