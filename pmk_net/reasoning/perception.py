"""Perception knowledge (paper 5.4): sensors, what they observe, how, in what range, and
which sensor of a device group stands in for a failed one.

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

from pmk_net.errors import MissingFact
from pmk_net.reasoning.args import Arg
from pmk_net.reasoning.context import Answer
from pmk_net.reasoning.kb import Kb
from pmk_net.vocab import PMK

__all__ = ["SPEC", "run", "sensors", "describe"]

SPEC = {"sensor": Arg("individual"), "property": Arg("individual", must_exist=False),
        "region": Arg("individual", must_exist=False)}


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
    if args["region"] is not None:
        r = str(args["region"])
        picked = [d for d in picked if r in d["regions"] or d["mounted_on"] == r]
    lines = [_line(kb, d) for d in picked] or ["no sensor matches"]
    return Answer(picked, lines)
