"""The world process: one pybullet world served on Zenoh (``pmk_net.transport.simlink``).

    pmk sim --scene scenes/ioclab.toml --world ioclab [--listen tcp/127.0.0.1:7447]

Prints one JSON line ``{"ready": true, "world": …, "zid": …}`` on stdout once it serves,
then answers frame, act, state, catalogue and truth requests until SIGINT or SIGTERM.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from typing import Any

import click

from pmk_net.cliopts import stop_event, world_options
from pmk_net.errors import BadArguments, SimulationError

__all__ = ["WorldService", "server"]

log = logging.getLogger(__name__)


class WorldService:
    """Answers the simlink requests from one :class:`~pmk_net.sim.world.World`."""

    def __init__(self, world: Any) -> None:
        self.world = world
        self.states: dict[str, Any] = {}
        self._remember()

    def _remember(self) -> None:
        """Every robot's state as the last finished request left it (replaced whole, so the
        callback thread reads one consistent dict)."""
        self.states = {r: self.world.robot_state(r) for r in self.world.robots}

    def quick(self, kind: str, target: str | None, args: dict[str, Any]) -> dict[str, Any] | None:
        """A robot's state without waiting for the simulator: as the last finished request
        left it (another robot's action may be running; this robot's own is not, since its
        agent waits for it)."""
        asks_more = set(args) - {"v"}  # a state request carries nothing but the version
        state = self.states.get(target or "") if kind == "state" and not asks_more else None
        return {"state": state} if state is not None else None

    def __call__(self, kind: str, target: str | None, args: dict[str, Any]) -> dict[str, Any]:
        try:
            return self._answer(kind, target, args)
        finally:
            if kind == "act":
                self._remember()

    def _answer(self, kind: str, target: str | None, args: dict[str, Any]) -> dict[str, Any]:
        w = self.world
        if kind == "frame":
            size = {k: args[k] for k in ("width", "height") if k in args}
            for k, v in size.items():
                if isinstance(v, bool) or not isinstance(v, int):
                    raise BadArguments(f"frame {k} must be an integer, got {v!r}")
            from pmk_net.transport.simlink import encode_frame

            return {"frame": encode_frame(w.frame(target, **size))}
        if kind == "act":
            action = args.get("action")
            if not isinstance(action, dict):
                raise BadArguments('act: the payload must carry "action": {"type": …}')
            return {"result": w.act(target, action).to_dict()}
        if kind == "state":
            return {"state": w.robot_state(target)}
        if kind == "catalogue":
            cat = w.scene.catalogue(extra_cameras=tuple(c for c in w.camera_ids() if c not in w.fixed_cameras))
            return {"catalogue": cat.to_dict()}
        if kind == "truth":
            return {"truth": w.ground_truth()}
        raise SimulationError(f"unknown request kind {kind!r}")


@click.command()
@click.option("--scene", "scene_file", required=True, type=click.Path(dir_okay=False), help="The scene TOML file.")
@click.option("--gui", is_flag=True, help="Open pybullet's window.")
@click.option("--renderer", type=click.Choice(["tiny", "egl"]), default="tiny", show_default=True)
@world_options
def server(world: str, zenoh_opts: Any, scene_file: str, gui: bool, renderer: str) -> None:
    """Serve a simulated world (pybullet) from a scene file: frames, actions, state, catalogue."""
    from pmk_net.errors import SceneError
    from pmk_net.sim.scene import load_scene
    from pmk_net.sim.world import World
    from pmk_net.transport.simlink import SimServer

    try:
        scene = dataclasses.replace(load_scene(scene_file), world=world)
    except SceneError as exc:
        raise click.ClickException(str(exc)) from None
    stop = stop_event()
    with World(scene, gui=gui, renderer=renderer) as sim, SimServer(world, zenoh_opts, service := WorldService(sim),
                                                                       quick=service.quick) as srv:
        print(json.dumps({"ready": True, "world": world, "scene": scene_file, "zid": srv.zid}), flush=True)
        srv.serve(stop)
    log.info("world %s stopped after %d requests (%d rejected)", world, srv.served, srv.rejected)
