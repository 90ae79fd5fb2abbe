"""Interned terms: each RDF term of a replica once, as a compact key string, with an int id; the
rdflib term is made only when a reader asks for it (and kept in a bounded cache).

A key is the term's own string for an IRI (an absolute IRI starts with a letter), and for a
literal a control character naming its kind, then the rest: ``\\x01lex`` a plain literal,
``\\x02lex`` xsd:double, ``\\x03lex`` xsd:integer, ``\\x04lex`` xsd:boolean, ``\\x05lang@lex`` a
language-tagged one, ``\\x06datatype lex`` any other datatype (an IRI holds no space, a language
tag no ``@``). Two terms that rdflib holds equal have one key (lexical form, datatype and
language compared as strings, as rdflib's ``Literal.__eq__`` does, bar the case of a language
tag), and :func:`canonical_key` gives the §6 form of a key without making the term.

>>> from rdflib import Literal, URIRef
>>> t = TermTable()
>>> i = t.acquire(Literal(0.5)); t.acquire(Literal(0.5)) == i, t.key(i), t.term(i)
(True, '\\x020.5', rdflib.term.Literal('0.5', datatype=rdflib.term.URIRef('http://www.w3.org/2001/XMLSchema#double')))
>>> canonical_key(t.key(i)), t.find(Literal("0.5")) is None
('"0.5"^^<http://www.w3.org/2001/XMLSchema#double>', True)
>>> t.release(i); t.release(i); len(t), t.find(Literal(0.5))
(0, None)
"""

from __future__ import annotations

import hashlib
from array import array
from typing import Any

from rdflib import Literal, URIRef
from rdflib.namespace import XSD

from pmk_net.errors import BadTerm
from pmk_net.wire.codec import float_lexical, intern_iri, number_literal

__all__ = ["TermTable", "Copied", "key_of", "term_of", "text_of", "canonical_key", "key_hash", "BITS", "MASK", "pack",
           "unpack"]

_sha256 = hashlib.sha256
_DOUBLE, _INTEGER, _BOOLEAN, _STRING = XSD.double, XSD.integer, XSD.boolean, XSD.string
_KIND = {_DOUBLE: "\x02", _INTEGER: "\x03", _BOOLEAN: "\x04"}
_DT_OF = {"\x02": _DOUBLE, "\x03": _INTEGER, "\x04": _BOOLEAN}
_STRING_TEXT = str(_STRING)
_DT_TEXT = {"\x02": f"^^<{_DOUBLE}>", "\x03": f"^^<{_INTEGER}>", "\x04": f"^^<{_BOOLEAN}>"}

#: bits of each id in a packed triple: (s << 2·BITS) | (p << BITS) | o, 87 bits, a 36-byte int
BITS = 29
_MASK = MASK = (1 << BITS) - 1


def pack(s: int, p: int, o: int) -> int:
    return (s << (2 * BITS)) | (p << BITS) | o


def unpack(t: int) -> tuple[int, int, int]:
    return t >> (2 * BITS), (t >> BITS) & _MASK, t & _MASK


def key_of(term: Any) -> str | None:
    """The key of an rdflib term; None for what a replica cannot hold (a blank node, a variable)."""
    if type(term) is URIRef:
        return str(term)
    if isinstance(term, Literal):
        lex = str(term)
        lang = term._language
        if lang:
            return f"\x05{lang}@{lex}"
        dt = term._datatype
        if dt is None:
            return "\x01" + lex
        kind = _KIND.get(dt)
        return kind + lex if kind is not None else f"\x06{dt} {lex}"
    if isinstance(term, URIRef):
        return str(term)
    return None


def term_of(key: str) -> Any:
    """The rdflib term of a key, equal to the one it was made from."""
    kind = key[:1]
    if kind > "\x06" or not kind:
        try:
            return intern_iri(key)
        except BadTerm:  # a relative IRI that a reader put in a graph of its own
            return URIRef(key)
    if kind == "\x02":
        lex = key[1:]
        try:
            value = float(lex)
        except ValueError:
            value = None
        if value is not None and float_lexical(value) == lex:  # what the decoder makes of a float
            return number_literal(lex, _DOUBLE, value)
    elif kind == "\x01":
        return Literal(key[1:])
    if kind == "\x05":
        lang, _, lex = key[1:].partition("@")
        return Literal(lex, lang=lang, normalize=False)
    if kind == "\x06":
        dt, _, lex = key[1:].partition(" ")
        return Literal(lex, datatype=URIRef(dt), normalize=False)
    return Literal(key[1:], datatype=_DT_OF[kind], normalize=False)


def text_of(key: str) -> str:
    """``str()`` of a key's term (an IRI, or a literal's lexical form), without making it."""
    kind = key[:1]
    if kind > "\x06" or not kind:
        return key
    if kind == "\x05":
        return key.partition("@")[2]
    if kind == "\x06":
        return key.partition(" ")[2]
    return key[1:]


def _quote(lex: str) -> str:
    return '"' + lex.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\r", "\\r") + '"'


def canonical_key(key: str) -> str:
    """The §6 form of a key's term (``wire.codec.canonical_term`` of it)."""
    kind = key[:1]
    if kind > "\x06" or not kind:
        return f"<{key}>"
    if kind == "\x01":
        return _quote(key[1:])
    if kind == "\x05":
        lang, _, lex = key[1:].partition("@")
        return f"{_quote(lex)}@{lang}"
    if kind == "\x06":
        dt, _, lex = key[1:].partition(" ")
        return _quote(lex) if dt == _STRING_TEXT else f"{_quote(lex)}^^<{dt}>"
    return _quote(key[1:]) + _DT_TEXT[kind]


def key_hash(s: str, p: str, o: str) -> int:
    """``wire.codec.triple_hash`` of the triple of three keys, without making its terms.

    >>> from rdflib import Literal, URIRef
    >>> from pmk_net.wire.codec import triple_hash
    >>> t = (URIRef("http://x/s"), URIRef("http://x/p"), Literal('say "hi"', lang="en"))
    >>> key_hash(*map(key_of, t)) == triple_hash(t)
    True
    """
    line = f"{canonical_key(s)} {canonical_key(p)} {canonical_key(o)} ."
    return int.from_bytes(_sha256(line.encode("utf-8")).digest(), "big")


class TermTable:
    """Key ↔ id for the terms in use, each with a count of its holders: a term whose count
    falls to zero is forgotten and its id given to the next new term (a long run of pose
    updates would otherwise keep every value it ever saw). Also a bounded cache of the rdflib
    terms made for readers. Not thread-safe for writing; reading a term of an id in use is
    safe from any thread."""

    def __init__(self, cache: int = 20_000) -> None:
        #: key -> id: its value is the one int object of that id, which whatever else holds ids
        #: as objects (the functional candidates) holds too (the store's indexes are packed columns)
        self.ids: dict[str, int] = {}
        self.keys: list[str | None] = []
        #: id -> its holders, 4 B an id (a list's slot is 8)
        self.refs = array("i")
        self._free: list[int] = []  # freed ids: the int objects ``ids`` held
        #: id -> its rdflib term: every IRI read, and up to ``cache`` literals
        self._made: dict[int, Any] = {}
        self._cache = cache

    def __len__(self) -> int:
        """Terms in use."""
        return len(self.ids)

    def acquire(self, term: Any) -> int:
        """The id of ``term``, interned if new, with one more holder."""
        key = key_of(term)
        if key is None:
            raise TypeError(f"not a term a replica holds: {term!r}")
        return self.acquire_key(key, term)

    def acquire_key(self, key: str, term: Any = None) -> int:
        i = self.ids.get(key)
        if i is not None:
            self.refs[i] += 1
            return i
        if self._free:
            i = self._free.pop()
            self.keys[i], self.refs[i] = key, 1
        else:
            i = len(self.keys)
            if i > _MASK:
                raise OverflowError(f"more than {_MASK + 1} terms in use")
            self.keys.append(key)
            self.refs.append(1)
        self.ids[key] = i
        if term is not None:
            self._keep(i, term)
        return i

    def room(self, n: int) -> bool:
        """True if ``n`` new terms would take the ids ``len(keys)`` on, in order (no freed id to
        reuse, and under the cap): a bulk load may then append them itself."""
        return not self._free and len(self.keys) + n <= _MASK + 1

    def release(self, i: int) -> None:
        """One holder fewer of id ``i``; at none the term is forgotten."""
        n = self.refs[i] - 1
        self.refs[i] = n
        if n == 0:
            i = self.ids.pop(self.keys[i])  # (its one int object, for the id's next term)
            self.keys[i] = None
            self._made.pop(i, None)
            self._free.append(i)

    def find_triple(self, t: Any) -> int | None:
        """The packed ids of a triple of terms all in use, else None."""
        ids = self.ids
        s = ids.get(key_of(t[0]))  # type: ignore[arg-type]
        if s is None:
            return None
        p = ids.get(key_of(t[1]))  # type: ignore[arg-type]
        if p is None:
            return None
        o = ids.get(key_of(t[2]))  # type: ignore[arg-type]
        if o is None:
            return None
        return (s << (2 * BITS)) | (p << BITS) | o

    def acquire_triple(self, t: Any) -> int:
        """The packed ids of a triple of terms, each with one more holder."""
        acquire = self.acquire
        return (acquire(t[0]) << (2 * BITS)) | (acquire(t[1]) << BITS) | acquire(t[2])

    def retain_triple(self, k: int) -> int:
        """One more holder of each term of packed ids in use; returns ``k``."""
        refs = self.refs
        refs[k >> (2 * BITS)] += 1
        refs[(k >> BITS) & _MASK] += 1
        refs[k & _MASK] += 1
        return k

    def release_triple(self, k: int) -> None:
        self.release(k >> (2 * BITS))
        self.release((k >> BITS) & _MASK)
        self.release(k & _MASK)

    def triple(self, k: int) -> tuple:
        """The rdflib triple of packed ids."""
        term = self.term
        return term(k >> (2 * BITS)), term((k >> BITS) & _MASK), term(k & _MASK)

    def text(self, i: int) -> str:
        return text_of(self.keys[i])  # type: ignore[arg-type]

    def copied(self, packed: Any) -> "Copied":
        """``packed`` (triples of ids), readable as rdflib triples from any thread while this
        table moves on: the keys are copied now (one C-level list copy), the terms made when read."""
        return Copied(list(packed), list(self.keys))

    def find(self, term: Any) -> int | None:
        """The id of ``term`` if in use, else None (nothing is added)."""
        key = key_of(term)
        return None if key is None else self.ids.get(key)

    def key(self, i: int) -> str:
        return self.keys[i]  # type: ignore[return-value]

    def term(self, i: int) -> Any:
        t = self._made.get(i)
        if t is None:
            key = self.keys[i]
            t = term_of(key)  # type: ignore[arg-type]
            if key[:1] > "\x06":  # an IRI: few and read often (subjects, predicates), kept while used
                self._made[i] = t
            else:
                self._keep(i, t)
        return t

    def _keep(self, i: int, term: Any) -> None:
        made = self._made
        if len(made) < self._cache:  # when full, the terms made stay until theirs are released:
            made[i] = term          # a scan wider than the cache still finds most of it


class Copied:
    """A list of rdflib triples made lazily from packed ids and a copy of the keys they name."""

    def __init__(self, packed: list[int], keys: list[str | None]) -> None:
        self._packed, self._keys, self._made = packed, keys, {}

    def _term(self, i: int) -> Any:
        t = self._made.get(i)
        if t is None:
            t = self._made[i] = term_of(self._keys[i])  # type: ignore[arg-type]
        return t

    def triple(self, k: int) -> tuple:
        term = self._term
        return term(k >> (2 * BITS)), term((k >> BITS) & _MASK), term(k & _MASK)

    def __len__(self) -> int:
        return len(self._packed)

    def __iter__(self) -> Any:
        return map(self.triple, self._packed)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self.triple(k) for k in self._packed[i]]
        return self.triple(self._packed[i])
