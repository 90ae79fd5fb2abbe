"""The fast paths of the knowledge layer hold to the plain formulations they replaced:

- ``encode_term`` (datatype dispatch without rdflib namespace lookups or lexical regexes) gives
  what the earlier, regex-checked version gave, for any lexical form of the numeric and boolean
  datatypes, odd ones included (``"1e5"``, ``"01"``, ``"nan"``, ``" 1"``);
- the merged view's store (``CountedMemory``) answers every triple pattern as rdflib's default
  ``Memory`` store does after any sequence of adds and removes, counts its triples, and leaves
  no index entry behind once everything is removed.
"""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given, settings, strategies as st
from rdflib import Graph, Literal, URIRef
from rdflib.namespace import XSD

from pmk_net.errors import BadTerm
from pmk_net.knowledge.idstore import IdStore
from pmk_net.knowledge.store import CountedMemory
from pmk_net.wire.codec import canonical_line, decode_term, encode_term, float_lexical, triple_hash
from tests import reference

_INT = re.compile(r"[+-]?[0-9]+\Z")
_DBL = re.compile(r"([+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?|INF|-INF|\+INF|NaN)\Z")


def previous_encode_term(term):
    """encode_term as it stood before the fast path (git f28076e), for literals."""
    lex = str(term)
    if term.language is not None:
        return [lex, None, term.language]
    dt = term.datatype
    if dt is None or dt == XSD.string:
        return [lex]
    if dt == XSD.integer and _INT.match(lex) and str(int(lex)) == lex and -(1 << 63) <= int(lex) <= (1 << 64) - 1:
        return int(lex)
    if dt == XSD.double and _DBL.match(lex):
        f = {"INF": math.inf, "-INF": -math.inf, "NaN": math.nan}.get(lex)
        f = float(lex) if f is None else f
        if float_lexical(f) == lex:
            return f
    if dt == XSD.boolean and lex in ("true", "false"):
        return lex == "true"
    return [lex, str(dt)]


odd = st.sampled_from(["1e5", "01", "+1", "-0", "0", "-0.0", "nan", "NaN", "inf", "INF", "-INF", "+INF",
                       " 1", "1 ", "1_000", "1.50", ".5", "5.", "1E5", "true", "false", "1", "TRUE", "",
                       "١", "0x10", "18446744073709551616", "9223372036854775808", "-9223372036854775809"])
numbers = st.one_of(st.floats(allow_nan=False).map(repr), st.integers().map(str), odd)
datatypes = st.sampled_from([XSD.double, XSD.integer, XSD.boolean, XSD.string, XSD.decimal, XSD.float,
                             URIRef("http://example.org/dt#x")])


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))
    return type(a) is type(b) and a == b


@settings(max_examples=400, deadline=None)
@given(numbers, datatypes)
def test_encode_term_gives_what_the_regex_checked_version_gave(lex, dt):
    term = Literal(lex, datatype=dt, normalize=False)
    new, old = encode_term(term), previous_encode_term(term)
    assert _same(new, old), (lex, dt, new, old)
    s, p = "http://a/s", "http://a/p"
    assert canonical_line((URIRef(s), URIRef(p), term)) == reference.line([s, p, new])
    try:
        sent = decode_term(new)
    except BadTerm:  # ill-typed for its datatype: a receiver refuses it, and so does assert_facts
        return
    assert triple_hash((URIRef(s), URIRef(p), sent)) == triple_hash((URIRef(s), URIRef(p), term))
    # assert_facts publishes the encoding of the caller's term, and commits its decoding: the
    # bytes are those the decoded term would give
    assert _same(encode_term(sent), new)


nodes = st.sampled_from([URIRef(f"http://x/n{i}") for i in range(4)])
objs = st.one_of(nodes, st.sampled_from([Literal(1.5), Literal(1), Literal("a"), Literal("a", lang="en"),
                                         Literal(-0.0), Literal(True), Literal("a", datatype=XSD.string),
                                         Literal("1e5", datatype=XSD.double, normalize=False),
                                         Literal("a b", datatype=URIRef("http://example.org/dt#x")),
                                         Literal("x@y", lang="en-GB"), Literal(2.5), Literal("2.5")]))
triples = st.tuples(nodes, nodes, objs)
ops = st.lists(st.tuples(st.booleans(), triples), max_size=60)
patterns = st.tuples(st.one_of(st.none(), nodes), st.one_of(st.none(), nodes), st.one_of(st.none(), objs))


@settings(max_examples=300, deadline=None)
@given(ops, st.lists(patterns, min_size=1, max_size=8))
@pytest.mark.parametrize("store", [CountedMemory, IdStore])
def test_the_merged_views_stores_answer_as_rdflibs_memory_store(store, steps, asked):
    fast, plain = Graph(store=store()), Graph()
    for add, t in steps:
        for g in (fast, plain):
            g.add(t) if add else g.remove(t)
    assert len(fast) == len(plain)
    for pattern in asked + [(None, None, None)]:
        assert set(fast.triples(pattern)) == set(plain.triples(pattern)), pattern
    for pattern in asked:  # a removal by pattern, as rdflib's Graph.remove allows
        fast.remove(pattern)
        plain.remove(pattern)
        assert set(fast) == set(plain) and len(fast) == len(plain)
    fast.remove((None, None, None))
    assert len(fast) == 0 and not any(fast.store.index_sizes())
    if store is IdStore:  # every term released: none kept once no triple holds it
        assert len(fast.store.terms) == 0


langs = st.sampled_from(["en", "en-GB", "de"])
lexicals = st.one_of(numbers, st.text(max_size=12))


@settings(max_examples=300, deadline=None)
@given(lexicals, st.one_of(st.none(), datatypes), st.one_of(st.none(), langs))
def test_a_terms_key_gives_back_an_equal_term_its_string_and_its_canonical_form(lex, dt, lang):
    """The replica keeps a literal as its key only (knowledge/terms.py): the term made back from
    the key is equal to it (rdflib's ==), with the same str() and the same §6 form."""
    from pmk_net.knowledge.terms import canonical_key, key_of, term_of, text_of
    from pmk_net.wire.codec import canonical_term
    term = Literal(lex, lang=lang, normalize=False) if lang else Literal(lex, datatype=dt, normalize=False)
    key = key_of(term)
    back = term_of(key)
    assert back == term and type(back) is type(term) and str(back) == str(term) == text_of(key)
    assert canonical_key(key) == canonical_term(term)
    iri = URIRef(f"http://x/{len(lex)}")
    assert term_of(key_of(iri)) == iri and canonical_key(key_of(iri)) == canonical_term(iri)
