"""`colony.terrain.hull`: the k-nearest-neighbours concave hull and the convex hull.

shapely is the oracle for validity, containment and the convex hull; exact rational arithmetic
(`fractions.Fraction`) is the oracle where shapely's own rounding could blur a degenerate case.
"""

from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Polygon

from colony.terrain import hull as hull_module
from colony.terrain.hull import HullError, concave_hull, convex_hull

SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --- oracles ----------------------------------------------------------------------------------


def exact_orient(a, b, c) -> int:
    """Exact sign of the turn a -> b -> c (+1 left, -1 right, 0 collinear)."""
    ax, ay, bx, by, cx, cy = (Fraction(float(v)) for v in (*a, *b, *c))
    det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    return (det > 0) - (det < 0)


def exactly_degenerate(points: np.ndarray) -> bool:
    """Fewer than 3 distinct points, or all of them exactly on one line."""
    distinct = np.unique(np.asarray(points, dtype=float) + 0.0, axis=0)
    if len(distinct) < 3:
        return True
    a, b = distinct[0], distinct[1]
    return all(exact_orient(a, b, c) == 0 for c in distinct[2:])


def flatness(points: np.ndarray) -> float:
    """Over lines through two of the points, the least largest distance of a point from the
    line, divided by the diameter of the set: 0 for collinear points, ~width/length otherwise.
    """
    p = np.unique(np.asarray(points, dtype=float) + 0.0, axis=0)
    d = p[None, :, :] - p[:, None, :]  # d[i, j] = p[j] - p[i]
    length = np.hypot(d[..., 0], d[..., 1])
    i, j = np.nonzero(np.triu(length > 0, 1))
    rel = p[None, :, :] - p[i][:, None, :]
    cross = d[i, j, 0][:, None] * rel[..., 1] - d[i, j, 1][:, None] * rel[..., 0]
    return float((np.abs(cross).max(axis=1) / length[i, j]).min() / length.max())


def hullable(points: np.ndarray) -> bool:
    """Whether the points get a hull at all (`check_concave` checks that decision)."""
    try:
        convex_hull(points)
    except HullError:
        return False
    return True


def signed_area(ring: np.ndarray) -> float:
    """Shoelace about the first vertex (absolute coordinates would cancel for tiny polygons)."""
    x, y = (ring - ring[0]).T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def assert_valid_hull(points: np.ndarray, idx: np.ndarray) -> Polygon:
    """The ring is a valid simple CCW polygon of first-occurrence indices holding every point."""
    points = np.asarray(points, dtype=float)
    assert idx.ndim == 1 and np.issubdtype(idx.dtype, np.integer)
    assert len(idx) >= 3
    assert len(set(idx.tolist())) == len(idx), "repeated index"
    assert idx.min() >= 0 and idx.max() < len(points)
    ring = points[idx]
    assert len(np.unique(ring, axis=0)) == len(ring), "repeated vertex"
    for i in idx.tolist():  # an index is the first occurrence of its point
        assert not (points[:i] == points[i]).all(axis=1).any()
    poly = Polygon(ring)
    assert poly.is_valid, shapely.is_valid_reason(poly)
    assert signed_area(ring) > 0 and poly.exterior.is_ccw
    tol = 1e-9 * float(np.abs(points).max())
    assert float(shapely.distance(poly, shapely.points(points)).max()) <= tol
    return poly


def assert_is_convex_hull_exactly(points: np.ndarray, idx: np.ndarray) -> None:
    """Exact check: every vertex turns strictly left and no point is right of any edge."""
    ring = np.asarray(points, dtype=float)[idx]
    m = len(ring)
    for i in range(m):
        a, b, c = ring[i - 1], ring[i], ring[(i + 1) % m]
        assert exact_orient(a, b, c) > 0, "collinear or reflex vertex on a convex hull"
    for i in range(m):
        a, b = ring[i], ring[(i + 1) % m]
        assert all(exact_orient(a, b, p) >= 0 for p in points), "point outside the hull"


def assert_matches_shapely_convex_hull(points: np.ndarray, idx: np.ndarray) -> None:
    ours = Polygon(np.asarray(points)[idx])
    theirs = MultiPoint(np.asarray(points)).convex_hull
    assert ours.equals(theirs)
    assert ours.area == pytest.approx(theirs.area, rel=1e-9)
    # shapely keeps collinear points off its hull too: same number of vertices
    assert len(idx) == len(theirs.exterior.coords) - 1


def check_concave(points: np.ndarray, k: int) -> None:
    """The hull property, or HullError when the points are (nearly) degenerate.

    Collinear within 1e-9 of the extent counts as collinear, so: exactly degenerate sets
    must raise, clearly flat ones (flatness <= ~1e-9) may raise, and nothing else may.
    """
    points = np.asarray(points, dtype=float)
    if exactly_degenerate(points):
        with pytest.raises(HullError):
            concave_hull(points, k)
        with pytest.raises(HullError):
            convex_hull(points)
        return
    try:
        idx, k_used = concave_hull(points, k)
    except HullError:
        assert flatness(points) <= 1.1e-9
        with pytest.raises(HullError):
            convex_hull(points)
        return
    n_unique = len(np.unique(points + 0.0, axis=0))
    assert_valid_hull(points, idx)
    if n_unique == 3:
        assert k_used == 3
    else:
        assert min(max(k, 3), n_unique - 1) <= k_used <= n_unique - 1
    chull = convex_hull(points)
    assert_valid_hull(points, chull)
    assert_is_convex_hull_exactly(points, chull)
    # the largest k is the convex hull
    big, k_big = concave_hull(points, n_unique + 5)
    np.testing.assert_array_equal(big, chull)
    assert k_big == (3 if n_unique == 3 else n_unique - 1)


# --- point sets -------------------------------------------------------------------------------


def disc(rng: np.random.Generator, n: int, centre=(0.0, 0.0), radius=100.0) -> np.ndarray:
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    r = radius * np.sqrt(rng.uniform(0.0, 1.0, n))
    return np.column_stack((centre[0] + r * np.cos(angle), centre[1] + r * np.sin(angle)))


def three_discs(seed: int, n: int = 150) -> np.ndarray:
    """Points in a union of 3 overlapping discs: a blob with dents, like a generator group."""
    rng = np.random.default_rng(seed)
    sizes = rng.multinomial(n, [1 / 3] * 3)
    centres = [(500.0, 500.0), (560.0, 520.0), (530.0, 575.0)]
    return np.vstack(
        [disc(rng, s, c, r) for s, c, r in zip(sizes, centres, (45.0, 40.0, 35.0), strict=True)]
    )


def u_shape(step: float = 0.5) -> np.ndarray:
    """A dense grid over a "U": two 2-wide arms of height 10 joined by a 2-high base."""
    g = np.arange(0.0, 10.0 + step / 2, step)
    xx, yy = np.meshgrid(g, g)
    pts = np.column_stack((xx.ravel(), yy.ravel()))
    keep = (pts[:, 1] <= 2.0) | (pts[:, 0] <= 2.0) | (pts[:, 0] >= 8.0)
    return pts[keep]


def magnitudes(smallest: float, largest: float) -> st.SearchStrategy[float]:
    """0 or a float with ``smallest <= |x| <= largest``.

    Tiny non-zero values are left out on purpose: where products of coordinate differences
    underflow, shapely (the oracle) and float areas break down, though the hull is still exact.
    """
    return st.one_of(st.just(0.0), st.floats(smallest, largest), st.floats(-largest, -smallest))


coord = magnitudes(1e-100, 1000.0)
box_points = st.lists(st.tuples(coord, coord), min_size=3, max_size=60)


@st.composite
def collinear_points(draw) -> list[tuple[float, float]]:
    """Points exactly on an integer line, plus a few (possibly zero) off it."""
    x0, y0 = draw(st.integers(-50, 50)), draw(st.integers(-50, 50))
    a, b = draw(st.tuples(st.integers(-5, 5), st.integers(-5, 5)).filter(lambda ab: ab != (0, 0)))
    ts = draw(st.lists(st.integers(-20, 20), min_size=2, max_size=30, unique=True))
    pts = [(float(x0 + t * a), float(y0 + t * b)) for t in ts]
    pts += draw(st.lists(st.tuples(coord, coord), max_size=3))
    return draw(st.permutations(pts))


@st.composite
def nearly_collinear_points(draw) -> list[tuple[float, float]]:
    """Float points p0 + t * d: collinear up to rounding, the hardest case for predicates."""
    p0 = draw(st.tuples(coord, coord))
    d = draw(st.tuples(magnitudes(1e-30, 10.0), magnitudes(1e-30, 10.0)))
    ts = draw(st.lists(magnitudes(1e-30, 50.0), min_size=3, max_size=30))
    return [(p0[0] + t * d[0], p0[1] + t * d[1]) for t in ts]


@st.composite
def duplicated_points(draw) -> list[tuple[float, float]]:
    """A few distinct points, each repeated a random number of times, shuffled."""
    base = draw(st.lists(st.tuples(coord, coord), min_size=1, max_size=20))
    picks = draw(st.lists(st.integers(0, len(base) - 1), min_size=3, max_size=60))
    return draw(st.permutations(base + [base[i] for i in picks]))


@st.composite
def clustered_points(draw) -> list[tuple[float, float]]:
    """Tight clusters (points within 1e-6 of a centre) plus a few far points."""
    pts = draw(st.lists(st.tuples(coord, coord), min_size=0, max_size=5))
    jitter = magnitudes(1e-15, 1e-6)
    for _ in range(draw(st.integers(1, 3))):
        cx, cy = draw(st.tuples(coord, coord))
        offsets = draw(st.lists(st.tuples(jitter, jitter), min_size=1, max_size=15))
        pts += [(cx + dx, cy + dy) for dx, dy in offsets]
    return pts


@st.composite
def grid_points(draw) -> list[tuple[float, float]]:
    """A subset of an integer grid, scaled by a power of two: many exactly collinear triples."""
    w, h = draw(st.integers(2, 8)), draw(st.integers(2, 8))
    cells = [(i, j) for i in range(w) for j in range(h)]
    chosen = draw(st.lists(st.sampled_from(cells), min_size=3, max_size=len(cells), unique=True))
    scale = 2.0 ** draw(st.integers(-3, 3))
    return [(i * scale, j * scale) for i, j in chosen]


lattice = st.builds(lambda i, e: i * 2.0**e, st.integers(-(2**30), 2**30), st.integers(-40, 40))


@st.composite
def hard_triples(draw) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triples near or on a line: random floats, a dyadic lattice, or wide-magnitude mixes.

    The "unimodular" case has exact differences but products past 53 bits: integer vectors
    u, v with cross(u, v) = +-1 and entries near 2**40, where a float determinant is 0 or of
    the wrong sign.
    """
    if draw(st.booleans()):
        p, q = draw(st.integers(2**20, 2**40)), draw(st.integers(2**20, 2**40))
        g = math.gcd(p, q)
        p, q = p // g, q // g
        # r, s with p * s - q * r = 1, from the inverse of p modulo q
        s = pow(p, -1, q) if q > 1 else 0
        r = (p * s - 1) // q
        if draw(st.booleans()):
            r, s = -r, -s
        r, s = r + 2 * p, s + 2 * q  # farther along, still unimodular
        a = np.array([draw(st.integers(-(2**40), 2**40)) for _ in range(2)], dtype=float)
        return a, a + np.array([p, q], dtype=float), a + np.array([r, s], dtype=float)
    # "wide": huge and tiny integers together, so differences round (to short mantissas)
    wide = st.one_of(
        st.integers(-3, 3).map(float),
        st.builds(lambda e, i: 2.0**e + i, st.integers(50, 62), st.integers(-3, 3)),
    )
    value = draw(st.sampled_from([coord, lattice, wide, magnitudes(1e-140, 1e140)]))
    a, b, c = (np.array(draw(st.tuples(value, value))) for _ in range(3))
    how = draw(st.sampled_from(["as drawn", "on ab", "beside ab"]))
    if how != "as drawn":
        # Put c on (or a hair off) the line ab, where floating point alone gets the sign wrong.
        c = a + draw(st.sampled_from([0.37, 2.0, -0.5])) * (b - a)
        if how == "beside ab":
            c = c + (c - a)[::-1] * 1e-17
    return a, b, c


k_values = st.integers(-2, 12)


# --- the largest k is the convex hull --------------------------------------------------------


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("n", [4, 10, 60, 200])
def test_largest_k_is_the_convex_hull(seed, n):
    pts = disc(np.random.default_rng(seed), n, (300.0, 200.0), 50.0)
    for k in (n - 1, 10 * n):
        idx, k_used = concave_hull(pts, k)
        assert k_used == n - 1
        assert_valid_hull(pts, idx)
        assert_matches_shapely_convex_hull(pts, idx)
    assert_matches_shapely_convex_hull(pts, convex_hull(pts))


def test_convex_hull_leaves_collinear_points_off():
    xx, yy = np.meshgrid(np.arange(5.0), np.arange(4.0))
    pts = np.column_stack((xx.ravel(), yy.ravel()))
    idx = convex_hull(pts)
    assert sorted(map(tuple, pts[idx].tolist())) == [(0, 0), (0, 3), (4, 0), (4, 3)]
    assert pts[idx[0]].tolist() == [0.0, 0.0]  # starts at the lowest, then leftmost point
    assert_matches_shapely_convex_hull(pts, idx)


# --- small k follows the shape ----------------------------------------------------------------


@pytest.mark.parametrize("small_k", [3, 5])
def test_small_k_gives_less_area_and_more_vertices(small_k):
    areas = {small_k: [], 30: []}
    counts = {small_k: [], 30: []}
    for seed in range(20):
        pts = three_discs(seed)
        for k in areas:
            idx, _ = concave_hull(pts, k)
            poly = assert_valid_hull(pts, idx)
            areas[k].append(poly.area)
            counts[k].append(len(idx))
    assert np.mean(areas[small_k]) < 0.97 * np.mean(areas[30])
    assert np.mean(counts[small_k]) > 1.3 * np.mean(counts[30])


def test_concavity_of_a_u_is_followed():
    pts = u_shape()
    idx, k_used = concave_hull(pts, 5)
    poly = assert_valid_hull(pts, idx)
    convex_area = MultiPoint(pts).convex_hull.area
    assert convex_area == pytest.approx(100.0)
    assert k_used < 10
    # the U itself has area 52; the hull must not bridge the notch
    assert poly.area < 0.6 * convex_area
    assert not poly.covers(shapely.Point(5.0, 6.0))


def test_k_used_is_reproducible():
    for seed in range(10):
        pts = three_discs(seed, 120)
        idx, k_used = concave_hull(pts, 3)
        assert 3 <= k_used <= len(pts) - 1
        again, k_again = concave_hull(pts, k_used)
        np.testing.assert_array_equal(again, idx)
        assert k_again == k_used


# --- property-based ---------------------------------------------------------------------------


@SETTINGS
@given(box_points, k_values)
def test_property_random_box(points, k):
    check_concave(np.array(points), k)


@SETTINGS
@given(collinear_points(), k_values)
def test_property_collinear(points, k):
    check_concave(np.array(points), k)


@SETTINGS
@given(nearly_collinear_points(), k_values)
def test_property_nearly_collinear(points, k):
    check_concave(np.array(points), k)


@SETTINGS
@given(duplicated_points(), k_values)
def test_property_duplicates(points, k):
    pts = np.array(points)
    check_concave(pts, k)
    if hullable(pts):
        # same hull as on the deduplicated points, mapped back to first occurrences
        _, first = np.unique(pts, axis=0, return_index=True)
        first = np.sort(first)
        idx, k_used = concave_hull(pts, k)
        idx_unique, k_unique = concave_hull(pts[first], k)
        np.testing.assert_array_equal(idx, first[idx_unique])
        assert k_used == k_unique


@SETTINGS
@given(clustered_points(), k_values)
def test_property_tight_clusters(points, k):
    check_concave(np.array(points), k)


@SETTINGS
@given(st.lists(st.tuples(coord, coord), min_size=3, max_size=3), k_values)
def test_property_three_points(points, k):
    pts = np.array(points)
    check_concave(pts, k)
    if hullable(pts):
        idx, k_used = concave_hull(pts, k)
        assert sorted(idx.tolist()) == [0, 1, 2] and k_used == 3


@SETTINGS
@given(grid_points(), k_values)
def test_property_grid(points, k):
    pts = np.array(points)
    check_concave(pts, k)
    if hullable(pts):
        assert_matches_shapely_convex_hull(pts, convex_hull(pts))


@SETTINGS
@given(box_points, k_values, st.integers(-6, 6))
def test_property_power_of_two_scaling_changes_nothing(points, k, e):
    pts = np.array(points)
    if not hullable(pts):
        return
    idx, k_used = concave_hull(pts, k)
    scaled_idx, scaled_k = concave_hull(pts * 2.0**e, k)
    np.testing.assert_array_equal(scaled_idx, idx)
    assert scaled_k == k_used


@settings(max_examples=250, deadline=None)
@given(st.lists(hard_triples(), min_size=1, max_size=40))
def test_orientation_predicate_is_exact(triples):
    # one vectorised call, so both the one-by-one and the batched exact paths are exercised
    a, b, c = (np.array(column) for column in zip(*triples, strict=True))
    assert np.isfinite(c).all()
    exact = [exact_orient(*t) for t in triples]
    got = hull_module._orient(a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1])
    assert got.tolist() == exact
    assert [hull_module._orient_scalar(*p, *q, *r) for p, q, r in triples] == exact


# --- the walk's rules (private helpers) --------------------------------------------------------


def clear(points, hull, cand) -> list[bool]:
    """`_clear_of_hull` for the walk at ``hull[-1]`` with start ``hull[0]``."""
    pts = np.asarray(points, dtype=float)
    x, y = pts[:, 0].copy(), pts[:, 1].copy()
    h = np.asarray(hull, dtype=np.intp)
    a, b = pts[h[:-1]], pts[h[1:]]
    ebox = np.zeros((4, len(pts)))
    ebox[:, : len(h) - 1] = [
        np.minimum(a[:, 0], b[:, 0]),
        np.maximum(a[:, 0], b[:, 0]),
        np.minimum(a[:, 1], b[:, 1]),
        np.maximum(a[:, 1], b[:, 1]),
    ]
    ok = hull_module._clear_of_hull(np.asarray(cand), hull[0], x, y, h, len(h), ebox)
    return ok.tolist()


SQUARE_PATH = [(0, 0), (4, 0), (4, 4), (0, 4)]  # walked 0 -> 1 -> 2 -> 3, now at (0, 4)
LEFT_PATH = [(0, 0), (4, 0), (4, 4), (-3, 4), (-2, 0)]  # now at (-2, 0), on the line of edge 0
POCKET_PATH = [(0, 0), (4, 0), (4, 4), (-1, 1), (1, 3)]  # edge (4,4)-(-1,1) hides the start
RIGHT_PATH = [(0, 0), (4, 0), (4, 4), (6, 5), (7, 1)]  # now at (7, 1), right of edge x = 4
BELOW_PATH = [(0, 0), (4, 0), (5, -3), (2, -3)]  # now at (2, -3), below edge y = 0


@pytest.mark.parametrize(
    ("path", "candidate", "expected", "why"),
    [
        (SQUARE_PATH, (-1, 2), True, "clear of every edge"),
        (SQUARE_PATH, (2, 2), True, "inside, clear"),
        (SQUARE_PATH, (6, 2), False, "crosses edge (4,0)-(4,4)"),
        (SQUARE_PATH, (4, 2), False, "ends on edge (4,0)-(4,4): touching counts"),
        (SQUARE_PATH, (2, 4), False, "doubles back along the previous edge"),
        (SQUARE_PATH, (6, 4), False, "back past the previous edge, through vertex (4,4)"),
        (SQUARE_PATH, (2, -1), False, "crosses the first edge"),
        (SQUARE_PATH, (2, 0), False, "ends on the first edge"),
        (SQUARE_PATH, None, True, "closes at the start, which it shares with the first edge"),
        (LEFT_PATH, (1, 0), False, "collinear with the first edge and overlapping it"),
        (LEFT_PATH, (-1, 0), True, "collinear with the first edge but short of it"),
        (POCKET_PATH, None, False, "the closing edge crosses edge (4,4)-(-1,1)"),
        (POCKET_PATH, (0, 4), True, "clear, leaving the pocket"),
        # touching exactly where the bounding boxes only just meet
        (RIGHT_PATH, (4, 2), False, "ends on edge (4,0)-(4,4) from its right"),
        (RIGHT_PATH, (4.5, 2), True, "stops just short of edge (4,0)-(4,4)"),
        (BELOW_PATH, (1, 0), False, "ends on the first edge from below"),
    ],
)
def test_clear_of_hull(path, candidate, expected, why):
    points = path if candidate is None else [*path, candidate]
    cand = 0 if candidate is None else len(path)  # None: the start, closing the ring
    assert clear(points, list(range(len(path))), [cand]) == [expected], why


def test_clear_of_hull_judges_several_candidates_at_once():
    points = [*SQUARE_PATH, (-1, 2), (4, 2), (2, 2), (2, -1)]
    assert clear(points, [0, 1, 2, 3], [4, 5, 0, 6, 7]) == [True, False, True, True, False]


def test_candidates_ordered_by_largest_right_turn_then_distance():
    # arriving at the origin travelling east (+x)
    targets = np.array(
        [(0, 1), (1, 0), (0, -1), (-1, -1e-3), (1, 1), (2, 0), (-1, 1e-3), (1, -1)], dtype=float
    )
    order = hull_module._by_right_turn(
        targets[:, 0], targets[:, 1], 1.0, 0.0, (targets**2).sum(axis=1)
    )
    # sharpest right turn (just right of straight back) first, then south, south-east,
    # straight on (nearer first), north-east, north, and just left of straight back last
    assert order.tolist() == [3, 2, 7, 1, 5, 4, 0, 6]


def test_holds_all_counts_the_boundary_as_inside():
    square = [(0, 0), (4, 0), (4, 4), (0, 4)]
    probes = [(2, 2), (4, 2), (2, 0), (0, 3), (1, 4), (4, 4.5), (5, 2), (2, -1e-12)]
    inside = [True, True, True, True, True, False, False, False]
    pts = np.array(square + probes, dtype=float)
    x, y = pts[:, 0].copy(), pts[:, 1].copy()
    ring = np.arange(4)
    for probe, expected in zip(range(4, len(pts)), inside, strict=True):
        # judge one probe at a time: every other point is marked as on the ring (skipped)
        on_ring = np.ones(len(pts), dtype=bool)
        on_ring[probe] = False
        assert hull_module._holds_all(x, y, ring, on_ring) is expected, probes[probe - 4]


# --- edge cases -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "points",
    [
        np.empty((0, 2)),
        [(1.0, 2.0)],
        [(1.0, 2.0), (3.0, 4.0)],
        [(0.0, 0.0)] * 5 + [(1.0, 1.0)] * 3,
        [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (1.0, 1.0)],  # the two zeros are one point
    ],
)
def test_fewer_than_three_distinct_points_raise(points):
    with pytest.raises(HullError, match="at least 3 distinct points"):
        concave_hull(np.array(points), 5)
    with pytest.raises(HullError):
        convex_hull(np.array(points))


@pytest.mark.parametrize(
    "points",
    [
        [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)],
        [(float(t), 3.0 * t - 7.0) for t in range(-10, 20)],
        [(5.0, float(t)) for t in range(10)] + [(5.0, 3.0)],
    ],
)
def test_collinear_points_raise(points):
    with pytest.raises(HullError, match="collinear"):
        concave_hull(np.array(points), 3)
    with pytest.raises(HullError, match="collinear"):
        convex_hull(np.array(points))


@pytest.mark.parametrize(
    "points",
    [
        [(0.0, 4.090911777658253e-95), (1.0, 1.0), (1.393684897037474, 1.393684897037474)],
        [(0.0, 0.0), (1.0, 5.079660533264846), (7.0, 35.557623732853926)],
        [(t, 0.5 * t + 1e-10 * np.sin(t)) for t in np.linspace(-3.0, 3.0, 40)],
    ],
)
def test_slivers_count_as_collinear(points):
    # exactly these are not collinear, but thinner than 1e-9 of their length
    assert not exactly_degenerate(np.array(points))
    with pytest.raises(HullError, match="collinear"):
        concave_hull(np.array(points), 3)


def test_thin_but_not_sliver_sets_get_a_hull():
    pts = np.array([(0.0, 0.0), (1000.0, 0.0), (500.0, 1e-5), (250.0, -1e-6)])
    idx, _ = concave_hull(pts, 3)
    assert_valid_hull(pts, idx)


def test_hull_error_is_a_value_error():
    assert issubclass(HullError, ValueError)


@pytest.mark.parametrize(
    "points", [np.zeros((4, 3)), np.zeros(6), [(0.0, 0.0), (1.0, np.nan), (2.0, 0.0)]]
)
def test_bad_input_raises_value_error(points):
    with pytest.raises(ValueError):
        concave_hull(np.asarray(points), 3)


def test_triangle_comes_back_counter_clockwise():
    cw = np.array([(0.0, 0.0), (0.0, 1.0), (1.0, 0.0)])
    idx, k_used = concave_hull(cw, 5)
    assert idx.tolist() == [0, 2, 1] and k_used == 3
    ccw = cw[[1, 0, 2]]  # (0, 1), (0, 0), (1, 0)
    idx, _ = concave_hull(ccw, 3)
    assert idx.tolist() == [1, 2, 0]
    assert convex_hull(cw).tolist() == [0, 2, 1]


@pytest.mark.parametrize("seed", range(5))
def test_k_below_three_is_clamped_to_three(seed):
    pts = three_discs(seed, 80)
    idx3, k3 = concave_hull(pts, 3)
    assert 3 <= k3 < 79
    for k in (-1, 0, 1, 2):
        idx, k_used = concave_hull(pts, k)
        np.testing.assert_array_equal(idx, idx3)
        assert k_used == k3


def test_k_three_is_used_when_it_works():
    used = [concave_hull(three_discs(seed, 80), k)[1] for seed in range(10) for k in (-1, 2, 3)]
    assert 3 in used  # not silently raised above the clamp


@pytest.mark.parametrize("exponent", [-1000, -500, 500])
def test_tiny_and_huge_coordinates_give_the_same_ring(exponent):
    # scaling by a power of two is exact, so the hull must not change (tiny coordinates would
    # underflow squared distances without the internal rescaling)
    pts = three_discs(3, 120) - 500.0
    idx, k_used = concave_hull(pts, 4)
    scaled_idx, scaled_k = concave_hull(pts * 2.0**exponent, 4)
    np.testing.assert_array_equal(scaled_idx, idx)
    assert scaled_k == k_used
    np.testing.assert_array_equal(convex_hull(pts * 2.0**exponent), convex_hull(pts))


def test_duplicates_map_to_first_occurrences():
    square = np.array([(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0), (2.0, 2.0)])
    pts = np.vstack((square[[4, 2]], square, square[[0, 1, 3]]))  # indices 0, 1 are copies
    idx, k_used = concave_hull(pts, 3)
    # corners (0,0) (4,0) (4,4) (0,4) first occur at 2, 3, 1, 5
    assert idx.tolist() == [2, 3, 1, 5]
    assert k_used == 3  # the walk, not the convex fallback (that would be k = 4)


def test_three_hundred_points_are_fast():
    clouds = [three_discs(seed, 300) for seed in range(10)]
    concave_hull(clouds[0], 5)  # warm up
    t0 = time.perf_counter()
    for pts in clouds:
        concave_hull(pts, 5)
    per_hull = (time.perf_counter() - t0) / len(clouds)
    assert per_hull < 0.05, f"{1e3 * per_hull:.1f} ms per hull"


def test_exports():
    assert sorted(hull_module.__all__) == ["HullError", "concave_hull", "convex_hull"]
