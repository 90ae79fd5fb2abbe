"""Scene files (SCENARIO.md "Scene files") parsed into frozen dataclasses. Pure: no pybullet.

Sizes, mass and material come from the ontology's class-level facts; a scene entry may
override ``size``, ``mass``, ``state``, ``friction``, ``colour`` and ``shape``. Every error is a
:class:`SceneError` naming the file, the entry and what was expected.

>>> from pmk_net.sim.scene import parse_scene
>>> text = '''
... [world]
... name = "demo"
... [[object]]
... id = "block01"
... class = "Block"
... tag = 1
... position = [0.0, 0.0, 0.0]
... size = [0.1, 0.1, 0.1]
... mass = 0.3
... '''
>>> from rdflib import Graph
>>> scene = parse_scene(text, "demo.toml", ontology=Graph().parse(data=
...     "@prefix ioc: <https://w3id.org/pmk-net/ioclab#> . @prefix owl: <http://www.w3.org/2002/07/owl#> ."
...     " ioc:Block a owl:Class .", format="turtle"))
>>> scene.object("block01").aabb()
((-0.05, -0.05, 0.0), (0.05, 0.05, 0.1))
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rdflib import Graph

from pmk_net.errors import SceneError
from pmk_net.sim.facts import ClassFacts, default_ontology_graph
from pmk_net.sim.validate import check_poses
from pmk_net.vocab import PMK, check_name, individual, short
from pmk_net.wire.world import Catalogue, CatalogueObject, CatalogueRobot

__all__ = ["Scene", "SceneObject", "SceneRobot", "SceneCamera", "Catalogue", "CatalogueObject",
           "load_scene", "parse_scene", "ROBOT_CLASSES", "SHAPES"]

Vec3 = tuple[float, float, float]
ROBOT_CLASSES = ("YuMi", "TIAGo")
SHAPES = ("box", "openBox", "cylinder", "stemmedGlass", "cup")
_OBJECT_KEYS = {"id", "class", "tag", "position", "yaw", "size", "mass", "state", "friction",
                "colour", "shape", "tag_offset", "tag_normal"}
_ROBOT_KEYS = {"id", "class", "position", "yaw"}
_CAMERA_KEYS = {"id", "position", "look_at", "width", "height", "fov", "near", "far"}
_TOP_KEYS = {"world", "object", "robot", "customer", "camera", "region"}
_DEFAULT_TAG = 0.05
_DEFAULT_WALL = 0.01


@dataclass(frozen=True, kw_only=True)
class SceneObject:
    """One artifact: ``position`` is the centre of its bottom face in the world frame."""

    id: str
    cls: str
    class_iri: str
    tag: int
    position: Vec3
    yaw: float
    size: Vec3
    shape: str
    mass: float
    static: bool
    friction: float = 0.5
    restitution: float = 0.0
    damping: float = 0.04
    material: str | None = None
    colour: str | None = None
    state: str | None = None
    tag_size: float = _DEFAULT_TAG
    tag_offset: Vec3 = (0.0, 0.0, 0.0)
    tag_normal: Vec3 = (0.0, 0.0, 1.0)
    wall: float = _DEFAULT_WALL
    waist: float | None = None

    def aabb(self) -> tuple[Vec3, Vec3]:
        """World-frame axis-aligned box of the object at its scene pose."""
        w, d, h = self.size
        if self.shape in ("cylinder", "stemmedGlass"):
            hx = hy = max(w, d) / 2
        else:
            c, s = abs(math.cos(self.yaw)), abs(math.sin(self.yaw))
            hx, hy = (c * w + s * d) / 2, (s * w + c * d) / 2
        x, y, z = self.position
        r = lambda v: round(v, 9)  # noqa: E731 - keeps doctest output free of float noise
        return (r(x - hx), r(y - hy), r(z)), (r(x + hx), r(y + hy), r(z + h))


@dataclass(frozen=True, kw_only=True)
class SceneRobot:
    id: str
    cls: str
    position: Vec3
    yaw: float


@dataclass(frozen=True, kw_only=True)
class SceneCamera:
    """A fixed camera of the environment: where it is and what it looks at."""

    id: str
    position: Vec3
    look_at: Vec3
    width: int = 320
    height: int = 240
    fov: float = 60.0
    near: float = 0.1
    far: float = 1.5


@dataclass(frozen=True, kw_only=True)
class Scene:
    file: str
    world: str
    objects: tuple[SceneObject, ...]
    robots: tuple[SceneRobot, ...]
    customer: Vec3
    cameras: tuple[SceneCamera, ...] = field(default=())

    def object(self, ident: str) -> SceneObject:
        for obj in self.objects:
            if obj.id == ident:
                return obj
        raise KeyError(ident)

    def robot(self, ident: str) -> SceneRobot:
        for rob in self.robots:
            if rob.id == ident:
                return rob
        raise KeyError(ident)

    def catalogue(self, extra_cameras: tuple[str, ...] = ()) -> Catalogue:
        """What the world tells an agent: identities and sizes, never where an object is."""
        objs = tuple(CatalogueObject(id=o.id, iri=individual(self.world, o.id), cls=o.cls,
                                     class_iri=o.class_iri, tag=o.tag, tag_size=o.tag_size,
                                     tag_offset=o.tag_offset, size=o.size, shape=o.shape,
                                     tag_normal=o.tag_normal)
                     for o in self.objects)
        robots = tuple(CatalogueRobot(id=r.id, cls=r.cls, position=r.position, yaw=r.yaw)
                       for r in self.robots)
        return Catalogue(world=self.world, objects=objs, robots=robots, customer=self.customer,
                         cameras=tuple(c.id for c in self.cameras) + tuple(extra_cameras))


def load_scene(path: str | Path, ontology: Graph | None = None) -> Scene:
    """Read and validate a scene file; raises :class:`SceneError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(str(path), "file", f"a readable scene file ({exc.strerror})") from None
    return parse_scene(text, str(path), ontology=ontology)


def parse_scene(text: str, file: str = "<scene>", ontology: Graph | None = None) -> Scene:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(file, "file", f"valid TOML ({exc})") from None
    _only_keys(file, "top level", data, _TOP_KEYS)
    facts = ClassFacts(ontology if ontology is not None else default_ontology_graph())
    world = _world(file, data)
    objects = tuple(_object(file, i, e, facts) for i, e in enumerate(_entries(file, data, "object")))
    robots = tuple(_robot(file, i, e) for i, e in enumerate(_entries(file, data, "robot")))
    cameras = tuple(_camera(file, i, e) for i, e in enumerate(_entries(file, data, "camera")))
    _unique(file, "object", [o.id for o in objects] + [r.id for r in robots] + [c.id for c in cameras])
    _unique(file, "tag", [o.tag for o in objects])
    if not objects:
        raise SceneError(file, "[[object]]", "at least one object")
    customer = data.get("customer")
    if not isinstance(customer, dict):
        raise SceneError(file, "[customer]", "a table with position = [x, y, z]")
    _only_keys(file, "[customer]", customer, {"position"})
    scene = Scene(file=file, world=world, objects=objects, robots=robots,
                  customer=_vec(file, "[customer]", customer, "position"),
                  cameras=cameras or (_default_camera(objects),))
    check_poses(file, scene.objects)
    return scene


def _world(file: str, data: dict[str, Any]) -> str:
    w = data.get("world")
    if not isinstance(w, dict) or "name" not in w:
        raise SceneError(file, "[world]", 'a table with name = "<world>"')
    _only_keys(file, "[world]", w, {"name"})
    try:
        return check_name("world", w["name"])
    except ValueError as exc:
        raise SceneError(file, "[world] name", str(exc)) from None


def _entries(file: str, data: dict[str, Any], kind: str) -> list[dict[str, Any]]:
    entries = data.get(kind, [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise SceneError(file, f"[[{kind}]]", f"an array of tables ([[{kind}]] entries)")
    return entries


def _only_keys(file: str, entry: str, table: dict[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise SceneError(file, entry, f"no key {unknown[0]!r} (known keys: {', '.join(sorted(allowed))})")


def _require(file: str, entry: str, table: dict[str, Any], key: str) -> Any:
    if key not in table:
        raise SceneError(file, entry, f"a field {key!r} (missing)")
    return table[key]


def _num(file: str, entry: str, value: Any, what: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SceneError(file, entry, f"{what} as a finite number, got {value!r}")
    if positive and value <= 0:
        raise SceneError(file, entry, f"{what} > 0, got {value!r}")
    return float(value)


def _vec(file: str, entry: str, table: dict[str, Any], key: str, positive: bool = False) -> Vec3:
    v = _require(file, entry, table, key)
    if not isinstance(v, list) or len(v) != 3:
        raise SceneError(file, entry, f"{key} as [x, y, z], got {v!r}")
    x, y, z = (_num(file, entry, c, key, positive) for c in v)
    return (x, y, z)


def _name(entry: dict[str, Any], i: int, kind: str) -> str:
    ident = entry.get("id")
    return f"{kind}[{i}] ({ident!r})" if ident is not None else f"{kind}[{i}]"


def _ident(file: str, where: str, table: dict[str, Any]) -> str:
    ident = _require(file, where, table, "id")
    try:
        individual("w", ident if isinstance(ident, str) else "")
    except ValueError:
        raise SceneError(file, where, f"id as a name without spaces or slashes, got {ident!r}") from None
    return ident


def _agent_id(file: str, where: str, table: dict[str, Any]) -> str:
    """The id of a robot or a camera, which must be a valid agent name."""
    ident = _require(file, where, table, "id")
    try:
        return check_name("agent", ident)
    except ValueError as exc:
        raise SceneError(file, where, str(exc)) from None


def _object(file: str, i: int, e: dict[str, Any], facts: ClassFacts) -> SceneObject:
    where = _name(e, i, "object")
    _only_keys(file, where, e, _OBJECT_KEYS)
    ident = _ident(file, where, e)
    cls = _require(file, where, e, "class")
    iri = facts.class_iri(cls) if isinstance(cls, str) else None
    if iri is None:
        known = facts.known_classes()
        raise SceneError(file, where, f"a class of the ioc: schema, got {cls!r}"
                         + (f" (known: {', '.join(known)})" if known else ""))
    tag = _require(file, where, e, "tag")
    if isinstance(tag, bool) or not isinstance(tag, int) or tag < 0:
        raise SceneError(file, where, f"tag as a non-negative integer, got {tag!r}")
    size = _size(file, where, e, facts, cls)
    shape = _shape(file, where, e, facts, cls)
    mass = e.get("mass", facts.value(cls, PMK.mass))
    static = bool(facts.value(cls, PMK.isFixed, False)) or mass is None or facts.is_a(cls, "Table")
    mass = 0.0 if static else _num(file, where, mass, "mass", positive=True)
    kw: dict[str, Any] = {}
    for key, prop in (("friction", PMK.frictionCoefficient), ("restitution", PMK.restitutionCoefficient),
                      ("damping", PMK.dampingCoefficient)):
        val = e.get(key, facts.value(cls, prop))
        if val is not None:
            kw[key] = _num(file, where, val, key)
    state = e.get("state", facts.value(cls, PMK.hasState))
    if state is not None:
        state = short(state).lower()
        if state not in ("full", "empty"):
            raise SceneError(file, where, f'state "full" or "empty", got {e.get("state")!r}')
    tag_size = _num(file, where, facts.value(cls, PMK.tagSize, min(_DEFAULT_TAG, 0.8 * min(size[:2]))),
                    "tagSize", positive=True)
    offset = tuple(_num(file, where, facts.value(cls, p, d), "tag offset")
                   for p, d in ((PMK.tagOffsetX, 0.0), (PMK.tagOffsetY, 0.0), (PMK.tagOffsetZ, size[2])))
    normal = tuple(_num(file, where, facts.value(cls, p, d), "tag normal")
                   for p, d in ((PMK.tagNormalX, 0.0), (PMK.tagNormalY, 0.0), (PMK.tagNormalZ, 1.0)))
    if "tag_offset" in e or "tag_normal" in e:  # where this lab stuck this object's tag
        offset = _vec(file, where, e, "tag_offset") if "tag_offset" in e else offset
        normal = _vec(file, where, e, "tag_normal") if "tag_normal" in e else normal
    if not abs(math.hypot(*normal) - 1.0) < 1e-3:
        raise SceneError(file, where, f"tag normal as a unit vector, got {list(normal)}")
    return SceneObject(
        id=ident, cls=cls, class_iri=str(iri), tag=tag, position=_vec(file, where, e, "position"),
        yaw=_num(file, where, e.get("yaw", 0.0), "yaw"), size=size, shape=shape, mass=mass,
        static=static, material=facts.value(cls, PMK.hasMaterial),
        colour=e.get("colour", facts.value(cls, PMK.colour)), state=state, tag_size=tag_size,
        tag_offset=offset, tag_normal=normal,  # type: ignore[arg-type]
        wall=_num(file, where, facts.value(cls, PMK.wallThickness, _DEFAULT_WALL), "wallThickness", True),
        waist=_waist(facts, cls), **kw)


def _size(file: str, where: str, e: dict[str, Any], facts: ClassFacts, cls: str) -> Vec3:
    if "size" in e:
        return _vec(file, where, e, "size", positive=True)
    dia = facts.value(cls, PMK.diameter)
    w = facts.value(cls, PMK.width, dia)
    d = facts.value(cls, PMK.depth, dia)
    h = facts.value(cls, PMK.height)
    if None in (w, d, h):
        raise SceneError(file, where, f"a size: class {cls} has no width/depth/height (or diameter) in the "
                         "ontology, so give size = [x, y, z]")
    return tuple(_num(file, where, v, "size", positive=True) for v in (w, d, h))  # type: ignore[return-value]


def _shape(file: str, where: str, e: dict[str, Any], facts: ClassFacts, cls: str) -> str:
    shape = e.get("shape", facts.value(cls, PMK.shape))
    if shape is None:
        shape = "cylinder" if facts.value(cls, PMK.diameter) is not None else "box"
    if shape not in SHAPES:
        raise SceneError(file, where, f"shape one of {', '.join(SHAPES)}, got {shape!r}")
    return shape


def _waist(facts: ClassFacts, cls: str) -> float | None:
    """The narrowest grasp width of the class: a stemmed glass's stem."""
    widths = [facts.node_value(gp, PMK.graspWidth) for gp in facts.objects(cls, PMK.hasGraspPart)]
    widths = [float(w) for w in widths if isinstance(w, (int, float))]
    return min(widths) if widths else None


def _robot(file: str, i: int, e: dict[str, Any]) -> SceneRobot:
    where = _name(e, i, "robot")
    _only_keys(file, where, e, _ROBOT_KEYS)
    ident = _agent_id(file, where, e)
    cls = _require(file, where, e, "class")
    if cls not in ROBOT_CLASSES:
        raise SceneError(file, where, f"class one of {', '.join(ROBOT_CLASSES)}, got {cls!r}")
    return SceneRobot(id=ident, cls=cls, position=_vec(file, where, e, "position"),
                      yaw=_num(file, where, e.get("yaw", 0.0), "yaw"))


def _camera(file: str, i: int, e: dict[str, Any]) -> SceneCamera:
    where = _name(e, i, "camera")
    _only_keys(file, where, e, _CAMERA_KEYS)
    ident = _agent_id(file, where, e)
    kw = {k: _num(file, where, e[k], k, positive=True) for k in ("fov", "near", "far") if k in e}
    for k in ("width", "height"):
        if k in e:
            if isinstance(e[k], bool) or not isinstance(e[k], int) or e[k] < 16:
                raise SceneError(file, where, f"{k} as an integer of at least 16 pixels, got {e[k]!r}")
            kw[k] = e[k]
    return SceneCamera(id=ident, position=_vec(file, where, e, "position"),
                       look_at=_vec(file, where, e, "look_at"), **kw)


def _default_camera(objects: tuple[SceneObject, ...]) -> SceneCamera:
    """No [[camera]]: one fixed camera 1 m above the centre of the largest fixed surface."""
    fixed = [o for o in objects if o.static] or list(objects)
    table = max(fixed, key=lambda o: o.size[0] * o.size[1])
    x, y, z = table.position
    top = z + table.size[2]
    return SceneCamera(id="fixed-camera", position=(x, y - 0.01, top + 1.0), look_at=(x, y, top))


def _unique(file: str, what: str, values: list[Any]) -> None:
    seen: set[Any] = set()
    for v in values:
        if v in seen:
            raise SceneError(file, f"{what} {v!r}", f"a unique {what} (it appears twice)")
        seen.add(v)
