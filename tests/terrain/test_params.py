"""TerrainParams validation names the offending field (paper, section 1: PGT parameters)."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from colony.terrain.params import TerrainParams


def _error_fields(**kwargs: object) -> list[tuple]:
    with pytest.raises(ValidationError) as info:
        TerrainParams(**kwargs)
    return [err["loc"] for err in info.value.errors()]


def test_defaults_are_valid() -> None:
    params = TerrainParams()
    assert params.min_diameter <= params.max_diameter <= min(params.width, params.height)
    assert params.penetration < params.min_diameter
    assert params.hull_k >= 3


def test_min_diameter_above_max_diameter_is_rejected_on_max_diameter() -> None:
    with pytest.raises(ValidationError) as info:
        TerrainParams(min_diameter=100.0, max_diameter=50.0)
    errors = info.value.errors()
    assert [e["loc"] for e in errors] == [("max_diameter",)]
    assert "min_diameter" in errors[0]["msg"]


def test_max_diameter_larger_than_terrain_is_rejected() -> None:
    assert _error_fields(width=100.0, height=80.0, min_diameter=10.0, max_diameter=90.0) == [
        ("max_diameter",)
    ]


@pytest.mark.parametrize("value", [1.5, -0.1])
def test_link_probability_outside_unit_interval(value: float) -> None:
    assert _error_fields(link_probability=value) == [("link_probability",)]


@pytest.mark.parametrize("value", [0.0, 1.0])
def test_link_probability_bounds_are_allowed(value: float) -> None:
    assert TerrainParams(link_probability=value).link_probability == value


def test_hull_k_below_three() -> None:
    assert _error_fields(hull_k=2) == [("hull_k",)]
    assert TerrainParams(hull_k=3).hull_k == 3


@pytest.mark.parametrize(
    "field", ["width", "height", "min_diameter", "max_diameter", "points_per_diameter"]
)
@pytest.mark.parametrize("value", [0.0, -5.0])
def test_non_positive_sizes(field: str, value: float) -> None:
    assert _error_fields(**{field: value}) == [(field,)]


def test_penetration_must_stay_below_min_diameter() -> None:
    assert _error_fields(min_diameter=20.0, penetration=20.0) == [("penetration",)]


def test_unknown_key_is_rejected() -> None:
    with pytest.raises(ValidationError) as info:
        TerrainParams(circle_count=10)
    (error,) = info.value.errors()
    assert error["loc"] == ("circle_count",)
    assert error["type"] == "extra_forbidden"


def test_wrong_type_is_rejected() -> None:
    with pytest.raises(ValidationError) as info:
        TerrainParams(circles="abc")
    (error,) = info.value.errors()
    assert error["loc"] == ("circles",)
    assert error["type"] == "int_type"  # strict: a string is never read as a number


def test_params_are_frozen() -> None:
    params = TerrainParams()
    with pytest.raises(ValidationError):
        params.circles = 3  # type: ignore[misc]
