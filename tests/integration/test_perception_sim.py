"""Perception on real pybullet renders of a small world of tagged boxes and cylinders on a table.

Ground truth is read here, by the test, before perception runs; while perception runs, every
pybullet call that reports a body's pose is patched to raise, so the path cannot peek.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient
from rdflib import Graph, URIRef

from pmk_net.geometry import look_at, pose_to_transform, rotation_z, yaw_of
from pmk_net.perception import Sensor, TaggedObject, TagDetector, Tracker, observe
from pmk_net.perception.observe import yaw_difference
from pmk_net.perception.pictures import draw_detections, save_png, top_view
from pmk_net.sim.camera import enable_egl, link_camera2world, render
from pmk_net.sim.tags import TAG_LIFT, tagged_body
from pmk_net.vocab import IOC, PMK

W = "https://w3id.org/pmk-net/world/perc/"
CAM = W + "fixedcam"
SENSOR = Sensor(iri=CAM, algorithm=str(IOC.ArucoTagDetection), min_range=0.1, max_range=1.5)
TABLE_TOP = 0.74
LOGS = Path(__file__).resolve().parents[2] / "logs" / "perception"
POSE_CALLS = ("getBasePositionAndOrientation", "getLinkState", "getLinkStates", "getAABB",
              "getBaseVelocity", "getClosestPoints", "getContactPoints")

# name, shape, (w, d, h), (x, y) on the table, yaw, tag id, tag size, tag offset (x, y) or None
OBJECTS = [
    ("crate1", "box", (0.20, 0.16, 0.10), (0.15, -0.12), 0.4, 11, 0.05, None),
    ("tin1", "cylinder", (0.07, 0.07, 0.12), (-0.12, 0.10), -1.1, 12, 0.045, None),
    ("block1", "box", (0.08, 0.08, 0.05), (0.02, 0.16), 2.6, 13, 0.05, None),
    ("stand1", "box", (0.24, 0.14, 0.03), (-0.15, -0.14), -0.3, 14, 0.04, (0.07, 0.0)),
]


class World:
    """The test world: a table, tagged objects, the truth about them, and a fixed camera."""

    def __init__(self, renderer: str = "tiny") -> None:
        self.client = BulletClient(pybullet.DIRECT)
        self.renderer = renderer
        if renderer == "egl":
            enable_egl(self.client)
        self.table = tagged_body(self.client, shape="box", size=(0.9, 0.76, TABLE_TOP),
                                 position=(0, 0, 0), yaw=0.0, tag_id=16, tag_size=0.06,
                                 tag_offset=(0.38, 0.30, TABLE_TOP), rgba=(0.55, 0.4, 0.25, 1))
        self.bodies, self.catalogue = {}, []
        for name, shape, size, (x, y), yaw, tag, tsize, off in OBJECTS:
            offset = (off[0], off[1], size[2]) if off else (0.0, 0.0, size[2])
            self.bodies[name] = tagged_body(
                self.client, shape=shape, size=size, position=(x, y, TABLE_TOP), yaw=yaw,
                tag_id=tag, tag_size=tsize, tag_offset=offset, rgba=(0.9, 0.75, 0.1, 1))
            self.catalogue.append(TaggedObject(
                tag=tag, iri=W + name, class_iri=str(IOC.Thing), tag_size=tsize,
                tag_offset=offset, size=size, shape=shape))
        self.camera2world = look_at([0.35, -0.55, TABLE_TOP + 0.75], [0.0, 0.0, TABLE_TOP])

    def truth(self, name: str) -> tuple[np.ndarray, float]:
        """Bottom-face centre and yaw of a body (test-side ground truth)."""
        pos, orn = self.client.getBasePositionAndOrientation(self.bodies[name])
        T = pose_to_transform(pos, orn)
        h = next(o[2][2] for o in OBJECTS if o[0] == name)
        return T[:3, 3] - T[:3, 2] * h / 2, yaw_of(T[:3, :3])

    def move(self, name: str, x: float, y: float, yaw: float) -> None:
        h = next(o[2][2] for o in OBJECTS if o[0] == name)
        q = pybullet.getQuaternionFromEuler([0, 0, yaw])
        self.client.resetBasePositionAndOrientation(self.bodies[name], [x, y, TABLE_TOP + h / 2], q)

    def frame(self, camera2world=None, width=640, height=480, time_ns=1):
        return render(self.client, self.camera2world if camera2world is None else camera2world,
                      width=width, height=height, fov_y_deg=45, camera=CAM, near=0.1, far=3.0,
                      renderer=self.renderer, time_ns=time_ns)


@pytest.fixture
def no_ground_truth(monkeypatch):
    """While active, any pybullet call that reads a pose raises."""
    def peek(*args, **kwargs):
        raise AssertionError("the perception path read simulator ground truth")
    for name in POSE_CALLS:
        monkeypatch.setattr(pybullet, name, peek)


def perceive(world, frame):
    return observe(frame, TagDetector(), world.catalogue, SENSOR)


def _errors(world, observations):
    errs = {}
    for o in observations:
        pos, yaw = world.truth(o.iri.rsplit("/", 1)[1])
        errs[o.iri] = (float(np.linalg.norm(np.array(o.position) - pos)),
                       yaw_difference(o.yaw, yaw))
    return errs


@pytest.mark.slow
@pytest.mark.parametrize("renderer", ["tiny", "egl"])
def test_fixed_camera_perceives_every_object_near_its_true_pose(renderer, monkeypatch):
    world = World(renderer)
    with monkeypatch.context() as m:
        for name in POSE_CALLS:
            m.setattr(pybullet, name, lambda *a, **k: (_ for _ in ()).throw(
                AssertionError("perception read ground truth")))
        frame = world.frame()
        result = perceive(world, frame)
    seen = {o.iri for o in result.observations}
    assert seen == {W + o[0] for o in OBJECTS}, result.rejected
    errs = _errors(world, result.observations)
    pos_err = sorted(e[0] for e in errs.values())
    assert pos_err[-1] < 0.006, errs
    assert max(math.degrees(e[1]) for e in errs.values()) < 2.0, errs
    for o in result.observations:  # perceived boxes hug the true ones
        pos, yaw = world.truth(o.iri.rsplit("/", 1)[1])
        spec = next(c for c in world.catalogue if c.iri == o.iri)
        lo, hi = spec.aabb(pos, yaw)
        assert np.abs(np.array(o.aabb_min) - lo).max() < 0.008
        assert np.abs(np.array(o.aabb_max) - hi).max() < 0.008


def test_the_perception_path_fails_loudly_if_it_reads_ground_truth(no_ground_truth):
    world = World()
    with pytest.raises(AssertionError, match="ground truth"):
        world.truth("crate1")  # the guard is live: a peek anywhere would fail the tests
    frame = world.frame(width=320, height=240)
    assert perceive(world, frame).observations  # rendering and perceiving need no peeking


def test_an_occluded_tag_yields_no_fact():
    world = World()
    # a plate hovering between the camera and block1's tag
    pos, _ = world.truth("block1")
    tag_at = pos + [0, 0, 0.05 + TAG_LIFT]
    cam = world.camera2world[:3, 3]
    mid = tag_at + 0.3 * (cam - tag_at)
    plate = world.client.createVisualShape(pybullet.GEOM_BOX, halfExtents=[0.05, 0.05, 0.003],
                                           rgbaColor=[0.2, 0.2, 0.8, 1])
    world.client.createMultiBody(0, -1, plate, basePosition=mid.tolist())
    result = perceive(world, world.frame())
    seen = {o.iri for o in result.observations}
    assert W + "block1" not in seen
    assert seen == {W + o[0] for o in OBJECTS if o[0] != "block1"}


def test_out_of_range_tags_yield_no_fact():
    world = World()
    near = Sensor(iri=CAM, algorithm=SENSOR.algorithm, min_range=0.1, max_range=0.6)
    result = observe(world.frame(), TagDetector(), world.catalogue, near)
    assert result.observations == []
    assert len([r for r in result.rejected if "out of range" in r.reason]) == len(OBJECTS)


def test_a_tag_too_small_in_the_image_yields_no_fact():
    world = World()
    far = look_at([1.2, -2.0, TABLE_TOP + 1.6], [0, 0, TABLE_TOP])
    result = observe(world.frame(far, 320, 240), TagDetector(), world.catalogue,
                     Sensor(iri=CAM, algorithm=SENSOR.algorithm, min_range=0.1, max_range=5))
    assert result.observations == []


def _wrist_arm(client):
    """A post with one revolute link (a stand-in for a robot arm) carrying a camera."""
    post = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.02, 0.02, 0.3])
    link = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=[0.1, 0.01, 0.01])
    return client.createMultiBody(
        baseMass=0, baseCollisionShapeIndex=post, basePosition=[0.0, -0.6, TABLE_TOP + 0.3],
        linkMasses=[0.1], linkCollisionShapeIndices=[-1], linkVisualShapeIndices=[link],
        linkPositions=[[0, 0, 0.35]], linkOrientations=[[0, 0, 0, 1]],
        linkInertialFramePositions=[[0, 0, 0]], linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0], linkJointTypes=[pybullet.JOINT_REVOLUTE], linkJointAxis=[[0, 0, 1]])


@pytest.mark.slow
def test_a_camera_on_a_moving_link_places_objects_from_the_joint_state():
    world = World()
    arm = _wrist_arm(world.client)
    # camera 0.1 m along the link, looking down and towards +y of the link
    link2cam = look_at([0.0, 0.0, 0.0], [0.0, 0.6, -0.55], up=[0, 0, 1])
    truths = {o[0]: world.truth(o[0]) for o in OBJECTS}
    seen_total = set()
    for angle in (-0.25, 0.2):
        world.client.resetJointState(arm, 0, angle)
        cam2world = link_camera2world(world.client, arm, 0, link2cam)
        frame = world.frame(cam2world)
        for o in perceive(world, frame).observations:
            pos, yaw = truths[o.iri.rsplit("/", 1)[1]]
            assert np.linalg.norm(np.array(o.position) - pos) < 0.008
            assert yaw_difference(o.yaw, yaw) < math.radians(3)
            seen_total.add(o.iri)
    assert len(seen_total) >= 3


@pytest.mark.slow
def test_tracker_replaces_a_moved_pose_and_keeps_an_object_that_left_the_view():
    world = World()
    tracker, graph = Tracker(), Graph()

    def step(t):
        up = tracker.update(perceive(world, world.frame(width=640, height=480,
                                                        time_ns=t)).observations)
        for tr in up.remove:
            graph.remove(tr)
        for tr in up.add:
            graph.add(tr)
        return up

    step(1)
    assert {str(s) for s in graph.subjects(PMK.tagId, None)} == {W + o[0] for o in OBJECTS}
    world.move("block1", 0.05, 0.05, 1.0)       # moved within view
    world.move("tin1", 3.0, 3.0, 0.0)           # gone from view
    up = step(2)
    x = [v.toPython() for v in graph.objects(URIRef(W + "block1"), PMK.positionX)]
    pos, _ = world.truth("block1")
    assert len(x) == 1 and abs(x[0] - pos[0]) < 0.006
    assert (URIRef(W + "tin1"), PMK.lastSeenNs, None) in graph      # not retracted
    tin_x = [v.toPython() for v in graph.objects(URIRef(W + "tin1"), PMK.positionX)]
    assert tin_x == [pytest.approx(-0.12, abs=0.006)]               # its last seen place
    assert not any(s == URIRef(W + "crate1") for s, _, _ in up.add)  # still: nothing new


@pytest.mark.slow
def test_pictures_draw_detections_on_the_tags_and_a_top_view():
    world = World()
    frame = world.frame()
    result = perceive(world, frame)
    img = draw_detections(frame, result, {c.tag: c.iri.rsplit("/", 1)[1] for c in world.catalogue})
    # every outline drawn lies on its tag: the drawn green pixels sit at the detected corners,
    # which reproject from the true tag pose within a pixel or two
    for tp in result.poses:
        spec = next(c for c in world.catalogue if c.tag == tp.detection.tag_id)
        pos, yaw = world.truth(spec.iri.rsplit("/", 1)[1])
        centre = pos + rotation_z(yaw) @ (np.array(spec.tag_offset) + [0, 0, TAG_LIFT])
        p = frame.world2camera[:3, :3] @ centre + frame.world2camera[:3, 3]
        uv = frame.K[:2, :2] @ (p[:2] / p[2]) + frame.K[:2, 2]
        assert np.linalg.norm(tp.detection.corners.mean(axis=0) - uv) < 1.5
        u, v = np.round(tp.detection.corners[1]).astype(int)
        patch = img[v - 2:v + 3, u - 2:u + 3].reshape(-1, 3)
        assert any(px[1] > 180 and px[0] < 120 for px in patch)  # green outline there
    png = save_png(LOGS / "fixedcam_detections.png", img)
    truth = []
    for o in OBJECTS:
        pos, yaw = world.truth(o[0])
        lo, hi = next(c for c in world.catalogue if c.iri == W + o[0]).aabb(pos, yaw)
        truth.append((o[0], lo, hi))
    top = top_view(LOGS / "top_view.png", result.observations,
                   [(o.iri, "on", W + "table") for o in result.observations], truth=truth)
    assert png.stat().st_size > 10_000 and top.stat().st_size > 10_000
