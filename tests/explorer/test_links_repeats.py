"""Repeated capsules: an explorer that walks the same legs again costs what is near, not what it
walked (issue 21), and its links stay exactly their definition.

A forager walks the same planned legs again and again (out to a patch, home), making the same
capsules again, bit for bit. `LinkGraph` lists a capsule in its grid only once
(`colony.explorer.links._CapsuleGrid`), so test (b) walks and the trigger scans do not grow with
the walk. Checked here, on walks back and forth between points of hypothesis terrains:

- the links, states and pending count equal their definition recomputed from scratch over all
  the capsules, repeats included (`coverage_of_segments`, the vectorised sweep, and
  `Terrain.segments_free`: `tests.explorer.test_links_scratch._expected`), and `end_links`
  equal the same sweep for every candidate, trail nodes within ``near`` included;
- the grid lists exactly the distinct capsule rows;
- the work of test (b) per round trip (capsule intervals computed) does not grow with the
  rounds walked (it did: every repeat was walked again by every later test).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colony.explorer import Explorer, ExplorerStatus, LinkState
from colony.explorer.links import LinkGraph, coverage_of_segments, link_graph
from colony.explorer.memory import TerrainMemory
from colony.terrain import generate_terrain
from tests.explorer.test_links_compact import (
    PARAMS,
    TERRAIN_KINDS,
    VIEW_RATIOS,
    _free_point,
    _terrain,
)
from tests.explorer.test_links_scratch import _expected


def _shuttle(ex: Explorer, goals: list[tuple[float, float]], rounds: int, limit: int = 3000):
    """Walk to each goal in turn, ``rounds`` times; returns the capsule pairs per round."""
    per_round = []
    for _ in range(rounds):
        before = ex.links.stats["capsule_pairs"]
        for g in goals:
            ex.go_to(g)
            for _ in range(limit):
                if ex.status is not ExplorerStatus.MOVING:
                    break
                ex.step()
        per_round.append(ex.links.stats["capsule_pairs"] - before)
    ex.links.update()
    return per_round


def _check_definition(ex: Explorer) -> None:
    links = ex.links
    links.verify_all()
    want = _expected(ex)
    pending = 0
    for (u, w), linked in want.items():
        state = links.state(u, w)
        if linked:
            assert links.has_link(u, w) and state is LinkState.EXISTS, (u, w)
        else:
            assert not links.has_link(u, w), (u, w)
            assert state in (LinkState.POSSIBLE_2, LinkState.IMPOSSIBLE), (u, w, state)
            pending += state is LinkState.POSSIBLE_2
    assert links.n_pending == pending


def _end_links_by_sweep(ex: Explorer, p: tuple[float, float], near: float) -> dict[int, float]:
    """`end_links` from its definition: every node passing the wedge-free test (a) and test (b)
    by the sweep over all capsules; trail nodes within ``near`` of ``p`` are candidates."""
    links, memory = ex.links, ex.memory
    nodes = [int(v) for v in memory.vertex_nodes().tolist()]
    nodes += [int(c) for c in memory.cut_node_ids().tolist()]
    nodes += [t for t in links.trail_nodes if math.dist(p, links.position(t)) <= near]
    if not nodes:
        return {}
    ends = [links.position(u) for u in nodes]
    seg = np.array([(p[0], p[1], x, y) for x, y in ends])
    covered, _ = coverage_of_segments(seg, memory.all_capsules())
    free = ex.terrain.segments_free(seg[:, :2], seg[:, 2:])
    return {
        u: math.dist(p, e)
        for u, e, c, f in zip(nodes, ends, covered.tolist(), free.tolist(), strict=True)
        if c and f
    }


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=TERRAIN_KINDS, seed=st.integers(0, 10_000), ratio=VIEW_RATIOS)
def test_links_and_end_links_of_a_shuttle_equal_their_definition(kind, seed, ratio):
    terrain = _terrain(kind, seed)
    rng = np.random.default_rng(seed)
    ex = Explorer(terrain, _free_point(terrain, rng), speed=2.0, view_radius=2.0 * ratio)
    goals = [_free_point(terrain, rng) for _ in range(2)]
    _shuttle(ex, goals, rounds=4, limit=600)
    caps = ex.memory.capsules
    distinct = {row.tobytes() for row in np.ascontiguousarray(caps)}
    grid = ex.links._grid
    assert grid is not None and grid.n_listed == len(distinct)
    assert grid.n_listed + len(grid.repeats()) == len(caps)
    _check_definition(ex)
    for p in (*goals, tuple(map(float, ex.position)), _free_point(terrain, rng)):
        near = ex.view_radius
        got = ex.links.end_links(p, near=near)
        assert got == _end_links_by_sweep(ex, p, near)


def test_a_shuttle_repeats_its_capsules_and_its_test_b_work_stays_flat():
    terrain = generate_terrain(PARAMS, 3)
    rng = np.random.default_rng(3)
    ex = Explorer(terrain, _free_point(terrain, rng), speed=2.0, view_radius=20.0)
    goals = [_free_point(terrain, rng) for _ in range(3)]
    work = _shuttle(ex, goals, rounds=14)
    caps = np.ascontiguousarray(ex.memory.capsules)
    # The shuttle closes the same capsules again and again; the memory logs each once (issue
    # 21 item 7), so the links see no repeats from it, and their work must stay flat still.
    assert len({row.tobytes() for row in caps}) == len(caps)
    late, settled = sum(work[-3:]), sum(work[3:6])
    assert settled > 0
    # Old: each round walked all repeats again, so the work grew with the rounds.
    assert late <= 1.25 * settled, work
    _check_definition(ex)


@pytest.mark.slow
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), every=st.integers(2, 9))
def test_a_scripted_shuttle_with_rare_updates_gives_the_links_from_scratch(seed, every):
    """A memory walked back and forth along the same polyline (its capsules repeat bit for bit),
    its links updated only every ``every`` legs, so that closed capsules, repeats among them,
    arrive between updates and are the triggers: the same links as one update at the end."""
    terrain = generate_terrain(PARAMS, seed % 7)
    rng = np.random.default_rng(seed)
    pts = [np.array(_free_point(terrain, rng))]
    for _ in range(6):
        for _try in range(50):
            q = pts[-1] + rng.normal(0, 40, 2)
            if terrain.in_bounds(q) and terrain.is_free(pts[-1], q):
                pts.append(q)
                break
    memory = TerrainMemory(terrain)
    links = LinkGraph(memory)
    legs = list(itertools.pairwise(pts))
    route = (legs + [(b, a) for a, b in reversed(legs)]) * 3
    for k, (a, b) in enumerate(route):
        memory.record_position(a, 15.0)  # a turning point (the first starts the walk)
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / 2.0))
        for i in range(1, n + 1):
            memory.update(a + (b - a) * i / n, 15.0)
        if k % every == every - 1:
            links.update()
    links.update()
    caps = np.ascontiguousarray(memory.capsules)
    # The memory logs a repeated capsule once (issue 21 item 7): the walk closed each 3 times.
    assert len({row.tobytes() for row in caps}) == len(caps) <= len(route) / 3
    incremental = set(map(frozenset, links.graph().edges()))
    assert incremental == set(map(frozenset, link_graph(memory).edges()))
