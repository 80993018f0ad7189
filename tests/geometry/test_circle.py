"""Segment-circle distances and crossing parameters, against shapely."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given
from hypothesis import strategies as st

from colony.geometry.circle import (
    point_segment_distance_sq,
    points_in_disc,
    segment_circle_params,
    segments_meet_disc,
)


def random_segments(rng: np.random.Generator, n: int):
    a = rng.uniform(-10, 10, (n, 2))
    b = a + rng.uniform(-5, 5, (n, 2))
    b[: n // 10] = a[: n // 10]  # some zero-length segments
    c = rng.uniform(-10, 10, (n, 2))
    return a, b, c


def test_distance_matches_shapely():
    rng = np.random.default_rng(1)
    a, b, c = random_segments(rng, 3000)
    geoms = np.where(
        np.all(a == b, axis=1),
        shapely.points(a),
        shapely.linestrings(np.stack([a, b], axis=1)),
    )
    expected = shapely.distance(geoms, shapely.points(c))
    got = np.sqrt(point_segment_distance_sq(c, a, b))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_meet_disc_matches_shapely_away_from_the_boundary():
    rng = np.random.default_rng(2)
    a, b, c = random_segments(rng, 5000)
    r = rng.uniform(0, 6, 5000)
    lines = shapely.linestrings(np.stack([a, b + 1e-300], axis=1))
    d = shapely.distance(lines, shapely.points(c))
    clear = np.abs(d - r) > 1e-9
    got = segments_meet_disc(a, b, c, r)
    np.testing.assert_array_equal(got[clear], (d <= r)[clear])
    assert got.any() and (~got).any()


def test_meet_disc_is_closed_and_broadcasts_a_scalar_radius():
    a = np.array([[0.0, 1.0], [0.0, 1.0 + 1e-9], [5.0, 0.0]])
    b = np.array([[2.0, 1.0], [2.0, 1.0 + 1e-9], [5.0, 0.0]])
    c = np.zeros(2)
    # Tangent at distance exactly 1 counts; a point at distance 5 does not for r = 1.
    assert segments_meet_disc(a, b, c, 1.0).tolist() == [True, False, False]


def test_points_in_disc():
    p = np.array([[0, 0], [3, 4], [3, 4.0000001]])
    assert points_in_disc(p, (0, 0), 5.0).tolist() == [True, True, False]
    assert points_in_disc(p, (0, 0), np.array([0.0, 5.0, 6.0])).tolist() == [True, True, True]


coordinate = st.floats(-50, 50, allow_nan=False)


@given(
    st.tuples(coordinate, coordinate),
    st.tuples(coordinate, coordinate),
    st.tuples(coordinate, coordinate),
    st.floats(0.01, 60),
)
def test_circle_params_lie_on_the_circle(a, b, c, r):
    a, b, c = np.array(a), np.array(b), np.array(c)
    t0, t1 = segment_circle_params(a, b, c, r)
    d = b - a
    if float(d @ d) == 0:  # zero length (or so short that its square underflows)
        assert np.isnan(t0) and np.isnan(t1)
        return
    length = float(np.hypot(*d))
    # Distance from the centre to the line, to decide whether the line meets the circle.
    line_dist = abs(float(d[0] * (c - a)[1] - d[1] * (c - a)[0])) / length
    if np.isnan(t0):
        assert line_dist >= r * (1 - 1e-9)
        return
    assert t0 <= t1
    assert line_dist <= r * (1 + 1e-9)
    scale = max(r, length * max(1.0, abs(float(t0)), abs(float(t1))), 1.0)
    for t in (t0, t1):
        p = a + float(t) * d
        assert abs(float(np.hypot(*(p - c))) - r) <= 1e-9 * scale


def test_circle_params_vectorised_with_clipping_left_to_the_caller():
    a = np.array([[-2.0, 0.0], [0.0, 0.0], [-2.0, 5.0]])
    b = np.array([[2.0, 0.0], [0.5, 0.0], [2.0, 5.0]])
    t0, t1 = segment_circle_params(a, b, np.zeros(2), 1.0)
    np.testing.assert_allclose(t0[:2], [0.25, -2.0])
    np.testing.assert_allclose(t1[:2], [0.75, 2.0])
    assert np.isnan(t0[2]) and np.isnan(t1[2])
