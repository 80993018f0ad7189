"""Known obstacle parts (`colony.explorer.known`): the compiled tile walk against the Python one.

`KnownParts.crosses` against `TerrainMemory.crosses_known` is tested in test_planner.py; here the
compiled walk must find exactly the edges the Python walk finds, in the same order, on random
terrains and segments (axis-parallel ones and ones along the lattice's lines included, where the
walk's tolerance cases are), and fall back to Python when it cannot decide.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colony.explorer import KnownParts, TerrainMemory
from colony.explorer import known as known_mod
from tests.explorer.test_memory_properties import SMALL, random_walk

PROPS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _segments(terrain, rng: np.random.Generator, n: int) -> list[tuple[float, ...]]:
    """Random segments, a third of them with ends on vertices, tile borders or shared axes."""
    lat = terrain.grid.lattice
    xs, ys = np.asarray(lat.xs), np.asarray(lat.ys)
    verts = terrain.vertices
    out = []
    for k in range(n):
        a = rng.uniform(-10, [terrain.width + 10, terrain.height + 10])
        b = rng.uniform(-10, [terrain.width + 10, terrain.height + 10])
        kind = k % 6
        if kind == 1:
            a, b = verts[rng.integers(len(verts))], verts[rng.integers(len(verts))]
        elif kind == 2:  # horizontal, on a tile border
            a[1] = b[1] = ys[rng.integers(len(ys))]
        elif kind == 3:  # vertical, on a tile border
            a[0] = b[0] = xs[rng.integers(len(xs))]
        elif kind == 4:  # through a lattice corner
            a = np.array([xs[rng.integers(len(xs))], ys[rng.integers(len(ys))]])
        out.append((float(a[0]), float(a[1]), float(b[0]), float(b[1])))
    return out


@PROPS
@given(seed=st.integers(0, 10_000))
def test_compiled_walk_finds_the_python_walks_edges(seed):
    from colony.terrain import generate_terrain

    terrain = generate_terrain(SMALL, seed)
    if terrain.n_vertices == 0:
        return
    rng = np.random.default_rng(seed)
    memory = TerrainMemory(terrain)
    random_walk(terrain, memory, rng, 120, 3.0, float(rng.uniform(5, 40)))
    known = KnownParts(memory)
    found = 0
    for seg in _segments(terrain, rng, 120):
        got = list(known._edges_along(*seg))
        expect = list(known._edges_along_py(*seg))
        assert got == expect, seg
        found += len(got)
    # Not vacuous: some segments meet explored edges (the walk saw something).
    assert found > 0 or not memory.known_edges().size


def test_compiled_walk_grows_its_buffer_and_falls_back(monkeypatch):
    """A full output buffer is grown and the walk asked again; an undecidable tile (the kernel's
    ``-UNSURE``) falls back to the Python walk."""
    from colony.terrain import generate_terrain

    terrain = generate_terrain(SMALL, 5)
    rng = np.random.default_rng(5)
    memory = TerrainMemory(terrain)
    random_walk(terrain, memory, rng, 300, 3.0, 60.0)
    known = KnownParts(memory)
    seg = (0.3, 1.7, float(terrain.width) - 2.1, float(terrain.height) - 0.9)
    expect = list(known._edges_along_py(*seg))
    assert len(expect) > 2
    known._out = np.empty(1, dtype=np.int64)
    assert list(known._edges_along(*seg)) == expect
    assert len(known._out) >= len(expect)

    calls = []

    def undecided(*args):
        calls.append(args)
        return -1, -known_mod.UNSURE, 0

    monkeypatch.setattr(known_mod, "_known_blocks", undecided)
    assert list(known._edges_along(*seg)) == expect
    assert calls


@PROPS
@given(seed=st.integers(0, 10_000))
def test_compiled_blocker_agrees_with_the_python_one(seed):
    """The walk that tests fully explored edges on the way gives the Python walk's verdict on
    random segments, segments between memory nodes and vertices (the degenerate contacts),
    and with a cut node's point skipped (goal-link optimism); the part it names blocks."""
    from colony.terrain import generate_terrain

    terrain = generate_terrain(SMALL, seed)
    if terrain.n_vertices == 0:
        return
    rng = np.random.default_rng(seed)
    memory = TerrainMemory(terrain)
    random_walk(terrain, memory, rng, 150, 3.0, float(rng.uniform(5, 40)))
    known = KnownParts(memory)
    nodes = memory.node_positions(memory.nodes())
    ends = np.concatenate([nodes, terrain.vertices, rng.uniform(0, 200, (40, 2))])
    cuts = [memory.cut_node(c) for c in memory.cut_node_ids().tolist()]
    segs = [tuple(s) for s in _segments(terrain, rng, 60)]
    for _ in range(200):
        a, b = ends[rng.integers(len(ends))], ends[rng.integers(len(ends))]
        segs.append((float(a[0]), float(a[1]), float(b[0]), float(b[1])))
    # Across the middle of every known stretch longer than a unit: these must be blocked.
    across = []
    for e in memory.known_edges().tolist():
        s0, s1 = terrain.vertices[e], terrain.vertices[terrain.vertex_next[e]]
        d = s1 - s0
        for lo, hi in memory.stretches(e).tolist():
            if (hi - lo) * np.hypot(*d) > 1.0:
                mid = s0 + 0.5 * (lo + hi) * d
                n = np.array([-d[1], d[0]]) / np.hypot(*d)
                a, b = mid - 2.0 * n, mid + 2.0 * n
                across.append(((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))))
    for ax, ay, bx, by in segs:
        skips = [None] + [tuple(map(float, c.position)) for c in cuts[:2]]
        for skip in skips:
            got = known.blocker((ax, ay), (bx, by), skip=skip)
            want = known._blocker_py(ax, ay, bx, by, skip) if (ax, ay) != (bx, by) else None
            assert (got is None) == (want is None), ((ax, ay, bx, by), skip, got, want)
            if got is not None and skip is None:
                assert known.still_blocks(got, (ax, ay), (bx, by))
    for a, b in across:
        assert known.blocker(a, b) is not None and known._blocker_py(*a, *b, None) is not None
