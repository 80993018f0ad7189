"""The scalar (plain-Python) paths of the collision queries against their vectorised forms.

Small queries run in Python (`colony.terrain.collision`'s SCALAR_* crossovers) and large ones in
numpy; both must give identical answers: the same booleans, the same sorted int64 index arrays.
The vectorised forms are checked against shapely in test_collision.py; here each scalar path is
compared with the private vectorised entry points (`_segments_free_vec`, `_contains_points_vec`,
`_edges_in_circles_vec`, `_vertices_in_circles_vec`) on many random queries, with query counts
and sizes on both sides of every crossover, and the crossovers themselves forced either way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from colony.geometry.raster import (
    Lattice,
    box_cells_scalar,
    point_cell_scalar,
    supercover_cells,
    supercover_many,
    supercover_tiles,
)
from colony.terrain import Terrain, TerrainParams, generate_terrain
from colony.terrain import collision as C
from colony.terrain.grid import GridIndex
from tests.terrain._random_terrain import random_terrain

TERRAINS = {
    "plain": lambda: random_terrain(21),
    "small-tiles": lambda: random_terrain(22, tile_size=3.0),
    "snapped": lambda: random_terrain(23, snap=1.25, tile_size=1.25),
    "snapped-coarse": lambda: random_terrain(24, snap=0.5),
    "generated": lambda: generate_terrain(TerrainParams(), seed=1),
}


@pytest.fixture(scope="module", params=list(TERRAINS))
def terrain(request) -> Terrain:
    return TERRAINS[request.param]()


def segment_sets(terrain: Terrain, rng: np.random.Generator, n: int) -> dict[str, tuple]:
    """Random segments of the kinds explorers produce, many of them grazing the boundary."""
    w, h = terrain.width, terrain.height
    v = terrain.vertices
    nv = terrain.n_vertices
    seg = terrain.edge_segments
    tile = terrain.grid.tile_w
    out: dict[str, tuple] = {}
    a = rng.uniform(0, (w, h), (n, 2))
    angle = rng.uniform(0, 2 * np.pi, n)
    for name, (lo, hi) in {"short": (0.3, 5.0), "long": (5.0, 40.0)}.items():
        length = rng.uniform(lo, hi, n) * tile
        out[name] = (a, a + length[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1))
    i, j = rng.integers(0, nv, n), rng.integers(0, nv, n)
    out["vertex-vertex"] = (v[i], v[j])
    out["vertex-point"] = (v[j], rng.uniform(0, (w, h), (n, 2)))
    e = rng.integers(0, nv, n)
    u, x = seg[e, 0], seg[e, 1]
    s = rng.integers(-2, 4, (n, 1)) * 0.5
    t = rng.integers(-2, 4, (n, 1)) * 0.5
    out["along-edges"] = (u + s * (x - u), u + t * (x - u))
    # From an edge's midpoint (on the boundary) a short way out or in.
    mid = 0.5 * (u + x)
    normal = np.stack([u[:, 1] - x[:, 1], x[:, 0] - u[:, 0]], axis=1)
    out["from-boundary"] = (mid, mid + rng.uniform(-1, 1, (n, 1)) * normal)
    lattice = np.round(rng.uniform(-tile, (w + tile, h + tile), (2, n, 2)) / tile) * tile
    out["tile-lattice"] = (lattice[0], lattice[1])
    out["points"] = (v[i], v[i])
    return out


def chunks(n: int, sizes: tuple[int, ...]):
    """Consecutive slices of ``range(n)`` cycling through the given sizes."""
    start, k = 0, 0
    while start < n:
        stop = min(n, start + sizes[k % len(sizes)])
        yield slice(start, stop)
        start, k = stop, k + 1


# Query counts on both sides of the crossovers (SCALAR_ALWAYS_SEGMENTS = 8,
# SCALAR_MAX_SEGMENTS = 64, SCALAR_MAX_POINTS = 64, SCALAR_MAX_CIRCLES = 32).
SIZES = (1, 2, 3, 8, 9, 17, 31, 33, 64, 65, 100)


# ---------------------------------------------------------------------- segments


def test_segments_scalar_and_vectorised_agree(terrain):
    rng = np.random.default_rng(5)
    scalar_chunks = vector_chunks = 0
    for kind, (a, b) in segment_sets(terrain, rng, 400).items():
        expected = C._segments_free_vec(terrain, a, b)
        got = np.array([terrain.is_free(p, q) for p, q in zip(a, b, strict=True)])
        np.testing.assert_array_equal(got, expected, err_msg=kind)
        got = np.array([terrain.is_free(q, p) for p, q in zip(a, b, strict=True)])
        np.testing.assert_array_equal(got, expected, err_msg=f"{kind} reversed")
        for part in chunks(len(a), SIZES):
            free = terrain.segments_free(a[part], b[part])
            assert free.dtype == bool and free.shape == (part.stop - part.start,)
            np.testing.assert_array_equal(free, expected[part], err_msg=kind)
            if part.stop - part.start <= C.SCALAR_MAX_SEGMENTS:
                decided = C._segments_free_scalar(terrain, a[part], b[part])
                scalar_chunks += decided is not None
                vector_chunks += decided is None
    # The compiled path takes every finite batch (no crossover is left; the vectorised pass is
    # the oracle above).
    assert scalar_chunks > 10 and vector_chunks == 0


def test_long_segments_fall_back_or_not_with_the_same_answer(terrain, monkeypatch):
    rng = np.random.default_rng(6)
    a, b = segment_sets(terrain, rng, 300)["vertex-vertex"]
    expected = C._segments_free_vec(terrain, a, b)
    for limit in (0, 3, 10**9):
        monkeypatch.setattr(C, "SCALAR_MAX_EDGES", limit)
        got = [terrain.is_free(p, q) for p, q in zip(a, b, strict=True)]
        assert got == expected.tolist(), limit
    for budget in (-1.0, 1e18):
        monkeypatch.setattr(C, "SCALAR_SEGMENTS_BUDGET", budget)
        for part in chunks(len(a), (9, 40, 64)):
            np.testing.assert_array_equal(terrain.segments_free(a[part], b[part]), expected[part])


def test_segments_with_points_and_mixed_kinds_in_one_batch(terrain):
    rng = np.random.default_rng(7)
    sets = segment_sets(terrain, rng, 20)
    a = np.concatenate([s[0] for s in sets.values()])
    b = np.concatenate([s[1] for s in sets.values()])
    order = rng.permutation(len(a))
    a, b = a[order], b[order]
    expected = C._segments_free_vec(terrain, a, b)
    for k in (1, 5, 8, 20, 64):
        for part in chunks(len(a), (k,)):
            np.testing.assert_array_equal(terrain.segments_free(a[part], b[part]), expected[part])


# ---------------------------------------------------------------------- points


def point_set(terrain: Terrain, rng: np.random.Generator, n: int) -> np.ndarray:
    w, h = terrain.width, terrain.height
    seg = terrain.edge_segments
    e = rng.integers(0, terrain.n_vertices, n)
    s = rng.integers(0, 5, (n, 1)) / 4.0
    tile = terrain.grid.tile_w
    parts = [
        rng.uniform(-0.05 * w, 1.05 * w, (n, 2)) * (1.0, h / w),
        terrain.vertices[e],  # on the boundary
        seg[e, 0] + s * (seg[e, 1] - seg[e, 0]),  # on edges (exactly, when dyadic)
        np.round(rng.uniform(0, (w, h), (n, 2)) / tile) * tile,  # tile corners
        np.array([[0.0, 0.0], [w, h], [w, 0.0], [0.0, h], [-1e-9, 1.0], [w / 2, h]]),
    ]
    return np.concatenate(parts)


def test_points_scalar_and_vectorised_agree(terrain, monkeypatch):
    rng = np.random.default_rng(8)
    p = point_set(terrain, rng, 300)
    expected = C._contains_points_vec(terrain, p)
    assert [terrain.contains(q) for q in p] == expected.tolist()
    for part in chunks(len(p), SIZES):
        got = terrain.contains_points(p[part])
        assert got.dtype == bool and got.shape == (part.stop - part.start,)
        np.testing.assert_array_equal(got, expected[part])
    monkeypatch.setattr(C, "SCALAR_MAX_POINTS", 10**9)
    np.testing.assert_array_equal(terrain.contains_points(p), expected)


# ---------------------------------------------------------------------- circles


def circle_set(terrain: Terrain, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    w, h = terrain.width, terrain.height
    seg = terrain.edge_segments
    e = rng.integers(0, terrain.n_vertices, n)
    tile = terrain.grid.tile_w
    centers = np.concatenate(
        [
            rng.uniform(-0.05 * w, 1.05 * w, (n, 2)) * (1.0, h / w),
            terrain.vertices[e],  # centred on a vertex
            0.5 * (seg[e, 0] + seg[e, 1]),  # on an edge
            np.round(rng.uniform(0, (w, h), (n, 2)) / tile) * tile,  # on tile corners
        ]
    )
    m = len(centers)
    radius = rng.choice([0.0, 0.5, 1.0, 2.0, 5.0], m) * tile * rng.uniform(0.2, 1.0, m)
    radius[rng.random(m) < 0.1] = 0.0
    radius[rng.random(m) < 0.05] = tile  # bounding squares on tile borders (with the corners)
    return centers, radius


def check_csr(offsets: np.ndarray, values: np.ndarray, k: int) -> None:
    assert offsets.dtype == np.int64 and values.dtype == np.int64
    assert offsets.shape == (k + 1,) and offsets[0] == 0 and offsets[-1] == len(values)
    for i in range(k):
        assert np.all(np.diff(values[offsets[i] : offsets[i + 1]]) > 0)


@pytest.mark.parametrize("kind", ["edges", "vertices"])
def test_circles_scalar_and_vectorised_agree(terrain, kind, monkeypatch):
    rng = np.random.default_rng(9)
    centers, radius = circle_set(terrain, rng, 120)
    one = terrain.edges_in_circle if kind == "edges" else terrain.vertices_in_circle
    many = terrain.edges_in_circles if kind == "edges" else terrain.vertices_in_circles
    vec = C._edges_in_circles_vec if kind == "edges" else C._vertices_in_circles_vec
    c, r = C._circle_args(centers, radius)
    offsets, values = vec(terrain, c, r)
    check_csr(offsets, values, len(c))
    expected = [values[offsets[i] : offsets[i + 1]] for i in range(len(c))]
    assert sum(len(x) for x in expected) > 100
    limit = "SCALAR_MAX_CIRCLE_EDGES" if kind == "edges" else "SCALAR_MAX_CIRCLE_VERTICES"
    for forced in (None, -1, 10**9):  # as configured, always numpy, always Python
        if forced is not None:
            monkeypatch.setattr(C, limit, forced)
        for i in range(len(c)):
            got = one(centers[i], radius[i])
            assert got.dtype == np.int64 and got.ndim == 1
            np.testing.assert_array_equal(got, expected[i])
        for part in chunks(len(c), SIZES):
            got_offsets, got_values = many(centers[part], radius[part])
            check_csr(got_offsets, got_values, part.stop - part.start)
            np.testing.assert_array_equal(
                got_values, values[offsets[part.start] : offsets[part.stop]]
            )
            np.testing.assert_array_equal(
                got_offsets, offsets[part.start : part.stop + 1] - offsets[part.start]
            )


def test_many_circles_both_sides_of_the_crossover(terrain, monkeypatch):
    rng = np.random.default_rng(10)
    centers, radius = circle_set(terrain, rng, 40)
    radius[::7] = -1.0  # empty discs, and a NaN one
    radius[3] = np.nan
    tile = terrain.grid.tile_w
    for fn, vec in (
        (terrain.edges_in_circles, C._edges_in_circles_vec),
        (terrain.vertices_in_circles, C._vertices_in_circles_vec),
    ):
        for r in (radius, 0.7 * tile, 3.0 * tile, 40.0 * tile):
            c, rr = C._circle_args(centers, r)
            exp_off, exp_val = vec(terrain, c, rr)
            for tiles in (-1.0, C.SCALAR_CIRCLES_TILES, 1e18):
                monkeypatch.setattr(C, "SCALAR_CIRCLES_TILES", tiles)
                for part in chunks(len(c), (1, 4, 32, 33)):
                    got_off, got_val = fn(centers[part], r if np.ndim(r) == 0 else r[part])
                    lo, hi = exp_off[part.start], exp_off[part.stop]
                    np.testing.assert_array_equal(got_val, exp_val[lo:hi])
                    np.testing.assert_array_equal(got_off, exp_off[part.start : part.stop + 1] - lo)


# ---------------------------------------------------------------------- hand-made grazing cases

SQUARE = [(1, 1), (3, 1), (3, 3), (1, 3)]
L_SHAPE = [(5, 0), (9, 0), (9, 1), (6, 1), (6, 4), (5, 4)]  # reflex vertex at (6, 1)
COLLINEAR = [(11, 1), (12, 1), (13, 1), (13, 3), (11, 3)]  # a straight vertex at (12, 1)
BIG = [(20, 0.5), (39, 0.5), (39, 19), (20, 19)]


@pytest.fixture(scope="module")
def hand() -> Terrain:
    terrain = Terrain.from_polygons([SQUARE, L_SHAPE, COLLINEAR, BIG], 40, 20)
    terrain.__dict__["grid"] = GridIndex.build(terrain, 1.0)
    return terrain


GRAZING_SEGMENTS = [
    # (a, b, free, why); tiles are 1 x 1, so every vertex is a tile corner.
    ((0, 0), (4, 4), False, "through the square's vertices, across its inside"),
    ((0, 2), (2, 0), True, "through a vertex, touching it from outside"),
    ((0, 4), (4, 0), False, "through two vertices of the square and its inside"),
    ((1, 0), (1, 4), True, "along an edge and beyond both ends"),
    ((0, 1), (4, 1), True, "along the bottom edge, on a tile border"),
    ((1.5, 1), (2.5, 1), True, "within an edge"),
    ((3, 2), (3.5, 2), True, "starts on the boundary inside an edge, goes out"),
    ((4, 2), (3, 2), True, "ends on the boundary inside an edge"),
    ((3, 2), (5, 2), True, "from one obstacle's edge to another's"),
    ((3, 2), (2.5, 2), False, "starts on the boundary, goes in"),
    ((3, 3), (3, 4), True, "from a vertex straight out"),
    ((3, 3), (2.5, 2.5), False, "from a vertex into the angle"),
    ((6, 1), (7, 2), True, "ends on the reflex vertex from outside"),
    ((6, 1), (5.5, 0.5), False, "from the reflex vertex inwards"),
    ((7, 1), (9, 1), True, "along the L's inner edge"),
    ((9, 1), (5.5, 1), False, "along an edge, then into the L past its reflex vertex"),
    ((10, 1), (14, 1), True, "along three collinear vertices"),
    ((12, 1), (12, 0), True, "from the straight vertex outwards"),
    ((12, 1), (12, 2), False, "from the straight vertex inwards"),
    ((19, 0.5), (40, 0.5), True, "along the big polygon's bottom edge, off the tile lattice"),
    ((20, 0), (20, 20), True, "along the big polygon's left edge, through its corners"),
    ((0, 0), (40, 0), True, "along the terrain border"),
    ((0, 5), (40, 5), False, "a whole tile row, into the big polygon"),
    ((0, 4.5), (19, 4.5), True, "many tiles in one row, all outside"),
    ((1, 1), (1, 1), True, "a point on a vertex"),
    ((2, 1), (2, 1), True, "a point on an edge"),
    ((2, 2), (2, 2), False, "a point inside"),
]


@pytest.mark.parametrize(
    ("a", "b", "free", "why"), GRAZING_SEGMENTS, ids=[c[3] for c in GRAZING_SEGMENTS]
)
def test_grazing_segments(hand, a, b, free, why):
    vec = C._segments_free_vec(hand, np.array([a, b], float), np.array([b, a], float))
    assert vec.tolist() == [free, free]
    assert hand.is_free(a, b) == free and hand.is_free(b, a) == free
    assert hand.segments_free([a, b], [b, a]).tolist() == [free, free]


def test_all_grazing_segments_in_one_batch(hand):
    a = np.array([c[0] for c in GRAZING_SEGMENTS], float)
    b = np.array([c[1] for c in GRAZING_SEGMENTS], float)
    expected = [c[2] for c in GRAZING_SEGMENTS]
    assert C._segments_free_vec(hand, a, b).tolist() == expected
    assert C._segments_free_scalar(hand, a, b) is not None  # small enough for Python
    assert hand.segments_free(a, b).tolist() == expected


# Edge i starts at vertex i: the square is vertices/edges 0-3 (edge 0 is (1,1)-(3,1), edge 3 is
# (1,3)-(1,1)), the L 4-9, the collinear ring 10-14, the big polygon 15-18.
GRAZING_CIRCLES = [
    # (centre, radius, edges, vertices, why)
    ((2, 0), 1.0, [0], [], "tangent to the square's bottom edge"),
    ((2, 0), 0.999, [], [], "just short of the bottom edge"),
    ((1, -1), 2.0, [0, 3], [0], "through a vertex, touching both its edges there"),
    ((3, 3), 0.0, [1, 2], [2], "radius 0 centred on a vertex"),
    ((3, 3), 0.5, [1, 2], [2], "centred on a vertex"),
    ((2, 2), 1.0, [0, 1, 2, 3], [], "inscribed: tangent to all four edges, on tile borders"),
    ((2, 2), 2.0**0.5, [0, 1, 2, 3], [0, 1, 2, 3], "circumscribed (rounded up)"),
    ((12, 1), 0.0, [10, 11], [11], "on the straight vertex"),
    ((12, 0), 1.0, [10, 11], [11], "tangent to a straight vertex's edges, from outside"),
    ((6, 1), 0.0, [6, 7], [7], "on the reflex vertex"),
    ((19, 10), 1.0, [18], [], "tangent to the big polygon's left edge"),
    ((0, 0), 0.5, [], [], "in the terrain corner"),
    ((-1, -1), 2.0**1.5, [0, 3], [0], "from outside the terrain, through a vertex"),
]


@pytest.mark.parametrize(
    ("center", "radius", "edges", "vertices", "why"),
    GRAZING_CIRCLES,
    ids=[c[4] for c in GRAZING_CIRCLES],
)
def test_grazing_circles(hand, center, radius, edges, vertices, why):
    c, r = C._circle_args([center], radius)
    assert C._edges_in_circles_vec(hand, c, r)[1].tolist() == edges
    assert C._vertices_in_circles_vec(hand, c, r)[1].tolist() == vertices
    got = hand.edges_in_circle(center, radius)
    assert got.dtype == np.int64 and got.tolist() == edges
    got = hand.vertices_in_circle(center, radius)
    assert got.dtype == np.int64 and got.tolist() == vertices
    assert hand.edges_in_circles([center], radius)[1].tolist() == edges
    assert hand.vertices_in_circles([center], radius)[1].tolist() == vertices


def test_all_grazing_circles_in_one_batch(hand):
    centers = np.array([g[0] for g in GRAZING_CIRCLES], float)
    radius = np.array([g[1] for g in GRAZING_CIRCLES])
    for fn, pos in ((hand.edges_in_circles, 2), (hand.vertices_in_circles, 3)):
        offsets, values = fn(centers, radius)
        check_csr(offsets, values, len(centers))
        got = [values[offsets[i] : offsets[i + 1]].tolist() for i in range(len(centers))]
        assert got == [g[pos] for g in GRAZING_CIRCLES]


# ---------------------------------------------------------------------- output types, edge cases


def test_empty_results_keep_their_dtypes(hand):
    for got in (
        hand.edges_in_circle((0.5, 10), 0.1),
        hand.vertices_in_circle((0.5, 10), 0.1),
        hand.edges_in_circle((2, 2), -1.0),
        hand.vertices_in_circle((2, 2), float("nan")),
    ):
        assert got.dtype == np.int64 and got.shape == (0,)
    for fn in (hand.edges_in_circles, hand.vertices_in_circles):
        offsets, values = fn([(0.5, 10), (2, 2)], [0.1, -1.0])
        assert offsets.tolist() == [0, 0, 0] and values.dtype == np.int64 and values.shape == (0,)
    assert hand.segments_free([(0, 0)], [(1, 0)]).dtype == bool
    assert hand.contains_points([(2, 2)]).dtype == bool


def test_scalar_radius_forms_agree(hand):
    centers = [(2, 2), (6, 1), (30, 10)]
    for fn in (hand.edges_in_circles, hand.vertices_in_circles):
        o1, v1 = fn(centers, 1.5)
        o2, v2 = fn(centers, np.full(3, 1.5))
        o3, v3 = fn(centers, np.array([1.5]))
        assert o1.tolist() == o2.tolist() == o3.tolist()
        assert v1.tolist() == v2.tolist() == v3.tolist()
    with pytest.raises(ValueError):
        hand.edges_in_circles(centers, np.ones(2))


def test_non_finite_queries_keep_the_vectorised_behaviour(hand):
    # Left to the vectorised code, as before the scalar paths existed.
    with pytest.raises(ValueError):
        hand.segments_free([(float("nan"), 1.0)], [(2.0, 2.0)])
    offsets, values = hand.edges_in_circles([(math.inf, 5.0)], 1.0)
    assert offsets.tolist() == [0, 0] and values.size == 0
    everything = hand.edges_in_circles([(5.0, 5.0)], math.inf)[1]
    assert everything.tolist() == list(range(hand.n_vertices))
    assert hand.edges_in_circle((5.0, 5.0), math.inf).tolist() == list(range(hand.n_vertices))
    assert not hand.contains_points([(math.nan, 1.0), (math.inf, 1.0)]).any()


def test_scalar_tables_are_built_once_per_grid(hand):
    t = C._tables(hand)
    assert C._tables(hand) is t
    assert hand.grid.memo["collision"] is t
    other = random_terrain(3)
    assert C._tables(other) is not t


# ---------------------------------------------------------------------- raster helpers


LATTICES = [
    Lattice.uniform(8.0, 6.0, 8, 6),
    Lattice.uniform(3.0, 2.5, 10, 10),
    Lattice.uniform(7.0, 7.0, 9, 5),
    Lattice.uniform(1000.0, 1000.0, 35, 35),
]


@pytest.mark.parametrize("lat", LATTICES, ids=lambda lat: f"{lat.ncols}x{lat.nrows}")
def test_scalar_walk_matches_the_vectorised_supercover(lat):
    rng = np.random.default_rng(11)
    n = 4000
    w, h = lat.xs[-1], lat.ys[-1]
    a = rng.uniform(-0.1, 1.1, (n, 2)) * (w, h)
    b = a + rng.normal(0, 0.1, (n, 2)) * (w, h)
    # End points snapped onto borders; horizontal, vertical, one-row and zero-length segments.
    snap = rng.random((n, 4)) < 0.3
    a[:, 0] = np.where(snap[:, 0], lat.xs[rng.integers(0, len(lat.xs), n)], a[:, 0])
    a[:, 1] = np.where(snap[:, 1], lat.ys[rng.integers(0, len(lat.ys), n)], a[:, 1])
    b[:, 0] = np.where(snap[:, 2], lat.xs[rng.integers(0, len(lat.xs), n)], b[:, 0])
    b[:, 1] = np.where(snap[:, 3], lat.ys[rng.integers(0, len(lat.ys), n)], b[:, 1])
    b[:400, 1] = a[:400, 1]
    b[400:800, 0] = a[400:800, 0]
    b[800:1000] = a[800:1000]
    row = rng.integers(0, lat.nrows, 400)
    a[1000:1400, 1] = lat.ys[row] + rng.uniform(0, 1, 400) * (lat.ys[row + 1] - lat.ys[row])
    b[1000:1400, 1] = lat.ys[row] + rng.uniform(0, 1, 400) * (lat.ys[row + 1] - lat.ys[row])
    seg, col, rows = supercover_many(a, b, lat)
    offsets = np.searchsorted(seg, np.arange(n + 1))
    for i in range(n):
        s = slice(offsets[i], offsets[i + 1])
        cells = supercover_cells(*a[i].tolist(), *b[i].tolist(), lat)
        assert cells == list(zip(col[s].tolist(), rows[s].tolist(), strict=True))
        tiles = supercover_tiles(*a[i].tolist(), *b[i].tolist(), lat)
        assert tiles == (rows[s] * lat.ncols + col[s]).tolist()


def test_scalar_cell_helpers_match_the_grid(terrain):
    grid = terrain.grid
    rng = np.random.default_rng(12)
    w, h = terrain.width, terrain.height
    p = np.concatenate(
        [
            rng.uniform(-0.1, 1.1, (500, 2)) * (w, h),
            np.stack(np.meshgrid(grid.lattice.xs[::3], grid.lattice.ys[::3]), -1).reshape(-1, 2),
        ]
    )
    col, row = grid.tile_of(p)
    got = [point_cell_scalar(x, y, grid.lattice) for x, y in p.tolist()]
    assert got == list(zip(col.tolist(), row.tolist(), strict=True))
    r = rng.choice([0.0, grid.tile_w, 0.3 * w], len(p))
    box, tile = grid.tiles_of_boxes(p - r[:, None], p + r[:, None])
    for i, ((x, y), ri) in enumerate(zip(p.tolist(), r.tolist(), strict=True)):
        c0, c1, r0, r1 = box_cells_scalar(x - ri, y - ri, x + ri, y + ri, grid.lattice)
        mine = [rr * grid.ncols + cc for rr in range(r0, r1 + 1) for cc in range(c0, c1 + 1)]
        assert mine == tile[box == i].tolist()
