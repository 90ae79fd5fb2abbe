"""The merged view as it was when a query was asked, read from another thread while the loop
goes on changing it.

:meth:`MergedView.as_of` opens a view in O(1) on the loop thread; from then on, the first time
the loop changes a triple it notes, for every open view, whether the triple was there before
(under the view's lock, which the loop holds only while it changes the store). A read of the
view, from any thread, takes the same lock for one lookup, copies what matches, and corrects it
with those notes: the triples the loop added since are dropped, the ones it removed are put back.
So a predicate answered on a job thread sees exactly the graph of the moment it was asked (no
copy of the graph is made), deltas keep applying meanwhile, and each read checks the query's
budget: a cancelled or spent query stops at its next read. Close the view when done.

>>> from rdflib import URIRef
>>> from pmk_net.knowledge.merged import MergedView
>>> m, x, p = MergedView(), URIRef("http://x/s"), URIRef("http://x/p")
>>> a, b = (x, p, URIRef("http://x/a")), (x, p, URIRef("http://x/b"))
>>> m.add("w", a, 1)
>>> view = m.as_of()
>>> m.remove("w", a, 2); m.add("w", b, 2)
>>> sorted(o[-1] for o in view.graph.objects(x, p)), sorted(o[-1] for o in m.graph.objects(x, p))
(['a'], ['b'])
>>> len(view.graph), view.close(), len(m.views)
(1, None, 0)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Iterator

from rdflib import Graph
from rdflib.store import Store

from pmk_net.errors import BadArguments

if TYPE_CHECKING:
    from pmk_net.knowledge.budget import Budget
    from pmk_net.knowledge.merged import MergedView

__all__ = ["AsOf"]


def _matches(t: tuple, pattern: tuple) -> bool:
    s, p, o = pattern
    return (s is None or t[0] == s) and (p is None or t[1] == p) and (o is None or t[2] == o)


class AsOf(Store):
    """A read-only rdflib store: ``merged``'s graph as it was when the view was opened."""

    def __init__(self, merged: "MergedView", budget: "Budget | None" = None) -> None:
        super().__init__()
        self._merged, self._live, self._lock = merged, merged.graph.store, merged.lock
        self.budget = budget
        #: triple the loop changed since the view opened -> whether it was in the graph then
        self.was: dict[tuple, bool] = {}
        # the same triples by subject, predicate and object: a read looks at those it may match
        self._by: tuple[dict, dict, dict] = ({}, {}, {})
        self.graph = Graph(store=self)

    def noted(self, triple: tuple) -> None:
        """On the loop, under the lock, before ``triple`` enters or leaves the live store."""
        if triple not in self.was:
            self.was[triple] = self._has(triple)
            for index, term in zip(self._by, triple):
                index.setdefault(term, []).append(triple)

    def _touched(self, pattern: tuple) -> list | None:
        """The noted triples that may match ``pattern`` (None: all of them)."""
        for index, term in zip(self._by, pattern):
            if term is not None:
                return index.get(term, [])
        return None

    def _has(self, t: tuple) -> bool:
        for _ in self._live.triples(t, None):
            return True
        return False

    def triples(self, pattern: Any, context: Any = None) -> Iterator[tuple[tuple, Iterator]]:
        if self.budget is not None:
            self.budget.check()
        with self._lock:
            found = [t for t, _ in self._live.triples(pattern, None)]
            if self.was:
                touched = self._touched(pattern)
                near = self.was if touched is None else {t: self.was[t] for t in touched if _matches(t, pattern)}
                if near:  # a triple found that the loop changed is one of these
                    found = [t for t in found if t not in near]
                    found += [t for t, present in near.items() if present and _matches(t, pattern)]
        for t in found:
            yield t, iter(())

    def __len__(self, context: Any = None) -> int:
        with self._lock:
            return len(self._live) + sum(int(present) - int(self._has(t)) for t, present in self.was.items())

    def add(self, triple: Any, context: Any, quoted: bool = False) -> None:
        raise BadArguments("the merged view as of a query is read-only")

    def remove(self, triple: Any, context: Any = None) -> None:
        raise BadArguments("the merged view as of a query is read-only")

    def close(self) -> None:
        """Stop noting changes for this view (from any thread; twice is harmless)."""
        with self._lock:
            views = self._merged.views
            if self in views:
                views.remove(self)
            self.was, self._by = {}, ({}, {}, {})
