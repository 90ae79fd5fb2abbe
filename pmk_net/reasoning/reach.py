"""Which arm reaches what (paper 5.8, Figure 11), from data in the ontology and the facts.

An arm reaches a point when, in its robot's base frame (the robot's pose facts), the point
lies in one of the arm's workspace regions (pmk:minX…maxY, and pmk:minZ/maxZ when given) and
its horizontal distance from the arm's mount point (pmk:mountX/Y, base frame, default the
base origin) is at most the arm's pmk:reach.

>>> from rdflib import Graph, Literal, URIRef
>>> from pmk_net.vocab import PMK
>>> g, arm, ws = Graph(), URIRef("urn:arm"), URIRef("urn:ws")
>>> for s, p, v in [(arm, PMK.reach, 0.5), (ws, PMK.minX, 0.1), (ws, PMK.maxX, 0.5),
...                 (ws, PMK.minY, -0.3), (ws, PMK.maxY, 0.3)]:
...     _ = g.add((s, p, Literal(v)))
>>> _ = g.add((arm, PMK.hasWorkspaceRegion, ws))
>>> ra = RobotArm(URIRef("urn:robot"), arm, "right", (1.0, 0.0, 0.0, 0.0))
>>> [reaches(Kb(g, Graph()), ra, p)[0] for p in ((1.3, 0.1, 0.0), (0.7, 0.0, 0.0))]
[rdflib.term.URIRef('urn:ws'), None]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rdflib import URIRef

from pmk_net.errors import MissingFact, UnknownIndividual
from pmk_net.reasoning.args import Arg
from pmk_net.reasoning.context import Answer
from pmk_net.reasoning.geometry import Tolerances
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.regions import occupants, placed_regions
from pmk_net.reasoning.scene import locate
from pmk_net.reasoning.spatial import rows_of
from pmk_net.vocab import PMK, local_id, short

__all__ = ["RobotArm", "robot_arms", "reaches", "SPEC_GRASP", "SPEC_PLACE", "run_grasping",
           "run_placement", "find_arm"]

SPEC_GRASP = {"artifact": Arg("individual", required=True), "robot": Arg("individual")}
SPEC_PLACE = {"arm": Arg("individual", required=True, must_exist=False),
              "robot": Arg("individual")}


@dataclass(frozen=True)
class RobotArm:
    robot: URIRef
    arm: URIRef
    side: str | None
    pose: tuple[float, float, float, float]      # x, y, z, yaw of the robot base


def _pose(kb: Kb, robot) -> tuple[float, float, float, float] | None:
    xyz = [kb.number(robot, p) for p in (PMK.positionX, PMK.positionY, PMK.positionZ)]
    if xyz[0] is None or xyz[1] is None:
        return None
    return xyz[0], xyz[1], xyz[2] or 0.0, kb.number(robot, PMK.yaw) or 0.0


def robot_arms(kb: Kb, robot=None, notes: list | None = None) -> list[RobotArm]:
    """Every arm of every robot with a pose in the facts (or of ``robot``)."""
    robots = [robot] if robot is not None else [
        r for r in kb.instances(PMK.Robot) if (r, None, None) in kb.facts]
    out = []
    for r in robots:
        pose = _pose(kb, r)
        if pose is None:
            if notes is not None:
                notes.append(f"left out robot {kb.name(r)}: no pmk:positionX/Y facts")
            continue
        for arm in kb.values(r, PMK.hasArm):
            out.append(RobotArm(r, arm, kb.text(arm, PMK.armSide), pose))
    return out


def _to_base(ra: RobotArm, point) -> tuple[float, float, float]:
    dx, dy, dz = point[0] - ra.pose[0], point[1] - ra.pose[1], point[2] - ra.pose[2]
    c, s = math.cos(ra.pose[3]), math.sin(ra.pose[3])
    return c * dx + s * dy, -s * dx + c * dy, dz


def _inside(kb: Kb, region, p) -> bool | None:
    lim = [kb.number(region, q) for q in (PMK.minX, PMK.maxX, PMK.minY, PMK.maxY)]
    if any(v is None for v in lim):
        return None
    zlo, zhi = kb.number(region, PMK.minZ), kb.number(region, PMK.maxZ)
    return (lim[0] <= p[0] <= lim[1] and lim[2] <= p[1] <= lim[3]
            and (zlo is None or p[2] >= zlo) and (zhi is None or p[2] <= zhi))


def reaches(kb: Kb, ra: RobotArm, point) -> tuple[URIRef | None, str]:
    """(the workspace region holding ``point``, or None; why) for one arm."""
    p = _to_base(ra, point)
    reach = kb.number(ra.arm, PMK.reach)
    if reach is None:
        return None, f"{kb.name(ra.arm)} has no pmk:reach"
    mx, my = kb.number(ra.arm, PMK.mountX) or 0.0, kb.number(ra.arm, PMK.mountY) or 0.0
    dist = math.hypot(p[0] - mx, p[1] - my)
    at = f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) in {kb.name(ra.robot)}'s base frame"
    if dist > reach:
        return None, f"{at} is {dist:.3f} m away, beyond the reach {reach:.3f} m"
    regions = kb.values(ra.arm, PMK.hasWorkspaceRegion)
    for region in regions:
        if _inside(kb, region, p):
            return region, (f"{at} lies in workspace region {kb.name(region)} and is "
                            f"{dist:.3f} m ≤ reach {reach:.3f} m away")
    names = ", ".join(kb.name(r) for r in regions) or "none"
    return None, f"{at} lies in none of its workspace regions ({names})"


def _grasp_point(kb: Kb, artifact, box) -> tuple[float, float, float]:
    heights = [kb.number(p, PMK.graspHeight) for p in kb.values(artifact, PMK.hasGraspPart)]
    heights = [h for h in heights if h is not None]
    z = box[2] + (min(heights) if heights else (box[5] - box[2]) / 2)
    return (box[0] + box[3]) / 2, (box[1] + box[4]) / 2, z


def run_grasping(ctx, kb: Kb, args: dict) -> Answer:
    art = args["artifact"]
    loc = locate(kb)
    box = loc.boxes[rows_of(loc, kb, art, "artifact")[0]]
    point = _grasp_point(kb, art, box)
    lines = [f"grasp point of {kb.name(art)}: ({point[0]:.3f}, {point[1]:.3f}, "
             f"{point[2]:.3f}) in the world frame"]
    answers = []
    for ra in robot_arms(kb, args["robot"], lines):
        region, why = reaches(kb, ra, point)
        lines.append(f"{kb.name(ra.robot)} {kb.name(ra.arm)}: " + ("reaches: " if region
                                                                 else "does not reach: ") + why)
        if region is not None:
            answers.append({"robot": str(ra.robot), "arm": str(ra.arm), "side": ra.side,
                            "workspace_region": str(region)})
    return Answer(answers, lines)


def find_arm(kb: Kb, arm: URIRef, robot=None) -> list[RobotArm]:
    """The robot arms ``arm`` names: its IRI, or a world id matching an arm's local name."""
    arms = robot_arms(kb, robot)
    hits = [ra for ra in arms if ra.arm == arm]
    raw = local_id(kb.world, str(arm)) if kb.world else str(arm)
    if not hits and raw != str(arm):
        hits = [ra for ra in arms if short(ra.arm) == raw]
    if not hits:
        known = ", ".join(sorted({kb.name(ra.arm) for ra in arms})) or "none"
        raise UnknownIndividual(str(arm), f"argument 'arm': not an arm of a located robot "
                                          f"(arms: {known})")
    return hits


def run_placement(ctx, kb: Kb, args: dict) -> Answer:
    hits = find_arm(kb, args["arm"], args["robot"])
    loc = locate(kb)
    regions, lines = placed_regions(kb, loc)
    tol, answers = Tolerances(), []
    for ra in hits:
        declared = {r for ws in kb.values(ra.arm, PMK.hasWorkspaceRegion)
                    for r in kb.values(ws, PMK.containsRegion)}
        if kb.number(ra.arm, PMK.reach) is None:
            raise MissingFact(kb.name(ra.arm), "pmk:reach")
        for pr in regions:
            ws, why = reaches(kb, ra, pr.centre)
            if ws is None and pr.region not in declared:
                continue
            why = why if ws is not None else "declared by pmk:containsRegion of its workspace"
            occ = occupants(pr, loc, tol)
            ans = pr.as_answer(kb, occ)
            ans.update(robot=str(ra.robot), arm=str(ra.arm))
            answers.append(ans)
            lines.append(f"{kb.name(ra.arm)} places at {kb.name(pr.region)} "
                         f"({pr.label or 'unlabelled'}) on {kb.name(pr.surface)}: {why}"
                         + ("; occupied by " + ", ".join(kb.name(o) for o in occ) if occ else ""))
    if not answers:
        lines.append("no placement region is within reach of " + kb.name(args["arm"]))
    return Answer(answers, lines)
