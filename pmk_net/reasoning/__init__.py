"""PMK reasoning: the predicates of the paper's Section 5 over a replica's merged view.

Pure: imports rdflib, numpy and pmk_net's vocab/errors only. ``answer`` is what the agent
runtime calls; ``PREDICATES`` maps each kebab-case name (PROTOCOL.md §5, plus ``temporal``)
to a function ``(Context, args) -> Answer`` that validates its own arguments.

>>> from rdflib import Graph
>>> answer(Context("ioclab", Graph(), Graph()), "sparql", {"query": "ASK {?s ?p ?o}"}).answers
[{'boolean': False}]
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Callable, Mapping

from pmk_net.errors import UnknownPredicate
from pmk_net.reasoning import feasible, perception, reach, regions, spatial, sparql, temporal
from pmk_net.reasoning.args import check
from pmk_net.reasoning.context import Answer, Context, FactHistory
from pmk_net.reasoning.kb import Kb

__all__ = ["Context", "Answer", "FactHistory", "PREDICATES", "answer", "prepare"]

_TABLE = {
    "spatial": (spatial.SPEC, spatial.run),
    "placement-region": (regions.SPEC_ARTIFACT, regions.run_placement),
    "occupied-placement-region": (regions.SPEC_REGION, regions.run_occupied),
    "robot-reachability-grasping": (reach.SPEC_GRASP, reach.run_grasping),
    "robot-reachability-placement": (reach.SPEC_PLACE, reach.run_placement),
    "feasible": (feasible.SPEC, feasible.run),
    "manipulation-constraints": (feasible.SPEC_MC, feasible.run_constraints),
    "perception": (perception.SPEC, perception.run),
    "sparql": (sparql.SPEC, sparql.run),
    "temporal": (temporal.SPEC, temporal.run),
}


def _predicate(name: str, spec: dict, run: Callable) -> Callable[[Context, dict], Answer]:
    def predicate(ctx: Context, args: dict) -> Answer:
        kb = Kb(ctx.facts, ctx.ontology, ctx.world)
        return run(ctx, kb, check(name, spec, args, ctx.world, kb))

    predicate.__name__ = name.replace("-", "_")
    predicate.__doc__ = f"The {name!r} predicate; arguments: {', '.join(spec)}."
    return predicate


PREDICATES: Mapping[str, Callable[[Context, dict], Answer]] = MappingProxyType(
    {name: _predicate(name, spec, run) for name, (spec, run) in _TABLE.items()})


def answer(ctx: Context, predicate: str, args: dict) -> Answer:
    """Answer one predicate; raises UnknownPredicate, BadArguments, UnknownIndividual or
    MissingFact (pmk_net.errors) with a message naming what is wrong or missing."""
    fn = PREDICATES.get(predicate) if isinstance(predicate, str) else None
    if fn is None:
        raise UnknownPredicate(str(predicate), tuple(PREDICATES))
    return fn(ctx, args)


#: predicates whose work can leave the caller's thread: ``prepare(ctx, kb, args)`` reads what
#: it needs now and returns ``job(budget, on_loop) -> Answer`` (docs/architecture.md)
_PREPARE = {"temporal": (temporal.SPEC, temporal.prepare)}


def prepare(ctx: Context, predicate: str, args: dict) -> Callable | None:
    """The deferred work of an answer, or None when ``predicate`` answers in one go."""
    if predicate not in _PREPARE:
        return None
    spec, prep = _PREPARE[predicate]
    kb = Kb(ctx.facts, ctx.ontology, ctx.world)
    return prep(ctx, kb, check(predicate, spec, args, ctx.world, kb))
