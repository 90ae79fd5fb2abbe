"""Property tests of the codec: any valid delta round-trips; canonical lines and hashes agree
with the independent reference of tests/reference.py."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st

from pmk_net.wire import Delta, canonical_line, decode_triple, encode_triple
from pmk_net.wire.codec import hex256, triple_hash
from tests import reference
from tests.strategies import wire_triples

G = "https://w3id.org/pmk-net/world/t/graph/w1"


@settings(max_examples=300, deadline=None)
@given(st.lists(wire_triples, max_size=8), st.lists(wire_triples, max_size=4),
       st.integers(min_value=1, max_value=2**63), st.integers(min_value=0, max_value=2**63),
       st.one_of(st.none(), st.text(max_size=10)))
def test_any_valid_delta_round_trips(add, remove, seq, time_ns, note):
    import msgpack
    msg = {"v": 1, "agent": "w1", "seq": seq, "time_ns": time_ns, "graph": G, "add": add, "remove": remove}
    if note is not None:
        msg["source"] = {"note": note}
    d = Delta.from_msgpack(msgpack.packb(msg, use_bin_type=True))
    again = Delta.from_msgpack(d.to_msgpack())
    assert again == d
    assert [canonical_line(t) for t in again.add] == [reference.line(t) for t in add]


@settings(max_examples=300, deadline=None)
@given(wire_triples)
def test_canonical_line_matches_the_reference(t):
    triple = decode_triple(t)
    assert canonical_line(triple) == reference.line(t)
    assert canonical_line(decode_triple(encode_triple(triple))) == reference.line(t)


@settings(max_examples=100, deadline=None)
@given(st.lists(wire_triples, max_size=20))
def test_graph_hash_matches_the_reference(ts):
    triples = {decode_triple(t) for t in ts}
    assert hex256(sum(triple_hash(t) for t in triples)) == reference.graph_hash(ts)
