"""The picture of a run: deltas per agent over time, the queries each agent answered, digests,
and when agents joined and left (``pmk inspect FILE --timeline out.png``)."""

from __future__ import annotations

from pathlib import Path

from pmk_net.recording.load import Recording

__all__ = ["draw"]


def _lanes(rec: Recording) -> list[str]:
    return rec.agents()


def _presence(rec: Recording, agent: str, end_s: float) -> list[tuple[float, float]]:
    """Spans (start, length) in seconds during which ``agent``'s liveliness token was present."""
    spans, since = [], None
    for m in rec.membership:
        if m.agent != agent:
            continue
        t = (m.log_time - rec.start) / 1e9
        if m.alive and since is None:
            since = t
        elif not m.alive and since is not None:
            spans.append((since, t - since))
            since = None
    if since is not None:
        spans.append((since, end_s - since))
    return spans


def draw(rec: Recording, path: str | Path, *, bins: int = 60) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lanes = _lanes(rec)
    end_s = max((rec.end - rec.start) / 1e9, 1e-3)
    fig, (rate, events) = plt.subplots(2, 1, sharex=True, figsize=(11, 2.2 + 0.55 * max(len(lanes), 1) + 2.4),
                                       gridspec_kw={"height_ratios": [2.4, 0.55 * max(len(lanes), 1) + 0.6]})
    colours = {a: plt.cm.tab10(i % 10) for i, a in enumerate(lanes)}
    width = end_s / bins
    for writer, items in sorted(rec.deltas.items()):
        times = [(t - rec.start) / 1e9 for t, _ in items]
        rate.hist(times, bins=bins, range=(0, end_s), histtype="step", linewidth=1.6,
                  color=colours[writer], label=f"{writer} ({len(items)} deltas)")
    rate.set_ylabel(f"deltas per {width:.3g} s")
    rate.set_title(f"{Path(rec.path).name} — world {rec.world}: {len(rec.entries)} messages, "
                   f"{sum(len(v) for v in rec.deltas.values())} deltas, {len(rec.answers)} answers, "
                   f"{len(rec.rejected)} rejected")
    if rec.deltas:
        rate.legend(loc="upper right", fontsize="small")
    _events(rec, events, lanes, colours, end_s)
    events.set_xlabel("time since the recording started (s)")
    events.set_xlim(0, end_s * 1.01)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _events(rec: Recording, ax, lanes: list[str], colours: dict, end_s: float) -> None:
    row = {a: i for i, a in enumerate(lanes)}
    for a in lanes:
        spans = _presence(rec, a, end_s)
        if spans:
            ax.broken_barh(spans, (row[a] - 0.4, 0.8), facecolors=(*colours[a][:3], 0.15),
                           edgecolors=(*colours[a][:3], 0.5))
    for writer, items in rec.deltas.items():
        xs = [(t - rec.start) / 1e9 for t, _ in items]
        sizes = [60 + 4 * min(len(d.add) + len(d.remove), 60) for _, d in items]  # taller: more triples
        ax.scatter(xs, [row[writer]] * len(xs), s=sizes, marker="|", color=colours[writer], linewidths=1.4,
                   label="delta" if writer == min(rec.deltas) else None)
    dg = [((t - rec.start) / 1e9, row[g.agent]) for t, g in rec.digests if g.agent in row]
    if dg:
        ax.scatter(*zip(*dg), marker="o", s=12, facecolors="none", edgecolors="grey", label="digest")
    ok = [((t - rec.start) / 1e9, row[a.agent] + 0.25) for t, a in rec.answers if a.agent in row and not a.error]
    bad = [((t - rec.start) / 1e9, row[a.agent] + 0.25) for t, a in rec.answers if a.agent in row and a.error]
    if ok:
        ax.scatter(*zip(*ok), marker="D", s=22, color="black", label="query answered")
    if bad:
        ax.scatter(*zip(*bad), marker="X", s=40, color="red", label="query refused")
    for alive, marker, colour, label in ((True, "^", "green", "joined"), (False, "v", "firebrick", "left")):
        pts = [((m.log_time - rec.start) / 1e9, row[m.agent] - 0.3) for m in rec.membership
               if m.agent in row and m.alive == alive]
        if pts:
            ax.scatter(*zip(*pts), marker=marker, s=40, color=colour, label=label)
    rj = [(r.log_time - rec.start) / 1e9 for r in rec.rejected]
    if rj:
        ax.scatter(rj, [-0.8] * len(rj), marker="x", color="red", label="rejected message")
    ax.set_yticks(range(len(lanes)), lanes)
    ax.set_ylim(-1.4, max(len(lanes) - 0.4, 0.6))
    ax.set_ylabel("agent")
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="lower left", fontsize="x-small", ncol=7)  # the row below the lanes is free
