"""Work that must not hold an agent's loop: SPARQL in a query process, long predicates on a
thread, and the clock that says how long the loop was held.

- :class:`SparqlWorker` keeps a copy of the merged view ∪ ontology in a child process
  (:mod:`pmk_net.knowledge.oxstore`, pyoxigraph), fed every change of the merged view in order.
  A query runs there on pyoxigraph's snapshot of the store; past its budget the process is
  killed — the only way to stop a pyoxigraph query — and started afresh from a copy of the merged
  view taken on the loop, and the other queries in flight are sent again.
- :class:`Jobs` runs Python work (``temporal`` over a long history, a snapshot's encoding) on
  a thread, with a :class:`~pmk_net.knowledge.budget.Budget` it checks as it goes.
- :class:`LoopClock` measures how long each event held the loop (``stats``: ``loop``).

Every completion is handed back through ``post(fn)``, which runs ``fn`` on the loop thread.
"""

from __future__ import annotations

import itertools
import logging
import queue
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable

from pmk_net.knowledge.budget import Budget, BudgetExceeded, QueryCancelled
from pmk_net.knowledge.merged import MergedView
from pmk_net.knowledge.oxstore import read_frame, write_frame
from pmk_net.knowledge.terms import term_of
from pmk_net.wire.codec import encode_triple

__all__ = ["SparqlWorker", "Jobs", "LoopClock", "QUERY_PROCESS"]

log = logging.getLogger("pmk_net.agent")

#: how a query process is started: ``python -c`` (package code has no __main__)
QUERY_PROCESS = (sys.executable, "-c", "from pmk_net.knowledge.oxstore import serve; serve()")
_BULK = 5000  # triples a frame when a new query process is loaded


@dataclass
class _Query:
    text: str
    prefixes: dict[str, str]
    max_rows: int
    budget: Budget
    done: Callable[[dict[str, Any] | None, BaseException | None], None]
    generation: int = -1  # the query process it was sent to (-1: not sent yet)


class SparqlWorker:
    """``submit(text, prefixes, max_rows, budget, done)``; ``done(result, error)`` is called once,
    on the loop thread (through ``post``). Call :meth:`pump` on the loop after each event."""

    def __init__(self, merged: MergedView, ontology_nt: str, post: Callable[[Callable[[], None]], None],
                 name: str = "agent") -> None:
        self.merged, self.ontology_nt, self.post, self.name = merged, ontology_nt, post, name
        self._commands: queue.SimpleQueue = queue.SimpleQueue()
        self._pending: dict[int, _Query] = {}
        self._lock = threading.Condition()
        self._ids = itertools.count(1)
        self._proc: subprocess.Popen | None = None
        self._generation = 0
        self._stopping = False
        self.restarts = 0
        self._threads: list[threading.Thread] = []

    # --- the loop's side -----------------------------------------------------------------
    def start(self) -> None:
        self.merged.changes = []
        self._commands.put(("respawn", self.merged.triples()))
        for target, label in ((self._feed, "feed"), (self._watch, "watch")):
            t = threading.Thread(target=target, name=f"pmk-sparql-{label}-{self.name}", daemon=True)
            t.start()
            self._threads.append(t)

    def pump(self) -> None:
        """Hand the merged view's changes since the last call to the query process."""
        ops = self.merged.changes
        if ops:
            self.merged.changes = []
            self._commands.put(("chg", ops))

    def submit(self, text: str, prefixes: dict[str, str], max_rows: int, budget: Budget,
               done: Callable[[dict[str, Any] | None, BaseException | None], None]) -> int:
        self.pump()  # the query sees every change made before it was asked
        qid = next(self._ids)
        with self._lock:
            self._pending[qid] = _Query(text, prefixes, max_rows, budget, done)
            self._lock.notify_all()
        self._commands.put(("q", qid))
        return qid

    def cancel(self, qid: int) -> None:
        with self._lock:
            q = self._pending.get(qid)
            if q is not None:
                q.budget.cancel()
                self._lock.notify_all()

    def wake(self) -> None:
        """Make the watchdog look at the budgets now (one was cancelled)."""
        with self._lock:
            self._lock.notify_all()

    def in_flight(self) -> int:
        with self._lock:
            return len(self._pending)

    def sent(self) -> int:
        """Queries the query process holds now (sent to it, not answered yet)."""
        with self._lock:
            return sum(q.generation == self._generation for q in self._pending.values())

    @property
    def pid(self) -> int | None:
        proc = self._proc
        return proc.pid if proc is not None else None

    def close(self) -> None:
        self._stopping = True
        self._commands.put(("stop",))
        with self._lock:
            self._lock.notify_all()
        for t in self._threads:  # the feeder first: it may be starting a process right now
            t.join(timeout=1.0)
        self._kill()

    # --- the feeder thread: the only writer of the query process's stdin ----------------
    def _feed(self) -> None:
        while True:
            cmd = self._commands.get()
            if cmd[0] == "stop":
                return
            try:
                if cmd[0] == "respawn":
                    self._respawn(cmd[1])
                elif cmd[0] == "chg":
                    # the merged view's changes come as term keys: their rdflib terms made here
                    self._send({"op": "chg", "ops": [[sign, *encode_triple((term_of(s), term_of(p), term_of(o)))]
                                                     for sign, (s, p, o) in cmd[1]]})
                elif cmd[0] == "q":
                    self._send_query(cmd[1])
            except (OSError, ValueError):
                pass  # the process died: the respawn that follows loads the whole view again

    def _send(self, message: dict[str, Any]) -> None:
        proc = self._proc
        if proc is not None and proc.stdin is not None:
            write_frame(proc.stdin, message)

    def _send_query(self, qid: int) -> None:
        with self._lock:
            q = self._pending.get(qid)
            if q is None or q.generation == self._generation:
                return
            q.generation = self._generation
        self._send({"op": "q", "id": qid, "text": q.text, "prefixes": q.prefixes, "max_rows": q.max_rows})

    def _respawn(self, triples: list) -> None:
        self._kill()
        if self._stopping:
            return
        proc = subprocess.Popen(QUERY_PROCESS, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        with self._lock:
            self._generation += 1
            self._proc, generation = proc, self._generation
        reader = threading.Thread(target=self._read, args=(proc, generation),
                                  name=f"pmk-sparql-read-{self.name}", daemon=True)
        reader.start()
        self._send({"op": "onto", "nt": self.ontology_nt})
        for i in range(0, len(triples), _BULK):
            self._send({"op": "chg", "ops": [[1, *encode_triple(t)] for t in triples[i:i + _BULK]]})
        with self._lock:  # queries sent to the process that died; the others follow their changes
            again = sorted(qid for qid, q in self._pending.items() if q.generation != -1)
        for qid in again:
            self._send_query(qid)

    def _kill(self) -> None:
        proc = self._proc
        if proc is None:
            return
        if proc.poll() is None:
            proc.kill()
            try:
                proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                log.warning("agent %s: the query process did not exit after SIGKILL", self.name)
        for stream in (proc.stdin, proc.stdout):
            try:
                stream.close()
            except (OSError, ValueError):
                pass

    # --- the reader thread of one query process ------------------------------------------
    def _read(self, proc: subprocess.Popen, generation: int) -> None:
        assert proc.stdout is not None
        while True:
            try:
                msg = read_frame(proc.stdout)
            except (OSError, ValueError):
                msg = None
            if msg is None:
                break
            if "id" in msg:
                self._complete(msg["id"], msg, None)
        if not self._stopping and generation == self._generation:
            # it died (killed over a budget, or crashed): start another from the view as it is now
            self.restarts += 1
            self.post(lambda: self._commands.put(("respawn", self.merged.triples())))

    def _complete(self, qid: int, result: dict[str, Any] | None, error: BaseException | None) -> None:
        with self._lock:
            q = self._pending.pop(qid, None)
        if q is not None:
            self.post(lambda: q.done(result, error))

    # --- the watchdog: budgets run out here -------------------------------------------------
    def _watch(self) -> None:
        with self._lock:
            while not self._stopping:
                now = time.monotonic()
                over = [(qid, q) for qid, q in self._pending.items() if q.budget.cancelled or q.budget.deadline <= now]
                running = False
                for qid, q in over:
                    del self._pending[qid]
                    running |= q.generation == self._generation
                    if q.budget.cancelled:
                        err: BudgetExceeded = QueryCancelled("sparql: the query was stopped: cancelled")
                    else:
                        err = BudgetExceeded(f"sparql: the query was stopped: its budget of "
                                             f"{q.budget.budget_ms:g} ms ran out")
                    self.post(lambda q=q, err=err: q.done(None, err))
                if running:
                    self._lock.release()
                    try:
                        self._kill()  # the reader sees the end and asks for a fresh process
                    finally:
                        self._lock.acquire()
                    continue
                wait = min((q.budget.deadline for q in self._pending.values()), default=now + 1.0) - now
                self._lock.wait(timeout=max(0.001, min(wait, 1.0)))


class Jobs:
    """A small thread pool for Python work off the loop: ``run(fn, done)`` calls ``fn()`` there
    and ``done(result, error)`` on the loop (through ``post``). A job's ``budget`` is cancelled
    when the pool closes, so a stopping agent does not wait for it."""

    def __init__(self, post: Callable[[Callable[[], None]], None], threads: int = 2, name: str = "agent") -> None:
        self.post = post
        self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix=f"pmk-jobs-{name}")
        self._budgets: set[Budget] = set()
        self._lock = threading.Lock()

    def run(self, fn: Callable[[], Any], done: Callable[[Any, BaseException | None], None],
            budget: Budget | None = None) -> None:
        def work() -> None:
            try:
                result, error = fn(), None
            except BaseException as exc:  # handed to ``done``, which replies with it
                result, error = None, exc
            finally:
                if budget is not None:
                    with self._lock:
                        self._budgets.discard(budget)
            self.post(lambda: done(result, error))

        if budget is not None:
            with self._lock:
                self._budgets.add(budget)
        self._pool.submit(work)

    def close(self) -> None:
        with self._lock:
            for b in self._budgets:
                b.cancel()
        self._pool.shutdown(wait=False, cancel_futures=True)


class LoopClock:
    """How long each event held the loop thread: count, max, p50/p99 over the last 10,000."""

    def __init__(self, keep: int = 10_000) -> None:
        self.keep, self.count, self.max_ms = keep, 0, 0.0
        self._recent: list[float] = []

    def held(self, seconds: float) -> None:
        ms = seconds * 1000.0
        self.count += 1
        self.max_ms = max(self.max_ms, ms)
        if len(self._recent) >= self.keep:
            del self._recent[: self.keep // 2]
        self._recent.append(ms)

    def to_wire(self) -> dict[str, Any]:
        ordered = sorted(self._recent)

        def q(f: float) -> float:
            return round(ordered[min(len(ordered) - 1, int(f * len(ordered)))], 3) if ordered else 0.0

        return {"events": self.count, "max_ms": round(self.max_ms, 3), "p50_ms": q(0.5), "p99_ms": q(0.99)}
