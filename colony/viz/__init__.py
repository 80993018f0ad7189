"""Pictures of terrains and colonies (matplotlib), and the animation of a run (Pillow).

`colony.viz.draw` holds the drawings (the paper's figures 1-3, 10, 14, 16 and 17, and the
colony's map, `model_figure`); `colony.viz.animate` the `GifRecorder` of ``colony run --gif``.
"""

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
