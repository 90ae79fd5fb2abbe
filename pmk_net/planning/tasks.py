"""Task → SubTask → AtomicFunction knowledge (paper Figure 10), read from the ontology graph.

A task names the class it serves (``pmk:targetClass``) and its sub-tasks (``pmk:hasSubTask``,
ordered by ``pmk:order``); each sub-task names the robot class that performs it
(``pmk:performedBy``), its goal (``pmk:goalSurface`` or ``pmk:goalPlace``) and its atomic
functions, which become the PDDL domain's actions (:data:`pmk_net.planning.pddl.FUNCTIONS`).
A value may sit on an individual or, by punning, on its class.

>>> from rdflib import Graph, Literal
>>> from pmk_net.vocab import IOC, PMK, RDF
>>> g = Graph()
>>> for t in [(IOC.serveX, RDF.type, PMK.Task), (IOC.serveX, PMK.targetClass, IOC.Cup),
...           (IOC.serveX, PMK.hasSubTask, IOC.prepX), (IOC.prepX, PMK.order, Literal(1)),
...           (IOC.prepX, PMK.hasAtomicFunction, IOC.Pick),
...           (IOC.prepX, PMK.goalSurface, IOC.ServingTable)]:
...     _ = g.add(t)
>>> task = load_task(g, "serveX")
>>> task.subtasks[0].functions, task.subtasks[0].goal_surface == str(IOC.ServingTable)
(('pick',), True)
"""

from __future__ import annotations

from dataclasses import dataclass

from rdflib import Graph, Literal, URIRef

from pmk_net.errors import MissingFact, UnknownIndividual
from pmk_net.planning.pddl import FUNCTIONS
from pmk_net.vocab import IOC, PMK, RDF, RDFS

__all__ = ["SubTask", "Task", "load_task", "task_names", "function_name"]


@dataclass(frozen=True)
class SubTask:
    iri: str
    order: int
    functions: tuple[str, ...]
    performer: str | None = None
    goal_surface: str | None = None
    goal_place: str | None = None


@dataclass(frozen=True)
class Task:
    iri: str
    target_class: str
    subtasks: tuple[SubTask, ...]

    def for_robot(self, robot_classes: set[str]) -> list[SubTask]:
        """The sub-tasks a robot of one of ``robot_classes`` performs, in order."""
        return [st for st in self.subtasks if st.performer in robot_classes]


def _local(iri: object) -> str:
    return str(iri).rsplit("#", 1)[-1].rsplit("/", 1)[-1]


def function_name(g: Graph, f: URIRef) -> str | None:
    """The action schema family an atomic function stands for, by its name or its class's."""
    for name in [_local(f), *(_local(c) for c in g.objects(f, RDF.type))]:
        low = name.lower()
        for key in sorted(FUNCTIONS, key=len, reverse=True):
            if low == key or (low.startswith(key) and not low[len(key):len(key) + 1].isalpha()) \
                    or low in (f"{key}action", f"{key}function", f"{key}up"):
                return key
    return None


def _values(g: Graph, x: URIRef, p: URIRef) -> list:
    """Values on x, else on its classes (punning)."""
    out = list(g.objects(x, p))
    if not out:
        for c in g.objects(x, RDF.type):
            out = list(g.objects(c, p))
            if out:
                break
    return out


def _one(g: Graph, x: URIRef, p: URIRef) -> str | None:
    vals = _values(g, x, p)
    return str(vals[0]) if vals else None


def task_names(g: Graph) -> list[str]:
    """Every task the ontology describes (individuals or classes with sub-tasks)."""
    found = {s for s in g.subjects(PMK.hasSubTask, None)}
    found |= {s for s in g.subjects(RDF.type, PMK.Task)}
    found |= {s for s in g.subjects(RDFS.subClassOf, PMK.Task) if (s, PMK.hasSubTask, None) in g}
    return sorted(_local(s) for s in found if isinstance(s, URIRef))


def _resolve(g: Graph, name: str) -> URIRef:
    if "://" in name:
        return URIRef(name)
    for s in g.subjects(PMK.hasSubTask, None):
        if _local(s).lower() == name.lower().replace("-", ""):
            return s
    for cand in (IOC[name], PMK[name]):
        if (cand, None, None) in g:
            return cand
    raise UnknownIndividual(name, f"no such task (tasks: {', '.join(task_names(g)) or 'none'})")


def _subtask(g: Graph, st: URIRef) -> SubTask:
    order = _values(g, st, PMK.order)
    fns = sorted(_values(g, st, PMK.hasAtomicFunction),
                 key=lambda f: (int(_one(g, f, PMK.order) or 0), str(f)))
    names: list[str] = []
    for f in fns:
        n = function_name(g, f)
        if n and n not in names:
            names.append(n)
    return SubTask(iri=str(st), order=int(order[0].toPython()) if order and isinstance(order[0], Literal) else 0,
                   functions=tuple(names), performer=_one(g, st, PMK.performedBy),
                   goal_surface=_one(g, st, PMK.goalSurface), goal_place=_one(g, st, PMK.goalPlace))


def load_task(g: Graph, name: str) -> Task:
    """The task ``name`` (an IRI or a local name such as ``serveWine``) with its sub-tasks."""
    iri = _resolve(g, name)
    target = _one(g, iri, PMK.targetClass)
    if target is None:
        raise MissingFact(_local(iri), "pmk:targetClass (the class of artifact it serves)")
    subs = [_subtask(g, st) for st in _values(g, iri, PMK.hasSubTask) if isinstance(st, URIRef)]
    if not subs:
        raise MissingFact(_local(iri), "sub-tasks (pmk:hasSubTask)")
    return Task(iri=str(iri), target_class=target,
                subtasks=tuple(sorted(subs, key=lambda s: (s.order, s.iri))))
