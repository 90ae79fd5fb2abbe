"""The keyed snapshot path (issue 16): ``KeyedSnapshot.from_msgpack`` + ``load_snapshot`` gives
the replica that ``Snapshot.from_msgpack`` + ``load_snapshot`` gives — the same §6 hashes (and
those of tests/reference.py, read from the wire values alone), the same triples per writer, the
same merged graph and term count — on generated snapshots; a malformed one is refused by both
with the same error, and leaves the replica as it was."""

from __future__ import annotations

import math

from hypothesis import example, given, settings, strategies as st

from pmk_net.errors import PmkError
from pmk_net.knowledge.replica import Replica
from pmk_net.knowledge.terms import key_of
from pmk_net.vocab import graph_iri
from pmk_net.wire.codec import decode_key, decode_term, pack
from pmk_net.wire.messages import KeyedSnapshot, Snapshot
from tests.reference import graph_hash

XSD = "http://www.w3.org/2001/XMLSchema#"
WORLD = "keyed"
IRIS = [f"http://x/{c}" for c in "abcde"] + ["urn:x:f", "http://x/a b", "_:b0", "rel", "http://x/\"q"]
FUNCTIONAL = "http://x/c"
DATATYPES = [XSD + t for t in ("double", "integer", "boolean", "string", "float", "decimal", "date")] + \
    ["http://x/dt", "not an iri"]

lexical = st.sampled_from(["1", "01", "-2", "1.5", "1e3", "true", "0", "NaN", "INF", "x", "", 'a"b\\c\nd', "é"]) | st.text(max_size=4)
objects = st.one_of(
    st.sampled_from(IRIS), st.integers(-(1 << 63), (1 << 64) - 1), st.booleans(),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-4, 4).map(lambda f: round(f, 1)),
    st.tuples(lexical).map(list),
    st.tuples(lexical, st.sampled_from(DATATYPES)).map(list),
    st.tuples(lexical, st.none(), st.sampled_from(["en", "EN-gb", "fr", "", "e n", "x1"])).map(list),
    st.sampled_from([None, [], [1], ["a", 2], ["a", None, None], {"a": 1}, [None, "x"]]),
)
subjects = st.sampled_from(IRIS) | st.sampled_from([1, None, ["x"]])
triples = st.lists(st.tuples(subjects, subjects, objects).map(list) | st.sampled_from([[], ["a", "b"], "t", 3]),
                   max_size=12)
writers = st.sampled_from(["w1", "w2", "me", "Bad!"])


@st.composite
def snapshots(draw):
    graphs, vv, times = {}, {}, {}
    for w in draw(st.lists(writers, max_size=3, unique=True)):
        g = graph_iri(WORLD, w) if w != "Bad!" else draw(st.sampled_from(["http://x/g", "nope", graph_iri("other", "w1")]))
        ts = draw(triples)
        graphs[g] = ts
        if draw(st.booleans()):
            vv[w] = draw(st.integers(0, 5))
        if draw(st.booleans()):
            times[g] = [draw(st.integers(0, 9)) for _ in ts]
    msg = {"v": 1, "agent": draw(st.sampled_from(["peer", "me", "Bad!"])), "vv": vv, "graphs": graphs}
    if times:
        msg["times"] = times
    return msg


def outcome(fn):
    """("ok", what ``fn`` returns), or the PmkError it raised as (its class name, its message)."""
    try:
        return "ok", fn()
    except PmkError as exc:
        return type(exc).__name__, str(exc)


def _state(r: Replica):
    return (r.vv(), r.hashes(), {w: r.triples(w) for w in r.writers}, len(r.terms),
            set(r.merged.graph), r.gaps())


def _replica() -> Replica:
    from rdflib import URIRef
    return Replica(WORLD, "me", functional=[URIRef(FUNCTIONAL)])


@settings(max_examples=200, deadline=None)
@given(st.one_of(objects, st.sampled_from(IRIS)))
def test_a_key_decoded_is_the_key_of_the_term_decoded(value):
    got, want = outcome(lambda: decode_key(value)), outcome(lambda: key_of(decode_term(value)))
    assert got == want


@settings(max_examples=300, deadline=None)
@given(snapshots(), st.lists(st.tuples(st.sampled_from(IRIS[:5]), st.sampled_from(IRIS[:5]),
                                       st.floats(0, 3).map(lambda f: round(f, 1))), max_size=6))
@example({"v": 1, "agent": "peer", "vv": {"w1": 2, "me": 1},
          "graphs": {graph_iri(WORLD, "w1"): [["http://x/a", "http://x/c", 1.5], ["http://x/a", "http://x/c", 2],
                                              ["http://x/a", "http://x/b", ["x", None, "EN-gb"]],
                                              ["http://x/a", "http://x/b", ["1", XSD + "integer"]],
                                              ["http://x/a", "http://x/b", 1], ["http://x/a", "http://x/b", 1]],
                     graph_iri(WORLD, "me"): [["http://x/b", "http://x/c", "http://x/a"]]},
          "times": {graph_iri(WORLD, "w1"): [1, 5, 2, 3, 4, 4]}},
         [("http://x/a", "http://x/c", 0.5)])
def test_keyed_decode_and_load_is_the_rdflib_path(msg, before):
    from rdflib import Literal, URIRef
    payload = pack(msg)
    plain, keyed = outcome(lambda: Snapshot.from_msgpack(payload)), outcome(lambda: KeyedSnapshot.from_msgpack(payload))
    assert plain[0] == keyed[0] and (plain[0] == "ok" or plain[1] == keyed[1])
    if plain[0] != "ok":
        return
    a, b = _replica(), _replica()
    for r in (a, b):  # something of its own and of a peer first, so a load replaces and releases
        r.commit(add=[(URIRef(s), URIRef(p), Literal(o)) for s, p, o in before], time_ns=3)
    was = _state(a)
    la, lb = outcome(lambda: a.load_snapshot(plain[1])), outcome(lambda: b.load_snapshot(keyed[1]))
    assert la[0] == lb[0] and (la[0] != "ok" or la[1] == lb[1]), (la, lb)
    assert _state(a) == _state(b)
    if la[0] != "ok":
        assert _state(b) == was  # refused, nothing changed
        return
    for w, seq in keyed[1].vv.items():
        if seq > 0 and w != "me":
            assert b.hashes()[w] == graph_hash(msg["graphs"].get(graph_iri(WORLD, w), []))


def test_the_float_keys_are_the_lexical_forms():
    assert decode_key(0.1) == "\x020.1" and decode_key(math.inf) == "\x02INF" and decode_key(True) == "\x04true"

