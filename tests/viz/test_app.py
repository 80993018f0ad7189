"""The interactive page without a browser: the controls, the map, the page, and ``colony viz``'s
checks before it starts anything.

Solara renders components into ipywidgets in this process (`solara.render`), so the page's
buttons can be clicked and its widgets read here; the browser test does the same through
Chromium.
"""

from __future__ import annotations

import base64
import inspect
import io
import re
import socket

import ipyvuetify as v
import matplotlib.colors as mcolors
import numpy as np
import pytest
import solara
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from colony.cli import main
from colony.community.agents import ForagerState
from colony.community.model import ColonyModel, scenario_kwargs
from colony.scenario import ScenarioError, load_scenario
from colony.viz import app
from colony.viz.charts import MAX_POINTS, MIN_STEPS, Series, line_chart
from colony.viz.draw import CAPSULE_COLOR, MEMORY_COLOR, OBSTACLE_COLOR, draw_model
from colony.viz.live import ZOOM_VIEW_RADII, LiveMap
from colony.viz.server import stack_problems

QUICKSTART = "scenarios/quickstart.toml"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(QUICKSTART)


@pytest.fixture(scope="module")
def params(scenario):
    return app.model_params(scenario, app.load_presets(scenario, QUICKSTART))


@pytest.fixture(scope="module")
def stepped(params):
    """A page model 30 steps in: foragers have left the nest and remember something."""
    model = app.PageModel(**app.initial_values(params))
    for _ in range(30):
        model.step()
    return model


def _share(png: bytes, color: str, tol: int = 12) -> float:
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    target = np.array([round(255 * c) for c in mcolors.to_rgb(color)], dtype=np.int16)
    return float((np.abs(rgb - target).max(axis=-1) <= tol).mean())


def _html(rc) -> str:
    """All the HTML the rendered components show (legend, panel)."""
    return " ".join(w.unsafe_innerHTML for w in rc.find(solara.widgets.HTML).widgets)


# ---------------------------------------------------------------------- controls -> kwargs


def test_presets_are_the_scenarios_with_a_colony(scenario):
    presets = app.load_presets(scenario, QUICKSTART)
    assert presets.names[0] == "quickstart"
    assert {"valley", "islands", "maze", "big-colony"} <= set(presets.names)
    assert not {"figure2a", "figure2b", "figure2c"} & set(presets.names)  # terrain only
    assert len(presets.names) == len(set(presets.names))


def test_controls_start_at_the_scenario_and_are_model_keywords(scenario, params):
    start = app.initial_values(params)
    assert start["preset"] == "quickstart"
    assert start["foragers"] == scenario.colony.foragers == 20
    assert start["view_radius"] == scenario.colony.view_radius
    assert start["strategy"] == scenario.colony.strategy
    assert start["sharing"] == scenario.colony.sharing
    assert start["seed"] == scenario.run.seed == 7
    # Every control is a keyword of ColonyModel, and SolaraViz's kinds of control.
    model_keywords = inspect.signature(ColonyModel.__init__).parameters
    for name in app.CONTROLS:
        assert name in model_keywords
        assert params[name]["type"] in {"SliderInt", "SliderFloat", "Select", "InputInt"}
    assert params["seed"]["type"] == "InputInt"  # a number field: any seed can be typed
    assert set(params["strategy"]["values"]) == {"explorer", "random", "bug2", "omniscient"}
    assert params["sharing"]["values"] == ["none", "patches", "maps"]


def test_model_kwargs_are_the_preset_with_the_controls_over_it(scenario):
    kwargs = app.model_kwargs(
        scenario, foragers=3, view_radius=25.0, strategy="random", sharing="maps", seed=11
    )
    expected = {
        **scenario_kwargs(scenario),
        "foragers": 3,
        "view_radius": 25.0,
        "strategy": "random",
        "sharing": "maps",
        "seed": 11,
        "terrain_seed": scenario.run.seed,  # the seed control leaves the terrain alone
    }
    assert kwargs == expected


def test_page_model_builds_from_the_controls(params):
    values = {**app.initial_values(params), "preset": "valley", "foragers": 4, "seed": 5}
    valley = load_scenario("scenarios/valley.toml")
    model = app.PageModel(**values)
    assert (model.terrain.width, model.terrain.height) == (1200.0, 800.0)
    assert model.n_foragers == 4 and model.preset == "valley"
    assert model.speed == valley.colony.speed
    same = ColonyModel(**{**scenario_kwargs(valley), "foragers": 4, "seed": 5})
    assert model.nest == same.nest  # the same world as the plain model with those keywords
    assert [p.position for p in model.food.patches] == [p.position for p in same.food.patches]


# ---------------------------------------------------------------------- the map


def _image(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=np.int16)


def _src_bytes(src: str) -> bytes:
    assert src.startswith("data:image/jpeg;base64,")
    return base64.b64decode(src.split(",", 1)[1])


def _blend(color: str, alpha: float) -> str:
    """`color` at `alpha` over white, as the map shows a translucent fill."""
    rgb = np.array(mcolors.to_rgb(color))
    return mcolors.to_hex(alpha * rgb + (1 - alpha) * np.ones(3))


def _full_redraw(model, size_px: tuple[int, int]) -> np.ndarray:
    """The map drawn from scratch in one figure of the same size: the oracle of a blit."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    w, h = size_px
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    draw_model(ax, model)
    ax.set_axis_off()
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].astype(np.int16)


def test_a_blitted_frame_is_the_map_drawn_from_scratch(stepped):
    live = LiveMap(stepped, app.MAP_HEIGHT_PX)
    assert live.size[1] == app.MAP_HEIGHT_PX
    first = _image(live.frame())  # the moving parts are made here ...
    # The same world 12 steps in, with trails of its own: its frame moves the same artists.
    other = app.PageModel(**app.initial_values(app.model_params(*_quick())))
    for _ in range(12):
        other.step()

    def alike(a: np.ndarray, b: np.ndarray) -> float:
        """Pixels that agree: JPEG moves a flat colour by a few levels and blurs edges."""
        assert a.shape == b.shape
        return float(np.mean(np.abs(a - b).max(axis=-1) <= 48))

    # ... and moved to the other model's foragers, then back.
    for model in (other, stepped):
        got = _image(live.frame(model))
        assert alike(got, _full_redraw(model, live.size)) > 0.9995
    assert alike(got, first) > 0.9995  # nothing left behind
    assert alike(first, _image(live.frame(other))) < 0.999  # and the two do differ
    # Another seed puts the food elsewhere: the patches are drawn again, where they are now.
    reseeded = app.PageModel(**{**app.initial_values(app.model_params(*_quick())), "seed": 3})
    for _ in range(5):
        reseeded.step()
    assert alike(_image(live.frame(reseeded)), _full_redraw(reseeded, live.size)) > 0.9995


def _quick():
    scenario = load_scenario(QUICKSTART)
    return scenario, app.load_presets(scenario, QUICKSTART)


def _pixel_of(live: LiveMap, model, fid: int) -> tuple[float, float]:
    """Where forager `fid` stands on the image of the last frame (from the top left)."""
    f = next(f for f in model.foragers if int(f.unique_id) == fid)
    x, y = f.navigator.position
    x0, y0, x1, y1 = live.window
    w, h = (
        live.size
        if live.window[2] - live.window[0] == model.terrain.width
        else (
            app.MAP_HEIGHT_PX,
            app.MAP_HEIGHT_PX,
        )
    )
    return (x - x0) / (x1 - x0) * w, (y1 - y) / (y1 - y0) * h


@given(x=st.floats(0, 1), y=st.floats(0, 1))
@settings(max_examples=30, deadline=None)
def test_a_click_maps_back_to_the_terrain_point_under_it(stepped_live, x, y):
    live, model = stepped_live
    w, h = live.size
    px, py = live.world_point(x * w, y * h, w, h)
    t = model.terrain
    assert px == pytest.approx(x * t.width) and py == pytest.approx((1 - y) * t.height)


@pytest.fixture(scope="module")
def stepped_live(stepped):
    live = LiveMap(stepped, app.MAP_HEIGHT_PX)
    live.frame()
    return live, stepped


def test_clicking_a_forager_on_the_map_picks_it(stepped):
    picked = solara.reactive(None)
    zoom = solara.reactive(False)
    _box, rc = solara.render(
        app.ColonyMap(stepped, picked, zoom, stepped.steps), handle_error=False
    )
    widget = rc.find(app.MapImage).widget
    live = LiveMap(stepped, app.MAP_HEIGHT_PX)
    live.frame()
    w, h = live.size
    assert (widget.width, widget.height) == (w, h)
    pos = np.asarray(stepped.trajectories[-1])
    for fid in (3, 11):
        # The forager nearest to this one's spot is this one, unless two stand together.
        x, y = _pixel_of(live, stepped, fid)
        widget.click = {"x": x + 2, "y": y - 1, "width": w, "height": h, "at": fid}
        i = [int(f.unique_id) for f in stepped.foragers].index(picked.value)
        assert np.hypot(*(pos[i] - pos[fid - 1])) < 1e-9 or picked.value == fid
    # A click far from every forager picks none.
    d = np.hypot(pos[:, 0] - 990, pos[:, 1] - 10)
    assert d.min() > 50
    widget.click = {"x": w * 0.99, "y": h * 0.99, "width": w, "height": h, "at": 0}
    assert picked.value is None
    rc.close()


def test_the_picked_foragers_memory_lies_over_the_map_and_zoom_centres_it(stepped):
    live = LiveMap(stepped, app.MAP_HEIGHT_PX)
    plain = _image(live.frame())
    over = _image(live.frame(forager=3))
    explored = _blend(CAPSULE_COLOR, 0.4)

    def share(img, color, tol=12):
        target = np.array([round(255 * c) for c in mcolors.to_rgb(color)])
        return float((np.abs(img - target).max(axis=-1) <= tol).mean())

    assert share(plain, OBSTACLE_COLOR) > 0.05
    assert share(over, explored) > max(5 * share(plain, explored), 0.002)
    zoomed = _image(live.frame(forager=3, zoom=True))
    assert zoomed.shape[:2] == (app.MAP_HEIGHT_PX, app.MAP_HEIGHT_PX)
    f = next(f for f in stepped.foragers if int(f.unique_id) == 3)
    x0, y0, x1, y1 = live.window
    assert x1 - x0 == pytest.approx(2 * ZOOM_VIEW_RADII * stepped.view_radius)
    assert x0 <= f.navigator.position[0] <= x1 and y0 <= f.navigator.position[1] <= y1
    assert share(zoomed, explored) > 2 * share(over, explored)  # the memory, larger


def test_map_shows_obstacles_and_the_picked_foragers_memory(stepped):
    png = {}
    for picked in (None, 3):
        _box, rc = solara.render(
            app.ColonyMap(stepped, solara.reactive(picked), None, stepped.steps),
            handle_error=False,
        )
        png[picked] = _src_bytes(rc.find(app.MapImage).widget.src)
        rc.close()
    assert _share(png[None], OBSTACLE_COLOR) > 0.05
    assert _share(png[3], MEMORY_COLOR, tol=24) > 5 * max(_share(png[None], MEMORY_COLOR, 24), 1e-4)


def test_panel_picks_the_forager_the_map_shows(stepped):
    picked = solara.reactive(None)

    @solara.component
    def Both():
        with solara.Column() as main:
            app.ColonyPanel(stepped, picked)
            app.ColonyMap(stepped, picked)
        return main

    _box, rc = solara.render(Both(), handle_error=False)
    select = rc.find(v.Select, label="Show the memory of forager").widget
    assert select.items == ["none", *(str(i) for i in range(1, 21))]
    before = rc.find(app.MapImage).widget.src
    counts = {s: stepped.count_state(s) for s in ForagerState}
    for state, n in counts.items():  # the legend counts the foragers in each state
        assert f"{state.value.replace('_', ' ')}: {n}<" in _html(rc)
    assert "explored area" not in _html(rc)
    select.v_model = "7"
    assert picked.value == 7
    assert "Forager 7" in _html(rc)
    assert "explored area" in _html(rc)  # the memory overlay's part of the legend
    assert rc.find(app.MapImage).widget.src != before
    select.v_model = "none"
    assert picked.value is None
    rc.close()


# ---------------------------------------------------------------------- the charts


def _svg_texts(svg: str) -> list[str]:
    return re.findall(r">([^<>]+)</text>", svg)


def test_charts_have_sensible_axes_at_step_0(params):
    model = app.PageModel(**app.initial_values(params))
    states, food, coverage = app.chart_svgs(model)
    assert "Foragers by state" in states and "Food delivered" in food and "Coverage" in coverage
    # x from step 0 over at least MIN_STEPS steps; y from 0 to the foragers, the food, 100 %.
    for svg in (states, food, coverage):
        texts = _svg_texts(svg)
        assert ("0" in texts and str(MIN_STEPS - 1) in texts) or "10" in texts
    assert "20" in _svg_texts(states)  # up to the 20 foragers
    total = model.food.initial + model.food.regrown
    assert max(float(t) for t in _svg_texts(food) if t.isdigit()) >= total
    assert "100%" in _svg_texts(coverage) and "0%" in _svg_texts(coverage)
    assert "nan" not in states + food + coverage


def test_chart_lines_follow_the_data_and_long_runs_are_thinned():
    values = list(range(0, 5001))
    svg = line_chart("t", [Series("a", "#000000", values)], y_max=1.0)
    pts = re.search(r'<polyline points="([^"]+)" fill="none" stroke="#000000"', svg).group(1)
    xy = np.array([[float(c) for c in p.split(",")] for p in pts.split()])
    assert len(xy) <= MAX_POINTS + 1
    assert np.all(np.diff(xy[:, 0]) > 0) and np.all(np.diff(xy[:, 1]) <= 0)  # rising line
    # The last point is the last step, at the top right of the plot area.
    assert xy[-1, 0] == pytest.approx(xy[:, 0].max()) and xy[-1, 1] == pytest.approx(xy[:, 1].min())


# ---------------------------------------------------------------------- play speed


def test_auto_steps_per_frame_fill_the_step_budget(params):
    model = solara.reactive(app.PageModel(**app.initial_values(params)))
    choice = solara.reactive("auto")
    stride = app.FrameStride(model, choice)
    assert stride.value == 1  # no step timed yet
    model.value._step_times.extend([5.0] + [0.002] * 10)  # a slow first step, then 2 ms each
    assert model.value.step_seconds == pytest.approx(0.002)
    assert stride.value == round(app.STEP_BUDGET_S / 0.002)
    model.value._step_times.extend([1e-6] * 30)
    assert stride.value == app.MAX_STEPS_PER_FRAME
    choice.set("5")
    assert stride.value == 5


def test_installed_widgets_suit_mesas_solaraviz():
    assert stack_problems() == []


def _render_page():
    Page = app.make_page(QUICKSTART)

    @solara.component
    def InApp():  # the controls go to the app's sidebar
        with solara.AppLayout() as main:
            Page()
        return main

    _box, rc = solara.render(InApp(), handle_error=False)
    return rc


def test_page_builds_and_steps_with_no_tabs():
    rc = _render_page()
    rc.find(v.Html, children=["Step: 0"]).assert_single()
    assert rc.find(app.MapImage).widgets
    assert not rc.find(v.Tab).widgets  # no tab bar ("PAGE 0") over a single page
    rc.find(v.Btn, children=["Step"]).widget.click()
    rc.find(v.Html, children=["Step: 1"]).assert_single()
    rc.close()


def _slider_value(rc, label: str) -> str:
    """The number shown beside a slider's label."""
    labels = [w.children[0] for w in rc.find(v.Html, class_="colony-label").widgets]
    values = [w.children[0] for w in rc.find(v.Html, class_="colony-value").widgets]
    assert len(labels) == len(values) == 2  # foragers, view radius
    return dict(zip(labels, values, strict=True))[label]


def _texts(widget) -> list[str]:
    out = []
    for child in getattr(widget, "children", None) or []:
        if isinstance(child, str):
            out.append(child)
        else:
            out += _texts(child)
    return out


def test_sliders_show_their_values_and_a_change_waits_for_reset():
    rc = _render_page()
    assert _slider_value(rc, "Foragers") == "20"
    assert _slider_value(rc, "View radius") == "40"
    assert not rc.find(v.Alert).widgets
    sliders = rc.find(v.Slider).widgets
    foragers = next(s for s in sliders if s.v_model == 20)
    foragers.v_model = 7
    assert _slider_value(rc, "Foragers") == "7"
    note = " ".join(_texts(rc.find(v.Alert).widget))
    assert "Foragers" in note and "Reset" in note
    seed = rc.find(v.TextField, label="Seed").widget
    seed.v_model = "12"
    note = " ".join(_texts(rc.find(v.Alert).widget))
    assert "Foragers" in note and "Seed" in note
    rc.find(v.Btn, children=["Reset"]).widget.click()
    assert not rc.find(v.Alert).widgets  # the model now has what the controls say
    assert "7 explorer foragers" in _html(rc) and "seed 12" in _html(rc)
    rc.close()


def test_a_seed_that_is_not_a_whole_number_is_refused_where_it_is_typed():
    rc = _render_page()
    seed = rc.find(v.TextField, label="Seed").widget
    seed.v_model = "abc"
    assert not rc.find(v.Alert, type="warning").widgets  # nothing changed, nothing waits
    seed.v_model = "-3"
    assert "0 or more" in " ".join(_texts(rc.find(v.Alert, type="error").widget))
    rc.find(v.Btn, children=["Reset"]).widget.click()
    assert "seed 7" in _html(rc)  # Reset kept the seed that was valid
    rc.close()


def test_the_served_page_is_the_scenario_named_by_the_environment(tmp_path):
    page = app.page_from_environment({app.SCENARIO_ENV: "scenarios/valley.toml"})
    assert page.scenario.name == "valley"
    assert app.page_from_environment({}).scenario.name == "quickstart"
    with pytest.raises(ScenarioError, match="file not found"):
        app.page_from_environment({app.SCENARIO_ENV: str(tmp_path / "missing.toml")})


# ---------------------------------------------------------------------- colony viz checks


def test_viz_rejects_a_bad_scenario_naming_each_field(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[colony]\nforagers = 0\nstrategy = 'teleport'\n[run]\nsteps = 5\n")
    assert main(["viz", str(bad), "--port", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert any(line.startswith("error: colony.foragers:") for line in err)
    assert any(line.startswith("error: colony.strategy:") for line in err)
    assert len(err) == 2


def test_viz_rejects_a_missing_file_and_a_bad_port(tmp_path, capsys):
    assert main(["viz", str(tmp_path / "nope.toml")]) == 2
    assert "scenario: file not found" in capsys.readouterr().err
    assert main(["viz", QUICKSTART, "--port", "70000"]) == 2
    assert capsys.readouterr().err.startswith("error: --port:")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["viz", QUICKSTART, "--port", str(port)]) == 2
    assert capsys.readouterr().err.startswith(f"error: --port: cannot listen on 127.0.0.1:{port}")
