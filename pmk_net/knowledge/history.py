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

__all__ = ["FactHistory"]


class FactHistory:
    """Validity intervals ``(start_ns, end_ns | None)`` of facts; keeps the newest
    ``max_closed`` closed intervals (older ones are forgotten first)."""

    def __init__(self, max_closed: int = 200_000) -> None:
        self._open: dict[Any, int] = {}
        self._closed: dict[Any, list[tuple[int, int]]] = {}
        self._order: deque[Any] = deque()
        self._max_closed = max_closed
        #: (subject, predicate) -> the facts with intervals: what a temporal question of one
        #: fact reads without scanning the whole history
        self._by_sp: dict[tuple, dict[Any, None]] = {}

    def began(self, fact: Any, time_ns: int) -> None:
        # two lookups keyed by the fact: a Literal's hash runs in Python (~1 µs), and this is
        # on the path of every triple that enters the merged view
        n = len(self._open)
        self._open.setdefault(fact, time_ns)
        if len(self._open) != n:
            self._by_sp.setdefault((fact[0], fact[1]), {})[fact] = None

    def ended(self, fact: Any, time_ns: int) -> None:
        start = self._open.pop(fact, None)
        if start is None:
            return
        span = (start, max(time_ns, start))
        self._closed.setdefault(fact, []).append(span)
        self._order.append((fact, *span))
        while len(self._order) > self._max_closed:
            old = self._order.popleft()[0]
            spans = self._closed[old]
            spans.pop(0)
            if not spans:
                del self._closed[old]
                if old not in self._open:
                    key = (old[0], old[1])
                    facts = self._by_sp[key]
                    del facts[old]
                    if not facts:
                        del self._by_sp[key]

    def intervals(self, fact: Any) -> list[tuple[int, int | None]]:
        out: list[tuple[int, int | None]] = list(self._closed.get(fact, ()))
        if fact in self._open:
            out.append((self._open[fact], None))
        return out

    def since(self, fact: Any) -> int | None:
        """When a fact that holds now began to hold."""
        return self._open.get(fact)

    def all(self) -> Iterator[tuple[Any, int, int | None]]:
        """Every recorded interval: (fact, start_ns, end_ns or None while it holds)."""
        for fact, spans in self._closed.items():
            for start, end in spans:
                yield fact, start, end
        for fact, start in self._open.items():
            yield fact, start, None

    def snapshot(self) -> list[tuple[Any, int, int | None]]:
        """:meth:`all` as one list, copied at C speed (a few ms at the 200,000-interval cap):
        a consistent view that another thread may read while this history moves on."""
        out: list[tuple[Any, int, int | None]] = list(self._order)
        out += [(fact, start, None) for fact, start in self._open.items()]
        return out

    def of(self, subject: Any, predicate: Any) -> list[tuple[Any, int, int | None]]:
        """The intervals of the facts ``(subject, predicate, *)``, copied (as :meth:`snapshot`,
        but only those: no scan of the rest of the history)."""
        out: list[tuple[Any, int, int | None]] = []
        for fact in self._by_sp.get((subject, predicate), ()):
            out += [(fact, a, b) for a, b in self._closed.get(fact, ())]
            if fact in self._open:
                out.append((fact, self._open[fact], None))
        return out

    def __len__(self) -> int:
        return len(self._open) + len(self._order)
