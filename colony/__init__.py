"""colony: an agent-based model of a foraging community of explorers that learn unknown terrain.

The public API, curated; everything else lives in the parts (`colony.terrain`, ...).
"""

from colony.terrain import Terrain, TerrainParams, generate_terrain

__all__ = ["Terrain", "TerrainParams", "generate_terrain"]
__version__ = "0.1.0"
