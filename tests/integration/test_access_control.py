"""Zenoh access control with user/password authentication (PROTOCOL.md §7, issue 8), through
a real router and real agent processes: what a user with valid credentials still cannot do,
and what a session without them (or with a wrong password) cannot do at all.

test_transport_access.py holds the basic case (another agent's delta key, a non-agent's delta);
this file holds the rest of the allow-list: a writer name no agent has, queryables and tokens
under another agent's name, and authentication failures.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace

import msgpack
import pytest
import zenoh

from conftest import DriverProc, free_port
from pmk_net.transport import keys
from pmk_net.transport.access import client_options, router_options, write_dictionary
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.transport.link import settle
from pmk_net.vocab import PMK, graph_iri, individual

pytestmark = pytest.mark.slow

AGENTS = ["alice", "bob", "mallory"]
BLOCK = zenoh.CongestionControl.BLOCK


def _delta(world: str, agent: str, seq: int, what: str) -> bytes:
    return msgpack.packb({"v": 1, "agent": agent, "seq": seq, "time_ns": time.time_ns(),
                          "graph": graph_iri(world, agent), "add": [[individual(world, what), str(PMK.mass), 1.0]],
                          "remove": []}, use_bin_type=True)


@pytest.fixture
def secured(tmp_path, world):
    creds = {a: f"pw-{a}-{i}" for i, a in enumerate([*AGENTS, "asker"])}
    dictionary = write_dictionary(tmp_path / "users.txt", creds)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = router_options(ZenohOptions(mode="router", listen=(endpoint,)), world=world,
                            dictionary_file=dictionary, agents=AGENTS)
    procs: list[DriverProc] = []

    def session(user: str | None, password: str | None = None, mode: str = "client") -> zenoh.Session:
        opts = ZenohOptions(connect=(endpoint,))
        if user is not None:
            opts = replace(client_options(opts, user=user, password=password or creds[user]), mode=mode)
        return zenoh.open(zenoh_config(opts))

    def agent(name: str) -> DriverProc:
        p = DriverProc(name, world, endpoint, "--secure", json.dumps({"user": name, "password": creds[name]}))
        procs.append(p)
        return p

    with zenoh.open(zenoh_config(router)):
        try:
            yield agent, session
        finally:
            for p in procs:
                p.close()


def test_an_agent_may_publish_only_its_own_delta_key(secured, world):
    agent, session = secured
    alice, bob = agent("alice"), agent("bob")
    seq = bob.cmd("assert", add=[[individual(world, "cup"), str(PMK.mass), 0.2]])["seq"]
    alice.cmd("wait", vv={"bob": seq})
    with session("mallory") as z:
        # a writer name that no agent has, and bob's: both dropped by the router
        z.put(keys.delta(world, "eve"), _delta(world, "eve", 1, "eve-thing"), congestion_control=BLOCK)
        z.put(keys.delta(world, "bob"), _delta(world, "bob", seq + 1, "forged"), congestion_control=BLOCK)
        # queryables and a token under alice's name: never declared to anyone
        fake = z.declare_queryable(keys.snapshot(world, "alice"), lambda q: (q.reply(q.key_expr, b"\xc1"), q.drop()))
        token = z.liveliness().declare_token(keys.agent_token(world, "zed"))
        z.put(keys.delta(world, "mallory"), _delta(world, "mallory", 1, "own"), congestion_control=BLOCK)
        # her own delta went last on the same link: once it is applied, the others would have arrived
        for p in (alice, bob):
            st = p.cmd("wait", vv={"mallory": 1})
            assert "eve" not in st["vv"] and st["vv"]["bob"] == seq, (p.name, st["vv"])
            assert st["stats"]["rejected"] == {}, (p.name, st["stats"]["rejected"])
            assert "zed" not in {m["agent"] for m in st["members"]}, st["members"]
        with session("asker") as asker:
            replies = list(asker.get(keys.snapshot(world, "alice"), timeout=5,
                                     consolidation=zenoh.ConsolidationMode.NONE))
            oks = [msgpack.unpackb(r.ok.payload.to_bytes(), raw=False) for r in replies if r.ok is not None]
            assert len(replies) == 1 and oks and oks[0]["agent"] == "alice", replies
            # a non-agent may ask anyone, and put no delta of its own
            asker.put(keys.delta(world, "asker"), _delta(world, "asker", 1, "x"), congestion_control=BLOCK)
            stats = list(asker.get(keys.query(world, "alice", "stats"), timeout=5))
            assert stats and stats[0].ok is not None
        fake.undeclare()
        token.undeclare()
    st = alice.cmd("state")
    assert "asker" not in st["vv"] and "eve" not in st["vv"]


@pytest.mark.parametrize("who", ["anonymous", "wrong password"])
def test_without_valid_credentials_a_session_reaches_nobody(secured, world, who):
    agent, session = secured
    alice = agent("alice")
    before = alice.cmd("state")
    if who == "wrong password":
        # a client that authenticates is refused at open(): the router closed the link
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            session("mallory", "not-her-password")
        # a peer gets no such error at open() (it may run alone): it must reach nobody
        z = session("mallory", "not-her-password", mode="peer")
    else:
        z = session(None)
    try:
        assert settle(z) == 0  # the router refused the link: no peer, no router
        z.put(keys.delta(world, "alice"), _delta(world, "alice", 1, "x"), congestion_control=BLOCK)
        z.put(keys.delta(world, "mallory"), _delta(world, "mallory", 1, "x"), congestion_control=BLOCK)
        assert list(z.get(keys.query(world, "alice", "stats"), timeout=1)) == []
    finally:
        z.close()
    # a credentialed writer's delta after them: once it is here, theirs would have been too
    with session("mallory") as m:
        m.put(keys.delta(world, "mallory"), _delta(world, "mallory", 1, "own"), congestion_control=BLOCK)
        st = alice.cmd("wait", vv={"mallory": 1})
    assert st["stats"]["rejected"] == before["stats"]["rejected"] == {}
    assert st["hashes"].get("alice") == before["hashes"].get("alice")
