"""A predicate answered off the loop, on the merged view as of its asking while deltas keep
applying to the replica from another thread, answers exactly what the same predicate answers
on a quiet replica holding the same deltas up to that moment — on generated layouts, with
objects moved, removed and added meanwhile (pmk_net.knowledge.asof)."""

from __future__ import annotations

import math
import threading

from hypothesis import given, settings, strategies as st
from rdflib import Literal, URIRef

from pmk_net.agent.loading import load_knowledge_base
from pmk_net.errors import PmkError
from pmk_net.knowledge import Replica
from pmk_net.knowledge.budget import Budget, BudgetExceeded, QueryCancelled
from pmk_net.reasoning import Context, answer
from pmk_net.vocab import IOC, PMK, RDF, individual

W = "asof"
ONTO, _, FUNCTIONAL = load_knowledge_base()
CLASSES = ("Box", "WineGlass", "Can", "Cup", "SmallTable", "MainTable")
POSE = (PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw)
coord = st.floats(-2.0, 2.0, allow_nan=False).map(lambda v: round(v, 3))


def iri(name: str) -> URIRef:
    return URIRef(individual(W, name))


def pose_triples(s: URIRef, pose) -> list:
    return [(s, p, Literal(float(v))) for p, v in zip(POSE, pose)]


@st.composite
def thing(draw, stack_on=None):
    x, y = draw(coord), draw(coord)
    z = 0.0
    if stack_on is not None:  # on top of an earlier thing, give or take a little
        x, y, z = stack_on[0] + draw(st.sampled_from([0.0, 0.03])), stack_on[1], stack_on[2] + 0.1
    return draw(st.sampled_from(CLASSES)), (x, y, z, draw(st.sampled_from([0.0, 0.4, -math.pi / 2])))


@st.composite
def layouts(draw):
    things = []
    for _ in range(draw(st.integers(2, 14))):
        under = draw(st.sampled_from(things))[1] if things and draw(st.booleans()) else None
        things.append(draw(thing(under)))
    robots = [("yumi", "YuMi", (draw(coord), draw(coord), 0.0, draw(st.sampled_from([0.0, math.pi / 2])))),
              ("tiago", "TIAGo", (draw(coord), draw(coord), 0.0, 0.0))]
    return things, robots


def initial(things, robots) -> list:
    out = []
    for i, (cls, pose) in enumerate(things):
        out += [(iri(f"o{i}"), RDF.type, IOC[cls])] + pose_triples(iri(f"o{i}"), pose)
    for name, cls, pose in robots:
        out += [(iri(name), RDF.type, IOC[cls])] + pose_triples(iri(name), pose)
    return out


@st.composite
def changes(draw, n_things: int):
    """Steps of (add, remove): a thing moved, removed, or a new one added."""
    steps = []
    for k in range(draw(st.integers(1, 8))):
        kind, i = draw(st.sampled_from(["move", "remove", "add"])), draw(st.integers(0, n_things - 1))
        steps.append((kind, i, draw(thing()), k))
    return steps


def apply_step(r: Replica, step, things) -> None:
    kind, i, (cls, pose), k = step
    s = iri(f"o{i}")
    held = [t for t in r.triples(r.agent) if t[0] == s]
    if kind == "move":
        r.commit(add=pose_triples(s, pose), remove=[t for t in held if t[1] in POSE])
    elif kind == "remove":
        r.commit(remove=held)
    else:
        n = iri(f"new{k}")
        r.commit(add=[(n, RDF.type, IOC[cls])] + pose_triples(n, pose))


def questions(n_things: int):
    return [("spatial", {}), ("spatial", {"subject": "o0"}), ("perception", {}),
            ("robot-reachability-grasping", {"artifact": f"o{n_things - 1}"}),
            ("placement-region", {"artifact": "o0"}), ("occupied-placement-region", {})]


def outcome(facts, predicate: str, args: dict):
    try:
        got = answer(Context(W, ONTO, facts), predicate, dict(args))
        return "answer", got.answers, got.explanation
    except PmkError as exc:
        return "error", type(exc).__name__, str(exc)


@settings(max_examples=25, deadline=None)
@given(st.data())
def test_off_the_loop_answers_as_a_quiet_replica(data):
    things, robots = data.draw(layouts())
    steps = data.draw(changes(len(things)))
    busy, quiet = Replica(W, "a", functional=FUNCTIONAL), Replica(W, "a", functional=FUNCTIONAL)
    for r in (busy, quiet):
        r.commit(add=initial(things, robots), time_ns=1)
    expected = [outcome(quiet.merged.graph, p, a) for p, a in questions(len(things))]

    view = busy.merged.as_of()
    # one change before the job starts (a new thing: it always changes the graph), the rest during it
    apply_step(busy, ("add", 0, ("Box", (0.0, 0.0, 0.0, 0.0)), -1), things)
    got: list = []
    job = threading.Thread(target=lambda: got.extend(outcome(view.graph, p, a) for p, a in questions(len(things))))
    job.start()
    for step in steps:
        apply_step(busy, step, things)
    job.join()
    assert got == expected
    assert set(view.graph) == set(quiet.merged.graph) and len(view.graph) == len(quiet.merged.graph)
    view.close()
    assert not busy.merged.views
    # the live view did move on
    assert set(busy.merged.graph) != set(quiet.merged.graph)


def test_a_read_of_the_view_checks_the_budget():
    r = Replica(W, "a", functional=FUNCTIONAL)
    r.commit(add=initial([("Box", (0.0, 0.0, 0.0, 0.0))], []))
    budget = Budget(budget_ms=60_000, max_rows=10)
    view = r.merged.as_of(budget)
    assert len(list(view.graph.triples((None, None, None)))) == 5
    budget.cancel()
    try:
        list(view.graph.triples((None, None, None)))
    except QueryCancelled as exc:
        assert exc.code == "cancelled"
    else:
        raise AssertionError("a cancelled query read its view")
    spent = r.merged.as_of(Budget(budget_ms=0.001, max_rows=10))
    threading.Event().wait(0.002)
    try:
        answer(Context(W, ONTO, spent.graph), "spatial", {})
    except BudgetExceeded as exc:
        assert exc.code == "timeout"
    else:
        raise AssertionError("a spent query read its view")
