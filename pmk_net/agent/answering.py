"""Answering PROTOCOL.md §5 queries from the local replica (begun on the agent's loop thread).

The PMK predicates come from :mod:`pmk_net.reasoning`; the runtime adds ``stats`` (its own
counters, membership and peers' digests; docs/protocol.md, Extensions). Every answer also says
when part of the knowledge comes from an agent that is not present now.

Every query has a budget (``budget_ms``, ``max_rows``: the asker may ask for less than the
agent's :class:`Limits`, never more). :meth:`Answerer.start` answers at once what is quick;
``sparql`` goes to the query process and ``temporal`` to a thread (:mod:`pmk_net.agent.worker`),
so the loop goes on meanwhile; a query over its budget ends in a ``timeout`` error, a reply cut
at ``max_rows`` says ``"partial": true``.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from rdflib import Graph

from pmk_net.agent.membership import Membership
from pmk_net.agent.stats import Stats
from pmk_net.errors import BadArguments, PmkError, ProtocolError, UnknownPredicate
from pmk_net.knowledge.budget import Budget
from pmk_net.knowledge.replica import Replica
from pmk_net.transport.events import Request
from pmk_net.wire import AnswerRecord, Digest, QueryError, QueryReply, QueryRequest

__all__ = ["Answerer", "args_of", "Builtin", "Limits", "Outcome", "budget_of", "reply_wire"]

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


@dataclass(frozen=True, kw_only=True)
class Limits:
    """The most a query may spend on this agent; a query asks for less with ``budget_ms`` and
    ``max_rows`` (docs/protocol.md, "Query budget")."""

    budget_ms: float = 5000.0
    max_rows: int = 10_000


#: what the budget arguments are taken from, for every predicate
BUDGET_ARGS = ("budget_ms", "max_rows")


def budget_of(args: dict[str, Any], limits: Limits) -> Budget:
    """Take ``budget_ms`` and ``max_rows`` out of ``args`` (strings from a selector too) and make
    the query's budget; a value over the agent's limit is lowered to it.

    >>> args = {"query": "ASK {}", "budget_ms": "50", "max_rows": 10**9}
    >>> b = budget_of(args, Limits()); (b.budget_ms, b.max_rows, sorted(args))
    (50.0, 10000, ['query'])
    """
    asked = {}
    for name, limit, kind in (("budget_ms", limits.budget_ms, float), ("max_rows", limits.max_rows, int)):
        raw = args.pop(name, None)
        if raw is None:
            asked[name] = limit
            continue
        try:
            value = kind(raw) if not isinstance(raw, bool) else math.nan
        except (TypeError, ValueError):
            value = math.nan
        if not value > 0 or math.isinf(value):
            raise BadArguments(f"{name} must be a number > 0 (at most {limit:g}), got {raw!r}")
        asked[name] = min(value, limit)
    return Budget(budget_ms=asked["budget_ms"], max_rows=int(asked["max_rows"]))


def reply_wire(reply: QueryReply, partial: bool) -> dict[str, Any]:
    """The reply's map on the wire; a reply cut at its budget adds ``"partial": true``."""
    wire = reply.to_wire()
    if partial:
        wire["partial"] = True
    return wire


@dataclass
class Outcome:
    """How one query ended: its reply or error, the answer record, and the exception behind an
    error (re-raised to local askers)."""

    reply: QueryReply | None
    error: QueryError | None
    record: AnswerRecord
    exc: Exception | None = None
    partial: bool = False


def _stats(a: "Answerer", args: dict[str, Any]) -> tuple[list[Any], list[str]]:
    if args:
        raise BadArguments(f"stats takes no arguments, got {', '.join(sorted(args))}")
    mine = a.replica.hashes()
    agree = {p: _agrees(d, a.replica.vv(), mine) for p, d in sorted(a.peers.items())}
    row = {"agent": a.agent, **a.stats.to_wire(), "vv": a.replica.vv(), "hashes": mine,
           "members": a.membership.to_wire(), "digests_agree": agree,
           "triples": len(a.replica.merged.graph)}
    if a.loop_clock is not None:
        row["loop"] = a.loop_clock.to_wire()
    if a.sparql is not None:
        row["sparql"] = {"in_flight": a.sparql.in_flight(), "restarts": a.sparql.restarts, "pid": a.sparql.pid}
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
    limits: Limits = field(default_factory=Limits)
    #: where ``sparql`` and deferred predicates go (None: answered in this thread)
    sparql: Any = None
    jobs: Any = None
    loop_clock: Any = None
    #: ``on_loop(fn)`` runs fn on the loop thread and returns its result (for deferred work)
    on_loop: Callable[[Callable[[], Any]], Any] = field(default=lambda fn: fn())

    def warm(self) -> None:
        """Import the reasoning layer now: its first import builds rdflib's SPARQL grammar
        (~0.4 s), which would otherwise happen on the loop at the first query."""
        try:
            from pmk_net.reasoning import sparql  # noqa: F401
        except ImportError:  # reasoning not installed: only the built-ins
            pass

    def predicates(self) -> list[str]:
        try:
            from pmk_net.reasoning import PREDICATES
            names = set(PREDICATES)
        except ImportError:  # reasoning not installed: only the built-ins
            names = set()
        return sorted(names | set(self.builtins))

    def answer(self, predicate: str, args: dict[str, Any]) -> QueryReply:
        """Answer from the replica as it is now; raises the PmkError of a bad question."""
        return self._cut(predicate, self.replica.vv(), self._found(predicate, args), None)[0]

    def _found(self, predicate: str, args: dict[str, Any]) -> tuple[list[Any], list[str]]:
        if predicate in self.builtins:
            return self.builtins[predicate](self, args)
        return self._reason(predicate, args)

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
        """Answer one query here and now (or report ``error`` met while reading it) and make its
        record; the last item is the exception that made the error reply, if any."""
        box: list[Outcome] = []
        self.start(predicate, args, error, box.append, defer=False)
        o = box[0]
        return o.reply, o.error, o.record, o.exc

    def start(self, predicate: str, args: dict[str, Any] | None, error: Exception | None,
              done: Callable[[Outcome], None], *, defer: bool = True) -> None:
        """Answer one query and call ``done(outcome)``: at once when it is quick, else on the loop
        thread once the query process or a job thread has answered (``defer``)."""
        t0, now, vv = time.perf_counter_ns(), time.time_ns(), self.replica.vv()

        def finish(reply: QueryReply | None, exc: Exception | None = None, partial: bool = False) -> None:
            done(self._outcome(predicate, args, t0, now, reply, exc, partial))

        def found(answers: list, explanation: list) -> None:
            reply, cut = self._cut(predicate, vv, (answers, explanation), budget)
            finish(reply, None, cut)

        if error is not None:
            finish(None, error)
            return
        try:
            rest = dict(args or {})
            budget = budget_of(rest, self.limits)
            if defer and predicate == "sparql" and self.sparql is not None and predicate not in self.builtins:
                self._start_sparql(rest, budget, finish)
                return
            job = self._prepare(predicate, rest) if defer and self.jobs is not None else None
            if job is not None:
                self.jobs.run(lambda: job(budget, self.on_loop),
                              lambda ans, exc: finish(None, exc) if exc is not None
                              else found(ans.answers, ans.explanation), budget)
                return
            found(*self._found(predicate, rest))
        except Exception as exc:  # a bad question, or this agent's bug: _outcome tells which
            finish(None, exc)

    def _prepare(self, predicate: str, args: dict[str, Any]) -> Callable | None:
        if predicate in self.builtins:
            return None
        from pmk_net.reasoning import Context, prepare
        ctx = Context(world=self.world, ontology=self.ontology, facts=self.replica.merged.graph,
                      history=self.replica.history)
        return prepare(ctx, predicate, args)

    def _start_sparql(self, args: dict[str, Any], budget: Budget, finish: Callable) -> None:
        from pmk_net.reasoning import sparql

        def submit(checked: tuple[str, int] | None, exc: BaseException | None) -> None:  # on the loop
            if exc is not None or checked is None:
                finish(None, exc)
                return
            text, limit = checked
            vv, facts, onto = self.replica.vv(), len(self.replica.merged.graph), len(self.ontology)

            def done(result: dict[str, Any] | None, exc: BaseException | None) -> None:
                if exc is not None or result is None:
                    finish(None, exc)
                elif "error" in result:
                    finish(None, BadArguments(result.get("message", "sparql: the query failed")))
                else:
                    answers, lines, partial = sparql.shaped(result, facts, onto, limit)
                    reply, cut = self._cut("sparql", vv, (answers, lines), budget)
                    finish(reply, None, partial or cut)

            self.sparql.submit(text, sparql.prefixes(self.world), min(limit, budget.max_rows), budget, done)

        if sparql.parsed(args.get("query"), self.world) or self.jobs is None:
            try:
                checked = sparql.checked(args, self.world)
            except Exception as exc:
                finish(None, exc)
                return
            submit(checked, None)
        else:  # parsing a new query (rdflib's parser: 2 ms, 0.4 s the first time) off the loop
            self.jobs.run(lambda: sparql.checked(args, self.world), submit)

    def _cut(self, predicate: str, vv: dict[str, int], found: tuple, budget: Budget | None
             ) -> tuple[QueryReply, bool]:
        """The reply of ``found`` (answers, explanation), cut at the budget's ``max_rows``."""
        answers, explanation = list(found[0]), list(found[1])
        partial = budget is not None and len(answers) > budget.max_rows
        if partial:
            explanation.append(f"partial: {len(answers)} answers, cut at max_rows {budget.max_rows}")
            answers = answers[:budget.max_rows]
        note = self.membership.describe_absent(w for w in vv if w != self.agent)
        return QueryReply(predicate=predicate, agent=self.agent, vv=vv, answers=answers,
                          explanation=explanation + ([note] if note else [])), partial

    def _outcome(self, predicate: str, args: dict[str, Any] | None, t0: int, now: int,
                 reply: QueryReply | None, exc: Exception | None, partial: bool) -> Outcome:
        err = None
        if exc is None and reply is not None:
            try:
                reply.to_msgpack()  # an answer that cannot be encoded is this agent's bug
            except Exception as bad:
                exc = bad
        if exc is not None:
            reply = None
            if isinstance(exc, PmkError):
                err = QueryError(error=exc.code, message=str(exc))
            else:
                log.error("predicate %s failed on %r", predicate, args, exc_info=exc)
                err = QueryError(error="internal", message=f"{type(exc).__name__}: {exc}")
        self.stats.count("queries.answered" if err is None else f"queries.error.{err.error}")
        record = AnswerRecord(agent=self.agent, predicate=predicate, args=_plain(args or {}), time_ns=now,
                              duration_ns=time.perf_counter_ns() - t0,
                              reply=reply_wire(reply, partial) if reply else None,
                              error=err.to_wire() if err else None)
        return Outcome(reply, err, record, exc, partial and reply is not None)


def _plain(args: dict[str, Any]) -> dict[str, Any]:
    """Arguments as msgpack can carry them (they came from msgpack or a selector: already so)."""
    return {str(k): v for k, v in args.items()}
