"""``GifRecorder``: a frame every stride steps and the last state, evenly spaced frames in bounded
memory however long the run, the map in every frame, the same bytes for the same seed."""

from __future__ import annotations

import gc
import io
import weakref

import matplotlib.colors as mcolors
import numpy as np
import pytest
from matplotlib import _pylab_helpers
from PIL import Image

from colony.community.model import ColonyModel
from colony.viz.animate import LAST_FRAME_MS, GifRecorder, gif_palette
from colony.viz.draw import CAPSULE_COLOR, FORAGER_STATE_COLORS, NEST_COLOR, OBSTACLE_COLOR
from tests.community._worlds import MODEL_KW


def small_model(seed: int = 1, **kw) -> ColonyModel:
    return ColonyModel(**{**MODEL_KW, "foragers": 5, "seed": seed, **kw})


def frames_of(data: bytes) -> list[np.ndarray]:
    """Every frame of a GIF as ``(h, w, 3)`` floats."""
    im = Image.open(io.BytesIO(data))
    out = []
    for i in range(im.n_frames):
        im.seek(i)
        out.append(np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0)
    return out


def near(img: np.ndarray, color: str, tol: float = 0.03) -> int:
    return int((np.abs(img - np.array(mcolors.to_rgb(color))).max(axis=-1) < tol).sum())


def expected_steps(n: int, stride: int, most: int) -> list[int]:
    """The frames a run of ``n`` steps should keep, worked out independently of the recorder:
    the smallest stride ``stride * 2**k`` whose multiples in ``[0, n]`` fit, then the last step
    (replacing the last multiple when they fill every place)."""
    s = stride
    while n // s + 1 > most:
        s *= 2
    steps = list(range(0, n + 1, s))
    if steps[-1] != n:
        if len(steps) == most:
            steps.pop()
        steps.append(n)
    return steps


def test_a_frame_every_stride_and_the_last_state():
    model = small_model()
    rec = GifRecorder(model, stride=4, max_frames=50)
    for _ in range(30):
        model.step()
        rec.capture(model)
    data = rec.finish()
    assert rec.frame_steps == [0, 4, 8, 12, 16, 20, 24, 28, 30]
    im = Image.open(io.BytesIO(data))
    assert im.format == "GIF" and im.n_frames == 9
    assert im.size == rec.size and im.size[0] == 480
    im.seek(im.n_frames - 1)
    assert im.info["duration"] == LAST_FRAME_MS  # the final state is held
    assert rec.finish() == data  # finishing again gives the same bytes
    with pytest.raises(RuntimeError, match="finished"):
        rec.capture(model)


@pytest.mark.parametrize(("n", "stride", "most"), [(5000, 3, 10), (29, 3, 10), (700, 1, 7)])
def test_a_long_run_keeps_evenly_spaced_frames_in_bounded_memory(n, stride, most):
    # A long run, faked: the model's step counter moves on, the world stands still (drawing
    # the same state every time is enough to count and place frames).
    model = small_model()
    rec = GifRecorder(model, stride=stride, max_frames=most, width=160, legend=False)
    kept = 0
    for step in range(1, n + 1):
        model.steps = step
        rec.capture(model)
        kept = max(kept, len(rec.frames))
        assert len(rec.frames) <= most
    assert kept == most  # it filled up, and then decimated
    data = rec.finish()
    assert rec.frame_steps == expected_steps(n, stride, most)
    assert len(rec.frames) <= most
    assert all(f.mode == "P" and f.size == rec.size for f in rec.frames)
    gaps = np.diff(rec.frame_steps[:-1])
    assert len(set(gaps.tolist())) <= 1  # evenly spaced, but for the last gap
    assert Image.open(io.BytesIO(data)).n_frames == len(rec.frame_steps)


def test_the_same_seed_gives_the_same_bytes_and_another_seed_others():
    def gif(seed: int) -> bytes:
        model = small_model(seed)
        rec = GifRecorder(model, stride=3, max_frames=5)
        for _ in range(16):
            model.step()
            rec.capture(model)
        return rec.finish()

    a, b, c = gif(4), gif(4), gif(5)
    assert a == b
    assert a != c


def test_every_frame_shows_the_map_and_the_foragers_move():
    model = small_model()
    rec = GifRecorder(model, stride=10, max_frames=20)
    for _ in range(40):
        model.step()
        rec.capture(model)
    frames = frames_of(rec.finish())
    assert len(frames) == 5
    t = model.terrain
    blocked = 1.0 - t.free_area / (t.width * t.height)
    for img in frames:
        map_share = near(img, OBSTACLE_COLOR) / (img.shape[0] * img.shape[1])
        assert 0.3 * blocked < map_share < 1.2 * blocked
        assert near(img, NEST_COLOR) > 5
        assert sum(near(img, c) for c in FORAGER_STATE_COLORS.values()) > 40
    assert np.abs(frames[0] - frames[-1]).max(axis=-1).astype(bool).sum() > 100
    # Frames are mapped to the fixed palette exactly: white stays white.
    assert (frames[0][2, 2] == 1.0).all()
    assert len(gif_palette()) <= 255


def test_a_forager_memory_can_be_overlaid_on_every_frame():
    model = small_model(view_radius=40.0)
    who = model.foragers[0].unique_id
    rec = GifRecorder(model, stride=10, max_frames=10, forager=who)
    for _ in range(20):
        model.step()
        rec.capture(model)
    frames = frames_of(rec.finish())
    shade = 0.4 * np.array(mcolors.to_rgb(CAPSULE_COLOR)) + 0.6
    assert all(near(img, mcolors.to_hex(shade), tol=0.04) > 500 for img in frames)


def test_bad_settings_are_refused():
    model = small_model()
    with pytest.raises(ValueError, match="stride"):
        GifRecorder(model, stride=0)
    with pytest.raises(ValueError, match="max_frames"):
        GifRecorder(model, max_frames=1)
    with pytest.raises(ValueError, match="forager"):
        GifRecorder(model, forager=12345)


def test_the_figure_is_reused_and_freed():
    model = small_model()
    rec = GifRecorder(model, stride=1, max_frames=10)
    fig = weakref.ref(rec._fig)
    for _ in range(5):
        model.step()
        rec.capture(model)
        assert rec._fig is fig()  # one figure for every frame
    assert _pylab_helpers.Gcf.get_all_fig_managers() == []  # never registered with pyplot
    rec.finish()
    gc.collect()
    assert fig() is None
