"""Failure class 4 of issue 12: PMK said an arm reaches a drink and the world's IK then found no
grasp pose. On generated layouts, robot-reachability-grasping now agrees with the world's own
grasp recipe on the pybullet twin (tests/reach_truth.py) for each YuMi arm. On main, where the
workspace boxes of ontology/ioclab.ttl decided, seed 2's glass (near the box's inner corner, by
the YuMi) was "reached" by the left arm, whose grasp then found no pose (bench/competence.py,
2026-12-17)."""

from __future__ import annotations

import pytest
from rdflib import URIRef

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.reasoning import Context, answer
from pmk_net.sim.generate import generate
from pmk_net.vocab import IOC, individual
from tests.reach_truth import world_reaches
from tests.scene_facts import truth_facts

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("seed", [2])
def test_pmk_says_an_arm_reaches_the_drink_exactly_when_the_world_finds_a_grasp(seed):
    _, scene = generate(seed, "serve-wine", world=False)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    stem = (glass.position[0], glass.position[1], glass.position[2] + 0.08)   # ioc:WineGlass_Stem
    facts = truth_facts(scene)
    for box in (o for o in scene.objects if o.cls == "Box"):   # the twin has nothing but the table: the
        facts.remove((URIRef(individual(scene.world, box.id)), None, None))   # arm alone (walls: test_reach_in_box.py)
    ctx = Context(world=scene.world, ontology=load_ontology(), facts=facts)
    said = {a["arm"] for a in answer(ctx, "robot-reachability-grasping",
                                     {"artifact": glass.id, "robot": "yumi"}).answers}
    world = {str(arm) for arm, side in ((IOC.YuMi_RightArm, "right"), (IOC.YuMi_LeftArm, "left"))
             if world_reaches(side, "lateral", stem)}
    assert said == world, (seed, stem)
