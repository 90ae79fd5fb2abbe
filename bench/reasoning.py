"""Spatial situation of 10, 100 and 1000 objects: pmk_net.reasoning (numpy over AABBs)
against a plain SPARQL formulation of the same Table 1 rules, on the same rdflib graphs, in
one run. Prints times and ratios; the answers of both are checked to be equal.

    .venv/bin/python bench/reasoning.py [--sizes 10,100,1000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import statistics
import time

from rdflib import Graph, Literal, URIRef

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.reasoning import Context, answer
from pmk_net.reasoning.geometry import Tolerances, relation_pairs
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.scene import locate
from pmk_net.vocab import IOC, PMK, RDF, individual

WORLD = "bench"
CLASSES = (IOC.Box, IOC.WineGlass, IOC.Can, IOC.Cup, IOC.SmallTable)
TOL = Tolerances()

SPARQL = """
PREFIX pmk: <https://w3id.org/pmk-net/pmk#>
SELECT ?a ?b ?on ?inside ?right ?left WHERE {
  {
    # each artifact's box once (DISTINCT makes rdflib join the two sides by hashing, not by
    # re-running the second for every row of the first)
    { SELECT DISTINCT ?a ?a0 ?a1 ?a2 ?a3 ?a4 ?a5 WHERE {
        ?a pmk:positionX ?x ; pmk:positionY ?y ; pmk:positionZ ?a2 ; a ?c .
        ?c pmk:width ?w ; pmk:depth ?d ; pmk:height ?h .
        BIND (?x - ?w / 2 AS ?a0) BIND (?x + ?w / 2 AS ?a3) BIND (?y - ?d / 2 AS ?a1)
        BIND (?y + ?d / 2 AS ?a4) BIND (?a2 + ?h AS ?a5) } }
    { SELECT DISTINCT ?b ?b0 ?b1 ?b2 ?b3 ?b4 ?b5 WHERE {
        ?b pmk:positionX ?x ; pmk:positionY ?y ; pmk:positionZ ?b2 ; a ?c .
        ?c pmk:width ?w ; pmk:depth ?d ; pmk:height ?h .
        BIND (?x - ?w / 2 AS ?b0) BIND (?x + ?w / 2 AS ?b3) BIND (?y - ?d / 2 AS ?b1)
        BIND (?y + ?d / 2 AS ?b4) BIND (?b2 + ?h AS ?b5) } }
    # every relation needs the y ranges to meet: a cheap test before the rest
    FILTER (?a1 < ?b4 + %(w)s && ?b1 < ?a4 + %(w)s && ?a != ?b)
  }
  BIND (?a0 >= ?b0 - %(w)s && ?a3 <= ?b3 + %(w)s && ?a1 >= ?b1 - %(w)s && ?a4 <= ?b4 + %(w)s
        AS ?within)
  BIND (?a1 < ?b4 - %(o)s && ?b1 < ?a4 - %(o)s AS ?overY)
  BIND (?a2 < ?b5 - %(o)s && ?b2 < ?a5 - %(o)s AS ?overZ)
  BIND (?within && ABS(?a2 - ?b5) <= %(c)s AS ?on)
  BIND (?within && ?overZ AS ?inside)
  BIND (?overY && ?overZ && ?a0 >= ?b3 - %(c)s AS ?right)
  BIND (?overY && ?overZ && ?a3 <= ?b0 + %(c)s AS ?left)
  FILTER (?on || ?inside || ?right || ?left)
}""" % {"w": repr(TOL.within), "c": repr(TOL.contact), "o": repr(TOL.overlap)}


def scene(n: int, onto: Graph, seed: int = 7) -> Graph:
    """n objects in a 4 m square, about half standing on another one (yaw 0: SPARQL has no
    trigonometry)."""
    rng, g, placed = random.Random(seed), Graph(), []
    for i in range(n):
        cls = rng.choice(CLASSES)
        w, d, h = (float(onto.value(cls, p)) for p in (PMK.width, PMK.depth, PMK.height))
        if placed and rng.random() < 0.5:
            ux, uy, uz, uh = rng.choice(placed)
            x, y, z = ux + rng.uniform(-0.05, 0.05), uy + rng.uniform(-0.05, 0.05), uz + uh
        else:
            x, y, z = rng.uniform(0, 4), rng.uniform(0, 4), 0.0
        placed.append((x, y, z, h))
        s = URIRef(individual(WORLD, f"o{i}"))
        g.add((s, RDF.type, cls))
        for p, v in ((PMK.positionX, x), (PMK.positionY, y), (PMK.positionZ, z), (PMK.yaw, 0.0)):
            g.add((s, p, Literal(v)))
    return g


def timed(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,100,1000")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sparql-repeat", type=int, default=1)
    args = ap.parse_args()
    onto = load_ontology()
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, nproc {os.cpu_count()}, "
          f"{cpu_model()}, Python {platform.python_version()}")
    print(f"{'objects':>8} {'relations':>9} {'pmk_net ms':>11} {'(read':>8} {'numpy)':>8} "
          f"{'SPARQL ms':>11} {'SPARQL/pmk_net':>15}")
    for n in (int(s) for s in args.sizes.split(",")):
        facts = scene(n, onto)
        ctx = Context(WORLD, onto, facts)
        t_pmk, ans = timed(lambda: answer(ctx, "spatial", {}), args.repeat)
        t_read, loc = timed(lambda: locate(Kb(facts, onto, WORLD)), args.repeat)
        t_np, _ = timed(lambda: relation_pairs(loc.boxes, loc.boxes, TOL), args.repeat)
        merged = Graph()
        for t in facts:
            merged.add(t)
        for t in onto:
            merged.add(t)
        t_sq, rows = timed(lambda: list(merged.query(SPARQL)), args.sparql_repeat)
        ours = {(a["subject"], a["relation"], a["object"]) for a in ans.answers}
        theirs = {(str(r.a), rel, str(r.b)) for r in rows
                  for rel in ("on", "inside", "right", "left") if r[rel].toPython() is True}
        assert ours == theirs, f"answers differ at n={n}: {len(ours ^ theirs)} triples"
        print(f"{n:>8} {len(ours):>9} {t_pmk * 1e3:>11.2f} {t_read * 1e3:>8.2f} "
              f"{t_np * 1e3:>8.2f} {t_sq * 1e3:>11.1f} {t_sq / t_pmk:>14.0f}x")


if __name__ == "__main__":
    main()
