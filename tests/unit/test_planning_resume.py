"""What a restarted robot concludes from the task's ``pmk:taskStatus`` facts (agents/resume.py),
on the real task ontology and a one-writer knowledge base (no zenoh: one algorithm)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from rdflib import Graph, Literal, URIRef

from pmk_net.robot import resume
from pmk_net.robot.knowing import LocalKnowledge
from pmk_net.knowledge.ontology import load_ontology
from pmk_net.planning.tasks import load_task
from pmk_net.vocab import IOC, PMK


@pytest.fixture(scope="module")
def ontology() -> Graph:
    return load_ontology()


def mission(ontology: Graph, robot_class: str, status: dict[str, str]):
    task = load_task(ontology, "ServeWine")
    k = LocalKnowledge("w", ontology)
    k.assert_facts(add=[(URIRef(i), PMK.taskStatus, Literal(s)) for i, s in status.items()])
    return SimpleNamespace(task=task, scope=task.scope({str(IOC[robot_class])}), k=k, status={})


def test_a_robot_with_its_part_half_done_resumes(ontology: Graph) -> None:
    probe = mission(ontology, "YuMi", {})
    mine = [st.iri for st in probe.scope.subtasks]
    m = mission(ontology, "YuMi", {probe.task.iri: "running", mine[0]: "done", mine[1]: "running"})
    assert resume.already_done(m, resume.recall(m)) is None
    assert resume.seed_own(m) and m.status[mine[1]] == "running"
    assert "running" in resume.describe(m, resume.recall(m))


def test_a_robot_whose_sub_tasks_are_done_does_nothing(ontology: Graph) -> None:
    probe = mission(ontology, "YuMi", {})
    m = mission(ontology, "YuMi", {st.iri: "done" for st in probe.scope.subtasks})
    assert "each of my sub-tasks" in resume.already_done(m, resume.recall(m))


def test_the_next_robot_at_work_means_my_part_was_done(ontology: Graph) -> None:
    probe = mission(ontology, "TIAGo", {})
    theirs = [st.iri for st in probe.scope.subtasks]
    m = mission(ontology, "YuMi", {theirs[0]: "running"})
    assert "my part was done" in resume.already_done(m, resume.recall(m))
    m = mission(ontology, "YuMi", {theirs[0]: "pending"})  # pending is not started
    assert resume.already_done(m, resume.recall(m)) is None


def test_a_task_done_is_done_for_everyone(ontology: Graph) -> None:
    probe = mission(ontology, "TIAGo", {})
    for cls in ("YuMi", "TIAGo"):
        m = mission(ontology, cls, {probe.task.iri: "done"})
        assert resume.already_done(m, resume.recall(m)) is not None


def test_a_first_start_is_no_restart(ontology: Graph) -> None:
    m = mission(ontology, "TIAGo", {})
    assert resume.seed_own(m) is False and m.status == {}


def test_only_movable_artifacts_can_be_what_a_hand_holds(ontology: Graph) -> None:
    """pmk:isFixed is declared up the class lineage (on ioc:Table), not on each table class:
    a table, whichever kind, is never taken for what a restarted robot's hand holds."""
    from pmk_net.vocab import RDF, RDFS, individual

    fixed = {c for c in ontology.subjects(PMK.isFixed, Literal(True))}
    tables = [c for c in ontology.subjects(RDFS.subClassOf, IOC.Table) if c not in fixed]
    assert tables, "the ontology declares isFixed on ioc:Table and has table classes below it"
    k = LocalKnowledge("w", ontology)
    things = {"t": tables[0], "g": IOC.WineGlass, "c": IOC.Cup}
    k.assert_facts(add=[(URIRef(individual("w", n)), RDF.type, c) for n, c in things.items()])
    m = SimpleNamespace(k=k, onto=ontology)
    assert not resume._movable(m, individual("w", "t"))
    assert resume._movable(m, individual("w", "g")) and resume._movable(m, individual("w", "c"))
    assert not resume._movable(m, individual("w", "nobody"))  # untyped: not known to be movable


def test_a_task_any_robot_says_failed_has_ended_whatever_the_others_say(ontology: Graph) -> None:
    """Each robot writes the task's status in its own graph, so the merged view may hold
    "running" (the YuMi's) beside "failed" (the TIAGo's): a lingering robot must see the end
    (it waited 900 s for a TIAGo that had failed)."""
    from pmk_net.robot.knowing import task_ended

    task = load_task(ontology, "ServeWine")
    for said in (["running", "failed"], ["failed", "running"], ["running", "done"], ["running"]):
        k = LocalKnowledge("w", ontology)
        k.assert_facts(add=[(URIRef(task.iri), PMK.taskStatus, Literal(s)) for s in said])
        ended = task_ended(k, task.iri)
        assert ended == next((s for s in ("failed", "done") if s in said), None), said
