"""The explorer: its memory of the terrain (the paper's POT), links, path manager, decisions."""

from colony.explorer.explorer import Event, Explorer, ExplorerStatus, Frontier
from colony.explorer.links import LinkGraph, LinkState, link_graph
from colony.explorer.memory import (
    Chain,
    CutNode,
    EdgeState,
    MemorySnapshot,
    SegmentCoverage,
    TerrainMemory,
)
from colony.explorer.planner import KnownParts, PathManager, Plan

__all__ = [
    "Chain",
    "CutNode",
    "EdgeState",
    "Event",
    "Explorer",
    "ExplorerStatus",
    "Frontier",
    "KnownParts",
    "LinkGraph",
    "LinkState",
    "MemorySnapshot",
    "PathManager",
    "Plan",
    "SegmentCoverage",
    "TerrainMemory",
    "link_graph",
]
