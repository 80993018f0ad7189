"""The explorer on 200 random generated terrains, with the view radius near the speed and far
above it: every goal reached in bounded steps, every step free, every way home the known optimum.

Terrains: the paper's generator on 400 x 400 with up to 18 circles (fixed seeds 0-199); start
and goal are random free points (on a valid terrain every free point is reachable). The step bound
stated and checked is ``20 L / speed + 200`` steps for a goal whose true shortest path has length
``L`` (the explorer walks at ``speed`` per step).
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from colony.explorer import Explorer, ExplorerStatus
from colony.terrain import TerrainParams, generate_terrain
from tests.explorer.test_explorer import run, steps_free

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
SEEDS = 200
CHUNK = 25


def step_bound(length: float) -> float:
    """The stated bound: ``20 L / speed + 200`` steps."""
    return 20.0 * length / SPEED + 200.0


def free_point(terrain, rng) -> np.ndarray:
    while True:
        p = rng.uniform(0.0, 400.0, 2)
        if not terrain.contains(p):
            return p


def trip(seed: int, ratio: float, replan: str) -> dict:
    """Out to a random goal and home again; what the assertions need."""
    terrain = generate_terrain(PARAMS, seed)
    rng = np.random.default_rng(10_000 + seed)
    start, goal = free_point(terrain, rng), free_point(terrain, rng)
    true, _ = terrain.shortest_path(start, goal)
    ex = Explorer(terrain, start, speed=SPEED, view_radius=SPEED * ratio, replan=replan)
    ex.go_to(goal)
    out = run(ex, limit=int(step_bound(true)) + 1)
    res = {
        "seed": seed,
        "status": ex.status,
        "steps": ex.steps,
        "bound": step_bound(true),
        "out_free": steps_free(terrain, out),
        "out_ratio": ex.distance_walked / true if true > 0 else 1.0,
    }
    if ex.status is not ExplorerStatus.REACHED:
        return res
    # Home: the walk equals networkx on the link graph plus the temporary end links.
    here = tuple(map(float, ex.position))
    home = tuple(map(float, start))
    g = ex.link_graph()
    g.add_weighted_edges_from(("S", u, w) for u, w in ex.end_links(here).items())
    g.add_weighted_edges_from((u, "H", w) for u, w in ex.end_links(home).items())
    direct = ex.direct_link(here, home)
    if direct is not None:
        g.add_edge("S", "H", weight=direct)
    expect = nx.shortest_path_length(g, "S", "H", weight="weight")
    before = ex.distance_walked
    length = ex.return_home(home)
    back = run(ex, limit=ex.steps + int(4 * length / SPEED) + 10)
    walked = ex.distance_walked - before
    res.update(
        home_status=ex.status,
        known=length,
        expect=expect,
        walked=walked,
        true_home=true,
        back_free=steps_free(terrain, back),
    )
    return res


@pytest.mark.parametrize("chunk", range(SEEDS // CHUNK))
@pytest.mark.parametrize(("ratio", "replan"), [(1.5, "eager"), (20.0, "eager"), (1.5, "lazy")])
def test_random_terrains_reach_every_goal_and_come_home_by_the_known_optimum(ratio, replan, chunk):
    seeds = range(chunk * CHUNK, (chunk + 1) * CHUNK)
    if replan == "lazy":
        seeds = seeds[::5]  # the lazy policy on a fifth of the set
    for seed in seeds:
        r = trip(seed, ratio, replan)
        assert r["status"] is ExplorerStatus.REACHED, r
        assert r["steps"] <= r["bound"], r
        assert r["out_free"], r
        assert r["home_status"] is ExplorerStatus.REACHED, r
        assert r["known"] == pytest.approx(r["expect"], rel=1e-12), r
        assert abs(r["walked"] - r["known"]) <= 1e-9 * max(r["known"], 1.0), r
        assert r["walked"] >= r["true_home"] - 1e-9, r
        assert r["back_free"], r
        assert math.isfinite(r["out_ratio"])
