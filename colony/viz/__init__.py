"""Pictures of terrains and colonies (matplotlib), and the animation of a run (Pillow).

`colony.viz.draw` holds the drawings (the paper's figures 1-3, 10, 14, 16 and 17, and the
colony's map, `model_figure`); `colony.viz.animate` the `GifRecorder` of ``colony run --gif``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from colony.viz.animate import GifRecorder
    from colony.viz.draw import (
        FORAGER_STATE_COLORS,
        LINK_STATE_COLORS,
        OBSTACLE_COLOR,
        TILE_COLORS,
        colony_figure,
        draw_construction,
        draw_link_graph,
        draw_model,
        draw_terrain,
        draw_tiles,
        explorer_figure,
        figure_bytes,
        figure_rgba,
        model_figure,
        terrain_figure,
        tiles_figure,
    )

__all__ = [
    "FORAGER_STATE_COLORS",
    "LINK_STATE_COLORS",
    "OBSTACLE_COLOR",
    "TILE_COLORS",
    "GifRecorder",
    "colony_figure",
    "draw_construction",
    "draw_link_graph",
    "draw_model",
    "draw_terrain",
    "draw_tiles",
    "explorer_figure",
    "figure_bytes",
    "figure_rgba",
    "model_figure",
    "terrain_figure",
    "tiles_figure",
]

# Imported on first use (matplotlib and the model are heavy), so that every ``colony`` command,
# whose parser imports `colony.viz.server`, starts without them.
_WHERE = {name: "colony.viz.draw" for name in __all__}
_WHERE["GifRecorder"] = "colony.viz.animate"


def __getattr__(name: str) -> Any:
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'colony.viz' has no attribute {name!r}")
    value = getattr(importlib.import_module(where), name)
    globals()[name] = value
    return value
