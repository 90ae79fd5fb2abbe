"""Properties of the rebuild's wire-form deltas: whatever the payloads (other encodings of the
same terms, bad terms, duplicates, any delivery order), the rebuild rejects what the codec
rejects and ends where a replica fed the same payloads ends."""

from __future__ import annotations

import msgpack
from hypothesis import HealthCheck, given, settings, strategies as st
from rdflib.namespace import XSD

from pmk_net.errors import PmkError
from pmk_net.knowledge.replica import Replica
from pmk_net.recording.load import Recording
from pmk_net.recording.mcapio import RecordingWriter
from pmk_net.recording.rebuild import state_at
from pmk_net.recording.wiredelta import WireDecoder
from pmk_net.transport import keys
from pmk_net.vocab import graph_iri
from pmk_net.wire import Delta
from pmk_net.wire.codec import triple_hash

W = "props"
X = str(XSD)
iris = st.sampled_from(["http://a/s1", "http://a/s2", "http://a/p", "http://a/q", "urn:x:y"])
objects = st.one_of(
    st.integers(-3, 3), st.integers(-2**63, 2**64 - 1), st.booleans(), st.floats(width=64),
    st.sampled_from([0.0, -0.0, 0.5, 1.0, float("inf"), float("nan")]),
    iris, st.sampled_from(["x", "y"]).map(lambda s: [s]),
    st.sampled_from([["x", X + "string"], ["1", X + "integer"], ["0.5", X + "double"], ["true", X + "boolean"],
                     ["x", None, "en"], ["x", None, "EN"], ["01", X + "integer"], ["nope", X + "integer"],
                     ["x", None, "bad tag"], "_:b1", "not an iri", [["x"]], None, ["x", 3]]))
subjects = st.one_of(iris, iris, iris, st.sampled_from([["http://a/s1"], 5, None]))
triples = st.one_of(st.lists(st.tuples(subjects, iris, objects).map(list), max_size=4),
                    st.sampled_from([[["http://a/s1", "http://a/p"]], ["abc"], [{"a": 1}]]))


@given(st.lists(triples, min_size=1, max_size=6))
@settings(max_examples=150, deadline=None)
def test_the_wire_decoder_accepts_exactly_what_the_codec_accepts(adds):
    dec = WireDecoder()
    for i, add in enumerate(adds, 1):
        payload = msgpack.packb({"v": 1, "agent": "a", "seq": i, "time_ns": i, "graph": graph_iri(W, "a"),
                                 "add": add, "remove": []})
        try:
            expected = Delta.from_msgpack(payload)
        except PmkError as exc:
            try:
                dec.delta(payload)
            except PmkError as mine:
                assert type(mine) is type(exc)
            else:
                raise AssertionError(f"the codec rejects {add} ({exc}) but the wire decoder accepts it")
            continue
        wd = dec.delta(payload)
        assert dec.to_delta(wd) == expected
        assert [dec.hash(k) for k in wd.add] == [triple_hash(t) for t in expected.add]


@given(st.lists(st.tuples(st.sampled_from("ab"), triples, triples), min_size=1, max_size=8),
       st.randoms(use_true_random=False))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_a_rebuild_ends_where_a_replica_fed_the_same_payloads_ends(tmp_path_factory, steps, rnd):
    seqs, payloads = {"a": 0, "b": 0}, []
    for agent, add, remove in steps:
        seqs[agent] += 1
        payloads.append((agent, msgpack.packb({"v": 1, "agent": agent, "seq": seqs[agent], "time_ns": len(payloads) + 1,
                                               "graph": graph_iri(W, agent), "add": add, "remove": remove})))
    payloads += rnd.sample(payloads, min(2, len(payloads)))  # duplicates
    rnd.shuffle(payloads)  # any delivery order
    path = tmp_path_factory.mktemp("p") / "r.mcap"
    w = RecordingWriter(path, world=W)
    for t, (agent, p) in enumerate(payloads, 1):
        w.write(keys.delta(W, agent), p, t)
    w.finish()
    replica = Replica(W, "observer")
    for agent, p in payloads:
        try:
            replica.offer(Delta.from_msgpack(p))
        except PmkError:
            pass
    state = state_at(Recording.load(path), len(payloads))
    assert state.vv() == replica.vv() and state.hashes() == replica.hashes()
    for agent in "ab":
        assert state.triples(agent) == replica.triples(agent)
