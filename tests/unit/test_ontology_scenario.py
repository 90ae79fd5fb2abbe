"""The case study's facts hold in the ontology, read from the graph (SCENARIO.md, paper 5.6–5.10),
and its regions fit the shipped scenes' geometry, computed here from the scene files."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest
from rdflib import Graph, URIRef
from rdflib.namespace import OWL, RDF, RDFS

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.vocab import IOC, PMK

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def g() -> Graph:
    return load_ontology()


def num(g: Graph, node, prop) -> float:
    value = g.value(node, prop)
    assert value is not None, f"{node} has no {prop}"
    return float(value.toPython())


def one(g: Graph, node, prop) -> URIRef:
    values = list(g.objects(node, prop))
    assert len(values) == 1, f"{node} {prop}: {values}"
    return values[0]


def arms(g: Graph, robot) -> dict[str, URIRef]:
    return {str(g.value(a, PMK.armSide)): a for a in g.objects(robot, PMK.hasArm)}


def test_the_can_cannot_be_picked_by_the_yumi_for_size_and_weight(g):
    for arm in arms(g, IOC.YuMi).values():
        gripper = one(g, arm, PMK.hasGripper)
        aperture, payload = num(g, gripper, PMK.maxAperture), num(g, arm, PMK.payload)
        body = one(g, IOC.Can, PMK.hasGraspPart)
        assert num(g, body, PMK.graspWidth) > aperture
        assert num(g, IOC.Can, PMK.diameter) > aperture
        assert num(g, IOC.Can, PMK.mass) > payload
        assert one(g, IOC.Can, PMK.hasState) == PMK.Full


def test_the_can_is_pushed_below_its_centre_of_mass(g):
    region = one(g, IOC.Can, PMK.hasManipulationRegion)
    assert (region, RDF.type, PMK.ManipulationRegion) in g
    assert 0 < num(g, region, PMK.regionHeight) < num(g, IOC.Can, PMK.height) / 2
    for prop in (PMK.frictionCoefficient, PMK.dampingCoefficient, PMK.restitutionCoefficient):
        assert 0 <= num(g, IOC.Can, prop) <= 1


def test_the_wineglass_is_picked_laterally_at_its_stem(g):
    stem = one(g, IOC.WineGlass, PMK.hasGraspPart)
    assert [str(a) for a in g.objects(stem, PMK.approach)] == ["lateral"]
    assert 0 < num(g, stem, PMK.graspHeight) < num(g, IOC.WineGlass, PMK.height)
    for arm in arms(g, IOC.YuMi).values():
        gripper = one(g, arm, PMK.hasGripper)
        assert num(g, stem, PMK.graspWidth) < num(g, gripper, PMK.maxAperture)
        assert num(g, IOC.WineGlass, PMK.mass) < num(g, arm, PMK.payload)


def test_the_cup_is_graspable_only_from_the_top_at_its_rim(g):
    parts = list(g.objects(IOC.Cup, PMK.hasGraspPart))
    approaches = {str(a) for p in parts for a in g.objects(p, PMK.approach)}
    assert approaches == {"top"}
    aperture = num(g, one(g, IOC.YuMi_RightArm, PMK.hasGripper), PMK.maxAperture)
    assert num(g, IOC.Cup, PMK.diameter) > aperture  # the body does not fit ...
    assert all(num(g, p, PMK.graspWidth) < aperture for p in parts)  # ... the rim does
    assert num(g, IOC.Cup, PMK.mass) < num(g, IOC.YuMi_RightArm, PMK.payload)


def test_nothing_is_placed_on_a_drink(g):
    for drink in (IOC.WineGlass, IOC.Can, IOC.Cup):
        assert (PMK.Artifact, PMK.notPlaceableOn, drink) in g


def test_drink_regions_are_tagged_for_the_served_drinks(g):
    served = {g.value(t, PMK.targetClass) for t in g.subjects(RDF.type, PMK.Task)}
    assert served == {IOC.WineGlass, IOC.Cup}
    for surface in (IOC.SmallTable, IOC.ServingTable):
        tagged = {c for r in g.objects(surface, PMK.hasPlacementRegion)
                  for c in g.objects(r, PMK.forClass)}
        assert served <= tagged, surface


def test_each_yumi_arm_has_seven_joints_with_the_datasheet_spans(g):
    spans_deg = [337.0, 187.0, 337.0, 203.5, 580.0, 226.0, 458.0]  # SCENARIO.md axis ranges
    for arm in arms(g, IOC.YuMi).values():
        joints = sorted(g.objects(arm, PMK.hasJoint), key=lambda j: int(g.value(j, PMK.jointIndex)))
        assert [int(g.value(j, PMK.jointIndex)) for j in joints] == list(range(1, 8))
        for joint, span in zip(joints, spans_deg):
            lo, hi = num(g, joint, PMK.jointLower), num(g, joint, PMK.jointUpper)
            assert lo < hi and math.degrees(hi - lo) == pytest.approx(span, abs=1e-3)


def test_workspace_regions_split_right_middle_left_and_arms_share_the_middle(g):
    yumi = arms(g, IOC.YuMi)
    assert set(yumi) == {"right", "left"}
    labels = {side: {str(g.value(r, PMK.regionLabel)) for r in g.objects(a, PMK.hasWorkspaceRegion)}
              for side, a in yumi.items()}
    assert labels == {"right": {"right", "middle"}, "left": {"left", "middle"}}
    regions = {str(g.value(r, PMK.regionLabel)): r for a in yumi.values()
               for r in g.objects(a, PMK.hasWorkspaceRegion)}
    centre_y = {k: (num(g, r, PMK.minY) + num(g, r, PMK.maxY)) / 2 for k, r in regions.items()}
    # base frame y points left: the right region has the lowest y
    assert centre_y["right"] < centre_y["middle"] < centre_y["left"]
    for r in regions.values():
        assert num(g, r, PMK.minX) < num(g, r, PMK.maxX) and num(g, r, PMK.minY) < num(g, r, PMK.maxY)


def test_cameras_form_one_group_with_their_algorithm_and_ranges(g):
    cameras = set(g.subjects(RDF.type, PMK.Camera))
    assert {IOC.FixedCamera, IOC.AttachedCamera, IOC.TIAGo_HeadCamera} <= cameras
    for cam in cameras:
        assert 0 < num(g, cam, PMK.minRange) < num(g, cam, PMK.maxRange)
        assert set(g.objects(cam, PMK.observesProperty)) == {IOC.Location, IOC.Identity}
        assert one(g, cam, PMK.hasFeatureOfInterest) == IOC.Image
        assert one(g, cam, PMK.memberOf) == IOC.TagLocalisationGroup
        node = one(g, cam, PMK.runsProcess)
        assert one(g, node, PMK.usesAlgorithm) == IOC.ArucoTagDetection
    assert one(g, IOC.AttachedCamera, PMK.mountedOn) == IOC.YuMi_LeftArm
    assert num(g, IOC.TIAGo_HeadCamera, PMK.maxRange) > num(g, IOC.FixedCamera, PMK.maxRange)


def test_tasks_share_one_ordered_sequence_of_subtasks(g):
    sequences = []
    for task in (IOC.ServeWine, IOC.ServeCoffee):
        subs = sorted(g.objects(task, PMK.hasSubTask), key=lambda s: int(g.value(s, PMK.order)))
        assert [int(g.value(s, PMK.order)) for s in subs] == list(range(1, len(subs) + 1))
        for sub in subs:
            steps = list(g.objects(sub, PMK.hasAtomicFunction))
            assert steps, sub
            for step in steps:
                kinds = set(g.objects(step, RDF.type)) - {OWL.NamedIndividual}
                assert len(kinds) == 1, step
                assert (kinds.pop(), RDFS.subClassOf, PMK.AtomicFunction) in g, step
        sequences.append(subs)
    assert sequences[0] == sequences[1]  # same task, same steps: only the target differs
    clear = {str(g.value(s, PMK.alternative))
             for s in g.objects(IOC.ClearPlacementRegion, PMK.hasAtomicFunction)}
    assert clear == {"push", "pickPlace"}


# ---------------------------------------------------------------- the shipped scenes' geometry

def _scene(name: str) -> dict:
    return tomllib.loads((ROOT / "scenes" / name).read_text(encoding="utf-8"))


def _pose(scene: dict, cls: str) -> tuple[float, float, float]:
    entries = [e for e in scene["object"] + scene.get("robot", []) if e["class"] == cls]
    assert len(entries) == 1, cls
    x, y, _ = entries[0]["position"]
    return x, y, float(entries[0].get("yaw", 0.0))


def _to_world(pose, dx: float, dy: float) -> tuple[float, float]:
    x, y, yaw = pose
    return x + math.cos(yaw) * dx - math.sin(yaw) * dy, y + math.sin(yaw) * dx + math.cos(yaw) * dy


def _to_base(pose, wx: float, wy: float) -> tuple[float, float]:
    x, y, yaw = pose
    dx, dy = wx - x, wy - y
    return math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy


def _surface_of(g: Graph, region) -> URIRef:
    return one_subject(g, PMK.hasPlacementRegion, region)


def one_subject(g: Graph, prop, obj) -> URIRef:
    subjects = list(g.subjects(prop, obj))
    assert len(subjects) == 1, (prop, obj, subjects)
    return subjects[0]


@pytest.mark.parametrize("scene_file", ["ioclab.toml", "ioclab-coffee.toml"])
def test_contained_regions_lie_in_their_workspace_region_within_reach(g, scene_file):
    scene = _scene(scene_file)
    yumi = _pose(scene, "YuMi")
    for arm in arms(g, IOC.YuMi).values():
        mount = (num(g, arm, PMK.mountX), num(g, arm, PMK.mountY))
        for wsr in g.objects(arm, PMK.hasWorkspaceRegion):
            for region in g.objects(wsr, PMK.containsRegion):
                surface = _surface_of(g, region)
                pose = _pose(scene, str(surface).split("#")[1])
                wx, wy = _to_world(pose, num(g, region, PMK.offsetX), num(g, region, PMK.offsetY))
                bx, by = _to_base(yumi, wx, wy)
                label = g.value(region, PMK.regionLabel)
                assert num(g, wsr, PMK.minX) <= bx <= num(g, wsr, PMK.maxX), (label, bx)
                assert num(g, wsr, PMK.minY) <= by <= num(g, wsr, PMK.maxY), (label, by)
                assert math.dist(mount, (bx, by)) <= num(g, arm, PMK.reach), label


@pytest.mark.parametrize("scene_file", ["ioclab.toml", "ioclab-coffee.toml"])
def test_placement_regions_lie_on_their_surfaces_without_overlap(g, scene_file):
    scene = _scene(scene_file)
    for surface in {s for s, _ in g.subject_objects(PMK.hasPlacementRegion)}:
        _pose(scene, str(surface).split("#")[1])  # the surface is in the scene, once
        half_w, half_d = num(g, surface, PMK.width) / 2, num(g, surface, PMK.depth) / 2
        boxes = []
        for region in g.objects(surface, PMK.hasPlacementRegion):
            ox, oy = num(g, region, PMK.offsetX), num(g, region, PMK.offsetY)
            w, d = num(g, region, PMK.width) / 2, num(g, region, PMK.depth) / 2
            assert abs(ox) + w <= half_w and abs(oy) + d <= half_d, g.value(region, PMK.regionLabel)
            boxes.append((ox - w, ox + w, oy - d, oy + d))
        for i, a in enumerate(boxes):
            for b in boxes[i + 1:]:
                assert a[1] <= b[0] or b[1] <= a[0] or a[3] <= b[2] or b[3] <= a[2], (a, b)


@pytest.mark.parametrize("scene_file, obstacle, target", [
    ("ioclab.toml", "Can", IOC.WineGlass), ("ioclab-coffee.toml", "WineGlass", IOC.Cup)])
def test_the_obstacle_stands_on_the_region_tagged_for_the_target(g, scene_file, obstacle, target):
    scene = _scene(scene_file)
    tagged = [r for r in g.objects(IOC.SmallTable, PMK.hasPlacementRegion)
              if (r, PMK.forClass, target) in g]
    assert len(tagged) == 1
    region = tagged[0]
    wx, wy = _to_world(_pose(scene, "SmallTable"), num(g, region, PMK.offsetX),
                       num(g, region, PMK.offsetY))
    ox, oy, _ = _pose(scene, obstacle)
    assert abs(ox - wx) <= num(g, region, PMK.width) / 2
    assert abs(oy - wy) <= num(g, region, PMK.depth) / 2


def test_every_scene_class_is_an_ioc_class(g):
    for name in ("ioclab.toml", "ioclab-coffee.toml"):
        scene = _scene(name)
        for entry in scene["object"] + scene.get("robot", []):
            assert (IOC[entry["class"]], RDF.type, OWL.Class) in g, entry["class"]
            tag = g.value(IOC[entry["class"]], PMK.tagId)
            if "tag" in entry:
                assert tag is not None and int(tag) == entry["tag"], entry["id"]
