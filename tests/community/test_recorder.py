"""The compact run records (`colony.community.recorder`, issue 21) give back what went in.

- `Column` (a model reporter's values): every value with its type and, for floats, its bits
  (NaN, -0.0, infinities), in runs or dense, by index, slice and iteration;
- `AgentRecords` (Mesa's agent records): every step's tuples as Mesa's collector made them,
  x and y read from the track where they are its positions, exceptions kept where not;
- `Track`: the positions as one array, and per step;
- a colony run keeps at most 32 bytes per forager-step (plus a constant) once its explorers
  know their terrain (tracemalloc): the old records kept about 300.
"""

from __future__ import annotations

import gc
import math
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colony.community import recorder
from colony.community.model import ColonyModel
from colony.community.recorder import AgentRecords, Column, Track
from colony.explorer import explorer as explorer_module
from colony.terrain import TerrainParams

_SCALARS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, math.nan, 1.5, -2.25]),
    st.integers(-(2**70), 2**70),
    st.integers(-3, 3),
    st.booleans(),
    st.none(),
    st.sampled_from(["exploring", "returning", ""]),
    st.builds(np.float64, st.floats(-10, 10)),
)


def _key(v):
    """Type and value, floats by their bits (so NaN equals NaN and -0.0 differs from 0.0)."""
    if type(v) is float:
        return (float, np.float64(v).tobytes())
    return (type(v), repr(v))


def _runs_of(draw_list):
    """Values with repeats (runs) from (value, count) pairs."""
    out = []
    for value, count in draw_list:
        out.extend([value] * count)
    return out


@settings(max_examples=150, deadline=None)
@given(
    pairs=st.lists(st.tuples(_SCALARS, st.integers(1, 6)), max_size=60),
    window=st.sampled_from([2, 4, 64]),
    probes=st.lists(st.integers(-400, 400), max_size=20),
)
def test_a_column_gives_back_every_value_with_its_type_and_bits(pairs, window, probes):
    values = _runs_of(pairs)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Column, "_WINDOW", window)
        col = Column()
        for v in values:
            col.append(v)
    assert len(col) == len(values)
    assert [_key(v) for v in col] == [_key(v) for v in values]
    for k in probes:
        if -len(values) <= k < len(values):
            assert _key(col[k]) == _key(values[k])
        else:
            with pytest.raises(IndexError):
                col[k]
    assert [_key(v) for v in col[1::3]] == [_key(v) for v in values[1::3]]


def test_a_column_of_floats_changing_every_step_goes_dense_and_stays_exact():
    rng = np.random.default_rng(0)
    values = [0.0] * 10 + rng.normal(size=500).tolist() + [math.nan, -0.0, 3, "x"] * 5
    col = Column()
    for v in values:
        col.append(v)
    assert col._dense is not None  # dense: 8 bytes a value, no run kept
    assert len(col._starts) < 140
    assert [_key(v) for v in col] == [_key(v) for v in values]
    assert [_key(col[k]) for k in range(len(values))] == [_key(v) for v in values]


def _records(step, ids, xys, rng, states, food, odd=False):
    out = []
    for i, uid in enumerate(ids):
        x, y = xys[i]
        if odd and i == 0:
            x = x + 1.0  # not the track's position: an exception
        out.append((step, uid, x, y, states[i], float(rng.random()), food[i]))
    return out


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 4),
    steps=st.integers(1, 150),
    odd_every=st.integers(0, 7),
)
def test_agent_records_give_back_every_step_as_mesa_kept_it(seed, n, steps, odd_every):
    rng = np.random.default_rng(seed)
    ids = list(range(1, n + 1))
    track = Track(n)
    recs = AgentRecords(track, ids)
    want, tracks = {}, []
    states = ["exploring"] * n
    food = [0] * n
    for step in range(steps):
        xys = [(float(x), float(y)) for x, y in rng.normal(size=(n, 2))]
        track.append(xys)
        tracks.append(xys)
        if rng.random() < 0.1:
            states[int(rng.integers(n))] = str(rng.choice(["returning", "idle", "exploring"]))
        if rng.random() < 0.05:
            food[int(rng.integers(n))] += 1
        odd = odd_every > 0 and step % odd_every == 0
        rows = _records(step, ids, xys, rng, states, food, odd=odd)
        recs.add(step, rows)
        want[step] = rows
    assert recs.keys() == want.keys() and len(recs) == len(want)
    for step, rows in want.items():
        assert repr(recs[step]) == repr(rows)
        assert [[_key(v) for v in r] for r in recs[step]] == [[_key(v) for v in r] for r in rows]
    assert steps not in recs and recs.get(steps, "none") == "none"
    with pytest.raises(KeyError):
        recs[-1]
    assert np.array_equal(track.array(), np.array(tracks))


def test_agent_records_refuse_records_out_of_order():
    track = Track(1)
    track.append([(0.0, 0.0)])
    recs = AgentRecords(track, [7])
    recs.add(0, [(0, 7, 0.0, 0.0)])
    with pytest.raises(ValueError, match="step"):
        recs.add(0, [(0, 7, 0.0, 0.0)])
    with pytest.raises(ValueError, match="forager"):
        recs.add(1, [(1, 8, 0.0, 0.0)])


def test_the_track_gives_slices_across_chunks(monkeypatch):
    monkeypatch.setattr(recorder, "CHUNK", 4)
    track = Track(2)
    rows = np.arange(2 * 2 * 11, dtype=float).reshape(11, 2, 2)
    for r in rows:
        track.append([tuple(p) for p in r.tolist()])
    assert np.array_equal(track.array(), rows)
    assert np.array_equal(track.array(3), rows[3:])
    assert np.array_equal(track.array(5, 9), rows[5:9])
    assert track.array(11).shape == (0, 2, 2)
    assert track.position(6, 1) == tuple(rows[6, 1])


# ---------------------------------------------------------------------- a run's memory

BOUND = 32  # bytes per recorded forager-step (issue 21)
_PARAMS = TerrainParams(width=260.0, height=260.0, circles=6, max_failures=40)
# Where a run's records are made and kept, before and after issue 21 (the trips too); not the
# coverage tracker (metrics.py), whose rows grow with the distinct capsules the explorers walk.
_RECORDS = (
    "*/colony/community/model.py",
    "*/colony/community/recorder.py",
    "*/colony/community/agents.py",
    "*/mesa/*",
)


def _records_growth(warm: int, steps: int, foragers: int) -> int:
    """Bytes allocated where the records are made and kept (`_RECORDS`) that are still held
    after ``steps`` steps run after ``warm`` steps. The explorers' own learning (their memories,
    links, in ``colony.explorer``) is not counted: it grows with what they see."""
    model = ColonyModel(
        foragers=foragers,
        terrain=_PARAMS,
        speed=4.0,
        view_radius=40.0,
        food_patches=2,
        food_quantity=10,
        food_min_distance=60.0,
        regrowth=0.05,
        max_steps=10**6,
        seed=2,
    )
    for _ in range(warm):  # the explorers learn the little terrain
        model.step()
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot()
        for _ in range(steps):
            model.step()
        gc.collect()
        after = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    assert model.running and model.food_delivered > 0  # a run that forages, not one stopped
    keep = [tracemalloc.Filter(True, pattern) for pattern in _RECORDS]
    diff = after.filter_traces(keep).compare_to(before.filter_traces(keep), "filename")
    return sum(d.size_diff for d in diff)


@pytest.mark.slow
def test_a_run_records_at_most_32_bytes_per_forager_step(monkeypatch):
    monkeypatch.setattr(recorder, "CHUNK", 256)
    foragers, steps = 10, 600
    grown = _records_growth(warm=300, steps=steps, foragers=foragers)
    # The constant: up to a chunk of each chunked store not filled yet, and a few runs.
    constant = 256 * foragers * (16 + 8) + 5 * 256 * 8 + 30_000
    assert grown <= BOUND * steps * foragers + constant, grown / (steps * foragers)


def _process_growth(strategy: str, warm: int, steps: int, foragers: int) -> tuple[int, str]:
    """Bytes the WHOLE process holds more after ``steps`` steps run after ``warm`` steps of a
    shuttling run (food regrows, so the foragers fetch it again and again along the same legs),
    and the largest sources (for the failure message)."""
    model = ColonyModel(
        foragers=foragers,
        terrain=_PARAMS,
        speed=4.0,
        view_radius=40.0,
        food_patches=2,
        food_quantity=10,
        food_min_distance=60.0,
        regrowth=0.05,
        strategy=strategy,
        max_steps=10**6,
        seed=2,
    )
    for _ in range(warm):
        model.step()
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot()
        for _ in range(steps):
            model.step()
        gc.collect()
        after = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    assert model.running and model.food_delivered > 0
    diff = after.compare_to(before, "lineno")
    top = "; ".join(f"{d.traceback} {d.size_diff / (steps * foragers):.1f}" for d in diff[:5])
    return sum(d.size_diff for d in diff), top


@pytest.mark.slow
def test_a_shuttling_explorer_run_holds_at_most_32_bytes_more_per_forager_step(monkeypatch):
    # Issue 21 item 7: the WHOLE process, not only the records: the memories' capsule logs
    # (repeats logged once) and the explorers' events (a capped deque) cost what is distinct,
    # not what was walked. The foragers know the little terrain after the warm-up.
    # (Not yet true of bug2 and omniscient, which keep no memory: the coverage tracker keeps a
    # tuple per distinct segment of their tracks, about 67 bytes per forager-step here.)
    strategy = "explorer"
    monkeypatch.setattr(recorder, "CHUNK", 256)
    monkeypatch.setattr(explorer_module, "EVENTS_KEPT", 8)  # full within the warm-up
    foragers, steps = 20, 4 * 256  # whole chunks
    grown, top = _process_growth(strategy, warm=1200, steps=steps, foragers=foragers)
    # The constant: up to a chunk of each chunked store not filled yet, a few runs, and the
    # caches that settle (links, plans).
    constant = 256 * foragers * (16 + 8) + 5 * 256 * 8 + 40_000
    assert grown <= BOUND * steps * foragers + constant, (grown / (steps * foragers), top)
