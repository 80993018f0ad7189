"""Sharing maps at the nest: `TerrainMemory.merge` is commutative and idempotent, and the merged
memory remembers the union of what the two remembered."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colony.explorer import TerrainMemory
from colony.geometry.intervals import as_pairs, normalize
from colony.terrain import generate_terrain
from tests.explorer.test_memory_properties import SMALL, check_invariants, random_walk


def walked(terrain, seed: int, radius: float):
    memory = TerrainMemory(terrain)
    positions = random_walk(terrain, memory, np.random.default_rng(seed), 50, 4.0, radius)
    return memory, positions


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    sa=st.integers(0, 2**32 - 1),
    sb=st.integers(0, 2**32 - 1),
    radius=st.floats(6.0, 60.0),
)
def test_merge_commutative_idempotent_union(seed, sa, sb, radius):
    terrain = generate_terrain(SMALL, seed)
    a, pa = walked(terrain, sa, radius)
    b, pb = walked(terrain, sb, radius)
    snap_a, snap_b = a.snapshot(), b.snapshot()

    ab = a.copy()
    ab.merge(b)
    ba = b.copy()
    ba.merge(a)
    assert ab.snapshot() == ba.snapshot()

    # Idempotent: merging again, or merging oneself, changes nothing.
    before = ab.snapshot()
    assert ab.merge(b) is False
    assert ab.merge(ab.copy()) is False
    assert ab.snapshot() == before
    assert a.copy().merge(a) is False

    # The union of what was remembered.
    snap = ab.snapshot()
    assert set(snap.vertices) == set(snap_a.vertices) | set(snap_b.vertices)
    assert snap.capsules == snap_a.capsules | snap_b.capsules
    sa_, sb_ = dict(snap_a.stretches), dict(snap_b.stretches)
    want = {
        e: as_pairs(normalize(list(sa_.get(e, ())) + list(sb_.get(e, ()))))
        for e in set(sa_) | set(sb_)
    }
    assert dict(snap.stretches) == want

    # The merged memory is a valid memory of the union of both walks; the inputs are untouched.
    check_invariants(terrain, ab, pa + pb, radius)
    assert a.snapshot() == snap_a and b.snapshot() == snap_b
    # And it keeps working: the next update of the merged memory behaves as a memory should.
    ab.update(pa[-1], radius)
    check_invariants(terrain, ab, pa + pb, radius)


def test_merge_keeps_surviving_cut_node_ids():
    from tests.explorer.test_memory import Rect, radius_to, rect_terrain

    terrain = rect_terrain()
    r = Rect(terrain)
    a = TerrainMemory(terrain)
    a.update((50.0, 47.0), radius_to((50.0, 47.0), 60.0))  # stretch x in [40, 60]
    left, right = a.cut_nodes_on_edge(r.ab)
    b = TerrainMemory(terrain)
    b.update((30.0, 47.0), radius_to((30.0, 47.0), 35.0))  # stretch x in [25, 35]
    b.update((62.0, 47.0), radius_to((62.0, 47.0), 70.0))  # stretch x in [54, 70]
    assert a.merge(b) is True
    ids = [c.id for c in a.cut_nodes_on_edge(r.ab)]
    assert left.id in ids and right.id not in ids
    np.testing.assert_allclose(a.stretches(r.ab), [[5 / 60, 15 / 60], [20 / 60, 50 / 60]])
    assert a.version == 2  # one update, one merge
