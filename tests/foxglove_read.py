"""Reading a Foxglove export back as any MCAP tool would: every message decoded through the
schema embedded in the file (protobuf, or JSON), transforms resolved at a message's own
timestamp, and the last scene of a topic drawn from top (to look at it)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoders


class _JsonDecoders:
    """mcap's decoder factory protocol, for JSON channels with a JSON schema."""

    def decoder_for(self, message_encoding: str, schema: Any) -> Callable[[bytes], Any] | None:
        if message_encoding != "json" or schema is None or schema.encoding != "jsonschema":
            return None
        json.loads(schema.data)  # the schema itself must be JSON
        return lambda data: json.loads(data)


def ns(ts: Any) -> int:
    return ts.seconds * 1_000_000_000 + ts.nanos


@dataclass
class Export:
    """Every decoded message by topic: (log_time, schema name, message)."""

    topics: dict[str, list[tuple[int, str, Any]]] = field(default_factory=dict)
    tf: list[tuple[int, str, str, Any]] = field(default_factory=list)  # (stamp, parent, child, transform)

    def schemas(self) -> set[str]:
        return {s for items in self.topics.values() for _, s, _ in items}

    def last(self, topic: str) -> Any:
        return self.topics[topic][-1][2]

    def reaches_world(self, frame: str, at: int) -> bool:
        """Whether ``frame`` reaches ``world`` through transforms stamped at or before ``at``."""
        seen = set()
        while frame != "world":
            if frame in seen:
                return False
            seen.add(frame)
            parents = [(t, p) for t, p, c, _ in self.tf if c == frame and t <= at]
            if not parents:
                return False
            frame = max(parents)[1]
        return True

    def world_pose(self, frame: str, at: int) -> Any:
        """``frame``'s 4x4 pose in ``world``: its chain of the latest transforms stamped by ``at``."""
        import numpy as np

        from pmk_net.geometry import quat_to_matrix, transform
        T = np.eye(4)
        while frame != "world":
            _, parent, _, tf = max((x for x in self.tf if x[2] == frame and x[0] <= at), key=lambda x: x[0])
            r, t = tf.rotation, tf.translation
            T = transform(quat_to_matrix([r.x, r.y, r.z, r.w]), [t.x, t.y, t.z]) @ T
            frame = parent
        return T


def read_export(path: str | Path) -> Export:
    out = Export()
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[ProtobufDecoders(), _JsonDecoders()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.topics.setdefault(channel.topic, []).append((message.log_time, schema.name, decoded))
            if schema.name == "foxglove.FrameTransforms":
                out.tf += [(ns(t.timestamp), t.parent_frame_id, t.child_frame_id, t) for t in decoded.transforms]
    return out


def top_view(scene: Any, path: str | Path, title: str) -> Path:
    """The entities of one decoded SceneUpdate drawn from above (x right, y up)."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    fig, ax = plt.subplots(figsize=(8, 7))
    for e in scene.entities:
        if e.frame_id != "world":
            continue
        for c in e.cubes:
            p, s, col = c.pose.position, c.size, c.color
            ax.add_patch(Rectangle((p.x - s.x / 2, p.y - s.y / 2), s.x, s.y, fc=(col.r, col.g, col.b, col.a), ec="k", lw=0.5))
        for c in e.cylinders:
            p, s, col = c.pose.position, c.size, c.color
            ax.add_patch(Circle((p.x, p.y), s.x / 2, fc=(col.r, col.g, col.b, max(col.a, 0.3)), ec="k", lw=0.5))
        for a in e.arrows:
            p = a.pose.position
            ax.plot([p.x], [p.y], ".", color="grey", ms=2)
        for t in e.texts:
            if e.id.startswith(("relation/",)):
                continue
            ax.text(t.pose.position.x, t.pose.position.y, t.text, fontsize=6, ha="center")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.margins(0.1)
    ax.grid(True, lw=0.3)
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
