"""``PackedMap`` (knowledge/packed.py: sorted packed columns in blocks, tombstones, a dict
overlay, compaction in budgeted steps) against a plain dict: random sets, removals, lookups
of keys present, gone and never seen, bulk updates, copies and compactions at random points,
with blocks small enough that merges split them and keys that share (s, p) across blocks."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from pmk_net.knowledge import packed
from pmk_net.knowledge.packed import PackedMap
from pmk_net.knowledge.terms import pack

# few subjects and predicates, many objects: long runs of one (s, p), split between blocks
key = st.builds(pack, st.integers(0, 3), st.sampled_from([0, 1, 2**29 - 1]), st.integers(0, 40))
value = st.integers(-(1 << 62), 1 << 62)
op = st.one_of(
    st.tuples(st.just("set"), key, value),
    st.tuples(st.just("pop"), key, st.none()),
    st.tuples(st.just("get"), key, st.none()),
    st.tuples(st.just("compact"), st.none(), st.sampled_from([None, 0.0])),
    st.tuples(st.just("update"), st.lists(st.tuples(key, value), max_size=30), st.none()),
    st.tuples(st.just("copy"), st.none(), st.none()),
)


def _same(m: PackedMap, model: dict) -> None:
    assert len(m) == len(model)
    assert dict(m.items()) == model
    assert sorted(m) == sorted(model)
    assert all(m.get(k) == v and k in m for k, v in model.items())


@settings(max_examples=300, deadline=None)
@given(st.lists(op, max_size=80), st.sampled_from([2, 3, 8]), st.sampled_from([1, 4, 16]))
def test_a_packed_map_is_a_dict(ops, block, overlay):
    saved = packed.BLOCK, packed.OVERLAY, packed.STEP
    packed.BLOCK, packed.OVERLAY, packed.STEP = block, overlay, 2
    try:
        m, model, copies = PackedMap(), {}, []
        for name, a, b in ops:
            if name == "set":
                m[a] = b
                model[a] = b
            elif name == "pop":
                assert m.pop(a, None) == model.pop(a, None)
                assert a not in m
            elif name == "get":
                assert m.get(a) == model.get(a) and (a in m) == (a in model)
            elif name == "compact":
                m.compact(b)
            elif name == "update":
                m.update(dict(a) if len(a) % 2 else a)  # a dict into an empty map: by columns
                model.update(a)
            else:
                copies.append((m.copy(), dict(model)))
            _same(m, model)
        for c, was in copies:  # a copy does not move with the map it was taken of
            _same(c, was)
        m.compact(None)
        _same(m, model)
        assert not m._over and all(len(b.v) <= max(block, 1) for b in m._blocks)
        assert m._firsts == sorted(m._firsts) == [b.first() for b in m._blocks]
    finally:
        packed.BLOCK, packed.OVERLAY, packed.STEP = saved


# --- prefix searches (a map made ``prefixed``: the merged store's indexes) -------------------
prefix_op = st.one_of(
    op,
    st.tuples(st.just("prefix"), st.integers(0, 4), st.sampled_from([None, 0, 1, 2, 2**29 - 1])),
    st.tuples(st.just("insert"), key, value),
    st.tuples(st.just("add_new"), key, value),
    st.tuples(st.just("columns"), st.lists(key, max_size=40, unique=True), st.none()),
)


def _prefix_of(model: dict, a: int, b: int | None) -> list[int]:
    return sorted(k for k in model if k >> 58 == a and (b is None or (k >> 29) & (2**29 - 1) == b))


def _prefixes(m: PackedMap, model: dict, a: int, b: int | None) -> None:
    want = _prefix_of(model, a, b)
    assert sorted(m.prefix(a, b)) == want
    if b is None:
        assert sorted(m.pairs(a)) == [((k >> 29) & (2**29 - 1), k & (2**29 - 1)) for k in want]
    else:
        assert sorted(m.thirds(a, b)) == [k & (2**29 - 1) for k in want]


@settings(max_examples=300, deadline=None)
@given(st.lists(prefix_op, max_size=80), st.sampled_from([2, 3, 8]), st.sampled_from([1, 4, 16]))
def test_a_prefixed_map_answers_every_prefix_as_the_dict_does(ops, block, overlay):
    saved = packed.BLOCK, packed.OVERLAY, packed.STEP
    packed.BLOCK, packed.OVERLAY, packed.STEP = block, overlay, 2
    try:
        m, model, copies = PackedMap(prefixed=True), {}, []
        for name, a, b in ops:
            if name == "set":
                m[a] = b
                model[a] = b
            elif name == "insert":
                assert m.insert(a, b) == (a not in model)
                model.setdefault(a, b)
            elif name == "add_new":  # no search: a key the caller knows is not here (a tombstone may be)
                if a not in model:
                    m.add_new(a, b)
                    model[a] = b
            elif name == "pop":
                assert m.pop(a, None) == model.pop(a, None)
            elif name == "compact":
                m.compact(b)
            elif name == "update":
                m.update(dict(a) if len(a) % 2 else a)  # a dict into an empty map: by columns
                model.update(a)
            elif name == "columns":  # new keys only, in bulk (a few: the overlay; many: a rebuild)
                new = [k for k in a if k not in model]
                m.insert_columns(np.array([k >> 29 for k in new], dtype=np.int64),
                                 np.array([k & (2**29 - 1) for k in new], dtype=np.uint32),
                                 np.arange(len(new), dtype=np.int64))
                model.update((k, i) for i, k in enumerate(new))
            elif name == "prefix":
                _prefixes(m, model, a, b)
            else:
                copies.append((m.copy(), dict(model)))
            _same(m, model)
            assert m._sorted == sorted(m._over)
        for c, was in copies:
            _same(c, was)
            assert all(sorted(c.prefix(a)) == _prefix_of(was, a, None) for a in range(5))
        for a in range(5):
            for b in (None, 0, 1, 2, 2**29 - 1):
                _prefixes(m, model, a, b)
    finally:
        packed.BLOCK, packed.OVERLAY, packed.STEP = saved


def test_a_prefix_search_of_a_plain_map_is_refused_and_an_attached_history_takes_no_facts_by_hand():
    import pytest
    from rdflib import URIRef

    from pmk_net.knowledge.merged import MergedView

    m = PackedMap({pack(1, 2, 3): 0})
    with pytest.raises(TypeError, match="prefixed=True"):
        m.prefix(1)
    view = MergedView()
    view.add("w", (URIRef("http://x/s"), URIRef("http://x/p"), URIRef("http://x/o")), 5)
    with pytest.raises(TypeError, match="close"):
        view.history.began(pack(1, 2, 3), 7)
    with pytest.raises(TypeError, match="close"):
        view.history.ended(pack(1, 2, 3), 7)
    assert len(view.graph) == 1 and len(view.history) == 1 and len(view.store.pos) == 1  # nothing changed
