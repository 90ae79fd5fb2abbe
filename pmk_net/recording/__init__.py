"""MCAP recording, replay and offline inspection of a world's knowledge traffic (docs/recording.md).

    format.py    how keys map to channels; the liveliness record
    mcapio.py    the chunked zstd writer, the torn-tail-tolerant reader, recovery
    recorder.py  tap -> queue -> writer, for ``pmk record``
    wiredelta.py deltas in wire form, validated by the codec with a memory
    load.py      a recording sorted into deltas, digests, answers, membership, rejected
    rebuild.py   the knowledge state at any time or version vector
    inspect.py   times, diffs, RDF export, predicates asked of a rebuilt state
    summary.py, timeline.py   what ``pmk inspect`` prints and draws
    foxglove.py  the export for Foxglove (built by pmk_net/view/ from the traffic)
    triples_json.py  the export of every message as JSON triples
    replay.py    putting a recording back on a world
    synthetic.py a load generator for benchmarks
    commands.py  ``pmk record``, ``pmk replay``, ``pmk inspect``

Nothing here imports zenoh: the tap and the replay publisher are in ``pmk_net.transport.tap``.
"""
