"""The keyed delta path (issue 16): ``KeyedDelta.from_msgpack`` + ``Replica.offer`` — the agent's
receive path, from term keys — gives the replica that ``Delta.from_msgpack`` + ``offer`` gives:
the same offer, §6 hashes (also those of tests/reference.py, read from the wire values alone),
triples per writer, merged graph, term count and history, on generated sequences of delta
payloads (early, duplicate, removing, re-asserting a functional value, malformed); a malformed
one is refused by both with the same error and changes nothing. What an observer reads of a
keyed delta is the rdflib delta."""

from __future__ import annotations

from collections import Counter

from hypothesis import given, settings, strategies as st
from rdflib import URIRef

from pmk_net.knowledge.replica import Replica
from pmk_net.vocab import graph_iri
from pmk_net.wire.codec import pack
from pmk_net.wire.messages import Delta, KeyedDelta
from tests.property.test_keyed_snapshot import objects as any_object, outcome
from tests.reference import graph_hash

WORLD = "keyed"
IRIS = [f"http://x/{c}" for c in "abc"]
FUNCTIONAL = "http://x/c"
good_object = st.sampled_from(IRIS) | st.integers(-3, 3) | st.floats(-2, 2).map(lambda f: round(f, 1)) | \
    st.sampled_from([["x"], ["x", None, "en"], ["1", "http://www.w3.org/2001/XMLSchema#integer"], True])
good_triple = st.tuples(st.sampled_from(IRIS), st.sampled_from(IRIS + [FUNCTIONAL] * 3), good_object).map(list)
bad_triple = st.tuples(st.sampled_from(IRIS + ["_:b", "rel", 1]), st.sampled_from(IRIS + [None]), any_object).map(list) | \
    st.sampled_from([[], ["a", "b"], "t", 3])


@st.composite
def payloads(draw):
    """Two writers' deltas as sent (one of them perhaps "me", which the replica did not write),
    in some delivery order, with duplicates, some of them malformed."""
    out = []
    for writer in draw(st.lists(st.sampled_from(["w1", "w2", "me"]), min_size=1, max_size=2, unique=True)):
        held: list = []
        for seq in range(1, draw(st.integers(1, 6)) + 1):
            add = draw(st.lists(good_triple, max_size=3))
            if held and draw(st.booleans()):  # assert again what it holds (a functional value's time moves on)
                add += draw(st.lists(st.sampled_from(held), max_size=2))
            remove = draw(st.lists(st.sampled_from(held), max_size=2)) if held and draw(st.booleans()) else []
            held += add
            msg = {"v": 1, "agent": writer, "seq": seq, "time_ns": draw(st.integers(1, 30)),
                   "graph": graph_iri(WORLD, writer), "add": add, "remove": remove}
            if draw(st.integers(0, 5)) == 0:  # malformed: a bad triple, field or envelope
                field, value = draw(st.sampled_from([
                    ("add", None), ("add", "x"), ("remove", 3), ("seq", 0), ("seq", "1"), ("time_ns", -1),
                    ("agent", "Bad!"), ("graph", "not an iri"), ("graph", graph_iri("other", writer)), ("v", 2),
                    ("source", 5), ("source", {"sensor": "rel"})]))
                if draw(st.booleans()):
                    msg["add"] = add + [draw(bad_triple)]
                else:
                    msg[field] = value
            out.append(pack(msg))
    return draw(st.permutations(out + draw(st.lists(st.sampled_from(out), max_size=2))))


def _state(r: Replica):
    return (r.vv(), r.hashes(), {w: r.triples(w) for w in r.writers}, len(r.terms), set(r.merged.graph),
            r.gaps(), Counter(r.history.all()), {w: {s: r.log(w, s, s) for s in range(1, 8)} for w in r.writers})


@settings(max_examples=80, deadline=None)
@given(payloads())
def test_keyed_decode_and_offer_is_the_rdflib_path(sent):
    a, b = (Replica(WORLD, "me", functional=[URIRef(FUNCTIONAL)]) for _ in range(2))
    seen = []
    b.observers.append(lambda d: seen.append(d.to_delta() if isinstance(d, KeyedDelta) else d))
    applied = []
    a.observers.append(applied.append)
    for payload in sent:
        plain, keyed = outcome(lambda: Delta.from_msgpack(payload)), outcome(lambda: KeyedDelta.from_msgpack(payload))
        assert plain[0] == keyed[0] and (plain[0] == "ok" or plain[1] == keyed[1]), (plain, keyed)
        if plain[0] != "ok":
            continue
        assert keyed[1].to_delta() == plain[1]
        was = _state(b)
        oa, ob = outcome(lambda: a.offer(plain[1], payload)), outcome(lambda: b.offer(keyed[1], payload))
        assert oa[0] == ob[0] and (oa[0] != "ok" or (oa[1].status, oa[1].gap) == (ob[1].status, ob[1].gap)), (oa, ob)
        if ob[0] != "ok":
            assert _state(b) == was  # refused (an impersonation of "me"), nothing changed
        assert _state(a) == _state(b)
    assert seen == applied
    for w in b.vv():
        assert b.hashes()[w] == graph_hash(_wire_triples(b, w))


def _wire_triples(r: Replica, writer: str) -> list:
    from pmk_net.wire.codec import encode_triple
    return [encode_triple(t) for t in r.triples(writer)]
