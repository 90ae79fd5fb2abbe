"""Membership, statistics, log ranges and the runtime's own predicates (no network)."""

from __future__ import annotations

import pytest
from rdflib import Graph, Literal, URIRef

from pmk_net.agent.answering import Answerer
from pmk_net.agent.membership import Membership
from pmk_net.agent.serving import _range
from pmk_net.agent.stats import Stats, reason_of
from pmk_net.errors import BadArguments, BadTerm, PayloadTooLarge, ProtocolError, WrongWriter
from pmk_net.knowledge.replica import Impersonation, Replica
from pmk_net.vocab import graph_iri
from pmk_net.wire import Delta


@pytest.mark.parametrize("exc, reason", [
    (ProtocolError("x"), "protocol_error"), (BadTerm("t", 1), "bad_term"),
    (WrongWriter("w"), "wrong_writer"), (PayloadTooLarge(9, 8), "payload_too_large"),
    (Impersonation("i"), "impersonation")])
def test_rejections_are_counted_by_the_error_name(exc, reason):
    s = Stats()
    assert reason_of(exc) == reason
    s.reject("delta", exc)
    s.reject("delta", exc)
    assert s.to_wire()["rejected"] == {f"delta/{reason}": 2} and s.to_wire()["rejected_total"] == 2


def test_membership_marks_departed_and_unknown_writers():
    m = Membership("a", 1)
    m.seen("b", True, 2)
    m.seen("c", True, 3)
    m.seen("c", False, 9)
    assert m.alive() == ["a", "b"]
    assert m.get("c").left_ns == 9 and m.get("c").since_ns == 3
    assert m.absent(["a", "b", "c", "x"]) == ["c", "x"]
    assert m.describe_absent(["b", "c", "x"]).endswith("c (departed), x (not a live member)")
    assert m.describe_absent(["a", "b"]) is None
    m.seen("c", True, 20)
    assert m.get("c").alive and m.get("c").left_ns is None and m.get("c").since_ns == 20
    m.seen("a", False, 30)  # its own token's echo never makes an agent depart from itself
    assert "a" in m.alive()


@pytest.mark.parametrize("params, last, expected", [
    ({}, 7, (1, 7)), ({"from": "3"}, 7, (3, 7)), ({"from": "2", "to": "4"}, 7, (2, 4)),
    ({"to": "99"}, 7, (1, 7)), ({"from": "9"}, 7, (9, 7))])
def test_log_ranges(params, last, expected):
    assert _range(params, last) == expected


@pytest.mark.parametrize("params", [{"from": "x"}, {"from": "0"}, {"to": "-1"}, {"from": "5", "to": "4"}])
def test_bad_log_ranges(params):
    with pytest.raises(BadArguments):
        _range(params, 7)


def _answerer() -> Answerer:
    r = Replica("w", "me")
    r.commit(add=[(URIRef("http://x/s"), URIRef("http://x/p"), Literal(1))])
    r.offer(Delta(agent="gone", seq=1, time_ns=5, graph=graph_iri("w", "gone"),
                  add=((URIRef("http://x/t"), URIRef("http://x/p"), Literal(2)),)))
    m = Membership("me")
    m.seen("gone", True, 1)
    m.seen("gone", False, 2)
    return Answerer("w", "me", r, Graph(), m, Stats())


def test_stats_predicate_reports_the_replica_and_the_explanation_marks_departed_writers():
    a = _answerer()
    reply = a.answer("stats", {})
    row = reply.answers[0]
    assert row["vv"] == {"gone": 1, "me": 1} and row["triples"] == 2
    assert reply.vv == {"gone": 1, "me": 1}
    assert reply.explanation[-1].endswith("gone (departed)")
    with pytest.raises(BadArguments):
        a.answer("stats", {"x": 1})


def test_errors_become_section_5_replies_and_records():
    a = _answerer()
    reply, err, record, exc = a.handle("no-such", {})
    assert reply is None and err.error == "unknown_predicate" and "stats" in err.message
    assert record.error["error"] == "unknown_predicate" and record.reply is None
    reply, err, record, exc = a.handle("sparql", {"query": "ASK { ?s <http://x/p> 2 }"})
    assert err is None and reply.answers == [{"boolean": True}] and record.reply["answers"] == reply.answers


def test_the_digest_names_the_release_whether_loaded_here_or_given():
    from pmk_net.agent.loading import EMPTY_ONTOLOGY_HASH, load_knowledge_base
    from pmk_net.knowledge.ontology import load_ontology, ontology_hash

    given = load_ontology()
    _, h_given, functional = load_knowledge_base(given)
    _, h_loaded, _ = load_knowledge_base()
    assert h_given == h_loaded == ontology_hash() and functional
    _, h_empty, none = load_knowledge_base(Graph())
    assert h_empty == EMPTY_ONTOLOGY_HASH and none == frozenset()
    given.add((URIRef("http://x/a"), URIRef("http://x/b"), Literal(1)))
    assert load_knowledge_base(given)[1] not in (ontology_hash(), EMPTY_ONTOLOGY_HASH)
