"""The explorer (paper, section 6): goals reached, goals given up in bounded time, the way home.

Named after the paper's figures where there is one: figure 15 (a goal inside an obstacle is
declared unreachable once the obstacle's chain has closed), figure 17 (out to a goal and back home
by the known optimum).
"""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest
import shapely

from colony.explorer import Event, Explorer, ExplorerStatus
from colony.terrain import Terrain, TerrainParams, generate_terrain

SQUARE = [(60.0, 60.0), (140.0, 60.0), (140.0, 140.0), (60.0, 140.0)]
# A U whose pocket opens upwards; its solid bottom holds the goal of one figure-15 case.
U_SHAPE = [(40, 40), (160, 40), (160, 160), (130, 160), (130, 80), (70, 80), (70, 160), (40, 160)]
RATIOS = [1.5, 20.0]  # view radius / speed: close to the speed, far above it
SPEED = 2.0


def run(ex: Explorer, limit: int = 50_000) -> list[tuple[float, float]]:
    """Step until the goal is settled; the positions visited, from the start."""
    out = [tuple(map(float, ex.position))]
    while ex.status is ExplorerStatus.MOVING and ex.steps < limit:
        ex.step()
        out.append(tuple(map(float, ex.position)))
    return out


def steps_free(terrain: Terrain, path) -> bool:
    """Shapely oracle: no step of the path has a point in an obstacle's interior."""
    p = np.asarray(path, dtype=float)
    moving = np.any(p[1:] != p[:-1], axis=1)
    a, b = p[:-1][moving], p[1:][moving]
    if len(a) == 0 or not terrain.obstacles:
        return True
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    obstacles = np.array(terrain.obstacles, dtype=object)
    li, pi = shapely.STRtree(obstacles).query(lines, predicate="intersects")
    rel = shapely.relate(lines[li], obstacles[pi]).astype("U9")
    return all(r[0] == "F" for r in rel)


def overlapping_ring(width: float = 120.0) -> Terrain:
    """Four bars overlapping in a '#' that encloses the centre (built without validation)."""
    c = width / 2

    def rect(x0, y0, x1, y1):
        return np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], dtype=float)

    rings = [
        rect(c - 30, c - 36, c - 20, c + 36),
        rect(c + 20, c - 36, c + 30, c + 36),
        rect(c - 36, c - 30, c + 36, c - 20),
        rect(c - 36, c + 20, c + 36, c + 30),
    ]
    return Terrain._from_rings(rings, [shapely.Polygon(r) for r in rings], width, width, None)


# ---------------------------------------------------------------------- basics


def test_a_free_goal_in_straight_sight_is_reached_exactly():
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    ex = Explorer(terrain, (10.0, 10.0), speed=2.0, view_radius=20.0)
    assert ex.status is ExplorerStatus.IDLE
    assert np.all(ex.step() == 0)  # idle: no move
    ex.go_to((30.0, 180.0))
    assert ex.status is ExplorerStatus.MOVING
    path = run(ex)
    assert ex.status is ExplorerStatus.REACHED
    assert path[-1] == (30.0, 180.0)  # the last step ends exactly on the goal
    assert ex.distance_walked == pytest.approx(math.dist((10, 10), (30, 180)), rel=1e-12)
    steps = np.diff(np.array(path), axis=0)
    lengths = np.hypot(steps[:, 0], steps[:, 1])
    assert np.allclose(lengths[:-1], 2.0) and lengths[-1] <= 2.0  # constant speed
    assert ex.path_manager.plans == 0  # never out of straight sight
    kinds = [e.kind for e in ex.events]
    assert kinds == ["goal", "goal_reached"]
    assert all(isinstance(e, Event) for e in ex.events)


def test_bad_arguments_are_refused():
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    with pytest.raises(ValueError, match="inside an obstacle"):
        Explorer(terrain, (100, 100), speed=2.0, view_radius=20.0)
    with pytest.raises(ValueError, match="terrain rectangle"):
        Explorer(terrain, (-1, 100), speed=2.0, view_radius=20.0)
    with pytest.raises(ValueError, match="view_radius"):
        Explorer(terrain, (10, 10), speed=2.0, view_radius=2.0)
    with pytest.raises(ValueError, match="speed"):
        Explorer(terrain, (10, 10), speed=0.0, view_radius=2.0)


def test_a_goal_outside_the_terrain_is_unreachable_at_once():
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    ex = Explorer(terrain, (10.0, 10.0), speed=2.0, view_radius=20.0)
    ex.go_to((250.0, 10.0))
    assert ex.status is ExplorerStatus.UNREACHABLE
    assert ex.events[-1].kind == "unreachable"
    ex.go_to((10.0, 10.0))  # where it stands
    assert ex.status is ExplorerStatus.REACHED


@pytest.mark.parametrize("ratio", RATIOS)
def test_round_an_obstacle_to_a_goal_behind_it(ratio):
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    start, goal = (100.0, 10.0), (100.0, 190.0)
    ex = Explorer(terrain, start, speed=SPEED, view_radius=SPEED * ratio)
    ex.go_to(goal)
    path = run(ex)
    assert ex.status is ExplorerStatus.REACHED
    assert steps_free(terrain, path)
    true, _ = terrain.shortest_path(start, goal)
    assert true <= ex.distance_walked <= 1.5 * true
    assert any(e.kind == "planned" for e in ex.events)


# ---------------------------------------------------------------------- figure 15


def _bound(terrain: Terrain, start, obstacle: int) -> float:
    """Steps allowed for giving up a goal inside ``obstacle``: 4 (L + d) / speed + 100.

    ``L`` is the obstacle's perimeter, ``d`` the distance from the start to it: the explorer gets
    there, then pushes a chain end once round the obstacle (within the view radius of it).
    """
    poly = terrain.obstacles[obstacle]
    d = poly.distance(shapely.Point(start))
    return 4.0 * (poly.length + d) / SPEED + 100.0


@pytest.mark.parametrize("ratio", RATIOS)
@pytest.mark.parametrize("shape", ["square", "u"])
def test_figure15_a_goal_inside_an_obstacle_is_unreachable(shape, ratio):
    polygon, goal = (SQUARE, (100.0, 100.0)) if shape == "square" else (U_SHAPE, (100.0, 55.0))
    terrain = Terrain.from_polygons([polygon], 200, 200)
    start = (100.0, 5.0) if shape == "square" else (100.0, 190.0)
    ex = Explorer(terrain, start, speed=SPEED, view_radius=SPEED * ratio)
    ex.go_to(goal)
    path = run(ex)
    assert ex.status is ExplorerStatus.UNREACHABLE
    assert ex.events[-1] == Event(ex.steps, "unreachable", "inside an obstacle")
    assert ex.steps <= _bound(terrain, start, 0)
    assert steps_free(terrain, path)
    # The obstacle's whole ring is known: the chain closed.
    assert ex.memory.chain(int(terrain.ring_start[0])).closed


@pytest.mark.parametrize("ratio", RATIOS)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_figure15_a_goal_inside_a_generated_obstacle(seed, ratio):
    params = TerrainParams(
        width=400, height=400, circles=15, min_diameter=40, max_diameter=100, min_gap=10,
        penetration=10,
    )  # fmt: skip
    terrain = generate_terrain(params, seed)
    k = int(np.argmax([o.area for o in terrain.obstacles]))
    poly = terrain.obstacles[k]
    inside = poly.representative_point()
    goal = (inside.x, inside.y)
    rng = np.random.default_rng(seed)
    start = rng.uniform(0, 400, 2)
    while terrain.contains(start) or poly.distance(shapely.Point(start)) > 150:
        start = rng.uniform(0, 400, 2)
    ex = Explorer(terrain, start, speed=SPEED, view_radius=SPEED * ratio)
    ex.go_to(goal)
    path = run(ex)
    assert ex.status is ExplorerStatus.UNREACHABLE
    assert ex.steps <= _bound(terrain, start, k)
    assert steps_free(terrain, path)


@pytest.mark.parametrize("ratio", RATIOS)
def test_figure15_a_goal_enclosed_by_a_ring_of_obstacles_is_unreachable(ratio):
    """The goal is free but enclosed by four overlapping bars. No chain can close (each bar's
    outline runs into the next), so the explorer finds no plan, searches the reachable terrain
    and gives up when it is explored: within ``3 A / (2 R speed) + 4 P / speed + 200`` steps, ``A``
    the terrain's area, ``R`` the view radius, ``P`` the bars' total perimeter."""
    terrain = overlapping_ring()
    start, goal = (10.0, 10.0), (60.0, 60.0)
    assert terrain.shortest_path(start, goal)[0] == math.inf
    radius = SPEED * ratio
    ex = Explorer(terrain, start, speed=SPEED, view_radius=radius)
    ex.go_to(goal)
    path = run(ex)
    assert ex.status is ExplorerStatus.UNREACHABLE
    assert "no route" in ex.events[-1].detail
    area = terrain.width * terrain.height
    perimeter = sum(o.length for o in terrain.obstacles)
    assert ex.steps <= 3 * area / (2 * radius * SPEED) + 4 * perimeter / SPEED + 200
    assert steps_free(terrain, path)
    assert any(e.kind == "searching" for e in ex.events)
    assert ex.frontier.n_open == 0


# ---------------------------------------------------------------------- figure 17: home


def check_home(ex: Explorer, home) -> float:
    """Return home; the walk equals the known optimum of the link graph plus end links."""
    terrain = ex.terrain
    here = tuple(map(float, ex.position))
    graph = ex.link_graph()
    start_links = ex.end_links(here)
    home_links = ex.end_links(home)
    direct = ex.direct_link(here, tuple(map(float, home)))
    g = graph.copy()
    g.add_weighted_edges_from(("S", u, w) for u, w in start_links.items())
    g.add_weighted_edges_from((u, "H", w) for u, w in home_links.items())
    if direct is not None:
        g.add_edge("S", "H", weight=direct)
    expect = nx.shortest_path_length(g, "S", "H", weight="weight")
    before = ex.distance_walked
    length = ex.return_home(home)
    assert length == pytest.approx(expect, rel=1e-12)
    plans = ex.path_manager.plans
    path = run(ex)
    assert ex.status is ExplorerStatus.REACHED
    assert path[-1] == tuple(map(float, home))
    walked = ex.distance_walked - before
    assert abs(walked - length) <= 1e-9 * length
    true, _ = terrain.shortest_path(here, home)
    assert walked >= true - 1e-9
    assert ex.path_manager.plans == plans  # no replanning on the way home
    assert steps_free(terrain, path)
    return walked


@pytest.mark.parametrize("ratio", RATIOS)
def test_figure17_out_to_the_goal_and_home_by_the_known_optimum(ratio):
    terrain = Terrain.from_polygons([U_SHAPE, [(20, 175), (60, 175), (40, 195)]], 200, 200)
    start, goal = (100.0, 100.0), (100.0, 10.0)  # from inside the pocket to below the U
    ex = Explorer(terrain, start, speed=SPEED, view_radius=SPEED * ratio)
    ex.go_to(goal)
    out = run(ex)
    assert ex.status is ExplorerStatus.REACHED
    assert steps_free(terrain, out)
    back = check_home(ex, start)
    # Home through what it saw: never longer than the way out.
    assert back <= ex.distance_walked - back + 1e-9


def test_return_home_from_where_it_stands():
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    ex = Explorer(terrain, (10.0, 10.0), speed=2.0, view_radius=20.0)
    assert ex.return_home((10.0, 10.0)) == 0.0
    assert ex.status is ExplorerStatus.REACHED


def test_return_home_without_a_known_way_goes_there_like_go_to():
    """Home where the explorer never was and cannot see: no known path (inf), it goes anyway."""
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    ex = Explorer(terrain, (100.0, 10.0), speed=2.0, view_radius=20.0)
    assert ex.return_home((100.0, 190.0)) == math.inf
    run(ex)
    assert ex.status is ExplorerStatus.REACHED


def test_a_memory_handed_over_is_continued():
    """An explorer made on another walker's memory (a forager's) plans with what it knows."""
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    first = Explorer(terrain, (100.0, 10.0), speed=2.0, view_radius=20.0)
    first.go_to((100.0, 190.0))
    run(first)
    second = Explorer(terrain, first.position, speed=2.0, view_radius=20.0, memory=first.memory)
    assert second.memory is first.memory
    length = second.return_home((100.0, 10.0))
    assert math.isfinite(length)
    run(second)
    assert second.status is ExplorerStatus.REACHED
    assert second.distance_walked == pytest.approx(length, rel=1e-9)


def test_a_memory_merged_while_under_way_is_used():
    """Sharing a map (`TerrainMemory.merge`) mid-trip: the explorer keeps going and arrives."""
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    scout = Explorer(terrain, (10.0, 100.0), speed=2.0, view_radius=20.0)
    scout.go_to((190.0, 100.0))
    run(scout)
    ex = Explorer(terrain, (100.0, 10.0), speed=2.0, view_radius=20.0)
    ex.go_to((100.0, 190.0))
    for _ in range(10):
        ex.step()
    assert ex.memory.merge(scout.memory)
    path = run(ex)
    assert ex.status is ExplorerStatus.REACHED
    assert steps_free(terrain, path)


# ---------------------------------------------------------------------- explore


@pytest.mark.parametrize("ratio", [5.0, 20.0])
def test_explore_until_the_reachable_terrain_is_explored(ratio):
    terrain = Terrain.from_polygons(
        [SQUARE, [(20, 160), (50, 160), (35, 190)], [(150, 20), (190, 30), (170, 50)]], 200, 200
    )
    radius = SPEED * ratio
    ex = Explorer(terrain, (10.0, 10.0), speed=SPEED, view_radius=radius)
    ex.explore()
    path = run(ex)
    assert ex.status is ExplorerStatus.EXPLORED
    assert ex.events[-1].kind == "explored"
    assert steps_free(terrain, path)
    area = terrain.width * terrain.height
    assert ex.steps <= 3 * area / (2 * radius * SPEED) + 300
    # Every free point lies within the view radius of the explored area.
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 200, (2000, 2))
    pts = pts[~terrain.contains_points(pts)]
    caps = ex.memory.all_capsules()
    from colony.geometry.capsule import point_capsule_distance

    gap = (point_capsule_distance(pts, caps) - caps[:, 4]).min(axis=1)
    assert gap.max() <= math.sqrt(0.5) * radius  # the lattice's cells are radius wide
    assert np.mean(gap <= 0) > 0.75
    assert sum(e.kind == "explore_goal" for e in ex.events) >= 3


def test_every_step_is_free_along_edges_and_corners():
    """Walking along edges and round corners (the rounding-prone case) stays free: each step
    passes `Terrain.is_free` and the shapely oracle."""
    terrain = Terrain.from_polygons([U_SHAPE], 200, 200)
    ex = Explorer(terrain, (100.0, 100.0), speed=1.7, view_radius=2.6)
    ex.go_to((100.0, 20.0))
    path = run(ex)
    assert ex.status is ExplorerStatus.REACHED
    assert all(terrain.is_free(a, b) for a, b in itertools.pairwise(path))
    assert steps_free(terrain, path)


@pytest.mark.parametrize("ratio", RATIOS)
def test_turning_points_make_the_capsules_the_legs_walked(ratio):
    """A turning point is recorded whenever the direction changes: every position lies on the
    spine of a capsule (the explored area is exactly the swept view), and the velocity returned
    is the displacement."""
    terrain = Terrain.from_polygons([SQUARE], 200, 200)
    ex = Explorer(terrain, (100.0, 10.0), speed=SPEED, view_radius=SPEED * ratio)
    ex.go_to((100.0, 190.0))
    path = [ex.position]
    while ex.status is ExplorerStatus.MOVING:
        v = ex.step()
        assert np.allclose(path[-1] + v, ex.position, atol=1e-12)
        path.append(ex.position)
    from colony.geometry.capsule import point_capsule_distance

    caps = ex.memory.all_capsules()
    assert len(caps) >= 3  # round the square: at least two turns
    spine = point_capsule_distance(np.array(path), caps).min(axis=1)
    assert spine.max() < 1e-9
