"""Strategies: the movement rule (at most speed, ends on waypoints, free steps), each one's way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from colony.community.model import make_terrain
from colony.community.strategies import (
    Bug2Strategy,
    OmniscientStrategy,
    RandomWalkStrategy,
    Status,
    Strategy,
    advance,
    make_strategy,
)
from colony.terrain import Terrain
from tests.community._worlds import SMALL, bad_steps, free_point, one_box, rel, square

BUILT_IN = ["omniscient", "random", "bug2"]


@pytest.fixture(scope="module")
def terrain() -> Terrain:
    return make_terrain(SMALL, 3)


def drive(nav: Strategy, limit: int) -> np.ndarray:
    """Step until the goal is settled (or ``limit``); the track including the start."""
    track = [nav.position]
    for _ in range(limit):
        if nav.status is not Status.MOVING:
            break
        nav.step()
        track.append(nav.position)
    return np.array(track)


@pytest.mark.parametrize("name", BUILT_IN)
def test_each_strategy_is_a_strategy(name, terrain):
    nav = make_strategy(
        name, terrain, (200.0, 200.0), speed=3.0, view_radius=25.0, rng=np.random.default_rng(0)
    )
    assert isinstance(nav, Strategy)
    assert nav.status is Status.IDLE
    assert nav.distance_walked == 0.0


def test_unknown_strategy_is_refused(terrain):
    with pytest.raises(ValueError, match="unknown strategy"):
        make_strategy("ant", terrain, (1.0, 1.0), speed=1.0, view_radius=2.0, rng=None)


@pytest.mark.parametrize("name", ["omniscient", "bug2"])
def test_goals_are_reached_exactly_by_free_steps_of_at_most_speed(name, terrain):
    rng = np.random.default_rng(11)
    start = free_point(terrain, rng)
    nav = make_strategy(name, terrain, start, speed=3.0, view_radius=25.0, rng=rng)
    for _ in range(6):
        goal = free_point(terrain, rng)
        nav.go_to(goal)
        track = drive(nav, 5000)
        assert nav.status is Status.REACHED
        assert tuple(nav.position) == goal  # the last step ends exactly on the goal
        assert bad_steps(terrain, track, 3.0) == []
        walked = np.hypot(*(track[1:] - track[:-1]).T).sum()
        assert walked >= terrain.shortest_path(track[0], goal)[0] - 1e-9


def test_advance_keeps_steps_along_an_edge_free(terrain):
    # Points part-way along an obstacle edge round into the obstacle about half of the time;
    # advance nudges them out, so walking every edge in small steps never enters an obstacle.
    worst = 0
    for e in range(0, terrain.n_vertices, 3):
        u, w = terrain.vertices[terrain.edges[e]]
        p = (float(u[0]), float(u[1]))
        goal = (float(w[0]), float(w[1]))
        track = [p]
        for _ in range(1000):
            res = advance(terrain, p, goal, 0.7)
            assert res is not None
            p, reached = res
            track.append(p)
            if reached:
                break
        assert track[-1] == goal
        assert bad_steps(terrain, np.array(track), 0.7) == []
        worst = max(worst, len(track))
    assert worst > 3  # some edges took several steps


def test_omniscient_walks_the_true_shortest_path(terrain):
    rng = np.random.default_rng(5)
    for _ in range(5):
        a, b = free_point(terrain, rng), free_point(terrain, rng)
        nav = OmniscientStrategy(terrain, a, speed=2.5, view_radius=20.0, rng=rng)
        known = nav.return_home(b)
        drive(nav, 10_000)
        assert nav.status is Status.REACHED
        true, _ = terrain.shortest_path(a, b)
        assert rel(known, true) < 1e-12
        assert rel(nav.distance_walked, known) < 1e-9


def test_omniscient_explores_random_free_points(terrain):
    nav = OmniscientStrategy(
        terrain, (200.0, 200.0), speed=4.0, view_radius=20.0, rng=np.random.default_rng(2)
    )
    nav.explore()
    track = drive(nav, 600)
    assert nav.status is Status.MOVING  # exploring never ends for the omniscient
    assert bad_steps(terrain, track, 4.0) == []
    spread = np.ptp(track, axis=0)
    assert spread.min() > 100  # it went places


def test_bug2_walks_round_an_obstacle_on_the_m_line_side():
    terrain = one_box()
    nav = Bug2Strategy(terrain, (100.0, 20.0), speed=2.0, view_radius=10.0)
    assert math.isnan(nav.return_home((100.0, 180.0)))  # Bug2 keeps no map
    track = drive(nav, 1000)
    assert nav.status is Status.REACHED
    assert tuple(nav.position) == (100.0, 180.0)
    assert bad_steps(terrain, track, 2.0) == []
    # It hit the box at (100, 70), followed it counter-clockwise (obstacle on its left: via
    # x = 130) and left it on the m-line x = 100 at the far side.
    assert track[:, 0].max() == pytest.approx(130.0, abs=1e-5)
    assert track[:, 0].min() >= 100.0 - 1e-5
    length = np.hypot(*(track[1:] - track[:-1]).T).sum()
    assert length == pytest.approx(50 + 30 + 60 + 30 + 50, rel=1e-6)


def test_bug2_declares_a_goal_inside_an_obstacle_unreachable_in_bounded_time():
    terrain = one_box()
    nav = Bug2Strategy(terrain, (20.0, 20.0), speed=2.0, view_radius=10.0)
    nav.go_to((100.0, 100.0))
    track = drive(nav, 2000)
    assert nav.status is Status.UNREACHABLE
    assert len(track) < 400  # once round the box (240) plus the approach
    assert bad_steps(terrain, track, 2.0) == []


def test_bug2_keeps_only_the_hit_point_and_the_m_line():
    nav = Bug2Strategy(one_box(), (100.0, 20.0), speed=2.0, view_radius=10.0)
    assert nav.memory is None
    assert nav.share_map(nav) is False


def test_random_walk_builds_a_memory_and_homes_by_its_known_shortest_path(terrain):
    nest = (200.0, 200.0)
    assert not terrain.contains(nest)
    nav = RandomWalkStrategy(
        terrain, nest, speed=3.0, view_radius=25.0, rng=np.random.default_rng(4)
    )
    nav.explore()
    out = [nav.position]
    while len(out) < 400 or math.dist(tuple(nav.position), nest) < 80.0:
        nav.step()
        out.append(nav.position)
        assert len(out) < 5000
    assert nav.status is Status.MOVING
    assert bad_steps(terrain, np.array(out), 3.0) == []
    assert len(nav.memory.capsules) >= 400 / 12  # a turning point at the end of each leg
    assert nav.memory.vertex_nodes().size > 0
    pickup = tuple(nav.position)
    known = nav.return_home(nest)
    back = drive(nav, 2000)
    assert nav.status is Status.REACHED
    assert tuple(nav.position) == nest
    assert bad_steps(terrain, back, 3.0) == []
    walked = np.hypot(*(back[1:] - back[:-1]).T).sum()
    assert rel(walked, known) < 1e-9
    assert known >= terrain.shortest_path(pickup, nest)[0] - 1e-9
    assert known <= nav.distance_walked - walked + 1e-9  # never longer than the way out


def test_random_walk_is_correlated_and_reproducible(terrain):
    def walk(seed):
        nav = RandomWalkStrategy(
            terrain, (200.0, 200.0), speed=3.0, view_radius=25.0, rng=np.random.default_rng(seed)
        )
        nav.explore()
        v = np.array([nav.step() for _ in range(300)])
        return np.arctan2(v[:, 1], v[:, 0]), nav

    a, nav = walk(1)
    b, _ = walk(1)
    c, _ = walk(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    turn = np.abs(np.angle(np.exp(1j * np.diff(a))))
    turns = turn[turn > 1e-12]
    assert 300 / 12 < len(turns) < 300 / 3  # straight legs of about 6 steps
    assert np.median(turns) < 1.0  # small turns: a correlated walk, not a random one
    # A turning point where the heading changes, and only there: capsules are the legs.
    assert len(nav.memory.capsules) == len(turns)


def test_a_unit_square_obstacle_is_never_entered_by_any_strategy():
    terrain = Terrain.from_polygons([square(50.0, 50.0, 0.5)], 100.0, 100.0)
    rng = np.random.default_rng(9)
    for name in BUILT_IN:
        nav = make_strategy(name, terrain, (48.0, 50.0), speed=1.0, view_radius=5.0, rng=rng)
        if name == "random":
            nav.explore()  # it walks at random round the little square, and often into it
        else:
            nav.go_to((52.0, 50.5))
        track = drive(nav, 500)
        if name != "random":
            assert nav.status is Status.REACHED
        assert bad_steps(terrain, track, 1.0) == []


def test_random_walk_homes_by_its_trail_when_there_is_no_explorer(terrain, monkeypatch):
    import colony.community.strategies as strategies

    monkeypatch.setattr(strategies, "explorer_class", lambda: None)
    nest = (200.0, 200.0)
    nav = RandomWalkStrategy(
        terrain, nest, speed=3.0, view_radius=25.0, rng=np.random.default_rng(8)
    )
    nav.explore()
    while nav.distance_walked < 1200.0 or math.dist(tuple(nav.position), nest) < 80.0:
        nav.step()
    pickup, out = tuple(nav.position), nav.distance_walked
    known = nav.return_home(nest)
    back = drive(nav, 3000)
    assert nav.status is Status.REACHED and tuple(nav.position) == nest
    assert bad_steps(terrain, back, 3.0) == []
    assert rel(nav.distance_walked - out, known) < 1e-9
    assert terrain.shortest_path(pickup, nest)[0] - 1e-9 <= known < out
    # A goal it has never been near is not in its known graph.
    nav.go_to((5.0, 395.0) if not terrain.contains((5.0, 395.0)) else (395.0, 5.0))
    assert nav.status is Status.UNREACHABLE
