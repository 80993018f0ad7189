"""Where the colony's nest goes when the scenario names no point: `find_nest`.

The nest is the first point, in order of distance from the terrain's centre, of a square lattice
of spacing ``c / 2`` centred there (ties by lattice column ``i``, then row ``j``) that lies inside
``[c, W - c] x [c, H - c]``, outside every obstacle, and whose closed disc of radius ``c`` meets
no edge; when no lattice point has that clearance, ``c`` is halved (7 tries in all).

The lattice is walked lazily, ring after ring of growing radius, instead of being laid over the
whole terrain (a 1e6 x 1e6 terrain asked for 1e10 points): the walk ends at the first point with
clearance, so its cost is set by the lattice points it must reject, and only points within the
clearance of an obstacle are rejected. Points farther than ``r + c`` from every obstacle's
smallest enclosing circle ``(centre, r)`` have the clearance without a query; when the centre
lies inside an obstacle, the rings closer than its distance to that obstacle's boundary plus
``c`` are skipped (all of their points are inside or too close). Same points, same order, same
predicate as the lattice over the whole terrain: the nest is the same, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from scipy.spatial import cKDTree

from colony.terrain import Terrain

__all__ = ["find_nest"]

_TRIES = 7
_BATCH = 1 << 16  # lattice points per ring batch, at most about this many (a few MB)
_SLACK = 1e-9  # relative safety margin of the shortcuts (they must never change an answer)


def find_nest(terrain: Terrain, clearance: float) -> tuple[float, float] | None:
    """The free point nearest the centre whose disc of radius ``clearance`` meets no edge.

    See the module docstring for the lattice, its order and the halving. Deterministic.

    Returns:
        The point, or None when no lattice point has even 1/64 of the clearance.
    """
    c = float(clearance)
    for _ in range(_TRIES):
        found = _search(terrain, c)
        if found is not None:
            return found
        c /= 2
    return None


def _isqrt(values: np.ndarray) -> np.ndarray:
    """Exact floor(sqrt(v)) of non-negative int64 values."""
    r = np.floor(np.sqrt(values.astype(np.float64))).astype(np.int64)
    r -= r * r > values
    r += (r + 1) * (r + 1) <= values
    return r


def _ring(lo: int, hi: int, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Lattice points ``|i| <= nx, |j| <= ny`` with ``lo <= i^2 + j^2 < hi``, in search order."""
    imax = min(nx, math.isqrt(hi - 1))
    i = np.arange(-imax, imax + 1, dtype=np.int64)
    top = np.minimum(_isqrt(hi - 1 - i * i), ny)
    need = lo - i * i  # |j| must reach sqrt(need)
    bottom = np.where(need <= 0, 0, _isqrt(np.maximum(need - 1, 0)) + 1)
    count = np.maximum(top - bottom + 1, 0)
    ii = np.repeat(i, count)
    starts = np.cumsum(count) - count
    jj = np.repeat(bottom, count) + np.arange(int(count.sum())) - np.repeat(starts, count)
    neg = jj > 0
    ii = np.concatenate([ii, ii[neg]])
    jj = np.concatenate([jj, -jj[neg]])
    order = np.lexsort((jj, ii, ii * ii + jj * jj))
    return ii[order], jj[order]


def _search(terrain: Terrain, c: float) -> tuple[float, float] | None:
    """The first lattice point of spacing ``c / 2`` with clearance ``c``, or None."""
    width, height = terrain.width, terrain.height
    cx, cy = width / 2, height / 2
    step = c / 2
    nx, ny = int(width / 2 // step), int(height / 2 // step)
    circles = terrain.enclosing_circles
    tree = cKDTree(circles[:, :2]) if len(circles) else None
    reach = (float(circles[:, 2].max()) + c) * (1 + _SLACK) + _SLACK if len(circles) else 0.0

    def near(p: tuple[float, float]) -> bool:
        """Whether p is within r + c (and a hair) of some obstacle's enclosing circle."""
        hits = tree.query_ball_point(p, reach) if tree is not None else []
        if not hits:
            return False
        d = np.hypot(circles[hits, 0] - p[0], circles[hits, 1] - p[1])
        margin = _SLACK * (abs(p[0]) + abs(p[1]) + circles[hits, 2] + c + 1.0)
        return bool((d <= circles[hits, 2] + c + margin).any())

    lo = _skip(terrain, c, step)
    last = nx * nx + ny * ny  # the farthest lattice point
    span = 64
    while lo <= last:
        # At least one ring of width 1 per batch; about _BATCH points (a few MB) at most.
        hi = lo + max(span, 2 * math.isqrt(lo) + 1)
        i, j = _ring(lo, hi, nx, ny)
        lo = hi
        if len(i) < _BATCH // 4:
            span *= 2
        elif len(i) > _BATCH:
            span = max(64, span // 2)
        x = cx + i.astype(np.float64) * step
        y = cy + j.astype(np.float64) * step
        inside = (c <= x) & (x <= width - c) & (c <= y) & (y <= height - c)
        x, y = x[inside], y[inside]
        if tree is None:
            maybe = np.zeros(len(x), dtype=bool)
        else:
            nearest, _ = tree.query(np.stack([x, y], axis=1), k=1, distance_upper_bound=reach)
            maybe = np.isfinite(nearest)
        for k in range(len(x)):
            p = (float(x[k]), float(y[k]))
            if not (maybe[k] and near(p)):
                return p  # farther than r + c from every obstacle: clear without a query
            if not terrain.contains(p) and terrain.edges_in_circle(p, c).size == 0:
                return p
    return None


def _skip(terrain: Terrain, c: float, step: float) -> int:
    """Squared lattice radius below which every point is inside or too close to the obstacle
    holding the centre (0 when the centre is free).

    A point q with the clearance lies outside that obstacle P, and the segment from the centre
    to q crosses P's boundary, so ``|q - centre| > dist(centre, boundary) + c``.
    """
    cx, cy = terrain.width / 2, terrain.height / 2
    if not terrain.contains((cx, cy)):
        return 0
    centre = shapely.points(cx, cy)
    depth = min(
        (
            float(shapely.distance(poly.exterior, centre))
            for poly in terrain.obstacles
            if shapely.contains(poly, centre)
        ),
        default=0.0,
    )
    radius = (depth + c) / step * (1 - _SLACK) - 1.0
    return max(0, math.floor(radius)) ** 2
