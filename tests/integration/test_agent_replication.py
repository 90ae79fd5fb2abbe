"""Agents in separate processes replicate each other's deltas over real zenoh (PROTOCOL.md §4, §6)."""

from __future__ import annotations

import pytest

from conftest import query_all

from pmk_net.vocab import PMK, individual


def _fact(world: str, ident: str, value: float) -> list:
    return [individual(world, ident), str(PMK.mass), value]


def _sparql_mass(world: str, ident: str) -> dict:
    return {"query": f"SELECT ?m WHERE {{ <{individual(world, ident)}> <{PMK.mass}> ?m }}"}


def test_two_agents_share_a_fact_and_agree(spawn, client, world):
    a, b = spawn("alpha"), spawn("beta")
    seq = a.cmd("assert", add=[_fact(world, "glass7", 0.25)])["seq"]
    state_b = b.cmd("wait", vv={"alpha": seq}, timeout=10)
    state_a = a.cmd("state")
    assert state_b["hashes"]["alpha"] == state_a["hashes"]["alpha"]
    replies = query_all(client, "beta", "sparql", _sparql_mass(world, "glass7"))
    assert [r.agent for r in replies] == ["beta"]
    assert replies[0].reply.answers == [{"m": 0.25}]
    assert replies[0].reply.vv["alpha"] >= seq
