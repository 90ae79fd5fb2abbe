"""The merged view of a replica: the union of every writer's graph, where for a functional
property the most recent assertion wins and a tie goes to the writer whose name sorts first
(PROTOCOL.md §4)."""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any, Iterable

from rdflib import Graph, URIRef

from pmk_net.knowledge.history import FactHistory
from pmk_net.knowledge.idstore import IdStore
from pmk_net.knowledge.terms import BITS, MASK, Copied, TermTable
from pmk_net.wire.codec import Triple, intern_iri

if TYPE_CHECKING:
    from pmk_net.knowledge.asof import AsOf
    from pmk_net.knowledge.budget import Budget

__all__ = ["MergedView"]

_TWO = 2 * BITS


class MergedView:
    """Kept up to date one triple at a time, in packed term ids (:mod:`.terms`); ``graph`` is
    the rdflib graph queries read, over an :class:`IdStore` of the same ids. :meth:`apply`
    takes packed triples whose terms the caller holds (a replica's writer graphs hold them);
    :meth:`add` and :meth:`remove` take rdflib triples and hold their terms themselves."""

    def __init__(self, functional: Iterable[URIRef] = (), history: FactHistory | None = None) -> None:
        # the decoder's own IRI objects: a set lookup then hits by identity, not URIRef.__eq__
        self.functional = frozenset(intern_iri(str(p)) for p in functional)
        self.terms = TermTable()
        self.store = IdStore(terms=self.terms)
        self.graph = Graph(store=self.store)
        #: the functional predicates' ids, held for the view's life
        self.functional_ids = frozenset(self.terms.acquire(p) for p in self.functional)
        self.history = history if history is not None else FactHistory()
        self.history.attach(self.terms, self.store)
        #: writer -> its graph (packed triple -> time asserted): a replica's writer graphs, the
        #: same maps. Who holds a triple is read from them: no count of a triple's holders, and
        #: no record of a functional property's candidate when one writer gives the only value
        #: (the merged graph shows it)
        self.graphs: dict[str, dict[int, int]] = {}
        #: (s << BITS | p) of a functional p with several candidates -> {(writer, o): time_ns}
        self._many: dict[int, dict[tuple[str, int], int]] = {}
        #: functional (s << BITS | p) changed since the last flush -> the packed triples given
        self._dirty: dict[int, list[int]] = {}
        self._release: list[int] = []  # packed triples that :meth:`remove` let go, at the next flush
        #: when not None, every triple that enters (+1) or leaves (-1) the merged graph, in
        #: order, as its terms' keys (:mod:`.terms`: no rdflib term made on the loop), for a
        #: copy of the view kept elsewhere (the agent's query process)
        self.changes: list[tuple[int, tuple[str, str, str]]] | None = None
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

    def apply(self, writer: str, remove: Iterable[int], add: Iterable[tuple[int, int]], time_ns: int,
              held: bool = False) -> None:
        """Apply one writer's change, in packed triples: removals first, then additions (with
        their times); a functional property is resolved once per change, so a replaced value
        never flickers. ``graphs[writer]`` is made to hold the change, unless ``held`` (a
        replica's writer graph, the same map, holds it already)."""
        if not held:
            g = self.graphs.get(writer)
            if g is None:
                g = self.graphs[writer] = {}
            for k in remove:
                g.pop(k, None)
            for k, t in add:
                g[k] = t
        for k in remove:
            self._remove(writer, k, time_ns)
        add_one = self._add
        for k, t in add:
            add_one(writer, k, t)
        self.flush(time_ns)

    def load(self, writer: str, new: dict[int, int], time_ns: int, graph: Any = None) -> None:
        """:meth:`apply` of a writer that holds nothing in the view yet (a late joiner's
        snapshot), in bulk: ``new`` is its whole graph (packed triple -> time, terms held by the
                caller), kept as ``graphs[writer]`` (or ``graph``, the same triples in another map). The
        same view as adding them one by one — candidates, store, history and the notes for open
        views and the query process — without a call per triple."""
        self.graphs[writer] = new if graph is None else graph
        functional, dirty, has = self.functional_ids, self._dirty, self.store.has_packed
        fresh: list[int] = []  # enter the graph now, at their own time
        times: list[int] = []
        first: dict[int, int] = {}  # functional (s, p) -> the first of this writer's triples of it
        any_shown = len(self.store) > 0  # (a late joiner's view is often empty: no search then)
        for k, t in new.items():
            if (k >> BITS) & MASK in functional:
                sp = k >> BITS
                prev = first.get(sp)
                if prev is None:
                    first[sp] = k
                else:  # two values of this writer's: resolved one by one
                    d = dirty.get(sp)
                    if d is None:
                        dirty[sp] = [prev, k]
                    else:
                        d.append(k)
                continue
            if not any_shown or not has(k):  # no other holder
                fresh.append(k)
                times.append(t)
        shown, many, n_fresh = self.store.value, self._many, len(fresh)
        for sp, k in first.items():
            if sp in dirty:
                continue
            if sp in many or (any_shown and shown(sp >> BITS, sp & MASK) is not None):  # another candidate, or a value
                dirty[sp] = [k]
                continue
            fresh.append(k)  # the only candidate: it wins at once
        times += [time_ns] * (len(fresh) - n_fresh)
        self._show_many(fresh, times)
        self.flush(time_ns)

    def _show_many(self, ks: list[int], times: list[int]) -> None:
        """:meth:`_show` of triples none of which is in the graph, each at its time."""
        if not ks:
            return
        if self.views:
            triples = [self.terms.triple(k) for k in ks]
            with self.lock:
                for v in self.views:
                    for t in triples:
                        v.noted(t)
                self.store.add_packed(ks, times)
        else:
            self.store.add_packed(ks, times)  # their open intervals too (the history's are the store's)
        if self.changes is not None:
            keys, two = self.terms.keys, 2 * BITS
            self.changes += [(1, (keys[k >> two], keys[(k >> BITS) & MASK], keys[k & MASK])) for k in ks]

    def _add(self, writer: str, k: int, t: int) -> None:
        if (k >> BITS) & MASK in self.functional_ids:
            d = self._dirty.get(k >> BITS)
            if d is None:
                self._dirty[k >> BITS] = [k]
            else:
                d.append(k)
            return
        if not self.store.has_packed(k):  # else another holds it
            self._show(k, t)

    def flush(self, time_ns: int) -> None:
        if self._dirty:
            dirty, self._dirty = self._dirty, {}
            graphs = list(self.graphs.values())
            for sp, ks in dirty.items():
                self._resolve(sp, ks, graphs, time_ns)
        if self._release:
            release, self._release = self._release, []
            for k in release:
                self.terms.release_triple(k)

    def add(self, writer: str, triple: Triple, time_ns: int, flush: bool = True) -> None:
        """``writer`` asserts ``triple`` (once: a second add moves its time on)."""
        k = self.terms.acquire_triple(triple)
        g = self.graphs.get(writer)
        if g is None:
            g = self.graphs[writer] = {}
        if k in g:
            self.terms.release_triple(k)  # held once: its time moves on
        g[k] = time_ns
        self._add(writer, k, time_ns)
        if flush:
            self.flush(time_ns)

    def remove(self, writer: str, triple: Triple, time_ns: int, flush: bool = True) -> None:
        k = self.terms.find_triple(triple)
        if k is None:
            return
        g = self.graphs.get(writer)
        if g is None or g.pop(k, None) is None:
            return
        if self._remove(writer, k, time_ns):
            self._release.append(k)  # after the flush: a hidden winner's terms are read then
            if flush:
                self.flush(time_ns)

    def _remove(self, writer: str, k: int, time_ns: int) -> bool:
        """Take one writer's ``k`` away, which its graph held and holds no more (a functional
        (s, p) is marked for resolving); the triple leaves the graph if no writer holds it."""
        if (k >> BITS) & MASK in self.functional_ids:
            d = self._dirty.get(k >> BITS)
            if d is None:
                self._dirty[k >> BITS] = [k]
            else:
                d.append(k)
            return True
        for g in self.graphs.values():
            if k in g:
                return True
        self._hide(k, time_ns)  # if the store has it
        return True

    def _show(self, k: int, time_ns: int) -> None:
        """A triple enters the merged graph: its history begins with it (the store keeps when)."""
        if self.views:
            triple = self.terms.triple(k)
            with self.lock:
                for v in self.views:
                    v.noted(triple)
                self.store.add_new(k, time_ns)
        else:
            self.store.add_new(k, time_ns)  # (every caller found it not in the store)
        if self.changes is not None:
            keys = self.terms.keys
            self.changes.append((1, (keys[k >> _TWO], keys[(k >> BITS) & MASK], keys[k & MASK])))

    def _hide(self, k: int, time_ns: int) -> None:
        """A triple leaves the merged graph, if it is there: its interval closes."""
        if self.views:
            if not self.store.has_packed(k):
                return
            triple = self.terms.triple(k)
            with self.lock:
                for v in self.views:
                    v.noted(triple)
                start = self.store.remove_one(k)
        else:
            start = self.store.remove_one(k)
        if start is None:
            return
        self.history.close(k, start, time_ns)
        if self.changes is not None:
            keys = self.terms.keys
            self.changes.append((-1, (keys[k >> _TWO], keys[(k >> BITS) & MASK], keys[k & MASK])))

    def _resolve(self, sp: int, ks: list[int], graphs: list[dict[int, int]], time_ns: int) -> None:
        """Show the winner of a functional (s, p) after a change: its candidates are the
        triples of it that some writer graph holds among those just given (``ks``), the value
        shown and the candidates recorded when there were several."""
        old = self.store.value(sp >> BITS, sp & MASK)
        if old is not None:
            ks.append((sp << BITS) | old)
        many = self._many.pop(sp, None)
        if many is not None:
            ks += [(sp << BITS) | o for _, o in many]
        found: dict[int, int] = {}  # o -> the packed triple given (the writer graph's own int)
        holders: list[tuple[int, int]] = []  # (o, writer's index in graphs)
        for k in ks:
            o = k & MASK
            if o in found:
                continue
            found[o] = k
            for i, g in enumerate(graphs):
                if k in g:
                    holders.append((o, i))
        if not holders:
            new = None
        elif len(holders) == 1:
            new = holders[0][0]
        else:
            names = list(self.graphs)
            ids, keys = self.terms.ids, self.terms.keys  # each id's one int object
            c = {(names[i], ids[keys[o]]): graphs[i][found[o]] for o, i in holders}
            self._many[sp] = c
            # most recent first; then writer name ascending; then the term, for determinism
            text = self.terms.text
            (_, new), _ = min(c.items(), key=lambda kv: (-kv[1], kv[0][0], text(kv[0][1])))
        if new == old:
            return
        if old is not None:
            self._hide((sp << BITS) | old, time_ns)
        if new is not None:
            self._show(found[new], time_ns)

    def triples(self) -> Copied:
        """Every triple of the merged graph, copied (ids and keys now, C-level list copies; the
        rdflib terms made when read, on any thread)."""
        return self.terms.copied(self.store.spo.keys())

    def __len__(self) -> int:
        return len(self.graph)
