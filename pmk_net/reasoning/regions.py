"""Placement regions: where an artifact may be placed, and what occupies each region now.

The paper's OccupiedPlacementRegion :- ∃hasregionID(obj, ID) ∧ ∃hasspatialRelation(obj, on):
an artifact occupies a region when it stands on the region's surface (its bottom meets the
surface's top) and its footprint overlaps the region's rectangle.

>>> import numpy as np
>>> pr = PlacedRegion(URIRef("urn:pr1"), URIRef("urn:table"), "PR1", (), (0.0, 0.0, 0.7),
...                   np.array([-0.1, -0.1, 0.7, 0.1, 0.1, 0.7]))
>>> loc = Located([URIRef("urn:cup"), URIRef("urn:far")],
...               np.array([[0.0, 0.0, 0.7, 0.08, 0.08, 0.8], [0.5, 0.5, 0.7, 0.6, 0.6, 0.8]]))
>>> occupants(pr, loc, Tolerances())
[rdflib.term.URIRef('urn:cup')]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rdflib import URIRef

from pmk_net.errors import MissingFact
from pmk_net.reasoning.args import Arg
from pmk_net.reasoning.context import Answer
from pmk_net.reasoning.geometry import Tolerances, boxes_from_pose
from pmk_net.reasoning.kb import Kb, to_float
from pmk_net.reasoning.scene import Located, locate
from pmk_net.vocab import PMK

__all__ = ["PlacedRegion", "placed_regions", "occupants", "SPEC_ARTIFACT", "SPEC_REGION",
           "run_placement", "run_occupied"]

_T = Tolerances()
SPEC_ARTIFACT = {"artifact": Arg("individual", required=True),
                 "tol_contact": Arg("number", default=_T.contact),
                 "tol_overlap": Arg("number", default=_T.overlap)}
SPEC_REGION = {"region": Arg("individual"),
               "tol_contact": Arg("number", default=_T.contact),
               "tol_overlap": Arg("number", default=_T.overlap)}


@dataclass(frozen=True)
class PlacedRegion:
    """A placement region on one surface, in the world frame."""

    region: URIRef
    surface: URIRef
    label: str | None
    for_classes: tuple
    centre: tuple[float, float, float]
    box: np.ndarray              # [min_x, min_y, top, max_x, max_y, top]

    def as_answer(self, kb: Kb, occupied_by: list[URIRef]) -> dict:
        return {"region": str(self.region), "surface": str(self.surface), "label": self.label,
                "centre": [round(c, 6) for c in self.centre],
                "size": [round(float(self.box[3] - self.box[0]), 6),
                         round(float(self.box[4] - self.box[1]), 6)],
                "tagged_for": [str(c) for c in self.for_classes],
                "occupied_by": [str(o) for o in occupied_by], "free": not occupied_by}


def _surface_pose(kb: Kb, surface, box: np.ndarray) -> tuple[float, float, float]:
    x, y = (kb.number(surface, p) for p in (PMK.positionX, PMK.positionY))
    if x is None or y is None:  # only an asserted AABB: use its centre
        x, y = (box[0] + box[3]) / 2, (box[1] + box[4]) / 2
    return x, y, kb.number(surface, PMK.yaw) or 0.0


def _region_on(kb: Kb, surface, region, sbox: np.ndarray) -> PlacedRegion:
    sx, sy, yaw = _surface_pose(kb, surface, sbox)
    ox = kb.number(region, PMK.offsetX) or 0.0
    oy = kb.number(region, PMK.offsetY) or 0.0
    w, d = kb.number(region, PMK.width), kb.number(region, PMK.depth)
    if w is None or d is None:
        raise MissingFact(kb.name(region), "pmk:width and pmk:depth (the region's size)")
    c, s = np.cos(yaw), np.sin(yaw)
    cx, cy, top = sx + c * ox - s * oy, sy + s * ox + c * oy, float(sbox[5])
    box = boxes_from_pose([[cx, cy, top]], [yaw], [[w, d, 0.0]], [False])[0]
    label = kb.text(region, PMK.regionLabel)
    return PlacedRegion(region, surface, label, tuple(kb.values(region, PMK.forClass)),
                        (float(cx), float(cy), top), box)


def placed_regions(kb: Kb, loc: Located) -> tuple[list[PlacedRegion], list[str]]:
    """Every (surface, placement region) of the located surfaces; notes on those left out."""
    out, notes = [], []
    for i, surface in enumerate(loc.iris):
        for region in kb.values(surface, PMK.hasPlacementRegion):
            try:
                out.append(_region_on(kb, surface, region, loc.boxes[i]))
            except MissingFact as err:
                notes.append(f"left out region {kb.name(region)}: {err}")
    return out, notes


def occupants(pr: PlacedRegion, loc: Located, tol: Tolerances, skip=()) -> list[URIRef]:
    """Artifacts standing on the region's surface with their footprint over the region."""
    b = loc.boxes
    if not len(b):
        return []
    standing = np.abs(b[:, 2] - pr.box[2]) <= tol.contact
    over_x = (b[:, 0] < pr.box[3] - tol.overlap) & (pr.box[0] < b[:, 3] - tol.overlap)
    over_y = (b[:, 1] < pr.box[4] - tol.overlap) & (pr.box[1] < b[:, 4] - tol.overlap)
    hit = np.nonzero(standing & over_x & over_y)[0]
    return [loc.iris[i] for i in hit.tolist() if loc.iris[i] != pr.surface
            and loc.iris[i] not in skip]


def _describe(kb: Kb, pr: PlacedRegion, occ: list) -> str:
    where = (f"{kb.name(pr.region)} ({pr.label or 'unlabelled'}) on {kb.name(pr.surface)} at "
             f"({pr.centre[0]:.3f}, {pr.centre[1]:.3f}, {pr.centre[2]:.3f})")
    if occ:
        return where + ": occupied by " + ", ".join(kb.name(o) for o in occ) + \
            " (on its surface, footprint over the region)"
    return where + ": free"


def _forbidden_surface(kb: Kb, artifact, surface) -> URIRef | None:
    for holder in kb.lineage(artifact):
        for g in kb.graphs:
            for cls in g.objects(holder, PMK.notPlaceableOn):
                if surface == cls or kb.is_a(surface, cls):
                    return cls
    return None


def run_placement(ctx, kb: Kb, args: dict) -> Answer:
    art = args["artifact"]
    tol = Tolerances(contact=args["tol_contact"], overlap=args["tol_overlap"])
    loc = locate(kb)
    regions, lines = placed_regions(kb, loc)
    tagged, untagged = [], []
    for pr in regions:
        if pr.surface == art:
            continue
        bad = _forbidden_surface(kb, art, pr.surface)
        if bad is not None:
            lines.append(f"not {kb.name(pr.region)}: {kb.name(art)} is not placeable on "
                         f"{kb.name(bad)} (pmk:notPlaceableOn)")
            continue
        if pr.for_classes and not any(kb.is_a(art, c) for c in pr.for_classes):
            continue
        occ = occupants(pr, loc, tol, skip=(art,))
        (tagged if pr.for_classes else untagged).append(pr.as_answer(kb, occ))
        lines.append(("tagged for " + ", ".join(kb.name(c) for c in pr.for_classes) + ": "
                      if pr.for_classes else "untagged: ") + _describe(kb, pr, occ))
    if not tagged and not untagged:
        lines.append(f"no placement region admits {kb.name(art)}")
    return Answer(tagged + untagged, lines)


def run_occupied(ctx, kb: Kb, args: dict) -> Answer:
    tol = Tolerances(contact=args["tol_contact"], overlap=args["tol_overlap"])
    loc = locate(kb)
    regions, lines = placed_regions(kb, loc)
    want = args["region"]
    answers = []
    for pr in regions:
        if want is not None and pr.region != want:
            continue
        occ = occupants(pr, loc, tol)
        if want is None and not occ:
            continue
        answers.append(pr.as_answer(kb, occ))
        lines.append(_describe(kb, pr, occ))
    if want is not None and not answers:
        raise MissingFact(kb.name(want), "surface: no located artifact has it as "
                                         "pmk:hasPlacementRegion")
    if not answers:
        lines.append("no placement region is occupied")
    return Answer(answers, lines)
