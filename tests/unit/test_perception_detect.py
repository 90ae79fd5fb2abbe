"""Tag detection and pose on synthetic images: a tag texture warped by a known camera and pose
(the expected geometry is computed here, independently of the detector)."""

import math

import cv2
import numpy as np
import pytest

from pmk_net.errors import PerceptionError
from pmk_net.geometry import Frame, apply, invert, look_at, rotation_angle, rotation_z, transform
from pmk_net.perception import Sensor, TaggedObject, TagDetector, observation_triples, observe
from pmk_net.perception.family import HALF_QUAD, tag_image
from pmk_net.vocab import PMK, RDF, XSD

W, H = 640, 480
K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
CAM = "https://w3id.org/pmk-net/world/t/cam"
ALG = "https://w3id.org/pmk-net/ioclab#ArucoTagDetection"


def synthetic_frame(tags, camera2world, background=150, oversample=4):
    """A frame showing each (tag_id, size, tag2world) as a flat textured square, rendered by
    warping at ``oversample`` times the resolution and averaging down (anti-aliased)."""
    s = oversample
    Ks = K.copy()
    Ks[:2] *= s
    Ks[0, 2], Ks[1, 2] = s * K[0, 2] + (s - 1) / 2, s * K[1, 2] + (s - 1) / 2
    img = np.full((H * s, W * s), background, np.uint8)
    world2camera = invert(camera2world)
    for tag_id, size, tag2world in tags:
        tex = tag_image(tag_id)
        n, q = tex.shape[0], 2 * HALF_QUAD * size
        # texture pixel (i, j) centre -> tag-plane metres (image top is the tag's +y)
        A = np.array([[q / n, 0, q / (2 * n) - q / 2], [0, -q / n, q / 2 - q / (2 * n)], [0, 0, 1]])
        T = world2camera @ tag2world
        Hm = Ks @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
        mask = cv2.warpPerspective(np.full_like(tex, 255), Hm, (W * s, H * s), flags=cv2.INTER_NEAREST)
        warped = cv2.warpPerspective(tex, Hm, (W * s, H * s), flags=cv2.INTER_LINEAR)
        img = np.where(mask > 0, warped, img)
    small = cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)
    return Frame(rgb=np.repeat(small[:, :, None], 3, axis=2), K=K, camera2world=camera2world,
                 camera=CAM, time_ns=123)


CAMERA = look_at([0.35, -0.55, 0.55], [0.0, 0.0, 0.0])


@pytest.mark.parametrize("x, y, yaw", [(0.0, 0.0, 0.3), (0.08, 0.05, -2.0), (-0.1, 0.06, 1.2)])
def test_pose_of_a_warped_tag_matches_the_truth(x, y, yaw):
    truth = transform(rotation_z(yaw), [x, y, 0.02])
    frame = synthetic_frame([(7, 0.05, truth)], CAMERA)
    poses, rejected = TagDetector().poses(frame, {7: 0.05})
    assert rejected == [] and len(poses) == 1
    got = poses[0].tag2world
    assert np.linalg.norm(got[:3, 3] - truth[:3, 3]) < 0.002
    assert math.degrees(rotation_angle(got[:3, :3], truth[:3, :3])) < 1.0
    # the detected corners are the projections of the true corners (sub-pixel)
    h = 0.025
    corners = apply(invert(CAMERA) @ truth, [[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]])
    expected = (corners[:, :2] / corners[:, 2:]) @ K[:2, :2].T + K[:2, 2]
    assert np.abs(poses[0].detection.corners - expected).max() < 0.5


def test_free_and_upright_solutions_agree_on_a_clear_tag():
    truth = transform(rotation_z(0.4), [0.02, -0.03, 0.0])
    frame = synthetic_frame([(3, 0.06, truth)], CAMERA)
    free = TagDetector(upright=False).poses(frame, {3: 0.06})[0][0].tag2world
    up = TagDetector().poses(frame, {3: 0.06})[0][0].tag2world
    assert np.linalg.norm(free[:3, 3] - up[:3, 3]) < 0.002
    assert np.allclose(up[:3, 2], [0, 0, 1], atol=1e-9)  # upright: normal exactly +z


def test_a_tag_facing_away_from_the_expected_normal_is_rejected():
    truth = transform(rotation_z(0.0), [0.0, 0.0, 0.0])
    frame = synthetic_frame([(4, 0.05, truth)], CAMERA)
    det = TagDetector()
    (d,) = det.detect(frame.rgb)
    result = det.pose(frame, d, 0.05, expected_normal=[1.0, 0.0, 0.0])
    assert "implausible" in result.reason


def test_too_small_and_unknown_tags_are_rejected_with_reasons():
    truth = transform(np.eye(3), [0.0, 0.0, 0.0])
    frame = synthetic_frame([(4, 0.05, truth)], CAMERA)
    poses, rejected = TagDetector(min_side_px=200).poses(frame, {4: 0.05})
    assert poses == [] and "too small" in rejected[0].reason
    poses, rejected = TagDetector().poses(frame, {5: 0.05})
    assert poses == [] and rejected[0].tag_id == 4 and "catalogue" in rejected[0].reason


def test_bad_images_and_settings_raise_perception_errors():
    det = TagDetector()
    with pytest.raises(PerceptionError, match="uint8"):
        det.detect(np.zeros((10, 10, 3), np.float64))
    with pytest.raises(PerceptionError, match="shape"):
        det.detect(np.zeros((10, 10, 2), np.uint8))
    with pytest.raises(PerceptionError, match="min_side_px"):
        TagDetector(min_side_px=0)
    assert det.detect(np.zeros((48, 64), np.uint8)) == []  # nothing there is not an error


def _glass(tag=8, offset=(0.0, 0.0, 0.2)):
    return TaggedObject(tag=tag, iri="https://w3id.org/pmk-net/world/t/glass1",
                        class_iri="https://w3id.org/pmk-net/ioclab#WineGlass", tag_size=0.05,
                        tag_offset=offset, size=(0.05, 0.05, 0.2), shape="stemmedGlass")


def test_observe_places_the_object_below_its_tag_and_asserts_its_facts():
    from pmk_net.perception.observe import TAG_THICKNESS
    base, yaw = np.array([0.03, -0.02, 0.10]), 0.9
    glass = _glass(offset=(0.01, 0.0, 0.2))
    tag_at = base + rotation_z(yaw) @ np.array([0.01, 0.0, 0.2 + TAG_THICKNESS])
    frame = synthetic_frame([(8, 0.05, transform(rotation_z(yaw), tag_at))], CAMERA)
    sensor = Sensor(iri=CAM, algorithm=ALG, min_range=0.1, max_range=1.5)
    result = observe(frame, TagDetector(), [glass], sensor)
    (obs,) = result.observations
    assert np.linalg.norm(np.array(obs.position) - base) < 0.002
    assert abs(obs.yaw - yaw) < math.radians(1)
    assert obs.aabb_max[2] - obs.aabb_min[2] == pytest.approx(0.2, abs=1e-3)
    assert obs.aabb_max[0] - obs.aabb_min[0] == pytest.approx(0.05, abs=1e-3)
    triples = observation_triples(obs)
    by_p = {p: o for _, p, o in triples}
    assert str(by_p[RDF.type]) == glass.class_iri
    assert int(by_p[PMK.tagId]) == 8 and by_p[PMK.tagId].datatype == XSD.integer
    assert by_p[PMK.positionX].datatype == XSD.double
    assert str(by_p[PMK.perceivedBy]) == CAM and int(by_p[PMK.lastSeenNs]) == 123
    assert len(triples) == 14 and sensor.source == {"sensor": CAM, "algorithm": ALG}


def test_out_of_range_tags_yield_no_observation():
    frame = synthetic_frame([(8, 0.05, transform(np.eye(3), [0, 0, 0.2]))], CAMERA)
    near_only = Sensor(iri=CAM, algorithm=ALG, min_range=0.1, max_range=0.5)
    result = observe(frame, TagDetector(), [_glass()], near_only)
    assert result.observations == [] and "out of range" in result.rejected[0].reason


def test_observe_rejects_a_bad_catalogue_or_sensor():
    frame = synthetic_frame([], CAMERA)
    sensor = Sensor(iri=CAM, algorithm=ALG, min_range=0.1, max_range=1.5)
    with pytest.raises(PerceptionError, match="names both"):
        observe(frame, TagDetector(), [_glass(), _glass()], sensor)
    with pytest.raises(PerceptionError, match="min_range"):
        Sensor(iri=CAM, algorithm=ALG, min_range=2, max_range=1)
    with pytest.raises(PerceptionError, match="positive"):
        TaggedObject(tag=1, iri="x", class_iri="y", tag_size=0, tag_offset=(0, 0, 0),
                     size=(1, 1, 1))


def test_sensor_from_the_ontology_graph():
    from rdflib import Graph, Literal, URIRef
    g = Graph()
    s, proc = URIRef(CAM), URIRef(CAM + "-node")
    g.add((s, PMK.minRange, Literal(0.1)))
    g.add((s, PMK.maxRange, Literal(1.5)))
    g.add((s, PMK.runsProcess, proc))
    g.add((proc, PMK.usesAlgorithm, URIRef(ALG)))
    assert Sensor.from_graph(g, CAM) == Sensor(iri=CAM, algorithm=ALG, min_range=0.1,
                                               max_range=1.5)
    g.remove((s, PMK.maxRange, None))
    with pytest.raises(PerceptionError, match="maxRange"):
        Sensor.from_graph(g, CAM)


def test_a_corner_pulled_off_its_place_is_rejected_by_reprojection():
    from pmk_net.perception.detect import Detection
    truth = transform(rotation_z(0.7), [0.0, 0.0, 0.0])
    frame = synthetic_frame([(4, 0.05, truth)], CAMERA)
    det = TagDetector()
    (d,) = det.detect(frame.rgb)
    assert not hasattr(det.pose(frame, d, 0.05), "reason")  # clean: a pose
    bad = d.corners.copy()
    bad[2] += [2.0, 1.5]  # as when a border is partly hidden
    result = det.pose(frame, Detection(4, bad, d.refine), 0.05)
    assert "reproject" in result.reason


def test_pattern_alignment_keeps_corners_on_the_truth():
    truth = transform(rotation_z(-0.6), [0.03, 0.02, 0.0])
    frame = synthetic_frame([(6, 0.05, truth)], CAMERA)
    (plain,) = TagDetector().detect(frame.rgb)
    (aligned,) = TagDetector(align=True).detect(frame.rgb)
    assert aligned.refine.endswith("+aligned")
    h = 0.025
    corners = apply(invert(CAMERA) @ truth, [[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]])
    expected = (corners[:, :2] / corners[:, 2:]) @ K[:2, :2].T + K[:2, 2]
    assert np.abs(aligned.corners - expected).max() < 0.3
    assert np.abs(aligned.corners - plain.corners).max() < 1.0


def test_a_tag_on_a_vertical_face_is_found_with_its_expected_normal():
    # the tag's z (its normal) along world -y, its x along world x: a face towards the camera
    R = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    truth = transform(R, [0.02, 0.0, 0.05])
    cam = look_at([0.3, -0.45, 0.3], [0.0, 0.0, 0.05])  # oblique: depth from perspective
    frame = synthetic_frame([(9, 0.05, truth)], cam)
    det = TagDetector()
    (d,) = det.detect(frame.rgb)
    up = det.pose(frame, d, 0.05)  # expecting +z: this tag is 90° off
    assert "implausible" in up.reason
    side = det.pose(frame, d, 0.05, expected_normal=[0.0, -1.0, 0.0])
    assert np.linalg.norm(side.tag2world[:3, 3] - truth[:3, 3]) < 0.002
    assert np.allclose(side.tag2world[:3, 2], [0, -1, 0], atol=1e-9)
    assert math.degrees(rotation_angle(side.tag2world[:3, :3], R)) < 1.0
