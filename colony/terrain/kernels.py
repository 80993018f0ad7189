"""Compiled forms of the one-at-a-time collision queries (`colony.terrain.collision`).

`is_free`, `contains` and the small batches of `segments_free` and `contains_points` decide one
query at a time; in plain Python the supercover walk, the orientation signs and the point
location cost a few microseconds per tile and per edge. The kernels here are that code compiled
with numba (`colony.geometry.jit.njit`): the walk of `colony.geometry.raster._walk`, the numbered
rules of `colony.terrain.collision` and its ray-parity point location, with the same
floating-point operations in the same order, so the same tiles, the same candidate edges and the
same decisions. Kernel answers: `FREE` (1; for a point: strictly inside), `BLOCKED` (0; for a
point: not inside), `UNSURE` (2).

Exactness. Orientation signs use the floating-point filter of
`colony.geometry.primitives.orient2d_scalar` (Shewchuk's stage-A bound, the same `_ERRBOUND_A`
and `_TINY`): where the filter decides, its sign is the exact sign. Where it cannot, the
determinant is evaluated exactly as a floating-point expansion if the four coordinate
differences are exact (Shewchuk's stage B, as `primitives._orient_exact_many`): points near each
other, as in the near-degenerate cases explorers produce (a point computed on an edge, a segment
along one). Only what is left (differences with rounding errors, or magnitudes near overflow or
underflow) makes a kernel stop and answer `UNSURE`; the caller then decides that query with the
pure-Python code (``collision._free_xy_py``, ``collision._contains_xy_py``), exactly. So every
answer is the exact answer. On the reference run (valley.toml, 50 explorers) the filter alone
left ~2 % of `is_free` calls unsure, the expansion none.

Duplicated candidates. An edge listed in several tiles of a segment's supercover is tested once
per tile (the tests are pure and their results only OR together), so no set is kept.

Packing. numba unboxes every array argument on every call (~0.1-0.15 us each, measured), more
than a short query's whole work, and it adjusts the reference counts of the arrays a compiled
helper is given (~45 ns a call, measured), more than a tile's work. So the tables are packed into
one buffer (`build_kernel_tables`), read through three views of it (int64, float64, int8), and
the code that reads them is written out in a few functions whose helpers take scalars only.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from colony.geometry.jit import njit
from colony.geometry.primitives import _ERRBOUND_A, _TINY
from colony.geometry.raster import _REL_TOL
from colony.terrain.grid import TileType

if TYPE_CHECKING:
    from colony.terrain.grid import GridIndex
    from colony.terrain.terrain import Terrain

__all__ = [
    "BLOCKED",
    "FREE",
    "UNSURE",
    "build_kernel_tables",
    "contains_kernel",
    "contains_many_kernel",
    "free_kernel",
    "free_many_kernel",
    "orient_filter",
    "segments_cost",
]

FREE = 1
BLOCKED = 0
UNSURE = 2

# Veltkamp's splitter for float64: splits a double into two halves of 26 significant bits.
_SPLITTER = 134217729.0
# Dekker's product is exact only if no partial product underflows; the partial products are at
# least ~2^-106 times the product, so products above this stay clear of the subnormal range.
_SPLIT_TINY = 1e-200

_FILLED = int(TileType.FILLED)
_CROSSED = int(TileType.CROSSED)
_FREE_TILE = int(TileType.FREE)

# The header of the packed buffer: where each section starts (in its view), then the lattice's
# size (see `build_kernel_tables`).
_TILE_OFFSETS, _TILE_EDGES, _RAY_OFFSETS, _RAY_EDGES, _RAY_STOP, _PRV = range(6)
_SEG, _VX, _VY, _XS, _YS, _XS_PAD, _YS_PAD, _GEOM = range(6, 14)
_TILE_TYPE, _RAY_STOP_INSIDE, _CONVEX = range(14, 17)
_NCOLS, _NROWS = 17, 18
_HEADER = 19

# What the walk's tile visits report (a non-negative value is a set of these bits).
_ANY_TILE = 1
_FREE_SEEN = 2
_TOUCHED = 4
_AT_VERTEX = 8  # `_edge` only: touched at the edge's start vertex, the vertex rule to apply
_STOP_BLOCKED = -1
_STOP_UNSURE = -2


def build_kernel_tables(terrain: Terrain, grid: GridIndex) -> np.ndarray:
    """Pack the arrays the kernels read into one read-only buffer (the terrain has vertices).

    The buffer is ``int64`` words; the kernels read it through three views of the same memory,
    as ``int64``, ``float64`` and ``int8`` (one argument to unbox instead of three). It starts
    with a header, ``_HEADER`` words: where each section starts in its view (``int64`` and
    ``float64`` sections in words, ``int8`` ones in bytes), then the lattice's ``ncols, nrows``.
    Sections (``E`` edges, ``T`` tiles), each at a word boundary:

    - int64: ``tile_offsets`` (T + 1) and ``tile_edges`` (the grid's CSR, offsets relative to
      the section); ``ray_offsets`` (T + 1) and ``ray_edges``: per tile, its edges not listed
      in the tile to its left (`GridIndex.entry_left_dup`); ``ray_stop`` (T); ``prv`` (E):
      previous vertex on the ring.
    - float64: ``seg`` (E x 8, row-major): ``ux, uy, wx, wy, xmin, xmax, ymin, ymax``; ``vx``,
      ``vy``; the lattice's ``xs``, ``ys``, ``xs_pad``, ``ys_pad``; ``geom``: ``x0, x_step, y0,
      y_step, width, height`` (`Lattice.steps` and the terrain's size).
    - int8: ``tile_type`` (T), ``ray_stop_inside`` (T), ``convex`` (E).

    Returns:
        The buffer, to pass as the kernels' last argument.
    """
    lattice = grid.lattice
    keep = ~grid.entry_left_dup
    ray_offsets = np.concatenate([[0], np.cumsum(keep, dtype=np.int64)])[grid.tile_offsets]
    ux, uy, wx, wy = grid.edge_coords
    # The bounding boxes of `collision._build_tables` (a min or max of two floats is one of
    # them, whichever way it is computed).
    lo_x, hi_x = np.minimum(ux, wx), np.maximum(ux, wx)
    lo_y, hi_y = np.minimum(uy, wy), np.maximum(uy, wy)
    x0, x_step, _, y0, y_step, _ = lattice.steps
    sections = [
        grid.tile_offsets,
        grid.tile_edges,
        ray_offsets,
        grid.tile_edges[keep],
        grid.ray_stop,
        terrain.vertex_prev,
        np.stack([ux, uy, wx, wy, lo_x, hi_x, lo_y, hi_y], axis=1),
        terrain.vertices[:, 0],
        terrain.vertices[:, 1],
        lattice.xs,
        lattice.ys,
        lattice.xs_pad,
        lattice.ys_pad,
        np.array([x0, x_step, y0, y_step, float(terrain.width), float(terrain.height)]),
        grid.tile_type,
        grid.ray_stop_inside,
        grid.vertex_convex,
    ]
    kinds = [np.int64] * 6 + [np.float64] * 8 + [np.int8] * 3
    words = [(a.size * np.dtype(k).itemsize + 7) // 8 for a, k in zip(sections, kinds, strict=True)]
    starts = np.cumsum([_HEADER, *words])
    buf = np.zeros(int(starts[-1]), dtype=np.int64)
    views = {np.int64: buf, np.float64: buf.view(np.float64), np.int8: buf.view(np.int8)}
    header = []
    for a, kind, start in zip(sections, kinds, starts[:-1].tolist(), strict=True):
        at = start * 8 if kind is np.int8 else start
        views[kind][at : at + a.size] = a.reshape(-1)
        header.append(at)
    buf[:_HEADER] = [*header, lattice.ncols, lattice.nrows]
    buf.setflags(write=False)
    return buf


@njit
def _views(buf):  # pragma: no cover - compiled
    """The buffer as ``(ints, flts, small)``: views, no copies."""
    return buf, buf.view(np.float64), buf.view(np.int8)


# ---------------------------------------------------------------------- predicates


@njit
def _two_product(a, b):  # pragma: no cover - compiled
    """``a * b == x + y`` exactly (Dekker's product with Veltkamp's split; no FMA)."""
    x = a * b
    c = _SPLITTER * a
    ahi = c - (c - a)
    alo = a - ahi
    c = _SPLITTER * b
    bhi = c - (c - b)
    blo = b - bhi
    err = ((x - ahi * bhi) - alo * bhi) - ahi * blo
    return x, alo * blo - err


@njit
def _two_sum(a, b):  # pragma: no cover - compiled
    x = a + b
    bvirt = x - a
    avirt = x - bvirt
    return x, (a - avirt) + (b - bvirt)


@njit
def _two_diff(a, b):  # pragma: no cover - compiled
    x = a - b
    bvirt = a - x
    avirt = x + bvirt
    return x, (a - avirt) + (bvirt - b)


@njit
def _orient_expansion(acx, acy, bcx, bcy, left, right):  # pragma: no cover - compiled
    """Exact sign of ``acx * bcy - acy * bcx`` (exact differences given), or `UNSURE`.

    Shewchuk's stage B, as `primitives._orient_exact_many`: two exact products and their exact
    difference as a four-term expansion, whose sign is that of its largest non-zero term. Only
    where neither the split nor the products can overflow or lose bits to underflow.
    """
    if not (
        abs(acx) <= 1e150
        and abs(acy) <= 1e150
        and abs(bcx) <= 1e150
        and abs(bcy) <= 1e150
        and (acx == 0 or bcy == 0 or abs(left) >= _SPLIT_TINY)
        and (acy == 0 or bcx == 0 or abs(right) >= _SPLIT_TINY)
    ):
        return UNSURE
    l1, l0 = _two_product(acx, bcy)
    r1, r0 = _two_product(acy, bcx)
    # Two_Two_Diff(l1, l0, r1, r0) -> x3, x2, x1, x0 (increasing magnitude).
    i, x0 = _two_diff(l0, r0)
    j, t0 = _two_sum(l1, i)
    i, x1 = _two_diff(t0, r1)
    x3, x2 = _two_sum(j, i)
    lead = x3 if x3 != 0 else (x2 if x2 != 0 else (x1 if x1 != 0 else x0))
    return 1 if lead > 0 else (-1 if lead < 0 else 0)


@njit
def orient_filter(ax, ay, bx, by, cx, cy):  # pragma: no cover - compiled
    """`orient2d_scalar` without its rational branch: ``1``, ``-1``, ``0``, or `UNSURE`.

    The same floating-point filter as `orient2d_scalar`. Where that one would go on to
    `fractions.Fraction`, `_orient_slow` evaluates the determinant exactly as a floating-point
    expansion when it can; only the rest answers `UNSURE`. Every other answer is the exact
    sign. (Small, so that the compiler inlines it; the rare slow part is a separate call.)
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
    return _orient_slow(ax, ay, bx, by, cx, cy)


@njit
def _orient_slow(ax, ay, bx, by, cx, cy):  # pragma: no cover - compiled
    """The sign `orient_filter` could not decide: exact when the four coordinate differences
    are exact (their rounding errors are zero: nearby points, the usual near-degenerate case),
    as `primitives._orient_exact_many` does, else `UNSURE`."""
    acx, t0 = _two_diff(ax, cx)
    acy, t1 = _two_diff(ay, cy)
    bcx, t2 = _two_diff(bx, cx)
    bcy, t3 = _two_diff(by, cy)
    if t0 != 0 or t1 != 0 or t2 != 0 or t3 != 0:
        return UNSURE
    return _orient_expansion(acx, acy, bcx, bcy, acx * bcy, acy * bcx)


@njit
def _touches_box(ax, ay, bx, by, x0, y0, x1, y1):  # pragma: no cover - compiled
    """`raster._touches_box_scalar` as 1 / 0, or `UNSURE` when the signs cannot tell."""
    if min(ax, bx) > x1 or max(ax, bx) < x0 or min(ay, by) > y1 or max(ay, by) < y0:
        return 0
    pos = neg = zero = unsure = 0
    for cx, cy in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
        s = orient_filter(ax, ay, bx, by, cx, cy)
        if s == 1:
            pos += 1
        elif s == -1:
            neg += 1
        elif s == 0:
            zero += 1
        else:
            unsure += 1
    # Disjoint iff all four corners lie strictly on one side: a zero or two opposite signs
    # settle it whatever the unsure signs are.
    if zero or (pos and neg):
        return 1
    return 0 if unsure == 0 else UNSURE


@njit
def _index(v, b0, step, n, flts, padded):  # pragma: no cover - compiled
    """`raster._index`: the half-open cell of v, -1 below the borders, n at or above the last.

    ``padded`` is where the padded borders (`Lattice.xs_pad` or ``ys_pad``) start in ``flts``.
    """
    q = (v - b0) / step
    if q < -1:
        i = -1
    elif q > n:
        i = n
    else:
        i = math.floor(q)
    if v < flts[padded + i + 1]:
        i -= 1
    if v >= flts[padded + i + 2]:
        i += 1
    return i


# ---------------------------------------------------------------------- points


@njit
def _contains(px, py, ints, flts, small):  # pragma: no cover - compiled
    """`collision.contains` for one point: 1 strictly inside, 0 not, or `UNSURE`."""
    geom = ints[_GEOM]
    if not (0.0 <= px <= flts[geom + 4] and 0.0 <= py <= flts[geom + 5]):
        return 0
    ncols, nrows = ints[_NCOLS], ints[_NROWS]
    col = _index(px, flts[geom], flts[geom + 1], ncols, flts, ints[_XS_PAD])
    row = _index(py, flts[geom + 2], flts[geom + 3], nrows, flts, ints[_YS_PAD])
    col = 0 if col < 0 else (ncols - 1 if col >= ncols else col)
    row = 0 if row < 0 else (nrows - 1 if row >= nrows else row)
    tile = row * ncols + col
    kind = small[ints[_TILE_TYPE] + tile]
    if kind != _CROSSED:
        return 1 if kind == _FILLED else 0
    sg = ints[_SEG]
    parity = small[ints[_RAY_STOP_INSIDE] + tile] != 0
    # The point's own tile: every edge, and a point on one of them is on the boundary.
    offsets, edges = ints[_TILE_OFFSETS], ints[_TILE_EDGES]
    for k in range(ints[offsets + tile], ints[offsets + tile + 1]):
        r = sg + 8 * ints[edges + k]
        ux, uy, wx, wy = flts[r], flts[r + 1], flts[r + 2], flts[r + 3]
        side = orient_filter(ux, uy, wx, wy, px, py)
        if side == UNSURE:
            return UNSURE
        if side == 0:
            if flts[r + 4] <= px <= flts[r + 5] and flts[r + 6] <= py <= flts[r + 7]:
                return 0  # on the boundary
            continue
        w_above = wy > py
        if (uy > py) != w_above and (side > 0) == w_above:
            parity = not parity
    # The rest of the ray: each edge once; one that does not straddle the ray's line cannot
    # cross it (the half-open rule), whatever its orientation sign.
    offsets, edges = ints[_RAY_OFFSETS], ints[_RAY_EDGES]
    for j in range(tile + 1, tile + ints[ints[_RAY_STOP] + tile] - col):
        for k in range(ints[offsets + j], ints[offsets + j + 1]):
            r = sg + 8 * ints[edges + k]
            uy, wy = flts[r + 1], flts[r + 3]
            w_above = wy > py
            if (uy > py) == w_above:
                continue
            side = orient_filter(flts[r], uy, flts[r + 2], wy, px, py)
            if side == UNSURE:
                return UNSURE
            if side != 0 and (side > 0) == w_above:
                parity = not parity
    return 1 if parity else 0


@njit
def contains_kernel(px, py, buf):  # pragma: no cover - compiled
    """Whether ``(px, py)`` lies strictly inside an obstacle: 1, 0, or `UNSURE`.

    `collision.contains` for a terrain with vertices, the rectangle test included (NaN gives 0,
    as there).
    """
    ints, flts, small = _views(buf)
    return _contains(px, py, ints, flts, small)


@njit
def contains_many_kernel(points, buf):  # pragma: no cover - compiled
    """`contains_kernel` of each row of a ``(k, 2)`` float64 array, as an int8 array."""
    ints, flts, small = _views(buf)
    k = points.shape[0]
    out = np.empty(k, dtype=np.int8)
    for i in range(k):
        out[i] = _contains(points[i, 0], points[i, 1], ints, flts, small)
    return out


# ---------------------------------------------------------------------- segments


@njit
def _edge(  # pragma: no cover - compiled
    ax, ay, bx, by, xlo, xhi, ylo, yhi, ux, uy, wx, wy, exlo, exhi, eylo, eyhi
):
    """Rules 2 and 3 for one candidate edge u-w with box ``exlo..eyhi`` (the segment a-b has
    box ``xlo..yhi``), as ``(code, o_a, o_b)``.

    ``code`` is 0 (no contact), `_TOUCHED`, `_AT_VERTEX` (touched, and u lies on the segment:
    the vertex rule is left to the caller, which has the neighbours), or a stop code. Scalars
    only, so that calls in the walk's loop pass no arrays.
    """
    if exlo > xhi or exhi < xlo or eylo > yhi or eyhi < ylo:
        return 0, 0, 0  # bounding boxes apart: no contact
    o_u = orient_filter(ax, ay, bx, by, ux, uy)
    o_w = orient_filter(ax, ay, bx, by, wx, wy)
    if o_u == UNSURE or o_w == UNSURE:
        return _STOP_UNSURE, 0, 0
    if o_u == o_w and o_u != 0:
        return 0, 0, 0  # both ends strictly on one side
    o_a = orient_filter(ux, uy, wx, wy, ax, ay)
    o_b = orient_filter(ux, uy, wx, wy, bx, by)
    if o_a == UNSURE or o_b == UNSURE:
        return _STOP_UNSURE, 0, 0
    if o_u == -o_w and o_u != 0 and o_a == -o_b and o_a != 0:
        return _STOP_BLOCKED, 0, 0  # proper crossing
    code = 0
    # An end point strictly inside the edge: collinear with it, in its box, not an end of it.
    if (
        o_a == 0
        and not ((ax == ux and ay == uy) or (ax == wx and ay == wy))
        and exlo <= ax <= exhi
        and eylo <= ay <= eyhi
    ):
        if o_b > 0:
            return _STOP_BLOCKED, 0, 0  # starts on the edge and goes into the obstacle
        code = _TOUCHED
    if (
        o_b == 0
        and not ((bx == ux and by == uy) or (bx == wx and by == wy))
        and exlo <= bx <= exhi
        and eylo <= by <= eyhi
    ):
        if o_a > 0:
            return _STOP_BLOCKED, 0, 0
        code = _TOUCHED
    if o_u == 0 and xlo <= ux <= xhi and ylo <= uy <= yhi:
        code = _AT_VERTEX
    return code, o_a, o_b


@njit
def _through_vertex(ax, ay, bx, by, ux, uy, px, py, convex, o_a, o_b):  # pragma: no cover
    """Rule 3 at vertex u (on the segment; p the vertex before it, o_a and o_b the sides of a
    and b of its outgoing edge): `_STOP_BLOCKED` if the segment, forwards or backwards from
    u, points strictly into the obstacle's angle there, else 0 (or `_STOP_UNSURE`)."""
    for tx, ty, o_t in ((bx, by, o_b), (ax, ay, o_a)):
        if tx == ux and ty == uy:
            continue
        left_out = o_t > 0  # orient(u, next, target), next being w
        s = orient_filter(px, py, ux, uy, tx, ty)
        if s == UNSURE:
            return _STOP_UNSURE
        left_in = s > 0
        if (left_out and left_in) if convex else (left_out or left_in):
            return _STOP_BLOCKED
    return 0


@njit
def _walk_segment(sax, say, sbx, sby, ints, flts, small):  # pragma: no cover - compiled
    """Rules 1-3 over the supercover of the segment a-b, walked as `raster._walk` walks it.

    Returns the OR of `_ANY_TILE`, `_FREE_SEEN` and `_TOUCHED` over the tiles, or the first
    stop code. The walk's arithmetic is `_walk`'s, line for line, so the tiles are the same;
    each tile is handled where the walk finds it (the tiles' order does not matter: every
    rule is a test of one tile or one edge). The rules get the segment as given, the walk its
    left-to-right form. Everything that reads the tables is written out here rather than in
    helpers: a helper taking the arrays costs ~45 ns a call (their reference counts), more
    than a tile's work.
    """
    xlo, xhi = (sax, sbx) if sax <= sbx else (sbx, sax)
    ylo_s, yhi_s = (say, sby) if say <= sby else (sby, say)
    if sax > sbx:  # walk from the left end
        ax, ay, bx, by = sbx, sby, sax, say
    else:
        ax, ay, bx, by = sax, say, sbx, sby
    xs, ys, xp, yp, geom = ints[_XS], ints[_YS], ints[_XS_PAD], ints[_YS_PAD], ints[_GEOM]
    gx, xstep, gy, ystep = flts[geom], flts[geom + 1], flts[geom + 2], flts[geom + 3]
    ncols, nrows = ints[_NCOLS], ints[_NROWS]
    tile_type, offsets, edges = ints[_TILE_TYPE], ints[_TILE_OFFSETS], ints[_TILE_EDGES]
    sg = ints[_SEG]
    first = _index(ax, gx, xstep, ncols, flts, xp)
    if ax == flts[xp + first + 1]:
        first -= 1
    first = first if first > 0 else 0
    last = _index(bx, gx, xstep, ncols, flts, xp)
    last = last if last < ncols else ncols - 1
    one_row = -1
    if last > first and flts[xs] <= ax and bx <= flts[xs + ncols]:
        # Several columns, the segment inside the lattice: if its bounding box spans one row,
        # it touches every tile of that row between its end columns (see _walk).
        ylo, yhi = (ay, by) if ay <= by else (by, ay)
        if flts[ys] <= ylo and yhi <= flts[ys + nrows]:
            row = _index(yhi, gy, ystep, nrows, flts, yp)
            row = row if row < nrows else nrows - 1
            if ylo > flts[yp + row + 1] or (ylo == flts[yp + row + 1] and row == 0):
                one_row = row
    dx, dy = bx - ax, by - ay
    tol_seg = _REL_TOL * (abs(ay) + abs(by))
    flags = 0
    for col in range(first, last + 1):
        x0, x1 = flts[xs + col], flts[xs + col + 1]
        if one_row >= 0:
            low = high = one_row
            tol = ylo = yhi = 0.0
        else:
            xl = x0 if x0 > ax else ax
            xr = x1 if x1 < bx else bx
            if dx == 0.0:
                yl, yr, tol = ay, by, 0.0
            else:
                exact_l = xl == ax or xl == bx
                exact_r = xr == ax or xr == bx
                if exact_l:
                    yl = ay if xl == ax else by
                else:
                    yl = ay + ((xl - ax) / dx) * dy
                if exact_r:
                    yr = by if xr == bx else ay
                else:
                    yr = ay + ((xr - ax) / dx) * dy
                tol = 0.0 if (exact_l and exact_r) else tol_seg
            ylo, yhi = (yl, yr) if yl <= yr else (yr, yl)
            # low = max(cell_index_low(ylo - tol), 0)
            v = ylo - tol
            low = _index(v, gy, ystep, nrows, flts, yp)
            if v == flts[yp + low + 1]:
                low -= 1
            low = low if low > 0 else 0
            # high = min(cell_index(yhi + tol), nrows - 1)
            high = _index(yhi + tol, gy, ystep, nrows, flts, yp)
            high = high if high < nrows else nrows - 1
        for row in range(low, high + 1):
            y0, y1 = flts[ys + row], flts[ys + row + 1]
            # Certain when tol is 0 or the row meets [ylo + tol, yhi - tol], else decided
            # exactly (the walk's test; with tol == 0 it repeats what low and high say).
            if tol != 0.0 and not (y0 <= yhi - tol and y1 >= ylo + tol):
                touch = _touches_box(ax, ay, bx, by, x0, y0, x1, y1)
                if touch == UNSURE:
                    return _STOP_UNSURE
                if touch == 0:
                    continue
            # The tile: rule 1, then rules 2 and 3 on its edges.
            tile = row * ncols + col
            kind = small[tile_type + tile]
            if kind == _FILLED:
                return _STOP_BLOCKED
            flags |= _ANY_TILE
            if kind == _FREE_TILE:
                flags |= _FREE_SEEN
                continue
            for k in range(ints[offsets + tile], ints[offsets + tile + 1]):
                e = ints[edges + k]
                r = sg + 8 * e
                ux, uy = flts[r], flts[r + 1]
                code, o_a, o_b = _edge(
                    sax,
                    say,
                    sbx,
                    sby,
                    xlo,
                    xhi,
                    ylo_s,
                    yhi_s,
                    ux,
                    uy,
                    flts[r + 2],
                    flts[r + 3],
                    flts[r + 4],
                    flts[r + 5],
                    flts[r + 6],
                    flts[r + 7],
                )
                if code == _AT_VERTEX:
                    p = ints[ints[_PRV] + e]
                    convex = small[ints[_CONVEX] + e] != 0
                    px, py = flts[ints[_VX] + p], flts[ints[_VY] + p]
                    code = _through_vertex(sax, say, sbx, sby, ux, uy, px, py, convex, o_a, o_b)
                    if code == 0:
                        code = _TOUCHED
                if code < 0:
                    return code
                flags |= code
    return flags


@njit
def _free(ax, ay, bx, by, ints, flts, small):  # pragma: no cover - compiled
    """`free_kernel` on the views: the point case, rules 1-3 (the walk), then rule 4."""
    # Huge or non-finite coordinates: the Python code's (slow or raising) behaviour is its own.
    # Below this bound every difference and error term of the walk is finite.
    if not math.isfinite(abs(ax) + abs(ay) + abs(bx) + abs(by)):
        return UNSURE
    if ax == bx and ay == by:
        c = _contains(ax, ay, ints, flts, small)
        return UNSURE if c == UNSURE else 1 - c
    flags = _walk_segment(ax, ay, bx, by, ints, flts, small)
    if flags == _STOP_BLOCKED:
        return BLOCKED
    if flags == _STOP_UNSURE:
        return UNSURE
    # Rule 4: no contact with any edge: wholly inside one obstacle or wholly outside.
    if flags & (_TOUCHED | _FREE_SEEN) or not flags & _ANY_TILE:
        return FREE
    c = _contains(ax, ay, ints, flts, small)  # 0 outside the rectangle, as in _free_xy_py
    return UNSURE if c == UNSURE else 1 - c


@njit
def free_kernel(ax, ay, bx, by, buf):  # pragma: no cover - compiled
    """Whether the segment a-b is free: `FREE`, `BLOCKED`, or `UNSURE`.

    `collision._free_xy_py` (the module docstring's rules) for a terrain with vertices.
    `UNSURE` also for non-finite or huge coordinates.
    """
    ints, flts, small = _views(buf)
    return _free(ax, ay, bx, by, ints, flts, small)


@njit
def free_many_kernel(seg, buf):  # pragma: no cover - compiled
    """`free_kernel` of each row ``(ax, ay, bx, by)`` of a ``(k, 4)`` float64 array (int8).

    A row whose ``ax + ay + bx + by`` is not finite gets 3: `collision.segments_free` leaves
    those batches to its vectorised code, as it always did.
    """
    ints, flts, small = _views(buf)
    k = seg.shape[0]
    out = np.empty(k, dtype=np.int8)
    for i in range(k):
        ax, ay, bx, by = seg[i, 0], seg[i, 1], seg[i, 2], seg[i, 3]
        if not math.isfinite(ax + ay + bx + by):
            out[i] = 3
        else:
            out[i] = _free(ax, ay, bx, by, ints, flts, small)
    return out


@njit
def segments_cost(seg, start, inv_w, inv_h):  # pragma: no cover - compiled
    """``start`` plus the tiles a batch of segments walks, estimated as ``|dx| * inv_w +
    |dy| * inv_h`` each, summed in order (NaN if a coordinate is NaN).

    Only a cost estimate: `collision.segments_free` picks its path by it.
    """
    cost = start
    for i in range(seg.shape[0]):
        cost += abs(seg[i, 2] - seg[i, 0]) * inv_w + abs(seg[i, 3] - seg[i, 1]) * inv_h
    return cost
