"""The interactive page's map, redrawn every frame at a few milliseconds a frame.

`LiveMap` holds one matplotlib figure per model. The terrain is drawn once and its pixels are
kept (Agg's ``copy_from_bbox``); a frame restores them and draws only what moves over them
(``colony.viz.draw.draw_model`` with ``terrain=False``: food patches, nest, foragers and their
trails), then encodes the pixels as a JPEG with Pillow (quality 90, no chroma subsampling: a
PNG of the same pixels takes four times as long to encode). Matplotlib's ``savefig`` of the
whole figure costs several times more, most of it redrawing the obstacles: with the
datacollector's plots, that was what kept the page's Play at one or two model steps a second.

A frame with a forager's memory laid over it, or zoomed to a window, is drawn in full: the
explored area lies under the obstacles (which are drawn in a lighter grey then), and a window
that follows a forager moves with it. Such frames cost about as much as ``model_figure``.

`LiveMap` also maps a click on the image back to the terrain (`LiveMap.world_point`) and finds
the forager nearest to it (`nearest_forager`), so that a forager can be picked on the map.
"""

from __future__ import annotations

import io
import math
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from colony.viz import draw

if TYPE_CHECKING:
    from colony.community.model import ColonyModel

__all__ = [
    "JPEG_QUALITY",
    "ZOOM_VIEW_RADII",
    "LiveMap",
    "nearest_forager",
    "pick_radius",
    "zoom_window",
]

# A zoomed map shows this many view radii on each side of the forager.
ZOOM_VIEW_RADII = 4.0
# Steps of trail per forager (as ``model_figure``'s default).
TRAILS = 60
# JPEG quality of a frame: flat colours stay within a few levels of the drawing's own.
JPEG_QUALITY = 90


def zoom_window(
    model: ColonyModel, center: tuple[float, float]
) -> tuple[float, float, float, float]:
    """The square ``(xmin, ymin, xmax, ymax)`` around `center` that a zoomed map shows.

    Its half-side is `ZOOM_VIEW_RADII` view radii (at most half the terrain's shorter side); it
    is shifted, not cut, where it would leave the terrain, so that it keeps its size.
    """
    t = model.terrain
    half = min(ZOOM_VIEW_RADII * float(model.view_radius), t.width / 2, t.height / 2)
    x = min(max(float(center[0]), half), t.width - half)
    y = min(max(float(center[1]), half), t.height - half)
    return (x - half, y - half, x + half, y + half)


def nearest_forager(model: ColonyModel, point: tuple[float, float], within: float) -> int | None:
    """The ``unique_id`` of the forager nearest to `point`, if it is within `within`."""
    foragers = list(model.foragers)
    if not foragers:
        return None
    pos = np.asarray(model.trajectories[-1], dtype=np.float64)
    d = np.hypot(pos[:, 0] - point[0], pos[:, 1] - point[1])
    i = int(np.argmin(d))
    return int(foragers[i].unique_id) if d[i] <= within else None


class LiveMap:
    """The map of one model, `height_px` high, drawn frame after frame.

    Args:
        model: The model (its terrain is drawn once, here).
        height_px: Height of the image in pixels (its width follows the terrain's aspect, or
            the window's, which is square).
    """

    def __init__(self, model: ColonyModel, height_px: int) -> None:
        t = model.terrain
        self.model = model
        self.height_px = int(height_px)
        dpi = 100.0
        # Marker sizes follow the figure's size in inches (``draw``'s scale): keep the map a
        # few inches wide and let the pixels come from the size.
        self._full = (0.0, 0.0, float(t.width), float(t.height))
        self._fig = Figure(
            figsize=(self.height_px / dpi * t.width / t.height, self.height_px / dpi)
        )
        self._fig.set_dpi(dpi)
        self._ax = self._fig.add_axes((0.0, 0.0, 1.0, 1.0))
        before = set(map(id, self._ax.get_children()))
        draw.draw_terrain(self._ax, t)
        self._terrain = [a for a in self._ax.get_children() if id(a) not in before]
        self._ax.set_axis_off()
        self._canvas = FigureCanvasAgg(self._fig)
        self._canvas.draw()
        self._background = self._canvas.copy_from_bbox(self._fig.bbox)
        # A zoomed figure is square: its own figure, made when first needed.
        self._zoom: tuple[Figure, FigureCanvasAgg] | None = None
        self._movers: _Movers | None = None
        self.window = self._full

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the full map's image in pixels."""
        w, h = self._canvas.get_width_height()
        return int(w), int(h)

    def frame(
        self,
        model: ColonyModel | None = None,
        *,
        forager: int | None = None,
        zoom: bool = False,
    ) -> bytes:
        """The map now as JPEG bytes; `forager`'s memory over it, zoomed to it if `zoom`.

        Sets `window` to the part of the terrain the image shows.
        """
        model = self.model if model is None else model
        if forager is None:
            zoom = False
        if not zoom and forager is None:
            self.window = self._full
            return self._blitted(model)
        if zoom:
            chosen = draw.find_forager(model, forager)
            self.window = zoom_window(model, chosen.navigator.position)
            fig, canvas = self._zoomed()
            ax = fig.axes[0]
            added = draw.draw_model(ax, model, forager=forager, window=self.window)
        else:
            self.window = self._full
            fig, canvas, ax = self._fig, self._canvas, self._ax
            for artist in self._terrain:  # drawn again, lighter, over the explored area
                artist.set_visible(False)
            if self._movers is not None:  # drawn again by draw_model
                self._movers.set_visible(False)
            added = draw.draw_model(ax, model, forager=forager)
        try:
            canvas.draw()
            return _jpeg(canvas)
        finally:
            for artist in added:
                artist.remove()
            for artist in self._terrain:
                artist.set_visible(True)
            if self._movers is not None:
                self._movers.set_visible(True)

    def _blitted(self, model: ColonyModel) -> bytes:
        canvas = self._canvas
        canvas.restore_region(self._background)
        if self._movers is None or not self._movers.update(model):
            if self._movers is not None:
                self._movers.remove()
            self._movers = _Movers(self._ax, model)
        renderer = canvas.get_renderer()
        for artist in self._movers.artists():
            artist.draw(renderer)
        return _jpeg(canvas)

    def _zoomed(self) -> tuple[Figure, FigureCanvasAgg]:
        if self._zoom is None:
            inches = self.height_px / 100.0
            fig = Figure(figsize=(inches, inches))
            fig.set_dpi(100.0)
            ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._zoom = (fig, FigureCanvasAgg(fig))
        fig, canvas = self._zoom
        ax = fig.axes[0]
        ax.set_xlim(self.window[0], self.window[2])
        ax.set_ylim(self.window[1], self.window[3])
        return fig, canvas

    def world_point(self, x: float, y: float, width: float, height: float) -> tuple[float, float]:
        """The terrain point under pixel ``(x, y)`` of the image shown `width` x `height`
        (pixels from the top left, as a browser reports a click) in the last frame's window."""
        x0, y0, x1, y1 = self.window
        return (
            x0 + (x1 - x0) * float(x) / max(float(width), 1.0),
            y1 - (y1 - y0) * float(y) / max(float(height), 1.0),
        )

    def units_per_pixel(self, width: float) -> float:
        """Terrain units per pixel of the image shown `width` pixels wide."""
        return (self.window[2] - self.window[0]) / max(float(width), 1.0)


class _Movers:
    """What moves on the map, drawn once by ``colony.viz.draw``'s own functions and then moved
    from frame to frame (new positions, colours and sizes): making the artists again each
    frame cost more than drawing them.

    `update` returns False when the artists cannot show the model now (no trail drawn yet, a
    patch emptied, or another model's patches): then new ones are made.
    """

    def __init__(self, ax, model: ColonyModel) -> None:
        patches = _patches(model)
        self.rings, self.discs = draw.draw_patches(ax, patches)
        self.trails, self.dots = draw.draw_foragers(ax, model, trails=TRAILS)
        self.nest = draw.draw_nest(ax, model.nest)
        self._full = [int(q) > 0 for *_, q in patches]
        self._patches = np.asarray(patches, dtype=np.float64).reshape(-1, 4)[:, :3]

    def artists(self) -> list:
        found = [self.rings, self.discs, self.trails, self.dots, self.nest]
        return sorted((a for a in found if a is not None), key=lambda a: a.get_zorder())

    def update(self, model: ColonyModel) -> bool:
        colors = draw.forager_colors(model)
        lines, rgba = draw.trail_lines(model.trajectories, colors, TRAILS)
        if bool(lines) != (self.trails is not None):
            return False
        patches = np.asarray(_patches(model), dtype=np.float64).reshape(-1, 4)
        some = patches[:, 3] > 0
        if some.tolist() != self._full or not np.array_equal(patches[:, :3], self._patches):
            return False  # a patch emptied, or other patches (another model's)
        if self.discs is not None:
            ring = self.rings.get_sizes()
            initial = np.maximum(patches[:, 2], 1.0)
            left = ring * np.clip(patches[:, 3] / initial, 0.0, 1.0)
            self.discs.set_sizes(left[some])
        if self.trails is not None:
            self.trails.set_segments(lines)
            self.trails.set_color(rgba)
        self.dots.set_offsets(model.trajectories[-1])
        self.dots.set_facecolor(colors)
        return True

    def set_visible(self, visible: bool) -> None:
        for artist in self.artists():
            artist.set_visible(visible)

    def remove(self) -> None:
        for artist in self.artists():
            artist.remove()


def _patches(model: ColonyModel) -> list[tuple[float, float, int, int]]:
    return [(p.position[0], p.position[1], p.initial, p.quantity) for p in model.food.patches]


def _jpeg(canvas: FigureCanvasAgg) -> bytes:
    rgba = np.asarray(canvas.buffer_rgba())
    out = io.BytesIO()
    Image.fromarray(rgba[..., :3]).save(out, format="JPEG", quality=JPEG_QUALITY, subsampling=0)
    return out.getvalue()


def pick_radius(units_per_pixel: float) -> float:
    """How far from a click (in terrain units) a forager is still the one clicked: 12 pixels."""
    return 12.0 * units_per_pixel if math.isfinite(units_per_pixel) else 0.0
