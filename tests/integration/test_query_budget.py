"""No query can freeze an agent (issue 16): a real ``pmk agent`` process on loopback zenoh, a
plain zenoh client asking a SPARQL COUNT over a three-way cross join of its replica. Meanwhile
``stats`` answers, digests keep coming, deltas keep applying; the hostile query ends in a
``timeout`` reply at the agent's budget; SIGINT stops the agent within seconds even while another
such query runs, and its query process goes with it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import msgpack
import pytest
import zenoh
from rdflib import Literal, URIRef

from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.vocab import PMK, graph_iri, individual
from pmk_net.wire import Delta, QueryReply

HOSTILE = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }"


def _delta(world: str, seq: int, n: int) -> bytes:
    add = tuple((URIRef(individual(world, f"thing{seq}-{i}")), PMK.mass, Literal(float(i))) for i in range(n))
    return Delta(agent="feeder", seq=seq, time_ns=time.time_ns(), graph=graph_iri(world, "feeder"),
                 add=add).to_msgpack()


def _ask(z, world: str, predicate: str, args: dict, timeout: float) -> tuple[float, dict | None, dict | None]:
    """(seconds, reply map, error map) of one get to the victim."""
    t0 = time.monotonic()
    replies = list(z.get(keys.query(world, "victim", predicate), payload=msgpack.packb({"v": 1, "args": args}),
                         consolidation=zenoh.ConsolidationMode.NONE, timeout=timeout))
    dt = time.monotonic() - t0
    for r in replies:
        if r.ok is not None:
            return dt, msgpack.unpackb(r.ok.payload.to_bytes(), raw=False), None
        raw = r.err.payload.to_bytes()
        try:
            return dt, None, msgpack.unpackb(raw, raw=False)
        except ValueError:  # not the agent's reply_err: zenoh's own (its get timed out)
            return dt, None, {"error": "zenoh", "message": raw.decode("utf-8", "replace")}
    return dt, None, None


def _stats(z, world: str) -> tuple[float, dict]:
    dt, reply, err = _ask(z, world, "stats", {}, 15.0)
    assert reply is not None, f"stats got no answer in {dt:.1f} s: {err}"
    return dt, reply["answers"][0]


def _wait(cond, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = cond()
        if got:
            return got
        time.sleep(0.05)
    raise AssertionError(f"not within {timeout} s: {what}")


@pytest.mark.slow
def test_a_hostile_sparql_query_freezes_nothing(world, seed_endpoint):
    agent = subprocess.Popen([sys.executable, "-m", "pmk_net.cli", "agent", "victim", "--world", world,
                              "--connect", seed_endpoint, "--listen", "tcp/127.0.0.1:0"],
                             stdin=subprocess.DEVNULL)
    digests: list[float] = []
    try:
        with zenoh.open(zenoh_config(ZenohOptions(connect=(seed_endpoint,)))) as z:
            z.declare_subscriber(keys.digest(world, "victim"), lambda s: digests.append(time.monotonic()))
            put = lambda seq, n: z.put(keys.delta(world, "feeder"), _delta(world, seq, n),
                                       congestion_control=zenoh.CongestionControl.BLOCK)
            _wait(lambda: digests, 60, "the victim's first digest")
            for seq in range(1, 36):  # 35 deltas of 50 triples: a replica of 1,750 facts
                put(seq, 50)
            _, st = _wait(lambda: (s := _stats(z, world))[1]["vv"].get("feeder") == 35 and s, 30,
                          "the 35 deltas applied")
            assert st["triples"] == 1750

            hostile: dict = {}
            asker = threading.Thread(target=lambda: hostile.update(zip(
                ("seconds", "reply", "error"), _ask(z, world, "sparql", {"query": HOSTILE}, 30.0))))
            asker.start()
            time.sleep(0.3)  # it is running now (the agent's budget is 5 s)
            seen_before = len(digests)
            latencies = []
            for seq in range(36, 41):  # deltas keep applying while it runs
                put(seq, 1)
                dt, st = _stats(z, world)
                latencies.append(dt)
            applied = _wait(lambda: _stats(z, world)[1]["vv"].get("feeder") == 40, 5, "deltas 36..40 applied")
            asker.join(30)
            print(f"\nstats latency while the hostile query ran: "
                  f"{', '.join(f'{1000 * x:.1f}' for x in latencies)} ms; hostile reply after "
                  f"{hostile['seconds']:.2f} s: {hostile['error']}")
            assert applied and max(latencies) < 2.0, latencies
            assert len(digests) > seen_before, "no digest while the hostile query ran"
            assert hostile["error"] is not None and hostile["error"]["error"] == "timeout", hostile
            assert "5000 ms" in hostile["error"]["message"] and 4.5 < hostile["seconds"] < 15.0
            # an ordinary query after it is answered by a fresh query process
            _, ok, err = _ask(z, world, "sparql", {"query": "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"}, 15.0)
            assert err is None and ok["answers"] == [{"n": 1755 + _onto_size(z, world)}], (ok, err)

            # asking for more than the agent allows gets the agent's limit, not a longer run
            again = threading.Thread(target=lambda: _ask(z, world, "sparql", {"query": HOSTILE, "budget_ms": 60_000},
                                                         10.0), daemon=True)
            again.start()
            time.sleep(0.3)
            pid = _stats(z, world)[1].get("sparql", {}).get("pid")
            t0 = time.monotonic()
            agent.send_signal(signal.SIGINT)
            code = agent.wait(timeout=15)
            stopped = time.monotonic() - t0
            print(f"SIGINT -> exit {code} in {stopped:.2f} s")
            assert code == 0 and stopped < 5.0
            assert pid is not None and not _alive(pid), "the query process outlived its agent"
    finally:
        if agent.poll() is None:
            agent.kill()
            agent.wait(10)


def _onto_size(z, world: str) -> int:
    _, reply, _ = _ask(z, world, "sparql", {"query": "ASK { ?s ?p ?o }"}, 15.0)
    # "ASK over N facts and M ontology triples: …"
    return int(reply["explanation"][0].split(" and ")[1].split()[0])


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:
        return f.read().split()[2] != "Z"
