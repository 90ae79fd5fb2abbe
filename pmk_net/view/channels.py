"""The views as Foxglove messages, on the channels of one ``foxglove.Context``: the same channels
go to an MCAP file (``pmk inspect --foxglove``) and to the WebSocket (``pmk view``).

    /beliefs/<agent>  foxglove.SceneUpdate   what <agent>'s replica holds (its last digest; its own graph to its last delta)
    /beliefs          foxglove.SceneUpdate   everything the traffic held (the viewer's replica)
    /truth            foxglove.SceneUpdate   the simulator's ground truth (live only; comparison)
    /tf               foxglove.FrameTransforms  world -> robot bases -> arms' tool points, cameras
    /camera/<agent>/<camera>/image|annotations|calibration   what each agent perceived
    /log              foxglove.Log           each step's start and outcome, task status, holds,
                                             answers with their explanations, membership
    /answers, /stats/...  JSON               query answers with explanations; plots

Message objects of the SDK have no getters: everything is built here, at the boundary.
"""

from __future__ import annotations

import json
import math
import zlib
from typing import Any, Iterable

import foxglove
from foxglove import channels as fc
from foxglove import messages as fm

from pmk_net.geometry import matrix_to_quat
from pmk_net.view.model import Beliefs, Thing
from pmk_net.wire.frames import PerceivedFrame

__all__ = ["Views", "WORLD", "STALE_S", "colour_of", "SCHEMAS"]

WORLD = "world"
#: a thing not seen for this long is drawn faded
STALE_S = 10.0
_PALETTE = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.58, 0.4, 0.74),
            (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81)]
_LEVELS = {"debug": fm.LogLevel.Debug, "info": fm.LogLevel.Info, "warning": fm.LogLevel.Warning,
           "error": fm.LogLevel.Error}
_NUM = {"type": "number"}
SCHEMAS: dict[str, dict[str, Any]] = {
    "pmk.DeltaStat": {"type": "object", "required": ["agent", "seq", "latency_ms", "triples"],
                      "properties": {"agent": {"type": "string"}, "seq": {"type": "integer"},
                                     "latency_ms": _NUM, "triples": {"type": "integer"}}},
    "pmk.Rates": {"type": "object", "description": "deltas/s per agent over the last second",
                  "additionalProperties": _NUM},
    "pmk.Digests": {"type": "object", "required": ["agree", "agents"],
                    "properties": {"agree": {"type": "integer", "description": "1 when every agent's last digest is the same"},
                                   "agents": {"type": "object", "additionalProperties": {"type": "integer"}}}},
    "pmk.Answer": {"type": "object", "required": ["agent", "predicate", "args"],
                   "properties": {"agent": {"type": "string"}, "predicate": {"type": "string"},
                                  "args": {"type": "object"}, "answers": {"type": "array"},
                                  "explanation": {"type": "array", "items": {"type": "string"}},
                                  "error": {"type": "object"}, "duration_ms": _NUM}},
}


def colour_of(writer: str | None) -> tuple[float, float, float]:
    """A writer's colour: the same on every run (crc32, not Python's salted hash)."""
    if not writer:
        return (0.6, 0.6, 0.6)
    return _PALETTE[zlib.crc32(writer.encode()) % len(_PALETTE)]


def _ts(ns: int) -> fm.Timestamp:
    return fm.Timestamp(int(ns) // 1_000_000_000, int(ns) % 1_000_000_000)


def _quat_z(yaw: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _quat(R: Any) -> fm.Quaternion:
    x, y, z, w = (float(v) for v in matrix_to_quat(R))
    return fm.Quaternion(x=x, y=y, z=z, w=w)


def _pose(xyz: Iterable[float], q: fm.Quaternion | None = None) -> fm.Pose:
    x, y, z = (float(v) for v in xyz)
    return fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=q or fm.Quaternion(w=1.0))


def _colour(rgb: tuple[float, float, float], a: float) -> fm.Color:
    return fm.Color(r=rgb[0], g=rgb[1], b=rgb[2], a=a)


class Views:
    """``Views(foxglove.Context())``; every method logs at ``t`` (ns) on its channels."""

    def __init__(self, ctx: foxglove.Context) -> None:
        self.ctx = ctx
        self._scenes: dict[str, Any] = {}
        self._json: dict[str, foxglove.Channel] = {}
        self._cams: dict[str, tuple[Any, Any, Any]] = {}
        self.tf = fc.FrameTransformsChannel("/tf", context=ctx)
        self.logs = fc.LogChannel("/log", context=ctx)

    # --- 3D -------------------------------------------------------------------------------
    def scene(self, topic: str, b: Beliefs, t: int, now: int | None = None) -> int:
        """Replace the scene on ``topic`` by ``b`` (stamped ``t``; staleness judged at ``now``);
        the number of entities."""
        ch = self._scenes.get(topic)
        if ch is None:
            ch = self._scenes[topic] = fc.SceneUpdateChannel(topic, context=self.ctx)
        now = t if now is None else now
        entities = [self._thing(th, t, now) for th in b.things]
        by_name = {th.name: th for th in b.things}
        for r in b.regions:
            colour = (0.85, 0.2, 0.2) if r.occupied_by else (0.2, 0.75, 0.3)
            label = f"{r.name}: " + (f"occupied by {', '.join(r.occupied_by)}" if r.occupied_by else "free")
            cx, cy, top = r.centre
            entities.append(fm.SceneEntity(
                timestamp=_ts(t), frame_id=WORLD, id=f"region/{r.name}",
                metadata=[fm.KeyValuePair(key="free", value=str(r.free).lower())],
                cubes=[fm.CubePrimitive(pose=_pose((cx, cy, top + 0.002)), size=fm.Vector3(x=r.size[0], y=r.size[1], z=0.004),
                                        color=_colour(colour, 0.45))],
                texts=[fm.TextPrimitive(pose=_pose((cx, cy, top + 0.01)), billboard=True, font_size=11.0,
                                        scale_invariant=True, color=_colour(colour, 1.0), text=label)]))
        for rel in b.relations:
            a, o = by_name.get(rel.subject), by_name.get(rel.object)
            if a is None or o is None:
                continue
            entities.append(self._arrow(rel.subject, rel.relation, rel.object, a, o, t))
        if b.customer is not None:
            x, y, z = b.customer
            entities.append(fm.SceneEntity(
                timestamp=_ts(t), frame_id=WORLD, id="customer",
                cylinders=[fm.CylinderPrimitive(pose=_pose((x, y, z + 0.85)), size=fm.Vector3(x=0.4, y=0.4, z=1.7),
                                                bottom_scale=1.0, top_scale=1.0, color=_colour((0.9, 0.8, 0.5), 0.25))],
                texts=[fm.TextPrimitive(pose=_pose((x, y, z + 1.8)), billboard=True, font_size=12.0,
                                        scale_invariant=True, color=_colour((0.9, 0.8, 0.5), 1.0), text="customer")]))
        for base in b.robots:
            entities.append(fm.SceneEntity(
                timestamp=_ts(t), frame_id=base.name, id=f"robot/{base.name}",
                texts=[fm.TextPrimitive(pose=_pose((0, 0, 0.05)), billboard=True, font_size=13.0, scale_invariant=True,
                                        color=_colour(colour_of(base.name), 1.0), text=base.name)]))
        for tool in b.tools:  # where the robot says its hand is (its frame is on /tf)
            colour = colour_of(tool.robot)
            label = tool.frame.rsplit("/", 1)[-1] + (f" holding {tool.holds}" if tool.holds else "")
            q = fm.Quaternion(x=tool.quat[0], y=tool.quat[1], z=tool.quat[2], w=tool.quat[3])
            entities.append(fm.SceneEntity(
                timestamp=_ts(t), frame_id=WORLD, id=f"tool/{tool.frame}",
                metadata=[fm.KeyValuePair(key="arm", value=tool.arm), fm.KeyValuePair(key="holds", value=tool.holds or "")],
                spheres=[fm.SpherePrimitive(pose=_pose(tool.position, q), size=fm.Vector3(x=0.03, y=0.03, z=0.03),
                                            color=_colour(colour, 0.9))],
                texts=[fm.TextPrimitive(pose=_pose((tool.position[0], tool.position[1], tool.position[2] + 0.05)),
                                        billboard=True, font_size=11.0, scale_invariant=True,
                                        color=_colour(colour, 1.0), text=label)]))
        deletion = fm.SceneEntityDeletion(timestamp=_ts(t), type=fm.SceneEntityDeletionType.All)
        ch.log(fm.SceneUpdate(deletions=[deletion], entities=entities), log_time=t)
        return len(entities)

    def _thing(self, th: Thing, t: int, now: int) -> fm.SceneEntity:
        stale = th.seen_ns is not None and (now - th.seen_ns) / 1e9 > STALE_S
        colour = _colour(colour_of(th.writer), 0.3 if stale else 0.8)
        pose = _pose(th.centre, _quat_z(th.yaw))
        size = fm.Vector3(x=th.size[0], y=th.size[1], z=th.size[2])
        label = th.name + (f" (held by {th.held_by})" if th.held_by else "") + (" · stale" if stale else "")
        meta = [fm.KeyValuePair(key="iri", value=th.iri), fm.KeyValuePair(key="class", value=th.cls),
                fm.KeyValuePair(key="writer", value=th.writer or ""), fm.KeyValuePair(key="stale", value=str(stale).lower())]
        shape = {"cylinders": [fm.CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=colour)]} \
            if th.round else {"cubes": [fm.CubePrimitive(pose=pose, size=size, color=colour)]}
        x, y, z = th.centre
        text = fm.TextPrimitive(pose=_pose((x, y, z + th.size[2] / 2 + 0.03)), billboard=True, font_size=12.0,
                                scale_invariant=True, color=_colour(colour_of(th.writer), 1.0), text=label)
        return fm.SceneEntity(timestamp=_ts(t), frame_id=WORLD, id=th.name, metadata=meta, texts=[text], **shape)

    def _arrow(self, s: str, rel: str, o: str, a: Thing, b: Thing, t: int) -> fm.SceneEntity:
        start = [a.centre[0], a.centre[1], a.centre[2] + a.size[2] / 2]
        end = [b.centre[0], b.centre[1], b.centre[2] + b.size[2] / 2]
        d = [e - s_ for e, s_ in zip(end, start)]
        n = math.sqrt(sum(v * v for v in d)) or 1e-6
        yaw, pitch = math.atan2(d[1], d[0]), -math.asin(max(-1.0, min(1.0, d[2] / n)))
        cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
        q = fm.Quaternion(x=-sy * sp, y=cy * sp, z=sy * cp, w=cy * cp)  # yaw about z after pitch about y
        head = min(0.03, n / 3)
        mid = [(u + v) / 2 for u, v in zip(start, end)]
        grey = (0.95, 0.95, 0.95)
        return fm.SceneEntity(
            timestamp=_ts(t), frame_id=WORLD, id=f"relation/{s}/{rel}/{o}",
            arrows=[fm.ArrowPrimitive(pose=_pose(start, q), shaft_length=max(n - head, 1e-3), shaft_diameter=0.004,
                                      head_length=head, head_diameter=0.012, color=_colour(grey, 0.7))],
            texts=[fm.TextPrimitive(pose=_pose((mid[0], mid[1], mid[2] + 0.02)), billboard=True, font_size=10.0,
                                    scale_invariant=True, color=_colour(grey, 0.9), text=rel)])

    def truth(self, truth: dict[str, Any], t: int) -> None:
        """The simulator's boxes, grey, on their own topic (for comparison only)."""
        ch = self._scenes.get("/truth")
        if ch is None:
            ch = self._scenes["/truth"] = fc.SceneUpdateChannel("/truth", context=self.ctx)
        entities = []
        for oid, o in sorted(truth.get("objects", {}).items()):
            lo, hi = o["aabb"]
            centre = [(a + b) / 2 for a, b in zip(lo, hi)]
            entities.append(fm.SceneEntity(
                timestamp=_ts(t), frame_id=WORLD, id=f"truth/{oid}",
                cubes=[fm.CubePrimitive(pose=_pose(centre), size=fm.Vector3(x=hi[0] - lo[0], y=hi[1] - lo[1], z=hi[2] - lo[2]),
                                        color=_colour((0.7, 0.7, 0.7), 0.25))]))
        deletion = fm.SceneEntityDeletion(timestamp=_ts(t), type=fm.SceneEntityDeletionType.All)
        ch.log(fm.SceneUpdate(deletions=[deletion], entities=entities), log_time=t)

    # --- frames ---------------------------------------------------------------------------
    def transforms(self, items: list[tuple[str, str, Any]], t: int, log_time: int | None = None) -> None:
        """``(parent, child, T)`` with T a 4x4 parent->child pose (numpy), stamped ``t``."""
        out = [fm.FrameTransform(timestamp=_ts(t), parent_frame_id=p, child_frame_id=c,
                                 translation=fm.Vector3(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                                 rotation=_quat(T[:3, :3])) for p, c, T in items]
        if out:
            self.tf.log(fm.FrameTransforms(transforms=out), log_time=log_time if log_time is not None else t)

    # --- images ---------------------------------------------------------------------------
    def frame(self, f: PerceivedFrame, frame_id: str, log_time: int) -> None:
        """The image, its detections and its calibration, all stamped with the capture time."""
        base = f"/camera/{f.agent}/{f.camera}"
        chans = self._cams.get(base)
        if chans is None:
            chans = self._cams[base] = (fc.CompressedImageChannel(base + "/image", context=self.ctx),
                                        fc.ImageAnnotationsChannel(base + "/annotations", context=self.ctx),
                                        fc.CameraCalibrationChannel(base + "/calibration", context=self.ctx))
        image, notes, calib = chans
        ts = _ts(f.time_ns)
        image.log(fm.CompressedImage(timestamp=ts, frame_id=frame_id, data=f.data, format=f.format), log_time=log_time)
        green, yellow, red = _colour((0.1, 0.9, 0.1), 1.0), _colour((1.0, 0.9, 0.1), 1.0), _colour((1.0, 0.3, 0.3), 1.0)
        points = [fm.PointsAnnotation(timestamp=ts, type=fm.PointsAnnotationType.LineLoop, outline_color=green,
                                      thickness=2.0, points=[fm.Point2(x=u, y=v) for u, v in tag.corners])
                  for tag in f.tags]
        texts = [fm.TextAnnotation(timestamp=ts, position=fm.Point2(x=min(u for u, _ in tag.corners),
                                                                    y=min(v for _, v in tag.corners) - 4),
                                   text=f"{tag.tag} {tag.iri.rsplit('#', 1)[-1].rsplit('/', 1)[-1] if tag.iri else ''}".strip(),
                                   font_size=12.0, text_color=yellow, background_color=_colour((0, 0, 0), 0.6))
                 for tag in f.tags]
        texts += [fm.TextAnnotation(timestamp=ts, position=fm.Point2(x=4, y=f.height - 8 - 16 * k),
                                    text=f"tag {r.tag}: {r.reason}", font_size=11.0, text_color=red,
                                    background_color=_colour((0, 0, 0), 0.6)) for k, r in enumerate(f.rejected)]
        notes.log(fm.ImageAnnotations(timestamp=ts, points=points, texts=texts), log_time=log_time)
        K = list(f.K)
        calib.log(fm.CameraCalibration(timestamp=ts, frame_id=frame_id, width=f.width, height=f.height,
                                       distortion_model="plumb_bob", D=[0.0] * 5, K=K,
                                       R=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0],
                                       P=[K[0], K[1], K[2], 0.0, K[3], K[4], K[5], 0.0, 0.0, 0.0, 1.0, 0.0]),
                  log_time=log_time)

    # --- text and numbers -----------------------------------------------------------------
    def log(self, t: int, name: str, message: str, level: str = "info") -> None:
        self.logs.log(fm.Log(timestamp=_ts(t), level=_LEVELS[level], name=name, message=message), log_time=t)

    def json(self, topic: str, schema: str, msg: dict[str, Any], t: int) -> None:
        ch = self._json.get(topic)
        if ch is None:
            body = {"title": schema, **SCHEMAS[schema]}
            ch = self._json[topic] = foxglove.Channel(
                topic, schema=foxglove.Schema(name=schema, encoding="jsonschema", data=json.dumps(body).encode()),
                message_encoding="json", context=self.ctx)
        ch.log(json.dumps(msg, allow_nan=False, default=str).encode(), log_time=t)
