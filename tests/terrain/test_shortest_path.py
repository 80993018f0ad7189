"""`Terrain.shortest_path`: hand-made answers, and random terrains against independent oracles."""

from __future__ import annotations

import heapq
import math

import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from colony.terrain import Terrain
from colony.terrain.generator import generate_terrain
from colony.terrain.shortest import distance_field, path_graph
from tests.terrain._random_terrain import random_terrain
from tests.terrain.test_visibility import SMALL_GEN, free_oracle, tpn_oracle

SQUARE = [(2, 2), (4, 2), (4, 4), (2, 4)]
U_SHAPE = [(2, 2), (8, 2), (8, 8), (6, 8), (6, 4), (4, 4), (4, 8), (2, 8)]  # pocket opens upwards
ROOT10 = math.sqrt(10)


def check_path(t: Terrain, a, b, length: float, points: list) -> None:
    """The answer is a chain of free segments from a to b whose length is the given one."""
    assert points[0] == tuple(map(float, a)) and points[-1] == tuple(map(float, b))
    p = np.array(points)
    seg = np.hypot(*np.diff(p, axis=0).T)
    assert length == pytest.approx(seg.sum(), rel=1e-12, abs=1e-12)
    moving = seg > 0
    assert free_oracle(t, p[:-1][moving], p[1:][moving]).all()


# ------------------------------------------------------------------------------- hand-made


def test_around_a_square():
    t = Terrain.from_polygons([SQUARE], 10, 10)
    a, b = (1, 2.5), (5, 2.5)
    length, points = t.shortest_path(a, b)
    assert length == pytest.approx(2 + 2 * math.sqrt(1.25), rel=1e-12)  # under the square
    assert points == [(1.0, 2.5), (2.0, 2.0), (4.0, 2.0), (5.0, 2.5)]
    check_path(t, a, b, length, points)
    # diagonally across: either way round, sqrt(10) twice
    length, points = t.shortest_path((1, 1), (5, 5))
    assert length == pytest.approx(2 * ROOT10, rel=1e-12)
    assert points[1] in [(4.0, 2.0), (2.0, 4.0)] and len(points) == 3


def test_a_long_detour_round_a_wall():
    """Two points a little apart on either side of a long wall: the path round its end is far
    longer than the straight line, so the search's reach (1.5 x the straight line at first) has
    to double several times before the first path found is known to be the shortest."""
    wall = [(20, 49), (180, 49), (180, 51), (20, 51)]
    far_wall = [(190, 10), (195, 10), (195, 90), (190, 90)]  # beyond the answer's reach
    t = Terrain.from_polygons([wall, far_wall], 200, 100)
    a, b = (30, 45), (30, 55)
    length, points = t.shortest_path(a, b)
    assert points == [(30.0, 45.0), (20.0, 49.0), (20.0, 51.0), (30.0, 55.0)]
    assert length == pytest.approx(2 * math.hypot(10, 4) + 2, rel=1e-12)
    check_path(t, a, b, length, points)
    # Nearer the other end the detour goes that way, and a way round both obstacles is found
    # from one side of the far one to the other.
    length, points = t.shortest_path((170, 45), (170, 55))
    assert points[1:3] == [(180.0, 49.0), (180.0, 51.0)]
    length, points = t.shortest_path((185, 50), (197, 50))
    assert length == pytest.approx(math.hypot(5, 40) + 5 + math.hypot(2, 40), rel=1e-12)
    assert len(points) == 4


def test_through_a_gap_between_two_obstacles():
    low = [(3, 0), (4, 0), (4, 4.5), (3, 4.5)]
    high = [(3, 5.5), (4, 5.5), (4, 10), (3, 10)]
    t = Terrain.from_polygons([low, high], 10, 10)
    length, points = t.shortest_path((1, 2), (7, 8))
    assert points == [(1.0, 2.0), (3.0, 4.5), (7.0, 8.0)]
    assert length == pytest.approx(math.sqrt(10.25) + math.sqrt(28.25), rel=1e-12)
    # straight through the gap
    assert t.shortest_path((1, 5), (7, 5)) == (6.0, [(1.0, 5.0), (7.0, 5.0)])


def test_concave_pocket():
    t = Terrain.from_polygons([U_SHAPE], 10, 10)
    # Goal inside the pocket, start below the U: round a side, over the top of an arm, down in.
    length, points = t.shortest_path((5, 1), (5, 5))
    assert length == pytest.approx(8 + 2 * ROOT10, rel=1e-12)
    assert points in (
        [(5.0, 1.0), (8.0, 2.0), (8.0, 8.0), (6.0, 8.0), (5.0, 5.0)],
        [(5.0, 1.0), (2.0, 2.0), (2.0, 8.0), (4.0, 8.0), (5.0, 5.0)],
    )
    check_path(t, (5, 1), (5, 5), length, points)
    # Goal behind the pocket (above the U): round a side and straight on.
    length, points = t.shortest_path((5, 1), (5, 9))
    assert length == pytest.approx(6 + 2 * ROOT10, rel=1e-12)
    assert len(points) == 4
    # From inside the pocket out through its mouth: direct.
    assert t.shortest_path((5, 5), (5, 9)) == (4.0, [(5.0, 5.0), (5.0, 9.0)])
    # Deep in the pocket to beside it: up to an arm's inner top corner, round it.
    length, points = t.shortest_path((5, 4.5), (9, 5))
    assert points == [(5.0, 4.5), (6.0, 8.0), (8.0, 8.0), (9.0, 5.0)]
    check_path(t, (5, 4.5), (9, 5), length, points)


def enclosure() -> Terrain:
    """Four bars enclosing the square [3, 7]^2 of a 10 x 10 terrain.

    On a valid terrain the free space is connected (obstacles never touch and their outlines can
    be walked along), so an enclosure needs overlapping bars, built without validation.
    """
    bars = [
        [(2, 2), (3, 2), (3, 8), (2, 8)],
        [(7, 2), (8, 2), (8, 8), (7, 8)],
        [(1.5, 1.5), (8.5, 1.5), (8.5, 2.5), (1.5, 2.5)],
        [(1.5, 7.5), (8.5, 7.5), (8.5, 8.5), (1.5, 8.5)],
    ]
    rings = [np.array(r, dtype=float) for r in bars]
    return Terrain._from_rings(rings, [shapely.Polygon(r) for r in rings], 10.0, 10.0, None)


def test_enclosed_goal_is_unreachable():
    t = enclosure()
    assert t.shortest_path((0.5, 0.5), (5, 5)) == (math.inf, [])
    assert t.shortest_path((5, 5), (0.5, 9.5)) == (math.inf, [])
    assert t.shortest_path((4, 4), (6, 6))[0] == pytest.approx(math.sqrt(8))  # both inside
    length, _ = t.shortest_path((0.5, 0.5), (9.5, 9.5))  # both outside: round the frame
    assert math.isfinite(length)


def test_unusable_end_points():
    t = Terrain.from_polygons([SQUARE], 10, 10)
    assert t.shortest_path((1, 1), (3, 3)) == (math.inf, [])  # goal inside the obstacle
    assert t.shortest_path((3, 3), (1, 1)) == (math.inf, [])
    assert t.shortest_path((1, 1), (11, 1)) == (math.inf, [])  # outside the bounds
    assert t.shortest_path((1, 1), (1, -0.5)) == (math.inf, [])
    assert t.shortest_path((1, 1), (np.nan, 1)) == (math.inf, [])
    # on the boundary is free: the goal at an edge's midpoint, and at a vertex
    length, points = t.shortest_path((1, 3), (3, 4))
    check_path(t, (1, 3), (3, 4), length, points)
    assert length == pytest.approx(math.sqrt(2) + 1)
    length, points = t.shortest_path((3, 1), (4, 4))
    assert length == pytest.approx(math.sqrt(2) + 2)
    check_path(t, (3, 1), (4, 4), length, points)
    # from a vertex: along an edge, then round the next corner
    length, points = t.shortest_path((2, 2), (5, 5))
    assert length == pytest.approx(2 + ROOT10)
    check_path(t, (2, 2), (5, 5), length, points)
    # the terrain's own corners are in bounds (round the square's corner (4, 2) or (2, 4))
    assert t.shortest_path((0, 0), (10, 10))[0] == pytest.approx(math.sqrt(20) + 10)


def test_same_point():
    t = Terrain.from_polygons([SQUARE], 10, 10)
    assert t.shortest_path((1, 1), (1, 1)) == (0.0, [(1.0, 1.0), (1.0, 1.0)])
    assert t.shortest_path((2, 2), (2, 2)) == (0.0, [(2.0, 2.0), (2.0, 2.0)])  # a vertex


def test_graph_is_cached_and_reduced():
    t = random_terrain(2, cells=3)
    g = path_graph(t)
    assert path_graph(t) is g
    vis = t.visibility
    assert 0 < g.pairs.shape[0] < vis.n_pairs  # bitangent pairs only
    assert vis.visible_many(g.pairs[:, 0], g.pairs[:, 1]).all()
    assert g.indptr[-1] == g.indices.shape[0] == 2 * g.pairs.shape[0]


# ------------------------------------------------------------------------------- oracles


def grid_path_length(t: Terrain, a, b, cell: float) -> float:
    """8-connected A* over free cell centres (moves only along free segments); a and b are joined
    to the free centres of the 5 x 5 cells around them."""
    nx_, ny_ = int(t.width // cell), int(t.height // cell)
    cx = (np.arange(nx_) + 0.5) * cell
    cy = (np.arange(ny_) + 0.5) * cell
    centres = np.stack(np.meshgrid(cx, cy, indexing="ij"), axis=-1).reshape(-1, 2)
    ok = ~shapely.contains_properly(
        shapely.union_all(list(t.obstacles)), shapely.points(centres)
    ).reshape(nx_, ny_)
    moves = [(1, 0), (0, 1), (1, 1), (1, -1)]
    adj: dict[int, list[tuple[int, float]]] = {}
    src, dst = [], []
    for dx, dy in moves:
        i, j = np.meshgrid(np.arange(nx_), np.arange(ny_), indexing="ij")
        i2, j2 = i + dx, j + dy
        valid = (i2 >= 0) & (i2 < nx_) & (j2 >= 0) & (j2 < ny_)
        i, j, i2, j2 = i[valid], j[valid], i2[valid], j2[valid]
        both = ok[i, j] & ok[i2, j2]
        src.append((i * ny_ + j)[both])
        dst.append((i2 * ny_ + j2)[both])
    src, dst = np.concatenate(src), np.concatenate(dst)
    free = free_oracle(t, centres[src], centres[dst])
    for u, v in zip(src[free].tolist(), dst[free].tolist(), strict=True):
        w = float(np.hypot(*(centres[u] - centres[v])))
        adj.setdefault(u, []).append((v, w))
        adj.setdefault(v, []).append((u, w))
    start, goal = -1, -2
    pa, pb = np.asarray(a, float), np.asarray(b, float)
    for end, p in ((start, pa), (goal, pb)):
        ci, cj = int(p[0] // cell), int(p[1] // cell)
        near = [
            (i, j)
            for i in range(ci - 2, ci + 3)
            for j in range(cj - 2, cj + 3)
            if 0 <= i < nx_ and 0 <= j < ny_ and ok[i, j]
        ]
        if not near:
            continue
        ids = np.array([i * ny_ + j for i, j in near])
        f = free_oracle(t, np.tile(p, (len(ids), 1)), centres[ids])
        for u in ids[f].tolist():
            w = float(np.hypot(*(centres[u] - p)))
            adj.setdefault(end, []).append((u, w))
            adj.setdefault(u, []).append((end, w))

    def pos(u: int) -> np.ndarray:
        return pa if u == start else pb if u == goal else centres[u]

    best = {start: 0.0}
    heap = [(float(np.hypot(*(pb - pa))), 0.0, start)]
    while heap:
        _, g, u = heapq.heappop(heap)
        if u == goal:
            return g
        if g > best.get(u, math.inf):
            continue
        for v, w in adj.get(u, []):
            ng = g + w
            if ng < best.get(v, math.inf):
                best[v] = ng
                heapq.heappush(heap, (ng + float(np.hypot(*(pb - pos(v)))), ng, v))
    return math.inf


def random_free_points(t: Terrain, rng: np.random.Generator, k: int) -> np.ndarray:
    pts = rng.uniform([0, 0], [t.width, t.height], size=(20 * k, 2))
    inside = shapely.contains_properly(shapely.union_all(list(t.obstacles)), shapely.points(pts))
    return pts[~inside][:k]


@pytest.mark.parametrize("seed", range(22))
def test_random_terrains_against_a_grid_search(seed):
    t = random_terrain(seed, cells=3) if seed % 3 else generate_terrain(SMALL_GEN, seed)
    rng = np.random.default_rng(100 + seed)
    cell = max(t.width, t.height) / 60
    for a, b in random_free_points(t, rng, 4).reshape(2, 2, 2):
        length, points = t.shortest_path(a, b)
        grid = grid_path_length(t, a, b, cell)
        assert math.isfinite(length)  # free space is connected
        check_path(t, a, b, length, points)
        assert length <= grid + 1e-9
        assert length >= np.hypot(*(b - a)) - 1e-9
        # and the grid search is a fair oracle: within its discretisation of the true optimum
        assert grid <= 1.09 * length + 6 * cell


@pytest.mark.parametrize("seed", range(6))
def test_matches_dijkstra_on_the_full_visibility_graph(seed):
    t = random_terrain(seed, cells=2) if seed % 2 else generate_terrain(SMALL_GEN, seed)
    tpn = tpn_oracle(t)
    n = t.n_vertices
    rng = np.random.default_rng(seed)
    for a, b in random_free_points(t, rng, 8).reshape(4, 2, 2):
        g = nx.Graph()
        i, j = np.nonzero(np.triu(tpn, 1))
        w = np.hypot(*(t.vertices[i] - t.vertices[j]).T)
        g.add_weighted_edges_from(zip(i.tolist(), j.tolist(), w.tolist(), strict=True))
        for name, p in (("a", a), ("b", b)):
            seen = free_oracle(t, np.tile(p, (n, 1)), t.vertices)
            d = np.hypot(*(t.vertices - p).T)
            g.add_weighted_edges_from((name, int(k), float(d[k])) for k in np.flatnonzero(seen))
        if free_oracle(t, a, b)[0]:
            g.add_edge("a", "b", weight=float(np.hypot(*(b - a))))
        want = nx.dijkstra_path_length(g, "a", "b")
        length, points = t.shortest_path(a, b)
        assert length == pytest.approx(want, rel=1e-9)
        check_path(t, a, b, length, points)


# ---------------------------------------------------------------------- distance field


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    snap=st.sampled_from([None, 1.0]),
    generated=st.booleans(),
)
def test_the_distance_field_gives_the_shortest_path_lengths(seed, snap, generated):
    """`distance_field` to one goal, then a query from each of several free points: the
    lengths of `shortest_path` (checked itself against networkx above), up to rounding, on
    random terrains, snapped ones (collinear vertices, axis-parallel edges) and generated ones;
    from the goal itself 0, and from a vertex too."""
    if generated:
        t = generate_terrain(SMALL_GEN, seed % 50)
    else:
        t = random_terrain(seed, cells=3, snap=snap)
    rng = np.random.default_rng(seed)
    points = random_free_points(t, rng, 7)
    goal, starts = points[0], [*points[1:], t.vertices[int(rng.integers(t.n_vertices))]]
    field = distance_field(t, goal)
    assert field.length_from(goal) == 0.0
    for p in starts:
        want = t.shortest_path(p, goal)[0]
        assert field.length_from(p) == pytest.approx(want, rel=1e-12, abs=1e-12)


def test_the_distance_field_outside_the_free_space():
    t = Terrain.from_polygons([SQUARE], 10, 10)
    field = distance_field(t, (9.0, 9.0))
    assert field.length_from((3, 3)) == math.inf  # inside the obstacle
    assert field.length_from((11, 1)) == math.inf  # outside the bounds
    assert field.length_from((np.nan, 1)) == math.inf
    assert field.length_from((1, 1)) == pytest.approx(t.shortest_path((1, 1), (9, 9))[0])
    assert field.length_from((5, 5)) == pytest.approx(math.sqrt(32))  # in straight sight
    with pytest.raises(ValueError, match="goal"):
        distance_field(t, (3.0, 3.0))


def test_the_distance_field_of_an_enclosure():
    """No path into an enclosure (overlapping bars, built without validation): inf."""
    t = enclosure()
    field = distance_field(t, (0.5, 0.5))
    assert field.length_from((5, 5)) == math.inf
    assert field.length_from((9.5, 9.5)) == pytest.approx(
        t.shortest_path((9.5, 9.5), (0.5, 0.5))[0]
    )
