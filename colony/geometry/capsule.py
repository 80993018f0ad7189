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

import math

import numpy as np

from colony.geometry.jit import njit

__all__ = [
    "capsule_row",
    "cover_pairs",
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
    # A tiny f1 overflows to +-inf: the limit, what the rest expects (as for f1 == 0 below).
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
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


@njit
def _disc(ax, ay, dx, dy, dd, cx, cy, r):  # pragma: no cover - compiled
    """Parameters where the line ``a + t d`` is inside disc ``(c, r)``: (inf, -inf) if none."""
    fx, fy = ax - cx, ay - cy
    qb = fx * dx + fy * dy
    qc = (fx * fx + fy * fy) - r * r
    disc = qb * qb - dd * qc
    if not disc >= 0.0:
        return math.inf, -math.inf
    root = math.sqrt(disc)
    q = -(qb + math.copysign(root, qb))  # stable roots (citardauq)
    r1 = q / dd
    r2 = qc / q if q != 0.0 else 0.0
    return min(r1, r2), max(r1, r2)


@njit
def _slab1(f0, f1, lo, hi):  # pragma: no cover - compiled
    """Parameters t with ``lo <= f0 + f1 t <= hi``."""
    if f1 == 0.0:
        if f0 >= lo and f0 <= hi:
            return -math.inf, math.inf
        return math.inf, -math.inf
    ta = (lo - f0) / f1
    tb = (hi - f0) / f1
    return min(ta, tb), max(ta, tb)


@njit
def _pair(ax, ay, bx, by, c0x, c0y, c1x, c1y, r):  # pragma: no cover - compiled
    """`pair_params` of one segment and one capsule (the same closed forms, in scalars)."""
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    axx, axy = c1x - c0x, c1y - c0y
    length = math.hypot(axx, axy)
    if dd == 0.0:
        # A point: inside when within r of the capsule's spine.
        t = 0.0
        if length > 0.0:
            t = ((ax - c0x) * axx + (ay - c0y) * axy) / (length * length)
            t = min(max(t, 0.0), 1.0)
        ex, ey = ax - (c0x + t * axx), ay - (c0y + t * axy)
        if ex * ex + ey * ey <= r * r:
            return 0.0, 1.0
        return 1.0, 0.0
    lo_a, hi_a = _disc(ax, ay, dx, dy, dd, c0x, c0y, r)
    lo_b, hi_b = _disc(ax, ay, dx, dy, dd, c1x, c1y, r)
    lo_r, hi_r = math.inf, -math.inf
    if length > 0.0:
        ux, uy = axx / length, axy / length
        nx, ny = -uy, ux
        fx, fy = ax - c0x, ay - c0y
        s0, s1 = _slab1(fx * ux + fy * uy, ux * dx + uy * dy, 0.0, length)
        w0, w1 = _slab1(fx * nx + fy * ny, nx * dx + ny * dy, -r, r)
        lo_r, hi_r = max(s0, w0), min(s1, w1)
        if lo_r > hi_r:
            lo_r, hi_r = math.inf, -math.inf
    lo = min(min(lo_a, lo_b), lo_r)
    hi = max(max(hi_a, hi_b), hi_r)
    return max(lo, 0.0), min(hi, 1.0)


@njit
def _pair_rows(a, b, caps):  # pragma: no cover - compiled
    k = a.shape[0]
    lo = np.empty(k)
    hi = np.empty(k)
    for i in range(k):
        lo[i], hi[i] = _pair(
            a[i, 0],
            a[i, 1],
            b[i, 0],
            b[i, 1],
            caps[i, 0],
            caps[i, 1],
            caps[i, 2],
            caps[i, 3],
            caps[i, 4],
        )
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
    a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 2)
    caps = np.ascontiguousarray(caps, dtype=np.float64).reshape(-1, 5)
    return _pair_rows(a, b, caps)


@njit
def _cover_pairs(seg, caps, si, ci, prior_off, prior_lo, prior_hi, tol):  # pragma: no cover
    k = seg.shape[0]
    n = si.shape[0]
    # Group the pairs by segment (a counting sort), keeping only real overlaps.
    lo_p = np.empty(n)
    hi_p = np.empty(n)
    count = np.zeros(k + 1, dtype=np.int64)
    for j in range(n):
        s, c = si[j], ci[j]
        lo, hi = _pair(
            seg[s, 0],
            seg[s, 1],
            seg[s, 2],
            seg[s, 3],
            caps[c, 0],
            caps[c, 1],
            caps[c, 2],
            caps[c, 3],
            caps[c, 4],
        )
        lo_p[j], hi_p[j] = lo, hi
        if hi > lo:  # a tangent (one point) counts as none (paper)
            count[s + 1] += 1
    touched = np.zeros(k, dtype=np.bool_)
    for s in range(k):
        if count[s + 1] > 0:
            touched[s] = True
            count[s + 1] += prior_off[s + 1] - prior_off[s]
    for s in range(k):
        count[s + 1] += count[s]
    total = count[k]
    buf_lo = np.empty(total)
    buf_hi = np.empty(total)
    fill = count[:k].copy()
    for j in range(n):
        if hi_p[j] > lo_p[j]:
            s = si[j]
            buf_lo[fill[s]] = lo_p[j]
            buf_hi[fill[s]] = hi_p[j]
            fill[s] += 1
    for s in range(k):
        if touched[s]:
            for q in range(prior_off[s], prior_off[s + 1]):
                buf_lo[fill[s]] = prior_lo[q]
                buf_hi[fill[s]] = prior_hi[q]
                fill[s] += 1
    # Per segment: sort by (lo, hi) and join runs whose gaps are at most tol (`normalize`).
    out_lo = np.empty(total)
    out_hi = np.empty(total)
    out_off = np.zeros(k + 1, dtype=np.int64)
    covered = np.zeros(k, dtype=np.bool_)
    m = 0
    for s in range(k):
        a0, a1 = count[s], count[s + 1]
        if a1 > a0:
            # Insertion sort by (lo, hi) in place: a segment meets a handful of capsules.
            for q in range(a0 + 1, a1):
                lo, hi = buf_lo[q], buf_hi[q]
                w = q - 1
                while w >= a0 and (buf_lo[w] > lo or (buf_lo[w] == lo and buf_hi[w] > hi)):
                    buf_lo[w + 1], buf_hi[w + 1] = buf_lo[w], buf_hi[w]
                    w -= 1
                buf_lo[w + 1], buf_hi[w + 1] = lo, hi
            cur_lo = buf_lo[a0]
            reach = buf_hi[a0]
            for q in range(a0 + 1, a1):
                lo = buf_lo[q]
                hi = buf_hi[q]
                if lo > reach + tol:
                    out_lo[m], out_hi[m] = cur_lo, reach
                    m += 1
                    cur_lo, reach = lo, hi
                elif hi > reach:
                    reach = hi
            out_lo[m], out_hi[m] = cur_lo, reach
            m += 1
            for q in range(out_off[s], m):
                if out_lo[q] <= tol and out_hi[q] >= 1.0 - tol:
                    covered[s] = True
        out_off[s + 1] = m
    return touched, covered, out_off, out_lo[:m], out_hi[:m]


def cover_pairs(
    seg: np.ndarray,
    caps: np.ndarray,
    si: np.ndarray,
    ci: np.ndarray,
    prior_off: np.ndarray,
    prior_lo: np.ndarray,
    prior_hi: np.ndarray,
    tol: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Test (b)'s sweep for many segments: each one's stretches inside the given capsules.

    For the pairs ``(seg[si[j]], caps[ci[j]])`` the parameter interval inside the capsule
    (`pair_params`) is found; per segment that meets some capsule in more than a point
    (*touched*), the intervals and its prior stretches are joined into a canonical set (runs with
    gaps at most ``tol`` are one, as `colony.geometry.intervals.normalize`).

    Args:
        seg: ``(k, 4)`` segments.
        caps: ``(m, 5)`` capsules.
        si: Segment row of each pair.
        ci: Capsule row of each pair (repeats are harmless).
        prior_off: ``(k + 1,)`` offsets of each segment's prior stretches in the two arrays below.
        prior_lo: Prior stretch starts.
        prior_hi: Prior stretch ends.
        tol: Joining tolerance.

    Returns:
        ``(touched, covered, off, lo, hi)``: ``(k,)`` bool each, and the new stretches of the
        touched segments as offsets ``(k + 1,)`` into ``lo``/``hi`` (untouched segments have none
        listed: their prior stands). ``covered``: one stretch spans ``[tol, 1 - tol]``.
    """
    return _cover_pairs(
        np.ascontiguousarray(seg, dtype=np.float64),
        np.ascontiguousarray(caps, dtype=np.float64),
        np.ascontiguousarray(si, dtype=np.int64),
        np.ascontiguousarray(ci, dtype=np.int64),
        np.ascontiguousarray(prior_off, dtype=np.int64),
        np.ascontiguousarray(prior_lo, dtype=np.float64),
        np.ascontiguousarray(prior_hi, dtype=np.float64),
        float(tol),
    )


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
