"""The shipped scenes (scenes/ioclab.toml, scenes/ioclab-coffee.toml) give the paper's answers.

Facts stand in for what perception asserts: each object's pose and box from the scene file
(ground truth, allowed in a test) and each robot's pose. Expectations come from that geometry.
"""

from __future__ import annotations

import importlib.resources
import itertools
from pathlib import Path

import pytest

from pmk_net.reasoning import Context, answer
from tests.scene_facts import truth_facts
from pmk_net.sim.scene import load_scene
from pmk_net.vocab import IOC, PMK, individual
from test_reasoning_scene import ONTO

SCENES = Path(str(importlib.resources.files("pmk_net.scenes")))
AABB = (PMK.aabbMinX, PMK.aabbMinY, PMK.aabbMinZ, PMK.aabbMaxX, PMK.aabbMaxY, PMK.aabbMaxZ)


facts = truth_facts


def table1(scene, t=0.01):
    """Table 1, with "on" for the nearest support only: no third box C holding a's footprint
    with its bottom from b's top down to a's bottom (docs/reasoning.md)."""
    boxes = {individual(scene.world, o.id): tuple(o.aabb()[0]) + tuple(o.aabb()[1])
             for o in scene.objects}
    out = set()
    for (a, A), (b, B) in itertools.permutations(boxes.items(), 2):
        within = all(A[k] >= B[k] - t and A[k + 3] <= B[k + 3] + t for k in (0, 1))
        over = [A[k] < B[k + 3] - t and B[k] < A[k + 3] - t for k in range(3)]
        between = any(all(A[k] >= C[k] - t and A[k + 3] <= C[k + 3] + t for k in (0, 1))
                      and B[5] - t <= C[2] <= A[2] + t for c, C in boxes.items() if c not in (a, b))
        out |= {(a, r, b) for r, holds in (
            ("on", within and abs(A[2] - B[5]) <= t and not between), ("inside", within and over[2]),
            ("right", over[1] and over[2] and A[0] >= B[3] - t),
            ("left", over[1] and over[2] and A[3] <= B[0] + t)) if holds}
    return out


@pytest.mark.parametrize("name,target,obstacle", [("ioclab.toml", "wineglass01", "can01"),
                                                  ("ioclab-coffee.toml", "cup01", "wineglass01")])
def test_shipped_scene(name, target, obstacle):
    scene = load_scene(SCENES / name)
    ctx = Context(scene.world, ONTO, facts(scene))
    wi = lambda i: individual(scene.world, i)  # noqa: E731
    rel = {(a["subject"], a["relation"], a["object"]) for a in answer(ctx, "spatial", {}).answers}
    assert rel == table1(scene)
    assert (wi(target), "inside", wi("box01")) in rel
    arms = {a["arm"] for a in answer(ctx, "robot-reachability-grasping",
                                     {"artifact": target, "robot": "yumi"}).answers}
    assert arms == {str(IOC.YuMi_RightArm)}
    regions = answer(ctx, "placement-region", {"artifact": target}).answers
    small = [r for r in regions if r["region"] == str(IOC.SmallTable_DrinksRegion)]
    assert small[0]["occupied_by"] == [wi(obstacle)]
    left = {a["region"] for a in answer(ctx, "robot-reachability-placement",
                                        {"arm": "YuMi_LeftArm", "robot": "yumi"}).answers}
    assert str(IOC.ServingTable_DrinksRegion) in left
    acts = {a["action"]: a for a in answer(ctx, "feasible", {"artifact": obstacle,
                                                             "robot": "yumi"}).answers}
    if obstacle == "can01":      # too wide and too heavy to pick: push it
        assert not acts["pick"]["feasible"] and acts["push"]["feasible"]
    else:                        # the glass in the way is picked and placed
        assert acts["pick"]["feasible"]
    pick, = answer(ctx, "feasible", {"artifact": target, "action": "pick",
                                     "robot": "yumi"}).answers
    assert pick["approaches"] == (["top"] if target == "cup01" else ["lateral"])
