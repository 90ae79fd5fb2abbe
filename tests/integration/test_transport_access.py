"""Zenoh access control (PROTOCOL.md §7): through a router with credentials, an agent's deltas
are believed only from that agent; a session without credentials cannot join."""

from __future__ import annotations

import json
import time

import msgpack

import zenoh
from rdflib import Literal, URIRef

from conftest import DriverProc, free_port
from pmk_net.transport import keys
from pmk_net.transport.access import client_options, router_options, write_dictionary
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.transport.link import settle
from pmk_net.vocab import PMK, graph_iri, individual
from pmk_net.wire import Delta

AGENTS = ["alice", "bob", "mallory"]


def test_only_the_writer_may_publish_its_deltas(tmp_path, world):
    creds = {a: f"pw-{a}-{i}" for i, a in enumerate([*AGENTS, "asker"])}
    dictionary = write_dictionary(tmp_path / "users.txt", creds)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    sec = lambda user: json.dumps({"user": user, "password": creds[user]})
    router = router_options(ZenohOptions(mode="router", listen=(endpoint,)), world=world,
                            dictionary_file=dictionary, agents=AGENTS)
    procs: list[DriverProc] = []
    with zenoh.open(zenoh_config(router)):
        try:
            alice = DriverProc("alice", world, endpoint, "--secure", sec("alice"))
            procs.append(alice)
            bob = DriverProc("bob", world, endpoint, "--secure", sec("bob"))
            procs.append(bob)
            seq = bob.cmd("assert", add=[[individual(world, "cup"), str(PMK.mass), 0.2]])["seq"]
            alice.cmd("wait", vv={"bob": seq})
            # mallory holds valid credentials, but only for her own key
            fake = Delta(agent="bob", seq=seq + 1, time_ns=1, graph=graph_iri(world, "bob"),
                         add=((URIRef(individual(world, "cup")), PMK.mass, Literal(9.0)),))
            own = Delta(agent="mallory", seq=1, time_ns=2, graph=graph_iri(world, "mallory"),
                        add=((URIRef(individual(world, "note")), PMK.mass, Literal(1.0)),))
            opts = client_options(ZenohOptions(connect=(endpoint,)), user="mallory", password=creds["mallory"])
            with zenoh.open(zenoh_config(opts)) as z:
                block = zenoh.CongestionControl.BLOCK
                z.put(keys.delta(world, "bob"), fake.to_msgpack(), congestion_control=block)
                z.put(keys.delta(world, "alice"), fake.to_msgpack(), congestion_control=block)
                z.put(keys.delta(world, "mallory"), own.to_msgpack(), congestion_control=block)
                # her own delta went after the forged ones on the same link: once it is applied,
                # the forged ones would have arrived — the router dropped them
                for agent in (alice, bob):
                    state = agent.cmd("wait", vv={"mallory": 1})
                    assert state["vv"]["bob"] == seq
                    assert state["stats"]["rejected"] == {}, (agent.name, state["stats"]["rejected"])
            # a client that is no agent may ask but publish no delta
            opts = client_options(ZenohOptions(connect=(endpoint,)), user="asker", password=creds["asker"])
            with zenoh.open(zenoh_config(opts)) as z:
                z.put(keys.delta(world, "asker"), Delta(agent="asker", seq=1, time_ns=3, graph=graph_iri(world, "asker"),
                                                       add=own.add).to_msgpack())
                # a digest is allowed; once alice heard it, she would have heard the delta before it
                digest = {"v": 1, "agent": "asker", "time_ns": 4, "ontology": "0" * 64, "vv": {}, "hashes": {}}
                z.put(keys.digest(world, "asker"), msgpack.packb(digest), congestion_control=zenoh.CongestionControl.BLOCK)
                deadline = time.monotonic() + 10
                while True:
                    replies = list(z.get(keys.query(world, "alice", "stats"), timeout=5))
                    stats = msgpack.unpackb(replies[0].ok.payload.to_bytes())["answers"][0]
                    if "asker" in stats["digests_agree"] or time.monotonic() > deadline:
                        break
                assert "asker" in stats["digests_agree"] and "asker" not in stats["vv"]
                assert stats["rejected_total"] == 0
            # without credentials a session reaches nobody
            with zenoh.open(zenoh_config(ZenohOptions(connect=(endpoint,)))) as anon:
                assert settle(anon) == 0
        finally:
            for p in procs:
                p.close()
