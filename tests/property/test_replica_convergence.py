"""Any interleaving, duplication and reordering of the same deltas gives replicas with equal
hashes and isomorphic graphs; the incremental hash equals one recomputed from scratch."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule
from rdflib.compare import isomorphic
from rdflib import Graph, Literal, URIRef
from rdflib.namespace import XSD

from pmk_net.knowledge import FactHistory, Replica
from pmk_net.vocab import PMK
from pmk_net.wire.codec import encode_triple, hex256, triple_hash
from pmk_net.wire.messages import KeyedSnapshot
from tests import reference

W = "prop"
SUBJECTS = [URIRef(f"https://w3id.org/pmk-net/world/prop/o{i}") for i in range(4)]
FUNCTIONAL = [PMK.positionX]
facts = st.tuples(st.sampled_from(SUBJECTS), st.sampled_from([PMK.positionX, PMK.note, PMK.on]),
                  st.integers(0, 5)).map(
    lambda t: (t[0], t[1], Literal(repr(float(t[2])), datatype=XSD.double) if t[1] == PMK.positionX
               else (SUBJECTS[t[2] % 4] if t[1] == PMK.on else Literal(f"v{t[2]}"))))


@st.composite
def histories(draw):
    """Deltas of three writers, each a list of (add, remove) steps, with times."""
    out = []
    for name in ("alpha", "beta", "gamma"):
        w = Replica(W, name, functional=FUNCTIONAL)
        for _ in range(draw(st.integers(0, 6))):
            held = sorted(w.triples(name), key=str)
            remove = draw(st.lists(st.sampled_from(held), max_size=2)) if held else []
            add = draw(st.lists(facts, max_size=3))
            out.append(w.commit(add=add, remove=remove, time_ns=draw(st.integers(1, 50))))
    return out


def apply_all(deltas) -> Replica:
    r = Replica(W, "observer", functional=FUNCTIONAL)
    for d in deltas:
        r.offer(d)
    return r


@settings(max_examples=150, deadline=None)
@given(histories(), st.randoms(use_true_random=False), st.integers(0, 10))
def test_any_delivery_order_with_duplicates_converges(deltas, rnd, dups):
    in_order = apply_all(deltas)
    shuffled = list(deltas) + [rnd.choice(deltas) for _ in range(dups)] if deltas else []
    rnd.shuffle(shuffled)
    other = apply_all(shuffled)
    assert other.vv() == in_order.vv()
    assert other.hashes() == in_order.hashes()
    for writer in in_order.vv():
        g1, g2 = Graph(), Graph()
        for t in in_order.triples(writer):
            g1.add(t)
        for t in other.triples(writer):
            g2.add(t)
        assert isomorphic(g1, g2)
        assert other.hashes()[writer] == reference.graph_hash([encode_triple(t) for t in other.triples(writer)])
    assert set(other.merged.graph) == set(in_order.merged.graph)


def assert_terms_counted(r: Replica) -> None:
    """The replica's term table holds exactly the terms of its writer graphs, of its history's
    closed intervals and of its functional predicates (held for good), each with one reference
    per place it is used: no term is freed while a triple holds it, and none outlives its last
    holder."""
    from collections import Counter
    uses = Counter(r.terms.key(i) for i in r.merged.functional_ids)
    for writer in r.writers:
        for t in r.triples(writer):
            uses.update(r.terms.key(r.terms.find(x)) for x in t)
    for fact, _, end in r.history.all():
        if end is not None:
            uses.update(r.terms.key(r.terms.find(x)) for x in fact)
    held = {k: r.terms.refs[i] for k, i in r.terms.ids.items()}
    assert held == dict(uses)


class ReplicaMachine(RuleBasedStateMachine):
    """A writer and a reader under arbitrary delivery; the hash is always the from-scratch one."""

    def __init__(self):
        super().__init__()
        self.writer = Replica(W, "alpha", functional=FUNCTIONAL)
        self.reader = Replica(W, "reader", functional=FUNCTIONAL)
        # a history that forgets its oldest intervals: what they held is let go
        self.capped = Replica(W, "capped", functional=FUNCTIONAL, history=FactHistory(max_closed=3))
        self.outbox = []

    @rule(add=st.lists(facts, max_size=3), n_remove=st.integers(0, 2), t=st.integers(1, 100))
    def write(self, add, n_remove, t):
        remove = sorted(self.writer.triples("alpha"), key=str)[:n_remove]
        self.outbox.append(self.writer.commit(add=add, remove=remove, time_ns=t))

    @rule(data=st.data())
    def deliver(self, data):
        if self.outbox:
            d = data.draw(st.sampled_from(self.outbox))
            self.reader.offer(d)

    @rule()
    def deliver_all(self):
        for d in reversed(self.outbox):
            self.reader.offer(d)
            self.capped.offer(d)

    @rule()
    def late_joiner(self):
        """A replica that loads the reader's snapshot equals it (hashes, merged graph, terms)."""
        late = Replica(W, "late", functional=FUNCTIONAL)
        late.load_snapshot(self.reader.snapshot())
        assert late.hashes() == self.reader.hashes()
        assert set(late.merged.graph) == set(self.reader.merged.graph)
        assert_terms_counted(late)
        # the agent's path: the snapshot's bytes decoded straight to term keys, loaded in bulk
        keyed = Replica(W, "late", functional=FUNCTIONAL)
        keyed.load_snapshot(KeyedSnapshot.from_msgpack(self.reader.snapshot().to_msgpack()))
        assert keyed.hashes() == self.reader.hashes()
        assert set(keyed.merged.graph) == set(self.reader.merged.graph)
        assert len(keyed.terms) == len(late.terms)
        assert_terms_counted(keyed)

    @invariant()
    def terms_are_counted(self):
        for r in (self.writer, self.reader, self.capped):
            assert_terms_counted(r)

    @invariant()
    def hash_is_incremental_and_exact(self):
        for r in (self.writer, self.reader):
            for writer, h in r.hashes().items():
                assert h == hex256(sum(triple_hash(t) for t in r.triples(writer)))

    @invariant()
    def reader_never_ahead_and_equal_when_caught_up(self):
        assert self.reader.seq("alpha") <= self.writer.seq("alpha")
        if self.reader.seq("alpha") == self.writer.seq("alpha"):
            assert self.reader.hashes() == self.writer.hashes()
            assert set(self.reader.merged.graph) == set(self.writer.merged.graph)


ReplicaMachine.TestCase.settings = settings(max_examples=60, stateful_step_count=30, deadline=None)
TestReplicaMachine = ReplicaMachine.TestCase
