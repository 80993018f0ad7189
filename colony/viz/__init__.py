"""Pictures of terrains and colonies (matplotlib)."""

from colony.viz.draw import draw_construction, draw_terrain, figure_bytes, terrain_figure

__all__ = ["draw_construction", "draw_terrain", "figure_bytes", "terrain_figure"]
