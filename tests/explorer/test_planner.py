"""The path manager (paper, section 5): temporary nodes, next-to-last checks, edge following.

Named after the paper's figures: figure 13 (temporary start and goal nodes beat snapping to the
nearest nodes) and figure 16 (sliding along an edge without re-planning at every cut node).
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from colony.explorer import Explorer, ExplorerStatus, KnownParts, PathManager, TerrainMemory
from colony.explorer.links import LinkGraph
from colony.explorer.planner import NO_ROUTE, shortest_through
from colony.terrain import Terrain, TerrainParams, generate_terrain
from tests.explorer.test_links import walk

SMALL = TerrainParams(
    width=300, height=300, circles=12, min_diameter=30, max_diameter=80, min_gap=10, penetration=10
)
BOX = [(40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0)]
WALL = [(50.0, 100.0), (450.0, 100.0), (450.0, 120.0), (50.0, 120.0)]


def run(ex: Explorer, limit: int = 20_000) -> list[tuple[float, float]]:
    """Step until the goal is settled; the positions visited, from the start."""
    out = [tuple(map(float, ex.position))]
    while ex.status is ExplorerStatus.MOVING and ex.steps < limit:
        ex.step()
        out.append(tuple(map(float, ex.position)))
    return out


# ---------------------------------------------------------------------- known parts


@pytest.mark.parametrize("seed", [0, 3])
def test_known_parts_agree_with_crosses_known(seed):
    """`KnownParts.crosses` is `TerrainMemory.crosses_known`, segment for segment, including
    segments from and to memory nodes and vertices (the degenerate contacts)."""
    terrain = generate_terrain(SMALL, seed)
    rng = np.random.default_rng(seed)
    memory = TerrainMemory(terrain)
    p = rng.uniform(50, 250, 2)
    while terrain.contains(p):
        p = rng.uniform(50, 250, 2)
    pts = [p]
    for _ in range(15):
        for _try in range(40):
            q = pts[-1] + rng.normal(0, 35, 2)
            if terrain.in_bounds(q) and terrain.is_free(pts[-1], q):
                pts.append(q)
                break
    walk(terrain, memory, pts, 30.0)
    known = KnownParts(memory)
    nodes = memory.node_positions(memory.nodes())
    verts = terrain.vertices
    ends = np.concatenate([nodes, verts, rng.uniform(0, 300, (80, 2))])
    agree = crossing = 0
    for _ in range(1500):
        a, b = ends[rng.integers(len(ends))], ends[rng.integers(len(ends))]
        expect = memory.crosses_known(a, b)
        assert known.crosses(a, b) == expect, (a, b)
        blocker = known.blocker(a, b)
        assert (blocker is not None) == expect
        if blocker is not None:
            assert known.still_blocks(blocker, a, b)
        agree += 1
        crossing += expect
    assert crossing > 100 and agree - crossing > 100


# ---------------------------------------------------------------------- figure 13


def test_figure13_temporary_nodes_beat_snapping_to_the_nearest_nodes():
    """Start S below a box, goal G up right of it, the straight way blocked. Snapping S and G to
    their nearest nodes gives S -> (40, 40) -> ... -> (60, 60) -> G; the temporary start and goal
    nodes give S -> (60, 40) -> G, which is shorter (paper, figure 13)."""
    terrain = Terrain.from_polygons([BOX], 100, 100)
    s, g = (45.0, 30.0), (80.0, 70.0)
    # The box seen all round before (from the left and above), then back to S.
    memory = TerrainMemory(terrain)
    walk(terrain, memory, [s, (20.0, 30.0), (20.0, 80.0), (20.0, 30.0), s], 50.0)
    assert memory.vertex_nodes().size == 4
    ex = Explorer(terrain, s, speed=2.0, view_radius=50.0, memory=memory)
    ex.go_to(g)
    ex.step()  # steps 1-4: the straight way crosses the known box, so the path manager plans
    pm = ex.path_manager
    assert pm.plans == 1 and pm.plan is not None
    assert pm.plan.points == [(60.0, 40.0)]
    planned = pm.plan.length
    assert planned == pytest.approx(math.dist(s, (60, 40)) + math.dist((60, 40), g))
    # Snapping: the nearest node to each end, then the graph's shortest path between them.
    graph = ex.link_graph()
    pos = nx.get_node_attributes(graph, "pos")
    memory_nodes = [u for u in graph if u >= 0]
    near_s = min(memory_nodes, key=lambda u: math.dist(pos[u], s))
    near_g = min(memory_nodes, key=lambda u: math.dist(pos[u], g))
    assert pos[near_s] == (40.0, 40.0) and pos[near_g] == (60.0, 60.0)
    between = nx.shortest_path_length(graph, near_s, near_g, weight="weight")
    snapped = math.dist(s, pos[near_s]) + between + math.dist(pos[near_g], g)
    assert planned < snapped - 15.0
    # The explorer walks the plan and reaches the goal.
    run(ex)
    assert ex.status is ExplorerStatus.REACHED
    assert ex.distance_walked == pytest.approx(planned, rel=1e-12)


def test_shortest_through_leaves_the_graph_unchanged():
    g = nx.Graph()
    g.add_edge(1, 2, weight=1.0)
    length, nodes = shortest_through(g, {1: 2.0}, {2: 3.0})
    assert (length, nodes) == (6.0, ["start", 1, 2, "goal"])
    assert list(g.nodes) == [1, 2] and g.number_of_edges() == 1
    assert shortest_through(g, {1: 1.0}, {}) == (math.inf, [])
    assert shortest_through(g, {}, {}, direct=4.0) == (4.0, ["start", "goal"])


# ---------------------------------------------------------------------- figure 16


@pytest.mark.parametrize("replan", ["eager", "lazy"])
@pytest.mark.parametrize("ratio", [1.5, 15.0])
def test_figure16_edge_following_without_a_plan_per_cut_node(replan, ratio):
    """A long wall between the explorer and the goal: it slides along the wall's edge taking the
    next cut node on the edge as its next-to-last node (no plan), and never swings back: its
    distance along the edge only grows while it is under the wall."""
    terrain = Terrain.from_polygons([WALL], 500.0, 250.0)
    start, goal = (100.0, 80.0), (470.0, 200.0)
    ex = Explorer(terrain, start, speed=2.0, view_radius=2.0 * ratio, replan=replan)
    ex.go_to(goal)
    path = np.array(run(ex))
    pm = ex.path_manager
    assert ex.status is ExplorerStatus.REACHED
    assert pm.follows >= 100  # one successor per step along the 350 units of the edge
    assert pm.plans <= (4 if replan == "lazy" else 12)
    assert pm.plans * 10 < pm.follows
    under = path[:, 1] <= 100.0
    x = path[under, 0]
    assert x.max() > 440.0  # it went along the whole edge
    assert np.all(np.diff(x) >= 0.0)  # never back
    true, _ = terrain.shortest_path(start, goal)
    assert ex.distance_walked < 1.02 * true


# ---------------------------------------------------------------------- goal node, checks


def test_a_cut_node_links_to_the_goal_behind_its_own_edge():
    """Optimism at a chain end: a cut node links to a goal behind its edge (the explorer hopes
    the edge ends there), although `crosses_known` from the cut node itself says it crosses."""
    terrain = Terrain.from_polygons([WALL], 500.0, 250.0)
    memory = TerrainMemory(terrain)
    memory.update((250.0, 80.0), 30.0)  # the middle of the bottom edge: two cut nodes
    links = LinkGraph(memory)
    links.update()
    known = KnownParts(memory)
    pm = PathManager(memory, links, known, view_radius=30.0)
    goal = (250.0, 200.0)
    pm.set_goal(goal)
    cuts = memory.cut_node_ids().tolist()
    assert len(cuts) == 2
    for c in cuts:
        assert memory.crosses_known(memory.node_position(c), goal)
    assert set(pm._goal_links()) == set(cuts)
    target = pm.target((250.0, 80.0))
    assert target in [links.position(c) for c in cuts]
    assert pm.plans == 1 and pm.reasons["activated"] == 1


def test_a_vertex_next_to_last_node_that_stops_being_tangent_makes_a_new_plan():
    """The next-to-last node was a chain end; seen whole, it is not tangent w.r.t. the goal."""
    # An L-shaped obstacle: heading for its near corner, the explorer learns that the obstacle
    # runs on towards the goal from there.
    ell = [(40, 40), (120, 40), (120, 60), (60, 60), (60, 120), (40, 120)]
    terrain = Terrain.from_polygons([ell], 200.0, 200.0)
    ex = Explorer(terrain, (30.0, 20.0), speed=2.0, view_radius=25.0, replan="lazy")
    ex.go_to((100.0, 110.0))
    run(ex)
    assert ex.status is ExplorerStatus.REACHED
    reasons = ex.path_manager.reasons
    assert reasons["activated"] >= 1
    assert sum(reasons.values()) == ex.path_manager.plans
    assert {"not_tangent", "cut_vanished", "used_up"} & set(reasons)


def test_no_route_when_nothing_known_can_reach_the_goal():
    terrain = Terrain.from_polygons([BOX], 100, 100)
    memory = TerrainMemory(terrain)
    links = LinkGraph(memory)
    pm = PathManager(memory, links, KnownParts(memory), view_radius=5.0)
    pm.set_goal((50.0, 90.0))
    memory.update((50.0, 5.0), 5.0)  # sees nothing at all
    assert pm.target((50.0, 5.0)) == NO_ROUTE


def test_replan_policy_is_checked():
    terrain = Terrain.from_polygons([BOX], 100, 100)
    with pytest.raises(ValueError, match="replan"):
        Explorer(terrain, (10, 10), speed=1.0, view_radius=5.0, replan="sometimes")


@pytest.mark.parametrize("seed", [2, 5, 7])
def test_lazy_plans_no_more_than_eager(seed):
    """Eager adds reasons to plan; on the same trip it never plans less than lazy."""
    terrain = generate_terrain(SMALL, seed)
    rng = np.random.default_rng(seed)
    ends = []
    while len(ends) < 2:
        p = rng.uniform(10, 290, 2)
        if not terrain.contains(p):
            ends.append(p)
    counts = {}
    for replan in ("eager", "lazy"):
        ex = Explorer(terrain, ends[0], speed=2.0, view_radius=20.0, replan=replan)
        ex.go_to(ends[1])
        run(ex)
        assert ex.status is ExplorerStatus.REACHED
        counts[replan] = ex.path_manager.plans
    assert counts["lazy"] <= counts["eager"]
