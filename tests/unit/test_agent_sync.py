"""The catch-up decisions of pmk_net.agent.sync, with the fetches recorded instead of run."""

from __future__ import annotations

from rdflib import Literal, URIRef

from pmk_net.agent.sync import Sync
from pmk_net.knowledge.replica import Replica
from pmk_net.vocab import graph_iri
from pmk_net.wire import Delta, Digest


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _make(me: str = "b"):
    asked: list[tuple] = []
    clock = Clock()
    replica = Replica("w", me)
    sync = Sync(me, replica, lambda w, a, b, ctx: asked.append(("log", w, a, b)),
                lambda h, ctx: asked.append(("snapshot", h, ctx[2])), now=clock, log_limit=100)
    return sync, replica, asked, clock


def _delta(writer: str, seq: int) -> Delta:
    return Delta(agent=writer, seq=seq, time_ns=seq, graph=graph_iri("w", writer),
                 add=((URIRef(f"http://x/{writer}/{seq}"), URIRef("http://x/p"), Literal(seq)),))


def _digest(agent: str, vv: dict[str, int]) -> Digest:
    return Digest(agent=agent, time_ns=1, ontology="0" * 64, vv=vv, hashes={w: "0" * 64 for w in vv})


def test_a_small_gap_is_fetched_from_the_log_once_until_it_comes_back():
    sync, _, asked, clock = _make()
    sync.on_gap("a", (3, 9), "c")
    sync.on_gap("a", (3, 9), "c")
    assert asked == [("log", "a", 3, 9)]
    sync.release(("log", "a", 3, 9, "c"))
    sync.on_gap("a", (3, 9), "c")
    assert len(asked) == 2
    clock.t += 10  # an unanswered fetch may be asked again after its retry time
    sync.on_gap("a", (3, 9), "c")
    assert len(asked) == 3


def test_a_large_gap_is_repaired_by_the_snapshot_of_who_showed_it():
    sync, _, asked, _ = _make()
    sync.on_gap("a", (1, 500), "c")
    assert asked == [("snapshot", "c", "repair")]


def test_a_digest_ahead_is_repaired_after_the_grace_period_unless_deltas_arrive_first():
    sync, replica, asked, clock = _make()
    sync.on_digest(_digest("c", {"a": 2, "d": 1}))
    sync.tick()
    assert asked == []  # within the grace period
    replica.offer(_delta("d", 1))
    clock.t += 1.0
    sync.tick()
    assert asked == [("log", "a", 1, 2)]
    assert "d" not in sync.behind


def test_own_graph_ahead_is_adopted_before_writing_and_a_conflict_after():
    sync, replica, asked, _ = _make("b")
    sync.on_digest(_digest("c", {"b": 5}))
    assert asked == [("snapshot", "c", "adopt")]
    replica.commit(add=[(URIRef("http://x/s"), URIRef("http://x/p"), Literal(1))])
    sync.committed = True
    sync.on_digest(_digest("d", {"b": 9}))
    assert sync.stats.rejected["digest/own_seq_conflict"] == 1
    assert len(asked) == 1


def test_after_a_log_round_the_rest_is_asked_for_or_a_snapshot_when_no_progress():
    sync, replica, asked, _ = _make()
    replica.offer(_delta("a", 1))
    sync.after_log(("log", "a", 1, 4, "c"), seq_before=0)
    assert asked == [("log", "a", 2, 4)]
    sync.release(("log", "a", 2, 4, "c"))
    sync.after_log(("log", "a", 2, 4, "c"), seq_before=1)
    assert asked[-1] == ("snapshot", "c", "repair")
    n = len(asked)
    replica.offer(_delta("a", 2)), replica.offer(_delta("a", 3)), replica.offer(_delta("a", 4))
    sync.after_log(("log", "a", 2, 4, "c"), seq_before=1)
    assert len(asked) == n  # caught up: nothing more
