"""The simulated lab starts at rest: every object of every shipped scene upright where its file
says, and each shipped drink standing upright at free places of each shipped table.

Free places and the expected poses are computed here from the scene file's numbers and the
ontology (plain rdflib); the simulator's ground truth only scores the outcome.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rdflib import Literal, URIRef

from pmk_net.errors import SceneError
from pmk_net.knowledge.ontology import load_ontology
from pmk_net.sim.scene import load_scene, parse_scene
from pmk_net.sim.world import World
from pmk_net.vocab import IOC, PMK, RDFS

SCENES = Path(__file__).resolve().parents[2] / "scenes"
SHIPPED = sorted(p.name for p in SCENES.glob("*.toml"))
ONTO = load_ontology()
TILT = math.radians(1.0)   # upright: the body's z axis within 1 degree of the world's
SHIFT = 0.003              # where the file says: the bottom centre within 3 mm
CLEAR = 0.03               # a free place keeps this far from every other body (a cup's handle)
EDGE = 0.02                # and its footprint this far inside its table's top
SPOTS = 4                  # places tried per table and drink
FREE_TAG = 10              # the probes' tags: ids no shipped scene uses (assets 0-31)
RUN = 240                  # steps run past the world's own settle (1 s), to see a slow topple
#: where the glass was once seen "lying on its side" next to the box (docs/STATUS.md): tried
#: first on the mainTable of any scene that leaves them free
NAMED = [(0.25, 0.60), (0.42, 0.56)]


def _value(cls: URIRef, prop: URIRef) -> float | None:
    for c in [cls, *ONTO.transitive_objects(cls, RDFS.subClassOf)]:
        v = ONTO.value(c, prop)
        if isinstance(v, Literal):
            return float(v.toPython())
    return None


def _subclasses(root: URIRef) -> list[str]:
    return sorted(str(c).rsplit("#", 1)[-1] for c in ONTO.transitive_subjects(RDFS.subClassOf, root)
                  if c != root and isinstance(c, URIRef) and not list(ONTO.subjects(RDFS.subClassOf, c)))


DRINKS = _subclasses(IOC.Drink)


def _dims(cls: str) -> tuple[float, float, float]:
    c = IOC[cls]
    dia = _value(c, PMK.diameter)
    return (_value(c, PMK.width) or dia, _value(c, PMK.depth) or dia, _value(c, PMK.height))


def _footprint(x, y, yaw, w, d) -> tuple[float, float, float, float]:
    corners = [(sx * w / 2, sy * d / 2) for sx in (-1, 1) for sy in (-1, 1)]
    xs = [x + cx * math.cos(yaw) - cy * math.sin(yaw) for cx, cy in corners]
    ys = [y + cx * math.sin(yaw) + cy * math.cos(yaw) for cx, cy in corners]
    return min(xs), min(ys), max(xs), max(ys)


def _box(o) -> np.ndarray:
    """The scene entry's box from its file pose and its class's size, computed here."""
    w, d, h = o.size
    lo_x, lo_y, hi_x, hi_y = _footprint(o.position[0], o.position[1], o.yaw, w, d)
    return np.array([lo_x, lo_y, o.position[2], hi_x, hi_y, o.position[2] + h])


def _robot_boxes(scene) -> list[np.ndarray]:
    with World(scene) as world:
        c = world.client
        return [np.array([*lo, *hi]) for r in world.robots.values()
                for link in range(-1, c.getNumJoints(r.body))
                for lo, hi in [c.getAABB(r.body, link)]]


def _meets(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    return bool(np.all(a[:3] < b[3:] + margin) and np.all(b[:3] < a[3:] + margin))


def free_places(scene, cls: str) -> list[tuple[str, tuple[float, float, float]]]:
    """Up to SPOTS places per table of ``scene`` where a ``cls`` stands clear of everything."""
    w, d, h = _dims(cls)
    r = max(w, d) / 2
    taken = [_box(o) for o in scene.objects] + _robot_boxes(scene)
    tables = [o for o in scene.objects if (IOC[o.cls], RDFS.subClassOf, IOC.Table) in ONTO
              or IOC.Table in ONTO.transitive_objects(IOC[o.cls], RDFS.subClassOf)]
    out = []
    for t in tables:
        top, (tw, td, th) = t.position[2] + t.size[2], t.size
        local = [(u, v) for u in np.linspace(-tw / 2 + r + EDGE, tw / 2 - r - EDGE, 9)
                 for v in np.linspace(-td / 2 + r + EDGE, td / 2 - r - EDGE, 9)]
        grid = [(t.position[0] + u * math.cos(t.yaw) - v * math.sin(t.yaw),
                 t.position[1] + u * math.sin(t.yaw) + v * math.cos(t.yaw)) for u, v in local]
        named = [p for p in NAMED if t.id == "mainTable"]
        others = [b for b in taken if not np.allclose(b, _box(t))]
        chosen: list[tuple[float, float]] = []
        spot = lambda x, y: np.array([x - r, y - r, top, x + r, y + r, top + h])  # noqa: E731
        free = lambda x, y: not any(_meets(spot(x, y), b, CLEAR) for b in others)  # noqa: E731
        chosen += [p for p in named if free(*p) and not any(_meets(spot(*p), spot(*q), CLEAR)
                                                             for q in chosen)]
        candidates = [p for p in grid if free(*p)]
        while candidates and len(chosen) < SPOTS:
            # the free place farthest from those chosen (the centre-most first): spread out
            far = max(candidates, key=lambda p: min((math.dist(p, q) for q in chosen),
                                                    default=-math.dist(p, t.position[:2])))
            chosen.append(far)
            candidates = [p for p in candidates if not _meets(spot(*p), spot(*far), CLEAR)]
        out += [(t.id, (float(x), float(y), float(top))) for x, y in chosen]
    return out


def _with_drinks(name: str, cls: str, places) -> str:
    text = (SCENES / name).read_text()
    for k, (_, (x, y, z)) in enumerate(places):
        text += (f'\n[[object]]\nid = "probe{k}"\nclass = "{cls}"\ntag = {FREE_TAG + k}\n'
                 f"position = [{x!r}, {y!r}, {z!r}]\n")
    return text


def _rest(world: World) -> dict:
    world.step(RUN)
    return world.ground_truth()["objects"]


def _assert_upright_where_placed(truth: dict, ident: str, where, what: str) -> None:
    got = truth[ident]
    tilt = math.acos(min(1.0, got["up"][2]))
    shift = float(np.linalg.norm(np.subtract(got["position"], where)))
    assert tilt < TILT and shift < SHIFT, (f"{what}: tilted {math.degrees(tilt):.2f} deg, "
                                           f"{shift * 1000:.1f} mm from {where}")


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scene_starts_upright_where_its_file_says(name: str) -> None:
    scene = load_scene(SCENES / name)
    with World(scene) as world:
        truth = _rest(world)
    for obj in scene.objects:
        _assert_upright_where_placed(truth, obj.id, obj.position, f"{name} {obj.id}")


@pytest.mark.slow
@pytest.mark.parametrize("cls", DRINKS)
@pytest.mark.parametrize("name", SHIPPED)
def test_each_drink_stands_upright_at_free_places_of_each_table(name: str, cls: str) -> None:
    scene = load_scene(SCENES / name)
    places = free_places(scene, cls)
    tables = {t for t, _ in places}
    # every table of the scene offers at least one free place (else the test tests nothing)
    assert tables >= {o.id for o in scene.objects if o.cls.endswith("Table")}, (name, cls, places)
    probe = parse_scene(_with_drinks(name, cls, places), f"{name}+{cls}", ontology=ONTO)
    with World(probe) as world:
        truth = _rest(world)
    for k, (table, where) in enumerate(places):
        _assert_upright_where_placed(truth, f"probe{k}", where, f"{cls} on {table} at {where[:2]}")
    for obj in scene.objects:  # and nothing the drinks stand beside was disturbed
        _assert_upright_where_placed(truth, obj.id, obj.position, f"{name} {obj.id}")


def test_a_drink_overhanging_its_table_is_a_scene_error_naming_its_entry() -> None:
    scene = load_scene(SCENES / "ioclab.toml")
    table = scene.object("mainTable")
    edge = table.position[0] + table.size[0] / 2  # its centre over the edge: it must tip
    text = _with_drinks("ioclab.toml", "WineGlass", [("mainTable", (edge, 0.60, table.size[2]))])
    probe = parse_scene(text, "edge.toml", ontology=ONTO)  # the pure check lets it pass ...
    with pytest.raises(SceneError) as info:                 # ... physics does not
        World(probe)
    assert info.value.file == "edge.toml" and info.value.entry.endswith("('probe0')")
    assert "tilted" in info.value.expected


def test_a_drink_where_a_robot_arm_rests_is_a_scene_error_naming_the_robot() -> None:
    scene = load_scene(SCENES / "ioclab.toml")
    top, h = scene.object("mainTable").size[2], _dims("WineGlass")[2]
    with World(scene) as world:
        # rays up through a glass's height over the table near the YuMi: the first that meets
        # one of its arms deepest (ground truth, to find the spot only)
        yumi = world.robots["yumi"].body
        grid = [(x, y) for x in np.linspace(-0.4, 0.4, 33) for y in np.linspace(0.04, 0.3, 14)]
        hits = world.client.rayTestBatch([(x, y, top + 0.001) for x, y in grid],
                                         [(x, y, top + h) for x, y in grid])
        low = [(hit[2], xy) for hit, xy in zip(hits, grid) if hit[0] == yumi]
    assert low, "no arm of the YuMi within a glass's height of the table"
    fraction, (x, y) = min(low)
    assert fraction * (h - 0.001) < h - 0.01  # the arm reaches 1 cm or more into a glass there
    text = _with_drinks("ioclab.toml", "WineGlass", [("mainTable", (float(x), float(y), top))])
    try:
        probe = parse_scene(text, "arm.toml", ontology=ONTO)
    except SceneError as exc:  # the spot is also taken by an object: not this test's case
        pytest.skip(f"the arm's spot is not free of objects: {exc}")
    with pytest.raises(SceneError) as info:
        World(probe)
    assert info.value.file == "arm.toml" and info.value.entry.endswith("('probe0')")
    assert "robot 'yumi'" in info.value.expected and "home pose" in info.value.expected
