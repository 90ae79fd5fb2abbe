"""One agent's zenoh session: the keys of PROTOCOL.md §2 turned into typed inbox events.

The link declares, for agent ``a`` of world ``w``: subscribers on ``delta/*`` and ``digest/*``,
a liveliness subscriber on ``agents/*``, queryables on ``log/*``, ``snapshot/a`` and
``query/a/*``, a reliable BLOCK publisher on ``delta/a`` and (on :meth:`announce`) the token
``agents/a``. Every callback only builds an event and hands it to ``inbox`` (NOTES.md: zenoh
callbacks run on zenoh's threads). Gets run in the background and report one
:class:`~pmk_net.transport.events.Fetched` when their last reply arrived.

Deltas go through zenoh's advanced publisher and subscriber (``zenoh.ext``): the publisher
keeps its last :data:`RECOVERY_CACHE` deltas and sends a heartbeat with its last sequence
number every :data:`HEARTBEAT_S`; a subscriber that missed some (its link closed and came back)
asks the publisher's cache for them at once, and delivers in order. What fell out of the cache,
or came from a plain zenoh writer, is repaired from digests and ``log/`` as before
(agent/sync.py). The samples on ``delta/a`` are plain puts; the extra keys live under
``delta/a/@adv/…``, which ``pmk/<world>/**`` does not match (docs/protocol.md).
"""

from __future__ import annotations

import logging
import re
import threading
import time
from typing import Any, Callable, Iterable

import zenoh
import zenoh.ext

from pmk_net.errors import TransportError
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.transport.events import Fetched, LinkChange, Missed, Presence, Request, Sample
from pmk_net.vocab import check_name

__all__ = ["Link", "settle", "open_session", "undeclare_all", "delta_publisher", "delta_subscriber",
           "RECOVERY_CACHE", "HEARTBEAT_S"]

#: deltas an advanced publisher keeps for subscribers that missed them: 200 s at 50 deltas/s
#: (bench/fleet.py's rate), 50 s at bench/load.py's 200 a writer; as many as the agent's log keeps
RECOVERY_CACHE = 10_000
#: seconds between a publisher's heartbeats (its last sequence number), by which a subscriber
#: learns what it missed even when the publisher has gone quiet
HEARTBEAT_S = 1.0

log = logging.getLogger(__name__)

Inbox = Callable[[object], None]


def _cb(fn: Callable[[Any], None], drop: Callable[[], None] | None = None) -> zenoh.handlers.Callback:
    # indirect=False: run on zenoh's own thread; our callbacks only enqueue, so no extra hop
    return zenoh.handlers.Callback(fn, drop, indirect=False)


def _agent_of(key: str) -> str | None:
    name = keys.last_chunk(key)
    try:
        return check_name("agent", name)
    except ValueError:
        return None


def open_session(opts: ZenohOptions) -> zenoh.Session:
    """``zenoh.open`` with its errors as :class:`TransportError` (without zenoh's source paths)."""
    try:
        return zenoh.open(zenoh_config(opts))
    except zenoh.ZError as exc:
        detail = re.sub(r" at /\S+?\.rs:\d+\.?", "", str(exc))
        raise TransportError(f"cannot open a zenoh {opts.mode} session (listen {list(opts.listen) or 'default'}, "
                             f"connect {list(opts.connect)})", detail) from None


def settle(session: zenoh.Session, quiet: float = 0.15, limit: float = 2.0) -> int:
    """Wait until the set of connected peers has not changed for ``quiet`` seconds (at most
    ``limit``): gossip connects a new session to the others within milliseconds, and a get
    or put issued before that reaches only the seed. Returns the number of peers."""
    deadline, last, since = time.monotonic() + limit, None, time.monotonic()
    while True:
        peers = {str(z) for z in session.info.peers_zid()} | {str(z) for z in session.info.routers_zid()}
        now = time.monotonic()
        if peers != last:
            last, since = peers, now
        elif now - since >= quiet or now >= deadline:
            return len(peers)
        time.sleep(0.01)  # zenoh has no event for "gossip is done"; poll briefly


def delta_publisher(session: zenoh.Session, key: str, recovery: bool = True) -> Any:
    """A reliable BLOCK publisher of deltas on ``key``; with ``recovery`` zenoh's advanced one
    (a cache of :data:`RECOVERY_CACHE`, heartbeats every :data:`HEARTBEAT_S`)."""
    qos = {"congestion_control": zenoh.CongestionControl.BLOCK, "reliability": zenoh.Reliability.RELIABLE}
    if not recovery:
        return session.declare_publisher(key, **qos)
    return zenoh.ext.declare_advanced_publisher(
        session, key, **qos, cache=zenoh.ext.CacheConfig(max_samples=RECOVERY_CACHE),
        sample_miss_detection=zenoh.ext.MissDetectionConfig(heartbeat=HEARTBEAT_S), publisher_detection=True)


def delta_subscriber(session: zenoh.Session, key: str, callback: Callable[[zenoh.Sample], None],
                     on_miss: Callable[[int], None] | None = None, recovery: bool = True,
                     origin: zenoh.Locality = zenoh.Locality.ANY) -> tuple[Any, ...]:
    """A subscriber of ``key`` that, with ``recovery``, recovers from advanced publishers' caches
    what it missed; ``on_miss(n)`` hears of what could not be recovered. Returns the entities
    to undeclare."""
    if not recovery:
        return (session.declare_subscriber(key, _cb(callback), allowed_origin=origin),)
    sub = zenoh.ext.declare_advanced_subscriber(session, key, _cb(callback), allowed_origin=origin,
                                                recovery=zenoh.ext.RecoveryConfig(heartbeat=True))
    if on_miss is None:
        return (sub,)
    return (sub.sample_miss_listener(_cb(lambda miss: on_miss(int(miss.nb)))), sub)


def undeclare_all(entities: Iterable[Any]) -> None:
    """Undeclare each zenoh entity (None skipped), before its session closes."""
    for entity in entities:
        if entity is not None:
            try:
                entity.undeclare()
            except Exception:  # already gone with the session; nothing left to release
                pass


class Link:
    """Open with :meth:`open` (or ``with``), announce with :meth:`announce`, :meth:`close` always."""

    def __init__(self, world: str, agent: str, opts: ZenohOptions, inbox: Inbox) -> None:
        self.world, self.agent, self.opts = world, agent, opts
        self._inbox = inbox
        self.session: zenoh.Session | None = None
        self._entities: list[Any] = []
        self._token: Any = None
        self._publisher: Any = None
        self._lock = threading.Lock()
        self._closed = False

    # --- lifecycle ---------------------------------------------------------------------
    def open(self) -> "Link":
        self.session = open_session(self.opts)
        try:
            self._declare(self.session)
            settle(self.session)
        except BaseException:
            self.close()
            raise
        return self

    def _declare(self, s: zenoh.Session) -> None:
        w, a = self.world, self.agent
        self._publisher = delta_publisher(s, keys.delta(w, a), self.opts.recovery)
        self._entities += [
            # REMOTE: this session's own puts need no echo; another session's on our keys do
            *delta_subscriber(s, keys.delta_all(w), self._on_sample("delta"), self._on_miss, self.opts.recovery,
                              origin=zenoh.Locality.REMOTE),
            s.declare_subscriber(keys.digest_all(w), _cb(self._on_sample("digest")), allowed_origin=zenoh.Locality.REMOTE),
            s.liveliness().declare_subscriber(keys.agents_all(w), _cb(self._on_presence), history=True),
            s.declare_queryable(keys.log(w, "*"), _cb(self._on_query("log"))),
            s.declare_queryable(keys.snapshot(w, a), _cb(self._on_query("snapshot"))),
            s.declare_queryable(keys.query(w, a, "*"), _cb(self._on_query("query"))),
            s.info.declare_transport_events_listener(_cb(self._on_transport)),
        ]

    def announce(self) -> None:
        """Declare this agent's liveliness token: others now see it as a member."""
        if self.session is not None and self._token is None:
            self._token = self.session.liveliness().declare_token(keys.agent_token(self.world, self.agent))

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
        undeclare_all([self._token, self._publisher, *self._entities])
        self._entities.clear()
        if self.session is not None:
            self.session.close()

    def __enter__(self) -> "Link":
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def zid(self) -> str:
        return str(self.session.info.zid()) if self.session else ""

    # --- callbacks: build an event, enqueue it, nothing more -----------------------------
    def _on_sample(self, kind: str) -> Callable[[zenoh.Sample], None]:
        def callback(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            # a sample means what its key says, whichever subscription caught it: under the
            # overload of bench/fleet.py at N = 40, receivers were handed digests as deltas and
            # deltas as digests (~130 payloads, refused as malformed); now they are read by
            # their key, and counted (`samples.misrouted`) when the subscription was the other
            info = keys.parse(key)
            said = info.kind if info is not None and info.kind in ("delta", "digest") else kind
            self._inbox(Sample(said, _agent_of(key), key, sample.payload.to_bytes(), time.time_ns(),
                               caught_as=kind if said != kind else None))
        return callback

    def _on_presence(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        self._inbox(Presence(_agent_of(key), key, sample.kind == zenoh.SampleKind.PUT))

    def _on_transport(self, event: Any) -> None:
        self._inbox(LinkChange(str(event.transport.zid), str(event.transport.whatami).lower(),
                               event.kind == zenoh.SampleKind.PUT))

    def _on_miss(self, n: int) -> None:
        self._inbox(Missed(n))

    def _on_query(self, kind: str) -> Callable[[zenoh.Query], None]:
        def callback(query: zenoh.Query) -> None:
            key = str(query.key_expr)
            payload = query.payload.to_bytes() if query.payload is not None else None
            try:
                params = dict(query.parameters)
            except Exception:  # malformed selector parameters: the loop answers bad_request
                params = {"\0": str(query.parameters)}
            if kind == "query":
                agent, predicate = keys.chunk(key, -2), keys.last_chunk(key)
            else:
                agent, predicate = keys.last_chunk(key), None
            self._inbox(Request(kind, key, agent, predicate, payload, params,
                                _reply=lambda k, b: query.reply(k, b),
                                _reply_err=lambda b: query.reply_err(b),
                                _close=query.drop))
        return callback

    # --- output --------------------------------------------------------------------------
    def publish_delta(self, payload: bytes) -> None:
        self._publisher.put(payload)

    def put_digest(self, payload: bytes) -> None:
        self.session.put(keys.digest(self.world, self.agent), payload)

    def put_answer(self, predicate: str, payload: bytes) -> None:
        self.session.put(keys.answers(self.world, self.agent, predicate), payload,
                         congestion_control=zenoh.CongestionControl.BLOCK)

    def confirm_log(self, writer: str, seq: int, timeout: float) -> int:
        """Blocking: ask every holder of ``writer``'s graph for delta ``seq``; the number of
        replies. Each reply leaves its holder after the puts sent before this get (one link,
        one priority, in order), so this tells that those deltas arrived. Never call it on a
        thread that must answer the get itself."""
        selector = keys.log(self.world, writer) + f"?from={seq};to={seq}"
        replies = self.session.get(selector, consolidation=zenoh.ConsolidationMode.NONE, timeout=timeout)
        return sum(1 for r in replies if r.ok is not None)

    # --- background gets ------------------------------------------------------------------
    def fetch_log(self, writer: str, start: int, end: int, timeout: float, context: Any = None) -> None:
        """Ask every holder of ``writer``'s graph for seqs start..end; one Fetched when done."""
        self._get("log", writer, keys.log(self.world, writer) + f"?from={start};to={end}", timeout, context)

    def fetch_snapshot(self, holder: str, timeout: float, context: Any = None) -> None:
        """Ask ``holder`` (an agent, or ``*`` for all) for its whole replica."""
        self._get("snapshot", holder, keys.snapshot(self.world, holder), timeout, context)

    def _get(self, kind: str, target: str, selector: str, timeout: float, context: Any) -> None:
        ok: list[tuple[str, bytes]] = []
        errors: list[bytes] = []

        def on_reply(reply: zenoh.Reply) -> None:
            if reply.ok is not None:
                ok.append((str(reply.ok.key_expr), reply.ok.payload.to_bytes()))
            else:
                errors.append(reply.err.payload.to_bytes())

        def on_done() -> None:
            self._inbox(Fetched(kind, target, ok, errors, context))

        self.session.get(selector, _cb(on_reply, on_done), consolidation=zenoh.ConsolidationMode.NONE,
                         timeout=timeout)
