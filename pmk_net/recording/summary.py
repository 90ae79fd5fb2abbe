"""What a recording holds, at a glance: agents, channels, counts, time span, seq gaps, rejected
messages, membership changes — as a plain dict (``pmk inspect FILE --json``) or rich tables."""

from __future__ import annotations

from collections import Counter
from typing import Any

from pmk_net.recording.load import Recording

__all__ = ["summarise", "seq_gaps", "render"]


def seq_gaps(seqs: list[int]) -> list[tuple[int, int]]:
    """Inclusive ranges of seqs missing from 1 to the highest one seen.

    >>> seq_gaps([1, 2, 5, 3, 9])
    [(4, 4), (6, 8)]
    """
    seen = sorted(set(seqs))
    gaps, expect = [], 1
    for s in seen:
        if s > expect:
            gaps.append((expect, s - 1))
        expect = s + 1
    return gaps


def summarise(rec: Recording) -> dict[str, Any]:
    channels = Counter(e.key for e in rec.entries)
    writers = {}
    for writer, items in sorted(rec.deltas.items()):
        seqs = [d.seq for _, d in items]
        writers[writer] = {
            "deltas": len(items), "first_seq": min(seqs), "last_seq": max(seqs),
            "duplicates": len(seqs) - len(set(seqs)), "gaps": seq_gaps(seqs),
            "triples_added": sum(len(d.add) for _, d in items),
            "triples_removed": sum(len(d.remove) for _, d in items),
        }
    rejected = Counter(r.reason for r in rec.rejected)
    return {
        "file": rec.path, "world": rec.world, "complete": rec.report.complete,
        "torn": rec.report.error, "messages": len(rec.entries),
        "start_ns": rec.start, "end_ns": rec.end, "duration_s": (rec.end - rec.start) / 1e9,
        "agents": rec.agents(), "writers": writers,
        "digests": dict(Counter(g.agent for _, g in rec.digests)),
        "answers": dict(Counter(f"{a.agent}/{a.predicate}" + (" (error)" if a.error else "")
                                for _, a in rec.answers)),
        "membership": [{"t_s": (m.log_time - rec.start) / 1e9, "agent": m.agent,
                        "alive": m.alive} for m in rec.membership],
        "channels": dict(sorted(channels.items())),
        "rejected": len(rec.rejected), "rejected_reasons": dict(rejected.most_common(20)),
        "other_messages": rec.others,
    }


def render(summary: dict[str, Any], console: Any) -> None:
    """Print ``summary`` as rich tables on ``console``."""
    from rich.table import Table

    if summary["complete"]:
        state = "complete"
    elif summary["torn"]:
        state = f"TORN ({summary['torn']}) — read up to the last whole chunk"
    else:
        state = "OPEN (no footer: still being written, or its writer was killed) — read up to the last flushed chunk"
    console.print(f"[bold]{summary['file']}[/]  world [cyan]{summary['world']}[/]  {summary['messages']} messages "
                  f"over {summary['duration_s']:.3f} s  {state}")
    console.print(f"agents: {', '.join(summary['agents']) or '(none)'}")
    t = Table("writer", "deltas", "seqs", "gaps", "dups", "+triples", "-triples", title="deltas")
    for w, s in summary["writers"].items():
        gaps = ", ".join(f"{a}-{b}" if a != b else str(a) for a, b in s["gaps"]) or "none"
        t.add_row(w, str(s["deltas"]), f"{s['first_seq']}..{s['last_seq']}", gaps, str(s["duplicates"]),
                  str(s["triples_added"]), str(s["triples_removed"]))
    console.print(t)
    c = Table("channel", "messages", title="channels")
    for key, n in summary["channels"].items():
        c.add_row(key, str(n))
    console.print(c)
    if summary["answers"]:
        console.print("answers: " + ", ".join(f"{k} ×{n}" for k, n in summary["answers"].items()))
    for m in summary["membership"]:
        console.print(f"  {m['t_s']:9.3f} s  {m['agent']} {'joined' if m['alive'] else 'left'}")
    console.print(f"rejected: {summary['rejected']}")
    for reason, n in summary["rejected_reasons"].items():
        console.print(f"  ×{n}  {reason}")
