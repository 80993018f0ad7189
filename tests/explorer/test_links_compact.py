"""The compact link storage (bits over TPN pairs + small dicts) against networkx (paper, sec. 4-5).

`_Mirror` is a `LinkGraph` that also keeps every link in a networkx graph exactly as the old
storage did (add if absent, remove the edge, remove a vanished cut node): the compact storage
must hold the same links with the same lengths, and the planner's search over it
(`LinkGraph.shortest_through`) must return the lengths networkx's bidirectional Dijkstra returns
on that graph with the temporary start and goal nodes (and the optimum of a plain Dijkstra).
"""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colony.explorer import Explorer, ExplorerStatus
from colony.explorer.links import LinkGraph, link_graph
from colony.explorer.memory import TerrainMemory
from colony.explorer.search import GOAL, START, shortest_through
from colony.terrain import TerrainParams, generate_terrain
from tests.terrain._random_terrain import random_terrain

PARAMS = TerrainParams(
    width=300.0,
    height=300.0,
    circles=10,
    min_diameter=30.0,
    max_diameter=80.0,
    min_gap=10.0,
    penetration=10.0,
    max_failures=40,
)


class _Mirror(LinkGraph):
    """A `LinkGraph` that also stores its links in networkx, as the old code did."""

    def __init__(self, memory: TerrainMemory) -> None:
        self.ref = nx.Graph()
        super().__init__(memory)

    def _add_link(self, a: int, b: int, length: float, capsule=None, **hints) -> None:
        if not self.ref.has_edge(a, b):
            self.ref.add_edge(a, b, weight=float(length))
        super()._add_link(a, b, length, capsule, **hints)

    def _promote(self, vv, cq, cs, cu) -> None:
        # Covered vertex pairs become bits without `_add_link` (inlined there): mirror them.
        before = bytes(self._bits)
        super()._promote(vv, cq, cs, cu)
        pi = self._pi
        for p in vv.tolist():
            if not before[p >> 3] & (1 << (p & 7)) and self._bits[p >> 3] & (1 << (p & 7)):
                i, j = pi.pairs[p].tolist()
                if not self.ref.has_edge(i, j):
                    self.ref.add_edge(i, j, weight=float(pi.lengths[p]))

    def _remove_link(self, a: int, b: int) -> None:
        if self.ref.has_edge(a, b):
            self.ref.remove_edge(a, b)
        super()._remove_link(a, b)

    def _drop_cut(self, c: int) -> None:
        if c in self.ref:
            self.ref.remove_node(c)
        super()._drop_cut(c)


def _free_point(terrain, rng) -> tuple[float, float]:
    while True:
        p = rng.uniform(0.0, [terrain.width, terrain.height])
        if not terrain.contains(p):
            return (float(p[0]), float(p[1]))


def _explorer(terrain, seed: int, steps: int, ratio: float) -> Explorer:
    """An explorer that walked towards random goals for ``steps`` steps, with mirrored links."""
    rng = np.random.default_rng(seed)
    start = _free_point(terrain, rng)
    ex = Explorer(terrain, start, speed=2.0, view_radius=2.0 * ratio)
    mirror = _Mirror(ex.memory)
    ex.links = mirror
    ex.path_manager.links = mirror
    ex.go_to(_free_point(terrain, rng))
    for _ in range(steps):
        if ex.status is not ExplorerStatus.MOVING:
            ex.go_to(_free_point(terrain, rng))
        ex.step()
    ex.links.update()
    return ex


# The terrains and the view radius / speed ratios the link tests walk (hypothesis strategies).
TERRAIN_KINDS = st.sampled_from(["generated", "random", "snapped"])
VIEW_RATIOS = st.sampled_from([3.0, 10.0, 25.0])


def _terrain(kind: str, seed: int):
    if kind == "generated":
        return generate_terrain(PARAMS, seed)
    return random_terrain(seed, 300.0, 300.0, cells=4, snap=5.0 if kind == "snapped" else None)


def _links_of(g: nx.Graph) -> dict[tuple[int, int], float]:
    return {(min(u, w), max(u, w)): d for u, w, d in g.edges(data="weight")}


def _assert_same_links(links: _Mirror) -> None:
    want = _links_of(links.ref)
    got = {(min(u, w), max(u, w)): d for u, w, d in links.edges(data=True)}
    assert got == want  # the same links, the same lengths (exactly)
    assert links.n_links == len(want)
    assert _links_of(links.nx_graph) == want
    for (u, w), d in want.items():
        assert links.has_link(u, w) and links.has_link(w, u)
        assert links.links(u)[w] == d and links.links(w)[u] == d
        assert links.has_node(u) and links.has_node(w)
    for u in links.ref.nodes:
        assert set(links.links(u)) == set(links.ref[u])


def _nx_reference(g: nx.Graph, start, goal, direct):
    """Lengths from networkx on a copy with the temporary nodes: bidirectional and plain."""
    h = g.copy()
    length, nodes = shortest_through(h, start, goal, direct)
    h.add_node(START)
    h.add_node(GOAL)
    for u, w in start.items():
        h.add_edge(START, u, weight=w)
    for u, w in goal.items():
        if u in h:
            h.add_edge(u, GOAL, weight=w)
    if direct is not None:
        h.add_edge(START, GOAL, weight=direct)
    try:
        plain = nx.shortest_path_length(h, START, GOAL, weight="weight")
    except nx.NetworkXNoPath:
        plain = math.inf
    return length, nodes, plain


def _path_length(links: LinkGraph, nodes, start, goal, direct) -> float:
    if nodes == [START, GOAL]:
        return direct
    total = start[nodes[1]] + goal[nodes[-2]]
    for u, w in itertools.pairwise(nodes[1:-1]):
        total += links.links(u)[w]
    return total


def _check_searches(links: _Mirror, rng: np.random.Generator, queries: int) -> None:
    nodes = list(links.ref.nodes)
    if not nodes:
        return
    for _ in range(queries):
        k_s = int(rng.integers(0, min(6, len(nodes)) + 1))
        k_g = int(rng.integers(0, min(6, len(nodes)) + 1))
        pick = rng.choice(len(nodes), size=k_s + k_g, replace=True)
        start = {nodes[i]: float(rng.uniform(0.0, 80.0)) for i in pick[:k_s]}
        goal = {nodes[i]: float(rng.uniform(0.0, 80.0)) for i in pick[k_s:]}
        direct = float(rng.uniform(50.0, 400.0)) if rng.random() < 0.3 else None
        want, want_nodes, plain = _nx_reference(links.ref, start, goal, direct)
        got, got_nodes = links.shortest_through(start, goal, direct)
        assert got == want  # the same search: the same length, to the bit
        assert (got_nodes == []) == (want_nodes == [])
        assert got == pytest.approx(plain, rel=1e-12, abs=1e-12)
        if got_nodes:
            assert got_nodes[0] == START and got_nodes[-1] == GOAL
            assert _path_length(links, got_nodes, start, goal, direct) == pytest.approx(
                got, rel=1e-12
            )


@settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    kind=TERRAIN_KINDS,
    seed=st.integers(0, 10_000),
    steps=st.integers(20, 260),
    ratio=VIEW_RATIOS,
)
def test_compact_links_and_searches_equal_networkx(kind, seed, steps, ratio):
    terrain = _terrain(kind, seed)
    ex = _explorer(terrain, seed, steps, ratio)
    links = ex.links
    assert isinstance(links, _Mirror)
    _assert_same_links(links)
    _check_searches(links, np.random.default_rng(seed), queries=25)
    # Dropping links and vanished cut nodes keep the two in step.
    rng = np.random.default_rng(seed + 1)
    edges = list(links.ref.edges)
    for i in rng.choice(len(edges), size=min(5, len(edges)), replace=False) if edges else []:
        links.drop_link(*edges[int(i)])
    _assert_same_links(links)
    _check_searches(links, rng, queries=10)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), steps=st.integers(30, 200))
def test_incremental_links_equal_a_mirror_built_from_scratch(seed, steps):
    """`link_graph` from scratch (the compact code) equals a networkx mirror from scratch."""
    terrain = generate_terrain(PARAMS, seed)
    ex = _explorer(terrain, seed, steps, 10.0)
    scratch = _Mirror(ex.memory)
    scratch.update()
    scratch.verify_all()
    g = link_graph(ex.memory)
    assert _links_of(g) == _links_of(scratch.ref)
    assert all(g.nodes[u]["pos"] == scratch.position(u) for u in g.nodes)


def test_vertex_links_are_bits_trail_links_capsules_cut_links_column_bytes():
    """Where each kind of link is stored (module docstring of `colony.explorer.links`)."""
    terrain = generate_terrain(PARAMS, 3)
    ex = _explorer(terrain, 3, 200, 10.0)
    links = ex.links
    n = terrain.n_vertices
    ref = _links_of(links.ref)
    vv = [(u, w) for u, w in ref if 0 <= u < n and 0 <= w < n]
    trail = [(u, w) for u, w in ref if u < 0]
    cut = [(u, w) for u, w in ref if w >= n]
    assert vv and trail
    assert len(links._bits) == (terrain.visibility.n_pairs + 7) // 8
    bits = np.unpackbits(np.frombuffer(bytes(links._bits), np.uint8), bitorder="little")
    assert int(bits.sum()) == len(vv)  # every vertex-vertex link is a TPN bit
    # A trail link is its capsule's spine: held by one capsule each, unless it ends at a vertex
    # seen later at the same point (length 0, in the dict).
    held = int(np.count_nonzero(links._cap_flag.view & 1))
    twins = [(u, w) for u, w in trail if ref[(u, w)] == 0.0]
    assert held + len(twins) == len(trail)
    # A cut node's links are the linked bytes of its column.
    live = range(len(links._cut_id))
    assert sum(len(links._cut_linked(s)) for s in live) == len(cut)
    assert {(u, w) for u, row in links._extra.items() for w in row if u < w} == set(twins)
    assert links.n_nodes == links.nx_graph.number_of_nodes()
    assert links.nbytes() >= len(links._bits)


def test_nx_graph_is_a_snapshot():
    terrain = generate_terrain(PARAMS, 5)
    ex = _explorer(terrain, 5, 120, 10.0)
    links = ex.links
    g = links.nx_graph
    n_links = links.n_links
    g.remove_edges_from(list(g.edges))
    assert links.n_links == n_links and links.nx_graph.number_of_edges() == n_links
    assert not links.has_node("start") and not links.has_node(10**9)
