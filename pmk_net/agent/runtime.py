"""The agent runtime: one process's replica, kept in step with the world over zenoh.

One loop thread owns the replica; zenoh callbacks only enqueue events (transport/events.py);
robot code in any thread uses the thread-safe API, which enqueues a call and waits for it:

    with Agent("ioclab", "yumi", ZenohOptions(connect=("tcp/127.0.0.1:7447",))) as agent:
        delta = agent.assert_facts(add=[(glass, PMK.isOn, table)])
        reply = agent.ask("spatial", {"subject": "wineglass01"})
        agent.wait_for(lambda replica: replica.seq("tiago") >= 3, timeout=5)
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any, Callable, Iterable, TypeVar

from rdflib import Graph

from pmk_net.agent import heap
from pmk_net.agent.answering import Answerer
from pmk_net.agent.loading import load_knowledge_base
from pmk_net.agent.membership import Membership
from pmk_net.agent.serving import Server
from pmk_net.agent.stats import Stats
from pmk_net.agent.sync import Sync
from pmk_net.errors import BadArguments, PmkError, WrongWriter
from pmk_net.knowledge.history import FactHistory
from pmk_net.knowledge.replica import Impersonation, Replica
from pmk_net.transport.config import ZenohOptions
from pmk_net.transport.events import Fetched, Presence, Request, Sample
from pmk_net.transport.link import Link
from pmk_net.vocab import check_name
from pmk_net.wire import Delta, Digest, LogReply, QueryReply, Snapshot, Source
from pmk_net.wire.codec import Triple, decode_triple, encode_triple

__all__ = ["Agent", "AgentTimeout"]

log = logging.getLogger("pmk_net.agent")
T = TypeVar("T")


#: deltas kept per writer for log/ replies: gaps over Sync's log_limit (2000) are repaired by
#: snapshot anyway, and an unbounded log grows RSS by ~1.5 KB a delta (bench/load.py)
LOG_KEEP = 10_000


class AgentTimeout(PmkError, TimeoutError):
    code = "timeout"


@dataclass(frozen=True)
class _Call:
    fn: Callable[[], Any]
    future: Future


@dataclass
class _Waiter:
    condition: Callable[[Any], bool]
    done: threading.Event
    subject: str = "replica"  # or "membership"
    error: BaseException | None = None


_STOP = object()


def _as_sent(triples: Iterable[Triple]) -> tuple[tuple[Triple, ...], list]:
    """The triples as a receiver decodes them from the wire (BadTerm when §3 forbids one), and
    their wire form (so that publishing does not encode them again)."""
    wire = [encode_triple(t) for t in triples]
    return tuple(decode_triple(w) for w in wire), wire


class Agent:
    """Start with ``with Agent(...)`` or :meth:`start`; :meth:`stop` closes the session."""

    def __init__(self, world: str, name: str, opts: ZenohOptions | None = None, *,
                 ontology: Graph | None = None, ontology_hash: str | None = None,
                 digest_period: float = 1.0, join_timeout: float = 10.0, join_wait: float = 1.0,
                 max_log: int | None = None, max_history: int | None = None) -> None:
        self.world, self.name = check_name("world", world), check_name("agent", name)
        for cap, value in (("max_log", max_log), ("max_history", max_history)):
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise BadArguments(f"Agent {name}: {cap} must be a whole number ≥ 1 (or None for the default), "
                                   f"got {value!r}")
        self.opts = opts or ZenohOptions()
        onto, self.ontology_hash, functional = load_knowledge_base(ontology, ontology_hash)
        self.stats = Stats()
        history = FactHistory(max_history) if max_history is not None else None  # None: its default
        self.replica = Replica(world, name, functional=functional,
                               max_log=max_log if max_log is not None else LOG_KEEP, history=history)
        self.membership = Membership(name, time.time_ns())
        self.peers: dict[str, Digest] = {}
        self.answerer = Answerer(world, name, self.replica, onto, self.membership, self.stats, self.peers)
        self.digest_period, self.join_timeout, self.join_wait = digest_period, join_timeout, join_wait
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.link = Link(world, name, self.opts, self._inbox.put)
        self.sync = Sync(name, self.replica, self._fetch_log, self._fetch_snapshot, stats=self.stats)
        self.server = Server(self)
        self._waiters: list[_Waiter] = []
        self._thread: threading.Thread | None = None
        self._joined = threading.Event()
        self._peer_seen = threading.Event()
        self._join_replies = 0
        self._mismatches: set[tuple[str, str, int]] = set()
        self._stopping = False
        self._heap_held = False

    # --- lifecycle ---------------------------------------------------------------------
    def start(self) -> "Agent":
        """Subscribe, take a snapshot from the most advanced peers, then announce this agent."""
        self.link.open()
        self._thread = threading.Thread(target=self._run, name=f"pmk-agent-{self.name}", daemon=True)
        self._thread.start()
        try:
            self._join()
        except BaseException:
            self.stop()
            raise
        self.link.announce()
        self.call(self._put_digest)
        heap.hold()  # what is loaded now lives as long as the agent: full GC passes skip it
        self._heap_held = True
        log.info("agent %s joined world %s at vv %s", self.name, self.world, self.vv())
        return self

    def _join(self) -> None:
        if self._join_once() == 0 and self._peer_seen.wait(self.join_wait):
            self._join_once()

    def _join_once(self) -> int:
        self._joined.clear()
        self.call(lambda: self.link.fetch_snapshot("*", self.join_timeout, ("snapshot", "*", "join")))
        if not self._joined.wait(self.join_timeout + 2.0):
            raise AgentTimeout(f"agent {self.name}: no snapshot round finished in {self.join_timeout + 2.0:.1f} s")
        return self._join_replies

    def flush(self, timeout: float = 2.0) -> int:
        """Wait until the replicas holding this agent's graph have its last delta (zenoh puts
        have no acknowledgement, and closing a session drops what is still queued: 267 of
        20,000 puts sent just before ``close()`` were lost here); returns how many replicas
        confirmed, this one included."""
        seq = self.call(lambda: self.replica.seq(self.name))
        return self.link.confirm_log(self.name, seq, timeout) if seq else 0

    def stop(self) -> None:
        """Flush this agent's deltas, stop the loop, close the session."""
        if self._stopping:
            return
        if self.sync.committed and self._thread is not None and self._thread.is_alive():
            try:
                self.flush()
            except PmkError:
                log.warning("agent %s: could not confirm its last delta before stopping", self.name)
        self._stopping = True
        if self._thread is not None:
            self._inbox.put(_STOP)
            self._thread.join(timeout=10.0)
        self.link.close()
        self._drain_after_stop()
        if self._heap_held:
            self._heap_held = False
            heap.release()

    def _drain_after_stop(self) -> None:
        while True:
            try:
                ev = self._inbox.get_nowait()
            except queue.Empty:
                return
            if isinstance(ev, Request):
                ev.close()
            elif isinstance(ev, _Call):
                ev.future.set_exception(AgentTimeout(f"agent {self.name} stopped"))

    def __enter__(self) -> "Agent":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- thread-safe API ---------------------------------------------------------------
    def call(self, fn: Callable[[], T], timeout: float = 30.0) -> T:
        """Run ``fn`` on the loop thread (where the replica may be read) and return its result."""
        if threading.current_thread() is self._thread:
            return fn()
        if self._stopping or self._thread is None:
            raise AgentTimeout(f"agent {self.name} is not running")
        fut: Future = Future()
        self._inbox.put(_Call(fn, fut))
        try:
            return fut.result(timeout)
        except TimeoutError:
            raise AgentTimeout(f"agent {self.name}'s loop did not run the call within {timeout} s") from None

    def assert_facts(self, add: Iterable[Triple] = (), remove: Iterable[Triple] = (),
                     source: Source | None = None, timeout: float = 30.0) -> Delta:
        """Write this agent's next delta (remove, then add), apply and publish it.

        Raises BadTerm (and changes nothing) for a triple §3 cannot carry. The triples are
        committed as every receiver will decode them, so that all replicas hash alike."""
        (add, add_w), (remove, remove_w) = _as_sent(add), _as_sent(remove)
        return self.call(lambda: self._commit(add, remove, source, (add_w, remove_w)), timeout)

    def ask(self, predicate: str, args: dict[str, Any] | None = None, *, record: bool = True,
            timeout: float = 60.0) -> QueryReply:
        """Answer a predicate from the local replica; raises the PmkError of a bad question."""
        return self.call(lambda: self.server.ask(predicate, dict(args or {}), record), timeout)

    def wait_for(self, condition: Callable[[Replica], bool], timeout: float = 10.0) -> None:
        """Block until ``condition(replica)`` holds (checked on the loop thread after each change)."""
        self._wait(_Waiter(condition, threading.Event()), timeout)

    def wait_members(self, condition: Callable[[Membership], bool], timeout: float = 10.0) -> None:
        """Block until ``condition(membership)`` holds, e.g. ``lambda m: "tiago" in m.alive()``."""
        self._wait(_Waiter(condition, threading.Event(), "membership"), timeout)

    def _wait(self, waiter: _Waiter, timeout: float) -> None:
        self.call(lambda: self._add_waiter(waiter))
        if not waiter.done.wait(timeout):
            self.call(lambda: self._waiters.remove(waiter) if waiter in self._waiters else None)
            raise AgentTimeout(f"agent {self.name}: condition not met within {timeout} s")
        if waiter.error is not None:
            raise waiter.error

    def provide(self, predicate: str, fn: Callable[[Any, dict[str, Any]], tuple[list[Any], list[str]]]) -> None:
        """Answer ``predicate`` with ``fn(answerer, args) -> (answers, explanation)`` on the loop
        thread (robot-specific questions); it is served under ``query/<agent>/<predicate>``."""
        from pmk_net.transport.keys import PREDICATE_RE

        if not PREDICATE_RE.match(predicate):
            raise ValueError(f"invalid predicate name {predicate!r} (expected kebab-case)")
        self.call(lambda: self.answerer.builtins.__setitem__(predicate, fn))

    def observe(self, observer: Callable[[Delta], None]) -> None:
        """Call ``observer(delta)`` on the loop thread for every delta applied (own ones too)."""
        self.call(lambda: self.replica.observers.append(observer))

    def vv(self) -> dict[str, int]:
        return self.call(self.replica.vv)

    def digest(self) -> Digest:
        return self.call(lambda: self.replica.digest(self.ontology_hash))

    def members(self) -> list[dict[str, Any]]:
        return self.call(self.membership.to_wire)

    def statistics(self) -> dict[str, Any]:
        return self.call(self.stats.to_wire)

    # --- the loop ------------------------------------------------------------------------
    def _run(self) -> None:
        next_tick = time.monotonic() + self.digest_period
        while True:
            try:
                ev = self._inbox.get(timeout=max(0.0, next_tick - time.monotonic()))
            except queue.Empty:
                ev = None
            if ev is _STOP:
                return
            if ev is not None:
                self._dispatch(ev)
                if self._waiters:
                    self._check_waiters()
            if time.monotonic() >= next_tick:
                next_tick = time.monotonic() + self.digest_period
                self._tick()

    def _dispatch(self, ev: object) -> None:
        try:
            if isinstance(ev, Sample):
                self._on_delta(ev) if ev.kind == "delta" else self._on_digest(ev)
            elif isinstance(ev, Request):
                self.server.handle(ev)
            elif isinstance(ev, Presence):
                self._on_presence(ev)
            elif isinstance(ev, Fetched):
                self._on_fetched(ev)
            elif isinstance(ev, _Call):
                self._on_call(ev)
        except Exception:  # the loop must outlive any bug in one handler
            log.exception("agent %s: handling %s failed", self.name, type(ev).__name__)
            self.stats.count("loop.errors")

    def _on_call(self, ev: _Call) -> None:
        if not ev.future.set_running_or_notify_cancel():
            return
        try:
            ev.future.set_result(ev.fn())
        except BaseException as exc:
            ev.future.set_exception(exc)

    def _add_waiter(self, w: _Waiter) -> None:
        self._waiters.append(w)
        self._check_waiters()

    def _check_waiters(self) -> None:
        for w in list(self._waiters):
            try:
                met = w.condition(self.replica if w.subject == "replica" else self.membership)
            except Exception as exc:  # handed to the waiting caller, who wrote the condition
                w.error, met = exc, True
            if met:
                self._waiters.remove(w)
                w.done.set()

    def _tick(self) -> None:
        self._put_digest()
        self.sync.tick()
        heap.tick()

    def _put_digest(self) -> None:
        self.link.put_digest(self.replica.digest(self.ontology_hash).to_msgpack())
        self.stats.count("digests.sent")

    # --- writing ----------------------------------------------------------------------------
    def _commit(self, add: tuple, remove: tuple, source: Source | None, wire: tuple[list, list] | None = None) -> Delta:
        delta = self.replica.commit(add, remove, source)
        self.sync.committed = True
        raw = delta.to_msgpack(wire)
        self.replica.logged_as(delta.seq, raw)  # the log keeps bytes: no GC-tracked objects
        self.link.publish_delta(raw)
        self.stats.count("deltas.published")
        return delta

    # --- incoming -----------------------------------------------------------------------------
    def _on_delta(self, s: Sample) -> None:
        self.stats.count("deltas.received")
        try:
            if s.agent is None:
                raise WrongWriter(f"a delta on key {s.key}, which names no valid agent")
            delta = Delta.from_msgpack(s.payload)
            if delta.agent != s.agent:
                raise WrongWriter(f"a delta of {delta.agent} on the key of {s.agent}")
        except PmkError as exc:
            self.stats.reject("delta", exc)
            return
        self._offer(delta, s.agent, s.payload)

    def _offer(self, delta: Delta, who: str | None, raw: bytes | None = None) -> None:
        try:
            offer = self.replica.offer(delta, raw)
        except Impersonation as exc:
            self.stats.reject("delta", exc, "impersonation")
            return
        except PmkError as exc:
            self.stats.reject("delta", exc)
            return
        self.stats.count(f"deltas.{offer.status}")
        if offer.gap:
            self.sync.on_gap(delta.agent, offer.gap, who)

    def _on_digest(self, s: Sample) -> None:
        try:
            d = Digest.from_msgpack(s.payload)
            if d.agent != s.agent:
                raise WrongWriter(f"a digest of {d.agent} on the key of {s.agent}")
        except PmkError as exc:
            self.stats.reject("digest", exc)
            return
        self.stats.count("digests.received")
        if d.agent == self.name:
            self.stats.reject("digest", WrongWriter(f"a digest of {self.name} it did not send"), "impersonation")
            return
        known = self.peers.get(d.agent)
        if d.ontology != self.ontology_hash and (known is None or known.ontology != d.ontology):
            log.warning("agent %s loads another ontology release (%s…, here %s…)", d.agent,
                        d.ontology[:12], self.ontology_hash[:12])
            self.stats.count("digests.ontology_differs")
        self.peers[d.agent] = d
        self._peer_seen.set()
        self._check_hashes(d)
        self.sync.on_digest(d)

    def _check_hashes(self, d: Digest) -> None:
        """Equal seqs must mean equal hashes (§6); a difference means two histories of a writer."""
        mine = self.replica.hashes()
        for writer, seq in d.vv.items():
            if seq and seq == self.replica.seq(writer) and d.hashes.get(writer) != mine.get(writer):
                key = (d.agent, writer, seq)
                if key not in self._mismatches:
                    self._mismatches.add(key)
                    self.stats.reject("digest", ValueError(
                        f"{d.agent} holds {writer}@{seq} with hash {str(d.hashes.get(writer))[:12]}…, "
                        f"here {mine.get(writer, '')[:12]}…"), "hash_mismatch")

    def _on_presence(self, p: Presence) -> None:
        if p.agent is None:
            self.stats.reject("agents", WrongWriter(f"a liveliness token {p.key} that names no valid agent"),
                              "bad_name")
            return
        self.membership.seen(p.agent, p.alive, time.time_ns())
        if p.agent != self.name:
            if p.alive:
                self._peer_seen.set()
            self.stats.count("members.joined" if p.alive else "members.left")

    def _on_fetched(self, f: Fetched) -> None:
        ctx = f.context
        self.sync.release(ctx)
        for raw in f.errors:
            self.stats.count(f"fetch.{f.kind}.errors")
            log.info("agent %s: a %s fetch got an error reply: %r", self.name, f.kind, raw[:200])
        if f.kind == "log":
            self._on_log_replies(f)
        else:
            self._on_snapshots(f)

    def _on_log_replies(self, f: Fetched) -> None:
        writer = f.context[1]
        before = self.replica.seq(writer)
        for key, raw in f.ok:
            try:
                reply = LogReply.from_msgpack(raw)
            except PmkError as exc:
                self.stats.reject("log_reply", exc)
                continue
            for delta in reply.deltas:
                self._offer(delta, None)
        self.sync.after_log(f.context, before)

    def _on_snapshots(self, f: Fetched) -> None:
        snaps = []
        for key, raw in f.ok:
            try:
                snaps.append(Snapshot.from_msgpack(raw))
            except PmkError as exc:
                self.stats.reject("snapshot_reply", exc)
        snaps = [s for s in snaps if s.agent != self.name]
        # the most advanced first; the others can only add writers it lacks (never roll back)
        snaps.sort(key=lambda s: (-sum(s.vv.values()), s.agent))
        for snap in snaps:
            try:
                self.replica.load_snapshot(snap)
                self.stats.count("snapshots.loaded")
            except PmkError as exc:
                self.stats.reject("snapshot_reply", exc)
        for writer, gap in self.replica.gaps().items():
            self.sync.on_gap(writer, gap, None)
        if f.context and f.context[-1] == "join":
            self._join_replies = len(snaps)
            self._joined.set()

    # --- fetches, run by the link in the background --------------------------------------------
    def _fetch_log(self, writer: str, start: int, end: int, ctx: Any) -> None:
        self.link.fetch_log(writer, start, end, timeout=5.0, context=ctx)

    def _fetch_snapshot(self, holder: str, ctx: Any) -> None:
        self.link.fetch_snapshot(holder, timeout=20.0, context=ctx)
