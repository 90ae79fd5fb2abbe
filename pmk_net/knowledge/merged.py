"""The merged view of a replica: the union of every writer's graph, where for a functional
property the most recent assertion wins and a tie goes to the writer whose name sorts first
(PROTOCOL.md §4)."""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Iterable

from rdflib import Graph, URIRef

from pmk_net.knowledge.history import FactHistory
from pmk_net.knowledge.idstore import IdStore
from pmk_net.wire.codec import Term, Triple, intern_iri

if TYPE_CHECKING:
    from pmk_net.knowledge.asof import AsOf
    from pmk_net.knowledge.budget import Budget

__all__ = ["MergedView"]


class MergedView:
    """Kept up to date one triple at a time; ``graph`` is the rdflib graph queries read."""

    def __init__(self, functional: Iterable[URIRef] = (), history: FactHistory | None = None) -> None:
        # the decoder's own IRI objects: a set lookup then hits by identity, not URIRef.__eq__
        self.functional = frozenset(intern_iri(str(p)) for p in functional)
        self.graph = Graph(store=IdStore())
        # the store's own add/remove: the triples are checked terms already, and Graph.add's
        # per-call checks cost as much as the store's work
        self._store_add = self.graph.store.add
        self._store_remove = self.graph.store.remove
        self.history = history if history is not None else FactHistory()
        self._count: dict[Triple, int] = {}
        # (s, p) of a functional p -> {(writer, o): time_ns}
        self._candidates: dict[tuple[URIRef, URIRef], dict[tuple[str, Term], int]] = {}
        self._winner: dict[tuple[URIRef, URIRef], Term] = {}
        self._dirty: set[tuple[URIRef, URIRef]] = set()
        #: when not None, every triple that enters (+1) or leaves (-1) the merged graph, in
        #: order, for a copy of the view kept elsewhere (the agent's query process)
        self.changes: list[tuple[int, Triple]] | None = None
        #: the views open on the graph as it was (:meth:`as_of`); while there is one, a change
        #: of the store is made under ``lock`` and noted in each
        self.views: list["AsOf"] = []
        self.lock = threading.Lock()

    def as_of(self, budget: "Budget | None" = None) -> "AsOf":
        """The graph as it is now, readable from another thread while this view moves on
        (:mod:`pmk_net.knowledge.asof`); open it on the thread that changes the view, close it
        when done. Each read checks ``budget``."""
        from pmk_net.knowledge.asof import AsOf

        view = AsOf(self, budget)
        with self.lock:
            self.views.append(view)
        return view

    def apply(self, writer: str, remove: Iterable[Triple], add: Iterable[tuple[Triple, int]], time_ns: int) -> None:
        """Apply one writer's change: removals first, then additions (with their times); a
        functional property is resolved once per change, so a replaced value never flickers."""
        for triple in remove:
            self.remove(writer, triple, time_ns, flush=False)
        # ``add`` inlined: a snapshot of 100k triples comes through here in one call
        functional, candidates, dirty, count, show = (self.functional, self._candidates, self._dirty,
                                                      self._count, self._show)
        for triple, t in add:
            s, p, o = triple
            if p in functional:
                key = (s, p)
                cands = candidates.get(key)
                if cands is None:
                    candidates[key] = {(writer, o): t}
                else:
                    cands[(writer, o)] = t
                dirty.add(key)
                continue
            n = count.get(triple, 0)
            count[triple] = n + 1
            if n == 0:
                show(triple, t)
        self.flush(time_ns)

    def flush(self, time_ns: int) -> None:
        dirty, self._dirty = self._dirty, set()
        for s, p in dirty:
            self._resolve(s, p, time_ns)

    def add(self, writer: str, triple: Triple, time_ns: int, flush: bool = True) -> None:
        s, p, o = triple
        if p in self.functional:
            self._candidates.setdefault((s, p), {})[(writer, o)] = time_ns
            self._touch((s, p), time_ns, flush)
            return
        n = self._count.get(triple, 0)
        self._count[triple] = n + 1
        if n == 0:
            self._show(triple, time_ns)

    def remove(self, writer: str, triple: Triple, time_ns: int, flush: bool = True) -> None:
        s, p, o = triple
        if p in self.functional:
            cands = self._candidates.get((s, p))
            if cands is not None and cands.pop((writer, o), None) is not None:
                if not cands:
                    del self._candidates[(s, p)]
                self._touch((s, p), time_ns, flush)
            return
        n = self._count.get(triple, 0)
        if n <= 1:
            if n == 1:
                del self._count[triple]
                self._hide(triple, time_ns)
        else:
            self._count[triple] = n - 1

    def _touch(self, key: tuple[URIRef, URIRef], time_ns: int, flush: bool) -> None:
        """A functional (s, p) has other candidates: resolve it now or with the change."""
        self._dirty.add(key)
        if flush:
            self.flush(time_ns)

    def _show(self, triple: Triple, time_ns: int) -> None:
        """A triple enters the merged graph: its history begins with it."""
        if self.views:
            with self.lock:
                for v in self.views:
                    v.noted(triple)
                self._store_add(triple, self.graph)
        else:
            self._store_add(triple, self.graph)
        self.history.began(triple, time_ns)
        if self.changes is not None:
            self.changes.append((1, triple))

    def _hide(self, triple: Triple, time_ns: int) -> None:
        if self.views:
            with self.lock:
                for v in self.views:
                    v.noted(triple)
                self._store_remove(triple, self.graph)
        else:
            self._store_remove(triple, self.graph)
        self.history.ended(triple, time_ns)
        if self.changes is not None:
            self.changes.append((-1, triple))

    def _resolve(self, s: URIRef, p: URIRef, time_ns: int) -> None:
        cands = self._candidates.get((s, p))
        old = self._winner.get((s, p))
        new = None
        if cands:
            if len(cands) == 1:
                (_, new), = cands
            else:
                # most recent first; then writer name ascending; then the term, for determinism
                (_, new), _ = min(cands.items(), key=lambda kv: (-kv[1], kv[0][0], str(kv[0][1])))
        if new == old:
            return
        if old is not None:
            self._hide((s, p, old), time_ns)
            del self._winner[(s, p)]
        if new is not None:
            self._show((s, p, new), time_ns)
            self._winner[(s, p)] = new

    def triples(self) -> list[Triple]:
        """Every triple of the merged graph, copied (C-level list copies: ~1 ms for 100k)."""
        out = list(self._count)
        out += [(s, p, o) for (s, p), o in self._winner.items()]
        return out

    def __len__(self) -> int:
        return len(self.graph)
