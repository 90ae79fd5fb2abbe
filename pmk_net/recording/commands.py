"""``pmk record``, ``pmk replay`` and ``pmk inspect`` (docs/recording.md)."""

from __future__ import annotations

import json
import sys
import threading
from pathlib import Path
from typing import Any, Iterable

import click

from pmk_net.cliopts import stop_event, world_options
from pmk_net.errors import PmkError

__all__ = ["record", "replay", "inspect"]


def _progress(label: str):
    """A rich progress bar over an iterable, shown only on a terminal."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    console = Console(stderr=True)

    def wrap(items: Iterable[Any], total: int) -> Iterable[Any]:
        if not console.is_terminal or total < 1000:
            yield from items
            return
        with Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                      console=console, transient=True) as bar:
            task = bar.add_task(label, total=total)
            for i, item in enumerate(items, 1):
                yield item
                if i % 500 == 0 or i == total:
                    bar.update(task, completed=i)

    return wrap


@click.command()
@world_options
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="The MCAP file to write.")
@click.option("--flush-every", default=100, show_default=True, help="Close and flush a chunk every N messages.")
@click.option("--flush-interval", default=0.5, show_default=True, help="... or when the open chunk is this old (s).")
@click.option("--frames", is_flag=True, help="Also record the camera frames the agents perceived (frames/AGENT).")
def record(world: str, zenoh_opts, output: str, flush_every: int, flush_interval: float, frames: bool) -> None:
    """Record all knowledge traffic of a world (pmk/WORLD/**) until SIGINT or SIGTERM."""
    from pmk_net.recording.recorder import Recorder

    if flush_every < 1 or flush_interval <= 0:
        raise click.BadParameter("--flush-every must be >= 1 and --flush-interval > 0")
    try:
        Path(output).parent.mkdir(parents=True, exist_ok=True)
        Path(output).open("ab").close()
    except OSError as exc:
        raise click.ClickException(f"cannot write {output}: {exc.strerror}") from None
    stop = stop_event()
    rec = Recorder(world, zenoh_opts, output, flush_every=flush_every, flush_interval=flush_interval, frames=frames)

    def ready() -> None:  # the line a supervisor waits for before it starts the agents
        click.echo(f"recording world {world} to {output}")
        sys.stdout.flush()

    try:
        stats = rec.run(stop, ready=ready)
    except Exception as exc:  # zenoh's own errors (no listener, bad endpoint) are not PmkErrors
        raise click.ClickException(f"cannot record world {world}: {type(exc).__name__}: {exc}") from None
    kinds = ', '.join(f'{k} {v}' for k, v in sorted(stats.by_kind.items())) or 'none'
    filled = f"; {stats.backfilled} deltas the tap missed taken from the writers' logs" if stats.backfilled else ""
    click.echo(f"recorded {stats.written} messages ({kinds}) to {output}{filled}", err=True)
    if stats.missing:
        click.echo(f"the recording lacks deltas no log supplied: "
                   f"{', '.join(f'{w} {n}' for w, n in sorted(stats.missing.items()))}", err=True)


@click.command()
@world_options
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("--speed", type=float, default=1.0, show_default=True, help="Pace relative to the recording.")
@click.option("--fast", is_flag=True, help="As fast as possible (ignores --speed).")
@click.option("--only", "kinds", default=None, help="Comma-separated kinds to replay, e.g. delta,agents.")
@click.option("--wait-for", "wait_for", multiple=True, metavar="AGENT",
              help="Start only once this agent's liveliness token is seen (repeatable).")
@click.option("--timeout", default=30.0, show_default=True, help="How long to wait for --wait-for agents (s).")
def replay(world: str, zenoh_opts, file: str, speed: float, fast: bool, kinds: str | None,
           wait_for: tuple[str, ...], timeout: float) -> None:
    """Re-publish a recording onto its world, so that fresh agents live the run again."""
    from pmk_net.recording.mcapio import read_all
    from pmk_net.recording.replay import replay as run_replay
    from pmk_net.transport.tap import TapPublisher

    try:
        entries, report = read_all(file)
    except PmkError as exc:
        raise click.ClickException(str(exc)) from None
    recorded = report.metadata.get("pmk", {}).get("world")
    source = click.get_current_context().get_parameter_source("world")
    if recorded and world != recorded:
        if source == click.core.ParameterSource.COMMANDLINE:
            raise click.BadParameter(f"{file} records world {recorded!r}; its deltas name that world's "
                                     f"graphs, so it replays onto {recorded!r} only", param_hint="--world")
        world = recorded
    with TapPublisher(world, zenoh_opts) as pub:
        if wait_for and not _wait_for_agents(world, zenoh_opts, pub, wait_for, timeout):
            raise click.ClickException(f"agents {', '.join(wait_for)} did not appear within {timeout} s")
        only = frozenset(k.strip() for k in kinds.split(",")) if kinds else None
        items = _progress("replaying")(entries, len(entries))
        stats = run_replay(items, pub, speed=None if fast else speed, kinds=only)
    click.echo(f"replayed {stats.published} messages of {file} onto {world} in {stats.wall_s:.3f} s "
               f"(recorded span {stats.recorded_s:.3f} s)", err=True)


def _wait_for_agents(world: str, opts, pub, agents: tuple[str, ...], timeout: float) -> bool:
    from pmk_net.transport import keys
    from pmk_net.transport.tap import Tap

    seen: set[str] = set()
    done = threading.Event()

    def deliver(key: str, _payload: bytes, _t: int, kind: str) -> None:
        info = keys.parse(key)
        if kind == "alive" and info is not None and info.kind == "agents":
            seen.add(str(info.agent))
            if all(a in seen for a in agents):
                done.set()

    with Tap(world, opts, deliver, session=pub.session):
        return done.wait(timeout)


@click.command(context_settings={"ignore_unknown_options": False})
@click.argument("file", type=click.Path(dir_okay=False))
@click.argument("request", nargs=-1)
@click.option("--at", "at", default=None, metavar="T", help="end (default), start, seconds since start, end-S, or ns.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary or answer as JSON.")
@click.option("--timeline", type=click.Path(dir_okay=False), help="Draw deltas, queries and membership to a PNG.")
@click.option("--diff", nargs=2, metavar="A B", help="Knowledge difference: two times, or two agents (at --at).")
@click.option("--turtle", type=click.Path(dir_okay=False), help="Write the state at --at (.ttl merged view, .trig graphs).")
@click.option("--foxglove", type=click.Path(dir_okay=False),
              help="Write an MCAP for Foxglove/Lichtblick: beliefs in 3D, frames, images, log, plots.")
@click.option("--triples-json", type=click.Path(dir_okay=False),
              help="Write every message as JSON (triples as N-Triples terms) with JSON schemas.")
@click.option("--digests", is_flag=True, help="Check every recorded digest against the rebuilt state at its vv.")
@click.option("--recover", is_flag=True, help="Rewrite a torn recording as a complete file (needs -o).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Output of --recover.")
def inspect(file: str, request: tuple[str, ...], at: str | None, as_json: bool, timeline: str | None,
            diff: tuple[str, str] | None, turtle: str | None, foxglove: str | None, triples_json: str | None,
            digests: bool, recover: bool, output: str | None) -> None:
    """Summarise, picture, diff, export or query a recording offline.

    \b
    pmk inspect logs/run.mcap                      summary
    pmk inspect logs/run.mcap --at 12.5 query spatial subject=wineglass01
    pmk inspect logs/run.mcap --diff 5 end         what changed from 5 s to the end
    pmk inspect logs/run.mcap --diff yumi tiago    what yumi knew that tiago did not (at --at)
    """
    try:
        _inspect(file, request, at, as_json, timeline, diff, turtle, (foxglove, triples_json), digests, recover, output)
    except PmkError as exc:
        raise click.ClickException(str(exc)) from None


def _inspect(file, request, at, as_json, timeline, diff, turtle, exports, digests, recover, output) -> None:
    from rich.console import Console

    from pmk_net.recording import inspect as ops
    from pmk_net.recording.load import Recording
    from pmk_net.recording.rebuild import state_at

    console = Console()
    if recover:
        if not output:
            raise click.UsageError("--recover needs -o FIXED.mcap")
        from pmk_net.recording.mcapio import recover as do_recover
        report = do_recover(file, output)
        click.echo(f"recovered {report.messages} messages of {file} to {output}"
                   + (f" (torn tail: {report.error})" if report.error else " (the file was whole)"))
        return
    if request and request[0] == "query" and len(request) >= 2 and not (timeline or diff or turtle or any(exports)
                                                                        or digests):
        fast = ops.ask_from_checkpoint(file, at, request[1], ops.parse_args(request[2:]))
        if fast is not None:  # from the last checkpoint before --at (docs/recording.md)
            _show_answer(fast[0], (fast[1] - fast[2]) / 1e9, request, console, as_json)
            return
    rec = Recording.load(file, progress=_progress("reading"))
    t = ops.parse_at(at, rec)
    did = False
    if request:
        _query(rec, t, request, console, as_json)
        did = True
    if diff:
        d = ops.diff(ops.state_for(rec, diff[0], t), ops.state_for(rec, diff[1], t))
        click.echo("\n".join(d.lines()) if d else "no difference")
        did = True
    if turtle:
        from pmk_net.knowledge.ontology import functional_properties
        fmt = ops.write_rdf(state_at(rec, t), turtle, functional_properties())
        click.echo(f"wrote the state at {(t - rec.start) / 1e9:.3f} s to {turtle} ({fmt})")
        did = True
    if timeline:
        from pmk_net.recording.timeline import draw
        draw(rec, timeline)
        click.echo(f"wrote the timeline to {timeline}")
        did = True
    foxglove, triples_json = exports
    if foxglove:
        from pmk_net.recording.foxglove import export as fox
        done = fox(rec, foxglove)
        scenes = ", ".join(f"{topic} {len(b.things)} things" for topic, b in sorted(done.scenes.items()))
        click.echo(f"wrote the Foxglove view to {foxglove} ({done.frames} camera frames; at the end: {scenes})")
        did = True
    if triples_json:
        from pmk_net.recording.triples_json import export
        n = export(rec, triples_json)
        click.echo(f"wrote {n} JSON messages to {triples_json}")
        did = True
    if digests:
        _check_digests(rec, console)
        did = True
    if not did and at is not None:
        _state(rec, t, console, as_json)
    elif not did:
        _summary(rec, console, as_json)


def _state(rec, t: int, console, as_json: bool) -> None:
    """The state at ``t``: each writer's seq, hash and size, and whose digests agree with it."""
    from pmk_net.recording.rebuild import state_at
    state, digests = state_at(rec, t), rec.digests_at(t)
    hashes, vv = state.hashes(), state.vv()
    out = {"at_s": (t - rec.start) / 1e9, "vv": vv, "hashes": hashes,
           "triples": {w: len(g.triples) for w, g in sorted(state.writers.items())},
           "digests_agree": {a: (g.vv == vv and g.hashes == hashes) for a, g in sorted(digests.items())}}
    if as_json:
        click.echo(json.dumps(out, indent=1))
        return
    console.print(f"state at {out['at_s']:.3f} s: vv {vv}")
    for w, n in out["triples"].items():
        console.print(f"  {w:12s} {n:7d} triples  hash {hashes.get(w, '-')[:16]}…")
    for a, ok in out["digests_agree"].items():
        console.print(f"  last digest of {a}: {'agrees' if ok else 'differs (another vv, or behind)'}")


def _summary(rec, console, as_json: bool) -> None:
    from pmk_net.recording.summary import render, summarise
    s = summarise(rec)
    if as_json:
        click.echo(json.dumps(s, indent=1, default=str))
    else:
        render(s, console)


def _query(rec, t: int, request: tuple[str, ...], console, as_json: bool) -> None:
    from pmk_net.recording import inspect as ops
    from pmk_net.recording.rebuild import state_at

    if request[0] != "query" or len(request) < 2:
        raise click.UsageError("expected: query PREDICATE key=value ...")
    result = ops.ask(state_at(rec, t), request[1], ops.parse_args(request[2:]))
    _show_answer(result, (t - rec.start) / 1e9, request, console, as_json)


def _show_answer(result: dict, at_s: float, request: tuple[str, ...], console, as_json: bool) -> None:
    result["at_s"] = at_s
    if as_json:
        click.echo(json.dumps(result, indent=1, default=str))
        return
    console.print(f"[bold]{request[1]}[/] at {result['at_s']:.3f} s, vv {result['vv']}")
    for a in result["answers"]:
        console.print(f"  {a}")
    for line in result["explanation"]:
        console.print(f"  [dim]{line}[/]")


def _check_digests(rec, console) -> None:
    from pmk_net.recording.rebuild import state_at_vv
    bad = 0
    for log_time, g in rec.digests:
        try:
            ok = state_at_vv(rec, g.vv).hashes() == g.hashes
        except LookupError as exc:
            ok, why = False, str(exc)
        else:
            why = "hashes differ"
        if not ok:
            bad += 1
            console.print(f"  {(log_time - rec.start) / 1e9:9.3f} s  digest of {g.agent}: {why}")
    console.print(f"{len(rec.digests) - bad} of {len(rec.digests)} digests agree with the rebuilt state")
    if bad:
        raise click.exceptions.Exit(1)
