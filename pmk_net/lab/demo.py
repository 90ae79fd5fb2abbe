"""``pmk demo serve-wine|serve-coffee``: the case study end to end, each part its own process.

The lab's router (``pmk router``), the world server (pybullet), the recorder (``pmk record``),
the YuMi and the TIAGo agents are started with ``subprocess`` (never a fork after
``zenoh.open``); the router listens on a free loopback port (the seed) and every other process
is its client (docs/deployment.md). ``--listen`` and ``--connect`` are the router's: where
other hosts reach this lab, and the routers it links to. Their lines are shown as they come;
the run succeeds only when the simulator (ground truth, used for this final check alone)
shows the drink at the customer.
"""

from __future__ import annotations

import importlib.resources
import json
import math
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import click

from pmk_net.cliopts import world_options
from pmk_net.transport.config import free_port

__all__ = ["demo", "Supervisor", "DEMOS", "check_served", "peer_args", "client_args", "router_args", "start_lab",
           "LAB_MODES"]

#: demo name -> (task in the ontology, scene shipped with the package)
DEMOS = {"serve-wine": ("ServeWine", "ioclab.toml"), "serve-coffee": ("ServeCoffee", "ioclab-coffee.toml")}
#: how near the customer (horizontally, m) a held drink counts as served: held out by a robot
#: standing at the customer (measured 0.10-0.30 m), not left somewhere on the way
SERVED_WITHIN = 0.5


def _noise(line: str) -> bool:
    """What pybullet's C code prints on every connection, which says nothing to a reader."""
    return line == "argv[0]=" or line.startswith("pybullet build time:")



def shipped_scene(name: str) -> Path:
    return Path(str(importlib.resources.files("pmk_net.scenes") / name))


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    lines: list[str] = field(default_factory=list)
    reader: threading.Thread | None = None


class Supervisor:
    """Starts children, relays their stdout lines (prefixed), stops them in reverse order."""

    def __init__(self, echo=click.echo) -> None:
        self.children: list[Child] = []
        self.events: queue.Queue[tuple[str, str | None]] = queue.Queue()
        self.echo = echo

    def start(self, name: str, args: list[str], env: dict[str, str] | None = None,
              prefix: list[str] | None = None) -> Child:
        """Start ``pmk ARGS…`` as child ``name`` (its log lines tagged with the name), after
        ``prefix`` if given (``["ip", "netns", "exec", NS]`` runs it on another host)."""
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONHASHSEED": "0",
               "PMK_LOG_TAG": name.rstrip("'"), **(env or {})}
        proc = subprocess.Popen([*(prefix or []), sys.executable, "-m", "pmk_net.cli", *args], stdout=subprocess.PIPE, stderr=None,
                                stdin=subprocess.DEVNULL, text=True, bufsize=1, env=env)
        child = Child(name, proc)
        self.children.append(child)
        child.reader = threading.Thread(target=self._read, args=(child,), daemon=True)
        child.reader.start()
        return child

    def _read(self, child: Child) -> None:
        assert child.proc.stdout is not None
        for line in child.proc.stdout:
            line = line.rstrip("\n")
            child.lines.append(line)
            if not _noise(line):
                self.events.put((child.name, line))
        self.events.put((child.name, None))

    def wait_line(self, name: str, test, timeout: float) -> str:
        """Relay lines until ``name`` prints one that ``test`` accepts."""
        deadline = time.monotonic() + timeout
        while True:
            event = self._next_event(deadline)
            if event is None:
                raise click.ClickException(f"{name} did not get ready within {timeout:.0f} s")
            who, line = event
            if line is None:
                if who == name:
                    raise click.ClickException(f"{name} exited before it was ready")
                continue
            self.show(who, line)
            if who == name and test(line):
                return line

    def relay_until_exit(self, names: set[str], timeout: float, grace: float = 60.0) -> bool:
        """Relay every line until all of ``names`` have exited; False on timeout. Once one of
        them has failed, the others get ``grace`` seconds (to notice from the knowledge)."""
        open_ = set(names)
        deadline = time.monotonic() + timeout
        while open_:
            failed = [c for c in self.children if c.name in names and c.name not in open_
                      and c.proc.poll() not in (None, 0)]
            if failed:
                deadline = min(deadline, time.monotonic() + grace)
            event = self._next_event(deadline)
            if event is None:
                return False
            who, line = event
            if line is None:
                open_.discard(who)
            else:
                self.show(who, line)
        return True

    def _next_event(self, deadline: float) -> tuple[str, str | None] | None:
        """The next (child, line) before ``deadline`` (line None: the child's output ended),
        or None once the deadline has passed."""
        while (left := deadline - time.monotonic()) > 0:
            try:
                return self.events.get(timeout=left)
            except queue.Empty:
                continue
        return None

    def show(self, who: str, line: str) -> None:
        self.echo(f"{who:>7} | {line}")

    def code(self, name: str) -> int | None:
        child = next(c for c in self.children if c.name == name)
        try:
            return child.proc.wait(10)
        except subprocess.TimeoutExpired:
            return None

    def stop(self) -> None:
        for child in reversed(self.children):
            if child.proc.poll() is None:
                child.proc.send_signal(signal.SIGINT)
        for child in reversed(self.children):
            try:
                child.proc.wait(15)
            except subprocess.TimeoutExpired:
                child.proc.kill()
                child.proc.wait(5)


    def close(self, timeout: float = 10.0) -> None:
        """After :meth:`stop`: close each child's pipe once its reader has read to the end."""
        for child in self.children:
            if child.reader is not None:
                child.reader.join(timeout)
            if child.proc.stdout is not None and not (child.reader and child.reader.is_alive()):
                child.proc.stdout.close()


def check_served(truth: dict[str, Any], target_class: str) -> tuple[bool, str]:
    """The final check, on the simulator's ground truth: a drink of the task's class is held up
    near the customer."""
    from pmk_net.vocab import short
    cls = short(target_class)
    cx, cy = truth["customer"][0], truth["customer"][1]
    best = None
    for oid, o in truth["objects"].items():
        if o["class"] != cls:
            continue
        x, y, z = o["position"]
        d = math.hypot(x - cx, y - cy)
        if best is None or d < best[0]:
            best = (d, oid, z)
    if best is None:
        return False, f"no {cls} in the world"
    d, oid, z = best
    ok = d <= SERVED_WITHIN and z > 0.3
    return ok, (f"{oid} is {d:.2f} m from the customer, {z:.2f} m above the floor "
                f"({'served' if ok else 'NOT served'}; needs ≤ {SERVED_WITHIN} m and off the floor)")


ROBOTS = ("yumi", "tiago")


#: a lab's processes are clients of its router; the flags that say otherwise are refused
LAB_MODES = {"modes": ("client",), "default_connect": False, "auth": False, "whose": "the lab's router",
             "refused": "a lab runs a router and every process as its client (docs/deployment.md); "
                        "--listen and --connect are the router's"}


def peer_args(world: str, mode: str, seed: str) -> list[str]:
    """The zenoh flags of a peer lab's processes but the world (the mesh of docs/reliability.md):
    connect to the world's ``seed``, listen on a free loopback port of their own."""
    return ["--world", world, "--mode", mode, "--listen", "tcp/127.0.0.1:0", "--connect", seed]


def client_args(world: str, router: str) -> list[str]:
    """The zenoh flags of every process of a lab: a client of its ``router``."""
    return ["--world", world, "--mode", "client", "--connect", router]


def router_args(world: str, seed: str, zenoh_opts: Any) -> list[str]:
    """``pmk router`` on ``seed`` (loopback, for the lab's own clients) and on the endpoints of
    ``zenoh_opts``: ``listen`` (where other hosts reach it), ``connect`` (the routers it links
    to), ``config_file`` (its zenoh configuration)."""
    args = ["router", "--world", world, "--listen", seed]
    for e in zenoh_opts.listen:
        args += ["--listen", e]
    for e in zenoh_opts.connect:
        args += ["--connect", e]
    if zenoh_opts.config_file:
        args += ["--config", zenoh_opts.config_file]
    return args


def _ready(line: str) -> bool:
    return line.startswith("{") and bool(json.loads(line).get("ready"))


def start_lab(sup: "Supervisor", *, scene: Path, world: str, seed: str, peer: list[str], mcap: Path,
              robot_args: list[str], router: list[str] | None = None, frames: bool = False,
              view: int | None = None) -> None:
    """With ``router`` (its ``pmk`` arguments, :func:`router_args`): the router on ``seed``
    first and the world as one of its clients (``peer``: :func:`client_args`); without, the
    world process itself listens on ``seed``. Then the recorder (``frames``: with the perceived
    camera frames), then ``pmk view`` on port ``view`` if asked, then each robot's agent, every
    one waited for before the next (the recorder must hear the agents' first deltas)."""
    if router is not None:
        sup.start("router", router)
        sup.wait_line("router", _ready, 60)
        sup.start("world", ["sim", "--scene", str(scene), *peer])
    else:
        sup.start("world", ["sim", "--scene", str(scene), "--world", world, "--listen", seed])
    sup.wait_line("world", _ready, 120)
    sup.start("record", ["record", *peer, "-o", str(mcap), *(["--frames"] if frames else [])])
    sup.wait_line("record", lambda l: l.startswith("recording world"), 60)
    if view is not None:
        sup.start("view", ["view", *peer, "--port", str(view)])
        sup.wait_line("view", lambda l: l.startswith("{") and json.loads(l).get("view"), 60)
    for robot in ROBOTS:
        sup.start(robot, ["robot", robot, *peer, *robot_args])


def run_demo(name: str, scene: Path, world: str, zenoh_opts: Any, log_dir: Path, timeout: float,
             fault: str | None = None, echo=click.echo, frames: bool = False, view: int | None = None) -> int:
    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.planning.tasks import load_task
    from pmk_net.transport.config import ZenohOptions
    from pmk_net.transport.simlink import SimClient

    task, _ = DEMOS[name]
    target_class = load_task(load_ontology(), task).target_class
    port = free_port()
    seed = f"tcp/127.0.0.1:{port}"
    peer = client_args(world, seed)
    log_dir.mkdir(parents=True, exist_ok=True)
    mcap = log_dir / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}-{port}.mcap"
    sup = Supervisor(echo)
    codes: dict[str, int | None] = {}
    finished, ok, why = False, False, "not checked"
    truth: dict = {}
    echo(f"pmk demo {name}: task {task}, scene {scene}, world {world}, seed {seed}")
    try:
        extra = ["--fault", fault] if fault else []
        start_lab(sup, scene=scene, world=world, seed=seed, peer=peer, mcap=mcap,
                  robot_args=["--task", task, *extra], router=router_args(world, seed, zenoh_opts),
                  frames=frames, view=view)
        finished = sup.relay_until_exit(set(ROBOTS), timeout)
        codes = {r: sup.code(r) for r in ROBOTS}
        with SimClient(world, ZenohOptions(mode="client", connect=(seed,))) as sim:
            truth = sim.ground_truth()
            ok, why = check_served(truth, target_class)
    finally:
        sup.stop()
    echo("")
    echo(f"agents: yumi exit {codes.get('yumi')}, tiago exit {codes.get('tiago')}"
         + ("" if finished else f" (stopped after {timeout:.0f} s)"))
    echo(f"simulator check: {why}")
    if not ok and truth:  # for the reader of a failed run (never for the agents): where things ended
        echo("objects at the end (ground truth): " + "; ".join(
            f"{k} {[round(v, 3) for v in o['position']]} up {[round(v, 2) for v in o.get('up', ())]}"
            for k, o in sorted(truth.get("objects", {}).items())))
    echo(f"knowledge traffic recorded in {mcap}")
    success = ok and finished and all(c == 0 for c in codes.values())
    echo(f"RESULT: {'SUCCESS' if success else 'FAILURE'} — {task}")
    return 0 if success else 1


@click.command()
@click.argument("name", type=click.Choice(sorted(DEMOS)))
@click.option("--scene", "scene_file", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Another scene file (the shipped one of the demo by default).")
@click.option("--logs", "log_dir", type=click.Path(file_okay=False), default="logs", show_default=True,
              help="Where the MCAP recording goes.")
@click.option("--timeout", default=900.0, show_default=True, help="Give up after this many seconds.")
@click.option("--fault", default=None, help="Inject a fault on purpose (tests): 'slip' makes every grasp slip.")
@click.option("--frames", is_flag=True, help="Also record the camera frames the agents perceived.")
@click.option("--foxglove", "view", type=int, is_flag=False, flag_value=8765, default=None, metavar="[PORT]",
              help="Also serve the live view on Foxglove's WebSocket (pmk view; port 8765 by default).")
@world_options(**LAB_MODES)
def demo(name: str, scene_file: str | None, log_dir: str, timeout: float, fault: str | None, frames: bool,
         view: int | None, world: str, zenoh_opts: Any) -> None:
    """Run a serve task end to end: world, YuMi, TIAGo and recorder, each its own process."""
    scene = Path(scene_file) if scene_file else shipped_scene(DEMOS[name][1])
    sys.exit(run_demo(name, scene, world, zenoh_opts, Path(log_dir), timeout, fault, frames=frames, view=view))
