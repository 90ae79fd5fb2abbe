"""Task → SubTask → AtomicFunction knowledge (paper Figure 10), read from the ontology graph.

A task names the class it serves (``pmk:targetClass``) and its sub-tasks (``pmk:hasSubTask``,
ordered by ``pmk:order``). A sub-task names the robot class that performs it
(``pmk:performedBy``; one without it is done by the performer of the next one that has one)
and its steps: atomic functions whose class (``ioc:Pick``, ``ioc:Push``…) says which action,
``pmk:objectRole`` on what (``target`` / ``obstacle``) and ``pmk:destinationClass`` where to.
The steps become the PDDL domain's actions; the last destination becomes the goal.

>>> from rdflib import Graph, Literal
>>> from pmk_net.vocab import IOC, PMK, RDF, RDFS
>>> g = Graph()
>>> for t in [(IOC.serveX, RDF.type, PMK.Task), (IOC.serveX, PMK.targetClass, IOC.Cup),
...           (IOC.serveX, PMK.hasSubTask, IOC.prepX), (IOC.prepX, PMK.order, Literal(1)),
...           (IOC.prepX, PMK.performedBy, IOC.YuMi), (IOC.Place, RDFS.subClassOf, PMK.AtomicFunction),
...           (IOC.prepX, PMK.hasAtomicFunction, IOC.prepX_1), (IOC.prepX_1, RDF.type, IOC.Place),
...           (IOC.prepX_1, PMK.objectRole, Literal("target")),
...           (IOC.prepX, PMK.goalSurface, IOC.ServingTable)]:
...     _ = g.add(t)
>>> scope = load_task(g, "serveX").scope({str(IOC.YuMi)})
>>> scope.functions, scope.destination == str(IOC.ServingTable)
(('place',), True)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from rdflib import Graph, Literal, URIRef

from pmk_net.errors import MissingFact, UnknownIndividual
from pmk_net.vocab import PMK, RDF, RDFS, short

__all__ = ["Function", "SubTask", "Task", "Scope", "load_task", "task_names", "KINDS", "attribute"]

#: the class local name of an atomic function -> the planner's action family
KINDS = {"pick": "pick", "pickup": "pick", "place": "place", "push": "push",
         "navigate": "navigate", "handover": "serve", "serve": "serve", "perceive": "perceive"}


@dataclass(frozen=True)
class Function:
    iri: str
    kind: str
    order: int = 0
    role: str | None = None
    destination: str | None = None
    alternative: str | None = None


@dataclass(frozen=True)
class SubTask:
    iri: str
    order: int
    label: str
    steps: tuple[Function, ...]
    performer: str | None = None
    goal_surface: str | None = None
    goal_place: str | None = None

    @property
    def perceptual(self) -> bool:
        return bool(self.steps) and all(f.kind == "perceive" for f in self.steps)


@dataclass(frozen=True)
class Scope:
    """What one robot plans for: its sub-tasks, their actions and the final destination."""

    subtasks: tuple[SubTask, ...]
    functions: tuple[str, ...]
    destination: str | None
    served: bool = False

    @property
    def mobile(self) -> bool:
        return "navigate" in self.functions


@dataclass(frozen=True)
class Task:
    iri: str
    target_class: str
    subtasks: tuple[SubTask, ...]

    def scope(self, robot_classes: set[str]) -> Scope:
        """The sub-tasks a robot of one of ``robot_classes`` performs (perception aside)."""
        mine = [st for st in self.subtasks if st.performer in robot_classes and not st.perceptual]
        fns: list[str] = []
        for f in (f for st in mine for f in st.steps):
            if f.kind not in fns and f.kind != "perceive":
                fns.append(f.kind)
        last = mine[-1] if mine else None
        if last is not None and (last.goal_place or last.goal_surface):
            return Scope(tuple(mine), tuple(fns), last.goal_place or last.goal_surface,
                         served=bool(last.goal_place))
        # no goal stated: the last place a step takes the target to
        dest = next((f.destination for st in reversed(mine) for f in reversed(st.steps)
                     if f.destination and f.role == "target"), None)
        return Scope(tuple(mine), tuple(fns), dest, served="serve" in fns)

    def perceive_steps(self) -> list[Function]:
        return [f for st in self.subtasks for f in st.steps if f.kind == "perceive"]


def _kind(g: Graph, f: URIRef) -> str | None:
    for c in [*g.objects(f, RDF.type), f]:
        k = KINDS.get(short(c).lower())
        if k:
            return k
    return None


def _one(g: Graph, x: URIRef, p: URIRef) -> str | None:
    v = g.value(x, p)
    if v is None:
        for c in g.objects(x, RDF.type):
            v = g.value(c, p)
            if v is not None:
                break
    return None if v is None else str(v)


def _int(g: Graph, x: URIRef, p: URIRef) -> int:
    v = g.value(x, p)
    return int(v.toPython()) if isinstance(v, Literal) else 0


def task_names(g: Graph) -> list[str]:
    """Every task the ontology describes."""
    found = set(g.subjects(PMK.hasSubTask, None)) | set(g.subjects(RDF.type, PMK.Task))
    found |= {s for s in g.subjects(RDFS.subClassOf, PMK.Task) if (s, PMK.hasSubTask, None) in g}
    return sorted(short(s) for s in found if isinstance(s, URIRef))


def _resolve(g: Graph, name: str) -> URIRef:
    if "://" in name:
        return URIRef(name)
    want = name.lower().replace("-", "")
    for s in set(g.subjects(PMK.hasSubTask, None)):
        if short(s).lower() == want:
            return s
    raise UnknownIndividual(name, f"no such task (tasks: {', '.join(task_names(g)) or 'none'})")


def _subtask(g: Graph, st: URIRef) -> SubTask:
    steps = []
    for f in g.objects(st, PMK.hasAtomicFunction):
        kind = _kind(g, f)
        if kind is None:
            raise MissingFact(short(f), "a kind of atomic function the planner knows "
                                         f"(one of {', '.join(sorted(set(KINDS)))})")
        steps.append(Function(iri=str(f), kind=kind, order=_int(g, f, PMK.order),
                              role=_one(g, f, PMK.objectRole),
                              destination=_one(g, f, PMK.destinationClass),
                              alternative=_one(g, f, PMK.alternative)))
    steps.sort(key=lambda f: (f.order, f.iri))
    return SubTask(iri=str(st), order=_int(g, st, PMK.order),
                   label=str(g.value(st, RDFS.label) or short(st)), steps=tuple(steps),
                   performer=_one(g, st, PMK.performedBy),
                   goal_surface=_one(g, st, PMK.goalSurface), goal_place=_one(g, st, PMK.goalPlace))


def _inherit_performers(subs: list[SubTask]) -> list[SubTask]:
    """A sub-task with no performer is done by whoever performs the next one."""
    out, nxt = [], None
    for st in reversed(subs):
        if st.performer is None and not st.perceptual and nxt is not None:
            st = replace(st, performer=nxt)
        nxt = st.performer or nxt
        out.append(st)
    return out[::-1]


def load_task(g: Graph, name: str) -> Task:
    """The task ``name`` (an IRI or a local name such as ``ServeWine``) with its sub-tasks."""
    iri = _resolve(g, name)
    target = _one(g, iri, PMK.targetClass)
    if target is None:
        raise MissingFact(short(iri), "pmk:targetClass (the class of artifact it serves)")
    subs = sorted((_subtask(g, st) for st in g.objects(iri, PMK.hasSubTask)
                   if isinstance(st, URIRef)), key=lambda s: (s.order, s.iri))
    if not subs:
        raise MissingFact(short(iri), "sub-tasks (pmk:hasSubTask)")
    return Task(iri=str(iri), target_class=target, subtasks=tuple(_inherit_performers(subs)))



def attribute(scope: Scope, steps: list, target: str, done: set[str] | frozenset[str] = frozenset()) -> list[str]:
    """The sub-task each plan step carries out (by action kind and role, in the task's order).

    Obstacle steps belong to the sub-task whose steps act on an obstacle; target steps are
    matched in order against the kinds of the remaining sub-tasks' target steps, skipping the
    sub-tasks already ``done`` (a plan made on resuming a task carries out only the rest).
    """
    subs = list(scope.subtasks)
    obstacle_st = next((st for st in subs if any(f.role == "obstacle" for f in st.steps)), None)
    queue = [(st, [f.kind for f in st.steps if f.role in ("target", None) and f.kind != "perceive"])
             for st in subs if st is not obstacle_st and st.iri not in done]
    out: list[str] = []
    for step in steps:
        if step.artifact not in (None, target) and obstacle_st is not None:
            out.append(obstacle_st.iri)
            continue
        while queue and not queue[0][1]:
            queue.pop(0)
        if queue and step.action in queue[0][1]:
            kinds = queue[0][1]
            kinds.remove(step.action)
            out.append(queue[0][0].iri)
        else:
            owner = next((st for st in subs if any(f.kind == step.action for f in st.steps)), None)
            out.append((owner or subs[-1]).iri if subs else "")
    return out
