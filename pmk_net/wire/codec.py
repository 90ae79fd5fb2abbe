"""RDF terms on the wire (PROTOCOL.md §3) and their canonical lines (§6).

>>> from rdflib import URIRef, Literal
>>> decode_term(0.1)
rdflib.term.Literal('0.1', datatype=rdflib.term.URIRef('http://www.w3.org/2001/XMLSchema#double'))
>>> encode_term(decode_term(["glass", None, "en"]))
['glass', None, 'en']
>>> canonical_line((URIRef("http://a/s"), URIRef("http://a/p"), Literal('say "hi"')))
'<http://a/s> <http://a/p> "say \\\\"hi\\\\"" .'
"""

from __future__ import annotations

import hashlib
import math
import re
from typing import Any, Iterable, Tuple, Union

import msgpack
from rdflib import BNode, Literal, URIRef
from rdflib.namespace import XSD

from pmk_net.errors import BadTerm, PayloadTooLarge, ProtocolError, UnsupportedVersion
from pmk_net.vocab import PROTOCOL_VERSION

__all__ = [
    "Term", "Triple", "encode_term", "decode_term", "encode_triple", "decode_triple",
    "canonical_term", "canonical_line", "triple_hash", "hex256", "MOD", "pack", "unpack",
    "float_lexical", "MAX_PAYLOAD", "intern_iri", "number_literal", "decode_key", "decode_keyed_triples",
]

Term = Union[URIRef, Literal]
Triple = Tuple[URIRef, URIRef, Term]

MOD = 1 << 256
_sha256 = hashlib.sha256
#: default size limit of one payload; snapshots and log replies are allowed more
MAX_PAYLOAD = 8 * 1024 * 1024

_IRI_RE = re.compile(r"[A-Za-z][A-Za-z0-9+.\-]*:[^\s<>\"{}|\\^`]*\Z")
_LANG_RE = re.compile(r"[A-Za-z]{1,8}(-[A-Za-z0-9]{1,8})*\Z")
_INT64 = (-(1 << 63), (1 << 64) - 1)
_LEXICAL_CHECKS = {
    XSD.integer: re.compile(r"[+-]?[0-9]+\Z"),
    XSD.double: re.compile(r"([+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?|INF|-INF|\+INF|NaN)\Z"),
    XSD.float: re.compile(r"([+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?|INF|-INF|\+INF|NaN)\Z"),
    XSD.decimal: re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)\Z"),
    XSD.boolean: re.compile(r"(true|false|1|0)\Z"),
}
_TRUE = Literal("true", datatype=XSD.boolean, normalize=False)
_FALSE = Literal("false", datatype=XSD.boolean, normalize=False)
# namespace attribute access costs ~1.5 µs in rdflib: the datatypes of the hot paths, once
_XSD_DOUBLE, _XSD_INTEGER, _XSD_STRING, _XSD_BOOLEAN = XSD.double, XSD.integer, XSD.string, XSD.boolean
_INTEGER_RE = _LEXICAL_CHECKS[_XSD_INTEGER]
_SPECIAL_FLOATS = {"INF": math.inf, "-INF": -math.inf, "NaN": math.nan}
_IRI_CACHE: dict[str, URIRef] = {}
_IRI_CACHE_MAX = 200_000


def number_literal(lexical: str, datatype: URIRef, value: int | float) -> Literal:
    """A numeric Literal built without rdflib re-parsing a lexical form we produced ourselves
    (decoding is the hot path of every delta). tests/unit/test_wire.py holds it equal to
    ``Literal(lexical, datatype=datatype, normalize=False)``."""
    inst = str.__new__(Literal, lexical)
    inst._language = None
    inst._datatype = datatype
    inst._value = value
    inst._ill_typed = False
    return inst


_number_literal = number_literal


def float_lexical(value: float) -> str:
    """The lexical form §6 gives a native float: Python's repr, INF/-INF/NaN for the specials."""
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(value)


def intern_iri(value: str, role: str = "IRI") -> URIRef:
    """The decoder's own URIRef for an absolute IRI; :class:`BadTerm` naming ``role`` if it is
    not one. Sets and dicts keyed by these find the terms of decoded deltas by identity,
    skipping ``URIRef.__eq__``.

    >>> intern_iri("http://a/s") is intern_iri("http://a/s")
    True
    """
    cached = _IRI_CACHE.get(value)
    if cached is not None:
        return cached
    if value.startswith("_:"):
        raise BadTerm(f"blank node in {role} (deltas carry no blank nodes; give the node an IRI)", value)
    if not _IRI_RE.match(value):
        raise BadTerm(f"{role} is not an absolute IRI", value)
    iri = URIRef(value)
    if len(_IRI_CACHE) >= _IRI_CACHE_MAX:
        _IRI_CACHE.clear()
    _IRI_CACHE[value] = iri
    return iri


def decode_term(value: Any, role: str = "object") -> Term:
    """A msgpack value of §3 → an rdflib term; :class:`BadTerm` when it breaks §3."""
    if isinstance(value, str):
        return intern_iri(value, role)
    if isinstance(value, bool):
        return _TRUE if value else _FALSE
    if isinstance(value, int):
        return _number_literal(str(value), _XSD_INTEGER, value)
    if isinstance(value, float):
        return _number_literal(float_lexical(value), _XSD_DOUBLE, value)
    if isinstance(value, (list, tuple)) and 1 <= len(value) <= 3 and isinstance(value[0], str):
        lex = value[0]
        if len(value) == 1:
            return Literal(lex)
        if len(value) == 2 and isinstance(value[1], str):
            dt = intern_iri(value[1], "datatype")
            if dt == XSD.string:
                return Literal(lex)
            check = _LEXICAL_CHECKS.get(dt)
            if check is not None and not check.match(lex):
                raise BadTerm(f"ill-typed literal for {dt}", lex)
            return Literal(lex, datatype=dt, normalize=False)
        if len(value) == 3 and value[1] is None and isinstance(value[2], str):
            if not _LANG_RE.match(value[2]):
                raise BadTerm("bad language tag", value[2])
            return Literal(lex, lang=value[2], normalize=False)
    raise BadTerm(f"not an RDF term of PROTOCOL.md §3 in {role}", value)


_VALID_IRIS: set[str] = set()


def _check_iri(value: str, role: str) -> str:
    """``value`` if an absolute IRI (as :func:`intern_iri` checks it, same errors), no URIRef made."""
    if value in _VALID_IRIS:
        return value
    if value.startswith("_:"):
        raise BadTerm(f"blank node in {role} (deltas carry no blank nodes; give the node an IRI)", value)
    if not _IRI_RE.match(value):
        raise BadTerm(f"{role} is not an absolute IRI", value)
    if len(_VALID_IRIS) >= _IRI_CACHE_MAX:
        _VALID_IRIS.clear()
    _VALID_IRIS.add(value)
    return value


_STRING_IRI, _KIND_OF = str(_XSD_STRING), {str(_XSD_DOUBLE): "\x02", str(_XSD_INTEGER): "\x03",
                                           str(_XSD_BOOLEAN): "\x04"}
_LEXICAL_TEXT = {str(dt): check for dt, check in _LEXICAL_CHECKS.items()}


def decode_key(value: Any, role: str = "object") -> str:
    """A msgpack value of §3 → the term-table key (knowledge/terms.py) of the term
    :func:`decode_term` makes of it, without making it; the same :class:`BadTerm` when it breaks
    §3. tests/property/test_keyed_snapshot.py holds ``decode_key(v) == key_of(decode_term(v))``."""
    if type(value) is str:
        return _check_iri(value, role)
    if type(value) is float:
        return "\x02" + float_lexical(value)
    if isinstance(value, bool):
        return "\x04true" if value else "\x04false"
    if isinstance(value, int):
        return "\x03" + str(value)
    if isinstance(value, float):
        return "\x02" + float_lexical(value)
    if isinstance(value, str):
        return _check_iri(value, role)
    if isinstance(value, (list, tuple)) and 1 <= len(value) <= 3 and isinstance(value[0], str):
        lex = value[0]
        if len(value) == 1:
            return "\x01" + lex
        if len(value) == 2 and isinstance(value[1], str):
            dt = _check_iri(value[1], "datatype")
            if dt == _STRING_IRI:
                return "\x01" + lex
            check = _LEXICAL_TEXT.get(dt)
            if check is not None and not check.match(lex):
                raise BadTerm(f"ill-typed literal for {dt}", lex)
            kind = _KIND_OF.get(dt)
            return kind + lex if kind is not None else f"\x06{dt} {lex}"
        if len(value) == 3 and value[1] is None and isinstance(value[2], str):
            if not _LANG_RE.match(value[2]):
                raise BadTerm("bad language tag", value[2])
            return f"\x05{value[2]}@{lex}"
    raise BadTerm(f"not an RDF term of PROTOCOL.md §3 in {role}", value)


def decode_keyed_triples(values: Any, field: str) -> list[tuple[str, str, str]]:
    """:func:`decode_triples` to term-table keys: the same checks and errors, no rdflib term."""
    if not isinstance(values, (list, tuple)):
        raise BadTerm(f"'{field}' must be a list of triples", values)
    out = []
    append, valid, key = out.append, _VALID_IRIS, decode_key
    for value in values:
        if type(value) is not list or len(value) != 3:
            if not isinstance(value, (list, tuple)) or len(value) != 3:
                raise BadTerm("a triple must be a list [s, p, o]", value)
        s, p, o = value
        if type(s) is not str or s not in valid:
            if not isinstance(s, str):
                raise BadTerm("subject must be an IRI (a literal cannot be a subject)", s)
            if not isinstance(p, str):
                raise BadTerm("predicate must be an IRI", p)
            _check_iri(s, "subject")
        if type(p) is not str or p not in valid:
            if not isinstance(p, str):
                raise BadTerm("predicate must be an IRI", p)
            _check_iri(p, "predicate")
        # the common objects inline (a finite float: a pose; an IRI met before), as decode_key
        if type(o) is float and o - o == 0.0:
            append((s, p, "\x02" + repr(o)))
        elif type(o) is str and o in valid:
            append((s, p, o))
        else:
            append((s, p, key(o)))
    return out


def encode_term(term: Term) -> Any:
    """An rdflib term → its msgpack value; native numbers where the lexical form allows it."""
    if type(term) is URIRef:
        return str(term)
    if isinstance(term, URIRef):
        return str(term)
    if isinstance(term, BNode):
        raise BadTerm("blank node (deltas carry no blank nodes)", str(term))
    if not isinstance(term, Literal):
        raise BadTerm("not an RDF term", term)
    lex = str(term)
    lang = term.language
    if lang is not None:
        return [lex, None, lang]
    dt = term.datatype
    if dt is None or dt == _XSD_STRING:
        return [lex]
    if dt == _XSD_DOUBLE:
        # a lexical form that a float's repr (or INF/-INF/NaN) gives back exactly: native
        f = _SPECIAL_FLOATS.get(lex)
        if f is None:
            try:
                f = float(lex)
            except ValueError:
                return [lex, str(dt)]
        if float_lexical(f) == lex:
            return f
    elif dt == _XSD_INTEGER:
        if _INTEGER_RE.match(lex) and str(int(lex)) == lex and _INT64[0] <= int(lex) <= _INT64[1]:
            return int(lex)
    elif dt == _XSD_BOOLEAN and lex in ("true", "false"):
        return lex == "true"
    return [lex, str(dt)]


def decode_triple(value: Any) -> Triple:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise BadTerm("a triple must be a list [s, p, o]", value)
    s, p, o = value
    if not isinstance(s, str):
        raise BadTerm("subject must be an IRI (a literal cannot be a subject)", s)
    if not isinstance(p, str):
        raise BadTerm("predicate must be an IRI", p)
    return (intern_iri(s, "subject"), intern_iri(p, "predicate"), decode_term(o, "object"))  # type: ignore[return-value]


def encode_triple(triple: Triple) -> list[Any]:
    s, p, o = triple
    if not isinstance(s, URIRef) or not isinstance(p, URIRef):
        raise BadTerm("subject and predicate must be IRIs", (s, p))
    return [str(s), str(p), encode_term(o)]


def _quote(lex: str) -> str:
    return '"' + lex.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\r", "\\r") + '"'


def canonical_term(term: Term) -> str:
    if type(term) is URIRef or isinstance(term, URIRef):
        return f"<{term}>"
    if isinstance(term, Literal):
        lang = term.language
        if lang is not None:
            return f"{_quote(str(term))}@{lang}"
        dt = term.datatype
        if dt is None or dt == _XSD_STRING:
            return _quote(str(term))
        return f"{_quote(str(term))}^^<{dt}>"
    raise BadTerm("not an RDF term", term)


def canonical_line(triple: Triple) -> str:
    """The §6 line of a triple: ``S P O .`` with single spaces, no newline."""
    s, p, o = triple
    return f"{canonical_term(s)} {canonical_term(p)} {canonical_term(o)} ."


def triple_hash(triple: Triple) -> int:
    """SHA-256 of the canonical line as an integer: a graph's hash is the sum of these mod 2^256."""
    s, p, o = triple
    line = f"{canonical_term(s)} {canonical_term(p)} {canonical_term(o)} ."
    return int.from_bytes(_sha256(line.encode("utf-8")).digest(), "big")


def hex256(value: int) -> str:
    return format(value % MOD, "064x")


def pack(message: dict[str, Any]) -> bytes:
    return msgpack.packb(message, use_bin_type=True)


def unpack(payload: bytes | bytearray | memoryview, *, limit: int = MAX_PAYLOAD) -> dict[str, Any]:
    """Decode one payload: a msgpack map with ``"v": 1``; :class:`ProtocolError` otherwise."""
    size = len(payload)
    if size > limit:
        raise PayloadTooLarge(size, limit)
    try:
        message = msgpack.unpackb(bytes(payload), raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types on garbage
        raise ProtocolError(f"payload is not valid msgpack ({type(exc).__name__}: {exc})") from None
    if not isinstance(message, dict):
        raise ProtocolError(f"payload must be a msgpack map, got {type(message).__name__}")
    if "v" not in message:
        raise ProtocolError("payload has no 'v' field (expected \"v\": 1)")
    if type(message["v"]) is not int or message["v"] != PROTOCOL_VERSION:  # 1.0 and True are not 1
        raise UnsupportedVersion(message["v"], PROTOCOL_VERSION)
    return message


def decode_triples(values: Any, field: str) -> tuple[Triple, ...]:
    if not isinstance(values, (list, tuple)):
        raise BadTerm(f"'{field}' must be a list of triples", values)
    return tuple(decode_triple(v) for v in values)


def encode_triples(triples: Iterable[Triple]) -> list[list[Any]]:
    return [encode_triple(t) for t in triples]
