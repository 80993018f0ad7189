"""The compiled collision kernels (`colony.terrain.kernels`) against the pure-Python code.

`is_free`, `contains` and the small batches of `segments_free` / `contains_points` run compiled;
the pure-Python forms (`collision._free_xy_py`, `collision._contains_xy_py`) are their exact
references and their fallback where a kernel answers `UNSURE`. Checked here:

- every kernel answer that is not `UNSURE` equals the Python answer, on random terrains and on
  the segments explorers produce (through vertices, along edges, ending on edges, from the
  boundary, on the tile lattice, points), and the public queries equal shapely (or, where GEOS
  is wrong, the exact rational reference of test_collision.py);
- the kernel's supercover walk visits exactly the tiles of `raster.supercover_tiles` (not a
  superset), on synthetic lattices with end points on borders and corners;
- its orientation signs are `orient2d_scalar`'s wherever it decides;
- the `UNSURE` path is taken, and answered exactly, on a constructed near-degenerate case.
"""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from colony.geometry.primitives import orient2d_scalar
from colony.geometry.raster import Lattice, supercover_tiles
from colony.terrain import Terrain, TerrainParams, generate_terrain
from colony.terrain import collision as C
from colony.terrain import kernels as K
from colony.terrain.grid import TileType
from tests.terrain._random_terrain import random_terrain
from tests.terrain.test_collision import (
    _exact_inside,
    exact_free,
    shapely_contains,
    shapely_free,
)

TERRAINS = {
    "plain": lambda: random_terrain(31),
    "small-tiles": lambda: random_terrain(32, tile_size=3.0),
    "snapped": lambda: random_terrain(33, snap=1.25, tile_size=1.25),
    "snapped-coarse": lambda: random_terrain(34, snap=0.5),
    "generated": lambda: generate_terrain(TerrainParams(), seed=2),
}


@functools.cache
def terrain_named(name: str) -> Terrain:
    return TERRAINS[name]()


def py_free(terrain: Terrain, a, b) -> bool:
    """The pure-Python reference (`_free_xy_py`)."""
    return C._free_xy_py(terrain, C._tables(terrain), a[0], a[1], b[0], b[1])


def py_contains(terrain: Terrain, p) -> bool:
    x, y = p
    if not (0.0 <= x <= terrain.width and 0.0 <= y <= terrain.height):
        return False
    return C._contains_xy_py(C._tables(terrain), x, y)


def exact_contains(terrain: Terrain, p) -> bool:
    from fractions import Fraction

    q = (Fraction(p[0]), Fraction(p[1]))
    for o in terrain.obstacles:
        ring = [(Fraction(float(x)), Fraction(float(y))) for x, y in o.exterior.coords[:-1]]
        if _exact_inside(q, ring) == 1:
            return True
    return False


# ---------------------------------------------------------------------- query strategies

KINDS = (
    "random",
    "short",
    "vertex-vertex",
    "vertex-point",
    "through-vertex",
    "along-edge",
    "ends-on-edge",
    "from-boundary",
    "vertex-out",
    "lattice",
    "point",
)


def _edge_point(data, terrain: Terrain, dyadic: bool) -> tuple[float, float]:
    """A point on (or, by rounding, next to) an edge, or on its line beyond it."""
    seg = terrain.edge_segments
    e = data.draw(st.integers(0, terrain.n_vertices - 1))
    if dyadic:
        s = data.draw(st.integers(-4, 8)) / 4.0
    else:
        s = data.draw(st.floats(0.0, 1.0))
    (ux, uy), (wx, wy) = seg[e].tolist()
    return ux + s * (wx - ux), uy + s * (wy - uy)


def draw_segment(data, terrain: Terrain, kind: str) -> tuple[tuple, tuple]:
    w, h = terrain.width, terrain.height
    v = terrain.vertices.tolist()
    vertex = st.integers(0, len(v) - 1).map(lambda i: tuple(v[i]))
    anywhere = st.tuples(st.floats(-0.05 * w, 1.05 * w), st.floats(-0.05 * h, 1.05 * h))
    tile = terrain.grid.tile_w
    if kind == "random":
        return data.draw(anywhere), data.draw(anywhere)
    if kind == "short":  # a step
        a = data.draw(anywhere)
        ang = data.draw(st.floats(0, 2 * math.pi))
        ln = data.draw(st.floats(0.05, 2.0)) * tile
        return a, (a[0] + ln * math.cos(ang), a[1] + ln * math.sin(ang))
    if kind == "vertex-vertex":
        return data.draw(vertex), data.draw(vertex)
    if kind == "vertex-point":
        return data.draw(vertex), data.draw(anywhere)
    if kind == "through-vertex":  # b mirrored through a vertex (exactly, when dyadic)
        c = data.draw(vertex)
        b = data.draw(st.one_of(anywhere, vertex))
        return (2 * c[0] - b[0], 2 * c[1] - b[1]), b
    if kind == "along-edge":
        e = data.draw(st.integers(0, terrain.n_vertices - 1))
        (ux, uy), (wx, wy) = terrain.edge_segments[e].tolist()
        s, t = (data.draw(st.integers(-4, 8)) / 4.0 for _ in range(2))
        return (ux + s * (wx - ux), uy + s * (wy - uy)), (ux + t * (wx - ux), uy + t * (wy - uy))
    if kind == "ends-on-edge":
        b = _edge_point(data, terrain, data.draw(st.booleans()))
        return data.draw(st.one_of(anywhere, vertex)), b
    if kind == "from-boundary":  # from an edge's point a short way out or in
        a = _edge_point(data, terrain, data.draw(st.booleans()))
        d = data.draw(st.tuples(st.floats(-1, 1), st.floats(-1, 1)))
        return a, (a[0] + d[0] * tile, a[1] + d[1] * tile)
    if kind == "vertex-out":  # from a vertex a short way, into its angle or out of it
        a = data.draw(vertex)
        d = data.draw(st.tuples(st.integers(-4, 4), st.integers(-4, 4)))
        return a, (a[0] + d[0] * tile / 8, a[1] + d[1] * tile / 8)
    if kind == "lattice":  # end points on tile borders and corners
        lat = terrain.grid.lattice
        xs, ys = lat.xs.tolist(), lat.ys.tolist()
        corner = st.tuples(st.sampled_from(xs), st.sampled_from(ys))
        return data.draw(st.one_of(corner, vertex)), data.draw(st.one_of(corner, anywhere))
    assert kind == "point"
    p = data.draw(st.one_of(anywhere, vertex))
    if data.draw(st.booleans()):
        p = _edge_point(data, terrain, data.draw(st.booleans()))
    return p, p


def draw_point(data, terrain: Terrain) -> tuple[float, float]:
    w, h = terrain.width, terrain.height
    v = terrain.vertices.tolist()
    lat = terrain.grid.lattice
    choice = data.draw(st.sampled_from(["random", "vertex", "edge", "edge-dyadic", "corner"]))
    event(f"point: {choice}")
    if choice == "random":
        return data.draw(st.tuples(st.floats(-0.05 * w, 1.05 * w), st.floats(-0.05 * h, 1.05 * h)))
    if choice == "vertex":
        return tuple(v[data.draw(st.integers(0, len(v) - 1))])
    if choice == "corner":
        return data.draw(
            st.tuples(st.sampled_from(lat.xs.tolist()), st.sampled_from(lat.ys.tolist()))
        )
    return _edge_point(data, terrain, choice == "edge-dyadic")


# ---------------------------------------------------------------------- segments


@settings(max_examples=1500, deadline=None)
@given(st.data())
def test_is_free_kernel_equals_python_and_shapely(data):
    name = data.draw(st.sampled_from(list(TERRAINS)))
    kind = data.draw(st.sampled_from(KINDS))
    terrain = terrain_named(name)
    a, b = draw_segment(data, terrain, kind)
    code = K.free_kernel(a[0], a[1], b[0], b[1], C._kernel_tables(terrain))
    event(f"segment: {kind}")
    event(f"kernel code {code}")
    expected = py_free(terrain, a, b)
    if code != K.UNSURE:
        assert code == int(expected), (name, kind, a, b)
    assert terrain.is_free(a, b) == expected
    assert terrain.is_free(b, a) == expected
    assert bool(C._segments_free_scalar(terrain, np.array([a]), np.array([b]))[0]) == expected
    if bool(shapely_free(terrain, [a], [b])[0]) != expected:
        event("shapely disagrees: exact reference")
        assert exact_free(terrain, a, b) == expected, (name, kind, a, b)


@pytest.mark.parametrize("name", list(TERRAINS))
def test_many_segments_kernel_equals_python(name):
    """Bulk: every kind of segment, thousands of each, one kernel call per batch."""
    terrain = terrain_named(name)
    rng = np.random.default_rng(7)
    w, h = terrain.width, terrain.height
    v, seg = terrain.vertices, terrain.edge_segments
    n, nv = 1500, terrain.n_vertices
    tile = terrain.grid.tile_w
    i, j, e = rng.integers(0, nv, (3, n))
    u, x = seg[e, 0], seg[e, 1]
    p = rng.uniform((-0.05 * w, -0.05 * h), (1.05 * w, 1.05 * h), (n, 2))
    d = rng.normal(size=(n, 2)) * tile
    s = rng.integers(-4, 9, (2, n, 1)) / 4.0
    on_edge = u + rng.random((n, 1)) * (x - u)
    corner = np.stack(
        [rng.choice(terrain.grid.lattice.xs, n), rng.choice(terrain.grid.lattice.ys, n)], 1
    )
    sets = {
        "random": (p, rng.uniform((0, 0), (w, h), (n, 2))),
        "short": (p, p + 0.1 * d),
        "vertex-vertex": (v[i], v[j]),
        "vertex-point": (v[i], p),
        "through-vertex": (2 * v[i] - p, p),
        "along-edge": (u + s[0] * (x - u), u + s[1] * (x - u)),
        "ends-on-edge": (p, on_edge),
        "from-boundary": (on_edge, on_edge + 0.3 * d),
        "vertex-out": (v[i], v[i] + np.round(d / tile * 4) * tile / 8),
        "lattice": (corner, v[j]),
        "point": (on_edge, on_edge),
    }
    tables = C._tables(terrain)
    total = unsure = 0
    for kind, (a, b) in sets.items():
        codes = K.free_many_kernel(np.concatenate([a, b], axis=1), C._kernel_tables(terrain))
        expected = [
            C._free_xy_py(terrain, tables, *q, *r)
            for q, r in zip(a.tolist(), b.tolist(), strict=True)
        ]
        sure = codes != K.UNSURE
        np.testing.assert_array_equal(
            codes[sure], np.array(expected, dtype=np.int8)[sure], err_msg=kind
        )
        got = [terrain.is_free(q, r) for q, r in zip(a, b, strict=True)]
        assert got == expected, kind
        total += n
        unsure += int((~sure).sum())
    # The filter and its exact expansion decide nearly everything; the rest is the fallback's.
    assert unsure <= 0.02 * total


def test_kernel_handles_huge_and_non_finite_coordinates_like_python():
    terrain = terrain_named("plain")
    tables = C._kernel_tables(terrain)
    for a, b in [
        ((math.nan, 1.0), (5.0, 5.0)),
        ((1.0, 1.0), (math.inf, 5.0)),
        ((-1e308, 3.0), (1e308, 4.0)),
        ((1.0, -1e308), (2.0, 1e308)),
    ]:
        assert K.free_kernel(a[0], a[1], b[0], b[1], tables) == K.UNSURE
        try:
            expected = py_free(terrain, a, b)
        except (ValueError, OverflowError) as err:
            with pytest.raises(type(err)):
                terrain.is_free(a, b)
        else:
            assert terrain.is_free(a, b) == expected
    # A batch holding a non-finite segment goes to the vectorised code, as it always did.
    assert (
        C._segments_free_scalar(terrain, np.array([[math.nan, 1.0]]), np.array([[2.0, 2.0]]))
        is None
    )


# ---------------------------------------------------------------------- the walk's tiles


def _synthetic_tables(lattice: Lattice, width: float, height: float):
    """Kernel tables of an edgeless grid over ``lattice``, with a writable tile-type section."""
    n = lattice.ncols * lattice.nrows
    empty_i = np.zeros(0, dtype=np.int64)
    grid = SimpleNamespace(
        lattice=lattice,
        entry_left_dup=np.zeros(0, dtype=bool),
        tile_offsets=np.zeros(n + 1, dtype=np.int64),
        tile_edges=empty_i,
        ray_stop=np.full(n, lattice.ncols, dtype=np.int64),
        ray_stop_inside=np.zeros(n, dtype=bool),
        tile_type=np.full(n, int(TileType.FREE), dtype=np.int8),
        vertex_convex=np.zeros(0, dtype=bool),
        edge_coords=np.zeros((4, 0)),
    )
    terrain = SimpleNamespace(
        vertex_prev=empty_i, vertices=np.zeros((0, 2)), width=width, height=height
    )
    base = K.build_kernel_tables(terrain, grid).copy()  # writable
    view = base.view()
    view.setflags(write=False)  # what the kernels are compiled for
    types = base.view(np.int8)[base[K._TILE_TYPE] : base[K._TILE_TYPE] + n]
    return view, types


lattice_shapes = st.tuples(
    st.integers(1, 9), st.integers(1, 9), st.floats(1.0, 500.0), st.floats(1.0, 500.0)
)


@settings(max_examples=600, deadline=None)
@given(st.data())
def test_kernel_walk_visits_exactly_the_supercover(data):
    ncols, nrows, width, height = data.draw(lattice_shapes)
    lattice = Lattice.uniform(width, height, ncols, nrows)
    tables, types = _synthetic_tables(lattice, width, height)
    xs, ys = lattice.xs.tolist(), lattice.ys.tolist()
    coord_x = st.one_of(st.sampled_from(xs), st.floats(-0.2 * width, 1.2 * width))
    coord_y = st.one_of(st.sampled_from(ys), st.floats(-0.2 * height, 1.2 * height))
    a = (data.draw(coord_x), data.draw(coord_y))
    shape = data.draw(st.sampled_from(["any", "vertical", "horizontal"]))
    b = (
        a[0] if shape == "vertical" else data.draw(coord_x),
        a[1] if shape == "horizontal" else data.draw(coord_y),
    )
    if a == b:
        b = (b[0] + width / 7, b[1])
    expected = set(supercover_tiles(a[0], a[1], b[0], b[1], lattice))
    # One filled tile at a time: the kernel blocks (rule 1) iff its walk reaches that tile.
    visited, unsure = set(), False
    for tile in range(ncols * nrows):
        types[tile] = int(TileType.FILLED)
        code = K.free_kernel(a[0], a[1], b[0], b[1], tables)
        types[tile] = int(TileType.FREE)
        unsure |= code == K.UNSURE
        if code == K.BLOCKED:
            visited.add(tile)
    event("walk unsure" if unsure else "walk decided")
    if not unsure:
        assert visited == expected, (a, b, ncols, nrows, width, height)
    else:
        assert visited <= expected


# ---------------------------------------------------------------------- points


@settings(max_examples=1500, deadline=None)
@given(st.data())
def test_contains_kernel_equals_python_and_shapely(data):
    name = data.draw(st.sampled_from(list(TERRAINS)))
    terrain = terrain_named(name)
    p = draw_point(data, terrain)
    code = K.contains_kernel(p[0], p[1], C._kernel_tables(terrain))
    event(f"kernel code {code}")
    expected = py_contains(terrain, p)
    if code != K.UNSURE:
        assert code == int(expected), (name, p)
    assert terrain.contains(p) == expected
    assert bool(terrain.contains_points([p])[0]) == expected
    if bool(shapely_contains(terrain, [p])[0]) != expected:
        event("shapely disagrees: exact reference")
        assert exact_contains(terrain, p) == expected, (name, p)


@pytest.mark.parametrize("name", list(TERRAINS))
def test_many_points_kernel_equals_python(name):
    terrain = terrain_named(name)
    rng = np.random.default_rng(8)
    w, h = terrain.width, terrain.height
    seg = terrain.edge_segments
    n = 3000
    e = rng.integers(0, terrain.n_vertices, n)
    lat = terrain.grid.lattice
    p = np.concatenate(
        [
            rng.uniform((-0.05 * w, -0.05 * h), (1.05 * w, 1.05 * h), (n, 2)),
            terrain.vertices,
            seg[e, 0] + rng.random((n, 1)) * (seg[e, 1] - seg[e, 0]),
            seg[e, 0] + rng.integers(0, 5, (n, 1)) / 4 * (seg[e, 1] - seg[e, 0]),
            np.stack([rng.choice(lat.xs, n), rng.choice(lat.ys, n)], axis=1),
        ]
    )
    codes = K.contains_many_kernel(p, C._kernel_tables(terrain))
    expected = np.array([py_contains(terrain, q) for q in p.tolist()])
    sure = codes != K.UNSURE
    np.testing.assert_array_equal(codes[sure], expected[sure].astype(np.int8))
    np.testing.assert_array_equal(terrain.contains_points(p), expected)
    np.testing.assert_array_equal(C._contains_points_vec(terrain, p), expected)
    assert [terrain.contains(q) for q in p[:500]] == expected[:500].tolist()
    assert (~sure).sum() <= 0.02 * len(p)


# ---------------------------------------------------------------------- orientation


def _near_collinear(data) -> tuple[float, ...]:
    """a, b and a point c on the line through them, rounded and nudged by a few ulps."""
    scale = data.draw(st.sampled_from([1.0, 100.0, 1e4, 1e-3]))
    coord = st.floats(-1.0, 1.0).map(lambda v: v * scale)
    ax, ay, bx, by = (data.draw(coord) for _ in range(4))
    t = data.draw(st.one_of(st.floats(-2.0, 3.0), st.integers(-8, 12).map(lambda i: i / 4)))
    cx, cy = ax + t * (bx - ax), ay + t * (by - ay)
    for _ in range(data.draw(st.integers(0, 3))):
        cx = float(np.nextafter(cx, data.draw(st.sampled_from([-math.inf, math.inf]))))
    return ax, ay, bx, by, cx, cy


@settings(max_examples=3000, deadline=None)
@given(st.data())
def test_orient_filter_is_exact_where_it_decides(data):
    pts = _near_collinear(data)
    got = K.orient_filter(*pts)
    event("orientation unsure" if got == K.UNSURE else "orientation decided")
    if got != K.UNSURE:
        assert got == orient2d_scalar(*pts), pts


def test_orient_filter_decides_nearby_degenerate_points_exactly():
    # Dyadic points on one line: the floating-point filter cannot decide (the determinant is
    # zero, the products are not), the exact expansion does; so does a point one ulp off.
    assert K.orient_filter(1.0, 1.0, 3.0, 2.0, 5.0, 3.0) == 0
    c = float(np.nextafter(3.0, 4.0))
    assert K.orient_filter(1.0, 1.0, 3.0, 2.0, 5.0, c) == orient2d_scalar(
        1.0, 1.0, 3.0, 2.0, 5.0, c
    )
    assert K.orient_filter(1.0, 1.0, 3.0, 2.0, 5.0, c) != 0


# ---------------------------------------------------------------------- the fallback


@pytest.fixture(scope="module")
def sliver() -> tuple[Terrain, tuple[float, float]]:
    """A triangle and a point next to its edge (0.1, 0.1)-(90.3, 60.7), rounded off the line:
    the coordinate differences are inexact, so neither the filter nor the expansion decides."""
    u, w, z = (0.1, 0.1), (90.3, 60.7), (10.9, 70.3)
    terrain = Terrain.from_polygons([[u, w, z]], 100.0, 80.0)
    s = 0.37
    c = (u[0] + s * (w[0] - u[0]), u[1] + s * (w[1] - u[1]))
    return terrain, c


def test_unsure_kernel_answers_fall_back_to_the_exact_python(sliver, monkeypatch):
    terrain, c = sliver
    tables = C._kernel_tables(terrain)
    assert K.orient_filter(0.1, 0.1, 90.3, 60.7, *c) == K.UNSURE
    calls = {"free": 0, "contains": 0}
    free_py, contains_py = C._free_xy_py, C._contains_xy_py

    def spy_free(*args):
        calls["free"] += 1
        return free_py(*args)

    def spy_contains(*args):
        calls["contains"] += 1
        return contains_py(*args)

    monkeypatch.setattr(C, "_free_xy_py", spy_free)
    monkeypatch.setattr(C, "_contains_xy_py", spy_contains)
    out, into = (c[0] + 0.6, c[1] - 0.9), (c[0] - 0.6, c[1] + 0.9)  # right of the edge: outside
    for b, free in ((out, True), (into, False)):
        assert K.free_kernel(c[0], c[1], b[0], b[1], tables) == K.UNSURE
        assert exact_free(terrain, c, b) == free
        assert terrain.is_free(c, b) == free
        assert terrain.is_free(b, c) == free
        assert terrain.segments_free([c, b], [b, c]).tolist() == [free, free]
    assert calls["free"] == 8
    assert K.contains_kernel(c[0], c[1], tables) == K.UNSURE
    assert exact_contains(terrain, c) is False
    assert terrain.contains(c) is False
    assert terrain.contains_points([c, (30.0, 40.0)]).tolist() == [False, True]
    assert calls["contains"] >= 2


def test_kernel_tables_are_built_once_per_grid_and_read_only():
    terrain = terrain_named("plain")
    tables = C._kernel_tables(terrain)
    assert C._kernel_tables(terrain) is tables
    assert terrain.grid.memo["collision_kernels"] is tables
    assert not tables.flags.writeable
    empty = Terrain.from_polygons([], 10.0, 10.0)
    assert C._kernel_tables(empty) is None
    assert empty.is_free((1, 1), (2, 2)) and not empty.contains((1, 1))
