"""The terrain package's one exception type (its own module, so that every module can raise it)."""

from __future__ import annotations

__all__ = ["TerrainError"]


class TerrainError(ValueError):
    """A terrain that cannot be built as asked (bad polygons, bad GeoJSON)."""
