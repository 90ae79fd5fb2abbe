"""The query path off the loop (issue 16): the query process answers as rdflib's SPARQL does,
sees every change made before a query, stops a query over its budget by restarting, and the
budget arguments are checked and capped."""

from __future__ import annotations

import queue
import random
import threading
import time
from collections import Counter

import pytest
from rdflib import Graph, Literal, URIRef

from pmk_net.agent.answering import Answerer, Limits, budget_of
from pmk_net.agent.membership import Membership
from pmk_net.agent.stats import Stats
from pmk_net.agent.worker import LoopClock, SparqlWorker
from pmk_net.errors import BadArguments
from pmk_net.knowledge.budget import Budget, BudgetExceeded
from pmk_net.knowledge.history import FactHistory
from pmk_net.knowledge.merged import MergedView
from pmk_net.knowledge.oxstore import FactStore
from pmk_net.knowledge.replica import Replica
from pmk_net.reasoning import sparql
from pmk_net.reasoning.context import Context
from pmk_net.reasoning.temporal import relation_intervals
from pmk_net.reasoning.geometry import Tolerances
from pmk_net.vocab import IOC, PMK, RDF, RDFS, XSD
from pmk_net.wire.codec import encode_triple

X = "http://x/"
QUERIES = [
    "SELECT ?s ?o WHERE { ?s <http://x/p0> ?o }",
    "SELECT ?s WHERE { ?s a ?c . ?c rdfs:subClassOf pmk:Artifact }",
    "SELECT ?s ?m WHERE { ?s <http://x/p1> ?m FILTER(?m > 0.5) }",
    "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }",
    "SELECT ?o WHERE { ?s <http://x/p2> ?o } ORDER BY ?o",
    "SELECT DISTINCT ?p WHERE { ?s ?p ?o }",
    "ASK { ?s <http://x/p0> ?o . ?o <http://x/p0> ?s }",
]


def _layout(seed: int) -> tuple[Graph, Graph, list]:
    rng = random.Random(seed)
    onto, facts = Graph(), Graph()
    onto.add((IOC.Cup, RDFS.subClassOf, PMK.Artifact))
    onto.add((IOC.Box, RDFS.subClassOf, PMK.Artifact))
    things = [URIRef(f"{X}t{i}") for i in range(rng.randint(3, 12))]
    triples = []
    for t in things:
        triples.append((t, RDF.type, rng.choice([IOC.Cup, IOC.Box, PMK.Robot])))
        triples.append((t, URIRef(X + "p0"), rng.choice(things)))
        triples.append((t, URIRef(X + "p1"), Literal(round(rng.random(), 3))))
        triples.append((t, URIRef(X + "p2"), Literal(rng.choice(["red", "blue", "é\"x"]))))
        triples.append((t, URIRef(X + "p2"), Literal(rng.randint(-3, 3))))
    triples.append((IOC.Cup, RDFS.subClassOf, PMK.Artifact))  # in the facts and the ontology: seen once
    for t in triples:
        facts.add(t)
    return facts, onto, triples


def _rows(answers: list) -> Counter:
    return Counter(tuple(sorted((k, repr(v)) for k, v in row.items())) for row in answers)


@pytest.mark.parametrize("seed", range(6))
def test_the_query_process_answers_as_rdflib_does(seed):
    facts, onto, triples = _layout(seed)
    store = FactStore()
    store.load_ontology(onto.serialize(format="nt"))
    store.change([[1, *encode_triple(t)] for t in triples])
    ctx = Context("w", onto, facts)
    for q in QUERIES:
        want = sparql.run_query(ctx, q).answers
        got = store.run(q, sparql.prefixes("w"), 10_000)
        got = [{"boolean": got["boolean"]}] if got["kind"] == "ask" else got["rows"]
        assert _rows(got) == _rows(want), q
        if "ORDER BY" in q:
            assert got == want


def _worker(merged: MergedView, onto: str = "") -> tuple[SparqlWorker, queue.SimpleQueue]:
    """A worker whose ``post`` queue the test drains as a loop would."""
    posted: queue.SimpleQueue = queue.SimpleQueue()
    w = SparqlWorker(merged, onto, posted.put, "t")
    w.start()
    return w, posted


def _answer(w: SparqlWorker, posted: queue.SimpleQueue, text: str, budget_ms: float = 5000) -> tuple:
    box: list = []
    w.submit(text, {}, 100, Budget(budget_ms=budget_ms, max_rows=100), lambda r, e: box.append((r, e)))
    deadline = time.monotonic() + 30
    while not box:
        posted.get(timeout=max(0.01, deadline - time.monotonic()))()
    return box[0]


def test_the_query_process_sees_every_change_before_a_query_and_survives_a_hostile_one():
    merged = MergedView()
    merged.add("a", (URIRef(X + "s0"), URIRef(X + "p"), Literal(0)), 1)
    w, posted = _worker(merged)
    try:
        for i in range(1, 40):  # each query right after a change must see it
            merged.add("a", (URIRef(X + f"s{i}"), URIRef(X + "p"), Literal(i)), 1)
            w.pump()
            result, err = _answer(w, posted, "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }")
            assert err is None and result["rows"] == [{"n": i + 1}]
        pid = w.pid
        hostile = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"
        t0 = time.monotonic()
        result, err = _answer(w, posted, hostile, budget_ms=300)
        assert isinstance(err, BudgetExceeded) and "300 ms" in str(err)
        assert time.monotonic() - t0 < 15  # generous: the machine is shared
        merged.remove("a", (URIRef(X + "s0"), URIRef(X + "p"), Literal(0)), 2)  # while it restarts
        result, err = _answer(w, posted, "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }")
        assert err is None and result["rows"] == [{"n": 39}] and w.pid != pid and w.restarts == 1
    finally:
        w.close()
    assert w._proc.poll() is not None  # the process is gone


def test_a_cancelled_query_stops_and_the_others_are_answered():
    merged = MergedView()
    for i in range(30):
        merged.add("a", (URIRef(X + f"s{i}"), URIRef(X + "p"), Literal(i)), 1)
    w, posted = _worker(merged)
    try:
        box: list = []
        hostile = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l . ?m ?n2 ?o }"
        qid = w.submit(hostile, {}, 10, Budget(budget_ms=60_000, max_rows=10), lambda r, e: box.append(e))
        quick: list = []
        w.submit("ASK { ?s ?p 3 }", {}, 10, Budget(budget_ms=60_000, max_rows=10), lambda r, e: quick.append(r))
        time.sleep(0.3)
        w.cancel(qid)
        deadline = time.monotonic() + 30
        while not (box and quick) and time.monotonic() < deadline:
            posted.get(timeout=30)()
        assert isinstance(box[0], BudgetExceeded) and "cancelled" in str(box[0])
        assert quick[0]["boolean"] is True
    finally:
        w.close()


def test_budget_arguments_are_checked_and_capped_at_the_agents_limits():
    limits = Limits(budget_ms=1000, max_rows=50)
    args = {"budget_ms": 99999, "max_rows": "7", "query": "x"}
    b = budget_of(args, limits)
    assert (b.budget_ms, b.max_rows, args) == (1000, 7, {"query": "x"})
    for bad in (0, -5, "soon", True, float("inf"), float("nan"), [3]):
        with pytest.raises(BadArguments, match="budget_ms must be a number > 0"):
            budget_of({"budget_ms": bad}, limits)
    with pytest.raises(BadArguments, match="max_rows"):
        budget_of({"max_rows": "0"}, limits)


def test_a_reply_cut_at_max_rows_says_partial():
    r = Replica("w", "me")
    r.commit(add=[(URIRef(f"{X}s{i}"), URIRef(X + "p"), Literal(i)) for i in range(30)])
    a = Answerer("w", "me", r, Graph(), Membership("me", 0), Stats())
    reply, err, record, _ = a.handle("sparql", {"query": "SELECT ?s WHERE { ?s ?p ?o }", "max_rows": 4})
    assert err is None and len(reply.answers) == 4 and record.reply["partial"] is True
    assert any(line.startswith("partial:") for line in reply.explanation)
    reply, err, record, _ = a.handle("sparql", {"query": "SELECT ?s WHERE { ?s ?p ?o }", "max_rows": 40})
    assert len(reply.answers) == 30 and "partial" not in record.reply
    _, err, _, _ = a.handle("stats", {"budget_ms": "fast"})
    assert err.error == "bad_request" and "budget_ms" in err.message


def test_temporal_over_a_long_history_stops_at_its_budget():
    h = FactHistory()
    glass, table = URIRef(X + "glass"), URIRef(X + "table")
    for i in range(60_000):
        t = (glass, PMK.positionX, Literal(float(i % 97), datatype=XSD.double))
        h.began(t, i * 10)
        h.ended(t, i * 10 + 5)
    budget = Budget(budget_ms=1, max_rows=10)
    with pytest.raises(BudgetExceeded, match="1 ms ran out"):
        relation_intervals(None, h.snapshot(), glass, "on", table, Tolerances(), budget,
                           lambda fn: {glass: "no size", table: "no size"})


def test_the_history_snapshot_is_a_copy_that_later_changes_do_not_touch():
    h = FactHistory(max_closed=3)
    for i in range(5):
        h.began(("s", "p", i), i)
        h.ended(("s", "p", i), i + 1)
    snap = h.snapshot()
    h.began(("s", "p", 9), 10)
    h.ended(("s", "p", 9), 11)
    assert snap == [(("s", "p", i), i, i + 1) for i in (2, 3, 4)]
    assert sorted(h.all()) == sorted(h.snapshot())


def test_the_loop_clock_reports_what_held_the_loop():
    c = LoopClock()
    for ms in [1.0] * 98 + [20.0, 30.0]:
        c.held(ms / 1000)
    w = c.to_wire()
    assert w["events"] == 100 and w["max_ms"] == 30.0 and w["p50_ms"] == 1.0 and w["p99_ms"] == 30.0
    threading.Thread(target=c.to_wire).start()


@pytest.mark.parametrize("seed", range(5))
def test_the_history_index_gives_what_a_scan_of_the_whole_history_gives(seed):
    rng = random.Random(seed)
    h = FactHistory(max_closed=rng.choice([5, 40, 1000]))
    facts = [(f"s{rng.randrange(4)}", f"p{rng.randrange(3)}", rng.randrange(6)) for _ in range(30)]
    for t in range(600):
        f = rng.choice(facts)
        (h.began if rng.random() < 0.55 else h.ended)(f, t)
        if t % 50 == 0:
            for s_, p_ in {(f[0], f[1]) for f in facts}:
                want = sorted(x for x in h.snapshot() if x[0][:2] == (s_, p_))
                assert sorted(h.of(s_, p_)) == want
    assert len(h._by_sp) <= len({(f[0], f[1]) for f in facts})  # emptied keys are dropped
