"""Catching up (PROTOCOL.md §6): what to fetch when a delta leaves a gap or a digest shows
this replica is behind. Small gaps come from ``log/<writer>``, large ones from a snapshot of the
agent whose digest showed them. Runs on the loop thread; the fetches themselves are
asynchronous and come back as ``Fetched`` events.

>>> from pmk_net.knowledge.replica import Replica
>>> asked = []
>>> s = Sync("b", Replica("w", "b"), lambda *a: asked.append(("log", *a)),
...          lambda *a: asked.append(("snapshot", *a)), now=lambda: 0.0)
>>> s.on_gap("a", (1, 3)); asked
[('log', 'a', 1, 3, ('log', 'a', 1, 3, None))]
"""

from __future__ import annotations

import time
from typing import Any, Callable

from pmk_net.agent.stats import Stats
from pmk_net.knowledge.replica import Replica
from pmk_net.wire import Digest

__all__ = ["Sync"]

FetchLog = Callable[[str, int, int, Any], None]
FetchSnapshot = Callable[[str, Any], None]


class Sync:
    def __init__(self, me: str, replica: Replica, fetch_log: FetchLog, fetch_snapshot: FetchSnapshot, *,
                 stats: Stats | None = None, grace_s: float = 0.5, retry_s: float = 3.0,
                 log_limit: int = 2000, now: Callable[[], float] = time.monotonic) -> None:
        self.me, self.replica = me, replica
        self._fetch_log, self._fetch_snapshot = fetch_log, fetch_snapshot
        self.stats = stats or Stats()
        self.grace_s, self.retry_s, self.log_limit, self.now = grace_s, retry_s, log_limit, now
        #: fetch key -> time after which the same fetch may be asked again
        self.inflight: dict[str, float] = {}
        #: writer -> (seq a digest showed, first seen, the digest's agent)
        self.behind: dict[str, tuple[int, float, str]] = {}
        #: set once this agent wrote a delta: from then on its own seq cannot be adopted
        self.committed = False
        #: writer -> its seq here at the last tick while behind (progress postpones a repair)
        self._moving: dict[str, int] = {}

    def _claim(self, key: str) -> bool:
        if self.inflight.get(key, 0.0) > self.now():
            return False
        self.inflight[key] = self.now() + self.retry_s
        return True

    def release(self, context: Any) -> None:
        """A fetch came back: the same fetch may be asked again."""
        if isinstance(context, tuple) and context:
            self.inflight.pop(self._key(context), None)

    @staticmethod
    def _key(context: tuple) -> str:
        return f"log:{context[1]}" if context[0] == "log" else f"snapshot:{context[1]}"

    def fetch_log(self, writer: str, start: int, end: int, who: str | None) -> None:
        ctx = ("log", writer, start, end, who)
        if end >= start and self._claim(self._key(ctx)):
            self.stats.count("sync.log_fetches")
            self._fetch_log(writer, start, end, ctx)

    def fetch_snapshot(self, holder: str, reason: str = "repair") -> None:
        ctx = ("snapshot", holder, reason)
        if self._claim(self._key(ctx)):
            self.stats.count(f"sync.snapshot_fetches.{reason}")
            self._fetch_snapshot(holder, ctx)

    def on_gap(self, writer: str, gap: tuple[int, int], who: str | None = None) -> None:
        start, end = gap
        if end - start + 1 > self.log_limit and who:
            self.fetch_snapshot(who)
        else:
            self.fetch_log(writer, start, end, who)

    def on_digest(self, d: Digest) -> None:
        """Note every writer the digest's author is ahead on; :meth:`tick` repairs after a grace
        period, since deltas already on their way usually close the difference first."""
        now = self.now()
        for writer, seq in d.vv.items():
            if seq <= self.replica.seq(writer):
                continue
            if writer == self.me:
                self._own_behind(d, seq)
                continue
            cur = self.behind.get(writer)
            if cur is None or cur[0] < seq:
                self.behind[writer] = (seq, cur[1] if cur else now, d.agent)

    def _own_behind(self, d: Digest, seq: int) -> None:
        if not self.committed:
            # a restart that did not find its old graph on joining: adopt it before writing
            self.fetch_snapshot(d.agent, "adopt")
        else:
            self.stats.reject("digest", ValueError(
                f"{d.agent} holds {self.me}'s graph at seq {seq}, beyond this agent's own "
                f"{self.replica.seq(self.me)}: two processes wrote as {self.me}"), "own_seq_conflict")

    def tick(self) -> None:
        now = self.now()
        for writer, (target, since, who) in list(self.behind.items()):
            mine = self.replica.seq(writer)
            if mine >= target:
                del self.behind[writer]
                self._moving.pop(writer, None)
            elif mine > self._moving.setdefault(writer, mine):
                # still advancing: the deltas are queued here, not lost; a fetch now would only
                # add duplicates to an agent that is already behind (bench/load.py)
                self._moving[writer] = mine
                self.behind[writer] = (target, now, who)
            elif now - since >= self.grace_s:
                self.stats.count("sync.repairs")
                self.on_gap(writer, (mine + 1, target), who)

    def after_log(self, context: tuple, seq_before: int) -> None:
        """A log fetch came back and was applied: ask for what is still missing, or, when the
        holders' logs could not serve it (older than their snapshots), for a snapshot."""
        _, writer, _start, end, who = context
        mine = self.replica.seq(writer)
        if mine >= end:
            return
        if mine > seq_before:
            self.fetch_log(writer, mine + 1, end, who)
        else:
            # nobody could serve the range (a forged early delta names seqs no one wrote):
            # back off, or the log -> snapshot -> gap -> log cycle repeats at full speed
            self.inflight[self._key(context)] = self.now() + self.retry_s
            self.fetch_snapshot(who or "*")
