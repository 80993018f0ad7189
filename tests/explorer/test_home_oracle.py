"""The way home against an independent oracle (`tests.oracles.known_graph`), on random states.

Each state: an explorer on a random generated terrain walks to a few random goals, the last one
its pickup point, and goes home to where it started. The oracle rebuilds the known graph from
the memory's nodes and capsules by the definition, with shapely, and runs networkx Dijkstra; it
brackets the definition's optimum between a generous and a strict form (see the oracle). The code's
known optimum (`Explorer.return_home`) must lie in the bracket, the walk home must equal it, and
the bracket must be tight in most states (else the check would say little). Nothing of the
expected value comes from the code's link graph or end links: a link the code drops, or one it
adds that the definition does not have, shows as a known optimum outside the bracket.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from colony.explorer import Explorer, ExplorerStatus
from colony.terrain import TerrainParams, generate_terrain
from tests.oracles.known_graph import known_optimum

PARAMS = TerrainParams(
    width=400.0,
    height=400.0,
    circles=18,
    min_diameter=30.0,
    max_diameter=90.0,
    min_gap=10.0,
    penetration=10.0,
    max_failures=60,
)
SPEED = 2.0
RATIOS = (1.5, 5.0, 20.0)  # view radius over speed
LEGS = 3  # goals walked to before going home (the last is the pickup point)


@dataclass(frozen=True)
class State:
    """One explorer's way home, as the code and the oracle see it."""

    seed: int
    ratio: float
    code: float  # the code's known optimum (`return_home`)
    walked: float  # the length walked home
    lower: float  # the oracle's bracket of the definition's optimum
    upper: float
    points: float  # the oracle's optimum with every two known points linked (`all_points`)
    tol: float


def free_point(terrain, rng) -> tuple[float, float]:
    while True:
        p = rng.uniform(0.0, 400.0, 2)
        if not terrain.contains(p):
            return (float(p[0]), float(p[1]))


def state(seed: int) -> State:
    """Out through ``LEGS`` random goals, then home; the code's and the oracle's answers."""
    ratio = RATIOS[seed % len(RATIOS)]
    terrain = generate_terrain(PARAMS, seed)
    rng = np.random.default_rng(70_000 + seed)
    home = free_point(terrain, rng)
    ex = Explorer(terrain, home, speed=SPEED, view_radius=SPEED * ratio)
    for _ in range(LEGS):
        ex.go_to(free_point(terrain, rng))
        limit = ex.steps + 3000
        while ex.status is ExplorerStatus.MOVING and ex.steps < limit:
            ex.step()
        assert ex.status is ExplorerStatus.REACHED, seed
    pickup = tuple(map(float, ex.position))
    lower, upper, tol = known_optimum(ex.memory, ex.view_radius, pickup, home)
    points, _, _ = known_optimum(ex.memory, ex.view_radius, pickup, home, all_points=True)
    before = ex.distance_walked
    code = ex.return_home(home)
    limit = ex.steps + 5000
    while ex.status is ExplorerStatus.MOVING and ex.steps < limit:
        ex.step()
    assert ex.status is ExplorerStatus.REACHED, seed
    return State(seed, ratio, code, ex.distance_walked - before, lower, upper, points, tol)


def check(states: list[State]) -> None:
    """The assertions over a batch of states (messages name the seeds)."""
    slack = [10 * s.tol for s in states]
    below = [s.seed for s, e in zip(states, slack, strict=True) if s.code < s.lower - e]
    above = [s.seed for s, e in zip(states, slack, strict=True) if s.code > s.upper + e]
    assert not below, f"known optimum shorter than the definition allows: seeds {below}"
    assert not above, f"known optimum longer than the definition's: seeds {above}"
    off = [s.seed for s in states if abs(s.walked - s.code) > 1e-9 * max(1.0, s.code)]
    assert not off, f"walk home differs from the known optimum: seeds {off}"
    assert all(math.isfinite(s.code) for s in states)
    # Linking every two known points can only shorten the way (the code's graph is part of it).
    longer = [s.seed for s, e in zip(states, slack, strict=True) if s.points > s.code + e]
    assert not longer, f"all-points optimum longer than the code's: seeds {longer}"
    tight = sum(s.upper - s.lower <= e for s, e in zip(states, slack, strict=True))
    assert tight >= 0.9 * len(states), f"the oracle's bracket is tight in {tight}/{len(states)}"


def test_way_home_equals_the_oracle_optimum_on_random_states():
    """A quick batch (12 states, all three view radii)."""
    check([state(seed) for seed in range(12)])


@pytest.mark.slow
def test_way_home_equals_the_oracle_optimum_on_120_random_states():
    """The issue's 100 states and more (other seeds than the quick batch)."""
    check([state(seed) for seed in range(1000, 1120)])
