"""Nothing escapes as a crash: every predicate, on corrupted case-study facts and with any
arguments, answers (msgpack-encodable) or raises a pmk_net error — and changes no fact."""

from __future__ import annotations

import math

import msgpack
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from rdflib import Graph, Literal, URIRef

from pmk_net.errors import PmkError
from pmk_net.reasoning import PREDICATES, Answer, Context, answer
from pmk_net.reasoning.args import Arg
from pmk_net.reasoning import _TABLE
from pmk_net.vocab import IOC, PMK
from tests.unit.test_reasoning_scene import CASE1, ONTO, WORLD, facts_of, w

BASE = sorted(facts_of(CASE1))
IDS = [o[0] for o in CASE1] + ["yumi", "tiago", "nobody", str(IOC.YuMi_LeftArm),
                               str(IOC.FixedCamera), str(IOC.SmallTable_DrinksRegion)]
junk = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True),
                 st.text(max_size=8), st.lists(st.integers(), max_size=2),
                 st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))
bad_literal = st.sampled_from([Literal("abc"), Literal(math.nan), Literal(-1.0), Literal(1e300),
                               Literal(0.0), Literal(True), URIRef("https://example.org/x")])


def value_for(spec: Arg):
    if spec.kind == "individual":
        return st.one_of(st.sampled_from(IDS), junk)
    if spec.kind == "choice":
        return st.one_of(st.sampled_from(spec.choices), junk)
    if spec.kind == "number":
        return st.one_of(st.floats(-1, 1), st.sampled_from(["0.02", "x"]), junk)
    if spec.kind == "spec":
        fact = st.fixed_dictionaries({"subject": st.sampled_from(IDS)},
                                     optional={"relation": st.sampled_from(["on", "up"]),
                                               "object": st.sampled_from(IDS),
                                               "predicate": st.sampled_from(["pmk:yaw", 3])})
        return st.one_of(fact, junk)
    return st.one_of(st.sampled_from(["SELECT * WHERE { ?s ?p ?o } LIMIT 2", "ASK {}",
                                      "CLEAR ALL", "SELECT"]), junk)


# what the ontology says about the case's classes and parts: some of it goes missing
SCHEMA = sorted(t for t in ONTO if str(t[0]).startswith(str(IOC)) and str(t[1]).startswith(str(PMK)))


def ontology_without(drop: list) -> Graph:
    if not drop:
        return ONTO
    g = Graph()
    g.addN((s, p, o, g) for s, p, o in ONTO if (s, p, o) not in drop)
    return g


@st.composite
def questions(draw):
    name = draw(st.sampled_from(sorted(PREDICATES) + ["nonsense"]))
    spec = _TABLE.get(name, ({},))[0]
    args = {k: draw(value_for(a)) for k, a in spec.items() if draw(st.booleans())}
    if draw(st.integers(0, 9)) == 0:
        args[draw(st.text(max_size=4))] = draw(junk)
    return name, args


@st.composite
def corrupted(draw):
    facts = list(BASE)
    for _ in range(draw(st.integers(0, 4))):
        i = draw(st.integers(0, len(facts) - 1))
        s, p, o = facts[i]
        if draw(st.booleans()):
            facts.pop(i)
        else:
            facts[i] = (s, p, draw(bad_literal))
    if draw(st.booleans()):
        facts.append((w("can01"), draw(st.sampled_from([PMK.width, PMK.mass, PMK.hasState,
                                                        PMK.aabbMinX])), draw(bad_literal)))
    return facts


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(corrupted(), questions(), st.lists(st.sampled_from(SCHEMA), max_size=3))
def test_every_predicate_answers_or_raises_a_pmk_error(facts, question, drop):
    ctx = Context(WORLD, ontology_without(drop), facts_of([], robots=[], extra=facts))
    before = len(ctx.facts)
    name, args = question
    try:
        got = answer(ctx, name, args)
    except PmkError as err:
        assert str(err)
    else:
        assert isinstance(got, Answer)
        msgpack.packb({"answers": got.answers, "explanation": got.explanation},
                      use_bin_type=True)
    assert len(ctx.facts) == before
