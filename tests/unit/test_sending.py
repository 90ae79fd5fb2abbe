"""agent/sending.py: the sender drafts and puts on the writer's thread, the loop commits after;
seqs, puts and commits keep one order (a real Replica; the loop's queue and the put are lists
here, the path over zenoh is tests/integration/test_agent_api.py)."""

from __future__ import annotations

import queue
import threading
from concurrent.futures import Future

import pytest
from rdflib import Literal, URIRef

from pmk_net.agent.sending import Sender
from pmk_net.agent.stats import Stats
from pmk_net.agent.sync import Sync
from pmk_net.errors import ProtocolError
from pmk_net.knowledge.replica import Replica
from pmk_net.wire import KeyedDelta
from pmk_net.wire.codec import decode_triple, encode_triple

W = "lab"


def _sender(puts: list[bytes]) -> tuple[Sender, Replica]:
    r = Replica(W, "yumi")
    sync = Sync("yumi", r, lambda *a: None, lambda *a: None)
    return Sender(r, sync, Stats(), puts.append), r


def _fact(i: int, j: int) -> tuple[list, list]:
    t = (URIRef(f"http://x/o{i}"), URIRef("http://x/mass"), Literal(float(j)))
    w = encode_triple(t)
    return [decode_triple(w)], [w]


def test_threads_writing_at_once_put_and_commit_in_seq_order():
    puts: list[bytes] = []
    sender, r = _sender(puts)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    queued: list[int] = []

    def enqueue(fn, fut: Future) -> None:
        queued.append(len(queued) + 1)
        inbox.put((fn, fut))

    def loop() -> None:
        while (item := inbox.get()) is not None:
            fn, fut = item
            fut.set_result(fn())

    looper = threading.Thread(target=loop)
    looper.start()
    got: dict[int, list] = {k: [] for k in range(4)}

    def write(k: int) -> None:
        for j in range(25):
            add, wire = _fact(k, j)
            got[k].append(sender.send(tuple(add), (), (wire, []), None, enqueue).result(5))

    writers = [threading.Thread(target=write, args=(k,)) for k in range(4)]
    for t in writers:
        t.start()
    for t in writers:
        t.join()
    inbox.put(None)
    looper.join()
    sent = [KeyedDelta.from_msgpack(p) for p in puts]
    assert [d.seq for d in sent] == list(range(1, 101)) == queued
    assert all(a.time_ns < b.time_ns for a, b in zip(sent, sent[1:]))
    assert r.seq("yumi") == 100 and [r.writers["yumi"].log[s] for s in range(1, 101)] == puts
    assert sorted(d.seq for ds in got.values() for d in ds) == list(range(1, 101))
    reader = Replica(W, "tiago")
    for p in puts:  # exactly what was put, as a receiver decodes it
        assert reader.offer(KeyedDelta.from_msgpack(p), p).status == "applied"
    assert reader.hashes() == r.hashes() and reader.triples("yumi") == r.triples("yumi")


def test_the_loop_writing_commits_a_queued_draft_first():
    puts: list[bytes] = []
    sender, r = _sender(puts)
    held: list = []
    add, wire = _fact(1, 1)
    first = sender.send(tuple(add), (), (wire, []), None, lambda fn, fut: held.append((fn, fut)))
    assert r.seq("yumi") == 0 and len(puts) == 1  # put, not applied
    add, wire = _fact(2, 2)
    second = sender.send(tuple(add), (), (wire, []), None, None)  # on the loop: put, commit at once
    assert second.result(0).seq == 2 and r.seq("yumi") == 2
    fn, fut = held[0]
    fut.set_result(fn())  # the queued commit, run later by the loop, finds it done
    assert first.result(0).seq == 1 and r.seq("yumi") == 2
    assert [KeyedDelta.from_msgpack(p).seq for p in puts] == [1, 2]
    assert r.writers["yumi"].log == {1: puts[0], 2: puts[1]}


def test_a_draft_that_is_not_the_next_is_refused_and_changes_nothing():
    r = Replica(W, "yumi")
    add, _ = _fact(1, 1)
    d1 = r.draft(add)
    d2 = r.draft(add, after=(d1.seq, d1.time_ns))
    assert (d2.seq, d2.time_ns > d1.time_ns) == (2, True)
    before = (r.vv(), r.hashes(), len(r.merged.graph))
    with pytest.raises(ProtocolError, match="not yumi's next"):
        r.commit_draft(d2)
    assert (r.vv(), r.hashes(), len(r.merged.graph)) == before
    r.commit_draft(d1)
    r.commit_draft(d2)
    assert r.seq("yumi") == 2
