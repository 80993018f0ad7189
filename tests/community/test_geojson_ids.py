"""A run's terrain.geojson (issue 17, item 12): feature ids unique across obstacles, nest and
patches (GDAL took the duplicated ``id = 0`` for a broken FID), and the round trip still exact."""

from __future__ import annotations

import json

from colony.community.model import ColonyModel
from colony.terrain import Terrain
from tests.community._worlds import SMALL


def test_feature_ids_are_unique_and_the_round_trip_exact():
    model = ColonyModel(foragers=2, strategy="random", max_steps=30, seed=4, terrain=SMALL)
    model.run_model()
    text = model.terrain.to_geojson(model.geojson_features())
    features = json.loads(text)["features"]
    ids = [f["properties"]["id"] for f in features]
    assert all(type(i) is int for i in ids)
    assert sorted(ids) == list(range(len(features)))  # unique, and 0..n-1 in file order
    assert ids == list(range(len(features)))
    kinds = [f["properties"]["kind"] for f in features]
    m = model.terrain.n_obstacles
    assert kinds == ["obstacle"] * m + ["nest"] + ["food"] * len(model.food.patches)
    food = [f["properties"] for f in features if f["properties"]["kind"] == "food"]
    assert [p["patch_id"] for p in food] == [p.id for p in model.food.patches]  # as in trips.csv
    back = Terrain.from_geojson(text)
    assert back.to_geojson(model.geojson_features()) == text
