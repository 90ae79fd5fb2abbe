"""The paper's DL definitions, written as SPARQL over facts ∪ ontology.

They state the structural part of each predicate readably; the predicates compute the same
answers in Python and numpy (with the full punning rule and the geometry), and the tests hold
the two to agreement on the case-study scenes. Class-level values are read from the
individual's classes (``a/rdfs:subClassOf*``), its own value first (COALESCE); they
do not rank a class above its superclass, which the case-study ontology never needs.

>>> sorted(DEFINITIONS)
['ManipulationConstraints', 'OccupiedPlacementRegion', 'Pickup', 'RunFixedNode']
"""

from __future__ import annotations

from rdflib import URIRef

from pmk_net.reasoning.sparql import encode_term, union

__all__ = ["DEFINITIONS", "run_definition"]

_PREFIXES = """
PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
PREFIX pmk: <https://w3id.org/pmk-net/pmk#>
PREFIX ioc: <https://w3id.org/pmk-net/ioclab#>
"""

# RunFixedNode :- ∃Is-a(FixedCam, measuringDevice) ∧ ∃hasFeatureOfInterest(2DCamera, Image)
#   ∧ ∃hasObservedProperty(Image, location) ∧ ∃hasObservedProperty(Image, ID)
#   ∧ ∃useProcess(FixedCam, FixedNode)            — bind ?property to ask for one property
RUN_FIXED_NODE = _PREFIXES + """
SELECT DISTINCT ?sensor ?process ?algorithm WHERE {
  ?sensor a/rdfs:subClassOf* pmk:MeasuringDevice ;
          pmk:hasFeatureOfInterest ?feature ;
          pmk:observesProperty ?property ;
          pmk:runsProcess ?process .
  ?process a/rdfs:subClassOf* pmk:AtomicFunction .
  OPTIONAL { ?process pmk:usesAlgorithm ?algorithm }
}"""

# OccupiedPlacementRegion :- ∃hasregionID(obj, ID) ∧ ∃hasspatialRelation(obj, on)
#   — the candidates: each located surface's placement regions; whether an object on the
#   surface covers a region is geometry (regions.occupants).
OCCUPIED_PLACEMENT_REGION = _PREFIXES + """
SELECT DISTINCT ?surface ?region ?label WHERE {
  ?surface pmk:positionX ?x ; a ?cls .
  { ?surface pmk:hasPlacementRegion ?region } UNION { ?cls pmk:hasPlacementRegion ?region }
  OPTIONAL { ?region pmk:regionLabel ?label }
}"""

# Pickup :- ∃hasArm(Robot, Arm) ∧ ∃hasGraspingPose(Artifact, GraspingPose)
#   ∧ ∃isMemberOf(Gripper, Robot) ∧ ∃fitInside(Bbox1, Bbox2) ∧ ∃hasCapability(Payload, Gripper)
#   — bind ?artifact; each row is an arm that can pick it, with the grasp part it uses.
PICKUP = _PREFIXES + """
SELECT DISTINCT ?robot ?arm ?part ?approach WHERE {
  ?robot a/rdfs:subClassOf* pmk:Robot ; pmk:positionX ?rx ; a ?rcls .
  { ?robot pmk:hasArm ?arm } UNION { ?rcls pmk:hasArm ?arm }
  ?arm pmk:payload ?payload ; pmk:hasGripper/pmk:maxAperture ?aperture .
  ?artifact a ?cls .
  OPTIONAL { ?artifact pmk:mass ?ownMass } OPTIONAL { ?cls pmk:mass ?classMass }
  OPTIONAL { ?artifact pmk:hasState ?ownState } OPTIONAL { ?cls pmk:hasState ?classState }
  BIND (COALESCE(?ownMass, ?classMass) AS ?mass)
  BIND (COALESCE(?ownState, ?classState) AS ?state)
  ?cls pmk:hasGraspPart ?part .
  ?part pmk:graspWidth ?width .
  OPTIONAL { ?part pmk:approach ?approach }
  OPTIONAL { ?part pmk:requiresState ?needs }
  FILTER (?width <= ?aperture && ?mass <= ?payload && (!BOUND(?needs) || ?needs = ?state))
}"""

# ManipulationConstraints :- ∃hasSuperclass(artifact, WSobject) ∧ ∃hasmaterial(material, artifact)
#   ∧ ∃hasmass(mass, artifact) ∧ ∃hasInterParameter(interactParameter, artifact)
#   ∧ ∃hasManReg(manipulatableRegion, artifact)          — bind ?artifact
MANIPULATION_CONSTRAINTS = _PREFIXES + """
SELECT ?material ?mass ?friction ?damping ?restitution ?region WHERE {
  ?artifact a/rdfs:subClassOf* pmk:WSObject .
  OPTIONAL { ?artifact pmk:mass ?m1 } OPTIONAL { ?artifact a/rdfs:subClassOf* ?c1 . ?c1 pmk:mass ?m2 }
  OPTIONAL { ?artifact pmk:hasMaterial ?t1 }
  OPTIONAL { ?artifact a/rdfs:subClassOf* ?c2 . ?c2 pmk:hasMaterial ?t2 }
  OPTIONAL { ?artifact pmk:frictionCoefficient ?f1 }
  OPTIONAL { ?artifact a/rdfs:subClassOf* ?c3 . ?c3 pmk:frictionCoefficient ?f2 }
  OPTIONAL { ?artifact pmk:dampingCoefficient ?d1 }
  OPTIONAL { ?artifact a/rdfs:subClassOf* ?c4 . ?c4 pmk:dampingCoefficient ?d2 }
  OPTIONAL { ?artifact pmk:restitutionCoefficient ?r1 }
  OPTIONAL { ?artifact a/rdfs:subClassOf* ?c5 . ?c5 pmk:restitutionCoefficient ?r2 }
  OPTIONAL { ?artifact a/rdfs:subClassOf* ?c6 . ?c6 pmk:hasManipulationRegion ?region }
  BIND (COALESCE(?m1, ?m2) AS ?mass) BIND (COALESCE(?t1, ?t2) AS ?material)
  BIND (COALESCE(?f1, ?f2) AS ?friction) BIND (COALESCE(?d1, ?d2) AS ?damping)
  BIND (COALESCE(?r1, ?r2) AS ?restitution)
}"""

DEFINITIONS = {"RunFixedNode": RUN_FIXED_NODE, "OccupiedPlacementRegion": OCCUPIED_PLACEMENT_REGION,
               "Pickup": PICKUP, "ManipulationConstraints": MANIPULATION_CONSTRAINTS}


def run_definition(ctx, name: str, **bindings: str) -> list[dict]:
    """Rows of one definition, with variables bound to IRIs (e.g. ``artifact=...``)."""
    init = {k: URIRef(v) for k, v in bindings.items()}
    rows = union(ctx).query(DEFINITIONS[name], initBindings=init)
    return [{str(v): encode_term(r[v]) for v in rows.vars if r[v] is not None} for r in rows]
