"""Scenario files: validation names the field of every problem."""

from __future__ import annotations

import pytest

from colony.scenario import Scenario, ScenarioError, load_scenario, parse_scenario

SCENARIOS = ["quickstart", "figure2a", "figure2b", "figure2c"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_shipped_scenarios_load(name):
    scenario = load_scenario(f"scenarios/{name}.toml")
    assert isinstance(scenario, Scenario)
    assert scenario.name == name


def test_every_problem_is_reported_by_name():
    data = {
        "terrain": {"widht": 10.0, "link_probability": 1.5, "hull_k": 2},
        "run": {"seed": "x"},
    }
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    fields = [p.split(":")[0] for p in info.value.problems]
    assert fields == ["terrain.link_probability", "terrain.hull_k", "terrain.widht", "run.seed"]
    assert "unknown key" in info.value.problems[2]


def test_min_above_max_names_the_field():
    with pytest.raises(ScenarioError) as info:
        parse_scenario({"terrain": {"min_diameter": 80.0, "max_diameter": 50.0}})
    (problem,) = info.value.problems
    assert problem.startswith("terrain.max_diameter:")
    assert "min_diameter" in problem


def test_name_defaults_to_file_stem(tmp_path):
    path = tmp_path / "my-run.toml"
    path.write_text("[run]\nseed = 3\n")
    scenario = load_scenario(path)
    assert scenario.name == "my-run"
    assert scenario.run.seed == 3


def test_empty_file_is_an_error(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text("")
    with pytest.raises(ScenarioError, match="empty"):
        load_scenario(path)
