"""The explorer's memory (paper's POT) on hand-made terrains, one test per figure situation.

The long obstacle used in most tests is the rectangle A=(20, 50), B=(80, 50), C=(80, 110),
D=(20, 110) (counter-clockwise, so its interior lies left of every edge). Its bottom edge A->B is
60 long: the point at x lies at t = (x - 20) / 60. Views from below at ``y = 47`` cross it where the
circle meets ``y = 50``; `radius_to` picks the radius that makes the circle cross at a given x.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from colony.explorer import EdgeState, TerrainMemory
from colony.terrain import Terrain

RECT = [(20.0, 50.0), (80.0, 50.0), (80.0, 110.0), (20.0, 110.0)]


def rect_terrain() -> Terrain:
    return Terrain.from_polygons([RECT], 100.0, 130.0)


def vertex_at(terrain: Terrain, x: float, y: float) -> int:
    hit = np.flatnonzero((terrain.vertices[:, 0] == x) & (terrain.vertices[:, 1] == y))
    assert hit.size == 1
    return int(hit[0])


def edge_from(terrain: Terrain, x: float, y: float) -> int:
    """The edge that starts at vertex (x, y) (edge i starts at vertex i)."""
    return vertex_at(terrain, x, y)


def radius_to(p: tuple[float, float], x: float, y: float = 50.0) -> float:
    """The view radius from p whose circle passes through (x, y)."""
    return math.hypot(x - p[0], y - p[1])


def t_of(x: float) -> float:
    return (x - 20.0) / 60.0


class Rect:
    """Indices of the rectangle's vertices and edges."""

    def __init__(self, terrain: Terrain) -> None:
        self.a = vertex_at(terrain, 20.0, 50.0)
        self.b = vertex_at(terrain, 80.0, 50.0)
        self.c = vertex_at(terrain, 80.0, 110.0)
        self.d = vertex_at(terrain, 20.0, 110.0)
        self.ab = edge_from(terrain, 20.0, 50.0)
        self.bc = edge_from(terrain, 80.0, 50.0)
        self.cd = edge_from(terrain, 80.0, 110.0)
        self.da = edge_from(terrain, 20.0, 110.0)


@pytest.fixture
def rect():
    terrain = rect_terrain()
    return terrain, Rect(terrain)


def both_modes(terrain: Terrain) -> list[TerrainMemory]:
    return [TerrainMemory(terrain), TerrainMemory(terrain, tangent_front_edges=False)]


def cut_ids(memory: TerrainMemory, edge: int) -> list[int]:
    return [c.id for c in memory.cut_nodes_on_edge(edge)]


def assert_memory_consistent(memory: TerrainMemory) -> None:
    """Links are symmetric, every cut node has one link, chains are well formed."""
    for node in memory.nodes().tolist():
        for other in memory.links(node):
            assert node in memory.links(other)
        if memory.is_cut_node(node):
            assert len(memory.links(node)) == 1
        else:
            assert len(memory.links(node)) <= 2


# ---------------------------------------------------------------------- figure 5 (and 6)


def test_figure5_one_vertex_in_view(rect):
    """Only vertex A in view, not tangent: a vertex node and a cut node on each of its edges
    where they leave the circle, each linked to the vertex node (figure 5, case 1; figure 6)."""
    terrain, r = rect
    p = (17.0, 47.0)
    for memory in both_modes(terrain):
        assert memory.update(p, 5.0) is True
        assert memory.changed
        assert memory.vertex_nodes().tolist() == [r.a]
        (out,) = memory.cut_nodes_on_edge(r.ab)
        (inc,) = memory.cut_nodes_on_edge(r.da)
        np.testing.assert_allclose(out.position, (21.0, 50.0))  # 17 + sqrt(25 - 9)
        np.testing.assert_allclose(inc.position, (20.0, 51.0))
        assert out.link == r.a and inc.link == r.a
        assert out.direction == 1 and inc.direction == -1
        np.testing.assert_allclose(out.growth, (1.0, 0.0))
        np.testing.assert_allclose(inc.growth, (0.0, 1.0), atol=1e-12)
        assert memory.next_link(r.a) == out.id
        assert memory.prev_link(r.a) == inc.id
        chain = memory.chain(r.a)
        assert chain.nodes == (inc.id, r.a, out.id) and not chain.closed
        assert chain.ends == (inc.id, out.id)
        assert memory.edge_state(r.ab) == EdgeState.PARTLY
        assert memory.edge_state(r.da) == EdgeState.PARTLY
        assert memory.edge_state(r.bc) == EdgeState.UNEXPLORED
        assert_memory_consistent(memory)


def test_figure5_one_tangent_vertex_in_view_paper_rule(rect):
    """Vertex A tangent w.r.t. the explorer (below and right of it): the paper's step 5 drops it,
    so only the vertex node is made; the default also follows the edge that faces the explorer."""
    terrain, r = rect
    p = (23.0, 47.0)
    paper = TerrainMemory(terrain, tangent_front_edges=False)
    assert paper.update(p, 5.0) is True
    assert paper.vertex_nodes().tolist() == [r.a]
    assert paper.cut_node_ids().size == 0
    assert paper.links(r.a) == ()
    assert paper.chain(r.a).ends == (r.a, r.a)
    assert paper.edge_state(r.ab) == EdgeState.UNEXPLORED

    default = TerrainMemory(terrain)
    assert default.update(p, 5.0) is True
    (out,) = default.cut_nodes_on_edge(r.ab)
    np.testing.assert_allclose(out.position, (27.0, 50.0))
    assert default.links(r.a) == (out.id,)
    assert default.cut_nodes_on_edge(r.da) == []  # the edge facing away stays unexplored
    assert default.edge_state(r.da) == EdgeState.UNEXPLORED


def test_figure5_no_vertex_in_view_edge_crossing(rect):
    """No vertex in view, the edge crosses the circle twice: two cut nodes linked to each other
    (figure 5, case 2; figure 6)."""
    terrain, r = rect
    for memory in both_modes(terrain):
        assert memory.update((50.0, 47.0), 5.0) is True
        assert memory.vertex_nodes().size == 0
        lo, hi = memory.cut_nodes_on_edge(r.ab)
        np.testing.assert_allclose(lo.position, (46.0, 50.0))
        np.testing.assert_allclose(hi.position, (54.0, 50.0))
        assert lo.link == hi.id and hi.link == lo.id
        assert (lo.direction, hi.direction) == (-1, 1)
        np.testing.assert_allclose(memory.stretches(r.ab), [[t_of(46.0), t_of(54.0)]])
        assert memory.chain(lo.id).nodes == (lo.id, hi.id)
        assert memory.edge_state(r.ab) == EdgeState.PARTLY
        assert_memory_consistent(memory)


def test_figure5_edge_touching_circle_is_not_seen(rect):
    """A circle tangent to an edge crosses it at one point: nothing is seen along it."""
    terrain, r = rect
    memory = TerrainMemory(terrain)
    assert memory.update((50.0, 45.0), 5.0) is False
    assert memory.edge_state(r.ab) == EdgeState.UNEXPLORED
    assert memory.n_nodes == 0


def test_figure5_hidden_vertex_is_not_seen(rect):
    """Vertices in the circle behind the obstacle fail the sight-line test: no vertex node."""
    terrain, r = rect
    memory = TerrainMemory(terrain)
    memory.update((50.0, 47.0), 66.0)  # C and D are in the circle, behind the rectangle
    assert sorted(memory.vertex_nodes().tolist()) == sorted([r.a, r.b])
    assert memory.edge_state(r.ab) == EdgeState.FULLY
    assert not memory.has_vertex_node(r.c) and not memory.has_vertex_node(r.d)
    np.testing.assert_allclose(memory.first_seen_from(r.a), (50.0, 47.0))


def test_figure6_both_situations_in_one_view():
    """One view holding a lone vertex of one obstacle and only an edge of another: both are
    remembered as chains of cut nodes and vertex nodes on the true edges (figure 6)."""
    tri = [(10.0, 10.0), (30.0, 10.0), (20.0, 30.0)]
    wall = [(36.0, 0.0), (60.0, 0.0), (60.0, 40.0), (36.0, 40.0)]
    terrain = Terrain.from_polygons([tri, wall], 70.0, 50.0)
    memory = TerrainMemory(terrain)
    p = (32.0, 8.0)  # (30, 10) is in view; the wall's left edge x = 36 crosses the circle twice
    assert memory.update(p, 5.0) is True
    v = vertex_at(terrain, 30.0, 10.0)
    assert memory.vertex_nodes().tolist() == [v]
    left = edge_from(terrain, 36.0, 40.0)
    c1, c2 = memory.cut_nodes_on_edge(left)
    assert c1.link == c2.id
    ys = sorted([c1.position[1], c2.position[1]])
    np.testing.assert_allclose(ys, [8.0 - 3.0, 8.0 + 3.0])
    np.testing.assert_allclose([c1.position[0], c2.position[0]], [36.0, 36.0])
    # The vertex's two edges both face the explorer: each gets a cut node linked to it.
    chain = memory.chain(v)
    assert len(chain.nodes) == 3 and chain.nodes[1] == v
    for end in chain.ends:
        node = memory.cut_node(end)
        assert node.link == v
        assert np.hypot(*(node.position - p)) == pytest.approx(5.0)
    assert_memory_consistent(memory)


# ---------------------------------------------------------------------- figure 7


NOTCHED = [
    (20.0, 50.0),
    (45.0, 50.0),
    (50.0, 55.0),
    (55.0, 50.0),
    (80.0, 50.0),
    (80.0, 110.0),
    (20.0, 110.0),
]


def walk(memory: TerrainMemory, points: list[tuple[float, float]], radius: float) -> list[bool]:
    """Update at every point; the first point and every point where the direction changes are
    turning points."""
    flags = []
    for i, p in enumerate(points):
        if 0 < i < len(points) - 1:
            d0 = np.subtract(points[i], points[i - 1])
            d1 = np.subtract(points[i + 1], points[i])
            turning = abs(d0[0] * d1[1] - d0[1] * d1[0]) > 1e-12 or float(d0 @ d1) < 0
        else:
            turning = i == 0
        flags.append(memory.update(p, radius))
        if turning:
            memory.record_position(p)
    return flags


@pytest.mark.parametrize("front", [True, False])
def test_figure7_walking_past_a_polygon(front):
    """Walking past an obstacle below it: the chain of the vertex nodes seen, fully explored
    edges between them, and cut nodes where the side edges left the circle (figure 7)."""
    terrain = Terrain.from_polygons([NOTCHED], 100.0, 130.0)
    memory = TerrainMemory(terrain, tangent_front_edges=front)
    points = [(float(x), 44.0) for x in range(0, 101, 2)]
    flags = walk(memory, points, 15.0)
    assert any(flags) and not all(flags)
    bottom = [vertex_at(terrain, x, y) for x, y in NOTCHED[:5]]
    top = [vertex_at(terrain, x, y) for x, y in NOTCHED[5:]]
    assert sorted(memory.vertex_nodes().tolist()) == sorted(bottom)
    for v in bottom[:-1]:
        assert memory.edge_state(v) == EdgeState.FULLY
    left = edge_from(terrain, 20.0, 110.0)
    right = edge_from(terrain, 80.0, 50.0)
    (c_left,) = memory.cut_nodes_on_edge(left)
    (c_right,) = memory.cut_nodes_on_edge(right)
    # Highest crossing seen while the side edge faced the explorer: from x = 18 and x = 82.
    y_top = 44.0 + math.sqrt(15.0**2 - 2.0**2)
    np.testing.assert_allclose(c_left.position, (20.0, y_top))
    np.testing.assert_allclose(c_right.position, (80.0, y_top))
    chain = memory.chain(bottom[2])
    assert chain.nodes == (c_left.id, *bottom, c_right.id)
    assert not chain.closed
    assert memory.is_chain_end(c_left.id) and not memory.is_chain_end(bottom[0])
    for v in top:
        assert memory.edge_state(v) == EdgeState.UNEXPLORED or v == top[-1]
    assert memory.edge_state(edge_from(terrain, 80.0, 110.0)) == EdgeState.UNEXPLORED
    assert_memory_consistent(memory)
    # The path is the list of turning points: one straight capsule, the open one to the end.
    assert memory.capsules.shape == (0, 5)
    np.testing.assert_allclose(memory.open_capsule, (0.0, 44.0, 100.0, 44.0, 15.0))


def test_figure7_walking_around_a_polygon_closes_the_ring():
    """A closed walk around an obstacle makes its chain a closed ring; every edge fully explored."""
    terrain = Terrain.from_polygons([NOTCHED], 100.0, 130.0)
    memory = TerrainMemory(terrain)
    corners = [(10.0, 40.0), (90.0, 40.0), (90.0, 120.0), (10.0, 120.0), (10.0, 40.0)]
    points = []
    for (x0, y0), (x1, y1) in itertools.pairwise(corners):
        n = int(max(abs(x1 - x0), abs(y1 - y0)) // 2)
        points += [(x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n) for i in range(n)]
    points.append(corners[-1])
    walk(memory, points, 25.0)
    v = vertex_at(terrain, 50.0, 55.0)
    chain = memory.chain(v)
    assert chain.closed and chain.ends is None
    assert sorted(chain.nodes) == list(range(terrain.n_vertices))
    assert memory.cut_node_ids().size == 0
    assert all(memory.edge_state(e) == EdgeState.FULLY for e in range(terrain.n_vertices))
    assert memory.capsules.shape == (3, 5)  # three sides closed; the fourth is the open capsule


# ---------------------------------------------------------------------- figure 8


def prior(terrain: Terrain, views: list[tuple[tuple[float, float], float]]) -> TerrainMemory:
    memory = TerrainMemory(terrain)
    for p, radius in views:
        memory.update(p, radius)
    return memory


FROM_A = (15.0, 46.0)  # below-left of A: A is visible and not tangent
FROM_B = (85.0, 46.0)  # below-right of B


def test_figure8_case_a_one_crossing(rect):
    """Case a, one crossing: the stretch from A ends at cut node c (x = 50).

    - A visible, crossing 1 inside A-c: the view crosses the explored part, nothing changes.
    - B visible, crossing 1 left of c: the visible cut node's link is A, which is not visible:
      the edge is fully explored and its cut nodes go.
    """
    terrain, r = rect
    memory = prior(terrain, [(FROM_A, radius_to(FROM_A, 50.0))])
    (c,) = memory.cut_nodes_on_edge(r.ab)
    assert c.link == r.a and c.position[0] == pytest.approx(50.0)
    assert memory.update(FROM_A, radius_to(FROM_A, 35.0)) is False
    assert cut_ids(memory, r.ab) == [c.id]

    assert memory.update(FROM_B, radius_to(FROM_B, 40.0)) is True
    assert memory.edge_state(r.ab) == EdgeState.FULLY
    assert not memory.has_node(c.id)
    assert memory.next_link(r.a) == r.b and memory.prev_link(r.b) == r.a
    np.testing.assert_allclose(memory.stretches(r.ab), [[0.0, 1.0]])
    assert_memory_consistent(memory)


def test_figure8_case_a_two_crossings(rect):
    """Case a, two crossings (2 and 3) beyond c, no visible cut node: two new linked cut nodes;
    two crossings inside the explored part (midpoint explored): nothing changes."""
    terrain, r = rect
    memory = prior(terrain, [(FROM_A, radius_to(FROM_A, 50.0))])
    (c,) = memory.cut_nodes_on_edge(r.ab)
    p = (65.0, 47.0)
    assert memory.update(p, radius_to(p, 60.0)) is True
    old, c2, c3 = memory.cut_nodes_on_edge(r.ab)
    assert old.id == c.id and old.link == r.a
    assert c2.link == c3.id and c3.link == c2.id
    np.testing.assert_allclose([c2.position[0], c3.position[0]], [60.0, 70.0])
    np.testing.assert_allclose(memory.stretches(r.ab), [[0, t_of(50)], [t_of(60), t_of(70)]])

    before = cut_ids(memory, r.ab)
    q = (35.0, 47.0)
    assert memory.update(q, radius_to(q, 40.0)) is False
    assert cut_ids(memory, r.ab) == before


def test_figure8_case_b_one_crossing(rect):
    """Case b, one crossing: a stretch l-r (x = 40..60) in the middle of the edge.

    - A visible, crossing 2 between l and r: l is in view but its link r is not: r is linked to A
      instead and l is deleted; no new cut node.
    - B visible, crossing 1 left of l: all links of the visible cut nodes are in view: a new cut
      node at 1, linked to B; l and r are deleted.
    """
    terrain, r = rect
    mid = (50.0, 47.0)
    memory = prior(terrain, [(mid, radius_to(mid, 60.0))])
    left, right = memory.cut_nodes_on_edge(r.ab)
    assert memory.update(FROM_A, radius_to(FROM_A, 50.0)) is True
    (only,) = memory.cut_nodes_on_edge(r.ab)
    assert only.id == right.id and only.link == r.a
    assert not memory.has_node(left.id)
    assert memory.next_link(r.a) == right.id
    np.testing.assert_allclose(memory.stretches(r.ab), [[0.0, t_of(60.0)]])

    memory = prior(terrain, [(mid, radius_to(mid, 60.0))])
    left, right = memory.cut_nodes_on_edge(r.ab)
    assert memory.update(FROM_B, radius_to(FROM_B, 35.0)) is True
    (new,) = memory.cut_nodes_on_edge(r.ab)
    assert new.id not in (left.id, right.id)
    assert not memory.has_node(left.id) and not memory.has_node(right.id)
    assert new.link == r.b and new.direction == -1
    assert new.position[0] == pytest.approx(35.0)
    assert memory.prev_link(r.b) == new.id
    assert_memory_consistent(memory)


def test_figure8_case_b_two_crossings(rect):
    """Case b, two crossings 1 and 2 around l: l is visible, its link r is not: r substitutes
    for crossing 2 and links to a new cut node at crossing 1."""
    terrain, r = rect
    mid = (50.0, 47.0)
    memory = prior(terrain, [(mid, radius_to(mid, 60.0))])
    left, right = memory.cut_nodes_on_edge(r.ab)
    p = (40.0, 47.0)
    assert memory.update(p, radius_to(p, 45.0)) is True
    new, kept = memory.cut_nodes_on_edge(r.ab)
    assert kept.id == right.id and not memory.has_node(left.id)
    assert new.id not in (left.id, right.id)
    assert new.link == kept.id and kept.link == new.id
    assert new.position[0] == pytest.approx(35.0)
    np.testing.assert_allclose(memory.stretches(r.ab), [[t_of(35.0), t_of(60.0)]])
    assert_memory_consistent(memory)


def test_figure8_case_c_two_crossings(rect):
    """Case c, two crossings: stretches A-c1 and c2-B; the view shows both cut nodes, whose links
    (A and B) are outside it: the substitutes are two different vertex nodes, so the edge is
    fully explored and both cut nodes go."""
    terrain, r = rect
    memory = prior(terrain, [(FROM_A, radius_to(FROM_A, 40.0)), (FROM_B, radius_to(FROM_B, 60.0))])
    c1, c2 = memory.cut_nodes_on_edge(r.ab)
    assert c1.link == r.a and c2.link == r.b
    p = (50.0, 47.0)
    assert memory.update(p, radius_to(p, 35.0)) is True
    assert memory.edge_state(r.ab) == EdgeState.FULLY
    assert not memory.has_node(c1.id) and not memory.has_node(c2.id)
    assert memory.next_link(r.a) == r.b
    assert_memory_consistent(memory)


def test_figure8_case_c_one_crossing(rect):
    """Case c, one crossing: A visible and the crossing beyond c2, so both cut nodes are in view;
    c2's link B is not visible: the edge is fully explored."""
    terrain, r = rect
    memory = prior(terrain, [(FROM_A, radius_to(FROM_A, 40.0)), (FROM_B, radius_to(FROM_B, 60.0))])
    assert len(memory.cut_nodes_on_edge(r.ab)) == 2
    assert memory.update(FROM_A, radius_to(FROM_A, 65.0)) is True
    assert memory.edge_state(r.ab) == EdgeState.FULLY
    assert memory.cut_nodes_on_edge(r.ab) == []
    nodes = memory.chain(r.a).nodes
    assert nodes[nodes.index(r.a) + 1] == r.b


def test_figure8_two_crossings_join_two_stretches(rect):
    """Both crossings dropped with cut-node substitutes: the substitutes are linked (the two
    stretches join), the cut nodes in view go, and no new node appears."""
    terrain, r = rect
    memory = prior(
        terrain,
        [
            ((35.0, 47.0), radius_to((35.0, 47.0), 40.0)),
            ((65.0, 47.0), radius_to((65.0, 47.0), 70.0)),
        ],
    )
    a1, b1, a2, b2 = memory.cut_nodes_on_edge(r.ab)
    p = (50.0, 47.0)
    assert memory.update(p, radius_to(p, 65.0)) is True  # changed: cut nodes gone (see module doc)
    lo, hi = memory.cut_nodes_on_edge(r.ab)
    assert (lo.id, hi.id) == (a1.id, b2.id)
    assert lo.link == hi.id
    assert not memory.has_node(b1.id) and not memory.has_node(a2.id)
    np.testing.assert_allclose(memory.stretches(r.ab), [[t_of(30.0), t_of(70.0)]])


def test_figure16_sliding_along_an_edge_moves_the_cut_node(rect):
    """Walking along an edge: each step the front cut node disappears and a new one appears on
    the same edge, further on in its direction of growth (what edge following relies on)."""
    terrain, r = rect
    memory = TerrainMemory(terrain)
    memory.update((30.0, 47.0), 6.0)
    front = memory.cut_nodes_on_edge(r.ab)[-1]
    for x in np.arange(31.0, 60.0, 1.0):
        assert memory.update((x, 47.0), 6.0) is True
        assert not memory.has_node(front.id)
        new = memory.cut_nodes_on_edge(r.ab)[-1]
        assert new.direction == front.direction == 1
        assert new.t > front.t
        assert new.position[0] == pytest.approx(x + math.sqrt(36.0 - 9.0))
        front = new
    # Standing still: nothing new.
    assert memory.update((59.0, 47.0), 6.0) is False


# ---------------------------------------------------------------------- queries


def test_crosses_known_rules(rect):
    """Proper crossings of a known stretch count; running along, touching from outside, and
    leaving a stretch end outwards do not; leaving a point of a stretch into the obstacle does."""
    terrain, r = rect
    memory = TerrainMemory(terrain)
    memory.update((50.0, 47.0), 10.0)  # stretch x in [42, 58] of the bottom edge
    _, hi = memory.cut_nodes_on_edge(r.ab)
    assert memory.crosses_known((50.0, 45.0), (50.0, 55.0))  # proper crossing
    assert not memory.crosses_known((30.0, 45.0), (30.0, 55.0))  # unknown part of the edge
    assert not memory.crosses_known((40.0, 50.0), (60.0, 50.0))  # running along
    assert not memory.crosses_known((50.0, 45.0), (50.0, 50.0))  # touching from outside
    assert memory.crosses_known((50.0, 50.0), (50.0, 52.0))  # from the stretch into the inside
    assert memory.crosses_known(tuple(hi.position), (60.0, 55.0))  # from a cut node inwards
    assert not memory.crosses_known(tuple(hi.position), (60.0, 45.0))  # from a cut node out
    assert memory.crosses_known((58.0, 45.0), (58.0, 55.0)) == (hi.position[0] >= 58.0)
    # Fully explored corner: leaving vertex A into the interior angle counts, tangent does not.
    memory.update((10.0, 40.0), 40.0)
    assert memory.next_link(r.a) is not None and memory.prev_link(r.a) is not None
    assert memory.crosses_known((20.0, 50.0), (30.0, 60.0))
    assert not memory.crosses_known((20.0, 50.0), (10.0, 60.0))
    assert not memory.crosses_known((10.0, 40.0), (20.0, 50.0))
    # A vertex with only one known edge: leaving it is never blocked there (optimistic).
    other = TerrainMemory(terrain)
    other.update((23.0, 47.0), 5.0)  # A tangent: only the bottom edge from A is known
    assert other.prev_link(r.a) is None
    assert not other.crosses_known((20.0, 50.0), (25.0, 60.0))


def test_is_tangent_rules(rect):
    terrain, r = rect
    memory = TerrainMemory(terrain)
    memory.update((10.0, 40.0), 40.0)
    # A has both links: the true test. From below-left the lines through A cut in or graze.
    assert not memory.is_tangent(r.a, (10.0, 40.0))
    assert memory.is_tangent(r.a, (30.0, 40.0))
    for node in memory.cut_node_ids().tolist():
        assert memory.is_tangent(node, (10.0, 40.0))  # a cut node ends its chain: optimistic
    lone = TerrainMemory(terrain, tangent_front_edges=False)
    lone.update((23.0, 47.0), 5.0)
    assert lone.is_chain_end(r.a) and lone.is_tangent(r.a, (21.0, 49.0))


def test_covers_segment_incremental(rect):
    terrain, _ = rect
    memory = TerrainMemory(terrain)
    memory.update((0.0, 10.0), 5.0)
    memory.update((40.0, 10.0), 5.0)
    assert memory.covers_segment((0.0, 12.0), (40.0, 12.0))  # the open capsule
    memory.record_position((40.0, 10.0))
    memory.update((40.0, 40.0), 5.0)
    assert memory.covers_segment((38.0, 12.0), (38.0, 40.0))
    assert not memory.covers_segment((0.0, 12.0), (40.0, 30.0))
    rec = memory._coverage[(0.0, 12.0, 40.0, 30.0)]
    assert rec is not None and rec.tested == 1
    memory.record_position((40.0, 40.0))
    memory.update((0.0, 30.0), 8.0)
    memory.record_position((0.0, 30.0))
    assert not memory.covers_segment((0.0, 12.0), (40.0, 30.0))
    assert memory._coverage[(0.0, 12.0, 40.0, 30.0)].tested == 3
    assert memory.covers_segment((0.0, 12.0), (0.0, 28.0)) is False
    assert memory.covers_points([(0.0, 30.0), (90.0, 90.0)]).tolist() == [True, False]


def test_update_outside_view_is_fast_path(rect):
    terrain, _ = rect
    memory = TerrainMemory(terrain)
    assert memory.update((5.0, 5.0), 3.0) is False
    assert memory.n_nodes == 0 and memory.version == 0


def test_parts_version_moves_with_the_known_parts_only():
    """A turning point (a new closed capsule) bumps ``version`` but not ``parts_version``; an
    update that learns an obstacle part bumps both, and one that learns nothing neither."""
    t = Terrain.from_polygons([[(40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0)]], 100, 100)
    mem = TerrainMemory(t)
    mem.update((5.0, 5.0), 10.0)  # nothing in view
    v, pv = mem.version, mem.parts_version
    mem.record_position((5.0, 5.0))
    mem.update((10.0, 5.0), 10.0)
    mem.record_position((10.0, 5.0))  # a turning point: one closed capsule more
    assert mem.version > v and mem.parts_version == pv
    assert len(mem.capsules) == 1
    assert mem.update((30.0, 50.0), 15.0)  # the box's left side comes into view
    assert mem.parts_version == pv + 1 and mem.n_partly_explored + mem.n_fully_explored > 0
    v, pv = mem.version, mem.parts_version
    assert not mem.update((30.0, 50.0), 15.0)  # the same view again: nothing new
    assert (mem.version, mem.parts_version) == (v, pv)
