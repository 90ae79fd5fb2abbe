"""The rdflib store of a replica's merged view, over interned term ids (:mod:`.terms`).

Readers keep the rdflib ``Graph`` API: ``triples(pattern)`` maps a pattern's terms to ids, walks
two compact indexes and makes the rdflib terms of what matches (a bounded cache keeps the
terms made). The indexes are packed sorted columns (:class:`~pmk_net.knowledge.packed.PackedMap`,
made ``prefixed``, 20 B a triple each): ``spo`` holds ``pack(s, p, o)``, its value the time the
triple entered (the history's open intervals are this map: no second copy), ``pos`` holds
``pack(p, o, s)``; a pattern is a prefix search of one of them. No OSP index — a pattern of an
object alone goes through POS's few predicates. A removal releases the triple's terms, so a
long run of pose updates does not grow the store.

>>> from rdflib import Graph, Literal, URIRef
>>> g = Graph(store=IdStore())
>>> s, p = URIRef("http://x/s"), URIRef("http://x/p")
>>> _ = g.add((s, p, Literal(1.5))); _ = g.add((s, p, Literal(1.5))); len(g), g.value(s, p)
(1, rdflib.term.Literal('1.5', datatype=rdflib.term.URIRef('http://www.w3.org/2001/XMLSchema#double')))
>>> _ = g.remove((s, p, None)); (len(g), g.store.index_sizes(), len(g.store.terms))
(0, (0, 0), 0)
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
from rdflib.store import Store

from pmk_net.knowledge.packed import PackedMap
from pmk_net.knowledge.terms import BITS, MASK, TermTable, key_of

__all__ = ["IdStore", "rotate"]

_NONE: tuple = ()
_TWO = 2 * BITS
_LOW = (1 << _TWO) - 1


def rotate(k: int) -> int:
    """``pack(s, p, o)`` -> ``pack(p, o, s)``: the key of a triple in POS."""
    return ((k & _LOW) << BITS) | (k >> _TWO)


class IdStore(Store):
    """A set of triples in term ids, read through rdflib. Not context-aware (one graph)."""

    def __init__(self, configuration: str | None = None, identifier: Any = None,
                 terms: TermTable | None = None) -> None:
        super().__init__(configuration)
        self.identifier = identifier
        self.terms = terms if terms is not None else TermTable()
        #: pack(s, p, o) -> when it entered (0 through rdflib's ``add``)
        self.spo = PackedMap(prefixed=True)
        #: pack(p, o, s) -> 0
        self.pos = PackedMap(prefixed=True)
        self._preds: dict[int, int] = {}  # predicate id -> its triples here (a pattern of an object alone)
        self._namespace: dict[str, Any] = {}
        self._prefix: dict[Any, str] = {}

    # --- ids -------------------------------------------------------------------------------
    def has_packed(self, k: int) -> bool:
        return self.spo.get(k) is not None

    def has_ids(self, s: int, p: int, o: int) -> bool:
        return self.spo.get((s << _TWO) | (p << BITS) | o) is not None

    def add_one(self, k: int, since: int = 0) -> bool:
        """Add the packed triple (the caller holds one reference of each of its terms for it),
        entered at ``since``; False, and the references are the caller's still, if it was here."""
        if not self.spo.insert(k, since):
            return False
        self.pos[rotate(k)] = 0
        p = (k >> BITS) & MASK
        self._preds[p] = self._preds.get(p, 0) + 1
        return True

    def add_new(self, k: int, since: int) -> None:
        """:meth:`add_one` of a triple the caller knows is not here: no search."""
        self.spo.add_new(k, since)
        self.pos.add_new(rotate(k), 0)
        p = (k >> BITS) & MASK
        self._preds[p] = self._preds.get(p, 0) + 1

    def add_ids(self, s: int, p: int, o: int) -> bool:
        return self.add_one((s << _TWO) | (p << BITS) | o)

    def add_packed(self, ks: list[int], times: list[int] | None = None) -> None:
        """Add packed triples (:func:`~pmk_net.knowledge.terms.pack`), none of them here yet,
        each holding one reference of its terms, entered at ``times`` (0 if None): in bulk, by
        numpy columns (:meth:`PackedMap.insert_columns`)."""
        if not ks:
            return
        sp = np.array([k >> BITS for k in ks], dtype=np.int64)
        o = np.array([k & MASK for k in ks], dtype=np.uint32)
        v = np.array(times, dtype=np.int64) if times is not None else np.zeros(len(ks), dtype=np.int64)
        self.spo.insert_columns(sp, o, v)
        p = sp & MASK
        self.pos.insert_columns((p << BITS) | o.astype(np.int64), (sp >> BITS).astype(np.uint32),
                                np.zeros(len(ks), dtype=np.int64))
        preds = self._preds
        for q, n in zip(*(x.tolist() for x in np.unique(p, return_counts=True))):
            preds[q] = preds.get(q, 0) + n

    def remove_one(self, k: int) -> int | None:
        """Remove the packed triple; its references are the caller's to release. Returns when
        it entered, None if it was not here."""
        since = self.spo.pop(k, None)
        if since is None:
            return None
        self.pos.pop(rotate(k))
        p = (k >> BITS) & MASK
        n = self._preds[p] - 1
        if n:
            self._preds[p] = n
        else:
            del self._preds[p]
        return since

    def remove_ids(self, s: int, p: int, o: int) -> bool:
        return self.remove_one((s << _TWO) | (p << BITS) | o) is not None

    def value(self, s: int, p: int) -> int | None:
        """An object of (s, p) here (the one, for a functional p), else None."""
        os_ = self.spo.thirds(s, p)
        return os_[0] if os_ else None

    def match(self, s: int | None, p: int | None, o: int | None) -> list[tuple[int, int, int]]:
        """The triples of ids matching a pattern (None: any), copied."""
        if s is not None:
            if p is not None:
                if o is not None:
                    return [(s, p, o)] if self.has_ids(s, p, o) else []
                return [(s, p, x) for x in self.spo.thirds(s, p)]
            if o is None:
                return [(s, q, x) for q, x in self.spo.pairs(s)]
            return [(s, q, o) for q, x in self.spo.pairs(s) if x == o]
        pos = self.pos
        if p is not None:
            if o is not None:
                return [(x, p, o) for x in pos.thirds(p, o)]
            return [(x, p, y) for y, x in pos.pairs(p)]
        if o is not None:
            return [(x, q, o) for q in list(self._preds) for x in pos.thirds(q, o)]
        return [(k >> _TWO, (k >> BITS) & MASK, k & MASK) for k in self.spo]

    # --- rdflib's Store ---------------------------------------------------------------------
    def add(self, triple: Any, context: Any = None, quoted: bool = False) -> None:
        terms = self.terms
        ids = [terms.acquire(t) for t in triple]
        if not self.add_one((ids[0] << _TWO) | (ids[1] << BITS) | ids[2]):
            for i in ids:
                terms.release(i)

    def remove(self, triple_pattern: Any, context: Any = None) -> None:
        ids = self._ids(triple_pattern)
        if ids is None:
            return
        release = self.terms.release
        if None not in ids:  # one triple: its removal is its search
            if self.remove_one((ids[0] << _TWO) | (ids[1] << BITS) | ids[2]) is not None:  # type: ignore[operator]
                for i in ids:
                    release(i)  # type: ignore[arg-type]
            return
        for t in self.match(*ids):
            self.remove_ids(*t)
            for i in t:
                release(i)

    def _ids(self, pattern: Any) -> list[int | None] | None:
        """The ids of a pattern's terms (None for a wildcard); None if a term is not held."""
        out: list[int | None] = []
        ids = self.terms.ids
        for term in pattern:
            if term is None:
                out.append(None)
                continue
            key = key_of(term)
            i = ids.get(key) if key is not None else None
            if i is None:
                return None
            out.append(i)
        return out

    def triples(self, triple_pattern: Any, context: Any = None) -> Iterator[tuple[tuple, Iterator]]:
        ids = self._ids(triple_pattern)
        if ids is None:
            return
        term = self.terms.term
        a, b, c = triple_pattern
        # the pattern's own terms where it has one (equal to the store's: one lookup fewer)
        for s, p, o in self.match(*ids):
            yield (a if a is not None else term(s), b if b is not None else term(p),
                   c if c is not None else term(o)), iter(_NONE)

    def __len__(self, context: Any = None) -> int:
        return len(self.spo)

    def contexts(self, triple: Any = None) -> Iterator[Any]:
        return iter(_NONE)

    def index_sizes(self) -> tuple[int, int]:
        """Entries of the two indexes (each one a triple)."""
        return len(self.spo), len(self.pos)

    def bind(self, prefix: str, namespace: Any, override: bool = True) -> None:
        bound = self._namespace.get(prefix)
        if bound is not None and not override:
            return
        if bound is not None:
            self._prefix.pop(bound, None)
        old = self._prefix.pop(namespace, None)
        if old is not None:
            self._namespace.pop(old, None)
        self._namespace[prefix] = namespace
        self._prefix[namespace] = prefix

    def namespace(self, prefix: str) -> Any:
        return self._namespace.get(prefix)

    def prefix(self, namespace: Any) -> str | None:
        return self._prefix.get(namespace)

    def namespaces(self) -> Iterator[tuple[str, Any]]:
        return iter(list(self._namespace.items()))
