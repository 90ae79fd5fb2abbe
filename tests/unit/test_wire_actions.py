"""The sim's action records refuse a malformed request by naming the field, and keep the wire
map any plain zenoh client sends (``{"type": "grasp", ...}``)."""

from __future__ import annotations

from dataclasses import FrozenInstanceError, replace

import pytest

from pmk_net.errors import BadArguments, ProtocolError
from pmk_net.wire.actions import (
    ACTIONS, Action, ActionResult, Drive, Grasp, Gripper, Handover, Home, Look, Move, Place, Push, action_from_dict,
)


@pytest.mark.parametrize("m, message", [
    ({"type": "fly"}, r"unknown action 'fly' \(known: move, home, gripper, look, push, grasp, place, handover, drive\)"),
    ("nonsense", r"unknown action 'nonsense'"),
    ({"type": "move"}, r"action 'move': missing 'position' \(\[x, y, z\]\)"),
    ({"type": "move", "position": [0, 0, 1], "detour": 1}, r"action 'move': 'detour' must be true or false, got 1"),
    ({"type": "gripper", "arm": "right"}, r"action 'gripper': missing 'open' \(true or false\)"),
    ({"type": "gripper", "open": "yes"}, r"action 'gripper': 'open' must be true or false, got 'yes'"),
    ({"type": "home", "arm": 2}, r"action 'home': 'arm' must be an arm name, got 2"),
    ({"type": "look", "target": [0, 0, float("nan")]}, r"action 'look': 'target' must be 3 finite numbers"),
    ({"type": "look", "target": [0, 0, 1], "camera": 7}, r"action 'look': 'camera' must be a camera id, got 7"),
    ({"type": "push", "arm": "right"}, r"action 'push': missing 'contact'"),
    ({"type": "push", "contact": [0, 0, 1]}, r"action 'push': missing 'direction' \(\[dx, dy\]\)"),
    ({"type": "push", "contact": [0, 0, 1], "direction": [1]}, r"'direction' must be 2 or 3 finite numbers, got \[1\]"),
    ({"type": "push", "contact": [0, 0, 1], "direction": [1, 0], "distance": 0.6},
     r"action 'push': 'distance' must be a number in \[0.0, 0.5\], got 0.6"),
    ({"type": "grasp", "position": [0, 0]}, r"action 'grasp': 'position' must be 3 finite numbers, got \[0, 0\]"),
    ({"type": "grasp", "position": ["0", 0, 1]}, r"'position' must be 3 finite numbers"),
    ({"type": "grasp", "position": [0, 0, 1], "mode": "sideways"},
     r"action 'grasp': 'mode' must be 'lateral' or 'top', got 'sideways'"),
    ({"type": "grasp", "position": [0, 0, 1], "lift": True}, r"'lift' must be a number in \[0.0, 0.5\], got True"),
    ({"type": "grasp", "position": [0, 0, 1], "width": 0.3}, r"'width' must be a number in \[0.0, 0.2\]"),
    ({"type": "grasp", "position": [0, 0, 1], "slip": 1}, r"'slip' must be true or false, got 1"),
    ({"type": "place", "position": [0, 0, 1], "retreat": -0.1}, r"action 'place': 'retreat' must be a number"),
    ({"type": "handover", "position": [0, 0, 1]}, r"action 'handover': missing 'grasp' \(the taking arm's grasp"),
    ({"type": "handover", "position": [0, 0, 1], "grasp": 3}, r"'grasp' must be the taking arm's grasp action, got 3"),
    ({"type": "handover", "position": [0, 0, 1], "grasp": {"position": [1]}},
     r"action 'handover': in 'grasp', action 'grasp': 'position' must be 3 finite numbers"),
    ({"type": "handover", "position": [0, 0, 1], "grasp": {"position": [0, 0, 1]}, "from": None},
     r"action 'handover': 'from' must be an arm name, got None"),
    ({"type": "drive", "pose": [0, 0]}, r"action 'drive': 'pose' must be 3 finite numbers"),
    ({"type": "drive"}, r"action 'drive': missing 'pose' \(\[x, y, yaw\]\)"),
])
def test_a_malformed_action_is_refused_naming_its_field(m, message) -> None:
    with pytest.raises(BadArguments, match=message):
        action_from_dict(m)


def test_a_record_checks_its_fields_when_it_is_made() -> None:
    with pytest.raises(BadArguments, match=r"action 'grasp': missing 'position'"):
        Grasp(arm="right", position=None)  # type: ignore[arg-type]
    with pytest.raises(BadArguments, match=r"action 'move': 'position' must be 3 finite numbers"):
        Move(position=(0.0, 1.0))
    with pytest.raises(BadArguments, match=r"'lift' must be a number"):
        replace(Grasp(position=(0, 0, 1)), lift=2.0)
    with pytest.raises(FrozenInstanceError):
        Grasp(position=(0, 0, 1)).lift = 0.3  # type: ignore[misc]


def test_numbers_become_floats_and_points_tuples() -> None:
    import numpy as np

    g = Grasp(position=np.array([1, 2, 3]), width=0, lift=1 / 8)
    assert g.position == (1.0, 2.0, 3.0) and all(type(v) is float for v in g.position)
    assert type(g.width) is float and g.arm is None and g.mode == "lateral" and not g.slip
    assert Push(contact=[0, 0, 1], direction=[-1, 0]).direction == (-1.0, 0.0)  # two numbers stay two


def test_the_wire_map_is_the_plain_one() -> None:
    """What a plain zenoh client sends: "type" and the parameters; an arm left out is not sent,
    the handover's arms are "from" and "to", its grasp a grasp map."""
    assert Home().to_dict() == {"type": "home", "checked": False}
    assert action_from_dict({"type": "home"}) == Home()   # what a plain client leaves out is the default
    assert action_from_dict(Home(arm="right", checked=True).to_dict()) == Home(arm="right", checked=True)
    with pytest.raises(BadArguments, match="checked"):
        action_from_dict({"type": "home", "checked": "yes"})
    assert Gripper(arm="left", open=True).to_dict() == {"type": "gripper", "arm": "left", "open": True}
    assert Drive(pose=(1, 2, 0.5)).to_dict() == {"type": "drive", "pose": [1.0, 2.0, 0.5]}
    assert Look(target=(0, 0, 1)).to_dict() == {"type": "look", "target": [0.0, 0.0, 1.0]}
    h = Handover(position=(0, 0, 1), grasp={"position": [0, 0, 1], "width": 0.008})
    m = h.to_dict()
    assert (m["from"], m["to"], m["grasp"]["type"], m["grasp"]["width"]) == ("right", "left", "grasp", 0.008)
    assert h.grasp == Grasp(position=(0, 0, 1), width=0.008)


def test_keys_an_action_does_not_know_are_ignored_and_types_dispatch() -> None:
    m = {"type": "place", "arm": "left", "position": [0, 0, 1], "colour": "red"}
    assert action_from_dict(m) == Action.from_dict(m) == Place.from_dict(m) == Place(arm="left", position=(0, 0, 1))
    assert action_from_dict(Place(position=(0, 0, 1))) == Place(position=(0, 0, 1))  # a record is itself
    with pytest.raises(BadArguments, match=r"expected a 'place' action, got 'grasp'"):
        Place.from_dict({"type": "grasp", "position": [0, 0, 1]})
    assert list(ACTIONS) == ["move", "home", "gripper", "look", "push", "grasp", "place", "handover", "drive"]


def test_a_malformed_result_is_a_protocol_error_naming_its_field() -> None:
    good = {"ok": True, "reason": "done", "action": "grasp", "robot": "yumi", "arm": "right",
            "tcp_position": [0.1, 0.2, 0.3], "holding": True, "sim_seconds": 1.5}
    res = ActionResult.from_dict(good)
    assert res.ok and res.holding and res.tcp_position == (0.1, 0.2, 0.3) and res.base is None
    assert res.to_dict() == good  # what is not there is not sent
    for key, value, message in (("ok", "yes", r"'ok' must be true or false"),
                                ("reason", None, r"missing 'reason' \(a sentence\)"),
                                ("tcp_position", [1, 2], r"'tcp_position' must be 3 finite numbers"),
                                ("sim_seconds", -1, r"'sim_seconds' must be a number >= 0.0, got -1"),
                                ("bumped", "table", r"'bumped' must be a list of names")):
        with pytest.raises(ProtocolError, match=r"action result: " + message):
            ActionResult.from_dict({**good, key: value})
    with pytest.raises(ProtocolError, match="expected a map"):
        ActionResult.from_dict([1])  # type: ignore[arg-type]
