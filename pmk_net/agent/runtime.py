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
import sys
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any, Callable, Iterable, TypeVar

from rdflib import Graph

from pmk_net.agent import heap
from pmk_net.agent.answering import Answerer, Limits, Outcome
from pmk_net.agent.loading import load_knowledge_base
from pmk_net.agent.membership import Membership
from pmk_net.agent.receiving import Receiver
from pmk_net.agent.sending import Sender
from pmk_net.agent.serving import Server
from pmk_net.agent.stats import Stats
from pmk_net.agent.sync import Sync
from pmk_net.agent.worker import Jobs, LoopClock, SparqlWorker
from pmk_net.errors import BadArguments, PmkError
from pmk_net.knowledge.history import FactHistory
from pmk_net.knowledge.replica import Replica
from pmk_net.transport.config import ZenohOptions
from pmk_net.transport.events import Fetched, LinkChange, Missed, Presence, Request, Sample
from pmk_net.transport.link import Link
from pmk_net.vocab import check_name
from pmk_net.wire import Delta, Digest, QueryReply, Source
from pmk_net.wire.codec import Triple, decode_triple, encode_triple

__all__ = ["Agent", "AgentTimeout"]

log = logging.getLogger("pmk_net.agent")
T = TypeVar("T")


#: the GIL switch interval an agent's process runs with (s; Python's default is 5 ms): a job
#: thread computing a predicate hands the GIL to the loop within this, so an event waits for it
#: at most ~1 ms a time (loop p99 under predicate load: docs/benchmarks.md). Only ever lowered.
LOOP_SWITCH_S = 0.001

#: deltas kept per writer for log/ replies: gaps over Sync's log_limit (2000) are repaired by
#: snapshot anyway, and an unbounded log grows RSS by ~1.5 KB a delta (bench/load.py)
LOG_KEEP = 10_000
#: seconds between looks at what needs repair (agent/sync.py)
SYNC_PERIOD = 0.25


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
    """The triples as a receiver decodes them (BadTerm when §3 forbids one), and their wire form."""
    wire = [encode_triple(t) for t in triples]
    return tuple(decode_triple(w) for w in wire), wire


class Agent:
    """Start with ``with Agent(...)`` or :meth:`start`; :meth:`stop` closes the session."""

    def __init__(self, world: str, name: str, opts: ZenohOptions | None = None, *,
                 ontology: Graph | None = None, ontology_hash: str | None = None,
                 digest_period: float = 1.0, join_timeout: float = 10.0, join_wait: float = 1.0,
                 max_log: int | None = None, max_history: int | None = None,
                 limits: Limits | None = None, query_process: bool = True) -> None:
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
        self.answerer = Answerer(world, name, self.replica, onto, self.membership, self.stats, self.peers,
                                 limits=limits or Limits())
        # the query path off the loop: sparql in a query process, long predicates on threads
        self.loop_clock = self.answerer.loop_clock = LoopClock()
        self.jobs = self.answerer.jobs = Jobs(self._post, name=name)
        self.answerer.on_loop = self.call
        self.sparql = self.answerer.sparql = (
            SparqlWorker(self.replica.merged, _ntriples(onto, self.ontology_hash), self._post, name)
            if query_process else None)
        self.digest_period, self.join_timeout, self.join_wait = digest_period, join_timeout, join_wait
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.link = Link(world, name, self.opts, self._inbox.put)
        self.sync = Sync(name, self.replica, self._fetch_log, self._fetch_snapshot, stats=self.stats)
        self._joined = threading.Event()
        self._peer_seen = threading.Event()
        self._join_replies = 0
        self.receiver = Receiver(name=name, replica=self.replica, sync=self.sync, membership=self.membership,
                                 peers=self.peers, stats=self.stats, ontology_hash=self.ontology_hash,
                                 on_peer=self._peer_seen.set, on_joined=self._on_joined)
        self.server = Server(world=world, name=name, replica=self.replica, answerer=self.answerer,
                             stats=self.stats, link=self.link)
        self._waiters: list[_Waiter] = []
        self.sender = Sender(self.replica, self.sync, self.stats, self.link.publish_delta)
        self._thread: threading.Thread | None = None
        self._stopping = False
        self._heap_held = False

    # --- lifecycle ---------------------------------------------------------------------
    def start(self) -> "Agent":
        """Subscribe, take a snapshot from the most advanced peers, then announce this agent."""
        self.answerer.warm()
        if LOOP_SWITCH_S is not None and sys.getswitchinterval() > LOOP_SWITCH_S:
            sys.setswitchinterval(LOOP_SWITCH_S)
        self.link.open()
        if self.sparql is not None:
            self.sparql.start()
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
        if self.sparql is not None:
            self.sparql.close()
        self.jobs.close()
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
        committed as every receiver will decode them, so that all replicas hash alike. The
        delta is put from the caller's thread, its commit queued to the loop first
        (agent/sending.py); this returns once the loop has applied it."""
        (add, add_w), (remove, remove_w) = _as_sent(add), _as_sent(remove)
        if self._stopping or self._thread is None:
            raise AgentTimeout(f"agent {self.name} is not running")
        on_loop = threading.current_thread() is self._thread
        fut = self.sender.send(add, remove, (add_w, remove_w), source, None if on_loop else self._queue_commit)
        try:
            return fut.result(timeout)
        except TimeoutError:
            raise AgentTimeout(f"agent {self.name}'s loop did not commit its delta within {timeout} s") from None

    def ask(self, predicate: str, args: dict[str, Any] | None = None, *, record: bool = True,
            timeout: float = 60.0) -> QueryReply:
        """Answer a predicate from the local replica, as a query from the network is answered
        (``sparql`` in the query process, long work off the loop); raises the PmkError of a bad
        question. Asked on the loop thread itself, it is answered there and then."""
        if threading.current_thread() is self._thread:
            return self.server.ask(predicate, dict(args or {}), record)
        fut: Future = Future()
        self.call(lambda: self.server.ask_later(predicate, dict(args or {}), record, fut.set_result), timeout)
        try:
            outcome: Outcome = fut.result(timeout)
        except TimeoutError:
            raise AgentTimeout(f"agent {self.name}: no answer to {predicate} within {timeout} s") from None
        if outcome.exc is not None:
            raise outcome.exc
        return outcome.reply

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
        """Call ``observer(delta)`` on the loop thread for every delta applied (own ones too): a
        :class:`Delta`, or for one received a :class:`~pmk_net.wire.KeyedDelta`, which reads the
        same (its ``add`` and ``remove`` rdflib triples made when first read)."""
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
        next_sync = time.monotonic() + SYNC_PERIOD
        while True:
            try:
                ev = self._inbox.get(timeout=max(0.0, min(next_tick, next_sync) - time.monotonic()))
            except queue.Empty:
                ev = None
            if ev is _STOP:
                return
            t0 = time.perf_counter()
            if ev is not None:
                self._dispatch(ev)
                if self._waiters:
                    self._check_waiters()
            now = time.monotonic()
            if now >= next_tick:
                next_tick = now + self.digest_period
                self._tick()
            if now >= next_sync:
                # repairs are looked at more often than digests go out: a replica that came
                # back from a stall starts its repair ~0.5 s after the first digest it hears
                next_sync = now + SYNC_PERIOD
                self.sync.tick()
            if self.sparql is not None:
                self.sparql.pump()
            self.loop_clock.held(time.perf_counter() - t0)

    def _dispatch(self, ev: object) -> None:
        try:
            if isinstance(ev, Sample):
                if ev.caught_as is not None:
                    self.stats.count("samples.misrouted")
                self.receiver.delta(ev) if ev.kind == "delta" else self.receiver.digest(ev)
            elif isinstance(ev, Request):
                self.server.handle(ev)
            elif isinstance(ev, Presence):
                self.receiver.presence(ev)
            elif isinstance(ev, Fetched):
                self.receiver.fetched(ev)
            elif isinstance(ev, (LinkChange, Missed)):
                self._on_link(ev)
            elif isinstance(ev, _Call):
                self._on_call(ev)
        except Exception:  # the loop must outlive any bug in one handler
            log.exception("agent %s: handling %s failed", self.name, type(ev).__name__)
            self.stats.count("loop.errors")

    def _on_link(self, ev: LinkChange | Missed) -> None:
        """Count what the link saw; on a (re)link put a digest at once, so that the others
        see where this replica stands without waiting for the next period (docs/deployment.md)."""
        if isinstance(ev, Missed):
            self.stats.count("recovery.missed", ev.count)
            return
        self.stats.count(f"link.{ev.kind}.{'up' if ev.up else 'down'}")
        if ev.up and self._joined.is_set():
            self._put_digest()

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

    def _post(self, fn: Callable[[], Any]) -> None:
        """Run ``fn`` on the loop thread soon (completions of work done off the loop); nobody
        waits for its result, so a failure is logged and counted here."""
        def run() -> None:
            try:
                fn()
            except Exception:
                log.exception("agent %s: a completion failed", self.name)
                self.stats.count("loop.errors")

        if not self._stopping:
            self._inbox.put(_Call(run, Future()))

    def _tick(self) -> None:
        self._put_digest()
        heap.tick()

    def _put_digest(self) -> None:
        self.link.put_digest(self.replica.digest(self.ontology_hash).to_msgpack())
        self.stats.count("digests.sent")

    # --- writing ----------------------------------------------------------------------------
    def _queue_commit(self, fn: Callable[[], Delta], fut: Future) -> None:
        self._inbox.put(_Call(fn, fut))

    def _on_joined(self, snapshots: int) -> None:
        self._join_replies = snapshots
        self._joined.set()

    # --- fetches, run by the link in the background --------------------------------------------
    def _fetch_log(self, writer: str, start: int, end: int, ctx: Any) -> None:
        self.link.fetch_log(writer, start, end, timeout=5.0, context=ctx)

    def _fetch_snapshot(self, holder: str, ctx: Any) -> None:
        self.link.fetch_snapshot(holder, timeout=20.0, context=ctx)


_NT: dict[str, str] = {}


def _ntriples(ontology: Graph, release: str) -> str:
    """The ontology as N-Triples for the query process (made once per release and process)."""
    text = _NT.get(release)
    if text is None:
        text = _NT[release] = ontology.serialize(format="nt")
    return text
