"""``IdStore`` (knowledge/idstore.py: the merged view's two indexes as prefixed packed columns,
issue 16, eighth round) against a plain set of rdflib triples: random adds and removals
through rdflib's Graph API and by packed ids, bulk adds (``add_packed``: a few through the
overlay, many rebuilding the columns), compaction at random points with blocks small enough
to split, and every read by each of the eight patterns (each term given or not, and terms
that are in no triple), the time each triple entered included."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st
from rdflib import Graph, Literal, URIRef

from pmk_net.knowledge import packed
from pmk_net.knowledge.idstore import IdStore

X = "http://x/"
TERMS = [URIRef(f"{X}s{i}") for i in range(4)] + [URIRef(f"{X}p{i}") for i in range(3)] + [Literal(i / 2) for i in range(4)]
IRIS = TERMS[:7]
triple = st.tuples(st.sampled_from(IRIS), st.sampled_from(IRIS), st.sampled_from(TERMS))
op = st.one_of(
    st.tuples(st.just("add"), triple),
    st.tuples(st.just("remove"), triple),
    st.tuples(st.just("remove-pattern"), st.tuples(st.sampled_from(IRIS + [None]), st.none(), st.sampled_from(TERMS + [None]))),
    st.tuples(st.just("bulk"), st.lists(triple, max_size=12)),
    st.tuples(st.just("compact"), st.sampled_from([None, 0.0])),
)
pattern = st.tuples(st.sampled_from(IRIS + [None, URIRef(X + "nowhere")]), st.sampled_from(IRIS + [None]),
                    st.sampled_from(TERMS + [None, Literal("nowhere")]))


def _matches(t, pat) -> bool:
    return all(x is None or x == y for x, y in zip(pat, t))


@settings(max_examples=200, deadline=None)
@given(st.lists(op, max_size=60), st.lists(pattern, min_size=8, max_size=8), st.sampled_from([2, 3, 8]),
       st.sampled_from([1, 4, 16]))
def test_the_store_is_a_set_of_triples_read_by_every_pattern(ops, patterns, block, overlay):
    saved = packed.BLOCK, packed.OVERLAY, packed.STEP
    packed.BLOCK, packed.OVERLAY, packed.STEP = block, overlay, 2
    try:
        store = IdStore()
        g, model, since = Graph(store=store), set(), {}
        for n, (name, a) in enumerate(ops):
            if name == "add":
                g.add(a)
                model.add(a)
                since.setdefault(a, 0)
            elif name == "remove":
                g.remove(a)
                model.discard(a)
                since.pop(a, None)
            elif name == "remove-pattern":
                g.remove(a)
                for t in [t for t in model if _matches(t, a)]:
                    model.discard(t)
                    since.pop(t)
            elif name == "bulk":  # the merged view's bulk path: packed ids, terms held, a time each
                new = [t for t in dict.fromkeys(a) if t not in model]
                ks = [store.terms.acquire_triple(t) for t in new]
                store.add_packed(ks, [n] * len(ks))
                model.update(new)
                since.update((t, n) for t in new)
            else:
                for m in (store.spo, store.pos):
                    m.compact(a)
            assert len(g) == len(model) == store.index_sizes()[0] == store.index_sizes()[1]
        for pat in patterns + [(None, None, None)]:
            assert set(g.triples(pat)) == {t for t in model if _matches(t, pat)}, pat
        for t in model:
            assert t in g and store.spo[store.terms.find_triple(t)] == since[t]
        # every term still in use is one a triple holds, each held once a triple
        uses: dict = {}
        for t in model:
            for x in t:
                uses[x] = uses.get(x, 0) + 1
        assert {store.terms.key(i): store.terms.refs[i] for i in store.terms.ids.values()} == \
            {store.terms.key(store.terms.find(x)): n for x, n in uses.items()}
    finally:
        packed.BLOCK, packed.OVERLAY, packed.STEP = saved
