"""A scenario that names a terrain file (issue 17, item 10): ``[terrain] file = "map.geojson"``,
relative to the scenario file, checked with the same field-named errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from colony.cli import main
from colony.community.model import ColonyModel, make_terrain
from colony.scenario import ScenarioError, check_scenario, load_scenario
from tests.terrain._geojson_cases import valid


def write(tmp_path, terrain: str, geo: dict | None = None) -> str:
    if geo is not None:
        (tmp_path / "maps").mkdir(exist_ok=True)
        (tmp_path / "maps" / "map.geojson").write_text(json.dumps(geo))
    path = tmp_path / "s.toml"
    path.write_text(
        f"[terrain]\n{terrain}\n[colony]\nforagers = 2\nspeed = 0.5\nview_radius = 2.0\n"
        'strategy = "random"\n[food]\npositions = [[18.0, 9.0]]\nquantity = 1\n'
        "[run]\nsteps = 20\n"
    )
    return str(path)


def test_the_file_is_the_terrain_and_its_size_the_scenarios(tmp_path):
    path = write(tmp_path, 'file = "maps/map.geojson"', valid())
    scenario = load_scenario(path)
    assert (scenario.terrain.width, scenario.terrain.height) == (20.0, 10.0)
    terrain = make_terrain(scenario.terrain, scenario.run.seed)
    assert terrain.n_obstacles == 3
    assert check_scenario(scenario) == []
    model = ColonyModel.from_scenario(scenario)
    np.testing.assert_array_equal(model.terrain.vertices, terrain.vertices)
    assert main(["run", path, "--out", str(tmp_path / "out")]) == 0
    assert main(["validate", path]) == 0


@pytest.mark.parametrize(
    ("terrain", "geo", "match"),
    [
        ('file = "maps/none.geojson"', None, "terrain.file: "),
        ('file = "maps/map.geojson"', {"type": "FeatureCollection"}, "terrain.file: "),
        ('file = "maps/map.geojson"\ncircles = 5', valid(), "terrain.circles: not used"),
        ('file = "maps/map.geojson"\nwidth = 30.0', valid(), "terrain.width: "),
    ],
)
def test_a_bad_terrain_file_is_named(tmp_path, terrain, geo, match):
    path = write(tmp_path, terrain, geo)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert any(p.startswith(match) for p in info.value.problems), info.value.problems
    assert main(["run", path, "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


def test_a_feature_problem_in_the_file_names_the_feature(tmp_path):
    geo = valid()
    geo["features"][1]["geometry"]["coordinates"] = [[1.0, 2.0]]
    path = write(tmp_path, 'file = "maps/map.geojson"', geo)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    (problem,) = info.value.problems
    assert problem.startswith("terrain.file: ") and "features[1]" in problem


def test_settings_without_a_file_are_dumped_as_before():
    scenario = load_scenario("scenarios/quickstart.toml")
    assert "file" not in scenario.model_dump(mode="json")["terrain"]


def test_set_overrides_a_scenario_whose_terrain_is_a_file(tmp_path, capsys):
    """``--set`` re-validates only what the scenario set: the generator's defaults must not come
    back beside the file (they did: every generator parameter was refused as 'not used')."""
    path = write(tmp_path, 'file = "maps/map.geojson"', valid())
    out = tmp_path / "out"
    assert main(["run", path, "--out", str(out), "--set", "colony.foragers=3"]) == 0, (
        capsys.readouterr().err
    )
    settings = json.loads((out / "summary.json").read_text())["settings"]
    assert settings["colony"]["foragers"] == 3
    assert settings["terrain"]["file"].endswith("map.geojson")
