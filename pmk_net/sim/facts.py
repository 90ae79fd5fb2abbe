"""Class-level facts of the ontology, read by punning with inheritance (docs/vocabulary.md).

Pure: rdflib only. "The value of P for class C" is C's own value, else the nearest superclass's
(breadth-first along ``rdfs:subClassOf``).

>>> from rdflib import Graph, Literal
>>> from pmk_net.vocab import IOC, PMK, RDFS, OWL, RDF
>>> g = Graph()
>>> _ = g.add((IOC.Glass, RDF.type, OWL.Class)); _ = g.add((IOC.Glass, PMK.mass, Literal(0.2)))
>>> _ = g.add((IOC.WineGlass, RDFS.subClassOf, IOC.Glass))
>>> ClassFacts(g).value("WineGlass", PMK.mass)
0.2
"""

from __future__ import annotations

from typing import Any

from rdflib import Graph, Literal, URIRef

from pmk_net.knowledge import lineage
from pmk_net.vocab import IOC, OWL, PMK, RDF, RDFS, short

__all__ = ["ClassFacts", "default_ontology_graph"]


class ClassFacts:
    """Look up punned class-level facts of ``ioc:``/``pmk:`` classes in an ontology graph."""

    def __init__(self, graph: Graph) -> None:
        self.graph = graph

    def class_iri(self, name: str) -> URIRef | None:
        """The IRI of class ``name`` (``ioc:`` first, then ``pmk:``), or None when undeclared."""
        for ns in (IOC, PMK):
            iri = ns[name]
            if (iri, RDF.type, OWL.Class) in self.graph or (iri, RDFS.subClassOf, None) in self.graph:
                return iri
        return None

    def is_a(self, name: str, ancestor_local: str) -> bool:
        iri = self.class_iri(name)
        return iri is not None and any(short(a) == ancestor_local for a in lineage.ancestors(self.graph, iri))

    def value(self, name: str, prop: URIRef, default: Any = None) -> Any:
        """The nearest value of ``prop`` for class ``name`` as a Python value (IRIs as str)."""
        iri = self.class_iri(name)
        if iri is None:
            return default
        for cls in lineage.ancestors(self.graph, iri):
            for obj in self.graph.objects(cls, prop):
                return obj.toPython() if isinstance(obj, Literal) else str(obj)
        return default

    def objects(self, name: str, prop: URIRef) -> list[URIRef]:
        """Every value of a non-functional ``prop`` on the class and its superclasses."""
        iri = self.class_iri(name)
        if iri is None:
            return []
        out: list[URIRef] = []
        for cls in lineage.ancestors(self.graph, iri):
            out += [o for o in self.graph.objects(cls, prop) if isinstance(o, URIRef) and o not in out]
        return out

    def node_value(self, node: URIRef, prop: URIRef, default: Any = None) -> Any:
        for obj in self.graph.objects(node, prop):
            return obj.toPython() if isinstance(obj, Literal) else str(obj)
        return default

    def known_classes(self) -> list[str]:
        """Local names of the ``ioc:`` classes, to say what was expected."""
        names = {short(s) for s in self.graph.subjects(RDF.type, OWL.Class)
                 if isinstance(s, URIRef) and str(s).startswith(str(IOC))}
        return sorted(names)


def default_ontology_graph() -> Graph:
    """The released ontology as one rdflib graph (``pmk_net.knowledge.ontology``)."""
    from pmk_net.knowledge.ontology import load_ontology

    onto = load_ontology()
    graph = onto if isinstance(onto, Graph) else getattr(onto, "graph", None)
    if not isinstance(graph, Graph):
        raise TypeError(f"load_ontology() returned {type(onto).__name__}, expected an rdflib Graph")
    return graph
