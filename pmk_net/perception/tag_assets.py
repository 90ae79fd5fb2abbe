"""Generate the fiducial tag textures and quads that pmk_net.sim renders (run once, committed).

Each tag id gets ``tag<id>.png`` (the AprilTag 36h11 marker with a one-cell white margin),
``tag<id>.mtl`` and ``tag<id>.obj``: a quad in the z = 0 plane facing +z whose black square
is 1 m across (scale it by the tag size), image top towards +y, image right towards +x, so
that the marker frame OpenCV reports equals the frame of the quad.

    python tools/make_assets.py            # writes pmk_net/sim/assets/tags/ and yumi.urdf
"""

from __future__ import annotations

from pathlib import Path

import cv2

from pmk_net.perception.family import HALF_QUAD, tag_image

__all__ = ["write_tag_assets", "TAG_IDS", "ASSET_DIR"]

TAG_IDS = range(32)
ASSET_DIR = Path(__file__).resolve().parent.parent / "sim" / "assets" / "tags"


def _obj_text(tag_id: int) -> str:
    h = HALF_QUAD
    return "\n".join([
        f"# tag {tag_id}: AprilTag 36h11 quad, black square 1 m across; scale by the tag size",
        f"mtllib tag{tag_id}.mtl",
        f"v {-h} {-h} 0", f"v {h} {-h} 0", f"v {h} {h} 0", f"v {-h} {h} 0",
        "vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1",
        "vn 0 0 1",
        f"usemtl tag{tag_id}",
        "f 1/1/1 2/2/1 3/3/1", "f 1/1/1 3/3/1 4/4/1", "",
    ])


def _mtl_text(tag_id: int) -> str:
    return "\n".join([
        f"newmtl tag{tag_id}", "Ka 1 1 1", "Kd 1 1 1", "Ks 0 0 0", "Ns 1", "illum 1",
        f"map_Kd tag{tag_id}.png", "",
    ])


def write_tag_assets(out: Path = ASSET_DIR, ids: range = TAG_IDS) -> list[Path]:
    """Write png/mtl/obj for every id in ``ids`` into ``out``; return the files written."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for i in ids:
        png = out / f"tag{i}.png"
        rgb = cv2.cvtColor(tag_image(i), cv2.COLOR_GRAY2BGRA)
        cv2.imwrite(str(png), rgb, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        (out / f"tag{i}.mtl").write_text(_mtl_text(i))
        (out / f"tag{i}.obj").write_text(_obj_text(i))
        written += [png, out / f"tag{i}.mtl", out / f"tag{i}.obj"]
    return written
