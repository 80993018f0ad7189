"""``colony run --gif``: an animation of a run, recorded while it runs, in bounded memory.

`GifRecorder` draws the map of the model (`colony.viz.draw.draw_model`: obstacles, nest, food
patches sized by the food left, foragers coloured by state with fading trails, and optionally
one forager's memory as in the paper's figures 10, 14 and 17) every ``stride`` steps, and
`GifRecorder.finish` writes the frames as one GIF with Pillow's writer::

    recorder = GifRecorder(model, stride=5, max_frames=200)   # records the initial state
    while model.running:
        model.step()
        recorder.capture(model)                              # every stride-th step
    data = recorder.finish()                                 # the GIF's bytes

Bounded memory, however long the run
====================================

At most ``max_frames`` frames are kept, each a small palettised (mode ``"P"``) PIL image. When
a new frame is due and the list is full, every other frame is dropped and the stride doubles, so
the frames kept stay evenly spaced over the whole run (steps ``0, s, 2s, ...`` of the current
stride ``s``). The final state is always the last frame: `finish` adds it when the last step
was not a frame, in place of the last periodic frame if the list is full (so the last gap lies
between one and two strides).

Speed and sameness
==================

One figure is made and reused for every frame, with a fixed size in pixels. What does not move
(the obstacles, the legend) is rendered once and restored for each frame (Agg blitting), and
only the moving parts are drawn over it: a frame costs a few tens of milliseconds. With a memory
overlay the obstacles are drawn every frame, since the explored area lies under them.

Every frame is mapped to one fixed palette (the drawing's own colours and their blends with
white), each pixel to its exact nearest palette colour, without dithering (`_Quantizer`; Pillow's
own palette mapping is approximate and turns white off-white). The frames share one colour
table, so Pillow stores each as its change from the one before: the same run gives the same
bytes, and the file stays small (a few kilobytes a frame).

Memory: a frame of 480 x 553 pixels is one byte a pixel, about 265 kB; 200 frames about 53 MB,
plus the quantizer's lookup table (16 MB of address space, of which only the pages of colours
met are ever touched).
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image

from colony.viz import draw

if TYPE_CHECKING:
    from matplotlib.artist import Artist

    from colony.community.model import ColonyModel

__all__ = ["GifRecorder", "gif_palette"]

# Pillow's GIF writer: one frame lasts this long; the last one is held longer, so that a looping
# GIF shows the final state before it starts again.
FRAME_MS = 120
LAST_FRAME_MS = 1500
# Type in a small frame is scaled up relative to the map, so that it stays legible.
_TEXT_SCALE = 1.35


def gif_palette() -> np.ndarray:
    """The fixed palette of the frames: ``(n, 3)`` uint8 colours, ``n <= 255``.

    The drawing's colours (obstacles, nest, food, forager states, memory overlay, links, tiles)
    blended with white at several strengths (trails fade, antialiased edges blend), a grey ramp
    for text, and blends of the obstacle colour with the others (a light overlay on an obstacle).
    """
    import matplotlib.colors as mcolors

    base = [
        "#ffffff",
        "#000000",
        draw.OBSTACLE_COLOR,
        draw.OBSTACLE_EDGE,
        draw.NEST_COLOR,
        draw.FOOD_COLOR,
        draw.CAPSULE_COLOR,
        draw.MEMORY_COLOR,
        draw.CUT_COLOR,
        draw.LINK_TRAIL_COLOR,
        draw.SPINE_COLOR,
        draw.VIEW_COLOR,
        draw.PATH_COLOR,
        draw.FORAGER_EDGE,
        draw.TILE_CROSS_COLOR,
        draw.TILE_LINE_COLOR,
        *draw.FORAGER_STATE_COLORS.values(),
        *draw.LINK_STATE_COLORS.values(),
        *draw.TILE_COLORS.values(),
    ]
    rgb = np.array([mcolors.to_rgb(c) for c in dict.fromkeys(base)])
    white = np.ones(3)
    rows = [rgb * t + white * (1 - t) for t in (1.0, 0.78, 0.56, 0.36, 0.18)]
    rows.append(np.linspace(0.0, 1.0, 17)[:, None] * white)  # greys
    obstacle = np.array(mcolors.to_rgb(draw.OBSTACLE_COLOR))
    rows.append(0.5 * rgb + 0.5 * obstacle)
    table = np.unique(np.round(np.concatenate(rows) * 255).astype(np.uint8), axis=0)
    if len(table) > 255:  # index 0 of the lookup table means "not looked up yet"
        raise AssertionError(f"gif_palette: {len(table)} colours, at most 255 fit")
    return table


class _Quantizer:
    """Exact nearest-colour mapping of RGB frames to a fixed palette (no dithering).

    A lookup table over all 2**24 colours, filled on demand: a frame costs one table lookup per
    pixel, and a nearest-colour search only for the few colours not met before. The table is
    allocated zeroed (the operating system maps its pages lazily), 0 meaning "not looked up".
    """

    def __init__(self, palette: np.ndarray) -> None:
        self.palette = np.asarray(palette, dtype=np.uint8).reshape(-1, 3)
        self._pal = self.palette.astype(np.int32)
        self._lut = np.zeros(1 << 24, dtype=np.uint8)  # palette index + 1
        flat = np.zeros(768, dtype=np.uint8)
        flat[: 3 * len(self.palette)] = self.palette.reshape(-1)
        self._flat = flat.tolist()

    def __call__(self, rgba: np.ndarray) -> Image.Image:
        h, w = rgba.shape[:2]
        px = rgba[..., :3].reshape(-1, 3).astype(np.uint32)
        key = (px[:, 0] << 16) | (px[:, 1] << 8) | px[:, 2]
        idx = self._lut[key]
        miss = idx == 0
        if miss.any():
            new = np.unique(key[miss])
            cols = np.stack([(new >> 16) & 255, (new >> 8) & 255, new & 255], axis=1)
            d = ((cols[:, None, :].astype(np.int32) - self._pal[None, :, :]) ** 2).sum(axis=2)
            self._lut[new] = (np.argmin(d, axis=1) + 1).astype(np.uint8)  # first of equals
            idx = self._lut[key]
        img = Image.fromarray((idx - 1).reshape(h, w), "L").convert("P")
        img.putpalette(self._flat)
        return img


class GifRecorder:
    """Records a run as a GIF in bounded memory (see the module docstring).

    Args:
        model: The `ColonyModel`; its current state is the first frame.
        stride: Steps between frames (at least 1); doubles whenever ``max_frames`` are kept.
        max_frames: Most frames kept (at least 2).
        width: Frame width in pixels (the height follows the terrain's aspect, the title and the
            legend).
        forager: ``unique_id`` of a forager whose memory to overlay on every frame, or None.
        trails: Steps of trail per forager (None: the whole run so far; 0: none).
        legend: A legend of the colours under the map.

    Attributes:
        stride: The current stride.
        max_frames: The most frames kept.
        frames: The frames kept, mode ``"P"`` images (read only).
        frame_steps: The model step of each frame kept.
        size: ``(width, height)`` of every frame in pixels.

    Raises:
        ValueError: a bad stride, frame count or width, or an unknown forager.
    """

    def __init__(
        self,
        model: ColonyModel,
        *,
        stride: int = 5,
        max_frames: int = 200,
        width: int = 480,
        forager: int | None = None,
        trails: int | None = 40,
        legend: bool = True,
    ) -> None:
        if int(stride) < 1:
            raise ValueError(f"stride: must be at least 1 (got {stride})")
        if int(max_frames) < 2:
            raise ValueError(f"max_frames: must be at least 2 (got {max_frames})")
        if int(width) < 64:
            raise ValueError(f"width: must be at least 64 pixels (got {width})")
        if forager is not None:
            draw.find_forager(model, forager)  # fail now, not at the first frame
        self.stride = int(stride)
        self.max_frames = int(max_frames)
        self.frames: list[Image.Image] = []
        self.frame_steps: list[int] = []
        self._forager = forager
        self._trails = trails
        self._model = model
        self._start = int(model.steps)
        self._quantize = _Quantizer(gif_palette())
        self._data: bytes | None = None
        self._setup_figure(model, int(width), legend)
        self._grab(model)

    # ------------------------------------------------------------------ the reused figure

    def _setup_figure(self, model: ColonyModel, width: int, legend: bool) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        dpi = 100
        terrain = model.terrain
        handles, ncol = draw._model_legend(None, self._forager is not None) if legend else ([], 1)
        rows = -(-len(handles) // ncol) if handles else 0
        fig, ax = draw._map_figure(
            terrain.width,
            terrain.height,
            size=width / dpi,
            dpi=dpi,
            title="",
            legend_rows=rows,
            text=_TEXT_SCALE,
        )
        if handles:
            draw._legend(fig, ax, handles, ncol=ncol, text=_TEXT_SCALE)
        # The title is a figure text in the band above the map, drawn each frame.
        box = ax.get_position()
        k = fig.get_figwidth() / 7.0
        self._title = fig.text(
            box.x0 + box.width / 2,
            (1.0 + box.y1) / 2,
            "",
            ha="center",
            va="center",
            fontsize=9.5 * k * _TEXT_SCALE,
        )
        self._static_terrain = self._forager is None
        if self._static_terrain:
            draw.draw_terrain(ax, terrain)
        else:  # the overlay's explored area lies under the obstacles: they move to each frame
            ax.set_xlim(0, terrain.width)
            ax.set_ylim(0, terrain.height)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        self._fig, self._ax, self._canvas = fig, ax, canvas
        self._background = canvas.copy_from_bbox(fig.bbox)
        width_px, height_px = canvas.get_width_height()
        self.size = (int(width_px), int(height_px))

    def _render(self, model: ColonyModel) -> Image.Image:
        """The current state as a palettised frame (the figure is restored, not rebuilt)."""
        ax, canvas = self._ax, self._canvas
        canvas.restore_region(self._background)
        artists: list[Artist] = draw.draw_model(
            ax,
            model,
            trails=self._trails,
            forager=self._forager,
            terrain=not self._static_terrain,
        )
        self._title.set_text(draw.model_title(model))  # "step N: ..."
        renderer = canvas.get_renderer()
        try:
            for artist in sorted(artists, key=lambda a: a.get_zorder()):
                artist.draw(renderer)
            self._title.draw(renderer)
        finally:
            for artist in artists:
                artist.remove()
            self._title.set_text("")
        return self._quantize(np.asarray(canvas.buffer_rgba()))

    def _grab(self, model: ColonyModel) -> None:
        self.frames.append(self._render(model))
        self.frame_steps.append(int(model.steps))

    # ------------------------------------------------------------------ recording

    def capture(self, model: ColonyModel) -> None:
        """Record the state after a step, if this step is due (call after every ``step()``)."""
        if self._data is not None:
            raise RuntimeError("capture: the recorder is finished")
        self._model = model
        step = int(model.steps)
        if self.frame_steps and step <= self.frame_steps[-1]:
            return  # this step is recorded already
        offset = step - self._start
        if offset % self.stride:
            return
        if len(self.frames) >= self.max_frames:
            # Full: keep every other frame (steps 0, 2s, 4s, ...) and double the stride.
            self.frames = self.frames[::2]
            self.frame_steps = self.frame_steps[::2]
            self.stride *= 2
            if offset % self.stride:
                return
        self._grab(model)

    def finish(self) -> bytes:
        """The GIF of the frames, ending on the model's last state; frees the figure.

        Calling it again returns the same bytes.
        """
        if self._data is not None:
            return self._data
        model = self._model
        if int(model.steps) != self.frame_steps[-1]:
            if len(self.frames) >= self.max_frames:
                self.frames.pop()
                self.frame_steps.pop()
            self._grab(model)
        durations = [FRAME_MS] * (len(self.frames) - 1) + [LAST_FRAME_MS]
        buf = io.BytesIO()
        first, *rest = self.frames
        first.save(
            buf,
            format="GIF",
            save_all=True,
            append_images=rest,
            duration=durations,
            loop=0,
            disposal=1,
        )
        self._data = buf.getvalue()
        # Drop the figure and its canvas (nothing else refers to them: no pyplot registry).
        self._fig.clear()
        del self._fig, self._ax, self._canvas, self._background, self._title
        return self._data

    @property
    def n_frames(self) -> int:
        """Frames kept so far."""
        return len(self.frames)

    def __repr__(self) -> str:
        return (
            f"GifRecorder(frames={len(self.frames)}, stride={self.stride}, "
            f"max_frames={self.max_frames})"
        )
