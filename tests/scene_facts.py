"""A scene file's true poses as the facts perception would assert (for tests of the layers above
perception: reasoning and planning on the shipped scenes, without rendering)."""

from __future__ import annotations

from rdflib import Graph, Literal, URIRef

from pmk_net.vocab import IOC, PMK, RDF, individual

POSE = (PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw)
AABB = (PMK.aabbMinX, PMK.aabbMinY, PMK.aabbMinZ, PMK.aabbMaxX, PMK.aabbMaxY, PMK.aabbMaxZ)


def truth_facts(scene) -> Graph:
    """Class, pose and box of every object, and class and base pose of every robot."""
    g = Graph()
    for o in scene.objects:
        s = URIRef(individual(scene.world, o.id))
        g.add((s, RDF.type, URIRef(o.class_iri)))
        lo, hi = o.aabb()
        for p, v in zip(POSE + AABB, (*o.position, o.yaw, *lo, *hi)):
            g.add((s, p, Literal(float(v))))
    for r in scene.robots:
        s = URIRef(individual(scene.world, r.id))
        g.add((s, RDF.type, IOC[r.cls]))
        for p, v in zip(POSE, (*r.position, r.yaw)):
            g.add((s, p, Literal(float(v))))
    return g
