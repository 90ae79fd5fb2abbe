"""Answering PROTOCOL.md §5 queries from the local replica (begun on the agent's loop thread).

The PMK predicates come from :mod:`pmk_net.reasoning`; the runtime adds ``stats`` (its own
counters, membership and peers' digests; docs/protocol.md, Extensions). Every answer also says
when part of the knowledge comes from an agent that is not present now.

Every query has a budget (``budget_ms``, ``max_rows``: the asker may ask for less than the
agent's :class:`Limits`, never more). :meth:`Answerer.start` answers the built-ins at once;
``sparql`` goes to the query process and every other predicate to a job thread
(:mod:`pmk_net.agent.worker`), where it reads the merged view as it was when it was asked
(:mod:`pmk_net.knowledge.asof`), so the loop goes on meanwhile; a query over its budget ends in
a ``timeout`` error, a reply cut at ``max_rows`` says ``"partial": true``. A query asked with a
``query_id`` can be cancelled by the built-in ``cancel`` (``{"id": query_id}``): it ends in a
``cancelled`` error.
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
from pmk_net.wire.codec import pack

__all__ = ["Answerer", "args_of", "Builtin", "Limits", "Outcome", "budget_of", "query_id_of", "reply_wire",
           "QUERY_ID"]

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
#: a sparql reply of at most this many rows is encoded on the loop (well under 1 ms; a hand-off
#: to a job thread would cost more), a bigger one on a job thread
_SMALL_ROWS = 500
#: the argument naming a query, so that its asker can cancel it (any predicate)
QUERY_ID = "query_id"
_MAX_ID = 200


def query_id_of(args: dict[str, Any]) -> str | None:
    """Take ``query_id`` out of ``args``: a non-empty string (or whole number) of at most 200
    characters, kept as a string; None when absent.

    >>> args = {"subject": "cup", "query_id": 7}
    >>> query_id_of(args), args
    ('7', {'subject': 'cup'})
    """
    raw = args.pop(QUERY_ID, None)
    if raw is None:
        return None
    if isinstance(raw, bool) or not isinstance(raw, (str, int)) or not str(raw) or len(str(raw)) > _MAX_ID:
        raise BadArguments(f"{QUERY_ID} must be a non-empty string of at most {_MAX_ID} characters "
                           f"(or a whole number), got {raw!r}")
    return str(raw)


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
    #: the reply's map and the record, encoded where the outcome was made (a job thread for
    #: what is answered off the loop: 10,000 spatial answers take ~20 ms to encode)
    payload: bytes | None = None
    record_bytes: bytes | None = None

    def record_msgpack(self) -> bytes:
        if self.record_bytes is None:
            self.record_bytes = self.record.to_msgpack()
        return self.record_bytes


def _stats(a: "Answerer", args: dict[str, Any]) -> tuple[list[Any], list[str]]:
    if args:
        raise BadArguments(f"stats takes no arguments, got {', '.join(sorted(args))}")
    mine = a.replica.hashes()
    agree = {p: _agrees(d, a.replica.vv(), mine) for p, d in sorted(a.peers.items())}
    row = {"agent": a.agent, **a.stats.to_wire(), "vv": a.replica.vv(), "hashes": mine,
           "members": a.membership.to_wire(), "digests_agree": agree,
           "triples": len(a.replica.merged.graph), "running": sorted(a.running)}
    if a.loop_clock is not None:
        row["loop"] = a.loop_clock.to_wire()
    if a.sparql is not None:
        row["sparql"] = {"in_flight": a.sparql.in_flight(), "sent": a.sparql.sent(), "restarts": a.sparql.restarts,
                         "pid": a.sparql.pid}
    return [row], [f"statistics of agent {a.agent}'s runtime"]


def _cancel(a: "Answerer", args: dict[str, Any]) -> tuple[list[Any], list[str]]:
    extra = sorted(set(args) - {"id"})
    if extra or "id" not in args:
        raise BadArguments("cancel takes one argument, id (the query_id its query was asked with)"
                           + (f", got {', '.join(extra)}" if extra else ""))
    qid = query_id_of({QUERY_ID: args["id"]})
    budget = a.running.get(qid)
    if budget is None:
        return [{"id": qid, "cancelled": False}], [f"no query {qid!r} is running on agent {a.agent}"]
    budget.cancel()
    if a.sparql is not None:
        a.sparql.wake()
    a.stats.count("queries.cancel")
    return [{"id": qid, "cancelled": True}], [f"query {qid!r} was running on agent {a.agent}: cancelled"]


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
    builtins: dict[str, Builtin] = field(default_factory=lambda: {"stats": _stats, "cancel": _cancel})
    limits: Limits = field(default_factory=Limits)
    #: where ``sparql`` and deferred predicates go (None: answered in this thread)
    sparql: Any = None
    jobs: Any = None
    loop_clock: Any = None
    #: ``on_loop(fn)`` runs fn on the loop thread and returns its result (for deferred work)
    on_loop: Callable[[Callable[[], Any]], Any] = field(default=lambda fn: fn())
    #: query_id -> budget of the queries running now that were asked with one
    running: dict[str, Budget] = field(default_factory=dict)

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
        vv = self.replica.vv()
        return self._cut(predicate, vv, self._found(predicate, args), None, self._absent(vv))[0]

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
        thread once the query process or a job thread has answered (``defer``); what is answered
        off the loop is also shaped and encoded there."""
        t0, now, vv = time.perf_counter_ns(), time.time_ns(), self.replica.vv()
        note, qid = self._absent(vv), None

        def deliver(o: Outcome) -> None:  # on the loop
            if qid is not None:
                self.running.pop(qid, None)
            self.stats.count("queries.answered" if o.error is None else f"queries.error.{o.error.error}")
            done(o)

        def finish(reply: QueryReply | None, exc: Exception | None = None, partial: bool = False) -> None:
            deliver(self._outcome(predicate, args, t0, now, reply, exc, partial))

        def found(answers: list, explanation: list, partial: bool = False, at: dict | None = None,
                  absent: str | None = None) -> Outcome:  # any thread
            reply, cut = self._cut(predicate, at or vv, (answers, explanation), budget,
                                   note if at is None else absent)
            return self._outcome(predicate, args, t0, now, reply, None, partial or cut)

        def ended(o: Outcome | None, exc: BaseException | None) -> None:  # a job's end, on the loop
            finish(None, exc) if exc is not None or o is None else deliver(o)

        if error is not None:
            finish(None, error)
            return
        try:
            rest = dict(args or {})
            budget = budget_of(rest, self.limits)
            named = query_id_of(rest)
            if named is not None:
                if named in self.running:
                    raise BadArguments(f"a query with {QUERY_ID} {named!r} is running already on agent {self.agent}")
                qid = named
                self.running[qid] = budget
            if defer and predicate == "sparql" and self.sparql is not None and predicate not in self.builtins:
                self._start_sparql(rest, budget, finish, found, ended)
                return
            job = self._prepare(predicate, rest, budget) if defer and self.jobs is not None else None
            if job is not None:
                self.jobs.run(lambda: found(*_pair(job(budget, self.on_loop))), ended, budget)
                return
            deliver(found(*self._found(predicate, rest)))
        except Exception as exc:  # a bad question, or this agent's bug: _outcome tells which
            finish(None, exc)

    def _prepare(self, predicate: str, args: dict[str, Any], budget: Budget) -> Callable | None:
        """The job of a predicate answered off the loop: it reads the merged view as it is now
        (opened here, in O(1)), whatever the loop applies meanwhile; None for a built-in."""
        if predicate in self.builtins:
            return None
        try:
            from pmk_net.reasoning import PREDICATES, Context, answer, prepare
        except ImportError as exc:
            raise UnknownPredicate(predicate, tuple(self.builtins)) from exc
        if predicate not in PREDICATES:
            raise UnknownPredicate(predicate, self.predicates())
        view = self.replica.merged.as_of(budget)
        ctx = Context(world=self.world, ontology=self.ontology, facts=view.graph, history=self.replica.history)
        try:
            deferred = prepare(ctx, predicate, args)  # temporal: its copy of the history, now
        except BaseException:
            view.close()
            raise

        def job(budget: Budget, on_loop: Callable) -> Any:
            try:
                return deferred(budget, on_loop) if deferred is not None else answer(ctx, predicate, args)
            finally:
                view.close()

        return job

    def _start_sparql(self, args: dict[str, Any], budget: Budget, finish: Callable, found: Callable,
                      ended: Callable) -> None:
        from pmk_net.reasoning import sparql

        def submit(checked: tuple[str, int] | None, exc: BaseException | None) -> None:  # on the loop
            if exc is not None or checked is None:
                finish(None, exc)
                return
            text, limit = checked
            vv, facts, onto = self.replica.vv(), len(self.replica.merged.graph), len(self.ontology)
            absent = self._absent(vv)

            def shape(result: dict[str, Any]) -> Outcome:  # any thread
                answers, lines, partial = sparql.shaped(result, facts, onto, limit)
                return found(answers, lines, partial, vv, absent)

            def done(result: dict[str, Any] | None, exc: BaseException | None) -> None:
                if exc is not None or result is None:
                    finish(None, exc)
                elif "error" in result:
                    finish(None, BadArguments(result.get("message", "sparql: the query failed")))
                elif self.jobs is None or len(result.get("rows", ())) <= _SMALL_ROWS:
                    try:
                        o = shape(result)
                    except Exception as bad:  # this agent's bug: an internal error reply
                        finish(None, bad)
                    else:
                        ended(o, None)
                else:  # a big reply encoded off the loop
                    self.jobs.run(lambda: shape(result), ended)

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

    def _absent(self, vv: dict[str, int]) -> str | None:
        """The note saying which writers of ``vv`` are not present now (read on the loop)."""
        return self.membership.describe_absent(w for w in vv if w != self.agent)

    def _cut(self, predicate: str, vv: dict[str, int], found: tuple, budget: Budget | None, note: str | None
             ) -> tuple[QueryReply, bool]:
        """The reply of ``found`` (answers, explanation), cut at the budget's ``max_rows``, with
        ``note`` (:meth:`_absent`); any thread."""
        answers, explanation = list(found[0]), list(found[1])
        partial = budget is not None and len(answers) > budget.max_rows
        if partial:
            explanation.append(f"partial: {len(answers)} answers, cut at max_rows {budget.max_rows}")
            answers = answers[:budget.max_rows]
        return QueryReply(predicate=predicate, agent=self.agent, vv=vv, answers=answers,
                          explanation=explanation + ([note] if note else [])), partial

    def _outcome(self, predicate: str, args: dict[str, Any] | None, t0: int, now: int,
                 reply: QueryReply | None, exc: Exception | None, partial: bool) -> Outcome:
        """How a query ended, its reply and record encoded (any thread: nothing of the loop's
        is read; ``deliver`` counts it on the loop)."""
        err, payload = None, None
        if exc is None and reply is not None:
            try:
                payload = pack(reply_wire(reply, partial))  # one that cannot be encoded is this agent's bug
            except Exception as bad:
                exc = bad
        if exc is not None:
            reply, payload = None, None
            if isinstance(exc, PmkError):
                err = QueryError(error=exc.code, message=str(exc))
            else:
                log.error("predicate %s failed on %r", predicate, args, exc_info=exc)
                err = QueryError(error="internal", message=f"{type(exc).__name__}: {exc}")
        record = AnswerRecord(agent=self.agent, predicate=predicate, args=_plain(args or {}), time_ns=now,
                              duration_ns=time.perf_counter_ns() - t0,
                              reply=reply_wire(reply, partial) if reply else None,
                              error=err.to_wire() if err else None)
        o = Outcome(reply, err, record, exc, partial and reply is not None, payload)
        o.record_msgpack()
        return o


def _pair(answer: Any) -> tuple[list, list]:
    return answer.answers, answer.explanation


def _plain(args: dict[str, Any]) -> dict[str, Any]:
    """Arguments as msgpack can carry them (they came from msgpack or a selector: already so)."""
    return {str(k): v for k, v in args.items()}
