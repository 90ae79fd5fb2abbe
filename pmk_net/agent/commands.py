"""``pmk agent``, ``pmk query`` and ``pmk world``.

    pmk agent planner --connect tcp/127.0.0.1:7447
    pmk query '*' sparql 'query=ASK { ?s ?p ?o }'
    pmk query yumi placement-region artifact=wineglass01 --json
    pmk world --stats
"""

from __future__ import annotations

import json
import sys
from typing import Any

import click

from pmk_net.cliopts import stop_event, world_options
from pmk_net.errors import PmkError

__all__ = ["agent", "query", "world"]


@click.command()
@click.argument("name")
@world_options
@click.option("--digest-period", type=float, default=1.0, show_default=True, help="Seconds between digests.")
def agent(name: str, world: str, zenoh_opts: Any, digest_period: float) -> None:
    """Run knowledge agent NAME (no robot): replicate the world and answer queries until
    SIGINT or SIGTERM."""
    from pmk_net.agent.runtime import Agent
    from pmk_net.vocab import check_name

    try:
        check_name("agent", name)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="NAME") from exc
    stop = stop_event()
    try:
        with Agent(world, name, zenoh_opts, digest_period=digest_period) as a:
            click.echo(f"agent {name} joined world {world} (zenoh {a.link.zid}) at vv {a.vv()}", err=True)
            while not stop.wait(0.5):
                pass
            click.echo(f"agent {name} stopping", err=True)
    except PmkError as exc:
        raise click.ClickException(str(exc)) from None


def _parse_args(pairs: tuple[str, ...]) -> dict[str, str]:
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise click.BadParameter(f"expected key=value, got {pair!r}", param_hint="ARGS")
        out[key] = value
    return out


def _cell(value: Any, world: str) -> str:
    from pmk_net.vocab import local_id

    if isinstance(value, str):
        return local_id(world, value)
    if isinstance(value, list):
        return ", ".join(_cell(v, world) for v in value)
    if isinstance(value, dict):
        return json.dumps(value, default=str)
    return str(value)


def _print_reply(console: Any, world: str, answered: Any) -> None:
    from rich.table import Table

    if answered.error is not None:
        console.print(f"[red]{answered.agent}: {answered.error.error}[/red]: {answered.error.message}")
        return
    r = answered.reply
    cols: list[str] = []
    for row in r.answers:
        for k in (row if isinstance(row, dict) else {"answer": row}):
            if k not in cols:
                cols.append(k)
    vv = ", ".join(f"{w}:{s}" for w, s in r.vv.items())
    console.print(f"[bold]{r.agent}[/bold] · {r.predicate} · {len(r.answers)} answer(s) · vv {vv or '{}'}")
    table = Table()
    for c in cols:
        table.add_column(c)
    for row in r.answers:
        row = row if isinstance(row, dict) else {"answer": row}
        table.add_row(*(_cell(row.get(c, ""), world) for c in cols))
    console.print(table)
    for line in r.explanation:
        console.print(f"  [dim]{line}[/dim]")


@click.command()
@click.argument("target")
@click.argument("predicate")
@click.argument("args", nargs=-1)
@world_options
@click.option("--json", "as_json", is_flag=True, help="Print the replies as JSON.")
@click.option("--timeout", type=float, default=5.0, show_default=True, help="Seconds to wait for replies.")
def query(target: str, predicate: str, args: tuple[str, ...], world: str, zenoh_opts: Any,
          as_json: bool, timeout: float) -> None:
    """Ask agent TARGET (or '*' for every agent) PREDICATE with ARGS given as key=value."""
    from rich.console import Console

    from pmk_net.transport.client import Client

    try:
        from pmk_net.transport import keys
        keys.query(world, target, predicate)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from exc
    try:
        with Client(world, zenoh_opts) as c:
            replies = c.query(target, predicate, _parse_args(args), timeout=timeout)
    except PmkError as exc:
        raise click.ClickException(str(exc)) from None
    if as_json:
        click.echo(json.dumps([{"agent": a.agent, **({"reply": a.reply.to_wire()} if a.reply else
                                                    {"error": a.error.to_wire()})} for a in replies],
                              default=str, indent=2))
    else:
        console = Console()
        for a in replies:
            _print_reply(console, world, a)
    if not replies:
        click.echo(f"no agent answered {predicate} within {timeout} s", err=True)
        sys.exit(1)
    if all(a.error is not None for a in replies):
        sys.exit(2)


def world_report(members: list[str], digests: dict[str, Any]) -> dict[str, Any]:
    """Members, their version vectors, writers whose authors departed, and whether digests agree."""
    writers = sorted({w for d in digests.values() for w in d.vv})
    rows = []
    for name in sorted(set(members) | set(digests)):
        d = digests.get(name)
        rows.append({"agent": name, "alive": name in members, "vv": d.vv if d else None,
                     "ontology": d.ontology[:12] if d else None})
    states = {(json.dumps(d.vv, sort_keys=True), json.dumps(d.hashes, sort_keys=True)) for d in digests.values()}
    conflicts = []
    for w in writers:
        by_seq: dict[int, set[str]] = {}
        for d in digests.values():
            if w in d.vv:
                by_seq.setdefault(d.vv[w], set()).add(d.hashes.get(w, ""))
        conflicts += [f"{w}@{seq}" for seq, hs in by_seq.items() if len(hs) > 1]
    return {"members": rows, "writers": writers, "departed": [w for w in writers if w not in members],
            "agree": len(states) <= 1 and bool(digests), "conflicts": conflicts,
            "ontologies": sorted({d.ontology for d in digests.values()})}


@click.command()
@world_options
@click.option("--stats", "with_stats", is_flag=True, help="Also ask every agent for its statistics.")
@click.option("--wait", type=float, default=1.5, show_default=True, help="Seconds to listen for digests.")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
def world(world: str, zenoh_opts: Any, with_stats: bool, wait: float, as_json: bool) -> None:
    """List the world's members, their version vectors, and whether their digests agree."""
    from pmk_net.transport.client import Client

    try:
        with Client(world, zenoh_opts) as c:
            members = c.members()
            digests = c.digests(expect=set(members), wait=wait)
            stats = {a.agent: a.reply.answers[0] for a in c.query("*", "stats") if a.reply} if with_stats else {}
    except PmkError as exc:
        raise click.ClickException(str(exc)) from None
    report = world_report(members, digests)
    if with_stats:
        report["stats"] = stats
    if as_json:
        click.echo(json.dumps(report, indent=2, default=str))
        return
    _print_world(world, report)


def _print_world(world: str, report: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    table = Table(title=f"world {world}", title_justify="left")
    for col in ("agent", "state", "version vector", "ontology"):
        table.add_column(col)
    for row in report["members"]:
        state = "alive" if row["alive"] else "[yellow]departed (its knowledge stays)[/yellow]"
        vv = ", ".join(f"{w}:{s}" for w, s in (row["vv"] or {}).items()) or "—"
        table.add_row(row["agent"], state, vv, row["ontology"] or "—")
    for w in report["departed"]:
        if not any(r["agent"] == w for r in report["members"]):
            table.add_row(w, "[yellow]departed (its knowledge stays)[/yellow]", "—", "—")
    console.print(table)
    if not report["members"] and not report["departed"]:
        console.print(f"no agent of world {world} was heard from")
    elif report["agree"]:
        console.print("[green]all digests agree[/green]")
    else:
        console.print("[red]digests differ[/red]" + (f": conflicting hashes at {', '.join(report['conflicts'])}"
                                                     if report["conflicts"] else " (some replicas are behind)"))
    for name, s in report.get("stats", {}).items():
        rejected = ", ".join(f"{k}={v}" for k, v in s.get("rejected", {}).items()) or "none"
        console.print(f"{name}: {s.get('triples', 0)} triples; rejected: {rejected}")
