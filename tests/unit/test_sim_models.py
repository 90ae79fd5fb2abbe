"""The robot kinds are data: one RobotModel per class a scene may name, and the actions choose by
its fields (tests/integration/test_sim_world.py runs them)."""

from __future__ import annotations

import dataclasses

import pytest

from pmk_net.errors import SimulationError
from pmk_net.sim.robots import FINGER_WALL, MODELS, PARALLEL
from pmk_net.sim.scene import ROBOT_CLASSES


def test_every_robot_class_a_scene_may_name_has_one_model() -> None:
    assert set(MODELS) == set(ROBOT_CLASSES)
    assert all(m.cls == cls for cls, m in MODELS.items())


def test_the_models_say_what_each_robot_has() -> None:
    yumi, tiago = MODELS["YuMi"], MODELS["TIAGo"]
    has = lambda m: (m.hand, m.grip_contacts, m.mobile, m.look_arm, m.hands_over)  # noqa: E731
    assert has(yumi) == (PARALLEL, 2, False, "left", True)
    assert has(tiago) == (FINGER_WALL, 1, True, None, False)
    assert not yumi.spare_furniture and tiago.spare_furniture


def test_a_model_with_an_unknown_hand_is_refused() -> None:
    with pytest.raises(SimulationError, match="hand 'suction'"):
        dataclasses.replace(MODELS["YuMi"], hand="suction")
