"""Sharing at the nest: patches (known patches are pooled) and maps (memories merged)."""

from __future__ import annotations

import pytest

import colony.community.model as model_module
from colony.community.agents import Sighting
from colony.community.model import ColonyModel
from tests.community._worlds import MODEL_KW


def two_foragers_knowing_one_patch_each(sharing: str) -> ColonyModel:
    model = ColonyModel(
        **{**MODEL_KW, "foragers": 2, "strategy": "omniscient", "sharing": sharing, "seed": 1}
    )
    a, b = model.foragers
    assert a.known == {} and b.known == {}
    a.known = {0: Sighting(model.food[0].quantity, 0)}
    b.known = {1: Sighting(model.food[1].quantity, 0)}
    model.step()  # both are still at the nest (within its radius) at the end of the step
    assert model.nest_group() == [a, b]
    return model


def test_with_patches_foragers_at_the_nest_learn_each_others_patches():
    a, b = two_foragers_knowing_one_patch_each("patches").foragers
    assert set(a.known) == set(b.known) == {0, 1}


def test_with_none_nothing_is_shared():
    a, b = two_foragers_knowing_one_patch_each("none").foragers
    assert set(a.known) == {0}
    assert set(b.known) == {1}


def test_the_latest_sighting_of_a_patch_wins():
    model = ColonyModel(
        **{**MODEL_KW, "foragers": 2, "strategy": "omniscient", "sharing": "patches", "seed": 1}
    )
    a, b = model.foragers
    a.known = {0: Sighting(6, 3)}
    b.known = {0: Sighting(2, 9)}
    model_module.share_at_nest([a, b], "patches")
    assert a.known == b.known == {0: Sighting(2, 9)}


def test_foragers_that_have_been_at_the_nest_together_know_the_same_patches():
    model = ColonyModel(
        **{**MODEL_KW, "foragers": 6, "strategy": "omniscient", "sharing": "patches", "seed": 4}
    )
    before = ()
    shared_something = 0
    while model.running:
        model.step()
        group = model.nest_group()
        key = tuple(f.unique_id for f in group)
        if len(group) > 1 and key != before:
            known = [f.known for f in group]
            assert all(k == known[0] for k in known)
            shared_something += bool(known[0])
        before = key
    assert shared_something > 0


@pytest.fixture
def recorded_shares(monkeypatch):
    events = []
    real = model_module.share_at_nest

    def spy(foragers, sharing):
        mems = [f.navigator.memory for f in foragers if f.navigator.memory is not None]
        before = [m.snapshot() for m in mems]
        real(foragers, sharing)
        events.append((before, [m.snapshot() for m in mems]))

    monkeypatch.setattr(model_module, "share_at_nest", spy)
    return events


def test_with_maps_memories_become_the_union(recorded_shares):
    model = ColonyModel(
        **{
            **MODEL_KW,
            "foragers": 5,
            "strategy": "random",
            "sharing": "maps",
            "seed": 2,
            "max_steps": 250,
        }
    )
    model.run_model()
    merged = [(b, a) for b, a in recorded_shares if len(b) > 1]
    assert merged, "foragers should have met at the nest"
    for before, after in merged:
        assert all(s == after[0] for s in after)  # every member remembers the same
        union = after[0]
        assert set(union.vertices) == set().union(*(s.vertices for s in before))
        assert union.capsules == frozenset().union(*(s.capsules for s in before))
        assert {e for e, _ in union.stretches} == set().union(
            *({e for e, _ in s.stretches} for s in before)
        )
    assert any(len({s for s in before}) > 1 for before, _ in merged)  # some had differed


def test_strategies_without_a_memory_share_no_map():
    model = ColonyModel(**{**MODEL_KW, "foragers": 2, "strategy": "bug2", "sharing": "maps"})
    a, b = model.foragers
    assert a.navigator.share_map(b.navigator) is False
