"""A support in doubt is a reason to look (issue 12, class (d); generated serve-wine seed 19: the
box's tag tab cut off at the fixed camera's frame edge, the glass on the box's floor 1 cm over the
mainTable counted as on the mainTable, and the grasp dragged the box away).

- ``support_doubt`` over generated drinks that truly stand on a table or on the floor of a
  box on it (their measured base off by less than half the floor): a drink in a box nobody
  perceived is always in doubt; one on the table with no unseen box, measured closer than the
  "only just" share of the tolerance, never is.
- The Tracker keeps a nearer camera's pose against a farther camera's views within that view's
  error, and takes a real move.
- One process, real pybullet rendering and OpenCV: generated layouts of the lab with the box on
  the mainTable's left, turned so that its tag tab lies beyond the fixed camera's frame (checked
  by a pinhole built here from the scene's numbers) and a glass on its floor in view; after the
  YuMi's search for the glass PMK must say the glass is inside the box, the box seen where the layout put
  it. On main the glass counted as on the mainTable (or on nothing) and the box stayed unseen.
"""

from __future__ import annotations

import math
import random
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pmk_net.geometry import Intrinsics, look_at, rotation_z
from pmk_net.perception import Observation, Tracker
from pmk_net.planning.execute import Pose
from pmk_net.robot import looking
from pmk_net.robot.looking import CONTACT, JUST, support_doubt

from tests.box_scenes import CAMERA, scene_text
from tests.executors import yumi_mission

TOP = 0.767
TABLE = Pose(position=(0.0, 0.38, 0.0), lo=(-0.45, 0.0, 0.0), hi=(0.45, 0.77, TOP))


def _glass(base: float, x: float = 0.0, y: float = 0.4) -> Pose:
    return Pose(position=(x, y, base), lo=(x - 0.025, y - 0.025, base), hi=(x + 0.025, y + 0.025, base + 0.2))


floors = st.floats(0.006, 0.012)


@settings(max_examples=300, deadline=None)
@given(floor=floors, err=st.floats(-0.49, 0.49), box=st.floats(0.2, 0.4))
def test_a_drink_on_the_floor_of_a_box_nobody_perceived_is_in_doubt(floor, err, box):
    base = TOP + floor + err * floor      # truly on the floor; measured within half the floor
    why = support_doubt(_glass(base), [("urn:w/mainTable", TABLE)], [("urn:w/box01", (box, box, 0.15), floor)])
    assert why is not None and "box01" in why, (base, floor, why)
    # the same drink with the box perceived elsewhere: only "only just" can be in doubt
    alone = support_doubt(_glass(base), [("urn:w/mainTable", TABLE)], [])
    gap = base - TOP
    assert (alone is not None) == (JUST * CONTACT < abs(gap) <= CONTACT), (gap, alone)


@settings(max_examples=300, deadline=None)
@given(floor=floors, err=st.floats(-0.49, 0.49), with_box=st.booleans())
def test_a_drink_on_the_table_measured_well_is_not_in_doubt(floor, err, with_box):
    base = TOP + err * floor              # truly on the table
    unseen = [("urn:w/box01", (0.3, 0.3, 0.15), floor)] if with_box else []
    why = support_doubt(_glass(base), [("urn:w/mainTable", TABLE)], unseen)
    assert why is None, (base, floor, why)


def test_a_container_too_small_for_the_drink_or_too_big_for_the_surface_is_no_doubt():
    base = TOP + 0.01
    stand = Pose(position=(0, 0.4, 0.0), lo=(-0.1, 0.3, 0.0), hi=(0.1, 0.5, TOP))
    assert support_doubt(_glass(base), [("t", TABLE)], [("b", (0.06, 0.06, 0.1), 0.01)]) is None
    assert support_doubt(_glass(base), [("s", stand)], [("b", (0.3, 0.3, 0.15), 0.01)]) is None
    assert support_doubt(_glass(base), [("t", TABLE)], [("b", (0.3, 0.3, 0.15), 0.01)]) is not None


def _obs(x: float, z: float, distance: float, sensor: str = "urn:w/cam") -> Observation:
    return Observation(iri="urn:w/glass", class_iri="urn:c/WineGlass", tag=8, position=(x, 0.4, z), yaw=0.0,
                       aabb_min=(x - 0.025, 0.375, z), aabb_max=(x + 0.025, 0.425, z + 0.2), sensor=sensor,
                       algorithm="urn:a", time_ns=1, distance=distance, side_px=30.0)


@settings(max_examples=200, deadline=None)
@given(near=st.floats(0.2, 0.5), far=st.floats(0.6, 1.5), dz=st.floats(-0.02, 0.02))
def test_a_farther_view_within_its_error_keeps_the_nearer_pose_and_a_move_replaces_it(near, far, dz):
    t = Tracker()
    assume(abs(abs(dz) - t.noise_per_m * far) > 1e-6)  # not on the boundary, to float error
    t.update([_obs(0.0, 0.775, near, "urn:w/wrist")])
    t.update([_obs(0.0, 0.775 + dz, far, "urn:w/fixed")])
    kept = t.known()["urn:w/glass"]
    if abs(dz) <= t.noise_per_m * far:
        assert kept.position[2] == pytest.approx(0.775) and kept.sensor == "urn:w/fixed"
    else:
        assert kept.position[2] == pytest.approx(0.775 + dz)
    # a nearer view, or a hand's sense, always replaces
    t.update([_obs(0.0, 0.83, near * 0.9)])
    assert t.known()["urn:w/glass"].position[2] == pytest.approx(0.83)
    t.update([replace(_obs(0.0, 0.8, 0.0), side_px=0.0)])
    t.update([_obs(0.0, 0.805, far)])
    assert t.known()["urn:w/glass"].position[2] == pytest.approx(0.805)


def test_the_examples_in_the_docstrings_run():
    import doctest

    from pmk_net.perception import track
    for module in (looking, track):
        result = doctest.testmod(module)
        assert result.attempted and result.failed == 0, (module.__name__, result)


# --- one process: the box's tag beyond the fixed camera's frame ----------------------------------

WALL, BOX_H, RIM_TAG = 0.01, 0.15, (-0.08, 0.185)   # ontology/ioclab.ttl's Box: walls, height, tag offset
TABLE_TOP, GLASS_H = 0.765, 0.20


def pixel(point) -> tuple[float, float, float]:
    """The shipped fixed camera's pinhole, from the scene's own numbers: (u, v, depth)."""
    cam = CAMERA
    c2w = look_at(cam["position"], cam["look_at"], up=(0.0, 1.0, 0.0))
    f = (cam["height"] / 2) / math.tan(math.radians(cam["fov"]) / 2)
    K = Intrinsics(fx=f, fy=f, cx=cam["width"] / 2, cy=cam["height"] / 2, width=cam["width"], height=cam["height"])
    p = np.linalg.inv(c2w) @ np.array([*point, 1.0])
    u, v = K.project(p[:3].reshape(1, 3))[0]
    return float(u), float(v), float(p[2])


def inside(point, margin: float) -> bool:
    u, v, z = pixel(point)
    return z > 0 and margin <= u <= CAMERA["width"] - margin and margin <= v <= CAMERA["height"] - margin


def hidden_tab_layouts(seed: int):
    """Boxes on the mainTable's left, turned so that their tag tab faces away from the table, the glass
    on their floor: kept when the fixed camera's frame holds the glass's top tag and the
    mainTable's, and the box's tag lies wholly beyond its edge."""
    rng = random.Random(seed)
    while True:
        bx, by, yaw = rng.uniform(-0.31, -0.28), rng.uniform(0.30, 0.46), rng.uniform(1.2, 1.9)
        u, v = rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08)
        gx, gy = np.array([bx, by]) + rotation_z(yaw)[:2, :2] @ [u, v]
        tx, ty = np.array([bx, by]) + rotation_z(yaw)[:2, :2] @ RIM_TAG
        if inside((gx, gy, TABLE_TOP + WALL + GLASS_H), 40) and not inside((tx, ty, TABLE_TOP + BOX_H), -30) \
                and inside((0.37, 0.6325, TABLE_TOP), 40):
            yield (bx, by, yaw), (gx, gy)


@pytest.mark.slow
def test_a_glass_on_the_floor_of_a_box_the_fixed_camera_cuts_off_is_found_inside_it(tmp_path):
    from pmk_net.robot.knowing import pose_of
    from pmk_net.sim.scene import load_scene
    from pmk_net.sim.world import World
    from pmk_net.vocab import individual

    box, glass = next(hidden_tab_layouts(1919))
    path = tmp_path / "layout.toml"
    u, v = rotation_z(-box[2])[:2, :2] @ (np.array(glass) - box[:2])  # the glass in the box's frame
    path.write_text(scene_text("doubt", box, ("WineGlass", float(u), float(v)), "wineglass01"))
    scene = load_scene(path)
    world = World(scene)
    try:
        mission, k, lines = yumi_mission(scene, world)
        # the fixed camera's frame, then the search for the task's drink and its holders (what
        # Mission.perceive does after its perceive steps; their scan of the servingTable left out)
        mission.x.eyes.look_all(list(mission.x.body.fixed_cameras))
        mission.search(mission.task.target_class)
    finally:
        world.close()
    g, b, t = (individual("doubt", n) for n in ("wineglass01", "box01", "mainTable"))
    assert k.ask("spatial", {"subject": g, "relation": "inside", "object": b}).answers, (box, glass, lines)
    assert not k.ask("spatial", {"subject": g, "relation": "on", "object": t}).answers, lines
    seen = pose_of(k, b)
    assert math.dist(seen.position[:2], box[:2]) < 0.015, (seen.position, box)
    assert math.dist(pose_of(k, g).position[:2], glass) < 0.015
    assert any("stands on is in doubt" in line for line in lines), lines
    assert any("yumi-wrist-camera looked at" in line and "box01" in line for line in lines), lines


def test_an_unseen_support_of_the_right_height_is_named_and_a_perceived_one_is_not():
    """robot/looking.unseen_supports over generated catalogues (serve-wine seed 32's transcript
    said only "not found"): a catalogue object nobody perceived whose height is the box's base
    (within the contact tolerance) is named; perceived ones, and others' heights, are not."""
    from types import SimpleNamespace

    from rdflib import Graph, Literal, URIRef

    from pmk_net.perception import TaggedObject
    from pmk_net.robot.knowing import LocalKnowledge
    from pmk_net.vocab import PMK

    rng = random.Random(32)
    for _ in range(20):
        base = rng.uniform(0.3, 0.9)
        heights = {f"t{i}": base + rng.uniform(-0.03, 0.03) for i in range(4)}
        seen = {n for n in heights if rng.random() < 0.5}
        k = LocalKnowledge("w", Graph())
        objects = []
        for n, h in heights.items():
            iri = f"https://w3id.org/pmk-net/world/w/{n}"
            objects.append(TaggedObject(tag=len(objects), iri=iri, class_iri="urn:c/Table", tag_size=0.08,
                                        tag_offset=(0.0, 0.0, h), size=(0.9, 0.7, h)))
            if n in seen:
                k.assert_facts(add=[(URIRef(iri), p, Literal(v)) for p, v in zip(
                    (PMK.positionX, PMK.positionY, PMK.positionZ, PMK.aabbMinX, PMK.aabbMinY, PMK.aabbMinZ,
                     PMK.aabbMaxX, PMK.aabbMaxY, PMK.aabbMaxZ), (0.0, 0.0, 0.0, -0.45, -0.35, 0.0, 0.45, 0.35, h))])
        notes: list[str] = []
        x = SimpleNamespace(eyes=SimpleNamespace(objects=objects), k=k, looked=notes, say=lambda line: None)
        box = Pose(position=(0.0, 0.0, base), lo=(-0.15, -0.15, base), hi=(0.15, 0.15, base + 0.15))
        got = {i.rsplit("/", 1)[1] for i in looking.unseen_supports(x, box)}
        assert got == {n for n, h in heights.items() if n not in seen and abs(h - base) <= CONTACT}, (heights, seen)
        assert len(notes) == len(got)
