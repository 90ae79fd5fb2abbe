"""One agent's local PMK replica: one graph per writer, applied in seq order (PROTOCOL.md §4, §6).

>>> from rdflib import URIRef
>>> r = Replica("lab", "yumi")
>>> d = r.commit(add=[(URIRef("http://x/glass"), URIRef("http://x/on"), URIRef("http://x/table"))])
>>> (d.seq, r.vv(), len(r.merged.graph))
(1, {'yumi': 1}, 1)
>>> other = Replica("lab", "tiago")
>>> other.offer(d).status
'applied'
>>> other.hashes() == r.hashes()
True
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Literal as Lit

from rdflib import Dataset, Graph, URIRef

from pmk_net.errors import ProtocolError, WrongWriter
from pmk_net.knowledge.history import FactHistory
from pmk_net.knowledge.merged import MergedView
from pmk_net.knowledge.packed import PackedMap
from pmk_net.knowledge.terms import BITS, MASK, Copied, canonical_key, key_hash
from pmk_net.vocab import agent_of_graph, check_name, graph_iri
from pmk_net.wire.codec import MOD, Triple, hex256, triple_hash
from pmk_net.wire.messages import Delta, Digest, KeyedDelta, KeyedSnapshot, Snapshot, Source

__all__ = ["Replica", "Offer", "Impersonation", "WriterState", "MAX_AHEAD"]

_sha256 = hashlib.sha256
_TWO = 2 * BITS
#: kind of a literal key -> what follows its lexical form in its §6 form: the decoder checks
#: these lexical forms against xsd's (digits, signs, a point, an exponent, INF, NaN, true,
#: false), so the form is the lexical quoted as it is (tests/property/test_keyed_snapshot.py)
_TYPED_SUFFIX = {kind: canonical_key(kind)[1:] for kind in ("\x02", "\x03", "\x04")}

#: a delta this far beyond a writer's applied seq is rejected: no gap that large is fetched
MAX_AHEAD = 1_000_000


class Impersonation(WrongWriter):
    """A delta for this replica's own writer that this replica did not write."""


@dataclass
class WriterState:
    seq: int = 0
    #: packed term ids of a triple (knowledge/terms.py) -> time_ns asserted, in packed columns
    #: (knowledge/packed.py, 20 B a triple); the writer graph holds its triples' terms in the
    #: replica's term table
    triples: PackedMap = field(default_factory=PackedMap)
    hash: int = 0
    held: dict[int, Delta] = field(default_factory=dict)
    #: seq -> the delta, or its wire encoding when the caller had it (one untracked bytes object
    #: instead of ~25 heap blocks, 13 of them GC-tracked: the log is most of a capped heap)
    log: dict[int, Delta | bytes] = field(default_factory=dict)
    #: the lowest seq the log can serve (after a snapshot, older deltas are not known here)
    log_from: int = 1


@dataclass(frozen=True)
class Offer:
    status: Lit["applied", "duplicate", "held"]
    applied: tuple[Delta, ...] = ()
    gap: tuple[int, int] | None = None  # inclusive seq range of writer still missing


class Replica:
    """Not thread-safe by design: one loop thread owns it (STYLE.md)."""

    def __init__(self, world: str, agent: str, *, functional: Iterable[URIRef] = (),
                 max_log: int = 1_000_000, history: FactHistory | None = None) -> None:
        self.world = check_name("world", world)
        self.agent = check_name("agent", agent)
        self.writers: dict[str, WriterState] = {}
        self.merged = MergedView(functional, history)
        self.terms = self.merged.terms
        self.max_log = max_log
        self.observers: list[Callable[[Delta], None]] = []
        self._last_time = 0
        self._graphs: dict[str, str] = {}  # writer -> its graph IRI (checked once per writer)

    # --- state ---------------------------------------------------------------------------
    @property
    def history(self) -> FactHistory:
        return self.merged.history

    def state(self, writer: str) -> WriterState:
        ws = self.writers.get(writer)
        if ws is None:
            ws = self.writers[writer] = WriterState()
            self.merged.graphs[writer] = ws.triples  # one map: the merged view reads candidates there
        return ws

    def seq(self, writer: str) -> int:
        ws = self.writers.get(writer)
        return ws.seq if ws else 0

    def vv(self) -> dict[str, int]:
        return {w: s.seq for w, s in sorted(self.writers.items()) if s.seq > 0}

    def hashes(self) -> dict[str, str]:
        return {w: hex256(s.hash) for w, s in sorted(self.writers.items()) if s.seq > 0}

    def triples(self, writer: str) -> frozenset[Triple]:
        ws = self.writers.get(writer)
        return frozenset(map(self.terms.triple, ws.triples)) if ws else frozenset()

    def gaps(self) -> dict[str, tuple[int, int]]:
        """Per writer with held deltas: the inclusive seq range still missing before them."""
        return {w: (s.seq + 1, min(s.held) - 1) for w, s in self.writers.items() if s.held}

    def digest(self, ontology: str, time_ns: int | None = None) -> Digest:
        return Digest(agent=self.agent, time_ns=time_ns or time.time_ns(), ontology=ontology,
                      vv=self.vv(), hashes=self.hashes())

    # --- writing -------------------------------------------------------------------------
    def graph(self, writer: str) -> str:
        g = self._graphs.get(writer)
        if g is None:
            g = graph_iri(self.world, writer)
            if len(self._graphs) < 10_000:
                self._graphs[writer] = g
        return g

    def commit(self, add: Iterable[Triple] = (), remove: Iterable[Triple] = (),
               source: Source | None = None, time_ns: int | None = None) -> Delta:
        """Make, apply and log this agent's next delta; the caller publishes it."""
        return self.commit_draft(self.draft(add, remove, source, time_ns))

    def draft(self, add: Iterable[Triple] = (), remove: Iterable[Triple] = (), source: Source | None = None,
              time_ns: int | None = None, after: tuple[int, int] = (0, 0)) -> Delta:
        """This agent's next delta, made but not applied: it only reads the replica, so a sender
        may draft (and publish) on its own thread; ``after`` is the (seq, time_ns) of a draft
        sent but not committed yet, which this one follows."""
        now = max(time_ns if time_ns is not None else time.time_ns(), self._last_time + 1, after[1] + 1)
        return Delta(agent=self.agent, seq=max(self.seq(self.agent), after[0]) + 1, time_ns=now,
                     graph=self.graph(self.agent), add=tuple(add), remove=tuple(remove), source=source)

    def commit_draft(self, delta: Delta) -> Delta:
        """Apply and log a :meth:`draft`, which must be this agent's next delta."""
        ws = self.state(self.agent)
        if delta.agent != self.agent or delta.seq != ws.seq + 1 or delta.time_ns <= self._last_time:
            raise ProtocolError(f"a draft of {delta.agent} at seq {delta.seq}, time {delta.time_ns} is not "
                                f"{self.agent}'s next (seq {ws.seq + 1}, after time {self._last_time})")
        self._last_time = delta.time_ns
        self._apply(ws, delta)
        return delta

    def check(self, delta: Delta) -> None:
        """Raise :class:`WrongWriter` unless ``delta`` writes its own writer's graph."""
        expected = self.graph(delta.agent)
        if delta.graph != expected:
            raise WrongWriter(f"delta of {delta.agent} writes graph {delta.graph} (expected {expected})")

    def offer(self, delta: Delta | KeyedDelta, raw: bytes | None = None) -> Offer:
        """Apply ``delta`` if it is the writer's next, hold it if early, drop it if seen;
        ``raw``, the bytes it was decoded from, is what the log keeps. A :class:`KeyedDelta`
        (decoded to term keys: the agent's receive path) is applied from its keys."""
        self.check(delta)
        if delta.agent == self.agent:  # (no state made for it: a refused delta changes nothing)
            log = self.writers[self.agent].log if self.agent in self.writers else {}
            mine = delta.to_delta() if type(delta) is KeyedDelta else delta
            if delta.seq in log and _as_delta(log[delta.seq]) == mine:
                return Offer("duplicate")
            raise Impersonation(f"a delta of {self.agent} (seq {delta.seq}) that {self.agent} did not write")
        ws = self.state(delta.agent)
        if delta.seq <= ws.seq or delta.seq in ws.held:
            return Offer("duplicate", gap=self._gap(ws))
        if delta.seq > ws.seq + MAX_AHEAD:
            raise ProtocolError(f"seq {delta.seq} of {delta.agent} is far beyond its applied seq {ws.seq} "
                                f"(more than {MAX_AHEAD} ahead)")
        if delta.seq != ws.seq + 1:
            ws.held[delta.seq] = delta
            return Offer("held", gap=self._gap(ws))
        applied = [delta]
        self._apply(ws, delta, raw)
        applied += self._drain(ws)
        return Offer("applied", tuple(applied), self._gap(ws))

    def _drain(self, ws: WriterState) -> list[Delta]:
        out = []
        for seq in [s for s in ws.held if s <= ws.seq]:
            del ws.held[seq]
        while ws.seq + 1 in ws.held:
            d = ws.held.pop(ws.seq + 1)
            self._apply(ws, d)
            out.append(d)
        return out

    @staticmethod
    def _gap(ws: WriterState) -> tuple[int, int] | None:
        return (ws.seq + 1, min(ws.held) - 1) if ws.held else None

    def logged_as(self, seq: int, raw: bytes) -> None:
        """Keep this agent's own delta ``seq`` in the log as ``raw``, its published encoding."""
        ws = self.state(self.agent)
        if seq in ws.log:
            ws.log[seq] = raw

    def _apply(self, ws: WriterState, delta: Delta | KeyedDelta, raw: bytes | None = None) -> None:
        removed: list[int] = []
        added: list[tuple[int, int]] = []
        triples, h, terms, now = ws.triples, ws.hash, self.terms, delta.time_ns
        functional = self.merged.functional_ids
        if type(delta) is KeyedDelta:  # the receive path: from term keys, no rdflib term
            h = self._changes_of_keys(triples, delta, removed, added, h)
            raw = raw if raw is not None else delta.payload or None
        else:
            find = terms.find_triple
            for t in delta.remove:
                k = find(t)
                if k is not None and triples.pop(k, None) is not None:
                    h -= triple_hash(t)
                    removed.append(k)
            put = triples.put
            for t in delta.add:
                k = find(t)
                had = put(k, now) if k is not None else None
                if had is None:  # new to the graph (and its terms new to the table when k is None)
                    k = terms.retain_triple(k) if k is not None else terms.acquire_triple(t)
                    triples[k] = now
                    h += triple_hash(t)
                    added.append((k, now))
                elif (k >> BITS) & MASK in functional and had != now:
                    # re-asserted: its time moves on, which decides functional properties
                    added.append((k, now))
        ws.hash = h % MOD
        ws.seq = delta.seq
        ws.log[delta.seq] = delta if raw is None else raw
        if len(ws.log) > self.max_log:
            # deltas enter the log in seq order, so the first key is the oldest (min() scanned
            # all 10,000 of LOG_KEEP on every delta: 0.11 ms of a 1000-delta/s load's each)
            oldest = next(iter(ws.log))
            del ws.log[oldest]
            ws.log_from = oldest + 1
        self.merged.apply(delta.agent, removed, added, delta.time_ns, held=True)
        for k in removed:  # after the merged view has read them
            terms.release_triple(k)
        for observer in self.observers:
            observer(delta)

    def _changes_of_keys(self, triples: dict[int, int], delta: KeyedDelta, removed: list[int],
                         added: list[tuple[int, int]], h: int) -> int:
        """:meth:`_apply`'s changes of a writer graph from a keyed delta (the same rules), the §6
        hash from the keys; returns the hash moved on."""
        ids, acquire, now, functional = self.terms.ids, self.terms.acquire_key, delta.time_ns, self.merged.functional_ids
        for s, p, o in delta.remove_keys:
            i, j, n = ids.get(s), ids.get(p), ids.get(o)
            if i is not None and j is not None and n is not None:
                k = (i << _TWO) | (j << BITS) | n
                if triples.pop(k, None) is not None:
                    h -= key_hash(s, p, o)
                    removed.append(k)
        put = triples.put
        for s, p, o in delta.add_keys:
            i, j, n = ids.get(s), ids.get(p), ids.get(o)
            known = i is not None and j is not None and n is not None
            had = put((i << _TWO) | (j << BITS) | n, now) if known else None
            if had is None:
                k = (acquire(s) << _TWO) | (acquire(p) << BITS) | acquire(o)
                if not known:  # terms new to the table: a triple new to the graph
                    triples[k] = now
                h += key_hash(s, p, o)
                added.append((k, now))
            elif j in functional and had != now:
                added.append(((i << _TWO) | (j << BITS) | n, now))  # re-asserted: its time moves on
        return h

    # --- log and snapshot -----------------------------------------------------------------
    def log(self, writer: str, start: int = 1, end: int | None = None) -> list[Delta]:
        """This replica's copies of ``writer``'s deltas with start <= seq <= end, in order."""
        ws = self.writers.get(writer)
        if ws is None:
            return []
        end = ws.seq if end is None else min(end, ws.seq)
        return [_as_delta(ws.log[s]) for s in range(max(start, 1), end + 1) if s in ws.log]

    def snapshot(self) -> Snapshot:
        return self.snapshot_later()()

    def snapshot_later(self) -> Callable[[], Snapshot]:
        """A consistent copy of every writer's graph now (C-level copies of its columns); the :class:`Snapshot` is built when the returned function is called, on
        any thread, while this replica moves on."""
        copies = [(graph_iri(self.world, w), ws.triples.copy()) for w, ws in sorted(self.writers.items())
                  if ws.seq > 0]
        agent, vv, keys = self.agent, self.vv(), list(self.terms.keys)

        def build() -> Snapshot:
            graphs = {g: tuple(Copied(list(triples), keys)) for g, triples in copies}
            times = {g: tuple(triples.values()) for g, triples in copies}
            return Snapshot(agent=agent, vv=vv, graphs=graphs, times=times)

        return build

    def load_snapshot(self, snap: Snapshot | KeyedSnapshot) -> list[Delta]:
        """Take every writer's graph that the snapshot has newer than this replica; return the
        held deltas that could be applied after it. A snapshot never rolls a writer back.
        A :class:`KeyedSnapshot` (decoded to term keys) loads in bulk, no rdflib term made."""
        replace = self._replace_keys if isinstance(snap, KeyedSnapshot) else self._replace
        applied: list[Delta] = []
        for g, triples in snap.graphs.items():
            writer = agent_of_graph(self.world, g)
            if writer is None:
                raise WrongWriter(f"snapshot graph {g} is not an agent graph of world {self.world}")
            if writer not in snap.vv:
                raise ProtocolError(f"snapshot has graph {g} but no seq for {writer} in its vv")
        for writer, seq in snap.vv.items():
            ws = self.state(writer)
            if seq <= ws.seq:
                continue
            g = graph_iri(self.world, writer)
            new_triples = snap.graphs.get(g, ())
            new_times = snap.times.get(g) or (0,) * len(new_triples)
            replace(writer, ws, zip(new_triples, new_times), len(new_triples))
            ws.seq = seq
            ws.log_from = seq + 1
            if writer == self.agent:
                self._last_time = max([self._last_time, *new_times])
            applied += self._drain(ws)
        return applied

    def _replace(self, writer: str, ws: WriterState, target: Iterable[tuple[Triple, int]], size: int = 0) -> None:
        """``writer``'s graph becomes ``target`` (triple, time) — interned as it comes, no dict of
        rdflib triples built (their hashes run in Python); a triple given twice keeps its last time."""
        acquire, release = self.terms.acquire_triple, self.terms.release_triple
        new: dict[int, int] = {}
        h = now = 0
        for t, ti in target:
            k = acquire(t)
            if k in new:
                release(k)  # held once already
            else:
                h += triple_hash(t)
            new[k] = ti
            if ti > now:
                now = ti
        self._install(writer, ws, new, h, now)

    def _replace_keys(self, writer: str, ws: WriterState, target: Iterable[tuple[tuple[str, str, str], int]],
                      size: int = 0) -> None:
        """:meth:`_replace` from term keys (``size`` of them, if known): each key interned once per
        load (a dict hit for the terms seen before; a new one appended in place while the table
        has no free ids and room for ``size`` more), the §6 hash of a triple from its keys' §6
        forms (bit-identical to ``triple_hash`` of its terms), no rdflib term made."""
        terms = self.terms
        ids, acquire_key, refs, keys = terms.ids, terms.acquire_key, terms.refs, terms.keys
        append = terms.room(3 * size)  # new ids are len(keys), len(keys) + 1, ...
        form: dict[str, str] = {}  # key -> its §6 form, for the IRIs (they repeat)
        sha, frm, from_bytes, typed = _sha256, form.get, int.from_bytes, _TYPED_SUFFIX
        new: dict[int, int] = {}
        h = now = 0
        last_s, i, cs = None, 0, ""
        for (s, p, o), ti in target:
            if s == last_s:  # a snapshot lists a subject's triples together
                refs[i] += 1
            else:
                i = ids.get(s)
                if i is None:
                    i = acquire_key(s)
                else:
                    refs[i] += 1
                cs = frm(s)
                if cs is None:
                    cs = form[s] = canonical_key(s)
                last_s = s
            j = ids.get(p)
            if j is None:
                j = acquire_key(p)
            else:
                refs[j] += 1
            n = ids.get(o)
            if n is None:
                if append:
                    n = ids[o] = len(keys)
                    keys.append(o)
                    refs.append(1)
                else:
                    n = acquire_key(o)
            else:
                refs[n] += 1
            k = (i << _TWO) | (j << BITS) | n
            if k in new:
                refs[i] -= 1; refs[j] -= 1; refs[n] -= 1  # held once already (never the last)
            else:
                cp = frm(p)
                if cp is None:
                    cp = form[p] = canonical_key(p)
                kind = o[:1]
                if kind > "\x06":  # an IRI object repeats; a literal rarely
                    co = frm(o)
                    if co is None:
                        co = form[o] = canonical_key(o)
                else:
                    suffix = typed.get(kind)  # a number's or boolean's lexical form has nothing to escape
                    co = '"' + o[1:] + suffix if suffix is not None else canonical_key(o)
                h += from_bytes(sha(f"{cs} {cp} {co} .".encode()).digest(), "big")
            new[k] = ti
            if ti > now:
                now = ti
        self._install(writer, ws, new, h, now)

    def _install(self, writer: str, ws: WriterState, new: dict[int, int], h: int, now: int) -> None:
        """``writer``'s graph becomes ``new`` (packed ids, each held once, -> time), hash ``h``."""
        release, functional = self.terms.release_triple, self.merged.functional_ids
        old, packed = ws.triples, PackedMap(new)
        if not old:  # nothing of this writer's in the merged view: it takes the graph in bulk
            ws.triples = packed
            ws.hash = h % MOD
            self.merged.load(writer, new, now, packed)
            return
        removed = [k for k in old if k not in new]
        added = [(k, ti) for k, ti in new.items()
                 if k not in old or ((k >> BITS) & MASK in functional and old[k] != ti)]
        ws.triples = self.merged.graphs[writer] = packed
        ws.hash = h % MOD
        self.merged.apply(writer, removed, added, now, held=True)
        for k in old:
            release(k)

    # --- views ------------------------------------------------------------------------------
    def dataset(self) -> Dataset:
        """The replica as an rdflib Dataset, one named graph per writer (for export and
        GRAPH-aware SPARQL). Built on demand: the merged view is what queries read."""
        ds = Dataset()
        for writer, ws in sorted(self.writers.items()):
            g = ds.graph(URIRef(graph_iri(self.world, writer)))
            for t in map(self.terms.triple, ws.triples):
                g.add(t)
        return ds

    def graph_of(self, writer: str) -> Graph:
        g = Graph()
        for t in self.triples(writer):
            g.add(t)
        return g


def _as_delta(entry: Delta | KeyedDelta | bytes) -> Delta:
    if isinstance(entry, bytes):
        return Delta.from_msgpack(entry)
    return entry.to_delta() if type(entry) is KeyedDelta else entry
