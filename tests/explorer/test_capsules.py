"""Capsules (paper, figure 9): segment-capsule intervals and points in capsules, vs shapely."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from colony.geometry.capsule import (
    capsule_row,
    point_capsule_distance,
    points_in_capsules,
    segment_capsule_params,
)

coord = st.integers(-20_000, 20_000).map(lambda i: i / 1000)  # no subnormal oddities
point = st.tuples(coord, coord)


def test_figure9_capsule_interval_simple():
    caps = np.array([[0.0, 0.0, 10.0, 0.0, 2.0], [20.0, 20.0, 20.0, 20.0, 1.0]])
    lo, hi = segment_capsule_params(np.array([-5.0, 0.0]), np.array([15.0, 0.0]), caps)
    np.testing.assert_allclose([lo[0], hi[0]], [3 / 20, 17 / 20])
    assert lo[1] > hi[1]  # missed
    # Across the rectangle part: from y = -5 to y = 5 at x = 5: inside for |y| <= 2.
    lo, hi = segment_capsule_params(np.array([5.0, -5.0]), np.array([5.0, 5.0]), caps[:1])
    np.testing.assert_allclose([lo[0], hi[0]], [0.3, 0.7])
    # A tangent: a single point.
    lo, hi = segment_capsule_params(np.array([-5.0, 2.0]), np.array([15.0, 2.0]), caps[:1])
    assert hi[0] - lo[0] >= 0.0
    # A point segment inside / outside.
    lo, hi = segment_capsule_params(np.array([1.0, 1.0]), np.array([1.0, 1.0]), caps)
    assert (lo[0], hi[0]) == (0.0, 1.0) and lo[1] > hi[1]
    np.testing.assert_array_equal(capsule_row((1, 2), (3, 4), 5), [1, 2, 3, 4, 5])


@settings(max_examples=300, deadline=None)
@given(a=point, b=point, c0=point, c1=point, r=st.floats(0.5, 10.0))
def test_segment_capsule_params_agree_with_shapely(a, b, c0, c1, r):
    a, b = np.array(a), np.array(b)
    if np.linalg.norm(b - a) < 1e-3:
        return
    caps = np.array([[*c0, *c1, r]])
    lo, hi = segment_capsule_params(a, b, caps)
    geom = Point(c0) if c0 == c1 else LineString([c0, c1])
    # Sample the segment: points well inside must be in [lo, hi], well outside not.
    ts = np.linspace(0.0, 1.0, 101)
    pts = a + ts[:, None] * (b - a)
    dist = np.array([geom.distance(Point(p)) for p in pts])
    inside = dist <= r - 1e-7
    outside = dist >= r + 1e-7
    within = (ts >= lo[0] - 1e-9) & (ts <= hi[0] + 1e-9)
    assert np.all(within[inside])
    assert not np.any(within[outside] & (ts[outside] > lo[0] + 1e-6) & (ts[outside] < hi[0] - 1e-6))
    if lo[0] <= hi[0]:
        for t in (lo[0], hi[0]):
            p = a + t * (b - a)
            assert geom.distance(Point(p)) <= r + 1e-6


@settings(max_examples=100, deadline=None)
@given(
    pts=st.lists(point, min_size=1, max_size=10),
    caps=st.lists(st.tuples(point, point, st.floats(0.5, 8.0)), min_size=1, max_size=5),
)
def test_points_in_capsules_agree_with_shapely(pts, caps):
    rows = np.array([[*c0, *c1, r] for c0, c1, r in caps])
    got = points_in_capsules(np.array(pts), rows)
    dist = point_capsule_distance(np.array(pts), rows)
    for i, p in enumerate(pts):
        d = [
            (Point(c0) if c0 == c1 else LineString([c0, c1])).distance(Point(p))
            for c0, c1, _ in caps
        ]
        np.testing.assert_allclose(dist[i], d, atol=1e-9)
        margin = min(abs(dd - r) for dd, (_, _, r) in zip(d, caps, strict=True))
        if margin > 1e-9:
            assert got[i] == any(dd <= r for dd, (_, _, r) in zip(d, caps, strict=True))
    assert not points_in_capsules(np.zeros((0, 2)), rows).size
    assert math.isfinite(float(dist.sum()))
