"""``pmk scene``: check scene files, and draw what the cameras of a scene perceive.

``pmk scene pictures FILE`` builds the scene's world in this process, renders every camera,
perceives the tags exactly as the agents do (images only), draws each frame with its
detections, and a top view of the perceived footprints with the spatial relations PMK infers
from them. The simulator's true boxes are drawn dashed beside them, for comparison only.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import click

__all__ = ["scene"]


@click.group()
def scene() -> None:
    """Validate a scene file, or draw its camera frames and top view."""


@scene.command("check")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
def check(files: tuple[str, ...]) -> None:
    """Validate scene FILES against the ontology; print what each holds."""
    from pmk_net.errors import PmkError
    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.sim.scene import load_scene

    onto, failed = load_ontology(), 0
    for file in files:
        try:
            sc = load_scene(file, onto)
        except (PmkError, OSError) as exc:
            failed += 1
            click.echo(f"✗ {exc}", err=True)
            continue
        objs = ", ".join(f"{o.id} ({o.cls}, tag {o.tag})" for o in sc.objects)
        robots = ", ".join(f"{r.id} ({r.cls})" for r in sc.robots)
        click.echo(f"✓ {file}: world {sc.world}; objects {objs}; robots {robots}")
    if failed:
        sys.exit(1)


def _sensors() -> dict[str, str]:
    """World camera id -> the ontology IRI of its sensor, from the installed robots' configurations."""
    from pmk_net.robot.registry import known_robots, robot_config

    return {cam: iri for name in known_robots() for cam, iri in robot_config(name).cameras.items()}


@scene.command("pictures")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the PNGs (default logs/scene-<world>).")
@click.option("--renderer", type=click.Choice(["tiny", "egl"]), default="tiny", show_default=True)
def pictures(file: str, out_dir: str | None, renderer: str) -> None:
    """Each camera's frame with its detections drawn, and a top view with the relations."""
    from rdflib import Graph

    from pmk_net.robot.build import tagged_objects
    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.perception import Sensor, TagDetector, observe
    from pmk_net.perception.observe import observation_triples
    from pmk_net.perception.pictures import draw_detections, save_png, top_view
    from pmk_net.reasoning import Context, answer
    from pmk_net.sim.scene import load_scene
    from pmk_net.sim.world import World
    from pmk_net.vocab import short

    onto = load_ontology()
    sc = load_scene(file, onto)
    out = Path(out_dir or f"logs/scene-{sc.world}")
    objects = tagged_objects(sc.catalogue())
    names = {o.tag: short(o.iri) for o in objects}
    sensors = _sensors()
    world = World(sc, renderer=renderer)
    detector, best = TagDetector(), {}
    try:
        for cam in world.camera_ids():
            if cam not in sensors:
                click.echo(f"  {cam}: no sensor in the ontology for it; skipped")
                continue
            sensor = Sensor.from_graph(onto, sensors[cam])
            frame = dataclasses.replace(world.frame(cam), camera=sensor.iri)
            seen = observe(frame, detector, objects, sensor)
            path = save_png(out / f"{cam}.png", draw_detections(frame, seen, names))
            click.echo(f"  {cam}: {len(seen.observations)} tags seen, {len(seen.rejected)} rejected -> {path}")
            for o in seen.observations:
                if o.iri not in best or o.distance < best[o.iri].distance:
                    best[o.iri] = o
        truth = world.ground_truth()["objects"]
    finally:
        world.close()
    facts = Graph()
    for o in best.values():
        for t in observation_triples(o):
            facts.add(t)
    relations = answer(Context(sc.world, onto, facts), "spatial", {}).answers
    rel = [(r["subject"], r["relation"], r["object"]) for r in relations]
    boxes = [(oid, t["aabb"][0], t["aabb"][1]) for oid, t in truth.items()]
    path = top_view(out / "top-view.png", best.values(), rel, title=f"{Path(file).name}: perceived",
                    truth=boxes)
    click.echo(f"  top view, {len(rel)} relations -> {path}")
    for s, r, o in rel:
        click.echo(f"    {short(s)} {r} {short(o)}")


@scene.command("random")
@click.option("--seed", type=click.IntRange(min=0), required=True, help="Names the variation: the same seed, the same scene.")
@click.option("--task", type=click.Choice(["serve-wine", "serve-coffee"]), required=True,
              help="The case scene to vary (its drink and its blocker).")
@click.option("-o", "--out", "out", type=click.Path(dir_okay=False), required=True,
              help="The scene file to write.")
def random_scene(seed: int, task: str, out: str) -> None:
    """A random variation of a case scene that the world accepts (pmk_net/sim/generate.py)."""
    from pmk_net.errors import PmkError
    from pmk_net.sim.generate import generate

    try:
        variation, _ = generate(seed, task)
    except PmkError as exc:
        raise click.ClickException(str(exc)) from None
    Path(out).write_text(variation.toml(), encoding="utf-8")
    click.echo(f"✓ {out}: seed {seed}, {task} (attempt {variation.attempt})", err=True)
    for note in variation.notes:
        click.echo(f"    {note}", err=True)
