"""TPN and TPI against brute-force shapely computations, and their storage.

The oracles here use shapely only: a segment is free when its DE-9IM relation to every obstacle
has an empty interior-interior and boundary-interior entry (the product's "free segment").
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from colony.terrain import Terrain, TerrainParams
from colony.terrain.generator import generate_terrain
from colony.terrain.visibility import (
    NONE,
    PARTIAL,
    WHOLE,
    Visibility,
    build_visibility,
    candidate_pairs,
    clearly_blocked,
    first_hits,
)
from tests.terrain._random_terrain import random_terrain

SMALL_GEN = TerrainParams(
    width=300, height=300, circles=8, min_diameter=30, max_diameter=80, min_gap=10, penetration=10
)


# ------------------------------------------------------------------------------- oracles


def free_oracle(terrain: Terrain, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether each segment meets no obstacle interior (shapely DE-9IM; a != b)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    out = np.ones(a.shape[0], dtype=bool)
    if not terrain.obstacles or a.shape[0] == 0:
        return out
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    obstacles = np.array(terrain.obstacles, dtype=object)
    li, pi = shapely.STRtree(obstacles).query(lines, predicate="intersects")
    rel = shapely.relate(lines[li], obstacles[pi]).astype("U9")
    bad = np.array([r[0] != "F" or r[3] != "F" for r in rel], dtype=bool)
    out[li[bad]] = False
    return out


def tpn_oracle(terrain: Terrain) -> np.ndarray:
    """Dense ``(n, n)`` vertex visibility by shapely (diagonal True)."""
    n = terrain.n_vertices
    i, j = np.triu_indices(n, 1)
    free = free_oracle(terrain, terrain.vertices[i], terrain.vertices[j])
    table = np.eye(n, dtype=bool)
    table[i[free], j[free]] = True
    table[j[free], i[free]] = True
    return table


def whole_oracle(terrain: Terrain, tpn: np.ndarray) -> np.ndarray:
    """Dense ``(n, n_edges)``: the paper's "whole", by shapely."""
    n = terrain.n_vertices
    a, b = terrain.edges[:, 0], terrain.edges[:, 1]
    cand = tpn[:, a] & tpn[:, b]  # tpn's diagonal makes an end equal to v count as visible
    v, e = np.nonzero(cand)
    mid = 0.5 * (terrain.vertices[a[e]] + terrain.vertices[b[e]])
    incident = (a[e] == v) | (b[e] == v)
    ok = incident.copy()
    ok[~incident] = free_oracle(terrain, terrain.vertices[v[~incident]], mid[~incident])
    out = np.zeros((n, n), dtype=bool)
    out[v[ok], e[ok]] = True
    return out


def paper_tangent(terrain: Terrain, p: np.ndarray, t: int) -> bool:
    """The paper's literal rule: both ring neighbours strictly on one side of the line p -> t."""
    d = terrain.vertices[t] - p
    nb = terrain.vertices[[terrain.vertex_prev[t], terrain.vertex_next[t]]] - p
    s = d[0] * nb[:, 1] - d[1] * nb[:, 0]
    return bool(s[0] * s[1] > 0)


def ray_first_edge(terrain: Terrain, origin: np.ndarray, direction: np.ndarray, skip: int) -> int:
    """First edge the ray meets beyond ``origin``, edges at vertex ``skip`` ignored (shapely)."""
    far = origin + direction / np.hypot(*direction) * 4 * (terrain.width + terrain.height)
    ray = shapely.LineString([origin, far])
    edges = shapely.linestrings(terrain.edge_segments)
    hit = np.flatnonzero(shapely.intersects(ray, edges))
    hit = hit[(hit != skip) & (hit != terrain.vertex_prev[skip])]
    if hit.shape[0] == 0:
        return -1
    dist = shapely.distance(shapely.Point(origin), shapely.intersection(ray, edges[hit]))
    return int(hit[np.argmin(dist)])


def terrains_small() -> list[Terrain]:
    return [random_terrain(s, cells=2) for s in (0, 1, 3)] + [generate_terrain(SMALL_GEN, 1)]


# ------------------------------------------------------------------------------- TPN


@pytest.mark.parametrize(
    "make",
    [
        lambda: random_terrain(0, cells=3),
        lambda: random_terrain(4, cells=3),
        lambda: random_terrain(2, cells=3, snap=2.0),  # collinear vertices, axis-parallel edges
        lambda: random_terrain(3, cells=3, snap=5.0),
        lambda: generate_terrain(SMALL_GEN, 0),
        lambda: generate_terrain(SMALL_GEN, 3),
    ],
)
def test_tpn_matches_shapely(make):
    t = make()
    vis = build_visibility(t)
    oracle = tpn_oracle(t)
    n = t.n_vertices
    i, j = np.triu_indices(n, 1)
    got = vis.visible_many(i, j)
    np.testing.assert_array_equal(got, oracle[i, j])
    assert 0 < vis.n_pairs < len(i)
    # ring neighbours always see each other
    assert vis.visible_many(np.arange(n), t.vertex_next).all()


def test_tpn_storage_layout():
    t = random_terrain(1, cells=3)
    vis = t.visibility
    assert t.visibility is vis  # cached, shared
    n = t.n_vertices
    assert vis.indptr.shape == (n + 1,) and vis.indptr[0] == 0
    assert vis.indices.dtype == np.int32 and vis.pairs.dtype == np.int32
    assert vis.indptr[-1] == 2 * vis.n_pairs == vis.indices.shape[0]
    dense = np.zeros((n, n), dtype=bool)
    for r in range(n):
        row = vis.neighbours(r)
        assert (np.diff(row) > 0).all() and r not in row
        dense[r, row] = True
    np.testing.assert_array_equal(dense, dense.T)
    i, j = vis.pairs[:, 0].astype(int), vis.pairs[:, 1].astype(int)
    assert (i < j).all()
    key = i * n + j
    assert (np.diff(key) > 0).all()  # lexicographic, no duplicates
    assert dense[i, j].all() and dense.sum() == 2 * vis.n_pairs
    np.testing.assert_allclose(vis.lengths, np.hypot(*(t.vertices[j] - t.vertices[i]).T))
    assert vis.degree().tolist() == dense.sum(axis=1).tolist()
    # scalar and vectorised look-ups agree with the CSR
    rng = np.random.default_rng(0)
    a, b = rng.integers(0, n, 300), rng.integers(0, n, 300)
    expect = dense[a, b] | (a == b)
    assert vis.visible_many(a, b).tolist() == expect.tolist()
    assert [vis.visible(int(x), int(y)) for x, y in zip(a, b, strict=True)] == expect.tolist()
    assert vis.nbytes > 0


def test_same_polygon_pairs_have_their_midpoint_outside():
    for t in [random_terrain(4, cells=3), generate_terrain(SMALL_GEN, 2)]:
        vis = t.visibility
        i, j = vis.pairs[:, 0], vis.pairs[:, 1]
        same = t.vertex_polygon[i] == t.vertex_polygon[j]
        # not ring neighbours, whose rounded midpoint may sit a hair inside
        same &= (t.vertex_next[i] != j) & (t.vertex_prev[i] != j)
        assert same.sum() > 10  # diagonals across pockets
        assert vis.stats["midpoint_inside"] == 0
        mids = shapely.points(0.5 * (t.vertices[i[same]] + t.vertices[j[same]]))
        polys = np.array(t.obstacles, dtype=object)[t.vertex_polygon[i[same]]]
        assert not shapely.contains_properly(polys, mids).any()


def test_pruning_is_exact_and_prunes():
    for t in [random_terrain(0, cells=3), random_terrain(2, cells=3, snap=2.0)]:
        oracle = tpn_oracle(t)
        cand = candidate_pairs(t)
        n = t.n_vertices
        kept = np.zeros((n, n), dtype=bool)
        kept[cand[:, 0], cand[:, 1]] = True
        i, j = np.triu_indices(n, 1)
        assert not (oracle[i, j] & ~kept[i, j]).any()  # no visible pair was pruned
        assert (cand[:, 0] < cand[:, 1]).all()
        assert cand.shape[0] < 0.5 * len(i)
        # the early-exit pre-test only rejects blocked pairs, and it rejects most of them
        blocked = clearly_blocked(t, t.vertices[cand[:, 0]], t.vertices[cand[:, 1]])
        free = oracle[cand[:, 0], cand[:, 1]]
        assert not (blocked & free).any()
        assert blocked.sum() > 0.8 * (~free).sum()


# ------------------------------------------------------------------------------- rays


def test_first_hits_match_shapely():
    t = random_terrain(3, cells=3)
    rng = np.random.default_rng(5)
    v = rng.integers(0, t.n_vertices, 150)
    ang = rng.uniform(0, 2 * np.pi, 150)
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    got = first_hits(t, t.vertices[v], d, exclude=v)
    want = [ray_first_edge(t, t.vertices[k], dk, int(k)) for k, dk in zip(v, d, strict=True)]
    assert got.tolist() == want
    assert (got >= 0).any() and (got < 0).any()
    # free-standing origins, no exclusion
    o = rng.uniform([0, 0], [t.width, t.height], size=(80, 2))
    o = o[~t.contains_points(o)]
    got = first_hits(t, o, d[: len(o)])
    for k in range(len(o)):
        far = o[k] + d[k] * 400
        ray = shapely.LineString([o[k], far])
        edges = shapely.linestrings(t.edge_segments)
        hit = np.flatnonzero(shapely.intersects(ray, edges))
        if hit.shape[0] == 0:
            assert got[k] == -1
            continue
        dist = shapely.distance(shapely.Point(o[k]), shapely.intersection(ray, edges[hit]))
        assert got[k] == hit[np.argmin(dist)]


# ------------------------------------------------------------------------------- TPI


@pytest.mark.parametrize("index", range(4))
def test_tpi_against_shapely(index):
    t = terrains_small()[index]
    vis = build_visibility(t)
    table = vis.edge_table()
    tpn = tpn_oracle(t)
    n = t.n_vertices

    # WHOLE is exactly the paper's definition.
    np.testing.assert_array_equal(table == WHOLE, whole_oracle(t, tpn))

    # PARTIAL-or-WHOLE contains the paper's ray-cast set (strict "same side" tangents).
    rays = 0
    for v in range(n):
        p = t.vertices[v]
        for s in np.flatnonzero(tpn[v]):
            if s == v or not paper_tangent(t, p, int(s)):
                continue
            e = ray_first_edge(t, t.vertices[s], t.vertices[s] - p, int(s))
            if e >= 0:
                rays += 1
                assert table[v, e] != NONE, (v, s, e)
    assert rays > n // 4

    # Completeness: every edge with a visible point (dense sampler) is at least partial.
    k = 24
    frac = (np.arange(k) + 0.5) / k
    seg = t.edge_segments
    samples = seg[:, None, 0] + frac[None, :, None] * (seg[:, None, 1] - seg[:, None, 0])
    samples = samples.reshape(-1, 2)  # edge e owns samples e*k .. e*k + k - 1
    vv = np.repeat(np.arange(n), samples.shape[0])
    ss = np.tile(np.arange(samples.shape[0]), n)
    seen = free_oracle(t, t.vertices[vv], samples[ss])
    seen_edge = np.zeros((n, n), dtype=bool)
    seen_edge[vv[seen], ss[seen] // k] = True
    missing = seen_edge & (table == NONE)
    assert not missing.any(), np.argwhere(missing)[:5]
    assert (table == PARTIAL).any() and (table == NONE).any()
    # ... and it over-approximates little: nearly every stored pair has a sampled visible point.
    stored = table != NONE
    assert (stored & ~seen_edge).sum() <= 0.03 * stored.sum()


@pytest.mark.parametrize(("seed", "snap"), [(2, 2.0), (7, 1.0)])
def test_tpi_on_degenerate_terrains(seed, snap):
    """Snapped coordinates (collinear vertices, axis-parallel edges, sight lines through
    vertices): WHOLE is still exact and no edge with a visible point is NONE."""
    t = random_terrain(seed, cells=3, snap=snap)
    vis = build_visibility(t)
    table = vis.edge_table()
    tpn = tpn_oracle(t)
    np.testing.assert_array_equal(table == WHOLE, whole_oracle(t, tpn))
    n = t.n_vertices
    k = 16
    frac = (np.arange(k) + 0.5) / k
    seg = t.edge_segments
    samples = seg[:, None, 0] + frac[None, :, None] * (seg[:, None, 1] - seg[:, None, 0])
    samples = samples.reshape(-1, 2)
    vv = np.repeat(np.arange(n), samples.shape[0])
    ss = np.tile(np.arange(samples.shape[0]), n)
    seen = free_oracle(t, t.vertices[vv], samples[ss])
    seen_edge = np.zeros((n, n), dtype=bool)
    seen_edge[vv[seen], ss[seen] // k] = True
    assert not (seen_edge & (table == NONE)).any()


def test_tpi_storage_layout():
    t = random_terrain(1, cells=3)
    vis: Visibility = t.visibility
    n = t.n_vertices
    table = vis.edge_table()
    assert vis.edge_indptr.shape == (n + 1,)
    assert vis.edge_vertices.dtype == np.int32 and vis.edge_states.dtype == np.int8
    assert set(np.unique(vis.edge_states).tolist()) <= {int(PARTIAL), int(WHOLE)}
    for e in range(n):
        verts, states = vis.edge_column(e)
        assert (np.diff(verts) > 0).all()
        assert table[verts, e].tolist() == states.tolist()
        assert (table[:, e] != NONE).sum() == len(verts)
        # the two end vertices see their own edge whole
        assert vis.edge_state(int(t.edges[e, 0]), e) == WHOLE
        assert vis.edge_state(int(t.edges[e, 1]), e) == WHOLE
    rng = np.random.default_rng(1)
    v, e = rng.integers(0, n, 500), rng.integers(0, n, 500)
    assert vis.edge_states_many(v, e).tolist() == table[v, e].tolist()
    assert [int(vis.edge_state(int(a), int(b))) for a, b in zip(v, e, strict=True)] == table[
        v, e
    ].tolist()


def test_tpi_hand_made():
    # A small square A, a square B below-right of it, and a wall C on the right.
    a = [(0, 2.5), (1, 2.5), (1, 3.5), (0, 3.5)]
    b = [(3, 1), (4, 1), (4, 2), (3, 2)]
    c = [(8, 0), (9, 0), (9, 5), (8, 5)]
    t = Terrain.from_polygons([a, b, c], 10, 5)
    vis = t.visibility

    def vert(xy):
        return int(np.flatnonzero((t.vertices == xy).all(axis=1))[0])

    def edge(p, q):
        return int(np.flatnonzero((t.edges[:, 0] == vert(p)) & (t.edges[:, 1] == vert(q)))[0])

    v = vert((1, 2.5))
    assert vis.edge_state(v, edge((4, 2), (3, 2))) == WHOLE  # B's top
    assert vis.edge_state(v, edge((3, 2), (3, 1))) == WHOLE  # B's left
    # B's bottom and right: one end seen, but v is on their inner side (they face away)
    assert vis.edge_state(v, edge((3, 1), (4, 1))) == NONE
    assert vis.edge_state(v, edge((4, 1), (4, 2))) == NONE
    left = edge((8, 5), (8, 0))
    assert vis.edge_state(v, left) == PARTIAL  # C's left, lower part in B's shadow
    assert vis.edge_state(v, edge((9, 0), (9, 5))) == NONE  # C's right: behind C
    assert vis.edge_state(v, edge((8, 0), (9, 0))) == NONE  # C's bottom
    assert vis.edge_state(v, edge((9, 5), (8, 5))) == NONE  # C's top: (8, 5) seen, faces away
    # the same edges seen from a vertex in front of them
    w = vert((4, 2))
    assert vis.edge_state(w, edge((4, 1), (4, 2))) == WHOLE
    assert vis.edge_state(w, edge((8, 5), (8, 0))) == WHOLE
    assert vis.edge_state(vert((9, 5)), edge((9, 0), (9, 5))) == WHOLE
    assert not vis.visible(v, vert((8, 0))) and vis.visible(v, vert((8, 5)))
    # The ray from v through B's corner (4, 2) meets C's left edge (the paper's ray rule).
    hit = first_hits(t, [(4, 2)], [(3, -0.5)], exclude=[vert((4, 2))])
    assert hit.tolist() == [left]


def test_empty_and_tiny_terrains():
    t = Terrain.from_polygons([], 10, 10)
    vis = build_visibility(t)
    assert vis.n_pairs == 0 and vis.edge_vertices.shape == (0,)
    t = Terrain.from_polygons([[(1, 1), (2, 1), (1.5, 2)]], 10, 10)
    vis = build_visibility(t)
    assert vis.n_pairs == 3  # a triangle's vertices see each other along its edges
    # its own two edges whole; the opposite edge can only be seen from inside: none
    table = vis.edge_table()
    assert table.tolist() == [[2, 0, 2], [2, 2, 0], [0, 2, 2]]


def test_build_stats_and_chunking_do_not_change_the_result():
    t = random_terrain(0, cells=3)
    a = build_visibility(t)
    b = build_visibility(t, chunk=97)
    np.testing.assert_array_equal(a.pairs, b.pairs)
    np.testing.assert_array_equal(a.edge_vertices, b.edge_vertices)
    np.testing.assert_array_equal(a.edge_states, b.edge_states)
    assert a.stats["pairs_visible"] == a.n_pairs
    assert a.stats["pairs_tested"] <= a.stats["pairs_total"]
