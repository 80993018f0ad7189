"""The procedural terrain generator (paper, section 1: PGT), checked from its construction."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from scipy.spatial.distance import pdist
from shapely.geometry import Polygon

from colony.terrain import generator
from colony.terrain.generator import choose_target, generate_terrain, hull_obstacles, union_find
from colony.terrain.hull import convex_hull
from colony.terrain.params import MAX_CIRCLES, TerrainParams
from colony.terrain.terrain import Terrain

SEEDS = range(20)

PARAM_SETS = {
    "default": TerrainParams(),
    "chains": TerrainParams(link_probability=0.9, max_chain_length=12, chain_gap=2.0),
    "islands": TerrainParams(link_probability=0.2, min_gap=10.0),
    "dense": TerrainParams(
        width=600.0,
        height=500.0,
        circles=40,
        points_per_diameter=0.8,
        min_point_distance=4.0,
        hull_k=3,
        link_probability=0.7,
    ),
    "crowded": TerrainParams(
        width=400.0,
        height=300.0,
        circles=200,
        min_gap=0.0,
        chain_gap=0.0,
        hull_k=4,
        max_failures=50,
    ),
    # convex hulls (k at its maximum) of crowded curled chains reach over their neighbours
    "merging": TerrainParams(
        width=500.0,
        height=400.0,
        circles=200,
        min_gap=0.0,
        hull_k=1000,
        max_failures=50,
        link_probability=0.7,
    ),
}


def _terrains(params: TerrainParams, seeds=SEEDS) -> list[Terrain]:
    return [generate_terrain(params, seed) for seed in seeds]


def _gap(circles: np.ndarray, i: int, j: np.ndarray) -> np.ndarray:
    dist = np.hypot(*(circles[j, :2] - circles[i, :2]).T)
    return dist - circles[i, 2] - circles[j, 2]


def _assert_same(a: Terrain, b: Terrain) -> None:
    ca, cb = a.construction, b.construction
    for x, y in [
        (a.vertices, b.vertices),
        (a.edges, b.edges),
        (a.ring_start, b.ring_start),
        (ca.circles, cb.circles),
        (ca.circle_chain, cb.circle_chain),
        (ca.circle_parent, cb.circle_parent),
        (ca.points, cb.points),
        (ca.point_circle, cb.point_circle),
        (ca.dropped_points, cb.dropped_points),
    ]:
        assert x.dtype == y.dtype and x.shape == y.shape
        assert x.tobytes() == y.tobytes()  # bit for bit
    assert ca.failures == cb.failures
    assert ca.hull_k == cb.hull_k
    assert len(ca.groups) == len(cb.groups)
    assert all(np.array_equal(g, h) for g, h in zip(ca.groups, cb.groups, strict=True))


# ------------------------------------------------------------------------ determinism


@pytest.mark.parametrize("name", ["default", "chains", "dense"])
def test_same_seed_gives_identical_terrain(name: str) -> None:
    params = PARAM_SETS[name]
    _assert_same(generate_terrain(params, 7), generate_terrain(params, 7))


def test_different_seeds_differ() -> None:
    a, b = generate_terrain(seed=1), generate_terrain(seed=2)
    assert not np.array_equal(a.construction.circles, b.construction.circles)
    assert a.vertices.shape != b.vertices.shape or not np.array_equal(a.vertices, b.vertices)


def test_defaults_when_params_omitted() -> None:
    _assert_same(generate_terrain(), generate_terrain(TerrainParams(), 0))


def test_passing_a_generator_draws_from_it() -> None:
    params = PARAM_SETS["default"]
    rng = np.random.default_rng(11)
    first = generate_terrain(params, rng)
    _assert_same(first, generate_terrain(params, np.random.default_rng(11)))
    second = generate_terrain(params, rng)  # the generator was advanced
    assert not np.array_equal(first.construction.circles, second.construction.circles)


def test_does_not_touch_global_random_state() -> None:
    # the legacy global state is what must stay untouched
    np.random.seed(3)  # noqa: NPY002
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    generate_terrain(seed=5)
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002


# ------------------------------------------------------------------------ polygons


@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_obstacles_are_valid_disjoint_and_hold_their_points(name: str) -> None:
    params = PARAM_SETS[name]
    for terrain in _terrains(params):
        c = terrain.construction
        assert terrain.n_obstacles == len(c.groups) == len(c.hull_k) >= 1
        polys = list(terrain.obstacles)
        for poly, group, k in zip(polys, c.groups, c.hull_k, strict=True):
            assert poly.is_valid and poly.exterior.is_simple and not poly.interiors
            xmin, ymin, xmax, ymax = poly.bounds
            assert xmin >= 0 and ymin >= 0 and xmax <= params.width and ymax <= params.height
            # k starts at hull_k (clamped to n - 1 for small groups) and only rises
            assert min(params.hull_k, len(group) - 1) <= k <= max(params.hull_k, len(group) - 1)
            pts = c.points[group]
            # every point of the group inside or on the hull (tiny tolerance for rounding)
            assert (shapely.distance(poly, shapely.points(pts)) <= 1e-9).all()
            # the hull's vertices are points of its own group
            ring = np.asarray(poly.exterior.coords)[:-1]
            assert {tuple(v) for v in ring} <= {tuple(p) for p in pts}
        meets = shapely.intersects(
            np.array(polys, dtype=object)[:, None], np.array(polys, dtype=object)[None, :]
        )
        assert (meets == np.eye(len(polys), dtype=bool)).all()  # nothing overlaps or touches
        # groups are disjoint
        flat = np.concatenate(c.groups)
        assert np.unique(flat).size == flat.size


def test_groups_follow_standalone_circles_and_chains_unless_merged() -> None:
    for terrain in _terrains(PARAM_SETS["default"]):
        key = _circle_groups(terrain.construction)
        for group in terrain.construction.groups:
            # a group is a union of whole circle-groups: never splits a chain or a circle
            whole = np.flatnonzero(np.isin(key, np.unique(key[group])))
            assert np.array_equal(group, whole)


# ------------------------------------------------------------------------ merging rule


def _square(x: float, y: float, side: float) -> np.ndarray:
    return np.array([[x, y], [x + side, y], [x + side, y + side], [x, y + side]])


def test_hulls_that_meet_are_merged_until_none_do(monkeypatch: pytest.MonkeyPatch) -> None:
    # Convex hulls make the geometry exact: A and B overlap; C meets neither A nor B but
    # crosses the hull of A and B together, so it is merged in the second round. D stays apart.
    monkeypatch.setattr(generator, "concave_hull", lambda pts, k: (convex_hull(pts), k))
    a, b = _square(0, 0, 2), _square(1, 1, 2)
    c = np.array([[2.6, 0.3], [2.9, 0.3], [2.6, 0.8]])
    d = _square(10, 10, 1)
    points = np.concatenate([d, a, c, b])
    groups = [np.arange(0, 4), np.arange(4, 8), np.arange(8, 11), np.arange(11, 15)]
    assert not Polygon(c).intersects(Polygon(a)) and not Polygon(c).intersects(Polygon(b))
    merged, rings, ks = hull_obstacles(points, groups, 3)
    assert [g.tolist() for g in merged] == [list(range(4)), list(range(4, 15))]
    assert ks == [3, 3]
    assert not Polygon(points[rings[0]]).intersects(Polygon(points[rings[1]]))
    assert Polygon(points[rings[1]]).covers(shapely.MultiPoint(points[4:15]))


def test_touching_hulls_are_merged(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(generator, "concave_hull", lambda pts, k: (convex_hull(pts), k))
    points = np.concatenate([_square(0, 0, 1), _square(1, 0.2, 1)])  # share part of x = 1
    merged, _, _ = hull_obstacles(points, [np.arange(4), np.arange(4, 8)], 3)
    assert [g.tolist() for g in merged] == [list(range(8))]


def test_degenerate_groups_make_no_obstacle() -> None:
    points = np.array([[0, 0], [1, 1], [2, 2], [5, 0], [6, 0], [5, 1], [9, 9], [9, 9.5]], float)
    groups = [np.arange(3), np.arange(3, 6), np.arange(6, 8)]  # collinear, a triangle, 2 points
    merged, rings, _ = hull_obstacles(points, groups, 3)
    assert [g.tolist() for g in merged] == [[3, 4, 5]]
    assert sorted(rings[0].tolist()) == [3, 4, 5]


def test_union_find_labels_by_smallest_member() -> None:
    labels = union_find(6, np.array([[4, 1], [5, 4], [2, 3]]))
    assert labels.tolist() == [0, 1, 2, 2, 1, 1]


def _circle_groups(c) -> np.ndarray:
    """Group key of each point before merging: its chain, or its standalone circle."""
    key = np.where(c.circle_chain < 0, -1 - np.arange(len(c.circles)), c.circle_chain)
    return key[c.point_circle]


def test_merges_happen_and_merged_obstacles_hold_whole_groups() -> None:
    # Convex hulls of crowded chains meet their neighbours; the merged obstacles hold whole
    # groups (and are valid and apart: test_obstacles_are_valid_disjoint_and_hold_their_points).
    merged = 0
    for terrain in _terrains(PARAM_SETS["merging"], range(10)):
        key = _circle_groups(terrain.construction)
        merged += sum(np.unique(key[g]).size > 1 for g in terrain.construction.groups)
    assert merged > 0


# ------------------------------------------------------------------------ circles and chains


def test_link_probability_one_gives_one_chain() -> None:
    params = TerrainParams(link_probability=1.0, max_chain_length=100, circles=40)
    for terrain in _terrains(params, range(5)):
        c = terrain.construction
        assert len(c.circles) >= 2
        assert (c.circle_chain == 0).all()
        assert c.circle_parent[0] == -1 and (c.circle_parent[1:] >= 0).all()
        assert (c.circle_parent[1:] == np.arange(len(c.circles) - 1)).all()  # each on the last


def test_link_probability_zero_gives_no_chain() -> None:
    params = TerrainParams(link_probability=0.0)
    for terrain in _terrains(params, range(5)):
        c = terrain.construction
        assert (c.circle_chain == -1).all() and (c.circle_parent == -1).all()
        assert len(c.dropped_points) == 0  # no chain, no cleanup
        assert terrain.n_obstacles <= len(c.circles)


@pytest.mark.parametrize("max_len", [2, 3, 5])
def test_chains_never_exceed_max_length(max_len: int) -> None:
    params = TerrainParams(link_probability=0.9, max_chain_length=max_len)
    for terrain in _terrains(params, range(10)):
        chain = terrain.construction.circle_chain
        sizes = np.bincount(chain[chain >= 0])
        assert sizes.size and sizes.max() <= max_len and sizes.min() >= 2


def test_full_chain_diverts_attachment() -> None:
    params = TerrainParams(link_probability=1.0, max_chain_length=2, circles=30)
    c = generate_terrain(params, 4).construction
    sizes = np.bincount(c.circle_chain[c.circle_chain >= 0])
    assert len(sizes) >= 5 and (sizes == 2).all()
    # with p = 1 there is never a free circle nor an open chain when a pair is full, so the
    # next circle is standalone and the one after it starts a new pair with it
    assert _replay_targets(c.circle_chain, c.circle_parent, 2) == 0
    assert (c.circle_parent[1::2] == np.arange(0, len(c.circles) - 1, 2)).all()


def _replay_targets(chain: np.ndarray, parent: np.ndarray, max_len: int) -> int:
    """Replay the record; check each chained circle's parent against rules 2-4; count diversions.

    Independent of `choose_target`: the state before circle i is rebuilt from the record.
    """
    size: dict[int, int] = {}  # chain id -> members so far
    tip: dict[int, int] = {}  # chain id -> latest member so far
    in_chain: set[int] = set()
    diverted = 0
    for i in range(len(chain)):
        p = int(parent[i])
        if p >= 0:
            prev = i - 1
            prev_size = size[int(chain[prev])] if prev in in_chain else 1
            if prev_size < max_len:
                expected = prev
            else:
                free = [j for j in range(i) if j not in in_chain]
                open_chains = sorted(c for c, n in size.items() if n < max_len)
                expected = free[0] if free else tip[open_chains[0]]
                diverted += 1
            assert p == expected, f"circle {i}: attached to {p}, rules say {expected}"
            cid = int(chain[i])
            if p not in in_chain:
                in_chain.add(p)
                size[cid] = 1
            in_chain.add(i)
            size[cid] += 1
            tip[cid] = i
    return diverted


@pytest.mark.parametrize("max_len", [2, 3])
def test_attachment_follows_the_rules(max_len: int) -> None:
    params = TerrainParams(link_probability=0.85, max_chain_length=max_len, circles=80)
    diverted = 0
    for terrain in _terrains(params, range(10)):
        c = terrain.construction
        diverted += _replay_targets(c.circle_chain, c.circle_parent, max_len)
    assert diverted > 0  # full chains did divert attachments to free circles or open chains


@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_circle_gaps_and_penetration(name: str) -> None:
    params = PARAM_SETS[name]
    for terrain in _terrains(params, range(10)):
        c = terrain.construction
        circles, chain, parent = c.circles, c.circle_chain, c.circle_parent
        centres = circles[:, :2]
        assert (centres >= 0).all() and (centres <= (params.width, params.height)).all()
        assert (circles[:, 2] * 2 >= params.min_diameter).all()
        assert (circles[:, 2] * 2 <= params.max_diameter).all()
        for i in range(1, len(circles)):
            earlier = np.arange(i)
            gap = _gap(circles, i, earlier)
            p = parent[i]
            if p < 0:  # placed standalone: MINR to every earlier circle
                assert (gap >= params.min_gap - 1e-9).all()
                continue
            assert p < i and chain[p] == chain[i]
            dist = np.hypot(*(centres[i] - centres[p]))
            assert dist == pytest.approx(
                circles[p, 2] + circles[i, 2] - params.penetration, abs=1e-9
            )
            same = (chain[earlier] == chain[i]) & (earlier != p)
            other = chain[earlier] != chain[i]
            assert (gap[same] >= params.chain_gap - 1e-9).all()
            assert (gap[other] >= params.min_gap - 1e-9).all()


def test_choose_target_rules() -> None:
    # rule 1 and max length 1: nothing to attach to
    assert choose_target(0, np.array([], dtype=np.int64), [], [], 5) == -1
    assert choose_target(3, np.array([-1, -1, -1]), [], [], 1) == -1
    # rule 2: the previous circle, standalone (starts a chain) or in an open chain
    assert choose_target(3, np.array([-1, -1, -1]), [], [], 3) == 2
    assert choose_target(3, np.array([-1, 0, 0]), [2], [2], 3) == 2
    # rule 3: previous chain full -> earliest free circle
    assert choose_target(5, np.array([0, -1, 0, -1, 0]), [3], [4], 3) == 1
    # rule 4: no free circle -> earliest open chain, at its tip
    chain = np.array([0, 1, 0, 1, 0, 2, 2, 2])
    assert choose_target(8, chain, [3, 2, 3], [4, 3, 7], 3) == 3
    # rule 5: everything full -> standalone
    assert choose_target(6, np.array([0, 0, 1, 1, 2, 2]), [2, 2, 2], [1, 3, 5], 2) == -1


# ------------------------------------------------------------------------ points


@pytest.mark.parametrize("name", ["default", "chains", "dense"])
def test_min_point_distance_per_circle_and_per_chain(name: str) -> None:
    params = PARAM_SETS[name]
    mrt = params.min_point_distance
    for terrain in _terrains(params, range(10)):
        c = terrain.construction
        for i in range(len(c.circles)):
            pts = c.points[c.point_circle == i]
            assert len(pts) < 2 or pdist(pts).min() >= mrt - 1e-12
        for cid in np.unique(c.circle_chain[c.circle_chain >= 0]):
            pts = c.points[c.circle_chain[c.point_circle] == cid]
            assert len(pts) < 2 or pdist(pts).min() >= mrt - 1e-12


def test_dropped_points_were_close_to_a_kept_point_of_their_chain() -> None:
    params = PARAM_SETS["chains"]
    total = 0
    for terrain in _terrains(params, range(5)):
        c = terrain.construction
        total += len(c.dropped_points)
        chained = c.points[c.circle_chain[c.point_circle] >= 0]
        for q in c.dropped_points:
            assert np.hypot(*(chained - q).T).min() < params.min_point_distance
    assert total > 0  # chained circles overlap by PK, so the cleanup has work to do


@pytest.mark.parametrize("name", ["default", "dense", "crowded"])
def test_point_counts_and_positions(name: str) -> None:
    params = PARAM_SETS[name]
    for terrain in _terrains(params, range(10)):
        c = terrain.construction
        assert np.all(np.diff(c.point_circle) >= 0)  # grouped by circle, in circle order
        counts = np.bincount(c.point_circle, minlength=len(c.circles))
        tries = [round(params.points_per_diameter * 2 * r) for r in c.circles[:, 2]]
        assert (counts <= tries).all()
        own = c.circles[c.point_circle]
        assert (np.hypot(*(c.points - own[:, :2]).T) <= own[:, 2] + 1e-9).all()
        assert (c.points >= 0).all() and (c.points <= (params.width, params.height)).all()


def test_points_outside_the_bounds_are_never_kept() -> None:
    # big circles on a narrow strip poke out; none of their points may
    params = TerrainParams(
        width=1000.0,
        height=130.0,
        min_diameter=100.0,
        max_diameter=120.0,
        circles=10,
        points_per_diameter=1.0,
    )
    poked = 0
    for terrain in _terrains(params, range(5)):
        c = terrain.construction
        lo, hi = c.circles[:, :2] - c.circles[:, 2:], c.circles[:, :2] + c.circles[:, 2:]
        poked += int(((lo < 0) | (hi > (1000.0, 130.0))).any(axis=1).sum())
        assert (c.points[:, 1] >= 0).all() and (c.points[:, 1] <= 130.0).all()
    assert poked > 0


# ------------------------------------------------------------------------ stop rules


def test_stops_by_failures_when_the_terrain_is_full() -> None:
    params = TerrainParams(width=300.0, height=300.0, circles=MAX_CIRCLES, max_failures=7)
    for terrain in _terrains(params, range(3)):
        c = terrain.construction
        assert c.failures == params.max_failures + 1
        assert 1 <= len(c.circles) < params.circles


def test_zero_failures_allowed_stops_at_the_first() -> None:
    params = TerrainParams(width=300.0, height=300.0, circles=MAX_CIRCLES, max_failures=0)
    assert generate_terrain(params, 0).construction.failures == 1


def test_reachable_target_is_met() -> None:
    params = TerrainParams(circles=25)
    for terrain in _terrains(params, range(5)):
        c = terrain.construction
        assert len(c.circles) == 25 and c.failures <= params.max_failures


def test_zero_circles_gives_an_empty_terrain() -> None:
    terrain = generate_terrain(TerrainParams(circles=0), 0)
    c = terrain.construction
    assert terrain.n_obstacles == 0 and c.circles.shape == (0, 3) and c.points.shape == (0, 2)
    assert c.failures == 0 and c.groups == ()


# ------------------------------------------------------------------------ hull k


def test_smaller_k_gives_more_detailed_smaller_obstacles() -> None:
    small, large = TerrainParams(hull_k=3), TerrainParams(hull_k=40)
    vertices = {3: [], 40: []}
    area = {3: [], 40: []}
    for seed in SEEDS:
        a, b = generate_terrain(small, seed), generate_terrain(large, seed)
        assert np.array_equal(a.construction.points, b.construction.points)  # same circles/points
        for k, t in [(3, a), (40, b)]:
            vertices[k].append(t.n_vertices / t.n_obstacles)
            area[k].append(sum(p.area for p in t.obstacles))
    assert np.mean(vertices[3]) > np.mean(vertices[40])
    assert np.mean(area[3]) < np.mean(area[40])
