"""The ontology an agent answers with: the release (knowledge/ontology.py) or one given.

When the release does not load, the agent still runs — on an empty ontology, sparql and the
facts alone — and says so in its log; the digest then names the empty ontology's hash.
"""

from __future__ import annotations

import hashlib
import logging

from rdflib import Graph, URIRef

from pmk_net.errors import PmkError

__all__ = ["load_knowledge_base", "EMPTY_ONTOLOGY_HASH"]

log = logging.getLogger("pmk_net.agent")

EMPTY_ONTOLOGY_HASH = hashlib.sha256(b"").hexdigest()


def _is_release(ontology: Graph, release: object) -> bool:
    """Whether a given graph is the release itself (then the digest names the release's hash)."""
    try:
        shipped = release.load_ontology()
    except (PmkError, OSError):
        return False
    return len(shipped) == len(ontology) and set(shipped) == set(ontology)


def load_knowledge_base(ontology: Graph | None = None, ontology_hash: str | None = None
                        ) -> tuple[Graph, str, frozenset[URIRef]]:
    """(ontology graph, its hash for the digest, its functional properties)."""
    try:
        from pmk_net.knowledge import ontology as release
    except ImportError:
        release = None
    if ontology is None and release is not None:
        try:
            ontology, ontology_hash = release.load_ontology(), ontology_hash or release.ontology_hash()
        except (PmkError, OSError) as exc:
            log.warning("the ontology release does not load (%s); answering from the facts alone", exc)
            ontology = None
    if ontology is None:
        return Graph(), ontology_hash or EMPTY_ONTOLOGY_HASH, frozenset()
    functional = release.functional_properties(ontology) if release is not None else frozenset()
    if ontology_hash is None and release is not None and _is_release(ontology, release):
        ontology_hash = release.ontology_hash()
    if ontology_hash is None:
        lines = sorted(ontology.serialize(format="nt", encoding="utf-8").splitlines())
        ontology_hash = hashlib.sha256(b"\n".join(lines)).hexdigest()
    return ontology, ontology_hash, functional
