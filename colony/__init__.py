"""colony: an agent-based model of a foraging community of explorers that learn unknown terrain.

The public API, curated; everything else lives in the parts (`colony.terrain`,
`colony.explorer`, `colony.community`, `colony.viz`).
"""

from colony.community import ColonyModel
from colony.explorer import Explorer, TerrainMemory
from colony.scenario import Scenario, load_scenario
from colony.terrain import Terrain, TerrainParams, generate_terrain

__all__ = [
    "ColonyModel",
    "Explorer",
    "Scenario",
    "Terrain",
    "TerrainMemory",
    "TerrainParams",
    "generate_terrain",
    "load_scenario",
]
__version__ = "0.1.0"
