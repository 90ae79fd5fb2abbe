"""Recording real agents over real zenoh: `pmk record` in its own process, rebuilt offline at the
end and at an intermediate time, replayed into fresh agents, and cut by kill -9."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader

from pmk_net.recording.load import Recording
from pmk_net.recording.mcapio import read_all
from pmk_net.recording.rebuild import state_at, state_at_vv
from pmk_net.vocab import PMK, individual
from pmk_net.wire.codec import MOD, decode_triple, hex256, triple_hash

PMK_CMD = [sys.executable, "-m", "pmk_net.cli"]
LOGS = Path(__file__).resolve().parents[2] / "logs"


class RecorderProc:
    def __init__(self, world: str, connect: str, out: Path, *extra: str) -> None:
        self.out = out
        self.proc = subprocess.Popen([*PMK_CMD, "record", "--world", world, "--connect", connect,
                                      "-o", str(out), *extra], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()  # blocks until the tap is declared
        assert line.startswith("recording world"), (line, self.proc.stderr.read() if self.proc.poll() else "")

    def stop(self, sig: int = signal.SIGTERM) -> int:
        self.proc.send_signal(sig)
        code = self.proc.wait(20)
        self.proc.stdout.close()
        self.proc.stderr.close()
        return code


def wait_recorded(path: Path, done, timeout: float = 20.0) -> Recording:
    """Re-read the live recording (its flushed chunks) until ``done(rec)`` holds."""
    deadline = time.monotonic() + timeout
    while True:
        rec = Recording.load(path) if path.exists() and path.stat().st_size else None
        if rec is not None and done(rec):
            return rec
        if time.monotonic() > deadline:
            raise TimeoutError(f"{path} did not reach the expected content in {timeout} s")
        time.sleep(0.1)  # the recorder flushes on its own clock; nothing to wait on but the file


def has_digest(agent: str, vv: dict[str, int]):
    return lambda rec: any(g.agent == agent and g.vv == vv for _, g in rec.digests)


def iri(world, ident):
    return individual(world, ident)


def inspect(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*PMK_CMD, "inspect", *args], capture_output=True, text=True, timeout=60)


@pytest.mark.slow
def test_a_recorded_run_rebuilds_to_its_digests_and_replays_into_fresh_agents(world, seed_endpoint, spawn, tmp_path):
    out = tmp_path / "run.mcap"
    recorder = RecorderProc(world, seed_endpoint, out)
    yumi = spawn("yumi", "--digest-period", "0.2")
    tiago = spawn("tiago", "--digest-period", "0.2")
    yumi.cmd("wait_alive", agents=["tiago"])
    wait_recorded(out, lambda r: {"yumi", "tiago"} <= {g.agent for _, g in r.digests})

    glass, can = iri(world, "wineglass01"), iri(world, "can01")
    px, colour = str(PMK.positionX), str(PMK.colour)
    for i in range(5):
        yumi.cmd("assert", add=[[glass, px, 0.1 * i], [glass, colour, [f"c{i}"]]])
    tiago.cmd("assert", add=[[can, px, 0.5]])
    phase1 = {"yumi": 5, "tiago": 1}
    for a in (yumi, tiago):
        a.cmd("wait", vv=phase1)
    yumi.cmd("ask", predicate="sparql", args={"query": f"SELECT ?x WHERE {{ <{glass}> <{px}> ?x }}"})
    mid = wait_recorded(out, lambda r: has_digest("yumi", phase1)(r) and has_digest("tiago", phase1)(r))
    t1 = max(t for t, g in mid.digests if g.vv == phase1)

    tiago.cmd("assert", add=[[glass, px, 0.9]])  # a newer value of yumi's functional fact
    yumi.cmd("assert", add=[[can, colour, ["red"]]], remove=[[glass, colour, ["c0"]]])
    final_vv = {"yumi": 6, "tiago": 2}
    states = {a.name: a.cmd("wait", vv=final_vv) for a in (yumi, tiago)}
    wait_recorded(out, lambda r: has_digest("yumi", final_vv)(r) and has_digest("tiago", final_vv)(r))
    yumi.close()
    tiago.close()
    assert recorder.stop() == 0

    rec = Recording.load(out)
    assert rec.report.complete and not rec.rejected
    assert {m.agent for m in rec.membership if m.alive} >= {"yumi", "tiago"}
    assert any(a.predicate == "sparql" and a.agent == "yumi" for _, a in rec.answers)
    # at its end: the digests the agents last published, and what they said they held
    end = state_at(rec, rec.end)
    last = rec.digests_at(rec.end)
    for name in ("yumi", "tiago"):
        assert last[name].vv == end.vv() == final_vv
        assert last[name].hashes == end.hashes() == states[name]["hashes"]
    # at an intermediate time: the digests they had published by then
    at_t1 = state_at(rec, t1)
    for name, g in rec.digests_at(t1).items():
        if name in ("yumi", "tiago"):
            assert g.vv == at_t1.vv() == phase1 and g.hashes == at_t1.hashes()
    # every digest of the run agrees with the rebuild at its version vector
    for _, g in rec.digests:
        assert state_at_vv(rec, g.vv).hashes() == g.hashes
    # the mcap library's own (seeking) reader reads the whole file
    with open(out, "rb") as f:
        reader = make_reader(f)
        assert sum(1 for _ in reader.iter_messages()) == len(rec.entries)
        assert reader.get_summary().statistics.message_count == len(rec.entries)

    _check_inspect_commands(out, rec, world, t1, tmp_path)
    _replay_into_fresh_agents(out, rec, spawn, seed_endpoint, final_vv, last["yumi"].hashes)


def _check_inspect_commands(out: Path, rec: Recording, world: str, t1: int, tmp_path: Path) -> None:
    glass, px = iri(world, "wineglass01"), str(PMK.positionX)
    q = f"query=SELECT ?x WHERE {{ <{glass}> <{px}> ?x }}"
    at = f"{t1}ns"
    got = json.loads(inspect(str(out), "--at", at, "--json", "query", "sparql", q).stdout)
    held = {t[2].toPython() for t in state_at(rec, t1).union() if str(t[0]) == glass and str(t[1]) == px}
    assert held == {0.1 * i for i in range(5)}  # every value yumi asserted; the merged view shows the newest
    assert [float(next(iter(row.values()))) for row in got["answers"]] == [0.1 * 4]
    got_end = json.loads(inspect(str(out), "--json", "query", "sparql", q).stdout)
    assert [float(next(iter(r.values()))) for r in got_end["answers"]] == [0.9]  # tiago's newer value wins
    at_t1 = json.loads(inspect(str(out), "--at", at, "--json").stdout)
    assert at_t1["vv"] == {"yumi": 5, "tiago": 1} and at_t1["digests_agree"] == {"tiago": True, "yumi": True}
    summary = json.loads(inspect(str(out), "--json").stdout)
    assert summary["writers"]["yumi"]["gaps"] == [] and summary["rejected"] == 0 and summary["complete"]
    ok = inspect(str(out), "--digests")
    assert ok.returncode == 0 and f"{len(rec.digests)} of {len(rec.digests)} digests agree" in ok.stdout
    d = inspect(str(out), "--diff", at, "end")
    assert d.returncode == 0 and any(l.startswith("- ") and '"c0"' in l for l in d.stdout.splitlines())
    bad = inspect(str(out), "--at", "yesterday", "query", "sparql", q)
    assert bad.returncode != 0 and "cannot read the time" in bad.stderr
    fox = tmp_path / "fox.mcap"
    assert inspect(str(out), "--triples-json", str(fox)).returncode == 0
    with open(fox, "rb") as f:
        n = 0
        for schema, _, message in make_reader(f).iter_messages():
            jsonschema.validate(json.loads(message.data), json.loads(schema.data))
            n += 1
    assert n == len(rec.entries)
    LOGS.mkdir(exist_ok=True)
    png = LOGS / "recording-test-timeline.png"
    assert inspect(str(out), "--timeline", str(png)).returncode == 0 and png.stat().st_size > 10_000
    ttl = tmp_path / "end.trig"
    assert inspect(str(out), "--turtle", str(ttl)).returncode == 0 and glass in ttl.read_text()


def _replay_into_fresh_agents(out, rec, spawn, seed, final_vv, final_hashes) -> None:
    fresh = [spawn("fresh1"), spawn("fresh2")]
    fresh[0].cmd("wait_alive", agents=["fresh2"])
    r = subprocess.run([*PMK_CMD, "replay", str(out), "--fast", "--connect", seed,
                        "--wait-for", "fresh1", "--wait-for", "fresh2"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    for a in fresh:
        state = a.cmd("wait", vv=final_vv, timeout=20)
        assert {w: state["hashes"][w] for w in final_vv} == final_hashes
        assert {w: state["vv"][w] for w in final_vv} == final_vv


@pytest.mark.slow
def test_a_recording_cut_by_kill_9_is_recovered_up_to_its_last_flushed_chunk(world, seed_endpoint, spawn, tmp_path):
    out = tmp_path / "cut.mcap"
    recorder = RecorderProc(world, seed_endpoint, out, "--flush-every", "100", "--flush-interval", "0.2")
    yumi = spawn("yumi", "--digest-period", "5")
    wait_recorded(out, lambda r: any(g.agent == "yumi" for _, g in r.digests))  # the recorder hears yumi
    prefix = "http://example.org/bulk/"
    n = 1050
    assert yumi.cmd("bulk", n=n, prefix=prefix, timeout=60)["seq"] == n
    before = wait_recorded(out, lambda r: len(r.entries) >= 1000, timeout=30).entries
    assert recorder.stop(signal.SIGKILL) == -signal.SIGKILL

    entries, report = read_all(out)
    assert not report.complete
    # every message readable before the kill is still there: only the open chunk can be lost
    assert entries[:len(before)] == before
    rec = Recording.load(out)
    state = state_at(rec, rec.end)
    k = state.vv()["yumi"]
    assert k >= 900 and [d.seq for _, d in rec.deltas["yumi"]] == list(range(1, k + 1))  # a prefix
    expected = sum(triple_hash(decode_triple([f"{prefix}yumi/s{i}", str(PMK.mass), float(i)]))
                   for i in range(k)) % MOD
    assert state.hashes()["yumi"] == hex256(expected)

    fixed = tmp_path / "fixed.mcap"
    r = inspect("--recover", str(out), "-o", str(fixed))
    assert r.returncode == 0, r.stderr
    with open(fixed, "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == len(entries)
    again = Recording.load(fixed)
    assert again.report.complete and state_at(again, again.end).hashes() == state.hashes()
