"""colony: an agent-based model of a foraging community of explorers that learn unknown terrain.

The public API, curated; everything else lives in the parts (`colony.terrain`,
`colony.explorer`, `colony.community`, `colony.viz`). Names are imported on first use, so that
``colony`` commands and sweep workers that need only a part do not pay for all of them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

_WHERE = {
    "ColonyModel": "colony.community",
    "Explorer": "colony.explorer",
    "TerrainMemory": "colony.explorer",
    "Scenario": "colony.scenario",
    "load_scenario": "colony.scenario",
    "Terrain": "colony.terrain",
    "TerrainParams": "colony.terrain",
    "generate_terrain": "colony.terrain",
}


def __getattr__(name: str) -> Any:
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'colony' has no attribute {name!r}")
    value = getattr(importlib.import_module(where), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
