"""Every predicate answers off the loop, and any query can be cancelled (issue 16): a real
``pmk agent`` process on loopback zenoh, a plain zenoh client.

- A big ``spatial`` query (a generated layout of towers, each a cup on a small table) runs on a
  job thread: meanwhile ``stats`` answers and the deltas put meanwhile (moving cups off their
  tables) apply; the spatial reply is the scene as it was when asked — every cup on its table,
  computed here from the ontology's sizes — with the vv of that moment.
- A long ``temporal`` (all pairs of 1,500 intervals) and the hostile SPARQL of
  test_query_budget.py, asked with a ``query_id``, are cancelled by ``query/<agent>/cancel``:
  each ends in a ``cancelled`` reply_err, well before its budget; the query process is started
  afresh and answers the next query; a bad cancel is refused and changes nothing."""

from __future__ import annotations

import random
import subprocess
import sys
import threading
import time

import pytest
import zenoh
from rdflib import Literal, URIRef

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.vocab import IOC, PMK, RDF, graph_iri, individual
from pmk_net.wire import Delta
from tests.integration.test_query_budget import HOSTILE, _ask, _wait

POSE = (PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw)


class Feeder:
    def __init__(self, z, world: str) -> None:
        self.z, self.world, self.seq = z, world, 0

    def put(self, add=(), remove=()) -> int:
        self.seq += 1
        d = Delta(agent="feeder", seq=self.seq, time_ns=time.time_ns(), graph=graph_iri(self.world, "feeder"),
                  add=tuple(add), remove=tuple(remove))
        self.z.put(keys.delta(self.world, "feeder"), d.to_msgpack(), congestion_control=zenoh.CongestionControl.BLOCK)
        return self.seq


def _pose(s: URIRef, x: float, y: float, z: float) -> list:
    return [(s, p, Literal(float(v))) for p, v in zip(POSE, (x, y, z, 0.0))]


def _stats(z, world: str) -> dict:
    dt, reply, err = _ask(z, world, "stats", {}, 15.0)
    assert reply is not None, f"stats got no answer in {dt:.1f} s: {err}"
    return reply["answers"][0]


def _applied(z, world: str, seq: int, timeout: float = 30.0) -> dict:
    return _wait(lambda: (s := _stats(z, world))["vv"].get("feeder", 0) >= seq and s, timeout, f"delta {seq} applied")


@pytest.mark.slow
def test_predicates_answer_off_the_loop_and_queries_cancel(world, seed_endpoint):
    onto = load_ontology()
    table_h = float(onto.value(IOC.SmallTable, PMK.height))
    agent = subprocess.Popen([sys.executable, "-m", "pmk_net.cli", "agent", "victim", "--world", world,
                              "--connect", seed_endpoint, "--listen", "tcp/127.0.0.1:0"], stdin=subprocess.DEVNULL)
    digests: list[float] = []
    try:
        with zenoh.open(zenoh_config(ZenohOptions(connect=(seed_endpoint,)))) as z:
            z.declare_subscriber(keys.digest(world, "victim"), lambda s: digests.append(time.monotonic()))
            _wait(lambda: digests, 60, "the victim's first digest")
            feed, rng = Feeder(z, world), random.Random(world)
            towers = 1200  # a cup on a small table, 2 m apart on a grid: 2,400 located objects
            cells = rng.sample(range(60 * 60), towers)
            for k0 in range(0, towers, 100):
                add = []
                for k in range(k0, min(towers, k0 + 100)):
                    x, y = 2.0 * (cells[k] % 60), 2.0 * (cells[k] // 60)
                    table, cup = URIRef(individual(world, f"table{k}")), URIRef(individual(world, f"cup{k}"))
                    dx = rng.uniform(-0.05, 0.05)
                    add += [(table, RDF.type, IOC.SmallTable), (cup, RDF.type, IOC.Cup)]
                    add += _pose(table, x, y, 0.0) + _pose(cup, x + dx, y, table_h)
                feed.put(add)
            asked_at = _applied(z, world, feed.seq)["vv"]["feeder"]

            # --- a big spatial query on a job thread; stats and deltas meanwhile ----------------
            big: dict = {}
            asker = threading.Thread(target=lambda: big.update(zip(("seconds", "reply", "error"), _ask(
                z, world, "spatial", {"relation": "on", "query_id": "big"}, 60.0))))
            asker.start()
            _wait(lambda: "big" in _stats(z, world)["running"] or big, 30, "the spatial query running")
            moved, during = [], []
            while not big and len(moved) < towers:
                k = len(moved)
                cup = URIRef(individual(world, f"cup{k}"))
                x, y = 2.0 * (cells[k] % 60), 2.0 * (cells[k] // 60)
                seq = feed.put(add=[(cup, PMK.positionZ, Literal(5.0))])  # lifted off its table
                moved.append(k)
                st = _stats(z, world)
                if not big:  # answered while the spatial query had not replied yet
                    during.append((seq, st["vv"].get("feeder", 0), st["running"]))
            asker.join(60)
            assert big["reply"] is not None, big
            on = {(a["subject"].rsplit("/", 1)[-1], a["object"].rsplit("/", 1)[-1]) for a in big["reply"]["answers"]}
            print(f"\nspatial over {2 * towers} objects: {big['seconds']:.2f} s, {len(on)} on-pairs; "
                  f"{len(during)} stats answered and {max((d[1] for d in during), default=0) - asked_at} "
                  f"deltas applied while it ran")
            assert on == {(f"cup{k}", f"table{k}") for k in range(towers)}  # the scene as it was asked
            assert big["reply"]["vv"]["feeder"] == asked_at
            assert any(applied > asked_at and "big" in running for _, applied, running in during), during
            # once it has replied, a query sees the moved cups
            _applied(z, world, feed.seq)
            _, now, _ = _ask(z, world, "spatial", {"relation": "on"}, 60.0)
            assert len(now["answers"]) == towers - len(moved)

            # --- cancel a long temporal (a job thread) ------------------------------------------
            probe = URIRef(individual(world, "probe"))
            for i in range(1500):
                feed.put(add=[(probe, PMK.positionX, Literal(float(i)))],
                         remove=[(probe, PMK.positionX, Literal(float(i - 1)))] if i else ())
            _applied(z, world, feed.seq)
            spec = {"subject": "probe", "predicate": "pmk:positionX"}
            _cancelled(z, world, "temporal", {"a": spec, "b": spec, "relation": "meets", "query_id": "t1"}, "t1")

            # --- cancel the hostile sparql (the query process is killed and started again) -------
            # its text parsed once (a query cancelled while it is parsed never reaches the process)
            restarts = _stats(z, world)["sparql"]["restarts"]
            _, _, err = _ask(z, world, "sparql", {"query": HOSTILE, "budget_ms": 100}, 15.0)
            assert err["error"] == "timeout", err
            restarts = _wait(lambda: (n := _stats(z, world)["sparql"]["restarts"]) > restarts and n, 15,
                             "the query process restarted after a timeout")
            _cancelled(z, world, "sparql", {"query": HOSTILE, "query_id": 42}, 42,
                       lambda st: st["sparql"]["sent"] == 1)  # in the query process, not on its way
            _wait(lambda: _stats(z, world)["sparql"]["restarts"] == restarts + 1, 15, "the query process restarted")
            _, ok, err = _ask(z, world, "sparql", {"query": "ASK { ?s ?p ?o }"}, 15.0)
            assert err is None and ok["answers"] == [{"boolean": True}], (ok, err)

            # --- bad cancels: refused, nothing changes ------------------------------------------
            _, ok, _ = _ask(z, world, "cancel", {"id": "nobody"}, 10.0)
            assert ok["answers"] == [{"id": "nobody", "cancelled": False}]
            for bad in ({}, {"id": ""}, {"id": [1]}, {"id": "x", "more": 1}):
                _, ok, err = _ask(z, world, "cancel", bad, 10.0)
                assert ok is None and err["error"] == "bad_request", (bad, ok, err)
            before = _stats(z, world)
            assert before["running"] == [] and before["vv"]["feeder"] == feed.seq
            assert agent.poll() is None
    finally:
        if agent.poll() is None:
            agent.kill()
            agent.wait(10)


def _cancelled(z, world: str, predicate: str, args: dict, qid, also=lambda st: True) -> None:
    """Ask a long query named ``qid``, cancel it once it runs (and ``also(stats)`` holds); it ends
    in ``cancelled``."""
    long: dict = {}
    asker = threading.Thread(target=lambda: long.update(zip(("seconds", "reply", "error"),
                                                            _ask(z, world, predicate, args, 30.0))))
    asker.start()
    _wait(lambda: (str(qid) in (st := _stats(z, world))["running"] and also(st)) or long, 15,
          f"{predicate} {qid} running")
    assert not long, f"{predicate} ended before it could be cancelled: {long}"
    _, ok, err = _ask(z, world, "cancel", {"id": qid}, 10.0)
    assert err is None and ok["answers"] == [{"id": str(qid), "cancelled": True}], (ok, err)
    asker.join(30)
    print(f"{predicate} cancelled: its reply after {long['seconds']:.2f} s: {long['error']}")
    assert long["reply"] is None and long["error"]["error"] == "cancelled", long
    assert str(qid) not in _stats(z, world)["running"]
