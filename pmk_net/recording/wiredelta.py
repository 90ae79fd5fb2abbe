"""Deltas kept in their wire form, validated by the codec with a memory.

A rebuild touches every delta of a run, and most of the work of ``Delta.from_msgpack`` is
re-checking IRIs and building rdflib terms the run repeats thousands of times. Here each
distinct IRI, literal form and (agent, graph, source) envelope goes through the codec once;
triples are kept as hashable *keys* that are equal exactly when the RDF triples are equal, and
become rdflib triples only when asked (hashes, graphs, queries).

>>> from pmk_net.wire.codec import decode_triples, pack
>>> dec = WireDecoder()
>>> d = Delta(agent="a", seq=1, time_ns=5, graph="https://w3id.org/pmk-net/world/w/graph/a",
...           add=decode_triples([["http://x/s", "http://x/p", 0.5]], "add"))
>>> wd = dec.delta(d.to_msgpack())
>>> wd.add == dec.delta(pack({**d.to_wire(), "add": [["http://x/s", "http://x/p",
...     ["0.5", "http://www.w3.org/2001/XMLSchema#double"]]]})).add
True
>>> dec.to_delta(wd) == d
True
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

from rdflib.namespace import XSD

from pmk_net.errors import BadTerm, ProtocolError
from pmk_net.wire.codec import (
    Triple, decode_triple, decode_triples, encode_term, float_lexical, triple_hash, unpack,
)
from pmk_net.wire.messages import Delta, Source

__all__ = ["WireDelta", "WireDecoder", "Key", "wire_triple"]

#: (subject, predicate, tag, *object): tag is the object's wire type (float, int, bool, str, list)
Key = tuple
_U64 = 1 << 64
_DOUBLE, _BOOLEAN, _INTEGER = str(XSD.double), str(XSD.boolean), str(XSD.integer)


@dataclass(frozen=True, slots=True)
class WireDelta:
    agent: str
    seq: int
    time_ns: int
    graph: str
    add: tuple[Key, ...]
    remove: tuple[Key, ...]
    source: Source | None = None


def _native_key(o: Any) -> tuple | None:
    t = type(o)
    if t is float:
        # -0.0 equals 0.0 and NaN equals nothing in Python, not as RDF literals: those by repr
        return (float, o if o and o == o else repr(o))
    if t is int or t is bool or t is str:
        return (t, o)
    return None


def wire_triple(key: Key) -> list[Any]:
    """The §3 wire form ``[s, p, o]`` of a triple key (what :meth:`WireDecoder.keys` reads back)."""
    return [key[0], key[1], _wire_object(key[2:])]


def _wire_object(tail: tuple) -> Any:
    tag = tail[0]
    if tag is float:
        return float(tail[1]) if type(tail[1]) is str else tail[1]
    if tag is list:
        return list(tail[1:])
    return tail[1]


class WireDecoder:
    """Validate and key deltas; one per recording (its memory is the recording's vocabulary)."""

    def __init__(self) -> None:
        self._iris: set[str] = set()
        self._objects: dict[tuple, tuple] = {}  # a list-form object -> its canonical key tail
        self._envelopes: dict[tuple, Source | None] = {}
        self._triples: dict[Key, Triple] = {}

    # --- wire -> keys ---------------------------------------------------------------------
    def delta(self, payload: bytes) -> WireDelta:
        """``Delta.from_msgpack`` without the rdflib terms; raises the same errors."""
        msg = unpack(payload)
        agent, seq, t, graph, src = (msg.get("agent"), msg.get("seq"), msg.get("time_ns"),
                                     msg.get("graph"), msg.get("source"))
        if type(seq) is not int or type(t) is not int or not (1 <= seq < _U64 and 0 <= t < _U64):
            Delta.from_wire({**msg, "add": [], "remove": []})  # raises the codec's own message
            raise ProtocolError("seq and time_ns must be unsigned 64-bit integers")
        env = (agent, graph, src if src is None or type(src) is not dict else tuple(sorted(src.items())))
        try:
            source = self._envelopes[env]
        except (KeyError, TypeError):  # TypeError: an unhashable field, which the codec rejects
            source = Delta.from_wire({**msg, "add": [], "remove": []}).source
            try:
                self._envelopes[env] = source
            except TypeError:  # valid, but with an unhashable extra field: checked each time
                pass
        return WireDelta(agent, seq, t, graph, self.keys(msg.get("add", []), "add"),
                         self.keys(msg.get("remove", []), "remove"), source)

    def keys(self, values: Any, field: str) -> tuple[Key, ...]:
        if type(values) is not list:
            decode_triples(values, field)  # raises BadTerm
        iris, objects, out = self._iris, self._objects, []
        add, learn = out.append, self._learn
        for v in values:
            # the common shapes inline (this loop is most of a rebuild); the rest via _learn
            try:
                s, p, o = v
                if type(v) is not list or s not in iris or p not in iris:
                    add(learn(v))
                    continue
            except (TypeError, ValueError):  # not a 3-list, or an unhashable term
                add(learn(v))
                continue
            t = type(o)
            if t is float:
                add((s, p, float, o if o and o == o else repr(o)))
            elif t is int or t is bool or (t is str and o in iris):
                add((s, p, t, o))
            elif t is list:
                try:
                    tail = objects.get(tuple(o))
                except TypeError:
                    tail = None
                add((s, p, *tail) if tail is not None else learn(v))
            else:
                add(learn(v))
        return tuple(out)

    def _learn(self, v: Any) -> Key:
        """First sight of a triple's terms: the codec validates them (or raises BadTerm)."""
        s, p, o = decode_triple(v)
        self._iris.update((str(s), str(p)))
        raw = v[2]
        if type(raw) is str:
            self._iris.add(raw)
        canonical = encode_term(o)  # equal RDF terms have one encoding: the key's object
        tail = _native_key(canonical) or (list, *canonical)
        if type(raw) is list:
            try:
                self._objects[tuple(raw)] = tail
            except TypeError:
                raise BadTerm("not an RDF term of PROTOCOL.md §3 in object", raw) from None
        return (str(s), str(p), *tail)

    # --- keys -> rdflib -------------------------------------------------------------------
    def triple(self, key: Key) -> Triple:
        t = self._triples.get(key)
        if t is None:
            t = self._triples[key] = decode_triple([key[0], key[1], _wire_object(key[2:])])
        return t

    def hash(self, key: Key) -> int:
        """``triple_hash`` of the key's triple; the common shapes without building rdflib terms."""
        s, p, tag = key[0], key[1], key[2]
        if tag is float:
            o = f'"{float_lexical(_wire_object(key[2:]))}"^^<{_DOUBLE}>'
        elif tag is bool:
            o = f'"{"true" if key[3] else "false"}"^^<{_BOOLEAN}>'
        elif tag is int:
            o = f'"{key[3]}"^^<{_INTEGER}>'
        elif tag is str:
            o = f"<{key[3]}>"
        else:
            return triple_hash(self.triple(key))
        return int.from_bytes(hashlib.sha256(f"<{s}> <{p}> {o} .".encode("utf-8")).digest(), "big")

    def hash_sum(self, keys: Any, memo: dict[Key, int]) -> int:
        """The sum of ``hash(k)`` over ``keys`` (not reduced mod 2^256), each remembered in
        ``memo``; float objects, the bulk of a run (poses), formatted inline."""
        sha, from_bytes, hash_of, get, h = hashlib.sha256, int.from_bytes, self.hash, memo.get, 0
        suffix = f'"^^<{_DOUBLE}> .'
        for key in keys:
            v = get(key)
            if v is None:
                o = key[3] if key[2] is float else None
                if type(o) is float and o - o == 0.0:  # finite (zero and NaN are keyed by repr)
                    line = f'<{key[0]}> <{key[1]}> "{o!r}{suffix}'
                    v = from_bytes(sha(line.encode("utf-8")).digest(), "big")
                else:
                    v = hash_of(key)
                memo[key] = v
            h += v
        return h

    def to_delta(self, wd: WireDelta) -> Delta:
        return Delta(agent=wd.agent, seq=wd.seq, time_ns=wd.time_ns, graph=wd.graph,
                     add=tuple(self.triple(k) for k in wd.add),
                     remove=tuple(self.triple(k) for k in wd.remove), source=wd.source)


