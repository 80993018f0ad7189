"""Matplotlib drawings of a terrain and of how the generator built it (paper, figures 1-2)."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")  # headless: figures go to files, never to a screen

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as PolygonPatch

from colony.terrain.terrain import Terrain

__all__ = [
    "OBSTACLE_COLOR",
    "draw_construction",
    "draw_terrain",
    "figure_bytes",
    "terrain_figure",
]

OBSTACLE_COLOR = "#5b6770"
OBSTACLE_EDGE = "#2f3840"
CIRCLE_COLOR = "#d08c2a"
POINT_COLOR = "#b8322a"


def draw_terrain(ax: Axes, terrain: Terrain, *, alpha: float = 1.0) -> None:
    """Draw the obstacles as filled polygons and frame the terrain rectangle."""
    patches = [
        PolygonPatch(terrain.vertices[terrain.ring_start[i] : terrain.ring_start[i + 1]])
        for i in range(terrain.n_obstacles)
    ]
    ax.add_collection(
        PatchCollection(
            patches,
            facecolor=OBSTACLE_COLOR,
            edgecolor=OBSTACLE_EDGE,
            linewidth=0.6,
            alpha=alpha,
            zorder=2,
        )
    )
    ax.set_xlim(0, terrain.width)
    ax.set_ylim(0, terrain.height)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def draw_construction(ax: Axes, terrain: Terrain) -> None:
    """Overlay the generator's circles, chain links and points (the paper's figure 1).

    Raises:
        ValueError: if the terrain has no construction record (a hand-made terrain).
    """
    rec = terrain.construction
    if rec is None:
        raise ValueError("this terrain has no construction record (not generated)")
    circles = [Circle((x, y), r) for x, y, r in rec.circles]
    ax.add_collection(
        PatchCollection(
            circles,
            facecolor="none",
            edgecolor=CIRCLE_COLOR,
            linewidth=0.7,
            linestyle="--",
            zorder=3,
        )
    )
    child = np.flatnonzero(rec.circle_parent >= 0)
    if child.size:
        links = np.stack([rec.circles[rec.circle_parent[child], :2], rec.circles[child, :2]], 1)
        ax.add_collection(LineCollection(links, colors=CIRCLE_COLOR, linewidths=1.0, zorder=3))
    if len(rec.points):
        ax.scatter(*rec.points.T, s=4, color=POINT_COLOR, zorder=4, linewidths=0)
    if len(rec.dropped_points):
        ax.scatter(*rec.dropped_points.T, s=10, color=POINT_COLOR, marker="x", zorder=4)


def terrain_figure(
    terrain: Terrain, *, construction: bool = False, title: str | None = None, size: float = 7.0
) -> Figure:
    """A figure of the terrain, optionally with its construction."""
    aspect = terrain.height / terrain.width
    fig = Figure(figsize=(size, size * aspect), dpi=100)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96 if title is None else 0.9))
    draw_terrain(ax, terrain, alpha=0.55 if construction else 1.0)
    if construction:
        draw_construction(ax, terrain)
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def figure_bytes(fig: Figure, fmt: str = "png") -> bytes:
    """Render a figure to bytes; the same figure gives the same bytes (no timestamp)."""
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, metadata={"Software": None} if fmt == "png" else None)
    return buf.getvalue()
