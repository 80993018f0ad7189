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
    "colony_figure",
    "draw_capsules",
    "draw_colony",
    "draw_construction",
    "draw_memory",
    "draw_path",
    "draw_terrain",
    "explorer_figure",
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


NEST_COLOR = "#c0392b"
FOOD_COLOR = "#2e8b3a"
TRAIL_COLORS = (
    "#1f77b4",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
)


def draw_colony(
    ax: Axes,
    *,
    nest: tuple[float, float],
    patches: list[tuple[float, float, int, int]],
    trajectories: np.ndarray | None = None,
) -> None:
    """Overlay a colony on a terrain drawing: trails, food patches, the nest.

    Args:
        ax: Axes already holding the terrain (`draw_terrain`).
        nest: The nest point.
        patches: ``(x, y, initial, remaining)`` of each patch; the marker's area grows with the
            initial quantity, its fill with what is left (hollow when empty).
        trajectories: ``(steps + 1, foragers, 2)`` positions; one trail per forager.
    """
    if trajectories is not None and trajectories.shape[0] > 1:
        trails = np.transpose(trajectories, (1, 0, 2))
        colors = [TRAIL_COLORS[i % len(TRAIL_COLORS)] for i in range(len(trails))]
        ax.add_collection(
            LineCollection(trails, colors=colors, linewidths=0.5, alpha=0.55, zorder=3)
        )
    if patches:
        arr = np.asarray(patches, dtype=np.float64).reshape(-1, 4)
        size = 30.0 + 120.0 * arr[:, 2] / max(float(arr[:, 2].max()), 1.0)
        full = np.where(arr[:, 2] > 0, arr[:, 3] / np.maximum(arr[:, 2], 1.0), 0.0)
        faces = [(0.18, 0.55, 0.23, 0.15 + 0.85 * f) if f > 0 else "none" for f in full]
        ax.scatter(
            arr[:, 0],
            arr[:, 1],
            s=size,
            facecolors=faces,
            edgecolors=FOOD_COLOR,
            linewidths=1.2,
            zorder=4,
        )
    ax.scatter(
        [nest[0]],
        [nest[1]],
        s=160,
        marker="*",
        color=NEST_COLOR,
        edgecolors="white",
        linewidths=0.8,
        zorder=5,
    )


def colony_figure(
    terrain: Terrain,
    *,
    nest: tuple[float, float],
    patches: list[tuple[float, float, int, int]],
    trajectories: np.ndarray | None = None,
    title: str | None = None,
    size: float = 7.0,
) -> Figure:
    """A figure of a run: the terrain, the trails of the foragers, the patches and the nest."""
    aspect = terrain.height / terrain.width
    fig = Figure(figsize=(size, size * aspect), dpi=100)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96 if title is None else 0.9))
    draw_terrain(ax, terrain)
    draw_colony(ax, nest=nest, patches=patches, trajectories=trajectories)
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def figure_bytes(fig: Figure, fmt: str = "png") -> bytes:
    """Render a figure to bytes; the same figure gives the same bytes (no timestamp)."""
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, metadata={"Software": None} if fmt == "png" else None)
    return buf.getvalue()


# ---------------------------------------------------------------------- the explorer (figure 17)

MEMORY_COLOR = "#1f6fb2"
CUT_COLOR = "#d62728"
CAPSULE_COLOR = "#9ecae1"
OUT_COLOR = "#111111"
BACK_COLOR = "#2ca02c"


def draw_capsules(ax: Axes, capsules: np.ndarray, *, alpha: float = 0.25) -> None:
    """Shade the explored area: the union of capsules ``(ax, ay, bx, by, r)`` (paper, figure 9).

    Each capsule is drawn as its spine stroked with a round cap as wide as the capsule, in data
    units, so that the union is shaded evenly.
    """
    caps = np.asarray(capsules, dtype=np.float64).reshape(-1, 5)
    if len(caps) == 0:
        return
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath
    from shapely import union_all
    from shapely.geometry import LineString, Point

    shapes = [
        (Point(a, b) if (a, b) == (c, d) else LineString([(a, b), (c, d)])).buffer(r, quad_segs=8)
        for a, b, c, d, r in caps.tolist()
    ]
    area = union_all(shapes)
    for geom in getattr(area, "geoms", [area]):
        if geom.is_empty:
            continue
        rings = [geom.exterior, *geom.interiors]
        verts, codes = [], []
        for ring in rings:
            xy = np.asarray(ring.coords)
            verts.extend(xy.tolist())
            codes.extend([MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY])
        ax.add_patch(
            PathPatch(
                MplPath(verts, codes),
                facecolor=CAPSULE_COLOR,
                edgecolor="none",
                alpha=alpha,
                zorder=1,
            )
        )


def draw_memory(ax: Axes, memory) -> None:  # memory: colony.explorer.TerrainMemory
    """Draw what an explorer remembers: its node chains (explored stretches) and cut nodes."""
    terrain = memory.terrain
    segs = []
    for e in memory.known_edges().tolist():
        s = terrain.edge_segments[e]
        for lo, hi in memory.stretches(e).tolist():
            segs.append([s[0] + lo * (s[1] - s[0]), s[0] + hi * (s[1] - s[0])])
    if segs:
        ax.add_collection(LineCollection(segs, colors=MEMORY_COLOR, linewidths=2.0, zorder=4))
    verts = memory.vertex_nodes()
    if len(verts):
        ax.scatter(*terrain.vertices[verts].T, s=9, color=MEMORY_COLOR, zorder=5, linewidths=0)
    cuts = memory.cut_node_ids()
    if len(cuts):
        ax.scatter(*memory.node_positions(cuts).T, s=14, color=CUT_COLOR, zorder=6, linewidths=0)


def draw_path(ax: Axes, points, *, color: str = OUT_COLOR, label: str | None = None) -> None:
    """Draw a trajectory (a polyline of positions)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) >= 2:
        ax.plot(p[:, 0], p[:, 1], color=color, linewidth=1.2, zorder=7, label=label)


def explorer_figure(
    terrain: Terrain,
    memory,
    *,
    out_path=None,
    back_path=None,
    start=None,
    goal=None,
    title: str | None = None,
    size: float = 7.0,
) -> Figure:
    """The paper's figure 17: terrain, explored area, the explorer's chains, the way out and back.

    Args:
        terrain: The terrain.
        memory: The explorer's `TerrainMemory`.
        out_path: Positions walked to the goal.
        back_path: Positions walked home.
        start: The start point (drawn as a circle).
        goal: The goal point (drawn as a cross).
        title: Optional title.
        size: Figure width in inches.
    """
    aspect = terrain.height / terrain.width
    fig = Figure(figsize=(size, size * aspect), dpi=100)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96 if title is None else 0.9))
    draw_terrain(ax, terrain, alpha=0.45)
    draw_capsules(ax, memory.all_capsules())
    draw_memory(ax, memory)
    if out_path is not None:
        draw_path(ax, out_path, color=OUT_COLOR, label="way out")
    if back_path is not None:
        draw_path(ax, back_path, color=BACK_COLOR, label="way back")
    if start is not None:
        ax.scatter([start[0]], [start[1]], s=40, facecolor="white", edgecolor="black", zorder=8)
    if goal is not None:
        ax.scatter([goal[0]], [goal[1]], s=50, marker="x", color="black", zorder=8)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return fig
