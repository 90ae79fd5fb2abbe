"""Perception in the project's simulated world (pmk_net.sim.world), on a scene written for this
test and unlike both case studies: rotated objects, a cup and a can standing on the mainTable,
the smallTable turned, no robot in view. Ground truth is read by the test only."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from pmk_net.perception import Sensor, TaggedObject, TagDetector, Tracker, observe
from pmk_net.perception.observe import yaw_difference
from pmk_net.sim.tags import tab_box
from pmk_net.vocab import IOC, individual
from pmk_net.wire.actions import Look

SCENE = """
[world]
name = "perctest"

[[object]]
id = "mainTable"
class = "MainTable"
tag = 6
position = [0.0, 0.3825, 0.0]

[[object]]
id = "smallTable"
class = "SmallTable"
tag = 4
position = [-0.18, 0.42, 0.765]
yaw = 0.5

[[object]]
id = "cup07"
class = "Cup"
tag = 9
position = [0.20, 0.62, 0.765]
yaw = -0.8

[[object]]
id = "can03"
class = "Can"
tag = 5
position = [0.07, 0.72, 0.765]
yaw = 2.2

[[object]]
id = "box02"
class = "Box"
tag = 3
position = [0.24, 0.34, 0.765]
yaw = 0.1

[[robot]]
id = "yumi"
class = "YuMi"
position = [0.0, 0.0, 0.765]
yaw = 1.5707963267948966

[[camera]]
id = "overhead"
position = [0.12, 0.28, 1.70]
look_at = [0.02, 0.40, 0.765]
width = 640
height = 480
fov = 55.0

[customer]
position = [2.0, 2.0, 0.0]
"""


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    scene_mod = pytest.importorskip("pmk_net.sim.scene")
    world_mod = pytest.importorskip("pmk_net.sim.world")
    path = tmp_path_factory.mktemp("scene") / "perctest.toml"
    path.write_text(SCENE)
    scene = scene_mod.load_scene(path)
    with world_mod.World(scene) as w:
        yield scene, w


def _catalogue(scene):
    return [TaggedObject(tag=o.tag, iri=individual(scene.world, o.id), class_iri=o.class_iri,
                         tag_size=o.tag_size, tag_offset=o.tag_offset, size=o.size,
                         shape=o.shape) for o in scene.objects]


@pytest.mark.slow
def test_a_third_scene_is_perceived_from_images_only(world, monkeypatch):
    scene, w = world
    truth = w.ground_truth()["objects"]
    sensor = Sensor(iri=str(IOC.FixedCamera), algorithm=str(IOC.ArucoTagDetection),
                    min_range=0.1, max_range=1.5)
    with monkeypatch.context() as m:
        for name in ("getBasePositionAndOrientation", "getAABB", "getBaseVelocity"):
            m.setattr(pybullet, name, lambda *a, **k: (_ for _ in ()).throw(
                AssertionError("perception read ground truth")))
        frame = w.frame("overhead")
        result = observe(frame, TagDetector(), _catalogue(scene), sensor)
        update = Tracker().update(result.observations)
    seen = {o.iri.rsplit("/", 1)[1] for o in result.observations}
    assert seen == {o.id for o in scene.objects}, result.rejected
    errors = []
    for o in result.observations:
        g = truth[o.iri.rsplit("/", 1)[1]]
        err = float(np.linalg.norm(np.subtract(o.position, g["position"])))
        errors.append(err)
        # small tags far away are mostly wrong in depth: ~1 % of the range at 20 px
        assert err < 0.015, (o.iri, err)
        assert yaw_difference(o.yaw, g["yaw"]) < math.radians(2), o.iri
        # the perceived box agrees with the simulator's AABB of the body (but for the lip a
        # box's rim tag sits on: it sticks out along the box's y)
        lo, hi = g["aabb"]
        spec = scene.object(o.iri.rsplit("/", 1)[1])
        axes = [0, 2] if tab_box(spec.size, spec.tag_offset, spec.tag_normal, spec.tag_size) else [0, 1, 2]
        assert np.abs(np.subtract(o.aabb_min, lo))[axes].max() < 0.03, o.iri
        assert np.abs(np.subtract(o.aabb_max, hi))[axes].max() < 0.03, o.iri
    assert np.median(errors) < 0.005, errors
    assert update.source == {"sensor": sensor.iri, "algorithm": sensor.algorithm}
    assert len(update.add) == 14 * len(scene.objects) and update.remove == []


def test_the_fixed_camera_of_the_ontology_is_a_sensor():
    from pmk_net.knowledge.ontology import load_ontology
    sensor = Sensor.from_graph(load_ontology(), str(IOC.FixedCamera))
    assert (sensor.min_range, sensor.max_range) == (0.1, 1.5)
    assert sensor.algorithm == str(IOC.ArucoTagDetection)


@pytest.fixture(scope="module")
def ioclab():
    scene_mod = pytest.importorskip("pmk_net.sim.scene")
    world_mod = pytest.importorskip("pmk_net.sim.world")
    from pathlib import Path
    scene = scene_mod.load_scene(Path(__file__).resolve().parents[2] / "scenes" / "ioclab.toml")
    with world_mod.World(scene) as w:
        yield scene, w


@pytest.mark.slow
@pytest.mark.parametrize("robot, camera", [("yumi", "yumi-wrist-camera"),
                                           ("tiago", "tiago-head-camera")])
def test_moving_cameras_place_the_serving_table_from_the_robot_state(ioclab, robot, camera):
    scene, w = ioclab
    table = scene.object("servingTable")
    target = [table.position[0], table.position[1], table.position[2] + table.size[2]]
    moved = w.act(robot, Look(camera=camera, target=target))
    assert moved.ok, moved
    truth = w.ground_truth()["objects"]["servingTable"]
    frame = w.frame(camera)  # its camera2world comes from the robot's joint state
    sensor = Sensor(iri=frame.camera, algorithm=str(IOC.ArucoTagDetection), min_range=0.1,
                    max_range=5.0)
    seen = {o.iri.rsplit("/", 1)[1]: o for o in
            observe(frame, TagDetector(), _catalogue(scene), sensor).observations}
    assert "servingTable" in seen, list(seen)
    o = seen["servingTable"]
    assert np.linalg.norm(np.subtract(o.position, truth["position"])) < 0.015
    assert yaw_difference(o.yaw, truth["yaw"]) < math.radians(2)


def _true_boxes(scene, truth):
    """World AABBs from the simulator's poses and the scene's sizes (no collision margins)."""
    from pmk_net.geometry import box_aabb, cylinder_aabb
    out = {}
    for o in scene.objects:
        g = truth[o.id]
        w_, d_, h_ = o.size
        out[o.id] = (cylinder_aabb(g["position"], max(w_, d_), h_)
                     if o.shape in ("cylinder", "stemmedGlass", "cup")
                     else box_aabb(g["position"], g["yaw"], w_, d_, h_))
    return out


def _margins(a, b, tol=0.01):
    """Signed margins of Table 1's on/inside tests (positive: holds), tolerance ``tol``."""
    (alo, ahi), (blo, bhi) = a, b
    within = min(min(alo[k] - blo[k], bhi[k] - ahi[k]) for k in (0, 1)) + tol
    contact = tol - abs(alo[2] - bhi[2])
    overlap = min(ahi[2], bhi[2]) - max(alo[2], blo[2]) - tol
    return {"on": min(within, contact), "inside": min(within, overlap)}


@pytest.mark.slow
def test_perceived_facts_give_the_spatial_situation_of_the_truth(ioclab):
    """Case 1 from images only: the relations the reasoning draws from the fixed camera's facts
    are those Table 1 gives on the simulator's true boxes (computed here), for every pair the
    truth decides by more than the perception error (8 mm)."""
    from pathlib import Path

    from rdflib import Graph

    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.perception.pictures import footprints, top_view
    from pmk_net.reasoning import Context, answer

    scene, w = ioclab
    onto = load_ontology()
    sensor = Sensor.from_graph(onto, str(IOC.FixedCamera))
    facts = Graph()
    seen = observe(w.frame("fixed-camera"), TagDetector(), _catalogue(scene), sensor)
    for t in Tracker().update(seen.observations).add:
        facts.add(t)
    ctx = Context(scene.world, ontology=onto, facts=facts)
    rel = {(a["subject"].rsplit("/", 1)[1], a["relation"], a["object"].rsplit("/", 1)[1])
           for a in answer(ctx, "spatial", {}).answers}
    boxes = _true_boxes(scene, w.ground_truth()["objects"])
    ids = sorted({o.iri.rsplit("/", 1)[1] for o in seen.observations})
    decided = 0
    for a in ids:
        for b in ids:
            if a == b:
                continue
            for name, m in _margins(boxes[a], boxes[b]).items():
                if abs(m) > 0.008:
                    decided += 1
                    assert ((a, name, b) in rel) == (m > 0), (a, name, b, round(m, 4))
    # the case's own situation is among what the truth decides
    for a, name, b in [("wineglass01", "inside", "box01"), ("can01", "on", "smallTable"),
                       ("smallTable", "on", "mainTable")]:
        assert _margins(boxes[a], boxes[b])[name] > 0.008 and (a, name, b) in rel
    assert decided >= 30
    logs = Path(__file__).resolve().parents[2] / "logs" / "perception"
    png = top_view(logs / "ioclab_top_view.png", footprints(facts),
                   [r for r in sorted(rel) if r[1] in ("on", "inside")],
                   title="ioclab: perceived by the fixed camera")
    assert png.stat().st_size > 10_000
