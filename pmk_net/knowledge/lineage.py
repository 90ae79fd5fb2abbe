"""A class's lineage along ``rdfs:subClassOf``: the one lookup that punning with inheritance
(docs/vocabulary.md) reads class-level facts through, nearest class first.

Pure: rdflib only. The graphs are read in the order given (facts before the ontology, say);
a superclass that is a blank node (an OWL restriction) is not a class of the lineage.

>>> from rdflib import Graph
>>> from pmk_net.vocab import IOC, PMK, RDFS, short
>>> g = Graph()
>>> _ = g.add((IOC.MainTable, RDFS.subClassOf, IOC.Table))
>>> _ = g.add((IOC.Table, RDFS.subClassOf, PMK.Artifact))
>>> [short(c) for c in ancestors(g, IOC.MainTable)]
['MainTable', 'Table', 'Artifact']
>>> sorted(short(c) for c in descendants(g, IOC.Table))
['MainTable', 'Table']
>>> facts = Graph(); _ = facts.add((PMK.Artifact, RDFS.subClassOf, IOC.MainTable))  # a cycle
>>> [short(c) for c in ancestors([facts, g], IOC.Table)]
['Table', 'Artifact', 'MainTable']
"""

from __future__ import annotations

from collections import deque
from typing import Callable, Iterable, Iterator

from rdflib import Graph, URIRef
from rdflib.term import Node

from pmk_net.vocab import RDFS

__all__ = ["ancestors", "descendants"]


def ancestors(graphs: Graph | Iterable[Graph], cls: Node) -> Iterator[Node]:
    """``cls`` itself, then each of its superclasses once, nearest first (breadth-first)."""
    return _walk(graphs, cls, lambda g, c: (s for s in g.objects(c, RDFS.subClassOf)
                                            if isinstance(s, URIRef)))


def descendants(graphs: Graph | Iterable[Graph], cls: Node) -> set[Node]:
    """``cls`` and every class below it."""
    return set(_walk(graphs, cls, lambda g, c: g.subjects(RDFS.subClassOf, c)))


def _walk(graphs: Graph | Iterable[Graph], start: Node,
          step: Callable[[Graph, Node], Iterable[Node]]) -> Iterator[Node]:
    gs = (graphs,) if isinstance(graphs, Graph) else tuple(graphs)
    seen, todo = {start}, deque([start])
    while todo:
        cur = todo.popleft()
        yield cur
        for g in gs:
            for nxt in step(g, cur):
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
