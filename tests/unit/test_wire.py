"""The msgpack codec of PROTOCOL.md §3–5: valid records round-trip, malformed ones are rejected
with a message that says what was wrong."""

from __future__ import annotations

import msgpack
import pytest
from rdflib import Literal, URIRef
from rdflib.namespace import XSD

from pmk_net.errors import BadName, BadTerm, PayloadTooLarge, ProtocolError, UnsupportedVersion
from pmk_net.wire import Delta, Digest, QueryRequest, Snapshot, canonical_line, decode_term, encode_term
from pmk_net.wire.codec import unpack
from tests import reference

G = "https://w3id.org/pmk-net/world/t/graph/yumi"
S, P = "https://w3id.org/pmk-net/world/t/glass", "https://w3id.org/pmk-net/pmk#mass"


def wire_delta(**over):
    msg = {"v": 1, "agent": "yumi", "seq": 1, "time_ns": 10, "graph": G,
           "add": [[S, P, 0.15]], "remove": []}
    msg.update(over)
    return msgpack.packb({k: v for k, v in msg.items() if v is not ...}, use_bin_type=True)


def test_native_values_map_to_the_xsd_types_of_section_3():
    assert decode_term(3) == Literal("3", datatype=XSD.integer)
    assert decode_term(True).datatype == XSD.boolean and str(decode_term(True)) == "true"
    assert str(decode_term(0.1)) == "0.1" and decode_term(0.1).datatype == XSD.double
    assert decode_term(["x"]) == Literal("x")
    assert decode_term(["x", str(XSD.string)]) == Literal("x")
    assert decode_term(["hola", None, "es"]) == Literal("hola", lang="es")
    assert decode_term(S) == URIRef(S)


@pytest.mark.parametrize("value", [float("inf"), float("-inf"), float("nan"), 1e-300, 123456789.125, -0.0])
def test_special_and_extreme_floats_keep_their_lexical_form(value):
    term = decode_term(value)
    assert canonical_line((URIRef(S), URIRef(P), term)) == reference.line([S, P, value])
    again = encode_term(term)
    assert (again != again and value != value) or again == value


def test_a_non_canonical_lexical_form_survives_the_round_trip():
    term = decode_term(["1.50", str(XSD.double)])
    assert str(term) == "1.50" and encode_term(term) == ["1.50", str(XSD.double)]


@pytest.mark.parametrize("payload, fragment", [
    (wire_delta(v=2), "unsupported protocol version 2"),
    (wire_delta(v=...), "no 'v' field"),
    (wire_delta(seq=...), "missing field 'seq'"),
    (wire_delta(seq=0), "'seq'"),
    (wire_delta(seq="3"), "'seq' must be"),
    (wire_delta(agent="Bad Name"), "invalid agent"),
    (wire_delta(add=[["_:b0", P, 1]]), "blank node"),
    (wire_delta(add=[[S, P, "_:b1"]]), "blank node"),
    (wire_delta(add=[[S, P]]), "triple"),
    (wire_delta(add=[[1, P, 1]]), "subject"),
    (wire_delta(add=[[S, "not an iri", 1]]), "absolute IRI"),
    (wire_delta(add=[[S, P, {"x": 1}]]), "not an RDF term"),
    (wire_delta(add=[[S, P, ["abc", str(XSD.integer)]]]), "ill-typed"),
    (wire_delta(add=[[S, P, ["x", None, "not a tag!"]]]), "language tag"),
    (wire_delta(add="nope"), "list of triples"),
    (wire_delta(graph=5), "'graph' must be"),
    (wire_delta(source="camera"), "'source' must be a map"),
    (b"\xc1\xff garbage", "not valid msgpack"),
    (msgpack.packb([1, 2, 3]), "must be a msgpack map"),
])
def test_malformed_deltas_are_rejected_with_what_was_wrong(payload, fragment):
    with pytest.raises((ProtocolError, BadName)) as info:
        Delta.from_msgpack(payload)
    assert fragment in str(info.value)


def test_an_oversized_payload_is_rejected_before_decoding():
    with pytest.raises(PayloadTooLarge, match="exceeds the limit"):
        unpack(b"\x80" * 100, limit=10)


def test_version_errors_name_both_versions():
    with pytest.raises(UnsupportedVersion, match=r"version 7 \(expected 1\)"):
        Delta.from_msgpack(wire_delta(v=7))


def test_digest_snapshot_and_query_round_trip():
    d = Digest(agent="yumi", time_ns=5, ontology="ab" * 32, vv={"yumi": 3}, hashes={"yumi": "0" * 64})
    assert Digest.from_msgpack(d.to_msgpack()) == d
    t = (URIRef(S), URIRef(P), Literal("0.15", datatype=XSD.double))
    snap = Snapshot(agent="yumi", vv={"yumi": 3}, graphs={G: (t,)}, times={G: (42,)})
    assert Snapshot.from_msgpack(snap.to_msgpack()) == snap
    q = QueryRequest(args={"artifact": "glass"})
    assert QueryRequest.from_msgpack(q.to_msgpack()) == q
    with pytest.raises(ProtocolError, match="64 lower-case hex"):
        Digest.from_msgpack(msgpack.packb({"v": 1, "agent": "a", "time_ns": 1, "ontology": "x",
                                           "vv": {}, "hashes": {"a": "XYZ"}}))


def test_bad_terms_name_the_role_they_played():
    with pytest.raises(BadTerm, match="subject must be an IRI"):
        Delta.from_msgpack(wire_delta(add=[[["lit"], P, 1]]))


@pytest.mark.parametrize("value", [0, -7, 2**62, 0.25, -1e-9, float("inf"), float("nan")])
def test_fast_number_literals_equal_rdflibs_own(value):
    from pmk_net.wire.codec import float_lexical
    term = decode_term(value)
    lex = float_lexical(value) if isinstance(value, float) else str(value)
    slow = Literal(lex, datatype=XSD.double if isinstance(value, float) else XSD.integer, normalize=False)
    assert term == slow and hash(term) == hash(slow) and term.datatype == slow.datatype
    assert (term.value == slow.value) or (value != value)
    assert term.language is None and not term.ill_typed
