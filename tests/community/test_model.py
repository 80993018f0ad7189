"""ColonyModel: Mesa conventions, batch runs, trips, conservation, coverage, efficiency."""

from __future__ import annotations

import math

import mesa
import numpy as np
import pytest

from colony.community.agents import Forager, ForagerState
from colony.community.metrics import TRIP_COLUMNS, coverage_of_capsules
from colony.community.model import ColonyModel, ColonySetupError, make_terrain
from colony.scenario import load_scenario
from tests.community._worlds import MODEL_KW, SMALL, bad_steps, rel, run

BUILT_IN = ["omniscient", "random", "bug2"]


def test_batch_run_works_as_it_is():
    results = mesa.batch_run(
        ColonyModel,
        parameters={"foragers": [1, 4], "strategy": ["explorer", "random"]},
        iterations=2,
        max_steps=300,
        display_progress=False,
    )
    runs = {r["RunId"] for r in results}
    assert len(runs) == 2 * 2 * 2
    last = [
        r
        for r in results
        if r["Step"] == max(q["Step"] for q in results if q["RunId"] == r["RunId"])
    ]
    assert {(r["foragers"], r["strategy"]) for r in last} == {
        (n, s) for n in (1, 4) for s in ("explorer", "random")
    }
    for r in results:
        for key in (
            "food_delivered",
            "food_remaining",
            "coverage",
            "trips_completed",
            "mean_return_ratio",
            "foragers_explore",
            "x",
            "y",
            "state",
            "distance_walked",
            "AgentID",
        ):
            assert key in r
        assert 0.0 < r["coverage"] <= 1.0
        assert r["Step"] <= 300
    per_run = {}
    for r in results:
        per_run.setdefault(r["RunId"], set()).add(r["AgentID"])
    assert sorted(len(a) for a in per_run.values()) == [1] * 4 + [4] * 4


def test_randomness_comes_only_from_the_seed():
    a = run(strategy="random", seed=5, max_steps=150)
    b = run(strategy="random", seed=5, max_steps=150)
    c = run(strategy="random", seed=6, max_steps=150)
    assert np.array_equal(a.trajectories, b.trajectories)
    assert a.trips == b.trips
    assert not np.array_equal(a.trajectories, c.trajectories)
    assert a.food.features() == b.food.features()


def test_every_parameter_has_a_default_and_the_model_follows_mesa():
    model = ColonyModel(strategy="omniscient", max_steps=3, seed=1)
    assert model.n_foragers == 10 and model.speed == 4.0 and model.view_radius == 40.0
    assert len(model.agents) == 10
    assert all(isinstance(a, Forager) for a in model.agents)
    assert isinstance(model.rng, np.random.Generator)
    model.run_model()
    assert model.steps == 3 and model.running is False
    frame = model.datacollector.get_model_vars_dataframe()
    assert len(frame) == 4  # the start and every step
    agents = model.datacollector.get_agent_vars_dataframe()
    assert set(agents.columns) == {
        "x",
        "y",
        "state",
        "forager_distance_walked",
        "forager_food_delivered",
    }
    assert len(agents) == 4 * 10


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="view_radius: must be above speed"):
        ColonyModel(speed=5.0, view_radius=5.0, strategy="omniscient")
    with pytest.raises(ValueError, match="strategy"):
        ColonyModel(strategy="ants")


@pytest.mark.parametrize("strategy", [*BUILT_IN, "explorer"])
@pytest.mark.parametrize("seed", [0, 1])
def test_trips_steps_and_food_keep_their_promises(strategy, seed):
    model = run(strategy=strategy, seed=seed, regrowth=0.05 if seed else 0.0, sharing="patches")
    assert model.trips, "the test world should give some trips"
    for trip in model.trips:
        if strategy == "bug2":
            assert math.isnan(trip.known_optimal_return)  # Bug2 keeps no map
        else:
            assert rel(trip.return_length, trip.known_optimal_return) <= 1e-9
        if strategy == "omniscient":
            assert rel(trip.known_optimal_return, trip.true_optimal_return) <= 1e-9
        assert trip.return_length >= trip.true_optimal_return - 1e-9
        assert trip.depart_step < trip.pickup_step < trip.home_step
        assert trip.out_length > 0 and trip.food == 1
    tracks = model.trajectories
    for i in range(tracks.shape[1]):
        assert bad_steps(model.terrain, tracks[:, i], model.speed) == []
    frame = model.datacollector.get_model_vars_dataframe()
    initial = model.food.initial
    total = frame["food_delivered"] + frame["food_carried"] + frame["food_remaining"]
    assert (total == initial + frame["food_regrown"]).all()
    assert frame["food_delivered"].iloc[-1] == sum(t.food for t in model.trips)
    assert (np.diff(frame["coverage"]) >= 0).all()
    assert frame["trips_completed"].iloc[-1] == len(model.trips)
    states = frame[[f"foragers_{s.value}" for s in ForagerState]].sum(axis=1)
    assert (states == model.n_foragers).all()


def test_trip_rows_follow_the_columns():
    model = run(strategy="omniscient", seed=0)
    row = model.trips[0].row()
    assert len(row) == len(TRIP_COLUMNS)
    assert dict(zip(TRIP_COLUMNS, row, strict=True))["agent_id"] == model.trips[0].agent_id


def test_the_run_stops_when_all_food_is_delivered():
    model = run(strategy="omniscient", seed=2, food_patches=1, food_quantity=3, max_steps=5000)
    assert model.running is False
    assert model.steps < 5000
    assert model.food_delivered == 3 and model.food.remaining == 0 and model.food_carried == 0


def test_the_run_stops_at_the_step_limit_with_regrowth():
    model = run(
        strategy="bug2", seed=2, food_patches=1, food_quantity=1, regrowth=0.5, max_steps=120
    )
    assert model.steps == 120


def test_the_nest_is_free_near_the_centre_with_clearance():
    model = ColonyModel(**{**MODEL_KW, "strategy": "omniscient"})
    nest = model.nest
    assert not model.terrain.contains(nest)
    assert model.terrain.edges_in_circle(nest, model.view_radius / 2).size == 0
    assert math.dist(nest, (200.0, 200.0)) < 100.0
    assert all(tuple(f.position) == nest for f in model.foragers)


def test_a_nest_inside_an_obstacle_names_the_field():
    terrain = make_terrain(SMALL, 3)
    inside = terrain.obstacles[0].representative_point()
    with pytest.raises(ColonySetupError) as info:
        ColonyModel(**{**MODEL_KW, "strategy": "omniscient", "nest": (inside.x, inside.y)})
    assert info.value.problems[0].startswith("colony.nest: inside an obstacle")


def test_coverage_is_the_union_of_the_memories_capsules():
    model = run(strategy="random", seed=3, max_steps=200, coverage_every=7)
    caps = [f.navigator.memory.all_capsules() for f in model.foragers]
    # Incremental and from-scratch unions approximate the discs by different polygons: equal
    # within the buffers' approximation, and that tolerance is finer than one forager's share.
    expect = coverage_of_capsules(model.terrain, np.concatenate(caps))
    assert model.coverage == pytest.approx(expect, rel=2e-3)
    without_one = coverage_of_capsules(model.terrain, np.concatenate(caps[1:]))
    assert without_one < expect * (1 - 1e-2)
    assert 0.0 < model.coverage < 1.0


def test_coverage_without_memories_is_the_trajectories_swept_by_the_view():
    model = run(strategy="omniscient", seed=3, max_steps=100, coverage_every=1)
    tracks = model.trajectories
    radius = np.full((len(tracks) - 1, 1), model.view_radius)
    caps = [
        np.concatenate([tracks[:-1, i], tracks[1:, i], radius], axis=1)
        for i in range(model.n_foragers)
    ]
    expect = coverage_of_capsules(model.terrain, np.concatenate(caps))
    assert model.coverage == pytest.approx(expect, rel=2e-3)
    without_one = coverage_of_capsules(model.terrain, np.concatenate(caps[1:]))
    assert without_one < expect * (1 - 1e-2)


@pytest.mark.slow
def test_explorer_beats_random_and_omniscient_bounds_all_on_quickstart():
    """Food per distance over 5 seeds (issue 6): explorer > random; omniscient bounds them all."""
    scenario = load_scenario("scenarios/quickstart.toml")
    efficiency = {}
    for strategy in (*BUILT_IN, "explorer"):
        food = distance = 0.0
        for seed in range(5):
            model = ColonyModel.from_scenario(
                scenario, strategy=strategy, seed=seed, max_steps=1000, coverage_every=1000
            )
            model.run_model()
            food += model.food_delivered
            distance += model.distance_walked
        efficiency[strategy] = food / distance
    assert efficiency["explorer"] > efficiency["random"]
    for other in ("explorer", "random", "bug2"):
        assert efficiency["omniscient"] >= efficiency[other]


def test_the_terrain_can_be_loaded_from_geojson(tmp_path):
    first = ColonyModel(foragers=2, strategy="omniscient", max_steps=5, seed=3)
    path = tmp_path / "terrain.geojson"
    path.write_text(first.terrain.to_geojson(first.geojson_features()))
    again = ColonyModel(foragers=2, strategy="omniscient", max_steps=5, seed=3, terrain=str(path))
    np.testing.assert_array_equal(again.terrain.vertices, first.terrain.vertices)
    assert again.terrain.to_geojson() == first.terrain.to_geojson()
