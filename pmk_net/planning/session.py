"""One robot's planning session: from a task name and PMK to a plan, with the questions asked.

>>> from pmk_net.planning.tasks import Scope
>>> goal_of(Scope(subtasks=(), functions=("serve",), destination="urn:x:C", served=True), list)
Traceback (most recent call last):
...
pmk_net.errors.MissingFact: the task has no target individual
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from pmk_net.errors import MissingFact, NoPlan
from pmk_net.planning.inquiry import Inquiry
from pmk_net.planning.model import Goal, Plan
from pmk_net.planning.situation import Survey, survey
from pmk_net.planning.solve import plan
from pmk_net.planning.tasks import Scope, Task
from pmk_net.planning.turn import TurnFirst
from pmk_net.vocab import short, world_ns

__all__ = ["Session", "prepare", "instances", "goal_of", "choose_target"]



@dataclass
class Session:
    task: Task
    scope: Scope
    target: str
    goal: Goal
    plan: Plan
    survey: Survey
    inquiry: Inquiry


def instances(inq: Inquiry, world: str, cls: str) -> list[str]:
    """World individuals of class ``cls`` or a subclass, in IRI order."""
    rows = inq.sparql(
        "SELECT DISTINCT ?x WHERE { ?x a ?c . ?c rdfs:subClassOf* <%s> . "
        "FILTER(STRSTARTS(STR(?x), \"%s\")) } ORDER BY ?x" % (cls, world_ns(world)))
    return [r["x"] for r in rows]


def goal_of(scope: Scope, find: Callable[[str], list[str]], target: str | None = None) -> Goal:
    """The goal of a robot's sub-tasks: the target on the destination surface, or served."""
    if not target:
        raise MissingFact("the task", "target individual")
    if scope.destination is None:
        raise MissingFact("the robot's sub-tasks", "destination (pmk:destinationClass)")
    if scope.served:
        return Goal(artifact=target, served=True)
    surfaces = find(scope.destination)
    if not surfaces:
        raise MissingFact(scope.destination, "perceived individual (the goal surface)")
    return Goal(artifact=target, surface=surfaces[0])


def choose_target(inq: Inquiry, targets: list[str], robot: str, *, mobile: bool = False,
                  prefer: str | None = None) -> str:
    """Of several individuals of the task's class, the one to serve: ``prefer`` (the one the
    previous robot's goal holds) when it is one of them; else, for a robot that does not drive
    there, the first that an arm of ``robot`` reaches (PMK's robot-reachability-grasping, asked
    and kept in the transcript); else the first."""
    if prefer in targets:
        return prefer
    if len(targets) < 2 or mobile:
        return targets[0]
    inq.step = "0. which of them to serve: one that an arm reaches"
    for t in targets:
        if inq("robot-reachability-grasping", artifact=t, robot=robot):
            return t
    return targets[0]


def prepare(ask: Callable[[str, dict], Any], task: Task, *, world: str, robot: str,
            robot_class: str, search: str = "astar", place: str | None = None,
            prefer: str | None = None) -> Session:
    """Ask PMK the paper's questions for ``robot``'s part of ``task`` and plan it."""
    inq = Inquiry(ask)
    scope = task.scope({robot_class})
    if not scope.functions:
        raise MissingFact(robot_class, f"sub-task in {task.iri} (pmk:performedBy)")
    targets = instances(inq, world, task.target_class)
    if not targets:
        raise MissingFact(task.target_class, "perceived individual (the task's target)")
    targets = [choose_target(inq, targets, robot, mobile=scope.mobile, prefer=prefer)]
    goal = goal_of(scope, lambda c: instances(inq, world, c), targets[0])
    customer = None
    if scope.served:  # the place's individual (w:customer) where known, else its class
        customer = (instances(inq, world, scope.destination) or [scope.destination])[0]
    situation, sv = survey(inq, robot=robot, target=targets[0], mobile=scope.mobile,
                           customer=customer, place=place)
    try:
        found = plan(situation, goal, scope.functions, search)
    except NoPlan as exc:
        if sv.turn is None:
            raise
        # no arm takes the target where its container stands; PMK says how the container would
        # have to turn for one to: the mission turns it, looks again and plans afresh
        raise TurnFirst(exc.goal, f"{exc.reason}; PMK: with {sv.turn.container} turned "
                                  f"{sv.turn.degrees:+.0f} deg the {short(sv.turn.arm)} would",
                        sv.turn) from None
    return Session(task, scope, targets[0], goal, found, sv, inq)
