"""Rasterising segments onto a uniform lattice of closed tiles (the paper's "supercover").

A lattice is given by its column borders ``xs`` (``ncols + 1`` increasing floats, uniformly spaced
up to rounding) and row borders ``ys``. Tile ``(col, row)`` is the *closed* box
``[xs[col], xs[col + 1]] x [ys[row], ys[row + 1]]``; a segment *touches* a tile when they share a
point, its border or a corner included. The supercover of a segment is the set of tiles it
touches: this is what collision detection needs, since an edge that only grazes a tile's corner
must still be found from that tile.

Exactness. The borders are the canonical float values; "touches" is decided against them exactly:

- which column or row a coordinate falls in uses the paper's ``floor(x / tile_w)`` and then one
  correction against the border array, so that the answer never disagrees with the borders by
  rounding;
- where a segment crosses a column border its y is computed in floating point, and a tile is
  taken without further ado only when that y is clear of the row borders by more than the
  rounding error; the few tiles within the rounding error are settled by the exact
  segment-box test `segment_touches_box` (orientation signs of the box corners).

So the result is exactly the set of closed tiles the segment meets, for any float end points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from colony.geometry.csr import expand_ranges
from colony.geometry.primitives import orient2d, orient2d_scalar

__all__ = [
    "Lattice",
    "box_cells_scalar",
    "cell_index",
    "cell_index_low",
    "cell_index_low_scalar",
    "cell_index_scalar",
    "point_cell_scalar",
    "segment_touches_box",
    "supercover",
    "supercover_cells",
    "supercover_many",
    "supercover_tiles",
]

# Relative size of the rounding error of y = ay + ((x - ax) / dx) * dy, with a wide margin: the
# three roundings contribute at most a few units in the last place of max(|ay|, |by|).
_REL_TOL = 64.0 * 2.0**-53


@dataclass(frozen=True, eq=False)
class Lattice:
    """Column and row borders of a uniform grid of closed tiles.

    Attributes:
        xs: ``(ncols + 1,)`` increasing column borders.
        ys: ``(nrows + 1,)`` increasing row borders.
    """

    xs: np.ndarray
    ys: np.ndarray
    xs_pad: np.ndarray = field(init=False, repr=False)
    ys_pad: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        xs = np.ascontiguousarray(self.xs, dtype=np.float64)
        ys = np.ascontiguousarray(self.ys, dtype=np.float64)
        if xs.ndim != 1 or ys.ndim != 1 or len(xs) < 2 or len(ys) < 2:
            raise ValueError("a lattice needs at least two borders on each axis")
        if not (np.all(np.diff(xs) > 0) and np.all(np.diff(ys) > 0)):
            raise ValueError("lattice borders must increase")
        object.__setattr__(self, "xs", xs)
        object.__setattr__(self, "ys", ys)
        # Borders with -inf / +inf sentinels, so that cell_index may look one cell beyond either
        # end without a bounds check.
        object.__setattr__(self, "xs_pad", np.concatenate([[-np.inf], xs, [np.inf]]))
        object.__setattr__(self, "ys_pad", np.concatenate([[-np.inf], ys, [np.inf]]))

    @classmethod
    def uniform(cls, width: float, height: float, ncols: int, nrows: int) -> Lattice:
        """The lattice of ``ncols x nrows`` equal tiles covering ``[0, width] x [0, height]``.

        Borders are ``i * (width / ncols)``, with the last one set to ``width`` exactly so that
        the terrain's far border lies on the lattice.
        """
        xs = np.arange(ncols + 1, dtype=np.float64) * (width / ncols)
        ys = np.arange(nrows + 1, dtype=np.float64) * (height / nrows)
        xs[-1] = width
        ys[-1] = height
        return cls(xs, ys)

    @cached_property
    def lists(self) -> tuple[list[float], list[float], list[float], list[float]]:
        """``(xs, ys, xs_pad, ys_pad)`` as Python lists, for the scalar walk (no numpy scalars)."""
        return self.xs.tolist(), self.ys.tolist(), self.xs_pad.tolist(), self.ys_pad.tolist()

    @cached_property
    def steps(self) -> tuple[float, float, int, float, float, int]:
        """``(x0, x_step, ncols, y0, y_step, nrows)``: what `cell_index_scalar` derives from the
        borders on every call, computed once (the same arithmetic, so the same values)."""
        xs, ys = self.lists[0], self.lists[1]
        nc, nr = len(xs) - 1, len(ys) - 1
        return xs[0], (xs[-1] - xs[0]) / nc, nc, ys[0], (ys[-1] - ys[0]) / nr, nr

    @property
    def ncols(self) -> int:
        """Number of columns."""
        return len(self.xs) - 1

    @property
    def nrows(self) -> int:
        """Number of rows."""
        return len(self.ys) - 1


def cell_index(values: np.ndarray, borders: np.ndarray, padded: np.ndarray) -> np.ndarray:
    """Half-open cell of each value: ``i`` with ``borders[i] <= v < borders[i + 1]``.

    Args:
        values: Coordinates (any shape).
        borders: ``(n + 1,)`` increasing, uniformly spaced borders.
        padded: ``borders`` with ``-inf`` prepended and ``+inf`` appended (`Lattice.xs_pad`).

    Returns:
        int64 array like ``values``: ``-1`` below the first border, ``n`` at or above the last.
    """
    values = np.asarray(values, dtype=np.float64)
    n = len(borders) - 1
    step = (borders[-1] - borders[0]) / n
    guess = np.floor((values - borders[0]) / step)
    idx = np.minimum(np.maximum(guess, -1), n).astype(np.int64)  # np.clip, without its overhead
    # floor(x / tile_w) can be off by one next to a border; one comparison each way fixes it.
    idx -= values < padded[idx + 1]
    idx += values >= padded[idx + 2]
    return idx


def cell_index_low(values: np.ndarray, borders: np.ndarray, padded: np.ndarray) -> np.ndarray:
    """Lowest closed cell containing each value: one less than `cell_index` on a border."""
    idx = cell_index(values, borders, padded)
    return idx - (np.asarray(values, dtype=np.float64) == padded[idx + 1])


def cell_index_scalar(v: float, borders: list[float], padded: list[float]) -> int:
    """`cell_index` for one Python float (same arithmetic, so the same answer)."""
    n = len(borders) - 1
    step = (borders[-1] - borders[0]) / n
    q = (v - borders[0]) / step
    i = -1 if q < -1 else (n if q > n else math.floor(q))  # clamped first: floor(inf) raises
    if v < padded[i + 1]:
        i -= 1
    if v >= padded[i + 2]:
        i += 1
    return i


def cell_index_low_scalar(v: float, borders: list[float], padded: list[float]) -> int:
    """`cell_index_low` for one Python float."""
    i = cell_index_scalar(v, borders, padded)
    return i - 1 if v == padded[i + 1] else i


def segment_touches_box(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether closed segments meet closed axis-aligned boxes, exactly.

    Separating-axis test: the two are disjoint iff their bounding boxes are disjoint or all four
    box corners lie strictly on one side of the segment's line.

    Args:
        a: ``(..., 2)`` segment starts.
        b: ``(..., 2)`` segment ends.
        lo: ``(..., 2)`` lower-left box corners.
        hi: ``(..., 2)`` upper-right box corners.

    Returns:
        Boolean array of the broadcast leading shape.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    overlap = (np.minimum(a, b) <= hi) & (np.maximum(a, b) >= lo)
    overlap = overlap[..., 0] & overlap[..., 1]
    lohi = np.stack(np.broadcast_arrays(lo[..., 0], hi[..., 1]), axis=-1)
    hilo = np.stack(np.broadcast_arrays(hi[..., 0], lo[..., 1]), axis=-1)
    s = np.stack([orient2d(a, b, c) for c in (lo, hilo, hi, lohi)], axis=0)
    one_side = np.all(s > 0, axis=0) | np.all(s < 0, axis=0)
    return overlap & ~one_side


def _touches_box_scalar(
    ax: float, ay: float, bx: float, by: float, x0: float, y0: float, x1: float, y1: float
) -> bool:
    if min(ax, bx) > x1 or max(ax, bx) < x0 or min(ay, by) > y1 or max(ay, by) < y0:
        return False
    s = (
        orient2d_scalar(ax, ay, bx, by, x0, y0),
        orient2d_scalar(ax, ay, bx, by, x1, y0),
        orient2d_scalar(ax, ay, bx, by, x1, y1),
        orient2d_scalar(ax, ay, bx, by, x0, y1),
    )
    return not (all(v > 0 for v in s) or all(v < 0 for v in s))


def supercover(a: np.ndarray, b: np.ndarray, lattice: Lattice) -> np.ndarray:
    """Every closed tile one segment touches: the paper's column-by-column walk.

    The walk starts at the left end and advances column by column: x moves to the next column
    border (a whole tile width except in the first and last columns), the segment's height there
    is the "rise", and the rows between the height where the walk entered the column and the height
    where it leaves are marked. (The paper marks a run along the row and a run along the column
    each time the rise passes a row border; that gives the same tiles, one column at a time here.)
    A segment within one column, a horizontal or vertical one, or a point, is the same loop with
    one column or one row. Tiles outside the lattice are dropped, so a segment partly outside the
    terrain gives the tiles of its part inside.

    Args:
        a: ``(2,)`` one end point.
        b: ``(2,)`` the other end point.
        lattice: Tile borders.

    Returns:
        ``(m, 2)`` int64 array of ``(col, row)``, sorted by column then row, without repeats.
    """
    cells = supercover_cells(float(a[0]), float(a[1]), float(b[0]), float(b[1]), lattice)
    return np.array(cells, dtype=np.int64).reshape(-1, 2)


def supercover_cells(
    ax: float, ay: float, bx: float, by: float, lattice: Lattice
) -> list[tuple[int, int]]:
    """`supercover` on Python floats, returning a list of ``(col, row)`` (no numpy overhead)."""
    return _walk(ax, ay, bx, by, lattice, True)


def supercover_tiles(ax: float, ay: float, bx: float, by: float, lattice: Lattice) -> list[int]:
    """`supercover_cells` as flat tile indices ``row * ncols + col``, in the same order."""
    return _walk(ax, ay, bx, by, lattice, False)


def point_cell_scalar(x: float, y: float, lattice: Lattice) -> tuple[int, int]:
    """Column and row of the half-open tile of one point, clamped into the lattice.

    The scalar form of ``clip(cell_index(...), 0, n - 1)`` on both axes (same arithmetic).
    """
    _, _, xp, yp = lattice.lists
    x0, xstep, ncols, y0, ystep, nrows = lattice.steps
    col = _index(x, x0, xstep, ncols, xp)
    row = _index(y, y0, ystep, nrows, yp)
    col = 0 if col < 0 else (ncols - 1 if col >= ncols else col)
    row = 0 if row < 0 else (nrows - 1 if row >= nrows else row)
    return col, row


def box_cells_scalar(
    x0: float, y0: float, x1: float, y1: float, lattice: Lattice
) -> tuple[int, int, int, int]:
    """Columns ``c0..c1`` and rows ``r0..r1`` of the closed tiles meeting a closed box.

    ``c0 = max(cell_index_low(x0), 0)``, ``c1 = min(cell_index(x1), ncols - 1)`` and the same for
    rows (`GridIndex.tiles_of_boxes` for one box); ``c0 > c1`` or ``r0 > r1`` when it misses.
    """
    _, _, xp, yp = lattice.lists
    bx, xstep, ncols, by, ystep, nrows = lattice.steps
    c0 = _index(x0, bx, xstep, ncols, xp)
    if x0 == xp[c0 + 1]:
        c0 -= 1
    c1 = _index(x1, bx, xstep, ncols, xp)
    r0 = _index(y0, by, ystep, nrows, yp)
    if y0 == yp[r0 + 1]:
        r0 -= 1
    r1 = _index(y1, by, ystep, nrows, yp)
    return (
        c0 if c0 > 0 else 0,
        c1 if c1 < ncols else ncols - 1,
        r0 if r0 > 0 else 0,
        r1 if r1 < nrows else nrows - 1,
    )


def _index(v: float, b0: float, step: float, n: int, padded: list[float]) -> int:
    """`cell_index_scalar` with the lattice's constants passed in (`Lattice.steps`)."""
    q = (v - b0) / step
    i = -1 if q < -1 else (n if q > n else math.floor(q))  # clamped first: floor(inf) raises
    if v < padded[i + 1]:
        i -= 1
    if v >= padded[i + 2]:
        i += 1
    return i


def _walk(
    ax: float, ay: float, bx: float, by: float, lattice: Lattice, cells: bool
) -> list[tuple[int, int]] | list[int]:
    """The column-by-column walk of `supercover` in Python floats.

    `cell_index_scalar` and `cell_index_low_scalar` are inlined (this runs once per column of
    every scalar segment query); the arithmetic is theirs, so the tiles are the same.
    """
    if ax > bx:  # walk from the left end
        ax, ay, bx, by = bx, by, ax, ay
    xs, ys, xp, yp = lattice.lists
    gx, xstep, ncols, gy, ystep, nrows = lattice.steps
    floor = math.floor
    first = _index(ax, gx, xstep, ncols, xp)
    if ax == xp[first + 1]:
        first -= 1
    first = first if first > 0 else 0
    last = _index(bx, gx, xstep, ncols, xp)
    last = last if last < ncols else ncols - 1
    if last > first and xs[0] <= ax and bx <= xs[-1]:
        # Several columns, the segment inside the lattice: if its bounding box spans one row,
        # it touches every tile of that row between its end columns (it runs continuously
        # through each closed column band, within the closed row band), which is all the walk
        # would find, for two index computations instead of two per column.
        ylo, yhi = (ay, by) if ay <= by else (by, ay)
        if ys[0] <= ylo and yhi <= ys[-1]:
            row = _index(yhi, gy, ystep, nrows, yp)
            row = row if row < nrows else nrows - 1
            if ylo > yp[row + 1] or (ylo == yp[row + 1] and row == 0):
                if cells:
                    return [(col, row) for col in range(first, last + 1)]
                return list(range(row * ncols + first, row * ncols + last + 1))
    dx, dy = bx - ax, by - ay
    tol_seg = _REL_TOL * (abs(ay) + abs(by))
    out: list = []
    for col in range(first, last + 1):
        x0, x1 = xs[col], xs[col + 1]
        xl = x0 if x0 > ax else ax
        xr = x1 if x1 < bx else bx
        if dx == 0.0:
            yl, yr, tol = ay, by, 0.0
        else:
            exact_l = xl == ax or xl == bx
            exact_r = xr == ax or xr == bx
            yl = (ay if xl == ax else by) if exact_l else ay + ((xl - ax) / dx) * dy
            yr = (by if xr == bx else ay) if exact_r else ay + ((xr - ax) / dx) * dy
            tol = 0.0 if (exact_l and exact_r) else tol_seg
        ylo, yhi = (yl, yr) if yl <= yr else (yr, yl)
        # low = max(cell_index_low(ylo - tol), 0)
        v = ylo - tol
        q = (v - gy) / ystep
        low = -1 if q < -1 else (nrows if q > nrows else floor(q))
        if v < yp[low + 1]:
            low -= 1
        if v >= yp[low + 2]:
            low += 1
        if v == yp[low + 1]:
            low -= 1
        low = low if low > 0 else 0
        # high = min(cell_index(yhi + tol), nrows - 1)
        v = yhi + tol
        q = (v - gy) / ystep
        high = -1 if q < -1 else (nrows if q > nrows else floor(q))
        if v < yp[high + 1]:
            high -= 1
        if v >= yp[high + 2]:
            high += 1
        high = high if high < nrows else nrows - 1
        if tol == 0.0:
            if cells:
                out.extend([(col, row) for row in range(low, high + 1)])
            else:
                out.extend(range(low * ncols + col, high * ncols + col + 1, ncols))
            continue
        for row in range(low, high + 1):
            # Certain when the row meets [ylo + tol, yhi - tol], else decided exactly.
            if (ys[row] <= yhi - tol and ys[row + 1] >= ylo + tol) or _touches_box_scalar(
                ax, ay, bx, by, x0, ys[row], x1, ys[row + 1]
            ):
                out.append((col, row) if cells else row * ncols + col)
    return out


def supercover_many(
    a: np.ndarray, b: np.ndarray, lattice: Lattice
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`supercover` of many segments at once, with the same arithmetic (so the same tiles).

    Args:
        a: ``(k, 2)`` end points.
        b: ``(k, 2)`` other end points.
        lattice: Tile borders.

    Returns:
        ``(seg, col, row)`` int64 arrays, one entry per touched tile, sorted by segment, then
        column, then row.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    swap = a[:, 0] > b[:, 0]
    ax = np.where(swap, b[:, 0], a[:, 0])
    ay = np.where(swap, b[:, 1], a[:, 1])
    bx = np.where(swap, a[:, 0], b[:, 0])
    by = np.where(swap, a[:, 1], b[:, 1])
    xs, ys, xp, yp = lattice.xs, lattice.ys, lattice.xs_pad, lattice.ys_pad
    first = np.maximum(cell_index_low(ax, xs, xp), 0)
    last = np.minimum(cell_index(bx, xs, xp), lattice.ncols - 1)
    seg, col = expand_ranges(first, np.maximum(last - first + 1, 0))

    sax, say, sbx, sby = ax[seg], ay[seg], bx[seg], by[seg]
    x0, x1 = xs[col], xs[col + 1]
    xl = np.maximum(x0, sax)
    xr = np.minimum(x1, sbx)
    dx = sbx - sax
    dy = sby - say
    vertical = dx == 0.0
    safe_dx = np.where(vertical, 1.0, dx)
    exact_l = (xl == sax) | (xl == sbx)
    exact_r = (xr == sax) | (xr == sbx)
    yl = np.where(exact_l, np.where(xl == sax, say, sby), say + ((xl - sax) / safe_dx) * dy)
    yr = np.where(exact_r, np.where(xr == sbx, sby, say), say + ((xr - sax) / safe_dx) * dy)
    yl = np.where(vertical, say, yl)
    yr = np.where(vertical, sby, yr)
    tol = np.where(vertical | (exact_l & exact_r), 0.0, _REL_TOL * (np.abs(say) + np.abs(sby)))
    ylo = np.minimum(yl, yr)
    yhi = np.maximum(yl, yr)
    low = np.maximum(cell_index_low(ylo - tol, ys, yp), 0)
    high = np.minimum(cell_index(yhi + tol, ys, yp), lattice.nrows - 1)

    pair, row = expand_ranges(low, np.maximum(high - low + 1, 0))
    # A row is certain when it meets [ylo + tol, yhi - tol], the y-range shrunk by the error.
    # Tiles are far taller than the error, so only the first and last row of a run can fail;
    # with tol == 0 the test repeats what low and high say.
    tp = tol[pair]
    keep = (ys[row] <= yhi[pair] - tp) & (ys[row + 1] >= ylo[pair] + tp)
    unsure = (~keep).nonzero()[0]
    if unsure.size:
        p = pair[unsure]
        s = seg[p]
        r = row[unsure]
        c = col[p]
        lo = np.stack([xs[c], ys[r]], axis=1)
        hi = np.stack([xs[c + 1], ys[r + 1]], axis=1)
        seg_a = np.stack([ax[s], ay[s]], axis=1)
        seg_b = np.stack([bx[s], by[s]], axis=1)
        keep[unsure] = segment_touches_box(seg_a, seg_b, lo, hi)
    pair = pair[keep]
    return seg[pair], col[pair], row[keep]
