"""Exact orientation and segment predicates, against rational arithmetic and shapely."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from colony.geometry.primitives import (
    cross,
    in_closed_box,
    orient2d,
    orient2d_scalar,
    orient2d_xy,
    point_on_segment,
    segments_cross,
    segments_intersect,
)


def exact_orient(a, b, c) -> int:
    ax, ay, bx, by, cx, cy = (Fraction(float(v)) for v in (*a, *b, *c))
    det = (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)
    return (det > 0) - (det < 0)


def degenerate_triples(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Triples that defeat plain floating point: collinear, nearly so, repeated points."""
    # Small dyadic lattice: exactly collinear points and points one tiny step off the line.
    a1 = rng.integers(-50, 50, (n, 2)) * 0.25
    d1 = rng.integers(-20, 20, (n, 2)) * 0.5
    off = rng.integers(-1, 2, (n, 2)) * 2.0**-40 * (rng.random((n, 1)) < 0.3)
    c1 = a1 + rng.integers(-5, 5, (n, 1)) * 0.125 * d1 + off
    # Random floats with the third point interpolated on the line (rounding puts it a hair off).
    a2 = rng.uniform(0, 1000, (n, 2))
    b2 = rng.uniform(0, 1000, (n, 2))
    c2 = a2 + rng.uniform(-1, 2, (n, 1)) * (b2 - a2)
    # Repeated points: a == c, b == c, a == b.
    a3 = rng.uniform(-10, 10, (n, 2))
    b3 = rng.uniform(-10, 10, (n, 2))
    c3 = np.where(rng.random((n, 1)) < 0.5, a3, b3)
    a = np.concatenate([a1, a2, a3, a3])
    b = np.concatenate([a1 + d1, b2, b3, a3])
    c = np.concatenate([c1, c2, c3, b3])
    return a, b, c


def test_orient2d_matches_rational_arithmetic_on_degenerate_inputs():
    rng = np.random.default_rng(7)
    a, b, c = degenerate_triples(rng, 4000)
    got = orient2d(a, b, c)
    expected = np.array([exact_orient(p, q, r) for p, q, r in zip(a, b, c, strict=True)])
    np.testing.assert_array_equal(got, expected)
    # The inputs do exercise all three answers, including many exact zeros.
    assert set(np.unique(expected)) == {-1, 0, 1}
    assert (expected == 0).mean() > 0.2


def test_orient2d_naive_float_would_be_wrong_here():
    # A classic: c is the rounded midpoint-ish point of a long segment; float cross product gives
    # a nonzero value of the wrong sign or a spurious zero, the exact one does not.
    rng = np.random.default_rng(3)
    a, b, c = degenerate_triples(rng, 4000)
    naive = np.sign(cross(a - c, b - c)).astype(int)
    expected = np.array([exact_orient(p, q, r) for p, q, r in zip(a, b, c, strict=True)])
    assert (naive != expected).any()
    np.testing.assert_array_equal(orient2d(a, b, c), expected)


def test_orient2d_scalar_and_xy_forms_agree():
    rng = np.random.default_rng(11)
    a, b, c = degenerate_triples(rng, 500)
    vec = orient2d(a, b, c)
    xy = orient2d_xy(a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1])
    scalar = [orient2d_scalar(*p, *q, *r) for p, q, r in zip(a, b, c, strict=True)]
    np.testing.assert_array_equal(vec, xy)
    np.testing.assert_array_equal(vec, scalar)


def test_orient2d_broadcasts_and_handles_single_points():
    assert orient2d((0, 0), (1, 0), (0, 1)) == 1
    assert orient2d((0, 0), (1, 0), (0, -1)) == -1
    assert orient2d((0.1, 0.3), (0.2, 0.6), (0.3, 0.9)) == exact_orient(
        (0.1, 0.3), (0.2, 0.6), (0.3, 0.9)
    )
    out = orient2d(np.zeros((3, 1, 2)), [(1.0, 0.0)], [[0.0, 1.0], [0.0, -2.0]])
    assert out.shape == (3, 2)
    assert out.dtype == np.int8
    assert out.tolist() == [[1, -1]] * 3


coord = st.integers(-6, 6).map(lambda v: v / 2)
point = st.tuples(coord, coord)
fine = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@given(point, point, point)
def test_orient2d_is_antisymmetric_and_cyclic(a, b, c):
    s = int(orient2d(a, b, c))
    assert s == exact_orient(a, b, c)
    assert int(orient2d(b, a, c)) == -s
    assert int(orient2d(b, c, a)) == s
    assert int(orient2d(c, a, b)) == s


@given(st.tuples(fine, fine), st.tuples(fine, fine), st.tuples(fine, fine))
def test_orient2d_exact_for_any_floats(a, b, c):
    assert int(orient2d(a, b, c)) == exact_orient(a, b, c)
    assert orient2d_scalar(*a, *b, *c) == exact_orient(a, b, c)


def shapely_intersects(p, q, r, s) -> bool:
    g1 = shapely.Point(p) if p == q else shapely.LineString([p, q])
    g2 = shapely.Point(r) if r == s else shapely.LineString([r, s])
    return bool(g1.intersects(g2))


def shapely_proper_cross(p, q, r, s) -> bool:
    """Interiors meet in a single point and no end point lies on the other segment."""
    if p == q or r == s:
        return False
    g1, g2 = shapely.LineString([p, q]), shapely.LineString([r, s])
    rel = g1.relate(g2)
    return rel[0] == "0" and rel[1] == "F" and rel[3] == "F" and rel[4] == "F"


small = st.integers(0, 4).map(float)
lattice_point = st.tuples(small, small)


@settings(max_examples=400)
@given(lattice_point, lattice_point, lattice_point, lattice_point)
def test_segment_predicates_match_shapely_on_a_small_lattice(p, q, r, s):
    # A 5 x 5 lattice makes touching, collinear overlap and shared end points common.
    assert bool(segments_intersect(p, q, r, s)) == shapely_intersects(p, q, r, s)
    assert bool(segments_cross(p, q, r, s)) == shapely_proper_cross(p, q, r, s)
    on = bool(point_on_segment(r, p, q))
    expected_on = shapely.Point(r).intersects(
        shapely.Point(p) if p == q else shapely.LineString([p, q])
    )
    assert on == expected_on


def test_segment_predicates_vectorised_match_pairwise():
    rng = np.random.default_rng(5)
    pts = rng.integers(0, 4, (2000, 4, 2)).astype(float)
    p, q, r, s = pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3]
    inter = segments_intersect(p, q, r, s)
    proper = segments_cross(p, q, r, s)
    for i in range(0, 2000, 7):
        args = [tuple(v[i]) for v in (p, q, r, s)]
        assert inter[i] == shapely_intersects(*args)
        assert proper[i] == shapely_proper_cross(*args)
    assert inter.any() and (~inter).any() and proper.any()


def test_touching_is_not_a_proper_crossing():
    # T-junction, shared end point, collinear overlap.
    assert not segments_cross((0, 0), (2, 0), (1, 0), (1, 1))
    assert segments_intersect((0, 0), (2, 0), (1, 0), (1, 1))
    assert not segments_cross((0, 0), (1, 1), (1, 1), (2, 0))
    assert not segments_cross((0, 0), (2, 0), (1, 0), (3, 0))
    assert segments_intersect((0, 0), (2, 0), (1, 0), (3, 0))
    assert segments_cross((0, 0), (2, 2), (0, 2), (2, 0))
    assert not segments_intersect((0, 0), (1, 0), (2, 0), (3, 0))


def test_in_closed_box_includes_the_border():
    lo, hi = np.array([0.0, 0.0]), np.array([2.0, 1.0])
    pts = np.array([[0, 0], [2, 1], [1, 0.5], [2.0000001, 0.5], [1, -1e-300]])
    assert in_closed_box(pts, lo, hi).tolist() == [True, True, True, False, False]
    # Corner order does not matter.
    assert in_closed_box(pts, hi, lo).tolist() == [True, True, True, False, False]
