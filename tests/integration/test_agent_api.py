"""The thread-safe API robot code uses, on an in-process agent with a real zenoh session."""

from __future__ import annotations

import threading

import pytest
from rdflib import BNode, Literal, URIRef

from conftest import query_all
from pmk_net.agent import Agent, AgentTimeout
from pmk_net.errors import BadTerm, UnknownPredicate
from pmk_net.transport.config import ZenohOptions
from pmk_net.vocab import PMK, XSD, individual


def test_robot_api(world, seed_endpoint, client):
    with Agent(world, "robot", ZenohOptions(connect=(seed_endpoint,))) as agent:
        seen = []
        agent.observe(seen.append)
        cup = URIRef(individual(world, "cup1"))
        # bad triples are refused before anything changes
        for bad in [(BNode(), PMK.mass, Literal(1.0)), (cup, PMK.mass, Literal("x", datatype=XSD.integer))]:
            with pytest.raises(BadTerm):
                agent.assert_facts(add=[bad])
        assert agent.vv() == {} and seen == []
        # many threads write at once; every delta gets its own seq, in order
        threads = [threading.Thread(target=agent.assert_facts,
                                    kwargs={"add": [(cup, PMK.mass, Literal(float(i)))]}) for i in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert agent.vv() == {"robot": 8} and [d.seq for d in seen] == list(range(1, 9))
        # a robot-specific predicate is served like the others
        agent.provide("arm-state", lambda a, args: ([{"arm": args.get("arm", "left"), "ok": True}], ["asked"]))
        replies = query_all(client, "robot", "arm-state", {"arm": "right"})
        assert replies[0].reply.answers == [{"arm": "right", "ok": True}]
        assert agent.ask("arm-state").answers == [{"arm": "left", "ok": True}]
        with pytest.raises(UnknownPredicate):
            agent.ask("no-such")
        with pytest.raises(AgentTimeout):
            agent.wait_for(lambda r: r.seq("robot") > 100, timeout=0.2)
        agent.wait_for(lambda r: r.seq("robot") == 8, timeout=1)
        with pytest.raises(ZeroDivisionError):  # a broken condition reaches its caller
            agent.wait_for(lambda r: 1 / 0 > 0, timeout=1)
    with pytest.raises(AgentTimeout):
        agent.vv()  # stopped


def test_flush_returns_once_every_holder_has_the_last_delta(world, seed_endpoint, spawn):
    watcher = spawn("watcher")
    agent = Agent(world, "burst", ZenohOptions(connect=(seed_endpoint,))).start()
    try:
        watcher.cmd("wait_alive", agents=["burst"])
        n, size = 30, 300
        for i in range(n):
            agent.assert_facts(add=[(URIRef(individual(world, f"o{i}-{j}")), PMK.mass, Literal(float(j)))
                                    for j in range(size)])
        assert agent.flush() == 2  # this replica and the watcher's confirmed the last delta
        assert watcher.cmd("state")["vv"]["burst"] == n
        watcher.close()
        assert agent.flush(timeout=1.0) == 1  # only this replica holds it now
    finally:
        agent.stop()  # stop() flushes too: closing a session drops what zenoh still queues


def test_a_delta_is_put_from_the_writers_thread_before_its_loop_applies_it(world, seed_endpoint):
    """agent/sending.py: the put does not wait for the loop (before, it was made on the loop
    after the commit: with the loop held, nothing left); seqs, puts and commits keep one order,
    a write from the loop itself too, and a replica applying exactly what was put hashes alike."""
    import queue

    import zenoh

    from pmk_net.knowledge.replica import Replica
    from pmk_net.transport import keys
    from pmk_net.transport.config import zenoh_config
    from pmk_net.wire import KeyedDelta

    got: queue.SimpleQueue = queue.SimpleQueue()
    opts = ZenohOptions(connect=(seed_endpoint,))
    cup, glass = URIRef(individual(world, "cup1")), URIRef(individual(world, "glass1"))
    with zenoh.open(zenoh_config(opts)) as z, Agent(world, "writer", opts, query_process=False) as agent:
        z.declare_subscriber(keys.delta(world, "writer"),
                             zenoh.handlers.Callback(lambda s: got.put(s.payload.to_bytes()), indirect=False))
        heard = 0
        for i in range(1, 51):  # until the subscription has reached the writer, and drained
            agent.assert_facts(add=[(cup, PMK.mass, Literal(float(i)))])
            try:
                while heard < i:
                    heard = KeyedDelta.from_msgpack(got.get(timeout=0.2)).seq
                break
            except queue.Empty:
                continue
        n = agent.vv()["writer"]
        assert heard == n, "the raw subscriber never heard the writer"
        at_n = agent.call(agent.replica.snapshot)
        gate, held, done = threading.Event(), threading.Event(), []
        blocker = threading.Thread(target=agent.call, args=(lambda: (held.set(), gate.wait(10)),))
        blocker.start()
        assert held.wait(5)
        writer = threading.Thread(target=lambda: done.append(agent.assert_facts(add=[(glass, PMK.mass, Literal(0.2))])))
        writer.start()
        try:
            payload = got.get(timeout=5)  # put while the loop is held
            assert KeyedDelta.from_msgpack(payload).seq == n + 1
            assert not done and agent.replica.seq("writer") == n  # not applied yet
        finally:
            gate.set()
        writer.join(5)
        blocker.join(5)
        assert done and done[0].seq == n + 1 and agent.vv() == {"writer": n + 1}
        # the loop writes in turn (an observer answering a fact with another): next seq, put after
        agent.observe(lambda d: agent.assert_facts(add=[(glass, PMK.isOn, cup)])
                      if any(p == PMK.mass and s == glass for s, p, _ in d.add) else None)
        agent.assert_facts(add=[(glass, PMK.mass, Literal(0.3))], remove=[(glass, PMK.mass, Literal(0.2))])
        agent.wait_for(lambda r: r.seq("writer") == n + 3, timeout=5)
        rest = [payload, got.get(timeout=5), got.get(timeout=5)]
        while not got.empty():
            rest.append(got.get())
        seqs = [KeyedDelta.from_msgpack(p).seq for p in rest]
        assert seqs == [n + 1, n + 2, n + 3], seqs
        logged = agent.call(lambda: [agent.replica.writers["writer"].log[s] for s in seqs])
        assert logged == rest  # the log keeps the bytes that were put
        reader = Replica(world, "reader")  # the writer at seq n, then exactly the bytes put
        reader.load_snapshot(at_n)
        for p in rest:
            assert reader.offer(KeyedDelta.from_msgpack(p), p).status == "applied"
        assert reader.hashes() == agent.digest().hashes
        assert reader.triples("writer") == agent.call(lambda: agent.replica.triples("writer"))
