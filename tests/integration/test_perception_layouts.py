"""Perception on layouts nobody tuned (issue 12, failure classes 1 and 2), in the real simulated
world: real pybullet rendering, the real detector, PMK's reasoning over what was seen.

Class 1: a drink standing within 5 cm of its box's centre was not perceived, or hid the box (the
box's tag floated over the open box's centre), so the drink counted as standing on the
mainTable. Each layout here is drawn at random (box pose, drink and where in the box); the
expected poses are the generator's own numbers, never the simulator's.

Class 2: a drink near the box's outer corner is outside the fixed camera's view; PMK's
``perception`` predicate must say so (checked against the pinhole projection of the generator's
numbers), and the YuMi must find it by looking with its wrist camera.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from rdflib import Graph

from pmk_net.geometry import Intrinsics, look_at, rotation_z
from pmk_net.knowledge.ontology import load_ontology
from pmk_net.perception import Sensor, TagDetector, TaggedObject, observe
from pmk_net.perception.observe import observation_triples
from pmk_net.reasoning import Context, answer
from pmk_net.vocab import IOC, individual

from tests.box_scenes import CAMERA, TABLE_TOP, WALL, scene_text
from tests.executors import yumi_mission

pytestmark = pytest.mark.slow

def near_centre_layouts(n: int, seed: int) -> list[tuple]:
    """Boxes on the mainTable's right half, any yaw; a glass or a cup within 5 cm of the
    box's centre."""
    rng = random.Random(seed)
    out = []
    for k in range(n):
        box = (rng.uniform(0.12, 0.26), rng.uniform(0.30, 0.42), rng.uniform(-0.7, 0.7))
        r, a = rng.uniform(0.0, 0.05), rng.uniform(-math.pi, math.pi)
        out.append((box, ("WineGlass" if k % 2 == 0 else "Cup", r * math.cos(a), r * math.sin(a))))
    return out


def build(tmp_path, text: str):
    from pmk_net.sim.scene import load_scene
    from pmk_net.sim.world import World
    path = tmp_path / "layout.toml"
    path.write_text(text)
    scene = load_scene(path)
    return scene, World(scene)


def perceive(scene, world) -> tuple[dict, Graph]:
    sensor = Sensor(iri=str(IOC.FixedCamera), algorithm=str(IOC.ArucoTagDetection),
                    min_range=0.1, max_range=1.5)
    objects = [TaggedObject.of(o) for o in scene.catalogue().objects]
    result = observe(world.frame("fixed-camera"), TagDetector(), objects, sensor)
    facts = Graph()
    for o in result.observations:
        for t in observation_triples(o):
            facts.add(t)
    return {o.iri.rsplit("/", 1)[1]: o for o in result.observations}, facts


@pytest.mark.parametrize("layout", near_centre_layouts(4, seed=1212), ids=lambda l: l[1][0])
def test_a_drink_near_its_boxs_centre_is_seen_in_the_box_and_hides_nothing(tmp_path, layout):
    box, drink = layout
    scene, world = build(tmp_path, scene_text("near", box, drink))
    try:
        seen, facts = perceive(scene, world)
    finally:
        world.close()
    assert {"box01", "drink01"} <= set(seen), (sorted(seen), layout)
    want = {"box01": np.array([box[0], box[1], TABLE_TOP]),
            "drink01": np.array([*np.array(box[:2]) + rotation_z(box[2])[:2, :2] @ drink[1:],
                                 TABLE_TOP + WALL])}
    for name, at in want.items():
        assert np.linalg.norm(np.subtract(seen[name].position, at)) < 0.012, (name, seen[name].position, at)
    ctx = Context("near", load_ontology(), facts)
    d, b, t = (individual("near", n) for n in ("drink01", "box01", "mainTable"))
    assert answer(ctx, "spatial", {"subject": d, "relation": "inside", "object": b}).answers
    assert not answer(ctx, "spatial", {"subject": d, "relation": "on", "object": t}).answers


def pinhole_sees(point, margin: float = 8.0) -> bool:
    """The shipped fixed camera's pinhole, built here from the scene's own numbers."""
    cam = CAMERA
    c2w = look_at(cam["position"], cam["look_at"], up=(0.0, 1.0, 0.0))
    fy = (cam["height"] / 2) / math.tan(math.radians(cam["fov"]) / 2)
    K = Intrinsics(fx=fy, fy=fy, cx=cam["width"] / 2, cy=cam["height"] / 2,
                   width=cam["width"], height=cam["height"])
    p = np.linalg.inv(c2w) @ np.array([*point, 1.0])
    u, v = K.project(p[:3].reshape(1, 3))[0]
    return p[2] > 0 and margin <= u <= cam["width"] - margin and margin <= v <= cam["height"] - margin


def shipped_with_glass_at(u: float, v: float) -> str:
    """The shipped serve-wine scene with the glass moved to (u, v) in the box's frame."""
    from pmk_net.lab.demo import shipped_scene
    text = shipped_scene("ioclab.toml").read_text()
    box = np.array([0.305, 0.34])
    x, y = box + [u, v]
    old = "position = [0.305, 0.42, 0.775]"
    assert old in text, "the shipped scene's glass moved: update this test"
    return text.replace(old, f"position = [{x}, {y}, 0.775]")


def test_a_drink_outside_the_fixed_cameras_view_is_found_by_looking(tmp_path):
    from pmk_net.robot.knowing import pose_of
    u, v = 0.105, 0.10  # the box's outer corner, away from the YuMi
    scene, world = build(tmp_path, shipped_with_glass_at(u, v))
    glass_at = np.array([0.305 + u, 0.34 + v, 0.775])
    tag_at = glass_at + [0, 0, 0.2]
    assert not pinhole_sees(tag_at), "the layout must put the glass outside the fixed camera's view"
    try:
        mission, k, lines = yumi_mission(scene, world)
        mission.perceive()
    finally:
        world.close()
    glass = individual(scene.world, "wineglass01")
    got = pose_of(k, glass)
    assert np.linalg.norm(np.subtract(got.position, glass_at)) < 0.015, (got.position, lines)
    assert any("yumi-wrist-camera looked at" in l and "wineglass01" in l for l in lines), lines
    # PMK, from the camera poses the frames asserted: the fixed camera does not cover the
    # glass; the same answer as the pinhole built above from the scene's numbers
    covers = {a["sensor"]: a for a in k.ask("perception", {"artifact": glass}).answers}
    fixed = covers[str(IOC.FixedCamera)]
    assert fixed["covers"] is False and "outside its view" in fixed["coverage"], fixed
