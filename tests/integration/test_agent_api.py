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
