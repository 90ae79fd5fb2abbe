"""Every stall heals (issue 13): agents, a router and the recorder SIGSTOPped while the others
write, a router killed and restarted. Real processes on 127.0.0.1: two routers (``pmk router``),
agents as their clients, ``pmk record``, and a plain zenoh client (plain_watcher.py, nothing of
pmk_net) that judges convergence from the digests alone, against graph hashes it computes
itself from what each writer was told to write.

    r1 (tcp/127.0.0.1:P1) ── a, b, the watcher
     │
    r2 (tcp/127.0.0.1:P2, connects to r1) ── c, the recorder

"Healed" means, within 5 s of the stalled process's return: every agent's digest holds every
writer's last seq with the watcher's hashes (so nothing lost), each agent applied each delta
once (an observer counts them), and the stalled one is linked again (a new transport to its
router; every token alive again).
"""

from __future__ import annotations

import signal
import time

import pytest

from fleet_lab import (PREFIX, Fleet, JsonProc, check_applied_once, fleet, recorded_seqs, start_writing, stop_writing,
                       stopped)
from pmk_net.transport.config import loopback_endpoint

pytestmark = pytest.mark.slow

RATE = 50  # deltas a second, each writer: bench/fleet.py's rate
HEAL_S = 5.0


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    world = f"stalls{int(time.time() * 1000) % 10**8}"
    with fleet(world) as f:
        p1, p2 = loopback_endpoint(), loopback_endpoint()
        f.r1 = f.router("r1", p1)
        f.r2 = f.router("r2", p2, connect=[p1])
        f.mcap = tmp_path_factory.mktemp("stalls") / "run.mcap"
        f.rec = f.recorder(p2, f.mcap)
        f.a, f.b, f.c = f.agent("a", p1), f.agent("b", p1), f.agent("c", p2)
        f.watch = f.watcher(p1)
        f.agents = [f.a, f.b, f.c]
        yield f


def _heal(f: Fleet, victim: JsonProc, stall_s: float, *stopped_too: JsonProc) -> dict:
    """Write, stall ``victim`` (and ``stopped_too``) for ``stall_s``, resume, stop writing at
    once; return the figures after checking everything healed within HEAL_S of the return."""
    before = {a.name: a.cmd("state") for a in f.agents}
    start_writing(f.agents, RATE)
    time.sleep(0.5)
    with stopped(victim, *stopped_too):
        time.sleep(stall_s)  # the fault itself: seconds without a scheduled process
    back = time.monotonic()
    final = stop_writing(f.agents)
    out = f.watch.cmd("wait", agents=[a.name for a in f.agents], writers=final, prefix=PREFIX, within=30)
    healed = time.monotonic() - back
    states = check_applied_once(f.agents, final)
    alive = f.watch.cmd("members")["alive"]
    assert set(alive) >= {a.name for a in f.agents}, alive
    for a, st in zip(f.agents, states):
        assert {m["agent"] for m in st["members"] if m["alive"]} >= {x.name for x in f.agents}, (a.name, st["members"])
    counters = {a.name: st["stats"]["counters"] for a, st in zip(f.agents, states)}
    figures = {"healed_s": round(healed, 2), "watcher_s": out["took"], "final": final,
               "log_fetches": {n: c.get("sync.log_fetches", 0) - before[n]["stats"]["counters"].get("sync.log_fetches", 0)
                               for n, c in counters.items()},
               "relinks": {n: c.get("link.router.up", 0) - before[n]["stats"]["counters"].get("link.router.up", 0)
                           for n, c in counters.items()}}
    print(f"\n{victim.name} stopped {stall_s:.0f} s: {figures}")
    assert healed <= HEAL_S, figures
    return figures


def test_an_agent_and_the_recorder_stopped_heal_as_a_plain_client_sees_it(lab):
    """c and the recorder stopped 5 s together while a, b (and c, before and after) write. The
    30 s stop runs in test_fleet_hosts.py, during a partition (the suite's time is counted)."""
    figures = _heal(lab, lab.c, 5.0, lab.rec)
    assert figures["relinks"]["c"] >= 1, "c was never cut off from its router: the test proves less"


def test_a_router_stopped_heals_its_clients_and_the_other_router(lab):
    """r2 stopped 5 s: c and the recorder lose their router, r1 loses r2; all re-link."""
    figures = _heal(lab, lab.r2, 5.0)
    assert figures["relinks"]["c"] >= 1, "c kept its link through the router's stall: the test proves less"


def test_a_router_killed_and_restarted_is_rejoined_by_its_clients(lab):
    """kill -9 r2 while everyone writes, start it again on the same endpoint: c, the recorder
    and r1 reconnect by themselves (nothing restarts them) and everything heals."""
    start_writing(lab.agents, RATE)
    time.sleep(0.5)
    lab.r2.signal(signal.SIGKILL)
    lab.r2.proc.wait(10)
    time.sleep(2.0)  # the others write on; c writes into a world it cannot reach
    lab.r2 = lab.restart(lab.r2)
    back = time.monotonic()
    final = stop_writing(lab.agents)
    out = lab.watch.cmd("wait", agents=[a.name for a in lab.agents], writers=final, prefix=PREFIX, within=30)
    healed = time.monotonic() - back
    check_applied_once(lab.agents, final)
    assert set(lab.watch.cmd("members")["alive"]) >= {"a", "b", "c"}
    print(f"\nr2 killed, restarted: equal digests {healed:.2f} s after it was back ({out['took']} s), final {final}")
    assert healed <= HEAL_S


def test_the_recording_holds_every_delta_through_all_of_it(lab):
    """The recorder was stopped, its router stopped and killed: its recording still holds every
    delta of every writer (recovered from the writers' caches), none missing."""
    final = lab.a.cmd("state")["vv"]
    lab.rec.signal(signal.SIGINT)
    lab.rec.proc.wait(30)
    seqs = recorded_seqs(lab.mcap)
    for w, n in final.items():
        missing = sorted(set(range(1, n + 1)) - set(seqs.get(w, [])))
        assert not missing, f"the recording lacks {len(missing)} deltas of {w}: {missing[:10]}…"
    print(f"\nrecording: {sum(map(len, seqs.values()))} deltas for vv {final} "
          f"({sum(len(v) - len(set(v)) for v in seqs.values())} recorded twice)")


def test_a_plain_zenoh_client_of_the_other_router_writes_asks_and_reads_deltas(lab):
    """PROTOCOL.md for a client of any router: a session built by hand (plain zenoh and msgpack,
    client mode, on r2) asks agent a (on r1), puts a delta that every agent applies with the
    hash it computes itself, reads a's deltas as plain samples, and serves its own log when a
    gap makes the agents ask. Runs last: it adds a writer to the world."""
    import json
    import queue

    import msgpack
    import zenoh

    from plain_watcher import graph_hash

    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"client"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("connect/endpoints", json.dumps([lab.r2.ready["listen"][0]]))
    world, me = lab.world, "outsider"
    base = f"https://w3id.org/pmk-net/world/{world}/"
    pack = lambda obj: msgpack.packb(obj, use_bin_type=True)  # noqa: E731
    with zenoh.open(cfg) as z:
        seen: queue.Queue = queue.Queue()
        sub = z.declare_subscriber(f"pmk/{world}/delta/a", lambda s: seen.put(msgpack.unpackb(s.payload.to_bytes())))
        ask = pack({"v": 1, "args": {"query": "ASK { ?s ?p ?o }"}})
        replies = list(z.get(f"pmk/{world}/query/a/sparql", payload=ask, timeout=15))
        assert replies and replies[0].ok is not None
        assert msgpack.unpackb(replies[0].ok.payload.to_bytes())["answers"] == [{"boolean": True}]
        # a's next delta arrives as a plain sample with §4's fields
        start_writing([lab.a], RATE)
        got = seen.get(timeout=10)
        stop_writing([lab.a])
        assert got["v"] == 1 and got["agent"] == "a" and got["seq"] >= 1 and got["graph"].endswith("/graph/a")
        # our own deltas: 1, then 3 (a gap the agents fill from our log)
        triple = lambda i: [f"{PREFIX}{me}/{i}", "https://w3id.org/pmk-net/pmk#mass", float(i)]  # noqa: E731
        delta = lambda seq: {"v": 1, "agent": me, "seq": seq, "time_ns": time.time_ns(),  # noqa: E731
                             "graph": f"{base}graph/{me}", "add": [triple(seq - 1)], "remove": []}
        asked: queue.Queue = queue.Queue()

        def serve_log(q):
            with q:
                asked.put(dict(q.parameters))
                q.reply(f"pmk/{world}/log/{me}", pack({"v": 1, "agent": me, "deltas": [delta(2)]}))

        log = z.declare_queryable(f"pmk/{world}/log/{me}", serve_log)
        z.put(f"pmk/{world}/delta/{me}", pack(delta(1)), congestion_control=zenoh.CongestionControl.BLOCK)
        z.put(f"pmk/{world}/delta/{me}", pack(delta(3)), congestion_control=zenoh.CongestionControl.BLOCK)
        assert asked.get(timeout=10) == {"from": "2", "to": "2"}
        for a in lab.agents:
            st = a.cmd("wait", vv={me: 3})
            assert st["hashes"][me] == graph_hash(PREFIX, me, 3), a.name
        log.undeclare()
        sub.undeclare()
