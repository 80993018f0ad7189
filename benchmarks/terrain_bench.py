"""Terrain benchmarks: collision queries, the visibility tables, shortest paths.

**Collision.** Free-segment queries through the uniform grid (`Terrain.segments_free`, vectorised,
and `Terrain.is_free`, one call per segment) against two baselines deciding the same segments:
a shapely STRtree (``STRtree.query`` with the ``intersects`` predicate on the LineStrings, then
the exact DE-9IM check of each candidate obstacle), and no index at all (one numpy pass over
every edge of the terrain per segment). The terrains keep the generator's obstacle density while
their area grows 1x, 4x, 16x (width and height x1, x2, x4, circles x1, x4, x16); the segments
have one length distribution on all of them (uniform in [10, 150], start points free), so a
query costs the same on each if the index works. The paper's claim, and our target: the grid's
cost per query at 16x is at most 1.3 times its cost at 1x.

**Visibility.** Build time of the two tables (`colony.terrain.visibility`) at about 500, 2,000
and 5,000 vertices, with the build's own stage timings.

**Shortest path.** `Terrain.shortest_path` on random free point pairs, and the Dijkstra step
alone with scipy's csgraph and with networkx.
"""

from __future__ import annotations

import math
import time

import networkx as nx
import numpy as np
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from benchmarks import Table, best_of
from colony.terrain import Terrain, TerrainParams
from colony.terrain.generator import generate_terrain
from colony.terrain.shortest import path_graph, sight
from colony.terrain.visibility import build_visibility

__all__ = [
    "collision_section",
    "free_no_index",
    "free_strtree",
    "random_segments",
    "shortest_path_section",
    "visibility_section",
]

SEED = 1
LENGTHS = (10.0, 150.0)
TARGET_RATIO = 1.3


def scaled_terrain(scale: float, seed: int = SEED) -> Terrain:
    """A generated terrain of ``scale**2`` times the default area at the default density."""
    area = scale * scale
    params = TerrainParams(
        width=1000.0 * scale,
        height=1000.0 * scale,
        circles=round(60 * area),
        max_failures=round(200 * area),
    )
    return generate_terrain(params, seed)


def random_segments(terrain: Terrain, k: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``k`` segments with free start points, uniform directions, lengths uniform in LENGTHS,
    wholly inside the terrain rectangle."""
    rng = np.random.default_rng(seed)
    a_parts, b_parts = [], []
    got = 0
    while got < k:
        a = rng.uniform((0, 0), (terrain.width, terrain.height), size=(2 * k, 2))
        ang = rng.uniform(0, 2 * np.pi, 2 * k)
        length = rng.uniform(*LENGTHS, 2 * k)
        b = a + length[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        ok = (b[:, 0] >= 0) & (b[:, 0] <= terrain.width)
        ok &= (b[:, 1] >= 0) & (b[:, 1] <= terrain.height)
        ok &= ~terrain.contains_points(a)
        a_parts.append(a[ok])
        b_parts.append(b[ok])
        got += int(ok.sum())
    return np.concatenate(a_parts)[:k], np.concatenate(b_parts)[:k]


def free_strtree(tree: shapely.STRtree, polys: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Free segments by a shapely STRtree: candidates by ``intersects``, then exact DE-9IM."""
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    li, pi = tree.query(lines, predicate="intersects")
    rel = np.array(shapely.relate(lines[li], polys[pi]), dtype="S9").view(np.uint8)
    rel = rel.reshape(-1, 9)
    bad = (rel[:, 0] != ord("F")) | (rel[:, 3] != ord("F"))  # interior or end point inside
    free = np.ones(a.shape[0], dtype=bool)
    free[li[bad]] = False
    return free


def free_no_index(terrain: Terrain, p: np.ndarray, q: np.ndarray) -> bool:
    """Whether one segment is free, by one numpy pass over every edge (no spatial index).

    A proper crossing blocks. Otherwise the segment is cut where it meets the boundary, and the
    midpoint of each piece is tested strictly inside an obstacle by even-odd ray casting over all
    edges (the obstacles are disjoint, so the parity over all edges is the parity of the one
    obstacle that can hold the point).
    """
    seg = terrain.edge_segments
    e0, e1 = seg[:, 0], seg[:, 1]
    d = q - p
    ed = e1 - e0

    def cross(ux, uy, vx, vy):
        return ux * vy - uy * vx

    o0 = cross(d[0], d[1], e0[:, 0] - p[0], e0[:, 1] - p[1])
    o1 = cross(d[0], d[1], e1[:, 0] - p[0], e1[:, 1] - p[1])
    op = cross(ed[:, 0], ed[:, 1], p[0] - e0[:, 0], p[1] - e0[:, 1])
    oq = cross(ed[:, 0], ed[:, 1], q[0] - e0[:, 0], q[1] - e0[:, 1])
    if np.any((o0 * o1 < 0) & (op * oq < 0)):
        return False
    dd = float(d @ d)
    cuts = [0.0, 1.0]
    for o, end in ((o0, e0), (o1, e1)):  # edge end points on the segment (its own ends: 0, 1)
        on = o == 0
        t = ((end[on] - p) @ d) / dd
        cuts.extend(t[(t > 0) & (t < 1)].tolist())
    t = np.unique(np.array(cuts))
    mids = p + 0.5 * (t[:-1] + t[1:])[:, None] * d
    for m in mids:
        om = cross(ed[:, 0], ed[:, 1], m[0] - e0[:, 0], m[1] - e0[:, 1])
        on_edge = (
            (om == 0)
            & ((np.minimum(e0[:, 0], e1[:, 0]) <= m[0]) & (m[0] <= np.maximum(e0[:, 0], e1[:, 0])))
            & ((np.minimum(e0[:, 1], e1[:, 1]) <= m[1]) & (m[1] <= np.maximum(e0[:, 1], e1[:, 1])))
        )
        if on_edge.any():
            continue  # a piece along an edge: boundary, free
        up = (e0[:, 1] > m[1]) != (e1[:, 1] > m[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            x = e0[:, 0] + (m[1] - e0[:, 1]) * ed[:, 0] / ed[:, 1]
        if np.count_nonzero(up & (x > m[0])) % 2 == 1:
            return False
    return True


def collision_section(quick: bool = False) -> list[Table]:
    """Free-segment queries per second, grid vs STRtree vs no index, at 1x, 4x, 16x area."""
    k = 5_000 if quick else 20_000
    k_loop = 500 if quick else 2_000
    k_plain = 100 if quick else 300
    table = Table(
        "Free-segment queries (segments of length 10-150, free start points)",
        [
            "area",
            "vertices",
            "obstacles",
            "grid tiles",
            "grid vec us/q",
            "grid is_free us/q",
            "STRtree us/q",
            "no index us/q",
            "grid vec q/s",
            "is_free q/s",
            "mismatches",
        ],
    )
    scales = (1, 2, 4)
    worlds = {}
    for scale in scales:
        t = scaled_terrain(scale)
        a, b = random_segments(t, k, seed=scale)
        t.segments_free(a[:10], b[:10])  # warm up: builds the grid and its caches
        worlds[scale] = (t, a, b, a[:k_loop].tolist(), b[:k_loop].tolist())
    # Timings interleave the three terrains over several rounds and keep each one's best, so
    # that a burst of load on this shared machine cannot pass for growth with the terrain.
    best = {scale: [math.inf, math.inf] for scale in scales}
    for _ in range(2 if quick else 5):
        for scale in scales:
            t, a, b, al, bl = worlds[scale]
            start = time.perf_counter()
            t.segments_free(a, b)
            best[scale][0] = min(best[scale][0], (time.perf_counter() - start) / k)
            start = time.perf_counter()
            for i in range(k_loop):
                t.is_free(al[i], bl[i])
            best[scale][1] = min(best[scale][1], (time.perf_counter() - start) / k_loop)
    per_query: dict[int, tuple[float, float]] = {}
    for scale in scales:
        t, a, b, al, bl = worlds[scale]
        grid = t.grid
        grid_vec, grid_one = best[scale]
        got = t.segments_free(a, b)
        loop = [t.is_free(al[i], bl[i]) for i in range(k_loop)]
        polys = np.array(t.obstacles, dtype=object)
        tree = shapely.STRtree(polys)
        strtree = best_of(lambda a=a, b=b, tree=tree, polys=polys: free_strtree(tree, polys, a, b))
        ref = free_strtree(tree, polys, a, b)
        start = time.perf_counter()
        plain = [free_no_index(t, a[i], b[i]) for i in range(k_plain)]
        no_index = (time.perf_counter() - start) / k_plain
        mismatches = int(np.count_nonzero(got != ref))
        mismatches += int(np.count_nonzero(np.array(loop) != got[:k_loop]))
        mismatches += int(np.count_nonzero(np.array(plain) != got[:k_plain]))
        per_query[scale] = (grid_vec, grid_one)
        table.rows.append(
            [
                f"{scale * scale}x",
                t.n_vertices,
                t.n_obstacles,
                grid.n_tiles,
                grid_vec * 1e6,
                grid_one * 1e6,
                strtree / k * 1e6,
                no_index * 1e6,
                1.0 / grid_vec,
                1.0 / grid_one,
                mismatches,
            ]
        )
    for label, idx in (("vectorised", 0), ("is_free", 1)):
        ratio = per_query[4][idx] / per_query[1][idx]
        met = "met" if ratio <= TARGET_RATIO else "NOT met"
        table.notes.append(
            f"grid {label}: cost per query at 16x / 1x = {ratio:.2f} "
            f"(target <= {TARGET_RATIO}: {met})"
        )
    table.notes.append(
        f"mismatches: grid vs STRtree on all {k:,}, vs is_free on {k_loop:,}, vs no index on "
        f"{k_plain:,} segments"
    )
    return [table]


def visibility_section(quick: bool = False) -> list[Table]:
    """Build time of TPN and TPI at about 500, 2,000 and 5,000 vertices."""
    sizes = [(1.0, 60), (2.0, 240)] + ([] if quick else [(3.2, 600)])
    table = Table(
        "Visibility tables (TPN + TPI), one build each",
        [
            "vertices",
            "grid s",
            "build s",
            "prune s",
            "pre-test s",
            "grid segs s",
            "rays s",
            "whole s",
            "pairs tested",
            "TPN pairs",
            "TPI entries",
            "MB",
        ],
    )
    build_visibility(generate_terrain(TerrainParams(), SEED + 1))  # warm up (first calls)
    for scale, circles in sizes:
        params = TerrainParams(width=1000 * scale, height=1000 * scale, circles=circles)
        t = generate_terrain(params, SEED)
        start = time.perf_counter()
        _ = t.grid
        grid_s = time.perf_counter() - start
        start = time.perf_counter()
        vis = build_visibility(t)
        build_s = time.perf_counter() - start
        st = vis.stats
        table.rows.append(
            [
                t.n_vertices,
                grid_s,
                build_s,
                st["time_prune"],
                st["time_prefilter"],
                st["time_tpn_segments"],
                st["time_rays"],
                st["time_whole"],
                int(st["pairs_tested"]),
                vis.n_pairs,
                int(st["tpi_entries"]),
                vis.nbytes / 2**20,
            ]
        )
    table.notes.append(
        "pairs tested: pairs left by the local wedge test; the early-exit pre-test then drops "
        "those clearly crossing an edge, and Terrain.segments_free decides the rest"
    )
    return [table]


def shortest_path_section(quick: bool = False) -> list[Table]:
    """`Terrain.shortest_path` query times, and Dijkstra by csgraph vs networkx."""
    queries = 50 if quick else 200
    table = Table(
        f"Shortest paths ({queries} random free point pairs)",
        [
            "vertices",
            "graph s",
            "reduced pairs",
            "query ms",
            "p95 ms",
            "sight ms",
            "csgraph ms",
            "nx bidir ms",
        ],
    )
    for scale, circles in [(1.0, 60), (2.0, 240)]:
        params = TerrainParams(width=1000 * scale, height=1000 * scale, circles=circles)
        t = generate_terrain(params, SEED)
        _ = t.visibility
        start = time.perf_counter()
        g = path_graph(t)
        graph_s = time.perf_counter() - start
        rng = np.random.default_rng(7)
        pts = rng.uniform((0, 0), (t.width, t.height), size=(4 * queries, 2))
        pts = pts[~t.contains_points(pts)][: 2 * queries].reshape(queries, 2, 2)
        times = []
        for a, b in pts:
            start = time.perf_counter()
            t.shortest_path(a, b)
            times.append(time.perf_counter() - start)
        start = time.perf_counter()
        sights = [(sight(t, a), sight(t, b)) for a, b in pts]
        sight_ms = (time.perf_counter() - start) / queries * 1e3
        cs_ms, nx_ms = _dijkstra_compare(g, sights)
        table.rows.append(
            [
                t.n_vertices,
                graph_s,
                g.pairs.shape[0],
                float(np.mean(times)) * 1e3,
                float(np.percentile(times, 95)) * 1e3,
                sight_ms,
                cs_ms,
                nx_ms,
            ]
        )
    table.notes.append(
        "sight: finding the visible tangent vertices of both ends (Terrain.segments_free); "
        "csgraph / nx bidir: the Dijkstra step alone on the same reduced graph"
    )
    return [table]


def _dijkstra_compare(g, sights) -> tuple[float, float]:
    """Mean ms per query of the Dijkstra step: scipy csgraph vs networkx bidirectional."""
    n = g.n
    nnz = g.indices.shape[0]
    start = time.perf_counter()
    lengths_cs = []
    for (sa, da), (sb, db) in sights:
        m = csr_matrix(
            (
                np.concatenate([g.data, da]),
                np.concatenate([g.indices, sa.astype(np.int32)]),
                np.concatenate([g.indptr, [nnz + sa.shape[0]]]),
            ),
            shape=(n + 1, n + 1),
        )
        dist = dijkstra(m, directed=True, indices=n)
        lengths_cs.append(float(np.min(dist[sb] + db)) if sb.shape[0] else math.inf)
    cs_ms = (time.perf_counter() - start) / len(sights) * 1e3
    graph = nx.Graph()
    graph.add_weighted_edges_from(
        zip(g.pairs[:, 0].tolist(), g.pairs[:, 1].tolist(), g.lengths.tolist(), strict=True)
    )
    start = time.perf_counter()
    for (sa, da), (sb, db) in sights:
        graph.add_weighted_edges_from(
            ("a", u, w) for u, w in zip(sa.tolist(), da.tolist(), strict=True)
        )
        graph.add_weighted_edges_from(
            ("b", u, w) for u, w in zip(sb.tolist(), db.tolist(), strict=True)
        )
        try:
            nx.bidirectional_dijkstra(graph, "a", "b")
        except nx.NetworkXNoPath:
            pass
        graph.remove_nodes_from(["a", "b"])
    nx_ms = (time.perf_counter() - start) / len(sights) * 1e3
    return cs_ms, nx_ms
