"""`LinkGraph`'s shortcuts and shared scratch must not change its answers.

- `end_links` skips the coverage walk for a segment lying in one capsule that holds the point:
  its answer equals the walk over every capsule for every candidate (`_cover_many`) and test (a).
- Searches reuse shared scratch (`_dijkstra_scratch`): repeated and interleaved searches on two
  graphs give the same answers as the first search did.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colony.explorer import Explorer, ExplorerStatus
from colony.explorer.links import (
    _NO_CAPSULE,
    _SCRATCH,
    TOL,
    LinkGraph,
    _cap_stamp,
    _cover_many,
)
from colony.terrain import generate_terrain
from tests.explorer.test_links_compact import (
    PARAMS,
    TERRAIN_KINDS,
    VIEW_RATIOS,
    _free_point,
    _terrain,
)


def _end_links_by_walks(links: LinkGraph, p: tuple[float, float]) -> dict[int, float]:
    """`end_links` (memory nodes only) from the coverage walk of every candidate and test (a)."""
    mem = links.memory
    caps, oc = mem.capsules, mem.open_capsule
    grid = links._index_capsules(caps, oc)
    nodes = [int(v) for v in links._seen.view.tolist()] + list(links._cut_id)
    if grid is None or not nodes:
        return {}
    ends = [links.position(u) for u in nodes]
    seg = np.array([(p[0], p[1], x, y) for x, y in ends])
    covered = _cover_many(
        seg,
        caps,
        len(caps),
        _NO_CAPSULE if oc is None else oc,
        oc is not None,
        grid.args(),
        _cap_stamp(len(caps)),
        _SCRATCH["gen"],
        TOL,
    )
    free = links.terrain.segments_free(seg[:, :2], seg[:, 2:])
    return {
        u: math.dist(p, e)
        for u, e, c, f in zip(nodes, ends, covered.tolist(), free.tolist(), strict=True)
        if c and f
    }


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=TERRAIN_KINDS,
    seed=st.integers(0, 10_000),
    steps=st.integers(40, 300),
    ratio=VIEW_RATIOS,
)
def test_end_links_equal_the_walk_of_every_candidate(kind, seed, steps, ratio):
    terrain = _terrain(kind, seed)
    rng = np.random.default_rng(seed)
    ex = Explorer(terrain, _free_point(terrain, rng), speed=2.0, view_radius=2.0 * ratio)
    ex.go_to(_free_point(terrain, rng))
    links = ex.links
    for k in range(steps):
        if ex.status is not ExplorerStatus.MOVING:
            ex.go_to(_free_point(terrain, rng))
        ex.step()
        if k % 9:
            continue
        links.update()
        for p in (tuple(map(float, ex.position)), _free_point(terrain, rng)):
            got = links.end_links(p, near=0.0)
            assert got == _end_links_by_walks(links, p)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), steps=st.integers(60, 300))
def test_searches_on_two_graphs_interleaved_repeat_their_answers(seed, steps):
    terrain = generate_terrain(PARAMS, seed)
    rng = np.random.default_rng(seed)
    walkers = []
    for _ in range(2):
        ex = Explorer(terrain, _free_point(terrain, rng), speed=2.0, view_radius=20.0)
        ex.go_to(_free_point(terrain, rng))
        walkers.append(ex)
    for _ in range(steps):
        for ex in walkers:
            if ex.status is not ExplorerStatus.MOVING:
                ex.go_to(_free_point(terrain, rng))
            ex.step()
    queries = []
    for ex in walkers:
        ex.links.update()
        nodes = [u for u, _ in ex.links.edges()]
        if not nodes:
            continue
        for _ in range(8):
            pick = rng.choice(len(nodes), size=4)
            start = {nodes[i]: float(rng.uniform(0.0, 50.0)) for i in pick[:2]}
            goal = {nodes[i]: float(rng.uniform(0.0, 50.0)) for i in pick[2:]}
            queries.append((ex.links, start, goal))
    first = [links.shortest_through(s, g) for links, s, g in queries]
    again = [links.shortest_through(s, g) for links, s, g in reversed(queries)]
    assert first == list(reversed(again))
