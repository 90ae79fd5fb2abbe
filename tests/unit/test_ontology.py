"""The PMK ontology release: it parses, HermiT finds it consistent, Figure 5 and its IEEE 1872
links are all there, every term of docs/vocabulary.md is declared, and a machine without Java
gets a clear message."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner
from rdflib import Graph, Literal, URIRef
from rdflib.compare import isomorphic
from rdflib.namespace import OWL, RDF, RDFS, XSD

from pmk_net.errors import OntologyError
from pmk_net.knowledge import ontology as onto
from pmk_net.knowledge.commands import ontology as ontology_cli
from pmk_net.vocab import IOC, PMK

ROOT = Path(__file__).resolve().parents[2]
SUMO = "http://purl.org/ieee1872-owl/sumo-cora#"
CORA = "http://purl.org/ieee1872-owl/cora-bare#"
CORAX = "http://purl.org/ieee1872-owl/corax#"

# Paper Figure 5 / Appendix A: PMK class -> (level, its grouping class, IEEE 1872 superclass or None
# where IEEE 1872 OWL has none and the class is declared locally).
FIGURE5 = {
    "Quantity": (1, "Feature", SUMO + "Quantity"),
    "QuantityAggregation": (2, "Feature", None),
    "Attribute": (3, "Feature", SUMO + "Attribute"),
    "ArtifactComponent": (1, "WSObject", None),
    "Artifact": (2, "WSObject", SUMO + "Artifact"),
    "Collection": (3, "WSObject", SUMO + "Collection"),
    "RobotComponent": (1, "Actor", SUMO + "Device"),
    "Robot": (2, "Actor", CORA + "Robot"),
    "RobotGroup": (3, "Actor", CORA + "RobotGroup"),
    "MeasuringDeviceComponent": (1, "Sensor", None),
    "MeasuringDevice": (2, "Sensor", SUMO + "Device"),
    "DeviceGroup": (3, "Sensor", None),
    "Region": (1, "Workspace", None),
    "PhysicalEnvironment": (2, "Workspace", CORAX + "PhysicalEnvironment"),
    "SemanticEnvironment": (3, "Workspace", None),
    "SpatialContext": (1, "ContextReasoning", None),
    "TemporalContext": (2, "ContextReasoning", None),
    "Situation": (3, "ContextReasoning", None),
    "AtomicFunction": (1, "Action", None),
    "SubTask": (2, "Action", None),
    "Task": (3, "Action", None),
}


def figure5_problems(graph: Graph) -> list[str]:
    """What of Figure 5 is missing from ``graph``: classes, levels, groupings, IEEE links."""
    problems = []
    for name, (level, group, ieee) in FIGURE5.items():
        cls = PMK[name]
        if (cls, RDF.type, OWL.Class) not in graph:
            problems.append(f"pmk:{name} is not an owl:Class")
        if (cls, RDFS.subClassOf, PMK[group]) not in graph:
            problems.append(f"pmk:{name} is not under pmk:{group}")
        if (PMK[group], RDF.type, OWL.Class) not in graph:
            problems.append(f"grouping class pmk:{group} is not declared")
        if graph.value(cls, PMK.pmkLevel) != Literal(level):
            problems.append(f"pmk:{name} lacks pmk:pmkLevel {level}")
        if not graph.value(cls, RDFS.comment):
            problems.append(f"pmk:{name} has no definition (rdfs:comment)")
        if ieee is not None:
            linked = ((cls, RDFS.subClassOf, URIRef(ieee)) in graph
                      or (cls, OWL.equivalentClass, URIRef(ieee)) in graph)
            if not linked:
                problems.append(f"pmk:{name} is not linked to {ieee}")
            if (URIRef(ieee), RDF.type, OWL.Class) not in graph:
                problems.append(f"{ieee} is not declared (the stub)")
    return problems


@pytest.fixture(scope="session")
def release() -> Graph:
    return onto.load_ontology()


@pytest.fixture(scope="session")
def hermit_report():
    return onto.check_with_hermit()


# ---------------------------------------------------------------- files, loading, hash

def test_every_file_parses_and_names_its_ontology():
    files = onto.ontology_files()
    assert [p.name for p in files] == list(onto.ONTOLOGY_FILES)
    for path in files:
        graph = Graph().parse(path, format="turtle")
        headers = list(graph.subjects(RDF.type, OWL.Ontology))
        assert len(headers) == 1, f"{path.name}: {len(headers)} owl:Ontology headers"
        assert len(graph) > 40, f"{path.name} has only {len(graph)} triples"


def test_catalog_resolves_every_import_to_a_shipped_file():
    ns = {"c": "urn:oasis:names:tc:entity:xmlns:xml:catalog"}
    entries = {u.get("name"): u.get("uri")
               for u in ET.parse(ROOT / "ontology" / "catalog-v001.xml").getroot().iterfind(".//c:uri", ns)}
    declared = {}
    imports = set()
    for path in onto.ontology_files():
        graph = Graph().parse(path, format="turtle")
        header = next(graph.subjects(RDF.type, OWL.Ontology))
        declared[str(header)] = path.name
        imports |= {str(o) for o in graph.objects(header, OWL.imports)}
    for iri, name in declared.items():
        assert entries.get(iri) == name, f"catalog does not map {iri} to {name}"
    assert imports <= set(declared), f"imports of nothing shipped: {imports - set(declared)}"
    for uri in entries.values():
        assert (ROOT / "ontology" / uri).is_file(), uri
    assert {iri: p.name for iri, p in onto.catalog().items()} == entries


def test_a_broken_layer_is_named_and_the_good_ones_still_parse(tmp_path):
    copies = []
    for path in onto.ontology_files():
        copy = tmp_path / path.name
        copy.write_bytes(path.read_bytes())
        copies.append(copy)
    good = onto.parse_layers(copies)
    assert isomorphic(good, onto.load_ontology())
    text = copies[2].read_text(encoding="utf-8")
    copies[2].write_text(text.replace("pmk:tagId 6 ;", "pmk:tagId 6 ;;; ,", 1), encoding="utf-8")
    with pytest.raises(OntologyError, match=r"^ioclab\.ttl does not parse as Turtle"):
        onto.parse_layers(copies)


def test_load_returns_an_independent_copy(release):
    first = onto.load_ontology()
    first.remove((IOC.Can, None, None))
    assert (IOC.Can, RDF.type, OWL.Class) in onto.load_ontology()
    assert len(onto.load_ontology()) == len(release)


def test_hash_is_sha256_of_the_files_and_changes_with_a_byte(tmp_path):
    digest = onto.ontology_hash()
    assert re.fullmatch(r"[0-9a-f]{64}", digest)
    copies = []
    for path in onto.ontology_files():
        copy = tmp_path / path.name
        copy.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
        copies.append(copy)
    assert onto.hash_files(copies) == digest  # line endings and directory do not count
    copies[-1].write_bytes(copies[-1].read_bytes() + b"# one more comment\n")
    assert onto.hash_files(copies) != digest


def test_hash_is_the_same_in_another_process():
    code = "from pmk_net.knowledge.ontology import ontology_hash; print(ontology_hash())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd="/")
    assert out.stdout.strip() == onto.ontology_hash()


def test_functional_properties_are_exactly_the_declared_ones(release):
    declared = {s for s in release.subjects(RDF.type, OWL.FunctionalProperty)}
    found = onto.functional_properties(release)
    assert found == declared and PMK.positionX in found and PMK.hasArm not in found
    graph = Graph()
    graph.add((PMK.mass, RDF.type, OWL.FunctionalProperty))
    assert onto.functional_properties(graph) == {PMK.mass}


@pytest.mark.parametrize("fmt, parser", [("ttl", "turtle"), ("xml", "xml")])
def test_export_round_trips(release, fmt, parser):
    result = CliRunner().invoke(ontology_cli, ["export", "--format", fmt])
    assert result.exit_code == 0, result.output
    back = Graph().parse(data=result.output, format=parser)
    expected = Graph()
    for triple in release:
        if triple[1] != OWL.imports:
            expected.add(triple)
    assert isomorphic(back, expected)


def test_export_rejects_an_unknown_format():
    with pytest.raises(OntologyError, match="unknown export format 'json'"):
        onto.export_text("json")
    result = CliRunner().invoke(ontology_cli, ["export", "--format", "json"])
    assert result.exit_code != 0 and "json" in result.output


# ---------------------------------------------------------------- OWL 2 DL, HermiT

@pytest.mark.slow
def test_hermit_finds_the_release_consistent(hermit_report):
    assert hermit_report.consistent, str(hermit_report)
    assert hermit_report.unsatisfiable == (), str(hermit_report)
    assert hermit_report.ok and hermit_report.triples > 1000


def test_no_class_is_also_a_property_and_no_property_is_both_kinds(release):
    classes = set(release.subjects(RDF.type, OWL.Class))
    obj = set(release.subjects(RDF.type, OWL.ObjectProperty))
    data = set(release.subjects(RDF.type, OWL.DatatypeProperty))
    ann = set(release.subjects(RDF.type, OWL.AnnotationProperty))
    assert not obj & data and not (obj | data) & ann and not classes & (obj | data | ann)


def test_class_level_values_are_typed_as_their_ranges(release):
    # an xsd:decimal where xsd:double is the range makes HermiT call the ontology inconsistent
    for prop in release.subjects(RDF.type, OWL.DatatypeProperty):
        rng = release.value(prop, RDFS.range)
        for subj, value in release.subject_objects(prop):
            datatype = value.datatype if isinstance(value, Literal) else None
            if isinstance(value, Literal) and datatype is None and not value.language:
                datatype = XSD.string  # RDF 1.1: a plain literal is an xsd:string
            assert datatype == rng, (subj, prop, value)


# ---------------------------------------------------------------- Figure 5 and IEEE 1872

def test_every_figure5_class_and_ieee_link_is_present(release):
    assert figure5_problems(release) == []
    locals_ = [n for n, (_, _, ieee) in FIGURE5.items() if ieee is None]
    assert {"Region", "MeasuringDeviceComponent", "Situation", "Task", "SubTask"} <= set(locals_)


REMOVALS = ([("declaration", name) for name in FIGURE5]
            + [("ieee link", name) for name, v in FIGURE5.items() if v[2]]
            + [("grouping", name) for name in FIGURE5])


@pytest.mark.parametrize("kind, name", REMOVALS)
def test_removing_a_figure5_triple_is_noticed(release, kind, name):
    level, group, ieee = FIGURE5[name]
    triple = {"declaration": (PMK[name], RDF.type, OWL.Class),
              "ieee link": (PMK[name], RDFS.subClassOf, URIRef(ieee or "")),
              "grouping": (PMK[name], RDFS.subClassOf, PMK[group])}[kind]
    copy = Graph()
    for t in release:
        if t != triple:
            copy.add(t)
    assert len(copy) == len(release) - 1
    assert any(f"pmk:{name} " in p for p in figure5_problems(copy))


# ---------------------------------------------------------------- docs/vocabulary.md

def _vocabulary_rows() -> list[tuple[list[str], str, bool]]:
    """(pmk terms of the first column, the rest of the row, is it marked F) per table row."""
    rows = []
    for line in (ROOT / "docs" / "vocabulary.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("| `pmk:") or len(cells) < 4:
            continue
        rows.append((re.findall(r"`pmk:(\w+)`", cells[0]), " ".join(cells[1:]), cells[-1] == "F"))
    return rows


def test_every_vocabulary_property_is_declared_with_its_functionality(release):
    rows = _vocabulary_rows()
    assert len(rows) > 50
    kinds = (OWL.ObjectProperty, OWL.DatatypeProperty, OWL.AnnotationProperty)
    functional = onto.functional_properties(release)
    expanded = []
    for names, _, is_f in rows:
        if "aabbMinX" in names:  # written as a range: `pmk:aabbMinX` … `pmk:aabbMaxZ` (6)
            names = [f"aabb{m}{a}" for m in ("Min", "Max") for a in "XYZ"]
        expanded += [(n, is_f) for n in names]
    for name, is_f in expanded:
        assert any((PMK[name], RDF.type, k) in release for k in kinds), f"pmk:{name} undeclared"
        if release.value(PMK[name], RDF.type) == OWL.AnnotationProperty:
            continue
        assert (PMK[name] in functional) == is_f, f"pmk:{name}: F in the doc is {is_f}"
    described = {n for n, _ in expanded}
    for prop in functional:
        assert str(prop).startswith(str(PMK)) and prop.split("#")[1] in described, prop


def test_every_term_the_vocabulary_names_exists(release):
    text = (ROOT / "docs" / "vocabulary.md").read_text(encoding="utf-8")
    for prefix, ns in (("pmk", PMK), ("ioc", IOC)):
        for name in set(re.findall(rf"`{prefix}:(\w+)`", text)):
            assert (ns[name], RDF.type, None) in release, f"{prefix}:{name} is not declared"
    for name in re.findall(r"\b([A-Z]\w+)\b", text.split("## Classes")[1].split("## Class-level")[0]):
        if name in FIGURE5 or name in ("Feature", "WSObject", "Actor", "Sensor", "Workspace",
                                       "ContextReasoning", "Action"):
            assert (PMK[name], RDF.type, OWL.Class) in release, name


def test_data_properties_with_a_unit_say_it(release):
    for prop in release.subjects(RDF.type, OWL.DatatypeProperty):
        if release.value(prop, RDFS.range) == XSD.double:
            assert release.value(prop, PMK.unit) is not None, f"{prop} has no pmk:unit"


# ---------------------------------------------------------------- no Java

def test_a_machine_without_java_gets_a_clear_message(tmp_path):
    script = tmp_path / "nojava.py"
    script.write_text(
        "import owlready2\n"
        "from pmk_net.errors import JavaMissing\n"
        "from pmk_net.knowledge.ontology import check_with_hermit\n"
        "from pmk_net.knowledge.ontology import check_owl2_dl\n"
        "for case in ('path', 'exe', 'dl'):\n"
        "    if case == 'exe':\n"
        "        import shutil; shutil.which = lambda name: '/usr/bin/true'\n"
        "        owlready2.JAVA_EXE = '/nonexistent/java'\n"
        "    try:\n"
        "        (check_owl2_dl if case == 'dl' else check_with_hermit)()\n"
        "    except JavaMissing as exc:\n"
        "        print(case, 'JavaMissing:', exc)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("JAVA_HOME", "PATH")}
    env["PATH"] = str(tmp_path)  # nothing runnable here: no java
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert [line.split()[0] for line in lines] == ["path", "exe", "dl"], out.stdout
    for line in lines:
        assert "needs a Java runtime" in line and "install" in line
    cli = subprocess.run([sys.executable, "-m", "pmk_net.cli", "ontology", "check"],
                         capture_output=True, text=True, env=env, timeout=120)
    assert cli.returncode == 1
    assert "needs a Java runtime" in cli.stderr and "Traceback" not in cli.stderr


# ---------------------------------------------------------------- with a world's facts

def _world_facts(release: Graph) -> tuple[Graph, dict[str, URIRef]]:
    """What perception would assert for scenes/ioclab.toml (PROTOCOL.md individuals)."""
    import tomllib

    from pmk_net.vocab import individual

    scene = tomllib.loads((ROOT / "scenes" / "ioclab.toml").read_text(encoding="utf-8"))
    world = scene["world"]["name"]
    facts, ids = Graph(), {}
    for n, entry in enumerate(scene["object"]):
        s = URIRef(individual(world, entry["id"]))
        ids[entry["class"]] = s
        cls = IOC[entry["class"]]
        x, y, z = (float(v) for v in entry["position"])
        w = float(release.value(cls, PMK.width) or release.value(cls, PMK.diameter))
        d = float(release.value(cls, PMK.depth) or release.value(cls, PMK.diameter))
        h = float(release.value(cls, PMK.height))
        facts.add((s, RDF.type, cls))
        facts.add((s, PMK.tagId, Literal(int(entry["tag"]))))
        for prop, value in ((PMK.positionX, x), (PMK.positionY, y), (PMK.positionZ, z),
                            (PMK.yaw, 0.0), (PMK.aabbMinX, x - w / 2), (PMK.aabbMaxX, x + w / 2),
                            (PMK.aabbMinY, y - d / 2), (PMK.aabbMaxY, y + d / 2),
                            (PMK.aabbMinZ, z), (PMK.aabbMaxZ, z + h)):
            facts.add((s, prop, Literal(value)))
        facts.add((s, PMK.perceivedBy, IOC.FixedCamera))
        facts.add((s, PMK.lastSeenNs, Literal(1765659000123456789 + n)))
    customer = URIRef(individual(world, "customer"))
    facts.add((customer, RDF.type, IOC.Customer))
    facts.add((ids["WineGlass"], PMK.locatedAt, customer))
    facts.add((IOC.AttachedCamera, PMK.sensorStatus, Literal("failed")))
    return facts, ids


@pytest.mark.slow
def test_hermit_accepts_a_world_and_reports_an_unsatisfiable_class(release):
    # a world's facts are consistent with the release; a drink that is also a material cannot
    # exist (SUMO: physical vs abstract), and HermiT names exactly that class
    facts, _ = _world_facts(release)
    graph = release + facts
    odd = IOC.CrystalDrink
    graph.add((odd, RDF.type, OWL.Class))
    graph.add((odd, RDFS.subClassOf, IOC.Drink))
    graph.add((odd, RDFS.subClassOf, PMK.Material))
    report = onto.check_with_hermit(graph)
    assert report.consistent and not report.ok
    assert report.unsatisfiable == (str(odd),)
    assert str(odd) in str(report)


@pytest.mark.slow
def test_hermit_rejects_a_contradiction_in_a_world(release):
    # an artifact last seen by two distinct cameras at once (functional, named parts distinct)
    facts, ids = _world_facts(release)
    two_cameras = release + facts
    two_cameras.add((ids["Can"], PMK.perceivedBy, IOC.AttachedCamera))
    report = onto.check_with_hermit(two_cameras)
    assert not report.consistent and "pmk:perceivedBy has 2 values" in report.message


# ---------------------------------------------------------------- OWL 2 DL profile (OWL API)

@pytest.mark.slow
def test_the_shipped_files_load_through_the_catalog_and_are_owl2_dl():
    # the OWL API reads the files themselves and resolves their imports by the catalog only
    report = onto.check_owl2_dl()
    assert report.ok, str(report)
    assert report.ontologies == len(onto.ONTOLOGY_FILES) and report.axioms > 500


@pytest.mark.slow
def test_the_profile_check_names_what_breaks_owl2_dl(release):
    broken = release + Graph()
    broken.add((PMK.forClass, RDFS.range, OWL.Class))     # owl:Class as a range: not DL
    broken.add((PMK.colour, RDF.type, OWL.ObjectProperty))  # a data property punned as object
    report = onto.check_owl2_dl(broken)
    assert not report.ok
    text = " ".join(report.violations)
    assert "reserved vocabulary" in text and "forClass" in text
    assert "pun between properties" in text and "colour" in text
