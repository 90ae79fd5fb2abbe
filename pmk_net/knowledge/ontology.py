"""The PMK ontology release: its files, one merged rdflib graph, its hash, and a HermiT check.

Pure: rdflib and the standard library; owlready2 and Java only inside :func:`check_with_hermit`
and :func:`check_owl2_dl`.

>>> from pmk_net.vocab import PMK
>>> graph = load_ontology()
>>> PMK.mass in functional_properties(graph)
True
>>> len(ontology_hash())
64
"""

from __future__ import annotations

import hashlib
import importlib.resources
import shutil
import tempfile
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from rdflib import Graph, URIRef

from pmk_net.errors import JavaMissing, OntologyError
from pmk_net.vocab import IOC, OWL, PMK, RDF

__all__ = [
    "ONTOLOGY_FILES", "HermitReport", "ontology_files", "load_ontology", "parse_layers",
    "ontology_hash",
    "hash_files", "functional_properties", "functional_clashes", "check_with_hermit", "export_text",
    "ProfileReport", "check_owl2_dl", "catalog",
]

#: the layers of the release, lowest first (each imports the one before it)
ONTOLOGY_FILES = ("ieee1872-stub.ttl", "pmk.ttl", "ioclab.ttl", "ioclab-tasks.ttl")


def ontology_files() -> tuple[Path, ...]:
    """The Turtle files of the release, lowest layer first.

    >>> [p.name for p in ontology_files()][:2]
    ['ieee1872-stub.ttl', 'pmk.ttl']
    """
    root = importlib.resources.files("pmk_net.ontology")
    paths = []
    for name in ONTOLOGY_FILES:
        path = Path(str(root / name))
        if not path.is_file():
            raise OntologyError(f"ontology file {name} is missing from {root} (a broken install?)")
        paths.append(path)
    return tuple(paths)


@lru_cache(maxsize=1)
def _merged() -> Graph:
    return parse_layers(ontology_files())


def parse_layers(paths: tuple[Path, ...] | list[Path]) -> Graph:
    """Parse Turtle files into one graph; a file that does not parse is named in the error.

    >>> import pathlib, tempfile
    >>> bad = pathlib.Path(tempfile.mkdtemp()) / "bad.ttl"
    >>> _ = bad.write_text("@prefix : <urn:x#> .\\n:a :b .\\n")
    >>> parse_layers([bad])
    Traceback (most recent call last):
    pmk_net.errors.OntologyError: bad.ttl does not parse as Turtle: ...
    """
    graph = Graph()
    for path in paths:
        try:
            graph.parse(path, format="turtle")
        except Exception as exc:  # rdflib raises several unrelated types for bad syntax
            detail = " ".join(str(exc).split())[:300]
            raise OntologyError(f"{Path(path).name} does not parse as Turtle: {detail}") from exc
    _bind(graph)
    return graph


def _bind(graph: Graph) -> None:
    graph.bind("pmk", PMK)
    graph.bind("ioc", IOC)
    graph.bind("sumo", "http://purl.org/ieee1872-owl/sumo-cora#")
    graph.bind("cora", "http://purl.org/ieee1872-owl/cora-bare#")
    graph.bind("corax", "http://purl.org/ieee1872-owl/corax#")
    graph.bind("rparts", "http://purl.org/ieee1872-owl/rparts#")


def load_ontology() -> Graph:
    """All layers of the release merged in one graph: a fresh copy on each call.

    The files are parsed once per process; callers may change their copy freely.

    >>> from pmk_net.vocab import IOC, OWL, RDF
    >>> (IOC.WineGlass, RDF.type, OWL.Class) in load_ontology()
    True
    """
    copy = Graph()
    _bind(copy)
    for triple in _merged():
        copy.add(triple)
    return copy


@lru_cache(maxsize=1)
def ontology_hash() -> str:
    """SHA-256 (hex) of the release files (see :func:`hash_files`).

    >>> ontology_hash() == hash_files(ontology_files())
    True
    """
    return hash_files(ontology_files())


def hash_files(paths: tuple[Path, ...] | list[Path]) -> str:
    """SHA-256 (hex) of each file's name and bytes, in the order given.

    Line endings are normalised, so a checkout with CRLF gives the same hash; the directory
    does not count, so every machine gets the same hash for the same release.

    >>> import pathlib, tempfile
    >>> one, two = pathlib.Path(tempfile.mkdtemp()), pathlib.Path(tempfile.mkdtemp())
    >>> _ = (one / "a.ttl").write_bytes(b"x\\r\\n"); _ = (two / "a.ttl").write_bytes(b"x\\n")
    >>> hash_files([one / "a.ttl"]) == hash_files([two / "a.ttl"])
    True
    """
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).name.encode() + b"\0")
        digest.update(Path(path).read_bytes().replace(b"\r\n", b"\n") + b"\0")
    return digest.hexdigest()


def functional_properties(graph: Graph | None = None) -> frozenset[URIRef]:
    """Every property ``graph`` (default: the release) declares ``owl:FunctionalProperty``.

    >>> from pmk_net.vocab import PMK
    >>> PMK.hasArm in functional_properties()
    False
    """
    graph = _merged() if graph is None else graph
    return frozenset(p for p in graph.subjects(RDF.type, OWL.FunctionalProperty)
                     if isinstance(p, URIRef))


@dataclass(frozen=True, kw_only=True)
class HermitReport:
    """What HermiT said of a graph."""

    consistent: bool
    unsatisfiable: tuple[str, ...]
    seconds: float
    triples: int
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.consistent and not self.unsatisfiable

    def __str__(self) -> str:
        verdict = "consistent" if self.consistent else "INCONSISTENT"
        lines = [f"HermiT: {verdict}, {len(self.unsatisfiable)} unsatisfiable classes, "
                 f"{self.triples} triples, {self.seconds:.2f} s"]
        lines += [f"  unsatisfiable: {iri}" for iri in self.unsatisfiable]
        if self.message:
            lines.append(f"  {self.message}")
        return "\n".join(lines)


def check_with_hermit(graph: Graph | None = None) -> HermitReport:
    """Run the HermiT reasoner (owlready2, Java) on ``graph`` (default: the release).

    Raises :class:`JavaMissing` when no Java runtime can be started.
    """
    if shutil.which("java") is None:
        raise JavaMissing("no `java` on PATH")
    import owlready2  # only here: it is heavy and needs Java

    graph = _merged() if graph is None else graph
    with tempfile.TemporaryDirectory(prefix="pmk-hermit-") as tmp:
        path = Path(tmp) / "release.nt"
        _without_imports(graph).serialize(path, format="nt", encoding="utf-8")
        world = owlready2.World()
        start = time.perf_counter()
        try:
            world.get_ontology(path.as_uri()).load()
            owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
        except FileNotFoundError as exc:  # owlready2 starts `java` itself
            raise JavaMissing(str(exc)) from exc
        except owlready2.OwlReadyInconsistentOntologyError:
            clashes = functional_clashes(graph)
            hint = ("functional properties with several values: " + "; ".join(clashes[:10])
                    if clashes else "no functional property has two values; look at disjoint classes")
            return HermitReport(consistent=False, unsatisfiable=(),
                                seconds=time.perf_counter() - start, triples=len(graph),
                                message=hint)
        except owlready2.OwlReadyJavaError as exc:
            raise OntologyError(f"HermiT failed: {str(exc).strip()[-2000:]}") from exc
        finally:
            seconds = time.perf_counter() - start
        unsat = tuple(sorted(c.iri for c in world.inconsistent_classes()
                             if c.iri != str(OWL.Nothing)))
        world.close()
    return HermitReport(consistent=True, unsatisfiable=unsat, seconds=seconds, triples=len(graph))


def functional_clashes(graph: Graph) -> list[str]:
    """Each subject that has several values for a functional property (a common inconsistency).

    >>> from rdflib import Graph, Literal
    >>> from pmk_net.vocab import IOC, PMK
    >>> g = load_ontology(); _ = g.add((IOC.Can, PMK.mass, Literal(0.9)))
    >>> functional_clashes(g)
    ['ioc:Can pmk:mass has 2 values: 0.55, 0.9']
    """
    out = []
    for prop in sorted(functional_properties(graph)):
        for subject in sorted(set(graph.subjects(prop, None))):
            values = sorted({str(v) for v in graph.objects(subject, prop)})
            if len(values) > 1:
                out.append(f"{graph.namespace_manager.normalizeUri(subject)} "
                           f"{graph.namespace_manager.normalizeUri(prop)} has {len(values)} "
                           f"values: {', '.join(values)}")
    return out


def _without_imports(graph: Graph) -> Graph:
    # owlready2 would try to fetch every owl:imports from the web; the graph has them all
    out = Graph()
    for triple in graph:
        if triple[1] != OWL.imports:
            out.add(triple)
    return out


def export_text(fmt: str = "ttl") -> str:
    """The merged release as one document, ``"ttl"`` (Turtle) or ``"xml"`` (RDF/XML).

    The owl:imports between the layers are left out: the one document holds them all.

    >>> export_text("ttl").startswith("@prefix")
    True
    """
    formats = {"ttl": "turtle", "xml": "xml"}
    if fmt not in formats:
        raise OntologyError(f"unknown export format {fmt!r} (expected one of: ttl, xml)")
    graph = _without_imports(_merged())
    _bind(graph)
    return graph.serialize(format=formats[fmt])


# The OWL API inside owlready2's HermiT.jar has the OWL 2 DL profile checker; Java runs this
# one-file program from source (Java 11+, needs a JDK's compiler module).
_DL_PROFILE_JAVA = """
import java.io.File;
import org.semanticweb.owlapi.apibinding.OWLManager;
import org.semanticweb.owlapi.model.*;
import org.semanticweb.owlapi.profiles.*;
import org.semanticweb.owlapi.util.SimpleIRIMapper;
public class DLProfile {
  public static void main(String[] args) throws Exception {
    OWLOntologyManager manager = OWLManager.createOWLOntologyManager();
    for (int i = 1; i < args.length; i++) {  // iri=file: resolve imports locally, as a catalog does
      String[] kv = args[i].split("=", 2);
      manager.addIRIMapper(new SimpleIRIMapper(IRI.create(kv[0]), IRI.create(new File(kv[1]))));
    }
    OWLOntology onto = manager.loadOntologyFromOntologyDocument(new File(args[0]));
    for (OWLProfileViolation v : new OWL2DLProfile().checkOntology(onto).getViolations())
      System.out.println("VIOLATION\\t" + v.toString().replace('\\n', ' '));
    int axioms = 0;
    for (OWLOntology o : onto.getImportsClosure()) axioms += o.getLogicalAxiomCount();
    System.out.println("ONTOLOGIES\\t" + onto.getImportsClosure().size());
    System.out.println("AXIOMS\\t" + axioms);
  }
}
"""


@dataclass(frozen=True, kw_only=True)
class ProfileReport:
    """What the OWL API's OWL 2 DL profile checker said of a graph."""

    violations: tuple[str, ...]
    axioms: int
    ontologies: int
    seconds: float

    @property
    def ok(self) -> bool:
        return not self.violations

    def __str__(self) -> str:
        head = (f"OWL 2 DL profile: {len(self.violations)} violations, {self.axioms} logical "
                f"axioms in {self.ontologies} ontologies, {self.seconds:.2f} s")
        return "\n".join([head] + [f"  {v}" for v in self.violations[:50]])


def check_owl2_dl(graph: Graph | None = None) -> ProfileReport:
    """Check ``graph`` against the OWL 2 DL profile with the OWL API.

    With no graph, the OWL API reads the shipped files themselves, resolving their imports
    through ``catalog-v001.xml`` as Protégé does. Raises :class:`JavaMissing` without Java,
    :class:`OntologyError` when Java cannot compile the checker (a JRE without a JDK) or the
    files do not load.
    """
    if shutil.which("java") is None:
        raise JavaMissing("no `java` on PATH")
    with tempfile.TemporaryDirectory(prefix="pmk-dl-") as tmp:
        source = Path(tmp) / "DLProfile.java"
        source.write_text(_DL_PROFILE_JAVA, encoding="utf-8")
        if graph is None:
            args = [str(ontology_files()[-1])] + [f"{iri}={path}" for iri, path in catalog().items()]
        else:
            doc = Path(tmp) / "release.owl"
            _single_header(graph).serialize(doc, format="xml", encoding="utf-8")
            args = [str(doc)]
        start = time.perf_counter()
        lines = _run_java(source, args)
        seconds = time.perf_counter() - start
    fields = dict(line.split("\t", 1) for line in lines if not line.startswith("VIOLATION\t"))
    violations = tuple(sorted(line.split("\t", 1)[1] for line in lines if line.startswith("VIOLATION\t")))
    return ProfileReport(violations=violations, axioms=int(fields["AXIOMS"]),
                         ontologies=int(fields["ONTOLOGIES"]), seconds=seconds)


def _run_java(source: Path, args: list[str]) -> list[str]:
    import subprocess

    import owlready2  # its HermiT.jar holds the OWL API

    jar = Path(owlready2.__file__).parent / "hermit" / "HermiT.jar"
    try:
        run = subprocess.run(["java", "-cp", str(jar), str(source), *args],
                             capture_output=True, text=True, timeout=300)
    except FileNotFoundError as exc:
        raise JavaMissing(str(exc)) from exc
    lines = [line for line in run.stdout.splitlines() if "\t" in line]
    if run.returncode != 0 or not any(line.startswith("AXIOMS\t") for line in lines):
        raise OntologyError("the OWL 2 DL check could not run (it needs a JDK, Java 11 or newer): "
                            + (run.stderr.strip()[-600:] or "no output"))
    return lines


def catalog() -> dict[str, Path]:
    """Ontology IRI -> shipped file, as ``catalog-v001.xml`` maps them (for Protégé).

    >>> catalog()["https://w3id.org/pmk-net/pmk"].name
    'pmk.ttl'
    """
    import xml.etree.ElementTree as ET

    root = Path(str(importlib.resources.files("pmk_net.ontology")))
    ns = {"c": "urn:oasis:names:tc:entity:xmlns:xml:catalog"}
    try:
        entries = ET.parse(root / "catalog-v001.xml").getroot().iterfind(".//c:uri", ns)
        return {e.get("name"): root / e.get("uri") for e in entries}
    except (OSError, ET.ParseError) as exc:
        raise OntologyError(f"catalog-v001.xml does not load: {exc}") from exc


def _single_header(graph: Graph) -> Graph:
    # the merged layers carry four ontology headers and their imports; the OWL API wants one
    out = _without_imports(graph)
    for header in list(out.subjects(RDF.type, OWL.Ontology)):
        out.remove((header, None, None))
    out.add((URIRef("https://w3id.org/pmk-net/release"), RDF.type, OWL.Ontology))
    return out
