"""Competence on unseen layouts (issue 12): the demo on random variations of the case scenes.

For each seed and task, ``pmk_net.sim.generate`` writes a scene (``pmk scene random``) and
``pmk demo TASK --scene FILE`` runs it end to end in its own processes; the run's stdout is
kept and its RESULT lines read: the demo's (the simulator's final check) and each agent's
(``RESULT failed: …``, the reason). Prints one line a run and, at the end, the served rate with
every failure's reason, grouped.

Heavy: it holds the machine's heavy-run lock (``flock`` on /tmp/pmk-heavy.lock) for one slice
of runs at a time and lets go between slices, so that others' tests get the machine too.
Results go to a JSON-lines file as they come; ``--resume`` skips the runs already in it.
``--jobs 2`` runs two demos at a time: a demo's processes use about one core between them, so
on two cores two demos take little longer than one (what the test suite's workers measured).

    .venv/bin/python bench/competence.py --seeds 1-40 [--task both] [--slice 4] [--jobs 2] [--resume]
    .venv/bin/python bench/competence.py --seeds 1-40 --plan-only     (true poses, no processes)
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import platform
import re
import subprocess
import sys
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("serve-wine", "serve-coffee")


def seed_list(text: str) -> list[int]:
    """``"1-5,9"`` -> ``[1, 2, 3, 4, 5, 9]``."""
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def read_run(stdout: str) -> dict:
    """What a demo's output says: served or not, and why not (the agents' own RESULT lines
    first, then the simulator's check)."""
    served = bool(re.search(r"^RESULT: SUCCESS", stdout, re.M))
    agents = {m.group(1): m.group(2).strip()
              for m in re.finditer(r"^\s*(yumi|tiago) \| RESULT (?:ok|failed): (.*)$", stdout, re.M)}
    failed = {a: why for a, why in agents.items()
              if re.search(rf"^\s*{a} \| RESULT failed", stdout, re.M)}
    check = re.search(r"^simulator check: (.*)$", stdout, re.M)
    stopped = re.search(r"\(stopped after (\d+) s\)", stdout)
    if served:
        reason = ""
    elif failed:
        # the robot that failed first says why; the other only that it heard so
        first = {a: why for a, why in failed.items() if "another robot reported" not in why} or failed
        reason = "; ".join(f"{a}: {why}" for a, why in sorted(first.items()))
    elif stopped:
        reason = f"timed out after {stopped.group(1)} s"
    elif check:
        reason = f"simulator: {check.group(1)}"
    else:
        tail = [l for l in stdout.strip().splitlines() if l.strip()][-1:] or ["no output"]
        reason = f"the demo ended without a result: {tail[0][:200]}"
    return {"served": served, "reason": reason, "agents": agents,
            "check": check.group(1) if check else None}


def reason_class(reason: str) -> str:
    """A failure's reason without its numbers and names of the moment, for grouping."""
    r = re.sub(r"https?://\S*[#/]([A-Za-z_][\w-]*)", r"\1", reason)
    r = re.sub(r"(?<![\w.])-?\d+(\.\d+)?", "N", r)
    r = re.sub(r"\(N, N, N\)|\[N, N, N\]", "(…)", r)
    return r[:160]


@contextlib.contextmanager
def heavy_lock(path: str | None):
    if not path:
        yield
        return
    with open(path, "a") as f:
        t0 = time.monotonic()
        fcntl.flock(f, fcntl.LOCK_EX)
        waited = time.monotonic() - t0
        if waited > 1:
            print(f"  (waited {waited:.0f} s for {path})", flush=True)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def run_one(seed: int, task: str, out: Path, timeout: float) -> dict:
    from pmk_net.sim.generate import generate

    scene = out / f"seed{seed:03d}-{task}.toml"
    t0 = time.monotonic()
    variation, _ = generate(seed, task)
    scene.write_text(variation.toml(), encoding="utf-8")
    logs = out / "logs"
    try:
        res = subprocess.run([sys.executable, "-m", "pmk_net.cli", "demo", task, "--scene", str(scene),
                              "--logs", str(logs), "--timeout", str(timeout)],
                             capture_output=True, text=True, timeout=timeout + 240, cwd=ROOT)
        stdout, code = res.stdout, res.returncode
    except subprocess.TimeoutExpired as exc:
        stdout, code = (exc.stdout or b"").decode() if isinstance(exc.stdout, bytes) else (exc.stdout or ""), -1
    (out / f"seed{seed:03d}-{task}.out").write_text(stdout, encoding="utf-8")
    found = read_run(stdout)
    return {"seed": seed, "task": task, "code": code, "seconds": round(time.monotonic() - t0, 1),
            "notes": list(variation.notes), **found}


def plan_only(seeds: list[int], tasks: tuple[str, ...]) -> None:
    """No processes and no lock: with every object's true pose and box as the facts (what
    perfect perception would assert), does the YuMi's part plan? The reasoning and planning
    layers' own share of the competence."""
    from rdflib import Graph, Literal, URIRef

    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.planning.session import prepare
    from pmk_net.planning.tasks import load_task
    from pmk_net.reasoning import Context, answer
    from pmk_net.sim.generate import generate
    from pmk_net.vocab import IOC, PMK, RDF, individual

    onto, failed = load_ontology(), []
    names = {"serve-wine": "ServeWine", "serve-coffee": "ServeCoffee"}
    for task in tasks:
        for seed in seeds:
            _, scene = generate(seed, task, ontology=onto, world=False)
            g = Graph()
            for o in scene.objects:
                s = URIRef(individual(scene.world, o.id))
                lo, hi = o.aabb()
                g.add((s, RDF.type, URIRef(o.class_iri)))
                for p, v in zip((PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw, PMK.aabbMinX, PMK.aabbMinY,
                                 PMK.aabbMinZ, PMK.aabbMaxX, PMK.aabbMaxY, PMK.aabbMaxZ), (*o.position, o.yaw, *lo, *hi)):
                    g.add((s, p, Literal(float(v))))
            for r in scene.robots:
                s = URIRef(individual(scene.world, r.id))
                g.add((s, RDF.type, IOC[r.cls]))
                for p, v in zip((PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw), (*r.position, r.yaw)):
                    g.add((s, p, Literal(float(v))))
            ctx = Context(world=scene.world, ontology=onto, facts=g)
            try:
                prepare(lambda q, a: answer(ctx, q, a), load_task(onto, names[task]), world=scene.world,
                        robot=individual(scene.world, "yumi"), robot_class=str(IOC.YuMi))
            except Exception as exc:  # noqa: BLE001 - every failure is a figure here
                failed.append((seed, task, f"{type(exc).__name__}: {exc}"))
    total = len(seeds) * len(tasks)
    print(f"plan with true poses: {total - len(failed)}/{total}")
    for seed, task, why in failed:
        print(f"  seed {seed} {task}: {reason_class(why)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="1-40")
    ap.add_argument("--task", choices=(*TASKS, "both"), default="both")
    ap.add_argument("--slice", type=int, default=4, help="Demo runs per hold of the heavy-run lock.")
    ap.add_argument("--jobs", type=int, default=1, help="Demos run at once within a slice.")
    ap.add_argument("--lock", default="/tmp/pmk-heavy.lock", help="The heavy-run lock ('' for none).")
    ap.add_argument("--out", default=str(ROOT / "logs" / "competence"))
    ap.add_argument("--timeout", type=float, default=600.0, help="Each demo's own --timeout.")
    ap.add_argument("--resume", action="store_true", help="Skip the runs already in the results file.")
    ap.add_argument("--plan-only", action="store_true",
                    help="No demo: does the YuMi's part plan with true poses? (no lock, seconds)")
    args = ap.parse_args()
    if args.plan_only:
        plan_only(seed_list(args.seeds), TASKS if args.task == "both" else (args.task,))
        return
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results_file = out / "results.jsonl"
    done: dict[tuple[int, str], dict] = {}
    if args.resume and results_file.exists():
        for line in results_file.read_text().splitlines():
            r = json.loads(line)
            done[(r["seed"], r["task"])] = r
    elif results_file.exists():
        results_file.unlink()
    tasks = TASKS if args.task == "both" else (args.task,)
    todo = [(s, t) for s in seed_list(args.seeds) for t in tasks]
    pending = [k for k in todo if k not in done]
    print(f"competence: {len(todo)} runs ({len(done)} already done), {platform.node()}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}", flush=True)
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    step = max(1, args.slice, args.jobs)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for i in range(0, len(pending), step):
            with heavy_lock(args.lock):
                runs = {pool.submit(run_one, seed, task, out, args.timeout): (seed, task)
                        for seed, task in pending[i:i + step]}
                for fut in as_completed(runs):
                    seed, task = runs[fut]
                    r = done[(seed, task)] = fut.result()
                    with results_file.open("a") as f:
                        f.write(json.dumps(r) + "\n")
                    print(f"  seed {seed:3d} {task:12s} {'served' if r['served'] else 'FAILED'} "
                          f"in {r['seconds']:.0f} s{'' if r['served'] else ': ' + r['reason']}", flush=True)
    runs = [done[k] for k in todo if k in done]
    served = sum(r["served"] for r in runs)
    print(f"\nserved {served}/{len(runs)} ({100 * served / max(1, len(runs)):.0f} %)")
    for task in tasks:
        mine = [r for r in runs if r["task"] == task]
        print(f"  {task}: {sum(r['served'] for r in mine)}/{len(mine)}")
    groups = Counter(reason_class(r["reason"]) for r in runs if not r["served"])
    for why, n in groups.most_common():
        seeds = [f"{r['seed']}/{r['task'].split('-')[1]}" for r in runs
                 if not r["served"] and reason_class(r["reason"]) == why]
        print(f"  {n} × {why}\n      seeds {', '.join(seeds)}")


if __name__ == "__main__":
    main()
