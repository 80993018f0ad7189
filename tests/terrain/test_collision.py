"""Collision queries (free segments, points in obstacles, edges/vertices in circles) vs shapely.

The oracle for a free segment is DE-9IM: the segment is blocked iff its interior or its boundary
(end points) meets an obstacle's interior, i.e. ``relate(...)[0]`` or ``[3]`` is not ``F``.
shapely (GEOS) decides these relations exactly, so the comparison is exact too, touching cases
included.
"""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from colony.terrain import Terrain
from colony.terrain import collision as C
from colony.terrain.grid import GridIndex, TileType
from tests.terrain._random_terrain import random_terrain

# ---------------------------------------------------------------------- oracles


def shapely_free(terrain: Terrain, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    point = np.all(a == b, axis=1)
    geoms = np.where(point, shapely.points(a), shapely.linestrings(np.stack([a, b], axis=1)))
    free = np.ones(len(a), dtype=bool)
    if not terrain.obstacles:
        return free
    obstacles = np.array(terrain.obstacles, dtype=object)
    gi, pi = shapely.STRtree(obstacles).query(geoms, predicate="intersects")
    if len(gi):
        rel = shapely.relate(geoms[gi], obstacles[pi])
        blocked = np.array([r[0] != "F" or r[3] != "F" for r in rel], dtype=bool)
        free[gi[blocked]] = False
    return free


def _exact_inside(p: tuple[Fraction, Fraction], ring: list[tuple[Fraction, Fraction]]) -> int:
    """1 strictly inside, 0 on the boundary, -1 outside; rational arithmetic throughout."""
    px, py = p
    odd = False
    for (ux, uy), (wx, wy) in zip(ring, ring[1:] + ring[:1], strict=True):
        side = (wx - ux) * (py - uy) - (wy - uy) * (px - ux)
        if side == 0 and min(ux, wx) <= px <= max(ux, wx) and min(uy, wy) <= py <= max(uy, wy):
            return 0
        if (uy > py) != (wy > py) and (side > 0) == (wy > py):
            odd = not odd
    return 1 if odd else -1


def exact_free(terrain: Terrain, a, b) -> bool:
    """Independent exact reference (slow): split the segment at every contact with an edge,
    computed in rationals, and test the middle of each piece for being strictly inside."""
    ax, ay, bx, by = (Fraction(float(v)) for v in (a[0], a[1], b[0], b[1]))
    dx, dy = bx - ax, by - ay
    rings = [
        [(Fraction(float(x)), Fraction(float(y))) for x, y in np.asarray(o.exterior.coords)[:-1]]
        for o in terrain.obstacles
    ]
    if dx == 0 and dy == 0:
        return all(_exact_inside((ax, ay), r) < 1 for r in rings)
    ts = {Fraction(0), Fraction(1)}
    dd = dx * dx + dy * dy
    for ring in rings:
        for (ux, uy), (wx, wy) in zip(ring, ring[1:] + ring[:1], strict=True):
            ex, ey = wx - ux, wy - uy
            qx, qy = ux - ax, uy - ay
            denom = dx * ey - dy * ex
            if denom != 0:
                t = (qx * ey - qy * ex) / denom
                s = (qx * dy - qy * dx) / denom
                if 0 <= t <= 1 and 0 <= s <= 1:
                    ts.add(t)
            elif qx * dy - qy * dx == 0:  # collinear: the edge's end points split the segment
                for px, py in ((ux, uy), (wx, wy)):
                    t = ((px - ax) * dx + (py - ay) * dy) / dd
                    if 0 <= t <= 1:
                        ts.add(t)
    ts = sorted(ts)
    for t0, t1 in itertools.pairwise(ts):
        tm = (t0 + t1) / 2
        m = (ax + tm * dx, ay + tm * dy)
        if any(_exact_inside(m, r) == 1 for r in rings):
            return False
    return True


def check_against_oracles(terrain: Terrain, a, b, got) -> int:
    """Assert agreement with shapely, or, where shapely disagrees, with `exact_free`.

    GEOS decides most relations exactly, but not all: a segment that clips a vertex by a sliver
    of 1e-15 (a nearly collinear extension of an edge) can be reported as missing the interior.

    Returns:
        How many cases shapely got wrong.
    """
    expected = shapely_free(terrain, a, b)
    bad = np.nonzero(got != expected)[0]
    for i in bad:
        assert bool(got[i]) == exact_free(terrain, a[i], b[i]), (a[i].tolist(), b[i].tolist())
    return len(bad)


def shapely_contains(terrain: Terrain, points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if not terrain.obstacles:
        return np.zeros(len(points), dtype=bool)
    union = shapely.union_all(terrain.obstacles)
    return shapely.contains_xy(union, points[:, 0], points[:, 1])


# ---------------------------------------------------------------------- segment sets


def segment_sets(terrain: Terrain, rng: np.random.Generator, n: int) -> dict[str, tuple]:
    """Random segments of every kind the explorer and the visibility tables produce."""
    w, h = terrain.width, terrain.height
    v = terrain.vertices
    nv = terrain.n_vertices
    out: dict[str, tuple] = {}
    a = rng.uniform(0, (w, h), (n, 2))
    angle = rng.uniform(0, 2 * np.pi, n)
    length = rng.uniform(0.05, 0.2, n) * w
    out["short"] = (a, a + length[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1))
    i, j = rng.integers(0, nv, n), rng.integers(0, nv, n)
    out["vertex-vertex"] = (v[i], v[j])
    p = terrain.vertex_polygon[i]
    lo, hi = terrain.ring_start[p], terrain.ring_start[p + 1]
    k = lo + (rng.random(n) * (hi - lo)).astype(np.int64)
    out["same-polygon"] = (v[i], v[k])
    out["vertex-point"] = (v[j], rng.uniform(0, (w, h), (n, 2)))
    seg = terrain.edge_segments
    e = rng.integers(0, nv, n)
    u, x = seg[e, 0], seg[e, 1]
    s = rng.integers(-2, 4, (n, 1)) * 0.5
    t = rng.integers(-2, 4, (n, 1)) * 0.5
    # Pieces and extensions of edges (exactly collinear where the coordinates are dyadic).
    out["along-edges"] = (u + s * (x - u), u + t * (x - u))
    grid_pts = np.round(rng.uniform(0, (w, h), (2, n, 2)) / 2.5) * 2.5
    out["lattice"] = (grid_pts[0], grid_pts[1])
    out["edges"] = (seg[:, 0], seg[:, 1])
    out["points"] = (v[i], v[i])
    return out


BIG_TERRAINS = [
    dict(seed=11),
    dict(seed=12, tile_size=3.0),
    dict(seed=13, snap=0.5),
    dict(seed=14, snap=1.25, tile_size=1.25),
    dict(seed=15, tile_size=0.8),
]


@pytest.mark.slow
def test_segments_free_matches_shapely_on_many_random_segments():
    total = shapely_wrong = 0
    for params in BIG_TERRAINS:
        terrain = random_terrain(**params)
        rng = np.random.default_rng(params["seed"])
        for a, b in segment_sets(terrain, rng, 3400).values():
            got = terrain.segments_free(a, b)
            shapely_wrong += check_against_oracles(terrain, a, b, got)
            total += len(a)
    assert total >= 100_000
    assert shapely_wrong <= total // 1000


def test_exact_reference_agrees_with_shapely_and_with_us_on_ordinary_cases():
    # The fallback oracle is only trusted if it agrees with both on cases where they agree.
    terrain = random_terrain(13, snap=0.5)
    rng = np.random.default_rng(9)
    checked = 0
    for a, b in segment_sets(terrain, rng, 8).values():
        for p, q, f in zip(a[:8], b[:8], shapely_free(terrain, a[:8], b[:8]), strict=True):
            assert exact_free(terrain, p, q) == f == terrain.is_free(p, q)
            checked += 1
    assert checked == 64


def test_segment_sets_are_a_real_mix():
    terrain = random_terrain(13, snap=0.5)
    rng = np.random.default_rng(0)
    sets = segment_sets(terrain, rng, 2000)
    frees = {name: shapely_free(terrain, a, b).mean() for name, (a, b) in sets.items()}
    assert frees["edges"] == 1.0
    for name in ("short", "vertex-vertex", "same-polygon", "along-edges", "lattice"):
        assert 0.02 < frees[name] < 0.98, (name, frees[name])


def test_scalar_is_free_agrees_with_the_vectorised_form():
    for params in BIG_TERRAINS[:4]:
        terrain = random_terrain(**params)
        rng = np.random.default_rng(1)
        for a, b in segment_sets(terrain, rng, 250).values():
            expected = terrain.segments_free(a, b)
            got = np.array([terrain.is_free(p, q) for p, q in zip(a, b, strict=True)])
            np.testing.assert_array_equal(got, expected)


def test_long_scalar_segments_fall_back_to_the_vectorised_path(monkeypatch):
    terrain = random_terrain(11)
    rng = np.random.default_rng(2)
    a, b = segment_sets(terrain, rng, 300)["vertex-vertex"]
    expected = shapely_free(terrain, a, b)
    monkeypatch.setattr(C, "SCALAR_MAX_EDGES", 0)
    assert [terrain.is_free(p, q) for p, q in zip(a, b, strict=True)] == expected.tolist()


def test_chunking_does_not_change_the_answer():
    terrain = random_terrain(12)
    rng = np.random.default_rng(3)
    a, b = segment_sets(terrain, rng, 2000)["vertex-vertex"]
    whole = C.segments_free(terrain, a, b)
    np.testing.assert_array_equal(C.segments_free(terrain, a, b, chunk_tiles=50), whole)
    np.testing.assert_array_equal(whole, shapely_free(terrain, a, b))


SNAPPED = random_terrain(14, snap=1.25, tile_size=1.25)
lattice_xy = st.tuples(
    st.integers(-2, 82).map(lambda i: i * 1.25), st.integers(-2, 66).map(lambda i: i * 1.25)
)


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_grazing_segments_on_a_snapped_terrain_match_shapely(data):
    # End points on vertices or on the tile lattice, where every vertex and many edges lie too.
    v = SNAPPED.vertices
    pick_vertex = st.integers(0, len(v) - 1).map(lambda i: (float(v[i, 0]), float(v[i, 1])))
    a = data.draw(st.one_of(pick_vertex, lattice_xy))
    b = data.draw(st.one_of(pick_vertex, lattice_xy))
    expected = bool(shapely_free(SNAPPED, [a], [b])[0])
    assert SNAPPED.is_free(a, b) == expected
    assert bool(SNAPPED.segments_free([a], [b])[0]) == expected


# ---------------------------------------------------------------------- hand-made cases

SQUARE = [(1, 1), (3, 1), (3, 3), (1, 3)]
L_SHAPE = [(5, 0), (9, 0), (9, 1), (6, 1), (6, 4), (5, 4)]  # reflex vertex at (6, 1)
COLLINEAR = [(11, 1), (12, 1), (13, 1), (13, 3), (11, 3)]  # a straight vertex at (12, 1)
BIG = [(20, 0.5), (39, 0.5), (39, 19), (20, 19)]


@pytest.fixture(scope="module")
def hand() -> Terrain:
    terrain = Terrain.from_polygons([SQUARE, L_SHAPE, COLLINEAR, BIG], 40, 20)
    terrain.__dict__["grid"] = GridIndex.build(terrain, 1.0)
    return terrain


HAND_CASES = [
    # (a, b, free, why)
    ((0, 2), (2, 0), True, "touches the square's corner from outside"),
    ((0, 0), (1, 1), True, "ends on a vertex"),
    ((0, 0), (2, 2), False, "enters the square exactly at a vertex"),
    ((1, 1), (3, 3), False, "diagonal of the square through its inside"),
    ((1, 1), (3, 1), True, "the edge itself"),
    ((0, 1), (4, 1), True, "along an edge, beyond both of its vertices"),
    ((1, 0), (1, 4), True, "along the left edge of the square"),
    ((5, 2), (3, 2), True, "ends on the boundary inside an edge"),
    ((3, 2), (2, 2), False, "starts on the boundary and goes in"),
    ((3, 2), (4, 2), True, "starts on the boundary and goes out"),
    ((2, 2), (5, 5), False, "starts inside"),
    ((1.5, 1.5), (2.5, 2.5), False, "wholly inside, touching no edge"),
    ((9, 0), (6, 1), False, "diagonal inside the concave L"),
    ((9, 1), (6, 4), True, "between two vertices of the L, outside it"),
    ((9, 0), (5, 4), False, "crosses the L's inner edges"),
    ((7, 2), (5.5, 0.5), False, "enters through the reflex vertex"),
    ((7, 2), (6, 1), True, "ends on the reflex vertex from outside"),
    ((9, 1), (5.5, 1), False, "along an edge, then into the L past its reflex vertex"),
    ((7, 1), (9, 1), True, "along the L's inner edge"),
    ((10, 1), (14, 1), True, "along three collinear vertices"),
    ((12, 1), (12, 3), False, "from the straight vertex across the inside"),
    ((12, 1), (12, 0), True, "from the straight vertex outwards"),
    ((25, 5), (26, 6), False, "wholly inside filled tiles of a big polygon"),
    ((21, 1), (38, 18), False, "across many filled tiles"),
    ((19.5, 0), (19.5, 20), True, "beside the big polygon"),
    ((-5, -5), (-1, 30), True, "outside the terrain"),
    ((-5, 2), (0.5, 2), True, "partly outside the terrain"),
    ((-5, 2), (2, 2), False, "from outside the terrain into the square"),
    ((2, 2), (2, 2), False, "a point inside"),
    ((1, 1), (1, 1), True, "a point on a vertex"),
    ((4, 4), (4, 4), True, "a point outside"),
]


@pytest.mark.parametrize(("a", "b", "free", "why"), HAND_CASES, ids=[c[3] for c in HAND_CASES])
def test_hand_made_grazing_cases(hand, a, b, free, why):
    assert bool(shapely_free(hand, [a], [b])[0]) == free, "the case itself is right"
    assert hand.is_free(a, b) == free
    assert hand.is_free(b, a) == free
    assert hand.segments_free([a, b], [b, a]).tolist() == [free, free]


def test_hand_terrain_has_filled_tiles_under_the_big_polygon(hand):
    grid = hand.grid
    col, row = grid.tile_of(np.array([[25.5, 5.5], [10.5, 10.5]]))
    kinds = grid.tile_type[grid.tile_id(col, row)]
    assert kinds.tolist() == [TileType.FILLED, TileType.FREE]


def test_free_segment_queries_on_an_empty_terrain():
    terrain = Terrain.from_polygons([], 10, 10)
    assert terrain.is_free((0, 0), (10, 10))
    assert terrain.segments_free(np.zeros((3, 2)), np.ones((3, 2))).tolist() == [True] * 3
    assert not terrain.contains((5, 5))
    assert terrain.edges_in_circle((5, 5), 3).size == 0
    offsets, idx = terrain.edges_in_circles(np.zeros((2, 2)), 1.0)
    assert offsets.tolist() == [0, 0, 0] and idx.size == 0


def test_segments_free_validates_shapes(hand):
    with pytest.raises(ValueError, match="same shape"):
        hand.segments_free(np.zeros((3, 2)), np.zeros((2, 2)))
    assert hand.segments_free(np.zeros((0, 2)), np.zeros((0, 2))).shape == (0,)


# ---------------------------------------------------------------------- points


def test_contains_matches_shapely():
    for params in BIG_TERRAINS:
        terrain = random_terrain(**params)
        rng = np.random.default_rng(4)
        seg = terrain.edge_segments
        pts = np.concatenate(
            [
                rng.uniform(-2, (terrain.width + 2, terrain.height + 2), (6000, 2)),
                terrain.vertices,
                0.5 * (seg[:, 0] + seg[:, 1]),  # on axis-parallel edges exactly; others near
                seg[:, 0] + 0.25 * (seg[:, 1] - seg[:, 0]),
                np.round(rng.uniform(0, (terrain.width, terrain.height), (3000, 2)) / 1.25) * 1.25,
            ]
        )
        got = terrain.contains_points(pts)
        np.testing.assert_array_equal(got, shapely_contains(terrain, pts))
        assert not got[6000 : 6000 + terrain.n_vertices].any(), "vertices are on the boundary"
        assert got.any() and (~got).any()
        scalar = [terrain.contains(p) for p in pts[::7]]
        np.testing.assert_array_equal(scalar, got[::7])


def test_contains_hand_points(hand):
    pts = [(2, 2), (1, 2), (3, 3), (0.5, 0.5), (5.5, 3), (6, 2), (7, 2), (12, 1), (30, 10), (41, 5)]
    expected = [True, False, False, False, True, False, False, False, True, False]
    assert hand.contains_points(pts).tolist() == expected
    assert [hand.contains(p) for p in pts] == expected


# ---------------------------------------------------------------------- circles


def edge_distances(terrain: Terrain, center) -> np.ndarray:
    return shapely.distance(shapely.linestrings(terrain.edge_segments), shapely.Point(center))


def test_edges_and_vertices_in_circles_match_shapely():
    for params in BIG_TERRAINS:
        terrain = random_terrain(**params)
        rng = np.random.default_rng(5)
        k = 400
        centers = rng.uniform(-5, (terrain.width + 5, terrain.height + 5), (k, 2))
        centers[:50] = terrain.vertices[rng.integers(0, terrain.n_vertices, 50)]
        radius = rng.uniform(0, 20, k)
        offsets, edges = terrain.edges_in_circles(centers, radius)
        v_offsets, verts = terrain.vertices_in_circles(centers, radius)
        assert offsets.shape == (k + 1,) and v_offsets.shape == (k + 1,)
        seen = 0
        for i in range(k):
            got = edges[offsets[i] : offsets[i + 1]]
            d = edge_distances(terrain, centers[i])
            clear = np.abs(d - radius[i]) > 1e-9
            expected = np.nonzero(d <= radius[i])[0]
            assert np.all(np.diff(got) > 0)
            mismatch = np.setxor1d(got, expected)
            assert clear[mismatch].sum() == 0, (params, i)
            np.testing.assert_array_equal(terrain.edges_in_circle(centers[i], radius[i]), got)
            got_v = verts[v_offsets[i] : v_offsets[i + 1]]
            dv = np.linalg.norm(terrain.vertices - centers[i], axis=1)
            mismatch = np.setxor1d(got_v, np.nonzero(dv <= radius[i])[0])
            assert (np.abs(dv[mismatch] - radius[i]) > 1e-9).sum() == 0
            np.testing.assert_array_equal(terrain.vertices_in_circle(centers[i], radius[i]), got_v)
            seen += len(got)
        assert seen > 500


def test_circle_queries_scalar_radius_and_edge_cases(hand):
    # Radius 0 on a vertex: exactly the two edges at it, and the vertex itself.
    v = 2  # (3, 3) of the square
    edges = hand.edges_in_circle(hand.vertices[v], 0.0)
    assert sorted(edges.tolist()) == sorted([v, int(hand.vertex_prev[v])])
    assert hand.vertices_in_circle(hand.vertices[v], 0.0).tolist() == [v]
    # A negative or NaN radius is an empty disc.
    assert hand.edges_in_circle((2, 2), -1.0).size == 0
    assert hand.vertices_in_circle((2, 2), float("nan")).size == 0
    offsets, idx = hand.edges_in_circles([(2, 2), (2, 2)], [-1.0, 1.0])
    assert offsets.tolist() == [0, 0, 4] and idx.tolist() == [0, 1, 2, 3]
    # Scalar radius broadcast, and a disc reaching outside the terrain.
    offsets, idx = hand.edges_in_circles([(2, 2), (-1, -1)], 1.5)
    assert idx[offsets[0] : offsets[1]].tolist() == [0, 1, 2, 3]
    assert idx[offsets[1] : offsets[2]].tolist() == []
    assert hand.edges_in_circle((-1, -1), 2.9).tolist() == [0, 3]
