"""The rdflib store of a replica's merged view, over interned term ids (:mod:`.terms`).

Readers keep the rdflib ``Graph`` API: ``triples(pattern)`` maps a pattern's terms to ids, walks
two compact indexes and makes the rdflib terms of what matches (a bounded cache keeps the
terms made). The indexes hold ints only: ``spo[s][p]`` and ``pos[p][o]`` are one id, or a set
of ids when there are several; no OSP index — a pattern of an object alone goes through POS's
few predicates. A removal drops the index entries it empties and releases its terms, so a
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

from rdflib.store import Store

from pmk_net.knowledge.terms import BITS, MASK, TermTable, key_of

__all__ = ["IdStore"]

_NONE: tuple = ()


def _put(index: dict, a: int, b: int, c: int) -> bool:
    """index[a][b] gains c; False if it held it already."""
    inner = index.get(a)
    if inner is None:
        index[a] = {b: c}
        return True
    have = inner.get(b)
    if have is None:
        inner[b] = c
    elif type(have) is set:
        if c in have:
            return False
        have.add(c)
    elif have == c:
        return False
    else:
        inner[b] = {have, c}
    return True


def _drop(index: dict, a: int, b: int, c: int) -> None:
    inner = index[a]
    have = inner[b]
    if type(have) is set:
        have.discard(c)
        if len(have) == 1:
            inner[b] = next(iter(have))
        return
    del inner[b]
    if not inner:
        del index[a]


def _each(have: Any) -> Any:
    return have if type(have) is set else (have,)


class IdStore(Store):
    """A set of triples in term ids, read through rdflib. Not context-aware (one graph)."""

    def __init__(self, configuration: str | None = None, identifier: Any = None,
                 terms: TermTable | None = None) -> None:
        super().__init__(configuration)
        self.identifier = identifier
        self.terms = terms if terms is not None else TermTable()
        self.spo: dict[int, dict[int, Any]] = {}
        self.pos: dict[int, dict[int, Any]] = {}
        self._n = 0
        self._namespace: dict[str, Any] = {}
        self._prefix: dict[Any, str] = {}

    # --- ids -------------------------------------------------------------------------------
    def has_ids(self, s: int, p: int, o: int) -> bool:
        po = self.spo.get(s)
        have = po.get(p) if po is not None else None
        return have is not None and (have == o if type(have) is not set else o in have)

    def add_ids(self, s: int, p: int, o: int) -> bool:
        """Add the triple of ids (the caller holds one reference of each for it); False, and
        the references are the caller's still, if it was there."""
        if not _put(self.spo, s, p, o):
            return False
        _put(self.pos, p, o, s)
        self._n += 1
        return True

    def add_packed(self, ks: list[int]) -> None:
        """Add packed triples (:func:`~pmk_net.knowledge.terms.pack`), none of them here yet,
        each holding one reference of its terms: :meth:`add_ids` inlined, for a bulk load."""
        spo, pos, two, iids = self.spo, self.pos, 2 * BITS, self.terms.iids
        for k in ks:
            s, p, o = iids[k >> two], iids[(k >> BITS) & MASK], iids[k & MASK]
            po = spo.get(s)
            if po is None:
                spo[s] = {p: o}
            else:
                have = po.get(p)
                if have is None:
                    po[p] = o
                elif type(have) is set:
                    have.add(o)
                else:
                    po[p] = {have, o}
            os_ = pos.get(p)
            if os_ is None:
                pos[p] = {o: s}
            else:
                have = os_.get(o)
                if have is None:
                    os_[o] = s
                elif type(have) is set:
                    have.add(s)
                else:
                    os_[o] = {have, s}
        self._n += len(ks)

    def remove_ids(self, s: int, p: int, o: int) -> bool:
        """Remove the triple of ids; its references are the caller's to release."""
        if not self.has_ids(s, p, o):
            return False
        _drop(self.spo, s, p, o)
        _drop(self.pos, p, o, s)
        self._n -= 1
        return True

    def match(self, s: int | None, p: int | None, o: int | None) -> list[tuple[int, int, int]]:
        """The triples of ids matching a pattern (None: any), copied."""
        spo, pos = self.spo, self.pos
        if s is not None:
            po = spo.get(s)
            if po is None:
                return []
            if p is not None:
                have = po.get(p)
                if have is None:
                    return []
                if o is not None:
                    return [(s, p, o)] if (have == o if type(have) is not set else o in have) else []
                return [(s, p, x) for x in _each(have)]
            return [(s, q, x) for q, have in po.items() for x in _each(have) if o is None or x == o]
        if p is not None:
            os_ = pos.get(p)
            if os_ is None:
                return []
            if o is not None:
                have = os_.get(o)
                return [] if have is None else [(x, p, o) for x in _each(have)]
            return [(x, p, y) for y, have in os_.items() for x in _each(have)]
        if o is not None:
            return [(x, q, o) for q, os_ in pos.items() if o in os_ for x in _each(os_[o])]
        return [(x, q, y) for x, po in spo.items() for q, have in po.items() for y in _each(have)]

    # --- rdflib's Store ---------------------------------------------------------------------
    def add(self, triple: Any, context: Any = None, quoted: bool = False) -> None:
        terms = self.terms
        ids = [terms.acquire(t) for t in triple]
        if not self.add_ids(*ids):
            for i in ids:
                terms.release(i)

    def remove(self, triple_pattern: Any, context: Any = None) -> None:
        ids = self._ids(triple_pattern)
        if ids is None:
            return
        release = self.terms.release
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
        return self._n

    def contexts(self, triple: Any = None) -> Iterator[Any]:
        return iter(_NONE)

    def index_sizes(self) -> tuple[int, int]:
        """Entries of the two top-level indexes (subjects, predicates held)."""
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
