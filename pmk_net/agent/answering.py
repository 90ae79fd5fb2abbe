"""Answering PROTOCOL.md §5 queries from the local replica (on the agent's loop thread).

The PMK predicates come from :mod:`pmk_net.reasoning`; the runtime adds ``stats`` (its own
counters, membership and peers' digests; docs/protocol.md, Extensions). Every answer also says
when part of the knowledge comes from an agent that is not present now.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from rdflib import Graph

from pmk_net.agent.membership import Membership
from pmk_net.agent.stats import Stats
from pmk_net.errors import BadArguments, PmkError, ProtocolError, UnknownPredicate
from pmk_net.knowledge.replica import Replica
from pmk_net.transport.events import Request
from pmk_net.wire import AnswerRecord, Digest, QueryError, QueryReply, QueryRequest

__all__ = ["Answerer", "args_of", "Builtin"]

log = logging.getLogger("pmk_net.agent")

#: a predicate the runtime answers itself: (answerer, args) -> (answers, explanation)
Builtin = Callable[["Answerer", dict[str, Any]], tuple[list[Any], list[str]]]


def args_of(req: Request) -> dict[str, Any]:
    """The arguments of a query: the msgpack payload's ``args``, else the selector parameters."""
    if "\0" in req.params:
        raise ProtocolError(f"malformed selector parameters {req.params[chr(0)]!r}")
    if req.payload:
        return QueryRequest.from_msgpack(req.payload).args
    return dict(req.params)


def _stats(a: "Answerer", args: dict[str, Any]) -> tuple[list[Any], list[str]]:
    if args:
        raise BadArguments(f"stats takes no arguments, got {', '.join(sorted(args))}")
    mine = a.replica.hashes()
    agree = {p: _agrees(d, a.replica.vv(), mine) for p, d in sorted(a.peers.items())}
    row = {"agent": a.agent, **a.stats.to_wire(), "vv": a.replica.vv(), "hashes": mine,
           "members": a.membership.to_wire(), "digests_agree": agree,
           "triples": len(a.replica.merged.graph)}
    return [row], [f"statistics of agent {a.agent}'s runtime"]


def _agrees(d: Digest, vv: dict[str, int], hashes: dict[str, str]) -> bool | None:
    """True/False when the peer's digest has the same vv as ours; None when the vv differ."""
    if d.vv != vv:
        return None
    return d.hashes == hashes


@dataclass
class Answerer:
    world: str
    agent: str
    replica: Replica
    ontology: Graph
    membership: Membership
    stats: Stats
    peers: dict[str, Digest] = field(default_factory=dict)
    builtins: dict[str, Builtin] = field(default_factory=lambda: {"stats": _stats})

    def predicates(self) -> list[str]:
        try:
            from pmk_net.reasoning import PREDICATES
            names = set(PREDICATES)
        except ImportError:  # reasoning not installed: only the built-ins
            names = set()
        return sorted(names | set(self.builtins))

    def answer(self, predicate: str, args: dict[str, Any]) -> QueryReply:
        """Answer from the replica as it is now; raises the PmkError of a bad question."""
        if predicate in self.builtins:
            answers, explanation = self.builtins[predicate](self, args)
        else:
            answers, explanation = self._reason(predicate, args)
        note = self.membership.describe_absent(w for w in self.replica.vv() if w != self.agent)
        explanation = list(explanation) + ([note] if note else [])
        return QueryReply(predicate=predicate, agent=self.agent, vv=self.replica.vv(),
                          answers=list(answers), explanation=explanation)

    def _reason(self, predicate: str, args: dict[str, Any]) -> tuple[list[Any], list[str]]:
        try:
            from pmk_net.reasoning import Context, answer
        except ImportError as exc:
            raise UnknownPredicate(predicate, tuple(self.builtins)) from exc
        ctx = Context(world=self.world, ontology=self.ontology, facts=self.replica.merged.graph,
                      history=self.replica.history)
        try:
            result = answer(ctx, predicate, args)
        except UnknownPredicate as exc:
            raise UnknownPredicate(predicate, self.predicates()) from exc
        return result.answers, result.explanation

    def handle(self, predicate: str, args: dict[str, Any] | None, error: Exception | None = None
               ) -> tuple[QueryReply | None, QueryError | None, AnswerRecord, Exception | None]:
        """Answer one query (or report ``error`` met while reading it) and make its record;
        the last item is the exception that made the error reply, if any."""
        t0, now = time.perf_counter_ns(), time.time_ns()
        reply = err = None
        if error is None:
            try:
                reply = self.answer(predicate, args or {})
                reply.to_msgpack()  # an answer that cannot be encoded is this agent's bug
            except PmkError as exc:
                reply, err, error = None, QueryError(error=exc.code, message=str(exc)), exc
            except Exception as exc:
                log.exception("predicate %s failed on %r", predicate, args)
                reply, err, error = None, QueryError(error="internal", message=f"{type(exc).__name__}: {exc}"), exc
        else:
            err = QueryError(error=getattr(error, "code", "bad_request"), message=str(error))
        self.stats.count("queries.answered" if err is None else f"queries.error.{err.error}")
        record = AnswerRecord(agent=self.agent, predicate=predicate, args=_plain(args or {}), time_ns=now,
                              duration_ns=time.perf_counter_ns() - t0,
                              reply=reply.to_wire() if reply else None, error=err.to_wire() if err else None)
        return reply, err, record, error


def _plain(args: dict[str, Any]) -> dict[str, Any]:
    """Arguments as msgpack can carry them (they came from msgpack or a selector: already so)."""
    return {str(k): v for k, v in args.items()}
