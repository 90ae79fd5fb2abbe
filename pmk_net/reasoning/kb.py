"""Reading facts and class-level facts with the punning rule of docs/vocabulary.md.

"The value of P for X" is X's own value, else the value on X's most specific asserted
class, else on its superclasses (nearest first). Facts come before the ontology.

>>> from rdflib import Graph, Literal, URIRef
>>> from pmk_net.vocab import IOC, PMK, RDF, RDFS
>>> onto, facts = Graph(), Graph()
>>> _ = onto.add((IOC.WineGlass, RDFS.subClassOf, PMK.Artifact))
>>> _ = onto.add((IOC.WineGlass, PMK.mass, Literal(0.15)))
>>> g = URIRef("https://w3id.org/pmk-net/world/w/g1")
>>> _ = facts.add((g, RDF.type, IOC.WineGlass))
>>> kb = Kb(facts, onto)
>>> kb.number(g, PMK.mass), kb.is_a(g, PMK.Artifact)
(0.15, True)
"""

from __future__ import annotations

from rdflib import Graph, Literal, URIRef
from rdflib.term import Node

from pmk_net.knowledge.lineage import ancestors, descendants
from pmk_net.vocab import IOC, PMK, RDF

__all__ = ["Kb", "readable"]

_PREFIXES = ((str(PMK), "pmk:"), (str(IOC), "ioc:"))


def readable(term: object, world: str | None = None) -> str:
    """A readable name for explanations: the local id of a world individual, or ``pmk:X``
    (the prefix kept, unlike :func:`pmk_net.vocab.short`).

    >>> readable(PMK.Artifact), readable(IOC.Cup)
    ('pmk:Artifact', 'ioc:Cup')
    """
    text = str(term)
    if world:
        prefix = f"https://w3id.org/pmk-net/world/{world}/"
        if text.startswith(prefix):
            return text[len(prefix):]
    for ns, pre in _PREFIXES:
        if text.startswith(ns):
            return pre + text[len(ns):]
    return text


class Kb:
    """Facts ∪ ontology, with class-level values inherited by individuals."""

    def __init__(self, facts: Graph, ontology: Graph, world: str | None = None) -> None:
        self.facts, self.ontology, self.world = facts, ontology, world
        self.graphs = (facts, ontology)
        self._lineage: dict[Node, tuple[Node, ...]] = {}
        self._supers: dict[Node, tuple[Node, ...]] = {}

    def name(self, term: object) -> str:
        return readable(term, self.world)

    def types(self, x: Node) -> list[Node]:
        seen: list[Node] = []
        for g in self.graphs:
            for c in g.objects(x, RDF.type):
                if c not in seen:
                    seen.append(c)
        return seen

    def superclasses(self, c: Node) -> tuple[Node, ...]:
        """All superclasses of ``c``, nearest first (c itself excluded)."""
        if c not in self._supers:
            self._supers[c] = tuple(ancestors(self.graphs, c))[1:]
        return self._supers[c]

    def lineage(self, x: Node) -> tuple[Node, ...]:
        """x, its most specific asserted classes, then their superclasses nearest first."""
        if x not in self._lineage:
            asserted = self.types(x)
            # a class that is a superclass of another asserted class is less specific
            specific = [c for c in asserted
                        if not any(c in self.superclasses(o) for o in asserted if o != c)]
            rest = [c for c in asserted if c not in specific]
            order: list[Node] = [x]
            for c in specific + rest:
                if c not in order:
                    order.append(c)
            for c in list(order[1:]):
                for sup in self.superclasses(c):
                    if sup not in order:
                        order.append(sup)
            self._lineage[x] = tuple(order)
        return self._lineage[x]

    def value_from(self, x: Node, p: URIRef) -> tuple[Node, Node] | None:
        """(value, where it was stated) of functional property ``p`` for ``x``, or None."""
        return self._nearest(self.lineage(x), p)

    def class_value(self, x: Node, p: URIRef) -> Node | None:
        """The value ``x`` inherits from its classes (its own value ignored)."""
        found = self._nearest(self.lineage(x)[1:], p)
        return None if found is None else found[0]

    def _nearest(self, holders: tuple[Node, ...], p: URIRef) -> tuple[Node, Node] | None:
        for holder in holders:
            for g in self.graphs:
                v = g.value(holder, p)
                if v is not None:
                    return v, holder
        return None

    def value(self, x: Node, p: URIRef) -> Node | None:
        found = self.value_from(x, p)
        return None if found is None else found[0]

    def values(self, x: Node, p: URIRef) -> list[Node]:
        """Values of a multi-valued property: the nearest holder's in the lineage."""
        for holder in self.lineage(x):
            out: list[Node] = []
            for g in self.graphs:
                for v in g.objects(holder, p):
                    if v not in out:
                        out.append(v)
            if out:
                return out
        return []

    def number(self, x: Node, p: URIRef) -> float | None:
        v = self.value(x, p)
        return to_float(v)

    def text(self, x: Node, p: URIRef) -> str | None:
        v = self.value(x, p)
        return None if v is None else str(v)

    def is_a(self, x: Node, cls: URIRef) -> bool:
        return cls in self.lineage(x)[1:]

    def subclasses(self, cls: URIRef) -> set[Node]:
        return descendants(self.graphs, cls)

    def instances(self, cls: URIRef) -> list[Node]:
        """Individuals typed ``cls`` or a subclass of it, in a stable order."""
        found: set[Node] = set()
        for c in self.subclasses(cls):
            for g in self.graphs:
                found.update(g.subjects(RDF.type, c))
        return sorted(found, key=str)

    def known(self, x: Node) -> bool:
        return any((x, None, None) in g for g in self.graphs)


def to_float(v: Node | None) -> float | None:
    if v is None or not isinstance(v, Literal):
        return None
    try:
        return float(v.toPython())
    except (TypeError, ValueError):
        return None
