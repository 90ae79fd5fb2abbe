"""The planner's initial situation, built from PMK's answers in the order of the paper (§5.9).

1. perception: which sensors and algorithms to run;
2. spatial: the situation (wineglass inside box, can on smallTable, …);
3. robot-reachability-grasping: which arm reaches the target (and each obstacle);
4. placement-region: where the target can be placed, and what occupies those regions;
5. feasible: what can be done with each obstacle (pick or push);
6. manipulation-constraints: how (grasp parts and their approach, push region, friction);
7. robot-reachability-placement: where each arm can place.

Nothing here names an object or class of a scene: the target, the goal surface and the robot
come from the task knowledge and the agent; everything else is an answer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

from pmk_net.errors import MissingFact
from pmk_net.planning.inquiry import Inquiry
from pmk_net.planning.model import APPROACHES, Arm, Location, Robot, Situation
from pmk_net.planning.turn import ContainerTurn, wanted_turn

__all__ = ["Survey", "survey", "base_place", "station", "spot", "interior"]


def base_place(robot: str) -> str:
    """The place a robot stands at before it moves (a fixed robot never leaves it)."""
    return f"{robot}-base"


def station(surface: str) -> str:
    """The place in front of a surface from which a mobile robot's arm reaches it."""
    return f"{surface}-station"


def spot(artifact: str) -> str:
    """The location an artifact stands at when it stands in no placement region."""
    return f"{artifact}-spot"


def interior(container: str) -> str:
    """The location inside a container (the container itself is an artifact)."""
    return f"{container}-inside"


@dataclass
class Survey:
    """What the questions found, kept for the report and for execution (push parameters…)."""

    spatial: list[dict] = field(default_factory=list)
    obstacles: list[str] = field(default_factory=list)
    feasible: dict[str, dict[str, bool]] = field(default_factory=dict)
    constraints: dict[str, dict] = field(default_factory=dict)
    regions_of: dict[str, str] = field(default_factory=dict)  # region -> surface
    occupied: dict[str, list[str]] = field(default_factory=dict)
    approaches: dict[str, list[str]] = field(default_factory=dict)
    grasp_arms: dict[str, list[str]] = field(default_factory=dict)
    holding: dict[str, str] = field(default_factory=dict)           # arm -> what its gripper holds
    centres: dict[str, list[float]] = field(default_factory=dict)   # region -> world centre
    halves: dict[str, float] = field(default_factory=dict)          # region -> half its side
    neighbours: dict[str, list[str]] = field(default_factory=dict)  # artifact -> others on its surface
    # artifact -> arm -> region -> where that arm sets that artifact down (its own hold: a cup
    # held by its rim goes down at another height, and PMK's corrections are by hold)
    points: dict[str, dict[str, dict[str, list]]] = field(default_factory=dict)
    turn: ContainerTurn | None = None   # how the target's container would have to turn for an arm to take it
    target: str = ""                    # the task's target, whose carry a push keeps clear of

    def note_region(self, ans: dict) -> None:
        region = ans["region"]
        if ans.get("surface"):
            self.regions_of[region] = ans["surface"]
        if ans.get("centre"):
            self.centres[region] = [float(v) for v in ans["centre"]]
        if ans.get("size"):
            self.halves[region] = min(float(v) for v in ans["size"]) / 2


def _arms(inq: Inquiry, robot: str) -> dict[str, Arm]:
    rows = inq.sparql(
        "SELECT ?arm ?side WHERE { { <%s> pmk:hasArm ?arm } UNION "
        "{ <%s> a ?c . ?c pmk:hasArm ?arm } OPTIONAL { ?arm pmk:armSide ?side } }" % (robot, robot))
    return {r["arm"]: Arm(iri=r["arm"], robot=robot, side=str(r.get("side") or ""))
            for r in rows if "arm" in r}


def _holding(inq: Inquiry, arms: dict[str, Arm]) -> dict[str, str]:
    rows = inq.sparql("SELECT ?arm ?o WHERE { ?arm pmk:hasGripper ?g . ?g pmk:holds ?o }")
    return {r["arm"]: r["o"] for r in rows if r.get("arm") in arms and r.get("o")}


def _surfaces(inq: Inquiry, regions: Iterable[str]) -> dict[str, str]:
    rows = inq.sparql(
        "SELECT ?s ?r WHERE { { ?s pmk:hasPlacementRegion ?r } UNION "
        "{ ?s a ?c . ?c pmk:hasPlacementRegion ?r . FILTER NOT EXISTS { ?c a ?meta } } }")
    wanted, out = set(regions), {}
    for row in rows:
        if row.get("r") in wanted:
            out.setdefault(row["r"], row["s"])
    missing = wanted - set(out)
    if missing:
        raise MissingFact(sorted(missing)[0], "surface (no pmk:hasPlacementRegion points to it)")
    return out


def _approach(constraints: dict, feasible: list[str]) -> str | None:
    """The grasp PMK found feasible, else that of the first grasp part the planner knows."""
    for a in feasible:
        if a in APPROACHES:
            return a
    for part in constraints.get("grasp_parts") or []:
        ap = part.get("approach") if isinstance(part, dict) else None
        for a in ([ap] if isinstance(ap, str) else list(ap or [])):
            if a in APPROACHES:
                return a
    return None


def _container_of(artifact: str, spatial: list[dict]) -> str | None:
    return next((r["object"] for r in spatial
                 if r.get("subject") == artifact and r.get("relation") == "inside"), None)


def _support_of(artifact: str, spatial: list[dict]) -> str | None:
    return next((r["object"] for r in spatial
                 if r.get("subject") == artifact and r.get("relation") == "on"), None)


def _regions(inq: Inquiry, sv: Survey, artifact: str, tagged: bool = True) -> list[str]:
    """The regions PMK admits ``artifact`` to, those tagged for its class first.

    ``tagged=True`` keeps only the tagged ones when there are any (a drink goes where drinks
    go); ``tagged=False`` prefers the untagged ones (an obstacle moved out of the way should
    not take a region tagged for something else).
    """
    found: dict[bool, list[str]] = {True: [], False: []}
    for ans in inq("placement-region", artifact=artifact):
        region = ans["region"]
        found[bool(ans.get("tagged_for"))].append(region)
        # the union over answers: PMK leaves the asked artifact out of its own regions
        known = sv.occupied.setdefault(region, [])
        known += [o for o in ans.get("occupied_by") or [] if o not in known]
        sv.note_region(ans)
    return found[tagged] or found[not tagged]


def _locate(o: str, sv: Survey, locations: dict[str, Location], at: dict[str, str]) -> str:
    """Where ``o`` stands for the planner: its region, its container, or a spot of its own."""
    for region, who in sv.occupied.items():
        if o in who:
            at[o] = region
            return region
    box = _container_of(o, sv.spatial)
    if box:
        locations.setdefault(interior(box), Location(iri=interior(box), surface=box, container=True))
        at[o] = interior(box)
        return interior(box)
    under = _support_of(o, sv.spatial)
    if under is None:
        raise MissingFact(o, "spatial relation to a surface or container (is it perceived?)")
    locations[spot(o)] = Location(iri=spot(o), surface=under, label="where it stands")
    at[o] = spot(o)
    return spot(o)


def _ask_obstacle(inq: Inquiry, sv: Survey, o: str, robot: str) -> None:
    inq.step = f"3. which arm reaches {o}"
    sv.grasp_arms[o] = [x["arm"] for x in inq("robot-reachability-grasping", artifact=o,
                                              robot=robot)]
    inq.step = f"5. what can be done with {o}"
    found = inq("feasible", artifact=o, robot=robot)
    sv.feasible[o] = {a["action"]: bool(a["feasible"]) for a in found}
    sv.approaches[o] = [ap for a in found if a["action"] == "pick" for ap in a.get("approaches", [])]
    inq.step = f"6. how to manipulate {o}"
    sv.constraints[o] = (inq("manipulation-constraints", artifact=o) or [{}])[0]


def survey(inq: Inquiry, *, robot: str, target: str, mobile: bool = False,
           customer: str | None = None, place: str | None = None) -> tuple[Situation, Survey]:
    """Ask the paper's questions about ``target`` and build the planner's situation."""
    sv = Survey(target=target)
    inq.step = "1. which sensors and algorithms to run"
    inq("perception")
    inq.step = "2. the spatial situation"
    sv.spatial = inq("spatial")
    arms = _arms(inq, robot)
    sv.holding = _holding(inq, arms)
    grasp_arms: set[str] = set()
    if not mobile:  # a mobile robot reaches what it drives to
        inq.step = f"3. which arm reaches {target}"
        grasp_arms = {a["arm"] for a in inq("robot-reachability-grasping", artifact=target,
                                            robot=robot) if a.get("arm") in arms}
        said = inq.transcript[-1]
        sv.turn = wanted_turn(target, said.answers, said.explanation)
    inq.step = f"4. where {target} can be placed"
    target_regions = _regions(inq, sv, target)
    # what an arm of this robot holds, other than the target, must be put somewhere too
    sv.obstacles = sorted({o for r in target_regions for o in sv.occupied.get(r, []) if o != target}
                          | {o for o in sv.holding.values() if o != target})
    for o in sv.obstacles:
        _ask_obstacle(inq, sv, o, robot)
        under = _support_of(o, sv.spatial)
        sv.neighbours[o] = sorted({r["subject"] for r in sv.spatial if r.get("relation") == "on"
                                   and r.get("object") == under and r["subject"] not in (o, target)})
    inq.step = f"6. how to grasp {target}"
    sv.constraints[target] = (inq("manipulation-constraints", artifact=target) or [{}])[0]
    found = inq("feasible", artifact=target, action="pick", robot=robot)
    sv.feasible[target] = {a["action"]: bool(a["feasible"]) for a in found}
    sv.approaches[target] = [ap for a in found for ap in a.get("approaches", [])]
    place_reach: dict[str, dict[str, list[str]]] = {}
    if not mobile:
        # each artifact a plan may set down, with its own hold: the target, and what it moves
        # out of the way by pick and place (generated serve-wine seed 25: the cup, held by its
        # rim, was planned onto MainTable_PR1 by the left arm four times, by the glass's reach,
        # after execution had refused every point of it for the cup's hold)
        for o in [target, *[o for o in sv.obstacles if sv.feasible[o].get("pick")]]:
            inq.step = "7. where each arm can place" + ("" if o == target else f" {o}")
            for a in sorted(arms):
                found = inq("robot-reachability-placement", arm=a, robot=robot, artifact=o)
                place_reach.setdefault(o, {})[a] = [x["region"] for x in found]
                sv.points.setdefault(o, {})[a] = {x["region"]: [list(p) for p in x.get("points") or []]
                                                  for x in found}
                for x in found:
                    sv.note_region(x)
    return _assemble(inq, sv, robot=robot, target=target, arms=arms, grasp_arms=grasp_arms,
                     target_regions=target_regions, place_reach=place_reach,
                     mobile=mobile, customer=customer, place=place), sv


def _assemble(inq: Inquiry, sv: Survey, *, robot: str, target: str, arms: dict[str, Arm],
              grasp_arms: set[str], target_regions: list[str], place_reach: dict[str, dict[str, list[str]]],
              mobile: bool, customer: str | None, place: str | None = None) -> Situation:
    obstacle_regions = {o: _regions(inq, sv, o, tagged=False) for o in sv.obstacles
                        if sv.feasible[o].get("pick") and sv.feasible[o].get("place", True)}
    all_regions = set(target_regions) | {r for by_arm in place_reach.values() for rs in by_arm.values() for r in rs}
    all_regions |= {r for rs in obstacle_regions.values() for r in rs}
    missing = all_regions - set(sv.regions_of)
    surfaces = {**(_surfaces(inq, missing) if missing else {}), **sv.regions_of}
    locations = {r: Location(iri=r, surface=surfaces[r]) for r in all_regions}
    at: dict[str, str] = {}
    held = set(sv.holding.values())
    for o in [target, *sv.obstacles]:
        if o not in held:
            _locate(o, sv, locations, at)
    for region, who in sv.occupied.items():
        for o in who:
            if o not in held and region in locations:
                at.setdefault(o, region)
    home = place or base_place(robot)
    reach = _reach(at, arms, grasp_arms, target, sv, place_reach, home, mobile, locations)
    pick_reach = reach if mobile else _pick_reach(reach, at, grasp_arms, target, sv)
    pickable = {o for o in [target, *sv.obstacles] if sv.feasible[o].get("pick")}
    # pushing is for what cannot be picked: a pick-and-place keeps the obstacle under control
    pushable = {o for o in sv.obstacles if sv.feasible[o].get("push") and o not in pickable}
    approach = {o: a for o in pickable
                if (a := _approach(sv.constraints.get(o, {}), sv.approaches.get(o, [])))}
    placeable = {(target, r) for r in target_regions}
    placeable |= {(o, r) for o, rs in obstacle_regions.items() for r in rs}
    # a mobile arm sets down what it holds wherever it reaches; a fixed one, by PMK's answer
    # for that artifact (the others it holds, unasked, by the target's)
    sets_down = None if mobile else frozenset(
        (a, o, r) for o in {target, *sv.obstacles, *sv.holding.values()}
        for a, rs in place_reach.get(o, place_reach.get(target, {})).items() for r in rs)
    return Situation(
        robots={robot: Robot(iri=robot, place=home, mobile=mobile)}, arms=arms,
        locations=locations, at=at, holding=dict(sv.holding), pickable=frozenset(pickable), pushable=frozenset(pushable),
        approach=approach, placeable=frozenset(placeable), reach=frozenset(reach),
        pick_reach=frozenset(pick_reach), place_reach=sets_down,
        customer_places=frozenset({customer} if customer else set()), places=frozenset({home}))


def _pick_reach(reach: set[tuple[str, str, str]], at: dict[str, str], grasp_arms: set[str], target: str,
                sv: Survey) -> set[tuple[str, str, str]]:
    """``reach`` less the picks PMK's grasp reach does not grant: where the target or an
    obstacle stands now, only the arms it names for that object take it from there (a region
    the arm places on may hold an object the arm was found not to reach: seed 10 serve-wine
    planned the corrected left arm's pick three times, by its place reach of the region)."""
    takers: dict[str, set[str]] = {}
    if target in at:
        takers.setdefault(at[target], set()).update(grasp_arms)
    for o in sv.obstacles:
        if o in at and o in sv.grasp_arms:
            takers.setdefault(at[o], set()).update(sv.grasp_arms[o])
    return {(a, loc, p) for a, loc, p in reach if loc not in takers or a in takers[loc]}


def _reach(at: dict[str, str], arms: dict[str, Arm], grasp_arms: set[str], target: str,
           sv: Survey, place_reach: dict[str, dict[str, list[str]]], home: str, mobile: bool,
           locations: dict[str, Location]) -> set[tuple[str, str, str]]:
    if mobile:
        # a mobile arm reaches a surface's locations from the station in front of it
        return {(a, loc, station(l.surface)) for a in arms for loc, l in locations.items()}
    reach = {(a, at[target], home) for a in grasp_arms if target in at}
    reach |= {(a, at[o], home) for o in sv.obstacles for a in sv.grasp_arms.get(o, ())
              if a in arms and o in at}
    reach |= {(a, r, home) for by_arm in place_reach.values() for a, rs in by_arm.items() for r in rs}
    return reach
