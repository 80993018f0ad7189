"""Terrain: the shared truth (generator, obstacles, grid index, collision, visibility tables)."""

from colony.terrain.construction import Construction

# generator import added below once it exists
from colony.terrain.params import TerrainParams
from colony.terrain.terrain import Terrain, TerrainError

__all__ = ["Construction", "Terrain", "TerrainError", "TerrainParams"]
