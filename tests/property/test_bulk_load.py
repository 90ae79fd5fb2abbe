"""The merged view's bulk load of a writer new to it (``MergedView.load``, a late joiner's
snapshot) leaves the view exactly as adding the same triples one by one does (``apply``): the
graph, the store's indexes, the functional candidates and winners, the history's
open intervals and times, what an open view as of before still reads, and the changes handed
to the query process — on generated views that other writers filled first (shared triples,
functional values in conflict, a writer with two values of one functional property)."""

from __future__ import annotations

from collections import Counter

from hypothesis import given, settings, strategies as st
from rdflib import Literal, URIRef

from pmk_net.knowledge.merged import MergedView

X = "http://x/"
FUNCTIONAL = [URIRef(X + "f"), URIRef(X + "g")]
SUBJECTS = [URIRef(X + f"s{i}") for i in range(3)]
PREDICATES = FUNCTIONAL + [URIRef(X + "p"), URIRef(X + "q")]
triple = st.tuples(st.sampled_from(SUBJECTS), st.sampled_from(PREDICATES),
                   st.integers(0, 3).map(Literal) | st.sampled_from(SUBJECTS))
graph = st.dictionaries(triple, st.integers(0, 20), max_size=10)


def _build(before: list[tuple[str, dict]], writer: str, new: dict, now: int, bulk: bool):
    m = MergedView(FUNCTIONAL)
    m.changes = []
    for w, g in before:
        m.apply(w, [], [(m.terms.acquire_triple(t), ti) for t, ti in g.items()], max(g.values(), default=0))
    view = m.as_of()
    was = set(m.graph)
    m.changes = []
    packed = {m.terms.acquire_triple(t): ti for t, ti in new.items()}
    if bulk:
        m.load(writer, packed, now)
    else:
        m.apply(writer, [], list(packed.items()), now)
    seen = set(view.graph)
    view.close()
    return m, was, seen


def _state(m: MergedView):
    h = m.history
    # the closed intervals as a multiset: the (s, p) resolved at one flush close in set order
    return (set(m.graph), m.store.spo, m.store.pos, len(m.store), m._many, m.graphs,
            dict(h._open), Counter(h._order), h._closed, Counter(m.changes), {k: m.terms.refs[i] for k, i in m.terms.ids.items()})


@settings(max_examples=120, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["a", "c"]), graph), max_size=3), st.sampled_from(["b", "d"]), graph,
       st.integers(0, 25))
def test_a_bulk_load_is_the_same_view_as_one_triple_at_a_time(before, writer, new, now):
    one, was1, seen1 = _build(before, writer, new, now, bulk=False)
    bulk, was2, seen2 = _build(before, writer, new, now, bulk=True)
    assert _state(bulk) == _state(one)
    assert seen1 == was1 and seen2 == was2  # a view opened before reads the graph as it was
