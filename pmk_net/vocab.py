"""Every namespace and well-known IRI of pmk_net, in one place (PROTOCOL.md §1).

>>> individual("ioclab", "wineglass01")
'https://w3id.org/pmk-net/world/ioclab/wineglass01'
>>> graph_iri("ioclab", "yumi")
'https://w3id.org/pmk-net/world/ioclab/graph/yumi'
>>> agent_of_graph("ioclab", "https://w3id.org/pmk-net/world/ioclab/graph/yumi")
'yumi'
>>> short(PMK.Artifact), short("https://w3id.org/pmk-net/world/ioclab/wineglass01")
('Artifact', 'wineglass01')
"""

from __future__ import annotations

import re

from rdflib import Namespace
from rdflib.namespace import OWL, RDF, RDFS, XSD

from pmk_net.errors import BadName

__all__ = [
    "PMK", "IOC", "WORLD_BASE", "IEEE_SUMO", "IEEE_CORA", "IEEE_CORAX", "IEEE_RPARTS",
    "RDF", "RDFS", "OWL", "XSD", "NAME_RE", "PROTOCOL_VERSION",
    "check_name", "individual", "graph_iri", "agent_of_graph", "world_ns", "local_id", "short",
]

PROTOCOL_VERSION = 1

PMK = Namespace("https://w3id.org/pmk-net/pmk#")
IOC = Namespace("https://w3id.org/pmk-net/ioclab#")
WORLD_BASE = "https://w3id.org/pmk-net/world/"

IEEE_SUMO = Namespace("http://purl.org/ieee1872-owl/sumo-cora#")
IEEE_CORA = Namespace("http://purl.org/ieee1872-owl/cora-bare#")
IEEE_CORAX = Namespace("http://purl.org/ieee1872-owl/corax#")
IEEE_RPARTS = Namespace("http://purl.org/ieee1872-owl/rparts#")

NAME_RE = re.compile(r"[a-z0-9][a-z0-9_-]*\Z")


def check_name(kind: str, name: object) -> str:
    """Return ``name`` if it is a valid world or agent name, else raise :class:`BadName`."""
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise BadName(kind, name)
    return name


def world_ns(world: str) -> str:
    """The IRI prefix of the individuals of ``world`` (ends with a slash)."""
    return f"{WORLD_BASE}{check_name('world', world)}/"


def individual(world: str, ident: str) -> str:
    """The IRI of individual ``ident`` of ``world``."""
    if not ident or "/" in ident or any(c in ident for c in " <>\"{}|^`\\"):
        raise BadName("individual id", ident)
    return world_ns(world) + ident


def local_id(world: str, iri: str) -> str:
    """The id of an individual of ``world``, or the IRI unchanged when it is not one."""
    prefix = world_ns(world)
    return iri[len(prefix):] if iri.startswith(prefix) else iri


def short(iri: object) -> str:
    """The local name of an IRI, for people and for matching names: what follows its last
    ``#`` or ``/`` (whichever comes later); text with neither is returned as it is.

    >>> short("https://w3id.org/pmk-net/ioclab#WineGlass"), short("urn:x/a#b/c"), short("on")
    ('WineGlass', 'c', 'on')
    """
    text = str(iri)
    return text[max(text.rfind("#"), text.rfind("/")) + 1:]


def graph_iri(world: str, agent: str) -> str:
    """The named graph that only ``agent`` writes."""
    return f"{world_ns(world)}graph/{check_name('agent', agent)}"


def agent_of_graph(world: str, graph: str) -> str | None:
    """The writer of a graph IRI of ``world``, or None when it is not an agent graph."""
    prefix = f"{world_ns(world)}graph/"
    if not graph.startswith(prefix):
        return None
    name = graph[len(prefix):]
    return name if NAME_RE.match(name) else None
