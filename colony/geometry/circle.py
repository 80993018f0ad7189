"""Segments and circles: distances, disc membership, crossing parameters (vectorised).

Shapes broadcast over the leading axes; points have a last axis of length 2. Unlike
`colony.geometry.primitives`, these are plain floating-point tests (a distance compared with a
radius has no exact "touching" case that matters: the view circle is not an obstacle).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "point_segment_distance_sq",
    "points_in_disc",
    "segment_circle_params",
    "segments_meet_disc",
]


def point_segment_distance_sq(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared distance from points to closed segments.

    Args:
        p: ``(..., 2)`` points.
        a: ``(..., 2)`` segment starts.
        b: ``(..., 2)`` segment ends (``a == b`` is a point).

    Returns:
        Float array of the broadcast leading shape.
    """
    p = np.asarray(p, dtype=np.float64)
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = b - a
    w = p - a
    dd = np.einsum("...i,...i->...", d, d)
    # Parameter of the foot of the perpendicular, clamped onto the segment; a zero-length
    # segment gets t = 0 (its only point) instead of a division by zero.
    t = np.einsum("...i,...i->...", w, d)
    t = np.divide(t, dd, out=np.zeros_like(t), where=dd > 0)
    t = np.clip(t, 0.0, 1.0)
    foot = a + t[..., None] * d
    e = p - foot
    return np.einsum("...i,...i->...", e, e)


def segments_meet_disc(
    a: np.ndarray, b: np.ndarray, center: np.ndarray, radius: np.ndarray | float
) -> np.ndarray:
    """Whether closed segments meet closed discs (distance from the centre <= radius).

    Args:
        a: ``(..., 2)`` segment starts.
        b: ``(..., 2)`` segment ends.
        center: ``(..., 2)`` disc centres.
        radius: Disc radii, scalar or broadcastable to the leading shape.

    Returns:
        Boolean array of the broadcast leading shape.
    """
    r = np.asarray(radius, dtype=np.float64)
    return point_segment_distance_sq(center, a, b) <= r * r


def points_in_disc(p: np.ndarray, center: np.ndarray, radius: np.ndarray | float) -> np.ndarray:
    """Whether points lie in closed discs.

    Args:
        p: ``(..., 2)`` points.
        center: ``(..., 2)`` disc centres.
        radius: Disc radii, scalar or broadcastable to the leading shape.

    Returns:
        Boolean array of the broadcast leading shape.
    """
    d = np.asarray(p, dtype=np.float64) - np.asarray(center, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    return np.einsum("...i,...i->...", d, d) <= r * r


def segment_circle_params(
    a: np.ndarray, b: np.ndarray, center: np.ndarray, radius: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """Parameters where the lines through segments cross circles.

    The point at parameter t is ``a + t * (b - a)``; the segment is ``0 <= t <= 1``. The caller
    decides which crossings count (inside [0, 1], a tangent as one or none).

    Args:
        a: ``(..., 2)`` segment starts.
        b: ``(..., 2)`` segment ends.
        center: ``(..., 2)`` circle centres.
        radius: Circle radii, scalar or broadcastable to the leading shape.

    Returns:
        ``(t0, t1)`` with ``t0 <= t1`` (equal for a tangent), both NaN where the line misses the
        circle or the segment has zero length.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    c = np.asarray(center, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    d = b - a
    f = a - c
    # |f + t d|^2 = r^2  <=>  A t^2 + 2 B t + C = 0.
    qa = np.einsum("...i,...i->...", d, d)
    qb = np.einsum("...i,...i->...", f, d)
    qc = np.einsum("...i,...i->...", f, f) - r * r
    disc = qb * qb - qa * qc
    ok = (qa > 0) & (disc >= 0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    safe_a = np.where(ok, qa, 1.0)
    # Citardauq form for the root that would otherwise cancel: q = -(B + sign(B) sqrt(D)),
    # roots q / A and C / q. It keeps full precision when the segment passes near the centre's
    # far side.
    q = -(qb + np.copysign(root, qb))
    safe_q = np.where(q != 0, q, 1.0)
    with np.errstate(over="ignore"):  # a nearly degenerate segment has a root far away
        r1 = q / safe_a
        r2 = np.where(q != 0, qc / safe_q, 0.0)
    t0 = np.where(ok, np.minimum(r1, r2), np.nan)
    t1 = np.where(ok, np.maximum(r1, r2), np.nan)
    return t0, t1
