"""Capsules: segments swept by a disc (paper, section 3, "Predstavljanje istražene površine").

The explored area is the union of capsules, one per pair of consecutive turning points of the
explorer's path, with the view radius (figure 9). A capsule is stored as a row
``(ax, ay, bx, by, r)``: every point within distance ``r`` of the closed segment ``a-b``
(``a == b`` gives a disc).

`segment_capsule_params` gives, for one query segment and many capsules, the parameter interval of
the segment inside each capsule: the paper's check 2 of a link ("the segment is intersected with
each capsule, in one or two points"). A capsule is convex, so the part of a segment inside it is
one interval; it is the union of the segment's parts inside the two end discs and inside the
rectangle between them, each found in closed form. Plain floating point: the explored area has no
exact boundary cases that matter (a segment grazing a capsule's rim gains a zero-length interval,
which the paper's "a tangent counts as none" drops).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "capsule_row",
    "pair_params",
    "point_capsule_distance",
    "points_in_capsules",
    "segment_capsule_params",
]


def capsule_row(a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """One capsule as a ``(5,)`` row ``(ax, ay, bx, by, r)``."""
    return np.array([a[0], a[1], b[0], b[1], radius], dtype=np.float64)


def _disc_params(
    p: np.ndarray, d: np.ndarray, dd: float, c: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Parameters where the line ``p + t d`` is inside discs ``(c, r)``; empty as (inf, -inf)."""
    f = p - c
    qb = f @ d
    qc = np.einsum("ij,ij->i", f, f) - r * r
    disc = qb * qb - dd * qc
    ok = disc >= 0.0
    root = np.sqrt(np.where(ok, disc, 0.0))
    # Stable roots (citardauq): q = -(B + sign(B) sqrt(D)), roots q / A and C / q.
    q = -(qb + np.copysign(root, qb))
    safe_q = np.where(q != 0.0, q, 1.0)
    r1 = q / dd
    r2 = np.where(q != 0.0, qc / safe_q, 0.0)
    lo = np.where(ok, np.minimum(r1, r2), np.inf)
    hi = np.where(ok, np.maximum(r1, r2), -np.inf)
    return lo, hi


def _slab(f0: np.ndarray, f1: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Parameters t with ``lo <= f0 + f1 t <= hi`` (one linear constraint per row)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (lo - f0) / f1
        tb = (hi - f0) / f1
    t0 = np.minimum(ta, tb)
    t1 = np.maximum(ta, tb)
    flat = f1 == 0.0
    inside = (f0 >= lo) & (f0 <= hi)
    t0 = np.where(flat, np.where(inside, -np.inf, np.inf), t0)
    t1 = np.where(flat, np.where(inside, np.inf, -np.inf), t1)
    return t0, t1


def segment_capsule_params(
    a: np.ndarray, b: np.ndarray, capsules: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The parameter interval of segment ``a-b`` inside each capsule.

    The point at ``t`` is ``a + t (b - a)``, ``0 <= t <= 1``.

    Args:
        a: ``(2,)`` segment start.
        b: ``(2,)`` segment end (``a == b``: the interval is ``[0, 1]`` when the point is inside).
        capsules: ``(k, 5)`` rows ``(ax, ay, bx, by, r)``.

    Returns:
        ``(lo, hi)``: ``(k,)`` arrays, clipped to ``[0, 1]``; ``lo > hi`` where the segment misses
        the capsule. ``lo == hi`` is a single point of contact.
    """
    a = np.asarray(a, dtype=np.float64).reshape(2)
    b = np.asarray(b, dtype=np.float64).reshape(2)
    caps = np.asarray(capsules, dtype=np.float64).reshape(-1, 5)
    k = len(caps)
    if k == 0:
        return np.zeros(0), np.zeros(0)
    d = b - a
    dd = float(d @ d)
    c0, c1, r = caps[:, 0:2], caps[:, 2:4], caps[:, 4]
    if dd == 0.0:
        inside = point_capsule_distance(a[None, :], caps)[0] <= r
        return np.where(inside, 0.0, 1.0), np.where(inside, 1.0, 0.0)
    lo_a, hi_a = _disc_params(a, d, dd, c0, r)
    lo_b, hi_b = _disc_params(a, d, dd, c1, r)
    # The rectangle: 0 <= u.(x - c0) <= L and |n.(x - c0)| <= r, u the unit axis, n its normal.
    axis = c1 - c0
    length = np.hypot(axis[:, 0], axis[:, 1])
    long = length > 0.0
    safe = np.where(long, length, 1.0)
    u = axis / safe[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    f = a - c0
    s0, s1 = _slab(np.einsum("ij,ij->i", f, u), u @ d, np.zeros(k), length)
    w0, w1 = _slab(np.einsum("ij,ij->i", f, n), n @ d, -r, r)
    lo_r = np.where(long, np.maximum(s0, w0), np.inf)
    hi_r = np.where(long, np.minimum(s1, w1), -np.inf)
    lo_r, hi_r = np.where(lo_r <= hi_r, lo_r, np.inf), np.where(lo_r <= hi_r, hi_r, -np.inf)
    lo = np.minimum(np.minimum(lo_a, lo_b), lo_r)
    hi = np.maximum(np.maximum(hi_a, hi_b), hi_r)
    return np.maximum(lo, 0.0), np.minimum(hi, 1.0)


def _disc_params_rows(
    p: np.ndarray, d: np.ndarray, dd: np.ndarray, c: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Row-wise parameters where the line ``p + t d`` is inside disc ``(c, r)``."""
    f = p - c
    qb = np.einsum("ij,ij->i", f, d)
    qc = np.einsum("ij,ij->i", f, f) - r * r
    disc = qb * qb - dd * qc
    ok = disc >= 0.0
    root = np.sqrt(np.where(ok, disc, 0.0))
    q = -(qb + np.copysign(root, qb))  # stable roots (citardauq)
    safe_q = np.where(q != 0.0, q, 1.0)
    r1 = q / dd
    r2 = np.where(q != 0.0, qc / safe_q, 0.0)
    lo = np.where(ok, np.minimum(r1, r2), np.inf)
    hi = np.where(ok, np.maximum(r1, r2), -np.inf)
    return lo, hi


def pair_params(a: np.ndarray, b: np.ndarray, caps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval of segment ``a[i]-b[i]`` inside capsule ``caps[i]``, for every row.

    The row-wise twin of `segment_capsule_params` (same closed forms:
    the two end discs and the rectangle between them), for many segments against many capsules.

    Args:
        a: ``(k, 2)`` segment starts.
        b: ``(k, 2)`` segment ends.
        caps: ``(k, 5)`` capsules ``(ax, ay, bx, by, r)``.

    Returns:
        ``(lo, hi)`` clipped to ``[0, 1]``; ``lo > hi`` where the segment misses the capsule. A
        zero-length segment gets ``[0, 1]`` when its point is inside.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    caps = np.asarray(caps, dtype=np.float64).reshape(-1, 5)
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    point = dd == 0.0
    safe_dd = np.where(point, 1.0, dd)
    c0, c1, r = caps[:, 0:2], caps[:, 2:4], caps[:, 4]
    lo_a, hi_a = _disc_params_rows(a, d, safe_dd, c0, r)
    lo_b, hi_b = _disc_params_rows(a, d, safe_dd, c1, r)
    axis = c1 - c0
    length = np.hypot(axis[:, 0], axis[:, 1])
    long = length > 0.0
    safe = np.where(long, length, 1.0)
    u = axis / safe[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    f = a - c0
    s0, s1 = _slab(np.einsum("ij,ij->i", f, u), np.einsum("ij,ij->i", u, d), 0.0, length)
    w0, w1 = _slab(np.einsum("ij,ij->i", f, n), np.einsum("ij,ij->i", n, d), -r, r)
    lo_r = np.where(long, np.maximum(s0, w0), np.inf)
    hi_r = np.where(long, np.minimum(s1, w1), -np.inf)
    empty = lo_r > hi_r
    lo_r = np.where(empty, np.inf, lo_r)
    hi_r = np.where(empty, -np.inf, hi_r)
    lo = np.minimum(np.minimum(lo_a, lo_b), lo_r)
    hi = np.maximum(np.maximum(hi_a, hi_b), hi_r)
    if point.any():
        # A point: inside when within r of the capsule's spine.
        t = np.einsum("ij,ij->i", a - c0, axis) / np.where(long, length * length, 1.0)
        t = np.clip(np.where(long, t, 0.0), 0.0, 1.0)
        e = a - (c0 + t[:, None] * axis)
        inside = np.einsum("ij,ij->i", e, e) <= r * r
        lo = np.where(point, np.where(inside, 0.0, 1.0), lo)
        hi = np.where(point, np.where(inside, 1.0, 0.0), hi)
    return np.maximum(lo, 0.0), np.minimum(hi, 1.0)


def point_capsule_distance(points: np.ndarray, capsules: np.ndarray) -> np.ndarray:
    """Distance from each point to each capsule's central segment.

    Args:
        points: ``(m, 2)`` points.
        capsules: ``(k, 5)`` capsules.

    Returns:
        ``(m, k)`` distances (compare with ``capsules[:, 4]``).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)[:, None, :]
    caps = np.asarray(capsules, dtype=np.float64).reshape(-1, 5)
    c0, c1 = caps[None, :, 0:2], caps[None, :, 2:4]
    d = c1 - c0
    dd = np.einsum("...i,...i->...", d, d)
    t = np.einsum("...i,...i->...", p - c0, d)
    t = np.clip(np.divide(t, dd, out=np.zeros_like(t), where=dd > 0), 0.0, 1.0)
    e = p - (c0 + t[..., None] * d)
    return np.sqrt(np.einsum("...i,...i->...", e, e))


def points_in_capsules(
    points: np.ndarray, capsules: np.ndarray, chunk: int = 1 << 20
) -> np.ndarray:
    """Whether each point lies in the union of the closed capsules.

    Args:
        points: ``(m, 2)`` points.
        capsules: ``(k, 5)`` capsules.
        chunk: Most point-capsule pairs evaluated per numpy pass.

    Returns:
        ``(m,)`` bool.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    caps = np.asarray(capsules, dtype=np.float64).reshape(-1, 5)
    out = np.zeros(len(p), dtype=bool)
    if len(caps) == 0 or len(p) == 0:
        return out
    step = max(1, chunk // len(caps))
    for s in range(0, len(p), step):
        dist = point_capsule_distance(p[s : s + step], caps)
        out[s : s + step] = np.any(dist <= caps[None, :, 4], axis=1)
    return out
