"""Perceived poses of every tagged object in a scene against the simulator's ground truth.

For each renderer available (TinyRenderer, EGL) and two resolutions, every camera of the world
renders one frame; the tags it sees are turned into object poses exactly as the agents do
(images only), and then — here, in the benchmark — compared with the true poses. Prints
position error p50 / p90 / max, yaw error, the same for objects near 1 m, and the time per
frame, with TinyRenderer at the first resolution as the baseline of the timing ratios. Besides
the scene's own cameras, a ring of virtual cameras 1 m from the table gives many views at the
distance the aim is stated for (<= 5 mm p50 at 1 m).

    .venv/bin/python bench/perception.py [--scene scenes/ioclab.toml] [--sizes 640x480,1024x768,512x384@2]
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _fov(world, cam: str) -> float:
    if cam in world.fixed_cameras:
        return world.fixed_cameras[cam].fov
    return next(r.cameras[cam] for r in world.robots.values() if cam in r.cameras).fov


def ring(target, distance: float, n: int) -> list:
    """``n`` camera poses ``distance`` from ``target``, around it at 50-75° elevation."""
    from pmk_net.geometry import look_at
    poses = []
    for k in range(n):
        az, el = 2 * math.pi * k / n + 0.3, math.radians(50 + 25 * (k % 2))
        eye = np.asarray(target) + distance * np.array(
            [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        poses.append(look_at(eye, target))
    return poses


def run_one(scene_path: str, renderer: str, width: int, height: int, repeats: int,
            supersample: int = 1, views: int = 8, align: bool = False) -> dict:
    """One renderer and size, in its own process (EGL is loaded per process, before bodies)."""
    from pmk_net.perception import Sensor, TagDetector, TaggedObject, observe
    from pmk_net.sim.camera import render
    from pmk_net.sim.scene import load_scene
    from pmk_net.sim.world import World
    from pmk_net.vocab import individual

    scene = load_scene(scene_path)
    objects = [TaggedObject(tag=o.tag, iri=individual(scene.world, o.id), class_iri=o.class_iri,
                            tag_size=o.tag_size, tag_offset=o.tag_offset, size=o.size,
                            shape=o.shape, tag_normal=o.tag_normal) for o in scene.objects]
    detector = TagDetector(align=align)
    rows, render_s, perceive_s, rejected = [], [], [], []
    with World(scene, renderer=renderer) as world:
        truth = world.ground_truth()["objects"]
        for cam in world.camera_ids():
            sensor = Sensor(iri=individual(scene.world, cam), algorithm="bench", min_range=0.1,
                            max_range=5.0)
            for _ in range(repeats):
                t0 = time.perf_counter()
                frame = render(world.client, world.camera2world(cam), width=width,
                               height=height, fov_y_deg=_fov(world, cam), camera=sensor.iri,
                               near=0.05, far=5.0, renderer=renderer, supersample=supersample)
                t1 = time.perf_counter()
                result = observe(frame, detector, objects, sensor)
                t2 = time.perf_counter()
                render_s.append(t1 - t0)
                perceive_s.append(t2 - t1)
            rejected += [f"{cam}: tag {r.tag_id} {r.reason}" for r in result.rejected]
            rows += _compare(cam, result.observations, truth)
        # views from a ring of virtual cameras 1 m from the first camera's target
        target = scene.cameras[0].look_at if scene.cameras else (0.0, 0.0, 0.0)
        for k, cam2world in enumerate(ring(target, 1.0, views)):
            frame = render(world.client, cam2world, width=width, height=height, fov_y_deg=45,
                           camera="urn:bench:ring", near=0.05, far=5.0, renderer=renderer,
                           supersample=supersample)
            result = observe(frame, detector, objects, Sensor(
                iri="urn:bench:ring", algorithm="bench", min_range=0.1, max_range=5.0))
            rows += _compare(f"ring{k}", result.observations, truth)
    size = f"{width}x{height}" + (f" ×{supersample} ss" if supersample > 1 else "")
    return {"renderer": renderer, "size": size, "rows": rows,
            "tagged": len(objects), "rejected": rejected,
            "render_ms": 1000 * float(np.median(render_s)),
            "perceive_ms": 1000 * float(np.median(perceive_s))}


def _compare(cam: str, observations: list, truth: dict) -> list[dict]:
    from pmk_net.perception.observe import yaw_difference
    rows = []
    for o in observations:
        g = truth[o.iri.rsplit("/", 1)[1]]
        rows.append({"camera": cam, "object": o.iri.rsplit("/", 1)[1],
                     "err_mm": 1000 * float(np.linalg.norm(np.subtract(o.position,
                                                                       g["position"]))),
                     "yaw_deg": math.degrees(yaw_difference(o.yaw, g["yaw"])),
                     "distance": o.distance, "px": o.side_px})
    return rows


def _worker(args: tuple, queue: mp.Queue) -> None:
    try:
        queue.put(run_one(*args))
    except Exception as exc:  # reported, not fatal: EGL may be missing on a machine
        queue.put({"error": f"{type(exc).__name__}: {exc}", "renderer": args[1],
                   "size": f"{args[2]}x{args[3]}" + (f" ×{args[5]} ss" if args[5] > 1 else "")})


def run_isolated(*args: object) -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_worker, args=(args, queue))
    proc.start()
    out = queue.get(timeout=600)
    proc.join(timeout=60)
    return out


def summary(res: dict) -> str:
    if "error" in res:
        return f"| {res['renderer']} | {res['size']} | unavailable: {res['error']} |"
    scene_rows = [r for r in res["rows"] if not r["camera"].startswith("ring")]
    ring_rows = [r for r in res["rows"] if r["camera"].startswith("ring")]
    best: dict[str, dict] = {}
    for r in scene_rows:  # per object its nearest view, as the Tracker keeps it
        if r["object"] not in best or r["distance"] < best[r["object"]]["distance"]:
            best[r["object"]] = r
    err = np.array([r["err_mm"] for r in best.values()] or [np.nan])
    yaw = np.array([r["yaw_deg"] for r in best.values()] or [np.nan])
    ring_err = np.array([r["err_mm"] for r in ring_rows] or [np.nan])
    ring_yaw = np.array([r["yaw_deg"] for r in ring_rows] or [np.nan])
    ring_d = np.array([r["distance"] for r in ring_rows] or [np.nan])
    return (f"| {res['renderer']} | {res['size']} | {len(best)}/{res['tagged']} | "
            f"{np.median(err):.1f} | {err.max():.1f} | {np.median(yaw):.2f} | {yaw.max():.2f} | "
            f"{len(ring_rows)} ({ring_d.min():.2f}–{ring_d.max():.2f} m) | "
            f"{np.median(ring_err):.1f} | {np.percentile(ring_err, 90):.1f} | "
            f"{ring_err.max():.1f} | {np.median(ring_yaw):.2f} | "
            f"{res['render_ms']:.0f} | {res['perceive_ms']:.0f} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "scenes" / "ioclab.toml"))
    ap.add_argument("--sizes", default="640x480,1024x768",
                    help="WxH, or WxH@S to render S times larger and average down")
    ap.add_argument("--renderers", default="tiny,egl")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--views", type=int, default=8, help="ring views 1 m from the table")
    ap.add_argument("--detail", action="store_true", help="print every observation")
    ap.add_argument("--align", action="store_true", help="TagDetector(align=True): ECC corners")
    a = ap.parse_args(argv)
    sizes = []
    for spec in a.sizes.split(","):
        dims, _, ss = spec.partition("@")
        w, h = (int(v) for v in dims.split("x"))
        sizes.append((w, h, int(ss or 1)))
    print(f"# perception bench{' (align)' if a.align else ''} — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
          f"{platform.node()}, {platform.processor() or platform.machine()}, "
          f"{mp.cpu_count()} cores, Python {platform.python_version()}")
    print(f"scene {Path(a.scene).name}. 'scene cameras': every camera of the world, each "
          f"object from its nearest view. 'ring': {a.views} extra views 1 m from the fixed "
          f"camera's target, every observation counted. Render/perceive: median per frame "
          f"of the scene cameras.\n")
    print("| renderer | size | scene cameras: objects seen | pos p50 mm | max mm | yaw p50 ° | "
          "yaw max ° | ring: observations (range) | pos p50 mm | p90 mm | max mm | yaw p50 ° | "
          "render ms | perceive ms |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    results = []
    for renderer in a.renderers.split(","):
        for w, h, ss in sizes:
            res = run_isolated(a.scene, renderer, w, h, a.repeats, ss, a.views, a.align)
            results.append(res)
            print(summary(res), flush=True)
    base = next((r for r in results if "error" not in r), None)
    if base:
        print(f"\nrender time relative to {base['renderer']} {base['size']}: " + ", ".join(
            f"{r['renderer']} {r['size']} ×{r['render_ms'] / base['render_ms']:.2f}"
            for r in results if "error" not in r))
    if a.detail:
        for r in results:
            for row in r.get("rows", []):
                print(r["renderer"], r["size"], row)
            for rej in r.get("rejected", []):
                print(r["renderer"], r["size"], "rejected", rej)
    return 0


if __name__ == "__main__":
    sys.exit(main())
