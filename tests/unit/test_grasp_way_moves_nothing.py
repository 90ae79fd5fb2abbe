"""A grasp's joint-space way in to the pose above the object is checked clear with the simulator's
own shapes before anything moves (sim/sweep.grasp_way, issue 12 (b) "an arm blocked on its way"),
and the arm goes by that way.

Measured in one process (session 8), each layout's drink taken from the start as the agent aims
it, on the code before: generated serve-coffee seed 26, the left arm's top grasp of the cup in the
box was "blocked on its way" (as in the demo, three times in a row: tracking error 0.95–1.05 rad);
seed 25 took the cup but threw the wineglass 37 cm; in the case scene the right arm's grasp of
the glass dragged the box 2.6–2.9 cm (3.8 cm at most) at four of six aims within 2 mm of the truth.
With the check: each took its drink and nothing else moved. The frame chosen ends where
``motion.approach`` would have gone (logged side by side in session 8: the same to 1 mm in the case demo): the
configuration is the same, only the way to it differs.

On the real pybullet world: the layout's drink, aimed at its true pose, is grasped by the arm,
with the turned headings robot/grasping.take tries while the world finds no pose. The grasp must
take it, and no other movable object may move more than 3 mm at any physics step of it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pmk_net.planning.execute import Pose, grasp_action
from pmk_net.robot.moves import turned_grasps
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import generate
from pmk_net.sim.scene import load_scene
from pmk_net.vocab import IOC, PMK

pytestmark = pytest.mark.slow

CASE = Path(__file__).resolve().parents[2] / "scenes" / "ioclab.toml"


def _scene(which):
    if which == "case":
        return load_scene(CASE), "serve-wine"
    seed, task = which
    return generate(seed, task, world=False)[1], task


@pytest.mark.parametrize("which, arm", [("case", "right"), ((26, "serve-coffee"), "left")],
                         ids=["case-wine-right", "seed26-coffee-left"])
def test_a_grasp_takes_its_drink_and_moves_nothing_else(which, arm):
    from pmk_net.sim.world import World

    scene, task = _scene(which)
    cls, part_iri, mode = (("Cup", IOC.Cup_Rim, "top") if task == "serve-coffee"
                           else ("WineGlass", IOC.WineGlass_Stem, "lateral"))
    graph = default_ontology_graph()
    part = {"height": float(graph.value(part_iri, PMK.graspHeight)),
            "width": float(graph.value(part_iri, PMK.graspWidth))}
    drink = next(o for o in scene.objects if o.cls == cls)
    world = World(scene)
    try:
        c = world.client
        others = {o.id: world.bodies[o.id] for o in scene.objects if not o.static and o.id != drink.id}
        start = {o: np.array(c.getBasePositionAndOrientation(b)[0]) for o, b in others.items()}
        worst = dict.fromkeys(others, 0.0)
        stepped = world.step

        def step(n: int = 1) -> None:   # every physics step of the grasp: what else moved, at most
            stepped(n)
            for o, b in others.items():
                worst[o] = max(worst[o], float(np.linalg.norm(c.getBasePositionAndOrientation(b)[0] - start[o])))
        world.step = step
        body = world.bodies[drink.id]
        lo, hi = c.getAABB(body, -1)
        at = c.getBasePositionAndOrientation(body)[0]
        pose = Pose(position=(at[0], at[1], lo[2]), lo=tuple(lo), hi=tuple(hi))
        g = grasp_action(arm, pose, part, mode)
        tried = []
        for a in [g] + turned_grasps(g, (0.0, 0.0), pose.position):   # as robot/grasping.take
            res = world.act("yumi", a)
            tried.append(res.reason)
            if res.ok or "reach" not in res.reason:
                break
        moved = {o: round(w * 100, 1) for o, w in worst.items() if w > 0.003}
        assert res.ok and res.holding, f"{which}: the {arm} arm did not take {drink.id}: {tried}"
        assert not moved, f"{which}: the grasp moved {moved} (cm, at most) on its way"
        held = c.getBasePositionAndOrientation(body)[0]
        assert held[2] > at[2] + 0.05 and math.dist(held[:2], at[:2]) < 0.05, \
            f"{which}: {drink.id} at {np.round(held, 3).tolist()} is not lifted from {np.round(at, 3).tolist()}"
    finally:
        world.close()
