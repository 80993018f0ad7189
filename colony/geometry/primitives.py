"""Exact orientation and segment predicates, vectorised over numpy arrays.

Every function takes points as arrays whose last axis has length 2 and broadcasts over the leading
axes, like shapely's vectorised functions: arrays in, arrays out.

All predicates here are *exact* for the float64 coordinates they are given: they never round a
touching into a crossing or the other way round. They rest on one primitive, `orient2d`, which
evaluates the sign of a 2x2 determinant in floating point, checks the result against a proven
error bound (Shewchuk's "stage A" filter), and recomputes the few uncertain signs with exact
rational arithmetic. Exactness matters because the explorer's segments run from vertex to vertex:
a segment that ends on a vertex, grazes one, or runs along an edge is the normal case, not the
exception, and a sign flipped by rounding would turn a free segment into a blocked one.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

__all__ = [
    "cross",
    "in_closed_box",
    "orient2d",
    "orient2d_scalar",
    "orient2d_xy",
    "point_on_segment",
    "segments_cross",
    "segments_intersect",
]

_EPS = 2.0**-53
# Shewchuk's bound for the first stage of orient2d: if |det| exceeds this times the sum of the
# absolute values of the two products, the floating-point sign is the true sign.
_ERRBOUND_A = (3.0 + 16.0 * _EPS) * _EPS
# Below this the products may have lost bits to underflow, and the bound above does not hold.
_TINY = 1e-280


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z component of the cross product of 2-D vectors (plain floating point, not exact).

    Args:
        u: ``(..., 2)`` vectors.
        v: ``(..., 2)`` vectors, broadcast against ``u``.

    Returns:
        ``u.x * v.y - u.y * v.x`` with the broadcast leading shape.
    """
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def orient2d(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact sign of the turn a -> b -> c.

    Args:
        a: ``(..., 2)`` points.
        b: ``(..., 2)`` points.
        c: ``(..., 2)`` points; the three broadcast together.

    Returns:
        int8 array: ``1`` when c lies strictly left of the directed line a -> b (counter-clockwise
        turn), ``-1`` when strictly right, ``0`` when the three points are collinear.

    The determinant is ``(a - c) x (b - c)``. Where the floating-point value is too small to trust,
    the sign is recomputed with `fractions.Fraction` (every float is a dyadic rational, so this is
    exact). A zero error bound means both products are exactly zero, hence a zero determinant:
    that case (a point equal to another, the usual case for segments between vertices) needs no
    recomputation. Gradual underflow (coordinates differing by less than about 1e-150) is ignored.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    return orient2d_xy(a[..., 0], a[..., 1], b[..., 0], b[..., 1], c[..., 0], c[..., 1])


def orient2d_xy(
    ax: np.ndarray,
    ay: np.ndarray,
    bx: np.ndarray,
    by: np.ndarray,
    cx: np.ndarray,
    cy: np.ndarray,
) -> np.ndarray:
    """`orient2d` on separate coordinate arrays (faster on gathered data: no strided slices).

    Args:
        ax: x of the points a; the six arrays broadcast together.
        ay: y of a.
        bx: x of b.
        by: y of b.
        cx: x of c.
        cy: y of c.

    Returns:
        int8 array of signs, as `orient2d`.
    """
    acx = ax - cx
    acy = ay - cy
    bcx = bx - cx
    bcy = by - cy
    left = acx * bcy
    right = acy * bcx
    det = left - right
    if np.ndim(det) == 0:  # one triple: numpy scalars cannot be indexed like arrays below
        coords = (float(v) for v in (ax, ay, bx, by, cx, cy))
        return np.int8(orient2d_scalar(*coords))
    bound = np.abs(left)
    bound += np.abs(right)
    bound *= _ERRBOUND_A
    pos = det > bound
    neg = det < -bound
    sign = pos.astype(np.int8)
    sign -= neg
    unsure = ~(pos | neg)
    unsure &= bound > 0.0
    # The filter's error analysis assumes no underflow. Products below _TINY (coordinates closer
    # than about 1e-140) go to the exact path too, unless a factor is exactly zero (a repeated
    # point: the common case, exactly zero indeed).
    tiny = np.nonzero(bound < _TINY)
    if tiny[0].size:
        f = [np.broadcast_to(v, det.shape)[tiny] for v in (acx, bcy, acy, bcx)]
        zero = ((f[0] == 0) | (f[1] == 0)) & ((f[2] == 0) | (f[3] == 0))
        unsure[tiny] |= ~zero
    if unsure.any():
        idx = np.nonzero(unsure)
        shape = det.shape
        pts = [
            np.broadcast_to(np.asarray(v, dtype=np.float64), shape)[idx]
            for v in (ax, ay, bx, by, cx, cy)
        ]
        sign[idx] = _orient_exact_many(
            np.stack(pts[0:2], axis=-1), np.stack(pts[2:4], axis=-1), np.stack(pts[4:6], axis=-1)
        )
    return sign


# Veltkamp's splitter for float64: splits a double into two halves of 26 significant bits.
_SPLITTER = 134217729.0


def _two_diff_tail(a: np.ndarray, b: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Rounding error of ``x = fl(a - b)``: ``a - b == x + tail`` exactly (Knuth)."""
    bvirt = a - x
    avirt = x + bvirt
    return (a - avirt) + (bvirt - b)


def _two_sum(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = a + b
    bvirt = x - a
    avirt = x - bvirt
    return x, (a - avirt) + (b - bvirt)


def _two_diff(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = a - b
    return x, _two_diff_tail(a, b, x)


def _two_product(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``a * b == x + y`` exactly (Dekker's product with Veltkamp's split; no FMA needed)."""
    x = a * b
    c = _SPLITTER * a
    ahi = c - (c - a)
    alo = a - ahi
    c = _SPLITTER * b
    bhi = c - (c - b)
    blo = b - bhi
    err = ((x - ahi * bhi) - alo * bhi) - ahi * blo
    return x, alo * blo - err


def _orient_exact_many(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact orientation signs of ``(m, 2)`` triples whose filtered sign was uncertain.

    When the four coordinate differences are exact in floating point (always so for nearby or
    small dyadic coordinates, the usual degenerate inputs), the determinant is evaluated exactly
    as a four-term floating-point expansion (Shewchuk's stage B: two exact products and an exact
    difference); the sign of a non-overlapping expansion is that of its largest non-zero term.
    The rest go through `fractions.Fraction`.
    """
    acx = a[:, 0] - c[:, 0]
    acy = a[:, 1] - c[:, 1]
    bcx = b[:, 0] - c[:, 0]
    bcy = b[:, 1] - c[:, 1]
    tails_zero = (
        (np.abs(acx * bcy) + np.abs(acy * bcx) >= _TINY)  # Veltkamp's split needs no underflow
        & (_two_diff_tail(a[:, 0], c[:, 0], acx) == 0)
        & (_two_diff_tail(a[:, 1], c[:, 1], acy) == 0)
        & (_two_diff_tail(b[:, 0], c[:, 0], bcx) == 0)
        & (_two_diff_tail(b[:, 1], c[:, 1], bcy) == 0)
    )
    l1, l0 = _two_product(acx, bcy)
    r1, r0 = _two_product(acy, bcx)
    # Two_Two_Diff(l1, l0, r1, r0) -> x3, x2, x1, x0 (increasing magnitude).
    i, x0 = _two_diff(l0, r0)
    j, t0 = _two_sum(l1, i)
    i, x1 = _two_diff(t0, r1)
    x3, x2 = _two_sum(j, i)
    lead = np.where(x3 != 0, x3, np.where(x2 != 0, x2, np.where(x1 != 0, x1, x0)))
    out = np.sign(lead).astype(np.int8)
    for k in np.nonzero(~tails_zero)[0]:
        out[k] = _orient_exact(a[k], b[k], c[k])
    return out


def orient2d_scalar(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> int:
    """`orient2d` for one triple of points given as Python floats (no numpy overhead).

    Returns:
        ``1`` (c left of a -> b), ``-1`` (right) or ``0`` (collinear), exactly.
    """
    acx = ax - cx
    acy = ay - cy
    bcx = bx - cx
    bcy = by - cy
    left = acx * bcy
    right = acy * bcx
    det = left - right
    bound = _ERRBOUND_A * (abs(left) + abs(right))
    if bound >= _TINY:
        if det > bound:
            return 1
        if -det > bound:
            return -1
    elif (acx == 0 or bcy == 0) and (acy == 0 or bcx == 0):
        return 0
    fx = (Fraction(ax) - Fraction(cx)) * (Fraction(by) - Fraction(cy))
    fy = (Fraction(ay) - Fraction(cy)) * (Fraction(bx) - Fraction(cx))
    return (fx > fy) - (fx < fy)


def _orient_exact(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> int:
    """Sign of the orientation determinant in exact rational arithmetic (slow; rare cases)."""
    ax, ay = Fraction(float(a[0])), Fraction(float(a[1]))
    bx, by = Fraction(float(b[0])), Fraction(float(b[1]))
    cx, cy = Fraction(float(c[0])), Fraction(float(c[1]))
    det = (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)
    return (det > 0) - (det < 0)


def in_closed_box(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether p lies in the closed axis-aligned bounding box of a and b (exact comparisons).

    Args:
        p: ``(..., 2)`` points.
        a: ``(..., 2)`` box corners.
        b: ``(..., 2)`` opposite box corners.

    Returns:
        Boolean array of the broadcast leading shape.
    """
    p = np.asarray(p, dtype=np.float64)
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    inside = (p >= lo) & (p <= hi)
    return inside[..., 0] & inside[..., 1]


def point_on_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether p lies on the closed segment a-b (end points included), exactly.

    Args:
        p: ``(..., 2)`` points.
        a: ``(..., 2)`` segment starts.
        b: ``(..., 2)`` segment ends (may equal ``a``: then p must equal a).

    Returns:
        Boolean array of the broadcast leading shape.
    """
    return (orient2d(a, b, p) == 0) & in_closed_box(p, a, b)


def segments_cross(p: np.ndarray, q: np.ndarray, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Whether segments p-q and r-s cross properly: at one point interior to both.

    Touching (an end point on the other segment, a shared end point) and collinear overlap are
    not proper crossings.

    Args:
        p: ``(..., 2)`` first segment starts.
        q: ``(..., 2)`` first segment ends.
        r: ``(..., 2)`` second segment starts.
        s: ``(..., 2)`` second segment ends.

    Returns:
        Boolean array of the broadcast leading shape.
    """
    o1 = orient2d(p, q, r).astype(np.int16)
    o2 = orient2d(p, q, s).astype(np.int16)
    o3 = orient2d(r, s, p).astype(np.int16)
    o4 = orient2d(r, s, q).astype(np.int16)
    return (o1 * o2 < 0) & (o3 * o4 < 0)


def segments_intersect(p: np.ndarray, q: np.ndarray, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Whether closed segments p-q and r-s share at least one point (touching counts).

    Args:
        p: ``(..., 2)`` first segment starts.
        q: ``(..., 2)`` first segment ends.
        r: ``(..., 2)`` second segment starts.
        s: ``(..., 2)`` second segment ends.

    Returns:
        Boolean array of the broadcast leading shape.
    """
    o1 = orient2d(p, q, r).astype(np.int16)
    o2 = orient2d(p, q, s).astype(np.int16)
    o3 = orient2d(r, s, p).astype(np.int16)
    o4 = orient2d(r, s, q).astype(np.int16)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    touch = (
        ((o1 == 0) & in_closed_box(r, p, q))
        | ((o2 == 0) & in_closed_box(s, p, q))
        | ((o3 == 0) & in_closed_box(p, r, s))
        | ((o4 == 0) & in_closed_box(q, r, s))
    )
    return proper | touch
