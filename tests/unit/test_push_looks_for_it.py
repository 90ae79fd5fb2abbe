"""After a push the pushed object is looked for, not only looked at where the push should have
left it (generated serve-coffee seed 27: the one look at the planned end saw nothing, three
times over, and the task gave up "after the push no camera sees can01"). The push step's decision
alone, over generated ends of the push, with the world and the cameras as stand-ins (the real
push runs in the demos and the competence batches); the verdict is checked against the region's
and the table's own rectangles."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pmk_net.planning.execute import Pose
from pmk_net.planning.model import Step
from pmk_net.robot import steps
from pmk_net.robot.execution import StepFailed
from pmk_net.wire import actions as act

CAN, TABLE, REGION, ARM = "urn:w/can01", "urn:w/smallTable", "urn:w/ST1", "urn:w/YuMi_LeftArm"
CENTRE, HALF, R, TOP = (0.0, 0.33, 0.77), 0.05, 0.0275, 0.765
CAN_POSE = Pose(position=(0.0, 0.33, 0.8), lo=(-R, 0.33 - R, TOP), hi=(R, 0.33 + R, TOP + 0.12))
TABLE_POSE = Pose(position=(0.0, 0.33, 0.38), lo=(-0.2, 0.13, 0.0), hi=(0.2, 0.53, TOP))


def _push(end: tuple[float, float, float] | None, found_on_looking: bool, monkeypatch) -> str | StepFailed:
    def obs_at(p):
        return SimpleNamespace(position=p, aabb_min=(p[0] - R, p[1] - R, p[2] - 0.06),
                               aabb_max=(p[0] + R, p[1] + R, p[2] + 0.06))
    seen_at_end = end is not None and not found_on_looking
    x = SimpleNamespace(
        k=None, held={}, body=SimpleNamespace(base=(0.0, 0.0, 0.0), arm_names={ARM: "left"}),
        perform=lambda step, a: act.ActionResult(ok=True, reason="pushed", action="push", robot="yumi"),
        home=lambda step, tcp=None: None,
        see=lambda where, want=None: {CAN: obs_at(end)} if seen_at_end else {},
        find=lambda o, near, region=None: {CAN: obs_at(end)} if end is not None and found_on_looking else {})
    monkeypatch.setattr(steps, "pose_of", lambda k, iri: CAN_POSE if iri == CAN else TABLE_POSE)
    sv = SimpleNamespace(centres={REGION: CENTRE}, halves={REGION: HALF}, constraints={}, neighbours={},
                         grasp_arms={}, target="")
    step = Step(action="push", robot="urn:w/yumi", artifact=CAN, location=REGION, arm=ARM, surface=TABLE)
    try:
        return steps.push(x, step, sv)
    except StepFailed as exc:
        return exc


ends = st.tuples(st.floats(-0.35, 0.35), st.floats(0.0, 0.7), st.sampled_from([TOP + 0.06, 0.06]))


@settings(max_examples=150, deadline=None)
@given(end=ends, found_on_looking=st.booleans())
def test_the_pushed_object_is_judged_where_it_is_found(end, found_on_looking):
    with pytest.MonkeyPatch.context() as mp:
        got = _push(end, found_on_looking, mp)
    # the independent verdict: over the region still, fallen off the table, or clear of it
    still = abs(end[0] - CENTRE[0]) < HALF + R - 0.002 and abs(end[1] - CENTRE[1]) < HALF + R - 0.002
    fell = end[2] < TOP - 0.02
    if still:
        assert isinstance(got, StepFailed) and "still over" in got.why, got
    elif fell:
        assert isinstance(got, StepFailed) and "fell off" in got.why, got
    else:
        assert isinstance(got, str) and "clear of" in got, got


def test_an_object_no_look_finds_is_reported_lost(monkeypatch):
    got = _push(None, True, monkeypatch)
    assert isinstance(got, StepFailed) and "no camera sees" in got.why
