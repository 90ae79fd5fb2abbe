"""sparql over facts ∪ ontology, and Allen relations over a real replica's fact history."""

from __future__ import annotations

from rdflib import Literal, URIRef

from pmk_net.knowledge.ontology import functional_properties
from pmk_net.knowledge.replica import Replica
from pmk_net.reasoning import Context, answer
from pmk_net.vocab import IOC, PMK, RDF
from test_reasoning_scene import CASE1, ONTO, WORLD, context, facts_of, num, w


def test_select_reads_facts_and_class_level_facts():
    q = """SELECT ?o ?m WHERE { ?o a ioc:Can ; a/pmk:mass ?m }"""
    rows = answer(context(), "sparql", {"query": q}).answers
    assert rows == [{"o": str(w("can01")), "m": num(IOC.Can, PMK.mass)}]


def test_select_encodes_terms_as_the_protocol_does():
    q = """SELECT ?label ?colour ?tag WHERE { ioc:Can pmk:colour ?colour ; pmk:tagId ?tag .
           OPTIONAL { ioc:Can rdfs:label ?label } }"""
    row, = answer(context(), "sparql", {"query": q}).answers
    assert row["colour"] == [str(ONTO.value(IOC.Can, PMK.colour))]
    assert row["tag"] == int(ONTO.value(IOC.Can, PMK.tagId))


def test_ask_and_limit():
    ctx = context()
    yes = answer(ctx, "sparql", {"query": "ASK { w:box01 a ioc:Box }"}).answers
    no = answer(ctx, "sparql", {"query": "ASK { w:box01 a ioc:Can }"}).answers
    assert yes == [{"boolean": True}] and no == [{"boolean": False}]
    rows = answer(ctx, "sparql", {"query": "SELECT ?s WHERE { ?s ?p ?o }", "limit": 3})
    assert len(rows.answers) == 3 and "limited" in rows.explanation[0]


def _replica() -> Replica:
    return Replica(WORLD, "yumi", functional=functional_properties(ONTO))


def _pose(ident, x, y, z):
    s = w(ident)
    return [(s, PMK.positionX, Literal(float(x))), (s, PMK.positionY, Literal(float(y))),
            (s, PMK.positionZ, Literal(float(z)))]


def test_allen_relations_over_spatial_relations_replayed_from_pose_history():
    rep = _replica()
    base = [t for t in facts_of(CASE1, robots=[])]
    rep.commit(add=base, time_ns=100)            # can on the smallTable, glass in the box
    can, glass = w("can01"), w("wineglass01")
    xyz = (PMK.positionX, PMK.positionY, PMK.positionZ)
    old_can = [t for t in base if t[0] == can and t[1] in xyz]
    rep.commit(remove=old_can, add=_pose("can01", -0.30, 0.25, 0.765), time_ns=200)  # pushed off
    old_glass = [t for t in base if t[0] == glass and t[1] in xyz]
    rep.commit(remove=old_glass, add=_pose("wineglass01", -0.01, 0.50, 0.89), time_ns=300)
    ctx = Context(WORLD, ONTO, rep.merged.graph, rep.history)
    can_on = {"subject": "can01", "relation": "on", "object": "smalltable01"}
    glass_on = {"subject": "wineglass01", "relation": "on", "object": "smalltable01"}
    glass_in = {"subject": "wineglass01", "relation": "inside", "object": "box01"}
    got = answer(ctx, "temporal", {"a": can_on, "b": glass_on})
    assert [a["relation"] for a in got.answers] == ["before"]
    assert got.answers[0]["a"] == {"start_ns": 100, "end_ns": 200}
    assert got.answers[0]["b"] == {"start_ns": 300, "end_ns": None}
    meets = answer(ctx, "temporal", {"a": glass_in, "b": glass_on, "relation": "meets"})
    assert len(meets.answers) == 1 and "meets" in meets.explanation[0]
    after = answer(ctx, "temporal", {"a": glass_on, "b": can_on})
    assert [a["relation"] for a in after.answers] == ["after"]


def test_allen_overlaps_over_fact_intervals():
    rep = _replica()
    s = w("tiago")
    rep.commit(add=[(s, PMK.taskStatus, Literal("running"))], time_ns=10)
    rep.commit(add=[(w("yumi"), PMK.taskStatus, Literal("running"))], time_ns=20)
    rep.commit(remove=[(s, PMK.taskStatus, Literal("running"))],
               add=[(s, PMK.taskStatus, Literal("done"))], time_ns=30)
    ctx = Context(WORLD, ONTO, rep.merged.graph, rep.history)
    a = {"subject": "tiago", "predicate": "pmk:taskStatus", "object": ["running"]}
    b = {"subject": "yumi", "predicate": str(PMK.taskStatus)}
    got = answer(ctx, "temporal", {"a": a, "b": b})
    assert [x["relation"] for x in got.answers] == ["overlaps"]
    done = {"subject": "tiago", "predicate": "pmk:taskStatus", "object": ["done"]}
    assert [x["relation"] for x in answer(ctx, "temporal", {"a": a, "b": done}).answers] \
        == ["meets"]


def test_a_glass_in_a_box_on_the_table_is_not_on_the_table_through_time_either():
    """temporal replays ``on`` as spatial answers it: while the glass stands in the box, the box
    (not the table) is what it stands on; once taken out onto the table, it is on the table."""
    rep = _replica()
    glass = w("wineglass01")
    # the glass in the box, perceived 4 mm low: its bottom within the contact tolerance of the
    # mainTable's top as well as of the box floor's
    base = [(s, p, Literal(0.771)) if (s, p) == (glass, PMK.positionZ) else (s, p, o)
            for s, p, o in facts_of(CASE1, robots=[])]
    rep.commit(add=base, time_ns=100)
    xyz = (PMK.positionX, PMK.positionY, PMK.positionZ)
    ctx = Context(WORLD, ONTO, rep.merged.graph, rep.history)
    on_table = {"subject": "wineglass01", "relation": "on", "object": "maintable01"}
    in_box = {"subject": "wineglass01", "relation": "inside", "object": "box01"}
    assert answer(ctx, "spatial", {"subject": "wineglass01", "relation": "on", "object": "maintable01"}).answers == []
    old = [t for t in base if t[0] == glass and t[1] in xyz]
    top = float(ONTO.value(IOC.MainTable, PMK.height))
    rep.commit(remove=old, add=_pose("wineglass01", -0.30, 0.45, top), time_ns=300)
    ctx = Context(WORLD, ONTO, rep.merged.graph, rep.history)
    got = answer(ctx, "temporal", {"a": in_box, "b": on_table})
    assert [a["relation"] for a in got.answers] == ["meets"], got.explanation
    assert got.answers[0]["b"] == {"start_ns": 300, "end_ns": None}
