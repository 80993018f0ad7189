"""A forager goes back to known food by the shortest known path (issue 16, item 1).

The terrain: a wall between the nest and patch A, open ground between the nest and patch B. A
is the Euclidean-nearest patch, B the nearest by known path. The forager's memory is taught by
walking its explorer (out to B and back, out round the wall to A and back); then it is told of
the patches and leaves the nest. Expected lengths come from the oracle
(`tests.oracles.known_graph`), which rebuilds the known graph from the memory by the definition.
"""

from __future__ import annotations

import math

import pytest

from colony.community.agents import ForagerState, Sighting
from colony.community.model import ColonyModel
from colony.explorer import ExplorerStatus
from colony.terrain import Terrain
from tests.oracles.known_graph import known_optimum

NEST = (40.0, 150.0)
A = (110.0, 150.0)  # behind the wall: 70 away, about 240 round it
B = (40.0, 20.0)  # in the open: 130 away
C = (260.0, 270.0)  # far beyond the wall, never explored
WALL = [(60.0, 30.0), (75.0, 30.0), (75.0, 250.0), (60.0, 250.0)]
SPEED, RADIUS = 4.0, 20.0


def model(strategy: str = "explorer") -> ColonyModel:
    terrain = Terrain.from_polygons([WALL], 300.0, 300.0)
    return ColonyModel(
        foragers=1,
        speed=SPEED,
        view_radius=RADIUS,
        strategy=strategy,
        food_positions=[A, B, C],
        food_quantity=5,
        terrain=terrain,
        nest=NEST,
        max_steps=2000,
        seed=1,
    )


def walk(ex, start) -> None:
    start()
    while ex.status is ExplorerStatus.MOVING:
        ex.step()
    assert ex.status is ExplorerStatus.REACHED


def teach(m: ColonyModel) -> None:
    """Walk the forager's explorer to B and home, then round the wall to A and home."""
    ex = m.foragers[0].navigator.explorer
    for patch in (B, A):
        walk(ex, lambda p=patch: ex.go_to(p))
        walk(ex, lambda: ex.return_home(NEST))
    assert tuple(map(float, ex.position)) == NEST


def leave_for(m: ColonyModel, patches: list[int]):
    """Tell the forager of the patches, let it leave the nest; its first trip."""
    forager = m.foragers[0]
    forager.known = {i: Sighting(m.food[i].quantity, m.steps) for i in patches}
    forager.state = ForagerState.DEPOSIT  # at the nest, ready to leave
    while not m.trips and m.running:
        m.step()
    assert m.trips
    return m.trips[0]


def oracle(m: ColonyModel, a, b) -> float:
    """The definition's shortest known path a -> b in the forager's memory (bracket checked)."""
    lo, hi, tol = known_optimum(m.foragers[0].navigator.memory, RADIUS, a, b)
    assert hi == lo or hi - lo <= 10 * tol  # the bracket is tight (or both inf)
    return hi


def test_the_patch_nearest_by_known_path_not_the_euclidean_nearest():
    m = model()
    teach(m)
    to_a, to_b = oracle(m, NEST, A), oracle(m, NEST, B)
    assert math.dist(NEST, A) < math.dist(NEST, B)  # A is the Euclidean-nearest ...
    assert to_b < to_a  # ... and the farther one by known path
    trip = leave_for(m, [0, 1])
    assert trip.patch_id == 1  # B
    assert trip.out_route == "known"
    assert trip.out_length == pytest.approx(to_b, rel=1e-9)


def test_the_walk_to_a_known_patch_is_the_known_path():
    """Round the wall to A: the walk out equals the definition's known optimum (as home)."""
    m = model()
    teach(m)
    expect = oracle(m, NEST, A)
    assert expect > math.dist(NEST, A) + 100  # round the wall, not straight
    trip = leave_for(m, [0])
    assert trip.patch_id == 0
    assert trip.out_route == "known"
    assert trip.out_length == pytest.approx(expect, rel=1e-9)


def test_no_known_path_goes_optimistically():
    """Told of a patch in ground it never saw: no known path, so through the unknown."""
    m = model()
    teach(m)
    assert math.isinf(oracle(m, NEST, C))
    trip = leave_for(m, [2])
    assert trip.patch_id == 2
    assert trip.out_route == "optimistic"


def test_a_patch_with_a_known_path_comes_before_one_without():
    """Told of A (a known path round the wall) and C (none): A first."""
    m = model()
    teach(m)
    trip = leave_for(m, [0, 2])
    assert trip.patch_id == 0
    assert trip.out_route == "known"


@pytest.mark.parametrize("strategy", ["random", "bug2", "omniscient"])
def test_every_strategy_says_how_it_went(strategy):
    m = model(strategy)
    trip = leave_for(m, [0])
    assert trip.patch_id == 0
    expect = {"bug2": "optimistic", "omniscient": "known"}.get(strategy)
    if expect is not None:
        assert trip.out_route == expect
    else:
        assert trip.out_route in ("known", "optimistic")
