"""A drink no arm takes clear of its box's walls (generated serve-wine seed 2: the glass at the
box's inner corner near the YuMi): PMK's answer says how the box would have to move for an arm
to take it (reach.container_move; not yet a plan step), and on the layout moved that way —
the glass carried along with the box, computed here from the scene — PMK's own grasp answer
names that arm. With true poses as the facts (tests/scene_facts.py); no world."""

from __future__ import annotations

import dataclasses
import math
import re

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.reasoning import Context, answer
from pmk_net.sim.generate import generate
from pmk_net.sim.scene import parse_scene
from tests.scene_facts import truth_facts


def _grasp(scene, onto, glass):
    ctx = Context(world=scene.world, ontology=onto, facts=truth_facts(scene))
    return answer(ctx, "robot-reachability-grasping", {"artifact": glass, "robot": "yumi"})


def test_a_drink_no_arm_takes_in_its_box_comes_with_the_move_of_the_box_that_would_let_one():
    onto = load_ontology()
    v, scene = generate(2, "serve-wine", world=False, ontology=onto)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    box = next(o for o in scene.objects if o.cls == "Box")
    got = _grasp(scene, onto, glass.id)
    assert not got.answers, "an arm takes seed 2's glass: the layout no longer shows the case"
    line = got.explanation[-1]
    m = re.search(r"turned ([+-]\d+) deg about its centre the (\S+) would", line) or \
        re.search(r"slid by \(([+-][\d.]+), ([+-][\d.]+)\) m the (\S+) would", line)
    assert m, line
    if "turned" in line:
        t = math.radians(float(m.group(1)))
        rx, ry = glass.position[0] - box.position[0], glass.position[1] - box.position[1]
        moved = {glass.id: (box.position[0] + math.cos(t) * rx - math.sin(t) * ry,
                            box.position[1] + math.sin(t) * rx + math.cos(t) * ry, glass.position[2])}
        arm = m.group(2)
    else:
        dx, dy = float(m.group(1)), float(m.group(2))
        moved = {o.id: (o.position[0] + dx, o.position[1] + dy, o.position[2]) for o in (glass, box)}
        arm = m.group(3)
    objects = tuple(dataclasses.replace(o, position=moved[o.id]) if o.id in moved else o for o in v.objects)
    after = parse_scene(dataclasses.replace(v, objects=objects).toml(), "moved.toml")
    said = {a["arm"].split("#")[-1] for a in _grasp(after, onto, glass.id).answers}
    assert arm.split(":")[-1] in said, (line, said)
