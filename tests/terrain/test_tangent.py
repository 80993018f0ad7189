"""Tangent vertices (the paper's "ivični nod") and the local wedge test, on hand-made cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colony.terrain import Terrain
from colony.terrain.tangent import (
    convex_mask,
    enters_interior,
    is_tangent,
    tangent_from,
    tangent_mask,
    tangent_vertices,
)
from tests.terrain._random_terrain import random_terrain

SQUARE = [(0, 0), (2, 0), (2, 2), (0, 2)]  # vertices 0..3
# An L whose vertex 4 (2, 2) is reflex; straight vertex at (1, 0) is index 1 of STRAIGHT.
ELL = [(10, 0), (14, 0), (14, 2), (12, 2), (12, 4), (10, 4)]
STRAIGHT = [(20, 0), (21, 0), (22, 0), (22, 2), (20, 2)]


def terrain() -> Terrain:
    return Terrain.from_polygons([SQUARE, ELL, STRAIGHT], 30, 10)


def idx(t: Terrain, xy: tuple[float, float]) -> int:
    return int(np.flatnonzero((t.vertices == xy).all(axis=1))[0])


def test_square_corners_seen_from_the_side():
    t = terrain()
    p = (-1.0, 1.0)
    # From the left, the two left corners graze; the right ones are cut through.
    assert is_tangent(t, p, idx(t, (0, 0)))
    assert is_tangent(t, p, idx(t, (0, 2)))
    assert not is_tangent(t, p, idx(t, (2, 0)))
    assert not is_tangent(t, p, idx(t, (2, 2)))


def test_viewpoint_on_an_edge_line_grazes_convex_vertices():
    t = terrain()
    p = (-1.0, 0.0)  # on the line of the bottom edge of the square
    assert is_tangent(t, p, idx(t, (0, 0)))  # neighbour (2, 0) on the line, (0, 2) off it
    assert is_tangent(t, p, idx(t, (2, 0)))  # the line runs along the edge, then leaves
    # A ring neighbour seen from the vertex itself (the case the paper's strict rule misses).
    assert is_tangent(t, t.vertices[idx(t, (0, 0))], idx(t, (2, 0)))
    assert is_tangent(t, t.vertices[idx(t, (2, 0))], idx(t, (0, 0)))


def test_reflex_vertex_is_never_tangent():
    t = terrain()
    r = idx(t, (12, 2))
    assert not convex_mask(t)[r]
    # Both neighbours (14, 2) and (12, 4) are on one side of this line, but the line cuts into
    # the L on both sides of the vertex (the paper's words would call it tangent).
    p = (16.0, 1.0)  # it cannot see the vertex: the L is in the way
    d = t.vertices[r] - p
    nb = t.vertices[[t.vertex_prev[r], t.vertex_next[r]]] - p
    sides = np.sign(d[0] * nb[:, 1] - d[1] * nb[:, 0])
    assert sides[0] == sides[1] != 0
    assert not is_tangent(t, p, r)
    # Along one of its edges: the line runs along the edge, then enters the inside.
    assert not is_tangent(t, (16.0, 2.0), r)
    assert not is_tangent(t, (12.0, 7.0), r)


def test_straight_vertex():
    t = terrain()
    s = idx(t, (21, 0))
    assert not convex_mask(t)[s]
    assert is_tangent(t, (19.0, 0.0), s)  # along its two edges
    assert not is_tangent(t, (21.0, -1.0), s)  # across: neighbours on both sides
    assert not is_tangent(t, (20.0, -1.0), s)


def test_viewpoint_at_the_vertex_is_not_tangent():
    t = terrain()
    v = idx(t, (2, 2))
    assert not is_tangent(t, t.vertices[v], v)


def test_vectorised_forms_agree():
    t = terrain()
    rng = np.random.default_rng(0)
    pts = rng.uniform([-2, -2], [30, 10], size=(200, 2))
    verts = rng.integers(0, t.n_vertices, 200)
    mask = tangent_mask(t, pts, verts)
    assert mask.any() and not mask.all()
    assert mask.tolist() == [is_tangent(t, p, v) for p, v in zip(pts, verts, strict=True)]
    p = pts[0]
    full = tangent_from(t, p)
    assert full.shape == (t.n_vertices,)
    assert tangent_vertices(t, p).tolist() == np.flatnonzero(full).tolist()
    assert tangent_from(t, p, [3, 1]).tolist() == [full[3], full[1]]
    with pytest.raises(ValueError):
        tangent_mask(t, pts[:3], verts[:2])


def test_enters_interior():
    t = terrain()
    v = idx(t, (0, 0))  # convex corner; inside is the quadrant x > 0, y > 0
    dirs = np.array([(1, 1), (1, 0), (0, 1), (-1, 0), (1, -1), (0, 0)], dtype=float)
    got = enters_interior(t, np.full(len(dirs), v), dirs)
    assert got.tolist() == [True, False, False, False, False, False]
    r = idx(t, (12, 2))  # reflex corner: inside is everything but the quadrant x > 12, y > 2
    dirs = np.array([(1, 1), (-1, 0), (0, -1), (1, 0), (0, 1), (-1, -1)], dtype=float)
    got = enters_interior(t, np.full(len(dirs), r), dirs)
    assert got.tolist() == [False, True, True, False, False, True]


def _paper_rule(t: Terrain, p: np.ndarray, v: int) -> bool:
    """The paper's words: both ring neighbours strictly on one side of the line p -> v."""
    d = t.vertices[v] - p
    nb = t.vertices[[t.vertex_prev[v], t.vertex_next[v]]] - p
    s = d[0] * nb[:, 1] - d[1] * nb[:, 0]
    return bool(s[0] * s[1] > 0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), px=st.floats(0, 100), py=st.floats(0, 80))
def test_matches_the_paper_for_visible_vertices_in_general_position(seed, px, py):
    """For every vertex a free point sees, the rule is the paper's "same side" rule."""
    t = random_terrain(seed % 50)
    p = np.array([px, py])
    if t.contains(p):
        return
    seen = np.flatnonzero(t.segments_free(np.tile(p, (t.n_vertices, 1)), t.vertices))
    mine = tangent_from(t, p, seen)
    assert mine.tolist() == [_paper_rule(t, p, int(v)) for v in seen]
