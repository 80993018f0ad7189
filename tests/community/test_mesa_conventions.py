"""ColonyModel as a Mesa user drives it: `mesa.batch_run`, their own loop, ``seed``/``rng``."""

from __future__ import annotations

import math

import mesa
import numpy as np
import pytest

from colony.community.agents import ForagerState
from colony.community.model import ColonyModel
from tests.community._worlds import SMALL

WORLD = {
    "foragers": 3,
    "speed": 3.0,
    "view_radius": 25.0,
    "food_patches": 4,
    "food_quantity": 6,
    "terrain": SMALL,
    "terrain_seed": 3,
    "strategy": "omniscient",
    "seed": 0,
}


def model_values(model: ColonyModel) -> dict[str, object]:
    """Every model column, rebuilt from the model's own attributes (not from its reporters)."""
    values: dict[str, object] = {
        "food_delivered": model.food_delivered,
        "food_remaining": model.food.remaining,
        "food_carried": sum(f.carrying for f in model.foragers),
        "food_regrown": model.food.regrown,
        "coverage": model.coverage,
        "trips_completed": len(model.trips),
        "mean_return_ratio": model.mean_return_ratio,
        "distance_walked": sum(f.distance_walked for f in model.foragers),
        "food_per_distance": model.food_per_distance,
        "food_per_forager_step": model.food_per_forager_step,
    }
    for state in ForagerState:
        values[f"foragers_{state.value}"] = sum(1 for f in model.foragers if f.state is state)
    return values


def agent_values(model: ColonyModel) -> dict[int, dict[str, object]]:
    return {
        int(f.unique_id): {
            "x": f.xy[0],
            "y": f.xy[1],
            "state": f.state.value,
            "forager_distance_walked": f.distance_walked,
            "forager_food_delivered": f.food_delivered,
        }
        for f in model.foragers
    }


def same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(b, str) or isinstance(a, str):
        return a == b
    return a == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_every_model_column_of_a_batch_run_row_is_the_model_value_at_that_step():
    steps = 200
    rows = mesa.batch_run(
        ColonyModel,
        {k: [v] for k, v in WORLD.items()},
        data_collection_period=1,
        max_steps=steps,
        display_progress=False,
    )
    plain = ColonyModel(**WORLD)
    expected = [(model_values(plain), agent_values(plain))]
    for _ in range(steps):
        plain.step()
        expected.append((model_values(plain), agent_values(plain)))
    # A total that no single forager's count equals (what Mesa's merge used to report).
    assert plain.food_delivered > max(f.food_delivered for f in plain.foragers)
    assert set(plain.datacollector.model_reporters) == set(expected[0][0])
    assert sorted({r["Step"] for r in rows}) == list(range(steps + 1))
    assert len(rows) == (steps + 1) * WORLD["foragers"]
    for row in rows:
        for name, value in expected[row["Step"]][0].items():
            assert same(row[name], value), (row["Step"], name, row[name], value)
    for row in rows:
        for name, value in expected[row["Step"]][1][row["AgentID"]].items():
            assert same(row[name], value), (row["Step"], row["AgentID"], name)


def test_batch_run_max_steps_is_the_limit():
    """No step limit of the model's own caps a batch run or a user's loop."""
    world = {**WORLD, "foragers": 1, "strategy": "random", "food_quantity": 1000}
    rows = mesa.batch_run(
        ColonyModel, {k: [v] for k, v in world.items()}, max_steps=1100, display_progress=False
    )
    assert [r["Step"] for r in rows] == [1100]
    model = ColonyModel(**world)
    while model.running and model.steps < 1100:
        model.step()
    assert model.steps == 1100 and model.running
    # An explicit limit still ends the run there (as a scenario's run.steps does).
    model = ColonyModel(**world, max_steps=50)
    while model.running:
        model.step()
    assert model.steps == 50


def run_of(model: ColonyModel, steps: int = 60) -> tuple[np.ndarray, list, list]:
    for _ in range(steps):
        model.step()
    return model.trajectories, model.trips, model.food.features()


def test_rng_works_as_on_mesa_model_with_the_reproducibility_of_seed():
    world = {k: v for k, v in WORLD.items() if k not in ("seed", "terrain_seed")}
    world["strategy"] = "random"
    by_seed = ColonyModel(**world, seed=7)
    by_rng = ColonyModel(**world, rng=7)
    assert by_rng.terrain.to_geojson() == by_seed.terrain.to_geojson()
    a, b = run_of(by_seed), run_of(by_rng)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2]
    # A Generator as rng: the same stream as the seed it was made from (its terrain seed given).
    by_gen = ColonyModel(**world, rng=np.random.default_rng(7), terrain_seed=7)
    c = run_of(by_gen)
    assert np.array_equal(a[0], c[0]) and a[1] == c[1]
    other = run_of(ColonyModel(**world, rng=8))
    assert not np.array_equal(a[0], other[0])
    with pytest.raises(ValueError, match="rng"):
        ColonyModel(**world, seed=1, rng=1)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_the_defaults_deliver_food_within_200_steps(seed):
    """A first batch_run with every default shows foraging, not 200 empty steps."""
    model = ColonyModel(seed=seed)
    while model.running and model.steps < 200:
        model.step()
    assert model.food_delivered > 0
    assert len(model.trips) > 0
