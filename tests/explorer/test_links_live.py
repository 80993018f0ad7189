"""The live bits of a link graph (one per entry of the shared TPN segment grid) and the scan they
filter.

`LinkGraph._live` marks the grid entries whose pair has both vertices seen and no link (in the
cells that ever had one), so that `_find_covered` reads only those entries of the cells a trigger
capsule meets. Checked here:

- the shared inverse of the grid (`PairIndex.pair_cells`) and the pair index per entry;
- after every update of a walk, the bits hold exactly their definition (recomputed from the
  vertex flags and the link bits), also after links are dropped;
- every call of `_find_covered` returns what the full scan returns (all bits set: every entry of
  every cell read, as before the bits), candidates and counters included.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import colony.explorer.links as links_module
from colony.explorer import Explorer, ExplorerStatus
from colony.explorer.links import _live_flat, _live_recount
from colony.terrain.pair_index import pair_index, segment_cells
from tests.explorer.test_links_compact import TERRAIN_KINDS, VIEW_RATIOS, _free_point, _terrain

_ALL_SET = np.uint64(0xFFFFFFFFFFFFFFFF)


def _assert_live_exact(links) -> None:
    pi = links._pi
    if pi is None:
        return
    links._flush_live()  # the bits of pairs linked last are cleared by the next scan, or here
    assert not links._unlive
    assert links._live_at.shape[0] == pi.ncols * pi.nrows + 1
    assert links._live_at[-1] <= links._live.shape[0]
    assert _live_recount(
        links._live_at,
        links._live,
        pi.live_args(),
        np.frombuffer(links._vflag, np.uint8),
        np.frombuffer(links._bits, np.uint8),
        pi.pairs,
    )


def _all_set(cell_ptr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Live bits with every cell's words allocated and the bits of all its entries set (none
    past its last entry): the full scan."""
    counts = np.diff(cell_ptr)
    words = (counts + 63) // 64
    at = np.zeros(len(cell_ptr), dtype=np.int64)  # per cell its offset, then the words used
    at[1:] = np.cumsum(words)
    pool = np.zeros(int(at[-1]), dtype=np.uint64)
    for c, n in enumerate(counts.tolist()):
        full, rest = divmod(n, 64)
        pool[at[c] : at[c] + full] = _ALL_SET
        if rest:
            pool[at[c] + full] = np.uint64((1 << rest) - 1)
    return at, pool


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=TERRAIN_KINDS, seed=st.integers(0, 10_000))
def test_pair_cells_invert_the_segment_grid(kind, seed):
    terrain = _terrain(kind, seed)
    pi = pair_index(terrain)
    m, entries = pi.n_pairs, pi.cell_ij.shape[0]
    assert pi.pair_ptr.shape == (m + 1,) and pi.pair_ptr[-1] == entries
    # Every entry is listed once, under the pair it holds, and holds that pair's vertices.
    cell, local = pi.pair_cells[:, 0].astype(np.int64), pi.pair_cells[:, 1].astype(np.int64)
    assert (local >= 0).all() and (local < np.diff(pi.cell_ptr)[cell]).all()
    q = pi.cell_ptr[cell] + local
    assert np.array_equal(np.sort(q), np.arange(entries))
    owner = np.repeat(np.arange(m), np.diff(pi.pair_ptr))
    rows = pi.cell_ij[q]
    assert np.array_equal(rows[:, 2], owner)
    assert np.array_equal(rows[:, :2], pi.pairs[owner])
    # A pair's entries are in the cells of its walk, in the walk's order.
    buf = np.empty(3 * (pi.ncols + pi.nrows) + 8, dtype=np.int64)
    for p in range(0, m, max(1, m // 200)):
        i, j = pi.pairs[p]
        k = segment_cells(
            pi.vx[i], pi.vy[i], pi.vx[j], pi.vy[j], pi.ncols, pi.nrows, pi.cw, pi.ch, pi.pad, buf
        )
        assert np.array_equal(cell[pi.pair_ptr[p] : pi.pair_ptr[p + 1]], buf[:k])


@settings(max_examples=16, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=TERRAIN_KINDS,
    seed=st.integers(0, 10_000),
    steps=st.integers(40, 300),
    ratio=VIEW_RATIOS,
)
def test_live_bits_exact_and_scan_equals_full_scan(kind, seed, steps, ratio):
    _checked_walk(_terrain(kind, seed), seed, steps, ratio)  # asserts as it goes


def test_the_scan_check_is_not_vacuous():
    # A walk long enough that updates test candidates with bits set and bits clear.
    calls, links = _checked_walk(_terrain("generated", 1), 1, 300, 10.0)
    assert calls[1] >= 5
    flags = _live_flat(links._live_at, links._live, links._pi.cell_ptr)
    assert 0 < flags.sum() < len(flags)
    assert (links._live_at[:-1] < 0).any()  # cells that never needed bits hold none


def _checked_walk(terrain, seed: int, steps: int, ratio: float):
    """Walk with every `_find_covered` call checked against the full scan; returns ``(calls,
    calls that tested a candidate)`` and the link graph."""
    kernel = links_module._find_covered
    calls = [0, 0]

    def checked(*args):
        grid = args[-1][2]
        want = kernel(*args[:-1], (*_all_set(grid[0]), grid, args[-1][3]))
        got = kernel(*args)
        for a, b in zip(got[:6], want[:6], strict=True):  # all but the live words
            assert np.array_equal(np.asarray(a), np.asarray(b))
        calls[0] += 1
        calls[1] += int(got[4]) > 0
        return got

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(links_module, "_find_covered", checked)
        links = _walk_and_check(terrain, seed, steps, ratio)
    return calls, links


def _walk_and_check(terrain, seed: int, steps: int, ratio: float):
    rng = np.random.default_rng(seed)
    ex = Explorer(terrain, _free_point(terrain, rng), speed=2.0, view_radius=2.0 * ratio)
    ex.go_to(_free_point(terrain, rng))
    for k in range(steps):
        if ex.status is not ExplorerStatus.MOVING:
            ex.go_to(_free_point(terrain, rng))
        ex.step()
        if k % 13 == 0:
            ex.links.update()
            _assert_live_exact(ex.links)
    ex.links.update()
    _assert_live_exact(ex.links)
    # Dropped links (not walkable) make their pairs' entries live again; new links clear them.
    links = ex.links
    pairs = [(u, w) for u, w in links.edges() if 0 <= u < links._n and 0 <= w < links._n]
    for u, w in pairs[:: max(1, len(pairs) // 5)]:
        links.drop_link(u, w)
        _assert_live_exact(links)
    for _ in range(40):
        if ex.status is not ExplorerStatus.MOVING:
            ex.go_to(_free_point(terrain, rng))
        ex.step()
    links.update()
    _assert_live_exact(links)
    return links
