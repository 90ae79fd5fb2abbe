"""A recording decoded and sorted by what it holds: each writer's deltas, the digests, the answer
records, the membership changes, and every message that was rejected (and why).

Decoding is the wire codec's, validated as a replica would validate it; triples are decoded
once per distinct wire value (a run repeats its IRIs and often its triples), which is what lets
a rebuild keep pace with a raw read of the file.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

from pmk_net.errors import PmkError, ProtocolError, WrongWriter
from pmk_net.recording.format import LIVELINESS, Entry, unpack_liveliness
from pmk_net.recording.mcapio import ReadReport, read_all
from pmk_net.transport import keys
from pmk_net.vocab import graph_iri
from pmk_net.wire.codec import Triple, decode_triple, decode_triples, unpack
from pmk_net.wire.messages import AnswerRecord, Delta, Digest

__all__ = ["Recording", "Rejected", "Membership", "TripleDecoder"]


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


class TripleDecoder:
    """``decode_triple`` with a memory: equal wire triples give the same rdflib triple.

    >>> dec = TripleDecoder()
    >>> t = dec.triples([["http://a/s", "http://a/p", 1]], "add")
    >>> t == dec.triples([["http://a/s", "http://a/p", 1]], "add"), len(dec)
    (True, 1)
    """

    def __init__(self, limit: int = 2_000_000) -> None:
        self._memo: dict[tuple, Triple] = {}
        self._limit = limit

    def __len__(self) -> int:
        return len(self._memo)

    def triples(self, values: Any, field_name: str) -> tuple[Triple, ...]:
        if not isinstance(values, list):
            return decode_triples(values, field_name)
        memo, out = self._memo, []
        for v in values:
            key = _memo_key(v)
            t = memo.get(key) if key is not None else None
            if t is None:
                t = decode_triple(v)
                if key is not None and len(memo) < self._limit:
                    memo[key] = t
            out.append(t)
        return tuple(out)


def _memo_key(v: Any) -> tuple | None:
    # 1, 1.0 and True are equal in Python but different RDF terms: the key keeps the type
    if type(v) is list and len(v) == 3 and type(v[0]) is str and type(v[1]) is str:
        o = v[2]
        if type(o) is list:
            return (v[0], v[1], list, *o)
        return (v[0], v[1], type(o), o)
    return None


@dataclass
class Recording:
    """``Recording.load("logs/run.mcap")``: what a rebuild, a summary or a picture reads."""

    path: str
    world: str
    report: ReadReport
    entries: list[Entry]
    deltas: dict[str, list[tuple[int, Delta]]] = field(default_factory=dict)
    digests: list[tuple[int, Digest]] = field(default_factory=list)
    answers: list[tuple[int, AnswerRecord]] = field(default_factory=list)
    membership: list[Membership] = field(default_factory=list)
    rejected: list[Rejected] = field(default_factory=list)
    others: int = 0
    #: triple -> triple_hash, shared by every rebuild of this recording
    hash_memo: dict[Triple, int] = field(default_factory=dict, repr=False)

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
        decoder = TripleDecoder()
        stream = progress(entries, len(entries)) if progress else entries
        for e in stream:
            try:
                rec._take(e, decoder)
            except PmkError as exc:
                rec.rejected.append(Rejected(e.log_time, e.key, str(exc)))
        return rec

    def _take(self, e: Entry, decoder: TripleDecoder) -> None:
        if e.kind == "delta":
            d = decode_delta(e.payload, decoder)
            if d.agent != e.agent:
                raise WrongWriter(f"delta of {d.agent} on the key of {e.agent}")
            expected = graph_iri(self.world, d.agent)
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


def decode_delta(payload: bytes, decoder: TripleDecoder) -> Delta:
    """``Delta.from_msgpack``, with the triples decoded through ``decoder``."""
    msg = unpack(payload)
    add, remove = msg.get("add", []), msg.get("remove", [])
    envelope = Delta.from_wire({**msg, "add": [], "remove": []})
    return dataclasses.replace(envelope, add=decoder.triples(add, "add"),
                               remove=decoder.triples(remove, "remove"))


def _world_of(entries: list[Entry]) -> str:
    for e in entries:
        info = keys.parse(e.key)
        if info is not None:
            return info.world
    raise ProtocolError("the recording names no world and holds no knowledge key")
