"""Issue 12's harder cases at the planning level, on generated scenes, with the real ontology,
task knowledge, reachability map and reasoning (the facts stand in for what perception would
assert: each object's true pose and box, as in test_planning_pmk.py). Expectations come from the
scenes' own geometry, never from a plan: which region an object stands over, how far a point is
from the arms' shoulders (sim/assets/yumi.urdf: 0.565 m from shoulder to tool point)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from rdflib import Graph

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.planning.session import prepare
from pmk_net.planning.tasks import load_task
from pmk_net.reasoning import Context, answer
from pmk_net.sim.generate import Placed, generate
from pmk_net.sim.scene import parse_scene
from pmk_net.vocab import IOC, individual
from tests.scene_facts import truth_facts

SHOULDERS = [(0.17, 0.05, 0.985), (-0.17, 0.05, 0.985)]   # yumi.urdf mounts, the base at (0, 0, 0.765), yaw pi/2
ARM_LENGTH = 0.565


@pytest.fixture(scope="module")
def ontology() -> Graph:
    return load_ontology()


def plan(scene, ontology, task: str):
    ctx = Context(world=scene.world, ontology=ontology, facts=truth_facts(scene))
    return prepare(lambda p, a: answer(ctx, p, a), load_task(ontology, task), world=scene.world,
                   robot=individual(scene.world, "yumi"), robot_class=str(IOC.YuMi))


def with_objects(variation, *extra: Placed, drop: tuple[str, ...] = ()):
    v = dataclasses.replace(variation, objects=tuple(o for o in variation.objects if o.id not in drop) + extra)
    return parse_scene(v.toml(), "harder.toml")


def stands_over(scene, ident: str, centre, half: float) -> bool:
    o = scene.object(ident)
    (lo, hi) = o.aabb()
    return lo[0] < centre[0] + half and hi[0] > centre[0] - half and lo[1] < centre[1] + half and hi[1] > centre[1] - half


def find_seed(pred, task: str):
    for seed in range(1, 200):
        v, _ = generate(seed, task, world=False)
        if pred(v):
            return v
    raise AssertionError("no seed fits")


def test_the_region_the_plan_would_use_is_taken_and_another_free_one_is_chosen(ontology):
    """serve-coffee, the glass on ST1 in the way: the plan puts it on some free region R; with a
    can standing on R, it puts it on another region, one nothing stands over."""
    v = find_seed(lambda v: v.blocker == "wineglass01" and v.occupied is None and v.box_side == "right",
                  "serve-coffee")
    scene = parse_scene(v.toml(), "harder.toml")
    s = plan(scene, ontology, "ServeCoffee")
    (put,) = [st for st in s.plan.steps if st.artifact.endswith("wineglass01") and st.action == "place"]
    centre = s.survey.centres[put.location]
    can = Placed("can09", "Can", 12, (centre[0], centre[1], centre[2]))
    taken = with_objects(v, can)
    s2 = plan(taken, ontology, "ServeCoffee")
    (put2,) = [st for st in s2.plan.steps if st.artifact.endswith("wineglass01") and st.action == "place"]
    assert put2.location != put.location
    c2, half = s2.survey.centres[put2.location], s2.survey.halves[put2.location]
    assert not any(stands_over(taken, o.id, c2, half) for o in taken.objects if not o.static
                   and abs(o.position[2] - c2[2]) < 0.01), put2.location


def test_of_two_drinks_of_the_target_class_the_reachable_one_is_chosen(ontology):
    """Two wineglasses: wineglass01 (first by name) far on the mainTable out of both arms'
    length, wineglass02 in the box: the plan serves wineglass02, and the transcript says why."""
    v = find_seed(lambda v: v.box_side == "right", "serve-wine")
    far = (-0.40, 0.73, 0.765)
    assert all(math.dist(far[:2] + (far[2] + 0.08,), s) > ARM_LENGTH + 0.05 for s in SHOULDERS)
    glass = v.target
    scene = with_objects(v, Placed("wineglass01", "WineGlass", 8, far),
                         Placed("wineglass02", "WineGlass", 13, glass.position), drop=(glass.id,))
    s = plan(scene, ontology, "ServeWine")
    assert s.target == individual(scene.world, "wineglass02")
    asked = [e for e in s.inquiry.transcript if e.step.startswith("0.")]
    assert asked and asked[0].args["artifact"] == individual(scene.world, "wineglass01") and not asked[0].answers
    assert any("does not reach" in line for line in asked[0].explanation)


def test_a_blocker_that_can_be_picked_is_picked_and_placed_not_pushed(ontology):
    """serve-wine with a cup on ST1 (within the gripper, light): pick it, put it down elsewhere."""
    def reached(v) -> bool:   # a glass at the box's inner corner has no plan at all (test_reach_in_box.py)
        scene = parse_scene(v.toml(), "harder.toml")
        ctx = Context(world=scene.world, ontology=ontology, facts=truth_facts(scene))
        return bool(answer(ctx, "robot-reachability-grasping", {"artifact": v.target.id, "robot": "yumi"}).answers)
    v = find_seed(lambda v: v.blocker is not None and v.blocker.startswith("cup") and reached(v), "serve-wine")
    scene = parse_scene(v.toml(), "harder.toml")
    s = plan(scene, ontology, "ServeWine")
    cup = individual(scene.world, v.blocker)
    moves = [(st.action, st.approach) for st in s.plan.steps if st.artifact == cup]
    assert moves[0] == ("pick", "top") and [m[0] for m in moves] == ["pick", "place"], moves
