"""A grasp whose arm was blocked on its way is corrected knowledge, as one with no grasp pose is
(robot/grasping.unreached; competence seeds 25 and 26 serve-coffee: the replan took the same
blocked arm and grasp three times, since only "no grasp pose" became a pmk:UnreachedPose).

The world's own reasons are the phrases of sim/motion and sim/sweep; the pose recorded is the
grasp's, its kind the grasp's mode, as mission.correct asserts it (planning.execute.unreached_facts).
"""

from __future__ import annotations

import doctest

import pytest

from pmk_net.planning import execute as ex
from pmk_net.robot import grasping
from pmk_net.wire import actions as act

G = act.Grasp(arm="right", mode="lateral", position=(0.305, 0.42, 0.855), width=0.008)


def _res(ok: bool, why: str) -> act.ActionResult:
    return act.ActionResult(ok=ok, reason=why, action="grasp", robot="yumi")


@pytest.mark.parametrize("why", [
    "the right arm was blocked on its way (tracking error 0.950)",                       # sim/motion.approach
    "the right arm was blocked on its way (leg 2/3 of a way checked clear, tracking error 0.041)",  # sim/sweep
    "no grasp pose at [0.305, 0.42, 0.855] is within the right arm's reach",            # sim/actions._grasp
])
def test_a_grasp_that_could_not_get_there_is_an_unreached_pose(why):
    assert grasping.unreached(_res(False, why), G) == ("lateral", G.position)
    facts = ex.unreached_facts("ioclab", "https://w3id.org/pmk-net/ioclab#YuMi_RightArm", "lateral", G.position, why)
    assert facts, "no facts to assert for the correction"


@pytest.mark.parametrize("ok, why", [
    (False, "the fingers closed on nothing (missed grasp)"),
    (False, "the object slipped from the fingers while lifting"),
    (False, "the gripper already holds something"),
    (True, ""),
    (True, "the right arm was blocked (tracking error 0.031)"),   # lifted, the lift's line short
])
def test_any_other_outcome_is_not(ok, why):
    assert grasping.unreached(_res(ok, why), G) is None


def test_the_docstring_examples_run():
    result = doctest.testmod(grasping, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted and result.failed == 0
