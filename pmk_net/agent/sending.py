"""The sender's path of this agent's deltas: drafted and put on the writer's own thread, applied
on the loop after.

A delta is drafted (its seq and time from the replica and the drafts not yet applied), encoded
from the wire forms its triples were checked in, queued to the loop for its commit, and put
— all under one lock, so that seqs, commits and puts keep one order: a writer's deltas leave in
seq order, and any sample or request that the put causes reaches the loop after the commit it
needs (PROTOCOL.md §4, §6). The put no longer waits for a hop to the loop thread.
"""

from __future__ import annotations

import threading
from collections import deque
from concurrent.futures import Future
from typing import Callable

from pmk_net.agent.stats import Stats
from pmk_net.agent.sync import Sync
from pmk_net.knowledge.replica import Replica
from pmk_net.wire import Delta, Source
from pmk_net.wire.codec import Triple

__all__ = ["Sender"]


class Sender:
    """``queue(fn, future)`` runs ``fn`` on the loop and settles ``future``; ``put(raw)`` publishes."""

    def __init__(self, replica: Replica, sync: Sync, stats: Stats, put: Callable[[bytes], None]) -> None:
        self.replica, self.sync, self.stats, self.put = replica, sync, stats, put
        self._lock = threading.RLock()
        self._drafted = (0, 0)  # (seq, time_ns) of the last delta drafted
        self._drafts: deque[tuple[Delta, bytes]] = deque()  # drafted and put, not yet applied

    def send(self, add: tuple[Triple, ...], remove: tuple[Triple, ...], wire: tuple[list, list],
             source: Source | None, queue: Callable[[Callable[[], Delta], Future], None] | None) -> Future:
        """Draft the next delta of ``add`` and ``remove`` (``wire``: their encoding), queue its
        commit, put it; the future gives the delta once applied. ``queue`` None: called on the
        loop, which puts, then commits at once (an observer that writes in turn puts after)."""
        fut: Future = Future()
        with self._lock:
            delta = self.replica.draft(add, remove, source, after=self._drafted)
            self._drafted = (delta.seq, delta.time_ns)
            raw = delta.to_msgpack(wire)
            self._drafts.append((delta, raw))
            if queue is not None:
                queue(lambda: self.commit_through(delta.seq) or delta, fut)
                self.put(raw)
                return fut
            self.put(raw)
        try:
            self.commit_through(delta.seq)
        except BaseException as exc:
            fut.set_exception(exc)
        else:
            fut.set_result(delta)
        return fut

    def commit_through(self, seq: int) -> None:
        """On the loop: apply the drafts up to ``seq`` in order (the loop may draft its own while
        another thread's is still queued)."""
        drafts = self._drafts
        while drafts and drafts[0][0].seq <= seq:
            delta, raw = drafts.popleft()
            self.replica.commit_draft(delta)
            self.sync.committed = True
            self.replica.logged_as(delta.seq, raw)  # the log keeps bytes: no GC-tracked objects
            self.stats.count("deltas.published")
