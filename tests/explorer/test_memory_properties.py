"""Invariants of the explorer's memory over random terrains and random walks (hypothesis).

Random walks take steps of a fixed length in random directions, each only when the step is a free
segment of the terrain; the view radius is drawn between 1.5 and 20 steps. Shapely is the oracle.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from colony.explorer import EdgeState, TerrainMemory
from colony.geometry.intervals import TOL
from colony.terrain import Terrain, TerrainParams, generate_terrain

SMALL = TerrainParams(
    width=200.0,
    height=200.0,
    circles=10,
    min_diameter=20.0,
    max_diameter=60.0,
    link_probability=0.5,
    min_gap=8.0,
    penetration=8.0,
    chain_gap=3.0,
    points_per_diameter=0.4,
    min_point_distance=4.0,
)

PROPS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def free_start(terrain: Terrain, rng: np.random.Generator) -> np.ndarray:
    obstacles = shapely.union_all(terrain.obstacles)
    while True:
        p = rng.uniform([1.0, 1.0], [terrain.width - 1.0, terrain.height - 1.0])
        if obstacles.is_empty or obstacles.distance(Point(p)) > 0.5:
            return p


def random_walk(
    terrain: Terrain,
    memory: TerrainMemory,
    rng: np.random.Generator,
    steps: int,
    step: float,
    radius: float,
    persist: float = 0.7,
) -> list[np.ndarray]:
    """Walk and update; record a turning point at every change of direction. Returns the
    positions passed to update."""
    p = free_start(terrain, rng)
    positions = [p]
    memory.update(p, radius)
    memory.record_position(p)
    angle = rng.uniform(0, 2 * math.pi)
    for _ in range(steps):
        for _try in range(20):
            new_angle = angle if rng.random() < persist else rng.uniform(0, 2 * math.pi)
            q = p + step * np.array([math.cos(new_angle), math.sin(new_angle)])
            if terrain.in_bounds(q) and terrain.is_free(p, q):
                break
            angle = rng.uniform(0, 2 * math.pi)
        else:
            continue
        if new_angle != angle:
            memory.record_position(p)
        angle = new_angle
        p = q
        positions.append(p)
        memory.update(p, radius)
    return positions


def sight_line_free(terrain: Terrain, p: np.ndarray, v: np.ndarray) -> bool:
    """Oracle: no point of the segment in an obstacle's interior (DE-9IM)."""
    if np.array_equal(p, v):
        return True
    line = LineString([p, v])
    return not any(line.relate_pattern(poly, "T********") for poly in terrain.obstacles)


def check_invariants(
    terrain: Terrain, memory: TerrainMemory, positions: list[np.ndarray], radius: float
) -> None:
    pos = np.array(positions)
    n = terrain.n_vertices
    seg = terrain.edge_segments

    def near_some_position(points: np.ndarray, eps: float = 1e-6) -> bool:
        d = np.linalg.norm(points[:, None, :] - pos[None, :, :], axis=2).min(axis=1)
        return bool(np.all(d <= radius + eps))

    # Vertex nodes: true vertices, seen in range on a free sight line.
    for v in memory.vertex_nodes().tolist():
        assert 0 <= v < n
        first = memory.first_seen_from(v)
        assert np.linalg.norm(first - terrain.vertices[v]) <= radius + 1e-9
        assert sight_line_free(terrain, first, terrain.vertices[v])
        assert any(np.array_equal(first, q) for q in positions)
    # Stretches: on the edge, sorted, disjoint, within view of some position.
    states = memory.edge_states
    for e in range(n):
        st_ = memory.stretches(e)
        state = EdgeState(int(states[e]))
        if state == EdgeState.UNEXPLORED:
            assert st_.shape == (0, 2)
            continue
        if state == EdgeState.FULLY:
            np.testing.assert_array_equal(st_, [[0.0, 1.0]])
            assert memory.has_vertex_node(int(terrain.edges[e, 0]))
            assert memory.has_vertex_node(int(terrain.edges[e, 1]))
            assert memory.cut_nodes_on_edge(e) == []
        else:
            assert len(st_) >= 1
            assert not (st_[0, 0] == 0.0 and st_[-1, 1] == 1.0 and len(st_) == 1)
        assert np.all(st_[:, 0] >= 0.0) and np.all(st_[:, 1] <= 1.0)
        assert np.all(st_[:, 1] - st_[:, 0] > 0.0)
        assert np.all(st_[1:, 0] - st_[:-1, 1] > TOL)  # disjoint, sorted, not touching
        ts = np.linspace(st_[:, 0], st_[:, 1], 7).T.reshape(-1)
        pts = seg[e, 0] + ts[:, None] * (seg[e, 1] - seg[e, 0])
        assert near_some_position(pts)
        # A stretch anchored at a vertex needs that vertex's node.
        if st_[0, 0] == 0.0:
            assert memory.has_vertex_node(int(terrain.edges[e, 0]))
        if st_[-1, 1] == 1.0:
            assert memory.has_vertex_node(int(terrain.edges[e, 1]))
        # The cut nodes are exactly the stretch ends inside (0, 1).
        ends = sorted(t for t in st_.reshape(-1).tolist() if 0.0 < t < 1.0)
        assert [c.t for c in memory.cut_nodes_on_edge(e)] == ends
    # Links join ring neighbours along a fully explored edge, or two ends of one stretch.
    for node in memory.nodes().tolist():
        links = memory.links(node)
        for other in links:
            assert node in memory.links(other)
            if not memory.is_cut_node(node) and not memory.is_cut_node(other):
                assert other in (terrain.vertex_next[node], terrain.vertex_prev[node])
                e = node if other == terrain.vertex_next[node] else other
                assert memory.edge_state(e) == EdgeState.FULLY
            elif memory.is_cut_node(node):
                c = memory.cut_node(node)
                if memory.is_cut_node(other):
                    assert memory.cut_node(other).edge == c.edge
                else:
                    assert other in terrain.edges[c.edge].tolist()
        if memory.is_cut_node(node):
            c = memory.cut_node(node)
            assert len(links) == 1
            assert near_some_position(c.position[None, :])
            s0, s1 = seg[c.edge]
            np.testing.assert_allclose(c.position, s0 + c.t * (s1 - s0))
        else:
            assert len(links) <= 2
        assert memory.is_chain_end(node) == (len(links) < 2)  # its written-out form
    # Chains: every node's chain is consistent with its ends.
    for node in memory.nodes().tolist()[:50]:
        chain = memory.chain(node)
        assert node in chain.nodes
        if not chain.closed:
            assert memory.is_chain_end(chain.nodes[0]) and memory.is_chain_end(chain.nodes[-1])


@PROPS
@given(
    seed=st.integers(0, 10_000),
    walk_seed=st.integers(0, 2**32 - 1),
    radius_steps=st.floats(1.5, 20.0),
    front=st.booleans(),
)
def test_memory_invariants_on_random_walks(seed, walk_seed, radius_steps, front):
    terrain = generate_terrain(SMALL, seed)
    memory = TerrainMemory(terrain, tangent_front_edges=front)
    rng = np.random.default_rng(walk_seed)
    step = 4.0
    radius = radius_steps * step
    positions = random_walk(terrain, memory, rng, steps=120, step=step, radius=radius)
    check_invariants(terrain, memory, positions, radius)
    check_crosses_known(terrain, memory, rng)


def check_crosses_known(terrain: Terrain, memory: TerrainMemory, rng: np.random.Generator) -> None:
    """`crosses_known` is sound (a segment crossing a known part is not free) and sees every
    proper crossing of a known stretch (shapely oracle), for segments between memory nodes (the
    path manager's case, full of touching) and random segments."""
    seg = terrain.edge_segments
    stretches = []
    for e in memory.known_edges().tolist():
        s0, s1 = seg[e]
        for lo, hi in memory.stretches(e).tolist():
            stretches.append(LineString([s0 + lo * (s1 - s0), s0 + hi * (s1 - s0)]))
    nodes = memory.nodes()
    if nodes.size < 2:
        return
    pos = memory.node_positions(nodes)
    pairs = [rng.choice(len(pos), 2, replace=False) for _ in range(40)]
    segments = [(pos[i], pos[j]) for i, j in pairs]
    segments += [
        (pos[i] + rng.normal(0, 10, 2), pos[j] + rng.normal(0, 10, 2)) for i, j in pairs[:20]
    ]
    for a, b in segments:
        got = memory.crosses_known(a, b)
        if got:
            assert not terrain.is_free(a, b), (a, b)
        line = LineString([a, b])
        if any(line.crosses(s) and line.intersection(s).geom_type == "Point" for s in stretches):
            ends = [Point(c) for s in stretches for c in s.coords]
            touching = any(line.distance(q) < 1e-6 for q in ends) or any(
                s.distance(Point(a)) < 1e-6 or s.distance(Point(b)) < 1e-6 for s in stretches
            )
            if not touching:
                assert got, (a, b)


def capsule_oracle(memory: TerrainMemory, quad_segs: int = 64):
    """Inner and outer polygonal approximations of the union of capsules (shapely)."""
    caps = memory.all_capsules()
    inner, outer = [], []
    grow = 1.0 / math.cos(math.pi / (4 * quad_segs))
    for ax, ay, bx, by, r in caps.tolist():
        geom = Point(ax, ay) if (ax, ay) == (bx, by) else LineString([(ax, ay), (bx, by)])
        inner.append(geom.buffer(r, quad_segs=quad_segs))
        outer.append(geom.buffer(r * grow, quad_segs=quad_segs))
    return shapely.union_all(inner), shapely.union_all(outer)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    walk_seed=st.integers(0, 2**32 - 1),
    radius_steps=st.floats(1.5, 20.0),
    queries=st.integers(0, 2**32 - 1),
)
def test_covers_segment_agrees_with_shapely(walk_seed, radius_steps, queries):
    terrain = Terrain.from_polygons([], 200.0, 200.0)
    memory = TerrainMemory(terrain)
    rng = np.random.default_rng(walk_seed)
    step = 4.0
    radius = radius_steps * step
    positions = random_walk(terrain, memory, rng, steps=25, step=step, radius=radius, persist=0.5)
    inner, outer = capsule_oracle(memory)
    inner = inner.buffer(-1e-6)
    outer = outer.buffer(1e-6)
    qrng = np.random.default_rng(queries)
    pos = np.array(positions)
    decided = 0
    for _ in range(40):
        a = pos[qrng.integers(len(pos))] + qrng.normal(0, radius, 2)
        b = pos[qrng.integers(len(pos))] + qrng.normal(0, radius, 2)
        line = LineString([a, b])
        truth_in = inner.contains(line)
        truth_out = not outer.contains(line)
        got = memory.covers_segment(a, b)
        if truth_in:
            assert got, (a, b)
            decided += 1
        elif truth_out:
            assert not got, (a, b)
            decided += 1
        # Asked again (cached path) it answers the same.
        assert memory.covers_segment(a, b) == got
    assert decided > 0


@settings(max_examples=20, deadline=None)
@given(
    angles=st.lists(st.floats(0.0, 2 * math.pi), min_size=3, max_size=12, unique=True),
    radii=st.lists(st.floats(8.0, 40.0), min_size=12, max_size=12),
    distance=st.floats(3.0, 10.0),
)
def test_walking_around_a_convex_polygon_closes_its_ring(angles, radii, distance):
    points = [
        (100 + r * math.cos(a), 100 + r * math.sin(a)) for a, r in zip(angles, radii, strict=False)
    ]
    hull = shapely.simplify(shapely.MultiPoint(points).convex_hull, 0.5)
    if not isinstance(hull, Polygon) or hull.area < 20.0 or not hull.is_valid:
        return
    terrain = Terrain.from_polygons([hull], 200.0, 200.0)
    edge_len = np.linalg.norm(np.diff(terrain.edge_segments, axis=1)[:, 0], axis=1).max()
    radius = math.hypot(distance, edge_len) + 1.0
    ring = np.asarray(hull.buffer(distance, quad_segs=4).exterior.coords)
    memory = TerrainMemory(terrain)
    memory.record_position(ring[0], radius)
    for a, b in itertools.pairwise(ring):
        n = max(1, math.ceil(np.linalg.norm(b - a) / 1.0))
        for i in range(1, n + 1):
            memory.update(a + (b - a) * i / n, radius)
        memory.record_position(b)
    chain = memory.chain(int(memory.vertex_nodes()[0]))
    assert chain.closed
    assert sorted(chain.nodes) == list(range(terrain.n_vertices))
    assert memory.cut_node_ids().size == 0
