"""Knowledge traffic in, views out: the one pipeline behind ``pmk inspect --foxglove`` (entries of
a recording, in receive order) and ``pmk view`` (the same entries, live from zenoh).

It keeps every delta seen, a replica of everything (``/beliefs``) and, for each agent that sends
digests, a replica at that digest's version vector, its own graph to its last delta: what that
agent's own replica held (``/beliefs/<agent>``). Call :meth:`Feed.take` for each entry and :meth:`Feed.tick` every
``period`` of (recorded or wall) time; one thread only.

    feed = Feed("ioclab", views, ontology=load_ontology())
    for e in rec.entries:
        feed.advance(e.log_time)
        feed.take(e)
    feed.tick(rec.end)
"""

from __future__ import annotations

import logging
import re
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from pmk_net.errors import PmkError
from pmk_net.geometry import invert, quat_to_matrix, rotation_z, transform
from pmk_net.knowledge.ontology import functional_properties
from pmk_net.knowledge.replica import Replica
from pmk_net.recording.format import LIVELINESS, Entry, as_json, unpack_liveliness
from pmk_net.transport import keys
from pmk_net.view.channels import WORLD, Views
from pmk_net.view.model import EYE_PROPS, TOOL_PROPS, Beliefs, beliefs
from pmk_net.vocab import PMK, short
from pmk_net.wire import Delta, Digest
from pmk_net.wire.frames import PerceivedFrame
from pmk_net.wire.messages import AnswerRecord

__all__ = ["Feed", "VIEWER", "ALL"]

log = logging.getLogger(__name__)

#: the agent name of the viewer's replicas (never a writer: it only reads)
VIEWER = "pmk-view"
#: the topic of everything the traffic held
ALL = "/beliefs"
_POSE = {PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw, *TOOL_PROPS, *EYE_PROPS}
_PREFIX = re.compile(r"PREFIX\s+[^\s:]*:\s*<[^>]*>", re.IGNORECASE)
_STORY = {PMK.taskStatus: "status", PMK.holds: "holds", PMK.locatedAt: "located at"}

#: fetch(writer, first seq, last seq) -> the deltas it could get (a live viewer's gap repair)
Fetch = Callable[[str, int, int], list[Delta]]


@dataclass
class _Held:
    """One topic's replica and what was last drawn of it."""

    replica: Replica
    dirty: bool = True
    beliefs: Beliefs | None = None
    drawn_at: int = 0


@dataclass
class Feed:
    world: str
    views: Views
    ontology: Any
    fetch: Fetch | None = None
    period_ns: int = 500_000_000
    refresh_ns: int = 2_000_000_000
    deltas: dict[str, dict[int, Delta]] = field(default_factory=dict)
    digests: dict[str, Digest] = field(default_factory=dict)
    topics: dict[str, _Held] = field(default_factory=dict)
    counts: Counter = field(default_factory=Counter)
    rejected: int = 0
    next_tick: int | None = None
    _bases: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    _frames: dict[str, tuple[str, tuple[float, ...]]] = field(default_factory=dict)
    _asked: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.functional = functional_properties(self.ontology)
        self.topics[ALL] = _Held(self._replica())

    def _replica(self) -> Replica:
        return Replica(self.world, VIEWER, functional=self.functional)

    # --- time ------------------------------------------------------------------------------
    def advance(self, t: int) -> None:
        """Tick for every period boundary up to ``t``."""
        if self.next_tick is None:
            self.next_tick = t + self.period_ns
        while t >= self.next_tick:
            self.tick(self.next_tick)
            self.next_tick += self.period_ns

    def tick(self, t: int) -> None:
        """Draw every changed (or long undrawn) scene at ``t``, and the rates of the last period."""
        for topic, held in self.topics.items():
            if held.dirty or t - held.drawn_at >= self.refresh_ns:
                self.draw(topic, t)
        if self.counts or self.deltas:
            secs = self.period_ns / 1e9
            self.views.json("/stats/rate", "pmk.Rates", {w: self.counts.get(w, 0) / secs for w in sorted(self.deltas)}, t)
            self.counts.clear()

    def draw(self, topic: str, t: int) -> Beliefs:
        held = self.topics[topic]
        if held.dirty or held.beliefs is None:
            held.beliefs = beliefs(held.replica, self.ontology, world=self.world)
            held.dirty = False
        self.views.scene(topic, held.beliefs, t)
        held.drawn_at = t
        if topic == ALL:
            self._transforms(held.beliefs, t, force=True)
        return held.beliefs

    # --- traffic -----------------------------------------------------------------------------
    def take(self, e: Entry) -> None:
        """One message of the world (a bad one is logged and changes nothing)."""
        try:
            if e.kind == "delta":
                self._delta(Delta.from_msgpack(e.payload), e.log_time, e.agent)
            elif e.kind == "digest":
                self._digest(Digest.from_msgpack(e.payload), e.log_time)
            elif e.kind == "answers":
                self._answer(AnswerRecord.from_msgpack(e.payload), e.log_time)
            elif e.kind == LIVELINESS:
                r = unpack_liveliness(e.payload)
                self.views.log(e.log_time, str(r["agent"]), "joined the world" if r["alive"] else "left the world")
            elif e.kind == keys.FRAMES:
                self._frame(PerceivedFrame.from_msgpack(e.payload), e.log_time)
        except PmkError as exc:
            self.rejected += 1
            self.views.log(e.log_time, e.agent or "?", f"rejected a message on {e.key}: {exc}", "warning")

    def _delta(self, d: Delta, t: int, on_key: str | None = None, fetched: bool = False) -> None:
        if on_key is not None and d.agent != on_key:
            raise PmkError(f"delta of {d.agent} on the key of {on_key}")
        self.topics[ALL].replica.check(d)
        mine = self.deltas.setdefault(d.agent, {})
        if d.seq in mine:
            return
        mine[d.seq] = d
        if not fetched:  # a fetched delta's age says nothing of the network
            self.counts[d.agent] += 1
            self.views.json(f"/stats/deltas/{d.agent}", "pmk.DeltaStat",
                            {"agent": d.agent, "seq": d.seq, "latency_ms": (t - d.time_ns) / 1e6,
                             "triples": len(d.add) + len(d.remove)}, t)
        offer = self.topics[ALL].replica.offer(d)
        for applied in offer.applied:
            self._story(applied)
        if offer.applied:
            self.topics[ALL].dirty = True
            if any(p in _POSE for x in offer.applied for _, p, _ in x.add):
                self._transforms(beliefs_frames(self.topics[ALL].replica, self.ontology, self.world),
                                 max(x.time_ns for x in offer.applied))
        if offer.gap is not None:
            self._ask(d.agent, *offer.gap, t)
        for agent in list(self.digests):  # a digest may have waited for this delta
            self._catch_up(agent)

    def _story(self, d: Delta) -> None:
        """The plan's progress as it is knowledge: each step the robots state (its start, its
        outcome and why), task status, what is held, where it was delivered."""
        graph = self.topics[ALL].replica.merged.graph
        for s, p, o in d.add:
            what = _STORY.get(p)
            if p == PMK.startedNs:
                self.views.log(_int(o, d.time_ns), d.agent, f"step started: {_step(graph, s)}")
            elif p == PMK.stepOutcome:
                why = graph.value(s, PMK.stepReason)
                level = "error" if str(o) == "failed" else "info"
                self.views.log(_int(graph.value(s, PMK.endedNs), d.time_ns), d.agent,
                               f"step {o}: {_step(graph, s)}" + (f": {why}" if why else ""), level)
            elif what == "status":
                level = "error" if str(o) == "failed" else "info"
                self.views.log(d.time_ns, d.agent, f"{short(s)}: {o}", level)
            elif what == "holds":
                self.views.log(d.time_ns, d.agent, f"{short(s)} holds {short(o)}")
            elif what:
                self.views.log(d.time_ns, d.agent, f"{short(s)} {what} {short(o)}")
        still = {(s, p) for s, p, _ in d.add}
        for s, p, o in d.remove:
            if p == PMK.holds and (s, p) not in still:
                self.views.log(d.time_ns, d.agent, f"{short(s)} released {short(o)}")

    def _digest(self, g: Digest, t: int) -> None:
        self.digests[g.agent] = g
        topic = f"{ALL}/{g.agent}"
        if topic not in self.topics:
            self.topics[topic] = _Held(self._replica())
        self._catch_up(g.agent)
        for w, seq in g.vv.items():
            have = max(self.deltas.get(w, {0: None}))
            if seq > have:
                self._ask(w, have + 1, seq, t)
        last = {a: (x.vv, x.hashes) for a, x in self.digests.items()}
        same = len({repr(sorted(v.items())) + repr(sorted(h.items())) for v, h in last.values()}) == 1
        held = {a: int(self.topics[f"{ALL}/{a}"].replica.hashes() == x.hashes) for a, x in sorted(self.digests.items())}
        self.views.json("/stats/digests", "pmk.Digests", {"agree": int(same), "agents": held}, t)

    def _catch_up(self, agent: str) -> None:
        """Bring ``agent``'s replica to its last digest's vv with the deltas held, and its own
        graph to its last delta held (an agent applies its own deltas before it sends them)."""
        g, held = self.digests[agent], self.topics[f"{ALL}/{agent}"]
        vv = dict(g.vv)
        if self.deltas.get(agent):
            vv[agent] = max(vv.get(agent, 0), max(self.deltas[agent]))
        r = held.replica
        if any(r.seq(w) > seq for w, seq in vv.items()) or any(w not in vv for w in r.vv()):
            held.replica = r = self._replica()  # it went back (a restart): live it again from the start
            held.dirty = True
        for w, seq in vv.items():
            mine = self.deltas.get(w, {})
            while r.seq(w) < seq and (r.seq(w) + 1) in mine:
                r.offer(mine[r.seq(w) + 1])
                held.dirty = True

    def _ask(self, writer: str, start: int, end: int, t: int) -> None:
        if self.fetch is None or self._asked.get(writer, -10**19) > t - 2_000_000_000:
            return
        self._asked[writer] = t
        try:
            got = self.fetch(writer, start, end)
        except PmkError as exc:
            log.warning("could not fetch deltas %d..%d of %s: %s", start, end, writer, exc)
            return
        log.info("asked deltas %d..%d of %s: got %d", start, end, writer, len(got))
        for d in got:
            if d.agent == writer:
                self._delta(d, t, fetched=True)

    def _answer(self, a: AnswerRecord, t: int) -> None:
        reply, error = a.reply or {}, a.error
        msg: dict[str, Any] = {"agent": a.agent, "predicate": a.predicate,
                               "args": as_json(a.args, binary="hex"), "duration_ms": a.duration_ns / 1e6}
        if isinstance(error, dict):
            msg["error"] = as_json(error, binary="hex")
            self.views.log(t, a.agent, f"asked {a.predicate}({_args(a.args)}): {error.get('error')}: "
                                       f"{error.get('message')}", "warning")
        else:
            answers = reply.get("answers") if isinstance(reply, dict) else None
            msg["answers"] = as_json(answers or [], binary="hex")
            msg["explanation"] = [str(x) for x in (reply.get("explanation") or [])] if isinstance(reply, dict) else []
            # the robots poll with SPARQL all the time: those lines are debug, the predicates info
            why = "".join(f"\n  {x}" for x in msg["explanation"][:12])  # the reasons, one a line
            self.views.log(t, a.agent, f"asked {a.predicate}({_args(a.args)}): {len(answers or [])} answer(s) "
                                       f"in {a.duration_ns / 1e6:.1f} ms{why}", "debug" if a.predicate == "sparql" else "info")
        self.views.json("/answers", "pmk.Answer", msg, t)

    # --- frames -----------------------------------------------------------------------------
    def _frame(self, f: PerceivedFrame, t: int) -> None:
        c2w = np.array(f.camera2world).reshape(4, 4)
        base = self._bases.get(f.mount)
        if f.mount != WORLD and base is not None:
            parent, T = f.mount, invert(_base_pose(base)) @ c2w
        else:
            parent, T = WORLD, c2w
        self.views.transforms([(parent, f.camera, T)], f.time_ns, log_time=t)
        self.views.frame(f, f.camera, t)

    def _transforms(self, b: Beliefs, t: int, force: bool = False) -> None:
        """world -> each base -> its arms' tool points and its cameras (those whose pose changed,
        or all with ``force``); a part is placed under its base as the base stands now."""
        items = []
        for r in b.robots:
            self._bases[r.name] = (*r.position, r.yaw)
        for child, parent, world2child in _frames_of(b):
            T = world2child if parent == WORLD else invert(_base_pose(self._bases[parent])) @ world2child
            key = (parent, tuple(np.round(T, 9).ravel().tolist()))
            if force or self._frames.get(child) != key:
                self._frames[child] = key
                items.append((parent, child, T))
        self.views.transforms(items, t)


def _frames_of(b: Beliefs) -> list[tuple[str, str, np.ndarray]]:
    """(child, parent, world pose of the child) of every frame the beliefs hold, bases first."""
    out = [(r.name, WORLD, _base_pose((*r.position, r.yaw))) for r in b.robots]
    names = {r.name for r in b.robots}
    for tool in b.tools:
        out.append((tool.frame, tool.robot if tool.robot in names else WORLD,
                    transform(quat_to_matrix(list(tool.quat)), list(tool.position))))
    for eye in b.eyes:
        out.append((eye.frame, eye.robot if eye.robot in names else WORLD,
                    transform(np.array(eye.R), list(eye.position))))
    return out


def beliefs_frames(replica: Replica, ontology: Any, world: str) -> Beliefs:
    """Only the frames of a replica: bases, tool points, cameras (cheap: when one moves)."""
    from pmk_net.reasoning.kb import Kb
    from pmk_net.view.model import eyes, robots, tools
    kb = Kb(replica.merged.graph, ontology, world)
    return Beliefs(robots=robots(kb), tools=tools(kb), eyes=eyes(kb))


def _base_pose(pose: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, yaw = pose
    return transform(rotation_z(yaw), [x, y, z])


def _step(graph: Any, s: Any) -> str:
    """A stated step for a reader: its grounded text (PDDL), else its action, else its IRI."""
    return str(graph.value(s, PMK.stepText) or graph.value(s, PMK.stepAction) or short(s))


def _int(value: Any, default: int) -> int:
    """An integer literal's value (a log stamp), or ``default`` for anything else."""
    try:
        v = value.toPython() if value is not None else default
        return int(v) if isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**63 else default
    except (TypeError, ValueError):
        return default


def _args(args: dict[str, Any]) -> str:
    """Arguments for a reader: IRIs by their names, a SPARQL query without its prefixes."""
    out = []
    for k, v in args.items():
        if isinstance(v, str) and " " not in v and ("#" in v or "/" in v):
            v = short(v)
        elif isinstance(v, str):
            v = " ".join(_PREFIX.sub("", v).split())
        out.append(f"{k}={v}")
    text = ", ".join(out)
    return text if len(text) <= 160 else text[:157] + "..."

