"""Three agents, a late joiner, a wildcard query, and a kill -9 with restart — each agent in
its own process, over real zenoh on 127.0.0.1 (PROTOCOL.md §2, §4–§6)."""

from __future__ import annotations

import hashlib
import time

import pytest

from conftest import query_all

from pmk_net.vocab import PMK, individual

NAMES = ("ana", "ben", "cai")


def _fact(world: str, ident: str, value: float) -> list:
    return [individual(world, ident), str(PMK.mass), value]


def _mass_query(world: str, ident: str) -> dict:
    return {"query": f"SELECT ?m WHERE {{ <{individual(world, ident)}> <{PMK.mass}> ?m }}"}


def _wait_all(agents, vv: dict[str, int], timeout: float = 20) -> list[dict]:
    return [a.cmd("wait", vv=vv, timeout=timeout) for a in agents]


def _same_digests(states: list[dict]) -> None:
    first = states[0]
    for s in states[1:]:
        assert s["vv"] == first["vv"]
        assert s["hashes"] == first["hashes"]


def _expected_hash(lines: list[str]) -> str:
    """§6 computed independently: the sum of SHA-256 of canonical lines, mod 2^256."""
    total = sum(int.from_bytes(hashlib.sha256(l.encode()).digest(), "big") for l in lines)
    return format(total % (1 << 256), "064x")


def test_three_agents_agree_and_answer_each_others_facts(spawn, client, world):
    agents = [spawn(n) for n in NAMES]
    vv = {}
    for i, a in enumerate(agents):
        vv[a.name] = a.cmd("assert", add=[_fact(world, f"thing{i}", i + 0.5)])["seq"]
    for a in agents:  # then all three write at once
        a.send("bulk", n=300, prefix=f"http://example.org/{world}/")
    for a in agents:
        vv[a.name] = a.result(timeout=60)["seq"]
    assert vv == {n: 301 for n in NAMES}
    states = _wait_all(agents, vv)
    _same_digests(states)
    # the hash of ana's graph is what §6 says it is, computed here from the triples alone
    dbl = "^^<http://www.w3.org/2001/XMLSchema#double>"
    lines = [f"<{individual(world, 'thing0')}> <{PMK.mass}> \"0.5\"{dbl} ."]
    lines += [f"<http://example.org/{world}/ana/s{i}> <{PMK.mass}> \"{float(i)!r}\"{dbl} ." for i in range(300)]
    assert states[0]["hashes"]["ana"] == _expected_hash(lines)
    # a fact asserted in ana is answered by cai, and query/*/sparql hears every live agent once
    replies = query_all(client, "*", "sparql", _mass_query(world, "thing0"), expect=len(NAMES))
    assert sorted(r.agent for r in replies) == sorted(NAMES), [(r.agent, r.key, r.reply and r.reply.vv) for r in replies]
    for r in replies:
        assert r.reply is not None and r.reply.answers == [{"m": 0.5}], r


@pytest.mark.slow
def test_late_joiner_after_ten_thousand_deltas(spawn, world):
    a, b = spawn("writer"), spawn("reader")
    n = 10_000
    seq = a.cmd("bulk", n=n, timeout=120)["seq"]
    assert seq == n
    state_b = b.cmd("wait", vv={"writer": n}, timeout=60)
    t0 = time.perf_counter()
    late = spawn("late")
    state_late = late.cmd("wait", vv={"writer": n}, timeout=60)
    caught_up = time.perf_counter() - t0
    state_a = a.cmd("state")
    _same_digests([state_a, state_b, state_late])
    assert state_late["stats"]["counters"].get("snapshots.loaded", 0) >= 1
    print(f"late joiner started and caught up {n} deltas in {caught_up:.2f} s")


@pytest.mark.slow
def test_kill_9_is_noticed_and_the_restarted_agent_catches_up(spawn, client, world):
    a, b, c = spawn("ana"), spawn("ben"), spawn("cai")
    for x in (a, b):
        x.cmd("wait_alive", agents=list(NAMES))
    seq_c = c.cmd("bulk", n=50)["seq"]
    _wait_all([a, b], {"cai": seq_c})
    t_kill = time.time_ns()
    c.kill()
    for x in (a, b):
        state = x.cmd("wait_departed", agent="cai", timeout=2)
        left = next(m for m in state["members"] if m["agent"] == "cai")
        assert not left["alive"] and left["left_ns"] - t_kill < 2_000_000_000
        print(f"{x.name} noticed the kill of cai after {(left['left_ns'] - t_kill) / 1e6:.1f} ms")
    # query/*/sparql now hears the two live agents, each still holding cai's graph
    ask = {"query": "ASK { ?s ?p ?o }"}
    replies = query_all(client, "*", "sparql", ask, expect=2)
    assert [r.agent for r in replies] == ["ana", "ben"] and all(r.reply.vv["cai"] == seq_c for r in replies)
    # knowledge outlives its author: cai's graph stays, and answers say it is from a departed agent
    reply = a.cmd("ask", predicate="sparql", args={"query": "ASK { ?s ?p ?o }"})["reply"]
    assert reply["vv"]["cai"] == seq_c
    assert any("cai (departed)" in line for line in reply["explanation"])
    seq_a = a.cmd("assert", add=[_fact(world, "while-away", 1.0)])["seq"]
    c2 = spawn("cai")
    assert c2.ready["vv"].get("cai") == seq_c  # adopted its own graph before writing
    seq_c2 = c2.cmd("assert", add=[_fact(world, "back", 2.0)])["seq"]
    assert seq_c2 == seq_c + 1
    states = _wait_all([a, b, c2], {"ana": seq_a, "cai": seq_c2})
    _same_digests(states)
