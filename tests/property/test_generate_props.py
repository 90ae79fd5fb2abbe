"""The scene generator (``pmk scene random``): every seed gives a scene the world accepts, and
the variations really vary. Validity is checked here from the emitted file alone — parsed
again, geometry recomputed from its own objects, the world built from it — never from the
generator's own notes."""

from __future__ import annotations

import math
import statistics
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from pmk_net.errors import SceneError
from pmk_net.sim.generate import TASKS, generate, vary
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.scene import Scene, parse_scene

seeds = st.integers(min_value=0, max_value=10**6)
tasks = st.sampled_from(sorted(TASKS))
YUMI_LEFT_SHOULDER = (-0.0725, 0.05355)   # ontology: mountX/Y of ioc:YuMi_LeftArm, base at yaw pi/2
ONTO = default_ontology_graph()


def by_class(scene: Scene, cls: str):
    return [o for o in scene.objects if o.cls == cls]


def footprint_inside(drink, box) -> bool:
    """The drink's footprint (a cup's handle plate too, from sim/bodies.py) within the walls."""
    (lo, hi), inner = box.aabb(), box.wall
    r = drink.size[0] / 2
    pts = [(drink.position[0] + r * math.cos(a), drink.position[1] + r * math.sin(a))
           for a in [k * math.pi / 8 for k in range(16)]]
    if drink.shape == "cup":  # the handle's far corners, at -y in the cup's frame, turned by yaw
        c, s = math.cos(drink.yaw), math.sin(drink.yaw)
        for hx, hy in ((0.012, -r - 0.016), (-0.012, -r - 0.016)):
            pts.append((drink.position[0] + c * hx - s * hy, drink.position[1] + s * hx + c * hy))
    return all(lo[0] + inner < x < hi[0] - inner and lo[1] + inner < y < hi[1] - inner for x, y in pts)


def rect_gap(p, obj) -> float:
    (lo, hi) = obj.aabb()
    return math.hypot(max(lo[0] - p[0], 0, p[0] - hi[0]), max(lo[1] - p[1], 0, p[1] - hi[1]))


def check_layout(scene: Scene, task: str) -> None:
    target_cls = TASKS[task][0]
    (drink,), (box,) = by_class(scene, target_cls), by_class(scene, "Box")
    assert footprint_inside(drink, box), (drink, box)
    assert abs(drink.position[2] - (box.position[2] + box.wall)) < 1e-6  # on the box's floor
    (serving,) = by_class(scene, "ServingTable")
    sv1 = (serving.position[0] + 0.15, serving.position[1])   # SV1's offset in ioclab.ttl
    assert math.dist(sv1, YUMI_LEFT_SHOULDER) <= 0.56
    tiago = scene.robot("tiago").position
    tables = [o for o in scene.objects if o.static]
    assert min(rect_gap(tiago, t) for t in tables) > 0.7
    assert min(rect_gap(scene.customer, t) for t in tables) > 0.9


@settings(max_examples=60, deadline=None)
@given(seeds, tasks)
def test_every_candidate_passes_the_scene_checks(seed, task):
    """Pure: the first accepted candidate, parsed again from its text, is a valid scene of the
    task's shape (the drink within the box's walls, the servingTable's SV1 within the left
    arm's reach, the TIAGo and the customer clear of the tables)."""
    v, _ = generate(seed, task, ontology=ONTO, world=False)
    scene = parse_scene(v.toml(), "again.toml", ontology=ONTO)
    check_layout(scene, task)
    assert v.toml() == generate(seed, task, ontology=ONTO, world=False)[0].toml()   # a seed names one scene


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seeds, tasks)
def test_every_seed_gives_a_scene_the_world_accepts(seed, task):
    """The world built from the emitted file raises nothing (clear of the robots, at rest
    upright after the settle), and after the settle the drink is still in the box."""
    from pmk_net.sim.world import World

    v, _ = generate(seed, task, ontology=ONTO)
    scene = parse_scene(v.toml(), "again.toml", ontology=ONTO)
    with World(scene) as world:
        truth = world.ground_truth()["objects"]
    target = v.target.id
    (blo, bhi) = truth["box01"]["aabb"]
    x, y, _ = truth[target]["position"]
    assert blo[0] < x < bhi[0] and blo[1] < y < bhi[1], (truth[target], truth["box01"])
    assert all(o["up"][2] > math.cos(math.radians(3)) for o in truth.values())


def test_the_variations_really_vary():
    """Over seeds 1-40 of both tasks: the box on both sides, the drink spread over the box,
    blockers of several classes and none, regions taken and not, the servingTable, the TIAGo
    and the customer each in many places."""
    vs = [generate(s, t, ontology=ONTO, world=False)[0] for s in range(1, 41) for t in sorted(TASKS)]
    scenes = [parse_scene(v.toml(), "v.toml", ontology=ONTO) for v in vs]
    boxes = [by_class(sc, "Box")[0] for sc in scenes]
    assert {b.position[0] > 0 for b in boxes} == {True, False}
    offsets = [(by_class(sc, TASKS[v.task][0])[0].position[0] - b.position[0],
                by_class(sc, TASKS[v.task][0])[0].position[1] - b.position[1])
               for v, sc, b in zip(vs, scenes, boxes)]
    assert statistics.pstdev(o[0] for o in offsets) > 0.04 and statistics.pstdev(o[1] for o in offsets) > 0.04
    assert min(math.hypot(*o) for o in offsets) < 0.05 and max(math.hypot(*o) for o in offsets) > 0.12
    st1 = (0.0, 0.43)  # the smallTable's drinks region, from its pose and offset in ioclab.ttl
    blockers = [next((o.cls for o in sc.objects if not o.static and math.dist(o.position[:2], st1) < 0.03), None)
                for sc in scenes]
    assert None in blockers and len({b for b in blockers if b}) >= 3, blockers
    counts = [len([o for o in sc.objects if not o.static]) for sc in scenes]
    assert len(set(counts)) >= 3, counts     # 2, 3 and 4 movable objects (a region taken or not)
    cups = [by_class(sc, "Cup")[0].yaw for v, sc in zip(vs, scenes) if v.task == "serve-coffee"]
    assert statistics.pstdev(cups) > 1.0     # the handle points every way
    for pick in (lambda sc: by_class(sc, "ServingTable")[0].position[:2], lambda sc: sc.robot("tiago").position,
                 lambda sc: sc.customer):
        spots = [pick(sc) for sc in scenes]
        assert len({tuple(round(c, 2) for c in p) for p in spots}) > 40
    assert len({v.toml() for v in vs}) == len(vs)


def test_a_bad_task_is_refused():
    with pytest.raises(SceneError, match="serve-tea"):
        vary(1, "serve-tea")


def test_the_command_writes_a_scene_the_checker_accepts_and_refuses_bad_input(tmp_path):
    out = tmp_path / "s.toml"
    pmk = [sys.executable, "-m", "pmk_net.cli", "scene"]
    ok = subprocess.run([*pmk, "random", "--seed", "12", "--task", "serve-wine", "-o", str(out)],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert out.read_text() == generate(12, "serve-wine")[0].toml()
    checked = subprocess.run([*pmk, "check", str(out)], capture_output=True, text=True, timeout=120)
    assert checked.returncode == 0 and "✓" in checked.stdout
    bad = tmp_path / "bad.toml"
    refused = subprocess.run([*pmk, "random", "--seed", "12", "--task", "serve-tea", "-o", str(bad)],
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "serve-tea" in refused.stderr and not bad.exists()


def test_the_generators_docstring_runs():
    import doctest

    import pmk_net.sim.generate as gen
    assert doctest.testmod(gen, optionflags=doctest.ELLIPSIS).failed == 0
