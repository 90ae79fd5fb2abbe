"""PMK's grasp reach of a drink in a *turned* box agrees with the world (issue 12, "turning the
box"). After three pushes had turned generated serve-wine seed 2's box by 14-22 degrees, PMK
named both YuMi arms for the glass at its inner corner, and the world's grasps then met the
wall's rim with the fingers (blocked, or closed on nothing): ``locate`` gives a turned box its
axis-aligned bound, which put the walls 3-4.5 cm further from the glass than they are. The hand
is now checked against the walls in the box's own frame (reasoning.walls.box_frame).

The layout: generated seed 2, the glass at the box's inner corner, the box turned 20 degrees
about its centre (the glass carried with it; the corner still faces the robot), the world built
from it. For each arm the map alone claims, PMK's answer must be the world's: an executed grasp
(the agent's headings in turn, both arms sent home first) that lifts the glass upright. On main
PMK named the right arm, which no heading lifted it with. (Turned +90 deg, as container_move
asks, PMK names both arms and the left arm's first grasp lifts the glass upright: measured once,
25-50 s of grasp search on the shared machine, too long for the suite's budget.)"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from rdflib import URIRef

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.reasoning import Context, answer
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.reach import reaches, robot_arms
from pmk_net.sim.generate import generate
from pmk_net.vocab import individual
from tests.reach_truth import lifted_upright
from tests.scene_facts import truth_facts

pytestmark = pytest.mark.slow

STEM = 0.08   # ioc:WineGlass_Stem's grasp height
#: how far inside its table's edge the turned box's centre stays (three pushes left seed 2's box
#: hanging 12 cm over the mainTable's edge, at rest; the world's settle check decides)
INSET = 0.05


def turned(scene, degrees: float):
    """``scene`` with its box turned about its centre by ``degrees``, the glass in it carried
    along, and both slid the least (1 cm steps) that keeps the turned box's centre on its table and the box 1 cm
    clear of everything else (as the pushes slide it: turned in place, its corner hung over the
    mainTable's edge or met the smallTable)."""
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    box = next(o for o in scene.objects if o.cls == "Box")
    table = min((o for o in scene.objects if o.static and o.aabb()[1][2] <= box.position[2] + 1e-6),
                key=lambda o: abs(o.aabb()[1][2] - box.position[2]))
    t = math.radians(degrees)
    rx, ry = glass.position[0] - box.position[0], glass.position[1] - box.position[1]
    at = (box.position[0] + math.cos(t) * rx - math.sin(t) * ry,
          box.position[1] + math.sin(t) * rx + math.cos(t) * ry, glass.position[2])
    spun = dataclasses.replace(box, yaw=box.yaw + t)
    others = [o.aabb() for o in scene.objects if o not in (glass, box, table) and o.aabb()[1][2] > box.position[2] + 1e-6]
    (tx0, ty0, _), (tx1, ty1, _) = table.aabb()
    shifts = sorted(((dx / 100, dy / 100) for dx in range(-20, 21) for dy in range(-20, 21)), key=lambda d: math.hypot(*d))
    for dx, dy in shifts:
        (x0, y0, _), (x1, y1, _) = dataclasses.replace(spun, position=(box.position[0] + dx, box.position[1] + dy,
                                                                       box.position[2])).aabb()
        if not (tx0 + INSET <= (x0 + x1) / 2 <= tx1 - INSET and ty0 + INSET <= (y0 + y1) / 2 <= ty1 - INSET):
            continue
        if any(x0 - 0.01 < b[1][0] and b[0][0] < x1 + 0.01 and y0 - 0.01 < b[1][1] and b[0][1] < y1 + 0.01
               for b in others):
            continue
        break
    else:
        raise AssertionError(f"no place on {table.id} for {box.id} turned {degrees} deg")
    objects = tuple(dataclasses.replace(o, position=(at[0] + dx, at[1] + dy, at[2])) if o is glass else
                    dataclasses.replace(spun, position=(box.position[0] + dx, box.position[1] + dy, box.position[2]))
                    if o is box else o for o in scene.objects)
    return dataclasses.replace(scene, objects=objects), glass



def _layout(seed: int, degrees: float):
    onto = load_ontology()
    _, scene = generate(seed, "serve-wine", world=False, ontology=onto)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    before = answer(Context(world=scene.world, ontology=onto, facts=truth_facts(scene)),
                    "robot-reachability-grasping", {"artifact": glass.id, "robot": "yumi"})
    assert not before.answers, "an arm takes the glass in the unturned box: the layout no longer shows the case"
    move = re.search(r"turned ([+-]\d+) deg about its centre the \S+_(Left|Right)Arm would", before.explanation[-1])
    assert move, before.explanation[-1]
    scene, glass = turned(scene, degrees)
    ctx = Context(world=scene.world, ontology=onto, facts=truth_facts(scene))
    said = {a["side"] for a in answer(ctx, "robot-reachability-grasping",
                                      {"artifact": glass.id, "robot": "yumi"}).answers}
    g0 = next(o for o in scene.objects if o.id == glass.id).position
    return scene, glass, ctx, said, np.array([g0[0], g0[1], g0[2] + STEM]), (int(move.group(1)), move.group(2).lower())


@pytest.mark.parametrize("seed", [2])
def test_after_a_partial_turn_pmk_names_no_arm_for_the_drink_at_the_corner_and_the_world_lifts_it_with_none(seed):
    """Turned 20 degrees (what three pushes do), the glass is still at the corner facing the
    robot: for each arm the map alone claims, PMK's answer is the world's (on main: both arms
    named, neither lifts it)."""
    from pmk_net.sim.world import World

    scene, glass, ctx, said, g, _ = _layout(seed, 20)
    kb = Kb(ctx.facts, ctx.ontology, scene.world)
    claimed = {ra.side for ra in robot_arms(kb, URIRef(individual(scene.world, "yumi")))
               if reaches(kb, ra, g, "lateral")[0]}
    assert claimed, "the map claims no arm: this layout does not show the case"
    world = World(scene)
    try:
        truth = {side for side in sorted(claimed) if lifted_upright(world, glass.id, side, g) is not None}
    finally:
        world.close()
    assert said == truth, (seed, said, truth, claimed)
