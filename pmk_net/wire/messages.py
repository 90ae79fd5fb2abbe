"""The records of PROTOCOL.md as frozen dataclasses with symmetric msgpack codecs.

>>> from rdflib import URIRef
>>> d = Delta(agent="yumi", seq=1, time_ns=5, graph="https://w3id.org/pmk-net/world/w/graph/yumi",
...           add=((URIRef("http://a/s"), URIRef("http://a/p"), URIRef("http://a/o")),))
>>> Delta.from_msgpack(d.to_msgpack()) == d
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping

from pmk_net.errors import BadName, BadTerm, ProtocolError, UnsupportedVersion
from pmk_net.vocab import NAME_RE, PROTOCOL_VERSION
from pmk_net.wire.codec import (
    MAX_PAYLOAD, Triple, decode_keyed_triples, decode_triples, encode_triples, pack, unpack, intern_iri,
)

__all__ = [
    "Source", "Delta", "Digest", "Snapshot", "LogReply", "QueryRequest", "QueryReply",
    "QueryError", "AnswerRecord", "MAX_SNAPSHOT_PAYLOAD", "ERROR_CODES", "KeyedSnapshot", "KeyedDelta",
]

MAX_SNAPSHOT_PAYLOAD = 512 * 1024 * 1024
_INT_ONLY = {int}
ERROR_CODES = ("bad_request", "unknown_predicate", "unknown_individual", "timeout", "internal")


def _field(message: Mapping[str, Any], name: str, kind: type | tuple[type, ...], what: str) -> Any:
    if name not in message:
        raise ProtocolError(f"missing field '{name}' ({what})")
    value = message[name]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise ProtocolError(f"field '{name}' must be {what}, got {type(value).__name__}")
    return value


def _agent(message: Mapping[str, Any]) -> str:
    name = _field(message, "agent", str, "an agent name")
    if not NAME_RE.match(name):
        raise BadName("agent", name)
    return name


def _uint(message: Mapping[str, Any], name: str, what: str, minimum: int = 0) -> int:
    value = _field(message, name, int, what)
    if value < minimum or value >= 1 << 64:
        raise ProtocolError(f"field '{name}' must be {what} (>= {minimum}), got {value}")
    return value


def _vv(value: Any, name: str = "vv") -> dict[str, int]:
    if not isinstance(value, dict):
        raise ProtocolError(f"field '{name}' must be a map writer -> seq")
    out: dict[str, int] = {}
    for writer, seq in value.items():
        if not isinstance(writer, str) or not NAME_RE.match(writer):
            raise BadName("agent", writer)
        if not isinstance(seq, int) or isinstance(seq, bool) or seq < 0:
            raise ProtocolError(f"'{name}' seq of {writer} must be a non-negative integer, got {seq!r}")
        out[writer] = seq
    return out


@dataclass(frozen=True, kw_only=True)
class Source:
    """Where a delta's knowledge came from (PROTOCOL.md §4, optional)."""

    sensor: str | None = None
    algorithm: str | None = None
    note: str | None = None

    def to_wire(self) -> dict[str, str]:
        return {k: v for k, v in (("sensor", self.sensor), ("algorithm", self.algorithm), ("note", self.note)) if v is not None}

    @classmethod
    def from_wire(cls, value: Any) -> "Source | None":
        if value is None:
            return None
        if not isinstance(value, dict):
            raise ProtocolError("field 'source' must be a map")
        for key in ("sensor", "algorithm"):
            if value.get(key) is not None:
                if not isinstance(value[key], str):
                    raise ProtocolError(f"source.{key} must be an IRI string")
                intern_iri(value[key], f"source.{key}")
        if value.get("note") is not None and not isinstance(value["note"], str):
            raise ProtocolError("source.note must be a string")
        return cls(sensor=value.get("sensor"), algorithm=value.get("algorithm"), note=value.get("note"))


@dataclass(frozen=True, kw_only=True)
class Delta:
    """One change of one writer's graph (PROTOCOL.md §4): ``remove`` applies before ``add``."""

    agent: str
    seq: int
    time_ns: int
    graph: str
    add: tuple[Triple, ...] = ()
    remove: tuple[Triple, ...] = ()
    source: Source | None = None

    def to_wire(self, encoded: tuple[list, list] | None = None) -> dict[str, Any]:
        """The §4 map; ``encoded``: the §3 encodings of ``add`` and ``remove`` when the writer
        made them already (Agent.assert_facts does, to check them), so they are not made twice."""
        add, remove = encoded if encoded is not None else (encode_triples(self.add), encode_triples(self.remove))
        msg: dict[str, Any] = {"v": PROTOCOL_VERSION, "agent": self.agent, "seq": self.seq,
                               "time_ns": self.time_ns, "graph": self.graph, "add": add, "remove": remove}
        if self.source is not None:
            msg["source"] = self.source.to_wire()
        return msg

    def to_msgpack(self, encoded: tuple[list, list] | None = None) -> bytes:
        return pack(self.to_wire(encoded))

    @classmethod
    def from_wire(cls, msg: Mapping[str, Any]) -> "Delta":
        if type(msg.get("v")) is not int or msg.get("v") != PROTOCOL_VERSION:  # 1.0 and True are not 1
            raise UnsupportedVersion(msg.get("v"), PROTOCOL_VERSION)
        graph = _field(msg, "graph", str, "the writer's graph IRI")
        intern_iri(graph, "graph")
        return cls(agent=_agent(msg), seq=_uint(msg, "seq", "a sequence number", 1),
                   time_ns=_uint(msg, "time_ns", "a time in ns"), graph=graph,
                   add=decode_triples(msg.get("add", []), "add"),
                   remove=decode_triples(msg.get("remove", []), "remove"),
                   source=Source.from_wire(msg.get("source")))

    @classmethod
    def from_msgpack(cls, payload: bytes, *, limit: int = MAX_PAYLOAD) -> "Delta":
        return cls.from_wire(unpack(payload, limit=limit))


@dataclass(frozen=True, kw_only=True)
class KeyedDelta:
    """A :class:`Delta` decoded to term-table keys (knowledge/terms.py) — what a replica applies
    on the receive path, no rdflib term made: ``add_keys`` and ``remove_keys`` are (s, p, o)
    keys; the same checks and errors as :meth:`Delta.from_msgpack`. It reads as a Delta (an
    observer's ``add`` and ``remove`` are rdflib triples, decoded from the payload when first
    read); ``payload`` is the bytes it came from, which the replica's log keeps.

    >>> d = Delta(agent="yumi", seq=1, time_ns=5, graph="https://w3id.org/pmk-net/world/w/graph/yumi",
    ...           add=decode_triples([["http://a/s", "http://a/p", 0.5]], "add"))
    >>> k = KeyedDelta.from_msgpack(d.to_msgpack())
    >>> k.add_keys, k.add == d.add, k.to_delta() == d
    ((('http://a/s', 'http://a/p', '\\x020.5'),), True, True)
    """

    agent: str
    seq: int
    time_ns: int
    graph: str
    add_keys: tuple[tuple[str, str, str], ...] = ()
    remove_keys: tuple[tuple[str, str, str], ...] = ()
    source: Source | None = None
    payload: bytes = field(default=b"", compare=False, repr=False)
    wire: tuple[Any, Any] = field(default=((), ()), compare=False, repr=False)  # add, remove as sent

    @classmethod
    def from_msgpack(cls, payload: bytes, *, limit: int = MAX_PAYLOAD) -> "KeyedDelta":
        msg = unpack(payload, limit=limit)
        if type(msg.get("v")) is not int or msg.get("v") != PROTOCOL_VERSION:
            raise UnsupportedVersion(msg.get("v"), PROTOCOL_VERSION)
        graph = _field(msg, "graph", str, "the writer's graph IRI")
        intern_iri(graph, "graph")
        agent, seq = _agent(msg), _uint(msg, "seq", "a sequence number", 1)
        time_ns = _uint(msg, "time_ns", "a time in ns")
        add, remove = msg.get("add", []), msg.get("remove", [])
        add_keys = tuple(decode_keyed_triples(add, "add"))
        remove_keys = tuple(decode_keyed_triples(remove, "remove"))
        source = msg.get("source")
        return cls(agent=agent, seq=seq, time_ns=time_ns, graph=graph, add_keys=add_keys, remove_keys=remove_keys,
                   source=None if source is None else Source.from_wire(source), payload=bytes(payload),
                   wire=(add, remove))

    @cached_property
    def add(self) -> tuple[Triple, ...]:
        return decode_triples(self.wire[0], "add")

    @cached_property
    def remove(self) -> tuple[Triple, ...]:
        return decode_triples(self.wire[1], "remove")

    def to_delta(self) -> Delta:
        return Delta(agent=self.agent, seq=self.seq, time_ns=self.time_ns, graph=self.graph, add=self.add,
                     remove=self.remove, source=self.source)


@dataclass(frozen=True, kw_only=True)
class Digest:
    agent: str
    time_ns: int
    ontology: str
    vv: dict[str, int]
    hashes: dict[str, str]

    def to_msgpack(self) -> bytes:
        return pack({"v": PROTOCOL_VERSION, "agent": self.agent, "time_ns": self.time_ns,
                     "ontology": self.ontology, "vv": self.vv, "hashes": self.hashes})

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "Digest":
        msg = unpack(payload)
        hashes = _field(msg, "hashes", dict, "a map writer -> hex hash")
        for w, h in hashes.items():
            if not isinstance(h, str) or len(h) != 64 or any(c not in "0123456789abcdef" for c in h):
                raise ProtocolError(f"hash of {w!r} must be 64 lower-case hex digits")
        return cls(agent=_agent(msg), time_ns=_uint(msg, "time_ns", "a time in ns"),
                   ontology=_field(msg, "ontology", str, "the ontology's sha256"),
                   vv=_vv(msg.get("vv")), hashes=dict(hashes))


@dataclass(frozen=True, kw_only=True)
class Snapshot:
    """A whole replica. ``times`` (pmk_net extension, docs/protocol.md) gives each triple's
    assertion time, parallel to ``graphs``, so that a joiner resolves functional properties as
    the deltas' sender did."""

    agent: str
    vv: dict[str, int]
    graphs: dict[str, tuple[Triple, ...]]
    times: dict[str, tuple[int, ...]] = field(default_factory=dict)

    def to_msgpack(self) -> bytes:
        msg: dict[str, Any] = {"v": PROTOCOL_VERSION, "agent": self.agent, "vv": self.vv,
                               "graphs": {g: encode_triples(ts) for g, ts in self.graphs.items()}}
        if self.times:
            msg["times"] = {g: list(t) for g, t in self.times.items()}
        return pack(msg)

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "Snapshot":
        return cls(**_snapshot_fields(payload, decode_triples))


@dataclass(frozen=True, kw_only=True)
class KeyedSnapshot:
    """A :class:`Snapshot` decoded to term-table keys (knowledge/terms.py), no rdflib term made:
    ``graphs`` maps a graph to its (s, p, o) keys. What a replica's bulk load reads; the same
    checks and errors as :meth:`Snapshot.from_msgpack`."""

    agent: str
    vv: dict[str, int]
    graphs: dict[str, list[tuple[str, str, str]]]
    times: dict[str, tuple[int, ...]] = field(default_factory=dict)

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "KeyedSnapshot":
        return cls(**_snapshot_fields(payload, decode_keyed_triples))


def _snapshot_fields(payload: bytes, decode: Any) -> dict[str, Any]:
    msg = unpack(payload, limit=MAX_SNAPSHOT_PAYLOAD)
    graphs_in = _field(msg, "graphs", dict, "a map graph -> triples")
    graphs = {}
    for g, ts in graphs_in.items():
        if not isinstance(g, str):
            raise ProtocolError("graph names must be IRI strings")
        intern_iri(g, "graph")
        graphs[g] = decode(ts, f"graphs[{g}]")
    times: dict[str, tuple[int, ...]] = {}
    for g, ts in (msg.get("times") or {}).items():
        if g in graphs and isinstance(ts, list) and len(ts) == len(graphs[g]) \
                and set(map(type, ts)) <= _INT_ONLY:  # ints, no bool (a C-level pass)
            times[g] = tuple(ts)
    return {"agent": _agent(msg), "vv": _vv(msg.get("vv")), "graphs": graphs, "times": times}


@dataclass(frozen=True, kw_only=True)
class LogReply:
    agent: str
    deltas: tuple[Delta, ...]

    def to_msgpack(self) -> bytes:
        return pack({"v": PROTOCOL_VERSION, "agent": self.agent,
                     "deltas": [d.to_wire() for d in self.deltas]})

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "LogReply":
        msg = unpack(payload, limit=MAX_SNAPSHOT_PAYLOAD)
        deltas = _field(msg, "deltas", list, "a list of deltas")
        return cls(agent=_agent(msg), deltas=tuple(Delta.from_wire(d) if isinstance(d, dict) else _bad(d) for d in deltas))


def _bad(value: Any) -> Delta:
    raise BadTerm("a delta must be a map", value)


@dataclass(frozen=True, kw_only=True)
class QueryRequest:
    args: dict[str, Any]

    def to_msgpack(self) -> bytes:
        return pack({"v": PROTOCOL_VERSION, "args": self.args})

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "QueryRequest":
        msg = unpack(payload)
        args = msg.get("args", {})
        if not isinstance(args, dict) or not all(isinstance(k, str) for k in args):
            raise ProtocolError("field 'args' must be a map of argument name -> value")
        return cls(args=dict(args))


@dataclass(frozen=True, kw_only=True)
class QueryReply:
    predicate: str
    agent: str
    vv: dict[str, int]
    answers: list[Any]
    explanation: list[str]

    def to_wire(self) -> dict[str, Any]:
        return {"v": PROTOCOL_VERSION, "predicate": self.predicate, "agent": self.agent,
                "vv": self.vv, "answers": self.answers, "explanation": self.explanation}

    def to_msgpack(self) -> bytes:
        return pack(self.to_wire())

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "QueryReply":
        msg = unpack(payload, limit=MAX_SNAPSHOT_PAYLOAD)
        return cls(predicate=_field(msg, "predicate", str, "a predicate name"), agent=_agent(msg),
                   vv=_vv(msg.get("vv")), answers=list(_field(msg, "answers", list, "a list")),
                   explanation=[str(e) for e in msg.get("explanation", [])])


@dataclass(frozen=True, kw_only=True)
class QueryError:
    error: str
    message: str

    def to_wire(self) -> dict[str, Any]:
        return {"v": PROTOCOL_VERSION, "error": self.error, "message": self.message}

    def to_msgpack(self) -> bytes:
        return pack(self.to_wire())

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "QueryError":
        msg = unpack(payload)
        return cls(error=_field(msg, "error", str, "an error code"), message=str(msg.get("message", "")))


@dataclass(frozen=True, kw_only=True)
class AnswerRecord:
    """What an agent puts on ``answers/<agent>/<predicate>`` after each query (§5)."""

    agent: str
    predicate: str
    args: dict[str, Any]
    time_ns: int
    duration_ns: int
    reply: dict[str, Any] | None = None
    error: dict[str, Any] | None = None

    def to_msgpack(self) -> bytes:
        msg: dict[str, Any] = {"v": PROTOCOL_VERSION, "agent": self.agent, "predicate": self.predicate,
                               "args": self.args, "time_ns": self.time_ns, "duration_ns": self.duration_ns}
        if self.reply is not None:
            msg["reply"] = self.reply
        if self.error is not None:
            msg["error"] = self.error
        return pack(msg)

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "AnswerRecord":
        msg = unpack(payload, limit=MAX_SNAPSHOT_PAYLOAD)
        return cls(agent=_agent(msg), predicate=_field(msg, "predicate", str, "a predicate name"),
                   args=dict(msg.get("args") or {}), time_ns=_uint(msg, "time_ns", "a time in ns"),
                   duration_ns=_uint(msg, "duration_ns", "a duration in ns"),
                   reply=msg.get("reply"), error=msg.get("error"))
