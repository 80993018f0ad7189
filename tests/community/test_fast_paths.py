"""The fast paths around the foragers give exactly what the plain ways give.

Each fast path (the food grid, the one-pass data collector, the vectorised coverage buffers, the
nearest-first goal test, the strategies' ``xy``, the cached true returns, the lazily built
trajectories) is checked against the straightforward computation it replaces, value for value.
"""

from __future__ import annotations

import copy
import math

import mesa
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from colony.community.food import FoodSupply
from colony.community.metrics import (
    CoverageTracker,
    _buffers,
    _chain_boxes,
    _chains,
    _keep_chains,
    _open_stretch,
    _shell_and_holes,
    _union_of,
)
from colony.community.model import ColonyModel, make_terrain
from colony.community.strategies import (
    ExplorerStrategy,
    _first_uncovered,
    make_strategy,
)
from colony.geometry.capsule import points_in_capsules
from colony.terrain import Terrain
from tests.community._worlds import MODEL_KW, SMALL, free_point, one_box, square


@pytest.fixture(scope="module")
def terrain() -> Terrain:
    return make_terrain(SMALL, 3)


# ---------------------------------------------------------------------- food


def scan(terrain: Terrain, supply: FoodSupply, point, radius: float) -> list[int]:
    """`FoodSupply.visible_from` as it was: every patch, in id order."""
    px, py = float(point[0]), float(point[1])
    r2 = radius * radius
    seen = []
    for i, p in enumerate(supply.patches):
        x, y = p.position
        dx, dy = x - px, y - py
        if dx * dx + dy * dy <= r2 and terrain.is_free((px, py), (x, y)):
            seen.append(i)
    return seen


@pytest.mark.parametrize("radius", [25.0, 7.3, 400.0, 1e-9, 0.0])
def test_the_food_grid_sees_what_a_full_scan_sees(terrain, radius):
    rng = np.random.default_rng(4)
    patches = [free_point(terrain, rng) for _ in range(25)]
    supply = FoodSupply(patches, quantity=2)
    size = np.array([terrain.width, terrain.height])
    points = [tuple(p) for p in rng.random((3000, 2)) * (size + 100) - 50]  # some outside
    for x, y in patches:  # on and about the circle of the radius, where rounding decides
        for a in np.linspace(0.0, 2 * np.pi, 40, endpoint=False):
            for f in (1 - 1e-15, 1.0, 1 + 1e-15):
                points.append((x + f * radius * math.cos(a), y + f * radius * math.sin(a)))
        points.append((x, y))
    points += [(math.nan, 1.0), (math.inf, 2.0), (-math.inf, -math.inf)]
    for p in points:
        assert supply.visible_from(terrain, p, radius) == scan(terrain, supply, p, radius), p


def test_the_food_grid_keeps_its_old_answers():
    terrain = one_box()
    supply = FoodSupply([(100.0, 20.0), (100.0, 180.0), (180.0, 100.0)], quantity=3)
    assert supply.visible_from(terrain, np.array([100.0, 40.0]), 30) == [0]
    assert supply.visible_from(terrain, (100.0, 40.0), 200.0) == [0, 2]
    assert FoodSupply([], quantity=1).visible_from(terrain, (1.0, 1.0), 5.0) == []


# ---------------------------------------------------------------------- data collector


def plain_collector(model: ColonyModel) -> mesa.DataCollector:
    """A plain Mesa collector with the model's own reporters."""
    dc = model.datacollector
    return mesa.DataCollector(
        model_reporters=dict(dc.model_reporters), agent_reporters=dict(agent_reporters())
    )


def agent_reporters() -> dict[str, str]:
    return {
        "x": "x",
        "y": "y",
        "state": "state_name",
        "forager_distance_walked": "distance_walked",
        "forager_food_delivered": "food_delivered",
    }


@pytest.mark.parametrize(
    ("strategy", "kw"),
    [
        ("random", {"regrowth": 0.2, "sharing": "patches"}),
        ("omniscient", {"capacity": 2}),
        pytest.param("explorer", {"sharing": "maps"}),
    ],
)
def test_the_collector_records_what_plain_mesa_records(strategy, kw):
    model = ColonyModel(**{**MODEL_KW, "strategy": strategy, "max_steps": 250, "seed": 3, **kw})
    plain = plain_collector(model)
    plain.collect(model)
    while model.running:
        model.step()
        plain.collect(model)
    dc = model.datacollector
    assert list(dc.model_vars) == list(plain.model_vars)
    assert list(dc.agent_reporters) == list(plain.agent_reporters)
    for name, values in plain.model_vars.items():
        # repr: the same type and the same float, NaN included
        assert [repr(v) for v in dc.model_vars[name]] == [repr(v) for v in values], name
    assert dc._agent_records.keys() == plain._agent_records.keys()
    for step, rows in plain._agent_records.items():
        assert repr(dc._agent_records[step]) == repr(rows), step
    assert model.food_delivered > 0  # the run did something worth comparing
    frame = dc.get_agent_vars_dataframe()
    assert frame.equals(plain.get_agent_vars_dataframe())


# ---------------------------------------------------------------------- coverage


def old_geoms(tracker_seen: set, groups, quad_segs: int = 8) -> list:
    """`CoverageTracker.add_groups`'s buffers as they were: per group, per chain, one object."""
    geoms = []
    for capsules, open_row in groups:
        rows = np.asarray(capsules, dtype=np.float64).reshape(-1, 5)
        fresh = []
        for row in map(tuple, rows.tolist()):
            if row not in tracker_seen:
                tracker_seen.add(row)
                fresh.append(row)
        if open_row is not None:
            fresh.append(tuple(np.asarray(open_row, dtype=np.float64).reshape(5).tolist()))
        rows = np.array(fresh, dtype=np.float64).reshape(-1, 5)
        if len(rows) == 0:
            continue
        joins = np.all(rows[1:, 0:2] == rows[:-1, 2:4], axis=1) & (rows[1:, 4] == rows[:-1, 4])
        for part in np.split(rows, np.flatnonzero(~joins) + 1):
            pts = np.concatenate([part[:, 0:2], part[-1:, 2:4]])
            r = float(part[0, 4])
            if len(pts) == 2 and np.array_equal(pts[0], pts[1]):
                geoms.append(Point(pts[0]).buffer(r, quad_segs=quad_segs))
            else:
                geoms.append(LineString(pts).buffer(r, quad_segs=quad_segs))
    return geoms


def random_groups(rng: np.random.Generator, n: int) -> list:
    """Foragers' capsule rows: chains (shared ends), breaks, dots, radius changes, repeats."""
    groups = []
    for _ in range(n):
        k = int(rng.integers(0, 7))
        p = rng.random(2) * 300
        rows = []
        for _ in range(k):
            q = p if rng.random() < 0.2 else (p if rng.random() < 0.7 else rng.random(2) * 300)
            q = q + (rng.random(2) - 0.5) * 20 if rng.random() < 0.8 else q
            start = p if rng.random() < 0.8 else rng.random(2) * 300
            r = 25.0 if rng.random() < 0.9 else 12.5
            rows.append([*start, *q, r])
            p = q
        caps = np.array(rows, dtype=np.float64).reshape(-1, 5)
        if len(caps) and rng.random() < 0.2:
            caps = np.concatenate([caps, caps[:1]])  # a row seen twice
        open_row = None
        if rng.random() < 0.7:
            open_row = np.array([*p, *(p + rng.random(2) * 3), 25.0])
        groups.append((caps, open_row))
    return groups


def test_the_vectorised_buffers_are_the_per_chain_buffers():
    rng = np.random.default_rng(8)
    for _ in range(30):
        groups = random_groups(rng, int(rng.integers(1, 12)))
        want = old_geoms(set(), groups)
        tracker = CoverageTracker(one_box())
        fresh, starts = [], []
        for caps, open_row in groups:
            starts.append(len(fresh))
            for row in map(tuple, caps.tolist()):
                if row not in tracker._seen:
                    tracker._seen.add(row)
                    fresh.append(row)
            if open_row is not None:
                fresh.append(tuple(open_row.tolist()))
        if not fresh:
            assert want == []
            continue
        rows = np.array(fresh)
        got = _buffers(rows, *_chains(rows, starts), 8)
        assert [g.wkb for g in got] == [g.wkb for g in want]


def test_the_coverage_union_is_the_union_of_every_piece():
    """Pieces wholly inside the union are skipped: the union covers the same ground as uniting
    every piece (shapely's exact overlay of all of them), up to rounding."""
    rng = np.random.default_rng(9)
    terrain = one_box()
    tracker = CoverageTracker(terrain)
    seen: set = set()
    union = None
    shift = np.array([0.0, 0.0, 1e-3, 0.0, -1.0])
    groups: list = []
    for k in range(8):
        if k % 2:  # known ground again: last time's capsules, a hair longer and 1 thinner
            groups = [(np.asarray(caps) + shift, None) for caps, _ in groups if len(caps)]
        else:
            groups = random_groups(rng, 8)
        tracker.add_groups(groups)
        geoms = old_geoms(seen, groups)
        if geoms:
            new = shapely.union_all(geoms)
            union = new if union is None else union.union(new)
        got = tracker.explored
        assert got.symmetric_difference(union).area <= 1e-9 * union.area
        assert got.area == pytest.approx(union.area, rel=1e-12)
    assert tracker.measure() > 0


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_coverage_by_parts_is_the_free_part_of_the_union(terrain, seed):
    """Measured as the union's area in the rectangle less its area in each obstacle part (only
    parts near united pieces measured again): the coverage of the plain way (the union
    intersected with the whole free space), up to rounding, update by update; with pieces
    reaching out of the terrain and across obstacles."""
    rng = np.random.default_rng(seed)
    tracker = CoverageTracker(terrain)
    assert tracker.measure() == 0.0
    for _ in range(12):
        groups = random_groups(rng, 6)
        # Stretch the 300-square rows over the 400-square terrain and a little beyond it.
        groups = [
            (caps * [1.45, 1.45, 1.45, 1.45, 1.0] - [20, 20, 20, 20, 0], o) for caps, o in groups
        ]
        tracker.add_groups(groups)
        if tracker.explored is None:
            continue
        want = tracker.explored.intersection(tracker.free).area / tracker.free_area
        assert tracker.measure() == pytest.approx(want, rel=1e-12, abs=1e-14)
        assert tracker.measure() == tracker.value  # nothing new: the same value
    assert len(tracker._parts) > 1 and tracker.value > 0.05
    # Some parts were wholly covered on the way (and never measured again after that).
    assert tracker._covered.any()


def test_chain_boxes_hold_the_buffers_and_kept_chains_are_the_same_chains():
    """The box pre-test is sound: each chain's box holds its buffer (shapely's ``contains``), and
    the rows kept for some chains buffer to those chains' buffers, geometry for geometry."""
    rng = np.random.default_rng(31)
    for _ in range(40):
        groups = random_groups(rng, int(rng.integers(1, 10)))
        rows = [r for caps, o in groups for r in [*caps.tolist(), *([] if o is None else [o])]]
        if not rows:
            continue
        rows = np.array(rows, dtype=np.float64) + rng.random() * 1e4  # far from the origin too
        first, last = _chains(rows)
        pieces = _buffers(rows, first, last, 8)
        assert shapely.contains(_chain_boxes(rows, first, last), pieces).all()
        keep = rng.random(len(first)) < 0.5
        if keep.any():
            got = _buffers(*_keep_chains(rows, first, last, keep), 8)
            assert [g.wkb for g in got] == [g.wkb for g in pieces[keep]]


def test_coverage_of_a_bare_rectangle():
    """No obstacles: the free space is the rectangle; a disc at a corner covers a quarter."""
    bare = Terrain.from_polygons([], 100.0, 100.0)
    tracker = CoverageTracker(bare, quad_segs=64)
    tracker.add(np.array([[0.0, 0.0, 0.0, 0.0, 10.0]]))
    disc = Point(0.0, 0.0).buffer(10.0, quad_segs=64)
    want = disc.intersection(tracker.free).area / 1e4
    assert tracker.measure() == pytest.approx(want, rel=1e-12)
    assert tracker.measure() == pytest.approx(math.pi * 100 / 4 / 1e4, rel=1e-3)


def test_pieces_inside_the_union_leave_it_as_it_is():
    tracker = CoverageTracker(one_box())
    tracker.add_groups([(np.array([[50.0, 50.0, 150.0, 50.0, 30.0]]), None)])
    before = tracker.explored
    # Inside: a shorter, thinner capsule along the same spine; and the same open capsule.
    tracker.add_groups([(np.array([[60.0, 52.0, 140.0, 52.0, 20.0]]), None)])
    tracker.add_groups([(np.zeros((0, 5)), np.array([70.0, 50.0, 90.0, 50.0, 10.0]))])
    assert tracker.explored is before
    tracker.add_groups([(np.array([[150.0, 50.0, 250.0, 50.0, 30.0]]), None)])  # new ground
    assert tracker.explored.area > before.area


# ---------------------------------------------------------------------- goals


def test_of_an_open_capsule_that_only_grew_the_new_stretch_is_united():
    row = (10.0, 20.0, 50.0, 20.0, 5.0)
    assert _open_stretch(None, row) == row
    assert _open_stretch(row, row) is None
    assert _open_stretch((10.0, 20.0, 30.0, 20.0, 5.0), row) == (30.0, 20.0, 50.0, 20.0, 5.0)
    assert _open_stretch((10.0, 20.0, 10.0, 20.0, 5.0), row) == (10.0, 20.0, 50.0, 20.0, 5.0)
    assert _open_stretch((10.0, 20.0, 30.0, 20.0, 4.0), row) == row  # another radius
    assert _open_stretch((11.0, 20.0, 30.0, 20.0, 5.0), row) == row  # another start: a turn
    assert _open_stretch((10.0, 20.0, 30.0, 20.1, 5.0), row) == row  # the last end off the line
    assert _open_stretch((10.0, 20.0, 60.0, 20.0, 5.0), row) == row  # past the end: shrank
    assert _open_stretch((10.0, 20.0, 0.0, 20.0, 5.0), row) == row  # behind the start


def test_pieces_meant_to_meet_share_their_vertices_on_the_grid():
    """A stretch's corners and the last piece's side ends, computed from directions a rounding
    apart, are one vertex once both go to the tracker's grid (a power of two near 1e-12 of
    the terrain's size): no two vertices of the pieces lie closer than the grid unless equal."""
    tracker = CoverageTracker(Terrain.from_polygons([], 3000.0, 3000.0))
    grid = tracker._grid
    assert grid == 2.0 ** round(math.log2(3000.0 * 1e-12))
    rng = np.random.default_rng(12)
    for _ in range(20):
        turn = rng.random(2) * 2000 + 500
        step = rng.normal(size=2) * 2
        q1, q2 = turn.copy(), turn.copy()
        for k in range(40):
            q2 = q2 + step
            if k == 17:
                q1 = q2.copy()
        last = np.array([[*turn, *q1, 30.0]])
        stretch = np.array([[*q1, *q2, 30.0]])
        a = shapely.transform(_buffers(last, *_chains(last), 8), tracker._on_grid)[0]
        b = shapely.transform(_buffers(stretch, *_chains(stretch), 8), tracker._on_grid)[0]
        ca, cb = shapely.get_coordinates(a), shapely.get_coordinates(b)
        assert np.all(np.round(ca / grid) * grid == ca)
        d = np.hypot(*(ca[:, None, :] - cb[None, :, :]).transpose(2, 0, 1))
        assert (d == 0).sum() >= 2  # the two corners at the joint
        assert not ((d > 0) & (d < grid)).any()


def walk_groups(start, legs, every: int, radius: float = 25.0) -> list:
    """One forager's coverage groups, every ``every`` steps, for a walk of straight legs
    ``(velocity, steps)`` from ``start`` (positions summed step by step, as a forager moves):
    the closed capsules since the last call and the open one (last turn to the position)."""
    turn = pos = np.asarray(start, dtype=np.float64)
    closed, groups, sent, step = [], [], 0, 0
    for velocity, steps in legs:
        for _ in range(steps):
            pos = pos + velocity
            step += 1
            if step % every == 0:
                groups.append(
                    (np.array(closed[sent:]).reshape(-1, 5), np.array([*turn, *pos, radius]))
                )
                sent = len(closed)
        closed.append([*turn, *pos, radius])  # a turning point: the capsule closes
        turn = pos
    return groups


legs_strategy = st.lists(
    st.tuples(
        st.floats(-4.0, 4.0, allow_nan=False),
        st.floats(-4.0, 4.0, allow_nan=False),
        st.integers(1, 40),
    ),
    min_size=1,
    max_size=6,
)


@settings(max_examples=40, deadline=None)
@given(
    start=st.tuples(st.floats(0.0, 3000.0), st.floats(0.0, 3000.0)),
    legs=legs_strategy,
    every=st.integers(1, 12),
)
def test_a_walk_united_stretch_by_stretch_covers_its_capsules(start, legs, every):
    """The union kept with open capsules united stretch by stretch is the union of the walk's
    whole capsules (shapely's union of each capsule's buffer) up to how buffers approximate
    discs at turning points (chords of one circle taken at other angles); along one straight
    leg, a single growing capsule, exactly (up to rounding) unless its steps are below 1e-2 of
    the radius: capsules a hair apart (their arcs nearly on top of each other) make GEOS's
    overlay fall back on snapping, which moves the union by slivers of about that hair's
    width (relative area up to 3e-7 measured, for steps of 1e-5 to 2e-3 of radius 25)."""
    legs = [(np.array([vx, vy]), n) for vx, vy, n in legs]
    step = min(float(np.hypot(*v)) for v, _ in legs)
    groups = walk_groups(start, legs, every)
    if not groups:
        return
    tracker = CoverageTracker(Terrain.from_polygons([], 4000.0, 4000.0))
    for group in groups:
        tracker.add_groups([group])
    rows = [r for caps, _ in groups for r in caps.tolist()] + [groups[-1][1].tolist()]
    whole = shapely.union_all(
        [
            LineString([r[0:2], r[2:4]]).buffer(r[4], quad_segs=8)
            if r[0:2] != r[2:4]
            else Point(r[0:2]).buffer(r[4], quad_segs=8)
            for r in rows
        ]
    )
    got = tracker.explored
    if len(legs) == 1 or len(rows) == 1:
        exact = 1e-9 if step >= 0.25 else 1e-6
        assert got.symmetric_difference(whole).area <= exact * whole.area
    # Each turning point's disc is drawn by other chords, a sliver of at most about 1 - the
    # 32-gon's share of the disc (0.6 %) of a disc each; the leg bands agree exactly.
    disc = math.pi * 25.0**2
    assert got.symmetric_difference(whole).area <= 1e-9 * whole.area + 0.007 * disc * len(rows)
    assert got.area == pytest.approx(whole.area, rel=0.007 * len(rows) * disc / whole.area + 1e-9)


def check_shell_and_holes(tracker: CoverageTracker, whole) -> None:
    """The tracker's shell and holes: a shell with no hole of its own, holes inside it and
    disjoint, the shell less the holes the union of every piece (``whole``), and coverage its
    free part (the plain way: intersected with the whole free space)."""
    shell, holes = tracker._shell, tracker._holes
    assert not shapely.get_num_interior_rings(shapely.get_parts(shell)).any()
    if len(holes):
        assert shapely.covers(shell.buffer(1e-9 * max(1.0, shell.length)), holes).all()
        area = shapely.area(holes).sum()
        assert shapely.union_all(holes).area == pytest.approx(area, rel=1e-9)
    got = tracker.explored
    assert got.symmetric_difference(whole).area <= 1e-9 * whole.area
    want = got.intersection(tracker.free).area / tracker.free_area
    assert tracker.measure() == pytest.approx(want, rel=1e-12, abs=1e-14)


def loop_walk(cx: float, cy: float, half: float) -> list:
    """Legs round a square of side ``2 * half`` (4 units a step), back to the start."""
    n = max(1, round(half / 2))
    return [(np.array(v) * (2 * half / (2 * n)), 2 * n) for v in ((1, 0), (0, 1), (-1, 0), (0, -1))]


@settings(max_examples=40, deadline=None)
@given(
    discs=st.lists(
        st.tuples(st.floats(0.0, 200.0), st.floats(0.0, 200.0), st.floats(1.0, 30.0)),
        min_size=1,
        max_size=12,
    )
)
def test_the_union_of_pieces_sets_lone_pieces_aside(discs):
    """`_union_of`: pieces that meet no other join as they are; the result is shapely's union
    of them all (a valid geometry covering the same ground), lone pieces kept vertex for vertex."""
    pieces = np.array([Point(x, y).buffer(r, quad_segs=8) for x, y, r in discs])
    got = _union_of(pieces)
    want = shapely.union_all(pieces)
    assert shapely.is_valid(got)
    assert got.symmetric_difference(want).area <= 1e-12 * want.area
    assert got.area == pytest.approx(want.area, rel=1e-12)
    i, _ = shapely.STRtree(pieces).query(pieces, predicate="intersects")
    alone = pieces[np.bincount(i, minlength=len(pieces)) == 1]
    if len(pieces) >= 3:
        wkb = {g.wkb for g in shapely.get_parts(got)}
        assert all(g.wkb in wkb for g in alone)


def test_shell_and_holes_give_back_the_geometry():
    """A polygon with holes, and parts of which one lies in another's hole (an island): the
    shell has no holes, the holes are disjoint polygons in it, and shell less holes is the
    geometry."""
    ring = Point(0, 0).buffer(10).difference(Point(0, 0).buffer(6))
    two_holes = ring.difference(Point(8, 0).buffer(1)).difference(Point(-8, 0).buffer(1))
    island = Point(0, 0).buffer(2)
    apart = Point(40, 0).buffer(3).difference(Point(40, 0).buffer(1))
    for geom in (
        two_holes,
        shapely.union_all([two_holes, island]),
        shapely.union_all([ring, island, apart]),
    ):
        shell, holes = _shell_and_holes(geom)
        assert not shapely.get_num_interior_rings(shapely.get_parts(shell)).any()
        assert shapely.union_all(holes).area == pytest.approx(shapely.area(holes).sum())
        back = shell.difference(shapely.union_all(holes))
        assert back.symmetric_difference(geom).area <= 1e-12 * geom.area
    shell, holes = _shell_and_holes(shapely.union_all([ring, island]))
    assert len(holes) == 1 and holes[0].area == pytest.approx(
        ring.area / (100 - 36) * 36 - island.area, rel=1e-3
    )
    shell, holes = _shell_and_holes(Point(0, 0).buffer(1))
    assert len(holes) == 0


def test_a_loop_leaves_a_hole_that_later_pieces_shrink_and_split():
    """A walk round a loop wider than its capsules encloses unexplored ground: a hole of the
    union, kept apart from the shell. A capsule into it shrinks it, one across it splits it in
    two; the union and the coverage stay those of every piece, update by update."""
    terrain = Terrain.from_polygons([square(200.0, 200.0, 20.0)], 400.0, 400.0)
    tracker = CoverageTracker(terrain)
    groups = walk_groups((100.0, 100.0), loop_walk(100.0, 100.0, 100.0), 10, radius=25.0)
    pieces = []
    for group in groups:
        tracker.add_groups([group])
    rows = [r for caps, _ in groups for r in caps.tolist()] + [groups[-1][1].tolist()]
    pieces += [LineString([r[0:2], r[2:4]]).buffer(r[4], quad_segs=8) for r in rows]
    check_shell_and_holes(tracker, shapely.union_all(pieces))
    assert len(tracker._holes) == 1  # the middle, round the obstacle
    full = shapely.area(tracker._holes[0])
    assert tracker._hole_blocked[0] == pytest.approx(40.0 * 40.0, rel=1e-9)  # holds the box

    into = np.array([[100.0, 150.0, 140.0, 150.0, 20.0]])  # into the hole: it shrinks
    tracker.add_groups([(into, None)])
    pieces.append(LineString([(100.0, 150.0), (140.0, 150.0)]).buffer(20.0, quad_segs=8))
    check_shell_and_holes(tracker, shapely.union_all(pieces))
    assert len(tracker._holes) == 1 and shapely.area(tracker._holes[0]) < full

    across = np.array([[200.0, 90.0, 200.0, 310.0, 10.0]])  # across it, over the box: splits
    tracker.add_groups([(across, None)])
    pieces.append(LineString([(200.0, 90.0), (200.0, 310.0)]).buffer(10.0, quad_segs=8))
    check_shell_and_holes(tracker, shapely.union_all(pieces))
    assert len(tracker._holes) == 2
    # Each half holds a strip of the box (40 x 10) off the free space.
    assert tracker._hole_blocked == pytest.approx([400.0, 400.0], rel=1e-6)

    fill = np.array([[120.0, 200.0, 280.0, 200.0, 90.0]])  # covers the rest
    tracker.add_groups([(fill, None)])
    pieces.append(LineString([(120.0, 200.0), (280.0, 200.0)]).buffer(90.0, quad_segs=8))
    check_shell_and_holes(tracker, shapely.union_all(pieces))
    assert len(tracker._holes) == 0


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 40),
    loops=st.lists(
        st.tuples(
            st.floats(60.0, 340.0),
            st.floats(60.0, 340.0),
            st.floats(20.0, 120.0),
            st.sampled_from([8.0, 12.5, 25.0]),
        ),
        min_size=1,
        max_size=4,
    ),
    every=st.integers(3, 15),
)
def test_coverage_through_holes_on_random_terrains(seed, loops, every):
    """Foragers walking loops (which enclose holes, and cross each other's) on random terrains:
    the shell less the holes is the union of every capsule, and coverage its free part."""
    terrain = make_terrain(SMALL, seed)
    tracker = CoverageTracker(terrain)
    walks = [walk_groups((x - h, y - h), loop_walk(x, y, h), every, r) for x, y, h, r in loops]
    pieces = []
    for k in range(max(len(w) for w in walks)):
        groups = [w[k] if k < len(w) else (np.zeros((0, 5)), None) for w in walks]
        tracker.add_groups(groups)
    for w in walks:
        rows = [r for caps, _ in w for r in caps.tolist()] + [w[-1][1].tolist()]
        pieces += [
            LineString([r[0:2], r[2:4]]).buffer(r[4], quad_segs=8)
            if r[0:2] != r[2:4]
            else Point(r[0:2]).buffer(r[4], quad_segs=8)
            for r in rows
        ]
    whole = shapely.union_all(pieces)
    # Turning points' discs are drawn by other chords (see the walk test above): compare the
    # free part against the tracker's own union, and the union against every piece loosely.
    got = tracker.explored
    disc = max(math.pi * r * r for *_, r in loops)
    assert got.symmetric_difference(whole).area <= 0.007 * disc * len(pieces) + 1e-9 * whole.area
    shell, holes = tracker._shell, tracker._holes
    assert not shapely.get_num_interior_rings(shapely.get_parts(shell)).any()
    if len(holes):
        assert shapely.union_all(holes).area == pytest.approx(shapely.area(holes).sum(), rel=1e-9)
        blocked = shapely.area(holes) - shapely.area(shapely.intersection(holes, tracker.free))
        assert tracker._hole_blocked == pytest.approx(blocked, rel=1e-9, abs=1e-9)
    want = got.intersection(tracker.free).area / tracker.free_area
    assert tracker.measure() == pytest.approx(want, rel=1e-12, abs=1e-14)


def test_first_uncovered_is_the_memory_test_point_by_point():
    rng = np.random.default_rng(2)
    for trial in range(60):
        k = int(rng.integers(0, 40))
        caps = np.concatenate([rng.random((k, 4)) * 200, np.full((k, 1), 20.0)], axis=1)
        if trial % 3 == 0 and k:
            caps[:, 2:4] = caps[:, 0:2]  # discs
        points = rng.random((int(rng.integers(0, 32)), 2)) * 200
        if k and len(points):  # points on and about the edges of the capsules
            a = caps[rng.integers(0, k, len(points))]
            t = rng.random(len(points))[:, None]
            on = a[:, 0:2] + t * (a[:, 2:4] - a[:, 0:2])
            ang = rng.random(len(points)) * 2 * np.pi
            f = rng.choice([1 - 1e-12, 1.0, 1 + 1e-12], len(points))
            ring = on + (f * a[:, 4])[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            points = np.where(rng.random((len(points), 1)) < 0.5, ring, points)
        covered = points_in_capsules(points, caps)
        want = int(np.argmin(covered)) if len(points) and not covered.all() else None
        assert _first_uncovered(points, caps) == want


def test_the_compiled_goal_test_agrees_on_rims_exactly():
    """`_first_fresh` (compiled) against `points_in_capsules` (numpy) point by point, where
    rounding decides: points exactly one radius off an end along an axis, and a hair inside or
    outside the rim; zero-length capsules; many capsules, few of them near."""
    rng = np.random.default_rng(21)
    for trial in range(200):
        k = int(rng.integers(1, 300))
        caps = np.concatenate(
            [rng.random((k, 4)) * 500, rng.choice([12.5, 25.0, 0.1], (k, 1))], axis=1
        )
        if trial % 4 == 0:
            caps[:, 2:4] = caps[:, 0:2]
        a = caps[rng.integers(0, k, 24)]
        ends = np.where(rng.random((24, 1)) < 0.5, a[:, 0:2], a[:, 2:4])
        axis = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])[rng.integers(0, 4, 24)]
        f = rng.choice([1 - 1e-15, 1.0, 1 + 1e-15, 1 + 1e-12], (24, 1))
        points = ends + axis * a[:, 4:5] * f
        for j in range(len(points)):
            one = points[j : j + 1]
            want = None if points_in_capsules(one, caps)[0] else 0
            assert _first_uncovered(one, caps) == want
        covered = points_in_capsules(points, caps)
        want = int(np.argmin(covered)) if not covered.all() else None
        assert _first_uncovered(points, caps) == want
        # The open capsule apart (as the strategy asks), or all capsules apart.
        assert _first_uncovered(points, caps[:-1], caps[-1:]) == want
        assert _first_uncovered(points, caps[:0], caps) == want


def test_exploring_goals_are_the_nearest_fresh_draws(terrain):
    """The goal rule as it was: of all the draws, the nearest fresh one (argmin)."""
    nav = ExplorerStrategy(
        terrain, (200.0, 200.0), speed=3.0, view_radius=25.0, rng=np.random.default_rng(1)
    )
    goals: list[tuple[float, float]] = []
    go_to, next_goal = nav._x.go_to, nav._next_goal
    size = np.array([terrain.width, terrain.height])
    checked = []

    def record(goal):
        goals.append(goal)
        go_to(goal)

    def check():
        points = copy.deepcopy(nav.rng).random((nav.GOAL_DRAWS, 2)) * size
        fresh = ~nav.memory.covers_points(points) & ~terrain.contains_points(points)
        near = np.hypot(*(points - nav.position).T)
        before = len(goals)
        next_goal()
        if fresh.any():
            want = points[int(np.argmin(np.where(fresh, near, np.inf)))]
            assert goals[before] == (float(want[0]), float(want[1]))
        else:
            assert not nav._roaming
        checked.append(fresh.any())

    nav._x.go_to = record
    nav._next_goal = check
    nav.explore()
    for _ in range(1500):
        nav.step()
    assert len(checked) >= 5


# ---------------------------------------------------------------------- strategies, model


@pytest.mark.parametrize("name", ["omniscient", "random", "bug2", "explorer"])
def test_xy_is_the_position(name, terrain):
    nav = make_strategy(
        name, terrain, (200.0, 200.0), speed=3.0, view_radius=25.0, rng=np.random.default_rng(0)
    )
    nav.explore()
    for _ in range(80):
        nav.step()
        xy = nav.xy
        assert type(xy) is tuple and xy == tuple(nav.position.tolist())


def test_true_returns_are_the_shortest_paths_cached():
    model = ColonyModel(**{**MODEL_KW, "strategy": "omniscient", "max_steps": 2, "seed": 1})
    for patch in model.food.patches:
        want = float(model.terrain.shortest_path(patch.position, model.nest)[0])
        got = model.true_return(patch.position)  # from the nest's distance field
        assert got == pytest.approx(want, rel=1e-12)
        assert model.true_return(patch.position) == got  # from the cache
    assert len(model._paths) == len(model.food)
    assert model._nest_field is not None and model._nest_field.goal == model.nest


def test_trajectories_are_built_when_read_and_are_a_copy():
    model = ColonyModel(**{**MODEL_KW, "strategy": "random", "max_steps": 60, "seed": 2})
    seen = [np.array([f.xy for f in model.foragers])]
    first = None
    while model.running:
        model.step()
        seen.append(np.array([f.xy for f in model.foragers]))
        if model.steps == 25:
            first = model.trajectories
            first[:] = -1.0  # a copy: the model keeps its own
    tracks = model.trajectories
    assert tracks.shape == (model.steps + 1, model.n_foragers, 2)
    assert np.array_equal(tracks, np.stack(seen))
    assert first is not None and (first == -1.0).all()


# ---------------------------------------------------------------------- decisions


def run_with(kw: dict, *, cached: bool) -> tuple:
    """A run's trips, positions and per-step coverage; ``cached=False``: with the skipped food
    choice made every step (the record of "nothing to go for" dropped after each choice)."""
    from colony.community.agents import Forager

    choose = Forager._choose_food

    def plain(self):
        got = choose(self)
        self._nothing_in = None
        return got

    if not cached:
        Forager._choose_food = plain
    try:
        model = ColonyModel(**kw)
        while model.running:
            model.step()
    finally:
        Forager._choose_food = choose
    frame = model.datacollector.get_model_vars_dataframe()
    return [t.row() for t in model.trips], model.trajectories.tolist(), frame.to_csv()


@pytest.mark.parametrize(
    ("strategy", "sharing"),
    [("random", "patches"), ("omniscient", "none"), ("bug2", "patches"), ("explorer", "maps")],
)
def test_skipping_the_food_choice_while_nothing_is_known_changes_nothing(strategy, sharing):
    kw = {**MODEL_KW, "strategy": strategy, "sharing": sharing, "max_steps": 400, "seed": 3}
    cached = run_with(kw, cached=True)
    assert cached == run_with(kw, cached=False)
    if strategy != "random":  # a random walk may not find food this soon
        assert cached[0]  # trips were made: the choice mattered
