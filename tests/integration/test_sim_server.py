"""The world process over real Zenoh on loopback: frames, actions, state, catalogue, ground truth,
and bad requests that are refused while the process keeps serving."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import msgpack
import numpy as np
import pytest
import zenoh

from pmk_net.errors import SimulationError
from pmk_net.sim.scene import load_scene
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.transport.simlink import SimClient
from pmk_net.wire.actions import ActionResult, Grasp
from pmk_net.transport.config import free_port as _free_port

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "scenes" / "ioclab.toml"
WORLD = "simtest"



@pytest.fixture(scope="module")
def served():
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    proc = subprocess.Popen([sys.executable, "-m", "pmk_net.cli", "sim", "--scene", str(SCENE), "--world", WORLD,
                             "--listen", endpoint], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            cwd=ROOT)
    try:
        line = ""
        while not line.startswith("{"):  # pybullet prints its own banner lines first
            line = proc.stdout.readline()
            assert line, "the world process exited before it was ready"
        ready = json.loads(line)
        assert ready["ready"] and ready["world"] == WORLD
        opts = ZenohOptions(connect=(endpoint,))
        with SimClient(WORLD, opts) as client:
            assert client.wait_ready(10.0)
            yield client, opts, proc
    finally:
        proc.terminate()
        proc.wait(15)
        proc.stdout.close()


@pytest.mark.slow
def test_world_process_serves_frames_state_and_catalogue(served) -> None:
    client, _, _ = served
    scene = load_scene(SCENE)
    cat = client.catalogue()
    assert {o.id for o in cat.objects} == {o.id for o in scene.objects}
    assert all(o.size == scene.object(o.id).size for o in cat.objects)
    assert set(cat.cameras) >= {"fixed-camera", "yumi-wrist-camera", "tiago-head-camera"}
    frame = client.frame("fixed-camera", width=160, height=120)
    assert frame.rgb.shape == (120, 160, 3) and frame.rgb.std() > 5
    assert frame.camera.endswith("/fixed-camera") and frame.time_ns > 0
    assert np.allclose(frame.camera2world[:3, 3], scene.cameras[0].position)
    state = client.robot_state("yumi")
    assert set(state["arms"]) == {"right", "left"} and not state["arms"]["right"]["holding"]
    assert np.allclose(client.robot_state("yumi")["cameras"]["yumi-wrist-camera"],
                       client.frame("yumi-wrist-camera", width=64, height=48).camera2world, atol=1e-6)


@pytest.mark.slow
def test_actions_run_with_physics_in_the_world_process(served) -> None:
    client, _, _ = served
    truth = client.ground_truth()["objects"]
    start = np.array(truth["can01"]["position"])
    contact = start + [0.0275, 0.0, 0.05]
    # a plain map, as any zenoh client sends it; the reply comes back as a record
    res = client.act("yumi", {"type": "push", "arm": "right", "contact": contact.tolist(), "direction": [-1, 0],
                              "distance": 0.06})
    assert isinstance(res, ActionResult) and res.ok and res.action == "push" and res.arm == "right", res
    moved = np.array(client.ground_truth()["objects"]["can01"]["position"]) - start
    assert moved[0] < -0.03


@pytest.mark.slow
def test_bad_requests_are_refused_and_the_world_keeps_serving(served) -> None:
    client, opts, proc = served
    with pytest.raises(SimulationError, match="unknown action"):
        client.act("yumi", {"type": "teleport"})
    with pytest.raises(SimulationError, match="no camera"):
        client.frame("nope")
    with pytest.raises(SimulationError, match="no robot"):
        client.robot_state("r2d2")
    with zenoh.open(zenoh_config(opts)) as s:
        for payload in (b"\xc1garbage", msgpack.packb({"v": 2}), msgpack.packb([1, 2])):
            replies = list(s.get(keys.sim(WORLD, "act", "yumi"), payload=payload, timeout=10.0))
            assert len(replies) == 1 and replies[0].err is not None
            err = msgpack.unpackb(replies[0].err.payload.to_bytes())
            assert err["error"] == "bad_request"
    assert proc.poll() is None
    assert client.robot_state("yumi")["robot"] == "yumi"


@pytest.mark.slow
def test_a_robots_state_does_not_wait_for_another_robots_action(served) -> None:
    """The world serves one action at a time, but a robot's state (as the last finished action
    left it) is answered at once: a TIAGo agent starting while the YuMi acts must not time out."""
    import threading
    import time

    client, opts, _ = served
    glass = load_scene(SCENE).object("wineglass01")
    before = client.robot_state("tiago")
    sent: list[float] = []
    ended: list[float] = []
    result: list[ActionResult] = []
    other = SimClient(WORLD, opts).__enter__()

    def act() -> None:  # a grasp and its lift: seconds of simulation
        sent.append(time.monotonic())
        result.append(other.act("yumi", Grasp(arm="right", mode="lateral", width=0.008,
                                              position=(*glass.position[:2], glass.position[2] + 0.08))))
        ended.append(time.monotonic())

    worker = threading.Thread(target=act)
    worker.start()
    replies = []
    try:
        while worker.is_alive():
            state = client.robot_state("tiago")
            replies.append(time.monotonic())
            assert state["base_position"] == before["base_position"]
    finally:
        worker.join(120)
        other.close()
    assert ended and result and result[0].ok, result
    # answered while the action ran, not queued behind it
    during = [t for t in replies if sent[0] + 0.05 < t < ended[0] - 0.2]
    assert during, (len(replies), result[0].sim_seconds, ended[0] - sent[0])
    # the acting robot's state, asked after its action, is the one that action left
    assert client.robot_state("yumi")["arms"]["right"]["holding"] == result[0].holding
