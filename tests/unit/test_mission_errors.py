"""A mission that meets an error of our own (a bug, not a PmkError) still ends as knowledge:
pmk:taskStatus "failed", so the other robot stops waiting instead of running into its timeout
(competence seed 9 serve-wine: an AttributeError in the push step killed the YuMi's agent
without a word in the shared knowledge, and the TIAGo waited 600 s)."""

from __future__ import annotations

import pytest

from pmk_net.errors import NoPlan
from pmk_net.robot.mission import Mission


def _mission(error: BaseException) -> tuple[Mission, list]:
    m = Mission.__new__(Mission)
    said: list[tuple[str, str]] = []
    m.task = type("T", (), {"iri": "urn:task"})()
    m.set_status = lambda iri, status: said.append((iri, status))

    def boom():
        raise error
    m._run = boom
    return m, said


@pytest.mark.parametrize("error", [AttributeError("'str' object has no attribute 'k'"), KeyError("x"),
                                   NoPlan("the glass", "nothing reaches it")])
def test_any_error_of_the_mission_marks_the_task_failed(error):
    m, said = _mission(error)
    out = m.run()
    assert not out.ok and type(error).__name__ in out.message
    assert said == [("urn:task", "failed")]


def test_an_interrupt_is_not_swallowed():
    m, said = _mission(KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        m.run()
    assert said == []
