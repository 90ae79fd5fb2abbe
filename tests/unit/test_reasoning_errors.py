"""Bad questions get errors that name what is wrong or missing, and change nothing."""

from __future__ import annotations

import pytest
from rdflib import Literal
from rdflib.compare import isomorphic

from pmk_net.errors import (BadArguments, MissingFact, PmkError, UnknownIndividual,
                            UnknownPredicate)
from pmk_net.reasoning import PREDICATES, answer
from pmk_net.vocab import IOC, PMK, RDF
from test_reasoning_scene import CASE1, context, w

ODD = w("thing01")
NO_SIZE = [(ODD, RDF.type, PMK.Artifact), (ODD, PMK.positionX, Literal(0.1)),
           (ODD, PMK.positionY, Literal(0.4)), (ODD, PMK.positionZ, Literal(0.765))]


def _raises(ctx, pred, args, err, *words):
    before = len(ctx.facts)
    with pytest.raises(err) as info:
        answer(ctx, pred, args)
    for word in words:
        assert word in str(info.value), (word, str(info.value))
    assert isinstance(info.value, PmkError)
    assert len(ctx.facts) == before
    return info.value


def test_unknown_predicate_lists_the_known_ones():
    e = _raises(context(), "levitate", {}, UnknownPredicate, "levitate", "spatial", "temporal")
    assert e.code == "unknown_predicate"


@pytest.mark.parametrize("pred,args,words", [
    ("spatial", {"subjekt": "box01"}, ["subjekt", "subject"]),
    ("spatial", {"relation": "under"}, ["under", "on, inside, left, right"]),
    ("spatial", {"tol_contact": "wide"}, ["tol_contact", "wide"]),
    ("spatial", {"tol_contact": -0.1}, ["tol_contact", ">= 0"]),
    ("spatial", {"tol_within": float("nan")}, ["tol_within"]),
    ("feasible", {}, ["artifact", "missing"]),
    ("feasible", {"artifact": "can01", "action": "throw"}, ["throw", "pick, push"]),
    ("placement-region", {"artifact": 42}, ["artifact", "42"]),
    ("spatial", {"subject": "Box 01"}, ["subject", "Box 01"]),
    ("sparql", {}, ["query"]),
    ("temporal", {"a": "x", "b": {}}, ["'a'"]),
])
def test_bad_arguments_are_named(pred, args, words):
    e = _raises(context(), pred, args, BadArguments, *words)
    assert e.code == "bad_request"


def test_args_must_be_a_map():
    _raises(context(), "spatial", ["box01"], BadArguments, "map")


@pytest.mark.parametrize("pred,arg", [("spatial", "subject"), ("feasible", "artifact"),
                                      ("placement-region", "artifact"),
                                      ("robot-reachability-grasping", "artifact"),
                                      ("manipulation-constraints", "artifact")])
def test_unknown_individuals_are_named(pred, arg):
    e = _raises(context(), pred, {arg: "unicorn07"}, UnknownIndividual, str(w("unicorn07")), arg)
    assert e.code == "unknown_individual"


def test_unknown_arm():
    _raises(context(), "robot-reachability-placement", {"arm": "tentacle"}, UnknownIndividual,
            "tentacle", "YuMi_LeftArm")


def test_missing_dimensions_are_named_and_the_rest_still_answers():
    ctx = context(CASE1, extra=NO_SIZE)
    _raises(ctx, "spatial", {"subject": "thing01"}, MissingFact, "thing01", "pmk:width",
            "pmk:height")
    _raises(ctx, "robot-reachability-grasping", {"artifact": "thing01"}, MissingFact, "pmk:depth")
    whole = answer(ctx, "spatial", {})
    assert whole.answers and any("left out thing01" in line for line in whole.explanation)


def test_missing_pose_is_named():
    ctx = context(CASE1, extra=[(ODD, RDF.type, PMK.Artifact)])
    _raises(ctx, "spatial", {"object": "thing01"}, MissingFact, "thing01", "positionX")


def test_missing_mass_and_friction_are_named():
    ctx = context(CASE1, extra=NO_SIZE)
    _raises(ctx, "feasible", {"artifact": "thing01"}, MissingFact, "thing01", "pmk:mass")
    ctx = context(CASE1, extra=NO_SIZE + [(ODD, PMK.mass, Literal(0.1))])
    _raises(ctx, "feasible", {"artifact": "thing01", "action": "push"}, MissingFact,
            "frictionCoefficient")


def test_sensor_that_is_not_a_sensor():
    _raises(context(), "perception", {"sensor": "box01"}, MissingFact, "box01",
            "pmk:MeasuringDevice")


@pytest.mark.parametrize("query,words", [
    ("INSERT DATA { <urn:a> <urn:b> <urn:c> }", ["SELECT or ASK"]),
    ("DELETE WHERE { ?s ?p ?o }", ["SELECT or ASK"]),
    ("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }", ["only SELECT and ASK", "ConstructQuery"]),
    ("DESCRIBE <urn:a>", ["only SELECT and ASK"]),
    ("SELECT * WHERE { SERVICE <http://example.org/sparql> { ?s ?p ?o } }", ["SERVICE"]),
    ("SELECT * FROM <http://example.org/data.ttl> WHERE { ?s ?p ?o }", ["FROM"]),
    ("SELEKT ?s WHERE { ?s ?p ?o }", ["parse"]),
])
def test_sparql_is_read_only(query, words):
    ctx = context()
    copy = context()
    _raises(ctx, "sparql", {"query": query}, BadArguments, *words)
    assert isomorphic(ctx.facts, copy.facts)


def test_temporal_needs_a_history():
    _raises(context(), "temporal", {"a": {"subject": "can01", "relation": "on",
                                          "object": "smalltable01"},
                                    "b": {"subject": "can01", "predicate": "pmk:positionX"}},
            MissingFact, "history")


def test_every_predicate_rejects_unknown_arguments():
    for name, fn in PREDICATES.items():
        with pytest.raises(BadArguments, match="bogus"):
            fn(context(), {"bogus": 1})


def test_a_grasp_part_without_width_on_an_artifact_without_size_is_named():
    part = w("part01")
    extra = [(ODD, RDF.type, PMK.Artifact), (ODD, PMK.mass, Literal(0.1)),
             (ODD, PMK.hasGraspPart, part), (part, PMK.approach, Literal("top"))]
    _raises(context(CASE1, extra=extra), "feasible", {"artifact": "thing01"}, MissingFact,
            "part01", "pmk:graspWidth")


def test_prefixed_names_and_selector_strings_are_accepted():
    ctx = context()
    by_prefix = answer(ctx, "robot-reachability-placement", {"arm": "ioc:YuMi_LeftArm"})
    by_iri = answer(ctx, "robot-reachability-placement", {"arm": str(IOC.YuMi_LeftArm)})
    assert by_prefix.answers == by_iri.answers and by_iri.answers
    strings = answer(ctx, "spatial", {"subject": "box01", "tol_contact": "0.01"})
    assert strings.answers == answer(ctx, "spatial", {"subject": "box01"}).answers
