"""Term ids (knowledge/terms.py): each id in use has one int object — ``TermTable.ids``' value
for its key (``iids`` until the eighth round) — and whatever holds ids as objects holds that
one, not an equal int made by unpacking a packed triple (the memory work of issue 16, sixth
round; since the eighth the store's two indexes are packed columns, which hold no int object,
and the functional candidates are what holds ids). Checked against a plain dict model of the holders, and
on a replica moved by random deltas and a late joiner's keyed snapshot. Ids start above 256:
CPython shares the ints up to 256, so below it every check of identity would pass anyway."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st
from rdflib import Literal, URIRef

from pmk_net.knowledge.packed import PackedMap
from pmk_net.knowledge.replica import Replica
from pmk_net.knowledge.terms import TermTable
from pmk_net.wire import KeyedSnapshot
from pmk_net.wire.codec import decode_triple, encode_triple

X = "http://x/"
FILL = 300  # terms acquired first, so that the ids under test are not CPython's shared small ints
KEYS = [f"{X}k{i}" for i in range(6)]


def _filled() -> TermTable:
    t = TermTable()
    for i in range(FILL):
        t.acquire_key(f"{X}fill{i}")
    return t


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.sampled_from(KEYS)), max_size=40))
def test_each_id_in_use_has_one_object_and_the_model_holders(ops):
    t, model, held = _filled(), {}, []
    for acquire, key in ops:
        if acquire or not held:
            held.append((key, t.acquire_key(key)))
            model[key] = model.get(key, 0) + 1
        else:
            key, i = held.pop(0)
            t.release(i)
            model[key] -= 1
            if not model[key]:
                del model[key]
        assert len(t) == FILL + len(model)
        for k, n in model.items():
            i = t.ids[k]
            assert t.keys[i] == k and t.refs[i] == n and t.ids[t.keys[i]] is i


W = "w"
FUNCTIONAL = [URIRef(X + "f")]
SUBJECTS = [URIRef(f"{X}s{i}") for i in range(3)]
triple = st.tuples(st.sampled_from(SUBJECTS), st.sampled_from(FUNCTIONAL + [URIRef(X + "p")]),
                   st.integers(0, 4).map(lambda n: Literal(n / 2)) | st.sampled_from(SUBJECTS))
delta = st.tuples(st.lists(triple, max_size=4), st.lists(triple, max_size=3))


def _held_objects(r: Replica) -> list[int]:
    """Every id object the merged view holds: its candidates' (the store's indexes are packed
    columns of ints made on reading)."""
    out: list[int] = []
    assert isinstance(r.merged.store.spo, PackedMap) and isinstance(r.merged.store.pos, PackedMap)
    for c in r.merged._many.values():  # the candidates recorded: several of one (s, p)
        out += [o for _, o in c]
    return out


def _sent(ts):
    return [decode_triple(encode_triple(t)) for t in ts]


@settings(max_examples=80, deadline=None)
@given(st.lists(delta, max_size=6), st.lists(delta, max_size=4))
def test_the_indexes_hold_the_one_object_of_each_id(mine, theirs):
    writer, me = Replica(W, "a", functional=FUNCTIONAL), Replica(W, "b", functional=FUNCTIONAL)
    for r in (writer, me):
        for i in range(FILL):
            r.terms.acquire_key(f"{X}fill{i}")
    for add, remove in theirs:
        writer.commit(add=_sent(add), remove=_sent(remove))
    for add, remove in mine:
        me.commit(add=_sent(add), remove=_sent(remove))
    me.load_snapshot(KeyedSnapshot.from_msgpack(writer.snapshot().to_msgpack()))  # a's graph in bulk
    for r in (writer, me):
        ids, keys = r.terms.ids, r.terms.keys
        for i in _held_objects(r):
            assert ids[keys[i]] is i, f"id {i} held as an int of its own"
