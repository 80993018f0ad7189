"""Links between memory nodes (paper, section 4): the two link tests, states, incrementality.

The oracle of a link is the paper's definition itself, computed from scratch: the segment is free
(shapely: no point in an obstacle's interior) and lies in the explored area (`TerrainMemory`'s own
`covers_segment`). The link graph must agree with it for every pair it can hold, after walks on
hand-made and generated terrains.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from colony.explorer import LinkGraph, LinkState, TerrainMemory
from colony.explorer.links import coverage_of_segments, cut_point, pair_params
from colony.geometry.capsule import segment_capsule_params
from colony.geometry.primitives import orient2d_scalar
from colony.terrain import Terrain, TerrainParams, generate_terrain

coord = st.floats(-30.0, 30.0)
SMALL = TerrainParams(
    width=300, height=300, circles=10, min_diameter=30, max_diameter=80, min_gap=10, penetration=10
)
BOX = [(40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0)]


def free_oracle(terrain: Terrain, a, b) -> bool:
    """No point of segment a-b in an obstacle's interior (shapely DE-9IM)."""
    if tuple(a) == tuple(b):
        return not any(o.contains(shapely.Point(a)) for o in terrain.obstacles)
    line = shapely.LineString([a, b])
    for o in terrain.obstacles:
        rel = shapely.relate(line, o)
        if rel[0] != "F" or rel[3] != "F":
            return False
    return True


def walk(terrain: Terrain, memory: TerrainMemory, points, radius: float, step: float = 2.0):
    """Walk a polyline through ``points`` in steps, updating and recording turning points."""
    p = np.asarray(points[0], dtype=float)
    memory.update(p, radius)
    for q in points[1:]:
        q = np.asarray(q, dtype=float)
        memory.record_position(p)
        d = float(np.linalg.norm(q - p))
        n = max(1, math.ceil(d / step))
        for k in range(1, n + 1):
            memory.update(p + (q - p) * k / n, radius)
        p = q
    return p


# ---------------------------------------------------------------------- geometry


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(coord, coord, coord, coord, coord, coord, coord, coord, st.floats(0.5, 9)),
        min_size=1,
        max_size=8,
    )
)
def test_pair_params_agree_with_segment_capsule_params(rows):
    rows = np.array(rows)
    a, b, caps = rows[:, 0:2], rows[:, 2:4], rows[:, 4:9]
    lo, hi = pair_params(a, b, caps)
    for i in range(len(rows)):
        lo1, hi1 = segment_capsule_params(a[i], b[i], caps[i : i + 1])
        assert (lo[i] <= hi[i]) == (lo1[0] <= hi1[0])
        if lo1[0] <= hi1[0]:
            assert lo[i] == pytest.approx(lo1[0], abs=1e-12)
            assert hi[i] == pytest.approx(hi1[0], abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    segs=st.lists(st.tuples(coord, coord, coord, coord), min_size=1, max_size=6),
    caps=st.lists(st.tuples(coord, coord, coord, coord, st.floats(1, 15)), min_size=1, max_size=6),
)
def test_coverage_of_segments_matches_the_memorys_segment_coverage(segs, caps):
    """Test (b) for many segments at once = the memory's one-segment `SegmentCoverage`."""
    from colony.explorer import SegmentCoverage

    segs, caps = np.array(segs), np.array(caps)
    covered, _ = coverage_of_segments(segs, caps)
    for i, s in enumerate(segs):
        rec = SegmentCoverage(s[:2], s[2:])
        assert covered[i] == rec.update(caps)


def test_coverage_of_segments_is_incremental():
    """Prior stretches carried over: two capsules each covering half cover the whole."""
    seg = np.array([[0.0, 0.0, 10.0, 0.0]])
    left = np.array([[0.0, 0.0, 4.0, 0.0, 1.5]])
    right = np.array([[6.0, 0.0, 10.0, 0.0, 1.5]])
    covered, stretches = coverage_of_segments(seg, left)
    assert not covered[0]
    assert stretches[0][0][0] == 0.0 and stretches[0][0][1] == pytest.approx(0.55)
    covered, stretches = coverage_of_segments(seg, right, stretches)
    assert covered[0] and stretches[0] == ((0.0, 1.0),)


def test_cut_point_is_just_outside_its_edge():
    """The planner's cut-node point lies strictly right of its edge (outside), very near it."""
    terrain = generate_terrain(SMALL, 1)
    rng = np.random.default_rng(0)
    s = terrain.edge_segments
    for e in rng.integers(0, terrain.n_vertices, 300).tolist():
        t = float(rng.uniform(0.01, 0.99))
        raw = s[e, 0] + t * (s[e, 1] - s[e, 0])
        q = cut_point(terrain, e, raw)
        assert orient2d_scalar(*s[e, 0], *s[e, 1], *q) < 0
        assert math.dist(q, raw) < 1e-6 * 300
        assert not terrain.contains(q)


# ---------------------------------------------------------------------- states


def test_link_states_follow_the_paper():
    """Impossible (not in TPN), possible-1 (one vertex unseen), possible-2, exists; chain links
    exist; cut nodes are never linked to each other."""
    terrain = Terrain.from_polygons([BOX, [(80, 40), (100, 40), (100, 60), (80, 60)]], 140, 100)
    memory = TerrainMemory(terrain)
    links = LinkGraph(memory)
    # From below left of the first box, radius 25: sees its corner (40, 40) and, on each of its
    # two edges, the stretch from it to where the circle crosses (two cut nodes).
    memory.update((30.0, 25.0), 25.0)
    links.update()
    v = {tuple(map(float, terrain.vertices[i])): i for i in range(terrain.n_vertices)}
    a, b = v[(40.0, 40.0)], v[(60.0, 40.0)]
    c = v[(60.0, 60.0)]
    far = v[(80.0, 40.0)]
    assert memory.vertex_nodes().tolist() == [a]
    cuts = memory.cut_node_ids().tolist()
    assert len(cuts) == 2
    assert links.state(cuts[0], cuts[1]) == LinkState.IMPOSSIBLE  # never cut node to cut node
    for cut in cuts:  # chain links: each cut node to the vertex node at its stretch's other end
        assert memory.cut_node(cut).link == a
        assert links.state(cut, a) == LinkState.EXISTS
    assert links.state(a, c) == LinkState.IMPOSSIBLE  # TPN: the diagonal through the box
    assert links.state(a, b) == LinkState.POSSIBLE_1  # TPN sees it; b is not seen yet
    assert links.state(a, far) == LinkState.POSSIBLE_1
    # Walk to the right under both boxes: everything along y = 40 is seen and explored.
    walk(terrain, memory, [(30.0, 25.0), (90.0, 25.0)], 25.0)
    links.update()
    assert links.state(a, b) == LinkState.EXISTS  # the bottom edge, fully explored
    assert links.state(a, far) == LinkState.EXISTS  # TPN, and inside the capsule
    assert links.state(b, far) == LinkState.EXISTS
    assert links.state(a, c) == LinkState.IMPOSSIBLE
    assert all(links.state(x, y) != LinkState.EXISTS for x in cuts for y in cuts)


# ---------------------------------------------------------------------- against the oracle


def all_pairs_oracle(terrain: Terrain, memory: TerrainMemory, links: LinkGraph):
    """Every node pair the paper allows, with both tests decided from scratch."""
    verts = memory.vertex_nodes().tolist()
    cuts = memory.cut_node_ids().tolist()
    out = {}
    vis = terrain.visibility
    for i, u in enumerate(verts):
        for w in verts[i + 1 :]:
            if vis.visible(u, w):
                out[(u, w)] = (terrain.vertices[u], terrain.vertices[w])
    for c in cuts:
        for u in verts:
            out[(u, c)] = (terrain.vertices[u], links.position(c))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_links_agree_with_the_definition(seed):
    """After a random walk: every link passes both tests, every pair passing both is a link.

    Pairs whose coverage is decided within 1e-6 of a capsule's rim are left out (the oracle and
    the graph may round differently there).
    """
    terrain = generate_terrain(SMALL, seed)
    rng = np.random.default_rng(seed)
    memory = TerrainMemory(terrain)
    links = LinkGraph(memory)
    p = np.array([150.0, 150.0])
    while terrain.contains(p):
        p = rng.uniform(20, 280, 2)
    pts = [p]
    for _ in range(12):  # a walk of free legs
        for _try in range(50):
            q = pts[-1] + rng.normal(0, 40, 2)
            if terrain.in_bounds(q) and terrain.is_free(pts[-1], q):
                pts.append(q)
                break
    walk(terrain, memory, pts, 25.0)
    links.update()
    caps = memory.all_capsules()
    inner = caps.copy()
    inner[:, 4] -= 1e-6
    outer = caps.copy()
    outer[:, 4] += 1e-6
    checked = 0
    for (u, w), (a, b) in all_pairs_oracle(terrain, memory, links).items():
        seg = np.array([[*a, *b]])
        surely = coverage_of_segments(seg, inner)[0][0]
        maybe = coverage_of_segments(seg, outer)[0][0]
        if surely != maybe:
            continue
        ok = surely and free_oracle(terrain, a, b)
        assert links.has_link(u, w) == ok, (u, w)
        checked += ok
    assert checked > 10
    for u, w in links.edges():  # trail links too: free
        assert free_oracle(terrain, links.position(u), links.position(w))


def test_a_new_capsule_is_tested_only_against_candidates_it_can_meet():
    """Capsules far from every pending candidate cost no (candidate, capsule) intersection."""
    terrain = Terrain.from_polygons([BOX, [(340, 40), (360, 40), (360, 60), (340, 60)]], 400, 400)
    memory = TerrainMemory(terrain)
    links = LinkGraph(memory)
    # See the first box, go round far above, see the second: the pairs between the two boxes
    # wait for test (b) (their middle, along y = 40..60, is not explored).
    route = [(50, 20), (50, 300), (350, 300), (350, 20), (350, 390), (340, 390)]
    walk(terrain, memory, route, 30.0)
    links.update()
    assert links.n_pending > 0
    pairs = links.stats["capsule_pairs"]
    walk(terrain, memory, [(340, 390), (10, 390), (10, 330), (300, 330)], 30.0)
    links.update()
    assert len(memory.capsules) >= 7
    assert links.stats["capsule_pairs"] == pairs  # none of the new capsules meets a candidate
    # A capsule along the gap covers the pairs there: they become links.
    n_links = links.n_links
    walk(terrain, memory, [(300, 330), (200, 50), (100, 50)], 30.0)
    links.update()
    assert links.stats["capsule_pairs"] > pairs
    assert links.n_links > n_links


def test_state_grows_with_what_was_seen_not_with_the_terrain():
    """A fresh link graph on a big terrain holds almost nothing (no n x n table)."""
    big = TerrainParams(width=2000, height=2000, circles=300, max_failures=2000)
    terrain = generate_terrain(big, 0)
    memory = TerrainMemory(terrain)
    links = LinkGraph(memory)
    memory.update((1000.0, 1000.0), 30.0)
    links.update()
    assert terrain.n_vertices > 2000
    assert links.nbytes() < 50_000


def test_graph_is_a_networkx_graph_with_lengths():
    terrain = Terrain.from_polygons([BOX], 100, 100)
    memory = TerrainMemory(terrain)
    links = LinkGraph(memory)
    walk(terrain, memory, [(50, 20), (80, 50), (50, 80)], 30.0)
    links.update()
    g = links.graph()
    assert isinstance(g, nx.Graph) and g.number_of_edges() > 4
    for u, w, data in g.edges(data=True):
        assert data["weight"] == pytest.approx(math.dist(g.nodes[u]["pos"], g.nodes[w]["pos"]))
    # The trail: the spine ends are nodes, linked along the walk.
    trail = links.trail_nodes
    assert len(trail) >= 2
    assert nx.has_path(g, trail[0], trail[-1])


def test_incremental_links_equal_links_from_scratch():
    """Updating the links now and then along a walk gives the same graph as building them once
    at the end (`link_graph`): incrementality changes the cost, not the result."""
    from colony.explorer.links import link_graph

    terrain = generate_terrain(SMALL, 4)
    memory = TerrainMemory(terrain)
    links = LinkGraph(memory)
    rng = np.random.default_rng(4)
    p = np.array([150.0, 150.0])
    while terrain.contains(p):
        p = rng.uniform(20, 280, 2)
    pts = [p]
    for _ in range(10):
        for _try in range(50):
            q = pts[-1] + rng.normal(0, 40, 2)
            if terrain.in_bounds(q) and terrain.is_free(pts[-1], q):
                pts.append(q)
                break
    for k in range(1, len(pts)):
        walk(terrain, memory, pts[k - 1 : k + 1], 40.0)
        links.update()
    incremental = links.graph()
    scratch = link_graph(memory)
    assert set(map(frozenset, incremental.edges())) == set(map(frozenset, scratch.edges()))
    assert incremental.number_of_edges() > 20
