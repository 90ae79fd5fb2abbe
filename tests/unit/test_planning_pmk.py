"""Planning on the real ontology, task knowledge and reasoning, for the shipped scenes.

The facts stand in for what perception would assert: each object's pose and box from the scene
file (ground truth, allowed in a test), each robot's pose. The expectations are computed here
from the same scene geometry (which object stands in the region tagged for the drink), not
copied from a plan.
"""

from __future__ import annotations

import importlib.resources
import math
from pathlib import Path

import pytest
from rdflib import Graph

from pmk_net.errors import NoPlan
from pmk_net.knowledge.ontology import load_ontology
from pmk_net.planning.session import prepare
from pmk_net.planning.tasks import load_task
from pmk_net.reasoning import Context, answer
from tests.scene_facts import truth_facts
from pmk_net.sim.scene import load_scene, parse_scene
from pmk_net.vocab import IOC, individual

SCENES = Path(str(importlib.resources.files("pmk_net.scenes")))


facts_of = truth_facts


@pytest.fixture(scope="module")
def ontology() -> Graph:
    return load_ontology()


def run(scene, ontology: Graph, task: str, robot: str = "yumi"):
    ctx = Context(world=scene.world, ontology=ontology, facts=facts_of(scene))
    rob = scene.robot(robot)
    return prepare(lambda p, a: answer(ctx, p, a), load_task(ontology, task), world=scene.world,
                   robot=individual(scene.world, robot), robot_class=str(IOC[rob.cls]))


def in_the_way(scene) -> list[str]:
    """Objects standing on the smallTable (bottom on its top, centre over its footprint)."""
    table = next(o for o in scene.objects if o.cls == "SmallTable")
    (x0, y0, _), (x1, y1, top) = table.aabb()
    return [individual(scene.world, o.id) for o in scene.objects
            if o is not table and x0 <= o.position[0] <= x1 and y0 <= o.position[1] <= y1
            and math.isclose(o.position[2], top, abs_tol=0.01)]


def test_case1_wine(ontology: Graph) -> None:
    scene = load_scene(SCENES / "ioclab.toml")
    s = run(scene, ontology, "ServeWine")
    (can,) = in_the_way(scene)
    assert s.survey.obstacles == [can]
    assert [(st.action, st.artifact) for st in s.plan.steps].count(("push", can)) == 1
    glass = [st for st in s.plan.steps if st.artifact == s.target]
    assert [st.action for st in glass] == ["pick", "place", "pick", "place"]
    assert glass[0].approach == "lateral" and glass[1].arm != glass[2].arm
    assert glass[-1].surface == individual(scene.world, "servingTable")
    asked = [e.predicate for e in s.inquiry.transcript if e.predicate != "sparql"]
    assert asked.index("feasible") < asked.index("robot-reachability-placement")


def test_case2_coffee(ontology: Graph) -> None:
    scene = load_scene(SCENES / "ioclab-coffee.toml")
    s = run(scene, ontology, "ServeCoffee")
    (glass,) = in_the_way(scene)
    moved = [st for st in s.plan.steps if st.artifact == glass]
    assert [st.action for st in moved] == ["pick", "place"]
    cup = [st for st in s.plan.steps if st.artifact == s.target]
    assert all(st.approach == "top" for st in cup if st.action == "pick")
    assert cup[-1].surface == individual(scene.world, "servingTable")


def test_tiago_serves_from_the_serving_table(ontology: Graph) -> None:
    text = (SCENES / "ioclab.toml").read_text()
    # the glass already on the servingTable's drinks region (0.15 along its x from its centre)
    text = text.replace("position = [0.33, 0.40, 0.775]", "position = [-0.58, 0.22, 0.76]")
    s = run(parse_scene(text, "moved.toml"), ontology, "ServeWine", robot="tiago")
    assert [st.action for st in s.plan.steps] == ["navigate", "pick", "navigate", "serve"]
    assert s.goal.served


def test_a_wall_of_cans_is_no_plan(ontology: Graph) -> None:
    text = (SCENES / "ioclab.toml").read_text().replace('class = "Can"', 'class = "Box"')
    with pytest.raises(NoPlan, match="no plan reaches"):
        run(parse_scene(text, "boxed.toml"), ontology, "ServeWine")
