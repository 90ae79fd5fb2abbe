"""What comes in from the other members of a world, handled on the agent's loop thread: their
deltas, digests and liveliness tokens, and the logs and snapshots this agent fetched.

Every malformed or impersonating input is counted in :class:`Stats` and changes nothing; a
gap in a writer's seqs is handed to :class:`Sync`, which fetches it.
"""

from __future__ import annotations

import logging
import time
from typing import Callable

from pmk_net.agent.membership import Membership
from pmk_net.agent.stats import Stats
from pmk_net.agent.sync import Sync
from pmk_net.errors import PmkError, WrongWriter
from pmk_net.knowledge.replica import Impersonation, Replica
from pmk_net.transport.events import Fetched, Presence, Sample
from pmk_net.wire import Delta, Digest, KeyedDelta, KeyedSnapshot, LogReply

__all__ = ["Receiver"]

log = logging.getLogger("pmk_net.agent")


class Receiver:
    """``peers`` (writer -> last digest) is shared with the answerer; ``on_peer()`` is called
    when another member shows itself, ``on_joined(n)`` when a join's snapshot round ends with
    ``n`` snapshots."""

    def __init__(self, *, name: str, replica: Replica, sync: Sync, membership: Membership,
                 peers: dict[str, Digest], stats: Stats, ontology_hash: str,
                 on_peer: Callable[[], None], on_joined: Callable[[int], None]) -> None:
        self.name, self.replica, self.sync, self.membership = name, replica, sync, membership
        self.peers, self.stats, self.ontology_hash = peers, stats, ontology_hash
        self.on_peer, self.on_joined = on_peer, on_joined
        #: (peer, writer, seq) whose hash differed from ours: each reported once
        self.mismatches: set[tuple[str, str, int]] = set()

    # --- deltas ---------------------------------------------------------------------------
    def delta(self, s: Sample) -> None:
        self.stats.count("deltas.received")
        try:
            if s.agent is None:
                raise WrongWriter(f"a delta on key {s.key}, which names no valid agent")
            delta = KeyedDelta.from_msgpack(s.payload)  # to term keys: applied without rdflib terms
            if delta.agent != s.agent:
                raise WrongWriter(f"a delta of {delta.agent} on the key of {s.agent}")
        except PmkError as exc:
            self.stats.reject("delta", exc)
            return
        self.offer(delta, s.agent, s.payload)

    def offer(self, delta: Delta | KeyedDelta, who: str | None, raw: bytes | None = None) -> None:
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

    # --- digests --------------------------------------------------------------------------
    def digest(self, s: Sample) -> None:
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
        self.on_peer()
        self._check_hashes(d)
        self.sync.on_digest(d)

    def _check_hashes(self, d: Digest) -> None:
        """Equal seqs must mean equal hashes (§6); a difference means two histories of a writer."""
        mine = self.replica.hashes()
        for writer, seq in d.vv.items():
            if seq and seq == self.replica.seq(writer) and d.hashes.get(writer) != mine.get(writer):
                key = (d.agent, writer, seq)
                if key not in self.mismatches:
                    self.mismatches.add(key)
                    self.stats.reject("digest", ValueError(
                        f"{d.agent} holds {writer}@{seq} with hash {str(d.hashes.get(writer))[:12]}…, "
                        f"here {mine.get(writer, '')[:12]}…"), "hash_mismatch")

    # --- membership -----------------------------------------------------------------------
    def presence(self, p: Presence) -> None:
        if p.agent is None:
            self.stats.reject("agents", WrongWriter(f"a liveliness token {p.key} that names no valid agent"),
                              "bad_name")
            return
        self.membership.seen(p.agent, p.alive, time.time_ns())
        if p.agent != self.name:
            if p.alive:
                self.on_peer()
            self.stats.count("members.joined" if p.alive else "members.left")

    # --- what this agent fetched ----------------------------------------------------------
    def fetched(self, f: Fetched) -> None:
        self.sync.release(f.context)
        for raw in f.errors:
            self.stats.count(f"fetch.{f.kind}.errors")
            log.info("agent %s: a %s fetch got an error reply: %r", self.name, f.kind, raw[:200])
        if f.kind == "log":
            self._log_replies(f)
        else:
            self._snapshots(f)

    def _log_replies(self, f: Fetched) -> None:
        writer = f.context[1]
        before = self.replica.seq(writer)
        for _key, raw in f.ok:
            try:
                reply = LogReply.from_msgpack(raw)
            except PmkError as exc:
                self.stats.reject("log_reply", exc)
                continue
            for delta in reply.deltas:
                self.offer(delta, None)
        self.sync.after_log(f.context, before)

    def _snapshots(self, f: Fetched) -> None:
        snaps = []
        for _key, raw in f.ok:
            try:
                snaps.append(KeyedSnapshot.from_msgpack(raw))  # decoded to term keys: the bulk load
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
            self.on_joined(len(snaps))
