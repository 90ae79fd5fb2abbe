"""The artifacts of a scene as pybullet multibodies built from primitives, each with its tag.

The base frame of every body is the centre of its bounding box (so pybullet's centre of mass
and the geometry agree); the scene's pose is the centre of the bottom face. The fiducial is a
massless child link on a fixed joint (``pmk_net.sim.tags.tag_visual``), on the face and at the
mount point the ontology gives (``pmk:tagOffsetX/Y/Z``, ``pmk:tagNormalX/Y/Z``); a tag mounted
beyond a body's side sits on a lip the body carries (``pmk_net.sim.tags.tab_box``, drawn
only: it has no collision shape), so no tag floats.
"""

from __future__ import annotations

import math
from typing import Any

import pybullet

from pmk_net.errors import SimulationError
from pmk_net.geometry import matrix_to_quat, rotation_z
from pmk_net.sim.scene import SceneObject
from pmk_net.sim.tags import tab_box, tag_link_pose, tag_visual

__all__ = ["build_object", "COLOURS"]

COLOURS = {"yellow": (0.95, 0.8, 0.1, 1), "black": (0.12, 0.12, 0.12, 1), "white": (0.92, 0.92, 0.9, 1),
           "brown": (0.55, 0.35, 0.2, 1), "red": (0.8, 0.1, 0.1, 1), "grey": (0.6, 0.6, 0.6, 1),
           "silver": (0.75, 0.75, 0.78, 1), "blue": (0.2, 0.3, 0.8, 1), "green": (0.2, 0.6, 0.3, 1),
           "transparent": (0.75, 0.85, 0.95, 0.6), "wood": (0.7, 0.55, 0.35, 1)}
_DEFAULT_RGBA = (0.7, 0.7, 0.7, 1)
_CUP_SEGMENTS = 12

Part = tuple[str, tuple[float, ...], tuple[float, float, float], float]  # kind, dims, centre, yaw


def _parts(obj: SceneObject) -> list[Part]:
    """Primitive parts in the base frame (origin at the bounding box centre), and a tag's lip."""
    tab = tab_box(obj.size, obj.tag_offset, obj.tag_normal, obj.tag_size)
    lip: list[Part] = [] if tab is None else [("box", tab[0], tab[1], 0.0)]
    return _body_parts(obj) + lip


def _body_parts(obj: SceneObject) -> list[Part]:
    w, d, h = obj.size
    z0 = -h / 2
    if obj.shape == "box":
        return [("box", (w / 2, d / 2, h / 2), (0, 0, 0), 0.0)]
    if obj.shape == "cylinder":
        return [("cyl", (w / 2, h), (0, 0, 0), 0.0)]
    if obj.shape == "openBox":
        t = obj.wall
        return [("box", (w / 2, d / 2, t / 2), (0, 0, z0 + t / 2), 0.0),
                ("box", (t / 2, d / 2, h / 2), (w / 2 - t / 2, 0, 0), 0.0),
                ("box", (t / 2, d / 2, h / 2), (-w / 2 + t / 2, 0, 0), 0.0),
                ("box", (w / 2 - t, t / 2, h / 2), (0, d / 2 - t / 2, 0), 0.0),
                ("box", (w / 2 - t, t / 2, h / 2), (0, -d / 2 + t / 2, 0), 0.0)]
    if obj.shape == "stemmedGlass":
        stem = obj.waist or 0.2 * w
        base_h, bowl_h = 0.01, 0.45 * h
        stem_h = h - base_h - bowl_h
        return [("cyl", (min(w / 2, 0.035), base_h), (0, 0, z0 + base_h / 2), 0.0),
                ("cyl", (stem / 2, stem_h), (0, 0, z0 + base_h + stem_h / 2), 0.0),
                ("cyl", (w / 2, bowl_h), (0, 0, h / 2 - bowl_h / 2), 0.0)]
    if obj.shape == "cup":
        return _cup_parts(obj)
    raise SimulationError(f"{obj.id}: no builder for shape {obj.shape!r}")


def _cup_parts(obj: SceneObject) -> list[Part]:
    """A floor disc, a ring of wall segments (so a finger fits inside) and a side handle."""
    w, _, h = obj.size
    r, t = w / 2, min(obj.wall, 0.006)
    parts: list[Part] = [("cyl", (r, t), (0, 0, -h / 2 + t / 2), 0.0)]
    seg = 2 * r * math.tan(math.pi / _CUP_SEGMENTS) + 0.002
    for k in range(_CUP_SEGMENTS):
        a = 2 * math.pi * k / _CUP_SEGMENTS
        rc = r - t / 2
        parts.append(("box", (t / 2, seg / 2, h / 2), (rc * math.cos(a), rc * math.sin(a), 0), a))
    parts.append(("box", (0.012, 0.004, 0.03), (0, -r - 0.012, 0), 0.0))  # handle, on the -y side
    return parts


def _shapes(client: Any, parts: list[Part], rgba: tuple[float, ...]) -> tuple[int, int]:
    kinds, dims, centres, orns = [], [], [], []
    for kind, dim, centre, yaw in parts:
        kinds.append(pybullet.GEOM_BOX if kind == "box" else pybullet.GEOM_CYLINDER)
        dims.append(dim)
        centres.append(list(centre))
        orns.append(matrix_to_quat(rotation_z(yaw)).tolist())
    if len(parts) == 1:
        kind, dim = kinds[0], dims[0]
        kw = {"halfExtents": list(dim)} if kind == pybullet.GEOM_BOX else {"radius": dim[0]}
        col = client.createCollisionShape(kind, **kw, **({} if kind == pybullet.GEOM_BOX else {"height": dim[1]}))
        vis = client.createVisualShape(kind, **kw, **({} if kind == pybullet.GEOM_BOX else {"length": dim[1]}),
                                       rgbaColor=list(rgba))
        return col, vis
    half = [list(d) if k == pybullet.GEOM_BOX else [0, 0, 0] for k, d in zip(kinds, dims)]
    radii = [d[0] if k == pybullet.GEOM_CYLINDER else 0.0 for k, d in zip(kinds, dims)]
    lengths = [d[1] if k == pybullet.GEOM_CYLINDER else 0.0 for k, d in zip(kinds, dims)]
    col = client.createCollisionShapeArray(shapeTypes=kinds, halfExtents=half, radii=radii, lengths=lengths,
                                           collisionFramePositions=centres, collisionFrameOrientations=orns)
    vis = client.createVisualShapeArray(shapeTypes=kinds, halfExtents=half, radii=radii, lengths=lengths,
                                        visualFramePositions=centres, visualFrameOrientations=orns,
                                        rgbaColors=[list(rgba)] * len(parts))
    return col, vis


def build_object(client: Any, obj: SceneObject) -> int:
    """Create ``obj`` in ``client`` with its physical properties and its tag; the body id."""
    rgba = COLOURS.get((obj.colour or "").lower(), _DEFAULT_RGBA)
    # the lip under a tag is drawn, not simulated: as a collision part it changed the box's
    # contacts with the right arm during the pick, and the glass then fell over when placed on
    # ST1 (2 of 2 demo runs; without it 2 of 2 served)
    col, _ = _shapes(client, _body_parts(obj), rgba)
    _, vis = _shapes(client, _parts(obj), rgba)
    if col < 0 or vis < 0:
        raise SimulationError(f"{obj.id}: pybullet could not create its shapes")
    w, d, h = obj.size
    link_pos, link_orn = tag_link_pose(obj.tag_offset, obj.tag_normal, h)
    x, y, z = obj.position
    tag = tag_visual(client, obj.tag, obj.tag_size)
    body = client.createMultiBody(
        baseMass=obj.mass, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
        basePosition=[x, y, z + h / 2], baseOrientation=matrix_to_quat(rotation_z(obj.yaw)).tolist(),
        linkMasses=[0.0], linkCollisionShapeIndices=[-1], linkVisualShapeIndices=[tag],
        linkPositions=[link_pos], linkOrientations=[link_orn],
        linkInertialFramePositions=[[0, 0, 0]], linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0], linkJointTypes=[pybullet.JOINT_FIXED], linkJointAxis=[[0, 0, 1]])
    if body < 0:
        raise SimulationError(f"{obj.id}: pybullet could not create its body")
    client.changeDynamics(body, -1, lateralFriction=obj.friction, restitution=obj.restitution,
                          linearDamping=obj.damping, angularDamping=obj.damping,
                          rollingFriction=0.0005, spinningFriction=0.001)
    return body
