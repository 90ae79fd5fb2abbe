"""``pmk inspect FILE --foxglove OUT.mcap``: a recording as Foxglove shows it — each agent's
beliefs in 3D, the frames, the images the agents perceived (recorded with ``pmk record
--frames``), the plan's progress as Log, the answers and the plots — rebuilt from the knowledge
traffic by the same pipeline as the live view (pmk_net/view/feed.py), on the well-known
schemas (foxglove.SceneUpdate, FrameTransforms, CompressedImage, ImageAnnotations, Log).

The simulator's ground truth is not in a recording, so the export has no ``/truth``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pmk_net.recording.load import Recording
from pmk_net.transport import keys

__all__ = ["export", "Exported"]


@dataclass
class Exported:
    """What an export wrote: the scene at the end of each beliefs topic, and the counts."""

    path: str
    frames: int = 0
    rejected: int = 0
    scenes: dict[str, Any] = field(default_factory=dict)  # topic -> Beliefs at the end


def export(rec: Recording, path: str | Path, *, ontology: Any = None) -> Exported:
    """Write the Foxglove MCAP of ``rec`` to ``path`` (replacing it)."""
    import foxglove

    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.view.channels import Views
    from pmk_net.view.feed import Feed

    ctx = foxglove.Context()
    out = Exported(str(path))
    writer = foxglove.open_mcap(str(path), allow_overwrite=True, context=ctx)
    try:
        feed = Feed(rec.world, Views(ctx), ontology if ontology is not None else load_ontology())
        for e in rec.entries:
            feed.advance(e.log_time)
            feed.take(e)
            out.frames += e.kind == keys.FRAMES
        end = max(rec.end, feed.next_tick or 0)
        for topic in feed.topics:
            out.scenes[topic] = feed.draw(topic, end)
        out.rejected = feed.rejected
        writer.write_metadata("pmk-export", {"source": rec.path, "world": rec.world,
                                             "messages": str(len(rec.entries)), "frames": str(out.frames)})
    finally:
        writer.close()
    return out
