"""Parameters of the procedural terrain generator (paper, section 1: PGT)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import (
    AllowInfNan,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    ValidationInfo,
    field_validator,
    model_serializer,
)

__all__ = ["MAX_CIRCLES", "MAX_LENGTH", "Count", "Finite", "TerrainParams"]

#: A number where a float is meant: an int or a float, never a bool or a string, never inf or NaN.
Finite = Annotated[float, Strict(), AllowInfNan(False)]
#: A whole number: an int, never a bool (``foragers = true`` is not 1) or a float.
Count = Annotated[int, Strict()]

#: Upper bound of every length: the largest terrain side.
MAX_LENGTH = 1e7
#: Most circles: placing them costs about circles^2 x tries gap tests (1,000 circles: 6 s on this
#: machine, under load), so 5,000 take minutes; 100,000 never finished.
MAX_CIRCLES = 5000


class TerrainParams(BaseModel):
    """Every parameter of the paper's procedural terrain generator.

    Lengths are in terrain units. The paper's abbreviations are given where it names one.
    The defaults give a medium terrain of a few dozen obstacles on 1000 x 1000.

    Attributes:
        file: A terrain GeoJSON file to use instead of generating one (see
            `colony.terrain.geojson`); then no generator parameter may be given, and width and
            height are the file's. In a scenario file it is relative to the scenario.
        width: Terrain width.
        height: Terrain height.
        circles: Target number of circles; generation stops when it is reached.
        min_diameter: Smallest circle diameter.
        max_diameter: Largest circle diameter (diameters are uniform in between).
        link_probability: Probability that a new circle attaches to the previous one, making a
            chain (the paper's "verovatnoća povezivanja").
        min_gap: MINR, the least gap (centre distance minus both radii) between a circle and
            every circle outside its chain.
        penetration: PK, how deep a chained circle enters the circle it attaches to.
        chain_gap: MINRL, the least gap between a chained circle and the members of its own
            chain other than the one it attaches to; small lets chains curl, large keeps them
            straight.
        max_chain_length: Most circles in one chain.
        placement_tries: Positions drawn for one circle before it counts as one failure.
        max_failures: Failures after which the terrain counts as full and generation stops.
        points_per_diameter: OBT, random points drawn per unit of a circle's diameter.
        min_point_distance: MRT, the least distance between two kept points of one circle (and,
            after the cleanup, of one chain).
        hull_k: k of the k-nearest-neighbours concave hull; larger gives simpler polygons.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    file: str | None = Field(None, min_length=1, max_length=4096)
    width: Finite = Field(1000.0, gt=0, le=MAX_LENGTH)
    height: Finite = Field(1000.0, gt=0, le=MAX_LENGTH)
    circles: Count = Field(60, ge=0, le=MAX_CIRCLES)
    min_diameter: Finite = Field(40.0, gt=0, le=MAX_LENGTH)
    max_diameter: Finite = Field(120.0, gt=0, le=MAX_LENGTH)
    link_probability: Finite = Field(0.5, ge=0.0, le=1.0)
    min_gap: Finite = Field(20.0, ge=0.0, le=MAX_LENGTH)
    penetration: Finite = Field(15.0, ge=0.0, le=MAX_LENGTH)
    chain_gap: Finite = Field(5.0, ge=0.0, le=MAX_LENGTH)
    max_chain_length: Count = Field(8, ge=1, le=100_000)
    placement_tries: Count = Field(30, ge=1, le=100_000)
    max_failures: Count = Field(200, ge=0, le=1_000_000)
    points_per_diameter: Finite = Field(0.3, gt=0, le=100.0)
    min_point_distance: Finite = Field(8.0, ge=0.0, le=MAX_LENGTH)
    hull_k: Count = Field(5, ge=3, le=1000)

    @field_validator("max_diameter")
    @classmethod
    def _max_above_min(cls, value: float, info: ValidationInfo) -> float:
        low = info.data.get("min_diameter")
        if low is not None and value < low:
            raise ValueError(f"must be at least min_diameter ({low}), got {value}")
        side = min(info.data.get("width", value), info.data.get("height", value))
        if value > side and info.data.get("file") is None:  # a file's terrain is not generated
            raise ValueError(f"must fit in the terrain (at most {side}), got {value}")
        return value

    @model_serializer(mode="wrap")
    def _no_absent_file(self, handler: Any) -> dict[str, Any]:
        # Settings without a file are written as before it existed (summary.json, sweeps).
        data = handler(self)
        if data.get("file") is None:
            data.pop("file", None)
        return data

    @field_validator("penetration")
    @classmethod
    def _penetration_below_diameter(cls, value: float, info: ValidationInfo) -> float:
        low = info.data.get("min_diameter")
        if low is not None and value >= low:
            raise ValueError(
                f"must be below min_diameter ({low}), or a chained circle could swallow the "
                f"circle it attaches to; got {value}"
            )
        return value
