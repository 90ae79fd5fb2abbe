"""A test driver: one agent in its own process, asserting facts on command.

Reads JSON lines on stdin, answers each with one JSON line on stdout (stderr carries logs):

    {"op": "assert", "add": [[s, p, o]], "remove": []}   -> {"ok": true, "seq": 3}
    {"op": "bulk", "n": 10000, "prefix": "http://x/"}    -> {"ok": true, "seq": 10003}
    {"op": "state"}                                      -> {"ok": true, "vv": …, "hashes": …, …}
    {"op": "wait", "vv": {"a": 3}, "timeout": 10}        -> {"ok": true} once every seq is reached
    {"op": "wait_departed", "agent": "b", "timeout": 2}  -> state, once b's token vanished
    {"op": "wait_alive", "agents": ["a", "b"]}           -> state, once all are members
    {"op": "ask", "predicate": "sparql", "args": {…}}    -> {"ok": true, "reply": …}
    {"op": "write_start", "rate": 50, "prefix": "http://x/"} -> {"ok": true}; a thread writes
        delta i+1 = (<prefix><name>/<i>, pmk:mass, float(i)) at ``rate`` a second, from i = its seq
    {"op": "write_stop"}                                 -> {"ok": true, "seq": last}
    {"op": "quit"}

``state`` also says what the agent applied: ``applied`` (writer -> deltas applied, counted by an
observer of every delta) and ``twice`` (deltas of a writer applied at a seq already applied).

Triples use the wire encoding of PROTOCOL.md §3. For tests only: not part of the product.

    python tests/integration/agent_driver.py NAME --world W --connect tcp/127.0.0.1:PORT
    python tests/integration/agent_driver.py NAME --world W --mode client --connect tcp/127.0.0.1:PORT
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

from pmk_net.agent.runtime import Agent
from pmk_net.cli import configure_logging
from pmk_net.errors import PmkError
from pmk_net.transport.config import ZenohOptions
from pmk_net.vocab import PMK
from pmk_net.wire.codec import decode_triple
from rdflib import Literal, URIRef


def _reached(vv: dict[str, int]):
    return lambda r: all(r.seq(w) >= s for w, s in vv.items())


def _bulk(agent: Agent, n: int, prefix: str) -> int:
    seq = 0
    for i in range(n):
        seq = agent.assert_facts(add=[(URIRef(f"{prefix}{agent.name}/s{i}"), PMK.mass, Literal(float(i)))]).seq
    return seq


class Applied:
    """Counts every delta the agent applies (on its loop thread) and each seq applied again."""

    def __init__(self) -> None:
        self.count: dict[str, int] = {}
        self.seen: dict[str, set[int]] = {}
        self.twice = 0

    def __call__(self, delta) -> None:
        seen = self.seen.setdefault(delta.agent, set())
        self.twice += delta.seq in seen
        seen.add(delta.seq)
        self.count[delta.agent] = self.count.get(delta.agent, 0) + 1


APPLIED = Applied()


class Writing(threading.Thread):
    def __init__(self, agent: Agent, rate: float, prefix: str) -> None:
        super().__init__(daemon=True)
        self.agent, self.period, self.prefix = agent, 1.0 / rate, prefix
        self.halt = threading.Event()
        self.seq = self.written = 0

    def run(self) -> None:
        due = time.monotonic()
        self.written = self.agent.vv().get(self.agent.name, 0)  # delta i+1 always writes triple i
        while not self.halt.is_set():
            i = self.written
            self.seq = self.agent.assert_facts(add=[(URIRef(f"{self.prefix}{self.agent.name}/{i}"), PMK.mass,
                                                     Literal(float(i)))]).seq
            self.written += 1
            due += self.period
            self.halt.wait(max(0.0, due - time.monotonic()))


WRITING: list[Writing] = []


def _state(agent: Agent) -> dict:
    d = agent.digest()
    applied, twice = agent.call(lambda: (dict(APPLIED.count), APPLIED.twice))
    return {"vv": d.vv, "hashes": d.hashes, "members": agent.members(), "stats": agent.statistics(),
            "applied": applied, "twice": twice}


def handle(agent: Agent, cmd: dict) -> dict:
    op = cmd.get("op")
    if op == "assert":
        delta = agent.assert_facts([decode_triple(t) for t in cmd.get("add", [])],
                                   [decode_triple(t) for t in cmd.get("remove", [])])
        return {"seq": delta.seq, "time_ns": delta.time_ns}
    if op == "bulk":
        t0 = time.perf_counter()
        seq = _bulk(agent, int(cmd["n"]), cmd.get("prefix", "http://example.org/bulk/"))
        return {"seq": seq, "seconds": time.perf_counter() - t0}
    if op == "state":
        return _state(agent)
    if op == "wait":
        agent.wait_for(_reached(cmd["vv"]), float(cmd.get("timeout", 10)))
        return _state(agent)
    if op == "wait_departed":
        name = cmd["agent"]
        agent.wait_members(lambda m: m.get(name) is not None and not m.get(name).alive, float(cmd.get("timeout", 5)))
        return _state(agent)
    if op == "wait_alive":
        names = set(cmd["agents"])
        agent.wait_members(lambda m: names <= set(m.alive()), float(cmd.get("timeout", 10)))
        return _state(agent)
    if op == "write_start":
        WRITING.append(Writing(agent, float(cmd.get("rate", 50)), cmd.get("prefix", "http://example.org/w/")))
        WRITING[-1].start()
        return {}
    if op == "write_stop":
        w = WRITING.pop()
        w.halt.set()
        w.join(30)
        return {"seq": w.seq}
    if op == "ask":
        reply = agent.ask(cmd["predicate"], cmd.get("args", {}))
        return {"reply": {"answers": reply.answers, "explanation": reply.explanation, "vv": reply.vv}}
    raise ValueError(f"unknown op {op!r}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("name")
    ap.add_argument("--world", default="testworld")
    ap.add_argument("--mode", default="peer", choices=["peer", "client", "router"])
    ap.add_argument("--listen", action="append", default=[])
    ap.add_argument("--connect", action="append", default=[])
    ap.add_argument("--digest-period", type=float, default=1.0)
    ap.add_argument("--no-recovery", action="store_true", help="plain delta publisher and subscriber (to compare)")
    ap.add_argument("--secure", help="JSON {user, password}: authenticate to a router with access control")
    ns = ap.parse_args()
    os.environ.setdefault("PMK_LOG_TAG", ns.name)
    configure_logging()
    opts = ZenohOptions(mode=ns.mode, listen=tuple(ns.listen), connect=tuple(ns.connect), recovery=not ns.no_recovery)
    if ns.secure:
        from pmk_net.transport.access import client_options

        sec = json.loads(ns.secure)
        opts = client_options(opts, user=sec["user"], password=sec["password"])
    with Agent(ns.world, ns.name, opts, digest_period=ns.digest_period) as agent:
        agent.observe(APPLIED)
        print(json.dumps({"ok": True, "ready": True, "zid": agent.link.zid, "vv": agent.vv()}), flush=True)
        for line in sys.stdin:
            if not line.strip():
                continue
            cmd = json.loads(line)
            if cmd.get("op") == "quit":
                break
            try:
                out = {"ok": True, **handle(agent, cmd)}
            except (PmkError, ValueError, KeyError) as exc:
                out = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
            print(json.dumps(out), flush=True)
    print(json.dumps({"ok": True, "stopped": True}), flush=True)


if __name__ == "__main__":
    main()
