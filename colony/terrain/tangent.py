"""Tangent vertices (the paper's "ivični nod") and the local wedge test at a vertex.

The paper calls a vertex *tangent* with respect to a viewpoint ``p`` when its two ring neighbours
lie on the same side of the line through ``p`` and the vertex: the line then grazes the obstacle
at the vertex instead of cutting into it. The explorer uses it to find where an obstacle's outline
runs on out of sight (memory update, step 5), which memory nodes may link to the goal, and the
terrain-wide tables use it to cast the rays of the vertex-edge table.

**The rule used here (decided).** What the explorer needs is the *grazing* property itself, so
that is what is computed: vertex ``v`` is tangent w.r.t. ``p`` when the line through ``p`` and
``v`` does not enter the obstacle's open interior next to ``v``, in either direction along the
line (towards ``p`` and away from it). Equivalently, neither ``d = v - p`` nor ``-d`` points
strictly into the obstacle's interior wedge at ``v`` (the angle between its two edges on the
inside). Consequences:

* In general position (neither neighbour on the line) this is the paper's rule for every vertex
  that ``p`` can see: both neighbours strictly on one side of the line. A *reflex* vertex whose
  neighbours lie on one side is "tangent" by the paper's words but the line cuts into the obstacle
  on both sides of it; such a vertex can never be seen from ``p`` (``-d`` points inside), so the
  difference never reaches the explorer, and here it is not tangent.
* A neighbour exactly on the line (the line runs along an edge of the vertex; this always happens
  for ``p`` on an incident edge, e.g. ``p`` a ring neighbour): tangent exactly when the vertex is
  convex (interior angle below 180 degrees), because then the line only runs along the edge and
  leaves the obstacle on one side; at a reflex vertex it enters the inside. This is the paper's
  "same side" with the neighbour on the line counted on the side of the other neighbour, except
  at reflex vertices, where the line does not graze.
* A straight vertex (interior angle exactly 180 degrees) is tangent only when the line runs along
  its two edges.
* ``p == v``: no line, never tangent.

Signs are taken from plain floating-point cross products without a tolerance, so a neighbour
within rounding of the line is put on whichever side rounding says.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from colony.terrain.terrain import Terrain

__all__ = [
    "convex_mask",
    "enters_interior",
    "is_tangent",
    "tangent_from",
    "tangent_mask",
    "tangent_vertices",
]


def _wedge(terrain: Terrain, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edge directions at each vertex and whether it is convex.

    Returns:
        ``(to_prev, to_next, convex)``: ``(k, 2)`` vectors from the vertex to its previous and
        next ring neighbour, and ``(k,)`` whether the interior angle is below 180 degrees. Rings
        are counter-clockwise, so the interior wedge is the counter-clockwise sweep from
        ``to_next`` to ``to_prev``.
    """
    here = terrain.vertices[vertices]
    to_prev = terrain.vertices[terrain.vertex_prev[vertices]] - here
    to_next = terrain.vertices[terrain.vertex_next[vertices]] - here
    convex = (to_next[:, 0] * to_prev[:, 1] - to_next[:, 1] * to_prev[:, 0]) > 0.0
    return to_prev, to_next, convex


def _inside_wedge(
    to_prev: np.ndarray, to_next: np.ndarray, convex: np.ndarray, direction: np.ndarray
) -> np.ndarray:
    """Whether ``direction`` points strictly into the open interior wedge (rows broadcast)."""
    # P = cross(to_next, d) > 0: d is counter-clockwise of the first bounding edge;
    # Q = cross(d, to_prev) > 0: d is clockwise of the second one.
    p = (to_next[..., 0] * direction[..., 1] - to_next[..., 1] * direction[..., 0]) > 0.0
    q = (direction[..., 0] * to_prev[..., 1] - direction[..., 1] * to_prev[..., 0]) > 0.0
    # Convex wedge (< 180 degrees): inside both half-planes. Reflex or straight wedge: outside
    # the closed complementary wedge, i.e. inside either half-plane.
    return np.where(convex, p & q, p | q)


def enters_interior(terrain: Terrain, vertices: Any, directions: Any) -> np.ndarray:
    """Whether a segment leaving each vertex along its direction enters that vertex's obstacle.

    The cheap local test the visibility tables prune with: a segment from vertex ``v`` in
    direction ``d`` can only be free if this is False (``d`` is outside the open interior wedge
    at ``v``; running along an incident edge is outside).

    Args:
        terrain: The terrain.
        vertices: ``(k,)`` vertex indices.
        directions: ``(k, 2)`` directions (any length; a zero direction never enters).

    Returns:
        ``(k,)`` bool.
    """
    vertices = np.asarray(vertices, dtype=np.int64).reshape(-1)
    directions = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    to_prev, to_next, convex = _wedge(terrain, vertices)
    return _inside_wedge(to_prev, to_next, convex, directions)


def convex_mask(terrain: Terrain) -> np.ndarray:
    """``(n,)`` whether each vertex is convex (interior angle strictly below 180 degrees)."""
    return _wedge(terrain, np.arange(terrain.n_vertices))[2]


def tangent_mask(terrain: Terrain, points: Any, vertices: Any) -> np.ndarray:
    """Whether vertex ``vertices[i]`` is tangent w.r.t. viewpoint ``points[i]``, for every i.

    See the module docstring for the rule, including the collinear cases.

    Args:
        terrain: The terrain.
        points: ``(k, 2)`` viewpoints.
        vertices: ``(k,)`` vertex indices.

    Returns:
        ``(k,)`` bool.
    """
    vertices = np.asarray(vertices, dtype=np.int64).reshape(-1)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if points.shape[0] != vertices.shape[0]:
        raise ValueError(f"points and vertices differ in length: {len(points)} != {len(vertices)}")
    to_prev, to_next, convex = _wedge(terrain, vertices)
    d = terrain.vertices[vertices] - points
    moved = (d[:, 0] != 0.0) | (d[:, 1] != 0.0)
    forward = _inside_wedge(to_prev, to_next, convex, d)
    backward = _inside_wedge(to_prev, to_next, convex, -d)
    return moved & ~forward & ~backward


def tangent_from(terrain: Terrain, point: Any, vertices: Any = None) -> np.ndarray:
    """Tangency of many vertices w.r.t. one viewpoint.

    Args:
        terrain: The terrain.
        point: ``(2,)`` the viewpoint.
        vertices: ``(k,)`` vertex indices; all vertices when None.

    Returns:
        ``(k,)`` bool (``(n,)`` when ``vertices`` is None).
    """
    if vertices is None:
        vertices = np.arange(terrain.n_vertices)
    vertices = np.asarray(vertices, dtype=np.int64).reshape(-1)
    point = np.asarray(point, dtype=np.float64).reshape(1, 2)
    return tangent_mask(terrain, np.broadcast_to(point, (vertices.shape[0], 2)), vertices)


def tangent_vertices(terrain: Terrain, point: Any) -> np.ndarray:
    """Indices (ascending) of every vertex tangent w.r.t. ``point``."""
    return np.flatnonzero(tangent_from(terrain, point))


def is_tangent(terrain: Terrain, point: Any, vertex: int) -> bool:
    """Whether one vertex is tangent w.r.t. one viewpoint."""
    return bool(tangent_from(terrain, point, [vertex])[0])
