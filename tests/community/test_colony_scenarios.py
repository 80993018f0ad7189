"""Scenario tables of the colony ([colony], [food], [run]) and `check_scenario`."""

from __future__ import annotations

import numpy as np
import pytest

from colony.community.model import ColonyModel, make_terrain, setup_world
from colony.scenario import ScenarioError, check_scenario, load_scenario, parse_scenario

SHIPPED = ["quickstart", "valley", "islands", "maze", "big-colony"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_colony_scenarios_load_and_check(name):
    scenario = load_scenario(f"scenarios/{name}.toml")
    assert scenario.name == name
    assert check_scenario(scenario) == []


def test_big_colony_has_a_hundred_foragers_and_maze_one_chain():
    assert load_scenario("scenarios/big-colony.toml").colony.foragers == 100
    assert load_scenario("scenarios/maze.toml").terrain.link_probability == 1.0


def test_scenario_tables_reach_the_model():
    scenario = parse_scenario(
        {
            "colony": {
                "foragers": 3,
                "speed": 2.5,
                "view_radius": 20.0,
                "strategy": "bug2",
                "sharing": "patches",
                "capacity": 2,
            },
            "food": {"patches": 2, "quantity": 7, "placement": "clustered", "regrowth": 0.5},
            "run": {"seed": 4, "steps": 9},
            "terrain": {"width": 300.0, "height": 300.0, "circles": 6},
        }
    )
    model = ColonyModel.from_scenario(scenario)
    assert (model.n_foragers, model.speed, model.view_radius, model.strategy) == (
        3,
        2.5,
        20.0,
        "bug2",
    )
    assert (model.sharing, model.capacity, model.max_steps) == ("patches", 2, 9)
    assert [p.initial for p in model.food.patches] == [7, 7]
    assert model.food.patches[0].regrowth == 0.5
    assert model.terrain is make_terrain(scenario.terrain, 4)
    model.run_model()
    assert model.steps == 9


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"colony": {"strategy": "explorr"}}, "colony.strategy"),
        ({"colony": {"sharing": "all"}}, "colony.sharing"),
        ({"colony": {"replan": "never"}}, "colony.replan"),
        ({"food": {"placement": "grid"}}, "food.placement"),
        ({"colony": {"foragers": -3}}, "colony.foragers"),
        ({"colony": {"foragers": 10**12}}, "colony.foragers"),
        ({"colony": {"speed": 5.0, "view_radius": 5.0}}, "colony.view_radius"),
        ({"colony": {"speed": 1e300}}, "colony.speed"),
        ({"colony": {"capacity": 0}}, "colony.capacity"),
        ({"colony": {"nest": [10.0, 5000.0]}}, "colony.nest"),
        ({"food": {"quantity": "lots"}}, "food.quantity"),
        ({"food": {"regrowth": -1.0}}, "food.regrowth"),
        ({"food": {"positions": [[1.0, 2.0]], "patches": 3}}, "food.patches"),
        ({"food": {"positions": [[-1.0, 2.0]]}}, "food.positions[0]"),
        ({"food": {"patchs": 3}}, "food.patchs"),
    ],
)
def test_each_problem_names_its_field(data, field):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    (problem,) = info.value.problems
    assert problem.startswith(f"{field}:")


def test_several_problems_give_one_message_each():
    with pytest.raises(ScenarioError) as info:
        parse_scenario({"colony": {"foragers": 0, "strategy": "ants"}, "food": {"extra": 1}})
    fields = sorted(p.split(":")[0] for p in info.value.problems)
    assert fields == ["colony.foragers", "colony.strategy", "food.extra"]


def test_check_scenario_finds_a_nest_inside_an_obstacle():
    base = load_scenario("scenarios/quickstart.toml")
    terrain = make_terrain(base.terrain, base.run.seed)
    inside = terrain.obstacles[3].representative_point()
    data = base.model_dump()
    data["colony"]["nest"] = [inside.x, inside.y]
    problems = check_scenario(parse_scenario(data))
    assert len(problems) == 1
    assert problems[0].startswith("colony.nest: inside an obstacle")


def test_check_scenario_checks_given_food_positions():
    base = load_scenario("scenarios/quickstart.toml")
    terrain = make_terrain(base.terrain, base.run.seed)
    inside = terrain.obstacles[0].representative_point()
    data = base.model_dump()
    data["food"]["positions"] = [[10.0, 990.0], [inside.x, inside.y]]
    data["food"].pop("patches")
    problems = check_scenario(parse_scenario(data))
    assert problems == [f"food.positions[1]: inside an obstacle (got {[inside.x, inside.y]})"]


def test_check_scenario_reports_patches_that_cannot_be_placed():
    data = load_scenario("scenarios/quickstart.toml").model_dump()
    data["food"]["min_distance"] = 5000.0
    (problem,) = check_scenario(parse_scenario(data))
    assert problem.startswith("food.patches:")


def test_check_scenario_sees_what_the_model_will_set_up():
    # check_scenario sets the world up with np.random.default_rng(seed), as Mesa seeds the
    # model's rng; the world does not depend on the strategy.
    scenario = load_scenario("scenarios/quickstart.toml")
    colony, food = scenario.colony, scenario.food
    nest, placement = setup_world(
        make_terrain(scenario.terrain, scenario.run.seed),
        rng=np.random.default_rng(scenario.run.seed),
        nest=colony.nest,
        speed=colony.speed,
        view_radius=colony.view_radius,
        food_patches=food.patches,
        food_placement=food.placement,
    )
    for strategy in ("omniscient", "bug2"):
        model = ColonyModel.from_scenario(scenario, strategy=strategy, max_steps=1)
        assert model.nest == nest
        assert tuple(p.position for p in model.food.patches) == placement.positions
