"""A pick takes an object only with an arm PMK's grasp reach names for it where it stands.

Seed 10 of the generated serve-wine layouts: PMK corrected the left arm (it does not reach the
glass at MainTable_PR1), yet the plan picked with it three times, because the left arm reaches
PR1 to *place* there and the domain had one ``reach`` for both. ``pick-reach`` now holds the
picks apart; the planner is exercised on generated situations with pyperplan, the real solver.
"""

from __future__ import annotations

from hypothesis import given, settings, strategies as st

from pmk_net.errors import NoPlan
from pmk_net.planning.model import Arm, Goal, Location, Robot, Situation
from pmk_net.planning.solve import plan

FUNCTIONS = ["pick", "place"]


def _seed10(pick_reach: bool) -> Situation:
    """The glass at PR1; the left arm places on PR1, ST and SV; the right arm takes the glass
    at PR1 and places on ST; only the right arm's grasp reach names the glass."""
    reach = {("left", "pr1", "home"), ("left", "st", "home"), ("left", "sv", "home"),
             ("right", "pr1", "home"), ("right", "st", "home")}
    picks = {("right", "pr1", "home"), ("left", "st", "home"), ("right", "st", "home")}
    return Situation(
        robots={"yumi": Robot(iri="yumi", place="home")},
        arms={"left": Arm(iri="left", robot="yumi"), "right": Arm(iri="right", robot="yumi")},
        locations={l: Location(iri=l, surface=s) for l, s in (("pr1", "main"), ("st", "small"), ("sv", "serving"))},
        at={"glass": "pr1"}, pickable=frozenset({"glass"}), approach={"glass": "lateral"},
        placeable=frozenset({("glass", "st"), ("glass", "sv")}), reach=frozenset(reach),
        pick_reach=frozenset(picks) if pick_reach else None)


def test_the_corrected_arm_does_not_pick_the_glass_and_the_other_hands_it_over() -> None:
    goal = Goal(artifact="glass", surface="serving")
    before = plan(_seed10(False), goal, FUNCTIONS).steps
    assert [(s.action, s.arm) for s in before] == [("pick", "left"), ("place", "left")]  # the bug
    steps = plan(_seed10(True), goal, FUNCTIONS).steps
    assert [(s.action, s.arm, s.location) for s in steps] == [
        ("pick", "right", "pr1"), ("place", "right", "st"), ("pick", "left", "st"), ("place", "left", "sv")]


arms = ("a", "b")
locs = ("l0", "l1", "l2", "l3")
triples = st.sets(st.tuples(st.sampled_from(arms), st.sampled_from(locs)), max_size=8)


@settings(max_examples=80, deadline=None)
@given(reach=triples, picks=triples, start=st.sampled_from(locs), goal_loc=st.sampled_from(locs[1:]))
def test_every_pick_of_a_plan_is_a_granted_pick(reach, picks, start, goal_loc) -> None:
    s = Situation(
        robots={"r": Robot(iri="r", place="home")}, arms={a: Arm(iri=a, robot="r") for a in arms},
        locations={l: Location(iri=l, surface=f"s-{l}") for l in locs},
        at={"o": start}, pickable=frozenset({"o"}), approach={"o": "top"},
        placeable=frozenset({("o", l) for l in locs}),
        reach=frozenset((a, l, "home") for a, l in reach), pick_reach=frozenset((a, l, "home") for a, l in picks))
    try:
        steps = plan(s, Goal(artifact="o", surface=f"s-{goal_loc}"), FUNCTIONS).steps
    except NoPlan:
        return
    where = start
    for step in steps:
        if step.action == "pick":
            assert step.location == where and (step.arm, where) in picks and (step.arm, where) in reach
        else:
            assert (step.arm, step.location) in reach
            where = step.location
    assert where == goal_loc or start == goal_loc
