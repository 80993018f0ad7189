"""The supercover walk: every closed tile a segment touches, none more (paper, section 2).

The oracle is an exact segment-box test in rational arithmetic (Liang-Barsky clipping with
`fractions.Fraction`) over every tile of a small lattice, so "no tile missed, none extra" is
checked literally, including the touching cases: end points and crossings on tile borders and
corners, segments along borders, zero-length segments, segments partly outside the lattice.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from colony.geometry.raster import (
    Lattice,
    cell_index,
    cell_index_low,
    cell_index_scalar,
    segment_touches_box,
    supercover,
    supercover_many,
)


def exact_touches(a, b, x0, y0, x1, y1) -> bool:
    """Closed segment a-b meets the closed box [x0, x1] x [y0, y1] (exact rationals)."""
    ax, ay, bx, by = (Fraction(float(v)) for v in (a[0], a[1], b[0], b[1]))
    x0, y0, x1, y1 = (Fraction(float(v)) for v in (x0, y0, x1, y1))
    dx, dy = bx - ax, by - ay
    t0, t1 = Fraction(0), Fraction(1)
    for p, q in ((-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)):
        if p == 0:
            if q < 0:
                return False
        elif p < 0:
            t0 = max(t0, q / p)
        else:
            t1 = min(t1, q / p)
    return t0 <= t1


def oracle(a, b, lat: Lattice) -> set[tuple[int, int]]:
    return {
        (c, r)
        for c in range(lat.ncols)
        for r in range(lat.nrows)
        if exact_touches(a, b, lat.xs[c], lat.ys[r], lat.xs[c + 1], lat.ys[r + 1])
    }


LATTICES = [
    Lattice.uniform(8.0, 6.0, 8, 6),  # unit tiles (dyadic: borders are exact integers)
    Lattice.uniform(3.0, 2.5, 10, 10),  # 0.3 x 0.25: non-dyadic columns
    Lattice.uniform(7.0, 7.0, 9, 5),  # 7/9 x 1.4: neither border set is exact
]


@st.composite
def lattice_coordinate(draw, borders: np.ndarray):
    """A coordinate: a border, a tile midpoint, or any float near the lattice."""
    kind = draw(st.sampled_from(["border", "half", "float"]))
    n = len(borders) - 1
    if kind == "border":
        return float(borders[draw(st.integers(0, n))])
    if kind == "half":
        i = draw(st.integers(0, n - 1))
        return float(0.5 * (borders[i] + borders[i + 1]))
    lo, hi = float(borders[0]), float(borders[-1])
    span = hi - lo
    return draw(st.floats(lo - 0.2 * span, hi + 0.2 * span, allow_nan=False))


@st.composite
def lattice_and_segment(draw):
    lat = draw(st.sampled_from(LATTICES))
    a = (draw(lattice_coordinate(lat.xs)), draw(lattice_coordinate(lat.ys)))
    shape = draw(st.sampled_from(["any", "horizontal", "vertical", "point", "diagonal"]))
    if shape == "horizontal":
        b = (draw(lattice_coordinate(lat.xs)), a[1])
    elif shape == "vertical":
        b = (a[0], draw(lattice_coordinate(lat.ys)))
    elif shape == "point":
        b = a
    elif shape == "diagonal":
        # Lattice corner to lattice corner: passes exactly through intermediate corners when
        # the lattice is uniform in exact arithmetic.
        i, j = draw(st.integers(0, lat.ncols)), draw(st.integers(0, lat.nrows))
        k = draw(st.integers(-4, 4))
        a = (float(lat.xs[i]), float(lat.ys[j]))
        i2 = min(max(i + k, 0), lat.ncols)
        j2 = min(max(j + k * draw(st.sampled_from([1, -1])), 0), lat.nrows)
        b = (float(lat.xs[i2]), float(lat.ys[j2]))
    else:
        b = (draw(lattice_coordinate(lat.xs)), draw(lattice_coordinate(lat.ys)))
    return lat, a, b


@settings(max_examples=600, deadline=None)
@given(lattice_and_segment())
def test_supercover_is_exactly_the_touched_tiles(case):
    lat, a, b = case
    got = supercover(np.array(a), np.array(b), lat)
    cells = {tuple(c) for c in got.tolist()}
    assert len(cells) == len(got), "no tile twice"
    assert cells == oracle(a, b, lat)
    # Sorted by column then row, and the same whichever end comes first.
    assert got.tolist() == sorted(got.tolist())
    assert supercover(np.array(b), np.array(a), lat).tolist() == got.tolist()


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(LATTICES), st.lists(lattice_and_segment(), min_size=1, max_size=12))
def test_supercover_many_agrees_with_the_walk(lat, cases):
    a = np.array([c[1] for c in cases])
    b = np.array([c[2] for c in cases])
    seg, col, row = supercover_many(a, b, lat)
    assert np.all(np.diff(seg) >= 0)
    for i in range(len(cases)):
        mine = np.stack([col[seg == i], row[seg == i]], axis=1)
        assert mine.tolist() == supercover(a[i], b[i], lat).tolist()


def test_supercover_many_agrees_with_the_walk_on_random_segments():
    rng = np.random.default_rng(8)
    lat = Lattice.uniform(50.0, 40.0, 37, 23)
    a = rng.uniform(-5, 55, (3000, 2))
    b = a + rng.normal(0, 8, (3000, 2))
    b[:100, 1] = a[:100, 1]  # horizontal
    b[100:200, 0] = a[100:200, 0]  # vertical
    seg, col, row = supercover_many(a, b, lat)
    offsets = np.searchsorted(seg, np.arange(len(a) + 1))
    for i in range(len(a)):
        mine = np.stack([col[offsets[i] : offsets[i + 1]], row[offsets[i] : offsets[i + 1]]], 1)
        assert mine.tolist() == supercover(a[i], b[i], lat).tolist()
    # A sample against the exact oracle as well.
    for i in range(0, 3000, 97):
        assert {tuple(c) for c in supercover(a[i], b[i], lat).tolist()} == oracle(a[i], b[i], lat)


def test_hand_cases_on_unit_tiles():
    lat = Lattice.uniform(4.0, 4.0, 4, 4)

    def cover(a, b):
        return sorted(map(tuple, supercover(np.array(a, float), np.array(b, float), lat).tolist()))

    # Interior point: one tile. Tile corner: four. Border midpoint: two.
    assert cover((0.5, 0.5), (0.5, 0.5)) == [(0, 0)]
    assert cover((1, 1), (1, 1)) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert cover((1, 0.5), (1, 0.5)) == [(0, 0), (1, 0)]
    # Far corner of the terrain: the clamped last tile only.
    assert cover((4, 4), (4, 4)) == [(3, 3)]
    # Corner-to-corner diagonal: the tiles it crosses plus those touched at every corner.
    assert cover((0, 0), (2, 2)) == [(0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 1), (2, 2)]
    # Along a row border: both rows.
    assert cover((0.5, 2), (2.5, 2)) == [(0, 1), (0, 2), (1, 1), (1, 2), (2, 1), (2, 2)]
    # Shallow and steep, both directions.
    assert cover((0.5, 0.5), (3.5, 1.7)) == [(0, 0), (1, 0), (1, 1), (2, 1), (3, 1)]
    assert cover((3.5, 1.7), (0.5, 0.5)) == [(0, 0), (1, 0), (1, 1), (2, 1), (3, 1)]
    assert cover((0.5, 3.5), (1.5, 0.2)) == [(0, 1), (0, 2), (0, 3), (1, 0), (1, 1)]
    # Slope 1/3 from a tile centre passes exactly through the corner (2, 1): all four around it.
    assert cover((0.5, 0.5), (3.5, 1.5)) == [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (3, 1)]
    # Partly outside the lattice: only the inside part; wholly outside: nothing.
    assert cover((-1, 0.5), (0.5, 0.5)) == [(0, 0)]
    assert cover((-1, -1), (-0.5, 5)) == []


@given(st.sampled_from(LATTICES), st.data())
def test_cell_index_agrees_with_the_borders(lat, data):
    v = data.draw(lattice_coordinate(lat.xs))
    i = int(cell_index(np.array([v]), lat.xs, lat.xs_pad)[0])
    assert i == cell_index_scalar(v, lat.lists[0], lat.lists[2])
    padded = lat.xs_pad
    assert padded[i + 1] <= v < padded[i + 2]
    low = int(cell_index_low(np.array([v]), lat.xs, lat.xs_pad)[0])
    assert low == (i - 1 if v == padded[i + 1] else i)


def test_segment_touches_box_is_exact_at_corners():
    lo, hi = np.array([1.0, 1.0]), np.array([2.0, 2.0])
    a = np.array([[0, 0], [0, 0], [0, 0.1], [1.5, 1.5], [3, 0], [0, 3]], dtype=float)
    b = np.array(
        [[1, 1], [0.9999999999999999, 1], [0.9999999999999999, 1.1], [1.5, 1.5], [2, 1], [1, 2]]
    )
    assert segment_touches_box(a, b, lo, hi).tolist() == [True, False, False, True, True, True]


def test_lattice_validates_its_borders():
    with pytest.raises(ValueError, match="increase"):
        Lattice(np.array([0.0, 1.0, 1.0]), np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="two borders"):
        Lattice(np.array([0.0]), np.array([0.0, 1.0]))
    lat = Lattice.uniform(10.0, 3.0, 3, 7)
    assert (lat.ncols, lat.nrows) == (3, 7)
    assert lat.xs[-1] == 10.0 and lat.ys[-1] == 3.0


@given(lattice_and_segment())
def test_walk_does_not_depend_on_segment_direction_for_the_vectorised_form(case):
    lat, a, b = case
    assume(a != b)
    s1 = supercover_many(np.array([a]), np.array([b]), lat)
    s2 = supercover_many(np.array([b]), np.array([a]), lat)
    for x, y in zip(s1, s2, strict=True):
        assert x.tolist() == y.tolist()
