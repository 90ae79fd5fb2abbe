"""Action feasibility (paper 5.6, Pickup) and manipulation constraints (paper 5.7).

pick: some usable grasp part (its state requirement met) is no wider than the gripper's
aperture, and the mass is within the arm's payload. push: the artifact has a manipulation
region, and the force to slide it, μ·m·g, is within the arm's (else its gripper's) force.

>>> from rdflib import Graph, Literal, URIRef
>>> from pmk_net.vocab import PMK
>>> g, can = Graph(), URIRef("urn:can")
>>> for p, v in [(PMK.diameter, 0.055), (PMK.mass, 0.55)]:
...     _ = g.add((can, p, Literal(v)))
>>> grasp_parts(Kb(g, Graph()), can), body_width(Kb(g, Graph()), can)
([], 0.055)
"""

from __future__ import annotations

from rdflib import URIRef

from pmk_net.errors import MissingFact
from pmk_net.reasoning.args import Arg
from pmk_net.reasoning.context import Answer
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.reach import RobotArm, find_arm, robot_arms
from pmk_net.vocab import PMK, short

__all__ = ["SPEC", "SPEC_MC", "ACTIONS", "run", "run_constraints", "grasp_parts", "body_width",
           "G"]

ACTIONS = ("pick", "push")
G = 9.80665  # standard gravity, m/s²
SPEC = {"artifact": Arg("individual", required=True),
        "action": Arg("choice", choices=ACTIONS),
        "robot": Arg("individual"), "arm": Arg("individual", must_exist=False)}
SPEC_MC = {"artifact": Arg("individual", required=True)}


def _need(kb: Kb, x, prop: URIRef, what: str) -> float:
    v = kb.number(x, prop)
    if v is None:
        raise MissingFact(kb.name(x), f"{what} (pmk:{short(prop)}, "
                                      f"on it or its classes)")
    return v


def body_width(kb: Kb, art) -> float | None:
    sizes = [kb.number(art, p) for p in (PMK.width, PMK.depth)]
    sizes = [s for s in sizes if s is not None] or [kb.number(art, PMK.diameter)]
    return None if sizes[0] is None else min(sizes)


def grasp_parts(kb: Kb, art) -> list[dict]:
    """Each grasp part: width to close on, height, approaches, required states."""
    out = []
    for part in kb.values(art, PMK.hasGraspPart):
        out.append({"part": str(part), "width": kb.number(part, PMK.graspWidth),
                    "height": kb.number(part, PMK.graspHeight),
                    "approach": sorted(str(a) for a in kb.values(part, PMK.approach)),
                    "requires_state": sorted(str(s) for s in kb.values(part, PMK.requiresState))})
    return out


def _usable_parts(kb: Kb, art, state, reasons: list) -> list[dict]:
    parts = grasp_parts(kb, art)
    if not parts:
        width = body_width(kb, art)
        if width is None:
            raise MissingFact(kb.name(art), "grasp part or size (pmk:hasGraspPart, pmk:width/"
                                            "depth or pmk:diameter)")
        reasons.append(f"no grasp part: the fingers must close on the body, {width:.3f} m wide")
        return [{"part": None, "width": width, "height": None, "approach": [],
                 "requires_state": []}]
    usable = []
    for p in parts:
        if p["requires_state"] and (state is None or str(state) not in p["requires_state"]):
            reasons.append(f"grasp part {kb.name(p['part'])} needs state "
                           + " or ".join(kb.name(s) for s in p["requires_state"])
                           + f"; {kb.name(art)} is {kb.name(state) if state else 'of unknown state'}")
            continue
        if p["width"] is None:
            p["width"] = body_width(kb, art)
        if p["width"] is None:
            raise MissingFact(kb.name(p["part"]), "pmk:graspWidth (and its artifact has no "
                                                  "pmk:width/depth or pmk:diameter)")
        usable.append(p)
    return usable


def _pick(kb: Kb, art, ra: RobotArm, mass: float) -> tuple[bool, list[str], list[str]]:
    arm = kb.name(ra.arm)
    reasons: list[str] = []
    gripper = kb.value(ra.arm, PMK.hasGripper)
    aperture = kb.number(gripper, PMK.maxAperture) if gripper is not None else None
    payload = kb.number(ra.arm, PMK.payload)
    if aperture is None or payload is None:
        return False, [f"{arm}: no gripper aperture or payload known"], []
    parts = _usable_parts(kb, art, kb.value(art, PMK.hasState), reasons)
    fits = [p for p in parts if p["width"] is not None and p["width"] <= aperture]
    for p in parts:
        name = kb.name(p["part"]) if p["part"] else "body"
        ok = p in fits
        reasons.append(f"{name} width {p['width']:.3f} m {'≤' if ok else '>'} "
                       f"{arm} gripper aperture {aperture:.3f} m")
    heavy = mass > payload
    reasons.append(f"mass {mass:.3f} kg {'>' if heavy else '≤'} {arm} payload {payload:.3f} kg")
    approaches = sorted({a for p in fits for a in p["approach"]})
    return bool(fits) and not heavy, [f"{arm}: {r}" for r in reasons], approaches


def _push(kb: Kb, art, ra: RobotArm, mass: float) -> tuple[bool, list[str], list[str]]:
    arm = kb.name(ra.arm)
    regions = kb.values(art, PMK.hasManipulationRegion)
    mu = _need(kb, art, PMK.frictionCoefficient, "friction coefficient")
    force = kb.number(ra.arm, PMK.maxForce)
    gripper = kb.value(ra.arm, PMK.hasGripper)
    if force is None and gripper is not None:
        force = kb.number(gripper, PMK.maxForce)
    reasons = [("manipulation region " + ", ".join(kb.name(r) for r in regions)) if regions
               else f"{kb.name(art)} has no manipulation region (pmk:hasManipulationRegion)"]
    need = mu * mass * G
    if force is None:
        reasons.append(f"{arm} has no pmk:maxForce")
        return False, [f"{arm}: {r}" for r in reasons], []
    strong = need <= force
    reasons.append(f"push force μ·m·g = {mu:.3f}·{mass:.3f}·{G:.2f} = {need:.2f} N "
                   f"{'≤' if strong else '>'} {arm} force {force:.2f} N")
    return bool(regions) and strong, [f"{arm}: {r}" for r in reasons], []


def run(ctx, kb: Kb, args: dict) -> Answer:
    art = args["artifact"]
    mass = _need(kb, art, PMK.mass, "mass")
    notes: list[str] = []
    arms = robot_arms(kb, args["robot"], notes)
    if args["arm"] is not None:
        arms = find_arm(kb, args["arm"], args["robot"])
    answers, lines = [], list(notes)
    for action in [args["action"]] if args["action"] else list(ACTIONS):
        check = _pick if action == "pick" else _push
        ok_arms, reasons, approaches = [], [], set()
        for ra in arms:
            ok, why, appr = check(kb, art, ra, mass)
            reasons.extend(why)
            if ok:
                ok_arms.append(ra)
                approaches.update(appr)
        if not arms:
            reasons.append("no robot arm is known in this world")
        ans = {"action": action, "feasible": bool(ok_arms), "reasons": reasons,
               "arms": [str(ra.arm) for ra in ok_arms],
               "robots": sorted({str(ra.robot) for ra in ok_arms})}
        if action == "pick":
            ans["approaches"] = sorted(approaches)
        answers.append(ans)
        lines.append(f"{action} {kb.name(art)}: " + ("feasible with " + ", ".join(
            kb.name(ra.arm) for ra in ok_arms) if ok_arms else "infeasible") + "; "
            + "; ".join(reasons))
    return Answer(answers, lines)


def _sourced(kb: Kb, art, prop: URIRef, lines: list, label: str):
    found = kb.value_from(art, prop)
    if found is None:
        lines.append(f"{label}: unknown (no pmk:{short(prop)})")
        return None
    v, holder = found
    lines.append(f"{label} {kb.name(v)} from {kb.name(holder)}")
    return v


def run_constraints(ctx, kb: Kb, args: dict) -> Answer:
    art, lines = args["artifact"], []

    def num(prop, label):
        v = _sourced(kb, art, prop, lines, label)
        return None if v is None else kb.number(art, prop)

    material = _sourced(kb, art, PMK.hasMaterial, lines, "material")
    state = _sourced(kb, art, PMK.hasState, lines, "state")
    ans = {"material": None if material is None else str(material),
           "state": None if state is None else str(state),
           "mass": num(PMK.mass, "mass"), "friction": num(PMK.frictionCoefficient, "friction"),
           "damping": num(PMK.dampingCoefficient, "damping"),
           "restitution": num(PMK.restitutionCoefficient, "restitution"),
           "size": [kb.number(art, p) for p in (PMK.width, PMK.depth, PMK.height)],
           "diameter": kb.number(art, PMK.diameter),
           "grasp_parts": grasp_parts(kb, art),
           "manipulation_regions": [
               {"region": str(r), "height": kb.number(r, PMK.regionHeight)}
               for r in kb.values(art, PMK.hasManipulationRegion)]}
    for p in ans["grasp_parts"]:
        lines.append(f"grasp part {kb.name(p['part'])}: width {p['width']}, height "
                     f"{p['height']}, approach {', '.join(p['approach']) or 'unspecified'}")
    for r in ans["manipulation_regions"]:
        lines.append(f"manipulation region {kb.name(r['region'])} at height {r['height']}")
    if not ans["grasp_parts"]:
        lines.append("no grasp part")
    if not ans["manipulation_regions"]:
        lines.append("no manipulation region")
    return Answer([ans], lines)
