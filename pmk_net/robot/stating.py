"""A robot states its own doing as facts: each step it carries out (what, with which arguments,
when it started and ended, its outcome and why), and where each arm's tool point is at the end
of the step. A few triples a step, not a stream: the view draws them (arm frames, the plan's
Log) and any agent may ask them (docs/vocabulary.md, "The robots' own state").

``Executor.run`` goes through :func:`run`; stating never makes a step fail: a fact that cannot
be asserted is logged and the step's own outcome stands.
"""

from __future__ import annotations

import logging
import math
import time
import weakref
from typing import Any

from rdflib import Literal, URIRef

from pmk_net.errors import PmkError
from pmk_net.geometry import matrix_to_quat
from pmk_net.vocab import PMK, RDF, individual

__all__ = ["run", "step_facts", "end_facts", "tool_facts", "TOOL_PROPS", "MOVED"]

log = logging.getLogger(__name__)

#: a tool point that moved less than this (m) or turned less than ~0.6 degrees is not restated
MOVED = 0.002
#: executor -> arm IRI -> the tool facts it last stated
_SAID: "weakref.WeakKeyDictionary[Any, dict[str, list]]" = weakref.WeakKeyDictionary()
TOOL_PROPS = (PMK.toolX, PMK.toolY, PMK.toolZ, PMK.toolQX, PMK.toolQY, PMK.toolQZ, PMK.toolQW)


def step_facts(world: str, robot: str, step: Any, started_ns: int) -> tuple[URIRef, list]:
    """The step's IRI and the facts that say it has started.

    >>> from pmk_net.planning.model import Step
    >>> s, facts = step_facts("w1", "yumi", Step(action="pick", robot="r", pddl="(pick r a)"), 5)
    >>> s.endswith("/yumi-step-5"), len(facts)
    (True, 5)
    """
    s = URIRef(individual(world, f"{robot}-step-{started_ns}"))
    return s, [(s, RDF.type, PMK.StepRun), (s, PMK.stepOf, URIRef(individual(world, robot))),
               (s, PMK.stepAction, Literal(step.action)), (s, PMK.stepText, Literal(step.pddl or step.action)),
               (s, PMK.startedNs, Literal(int(started_ns)))]


def end_facts(s: URIRef, outcome: str, reason: str, ended_ns: int) -> list:
    """The facts that say how the step ended (``outcome``: done or failed)."""
    return [(s, PMK.endedNs, Literal(int(ended_ns))), (s, PMK.stepOutcome, Literal(outcome)),
            (s, PMK.stepReason, Literal(reason))]


def tool_facts(arm: str, tcp: Any, rot: Any) -> list:
    """An arm's tool point (world frame) and orientation (a unit quaternion x, y, z, w)."""
    q = [float(v) for v in matrix_to_quat([[float(v) for v in row] for row in rot])]
    values = [float(v) for v in tcp] + q
    if len(values) != 7 or not all(math.isfinite(v) for v in values):
        raise PmkError(f"a tool pose of {arm} is not 3 + 4 finite numbers: {values}")
    return [(URIRef(arm), p, Literal(v)) for p, v in zip(TOOL_PROPS, values)]


def _changed(old: list, new: list) -> bool:
    if not old:
        return True
    a, b = [float(o[2]) for o in old], [float(n[2]) for n in new]
    dot = abs(sum(x * y for x, y in zip(a[3:], b[3:])))
    return math.dist(a[:3], b[:3]) >= MOVED or dot < 0.99998


def _before(x: Any, arm: str) -> list:
    """The tool facts the knowledge holds of ``arm`` (what a life before a restart stated)."""
    rows = x.k.ask("sparql", {"query": "SELECT ?p ?v WHERE { <%s> ?p ?v }" % arm}).answers
    return [(URIRef(arm), URIRef(r["p"]), Literal(r["v"])) for r in rows
            if URIRef(str(r.get("p"))) in TOOL_PROPS and isinstance(r.get("v"), (int, float))]


def _tools(x: Any) -> tuple[list, list]:
    """(remove, add) for every arm whose tool point moved since it was last stated."""
    said = _SAID.setdefault(x, {})
    arms = x.world.robot_state(x.body.robot).get("arms") or {}
    remove, add = [], []
    for arm, name in x.body.arm_names.items():
        state = arms.get(name or "arm") or {}
        if not state.get("tcp_position") or not state.get("tcp_rotation"):
            continue
        new = tool_facts(arm, state["tcp_position"], state["tcp_rotation"])
        if arm not in said:
            said[arm] = _before(x, arm)
        if _changed(said[arm], new):
            remove += said[arm]
            add += new
            said[arm] = new
    return remove, add


def _say(x: Any, add: list, remove: list = ()) -> None:
    try:
        x.k.assert_facts(add=add, remove=list(remove))
    except PmkError as exc:
        log.warning("%s: could not state its step: %s", x.body.robot, exc)


def run(x: Any, step: Any, sv: Any) -> str:
    """Carry out ``step`` with executor ``x`` (its ``_<action>`` method), stating it."""
    s, facts = step_facts(x.world_name, x.body.robot, step, time.time_ns())
    _say(x, facts)
    outcome, reason = "failed", ""
    try:
        reason = getattr(x, f"_{step.action}")(step, sv)
        outcome = "done"
        return reason
    except Exception as exc:
        reason = getattr(exc, "why", None) or f"{type(exc).__name__}: {exc}"
        raise
    finally:
        try:
            remove, add = _tools(x)
        except PmkError as exc:  # the arms' state is asked of the world, which may not answer
            log.warning("%s: no tool points after %s: %s", x.body.robot, step.action, exc)
            remove, add = [], []
        _say(x, end_facts(s, outcome, str(reason), time.time_ns()) + add, remove)
