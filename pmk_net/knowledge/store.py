"""The rdflib store of a replica's merged view: rdflib's ``SimpleMemory`` (three nested-dict
indexes, about half the cost of the default ``Memory`` store for add, remove and one-subject
lookups; bench/replica.py), made fit to be kept for a long run: ``len`` is counted, not a full
scan, and a removal drops the index entries it empties (pose updates would otherwise leave one
empty entry per old value, and memory would grow without bound).

>>> from rdflib import Graph, URIRef
>>> g = Graph(store=CountedMemory())
>>> s, p, o = URIRef("http://x/s"), URIRef("http://x/p"), URIRef("http://x/o")
>>> _ = g.add((s, p, o)); _ = g.add((s, p, o)); len(g)
1
>>> _ = g.remove((s, p, None)); (len(g), g.store.index_sizes())
(0, (0, 0, 0))
"""

from __future__ import annotations

from typing import Any

from rdflib.plugins.stores.memory import SimpleMemory

__all__ = ["CountedMemory"]


class CountedMemory(SimpleMemory):
    """``SimpleMemory`` with a triple count and index entries removed when emptied. Not
    context-aware (a replica's merged view is one graph)."""

    def __init__(self, configuration: str | None = None, identifier: Any = None) -> None:
        super().__init__(configuration, identifier)
        self._n = 0
        # the parent's indexes, by their mangled names: spo[s][p][o], pos[p][o][s], osp[o][s][p]
        self._spo = self._SimpleMemory__spo
        self._pos = self._SimpleMemory__pos
        self._osp = self._SimpleMemory__osp

    def add(self, triple: Any, context: Any, quoted: bool = False) -> None:
        # each lookup keyed by a Literal runs its Python __hash__: one lookup per index
        s, p, o = triple
        po = self._spo.get(s)
        if po is None:
            po = self._spo[s] = {}
        objs = po.get(p)
        if objs is None:
            objs = po[p] = {}
        n = len(objs)
        objs[o] = 1
        if len(objs) == n:
            return
        self._pos.setdefault(p, {}).setdefault(o, {})[s] = 1
        self._osp.setdefault(o, {}).setdefault(s, {})[p] = 1
        self._n += 1

    def remove(self, triple_pattern: Any, context: Any = None) -> None:
        s, p, o = triple_pattern
        if s is not None and p is not None and o is not None:
            self._remove_one(s, p, o)
            return
        for (s, p, o), _ in list(self.triples(triple_pattern)):
            self._remove_one(s, p, o)

    def _remove_one(self, s: Any, p: Any, o: Any) -> None:
        po = self._spo.get(s)
        objs = po.get(p) if po is not None else None
        if objs is None or o not in objs:
            return
        _drop(self._spo, s, p, o)
        _drop(self._pos, p, o, s)
        _drop(self._osp, o, s, p)
        self._n -= 1

    def __len__(self, context: Any = None) -> int:
        return self._n

    def index_sizes(self) -> tuple[int, int, int]:
        """Entries of the three top-level indexes (subjects, predicates, objects held)."""
        return len(self._spo), len(self._pos), len(self._osp)


def _drop(index: dict, a: Any, b: Any, c: Any) -> None:
    inner = index[a]
    leaf = inner[b]
    del leaf[c]
    if not leaf:
        del inner[b]
        if not inner:
            del index[a]
