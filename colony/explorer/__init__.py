"""The explorer: its memory of the terrain (the paper's POT), links, path manager, decisions."""

from colony.explorer.memory import (
    Chain,
    CutNode,
    EdgeState,
    MemorySnapshot,
    SegmentCoverage,
    TerrainMemory,
)

__all__ = [
    "Chain",
    "CutNode",
    "EdgeState",
    "MemorySnapshot",
    "SegmentCoverage",
    "TerrainMemory",
]
