"""The planner on small geometric worlds built in this file.

PMK is stood in for by ``GeoPmk``, which answers the protocol's predicates from coordinates
computed here (an in-memory stand-in for a unit test of one algorithm); every plan is then
replayed by ``replay``, which checks each step against the same geometry independently of the
planner's PDDL.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pmk_net.errors import BadArguments, NoPlan
from pmk_net.planning import Goal, plan
from pmk_net.planning.inquiry import Inquiry
from pmk_net.planning.situation import interior, survey

W = "https://w3id.org/pmk-net/world/t/"
FUNCTIONS = ["push", "pick", "place"]


@dataclass
class Thing:
    cls: str
    xy: tuple[float, float]
    grasp_width: float = 0.01
    mass: float = 0.1
    approach: str = "lateral"
    container: bool = False


@dataclass
class Region:
    surface: str
    xy: tuple[float, float]
    half: float = 0.06
    for_class: tuple[str, ...] = ()


@dataclass
class World:
    things: dict[str, Thing]
    regions: dict[str, Region]
    inside: dict[str, str] = field(default_factory=dict)   # thing -> container
    arms: dict[str, tuple[float, float]] = field(default_factory=lambda: {
        W + "right": (-0.70, 0.08), W + "left": (-0.08, 0.70)})  # y range each arm reaches
    aperture: float = 0.05
    payload: float = 0.5
    push_force: float = 5.0
    # (arm, thing, region): that arm reaches the region but cannot set that thing down there
    # with its hold (as execution corrects PMK: a cup held by its rim, not a glass by its stem)
    refused: set[tuple[str, str, str]] = field(default_factory=set)

    def region_of(self, name: str) -> str | None:
        x, y = self.things[name].xy
        return next((r for r, g in self.regions.items()
                     if abs(g.xy[0] - x) <= g.half and abs(g.xy[1] - y) <= g.half), None)

    def reaches(self, arm: str, xy: tuple[float, float]) -> bool:
        lo, hi = self.arms[arm]
        return lo <= xy[1] <= hi


class GeoPmk:
    """Answers PMK predicates from the world's geometry."""

    def __init__(self, world: World) -> None:
        self.w = world

    def __call__(self, predicate: str, args: dict) -> dict:
        return {"answers": getattr(self, predicate.replace("-", "_"))(**args), "explanation": []}

    def perception(self) -> list[dict]:
        return [{"sensor": W + "fixedCamera", "algorithm": "aruco", "observes": [], "range": [0.1, 1.5]}]

    def spatial(self) -> list[dict]:
        out = [{"subject": t, "relation": "inside", "object": c} for t, c in self.w.inside.items()]
        for t in self.w.things:
            r = self.w.region_of(t)
            if r and t not in self.w.inside:
                out.append({"subject": t, "relation": "on", "object": self.w.regions[r].surface})
        return out

    def sparql(self, query: str) -> list[dict]:
        if "hasArm" in query:
            return [{"arm": a, "side": [a.rsplit("/", 1)[-1]]} for a in self.w.arms]
        return [{"s": g.surface, "r": r} for r, g in self.w.regions.items()]

    def robot_reachability_grasping(self, artifact: str, robot: str) -> list[dict]:
        return [{"robot": W + "yumi", "arm": a} for a in self.w.arms
                if self.w.reaches(a, self.w.things[artifact].xy)]

    def robot_reachability_placement(self, arm: str, robot: str, artifact: str | None = None) -> list[dict]:
        return [{"region": r} for r, g in self.w.regions.items()
                if self.w.reaches(arm, g.xy) and (arm, artifact, r) not in self.w.refused]

    def placement_region(self, artifact: str) -> list[dict]:
        cls = self.w.things[artifact].cls
        return [{"region": r, "tagged_for": list(g.for_class),
                 "occupied_by": [t for t in self.w.things if self.w.region_of(t) == r]}
                for r, g in self.w.regions.items() if not g.for_class or cls in g.for_class]

    def feasible(self, artifact: str, robot: str, action: str | None = None) -> list[dict]:
        t = self.w.things[artifact]
        pick = t.grasp_width <= self.w.aperture and t.mass <= self.w.payload
        out = [{"action": "pick", "feasible": pick, "reasons": [],
                "approaches": [t.approach] if pick else []},
               {"action": "push", "feasible": t.mass * 9.81 * 0.5 <= self.w.push_force, "reasons": []}]
        return [a for a in out if action in (None, a["action"])]

    def manipulation_constraints(self, artifact: str) -> list[dict]:
        t = self.w.things[artifact]
        return [{"mass": t.mass, "grasp_parts": [{"approach": t.approach}]}]


def replay(world: World, steps, target: str) -> str:
    """Carry out the steps on the geometry; return the surface the target ends on."""
    where = {t: world.region_of(t) or (interior(world.inside[t]) if t in world.inside else None)
             for t in world.things}
    held: dict[str, str] = {}

    def xy(loc: str) -> tuple[float, float]:
        if loc in world.regions:
            return world.regions[loc].xy
        return next(world.things[c].xy for c in world.things if interior(c) == loc)

    for st in steps:
        if st.action in ("pick", "push"):
            assert where[st.artifact] == st.location and st.arm not in held
            assert world.reaches(st.arm, xy(st.location)), f"{st.arm} cannot reach {st.location}"
            t = world.things[st.artifact]
            if st.action == "pick":
                assert t.grasp_width <= world.aperture and t.mass <= world.payload
                held[st.arm] = st.artifact
            else:
                assert t.mass * 9.81 * 0.5 <= world.push_force
            where[st.artifact] = None
        elif st.action == "place":
            assert held.pop(st.arm) == st.artifact
            assert st.location in world.regions and world.reaches(st.arm, xy(st.location))
            assert (st.arm, st.artifact, st.location) not in world.refused, \
                f"{st.arm} cannot set {st.artifact} down at {st.location}"
            assert all(v != st.location for v in where.values()), f"{st.location} is occupied"
            where[st.artifact] = st.location
    loc = where[target]
    return world.regions[loc].surface if loc in world.regions else ""


def lab(obstacle: Thing, target: Thing, tagged_for: tuple[str, ...]) -> World:
    """A mainTable with a box on the right, a smallTable in the middle and a servingTable left."""
    return World(
        things={W + "box": Thing("Box", (0.40, -0.30), container=True), W + "drink": target,
                W + "obstacle": obstacle},
        regions={W + "st-pr": Region(W + "smallTable", (0.45, -0.02), half=0.04,
                                     for_class=tagged_for),
                 # untagged, reached by both arms: a drink still goes where drinks are tagged
                 W + "st-free": Region(W + "smallTable", (0.45, 0.06), half=0.04),
                 W + "sv-pr": Region(W + "servingTable", (0.35, 0.50), for_class=tagged_for),
                 W + "mt-pr1": Region(W + "mainTable", (0.55, -0.35))},
        inside={W + "drink": W + "box"})


def wineglass() -> Thing:
    return Thing("WineGlass", (0.40, -0.30), grasp_width=0.01, mass=0.15)


def solve(world: World, target: str = W + "drink", surface: str = W + "servingTable"):
    sit, sv = survey(Inquiry(GeoPmk(world)), robot=W + "yumi", target=target)
    return plan(sit, Goal(artifact=target, surface=surface), FUNCTIONS), sv


def test_case1_the_can_in_the_way_is_pushed() -> None:
    can = Thing("Can", (0.45, -0.02), grasp_width=0.055, mass=0.55)
    world = lab(can, wineglass(), ("WineGlass",))
    p, sv = solve(world)
    assert sv.obstacles == [W + "obstacle"]
    actions = [(s.action, s.artifact) for s in p.steps]
    assert actions[0] == ("push", W + "obstacle")
    assert ("pick", W + "drink") in actions and not any(a == "pick" and o == W + "obstacle"
                                                       for a, o in actions)
    # the hand-over: one arm places at the smallTable's tagged region, the other picks there
    drops = [s for s in p.steps if s.artifact == W + "drink"]
    assert [s.action for s in drops] == ["pick", "place", "pick", "place"]
    assert drops[1].location == drops[2].location == W + "st-pr"
    assert drops[1].arm != drops[2].arm and drops[0].approach == drops[2].approach == "lateral"
    assert replay(world, p.steps, W + "drink") == W + "servingTable"


def test_case2_the_glass_in_the_way_is_picked_and_placed_elsewhere() -> None:
    glass = Thing("WineGlass", (0.45, -0.02), grasp_width=0.01, mass=0.15)
    cup = Thing("Cup", (0.40, -0.30), grasp_width=0.08, mass=0.3, approach="top")
    cup.grasp_width = 0.04  # the rim part the fingers close on
    world = lab(glass, cup, ("WineGlass", "Cup"))
    p, _ = solve(world)
    moved = [s for s in p.steps if s.artifact == W + "obstacle"]
    assert [s.action for s in moved] == ["pick", "place"]
    assert moved[1].location != W + "st-pr"
    assert all(s.approach == "top" for s in p.steps if s.artifact == W + "drink" and s.approach)
    assert replay(world, p.steps, W + "drink") == W + "servingTable"


@settings(max_examples=60, deadline=None)
@given(st.sets(st.tuples(st.sampled_from([W + "right", W + "left"]),
                         st.sampled_from([W + "obstacle", W + "drink"]),
                         st.sampled_from([W + "st-free", W + "mt-pr1", W + "st-pr", W + "sv-pr"]))))
def test_each_artifact_is_set_down_only_where_that_arm_places_it(refused) -> None:
    """PMK answers where an arm places *each* artifact, with its own hold (generated serve-wine
    seed 25: the cup, held by its rim, planned onto a region four times by the glass's reach
    after execution had refused every point of it for the cup)."""
    glass = Thing("WineGlass", (0.45, -0.02), grasp_width=0.01, mass=0.15)
    cup = Thing("Cup", (0.40, -0.30), grasp_width=0.04, mass=0.3, approach="top")
    world = lab(glass, cup, ("WineGlass", "Cup"))
    free, _ = solve(world)  # with nothing refused: a witness that a plan exists
    world.refused = set(refused)
    try:
        p, _ = solve(world)
    except NoPlan:
        # the witness still works unless one of its own places was refused
        assert any((s.arm, s.artifact, s.location) in world.refused for s in free.steps if s.action == "place"), \
            f"no plan, though {[s.pddl for s in free.steps]} sets nothing down where it is refused"
        return
    assert replay(world, p.steps, W + "drink") == W + "servingTable"


def test_a_third_scene_with_another_obstacle_elsewhere() -> None:
    # the drink stands on the mainTable's right (no box), a light bottle blocks the smallTable
    bottle = Thing("Bottle", (0.46, -0.01), grasp_width=0.03, mass=0.3)
    drink = Thing("Glass", (0.55, -0.35), grasp_width=0.02, mass=0.2)
    world = lab(bottle, drink, ("Glass",))
    world.inside.clear()
    world.regions[W + "mt-pr2"] = Region(W + "mainTable", (0.30, -0.50))
    p, sv = solve(world)
    assert sv.obstacles == [W + "obstacle"]
    assert [s.action for s in p.steps if s.artifact == W + "obstacle"] == ["pick", "place"]
    assert replay(world, p.steps, W + "drink") == W + "servingTable"
    assert p.steps[-1].action == "place" and p.steps[-1].location == W + "sv-pr"


def test_no_solution_is_a_clear_error() -> None:
    # an anvil: too heavy to pick, too heavy to push
    anvil = Thing("Anvil", (0.45, -0.02), grasp_width=0.2, mass=20.0)
    world = lab(anvil, wineglass(), ("WineGlass",))
    with pytest.raises(NoPlan, match="no plan reaches .*drink on .*servingTable"):
        solve(world)


def test_unreachable_goal_surface_is_explained() -> None:
    can = Thing("Can", (0.45, -0.02), grasp_width=0.055, mass=0.55)
    world = lab(can, wineglass(), ("WineGlass",))
    world.arms = {W + "right": (-0.70, 0.08)}  # a one-armed robot cannot reach the servingTable
    with pytest.raises(NoPlan, match="no arm reaches a placement region on .*servingTable"):
        solve(world)


def test_functions_come_from_knowledge() -> None:
    can = Thing("Can", (0.45, -0.02), grasp_width=0.055, mass=0.55)
    world = lab(can, wineglass(), ("WineGlass",))
    sit, _ = survey(Inquiry(GeoPmk(world)), robot=W + "yumi", target=W + "drink")
    goal = Goal(artifact=W + "drink", surface=W + "servingTable")
    with pytest.raises(NoPlan):  # without push the can stays in the way
        plan(sit, goal, ["pick", "place"])
    with pytest.raises(BadArguments, match="atomic function 'teleport' has no action schema"):
        plan(sit, goal, ["teleport"])


def test_questions_follow_the_papers_order() -> None:
    can = Thing("Can", (0.45, -0.02), grasp_width=0.055, mass=0.55)
    inq = Inquiry(GeoPmk(lab(can, wineglass(), ("WineGlass",))))
    survey(inq, robot=W + "yumi", target=W + "drink")
    asked = [e.predicate for e in inq.transcript if e.predicate != "sparql"]
    firsts = sorted(set(asked), key=asked.index)
    assert firsts == ["perception", "spatial", "robot-reachability-grasping", "placement-region",
                      "feasible", "manipulation-constraints", "robot-reachability-placement"]


def test_a_mobile_robot_drives_picks_and_serves() -> None:
    world = lab(Thing("Can", (0.9, 0.9)), Thing("WineGlass", (0.35, 0.50)), ())
    world.inside.clear()
    tiago, customer = W + "tiago", W + "customer"
    world.arms = {W + "tiago-arm": (-9.0, 9.0)}
    sit, _ = survey(Inquiry(GeoPmk(world)), robot=tiago, target=W + "drink", mobile=True,
                    customer=customer)
    p = plan(sit, Goal(artifact=W + "drink", served=True), ["navigate", "pick", "serve"])
    assert [s.action for s in p.steps] == ["navigate", "pick", "navigate", "serve"]
    assert p.steps[0].target == p.steps[1].place  # it picks where it drove to
    assert p.steps[1].location == world.region_of(W + "drink")
    assert p.steps[2].target == customer == p.steps[3].place
