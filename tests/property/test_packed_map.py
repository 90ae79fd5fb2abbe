"""``PackedMap`` (knowledge/packed.py: sorted packed columns in blocks, tombstones, a dict
overlay, compaction in budgeted steps) against a plain dict: random sets, removals, lookups
of keys present, gone and never seen, bulk updates, copies and compactions at random points,
with blocks small enough that merges split them and keys that share (s, p) across blocks."""

from __future__ import annotations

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
                m.update(a)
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
