"""Reading what the replica knows, for execution: poses, region centres, robot facts, status.

Everything goes through PMK predicates (``sparql`` included), so the same code runs on the
local replica or on a remote agent.
"""

from __future__ import annotations

from typing import Any

from rdflib import Graph, Literal, URIRef

from pmk_net.errors import MissingFact
from pmk_net.planning.execute import Pose
from pmk_net.planning.inquiry import Inquiry
from pmk_net.reasoning import Context, answer
from pmk_net.vocab import IOC, PMK, RDF, individual, short

__all__ = ["LocalKnowledge", "pose_of", "all_poses", "rows", "robot_facts", "status_facts",
           "task_ended", "own_values"]

_POSE = ("positionX", "positionY", "positionZ", "yaw", "aabbMinX", "aabbMinY", "aabbMinZ",
         "aabbMaxX", "aabbMaxY", "aabbMaxZ")


def rows(knowledge: Any, body: str) -> list[dict[str, Any]]:
    """:meth:`Inquiry.sparql` of ``knowledge`` (anything with ``ask``), its transcript not kept."""
    return Inquiry(knowledge.ask).sparql(body)


def task_ended(knowledge: Any, task: str) -> str | None:
    """"failed" or "done" when any robot's knowledge says so of ``task``, "failed" first (each
    robot writes the task's status in its own graph, so the merged view may hold several)."""
    said = {str(r.get("s")) for r in rows(knowledge, "SELECT ?s WHERE { <%s> pmk:taskStatus ?s }" % task)}
    return next((s for s in ("failed", "done") if s in said), None)


def pose_of(knowledge: Any, iri: str) -> Pose:
    """The perceived pose of ``iri`` (merged view: the most recent assertion of each value)."""
    found = {short(r["p"]): float(r["v"]) for r in rows(
        knowledge, "SELECT ?p ?v WHERE { <%s> ?p ?v . FILTER(STRSTARTS(STR(?p), STR(pmk:))) }" % iri)
        if short(r["p"]) in _POSE}
    missing = [p for p in _POSE if p not in found and p != "yaw"]
    if missing:
        raise MissingFact(short(iri), f"perceived pose ({', '.join('pmk:' + m for m in missing)})")
    v = [found[p] for p in _POSE if p != "yaw"]
    return Pose(position=(v[0], v[1], v[2]), lo=(v[3], v[4], v[5]), hi=(v[6], v[7], v[8]),
                yaw=found.get("yaw", 0.0))


def all_poses(knowledge: Any) -> dict[str, Pose]:
    """Every artifact with a perceived box (for keeping a base clear of the furniture)."""
    out: dict[str, dict[str, float]] = {}
    for r in rows(knowledge, "SELECT ?s ?p ?v WHERE { ?s ?p ?v . FILTER(STRSTARTS(STR(?p), "
                             "STR(pmk:aabb)) || ?p = pmk:positionX || ?p = pmk:positionY "
                             "|| ?p = pmk:positionZ) }"):
        out.setdefault(r["s"], {})[short(r["p"])] = float(r["v"])
    poses = {}
    for s, v in out.items():
        if all(k in v for k in _POSE if k != "yaw"):
            x = [v[k] for k in _POSE if k != "yaw"]
            poses[s] = Pose(position=(x[0], x[1], x[2]), lo=(x[3], x[4], x[5]), hi=(x[6], x[7], x[8]))
    return poses


def robot_facts(world: str, robot: str, cls: str, position, yaw: float) -> list[tuple]:
    """What a robot knows of itself: its class and where its base stands."""
    s = URIRef(individual(world, robot))
    out = [(s, RDF.type, IOC[cls])]
    out += [(s, p, Literal(float(v))) for p, v in
            zip((PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw), (*position, yaw))]
    return out


def status_facts(knowledge_status: dict[str, str], iri: str, status: str) -> tuple[list, list]:
    """(remove, add) that set ``pmk:taskStatus`` of ``iri``; ``knowledge_status`` is updated."""
    node = URIRef(iri)
    old = knowledge_status.get(iri)
    knowledge_status[iri] = status
    remove = [(node, PMK.taskStatus, Literal(old))] if old else []
    return remove, [(node, PMK.taskStatus, Literal(status))]


def own_values(knowledge: Any, predicate: URIRef) -> dict[str, list]:
    """Subject -> the objects of ``predicate`` in this agent's own graph: what it wrote itself,
    also in a life before a restart (a restarted agent adopts its graph from the others)."""
    replica = getattr(knowledge, "replica", None)
    if replica is not None:
        triples = knowledge.call(lambda: list(replica.triples(knowledge.name)))
    else:
        triples = list(knowledge.facts)
    out: dict[str, list] = {}
    for s, p, o in triples:
        if p == predicate:
            out.setdefault(str(s), []).append(o)
    return out


class _Reply:
    def __init__(self, answers: list, explanation: list) -> None:
        self.answers, self.explanation = answers, explanation


class LocalKnowledge:
    """A one-writer knowledge base in this process (no zenoh): for tools and unit checks."""

    def __init__(self, world: str, ontology: Graph) -> None:
        self.world, self.ontology, self.facts = world, ontology, Graph()

    def assert_facts(self, add=(), remove=(), source=None) -> None:
        for t in remove:
            self.facts.remove(t)
        for t in add:
            self.facts.add(t)

    def ask(self, predicate: str, args: dict | None = None) -> _Reply:
        a = answer(Context(self.world, self.ontology, self.facts), predicate, dict(args or {}))
        return _Reply(a.answers, a.explanation)
