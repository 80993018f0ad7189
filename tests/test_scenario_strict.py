"""Strict values (issue 21, item 6): every numeric field of the scenario schema refuses booleans,
infinities, NaN and values out of its range, with a problem naming the field.

The cases are built from the schema itself (every table of `Scenario`, every field whose type
holds a number, its bounds read from the field's metadata), so a field added later is covered
without touching this file.
"""

from __future__ import annotations

import math
import types
import typing

import annotated_types
import pytest
from pydantic import BaseModel

from colony.cli import main
from colony.scenario import Scenario, ScenarioError, parse_scenario


def _number_kinds(annotation: object) -> tuple[set[type], bool]:
    """The number types (int, float) an annotation holds, and whether it is a pair of them."""
    kinds: set[type] = set()
    pair = False
    stack = [annotation]
    while stack:
        a = stack.pop()
        origin = typing.get_origin(a)
        if origin is typing.Annotated:
            stack.append(typing.get_args(a)[0])
        elif origin in (typing.Union, types.UnionType):
            stack.extend(typing.get_args(a))
        elif origin in (tuple, list):
            pair = pair or origin is tuple
            stack.extend(arg for arg in typing.get_args(a) if arg is not Ellipsis)
        elif a in (int, float):
            kinds.add(a)
    return kinds, pair


def _numeric_fields() -> list[tuple[str, str, BaseModel]]:
    out = []
    for table, info in Scenario.model_fields.items():
        model = info.annotation
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            continue
        for name, field in model.model_fields.items():
            if _number_kinds(field.annotation)[0]:
                out.append((table, name, field))
    return out


FIELDS = _numeric_fields()
IDS = [f"{t}.{n}" for t, n, _ in FIELDS]


def _bounds(field) -> tuple[float | None, float | None, bool, bool]:
    """(low, high, low_inclusive, high_inclusive) from the field's annotated_types metadata."""
    low = high = None
    low_in = high_in = True
    for m in field.metadata:
        if isinstance(m, annotated_types.Ge):
            low, low_in = m.ge, True
        elif isinstance(m, annotated_types.Gt):
            low, low_in = m.gt, False
        elif isinstance(m, annotated_types.Le):
            high, high_in = m.le, True
        elif isinstance(m, annotated_types.Lt):
            high, high_in = m.lt, False
    return low, high, low_in, high_in


def _refused(table: str, name: str, value: object, expect_prefix: str | None = None) -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario({table: {name: value}})
    prefix = expect_prefix or f"{table}.{name}"
    hits = [p for p in info.value.problems if p.startswith(prefix)]
    assert hits, info.value.problems
    return hits[0]


def _wrap(field, value: object) -> object:
    """The value as the field takes it: a pair for a point, a list of pairs for positions."""
    if not _number_kinds(field.annotation)[1]:
        return value
    origin_list = "list[" in str(field.annotation)
    return [[value, 1.0]] if origin_list else [value, 1.0]


def test_the_schema_has_numeric_fields_to_check():
    names = set(IDS)
    assert {"colony.foragers", "terrain.min_gap", "run.seed", "colony.nest"} <= names
    assert len(FIELDS) >= 25


@pytest.mark.parametrize(("table", "name", "field"), FIELDS, ids=IDS)
@pytest.mark.parametrize("value", [True, False])
def test_a_boolean_is_not_a_number(table, name, field, value):
    problem = _refused(table, name, _wrap(field, value))
    assert "number" in problem or "integer" in problem


@pytest.mark.parametrize(("table", "name", "field"), FIELDS, ids=IDS)
@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_infinity_and_nan_are_refused(table, name, field, value):
    _refused(table, name, _wrap(field, value))


@pytest.mark.parametrize(("table", "name", "field"), FIELDS, ids=IDS)
def test_a_string_is_not_a_number(table, name, field):
    _refused(table, name, _wrap(field, "3"))


POINTS = ("colony.nest", "food.positions")  # bounded by the terrain: see the test below
RANGED = [f for f, i in zip(FIELDS, IDS, strict=True) if i not in POINTS]


@pytest.mark.parametrize(("table", "name", "field"), RANGED, ids=[f"{t}.{n}" for t, n, _ in RANGED])
def test_out_of_range_values_are_refused(table, name, field):
    low, high, low_in, high_in = _bounds(field)
    # Every number has both bounds: an unbounded one is how `min_gap = 1e300` got through.
    assert low is not None and high is not None
    kinds, _ = _number_kinds(field.annotation)
    step = 1 if kinds == {int} else 1e-9 * max(1.0, abs(high))
    for value in (low - step if low_in else low, high + step if high_in else high):
        _refused(table, name, value)


@pytest.mark.parametrize("point", [[-1.0, 5.0], [5.0, 1e9]])
def test_points_outside_the_terrain_are_refused(point):
    _refused("colony", "nest", point)
    _refused("food", "positions", [point], expect_prefix="food.positions[0]")


def test_integers_are_accepted_where_a_float_is_meant():
    scenario = parse_scenario({"terrain": {"width": 500, "height": 400}, "colony": {"speed": 3}})
    assert scenario.terrain.width == 500.0 and isinstance(scenario.terrain.width, float)
    assert scenario.colony.speed == 3.0


def test_foragers_true_is_refused_not_read_as_one():
    problem = _refused("colony", "foragers", True)
    assert "integer" in problem


def test_seed_option_has_the_scenario_range(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("[run]\nseed = 1\nsteps = 2\n[terrain]\ncircles = 0\n")
    for bad in (str(2**63), "-1"):
        assert main(["terrain", str(path), "--seed", bad, "--png", str(tmp_path / "t.png")]) == 2
        err = capsys.readouterr().err
        assert "--seed" in err and "Traceback" not in err
    assert not (tmp_path / "t.png").exists()
    ok = main(["terrain", str(path), "--seed", str(2**63 - 1), "--png", str(tmp_path / "t.png")])
    assert ok == 0
