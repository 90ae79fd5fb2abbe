"""What a predicate reads (:class:`Context`) and what it returns (:class:`Answer`).

>>> from rdflib import Graph
>>> ctx = Context(world="ioclab", ontology=Graph(), facts=Graph())
>>> Answer(answers=[{"boolean": True}], explanation=["asked"]).answers
[{'boolean': True}]
"""

from __future__ import annotations

from dataclasses import dataclass, field
import rdflib

from pmk_net.knowledge.history import FactHistory

__all__ = ["Context", "Answer", "FactHistory"]


@dataclass(frozen=True)
class Context:
    """The world, the ontology (schema and class-level facts), the merged facts (a replica's
    ``merged.graph``) and its fact history (``replica.history``)."""

    world: str
    ontology: rdflib.Graph
    facts: rdflib.Graph
    history: FactHistory | None = None


@dataclass(frozen=True)
class Answer:
    """msgpack-encodable answers and the explanation of why they hold."""

    answers: list[dict] = field(default_factory=list)
    explanation: list[str] = field(default_factory=list)
