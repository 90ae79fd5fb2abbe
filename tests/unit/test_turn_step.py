"""The mission's step before the plan (issue 12, "move the container"): planning.session.prepare
raises planning.turn.TurnFirst exactly when PMK names no arm for the task's drink where its
container stands and says a turn of the container would let one; otherwise it plans (or fails)
as before. Over generated serve-wine layouts with true poses as the facts, no world. Checked
independently of PMK's sentence: the layout turned by the step's angle about the box's centre
(the drink carried along, tests/unit/test_turned_box_reach.turned) has PMK name an arm (the
step's own may differ: the turned layout is slid to stay valid); a drink no arm takes, with no
TurnFirst, has no quarter or half turn of its box that an arm takes it after (unless PMK
offered a slide, which is not a step)."""

from __future__ import annotations

import pytest

from pmk_net.errors import NoPlan
from pmk_net.knowledge.ontology import load_ontology
from pmk_net.planning.session import prepare
from pmk_net.planning.tasks import load_task
from pmk_net.planning.turn import TurnFirst
from pmk_net.reasoning import Context, answer
from pmk_net.sim.generate import generate
from pmk_net.vocab import IOC, individual
from tests.scene_facts import truth_facts
from tests.unit.test_turned_box_reach import turned


def _ask(scene, onto):
    ctx = Context(world=scene.world, ontology=onto, facts=truth_facts(scene))
    return lambda q, a: answer(ctx, q, a)


def _arms(scene, onto, glass):
    got = _ask(scene, onto)("robot-reachability-grasping", {"artifact": glass, "robot": "yumi"})
    return {a["arm"] for a in got.answers}, got.explanation


@pytest.fixture(scope="module")
def onto():
    return load_ontology()


@pytest.mark.parametrize("seed", range(1, 13))
def test_the_turn_comes_before_the_plan_exactly_when_no_arm_takes_the_drink_and_a_turn_would(seed, onto):
    _, scene = generate(seed, "serve-wine", world=False, ontology=onto)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    arms, why = _arms(scene, onto, glass.id)
    try:
        prepare(_ask(scene, onto), load_task(onto, "ServeWine"), world=scene.world,
                robot=individual(scene.world, "yumi"), robot_class=str(IOC.YuMi))
        step = None
    except TurnFirst as exc:
        step = exc.turn
    except NoPlan:
        step = None
    if step is not None:
        assert not arms, (seed, arms)
        assert step.artifact == individual(scene.world, glass.id)
        # the turned layout is slid as far as it must be to stay valid, so the arm may differ
        after, _ = _arms(turned(scene, step.degrees)[0], onto, glass.id)
        assert after, (seed, step)
    elif not arms and not any("slid by" in line for line in why):
        for degrees in (90, -90, 180):
            after, _ = _arms(turned(scene, degrees)[0], onto, glass.id)
            assert not after, (seed, degrees, after)


def test_seed_2_the_glass_at_the_inner_corner_turns_its_box_first(onto):
    """The competence batch's serve-wine seed 2 (the glass at the box's inner corner by the YuMi)."""
    _, scene = generate(2, "serve-wine", world=False, ontology=onto)
    with pytest.raises(TurnFirst, match=r"no arm reaches .*wineglass01.* turned \+90 deg") as got:
        prepare(_ask(scene, onto), load_task(onto, "ServeWine"), world=scene.world,
                robot=individual(scene.world, "yumi"), robot_class=str(IOC.YuMi))
    assert got.value.turn.container == "box01" and got.value.turn.degrees == 90
