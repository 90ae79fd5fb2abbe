"""The caps that keep an agent's memory bounded under sustained load (issue 8, bench/load.py):
the per-writer log, the fact history, and the merged view's store. Each holds N after N + k
entries, and what it drops is the oldest; a gap older than every log is repaired by snapshot."""

from __future__ import annotations

import gc
import sys
import time

import pytest
from rdflib import Literal, URIRef

from pmk_net.agent.sync import Sync
from pmk_net.knowledge.history import FactHistory
from pmk_net.knowledge.replica import Replica
from pmk_net.vocab import PMK, individual
from pmk_net.wire import Delta, Snapshot

WORLD = "caps"
FUNCTIONAL = (PMK.positionX, PMK.positionY, PMK.positionZ)


def pose(writer: str, i: int, objects: int = 3) -> list:
    """A tracker's pose of object ``i % objects`` at step ``i``: new values every step."""
    thing = URIRef(individual(WORLD, f"{writer}-obj{i % objects}"))
    return [(thing, PMK.positionX, Literal(0.1 + i * 1e-4)), (thing, PMK.positionY, Literal(-0.2 - i * 1e-4)),
            (thing, PMK.positionZ, Literal(0.8))]


def write_poses(r: Replica, n: int, start: int = 0, objects: int = 3, last: dict | None = None) -> list[Delta]:
    last = {} if last is None else last
    out = []
    for i in range(start, start + n):
        new = pose(r.agent, i, objects)
        out.append(r.commit(add=new, remove=last.get(i % objects, ())))
        last[i % objects] = new
    return out


def wire(d: Delta) -> Delta:
    return Delta.from_msgpack(d.to_msgpack())


# --- the log: max_log deltas a writer ---------------------------------------------------------
@pytest.mark.parametrize("n,k", [(1, 1), (10, 1), (10, 37), (50, 500)])
def test_the_log_keeps_the_newest_max_log_deltas_of_each_writer(n: int, k: int) -> None:
    w, reader = Replica(WORLD, "w", max_log=n), Replica(WORLD, "r", max_log=n)
    for d in write_poses(w, n + k):
        assert reader.offer(wire(d)).status == "applied"
    for r in (w, reader):  # its own log and another writer's alike
        ws = r.writers["w"]
        assert sorted(ws.log) == list(range(k + 1, n + k + 1))  # the newest n; the k oldest dropped
        assert ws.log_from == k + 1
        assert [d.seq for d in r.log("w")] == list(range(k + 1, n + k + 1))
        assert r.log("w", 1, k) == []  # what was dropped is not served
        assert ws.seq == n + k  # the graph itself has every delta


def test_a_log_under_its_cap_keeps_every_delta() -> None:
    r = Replica(WORLD, "w", max_log=100)
    write_poses(r, 100)
    assert sorted(r.writers["w"].log) == list(range(1, 101)) and r.writers["w"].log_from == 1


def test_the_log_cap_holds_across_a_snapshot_jump() -> None:
    """A snapshot moves the seq on without the deltas in between: the log stays in seq order,
    keeps at most max_log entries, and drops the oldest first."""
    w, reader = Replica(WORLD, "w", max_log=5), Replica(WORLD, "r", max_log=5)
    deltas = write_poses(w, 30)
    for d in deltas[:3]:
        reader.offer(wire(d))
    reader.load_snapshot(Snapshot.from_msgpack(_snapshot_upto(deltas, 20).to_msgpack()))
    for d in deltas[20:]:
        reader.offer(wire(d))
    assert sorted(reader.writers["w"].log) == list(range(26, 31))
    assert reader.hashes() == w.hashes()


def _snapshot_upto(deltas: list[Delta], seq: int) -> Snapshot:
    r = Replica(WORLD, "s")
    for d in deltas[:seq]:
        r.offer(wire(d))
    return r.snapshot()


# --- a gap older than every log: the snapshot repairs it (PROTOCOL.md §6) ------------------------
def test_a_gap_beyond_the_holders_log_is_repaired_by_a_snapshot() -> None:
    """Log replies carry what the holder still has; when that leaves the gap open, Sync asks the
    holder for a snapshot, and the replica ends equal to the writer's."""
    w, reader = Replica(WORLD, "w", max_log=50), Replica(WORLD, "r", max_log=50)
    deltas = write_poses(w, 300)
    asked: list[tuple] = []
    sync = Sync("r", reader, lambda *a: asked.append(("log", *a)), lambda *a: asked.append(("snapshot", *a)),
                now=lambda: 0.0)
    for d in deltas[:10] + deltas[290:]:  # 11..290 never arrived
        offer = reader.offer(wire(d))
    assert offer.gap == (11, 290)
    sync.on_gap("w", offer.gap, "w")
    (kind, writer, start, end, ctx), = asked
    assert (kind, writer, start, end) == ("log", "w", 11, 290)
    served = w.log(writer, start, end)  # what w's log/ queryable answers: 251..290 only
    assert [d.seq for d in served] == list(range(251, 291))
    before = reader.seq("w")
    for d in served:
        reader.offer(wire(d))
    sync.release(ctx)
    sync.after_log(ctx, before)
    assert reader.seq("w") == 10 and asked[1][:2] == ("snapshot", "w")
    reader.load_snapshot(Snapshot.from_msgpack(w.snapshot().to_msgpack()))
    assert reader.vv() == w.vv() == {"w": 300}
    assert reader.hashes() == w.hashes()
    assert reader.gaps() == {}


# --- the fact history: max_closed intervals ---------------------------------------------------
@pytest.mark.parametrize("n,k", [(1, 1), (5, 3), (100, 250)])
def test_the_history_keeps_the_newest_max_closed_intervals(n: int, k: int) -> None:
    h = FactHistory(max_closed=n)
    facts = [("s", "p", f"o{i}") for i in range(n + k)]
    for i, f in enumerate(facts):
        h.began(f, 10 * i)
        h.ended(f, 10 * i + 5)
    assert len(h) == n
    for i, f in enumerate(facts):
        assert h.intervals(f) == ([] if i < k else [(10 * i, 10 * i + 5)])  # the k oldest dropped


def test_the_history_cap_counts_intervals_of_one_fact_oldest_first() -> None:
    h = FactHistory(max_closed=3)
    f = ("glass", "isOn", "table")
    for i in range(7):
        h.began(f, 100 * i)
        h.ended(f, 100 * i + 50)
    h.began(f, 1000)
    assert h.intervals(f) == [(400, 450), (500, 550), (600, 650), (1000, None)]  # open ones are never dropped
    assert len(h) == 4


def test_a_replica_with_a_capped_history_keeps_the_newest_pose_intervals() -> None:
    r = Replica(WORLD, "w", functional=FUNCTIONAL, history=FactHistory(max_closed=40))
    write_poses(r, 100, objects=2)
    closed = [(f, a, b) for f, a, b in r.history.all() if b is not None]
    assert len(closed) == 40
    # x and y change every step (z never does), so the 40 kept are the 20 latest steps' old x and y
    ends = sorted(b for _, _, b in closed)
    newest_ends = sorted(d.time_ns for d in r.log("w")[-20:] for _ in range(2))
    assert ends == newest_ends


# --- the whole replica: bounded by its caps, whatever the values ---------------------------------
def test_a_replica_under_endless_pose_updates_stops_growing_at_its_caps() -> None:
    """Every update brings new literals (a robot's perception does): once the log and the history
    are full, the replica's Python heap must not grow per update (rdflib's stores keep one empty
    index entry per removed object value, ≈ 30 allocations an update, unless pruned)."""
    w = Replica(WORLD, "w", functional=FUNCTIONAL, max_log=200, history=FactHistory(max_closed=400))
    reader = Replica(WORLD, "r", functional=FUNCTIONAL, max_log=200, history=FactHistory(max_closed=400))
    last: dict = {}

    def run(start: int, n: int) -> None:
        for d in write_poses(w, n, start, objects=4, last=last):
            reader.offer(wire(d))

    run(0, 2000)  # past both caps
    gc.collect()
    before = sys.getallocatedblocks()
    run(2000, 6000)
    gc.collect()
    per_update = (sys.getallocatedblocks() - before) / 6000
    assert per_update < 0.5, f"{per_update:.2f} allocated blocks per update past the caps"
    assert len(reader.merged.graph) == len(w.merged.graph) == 12
    assert reader.hashes() == w.hashes()


def test_the_agent_passes_its_caps_to_the_replica() -> None:
    from pmk_net.agent.runtime import LOG_KEEP, Agent

    a = Agent(WORLD, "capped", max_log=7, max_history=9)
    assert a.replica.max_log == 7 and a.replica.history._max_closed == 9
    b = Agent(WORLD, "default")
    assert b.replica.max_log == LOG_KEEP == 10_000
    assert b.replica.history._max_closed == FactHistory()._max_closed == 200_000


# --- full GC passes: what a running agent holds is frozen out of them (pmk_net/agent/heap.py) ----
class _Node:
    """A tracked object that can be in a cycle and be watched by weakref."""

    def __init__(self) -> None:
        self.other: object = None


def _walked(obj: object) -> bool:
    """Whether a full collection would walk ``obj`` (it is in one of the three generations)."""
    return any(o is obj for g in range(3) for o in gc.get_objects(g))


def test_held_heap_is_frozen_out_of_full_passes_and_still_freed_by_refcount():
    import weakref

    from pmk_net.agent import heap

    held = [_Node() for _ in range(3)]  # built before the hold: what an agent has loaded
    young_cycle = _Node()
    young_cycle.other = young_cycle
    gone = weakref.ref(young_cycle)
    del young_cycle  # garbage only the collector can free: it must be collected, not frozen
    heap.hold()
    try:
        assert gone() is None, "a young garbage cycle was frozen instead of collected"
        assert gc.get_freeze_count() > 0
        assert not _walked(held) and not any(_walked(n) for n in held)
        dropped = weakref.ref(held[0])
        del held[0]  # an evicted entry: freed by reference counting although frozen
        assert dropped() is None
        later = [_Node()]
        assert _walked(later)  # made after the freeze: walked until the next one
        assert heap.tick(time.monotonic()) is False  # within FREEZE_PERIOD: nothing to do
        assert heap.tick(time.monotonic() + heap.FREEZE_PERIOD + 1) is True
        assert not _walked(later)
    finally:
        heap.release()
    assert gc.get_freeze_count() == 0 and _walked(held)  # the last agent out gives it all back


def test_a_full_pass_over_a_capped_replica_walks_only_what_arrived_since_the_last_freeze():
    from pmk_net.agent import heap

    r = Replica(WORLD, "w", functional=FUNCTIONAL, max_log=2000, history=FactHistory(6000))
    write_poses(r, 3000)
    gc.collect()
    tracked_before = sum(len(gc.get_objects(g)) for g in range(3))
    heap.hold()
    try:
        write_poses(Replica(WORLD, "v"), 10)  # a little new work after the freeze
        tracked_after = sum(len(gc.get_objects(g)) for g in range(3))
        # the replica (about 30 tracked objects a delta here) is out of every generation
        assert tracked_after < tracked_before / 10, (tracked_before, tracked_after)
    finally:
        heap.release()


# --- the log keeps deltas as their wire bytes when the caller has them ---------------------------
def _fill(raw: bool, n: int = 3000) -> tuple[Replica, list[Delta], int]:
    """A reader's replica fed ``n`` of a writer's deltas as an agent gets them (bytes off the
    wire, decoded), keeping the bytes or not; returns it, its log and the bytes it grew by."""
    import tracemalloc

    w = Replica(WORLD, "w", functional=FUNCTIONAL)
    sent = [d.to_msgpack() for d in write_poses(w, n)]
    r = Replica(WORLD, "r", functional=FUNCTIONAL, max_log=n, history=FactHistory(100))
    gc.collect()
    tracemalloc.start()
    try:
        for b in sent:
            payload = bytes(bytearray(b))  # a fresh buffer, as each zenoh sample's is
            assert r.offer(Delta.from_msgpack(payload), payload if raw else None).status == "applied"
            del payload
        gc.collect()
        grew = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    return r, r.log("w"), grew


def test_logged_wire_bytes_are_untracked_and_served_as_the_deltas_they_encode():
    r, served, _ = _fill(raw=True, n=500)
    entries = list(r.writers["w"].log.values())
    assert len(entries) == 500 and all(type(e) is bytes and not gc.is_tracked(e) for e in entries)
    assert [d.seq for d in served] == list(range(1, 501))
    assert served == [Delta.from_msgpack(e) for e in entries]
    # the agent's own deltas: committed, then kept as the bytes it published; its own echo is
    # a duplicate, not an impersonation
    me = Replica(WORLD, "me", functional=FUNCTIONAL)
    d = me.commit(add=pose("me", 0), source=None)
    me.logged_as(d.seq, d.to_msgpack())
    assert type(me.writers["me"].log[d.seq]) is bytes
    assert me.offer(Delta.from_msgpack(d.to_msgpack())).status == "duplicate"
    assert me.log("me") == [d]


def test_a_log_of_wire_bytes_takes_a_fraction_of_the_heap_of_decoded_deltas():
    _, as_bytes, grew_bytes = _fill(raw=True)
    _, decoded, grew_decoded = _fill(raw=False)
    assert [(d.seq, d.add, d.remove) for d in as_bytes] == [(d.seq, d.add, d.remove) for d in decoded]
    assert grew_bytes < 0.7 * grew_decoded, (grew_bytes, grew_decoded)
    print(f"\nmemory a logged delta (with its share of the replica): {grew_decoded / 3000:.0f} B decoded, "
          f"{grew_bytes / 3000:.0f} B as bytes")


@pytest.mark.parametrize("cap", ["max_log", "max_history"])
@pytest.mark.parametrize("value", [-1, 0, 2.5, True, "10"])
def test_an_agent_refuses_a_cap_that_is_not_a_whole_number_of_at_least_one(cap: str, value: object) -> None:
    """Refused before any session opens (a negative history cap used to raise IndexError later,
    on the agent's loop thread; 0 silently meant the default)."""
    from pmk_net.agent.runtime import Agent
    from pmk_net.errors import BadArguments

    with pytest.raises(BadArguments, match=cap):
        Agent("capsworld", "capper", **{cap: value})
