"""Known obstacle parts: does a segment cross what one explorer knows of the obstacles?

`KnownParts` answers the path manager's and the explorer's question "does this segment cross a
known obstacle part" (the semantics of `TerrainMemory.crosses_known`) from the memory's stretches,
over the grid's tiles (the paper's MBP, section 5: only the tiles the segment touches are looked
at, so a test costs the segment's tiles, not the memory's size).

The tiles' walk is compiled (`_known_blocks`): the supercover of the segment, walked as
`colony.geometry.raster.supercover_cells` walks it (the same arithmetic, line for line, as the
collision kernels' walk), returning the edges of its crossed tiles that the memory has explored at
all; for `KnownParts.blocker` it also tests the fully explored ones on the way (their one stretch
is the whole edge) and returns only the partly explored ones, whose stretches live in the
memory's dicts. Unexplored edges hold no known part, so dropping them there changes no
answer; the Python walk stays as the fallback for the rare tile whose contact the
floating-point filter cannot decide, and as the tests' oracle.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from colony.explorer.memory import EdgeState
from colony.geometry.jit import njit
from colony.geometry.raster import _REL_TOL, supercover_cells
from colony.terrain.collision import _kernel_tables
from colony.terrain.grid import TileType
from colony.terrain.kernels import (
    _GEOM,
    _NCOLS,
    _NROWS,
    _SEG,
    _TILE_EDGES,
    _TILE_OFFSETS,
    _TILE_TYPE,
    _XS,
    _XS_PAD,
    _YS,
    _YS_PAD,
    UNSURE,
    _index,
    _touches_box,
    _views,
)
from colony.terrain.tables import ScalarTables, scalar_tables

if TYPE_CHECKING:
    from colony.explorer.memory import TerrainMemory

__all__ = ["KnownParts", "Stretch"]

_UNEXPLORED = int(EdgeState.UNEXPLORED)
_FULLY = int(EdgeState.FULLY)
_CROSSED = int(TileType.CROSSED)


# ====================================================================== known parts


# A known stretch: its end points P and Q, the vertex at each end (-1 for a cut-node end), its
# parameters lo and hi on its edge, and the edge's start point, direction and length. The obstacle
# lies on its left (rings are counter-clockwise).
Stretch = tuple[
    float, float, float, float, int, int, float, float, float, float, float, float, float
]

_EPS_REL = 1e-9
"""The dead band of the known-part tests, relative to the terrain's size (as the memory's)."""


class KnownParts:
    """Fast "does a segment cross a known obstacle part" tests over the grid, in pure Python.

    The semantics are those of `TerrainMemory.crosses_known` (its docstring lists the rules,
    with "on" meaning within ``1e-9`` of the terrain's size, since cut nodes are computed points a
    hair off their edge's line; tests compare the two), computed from the memory's own stretch
    end points, plus what the planner needs besides: which part blocks (`blocker`, so that the
    next step's test can start with it, `still_blocks`), and the goal-link optimism at a cut node
    (``skip``). Candidate edges come from the grid tiles the segment touches (the paper's MBP),
    so a test costs the tiles of the segment, not the memory's size. Stretches are read from the
    memory on demand and cached until the memory's ``parts_version`` changes.

    Args:
        memory: The explorer's memory.
    """

    def __init__(self, memory: TerrainMemory) -> None:
        self.memory = memory
        self.terrain = memory.terrain
        self._t = scalar_tables(self.terrain)
        self._lattice = self.terrain.grid.lattice
        self._eps = _EPS_REL * max(1.0, self.terrain.width, self.terrain.height)
        self._buf = _kernel_tables(self.terrain)  # None without obstacles
        self._estate_of: bytearray | None = None
        self._estate = np.zeros(0, dtype=np.uint8)
        self._out = np.empty(256, dtype=np.int64)
        self._hits = np.empty(256, dtype=np.int64)
        self._nxt = self.terrain.vertex_next  # shared, read-only
        self._full = _full_stretches(self.terrain)
        self._version = -1
        self._cache: dict[int, tuple[Stretch, ...]] = {}
        self.tests = 0

    def stretches(self, e: int) -> tuple[Stretch, ...]:
        """The known stretches of edge ``e`` (empty if unexplored)."""
        mem = self.memory
        state = mem._estate[e]
        if state == _FULLY:
            return self._full[e]  # the whole edge: a terrain-wide table, never invalidated
        if state == _UNEXPLORED:
            return ()
        if mem.parts_version != self._version:  # not at turning points: parts unchanged
            self._cache.clear()
            self._version = mem.parts_version
        got = self._cache.get(e)
        if got is None:
            got = _stretches_of(self._t, e, mem.stretches(e).tolist())
            self._cache[e] = got
        return got

    def _edges_along(self, ax: float, ay: float, bx: float, by: float) -> dict[int, None]:
        """The explored edges of the crossed tiles segment a-b touches (first seen first)."""
        if self._buf is not None:
            _, n, _ = self._walk(ax, ay, bx, by, None, False)
            if n >= 0:
                return dict.fromkeys(self._out[:n].tolist())
        return self._edges_along_py(ax, ay, bx, by)

    def _walk(
        self,
        ax: float,
        ay: float,
        bx: float,
        by: float,
        skip: tuple[float, float] | None,
        test_full: bool,
    ) -> tuple[int, int, int]:
        """`_known_blocks` into ``_out`` and ``_hits``, grown until they hold its answer."""
        estate = self._estate_view()
        kx, ky, has = (float(skip[0]), float(skip[1]), True) if skip else (0.0, 0.0, False)
        eps = self._eps if test_full else 0.0
        while True:
            got = _known_blocks(
                ax,
                ay,
                bx,
                by,
                self._buf,
                self._nxt,
                estate,
                eps,
                kx,
                ky,
                has,
                self._out,
                self._hits,
                test_full,
            )
            if got[1] != _FULL_OUT:
                return got
            self._out = np.empty(2 * len(self._out), dtype=np.int64)
            self._hits = np.empty(2 * len(self._hits), dtype=np.int64)

    def _estate_view(self) -> np.ndarray:
        """The memory's edge states as a ``uint8`` view of its own bytes (no copy)."""
        mem = self.memory
        if self._estate_of is not mem._estate:
            self._estate_of = mem._estate
            self._estate = np.frombuffer(mem._estate, dtype=np.uint8)
        return self._estate

    def _edges_along_py(self, ax: float, ay: float, bx: float, by: float) -> dict[int, None]:
        """`_edges_along` in Python (the fallback, and the tests' reference)."""
        t = self._t
        offsets, tile_edges, kinds, ncols = t.offsets, t.tile_edges, t.tile_type, t.ncols
        estate = self.memory._estate
        out: dict[int, None] = {}
        for col, row in supercover_cells(ax, ay, bx, by, self._lattice):
            tile = row * ncols + col
            if kinds[tile] == _CROSSED:
                for e in tile_edges[offsets[tile] : offsets[tile + 1]]:
                    if estate[e] != _UNEXPLORED:
                        out[e] = None
        return out

    def blocker(
        self, a: Any, b: Any, *, skip: tuple[float, float] | None = None
    ) -> tuple[str, int] | None:
        """The known part that segment a-b crosses (`TerrainMemory.crosses_known`), or None.

        Args:
            a: ``(x, y)`` start.
            b: ``(x, y)`` end.
            skip: A cut node's (memory) point: a stretch ending exactly there is ignored (the
                goal-link optimism at a chain end, see the module docstring).

        Returns:
            ``("e", edge)`` (a stretch of that edge blocks) or ``("v", vertex)``, or None.
        """
        ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
        if ax == bx and ay == by:
            return None
        self.tests += 1
        if self._buf is not None:
            got, n_part, n_hits = self._walk(ax, ay, bx, by, skip, True)
            if n_part >= 0:
                # Fully explored edges were tested in the walk; partly explored ones here.
                if got >= 0:
                    return ("e", got)
                hits = self._hits[:n_hits].tolist()
                for e in dict.fromkeys(self._out[:n_part].tolist()):
                    if self._edge_blocks(e, ax, ay, bx, by, hits, skip):
                        return ("e", e)
                for v in hits:
                    if self.memory.enters_at_vertex(v, (ax, ay), (bx, by)):
                        return ("v", v)
                return None
        return self._blocker_py(ax, ay, bx, by, skip)

    def _blocker_py(
        self, ax: float, ay: float, bx: float, by: float, skip: tuple[float, float] | None
    ) -> tuple[str, int] | None:
        """`blocker` in Python (the fallback, and the tests' reference)."""
        hits: list[int] = []
        for e in self._edges_along_py(ax, ay, bx, by):
            if self._edge_blocks(e, ax, ay, bx, by, hits, skip):
                return ("e", e)
        for v in hits:
            if self.memory.enters_at_vertex(v, (ax, ay), (bx, by)):
                return ("v", v)
        return None

    def crosses(self, a: Any, b: Any, *, skip: tuple[float, float] | None = None) -> bool:
        """Whether segment a-b crosses a known obstacle part (see `blocker`)."""
        return self.blocker(a, b, skip=skip) is not None

    def still_blocks(self, part: tuple[str, int], a: Any, b: Any) -> bool:
        """Whether a part found by `blocker` still blocks segment a-b (cheap: that part only).

        False means "not decided by this part" (the segment may still cross another).
        """
        ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
        if ax == bx and ay == by:
            return False
        kind, k = part
        edges = [k] if kind == "e" else [k, self._t.prv[k]]
        hits: list[int] = []
        for e in edges:
            if self._edge_blocks(e, ax, ay, bx, by, hits, None):
                return True
        return any(self.memory.enters_at_vertex(v, (ax, ay), (bx, by)) for v in hits)

    def _edge_blocks(
        self,
        e: int,
        ax: float,
        ay: float,
        bx: float,
        by: float,
        hits: list[int],
        skip: tuple[float, float] | None,
    ) -> bool:
        """`TerrainMemory.crosses_known` for the stretches of one edge; vertex ends to ``hits``."""
        eps = self._eps
        abx, aby = bx - ax, by - ay
        len_ab = math.hypot(abx, aby)
        tol_ab = eps / len_ab
        for s in self.stretches(e):
            px, py, qx, qy, pv, qv, lo, hi, sx, sy, dx, dy, len_e = s
            if skip is not None and (
                (px == skip[0] and py == skip[1]) or (qx == skip[0] and qy == skip[1])
            ):
                continue
            dp = (abx * (py - ay) - aby * (px - ax)) / len_ab
            dq = (abx * (qy - ay) - aby * (qx - ax)) / len_ab
            o_p = 1 if dp > eps else (-1 if dp < -eps else 0)
            o_q = 1 if dq > eps else (-1 if dq < -eps else 0)
            if o_p == o_q:
                continue  # collinear (both 0), or both ends on one side: nothing can count
            da = (dx * (ay - sy) - dy * (ax - sx)) / len_e
            db = (dx * (by - sy) - dy * (bx - sx)) / len_e
            o_a = 1 if da > eps else (-1 if da < -eps else 0)
            o_b = 1 if db > eps else (-1 if db < -eps else 0)
            if o_p * o_q < 0 and o_a * o_b < 0:
                return True  # a proper crossing
            tol_e = eps / len_e
            if o_a == 0 and o_b > 0:
                ta = ((ax - sx) * dx + (ay - sy) * dy) / (len_e * len_e)
                if lo + tol_e < ta < hi - tol_e:
                    return True  # from inside the stretch into the obstacle
            if o_b == 0 and o_a > 0:
                tb = ((bx - sx) * dx + (by - sy) * dy) / (len_e * len_e)
                if lo + tol_e < tb < hi - tol_e:
                    return True
            for ex, ey, o_e, vertex in ((px, py, o_p, pv), (qx, qy, o_q, qv)):
                if o_e != 0:
                    continue
                u = ((ex - ax) * abx + (ey - ay) * aby) / (len_ab * len_ab)
                if u < -tol_ab or u > 1.0 + tol_ab:
                    continue
                if vertex < 0:  # a cut-node end: the true edge runs on there
                    if (math.hypot(ex - ax, ey - ay) > eps and o_a > 0) or (
                        math.hypot(ex - bx, ey - by) > eps and o_b > 0
                    ):
                        return True
                else:
                    hits.append(vertex)
        return False


def _stretches_of(t: ScalarTables, e: int, pairs: list[list[float]]) -> tuple[Stretch, ...]:
    """The `Stretch` tuples of edge ``e``'s explored ``[lo, hi]`` pairs."""
    ax, ay = t.vx[e], t.vy[e]
    b = t.nxt[e]
    bx, by = t.vx[b], t.vy[b]
    dx, dy = bx - ax, by - ay
    len_e = math.hypot(dx, dy)
    if len_e == 0.0:
        return ()
    out = []
    for lo, hi in pairs:
        # The same arithmetic as the memory (s0 + t (s1 - s0)), so the same points.
        p = (ax, ay, e) if lo == 0.0 else (ax + lo * dx, ay + lo * dy, -1)
        q = (bx, by, b) if hi == 1.0 else (ax + hi * dx, ay + hi * dy, -1)
        out.append((p[0], p[1], q[0], q[1], p[2], q[2], lo, hi, ax, ay, dx, dy, len_e))
    return tuple(out)


def _full_stretches(terrain: Any) -> list[tuple[Stretch, ...]]:
    """Every edge's stretches when fully explored (the same for every explorer: built once per
    terrain and kept in its grid's memo, so no explorer caches them)."""
    memo = terrain.grid.memo
    got = memo.get("full_stretches")
    if got is None:
        t = scalar_tables(terrain)
        got = [_stretches_of(t, e, [[0.0, 1.0]]) for e in range(terrain.n_vertices)]
        memo["full_stretches"] = got
    return got


# ====================================================================== the compiled walk

_FULL_OUT = -3  # `_known_blocks`: an output buffer is full (grow it and ask again)


@njit
def _blocks_whole(ax, ay, bx, by, px, py, qx, qy, eps):  # pragma: no cover - compiled
    """`KnownParts._edge_blocks` for one fully explored edge P-Q (its one stretch, vertex ends),
    the same arithmetic line for line: 1 if it blocks, else a bit mask of the vertex ends to
    check (2: P, 4: Q)."""
    abx, aby = bx - ax, by - ay
    len_ab = math.hypot(abx, aby)
    tol_ab = eps / len_ab
    dx, dy = qx - px, qy - py
    len_e = math.hypot(dx, dy)
    dp = (abx * (py - ay) - aby * (px - ax)) / len_ab
    dq = (abx * (qy - ay) - aby * (qx - ax)) / len_ab
    o_p = 1 if dp > eps else (-1 if dp < -eps else 0)
    o_q = 1 if dq > eps else (-1 if dq < -eps else 0)
    if o_p == o_q:
        return 0
    da = (dx * (ay - py) - dy * (ax - px)) / len_e
    db = (dx * (by - py) - dy * (bx - px)) / len_e
    o_a = 1 if da > eps else (-1 if da < -eps else 0)
    o_b = 1 if db > eps else (-1 if db < -eps else 0)
    if o_p * o_q < 0 and o_a * o_b < 0:
        return 1
    tol_e = eps / len_e
    if o_a == 0 and o_b > 0:
        ta = ((ax - px) * dx + (ay - py) * dy) / (len_e * len_e)
        if 0.0 + tol_e < ta < 1.0 - tol_e:
            return 1
    if o_b == 0 and o_a > 0:
        tb = ((bx - px) * dx + (by - py) * dy) / (len_e * len_e)
        if 0.0 + tol_e < tb < 1.0 - tol_e:
            return 1
    out = 0
    if o_p == 0:
        u = ((px - ax) * abx + (py - ay) * aby) / (len_ab * len_ab)
        if not (u < -tol_ab or u > 1.0 + tol_ab):
            out |= 2
    if o_q == 0:
        u = ((qx - ax) * abx + (qy - ay) * aby) / (len_ab * len_ab)
        if not (u < -tol_ab or u > 1.0 + tol_ab):
            out |= 4
    return out


@njit
def _known_blocks(  # pragma: no cover - compiled
    sax, say, sbx, sby, buf, nxt, estate, eps, kx, ky, has_skip, part, hits, test_full
):
    """The explored edges of the crossed tiles of segment a-b's supercover; with ``test_full``,
    `KnownParts.blocker`'s walk: fully explored edges tested on the way, partly explored ones
    listed for Python (their stretches live in the memory's dicts).

    The walk is `raster._walk`'s, as `colony.terrain.kernels._walk_segment` writes it out (same
    arithmetic, so the same tiles). Edges are listed in the order the walk finds them, with
    repeats (an edge listed in several tiles). A fully explored edge's stretch is the whole
    edge, from its vertex to the next, read from the kernel tables (the terrain's vertices).

    Returns:
        ``(edge, n_part, n_hits)``: the first fully explored edge that blocks (-1: none; only
        with ``test_full``), how many edges were written to ``part`` (all explored ones, or with
        ``test_full`` the partly explored ones); ``-UNSURE`` when a tile's contact cannot be
        decided in floating point (use the Python walk), `_FULL_OUT` when ``part`` or ``hits``
        is too small; and how many vertex ends to check were written to ``hits``.
    """
    ints, flts, small = _views(buf)
    if sax > sbx:
        ax, ay, bx, by = sbx, sby, sax, say
    else:
        ax, ay, bx, by = sax, say, sbx, sby
    xs, ys, xp, yp, geom = ints[_XS], ints[_YS], ints[_XS_PAD], ints[_YS_PAD], ints[_GEOM]
    gx, xstep, gy, ystep = flts[geom], flts[geom + 1], flts[geom + 2], flts[geom + 3]
    ncols, nrows = ints[_NCOLS], ints[_NROWS]
    tile_type, offsets, edges = ints[_TILE_TYPE], ints[_TILE_OFFSETS], ints[_TILE_EDGES]
    seg = ints[_SEG]
    first = _index(ax, gx, xstep, ncols, flts, xp)
    if ax == flts[xp + first + 1]:
        first -= 1
    first = first if first > 0 else 0
    last = _index(bx, gx, xstep, ncols, flts, xp)
    last = last if last < ncols else ncols - 1
    one_row = -1
    if last > first and flts[xs] <= ax and bx <= flts[xs + ncols]:
        ylo, yhi = (ay, by) if ay <= by else (by, ay)
        if flts[ys] <= ylo and yhi <= flts[ys + nrows]:
            row = _index(yhi, gy, ystep, nrows, flts, yp)
            row = row if row < nrows else nrows - 1
            if ylo > flts[yp + row + 1] or (ylo == flts[yp + row + 1] and row == 0):
                one_row = row
    dx, dy = bx - ax, by - ay
    tol_seg = _REL_TOL * (abs(ay) + abs(by))
    n = 0
    nh = 0
    cap = part.shape[0]
    hcap = hits.shape[0]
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
            v = ylo - tol
            low = _index(v, gy, ystep, nrows, flts, yp)
            if v == flts[yp + low + 1]:
                low -= 1
            low = low if low > 0 else 0
            high = _index(yhi + tol, gy, ystep, nrows, flts, yp)
            high = high if high < nrows else nrows - 1
        for row in range(low, high + 1):
            y0, y1 = flts[ys + row], flts[ys + row + 1]
            if tol != 0.0 and not (y0 <= yhi - tol and y1 >= ylo + tol):
                touch = _touches_box(ax, ay, bx, by, x0, y0, x1, y1)
                if touch == UNSURE:
                    return -1, -UNSURE, 0
                if touch == 0:
                    continue
            tile = row * ncols + col
            if small[tile_type + tile] != _CROSSED:
                continue
            for k in range(ints[offsets + tile], ints[offsets + tile + 1]):
                e = ints[edges + k]
                state = estate[e]
                if state == _UNEXPLORED:
                    continue
                if state != _FULLY or not test_full:
                    if n == cap:
                        return -1, _FULL_OUT, 0
                    part[n] = e
                    n += 1
                    continue
                r = seg + 8 * e  # the edge's row: its start and end points
                px, py, qx, qy = flts[r], flts[r + 1], flts[r + 2], flts[r + 3]
                if px == qx and py == qy:
                    continue  # a zero-length edge holds no stretch
                if has_skip and ((px == kx and py == ky) or (qx == kx and qy == ky)):
                    continue
                code = _blocks_whole(sax, say, sbx, sby, px, py, qx, qy, eps)
                if code == 1:
                    return e, n, nh
                if code:
                    if nh + 2 > hcap:
                        return -1, _FULL_OUT, 0
                    if code & 2:
                        hits[nh] = e
                        nh += 1
                    if code & 4:
                        hits[nh] = nxt[e]
                        nh += 1
    return -1, n, nh
