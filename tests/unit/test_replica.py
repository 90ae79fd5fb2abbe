"""The replica (PROTOCOL.md §4, §6): seq order, duplicates, held deltas and gaps, wrong writers,
the merged view's functional properties, snapshots, and that a rejected delta changes nothing."""

from __future__ import annotations

import pytest
from rdflib import Literal, URIRef
from rdflib.namespace import XSD

from pmk_net.errors import ProtocolError, WrongWriter
from pmk_net.knowledge import Impersonation, Replica
from pmk_net.vocab import PMK, graph_iri
from pmk_net.wire import Delta
from pmk_net.wire.codec import encode_triple
from tests import reference

W = "lab"
GLASS = URIRef("https://w3id.org/pmk-net/world/lab/glass")
BOX = URIRef("https://w3id.org/pmk-net/world/lab/box")


def fact(i: int):
    return (GLASS, PMK.note, Literal(f"n{i}"))


def x(value: float):
    return (GLASS, PMK.positionX, Literal(repr(value), datatype=XSD.double))


def writer_deltas(name: str, n: int, start_time: int = 1000):
    w = Replica(W, name)
    return w, [w.commit(add=[fact(i)], time_ns=start_time + i) for i in range(n)]


def state(r: Replica):
    return r.vv(), r.hashes(), set(r.merged.graph)


def test_in_order_deltas_apply_and_hashes_match_the_reference():
    w, ds = writer_deltas("yumi", 5)
    r = Replica(W, "tiago")
    for d in ds:
        assert r.offer(d).status == "applied"
    assert r.vv() == {"yumi": 5}
    assert r.hashes()["yumi"] == reference.graph_hash([encode_triple(t) for t in w.triples("yumi")])


def test_early_deltas_are_held_and_the_gap_reported_then_drained():
    _, ds = writer_deltas("yumi", 5)
    r = Replica(W, "tiago")
    offer = r.offer(ds[3])
    assert offer.status == "held" and offer.gap == (1, 3)
    assert r.vv() == {} and r.gaps() == {"yumi": (1, 3)}
    r.offer(ds[0])
    assert r.gaps() == {"yumi": (2, 3)}
    r.offer(ds[2])
    offer = r.offer(ds[1])
    assert [d.seq for d in offer.applied] == [2, 3, 4] and offer.gap is None
    assert r.vv() == {"yumi": 4}


def test_duplicates_are_dropped():
    _, ds = writer_deltas("yumi", 2)
    r = Replica(W, "tiago")
    r.offer(ds[0]); r.offer(ds[1])
    before = state(r)
    assert r.offer(ds[0]).status == "duplicate"
    assert state(r) == before


def test_a_delta_for_another_writers_graph_is_rejected_and_changes_nothing():
    r = Replica(W, "tiago")
    before = state(r)
    bad = Delta(agent="yumi", seq=1, time_ns=1, graph=graph_iri(W, "tiago"), add=(fact(1),))
    with pytest.raises(WrongWriter, match="expected .*graph/yumi"):
        r.offer(bad)
    assert state(r) == before


def test_a_delta_in_this_agents_name_that_it_did_not_write_is_impersonation():
    r = Replica(W, "yumi")
    r.commit(add=[fact(0)])
    forged = Delta(agent="yumi", seq=2, time_ns=5, graph=graph_iri(W, "yumi"), add=(fact(9),))
    before = state(r)
    with pytest.raises(Impersonation):
        r.offer(forged)
    assert state(r) == before
    assert r.offer(r.log("yumi")[0]).status == "duplicate"  # its own echo is fine


def test_a_seq_far_beyond_any_gap_is_rejected():
    r = Replica(W, "tiago")
    far = Delta(agent="yumi", seq=10**9, time_ns=5, graph=graph_iri(W, "yumi"), add=(fact(1),))
    with pytest.raises(ProtocolError, match="far beyond"):
        r.offer(far)
    assert r.gaps() == {}


def test_remove_applies_before_add_in_one_delta():
    r = Replica(W, "yumi")
    d = r.commit(add=[fact(1)], remove=[fact(1)])
    assert fact(1) in r.triples("yumi") and d.seq == 1


def test_functional_property_most_recent_wins_and_ties_go_to_the_first_name():
    a, b = Replica(W, "alpha", functional=[PMK.positionX]), Replica(W, "beta", functional=[PMK.positionX])
    da = a.commit(add=[x(1.0)], time_ns=100)
    db = b.commit(add=[x(2.0)], time_ns=200)
    r = Replica(W, "zeta", functional=[PMK.positionX])
    r.offer(db); r.offer(da)
    assert set(r.merged.graph.objects(GLASS, PMK.positionX)) == {x(2.0)[2]}
    # a later value from alpha replaces beta's
    da2 = a.commit(add=[x(3.0)], remove=[x(1.0)], time_ns=300)
    r.offer(da2)
    assert set(r.merged.graph.objects(GLASS, PMK.positionX)) == {x(3.0)[2]}
    # a tie: the writer whose name sorts first
    tie_a = Replica(W, "alpha", functional=[PMK.positionX]).commit(add=[x(5.0)], time_ns=7)
    tie_b = Replica(W, "beta", functional=[PMK.positionX]).commit(add=[x(6.0)], time_ns=7)
    for order in ([tie_a, tie_b], [tie_b, tie_a]):
        q = Replica(W, "q", functional=[PMK.positionX])
        for d in order:
            q.offer(d)
        assert set(q.merged.graph.objects(GLASS, PMK.positionX)) == {x(5.0)[2]}


def test_retracting_the_winner_reveals_the_runner_up():
    a, b = Replica(W, "alpha", functional=[PMK.positionX]), Replica(W, "beta", functional=[PMK.positionX])
    r = Replica(W, "r", functional=[PMK.positionX])
    r.offer(a.commit(add=[x(1.0)], time_ns=100))
    r.offer(b.commit(add=[x(2.0)], time_ns=200))
    r.offer(b.commit(remove=[x(2.0)], time_ns=300))
    assert set(r.merged.graph.objects(GLASS, PMK.positionX)) == {x(1.0)[2]}


def test_non_functional_facts_stay_while_any_writer_holds_them():
    a, b = Replica(W, "alpha"), Replica(W, "beta")
    r = Replica(W, "r")
    t = (GLASS, PMK.on, BOX)
    r.offer(a.commit(add=[t])); r.offer(b.commit(add=[t]))
    r.offer(a.commit(remove=[t]))
    assert t in r.merged.graph
    r.offer(b.commit(remove=[t]))
    assert t not in r.merged.graph


def test_history_keeps_when_a_fact_began_and_stopped():
    a = Replica(W, "alpha")
    r = Replica(W, "r")
    t = (GLASS, PMK.on, BOX)
    r.offer(a.commit(add=[t], time_ns=10))
    r.offer(a.commit(remove=[t], time_ns=20))
    r.offer(a.commit(add=[t], time_ns=30))
    assert r.history.intervals(t) == [(10, 20), (30, None)]


def test_snapshot_brings_a_joiner_to_the_same_state_and_keeps_functional_times():
    a = Replica(W, "alpha", functional=[PMK.positionX])
    b = Replica(W, "beta", functional=[PMK.positionX])
    src = Replica(W, "src", functional=[PMK.positionX])
    src.offer(b.commit(add=[x(2.0)], time_ns=200))
    src.offer(a.commit(add=[x(1.0), fact(1)], time_ns=300))
    src.commit(add=[fact(2)])
    joiner = Replica(W, "joiner", functional=[PMK.positionX])
    from pmk_net.wire import Snapshot
    joiner.load_snapshot(Snapshot.from_msgpack(src.snapshot().to_msgpack()))
    assert state(joiner) == state(src)


def test_a_restarted_agent_adopts_its_own_graph_from_a_snapshot_and_continues_its_seq():
    yumi = Replica(W, "yumi")
    for i in range(3):
        yumi.commit(add=[fact(i)])
    peer = Replica(W, "peer")
    for d in yumi.log("yumi"):
        peer.offer(d)
    reborn = Replica(W, "yumi")
    reborn.load_snapshot(peer.snapshot())
    d = reborn.commit(add=[fact(9)])
    assert d.seq == 4 and peer.offer(d).status == "applied"
    assert peer.hashes() == reborn.hashes()


def test_a_snapshot_never_rolls_a_writer_back():
    _, ds = writer_deltas("yumi", 3)
    r = Replica(W, "r")
    for d in ds:
        r.offer(d)
    old = Replica(W, "old")
    old.offer(ds[0])
    before = state(r)
    r.load_snapshot(old.snapshot())
    assert state(r) == before


def test_log_serves_the_requested_range_in_order():
    w, ds = writer_deltas("yumi", 6)
    assert [d.seq for d in w.log("yumi", 2, 4)] == [2, 3, 4]
    assert [d.seq for d in w.log("yumi", 5)] == [5, 6]
    assert w.log("nobody") == []
