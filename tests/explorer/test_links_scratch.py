"""The link graph against its definition, computed from scratch by independent code.

`LinkGraph` keeps nothing per pending candidate: an update tests (b) from scratch for the pairs
that became pending or meet a new capsule (`colony.explorer.links`). The oracle here holds no
state at all: after a walk of an explorer (which updates its links whenever it plans), every
pair the paper allows between memory nodes is decided again with the vectorised sweep
`coverage_of_segments` over all the capsules (test (b), the code the former incremental
candidates used) and `Terrain.segments_free` (test (a)), and the chain links are read from the
memory. The graph must hold exactly those links, and its states and pending count must follow.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colony.explorer import Explorer, ExplorerStatus, LinkState
from colony.explorer.links import coverage_of_segments, link_graph
from colony.terrain.pair_index import math_dist
from tests.explorer.test_links_compact import TERRAIN_KINDS, VIEW_RATIOS, _free_point, _terrain


def _walk(terrain, seed: int, steps: int, ratio: float) -> Explorer:
    rng = np.random.default_rng(seed)
    ex = Explorer(terrain, _free_point(terrain, rng), speed=2.0, view_radius=2.0 * ratio)
    ex.go_to(_free_point(terrain, rng))
    for k in range(steps):
        if ex.status is not ExplorerStatus.MOVING:
            ex.go_to(_free_point(terrain, rng))
        ex.step()
        if k % 17 == 0:
            ex.links.update()  # extra updates at odd times: incrementality must not matter
    ex.links.update()
    return ex


def _expected(ex: Explorer) -> dict[tuple[int, int], bool]:
    """Every vertex-vertex (TPN) and cut-vertex (TPI column) pair of seen nodes: linked?"""
    memory, links, terrain = ex.memory, ex.links, ex.terrain
    vis = terrain.visibility
    verts = memory.vertex_nodes().tolist()
    seen = set(verts)
    pairs: list[tuple[int, int]] = []
    ends: list[tuple[tuple[float, float], tuple[float, float]]] = []
    for u in verts:
        for w in vis.neighbours(u).tolist():
            if w > u and w in seen:
                pairs.append((u, w))
                ends.append((links.position(u), links.position(w)))
    for c in memory.cut_node_ids().tolist():
        col, _ = vis.edge_column(memory.cut_node(c).edge)
        for u in col.tolist():
            if u in seen:
                pairs.append((u, c))
                ends.append((links.position(u), links.position(c)))
    if not pairs:
        return {}
    seg = np.array([(*a, *b) for a, b in ends])
    covered, _ = coverage_of_segments(seg, memory.all_capsules())
    free = terrain.segments_free(seg[:, :2], seg[:, 2:])
    # Chain links: a fully explored edge, a cut node and the vertex at its stretch's other end.
    chain = set()
    for e in memory.fully_explored_edges().tolist():
        a, b = int(terrain.edges[e, 0]), int(terrain.edges[e, 1])
        chain.add((min(a, b), max(a, b)))
    for c in memory.cut_node_ids().tolist():
        link = memory.cut_node(c).link
        if 0 <= link < terrain.n_vertices:
            chain.add((link, c))
    # Trail links between two vertex nodes: a spine from one seen vertex to another.
    for a, b in memory.capsules[:, :4].reshape(-1, 2, 2).tolist():
        ia, ib = links._vertex_at.get(a), links._vertex_at.get(b)
        if ia is not None and ib is not None and ia != ib:
            chain.add((min(ia, ib), max(ia, ib)))
    return {
        key: bool(f) and (bool(c) or key in chain)
        for key, c, f in zip(pairs, covered.tolist(), free.tolist(), strict=True)
    }


@settings(max_examples=16, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=TERRAIN_KINDS,
    seed=st.integers(0, 10_000),
    steps=st.integers(40, 400),
    ratio=VIEW_RATIOS,
)
def test_links_equal_their_definition_from_scratch(kind, seed, steps, ratio):
    ex = _walk(_terrain(kind, seed), seed, steps, ratio)
    links = ex.links
    links.verify_all()  # trail links are checked lazily; the oracle checks every segment
    want = _expected(ex)
    pending = 0
    for (u, w), linked in want.items():
        state = links.state(u, w)
        if linked:
            assert links.has_link(u, w) and state is LinkState.EXISTS, (u, w)
        else:
            # Not a link: pending, or its test (a) failed (impossible).
            assert not links.has_link(u, w), (u, w)
            assert state in (LinkState.POSSIBLE_2, LinkState.IMPOSSIBLE), (u, w, state)
            pending += state is LinkState.POSSIBLE_2
    assert links.n_pending == pending
    # No other links between memory nodes; lengths are `math.dist`'s.
    for u, w, d in links.edges(data=True):
        if u >= 0 and w >= 0:
            assert want.get((u, w)) is True, (u, w)
        assert d == math.dist(links.position(u), links.position(w))
    # The same graph from scratch (one update over the whole memory), trail links included.
    # (Links the planner dropped as not walkable stay dropped here, not there.)
    scratch = {frozenset(e) for e in link_graph(ex.memory).edges}
    mine = {frozenset(e) for e in links.graph().edges}
    assert mine <= scratch
    for e in scratch - mine:
        u, w = sorted(e)
        assert (u, w) in links._failed or links.state(u, w) is LinkState.IMPOSSIBLE, (u, w)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-1e4, 1e4, allow_nan=False, allow_subnormal=False), min_size=4, max_size=4)
)
def test_math_dist_is_math_dist_bit_for_bit(xs):
    """The kernels recompute link lengths with `math_dist`: it must be `math.dist` exactly."""
    ax, ay, bx, by = xs
    assert math_dist(ax, ay, bx, by) == math.dist((ax, ay), (bx, by))
