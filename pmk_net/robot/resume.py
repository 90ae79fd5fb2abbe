"""Taking a task up again after a restart: what the knowledge says of its progress, what the
hands hold, and whether this robot's part is already done.

A restarted agent adopts its own graph from the others, so its ``pmk:taskStatus`` and
``pmk:holds`` facts of its previous life are in the merged view; the world kept running while it
was dead, so what it asked for last ran to its end. The hands' own sense (``robot_state``:
holding or not) decides what they hold; the knowledge says what.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from rdflib import URIRef

from pmk_net.errors import MissingFact, PmkError
from pmk_net.knowledge.lineage import ancestors
from pmk_net.planning.inquiry import Inquiry
from pmk_net.planning.session import goal_of, instances
from pmk_net.robot.knowing import all_poses, own_values, pose_of, rows
from pmk_net.vocab import PMK, short

if TYPE_CHECKING:
    from pmk_net.robot.mission import Mission

__all__ = ["recall", "seed_own", "describe", "already_done", "feel_hands", "take_hands", "goal_reached"]

#: how near the tool point, across (m), an unnamed held object's last perceived pose must be
NEAR_HAND = 0.15


def recall(m: "Mission") -> dict[str, str]:
    """``pmk:taskStatus`` of the task and of each of its sub-tasks, as the merged view has it."""
    iris = {m.task.iri, *(st.iri for st in m.task.subtasks)}
    return {r["t"]: str(r["s"]) for r in rows(m.k, "SELECT ?t ?s WHERE { ?t pmk:taskStatus ?s }")
            if r.get("t") in iris and r.get("s") is not None}


def seed_own(m: "Mission") -> bool:
    """Take over the status facts this agent wrote before a restart (so that setting a status
    replaces them); True when there were any: this is a restart."""
    mine = own_values(m.k, PMK.taskStatus)
    extra = []
    for iri, values in mine.items():
        m.status[iri] = str(values[0])
        extra += [(URIRef(iri), PMK.taskStatus, v) for v in values[1:]]
    if extra:
        m.k.assert_facts(remove=extra)
    return bool(mine)


def describe(m: "Mission", known: dict[str, str]) -> str:
    parts = [f"task {short(m.task.iri)} {known.get(m.task.iri, 'unknown')}"]
    parts += [f"{short(st.iri)} {known[st.iri]}" for st in m.task.subtasks if st.iri in known]
    return ", ".join(parts)


def already_done(m: "Mission", known: dict[str, str]) -> str | None:
    """Why this robot's part needs nothing more, from the status facts alone (or None)."""
    if known.get(m.task.iri) == "done":
        return f"pmk:taskStatus of {short(m.task.iri)} is done"
    mine = [st.iri for st in m.scope.subtasks]
    if mine and all(known.get(i) == "done" for i in mine):
        return "pmk:taskStatus of each of my sub-tasks is done"
    subs = list(m.task.subtasks)
    if mine:
        last = max(i for i, st in enumerate(subs) if st.iri in mine)
        later = [st for st in subs[last + 1:] if known.get(st.iri) in ("running", "done")]
        if later:
            return (f"the next sub-task, {short(later[0].iri)}, is {known[later[0].iri]}: "
                    f"my part was done")
    return None


def _held_in_knowledge(m: "Mission") -> dict[str, str]:
    out = {}
    for arm, gripper in m.x.body.grippers.items():
        found = rows(m.k, "SELECT ?o WHERE { <%s> pmk:holds ?o }" % gripper)
        if found and found[0].get("o"):
            out[arm] = found[0]["o"]
    return out


def _movable(m: "Mission", iri: str) -> bool:
    """Whether an individual is an artifact a hand may hold: typed, and no class of it, up its
    lineage (pmk:isFixed is declared on ioc:Table, not on ioc:MainTable), is fixed."""
    cls = [URIRef(r["c"]) for r in rows(m.k, "SELECT ?c WHERE { <%s> a ?c }" % iri) if isinstance(r.get("c"), str)]
    lineage = {a for c in cls for a in ancestors(m.onto, c)}
    return bool(cls) and not any(str(m.onto.value(c, PMK.isFixed)).lower() == "true" for c in lineage)


def _nearest_to(m: "Mission", tcp: list[float], taken: set[str]) -> str | None:
    """The movable object last perceived nearest below the hand, measured across (a grasp
    lifts what it took straight up from where a camera last saw it)."""
    best = None
    for iri, pose in all_poses(m.k).items():
        if iri in taken or not _movable(m, iri) or not -0.1 <= tcp[2] - pose.position[2] <= 0.4:
            continue
        d = math.dist(pose.position[:2], tcp[:2])
        if d <= NEAR_HAND and (best is None or d < best[0]):
            best = (d, iri)
    return best[1] if best else None


def _grasp_height(m: "Mission", o: str) -> float:
    found = m.ask("manipulation-constraints", {"artifact": o}).answers
    parts = (found[0].get("grasp_parts") if found else None) or []
    heights = [float(p["height"]) for p in parts if isinstance(p, dict) and p.get("height") is not None]
    return heights[0] if heights else 0.0


def feel_hands(m: "Mission") -> None:
    """Before anything moves: which arms hold something (their own sense), and what, as far as
    ``pmk:holds`` says (an arm that holds what the knowledge does not name is marked busy, so
    that no look or rest move swings it); a ``pmk:holds`` of an empty hand is removed."""
    x = m.x
    known = _held_in_knowledge(m)
    for arm, gripper in x.body.grippers.items():
        o = known.get(arm)
        if x.hand(arm).get("holding"):
            x.held[arm] = o or ""
            if o:
                m.say(f"  resuming: {short(gripper)} holds {short(o)} (pmk:holds, and the hand feels it)")
            continue
        if o:
            m.say(f"  resuming: the knowledge said {short(gripper)} holds {short(o)}; the hand is empty")
            m.k.assert_facts(remove=[(URIRef(gripper), PMK.holds, URIRef(o))])
        x.held.pop(arm, None)


def take_hands(m: "Mission") -> None:
    """After perceiving: name what a busy hand holds (the object last perceived nearest below
    it, when a grasp ended after the agent died), remember where each held object sits in its
    hand, and assert its pose as the hand implies it."""
    x = m.x
    look_again(m)
    for arm, o in list(x.held.items()):
        state = x.hand(arm)
        tcp = state.get("tcp_position")
        if not tcp:
            continue
        if not o:
            gripper = x.body.grippers.get(arm, arm)
            o = _nearest_to(m, tcp, {v for v in x.held.values() if v})
            if o is None:
                raise MissingFact(short(gripper), "what it holds (the hand holds something no "
                                                  "camera saw near it)")
            x.held[arm] = o
            m.k.assert_facts(add=[(URIRef(gripper), PMK.holds, URIRef(o))])
            m.say(f"  resuming: {short(gripper)} holds something: {short(o)}, the object last "
                  f"seen nearest below the hand")
        if arm not in x.in_hand:
            seen = x.eyes.tracker.known().get(o)
            x.grip(arm, seen.position if seen is not None else
                   (tcp[0], tcp[1], tcp[2] - _grasp_height(m, o)))
    x.feel()


def look_again(m: "Mission") -> None:
    """An object whose newest pose is one of this robot's hands' but which no hand holds now
    was let go after the agent died: look where the hand last had it."""
    for gripper in m.x.body.grippers.values():
        for r in rows(m.k, "SELECT ?o WHERE { ?o pmk:perceivedBy <%s> }" % gripper):
            o = r.get("o")
            if not o or o in m.x.held.values():
                continue
            try:
                where = pose_of(m.k, o).position
            except PmkError:
                continue
            m.say(f"  resuming: {short(o)} was last where {short(gripper)} held it; looking there")
            m.x.see(where, want=o)


def goal_reached(m: "Mission") -> str | None:
    """The goal of this robot's part, if it already holds in the shared knowledge."""
    targets = instances(Inquiry(m.k.ask), m.world, m.task.target_class)
    if not targets:
        return None
    t = targets[0]
    if m.scope.served:
        at = [r["p"] for r in rows(m.k, "SELECT ?p WHERE { <%s> pmk:locatedAt ?p }" % t)]
        places = set(instances(Inquiry(m.k.ask), m.world, m.scope.destination or "")) | {m.scope.destination}
        hit = next((p for p in at if p in places), None)
        return f"pmk:locatedAt({short(t)}, {short(hit)}) holds" if hit else None
    if t in m.x.held.values():
        return None
    goal = goal_of(m.scope, lambda c: instances(Inquiry(m.k.ask), m.world, c), t)
    if m.ask("spatial", {"subject": t, "relation": "on", "object": goal.surface}).answers:
        return f"spatial(subject={short(t)}, relation=on, object={short(goal.surface)}) holds"
    return None

