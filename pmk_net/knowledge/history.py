"""When each fact of the merged view began and stopped holding (for temporal reasoning).

>>> h = FactHistory()
>>> h.began(("s", "p", "o"), 10); h.ended(("s", "p", "o"), 20)
>>> h.intervals(("s", "p", "o"))
[(10, 20)]
>>> h.began(("s", "p", "o2"), 20); h.snapshot()
[(('s', 'p', 'o'), 10, 20), (('s', 'p', 'o2'), 20, None)]
>>> h.of("s", "p") == h.snapshot(), h.of("s", "q")
(True, [])
"""

from __future__ import annotations

from collections import deque
from typing import Any, Iterator

from pmk_net.knowledge.terms import BITS

__all__ = ["FactHistory", "Spans"]

_ATTACHED = ("an attached history's facts begin and end with its store's triples: the merged view adds them "
             "with their time and tells the history with close()")


class FactHistory:
    """Validity intervals ``(start_ns, end_ns | None)`` of facts; keeps the newest
    ``max_closed`` closed intervals (older ones are forgotten first).

    Standalone, a fact is any hashable. A merged view :meth:`attach`-es its term table and
    store: then facts are packed term ids inside, each closed interval holds its fact's terms
    in the table, the facts that hold now and their starts are the store's ``spo`` index (a
    :class:`~pmk_net.knowledge.packed.PackedMap` whose value is when the triple entered: no
    second copy of them), the view tells the history of a fact that stopped holding with
    :meth:`close`, and the readers' methods take and give rdflib triples as before."""

    def __init__(self, max_closed: int = 200_000) -> None:
        self._open: dict[Any, int] = {}
        self._closed: dict[Any, list[tuple[int, int]]] = {}
        self._order: deque[Any] = deque()
        self._max_closed = max_closed
        #: (subject, predicate) -> the facts with intervals: what a temporal question of one
        #: fact reads without scanning the whole history (attached: the closed ones only, by
        #: s << BITS | p)
        self._by_sp: dict[Any, dict[Any, None]] = {}
        self._terms: Any = None
        self._store: Any = None

    def attach(self, terms: Any, store: Any) -> None:
        """Keep facts as packed ids of ``terms`` (a :class:`~pmk_net.knowledge.terms.TermTable`)
        whose open ones are the triples of ``store`` (an :class:`~pmk_net.knowledge.idstore.IdStore`)."""
        if self._terms is not None and self._terms is not terms:
            raise ValueError("this fact history is another merged view's already (one history per replica)")
        if len(self) and self._terms is None:
            raise ValueError("a fact history is attached to a term table before its first fact")
        self._terms, self._store = terms, store
        self._open = store.spo  # the store's: its value is when the triple entered

    def _sp(self, fact: Any) -> Any:
        return fact >> BITS if self._terms is not None else (fact[0], fact[1])

    def began(self, fact: Any, time_ns: int) -> None:
        if self._terms is not None:
            raise TypeError(_ATTACHED)
        # two lookups keyed by the fact: a Literal's hash runs in Python (~1 µs), and this is
        # on the path of every triple that enters the merged view
        n = len(self._open)
        self._open.setdefault(fact, time_ns)
        if len(self._open) != n and self._terms is None:
            self._by_sp.setdefault((fact[0], fact[1]), {})[fact] = None

    def began_many(self, facts: list[Any], times: list[int]) -> None:
        """:meth:`began` of facts none of which holds now, each at its time (a bulk load)."""
        for fact, t in zip(facts, times):
            self.began(fact, t)

    def ended(self, fact: Any, time_ns: int) -> None:
        if self._terms is not None:
            raise TypeError(_ATTACHED)
        start = self._open.pop(fact, None)
        if start is not None:
            self.close(fact, start, time_ns)

    def close(self, fact: Any, start: int, time_ns: int) -> None:
        """A fact that held since ``start`` stopped holding at ``time_ns`` (attached: the merged
        view took it out of the store, and with it its open interval)."""
        span = (start, max(time_ns, start))
        terms = self._terms
        if terms is not None:  # a closed interval holds its fact's terms
            terms.retain_triple(fact)
            self._by_sp.setdefault(fact >> BITS, {})[fact] = None
        self._closed.setdefault(fact, []).append(span)
        self._order.append((fact, *span))
        while len(self._order) > self._max_closed:
            old = self._order.popleft()[0]
            spans = self._closed[old]
            spans.pop(0)
            if not spans:
                del self._closed[old]
                if terms is not None or old not in self._open:
                    key = self._sp(old)
                    facts = self._by_sp[key]
                    del facts[old]
                    if not facts:
                        del self._by_sp[key]
            if terms is not None:
                terms.release_triple(old)

    def _id(self, fact: Any) -> Any:
        """The key of a reader's fact inside (None: one this history cannot hold)."""
        return fact if self._terms is None else self._terms.find_triple(fact)

    def intervals(self, fact: Any) -> list[tuple[int, int | None]]:
        fact = self._id(fact)
        out: list[tuple[int, int | None]] = list(self._closed.get(fact, ()))
        if fact in self._open:
            out.append((self._open[fact], None))
        return out

    def since(self, fact: Any) -> int | None:
        """When a fact that holds now began to hold."""
        return self._open.get(self._id(fact))

    def all(self) -> Iterator[tuple[Any, int, int | None]]:
        """Every recorded interval: (fact, start_ns, end_ns or None while it holds)."""
        made = (lambda f: f) if self._terms is None else self._terms.triple
        for fact, spans in list(self._closed.items()):
            for start, end in spans:
                yield made(fact), start, end
        for fact, start in list(self._open.items()):
            yield made(fact), start, None

    def snapshot(self) -> Any:
        """:meth:`all` as one list, copied at C speed (a few ms at the 200,000-interval cap):
        a consistent view that another thread may read while this history moves on (attached:
        the ids and a copy of the table's keys; the rdflib triples are made when read)."""
        out: list[tuple[Any, int, int | None]] = list(self._order)
        if self._terms is None:
            return out + [(fact, start, None) for fact, start in self._open.items()]
        return Spans(out, self._terms.copied(()), self._open.copy())

    def of(self, subject: Any, predicate: Any) -> list[tuple[Any, int, int | None]]:
        """The intervals of the facts ``(subject, predicate, *)``, copied (as :meth:`snapshot`,
        but only those: no scan of the rest of the history)."""
        out: list[tuple[Any, int, int | None]] = []
        terms = self._terms
        if terms is None:
            for fact in self._by_sp.get((subject, predicate), ()):
                out += [(fact, a, b) for a, b in self._closed.get(fact, ())]
                if fact in self._open:
                    out.append((fact, self._open[fact], None))
            return out
        s, p = terms.find(subject), terms.find(predicate)
        if s is None or p is None:
            return out
        for fact in self._by_sp.get((s << BITS) | p, ()):
            out += [(terms.triple(fact), a, b) for a, b in self._closed[fact]]
        opened = self._open
        for fact in opened.prefix(s, p):
            out.append((terms.triple(fact), opened[fact], None))
        return out

    def __len__(self) -> int:
        return len(self._open) + len(self._order)


class Spans:
    """A history's snapshot when attached: (fact, start, end) with the fact made from packed ids
    by a copy of the term table's keys, on whichever thread reads it."""

    def __init__(self, spans: list, copied: Any, opened: Any = ()) -> None:
        self._spans, self._copied, self._opened = spans, copied, opened

    def __len__(self) -> int:
        return len(self._spans) + len(self._opened)

    def __iter__(self) -> Iterator[tuple[Any, int, int | None]]:
        triple = self._copied.triple
        for fact, a, b in self._spans:
            yield triple(fact), a, b
        for fact, a in self._opened.items():  # (a copy of the open starts' columns)
            yield triple(fact), a, None
