"""Food patches: placement in reachable free space, regrowth, taking, who sees a patch."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.distance import pdist, squareform

from colony.community.food import (
    FoodPatch,
    FoodPlacementError,
    FoodSupply,
    check_positions,
    place_patches,
)
from colony.community.model import make_terrain
from tests.community._worlds import SMALL, one_box, walled


@pytest.fixture(scope="module")
def terrain():
    return make_terrain(SMALL, 3)


def test_regrowth_accumulates_fractions_and_stops_at_the_initial_quantity():
    patch = FoodPatch(0, (1.0, 1.0), initial=5, quantity=5, regrowth=0.4)
    assert patch.take(3) == 3
    assert patch.quantity == 2
    added = [patch.regrow() for _ in range(10)]
    assert added[:5] == [0, 0, 1, 0, 1]  # 0.4, 0.8, 1.2 -> 1, 0.6, 1.0 -> 1
    assert patch.quantity == 5  # capped
    assert patch.regrown == 3
    assert patch.regrow() == 0


def test_take_never_goes_below_zero():
    patch = FoodPatch(0, (1.0, 1.0), initial=2, quantity=2)
    assert patch.take(5) == 2
    assert patch.take(1) == 0
    assert (patch.quantity, patch.taken) == (0, 2)


@pytest.mark.parametrize("placement", ["random", "clustered"])
def test_patches_lie_in_reachable_free_space_away_from_the_nest(terrain, placement):
    nest = (200.0, 200.0)
    placed = place_patches(
        terrain, nest, 9, rng=np.random.default_rng(1), placement=placement, min_distance=60.0
    )
    assert len(placed.positions) == 9
    for p in placed.positions:
        assert terrain.in_bounds(p)
        assert not terrain.contains(p)
        assert math.dist(p, nest) >= 60.0
        assert math.isfinite(terrain.shortest_path(nest, p)[0])
    again = place_patches(
        terrain, nest, 9, rng=np.random.default_rng(1), placement=placement, min_distance=60.0
    )
    assert again == placed


def test_clustered_patches_are_closer_together_than_random_ones(terrain):
    def nearest_neighbour_gap(placement):
        gaps = []
        for seed in range(4):
            placed = place_patches(
                terrain, (200.0, 200.0), 9, rng=np.random.default_rng(seed), placement=placement
            )
            d = squareform(pdist(np.array(placed.positions)))
            np.fill_diagonal(d, np.inf)
            gaps.append(d.min(axis=1).mean())
        return np.mean(gaps)

    assert nearest_neighbour_gap("clustered") < 0.5 * nearest_neighbour_gap("random")


def test_unreachable_draws_are_reported_and_never_used():
    terrain = walled()
    nest = (100.0, 100.0)
    placed = place_patches(terrain, nest, 12, rng=np.random.default_rng(0))
    assert len(placed.unreachable) > 0  # the enclosure is 16 % of the terrain
    for p in placed.unreachable:
        assert 300 <= p[0] <= 700 and 300 <= p[1] <= 700
    for p in placed.positions:
        assert math.isfinite(terrain.shortest_path(nest, p)[0])


def test_placement_that_cannot_succeed_names_the_field():
    with pytest.raises(FoodPlacementError) as info:
        place_patches(one_box(), (10.0, 10.0), 3, rng=np.random.default_rng(0), min_distance=1e4)
    (problem,) = info.value.problems
    assert problem.startswith("food.patches:")


def test_given_positions_are_checked_one_by_one():
    terrain = walled()
    problems = check_positions(terrain, (100.0, 100.0), [(900, 900), (275, 500), (500, 500)])
    assert problems == [
        "food.positions[1]: inside an obstacle (got [275.0, 500.0])",
        "food.positions[2]: not reachable from the nest (got [500.0, 500.0])",
    ]


def test_a_patch_is_seen_within_the_view_radius_on_a_free_sight_line():
    terrain = one_box()  # square [70, 130]^2
    supply = FoodSupply([(100.0, 20.0), (100.0, 180.0), (180.0, 100.0)], quantity=3)
    # From (100, 40): patch 0 at 20, patch 1 behind the box, patch 2 at about 100.
    assert supply.visible_from(terrain, (100.0, 40.0), 30.0) == [0]
    assert supply.visible_from(terrain, (100.0, 40.0), 200.0) == [0, 2]
    assert supply.visible_from(terrain, (150.0, 100.0), 40.0) == [2]
    assert supply.initial == 9 and supply.remaining == 9


def test_supply_features_carry_the_counts():
    supply = FoodSupply([(1.0, 2.0)], quantity=4, regrowth=0.5)
    supply[0].take(3)
    (feature,) = supply.features()
    assert feature["geometry"] == {"type": "Point", "coordinates": [1.0, 2.0]}
    assert feature["properties"] == {
        "kind": "food",
        "id": 0,
        "patch_id": 0,
        "initial": 4,
        "remaining": 1,
        "taken": 3,
        "regrown": 0,
        "regrowth": 0.5,
    }


@pytest.mark.parametrize("regrowth", [0.0, 0.3])
def test_supply_totals_are_the_sums_over_the_patches(regrowth):
    """The running totals the model reads every step: what summing over the patches gives,
    after any takes and regrowth steps."""
    rng = np.random.default_rng(4)
    supply = FoodSupply([(float(i), 1.0) for i in range(7)], quantity=5, regrowth=regrowth)
    assert supply.regrows == (regrowth > 0)
    for _ in range(60):
        if rng.random() < 0.5:
            supply[int(rng.integers(7))].take(int(rng.integers(0, 4)))
        added = supply.regrow()
        assert supply.remaining == sum(p.quantity for p in supply.patches)
        assert supply.regrown == sum(p.regrown for p in supply.patches)
        assert added >= 0
    assert supply.initial == 35
    assert (supply.regrown > 0) == (regrowth > 0)
