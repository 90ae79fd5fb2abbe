"""The merged view (knowledge/merged.py) against a plain model of PROTOCOL.md §4: the union of
every writer's graph, where for a functional property the most recent assertion wins and a
tie goes to the writer whose name sorts first (then the term's string). The view records a
functional property's candidates only when one (s, p) has several and reads them otherwise
from the writer graphs: random changes of several writers (values replaced, re-asserted at
another time, ties, two values of one writer, removals) and bulk loads of new writers must
leave the graph, the recorded candidates and the history's open facts as the model says."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st
from rdflib import Literal, URIRef

from pmk_net.knowledge.merged import MergedView

X = "http://x/"
FUNCTIONAL = [URIRef(X + "f"), URIRef(X + "g")]
SUBJECTS = [URIRef(X + f"s{i}") for i in range(3)]
PREDICATES = FUNCTIONAL + [URIRef(X + "p")]
WRITERS = ["a", "b", "c"]
triple = st.tuples(st.sampled_from(SUBJECTS), st.sampled_from(PREDICATES),
                   st.integers(0, 3).map(Literal) | st.sampled_from(SUBJECTS))
change = st.tuples(st.sampled_from(WRITERS + ["load"]), st.lists(st.integers(0, 9), max_size=3),
                   st.lists(st.tuples(triple, st.integers(0, 6)), max_size=4))


def expected(graphs: dict[str, dict]) -> set:
    out, cands = set(), {}
    for w, g in graphs.items():
        for t, ti in g.items():
            if t[1] in FUNCTIONAL:
                cands.setdefault(t[:2], []).append((-ti, w, str(t[2]), t))
            else:
                out.add(t)
    return out | {min(c)[3] for c in cands.values()}


def several(graphs: dict[str, dict]) -> set:
    n: dict = {}
    for g in graphs.values():
        for t in g:
            if t[1] in FUNCTIONAL:
                n[t[:2]] = n.get(t[:2], 0) + 1
    return {sp for sp, k in n.items() if k > 1}


@settings(max_examples=200, deadline=None)
@given(st.lists(change, max_size=12))
def test_the_merged_view_is_the_model_of_its_writer_graphs(changes):
    m, model, loaded = MergedView(FUNCTIONAL), {}, 0
    terms = m.terms
    for writer, drop, add in changes:
        now = max([ti for _, ti in add], default=0)
        if writer == "load":  # a writer new to the view, taken in bulk
            writer, loaded = f"new{loaded}", loaded + 1
            g = model[writer] = {}
            packed: dict[int, int] = {}
            for t, ti in add:
                k = terms.acquire_triple(t)
                if k in packed:
                    terms.release_triple(k)
                packed[k] = g[t] = ti
            m.load(writer, packed, now)
        else:
            g = model.setdefault(writer, {})
            held = sorted(g, key=str)
            gone = {held[i % len(held)] for i in drop} if held else set()
            removed = [terms.find_triple(t) for t in gone]
            for t in gone:
                del g[t]
            added = []
            for t, ti in add:
                if t not in g:
                    added.append((terms.acquire_triple(t), ti))
                elif t[1] in FUNCTIONAL and g[t] != ti:
                    added.append((terms.find_triple(t), ti))  # re-asserted: its time moves on
                g[t] = ti
            m.apply(writer, removed, added, now)
            for k in removed:  # the caller's references, let go after the view read them
                terms.release_triple(k)
        want = expected(model)
        assert set(m.graph) == want
        assert {(terms.term(sp >> 29), terms.term(sp & ((1 << 29) - 1))) for sp in m._many} == several(model)
        assert {terms.triple(k) for k in m.history._open} == want
        assert len(m.store) == len(want)
