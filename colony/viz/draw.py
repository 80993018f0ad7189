"""Matplotlib drawings of terrains, colonies and one explorer's memory.

What is drawn, and after which figure of the paper (*Istraživanje nepoznatog terena*):

- the terrain's obstacles, and how the generator built them (figures 1-2): `draw_terrain`,
  `draw_construction`, `terrain_figure`;
- the uniform grid (MBP) with its tile types, crossed, filled and free (figure 3): `draw_tiles`,
  `tiles_figure`;
- a colony: nest, food patches sized by the food left, foragers coloured by their
  `ForagerState`, with trails: `draw_colony` (from plain data), `draw_model` and `model_figure`
  (from a live `ColonyModel`);
- one explorer's memory: the explored area as capsules and the path of turning points
  (figures 9-10), the chains of memory nodes along the known stretches of edges with the cut
  nodes (figures 7-8), the link graph with its link states (figure 14), the planned path with its
  assumed last stretch (figures 14 and 16), the way out and back (figure 17): `draw_capsules`,
  `draw_memory`, `draw_link_graph`, `draw_route`, `draw_forager`, `explorer_figure`, and
  ``model_figure(model, forager=id)``.

Drawing never changes what it draws: the link graph is shown as of its last update (nothing here
calls `LinkGraph.update` or `LinkGraph.graph`, which would do work the simulation has not done
yet), so a run recorded with figures takes the same steps as one without.

All figures are `matplotlib.figure.Figure` objects made without pyplot, so none is kept alive by
a global registry; `figure_bytes` renders one to bytes (the same bytes for the same figure).
"""

from __future__ import annotations

import io
import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, NamedTuple

import matplotlib

matplotlib.use("Agg")  # headless: figures go to files, never to a screen

import matplotlib.colors as mcolors
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PatchCollection, PathCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as PolygonPatch

from colony.community.agents import ForagerState
from colony.explorer.links import LinkState
from colony.terrain.grid import GridIndex, TileType
from colony.terrain.terrain import Terrain

if TYPE_CHECKING:
    from colony.community.agents import Forager
    from colony.community.model import ColonyModel
    from colony.explorer.explorer import Explorer
    from colony.explorer.links import LinkGraph
    from colony.explorer.memory import TerrainMemory

__all__ = [
    "CAPSULE_COLOR",
    "CUT_COLOR",
    "FOOD_COLOR",
    "FORAGER_STATE_COLORS",
    "LINK_STATE_COLORS",
    "LINK_TRAIL_COLOR",
    "MEMORY_COLOR",
    "NEST_COLOR",
    "OBSTACLE_COLOR",
    "PATH_COLOR",
    "TILE_COLORS",
    "Route",
    "colony_figure",
    "draw_capsules",
    "draw_colony",
    "draw_construction",
    "draw_forager",
    "draw_foragers",
    "draw_link_graph",
    "draw_memory",
    "draw_model",
    "draw_nest",
    "draw_patches",
    "draw_path",
    "draw_route",
    "draw_terrain",
    "draw_tiles",
    "explorer_figure",
    "explorer_of",
    "figure_bytes",
    "figure_rgba",
    "find_forager",
    "forager_colors",
    "model_figure",
    "model_title",
    "pending_links",
    "planned_route",
    "terrain_figure",
    "tiles_figure",
    "trail_lines",
]

OBSTACLE_COLOR = "#5b6770"
OBSTACLE_EDGE = "#2f3840"
# Obstacles under a memory overlay: lighter, so that the chains along their edges stand out (as
# in the paper's figure 17), but opaque, so that the explored area does not show through them.
OBSTACLE_LIGHT = "#8e979e"
CIRCLE_COLOR = "#d08c2a"
POINT_COLOR = "#b8322a"


def draw_terrain(
    ax: Axes,
    terrain: Terrain,
    *,
    alpha: float = 1.0,
    fill: bool = True,
    color: str | None = None,
) -> None:
    """Draw the obstacles as filled polygons and frame the terrain rectangle.

    Args:
        ax: The axes.
        terrain: The terrain.
        alpha: Opacity of the obstacles.
        fill: False draws only the outlines (so that what lies under them, such as the grid's
            tiles of figure 3, stays visible).
        color: Fill colour (default `OBSTACLE_COLOR`).
    """
    patches = [
        PolygonPatch(terrain.vertices[terrain.ring_start[i] : terrain.ring_start[i + 1]])
        for i in range(terrain.n_obstacles)
    ]
    ax.add_collection(
        PatchCollection(
            patches,
            facecolor=(color or OBSTACLE_COLOR) if fill else "none",
            edgecolor=OBSTACLE_EDGE,
            linewidth=0.6 if fill else 1.1,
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


def draw_capsules(
    ax: Axes, capsules: np.ndarray, *, alpha: float = 0.25, color: str = CAPSULE_COLOR
) -> None:
    """Shade the explored area: the union of capsules ``(ax, ay, bx, by, r)`` (paper, figures 9-10).

    The capsules are united first (shapely), so that the union is shaded evenly where they
    overlap, as the paper's figure 10 shows the explored area as one region.
    """
    caps = np.asarray(capsules, dtype=np.float64).reshape(-1, 5)
    if len(caps) == 0:
        return
    import shapely
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    # Vectorised: one buffer per spine (a point when both ends coincide), then one union.
    same = (caps[:, 0] == caps[:, 2]) & (caps[:, 1] == caps[:, 3])
    geoms = np.empty(len(caps), dtype=object)
    if same.any():
        geoms[same] = shapely.points(caps[same, 0:2])
    if (~same).any():
        geoms[~same] = shapely.linestrings(caps[~same, 0:4].reshape(-1, 2, 2))
    area = shapely.union_all(shapely.buffer(geoms, caps[:, 4], quad_segs=8))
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
                facecolor=color,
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
    link_graph: LinkGraph | None = None,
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
        link_graph: The explorer's `LinkGraph`, to draw its links too (figure 14), or None.
    """
    aspect = terrain.height / terrain.width
    fig = Figure(figsize=(size, size * aspect), dpi=100)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96 if title is None else 0.9))
    draw_terrain(ax, terrain, alpha=0.45)
    draw_capsules(ax, memory.all_capsules())
    if link_graph is not None:
        draw_link_graph(ax, link_graph, scale=_scale(ax))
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


# ====================================================================== colours of the colony

# One colour per forager state, chosen apart from the obstacles (grey), the nest (red), the food
# (green) and the memory overlay (blues, red cut nodes), so that a glance tells them apart and the
# tests can count them in a rendered image.
FORAGER_STATE_COLORS: dict[ForagerState, str] = {
    ForagerState.EXPLORE: "#6a51a3",
    ForagerState.GO_TO_FOOD: "#fd8d3c",
    ForagerState.CARRY_HOME: "#d6278f",
    ForagerState.DEPOSIT: "#17becf",
    ForagerState.GO_HOME: "#8c564b",
    ForagerState.IDLE: "#bdbdbd",
}
FORAGER_EDGE = "#222222"

# The grid's tile types (paper, figure 3: crossed tiles light grey, filled tiles crossed out, free
# tiles blank). Free tiles get a faint tint rather than pure white, so that they can be told from
# the figure's background.
TILE_COLORS: dict[TileType, str] = {
    TileType.FREE: "#eef3e8",
    TileType.CROSSED: "#c6ccd2",
    TileType.FILLED: "#7d8a96",
}
TILE_CROSS_COLOR = "#2f3840"
TILE_LINE_COLOR = "#9aa3ab"

# Link states of the link graph (paper, section 4 and figure 14). Impossible links are never
# drawn (they are most pairs).
LINK_STATE_COLORS: dict[LinkState, str] = {
    LinkState.EXISTS: "#1b9e77",
    LinkState.POSSIBLE_2: "#e6ab02",
    LinkState.POSSIBLE_1: "#a6761d",
}
LINK_TRAIL_COLOR = "#9a9a9a"  # links along the explorer's own walked path (trail nodes)
SPINE_COLOR = "#7a7a7a"  # the path of turning points (figure 10's grey arrows)
PATH_COLOR = OUT_COLOR
VIEW_COLOR = "#333333"

# Reference width of the map in inches: marker sizes and line widths are scaled by the map's
# actual width over this, so a 480-pixel GIF frame looks like a shrunk 7-inch figure.
_REF_MAP_WIDTH = 6.72
# Tile grids larger than this draw no tile borders and no crosses (they would be a grey smear).
_MAX_TILE_LINES = 160
_MAX_TILE_CROSSES = 20_000
# Pieces of decreasing fade per trail.
_TRAIL_PIECES = 5


def _scale(ax: Axes) -> float:
    """Map width of the axes over the reference width (for sizes in points)."""
    fig = ax.get_figure()
    assert fig is not None
    return max(0.2, ax.get_position().width * fig.get_figwidth() / _REF_MAP_WIDTH)


def _children(ax: Axes) -> set[int]:
    return {id(a) for a in ax.get_children()}


def _added(ax: Axes, before: set[int]) -> list[Artist]:
    return [a for a in ax.get_children() if id(a) not in before]


def figure_rgba(fig: Figure) -> np.ndarray:
    """Render a figure with Agg: ``(height, width, 4)`` uint8 RGBA pixels (a copy)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba()).copy()


def _map_figure(
    width: float,
    height: float,
    *,
    size: float,
    dpi: float,
    title: str | None,
    legend_rows: int,
    text: float = 1.0,
) -> tuple[Figure, Axes]:
    """A figure holding one map axes of the given aspect, a title band and a legend band.

    ``text`` scales the title and legend type (small GIF frames want relatively larger type).
    """
    k = size / 7.0
    pad = 0.1 * k
    map_w = size - 2 * pad
    map_h = map_w * height / width
    top = pad + (0.34 * k * text if title is not None else 0.0)
    bottom = pad + (0.2 * k * text * legend_rows + (0.08 * k if legend_rows else 0.0))
    fig_h = map_h + top + bottom
    fig = Figure(figsize=(size, fig_h), dpi=dpi)
    ax = fig.add_axes((pad / size, bottom / fig_h, map_w / size, map_h / fig_h))
    if title:
        ax.set_title(title, fontsize=9.5 * k * text, pad=4 * k)
    return fig, ax


def _legend(fig: Figure, ax: Axes, handles: list[Artist], *, ncol: int, text: float = 1.0) -> None:
    """The legend in the band under the map."""
    k = fig.get_figwidth() / 7.0
    box = ax.get_position()
    fig.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(box.x0 + box.width / 2, box.y0 - 0.004),
        ncol=ncol,
        fontsize=7.5 * k * text,
        frameon=False,
        handlelength=1.6,
        handletextpad=0.4,
        columnspacing=1.1,
        borderaxespad=0.0,
    )


def _marker(color: str, label: str, *, marker: str = "o", size: float = 6.0, **kw: Any) -> Line2D:
    style: dict[str, Any] = {
        "marker": marker,
        "linestyle": "none",
        "markersize": size,
        "markerfacecolor": color,
        "markeredgecolor": kw.pop("edge", FORAGER_EDGE),
        "markeredgewidth": kw.pop("edgewidth", 0.5),
    }
    return Line2D([], [], label=label, **style, **kw)


def _line(color: str, label: str, **kw: Any) -> Line2D:
    return Line2D([], [], color=color, label=label, **kw)


def _square(color: str, label: str, **kw: Any) -> Line2D:
    return _marker(color, label, marker="s", size=8.0, edge=kw.pop("edge", "none"), **kw)


# ====================================================================== the grid (figure 3)


def draw_tiles(
    ax: Axes,
    grid: GridIndex,
    *,
    colors: dict[TileType, str] | None = None,
    crosses: bool = True,
    lines: bool = True,
    alpha: float = 1.0,
) -> dict[TileType, int]:
    """Draw the uniform grid's tiles coloured by type (the paper's MBP, figure 3).

    Crossed tiles (an edge touches them) are light grey, filled tiles (wholly inside an obstacle)
    darker and crossed out as in the paper, free tiles faintly tinted. Borders and crosses are
    left out on grids too fine to show them.

    Args:
        ax: The axes.
        grid: The terrain's `GridIndex` (``terrain.grid``).
        colors: Colour per `TileType` (default `TILE_COLORS`).
        crosses: Cross out the filled tiles.
        lines: Draw the tile borders.
        alpha: Opacity of the tile colours.

    Returns:
        The number of tiles of each type.
    """
    table = {**TILE_COLORS, **(colors or {})}
    ncols, nrows = grid.ncols, grid.nrows
    types = np.asarray(grid.tile_type, dtype=np.int64).reshape(nrows, ncols)
    lut = np.array([mcolors.to_rgba(table[TileType(v)]) for v in range(len(TileType))])
    xs, ys = grid.lattice.xs, grid.lattice.ys
    ax.imshow(
        lut[types],
        origin="lower",
        extent=(float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1])),
        interpolation="nearest",
        alpha=alpha,
        zorder=0,
        aspect="auto",
    )
    scale = _scale(ax)
    if lines and max(ncols, nrows) <= _MAX_TILE_LINES:
        segs = [((x, ys[0]), (x, ys[-1])) for x in xs.tolist()]
        segs += [((xs[0], y), (xs[-1], y)) for y in ys.tolist()]
        ax.add_collection(
            LineCollection(segs, colors=TILE_LINE_COLOR, linewidths=0.35 * scale, zorder=0.5)
        )
    filled = np.flatnonzero(types.reshape(-1) == TileType.FILLED)
    if crosses and 0 < filled.size <= _MAX_TILE_CROSSES and max(ncols, nrows) <= _MAX_TILE_LINES:
        col, row = filled % ncols, filled // ncols
        x0, x1, y0, y1 = xs[col], xs[col + 1], ys[row], ys[row + 1]
        diag = np.concatenate(
            [np.stack([x0, y0, x1, y1], axis=1), np.stack([x0, y1, x1, y0], axis=1)]
        ).reshape(-1, 2, 2)
        # Inset a little, so that crosses of neighbouring tiles do not touch.
        mid = diag.mean(axis=1, keepdims=True)
        diag = mid + 0.8 * (diag - mid)
        ax.add_collection(
            LineCollection(diag, colors=TILE_CROSS_COLOR, linewidths=0.6 * scale, zorder=0.6)
        )
    ax.set_xlim(float(xs[0]), float(xs[-1]))
    ax.set_ylim(float(ys[0]), float(ys[-1]))
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    counts = np.bincount(types.reshape(-1), minlength=len(TileType))
    return {t: int(counts[t]) for t in TileType}


def tiles_figure(
    terrain: Terrain,
    *,
    title: str | None = None,
    size: float = 7.0,
    dpi: float = 100,
    legend: bool = True,
) -> Figure:
    """The paper's figure 3: the grid over the terrain, tiles coloured by type, obstacle outlines.

    Args:
        terrain: The terrain (its cached ``terrain.grid`` is drawn).
        title: Optional title.
        size: Figure width in inches.
        dpi: Pixels per inch.
        legend: A legend of the tile types, with their counts, under the map.
    """
    fig, ax = _map_figure(
        terrain.width, terrain.height, size=size, dpi=dpi, title=title, legend_rows=int(legend)
    )
    counts = draw_tiles(ax, terrain.grid)
    draw_terrain(ax, terrain, fill=False)
    if legend:
        handles = [
            _square(TILE_COLORS[TileType.CROSSED], f"crossed ({counts[TileType.CROSSED]})"),
            _square(
                TILE_COLORS[TileType.FILLED],
                f"filled ({counts[TileType.FILLED]})",
                edge=TILE_CROSS_COLOR,
                edgewidth=0.4,
            ),
            _square(TILE_COLORS[TileType.FREE], f"free ({counts[TileType.FREE]})"),
            _line(OBSTACLE_EDGE, "obstacle edges", linewidth=1.1),
        ]
        _legend(fig, ax, handles, ncol=4)
    return fig


# ====================================================================== a colony (live model)


def draw_patches(
    ax: Axes, patches: Iterable[tuple[float, float, int, int]], *, scale: float | None = None
) -> tuple[PathCollection | None, PathCollection | None]:
    """Draw food patches sized by the food left.

    Each patch is a thin ring whose area stands for its initial quantity, holding a disc whose
    area stands for the food left on it (an emptied patch is the bare ring).

    Args:
        ax: The axes.
        patches: ``(x, y, initial, remaining)`` of each patch.
        scale: Size factor of the markers (default: from the axes' size).

    Returns:
        The rings and the discs (None where there is none), for a caller that moves them.
    """
    arr = np.asarray(list(patches), dtype=np.float64).reshape(-1, 4)
    if len(arr) == 0:
        return None, None
    k = _scale(ax) if scale is None else scale
    initial = np.maximum(arr[:, 2], 1.0)
    ring = k * k * (50.0 + 220.0 * initial / float(initial.max()))
    left = ring * np.clip(arr[:, 3] / initial, 0.0, 1.0)
    rings = ax.scatter(
        arr[:, 0],
        arr[:, 1],
        s=ring,
        facecolors="none",
        edgecolors=FOOD_COLOR,
        linewidths=0.9 * k,
        zorder=4,
    )
    some = arr[:, 3] > 0
    if not some.any():
        return rings, None
    discs = ax.scatter(
        arr[some, 0],
        arr[some, 1],
        s=left[some],
        color=FOOD_COLOR,
        linewidths=0,
        zorder=4.1,
    )
    return rings, discs


def find_forager(model: ColonyModel, forager: int | Forager) -> Forager:
    """The forager with this ``unique_id`` (the ``agent_id`` of trajectories.csv), or itself.

    Raises:
        ValueError: no forager of the model has that id.
    """
    if not isinstance(forager, int | np.integer):
        if forager in model.foragers:
            return forager
        raise ValueError("forager: not a forager of this model")
    for f in model.foragers:
        if int(f.unique_id) == int(forager):
            return f
    ids = [int(f.unique_id) for f in model.foragers]
    raise ValueError(f"forager: no forager with id {int(forager)} (ids {min(ids)}..{max(ids)})")


def forager_colors(model: ColonyModel) -> np.ndarray:
    """``(n, 4)`` RGBA of each forager's state (`FORAGER_STATE_COLORS`), in forager order."""
    return np.array([mcolors.to_rgba(FORAGER_STATE_COLORS[f.state]) for f in model.foragers])


def trail_lines(
    tracks: np.ndarray, colors: np.ndarray, trails: int | None
) -> tuple[list[np.ndarray], list[tuple[float, ...]]]:
    """The fading trails: polylines and their RGBA (`draw_foragers`' trail collection).

    Args:
        tracks: ``(steps + 1, n, 2)`` positions (the model's ``trajectories``).
        colors: ``(n, 4)`` each forager's colour (`forager_colors`).
        trails: How many of the last steps each trail shows (None: all; 0: none).

    Returns:
        The lines and colours; both empty when there is no trail to draw.
    """
    lines: list[np.ndarray] = []
    rgba: list[tuple[float, ...]] = []
    if trails == 0 or tracks.shape[0] <= 1:
        return lines, rgba
    tail = tracks if trails is None else tracks[-(int(trails) + 1) :]
    n = tail.shape[0] - 1
    # The fade is drawn in a few pieces per trail (one polyline each), old and faint to
    # recent and strong: one path per piece, not per step, keeps a frame cheap.
    pieces = min(n, _TRAIL_PIECES)
    cuts = np.linspace(0, n, pieces + 1).round().astype(np.int64)
    for j in range(pieces):
        alpha = 0.15 + 0.6 * (j + 1) / pieces
        chunk = tail[cuts[j] : cuts[j + 1] + 1]
        for i in range(chunk.shape[1]):
            lines.append(chunk[:, i])
            rgba.append((*colors[i, :3], alpha))
    return lines, rgba


def draw_foragers(
    ax: Axes,
    model: ColonyModel,
    *,
    trails: int | None = 60,
    scale: float | None = None,
) -> tuple[LineCollection | None, PathCollection]:
    """Draw the foragers coloured by state (`FORAGER_STATE_COLORS`), with fading trails.

    Args:
        ax: The axes.
        model: The `ColonyModel`.
        trails: How many of the last steps each trail shows: None the whole run, 0 no trail.
            A trail is drawn in its forager's current state colour, fading towards its old end.
        scale: Size factor of markers and lines (default: from the axes' size).

    Returns:
        The trails (None when there are none yet) and the dots, for a caller that moves them.
    """
    k = _scale(ax) if scale is None else scale
    tracks = model.trajectories
    colors = forager_colors(model)
    lines, rgba = trail_lines(tracks, colors, trails)
    collection = None
    if lines:
        collection = LineCollection(
            lines,
            colors=rgba,
            linewidths=1.1 * k,
            zorder=3,
            capstyle="round",
            joinstyle="round",
        )
        ax.add_collection(collection, autolim=False)
    pos = tracks[-1]
    dots = ax.scatter(
        pos[:, 0],
        pos[:, 1],
        s=26.0 * k * k,
        c=colors,
        edgecolors=FORAGER_EDGE,
        linewidths=0.45 * k,
        zorder=8,
    )
    return collection, dots


def draw_nest(ax: Axes, nest: Any, *, scale: float | None = None) -> PathCollection:
    """Draw the nest, a star above the foragers (many stand on it); returns its artist."""
    k = _scale(ax) if scale is None else scale
    return ax.scatter(
        [nest[0]],
        [nest[1]],
        s=190 * k * k,
        marker="*",
        color=NEST_COLOR,
        edgecolors="white",
        linewidths=0.8 * k,
        zorder=8.2,  # above the foragers: many stand on it
    )


def model_title(model: ColonyModel) -> str:
    """A one-line caption of the model now: step, food home, coverage."""
    total = model.food.initial + model.food.regrown
    return (
        f"step {model.steps}: {model.food_delivered} of {total} food home, "
        f"coverage {model.coverage:.0%}"
    )


# ====================================================================== one explorer's memory


def explorer_of(navigator: Any) -> Explorer | None:
    """The paper's `Explorer` behind a forager's navigator (or a forager), or None.

    The explorer strategy wraps one; the random walker keeps one on its own memory once it has
    been sent somewhere (for its links); the other strategies have none.
    """
    from colony.explorer.explorer import Explorer

    nav = getattr(navigator, "navigator", navigator)  # a Forager: its navigator
    if isinstance(nav, Explorer):
        return nav
    # Public name first; then the strategies' adapters (colony.community.strategies).
    for name in ("explorer", "_delegate", "_explorer"):
        ex = getattr(nav, name, None)
        if isinstance(ex, Explorer):
            return ex
    return None


class Route(NamedTuple):
    """Where a navigator is heading: the planned path from its position to its current target.

    Attributes:
        points: ``(k, 2)`` from the current position through the planned nodes to the target.
        known: How many leading segments run through explored ground (planned on the link
            graph); the rest is the explorer's hope, through the unknown (paper, figure 14: the
            stretch from the next-to-last node to the goal "is only assumed").
        goal: The final goal (the nest, a patch, an exploration point), or None.
    """

    points: np.ndarray
    known: int
    goal: tuple[float, float] | None


def _xy(p: Any) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def planned_route(navigator: Any) -> Route | None:
    """The planned path of a navigator (or a forager), as of its last step; None when idle.

    For the paper's explorer: on the way home, the known shortest path it walks (all known);
    otherwise the position, the path manager's remaining plan nodes when it is active (reached
    through links, so known), and the current target (the last stretch assumed; with the path
    manager inactive the straight way is all hope, as in the paper's step 3). For the other
    strategies: their waypoint route if they follow one, else the straight line to their goal.
    """
    from colony.explorer.explorer import Explorer, ExplorerStatus

    nav = getattr(navigator, "navigator", navigator)
    ex = nav if isinstance(nav, Explorer) else None
    if ex is None:
        for name in ("explorer", "_delegate"):  # the explorer that drives it *now*
            got = getattr(nav, name, None)
            if isinstance(got, Explorer):
                ex = got
                break
    if ex is not None:
        if ex.status is not ExplorerStatus.MOVING:
            return None
        p = _xy(ex.position)
        if ex.mode == "return":
            pts = [p, *(_xy(q) for q in ex.route)]
            known = len(pts) - 1
        else:
            pm = ex.path_manager
            if pm.goal is None:
                return None
            plan = pm.plan
            mid = [_xy(q) for q in plan.points[plan.index :]] if pm.active and plan else []
            pts = [p, *mid, _xy(pm.goal)]
            known = len(mid)
        goal = _xy(ex.goal) if ex.goal is not None else pts[-1]
        return Route(np.array(pts, dtype=np.float64).reshape(-1, 2), known, goal)
    status = getattr(nav, "status", None)
    if status is None or getattr(status, "value", None) != "moving":
        return None
    p = _xy(nav.position)
    route = [_xy(q) for q in getattr(nav, "_route", [])]
    goal = getattr(nav, "goal", None)
    goal = _xy(goal) if goal is not None else None
    if route:
        return Route(np.array([p, *route]), len(route), goal)
    if goal is not None:
        return Route(np.array([p, goal]), 0, goal)
    return None


def draw_route(ax: Axes, route: Route | None, *, scale: float | None = None) -> None:
    """Draw a planned path (paper, figures 14 and 16): the known part solid, the assumed part
    dashed, the plan's nodes as small rings, the goal as a cross."""
    if route is None or len(route.points) < 2:
        return
    k = _scale(ax) if scale is None else scale
    pts = route.points
    n = int(route.known)
    if n > 0:
        ax.plot(
            *pts[: n + 1].T, color=PATH_COLOR, linewidth=1.9 * k, zorder=7, solid_capstyle="round"
        )
    if n < len(pts) - 1:
        ax.plot(*pts[n:].T, color=PATH_COLOR, linewidth=1.3 * k, linestyle=(0, (3, 2)), zorder=7)
    if len(pts) > 2:
        ax.scatter(
            *pts[1:-1].T,
            s=16 * k * k,
            facecolor="white",
            edgecolor=PATH_COLOR,
            linewidths=0.9 * k,
            zorder=7.2,
        )
    goal = route.goal if route.goal is not None else pts[-1]
    ax.scatter(
        [goal[0]],
        [goal[1]],
        s=60 * k * k,
        marker="x",
        color=PATH_COLOR,
        linewidths=1.6 * k,
        zorder=7.3,
    )


def pending_links(link_graph: LinkGraph) -> list[tuple[int, int]]:
    """The candidate links in state *possible-2* (both nodes seen, not yet wholly explored).

    Read through the link graph's public `LinkGraph.state`, as of its last update: the vertex
    node pairs that see each other (TPN) and the cut node - vertex node pairs of the cut node's
    TPI column.
    """
    memory = link_graph.memory
    terrain = memory.terrain
    if terrain.n_vertices == 0:
        return []
    vis = terrain.visibility
    verts = memory.vertex_nodes()
    seen = np.zeros(terrain.n_vertices, dtype=bool)
    seen[verts] = True
    out: list[tuple[int, int]] = []
    state = link_graph.state
    pending = LinkState.POSSIBLE_2
    for v in verts.tolist():
        nb = vis.neighbours(v)
        for u in nb[(nb > v) & seen[nb]].tolist():
            if state(v, u) is pending:
                out.append((v, u))
    for c in memory.cut_node_ids().tolist():
        cols, _ = vis.edge_column(memory.cut_node(c).edge)
        for u in cols[seen[cols]].tolist():
            if state(int(u), c) is pending:
                out.append((int(u), c))
    return out


def draw_link_graph(
    ax: Axes,
    link_graph: LinkGraph,
    *,
    states: Iterable[LinkState] = (LinkState.EXISTS, LinkState.POSSIBLE_2),
    trail: bool = True,
    scale: float | None = None,
) -> dict[LinkState, int]:
    """Draw an explorer's link graph coloured by link state (paper, section 4 and figure 14).

    Existing links between memory nodes are solid (`LINK_STATE_COLORS`), candidates in state
    possible-2 (both nodes seen, the segment not yet wholly inside the explored area) dashed.
    The links along the explorer's own walked path (through its trail nodes) are grey. Drawn
    as of the graph's last update; drawing never updates it.

    Args:
        ax: The axes.
        link_graph: The explorer's `LinkGraph` (``explorer.links``).
        states: Which states to draw (`LinkState.IMPOSSIBLE` is never drawn).
        trail: Draw the trail links.
        scale: Size factor of the lines (default: from the axes' size).

    Returns:
        How many links of each drawn state there are (trail links counted as existing).
    """
    k = _scale(ax) if scale is None else scale
    want = set(states)
    pos = link_graph.position
    counts: dict[LinkState, int] = {}
    if LinkState.EXISTS in want:
        real, walked = [], []
        for u, w in link_graph.edges():
            (walked if u < 0 or w < 0 else real).append((pos(u), pos(w)))
        counts[LinkState.EXISTS] = len(real) + len(walked)
        if walked and trail:
            ax.add_collection(
                LineCollection(walked, colors=LINK_TRAIL_COLOR, linewidths=0.7 * k, zorder=3.2)
            )
        if real:
            ax.add_collection(
                LineCollection(
                    real,
                    colors=LINK_STATE_COLORS[LinkState.EXISTS],
                    linewidths=0.65 * k,
                    alpha=0.85,
                    zorder=3.4,
                )
            )
    if LinkState.POSSIBLE_2 in want:
        pairs = pending_links(link_graph)
        counts[LinkState.POSSIBLE_2] = len(pairs)
        if pairs:
            ax.add_collection(
                LineCollection(
                    [(pos(u), pos(w)) for u, w in pairs],
                    colors=LINK_STATE_COLORS[LinkState.POSSIBLE_2],
                    linewidths=0.6 * k,
                    linestyles=(0, (2.5, 1.5)),
                    alpha=0.85,
                    zorder=3.3,
                )
            )
    if LinkState.POSSIBLE_1 in want:
        # Vertex node pairs that see each other (TPN) but whose other vertex is not seen yet.
        memory = link_graph.memory
        terrain = memory.terrain
        segs = []
        if terrain.n_vertices:
            vis = terrain.visibility
            for v in memory.vertex_nodes().tolist():
                for u in vis.neighbours(v).tolist():
                    if link_graph.state(v, u) is LinkState.POSSIBLE_1:
                        segs.append((pos(v), _xy(terrain.vertices[u])))
        counts[LinkState.POSSIBLE_1] = len(segs)
        if segs:
            ax.add_collection(
                LineCollection(
                    segs,
                    colors=LINK_STATE_COLORS[LinkState.POSSIBLE_1],
                    linewidths=0.4 * k,
                    linestyles=(0, (1, 2)),
                    zorder=3.1,
                )
            )
    return counts


def _draw_spines(ax: Axes, capsules: np.ndarray, k: float) -> None:
    """The path of turning points: each capsule's spine (paper, figure 10's grey arrows)."""
    caps = np.asarray(capsules, dtype=np.float64).reshape(-1, 5)
    if len(caps) == 0:
        return
    segs = caps[:, 0:4].reshape(-1, 2, 2)
    ax.add_collection(
        LineCollection(segs, colors=SPINE_COLOR, linewidths=0.8 * k, alpha=0.9, zorder=3.5)
    )
    turns = np.unique(caps[:, 0:2], axis=0)
    ax.scatter(*turns.T, s=5 * k * k, color=SPINE_COLOR, linewidths=0, zorder=3.6)


def draw_forager(
    ax: Axes,
    forager: Forager,
    *,
    capsules: bool = True,
    spines: bool = True,
    links: bool = True,
    memory: bool = True,
    route: bool = True,
    view: bool = True,
    scale: float | None = None,
) -> None:
    """One forager's knowledge laid over the map (paper, figures 10, 14, 16 and 17).

    Its explored area (capsules) and path of turning points, its link graph by link state, its
    memory's chains along the known stretches of edges with vertex and cut nodes, its planned
    path (known part solid, assumed part dashed) and goal, and its view circle. Parts it does
    not have (a strategy without a memory or an explorer) are left out.

    Args:
        ax: Axes holding the map.
        forager: The forager (`find_forager` gives it from its id).
        capsules, spines, links, memory, route, view: Which parts to draw.
        scale: Size factor of markers and lines (default: from the axes' size).
    """
    k = _scale(ax) if scale is None else scale
    nav = forager.navigator
    mem: TerrainMemory | None = getattr(nav, "memory", None)
    if mem is not None and capsules:
        caps = mem.all_capsules()
        draw_capsules(ax, caps, alpha=0.4)
        if spines:
            _draw_spines(ax, caps, k)
    ex = explorer_of(nav)
    if links and ex is not None:
        draw_link_graph(ax, ex.links, scale=k)
    if mem is not None and memory:
        draw_memory(ax, mem)
    if route:
        draw_route(ax, planned_route(nav), scale=k)
    p = _xy(nav.position)
    if view:
        radius = float(getattr(nav, "view_radius", forager.model.view_radius))
        ax.add_patch(
            Circle(
                p,
                radius,
                facecolor="none",
                edgecolor=VIEW_COLOR,
                linewidth=0.9 * k,
                linestyle=(0, (4, 2)),
                zorder=8.5,
            )
        )
    ax.scatter(
        [p[0]],
        [p[1]],
        s=120 * k * k,
        facecolor="none",
        edgecolor="black",
        linewidths=1.3 * k,
        zorder=9,
    )


def draw_model(
    ax: Axes,
    model: ColonyModel,
    *,
    trails: int | None = 60,
    forager: int | Forager | None = None,
    tiles: bool = False,
    terrain: bool = True,
    window: tuple[float, float, float, float] | None = None,
) -> list[Artist]:
    """Draw a live `ColonyModel`: terrain, patches, nest, foragers by state with trails, and
    optionally one forager's memory over it (`draw_forager`) and the grid's tiles (figure 3).

    Args:
        ax: The axes (empty, or holding the terrain when ``terrain`` is False).
        model: The model, at any step.
        trails: Steps of trail per forager (None: the whole run; 0: none).
        forager: The ``unique_id`` of a forager (or the forager) whose memory to overlay.
        tiles: Draw the grid's tiles under everything.
        terrain: Draw the obstacles (False when they are already on the axes, as in the GIF
            recorder, which draws them once).
        window: ``(xmin, ymin, xmax, ymax)`` to show (default: the whole terrain).

    Returns:
        The artists added (so that a caller redrawing each step can remove them).

    Raises:
        ValueError: ``forager`` is not the id of one of the model's foragers.
    """
    chosen = find_forager(model, forager) if forager is not None else None
    before = _children(ax)
    k = _scale(ax)
    if tiles:
        draw_tiles(ax, model.terrain.grid)
    if terrain:
        if tiles:  # the tiles show through
            draw_terrain(ax, model.terrain, alpha=0.5)
        else:
            light = OBSTACLE_LIGHT if chosen is not None else None
            draw_terrain(ax, model.terrain, color=light)
    if chosen is not None:
        draw_forager(ax, chosen, scale=k)
    patches = [(p.position[0], p.position[1], p.initial, p.quantity) for p in model.food.patches]
    draw_patches(ax, patches, scale=k)
    draw_nest(ax, model.nest, scale=k)
    draw_foragers(ax, model, trails=trails, scale=k)
    if window is not None:
        ax.set_xlim(window[0], window[2])
        ax.set_ylim(window[1], window[3])
    return _added(ax, before)


def _model_legend(model: ColonyModel | None, overlay: bool) -> tuple[list[Artist], int]:
    """Legend entries: the states present (every state without a model), nest, food, and the
    memory overlay's parts."""
    present = set(ForagerState) if model is None else {f.state for f in model.foragers}
    handles: list[Artist] = [
        _marker(FORAGER_STATE_COLORS[s], s.value.replace("_", " "))
        for s in ForagerState
        if s in present or s in (ForagerState.EXPLORE, ForagerState.CARRY_HOME)
    ]
    handles.append(_marker(NEST_COLOR, "nest", marker="*", size=9.0, edge="white"))
    handles.append(_marker(FOOD_COLOR, "food left", size=7.0, edge=FOOD_COLOR))
    if overlay:
        handles += [
            _square(CAPSULE_COLOR, "explored area"),
            _line(SPINE_COLOR, "turning points", marker="o", markersize=2.5, linewidth=0.8),
            _line(MEMORY_COLOR, "known edges", linewidth=2.0),
            _marker(CUT_COLOR, "cut nodes", size=4.0, edge=CUT_COLOR),
            _line(LINK_STATE_COLORS[LinkState.EXISTS], "links", linewidth=0.9),
            _line(
                LINK_STATE_COLORS[LinkState.POSSIBLE_2],
                "possible links",
                linewidth=0.9,
                linestyle=(0, (2.5, 1.5)),
            ),
            _line(PATH_COLOR, "planned path", linewidth=1.9),
            _line(PATH_COLOR, "assumed", linewidth=1.3, linestyle=(0, (3, 2))),
        ]
    ncol = 5 if overlay else 4
    return handles, ncol


def model_figure(
    model: ColonyModel,
    *,
    forager: int | Forager | None = None,
    trails: int | None = 60,
    tiles: bool = False,
    title: str | None = None,
    legend: bool = True,
    size: float = 7.0,
    dpi: float = 100,
    window: tuple[float, float, float, float] | None = None,
) -> Figure:
    """The map of a live colony now, in one call: `draw_model` in a figure with a legend.

    The one-call way to draw the current state with a chosen forager's memory overlaid (paper,
    figures 10, 14 and 17); cheap enough to redraw every step of an interactive page.

    Args:
        model: The `ColonyModel`.
        forager: ``unique_id`` of the forager whose memory to overlay (None: none).
        trails: Steps of trail per forager (None: the whole run; 0: none).
        tiles: Draw the grid's tiles (figure 3) under the map.
        title: A title (`model_title` gives a caption of the model's state).
        legend: A legend of the colours under the map.
        size: Figure width in inches.
        dpi: Pixels per inch.
        window: ``(xmin, ymin, xmax, ymax)`` to show (default: the whole terrain); the figure
            takes the window's aspect.

    Raises:
        ValueError: ``forager`` is not the id of one of the model's foragers.
    """
    chosen = find_forager(model, forager) if forager is not None else None
    t = model.terrain
    w, h = (t.width, t.height) if window is None else (window[2] - window[0], window[3] - window[1])
    handles, ncol = _model_legend(model, chosen is not None) if legend else ([], 1)
    rows = math.ceil(len(handles) / ncol) if handles else 0
    fig, ax = _map_figure(w, h, size=size, dpi=dpi, title=title, legend_rows=rows)
    draw_model(ax, model, trails=trails, forager=chosen, tiles=tiles, window=window)
    if handles:
        _legend(fig, ax, handles, ncol=ncol)
    return fig
