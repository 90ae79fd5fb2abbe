"""A recording decoded and sorted by what it holds: each writer's deltas, the digests, the answer
records, the membership changes, and every message that was rejected (and why).

Deltas are validated as a replica validates them, by the codec with a memory
(:mod:`pmk_net.recording.wiredelta`), and kept in wire form until a triple is asked for.
"""

from __future__ import annotations

import gc
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

from pmk_net.errors import PmkError, ProtocolError, WrongWriter
from pmk_net.recording.format import LIVELINESS, Entry, unpack_liveliness
from pmk_net.recording.mcapio import ReadReport, read_all
from pmk_net.transport import keys
from pmk_net.vocab import graph_iri
from pmk_net.recording.wiredelta import Key, WireDecoder, WireDelta
from pmk_net.wire.messages import AnswerRecord, Digest

__all__ = ["Recording", "Rejected", "Membership"]


@dataclass(frozen=True)
class Rejected:
    log_time: int
    key: str
    reason: str


@dataclass(frozen=True)
class Membership:
    log_time: int
    agent: str
    alive: bool


@dataclass
class Recording:
    """``Recording.load("logs/run.mcap")``: what a rebuild, a summary or a picture reads."""

    path: str
    world: str
    report: ReadReport
    entries: list[Entry]
    deltas: dict[str, list[tuple[int, WireDelta]]] = field(default_factory=dict)
    digests: list[tuple[int, Digest]] = field(default_factory=list)
    answers: list[tuple[int, AnswerRecord]] = field(default_factory=list)
    membership: list[Membership] = field(default_factory=list)
    rejected: list[Rejected] = field(default_factory=list)
    others: int = 0
    decoder: WireDecoder = field(default_factory=WireDecoder, repr=False)
    _graphs: dict[str, str] = field(default_factory=dict, repr=False)
    #: triple key -> triple_hash, shared by every rebuild of this recording
    hash_memo: dict[Key, int] = field(default_factory=dict, repr=False)

    @property
    def start(self) -> int:
        return self.entries[0].log_time if self.entries else 0

    @property
    def end(self) -> int:
        return self.entries[-1].log_time if self.entries else 0

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, world: str | None = None,
             progress: Callable[[Iterable[Entry], int], Iterable[Entry]] | None = None) -> "Recording":
        entries, report = read_all(path)
        world = world or report.metadata.get("pmk", {}).get("world") or _world_of(entries)
        rec = cls(str(path), world, report, entries)
        stream = progress(entries, len(entries)) if progress else entries
        collecting = gc.isenabled()
        gc.disable()  # a load only adds long-lived objects: cyclic collection finds nothing here
        try:
            for e in stream:
                try:
                    rec._take(e)
                except PmkError as exc:
                    rec.rejected.append(Rejected(e.log_time, e.key, str(exc)))
        finally:
            if collecting:
                gc.enable()
        return rec

    def _take(self, e: Entry) -> None:
        if e.kind == "delta":
            d = self.decoder.delta(e.payload)
            if d.agent != e.agent:
                raise WrongWriter(f"delta of {d.agent} on the key of {e.agent}")
            expected = self._graphs.get(d.agent) or self._graphs.setdefault(d.agent, graph_iri(self.world, d.agent))
            if d.graph != expected:
                raise WrongWriter(f"delta of {d.agent} writes graph {d.graph} (expected {expected})")
            self.deltas.setdefault(d.agent, []).append((e.log_time, d))
        elif e.kind == "digest":
            g = Digest.from_msgpack(e.payload)
            if g.agent != e.agent:
                raise WrongWriter(f"digest of {g.agent} on the key of {e.agent}")
            self.digests.append((e.log_time, g))
        elif e.kind == "answers":
            self.answers.append((e.log_time, AnswerRecord.from_msgpack(e.payload)))
        elif e.kind == LIVELINESS:
            r = unpack_liveliness(e.payload)
            self.membership.append(Membership(e.log_time, str(r["agent"]), bool(r["alive"])))
        else:
            self.others += 1

    def writers(self) -> list[str]:
        return sorted(self.deltas)

    def agents(self) -> list[str]:
        """Everyone seen: writers, digest senders, answerers and liveliness tokens."""
        names = set(self.deltas) | {g.agent for _, g in self.digests} \
            | {a.agent for _, a in self.answers} | {m.agent for m in self.membership}
        return sorted(names)

    def digests_at(self, t: int) -> dict[str, Digest]:
        """The digest each agent last published at or before ``t`` (receive time)."""
        out: dict[str, Digest] = {}
        for log_time, g in self.digests:
            if log_time > t:
                break
            out[g.agent] = g
        return out


def _world_of(entries: list[Entry]) -> str:
    for e in entries:
        info = keys.parse(e.key)
        if info is not None:
            return info.world
    raise ProtocolError("the recording names no world and holds no knowledge key")
