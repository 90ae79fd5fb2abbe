"""Read-only SPARQL (SELECT and ASK) over facts ∪ ontology.

>>> from rdflib import Graph
>>> from pmk_net.reasoning.context import Context
>>> run_query(Context("w", Graph(), Graph()), "ASK { ?s ?p ?o }").answers
[{'boolean': False}]
"""

from __future__ import annotations

from rdflib import BNode, Graph, Literal, URIRef
from rdflib.plugins.sparql import prepareQuery
from rdflib.plugins.sparql.parserutils import CompValue
from rdflib.store import Store

from pmk_net.errors import BadArguments
from pmk_net.reasoning.args import Arg, check
from pmk_net.reasoning.context import Answer
from pmk_net.vocab import IOC, OWL, PMK, RDF, RDFS, XSD, world_ns

__all__ = ["SPEC", "run", "run_query", "encode_term", "union", "checked", "parsed", "prefixes", "shaped"]

SPEC = {"query": Arg("string", required=True), "limit": Arg("number", default=10000)}
MAX_QUERY_CHARS = 20000
_NATIVE = {XSD.integer, XSD.int, XSD.long, XSD.double, XSD.float, XSD.decimal, XSD.boolean}


def encode_term(t) -> object:
    """A term as PROTOCOL.md §3 encodes it (blank nodes as ``"_:id"``)."""
    if isinstance(t, URIRef):
        return str(t)
    if isinstance(t, BNode):
        return f"_:{t}"
    if isinstance(t, Literal):
        if t.language:
            return [str(t), None, t.language]
        if t.datatype is None or t.datatype == XSD.string:
            return [str(t)]
        if t.datatype in _NATIVE:
            v = t.toPython()
            if isinstance(v, (bool, int, float)):
                return float(v) if t.datatype == XSD.decimal else v
        return [str(t), str(t.datatype)]
    return str(t)


def _walk(node, found: set) -> None:
    if isinstance(node, CompValue):
        found.add(node.name)
        for v in node.values():
            _walk(v, found)
    elif isinstance(node, (list, tuple)):
        for v in node:
            _walk(v, found)


class _UnionStore(Store):
    """A read-only view of several graphs as one; a triple in several is seen once.

    (rdflib's ReadOnlyGraphAggregate repeats solutions of property paths.)"""

    def __init__(self, graphs) -> None:
        super().__init__()
        self.graphs = tuple(graphs)

    def triples(self, pattern, context=None):
        for i, g in enumerate(self.graphs):
            for t in g.triples(pattern):
                if not any(t in h for h in self.graphs[:i]):
                    yield t, iter(())

    def __len__(self, context=None) -> int:
        return sum(len(g) for g in self.graphs)

    def add(self, triple, context, quoted=False):
        raise BadArguments("sparql: the merged view is read-only")

    def remove(self, triple, context=None):
        raise BadArguments("sparql: the merged view is read-only")


#: the last union graphs built: (facts, ontology, graph); a replica's facts and ontology live
#: as long as its agent, and a new Graph costs ~0.5 ms of namespace binding
_UNIONS: list[tuple[Graph, Graph, Graph]] = []
#: (text, world) -> (prepared query, kind): parsing is ~80 % of a small query's cost
_PREPARED: dict[tuple[str, str], tuple[object, str]] = {}
_PREPARED_MAX = 256


def union(ctx) -> Graph:
    """Facts ∪ ontology as one read-only rdflib Graph (a live view: reused while both live)."""
    for facts, onto, g in _UNIONS:
        if facts is ctx.facts and onto is ctx.ontology:
            return g
    g = Graph(store=_UnionStore((ctx.facts, ctx.ontology)))
    _UNIONS.insert(0, (ctx.facts, ctx.ontology, g))
    del _UNIONS[2:]
    return g


def _namespaces(world: str) -> dict:
    return {"pmk": PMK, "ioc": IOC, "rdf": RDF, "rdfs": RDFS, "owl": OWL, "xsd": XSD,
            "w": world_ns(world)}


def _prepare(text: str, world: str):
    """The parsed, checked query; a bad query raises every time (only good ones are kept)."""
    key = (text, world)
    hit = _PREPARED.get(key)
    if hit is None:
        hit = _parse(text, world)
        if len(_PREPARED) >= _PREPARED_MAX:
            _PREPARED.clear()  # one call: agents of one process share the cache across threads
        _PREPARED[key] = hit
    return hit


def _parse(text: str, world: str):
    ns = _namespaces(world)
    try:
        q = prepareQuery(text, initNs=ns)
    except Exception as err:  # the parser raises many types; any of them is a bad query
        raise BadArguments(f"sparql: not a SELECT or ASK query that parses: "
                           f"{type(err).__name__}: {str(err)[:200]}") from None
    kind = q.algebra.name
    if kind not in ("SelectQuery", "AskQuery"):
        raise BadArguments(f"sparql: only SELECT and ASK are allowed, got {kind}")
    names: set = set()
    _walk(q.algebra, names)
    if "ServiceGraphPattern" in names or q.algebra.get("datasetClause"):
        raise BadArguments("sparql: SERVICE and FROM clauses are not allowed (read-only, "
                           "over this replica only)")
    return q, kind


def run_query(ctx, text: str, limit: int = 10000) -> Answer:
    if len(text) > MAX_QUERY_CHARS:
        raise BadArguments(f"sparql: query of {len(text)} characters exceeds "
                           f"{MAX_QUERY_CHARS}")
    q, kind = _prepare(text, ctx.world)
    # initNs given: rdflib would otherwise build the graph's namespace map (unused: q is parsed)
    result = union(ctx).query(q, initNs=_namespaces(ctx.world))
    if kind == "AskQuery":
        return Answer([{"boolean": bool(result.askAnswer)}],
                      [f"ASK over {len(ctx.facts)} facts and {len(ctx.ontology)} ontology "
                       f"triples: {bool(result.askAnswer)}"])
    rows = []
    for row in result:
        if len(rows) >= limit:
            break
        rows.append({str(v): encode_term(row[v]) for v in result.vars if row[v] is not None})
    lines = [f"SELECT over {len(ctx.facts)} facts and {len(ctx.ontology)} ontology triples: "
             f"{len(rows)} rows" + (f" (limited to {limit})" if len(rows) >= limit else "")]
    return Answer(rows, lines)


def run(ctx, kb, args: dict) -> Answer:
    return run_query(ctx, args["query"], int(args["limit"]))


def checked(args: dict, world: str) -> tuple[str, int]:
    """The query text and row limit of ``args``, checked as :func:`run` checks them (the same
    BadArguments for a bad query), for a query answered elsewhere (the agent's query process).

    >>> checked({"query": "ASK { ?s ?p ?o }"}, "w")
    ('ASK { ?s ?p ?o }', 10000)
    """
    args = check("sparql", SPEC, args, world, None)
    text = args["query"]
    if len(text) > MAX_QUERY_CHARS:
        raise BadArguments(f"sparql: query of {len(text)} characters exceeds {MAX_QUERY_CHARS}")
    _prepare(text, world)
    return text, int(args["limit"])


def parsed(text: object, world: str) -> bool:
    """Whether ``text`` was parsed and found good already (then checking it costs nothing)."""
    return isinstance(text, str) and (text, world) in _PREPARED


def prefixes(world: str) -> dict[str, str]:
    """The prefixes every query may use without declaring them (as strings)."""
    return {k: str(v) for k, v in _namespaces(world).items()}


def shaped(result: dict, facts: int, ontology: int, limit: int) -> tuple[list, list[str], bool]:
    """(answers, explanation, partial) of a query process's result, worded as :func:`run_query`."""
    if result["kind"] == "ask":
        return ([{"boolean": bool(result["boolean"])}],
                [f"ASK over {facts} facts and {ontology} ontology triples: {bool(result['boolean'])}"], False)
    rows = result["rows"]
    cut = result.get("partial", False)
    lines = [f"SELECT over {facts} facts and {ontology} ontology triples: {len(rows)} rows"
             + (f" (limited to {limit})" if cut and len(rows) >= limit else "")]
    return rows, lines, cut
