"""Perception knowledge (paper 5.4): sensors, what they observe, how, in what range, which
sensor of a device group stands in for a failed one, and which of them covers a given
artifact or placement region now (``artifact=`` or ``region=``: frustum, range and occlusion
by the known boxes, ``pmk_net.reasoning.coverage``).

>>> from rdflib import Graph, Literal, URIRef
>>> from pmk_net.vocab import PMK, RDF
>>> g, cam = Graph(), URIRef("urn:cam")
>>> _ = g.add((cam, RDF.type, PMK.MeasuringDevice))
>>> _ = g.add((cam, PMK.maxRange, Literal(1.5)))
>>> d = describe(Kb(g, Graph()), cam)
>>> d["range"], d["status"]
([None, 1.5], 'ok')
"""

from __future__ import annotations

import numpy as np
from rdflib import URIRef

from pmk_net.errors import MissingFact
from pmk_net.reasoning import coverage
from pmk_net.reasoning.args import Arg
from pmk_net.reasoning.context import Answer
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.regions import placed_regions
from pmk_net.reasoning.scene import locate
from pmk_net.vocab import PMK

__all__ = ["SPEC", "run", "sensors", "describe", "target_points"]

SPEC = {"sensor": Arg("individual"), "property": Arg("individual", must_exist=False),
        "region": Arg("individual", must_exist=False), "artifact": Arg("individual"),
        "height": Arg("number", default=0.0),
        "margin_px": Arg("number", default=coverage.MARGIN_PX)}


def sensors(kb: Kb) -> list:
    """Every measuring device: typed so, or attached with pmk:hasSensor."""
    found = set(kb.instances(PMK.MeasuringDevice))
    for g in kb.graphs:
        found.update(g.objects(None, PMK.hasSensor))
    return sorted(found, key=str)


def _status(kb: Kb, s) -> str:
    return kb.text(s, PMK.sensorStatus) or "ok"


def describe(kb: Kb, s) -> dict:
    algorithms = list(kb.values(s, PMK.usesAlgorithm))
    processes = kb.values(s, PMK.runsProcess)
    for p in processes:
        algorithms += [a for a in kb.values(p, PMK.usesAlgorithm) if a not in algorithms]
    lo, hi = kb.number(s, PMK.minRange), kb.number(s, PMK.maxRange)
    mounted = kb.value(s, PMK.mountedOn)
    return {"sensor": str(s), "algorithm": str(algorithms[0]) if algorithms else None,
            "algorithms": [str(a) for a in algorithms], "process": [str(p) for p in processes],
            "observes": sorted(str(p) for p in kb.values(s, PMK.observesProperty)),
            "features": sorted(str(f) for f in kb.values(s, PMK.hasFeatureOfInterest)),
            "range": [lo, hi], "mounted_on": None if mounted is None else str(mounted),
            "regions": sorted(str(r) for r in kb.values(s, PMK.observesArea)),
            "groups": sorted(str(g) for g in kb.values(s, PMK.memberOf)),
            "status": _status(kb, s), "stand_in": []}


def _stand_ins(kb: Kb, d: dict, everyone: list[dict]) -> list[str]:
    need = set(d["observes"])
    out = []
    for other in everyone:
        if other["sensor"] == d["sensor"] or other["status"] == "failed":
            continue
        if set(other["groups"]) & set(d["groups"]) and need <= set(other["observes"]):
            out.append(other["sensor"])
    return out


def _line(kb: Kb, d: dict) -> str:
    rng = d["range"]
    text = (f"{kb.name(d['sensor'])} ({d['status']}) runs "
            + (", ".join(kb.name(p) for p in d["process"]) or "no process")
            + " with " + (", ".join(kb.name(a) for a in d["algorithms"]) or "no algorithm")
            + "; observes " + (", ".join(kb.name(p) for p in d["observes"]) or "nothing")
            + " of " + (", ".join(kb.name(f) for f in d["features"]) or "no feature")
            + f"; range {rng[0]}–{rng[1]} m")
    if d["status"] == "failed":
        text += "; stand-in from its device group: " + (
            ", ".join(kb.name(s) for s in d["stand_in"]) or "none")
    return text


def target_points(kb: Kb, args: dict) -> tuple[str, np.ndarray, set] | None:
    """What to see for ``artifact=`` (the centre of its box's top face) or a placement
    ``region=`` (its centre, ``height`` above its surface): (what, points, iris that cannot
    hide it); None when neither is asked."""
    loc = locate(kb)
    if args["artifact"] is not None:
        a = args["artifact"]
        index = loc.index()
        if a not in index:
            raise MissingFact(kb.name(a), "a pose or box (it has not been perceived)")
        b = loc.boxes[index[a]]
        top = [(b[0] + b[3]) / 2, (b[1] + b[4]) / 2, b[5]]
        return kb.name(a), np.array([top]), {a}
    r = args["region"]
    if r is None or not kb.is_a(r, PMK.PlacementRegion):
        return None
    placed = [pr for pr in placed_regions(kb, loc)[0] if pr.region == r]
    if not placed:
        raise MissingFact(kb.name(r), "a perceived surface that has it (no pose of its surface)")
    cx, cy, top = placed[0].centre
    return kb.name(r), np.array([[cx, cy, top + float(args["height"])]]), {placed[0].surface}


def _cover(kb: Kb, picked: list[dict], args: dict) -> str | None:
    """Mark each sensor with whether it covers the asked artifact or region now."""
    target = target_points(kb, args)
    if target is None:
        return None
    what, points, spare = target
    loc = locate(kb)
    keep = [i for i, iri in enumerate(loc.iris) if iri not in spare]
    blocking = coverage.occluders(kb, [loc.iris[i] for i in keep], loc.boxes[keep], kb.name)
    for d in picked:
        cam = coverage.view_of(kb, URIRef(d["sensor"]))
        if isinstance(cam, str):
            d["covers"], d["coverage"] = None, cam
        else:
            d["covers"], d["coverage"] = coverage.see(cam, points, blocking,
                                                      float(args["margin_px"]))
        d["target"] = [round(float(v), 4) for v in points[0]]
    picked.sort(key=lambda d: (d["covers"] is not True, d["sensor"]))
    return what


def run(ctx, kb: Kb, args: dict) -> Answer:
    everyone = [describe(kb, s) for s in sensors(kb)]
    for d in everyone:
        if d["status"] == "failed":
            d["stand_in"] = _stand_ins(kb, d, everyone)
    picked = everyone
    if args["sensor"] is not None:
        picked = [d for d in everyone if d["sensor"] == str(args["sensor"])]
        if not picked:
            raise MissingFact(kb.name(args["sensor"]), "type pmk:MeasuringDevice "
                                                       "(it is not a sensor)")
    if args["property"] is not None:
        picked = [d for d in picked if str(args["property"]) in d["observes"]]
    what = _cover(kb, picked, args)
    if args["region"] is not None and what is None:
        r = str(args["region"])
        picked = [d for d in picked if r in d["regions"] or d["mounted_on"] == r]
    lines = [_line(kb, d) for d in picked] or ["no sensor matches"]
    if what is not None:
        lines = [f"{kb.name(d['sensor'])} " + ("covers" if d["covers"] else "does not cover")
                 + f" {what} now: {d['coverage']}" for d in picked] or lines
    return Answer(picked, lines)
