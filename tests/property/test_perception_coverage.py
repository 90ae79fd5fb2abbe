"""Which camera covers what (reasoning/coverage.py and the ``perception`` predicate), checked on
generated scenes against an independent computation: the camera built with
``pmk_net.geometry.look_at`` and ``Intrinsics.project``, occlusion by dense sampling of the line
of sight (point in box), never by the slab test under test."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from rdflib import Graph, Literal, URIRef

from pmk_net.geometry import Intrinsics, look_at
from pmk_net.knowledge.ontology import load_ontology
from pmk_net.reasoning import Context, answer
from pmk_net.reasoning.coverage import Occluder, View, see
from pmk_net.vocab import IOC, PMK, RDF

coord = st.floats(-1.0, 1.0, allow_nan=False)
ONTO = load_ontology()


def camera(eye, target, fov, w, h):
    c2w = look_at(eye, target, up=(0.0, 0.0, 1.0) if abs(target[2] - eye[2]) < 0.95 * math.dist(eye, target)
                  else (0.0, 1.0, 0.0))
    return c2w, View("c", np.array(eye, float), c2w[:3, 2], c2w[:3, 0], fov, w, h, 0.1, 1.6)


def independent(c2w, fov, w, h, point, boxes, margin=8.0, rng=(0.1, 1.6)):
    """(verdict, sure): what the camera sees of ``point``, and whether no rounding could flip it."""
    fy = (h / 2) / math.tan(math.radians(fov) / 2)
    K = Intrinsics(fx=fy, fy=fy, cx=w / 2, cy=h / 2, width=w, height=h)
    p = np.linalg.inv(c2w) @ np.array([*point, 1.0])
    if p[2] <= 1e-3:
        return False, p[2] < -1e-3
    u, v = K.project(p[:3].reshape(1, 3))[0]
    edge = min(u - margin, w - margin - u, v - margin, h - margin - v)
    if edge < 0:
        return False, edge < -1.0
    d = math.dist(point, c2w[:3, 3])
    if not rng[0] <= d <= rng[1]:
        return False, min(abs(d - rng[0]), abs(d - rng[1])) > 1e-3
    eye = c2w[:3, 3]
    end = np.array(point) + (eye - point) * min(1.0, 0.005 / d)
    ts = np.linspace(0.0, 1.0, 2000)
    pts = eye + np.outer(ts, end - eye)
    hit_in, hit_out = False, False
    for b in boxes:
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        R = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        local = (pts - b.centre) @ R.T
        hit_in |= bool(np.any(np.all(np.abs(local) <= b.half - 0.001 - 0.003, axis=1)))
        hit_out |= bool(np.any(np.all(np.abs(local) <= b.half - 0.001 + 0.003, axis=1)))
    return (not hit_in), hit_in == hit_out


boxes_st = st.lists(st.tuples(coord, coord, st.floats(0.0, 0.8), st.floats(-3.2, 3.2),
                              st.floats(0.02, 0.3), st.floats(0.02, 0.3), st.floats(0.02, 0.3)),
                    max_size=6)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(eye=st.tuples(coord, coord, st.floats(0.8, 1.6)), aim=st.tuples(coord, coord, st.floats(0.0, 0.5)),
       point=st.tuples(coord, coord, st.floats(0.0, 0.6)), fov=st.floats(30, 90),
       size=st.sampled_from([(320, 240), (640, 480), (480, 480)]), raw=boxes_st)
def test_coverage_agrees_with_a_pinhole_and_a_sampled_line_of_sight(eye, aim, point, fov, size, raw):
    assume(math.dist(eye, aim) > 0.2)
    w, h = size
    c2w, view = camera(eye, aim, fov, w, h)
    boxes = [Occluder(np.array([x, y, z]), yaw, np.array([a, b, c]), f"b{i}")
             for i, (x, y, z, yaw, a, b, c) in enumerate(raw)]
    want, sure = independent(c2w, fov, w, h, point, boxes)
    assume(sure)
    got, why = see(view, np.array([point]), boxes)
    assert got == want, why


def _artifact(g: Graph, world: str, name: str, cls, at, yaw=0.0):
    s = URIRef(f"https://w3id.org/pmk-net/world/{world}/{name}")
    g.add((s, RDF.type, cls))
    for p, v in zip((PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw), (*at, yaw)):
        g.add((s, p, Literal(float(v))))
    return s


@settings(max_examples=60, deadline=None)
@given(eye=st.tuples(st.floats(-0.3, 0.3), st.floats(0.1, 0.6), st.floats(1.3, 1.8)),
       box=st.tuples(st.floats(-0.3, 0.3), st.floats(0.1, 0.6), st.floats(-3.2, 3.2)),
       glass=st.tuples(st.floats(-0.12, 0.12), st.floats(-0.12, 0.12)), can=st.tuples(coord, coord))
def test_the_perception_predicate_says_which_camera_covers_an_artifact(eye, box, glass, can):
    """A generated scene as facts (a box with a glass in it, a can, the fixed camera's pose as
    its frame asserts it): the predicate's answer equals the independent computation with the
    box by its walls, the can by its box."""
    world, g = "cov", Graph()
    top = 0.765
    _artifact(g, world, "table", IOC.MainTable, (0.0, 0.38, 0.0))
    bx, by, byaw = box
    _artifact(g, world, "box", IOC.Box, (bx, by, top), byaw)
    c, s = math.cos(byaw), math.sin(byaw)
    gx, gy = bx + c * glass[0] - s * glass[1], by + s * glass[0] + c * glass[1]
    target = _artifact(g, world, "glass", IOC.WineGlass, (gx, gy, top + 0.01))
    cx, cy = can
    _artifact(g, world, "can", IOC.Can, (cx, cy, top))
    c2w, _ = camera(eye, (0.0, 0.38, top), 45.0, 640, 480)
    cam = URIRef(IOC.FixedCamera)
    for props, col in (((PMK.eyeX, PMK.eyeY, PMK.eyeZ), 3), ((PMK.viewX, PMK.viewY, PMK.viewZ), 2),
                       ((PMK.imageRightX, PMK.imageRightY, PMK.imageRightZ), 0)):
        for p, v in zip(props, c2w[:3, col]):
            g.add((cam, p, Literal(float(v))))
    got = {a["sensor"]: a for a in answer(Context(world, ONTO, g), "perception",
                                          {"artifact": str(target)}).answers}
    fixed = got[str(IOC.FixedCamera)]
    # independently: the glass's top-face centre (0.2 tall), the box by its floor and walls
    # (0.3 x 0.3 x 0.15, wall 0.01), the can by its 0.055 x 0.055 x 0.15 box
    point = (gx, gy, top + 0.01 + 0.2)
    walls = [Occluder(np.array([bx, by, top]) + np.array([c * ox - s * oy, s * ox + c * oy, oz]),
                      byaw, np.array(half), "box")
             for (ox, oy, oz), half in (((0, 0, 0.005), (0.15, 0.15, 0.005)),
                                        ((0.145, 0, 0.075), (0.005, 0.15, 0.075)),
                                        ((-0.145, 0, 0.075), (0.005, 0.15, 0.075)),
                                        ((0, 0.145, 0.075), (0.15, 0.005, 0.075)),
                                        ((0, -0.145, 0.075), (0.15, 0.005, 0.075)))]
    walls.append(Occluder(np.array([cx, cy, top + 0.075]), 0.0, np.array([0.0275, 0.0275, 0.075]), "can"))
    table = Occluder(np.array([0.0, 0.38, top / 2]), 0.0, np.array([0.4475, 0.3825, top / 2]), "table")
    want, sure = independent(c2w, 45.0, 640, 480, point, walls + [table], rng=(0.1, 1.5))
    assume(sure)
    assert fixed["covers"] is want, fixed
    assert got[str(IOC.AttachedCamera)]["covers"] is None  # no frame of it yet: not known
