"""A plan from a start where an arm already holds something (a replan, or a task resumed after
a restart): the ``pmk:holds`` fact of its gripper is the PDDL ``(holding arm o)`` start fact.

The held object's pose is the one its hand implies (lifted above where it stood), so the
spatial answer no longer puts it on any surface; what must happen next is computed here from
the scene's geometry and the task, not copied from a run.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

import pytest
from rdflib import Graph, Literal, URIRef

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.planning.session import prepare
from pmk_net.planning.tasks import load_task
from pmk_net.reasoning import Context, answer
from pmk_net.sim.scene import load_scene
from pmk_net.vocab import IOC, PMK, individual
from tests.scene_facts import truth_facts

SCENES = Path(str(importlib.resources.files("pmk_net.scenes")))
LIFT = 0.12


@pytest.fixture(scope="module")
def ontology() -> Graph:
    return load_ontology()


def held(scene, g: Graph, onto: Graph, arm: URIRef, obj: str) -> None:
    """``arm``'s gripper holds ``obj``, lifted by the grasp's lift (its pose as the hand implies)."""
    o = URIRef(individual(scene.world, obj))
    g.add((onto.value(arm, PMK.hasGripper), PMK.holds, o))
    for p in (PMK.positionZ, PMK.aabbMinZ, PMK.aabbMaxZ):
        v = float(g.value(o, p))
        g.remove((o, p, None))
        g.add((o, p, Literal(v + LIFT)))


def arm_of(onto: Graph, cls: str, side: str | None) -> URIRef:
    arms = sorted(onto.objects(IOC[cls], PMK.hasArm))
    return next(a for a in arms if side is None or str(onto.value(a, PMK.armSide)) == side)


def plan(scene, g: Graph, onto: Graph, robot: str, task: str = "ServeWine"):
    ctx = Context(world=scene.world, ontology=onto, facts=g)
    rob = scene.robot(robot)
    return prepare(lambda p, a: answer(ctx, p, a), load_task(onto, task), world=scene.world,
                   robot=individual(scene.world, robot), robot_class=str(IOC[rob.cls]))


def steps(s) -> list[tuple[str, str | None, str | None]]:
    return [(st.action, st.artifact, st.arm) for st in s.plan.steps]


def test_the_right_arm_holding_the_glass_hands_it_over_and_places_it(ontology: Graph) -> None:
    scene = load_scene(SCENES / "ioclab.toml")
    g = truth_facts(scene)
    right, left = arm_of(ontology, "YuMi", "right"), arm_of(ontology, "YuMi", "left")
    held(scene, g, ontology, right, "wineglass01")
    s = plan(scene, g, ontology, "yumi")
    glass = [st for st in s.plan.steps if st.artifact == s.target]
    # no pick of what is already in hand: the right arm places it first, the left takes it
    assert [(st.action, st.arm) for st in glass] == [("place", str(right)), ("pick", str(left)),
                                                    ("place", str(left))]
    assert "(holding " in s.plan.problem and glass[-1].surface == individual(scene.world, "servingTable")


def test_the_left_arm_holding_the_glass_only_places_it(ontology: Graph) -> None:
    scene = load_scene(SCENES / "ioclab.toml")
    g = truth_facts(scene)
    left = arm_of(ontology, "YuMi", "left")
    held(scene, g, ontology, left, "wineglass01")
    s = plan(scene, g, ontology, "yumi")
    assert steps(s) == [("place", s.target, str(left))]


def test_the_tiago_holding_the_drink_drives_to_the_customer_and_serves(ontology: Graph) -> None:
    scene = load_scene(SCENES / "ioclab.toml")
    g = truth_facts(scene)
    held(scene, g, ontology, arm_of(ontology, "TIAGo", None), "wineglass01")
    s = plan(scene, g, ontology, "tiago")
    assert [st.action for st in s.plan.steps] == ["navigate", "serve"]
    assert s.goal.served


def test_a_held_obstacle_is_put_somewhere(ontology: Graph) -> None:
    """Case 2 resumed with the wineglass (the obstacle) in the right hand: it is placed, never
    picked again, and the cup still reaches the servingTable."""
    scene = load_scene(SCENES / "ioclab-coffee.toml")
    g = truth_facts(scene)
    right = arm_of(ontology, "YuMi", "right")
    held(scene, g, ontology, right, "wineglass01")
    s = plan(scene, g, ontology, "yumi", task="ServeCoffee")
    glass = individual(scene.world, "wineglass01")
    moved = [st.action for st in s.plan.steps if st.artifact == glass]
    assert moved == ["place"], steps(s)
    assert s.plan.steps[-1].artifact == s.target and s.plan.steps[-1].action == "place"
