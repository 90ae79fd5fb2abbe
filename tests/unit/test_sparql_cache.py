"""The sparql predicate keeps prepared queries and the union view between questions: the
answers must still follow the replica as it changes, per world, and a bad query must fail
every time it is asked."""

from __future__ import annotations

import pytest
from rdflib import Graph, Literal, URIRef

from pmk_net.errors import BadArguments
from pmk_net.knowledge.replica import Replica
from pmk_net.reasoning import Context, answer
from pmk_net.vocab import PMK, individual


def _ask(ctx: Context, q: str):
    return answer(ctx, "sparql", {"query": q}).answers


def test_a_repeated_query_sees_every_change_of_the_replica():
    r = Replica("w1", "yumi")
    ctx = Context("w1", Graph(), r.merged.graph)
    q = "SELECT ?m WHERE { w:cup01 pmk:mass ?m }"
    assert _ask(ctx, q) == []
    cup = URIRef(individual("w1", "cup01"))
    for mass in (0.25, 0.5):
        r.commit(add=[(cup, PMK.mass, Literal(mass))], remove=list(r.merged.graph.triples((cup, PMK.mass, None))))
        assert _ask(ctx, q) == [{"m": mass}]
    assert _ask(Context("w1", Graph(), Graph()), q) == []  # another facts graph: its own view


def test_the_same_text_means_each_worlds_own_individuals():
    q = "ASK { w:box01 pmk:mass ?m }"
    for world, other in (("wa", "wb"), ("wb", "wa")):
        facts = Graph()
        facts.add((URIRef(individual(world, "box01")), PMK.mass, Literal(1.0)))
        assert _ask(Context(world, Graph(), facts), q) == [{"boolean": True}]
        assert _ask(Context(other, Graph(), facts), q) == [{"boolean": False}]


@pytest.mark.parametrize("bad", ["SELECT ?x WHERE {", "INSERT DATA { <http://a/s> <http://a/p> 1 }"])
def test_a_bad_query_is_refused_every_time(bad):
    ctx = Context("w1", Graph(), Graph())
    for _ in range(3):
        with pytest.raises(BadArguments):
            _ask(ctx, bad)
