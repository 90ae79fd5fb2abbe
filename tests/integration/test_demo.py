"""``pmk demo`` end to end: real processes (world server with pybullet, recorder, YuMi and TIAGo
agents) on real zenoh over 127.0.0.1, real rendering and OpenCV, the real reasoning.

The demo's own exit code is checked against the simulator's ground truth by the demo (the only
place ground truth is used); these tests hold it to that, read the MCAP it left, and check the
account reads like the paper's Section 5.9 (questions in the paper's order, a plan, a result).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from pmk_net.lab.demo import shipped_scene

LOGS = Path(__file__).resolve().parents[2] / "logs"

pytestmark = pytest.mark.slow

ORDER = ["perception(", "spatial(", "robot-reachability-grasping(", "placement-region(",
         "robot-reachability-placement("]


def run_demo(tmp_path: Path, name: str, *extra: str, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pmk_net.cli", "demo", name, "--logs", str(tmp_path),
                           "--timeout", "600", *extra],
                          capture_output=True, text=True, timeout=timeout)


def yumi_lines(out: str) -> list[str]:
    return [l.split("|", 1)[1] for l in out.splitlines() if l.strip().startswith("yumi |")]


def assert_paper_order(out: str) -> None:
    text = "\n".join(yumi_lines(out))
    at = [text.find(q) for q in ORDER]
    assert all(i >= 0 for i in at), dict(zip(ORDER, at))
    assert at == sorted(at), dict(zip(ORDER, at))


def recorded(tmp_path: Path) -> Path:
    (mcap,) = list(tmp_path.glob("*.mcap"))
    assert mcap.stat().st_size > 1000
    return mcap


def assert_both_agents_recorded(mcap: Path) -> None:
    from mcap.reader import make_reader
    with open(mcap, "rb") as f:
        topics = {ch.topic for ch in make_reader(f).get_summary().channels.values()}
    assert any(t.endswith("/delta/yumi") for t in topics), topics
    assert any(t.endswith("/delta/tiago") for t in topics), topics


@pytest.fixture(scope="module")
def serve_wine(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    """One serve-wine run for the tests that read it (recorded with the perceived frames)."""
    logs = tmp_path_factory.mktemp("serve-wine")
    return logs, run_demo(logs, "serve-wine", "--frames")


def _exported(serve_wine) -> Path:
    """The run exported for Foxglove by ``pmk inspect --foxglove`` (once for the tests that read it)."""
    tmp_path, res = serve_wine
    assert res.returncode == 0, res.stdout[-2000:]
    out = tmp_path / "export" / "fox.mcap"  # beside the recording, not among the *.mcap it is found by
    if not out.exists():
        out.parent.mkdir(exist_ok=True)
        done = subprocess.run([sys.executable, "-m", "pmk_net.cli", "inspect", str(recorded(tmp_path)), "--foxglove",
                               str(out)], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
    return out


def test_serve_wine(serve_wine) -> None:
    tmp_path, res = serve_wine
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "RESULT: SUCCESS" in res.stdout
    assert "push can01" in res.stdout  # the can is too wide and heavy to pick: PMK says push
    assert_paper_order(res.stdout)
    assert_both_agents_recorded(recorded(tmp_path))


def test_serve_wine_seen_in_foxglove(serve_wine) -> None:
    """The run exported for Foxglove: every channel decodes through its embedded schema; each
    entity's and image's frame reaches the world at its own timestamp; each image has its
    annotations at the same timestamp; at the end, TIAGo's scene holds exactly the individuals
    it knows were perceived, and the wineglass where TIAGo's knowledge puts it: at the customer."""
    import cv2
    import numpy as np
    from rdflib import URIRef

    from pmk_net.knowledge.ontology import functional_properties
    from pmk_net.lab.demo import SERVED_WITHIN
    from pmk_net.recording.inspect import knowledge_of
    from pmk_net.recording.load import Recording
    from pmk_net.sim.scene import load_scene
    from pmk_net.vocab import PMK, individual, short
    from tests.foxglove_read import ns, read_export, top_view

    tmp_path, res = serve_wine
    mcap, fx = recorded(tmp_path), read_export(_exported(serve_wine))
    assert {"foxglove.SceneUpdate", "foxglove.FrameTransforms", "foxglove.CompressedImage",
            "foxglove.ImageAnnotations", "foxglove.Log", "foxglove.CameraCalibration"} <= fx.schemas()
    images = [(topic, m) for topic, items in fx.topics.items() for _, s, m in items if s == "foxglove.CompressedImage"]
    assert len(images) >= 3 and {t.split("/")[2] for t, _ in images} == {"yumi", "tiago"}
    notes = {(topic.rsplit("/", 1)[0], ns(m.timestamp)) for topic, items in fx.topics.items()
             for _, s, m in items if s == "foxglove.ImageAnnotations"}
    for topic, m in images:
        assert (topic.rsplit("/", 1)[0], ns(m.timestamp)) in notes, topic
        assert fx.reaches_world(m.frame_id, ns(m.timestamp)), (topic, m.frame_id)
        assert cv2.imdecode(np.frombuffer(m.data, np.uint8), cv2.IMREAD_COLOR).shape[2] == 3
    for topic, items in fx.topics.items():
        for _, s, m in items:
            if s == "foxglove.SceneUpdate":
                for e in m.entities:
                    assert fx.reaches_world(e.frame_id, ns(e.timestamp)), (topic, e.id, e.frame_id)
    # the end, as TIAGo's own replica held it (its last digest), rebuilt here independently
    rec = Recording.load(mcap)
    tiago = knowledge_of(rec, "tiago", rec.end).replica(functional_properties()).merged.graph
    perceived = {short(s) for s in set(tiago.subjects(PMK.perceivedBy, None))}
    scene = fx.last("/beliefs/tiago")
    things = {e.id: e for e in scene.entities if "/" not in e.id and e.id != "customer"}
    assert set(things) == perceived and "wineglass01" in perceived
    glass = URIRef(individual(rec.world, "wineglass01"))
    believed = [float(tiago.value(glass, p).toPython()) for p in (PMK.positionX, PMK.positionY)]
    drawn = (things["wineglass01"].cylinders or things["wineglass01"].cubes)[0].pose.position
    assert (drawn.x, drawn.y) == pytest.approx(believed, abs=1e-6)
    customer = load_scene(shipped_scene("ioclab.toml")).customer
    assert np.hypot(drawn.x - customer[0], drawn.y - customer[1]) <= SERVED_WITHIN
    import json

    from pmk_net.view import LAYOUT
    panels = json.loads(LAYOUT.read_text())["configById"].values()
    shown = {p["imageMode"]["imageTopic"] for p in panels if p.get("imageMode", {}).get("imageTopic")}
    shown |= {t for p in panels for t in p.get("topics", {}) if t != "/truth"}  # no ground truth in a file
    shown |= {p.get("topicToRender") for p in panels} - {None}
    shown |= {s["value"].split(".")[0] for p in panels for s in p.get("paths", [])}
    assert shown <= set(fx.topics), shown - set(fx.topics)  # the shipped layout opens this run's topics
    LOGS.mkdir(exist_ok=True)
    top_view(scene, LOGS / "foxglove-serve-wine-tiago.png", "serve-wine: TIAGo's beliefs at the end")


def test_serve_wine_arms_and_steps_in_foxglove(serve_wine) -> None:
    """The robots' own state in the same export: each arm's tool-point frame reaches the world
    at every stamp it has, at the pose the robot's facts state; TIAGo's hand ends where TIAGo's
    knowledge puts the glass it serves; the Log holds each step the robots printed, with its
    outcome and reason, and nothing else."""
    import collections

    import numpy as np
    from rdflib import URIRef

    from pmk_net.geometry import quat_to_matrix, transform
    from pmk_net.knowledge.ontology import functional_properties
    from pmk_net.recording.load import Recording
    from pmk_net.recording.rebuild import state_at
    from pmk_net.vocab import IOC, PMK, individual
    from tests.foxglove_read import read_export

    tmp_path, res = serve_wine
    fx = read_export(_exported(serve_wine))
    arms = {c for _, p, c, _ in fx.tf if "/" in c}
    assert "tiago/TIAGo_Arm" in arms and any(a.startswith("yumi/YuMi_") for a in arms), arms
    for stamp, parent, child, _ in fx.tf:
        if child in arms:
            assert parent == child.split("/")[0] and fx.reaches_world(child, stamp), (child, stamp)
    rec = Recording.load(recorded(tmp_path))
    # every recorded delta, as the export draws them: TIAGo's last digest (knowledge_of) may
    # precede its last step's facts by up to a digest period
    facts = state_at(rec, rec.end).replica(functional_properties()).merged.graph
    arm = IOC.TIAGo_Arm
    v = [float(facts.value(arm, p).toPython()) for p in (PMK.toolX, PMK.toolY, PMK.toolZ, PMK.toolQX,
                                                         PMK.toolQY, PMK.toolQZ, PMK.toolQW)]
    end = max(t for t, *_ in fx.tf)
    T = fx.world_pose("tiago/TIAGo_Arm", end)
    assert np.allclose(T, transform(quat_to_matrix(v[3:]), v[:3]), atol=1e-6)
    glass = [float(facts.value(URIRef(individual(rec.world, "wineglass01")), p).toPython())
             for p in (PMK.positionX, PMK.positionY)]
    assert np.hypot(T[0, 3] - glass[0], T[1, 3] - glass[1]) < 0.15  # the hand holds it out
    # the Log: one "step done/failed" per step each robot printed (✓/✗), with the same words
    printed = collections.Counter()
    for line in res.stdout.splitlines():
        who, _, text = line.partition("|")
        text = text.strip()
        if text[:1] in "✓✗" and text[:1]:
            printed[(who.strip(), "done" if text[0] == "✓" else "failed", text.split(": ", 1)[1])] += 1
    logged = collections.Counter()
    for _, _, m in fx.topics["/log"]:
        if m.message.startswith(("step done: ", "step failed: ")):
            outcome = m.message.split(":", 1)[0].split()[1]
            logged[(m.name, outcome, m.message.split(": ", 2)[2])] += 1
    assert printed and logged == printed, (logged - printed, printed - logged)
    started = [m for _, _, m in fx.topics["/log"] if m.message.startswith("step started: (")]
    assert len(started) == sum(printed.values())


def test_serve_coffee(tmp_path: Path) -> None:
    """Case 2 with the same code: the glass in the way is picked and placed, not pushed, and
    the cup is taken from the top, by the YuMi's fingers and by TIAGo's hand at its rim."""
    res = run_demo(tmp_path, "serve-coffee")
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "pick wineglass01" in res.stdout and "push wineglass01" not in res.stdout
    assert "✓ 1. pick wineglass01" in res.stdout and "✓ 2. place wineglass01" in res.stdout, res.stdout[-4000:]
    cup_picks = [l for l in res.stdout.splitlines() if "✓" in l and "pick cup01" in l]
    assert any("TIAGo_Arm" in l for l in cup_picks) and any("YuMi" in l for l in cup_picks), cup_picks
    assert all("(top grasp)" in l for l in cup_picks), cup_picks
    assert_both_agents_recorded(recorded(tmp_path))
    from mcap.reader import make_reader
    with open(recorded(tmp_path), "rb") as f:  # without --frames the recorder keeps knowledge only
        assert not [c.topic for c in make_reader(f).get_summary().channels.values() if "/frames/" in c.topic]


def third_scene(tmp_path: Path) -> Path:
    """The wine scene with no box, the glass standing on the mainTable's right region, and a
    cup on the smallTable's drinks region in the can's stead: other objects in other places,
    another obstacle (one the gripper can take, so PMK says pick it, not push it)."""
    blocks = shipped_scene("ioclab.toml").read_text().split("[[object]]")
    out = [blocks[0]]
    for block in blocks[1:]:
        if 'id = "box01"' in block:
            continue
        if 'id = "wineglass01"' in block:
            block = "\n".join("position = [0.32, 0.45, 0.765]" if l.startswith("position") else l
                              for l in block.splitlines()) + "\n"
        if 'id = "can01"' in block:
            block = block.replace('class = "Can"', 'class = "Cup"').replace("tag = 5", "tag = 9")
        out.append(block)
    path = tmp_path / "third.toml"
    path.write_text("[[object]]".join(out))
    assert 'id = "box01"' not in path.read_text() and 'class = "Cup"' in path.read_text()
    return path


def test_a_third_scene_with_no_change_of_code(tmp_path: Path) -> None:
    scene = third_scene(tmp_path)
    res = run_demo(tmp_path, "serve-wine", "--scene", str(scene))
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "pick can01" in res.stdout and "push can01" not in res.stdout  # a cup: picked, not pushed
    assert "pick wineglass01 from wineglass01-spot on mainTable" in res.stdout  # no box this time
    assert "RESULT: SUCCESS" in res.stdout


def test_a_grasp_that_slips_is_never_reported_as_success(tmp_path: Path) -> None:
    res = run_demo(tmp_path, "serve-wine", "--fault", "slip")
    assert res.returncode != 0
    assert "RESULT: SUCCESS" not in res.stdout
    assert "RESULT: FAILURE" in res.stdout
    yumi = "\n".join(yumi_lines(res.stdout))
    assert "✗" in yumi and "replanning" in yumi            # noticed, then tried again
    assert "RESULT failed" in yumi                         # and stopped with a clear message
    assert "NOT served" in res.stdout                      # the simulator agrees
