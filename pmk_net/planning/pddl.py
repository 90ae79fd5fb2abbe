"""PDDL text from knowledge: a domain from a sub-task's atomic functions, a problem from a situation.

Each atomic function of the task ontology (``ioc:Push``, ``ioc:Pick``, …) names one action
schema below; the domain holds the schemas of the functions the sub-task lists, so what a robot
may do is decided by the knowledge, not by this module. STRIPS with types only: pyperplan has
no negative preconditions or costs, so "free" and "handempty" are facts of their own. A
hand-over between arms is a place on a region both reach followed by a pick (the task ontology's
"transfer via the smallTable"); ``serve`` gives the held artifact to the customer.

>>> print(domain(["navigate"]).splitlines()[0])
(define (domain pmk-serve)
>>> Names().of("https://w3id.org/pmk-net/world/ioclab/wineGlass01")
'wineglass01'
"""

from __future__ import annotations

import re

from pmk_net.errors import BadArguments
from pmk_net.planning.model import Goal, Situation

__all__ = ["SCHEMAS", "FUNCTIONS", "Names", "domain", "problem"]

_COMMON = ("(?r - robot ?a - arm ?o - artifact ?l - location ?s - artifact ?p - place)",
           "(arm-of ?a ?r) (robot-at ?r ?p) (reach ?a ?l ?p) (location-of ?l ?s)")


def _pick(approach: str) -> str:
    # a pick needs the arm to take the object where it stands (pick-reach), not only to reach
    # the location as a place does
    return f"""(:action pick-{approach}
  :parameters {_COMMON[0]}
  :precondition (and {_COMMON[1]} (pick-reach ?a ?l ?p) (at ?o ?l) (on-surface ?o ?s) (handempty ?a)
                     (pickable ?o) (grasp-{approach} ?o))
  :effect (and (holding ?a ?o) (free ?l)
               (not (at ?o ?l)) (not (on-surface ?o ?s)) (not (handempty ?a))))"""


#: schema name -> PDDL action text
SCHEMAS: dict[str, str] = {
    "pick-lateral": _pick("lateral"),
    "pick-top": _pick("top"),
    "place": f"""(:action place
  :parameters {_COMMON[0]}
  :precondition (and {_COMMON[1]} (holding ?a ?o) (free ?l) (placeable ?o ?l) (place-reach ?a ?o ?l))
  :effect (and (at ?o ?l) (on-surface ?o ?s) (handempty ?a)
               (not (holding ?a ?o)) (not (free ?l))))""",
    "push": f"""(:action push
  :parameters {_COMMON[0]}
  :precondition (and {_COMMON[1]} (at ?o ?l) (handempty ?a) (pushable ?o))
  :effect (and (free ?l) (not (at ?o ?l))))""",
    "navigate": """(:action navigate
  :parameters (?r - robot ?from - place ?to - place)
  :precondition (and (mobile ?r) (robot-at ?r ?from))
  :effect (and (robot-at ?r ?to) (not (robot-at ?r ?from))))""",
    "serve": """(:action serve
  :parameters (?r - robot ?a - arm ?o - artifact ?p - place)
  :precondition (and (arm-of ?a ?r) (robot-at ?r ?p) (customer-at ?p) (holding ?a ?o))
  :effect (and (served ?o) (handempty ?a) (not (holding ?a ?o))))""",
}

#: atomic-function name (the local name of its IRI, lower case) -> the schemas it stands for
FUNCTIONS: dict[str, tuple[str, ...]] = {
    "pick": ("pick-lateral", "pick-top"),
    "place": ("place",),
    "push": ("push",),
    "navigate": ("navigate",),
    "serve": ("serve",),
}

_PREDICATES = """(arm-of ?a - arm ?r - robot) (robot-at ?r - robot ?p - place) (mobile ?r - robot)
    (reach ?a - arm ?l - location ?p - place) (pick-reach ?a - arm ?l - location ?p - place)
    (place-reach ?a - arm ?o - artifact ?l - location)
    (location-of ?l - location ?s - artifact) (at ?o - artifact ?l - location) (on-surface ?o - artifact ?s - artifact)
    (free ?l - location) (handempty ?a - arm) (holding ?a - arm ?o - artifact)
    (pickable ?o - artifact) (pushable ?o - artifact) (grasp-lateral ?o - artifact)
    (grasp-top ?o - artifact) (placeable ?o - artifact ?l - location)
    (customer-at ?p - place) (served ?o - artifact)"""


def domain(functions: list[str] | tuple[str, ...]) -> str:
    """The PDDL domain holding the schemas of the given atomic functions."""
    schemas: list[str] = []
    for f in functions:
        if f not in FUNCTIONS:
            raise BadArguments(f"atomic function {f!r} has no action schema "
                               f"(known: {', '.join(sorted(FUNCTIONS))})")
        schemas += [s for s in FUNCTIONS[f] if s not in schemas]
    if not schemas:
        raise BadArguments("a sub-task with no atomic functions cannot be planned")
    body = "\n".join(SCHEMAS[s] for s in schemas)
    return (f"(define (domain pmk-serve)\n(:requirements :strips :typing)\n"
            f"(:types robot arm artifact location place)\n(:predicates {_PREDICATES})\n"
            f"{body}\n)\n")


class Names:
    """A two-way table of IRIs and the PDDL names made from their local part."""

    def __init__(self) -> None:
        self._by_iri: dict[str, str] = {}
        self._by_name: dict[str, str] = {}

    def of(self, iri: str) -> str:
        if iri in self._by_iri:
            return self._by_iri[iri]
        local = re.split(r"[/#]", iri.rstrip("/#"))[-1].lower()
        base = re.sub(r"[^a-z0-9-]+", "-", local).strip("-") or "x"
        base = base if base[0].isalpha() else f"x{base}"
        name, n = base, 1
        while name in self._by_name:
            n += 1
            name = f"{base}-{n}"
        self._by_iri[iri], self._by_name[name] = name, iri
        return name

    def iri(self, name: str) -> str:
        return self._by_name[name]


def _init_facts(s: Situation, n: Names) -> list[str]:
    facts = [f"(arm-of {n.of(a.iri)} {n.of(a.robot)})" for a in s.arms.values()]
    facts += [f"(robot-at {n.of(r.iri)} {n.of(r.place)})" for r in s.robots.values()]
    facts += [f"(mobile {n.of(r.iri)})" for r in s.robots.values() if r.mobile]
    facts += [f"(location-of {n.of(loc.iri)} {n.of(loc.surface)})" for loc in s.locations.values()]
    facts += [f"(free {n.of(loc)})" for loc in s.locations if s.free(loc)]
    for o, loc in s.at.items():
        facts += [f"(at {n.of(o)} {n.of(loc)})",
                  f"(on-surface {n.of(o)} {n.of(s.locations[loc].surface)})"]
    busy = set(s.holding)
    facts += [f"(handempty {n.of(a)})" for a in s.arms if a not in busy]
    facts += [f"(holding {n.of(a)} {n.of(o)})" for a, o in s.holding.items()]
    facts += [f"(pickable {n.of(o)})" for o in sorted(s.pickable)]
    facts += [f"(pushable {n.of(o)})" for o in sorted(s.pushable)]
    facts += [f"(grasp-{ap} {n.of(o)})" for o, ap in s.approach.items()]
    facts += [f"(placeable {n.of(o)} {n.of(loc)})" for o, loc in sorted(s.placeable)]
    facts += [f"(reach {n.of(a)} {n.of(loc)} {n.of(p)})" for a, loc, p in sorted(s.reach)]
    picks = s.reach if s.pick_reach is None else s.pick_reach
    facts += [f"(pick-reach {n.of(a)} {n.of(loc)} {n.of(p)})" for a, loc, p in sorted(picks)]
    sets_down = s.place_reach if s.place_reach is not None else {
        (a, o, loc) for a, loc, _ in s.reach for o in {o for o, _ in s.placeable}}
    facts += [f"(place-reach {n.of(a)} {n.of(o)} {n.of(loc)})" for a, o, loc in sorted(sets_down)]
    facts += [f"(customer-at {n.of(p)})" for p in sorted(s.customer_places)]
    return facts


def _objects(s: Situation, goal: Goal, n: Names) -> str:
    surfaces = {loc.surface for loc in s.locations.values()}
    groups = {
        "robot": sorted(s.robots), "arm": sorted(s.arms), "location": sorted(s.locations),
        "place": sorted(s.all_places()),
        "artifact": sorted(s.artifacts() | surfaces | {goal.artifact}
                           | ({goal.surface} if goal.surface else set())),
    }
    return "\n  ".join(" ".join(n.of(i) for i in items) + f" - {kind}"
                       for kind, items in groups.items() if items)


def problem(s: Situation, goal: Goal, names: Names) -> str:
    """The PDDL problem: the situation as initial facts and the goal as one fact."""
    objects = _objects(s, goal, names)  # names every IRI before facts refer to them
    init = "\n  ".join(_init_facts(s, names))
    target = (f"(served {names.of(goal.artifact)})" if goal.served
              else f"(on-surface {names.of(goal.artifact)} {names.of(goal.surface or '')})")
    return (f"(define (problem pmk-task) (:domain pmk-serve)\n(:objects\n  {objects})\n"
            f"(:init\n  {init})\n(:goal (and {target}))\n)\n")
