"""Terrain drawings: the figure-2 scenarios render, with obstacles and construction visible."""

from __future__ import annotations

import io

import matplotlib.colors as mcolors
import matplotlib.image as mimage
import numpy as np
import pytest

from colony.scenario import load_scenario
from colony.terrain import Terrain, generate_terrain
from colony.viz.draw import CIRCLE_COLOR, OBSTACLE_COLOR, figure_bytes, terrain_figure


def pixels_near(png: bytes, color: str, tol: float = 0.03) -> float:
    """Fraction of pixels within `tol` of `color`."""
    img = mimage.imread(io.BytesIO(png))[..., :3]
    target = np.array(mcolors.to_rgb(color))
    return float((np.abs(img - target).max(axis=-1) < tol).mean())


@pytest.mark.parametrize("name", ["figure2a", "figure2b", "figure2c"])
def test_figure2_scenarios_render(name):
    scenario = load_scenario(f"scenarios/{name}.toml")
    terrain = generate_terrain(scenario.terrain, scenario.run.seed)
    png = figure_bytes(terrain_figure(terrain))
    share = pixels_near(png, OBSTACLE_COLOR)
    blocked = 1.0 - terrain.free_area / (terrain.width * terrain.height)
    # The obstacle colour covers about the obstacles' share of the plot area.
    assert 0.4 * blocked < share < 1.2 * blocked


def test_figure2_scenarios_differ_as_the_paper_says():
    terrains = {}
    for name in ("figure2a", "figure2b", "figure2c"):
        s = load_scenario(f"scenarios/{name}.toml")
        terrains[name] = generate_terrain(s.terrain, s.run.seed)
    a, b, c = terrains["figure2a"], terrains["figure2b"], terrains["figure2c"]
    assert a.n_obstacles == 1  # one chain
    assert c.n_obstacles > 5 * b.n_obstacles  # many small islands
    mean_edge = {
        k: float(np.linalg.norm(np.diff(t.edge_segments, axis=1), axis=-1).mean())
        for k, t in terrains.items()
    }
    assert mean_edge["figure2b"] > 2 * mean_edge["figure2a"]  # sharper, longer edges


def test_construction_overlay_shows_circles():
    s = load_scenario("scenarios/figure2b.toml")
    terrain = generate_terrain(s.terrain, s.run.seed)
    plain = figure_bytes(terrain_figure(terrain))
    built = figure_bytes(terrain_figure(terrain, construction=True))
    assert pixels_near(built, CIRCLE_COLOR, tol=0.08) > 0.001
    assert pixels_near(plain, CIRCLE_COLOR, tol=0.08) < 0.0001


def test_construction_needs_a_generated_terrain():
    t = Terrain.from_polygons([[(1, 1), (2, 1), (2, 2)]], 5, 5)
    with pytest.raises(ValueError, match="construction"):
        terrain_figure(t, construction=True)


def test_same_figure_same_bytes():
    s = load_scenario("scenarios/quickstart.toml")
    t1 = generate_terrain(s.terrain, s.run.seed)
    t2 = generate_terrain(s.terrain, s.run.seed)
    assert figure_bytes(terrain_figure(t1)) == figure_bytes(terrain_figure(t2))
