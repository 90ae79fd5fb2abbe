"""The knowledge state of a recorded run at any time: every writer's graph, rebuilt from the
recorded deltas exactly as a replica applies them (seq order only, duplicates dropped, a delta
after a gap held), and — on demand — a full :class:`Replica` with its merged view and the facts'
history, to ask any predicate.

    rec = Recording.load("logs/run.mcap")
    state = state_at(rec, rec.end)
    state.hashes() == rec.digests_at(rec.end)["yumi"].hashes
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Mapping

from rdflib import Dataset, Graph, URIRef

from pmk_net.errors import PmkError
from pmk_net.knowledge.replica import Replica
from pmk_net.recording.load import Recording
from pmk_net.recording.wiredelta import Key, WireDecoder, WireDelta
from pmk_net.vocab import graph_iri
from pmk_net.wire.codec import MOD, Triple, hex256
from pmk_net.wire.messages import Snapshot

__all__ = ["State", "WriterGraph", "state_at", "state_at_vv", "build_from", "INSPECTOR", "MissingDeltas"]

#: the agent name of an offline replica (never a writer: it only reads)
INSPECTOR = "pmk-inspect"


class MissingDeltas(PmkError, LookupError):
    """A version vector asks for deltas the recording does not hold."""

    def __init__(self, writer: str, have: int, want: int) -> None:
        self.writer, self.have, self.want = writer, have, want
        super().__init__(f"the recording lacks delta {have + 1} of {writer} (the vv asks for {want})")


@dataclass
class WriterGraph:
    seq: int = 0
    triples: dict[Key, int] = field(default_factory=dict)  # triple key -> time_ns asserted
    held: int = 0  # deltas received but waiting behind a gap


@dataclass
class State:
    """Every writer's graph at one moment of a recording."""

    world: str
    at: int
    writers: dict[str, WriterGraph]
    deltas: dict[str, list[WireDelta]]  # each writer's applied deltas, in seq order
    decoder: WireDecoder
    hash_memo: dict[Key, int]
    #: each writer's graph at the checkpoint ``deltas`` follow (None: they start at seq 1)
    base: dict[str, WriterGraph] | None = None

    def vv(self) -> dict[str, int]:
        return {w: g.seq for w, g in sorted(self.writers.items()) if g.seq > 0}

    def hashes(self) -> dict[str, str]:
        """Each writer's graph hash (PROTOCOL.md §6), as its digest gives it."""
        return {w: hex256(self._hash(g)) for w, g in sorted(self.writers.items()) if g.seq > 0}

    def _hash(self, g: WriterGraph) -> int:
        return self.decoder.hash_sum(g.triples, self.hash_memo) % MOD

    def triples(self, writer: str) -> frozenset[Triple]:
        g = self.writers.get(writer)
        return frozenset(map(self.decoder.triple, g.triples)) if g else frozenset()

    def union(self) -> frozenset[Triple]:
        return frozenset(self.decoder.triple(k) for g in self.writers.values() for k in g.triples)

    def graph(self, writer: str) -> Graph:
        out = Graph()
        for t in self.triples(writer):
            out.add(t)
        return out

    def dataset(self) -> Dataset:
        """One named graph per writer (for TriG export and GRAPH-aware SPARQL)."""
        ds = Dataset()
        for writer, g in sorted(self.writers.items()):
            named = ds.graph(URIRef(graph_iri(self.world, writer)))
            for k in g.triples:
                named.add(self.decoder.triple(k))
        return ds

    def replica(self, functional: Iterable[URIRef] = ()) -> Replica:
        """A replica that lived these deltas in time order: its merged view resolves functional
        properties and its history holds when each fact began and ended."""
        r = Replica(self.world, INSPECTOR, functional=functional)
        if self.base:  # loaded in bulk; the history then starts at the checkpoint
            graphs = {graph_iri(self.world, w): g for w, g in self.base.items() if g.seq > 0}
            r.load_snapshot(Snapshot(agent=INSPECTOR, vv={w: g.seq for w, g in self.base.items() if g.seq > 0},
                                     graphs={i: tuple(map(self.decoder.triple, g.triples)) for i, g in graphs.items()},
                                     times={i: tuple(g.triples.values()) for i, g in graphs.items()}))
        for d in sorted((d for ds in self.deltas.values() for d in ds), key=lambda d: (d.time_ns, d.agent, d.seq)):
            r.offer(self.decoder.to_delta(d))  # a writer's deltas keep seq order: its time_ns grows
        return r


def state_at(rec: Recording, t: int) -> State:
    """What a replica that received exactly the recorded deltas had applied at receive time ``t``."""
    limits = {}
    for writer, items in rec.deltas.items():
        limits[writer] = [d for log_time, d in items if log_time <= t]
    return _build(rec, t, limits, None)


def state_at_vv(rec: Recording, vv: Mapping[str, int]) -> State:
    """Each writer's graph at the seq ``vv`` gives it (a digest's version vector)."""
    limits = {w: [d for _, d in rec.deltas.get(w, ()) if d.seq <= seq] for w, seq in vv.items()}
    return _build(rec, -1, limits, vv)


def _build(rec: Recording, t: int, offered: dict[str, list[WireDelta]], vv: Mapping[str, int] | None) -> State:
    return build_from(rec.world, t, None, offered, rec.decoder, vv, rec.hash_memo)


def build_from(world: str, t: int, base: dict[str, WriterGraph] | None, offered: dict[str, list[WireDelta]],
               decoder: WireDecoder, vv: Mapping[str, int] | None = None,
               hash_memo: dict[Key, int] | None = None) -> State:
    """Each writer's graph from ``base`` (a checkpoint's, else empty) and the deltas offered
    after it, applied as a replica applies them."""
    writers, applied = {}, {}
    for writer in sorted(set(offered) | set(base or {})):
        deltas = offered.get(writer, [])
        b = (base or {}).get(writer)
        g = writers[writer] = WriterGraph(b.seq, dict(b.triples)) if b is not None else WriterGraph()
        by_seq: dict[int, WireDelta] = {}
        for d in deltas:
            by_seq.setdefault(d.seq, d)  # a replica keeps the first of a seq and drops the rest
        chain = applied[writer] = []
        while g.seq + 1 in by_seq:
            d = by_seq[g.seq + 1]
            _apply(g, d)
            chain.append(d)
        g.held = sum(1 for seq in by_seq if seq > g.seq)
        if vv is not None and g.seq < vv.get(writer, 0):
            raise MissingDeltas(writer, g.seq, vv[writer])
    return State(world, t, writers, applied, decoder, hash_memo if hash_memo is not None else {}, base)


def _apply(g: WriterGraph, d: WireDelta) -> None:
    """Replica._apply's bookkeeping, without the merged view (built only when asked)."""
    triples = g.triples
    for k in d.remove:
        triples.pop(k, None)
    for k in d.add:
        triples[k] = d.time_ns
    g.seq = d.seq
