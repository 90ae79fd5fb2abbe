"""A place that does not let go leaves the object held, as the hand itself feels it (competence
seeds 3 and 25 serve-wine: the place was "blocked on its way", the executor forgot the hold,
and the next pick with that hand was refused "the gripper already holds something" until the
replans ran out). The place step's decision alone, with the world and the hand as stand-ins
(the real world's place runs in test_place_in_region and the demos)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from pmk_net.planning.model import Step
from pmk_net.robot import steps
from pmk_net.robot.execution import StepFailed
from pmk_net.wire import actions as act


def _run(result: act.ActionResult, holding: bool, monkeypatch) -> SimpleNamespace:
    glass, arm, loc = "urn:w/wineglass01", "urn:w/YuMi_LeftArm", "urn:w/SV1"
    x = SimpleNamespace(grasps={glass: ({"height": 0.08, "width": 0.01}, "lateral")}, held={arm: glass},
                        arm_name=lambda step: "left", feel=lambda: None, perform=lambda step, a: result,
                        hand=lambda a: {"holding": holding}, say=lambda line: None)
    monkeypatch.setattr(steps, "carry", lambda *a: None)
    monkeypatch.setattr(steps, "_height", lambda *a: 0.2)
    left = []
    monkeypatch.setattr(steps, "holds", lambda x_, step, o: left.append(o))
    monkeypatch.setattr(steps, "leave", lambda *a, **kw: (_ for _ in ()).throw(AssertionError("left")))
    sv = SimpleNamespace(centres={loc: (-0.6, 0.1, 0.76)}, points={}, constraints={}, halves={})
    step = Step(action="place", robot="urn:w/yumi", artifact=glass, location=loc, arm=arm)
    x.left = left
    x.error = None
    try:
        steps.place(x, step, sv)
    except StepFailed as exc:
        x.error = exc
    except AssertionError:
        pass
    return x


@pytest.mark.parametrize("ok,reason", [(False, "the left arm was blocked on its way (tracking error 2.376)"),
                                       (True, "placed")])
def test_a_hand_that_still_holds_keeps_its_hold_and_says_so(ok, reason, monkeypatch):
    x = _run(act.ActionResult(ok=ok, reason=reason, action="place", robot="yumi"), True, monkeypatch)
    assert x.error is not None and "still in the hand" in x.error.why
    assert x.held == {"urn:w/YuMi_LeftArm": "urn:w/wineglass01"} and x.left == [], "the hold kept, in knowledge too"


def test_a_hand_that_let_go_forgets_the_hold(monkeypatch):
    x = _run(act.ActionResult(ok=True, reason="placed", action="place", robot="yumi"), False, monkeypatch)
    assert x.held == {} and x.left == [None]
