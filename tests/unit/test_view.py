"""The Foxglove view on generated layouts: the export of a recorded run decodes through the
schemas embedded in the file; each entity stands at the geometry the layout was made with;
frames reach the world at their timestamps; images and their annotations share a timestamp;
bad traffic is logged and changes nothing; the perceived-frame record's codec."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from pmk_net.errors import ProtocolError
from pmk_net.geometry import rotation_z, transform
from pmk_net.recording.foxglove import export
from pmk_net.recording.load import Recording
from pmk_net.recording.mcapio import RecordingWriter, read_all
from pmk_net.transport import keys
from pmk_net.view import LAYOUT
from pmk_net.wire.frames import PerceivedFrame, Rejected, TagOutline
from tests.foxglove_read import ns, read_export
from tests.view_layouts import random_layout, write_run


def _frame(world_agent: str, mount: str, base: tuple, seed: int) -> tuple[PerceivedFrame, np.ndarray]:
    """A real JPEG of a random picture, a camera 1 m above the base looking down."""
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    ok, jpeg = cv2.imencode(".jpg", rgb)
    assert ok
    c2w = transform(rotation_z(0.3) @ np.diag([1.0, -1.0, -1.0]), [base[0], base[1], 1.0])
    corners = ((10.0, 10.0), (30.0, 10.0), (30.0, 30.0), (10.0, 30.0))
    f = PerceivedFrame(agent=world_agent, camera="HeadCam", sensor="urn:x:HeadCam", mount=mount,
                       time_ns=1_800_000_000_500_000_000 + seed, width=64, height=48,
                       K=(50.0, 0, 32, 0, 50.0, 24, 0, 0, 1), camera2world=tuple(c2w.ravel()),
                       data=jpeg.tobytes(), tags=(TagOutline(tag=5, corners=corners, iri="urn:x:can"),),
                       rejected=(Rejected(tag=9, reason="out of range"),))
    return f, c2w


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_the_export_shows_each_generated_layout_at_its_own_geometry(tmp_path, seed):
    layout = random_layout(seed, n=3 + seed % 3)
    frame, c2w = _frame("tiago", "tiago", layout.base, seed)
    write_run(tmp_path / "run.mcap", layout, frames=[frame.to_msgpack()])
    done = export(Recording.load(tmp_path / "run.mcap"), tmp_path / "fox.mcap")
    fx = read_export(tmp_path / "fox.mcap")
    assert {"foxglove.SceneUpdate", "foxglove.FrameTransforms", "foxglove.CompressedImage",
            "foxglove.ImageAnnotations", "foxglove.CameraCalibration", "foxglove.Log", "pmk.DeltaStat",
            "pmk.Digests", "pmk.Rates"} <= fx.schemas()
    for topic in ("/beliefs", "/beliefs/tiago"):
        scene = fx.last(topic)
        ents = {e.id: e for e in scene.entities}
        assert {o.name for o in layout.objects} == {i for i in ents if "/" not in i}
        for o in layout.objects:
            e = ents[o.name]
            prim = (e.cylinders if o.round else e.cubes)[0]
            assert (prim.pose.position.x, prim.pose.position.y, prim.pose.position.z) == pytest.approx(o.centre, abs=1e-9)
            assert (prim.size.x, prim.size.y, prim.size.z) == pytest.approx(o.size, abs=1e-9)
            q = prim.pose.orientation
            yaw = 2 * math.atan2(q.z, q.w)
            assert math.cos(yaw - (0.0 if o.round else o.yaw)) == pytest.approx(1.0, abs=1e-9)
            meta = {kv.key: kv.value for kv in e.metadata}
            assert meta["writer"] == "tiago" and meta["iri"].endswith("/" + o.name)
        assert done.scenes[topic].thing(layout.objects[0].name) is not None
    # the table's placement regions lie on its top, and those under an object are occupied
    regions = [e for e in fx.last("/beliefs").entities if e.id.startswith("region/")]
    assert regions and all(r.cubes[0].pose.position.z == pytest.approx(0.765 + 0.002) for r in regions)
    for topic, items in fx.topics.items():
        for _, schema, m in items:
            if schema == "foxglove.SceneUpdate":
                assert all(fx.reaches_world(e.frame_id, ns(e.timestamp)) for e in m.entities), topic
    # the frame: image and annotations at the capture time, its camera where the record put it
    (_, _, image), = fx.topics["/camera/tiago/HeadCam/image"]
    (_, _, notes), = fx.topics["/camera/tiago/HeadCam/annotations"]
    assert ns(image.timestamp) == ns(notes.timestamp) == frame.time_ns and image.format == "jpeg"
    assert cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR).shape == (48, 64, 3)
    assert [(p.x, p.y) for p in notes.points[0].points] == list(frame.tags[0].corners)
    assert "out of range" in " ".join(t.text for t in notes.texts)
    assert fx.reaches_world(image.frame_id, frame.time_ns)
    chain = fx.world_pose(image.frame_id, frame.time_ns)
    assert np.allclose(chain, c2w, atol=1e-9)  # world -> tiago's base -> camera is the camera's pose


def test_bad_traffic_is_logged_and_changes_nothing(tmp_path):
    layout = random_layout(7)
    items = write_run(tmp_path / "good.mcap", layout)
    w = RecordingWriter(tmp_path / "bad.mcap", world=layout.world)
    for t, key, payload, kind in items:
        w.write(key, payload, t, kind)
    t = items[-1][0]
    w.write(keys.delta(layout.world, "tiago"), b"\x93junk", t + 1)
    w.write(keys.frames(layout.world, "tiago"), b"not a frame", t + 2)
    w.write(keys.delta(layout.world, "yumi"), items[2][2], t + 3)  # tiago's delta on yumi's key
    w.finish()
    good = read_export(_exported(tmp_path, "good"))
    bad = read_export(_exported(tmp_path, "bad"))
    strip = lambda fx: sorted((e.id, str(e.cubes), str(e.cylinders)) for e in fx.last("/beliefs").entities)
    assert strip(bad) == strip(good)
    warnings = [m.message for _, _, m in bad.topics["/log"] if "rejected" in m.message]
    assert len(warnings) == 3 and any("on the key of yumi" in m for m in warnings)


def _exported(tmp_path, name: str):
    out = tmp_path / f"{name}.fox.mcap"
    export(Recording.load(tmp_path / f"{name}.mcap"), out)
    return out


def test_the_recorded_frames_key_is_not_knowledge(tmp_path):
    layout = random_layout(5)
    frame, _ = _frame("tiago", "world", layout.base, 5)
    write_run(tmp_path / "run.mcap", layout, frames=[frame.to_msgpack()])
    entries, _ = read_all(tmp_path / "run.mcap")
    assert [e.kind for e in entries if "/frames/" in e.key] == [keys.FRAMES]
    rec = Recording.load(tmp_path / "run.mcap")
    assert rec.rejected == [] and rec.others == 1  # a replica's rebuild neither takes nor rejects it


def test_a_frame_record_round_trips_and_a_bad_one_names_its_field():
    f, _ = _frame("yumi", "world", (0, 0, 0, 0), 1)
    assert PerceivedFrame.from_msgpack(f.to_msgpack()) == f
    import msgpack
    wire = msgpack.unpackb(f.to_msgpack(), raw=False)
    for field, value, words in [("width", 0, "size must be positive"), ("K", [1, 2], "'K' must be 9"),
                                ("data", b"", "'data' is empty"), ("format", "bmp", "not one of"),
                                ("camera2world", [float("nan")] * 16, "16 finite"), ("v", 2, "version")]:
        bad = dict(wire, **{field: value})
        with pytest.raises(ProtocolError, match=words):
            PerceivedFrame.from_msgpack(msgpack.packb(bad, use_bin_type=True))


def test_the_shipped_layout_opens_the_3d_image_log_and_plot_panels():
    import json
    layout = json.loads(LAYOUT.read_text())
    kinds = {k.split("!")[0] for k in layout["configById"]}
    assert {"3D", "Image", "RosOut", "Plot"} <= kinds

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
