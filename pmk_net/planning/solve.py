"""Solve a generated PDDL problem with pyperplan (FF heuristic, as the PMK paper used FF).

>>> from pmk_net.planning.model import Arm, Goal, Location, Robot, Situation
>>> s = Situation(robots={"r": Robot(iri="r", place="home")},
...               arms={"a": Arm(iri="a", robot="r")},
...               locations={"l1": Location(iri="l1", surface="t1"),
...                          "l2": Location(iri="l2", surface="t2")},
...               at={"o": "l1"}, pickable=frozenset({"o"}), approach={"o": "top"},
...               placeable=frozenset({("o", "l2")}),
...               reach=frozenset({("a", "l1", "home"), ("a", "l2", "home")}))
>>> [st.action for st in plan(s, Goal(artifact="o", surface="t2"), ["pick", "place"]).steps]
['pick', 'place']
"""

from __future__ import annotations

import logging
import time
from typing import Callable

from pmk_net.errors import NoPlan
from pmk_net.planning import pddl
from pmk_net.planning.model import Goal, Plan, Situation, Step

__all__ = ["plan", "solve_text", "SEARCHES"]

log = logging.getLogger(__name__)

SEARCHES = ("astar", "gbf", "ehc")


def solve_text(domain_text: str, problem_text: str, search: str = "astar",
               first: Callable[[str], bool] | None = None) -> list[str] | None:
    """Ground and search; the operator names of a plan, or None when the goal is unreachable.

    ``first`` marks operators to move as early as the plan stays valid (the task's sub-task
    order: clear the way before carrying the drink).
    """
    from pyperplan import grounding, search as searches
    from pyperplan.heuristics.relaxation import hFFHeuristic
    from pyperplan.pddl.parser import Parser

    parser = Parser(None)
    parser.domInput, parser.probInput = domain_text, problem_text
    dom = parser.parse_domain(read_from_file=False)
    task = grounding.ground(parser.parse_problem(dom, read_from_file=False))
    h = hFFHeuristic(task)
    if h(_Root(task.initial_state)) == float("inf"):
        return None  # unreachable even with delete effects ignored: no search needed
    run = {"astar": searches.astar_search, "gbf": searches.greedy_best_first_search,
           "ehc": searches.enforced_hillclimbing_search}[search]
    found = run(task, h)
    if found is None:
        return None
    return [op.name for op in (_hoist(task, found, first) if first else found)]


def _valid(task, ops) -> bool:
    state = task.initial_state
    for op in ops:
        if not op.applicable(state):
            return False
        state = op.apply(state)
    return task.goal_reached(state)


def _hoist(task, ops: list, first: Callable[[str], bool]) -> list:
    """Move each marked operator to the earliest position that keeps the plan valid."""
    ops = list(ops)
    for op in [o for o in ops if first(o.name)]:
        i = ops.index(op)
        for j in range(i):
            cand = ops[:j] + [op] + ops[j:i] + ops[i + 1:]
            if _valid(task, cand):
                ops = cand
                break
    return ops


class _Root:
    """The node shape pyperplan's heuristics read (they only look at ``state``)."""

    def __init__(self, state: frozenset[str]) -> None:
        self.state = state


def _diagnose(s: Situation, goal: Goal) -> str:
    """Say in the situation's own terms why a goal fails, where a simple reason exists."""
    o = goal.artifact
    if o not in s.at and o not in s.holding.values():
        return f"{o} is not at any known location and no arm holds it"
    if o not in s.pickable and not goal.served and goal.surface != _surface_of(s, o):
        return f"{o} cannot be picked (PMK: pick infeasible)"
    held = o in s.holding.values()
    if not held and not any(loc == s.at.get(o) for (_, loc, _) in s.reach):
        return f"no arm reaches {o} where it stands ({s.at.get(o)}; PMK: robot-reachability-grasping)"
    if goal.surface:
        spots = [loc for (x, loc) in s.placeable
                 if x == o and s.locations.get(loc) and s.locations[loc].surface == goal.surface]
        if not spots:
            return f"no placement region on {goal.surface} is suitable for {o}"
        if not any((a, loc, p) in s.reach for loc in spots for (a, _, p) in s.reach):
            return f"no arm reaches a placement region on {goal.surface}"
    if goal.served and not s.customer_places:
        return "no customer place is known"
    return ("the planner found no sequence of the sub-task's actions; an obstacle may be "
            "neither pickable nor pushable, or no free region is reachable")


def _surface_of(s: Situation, o: str) -> str | None:
    loc = s.at.get(o)
    return s.locations[loc].surface if loc else None


def plan(s: Situation, goal: Goal, functions: list[str] | tuple[str, ...],
         search: str = "astar") -> Plan:
    """A plan that reaches ``goal`` using the schemas of ``functions``; :class:`NoPlan` if none."""
    if search not in SEARCHES:
        raise ValueError(f"unknown search {search!r} (expected one of {SEARCHES})")
    names = pddl.Names()
    dom, prob = pddl.domain(functions), pddl.problem(s, goal, names)
    t0 = time.perf_counter()
    target = names.of(goal.artifact)
    ops = solve_text(dom, prob, search, first=lambda op: op.split()[3:4] != [target]
                     and op.split()[0].strip("(") in ("push", "pick-lateral", "pick-top", "place"))
    seconds = time.perf_counter() - t0
    if ops is None:
        raise NoPlan(goal.describe(), _diagnose(s, goal))
    steps = tuple(_step(op, names) for op in ops)
    log.info("planned %d steps in %.3f s", len(steps), seconds)
    return Plan(goal=goal, steps=steps, domain=dom, problem=prob, seconds=seconds)


def _step(op: str, n: pddl.Names) -> Step:
    name, *args = op.strip("()").split()
    iris = [n.iri(a) for a in args]
    action, _, approach = name.partition("-")
    if action in ("pick", "place", "push"):
        r, a, o, loc, surf, p = iris
        return Step(action=action, robot=r, arm=a, artifact=o, location=loc, surface=surf,
                    place=p, approach=approach or None, pddl=op)
    if action == "navigate":
        r, frm, to = iris
        return Step(action=action, robot=r, place=frm, target=to, pddl=op)
    r, a, o, p = iris
    return Step(action=action, robot=r, arm=a, artifact=o, place=p, pddl=op)
