"""Serving this agent's queryables (log/*, snapshot/<me>, query/<me>/*) on the loop thread.

Every request is answered exactly once — a reply, a §5 reply_err, or (for a log of a writer
this replica does not hold) nothing — and then released, so that askers never wait for the
whole timeout (NOTES.md).
"""

from __future__ import annotations

import logging
from typing import Any, Callable

from pmk_net.agent.answering import Answerer, Outcome, args_of, reply_wire
from pmk_net.agent.stats import Stats
from pmk_net.errors import BadArguments, PmkError, ProtocolError
from pmk_net.knowledge.replica import Replica
from pmk_net.transport import keys
from pmk_net.transport.events import Request
from pmk_net.vocab import NAME_RE
from pmk_net.wire import LogReply, QueryError, QueryReply
from pmk_net.wire.codec import pack, unpack

__all__ = ["Server", "LOG_CHUNK", "error_payload"]

log = logging.getLogger("pmk_net.agent")

#: deltas per log reply: a long range comes as several replies (§6)
LOG_CHUNK = 1000


class Server:
    """Answers the requests of this agent's queryables from ``replica`` (through ``answerer``
    for queries) and publishes each query's answer record on ``link``."""

    def __init__(self, *, world: str, name: str, replica: Replica, answerer: Answerer, stats: Stats,
                 link: Any) -> None:
        self.world, self.name, self.replica = world, name, replica
        self.answerer, self.stats, self.link = answerer, stats, link

    def handle(self, req: Request) -> None:
        if req.kind in ("query", "snapshot"):
            # each closes ``req`` once answered, which may be later, from another thread
            (self._query if req.kind == "query" else self._snapshot)(req)
            return
        try:
            if req.kind == "log":
                self._log(req)
        finally:
            req.close()

    def _error(self, req: Request, where: str, exc: PmkError) -> None:
        self.stats.reject(where, exc)
        req.reply_err(error_payload(self.name, QueryError(error=exc.code, message=str(exc))))

    # --- queries ----------------------------------------------------------------------------
    def _query(self, req: Request) -> None:
        predicate, args, error = req.predicate or "", None, None
        self.stats.count("queries.received")
        if not keys.PREDICATE_RE.match(predicate):
            error = BadArguments(f"ask one predicate by its kebab-case name: query/<agent>/<predicate>, "
                                 f"got {req.key!r}")
        else:
            try:
                args = args_of(req)
            except ProtocolError as exc:
                error = exc
        if error is not None:
            self.stats.reject("query", error)

        def done(o: Outcome) -> None:
            try:
                if o.reply is not None:
                    req.reply(keys.query(self.world, self.name, predicate), pack(reply_wire(o.reply, o.partial)))
                else:
                    req.reply_err(error_payload(self.name, o.error))
            finally:
                req.close()
            if keys.PREDICATE_RE.match(predicate):
                self.link.put_answer(predicate, o.record.to_msgpack())

        try:
            self.answerer.start(predicate, args, error, done)
        except BaseException:
            req.close()
            raise

    def ask(self, predicate: str, args: dict[str, Any], record: bool) -> QueryReply:
        """A local question from robot code, answered here and now (on the loop thread, the
        replica's own engines): answered like a query, recorded like one."""
        box: list[Outcome] = []
        self.ask_later(predicate, args, record, box.append, defer=False)
        if box[0].exc is not None:
            raise box[0].exc
        return box[0].reply

    def ask_later(self, predicate: str, args: dict[str, Any], record: bool, done: Callable[[Outcome], None],
                  *, defer: bool = True) -> None:
        """A local question from robot code, answered as a query is (``sparql`` in the query
        process, long work on a thread); ``done(outcome)`` runs on the loop thread."""
        def recorded(o: Outcome) -> None:
            if record and keys.PREDICATE_RE.match(predicate):
                self.link.put_answer(predicate, o.record.to_msgpack())
            done(o)

        self.answerer.start(predicate, args, None, recorded, defer=defer)

    # --- log and snapshot --------------------------------------------------------------------
    def _log(self, req: Request) -> None:
        writer = req.agent or ""
        try:
            if not NAME_RE.match(writer):
                raise BadArguments(f"ask the log of one writer: log/<agent>, got {req.key!r}")
            if req.payload:
                unpack(req.payload)
            if writer not in self.replica.writers or self.replica.seq(writer) == 0:
                return  # other holders answer; silence here is not an error
            start, end = _range(req.params, self.replica.seq(writer))
        except PmkError as exc:
            self._error(req, "log", exc)
            return
        deltas = self.replica.log(writer, start, end)
        self.stats.count("log.served")
        key = keys.log(self.world, writer)
        for i in range(0, max(len(deltas), 1), LOG_CHUNK):
            req.reply(key, LogReply(agent=self.name, deltas=tuple(deltas[i:i + LOG_CHUNK])).to_msgpack())

    def _snapshot(self, req: Request) -> None:
        try:
            if req.payload:
                unpack(req.payload)
            if "\0" in req.params:
                raise ProtocolError(f"malformed selector parameters {req.params[chr(0)]!r}")
        except PmkError as exc:
            self._error(req, "snapshot", exc)
            req.close()
            return
        self.stats.count("snapshot.served")
        build, key = self.replica.snapshot_later(), keys.snapshot(self.world, self.name)

        def send() -> None:
            try:
                req.reply(key, build().to_msgpack())
            finally:
                req.close()

        if self.answerer.jobs is None:
            send()
        else:  # encoding 100k triples takes ~0.3 s: on a job thread, from the copy taken here
            self.answerer.jobs.run(send, self._sent)

    def _sent(self, _result: object, exc: BaseException | None) -> None:
        if exc is not None:
            log.error("agent %s: a snapshot reply failed", self.name, exc_info=exc)


def error_payload(agent: str, err: QueryError) -> bytes:
    """A §5 reply_err, with the optional ``agent`` field (docs/protocol.md, Extensions): a
    reply_err carries no key, and an asker of ``query/*/…`` must know who refused."""
    return pack({**err.to_wire(), "agent": agent})


def _range(params: dict[str, str], last: int) -> tuple[int, int]:
    """The inclusive seq range ``from``..``to`` of a log request (defaults: 1..last)."""
    if "\0" in params:
        raise ProtocolError(f"malformed selector parameters {params[chr(0)]!r}")
    out = []
    for name, default in (("from", 1), ("to", last)):
        raw = params.get(name)
        if raw is None:
            out.append(default)
            continue
        try:
            value = int(raw)
        except ValueError:
            raise BadArguments(f"log parameter {name!r} must be a sequence number, got {raw!r}") from None
        if value < 1:
            raise BadArguments(f"log parameter {name!r} must be >= 1, got {value}")
        out.append(value)
    if out[0] > out[1] and "to" in params:
        raise BadArguments(f"log range from={out[0]} to={out[1]} is empty")
    return out[0], min(out[1], last)
