"""The interactive page without a browser: the controls, the map, the page, and ``colony viz``'s
checks before it starts anything.

Solara renders components into ipywidgets in this process (`solara.render`), so the page's
buttons can be clicked and its widgets read here; the browser test does the same through
Chromium.
"""

from __future__ import annotations

import inspect
import io
import socket

import ipyvuetify as v
import ipywidgets
import matplotlib.colors as mcolors
import numpy as np
import pytest
import solara
from PIL import Image

from colony.cli import main
from colony.community.agents import ForagerState
from colony.community.model import ColonyModel, scenario_kwargs
from colony.scenario import ScenarioError, load_scenario
from colony.viz import app
from colony.viz.draw import MEMORY_COLOR, OBSTACLE_COLOR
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


def _share(png: bytes, color: str, tol: int = 10) -> float:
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
        assert params[name]["type"] in {"SliderInt", "SliderFloat", "Select"}  # no free text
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


def test_map_shows_obstacles_and_the_picked_foragers_memory(stepped):
    plain = app.draw_map(stepped)
    assert round(plain.get_size_inches()[1] * plain.dpi) == app.MAP_HEIGHT_PX
    png = {}
    for picked in (None, 3):
        _box, rc = solara.render(
            app.ColonyMap(stepped, solara.reactive(picked)), handle_error=False
        )
        png[picked] = bytes(rc.find(ipywidgets.Image).widget.value)
        rc.close()
    assert _share(png[None], OBSTACLE_COLOR) > 0.05
    assert _share(png[3], MEMORY_COLOR) > 5 * max(_share(png[None], MEMORY_COLOR), 1e-4)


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
    before = bytes(rc.find(ipywidgets.Image).widget.value)
    counts = {s: stepped.count_state(s) for s in ForagerState}
    for state, n in counts.items():  # the legend counts the foragers in each state
        assert f"{state.value.replace('_', ' ')}: {n}<" in _html(rc)
    assert "explored area" not in _html(rc)
    select.v_model = "7"
    assert picked.value == 7
    assert "Forager 7" in _html(rc)
    assert "explored area" in _html(rc)  # the memory overlay's part of the legend
    assert bytes(rc.find(ipywidgets.Image).widget.value) != before
    select.v_model = "none"
    assert picked.value is None
    rc.close()


# ---------------------------------------------------------------------- the page


def test_installed_widgets_suit_mesas_solaraviz():
    assert stack_problems() == []


def test_page_builds_and_steps():
    Page = app.make_page(QUICKSTART)

    @solara.component
    def InApp():  # SolaraViz puts its controls in the app's sidebar
        with solara.AppLayout() as main:
            Page()
        return main

    _box, rc = solara.render(InApp(), handle_error=False)
    rc.find(v.Html, children=["Step: 0"]).assert_single()
    assert rc.find(ipywidgets.Image).widgets  # the map and the two plots
    rc.find(v.Btn, children=["Step"]).widget.click()
    rc.find(v.Html, children=["Step: 1"]).assert_single()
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
