"""Property tests of the sim's action records: any valid action and result survives the wire
(msgpack) unchanged, and any map at all is either an action or a BadArguments, never a crash."""

from __future__ import annotations

import msgpack
from hypothesis import given, settings, strategies as st

from pmk_net.errors import BadArguments
from pmk_net.wire.actions import (
    ACTIONS, ActionResult, Drive, Grasp, Gripper, Handover, Home, Look, Move, Place, Push, action_from_dict,
)

finite = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)
points = st.tuples(finite, finite, finite)
names = st.text(alphabet="abcdefghijklmnopqrstuvwxyz-_", min_size=1, max_size=12)
arms = st.none() | st.sampled_from(["right", "left", "arm"])


def maybe(s):
    return st.none() | s


def within(lo: float, hi: float):
    return st.floats(min_value=lo, max_value=hi, allow_nan=False)


grasps = st.builds(Grasp, arm=arms, mode=st.sampled_from(["lateral", "top"]), position=points,
                   width=within(0.0, 0.2), lift=within(0.0, 0.5), approach=maybe(points), closing=maybe(points),
                   slip=st.booleans())
actions = st.one_of(
    st.builds(Move, arm=arms, position=points, approach=maybe(points), closing=maybe(points), detour=st.booleans()),
    st.builds(Home, arm=arms),
    st.builds(Gripper, arm=arms, open=st.booleans()),
    st.builds(Look, camera=maybe(names), target=points, eye=maybe(points)),
    st.builds(Push, arm=arms, contact=points, direction=st.tuples(finite, finite) | points,
              distance=within(0.0, 0.5)),
    grasps,
    st.builds(Place, arm=arms, position=points, retreat=within(0.0, 0.3)),
    st.builds(Handover, position=points, grasp=grasps, from_arm=names, to_arm=names),
    st.builds(Drive, pose=points),
)
results = st.builds(ActionResult, ok=st.booleans(), reason=st.text(max_size=40), action=st.sampled_from(list(ACTIONS)),
                    robot=names, arm=arms, tcp_position=maybe(points), holding=maybe(st.booleans()),
                    sim_seconds=within(0.0, 1e4), camera=maybe(names), base=maybe(points),
                    bumped=maybe(st.lists(names, max_size=3).map(tuple)), step=maybe(st.sampled_from(["place", "grasp"])))


def over_the_wire(m: dict) -> dict:
    return msgpack.unpackb(msgpack.packb(m, use_bin_type=True), raw=False)


@settings(max_examples=400, deadline=None)
@given(actions)
def test_any_action_round_trips_through_its_map(action):
    m = over_the_wire(action.to_dict())
    assert m["type"] == action.TYPE
    again = action_from_dict(m)
    assert again == action and type(again) is type(action)
    assert type(action).from_dict(m) == action


@settings(max_examples=300, deadline=None)
@given(results)
def test_any_result_round_trips_through_its_map(result):
    assert ActionResult.from_dict(over_the_wire(result.to_dict())) == result


values = st.recursive(st.none() | st.booleans() | st.integers() | st.sampled_from([10**400, -(10**400)])
                      | st.floats() | st.text(max_size=5),
                      lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
                      max_leaves=8)
fields = st.sampled_from(["arm", "position", "approach", "closing", "detour", "open", "camera", "target", "eye",
                          "contact", "direction", "distance", "mode", "width", "lift", "slip", "retreat", "grasp",
                          "from", "to", "pose"])


@settings(max_examples=500, deadline=None)
@given(st.sampled_from(list(ACTIONS)) | st.text(max_size=6), st.dictionaries(fields, values, max_size=6))
def test_any_map_is_an_action_or_a_clear_refusal(kind, rest):
    try:
        action = action_from_dict({"type": kind, **rest})
    except BadArguments as exc:
        assert str(exc).startswith(("action ", "unknown action")), exc
    else:
        assert action.TYPE == kind and action_from_dict(action.to_dict()) == action
