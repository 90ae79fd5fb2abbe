"""Which arm reaches what (paper 5.8, Figure 11), from data in the ontology and the facts.

"Reaches" means that a grasp or place pose exists for that arm. An arm with a reachability map
(``pmk:reachabilityMap``: sampled IK of the robot's URDF with the world's own grasp recipe,
``reachmap.py``) reaches a point, in its robot's base frame (the robot's pose facts), when the
map says a pose of that kind (``lateral`` or ``top`` grasp, ``place``) exists there, unless
execution found otherwise: a ``pmk:UnreachedPose`` of that arm and kind near the point (an
agent asserts one when the world finds no pose where PMK said there was one) overrules the map.
An arm without a map reaches a point that lies in one of its workspace regions (pmk:minX…maxY,
and pmk:minZ/maxZ when given) within its pmk:reach of the arm's mount point (pmk:mountX/Y).

>>> from rdflib import Graph, Literal, URIRef
>>> from pmk_net.vocab import PMK
>>> g, arm, ws = Graph(), URIRef("urn:arm"), URIRef("urn:ws")
>>> for s, p, v in [(arm, PMK.reach, 0.5), (ws, PMK.minX, 0.1), (ws, PMK.maxX, 0.5),
...                 (ws, PMK.minY, -0.3), (ws, PMK.maxY, 0.3)]:
...     _ = g.add((s, p, Literal(v)))
>>> _ = g.add((arm, PMK.hasWorkspaceRegion, ws))
>>> ra = RobotArm(URIRef("urn:robot"), arm, "right", (1.0, 0.0, 0.0, 0.0))
>>> [reaches(Kb(g, Graph()), ra, p)[:2] for p in ((1.3, 0.1, 0.0), (0.7, 0.0, 0.0))]
[(True, rdflib.term.URIRef('urn:ws')), (False, None)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rdflib import URIRef

from pmk_net.errors import MissingFact, UnknownIndividual
from pmk_net.reasoning.args import Arg
from pmk_net.reasoning.context import Answer
from pmk_net.reasoning.geometry import Tolerances
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.reachmap import load_map
from pmk_net.reasoning.regions import occupants, placed_regions
from pmk_net.reasoning.scene import locate
from pmk_net.reasoning.spatial import rows_of
from pmk_net.reasoning.walls import box_frame, turn_about
from pmk_net.vocab import PMK, local_id, short

__all__ = ["RobotArm", "robot_arms", "reaches", "SPEC_GRASP", "SPEC_PLACE", "run_grasping",
           "run_placement", "find_arm", "grasp_points", "unreached", "place_way", "place_points",
           "PLACE_HEIGHT", "NEAR", "SPREAD", "container_of", "clear_of_walls", "container_move", "HAND"]

#: the tool's height above a surface when it sets a drink down there (a stem grasped 0.08
#: above the glass's foot, released 6 mm up: planning.execute.place_action)
PLACE_HEIGHT = 0.086
#: how near (m, horizontally; twice that vertically) a point must be to a recorded
#: pmk:UnreachedPose to share its verdict
NEAR = 0.02

#: where in a region a place may go, as fractions of the region's half sides: its centre first,
#: then half-way and most of the way out (the held object's footprint stays over the region)
SPREAD = (0.0, 0.5, 0.8)

#: a two-finger hand's length from its tool point back to its wrist (m), and its half-width with
#: the world's collision margin: what must stay out of a container's walls on a lateral grasp
#: (the YuMi: its wrist 0.125 m behind the tool point; the world checks the arm's centre line
#: against the walls grown by 1 cm, and 5 mm more here for the line's own sampling)
HAND = (0.125, 0.015)
#: the world's lateral approach (sim/grasping): tilts below level (rad), the steep one's tool
#: point this much lower, the pre-grasp this far back along the approach; headings from the
#: shoulder turned either way (rad) and the agent's retries around the line from the base (deg)
PITCHES, STEEP_DROP, PRE = (0.0, 0.35, 1.0), 0.04, 0.08
TURNS, RETRIES = (0.0, 0.5, -0.5), (0, 30, -30, 60, -60)

SPEC_GRASP = {"artifact": Arg("individual", required=True), "robot": Arg("individual")}
SPEC_PLACE = {"arm": Arg("individual", required=True, must_exist=False),
              "robot": Arg("individual"), "artifact": Arg("individual")}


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


def unreached(kb: Kb, arm, kind: str, point) -> URIRef | None:
    """A recorded pmk:UnreachedPose of ``arm`` for ``kind`` within :data:`NEAR` of ``point``."""
    for node in kb.facts.subjects(PMK.unreachedBy, arm):
        if kb.text(node, PMK.reachKind) not in (kind, None):
            continue
        p = [kb.number(node, q) for q in (PMK.pointX, PMK.pointY, PMK.pointZ)]
        if None in p:
            continue
        if math.hypot(p[0] - point[0], p[1] - point[1]) <= NEAR and abs(p[2] - point[2]) <= 2 * NEAR:
            return node
    return None


def _workspace(kb: Kb, ra: RobotArm, p) -> URIRef | None:
    return next((r for r in kb.values(ra.arm, PMK.hasWorkspaceRegion) if _inside(kb, r, p)), None)


def reaches(kb: Kb, ra: RobotArm, point, kind: str = "lateral") -> tuple[bool, URIRef | None, str]:
    """(whether ``ra`` has a ``kind`` pose at ``point``, the workspace region holding it or None,
    why) for one arm."""
    p = _to_base(ra, point)
    at = f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) in {kb.name(ra.robot)}'s base frame"
    ws = _workspace(kb, ra, p)
    found = unreached(kb, ra.arm, kind, point)
    if found is not None:
        return False, ws, (f"{at}: execution found no {kind} pose there "
                           f"(pmk:UnreachedPose {kb.name(found)}, which overrules the map)")
    name = kb.text(ra.arm, PMK.reachabilityMap)
    if name is not None:
        share = load_map(name, ra.side or "right", kind).value(p)
        if share is None:
            return False, ws, f"{at} lies outside its reachability map ({name})"
        ok = share >= 0.5
        return ok, ws, (f"{at}: {'a' if ok else 'no'} {kind} pose in its sampled-IK map ({name}: "
                        f"{share:.0%} of the cell's corners)")
    reach = kb.number(ra.arm, PMK.reach)
    if reach is None:
        return False, None, f"{kb.name(ra.arm)} has no pmk:reach and no pmk:reachabilityMap"
    mx, my = kb.number(ra.arm, PMK.mountX) or 0.0, kb.number(ra.arm, PMK.mountY) or 0.0
    dist = math.hypot(p[0] - mx, p[1] - my)
    if dist > reach:
        return False, None, f"{at} is {dist:.3f} m away, beyond the reach {reach:.3f} m"
    if ws is not None:
        return True, ws, (f"{at} lies in workspace region {kb.name(ws)} and is "
                          f"{dist:.3f} m ≤ reach {reach:.3f} m away")
    names = ", ".join(kb.name(r) for r in kb.values(ra.arm, PMK.hasWorkspaceRegion)) or "none"
    return False, None, f"{at} lies in none of its workspace regions ({names})"


def grasp_points(kb: Kb, artifact, box) -> list[tuple[str, list[tuple[float, float, float]]]]:
    """Where the tool goes to take ``artifact`` (its box [x0, y0, z0, x1, y1, z1]), by approach:
    a lateral grasp at the grasp part's height on the axis; a top grasp on the rim, a little
    below its top (planning.execute.grasp_action), at eight points around it (the world takes
    the first its arm reaches clear of a handle); no grasp part: lateral, half-way up."""
    cx, cy, bottom, height = (box[0] + box[3]) / 2, (box[1] + box[4]) / 2, box[2], box[5] - box[2]
    out: list[tuple[str, list]] = []
    for part in kb.values(artifact, PMK.hasGraspPart):
        h = kb.number(part, PMK.graspHeight)
        if h is None:
            continue
        for approach in sorted({str(a) for a in kb.values(part, PMK.approach)} or {"lateral"}):
            if approach == "top":
                wall = kb.number(part, PMK.graspWidth) or 0.0
                r = max(0.0, min(box[3] - box[0], box[4] - box[1]) / 2 - wall / 2)
                z = bottom + h - min(0.02, h / 2)
                out.append(("top", [(cx + r * math.cos(a), cy + r * math.sin(a), z)
                                    for a in (k * math.pi / 4 for k in range(8))]))
            else:
                out.append(("lateral", [(cx, cy, bottom + h)]))
    return out or [("lateral", [(cx, cy, bottom + height / 2)])]


def container_of(kb: Kb, loc, artifact) -> tuple[URIRef, np.ndarray, float, float] | None:
    """The open container ``artifact`` stands in (pmk:shape "openBox"): its IRI, perceived box
    (the axis-aligned bound), wall thickness and yaw (pmk:yaw, 0 when none); None when it stands
    in none."""
    i = loc.index().get(artifact)
    if i is None:
        return None
    a = loc.boxes[i]
    cx, cy = (a[0] + a[3]) / 2, (a[1] + a[4]) / 2
    for iri, j in loc.index().items():
        b = loc.boxes[j]
        if iri == artifact or kb.text(iri, PMK.shape) != "openBox":
            continue
        if b[0] < cx < b[3] and b[1] < cy < b[4] and b[2] - 0.02 <= a[2] < b[5]:
            return iri, b, kb.number(iri, PMK.wallThickness) or 0.01, kb.number(iri, PMK.yaw) or 0.0
    return None


def _hits_walls(q, box: np.ndarray, wall: float, r: float) -> bool:
    """Whether a point of the hand, ``r`` around it, is in the walls of the open ``box``."""
    if q[2] >= box[5] + r or not (box[0] - r < q[0] < box[3] + r and box[1] - r < q[1] < box[4] + r):
        return False
    inside = (box[0] + wall + r < q[0] < box[3] - wall - r and box[1] + wall + r < q[1] < box[4] - wall - r)
    return not inside


def clear_of_walls(ra: RobotArm, kb: Kb, point, box: np.ndarray, wall: float,
                   yaw: float = 0.0) -> tuple[float, float] | None:
    """A lateral approach to ``point`` (heading, tilt in rad) whose hand (:data:`HAND`), at the
    pre-grasp and at the grasp, stays out of the walls of the open ``box``; None when no heading
    of the world's (and of the agent's retries) keeps it clear. The arm alone (its map) may
    reach the point: this is the container's share of "reaches". A box turned ``yaw`` is
    checked in its own frame (:func:`box_frame`), the heading given back in the world's.

    >>> import numpy as np
    >>> ra = RobotArm(URIRef("urn:r"), URIRef("urn:a"), "left", (0.0, 0.0, 0.765, math.pi / 2))
    >>> box = np.array([-0.45, 0.24, 0.765, -0.15, 0.54, 0.915])
    >>> from rdflib import Graph
    >>> kb = Kb(Graph(), Graph())
    >>> clear_of_walls(ra, kb, (-0.30, 0.39, 0.855), box, 0.01) is not None   # the box's centre
    True
    >>> clear_of_walls(ra, kb, (-0.195, 0.285, 0.855), box, 0.01)             # its inner corner
    """
    if abs(yaw) > 1e-6:
        local, t = box_frame(box, yaw)
        if abs(t) > 1e-6:
            cx, cy = (local[0] + local[3]) / 2, (local[1] + local[4]) / 2
            turn = turn_about(cx, cy, -t)
            rx, ry = turn(ra.pose[0], ra.pose[1])
            moved = RobotArm(ra.robot, ra.arm, ra.side, (rx, ry, ra.pose[2], ra.pose[3] - t))
            found = clear_of_walls(moved, kb, (*turn(point[0], point[1]), point[2]), local, wall)
            return None if found is None else (found[0] + t, found[1])
        box = local
    length, r = HAND
    mx, my = kb.number(ra.arm, PMK.mountX) or 0.0, kb.number(ra.arm, PMK.mountY) or 0.0
    c, s_ = math.cos(ra.pose[3]), math.sin(ra.pose[3])
    sx, sy = ra.pose[0] + c * mx - s_ * my, ra.pose[1] + s_ * mx + c * my
    from_shoulder = math.atan2(point[1] - sy, point[0] - sx)
    ahead = math.atan2(point[1] - ra.pose[1], point[0] - ra.pose[0])
    headings = [from_shoulder + t for t in TURNS] + [ahead + math.radians(t) for t in RETRIES]
    for pitch in PITCHES:
        for h in headings:
            d = (math.cos(h) * math.cos(pitch), math.sin(h) * math.cos(pitch), -math.sin(pitch))
            tcp = (point[0], point[1], point[2] - (STEEP_DROP if pitch > 0.7 else 0.0))
            if not any(_hits_walls([tcp[k] - d[k] * (back + length * f / 8) for k in range(3)], box, wall, r)
                       for back in (0.0, PRE) for f in range(9)):
                return h, pitch
    return None


def container_move(kb: Kb, arms: list[RobotArm], point, box: np.ndarray, wall: float,
                   steps=(0.05, 0.10, 0.15), yaw: float = 0.0) -> tuple[str, RobotArm] | None:
    """How the open ``box``, the drink at ``point`` in it, would have to move for an arm of
    ``arms`` to take the drink by a lateral grasp clear of the walls (the map, then
    :func:`clear_of_walls`): a slide of up to 15 cm in eight directions, the shortest first, or
    a turn about its centre by a quarter or a half (a square box keeps its footprint; the drink
    goes to another corner). None when neither does. Whether the box's new place is free, and
    whether the drink stays standing, is not asked here."""
    cx, cy = (box[0] + box[3]) / 2, (box[1] + box[4]) / 2
    moves = [(f"slid by ({d * math.cos(k * math.pi / 4):+.2f}, {d * math.sin(k * math.pi / 4):+.2f}) m",
              (point[0] + d * math.cos(k * math.pi / 4), point[1] + d * math.sin(k * math.pi / 4), point[2]),
              box + d * np.array([math.cos(k * math.pi / 4), math.sin(k * math.pi / 4), 0.0] * 2))
             for d in steps for k in range(8)]
    if abs((box[3] - box[0]) - (box[4] - box[1])) < 0.01:
        for t in (math.pi / 2, -math.pi / 2, math.pi):
            c, s_ = math.cos(t), math.sin(t)
            rx, ry = point[0] - cx, point[1] - cy
            moves.append((f"turned {math.degrees(t):+.0f} deg about its centre",
                          (cx + c * rx - s_ * ry, cy + s_ * rx + c * ry, point[2]), box))
    for how, p, moved in moves:
        for ra in sorted(arms, key=lambda a: str(a.arm)):   # the same arm named in every process
            if reaches(kb, ra, p, "lateral")[0] and clear_of_walls(ra, kb, p, moved, wall, yaw) is not None:
                return how, ra
    return None


def _fmt(p) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})"


def run_grasping(ctx, kb: Kb, args: dict) -> Answer:
    art = args["artifact"]
    loc = locate(kb)
    box = loc.boxes[rows_of(loc, kb, art, "artifact")[0]]
    ways = grasp_points(kb, art, box)
    inside = container_of(kb, loc, art)
    lines = [f"{kind} grasp of {kb.name(art)} at " + (_fmt(pts[0]) if len(pts) == 1 else
             f"{len(pts)} rim points around ({(box[0] + box[3]) / 2:.3f}, {(box[1] + box[4]) / 2:.3f}, "
             f"{pts[0][2]:.3f})") + " in the world frame" for kind, pts in ways]
    answers = []
    for ra in robot_arms(kb, args["robot"], lines):
        took, region, why = [], None, ""
        for kind, pts in ways:
            for pt in pts:
                ok, ws, why = reaches(kb, ra, pt, kind)
                region = region or ws
                if ok and kind == "lateral" and inside is not None:
                    way = clear_of_walls(ra, kb, pt, inside[1], inside[2], inside[3])
                    ok = way is not None
                    why += (f"; the hand clears {kb.name(inside[0])}'s walls heading {math.degrees(way[0]):.0f} deg, "
                            f"tilted {math.degrees(way[1]):.0f} deg down" if ok else
                            f"; but no approach keeps the hand clear of {kb.name(inside[0])}'s walls")
                if ok:
                    took.append(kind)
                    break
        lines.append(f"{kb.name(ra.robot)} {kb.name(ra.arm)}: "
                     + (f"reaches ({', '.join(took)}): " if took else "does not reach: ") + why)
        if took:
            answers.append({"robot": str(ra.robot), "arm": str(ra.arm), "side": ra.side,
                            "workspace_region": None if region is None else str(region),
                            "approaches": took})
    if not answers and inside is not None and ways[0][0] == "lateral":
        move = container_move(kb, robot_arms(kb, args["robot"]), ways[0][1][0], inside[1], inside[2], yaw=inside[3])
        lines.append(f"no arm takes {kb.name(art)} clear of {kb.name(inside[0])}'s walls; " + (
            f"with {kb.name(inside[0])} {move[0]} the {kb.name(move[1].arm)} would"
            + (" (planning.turn.TurnFirst: a turn before the plan)" if "turned" in move[0] else "") if move else "no slide of it up to 15 cm nor turn of it would help"))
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


def place_way(kb: Kb, artifact) -> tuple[str, float]:
    """How ``artifact`` is held when it is set down, and the tool's height then above the
    surface: by its first grasp part (a top grasp: the tool down on the rim, 2 cm below its top;
    lateral: at the part's height), released 6 mm up (planning.execute.place_action); no
    artifact or no grasp part: a lateral hold at :data:`PLACE_HEIGHT`."""
    for part in kb.values(artifact, PMK.hasGraspPart) if artifact is not None else []:
        h = kb.number(part, PMK.graspHeight)
        if h is None:
            continue
        if "top" in {str(a) for a in kb.values(part, PMK.approach)}:
            return "top", h - min(0.02, h / 2) + 0.006
        return "place", h + 0.006
    return "place", PLACE_HEIGHT


def place_points(pr, ra: RobotArm, radius: float, others) -> list[tuple[float, float, float]]:
    """Points of the region ``pr`` (world frame, on its surface) where an object of footprint
    ``radius`` may be set down clear of the boxes ``others`` (what stands near it and will stay:
    not its occupants, which a plan moves first): the centre, then points further out
    (:data:`SPREAD`), the nearer the centre first, then the nearer the arm's robot.

    >>> import numpy as np
    >>> from pmk_net.reasoning.regions import PlacedRegion
    >>> pr = PlacedRegion(URIRef("urn:r"), URIRef("urn:t"), "R", (), (0.0, 0.5, 0.7),
    ...                   np.array([-0.05, 0.45, 0.7, 0.05, 0.55, 0.7]))
    >>> ra = RobotArm(URIRef("urn:robot"), URIRef("urn:arm"), "right", (0.0, 0.0, 0.0, 0.0))
    >>> pts = place_points(pr, ra, 0.03, [np.array([0.04, 0.40, 0.7, 0.2, 0.6, 0.8])])
    >>> [tuple(round(v, 3) for v in p[:2]) for p in pts[:3]]
    [(0.0, 0.5), (0.0, 0.475), (-0.025, 0.5)]
    >>> any(p[0] > 0.0 for p in pts)     # the box at x >= 0.04 leaves no room on that side
    False
    """
    cx, cy, top = pr.centre
    hx, hy = float(pr.box[3] - pr.box[0]) / 2, float(pr.box[4] - pr.box[1]) / 2
    offs = sorted({(fx * sx, fy * sy) for fx in SPREAD for fy in SPREAD for sx in (1, -1) for sy in (1, -1)})
    pts = [(float(cx + ox * hx), float(cy + oy * hy), float(top)) for ox, oy in offs]

    def clear(p) -> bool:
        return all(math.hypot(max(b[0] - p[0], 0.0, p[0] - b[3]), max(b[1] - p[1], 0.0, p[1] - b[4])) > radius
                   for b in others)
    return sorted((p for p in pts if clear(p)),
                  key=lambda p: (round(math.hypot(p[0] - cx, p[1] - cy), 3), math.hypot(p[0] - ra.pose[0], p[1] - ra.pose[1])))


def _stays(kb: Kb, loc, pr, occ, artifact) -> list:
    """The boxes of what stands on ``pr``'s surface and is neither its occupants nor ``artifact``."""
    idx = loc.index()
    return [loc.boxes[i] for iri, i in idx.items()
            if iri not in occ and iri != artifact and iri != pr.surface
            and abs(float(loc.boxes[i][2]) - pr.centre[2]) <= 0.02]


def run_placement(ctx, kb: Kb, args: dict) -> Answer:
    hits = find_arm(kb, args["arm"], args["robot"])
    loc = locate(kb)
    regions, lines = placed_regions(kb, loc)
    tol, answers = Tolerances(), []
    kind, height = place_way(kb, args.get("artifact"))
    radius = 0.0
    if args.get("artifact") is not None:
        lines.append(f"{kb.name(args['artifact'])} set down held by a {'top' if kind == 'top' else 'lateral'} "
                     f"grasp: the tool {height:.3f} m above the surface")
        i = loc.index().get(args["artifact"])
        if i is not None:
            b = loc.boxes[i]
            radius = max(float(b[3] - b[0]), float(b[4] - b[1])) / 2
    for ra in hits:
        mapped = kb.text(ra.arm, PMK.reachabilityMap) is not None
        declared = set() if mapped else {r for ws in kb.values(ra.arm, PMK.hasWorkspaceRegion)
                                         for r in kb.values(ws, PMK.containsRegion)}
        if not mapped and kb.number(ra.arm, PMK.reach) is None:
            raise MissingFact(kb.name(ra.arm), "pmk:reach (or pmk:reachabilityMap)")
        for pr in regions:
            occ = occupants(pr, loc, tol)
            # a mapped arm reaches the region where it reaches a point of it clear of what stays
            # there (the centre may be out of reach with the hold, or refused by execution)
            pts = place_points(pr, ra, radius, _stays(kb, loc, pr, occ, args.get("artifact"))) if mapped else [pr.centre]
            good, why = [], ""
            for p in pts:
                ok, _, said = reaches(kb, ra, (p[0], p[1], p[2] + (height if mapped else 0.0)), kind)
                if ok:
                    good.append(p)
                why = why or said
            if not good and pr.region not in declared:
                continue
            if not good:
                why, good = "declared by pmk:containsRegion of its workspace", [pr.centre]
            elif good[0] != pts[0]:
                why = (f"not at {_fmt(pts[0])} ({why}), but {len(good)} of {len(pts)} points of it clear of what "
                       f"stays there, first ({good[0][0]:.3f}, {good[0][1]:.3f})")
            ans = pr.as_answer(kb, occ)
            ans.update(robot=str(ra.robot), arm=str(ra.arm), points=[[round(v, 4) for v in p] for p in good])
            answers.append(ans)
            lines.append(f"{kb.name(ra.arm)} places at {kb.name(pr.region)} "
                         f"({pr.label or 'unlabelled'}) on {kb.name(pr.surface)}: {why}"
                         + ("; occupied by " + ", ".join(kb.name(o) for o in occ) if occ else ""))
    if not answers:
        lines.append("no placement region is within reach of " + kb.name(args["arm"]))
    return Answer(answers, lines)
