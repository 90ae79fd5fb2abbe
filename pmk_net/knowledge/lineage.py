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
"""

from __future__ import annotations

from collections import deque
from typing import Iterable, Iterator

from rdflib import Graph, URIRef
from rdflib.term import Node

from pmk_net.vocab import RDFS

__all__ = ["ancestors", "descendants"]


def _graphs(graphs: Graph | Iterable[Graph]) -> tuple[Graph, ...]:
    return (graphs,) if isinstance(graphs, Graph) else tuple(graphs)


def ancestors(graphs: Graph | Iterable[Graph], cls: Node) -> Iterator[Node]:
    """``cls`` itself, then each of its superclasses once, nearest first (breadth-first)."""
    gs = _graphs(graphs)
    seen, todo = {cls}, deque([cls])
    while todo:
        cur = todo.popleft()
        yield cur
        for g in gs:
            for sup in g.objects(cur, RDFS.subClassOf):
                if isinstance(sup, URIRef) and sup not in seen:
                    seen.add(sup)
                    todo.append(sup)


def descendants(graphs: Graph | Iterable[Graph], cls: Node) -> set[Node]:
    """``cls`` and every class below it."""
    gs = _graphs(graphs)
    out, todo = {cls}, deque([cls])
    while todo:
        cur = todo.popleft()
        for g in gs:
            for sub in g.subjects(RDFS.subClassOf, cur):
                if sub not in out:
                    out.add(sub)
                    todo.append(sub)
    return out
