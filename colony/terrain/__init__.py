"""Terrain: the shared truth (generator, obstacles, grid index, collision, visibility tables)."""

from colony.terrain.construction import Construction
from colony.terrain.generator import generate_terrain
from colony.terrain.params import TerrainParams
from colony.terrain.terrain import Terrain, TerrainError

__all__ = ["Construction", "Terrain", "TerrainError", "TerrainParams", "generate_terrain"]
