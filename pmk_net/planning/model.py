"""What the planner plans over: a situation told by PMK, a goal, and the steps of a plan.

Everything here is plain data built from PMK answers (see :mod:`pmk_net.planning.situation`);
nothing names a particular scene. IRIs stay IRIs; PDDL names are made in
:mod:`pmk_net.planning.pddl`.

>>> s = Situation(robots={"r": Robot(iri="r", place="home")},
...               arms={"a": Arm(iri="a", robot="r", side="right")},
...               locations={"l1": Location(iri="l1", surface="t")},
...               at={"o": "l1"}, pickable=frozenset({"o"}), approach={"o": "top"},
...               reach=frozenset({("a", "l1", "home")}))
>>> s.occupant("l1")
'o'
>>> s.free("l1")
False
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pmk_net.errors import BadArguments

__all__ = ["Robot", "Arm", "Location", "Situation", "Goal", "Step", "Plan", "APPROACHES"]

APPROACHES = ("lateral", "top")


@dataclass(frozen=True, kw_only=True)
class Robot:
    """A robot: where it stands (a place) and whether it can drive to another."""

    iri: str
    place: str
    mobile: bool = False


@dataclass(frozen=True, kw_only=True)
class Arm:
    iri: str
    robot: str
    side: str = ""


@dataclass(frozen=True, kw_only=True)
class Location:
    """Where an artifact can stand: a placement region of a surface, or a container.

    ``surface`` is the artifact the location belongs to (the smallTable of a region, the box
    itself for a container); ``label`` is for people (``PR1``).
    """

    iri: str
    surface: str
    label: str = ""
    container: bool = False


@dataclass(frozen=True, kw_only=True)
class Situation:
    """The initial state: every fact is what PMK answered, not what a scene file says.

    ``reach`` holds ``(arm, location, place)``: the arm reaches the location while its robot
    stands at the place. ``pick_reach`` (default: ``reach``) holds the triples a pick may use:
    where an object stands now, only the arms PMK's grasp reach names for it — an arm that
    reaches a region to place there need not reach the object standing in it (its grasp
    reach may have been corrected). ``place_reach`` (default: every artifact wherever ``reach``
    goes) holds ``(arm, artifact, location)``: the arm sets that artifact down there with its
    own hold. ``placeable`` holds ``(artifact, location)`` pairs.
    """

    robots: dict[str, Robot]
    arms: dict[str, Arm]
    locations: dict[str, Location]
    at: dict[str, str] = field(default_factory=dict)
    holding: dict[str, str] = field(default_factory=dict)
    pickable: frozenset[str] = frozenset()
    pushable: frozenset[str] = frozenset()
    approach: dict[str, str] = field(default_factory=dict)
    placeable: frozenset[tuple[str, str]] = frozenset()
    reach: frozenset[tuple[str, str, str]] = frozenset()
    pick_reach: frozenset[tuple[str, str, str]] | None = None
    place_reach: frozenset[tuple[str, str, str]] | None = None
    customer_places: frozenset[str] = frozenset()
    places: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        for o, loc in self.at.items():
            if loc not in self.locations:
                raise BadArguments(f"{o} stands at {loc}, which is not a known location")
        for arm in self.holding:
            if arm not in self.arms:
                raise BadArguments(f"{arm} holds something but is not a known arm")
        for o, a in self.approach.items():
            if a not in APPROACHES:
                raise BadArguments(f"approach of {o} is {a!r} (expected one of {APPROACHES})")
        for arm in self.arms.values():
            if arm.robot not in self.robots:
                raise BadArguments(f"arm {arm.iri} belongs to unknown robot {arm.robot}")

    def occupant(self, location: str) -> str | None:
        return next((o for o, loc in self.at.items() if loc == location), None)

    def free(self, location: str) -> bool:
        return self.occupant(location) is None

    def all_places(self) -> frozenset[str]:
        return (self.places | self.customer_places
                | {r.place for r in self.robots.values()}
                | {p for (_, _, p) in self.reach})

    def artifacts(self) -> frozenset[str]:
        return (frozenset(self.at) | frozenset(self.holding.values()) | self.pickable
                | self.pushable | {o for (o, _) in self.placeable})


@dataclass(frozen=True, kw_only=True)
class Goal:
    """What a sub-task must achieve: ``artifact`` on ``surface``, or ``artifact`` served."""

    artifact: str
    surface: str | None = None
    served: bool = False

    def __post_init__(self) -> None:
        if (self.surface is None) == (not self.served):
            raise BadArguments("a goal is either 'on a surface' or 'served', exactly one")

    def describe(self) -> str:
        return (f"{self.artifact} served at the customer" if self.served
                else f"{self.artifact} on {self.surface}")


@dataclass(frozen=True, kw_only=True)
class Step:
    """One grounded action of a plan, with the IRIs of its arguments.

    ``action`` is one of push, pick, place, navigate, serve; ``approach`` is the grasp
    (lateral/top) of a pick.
    """

    action: str
    robot: str
    arm: str | None = None
    artifact: str | None = None
    location: str | None = None
    surface: str | None = None
    place: str | None = None
    target: str | None = None
    approach: str | None = None
    pddl: str = ""


@dataclass(frozen=True, kw_only=True)
class Plan:
    goal: Goal
    steps: tuple[Step, ...]
    domain: str
    problem: str
    seconds: float = 0.0
    expanded: int = 0

    def __len__(self) -> int:
        return len(self.steps)
