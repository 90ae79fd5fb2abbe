"""Digest-driven repair (PROTOCOL.md §6): a replica that missed deltas sees it in a peer's
digest and catches up — small gaps from ``log/<writer>``, large ones by snapshot.

The loss is made by handing deltas of a writer "outsider" to one in-process agent's inbox only
(as if the network had lost them for everyone else); the repair then runs over real zenoh
between processes."""

from __future__ import annotations

import time

import pytest
from rdflib import Literal, URIRef

from pmk_net.agent.runtime import Agent
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions
from pmk_net.transport.events import Sample
from pmk_net.vocab import PMK, graph_iri, individual
from pmk_net.wire import Delta


def _deltas(world: str, n: int) -> list[Delta]:
    t = time.time_ns()
    return [Delta(agent="outsider", seq=i, time_ns=t + i, graph=graph_iri(world, "outsider"),
                  add=((URIRef(individual(world, f"o{i}")), PMK.mass, Literal(float(i))),))
            for i in range(1, n + 1)]


@pytest.mark.parametrize("n, via", [(40, "log"), (2500, "snapshot")])
def test_a_replica_behind_a_digest_repairs_itself(spawn, world, seed_endpoint, n, via):
    other = spawn("other")
    with Agent(world, "holder", ZenohOptions(connect=(seed_endpoint,))) as holder:
        other.cmd("wait_alive", agents=["holder"])
        key = keys.delta(world, "outsider")
        for d in _deltas(world, n):
            holder._inbox.put(Sample("delta", "outsider", key, d.to_msgpack()))
        holder.wait_for(lambda r: r.seq("outsider") == n, timeout=30)
        state = other.cmd("wait", vv={"outsider": n}, timeout=30)
        assert state["hashes"] == holder.digest().hashes
        counters = state["stats"]["counters"]
        if via == "log":
            assert counters.get("sync.log_fetches", 0) >= 1 and "snapshots.loaded" not in counters
        else:
            assert counters.get("sync.snapshot_fetches.repair", 0) >= 1 and counters.get("snapshots.loaded", 0) >= 1
