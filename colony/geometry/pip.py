"""Ray-casting point-in-polygon, exact, vectorised over points (the paper's "web 2" method).

A horizontal ray from the point towards +x crosses the polygon's boundary an odd number of times
exactly when the point is inside. Two classic pitfalls are handled exactly:

- **The ray through a vertex.** An edge counts only when its end points lie on different sides of
  the ray's line under the half-open rule ``y > py`` (a vertex on the line counts as below). A
  vertex the ray grazes is then counted twice or never, one it passes through once.
- **Rounding of the crossing's x.** Instead of computing where the edge meets the line, the
  crossing lies to the right of the point iff the point lies left of the edge directed upwards:
  an `orient2d` sign, which is exact.

Points on the boundary are told apart (`boundary_of_ring`, or the ``0`` of `locate_in_ring`),
because the explorer's rule is "strictly inside".
"""

from __future__ import annotations

import numpy as np

from colony.geometry.primitives import in_closed_box, orient2d

__all__ = ["boundary_of_ring", "locate_in_ring", "points_in_ring", "ray_crosses"]


def ray_crosses(p: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Whether the ray from p towards +x crosses the edge u-w (half-open rule), pairwise.

    Summing this over all edges of a polygon gives a count whose parity is 1 exactly for points
    strictly inside; for points on the boundary the parity is meaningless.

    Args:
        p: ``(..., 2)`` ray origins.
        u: ``(..., 2)`` edge starts.
        w: ``(..., 2)`` edge ends.

    Returns:
        Boolean array of the broadcast leading shape.
    """
    p = np.asarray(p, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    u_above = u[..., 1] > p[..., 1]
    w_above = w[..., 1] > p[..., 1]
    straddle = u_above != w_above
    # For an upward edge (w above), the crossing is right of p iff p is left of u -> w; for a
    # downward edge iff p is right of it. orient2d == 0 means p on the edge: no crossing counted.
    side = orient2d(u, w, p)
    return straddle & np.where(w_above, side > 0, side < 0)


def boundary_of_ring(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Whether each point lies on the ring's boundary (an edge or a vertex), exactly.

    Args:
        points: ``(k, 2)`` points.
        ring: ``(n, 2)`` vertices of a closed ring, without the closing vertex.

    Returns:
        ``(k,)`` boolean array.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    ring = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    u = ring[None, :, :]
    w = np.roll(ring, -1, axis=0)[None, :, :]
    p = points[:, None, :]
    on = (orient2d(u, w, p) == 0) & in_closed_box(p, u, w)
    return on.any(axis=1)


def locate_in_ring(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Where each point lies with respect to a simple polygon.

    Args:
        points: ``(k, 2)`` points.
        ring: ``(n, 2)`` vertices of a simple polygon (either orientation), without the closing
            vertex.

    Returns:
        ``(k,)`` int8 array: ``1`` strictly inside, ``0`` on the boundary, ``-1`` outside.

    Cost is ``k * n`` predicate evaluations, in one numpy pass; callers with many points and a
    large polygon should chunk the points.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    ring = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    u = ring[None, :, :]
    w = np.roll(ring, -1, axis=0)[None, :, :]
    p = points[:, None, :]
    odd = (ray_crosses(p, u, w).sum(axis=1) % 2).astype(bool)
    out = np.where(odd, 1, -1).astype(np.int8)
    out[boundary_of_ring(points, ring)] = 0
    return out


def points_in_ring(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Whether each point lies strictly inside a simple polygon (boundary gives False).

    Args:
        points: ``(k, 2)`` points.
        ring: ``(n, 2)`` vertices of a simple polygon, without the closing vertex.

    Returns:
        ``(k,)`` boolean array.
    """
    return locate_in_ring(points, ring) == 1
