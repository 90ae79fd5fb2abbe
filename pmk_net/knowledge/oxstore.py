"""The merged view as a pyoxigraph store, for SPARQL that must never hold an agent's loop.

An agent keeps a copy of its merged view ∪ the ontology in a *query process* (started by
:mod:`pmk_net.agent.worker`, which runs :func:`serve`): the agent streams every change of the
merged view to it as §3 wire terms, in order, and sends each query after the changes that
preceded it, so a query sees exactly the replica it was asked of. Each query runs on its own
thread on pyoxigraph's snapshot of the store (repeatable read; pyoxigraph releases the GIL while
it evaluates), so changes keep applying meanwhile. pyoxigraph cannot interrupt a query: a query
over its budget is stopped by killing this process, which the agent then starts afresh from a
copy of its merged view (docs/architecture.md, "Queries off the loop").

Frames both ways are a 4-byte big-endian length and a msgpack map.

>>> store = FactStore()
>>> store.change([[1, "http://x/s", "http://x/p", 2.5], [1, "http://x/s", "http://x/q", ["hi"]]])
>>> store.run("SELECT ?o WHERE { <http://x/s> ?p ?o } ORDER BY ?o", {}, 10)["rows"]
[{'o': 2.5}, {'o': ['hi']}]
>>> store.change([[-1, "http://x/s", "http://x/p", 2.5]]); store.run("ASK { ?s <http://x/p> ?o }", {}, 1)
{'kind': 'ask', 'boolean': False}
"""

from __future__ import annotations

import struct
import sys
import threading
from typing import Any, BinaryIO

import msgpack
import pyoxigraph as ox

__all__ = ["FactStore", "serve", "to_ox", "from_ox", "read_frame", "write_frame"]

_XSD = "http://www.w3.org/2001/XMLSchema#"
_STRING, _LANG = _XSD + "string", "http://www.w3.org/1999/02/22-rdf-syntax-ns#langString"
_INTS = {_XSD + n for n in ("integer", "int", "long")}
_FLOATS = {_XSD + n for n in ("double", "float", "decimal")}
_BOOLEAN = _XSD + "boolean"
_HEAD = struct.Struct(">I")
_IRIS: dict[str, ox.NamedNode] = {}


def _iri(value: str) -> ox.NamedNode:
    node = _IRIS.get(value)
    if node is None:
        node = ox.NamedNode(value)
        if len(_IRIS) < 200_000:
            _IRIS[value] = node
    return node


def to_ox(value: Any) -> Any:
    """A §3 wire term as a pyoxigraph term (the wire codec validated it already)."""
    t = type(value)
    if t is str:
        return ox.BlankNode(value[2:]) if value.startswith("_:") else _iri(value)
    if t is bool or t is int:
        return ox.Literal(value)
    if t is float:
        return ox.Literal(value)
    if len(value) == 1:
        return ox.Literal(value[0])
    if len(value) == 2:
        return ox.Literal(value[0], datatype=_iri(value[1]))
    return ox.Literal(value[0], language=value[2])


def from_ox(term: Any) -> Any:
    """A pyoxigraph term as PROTOCOL.md §3 encodes an answer (as reasoning.sparql.encode_term)."""
    if isinstance(term, ox.NamedNode):
        return term.value
    if isinstance(term, ox.BlankNode):
        return f"_:{term.value}"
    if isinstance(term, ox.Literal):
        if term.language:
            return [term.value, None, term.language]
        dt = term.datatype.value
        if dt == _STRING:
            return [term.value]
        try:
            if dt in _INTS:
                return int(term.value)
            if dt in _FLOATS:
                return float(term.value)
            if dt == _BOOLEAN and term.value in ("true", "false", "1", "0"):
                return term.value in ("true", "1")
        except ValueError:
            pass  # an ill-typed literal stays lexical, as rdflib leaves it
        return [term.value, dt]
    return str(term)


class FactStore:
    """Facts ∪ ontology as one default graph (a set: a fact the ontology also states is seen
    once, as rdflib's union view sees it; pyoxigraph's union of two graphs repeats it)."""

    def __init__(self) -> None:
        self.store = ox.Store()
        self._ontology: set = set()  # triples of the ontology: facts never add or remove them

    def load_ontology(self, ntriples: str) -> None:
        self.store.load(ntriples, ox.RdfFormat.N_TRIPLES)
        self._ontology = {q.triple for q in self.store}

    def change(self, ops: list) -> None:
        """Apply ``[[+1 | -1, s, p, o], …]`` in order (+1 adds, -1 removes)."""
        add, remove, onto = self.store.add, self.store.remove, self._ontology
        for sign, s, p, o in ops:
            quad = ox.Quad(to_ox(s), _iri(p), to_ox(o))
            if quad.triple not in onto:
                (add if sign > 0 else remove)(quad)

    def run(self, text: str, prefixes: dict[str, str], max_rows: int) -> dict[str, Any]:
        """Answer a SELECT or ASK; a SELECT keeps ``max_rows`` rows and says if more were left."""
        result = self.store.query(text, prefixes=prefixes)
        if isinstance(result, ox.QueryBoolean):
            return {"kind": "ask", "boolean": bool(result)}
        if not isinstance(result, ox.QuerySolutions):
            return {"error": "bad_request", "message": "sparql: only SELECT and ASK are allowed"}
        names = [v.value for v in result.variables]
        rows, partial = [], False
        for solution in result:
            if len(rows) >= max_rows:
                partial = True
                break
            row = {}
            for name in names:
                term = solution[name]
                if term is not None:
                    row[name] = from_ox(term)
            rows.append(row)
        return {"kind": "select", "rows": rows, "partial": partial}


def read_frame(stream: BinaryIO) -> dict[str, Any] | None:
    """One frame, or None at the end of the stream."""
    head = stream.read(4)
    if len(head) < 4:
        return None
    (n,) = _HEAD.unpack(head)
    body = stream.read(n)
    if len(body) < n:
        return None
    return msgpack.unpackb(body, raw=False)


def write_frame(stream: BinaryIO, message: dict[str, Any]) -> None:
    body = msgpack.packb(message, use_bin_type=True)
    stream.write(_HEAD.pack(len(body)) + body)
    stream.flush()


def serve(stdin: BinaryIO | None = None, stdout: BinaryIO | None = None) -> None:
    """The query process: apply changes in order, answer each query on its own thread; it ends
    when its agent closes the pipe (or dies)."""
    try:
        _serve(stdin or sys.stdin.buffer, stdout or sys.stdout.buffer)
    except (OSError, ValueError):
        pass  # the agent went away: nobody to answer


def _serve(stdin: BinaryIO, stdout: BinaryIO) -> None:
    store, lock = FactStore(), threading.Lock()

    def reply(message: dict[str, Any]) -> None:
        with lock:
            try:
                write_frame(stdout, message)
            except (OSError, ValueError):
                pass  # the agent went away (or killed this process's pipe) mid-query

    def answer(qid: int, text: str, prefixes: dict[str, str], max_rows: int) -> None:
        try:
            out = store.run(text, prefixes, max_rows)
        except SyntaxError as exc:
            out = {"error": "bad_request", "message": f"sparql: the query does not parse: {exc}"}
        except Exception as exc:  # pyoxigraph raises OSError and others on evaluation errors
            out = {"error": "bad_request", "message": f"sparql: {type(exc).__name__}: {exc}"}
        reply({"id": qid, **out})

    reply({"op": "ready"})
    while True:
        msg = read_frame(stdin)
        if msg is None or msg.get("op") == "stop":
            return
        op = msg.get("op")
        if op == "chg":
            store.change(msg["ops"])
        elif op == "onto":
            store.load_ontology(msg["nt"])
        elif op == "q":
            threading.Thread(target=answer, args=(msg["id"], msg["text"], msg["prefixes"], msg["max_rows"]),
                             daemon=True).start()
        elif op == "ping":
            reply({"op": "pong", "n": msg.get("n")})
