"""``pmk view`` live: a real agent process asserts a generated layout's facts on loopback zenoh,
``pmk view`` joins the world afterwards (so it must fetch what it missed from the agents' logs),
and a WebSocket client speaking Foxglove's protocol (subprotocol ``foxglove.sdk.v1``) checks the
channels advertised, subscribes, and decodes a scene whose entities are the layout's objects at
the layout's geometry."""

from __future__ import annotations

import asyncio
import base64
import json
import os
import struct
import subprocess
import sys
import time

import pytest
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory

from pmk_net.wire.codec import encode_triple
from tests.view_layouts import object_facts, random_layout, robot_facts

pytestmark = pytest.mark.slow


def _start_view(world: str, seed: str) -> tuple[subprocess.Popen, int]:
    # a client of the seed, as a viewer should join: as a peer it needs a direct link to each
    # agent, which gossip dials once and never again (docs/reliability.md) — the seed, a peer,
    # relays nothing between peers, so a missed link left the view blind (1 run in 8-11 failed)
    proc = subprocess.Popen([sys.executable, "-m", "pmk_net.cli", "view", "--world", world, "--connect", seed,
                             "--mode", "client", "--port", "0", "--no-truth"],
                            stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1", "PMK_LOG_LEVEL": "20"})
    line = proc.stdout.readline()
    assert line.startswith("{"), line
    ready = json.loads(line)
    assert ready["view"] and ready["world"] == world
    return proc, ready["port"]


async def _scene(port: int, topic: str, want: set[str], timeout: float = 30.0) -> tuple[dict, dict]:
    """The advertised channels, and the first scene on ``topic`` whose entity ids hold ``want``."""
    import websockets

    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                  max_size=None) as ws:
        assert ws.subprotocol == "foxglove.sdk.v1"
        channels: dict[str, dict] = {}
        subscribed, decode = False, None
        deadline = time.monotonic() + timeout
        seen: list[set[str]] = []
        refused = 0
        while time.monotonic() < deadline:
            try:
                msg = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(msg, str):
                op = json.loads(msg)
                if op.get("op") == "advertise":
                    channels.update({c["topic"]: c for c in op["channels"]})
                if op.get("op") == "status" and "Unknown channel ID" in str(op.get("message")):
                    # foxglove-sdk sends a channel's advertise before it files the channel under
                    # the client (rust/foxglove/src/websocket/connected_client.rs,
                    # advertise_channels): a client quick enough is told the channel is unknown
                    subscribed = False
                    refused += 1
                if not subscribed and topic in channels:
                    ch = channels[topic]
                    assert ch["schemaName"] == "foxglove.SceneUpdate" and ch["encoding"] == "protobuf"
                    decode = DecoderFactory().decoder_for("protobuf", Schema(
                        id=1, name=ch["schemaName"], encoding="protobuf", data=base64.b64decode(ch["schema"])))
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": ch["id"]}]}))
                    subscribed = True
                continue
            opcode, sub = struct.unpack_from("<BI", msg)
            if opcode != 1 or sub != 7:
                continue
            scene = decode(msg[13:])
            ents = {e.id: e for e in scene.entities}
            if want <= set(ents):
                return channels, ents
            seen.append(set(ents))
        raise AssertionError(f"no scene on {topic} with {sorted(want)} within {timeout} s (channels: {sorted(channels)}, "
                             f"subscribed: {subscribed} (refused {refused}), scenes: {[sorted(s) for s in seen[-3:]]} of {len(seen)})")


def test_a_foxglove_client_sees_what_the_agent_believes(world, seed_endpoint, spawn):
    layout = random_layout(int(time.time()) % 1000, world=world, n=3)
    agent = spawn("tiago")
    facts = robot_facts(world, layout.robot, layout.base) + [t for o in layout.objects for t in object_facts(world, o, time.time_ns())]
    assert agent.cmd("assert", add=[encode_triple(t) for t in facts])["ok"]
    view, port = _start_view(world, seed_endpoint)
    ok = False
    try:
        names = {o.name for o in layout.objects}
        channels, ents = asyncio.run(_scene(port, "/beliefs/tiago", names))
        assert {"/beliefs", "/beliefs/tiago", "/tf", "/log"} <= set(channels)
        assert channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"
        for o in layout.objects:  # each entity at the layout's own geometry
            e = ents[o.name]
            prim = (e.cylinders if o.round else e.cubes)[0]
            got = (prim.pose.position.x, prim.pose.position.y, prim.pose.position.z)
            assert got == pytest.approx(o.centre, abs=1e-6)
            assert (prim.size.x, prim.size.y, prim.size.z) == pytest.approx(o.size, abs=1e-6)
            assert e.frame_id == "world"
        assert f"robot/{layout.robot}" in ents and ents[f"robot/{layout.robot}"].frame_id == layout.robot
        # the agent moves one thing; the live view follows
        moved = layout.objects[1]
        shifted = type(moved)(moved.name, moved.cls, (moved.position[0] + 0.1, *moved.position[1:]), moved.yaw,
                              moved.size, moved.round)
        old = [encode_triple(t) for t in object_facts(world, moved, 0) if "lastSeen" not in str(t[1])]
        new = [encode_triple(t) for t in object_facts(world, shifted, time.time_ns()) if "lastSeen" not in str(t[1])]
        assert agent.cmd("assert", add=new, remove=old)["ok"]

        async def until_moved() -> float:
            for _ in range(40):
                _, e = await _scene(port, "/beliefs", {moved.name})
                prim = (e[moved.name].cylinders if moved.round else e[moved.name].cubes)[0]
                if abs(prim.pose.position.x - shifted.centre[0]) < 1e-6:
                    return prim.pose.position.x
            raise AssertionError("the view never showed the move")
        assert asyncio.run(until_moved()) == pytest.approx(shifted.centre[0], abs=1e-6)
        ok = True
    finally:
        view.terminate()
        code = view.wait(15)
        err = view.stderr.read()
        if not ok:  # what the view saw (its zenoh links, what it fetched), next to the failure
            print("the view's stderr:", err[-20000:])
        view.stdout.close()
        view.stderr.close()
    assert code == 0, err[-3000:]
    assert "Callback failed" not in err and "Traceback" not in err, err[-3000:]  # clients came and went cleanly
