"""Scenario files: TOML in, validated settings out, with errors that name the field.

A scenario is a TOML file of tables. Every table is a pydantic model that forbids unknown keys, so
a misspelt key is an error, not a silent default. `load_scenario` collects every problem of a file
and raises one `ScenarioError` carrying one line per problem, each starting with the dotted name of
the field (``terrain.min_diameter: ...``); the CLI prints them and exits with status 2.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from colony.terrain.params import TerrainParams

__all__ = ["RunSettings", "Scenario", "ScenarioError", "load_scenario", "parse_scenario"]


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

    seed: int = Field(0, ge=0, le=2**63 - 1)
    steps: int = Field(1000, ge=1, le=10_000_000)


class Scenario(BaseModel):
    """A whole scenario file.

    Attributes:
        name: Name used for the default output folder (the file's stem unless given).
        terrain: Generator parameters (`TerrainParams`).
        run: Run settings.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field("scenario", min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.-]+$")
    terrain: TerrainParams = TerrainParams()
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


def parse_scenario(data: dict[str, Any], *, name: str = "scenario") -> Scenario:
    """Validate an already-parsed scenario mapping.

    Args:
        data: The TOML tables as a dict.
        name: Default name when the mapping has no ``name`` key.

    Raises:
        ScenarioError: with one message per problem.
    """
    if not data:
        raise ScenarioError(["scenario: the file is empty; it needs at least a [run] table"])
    try:
        return Scenario.model_validate({"name": name, **data})
    except ValidationError as exc:
        raise ScenarioError(_messages(exc)) from None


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
    return parse_scenario(data, name=stem)
