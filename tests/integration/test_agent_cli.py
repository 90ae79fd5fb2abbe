"""``pmk agent``, ``pmk query`` and ``pmk world`` as a user runs them, in real processes."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from pmk_net.vocab import PMK, individual


def _pmk(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pmk_net.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.slow
def test_cli_agent_query_and_world(spawn, world, seed_endpoint):
    writer, keeper = spawn("writer"), spawn("keeper")
    seq = writer.cmd("assert", add=[[individual(world, "plate4"), str(PMK.mass), 0.75]])["seq"]
    flags = ["--world", world, "--connect", seed_endpoint]
    q_flags = [*flags, "--timeout", "20"]
    proc = subprocess.Popen([sys.executable, "-m", "pmk_net.cli", "agent", "service", *flags],
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        assert "agent service joined world" in line, line
        writer.cmd("wait_alive", agents=["service"])
        query = f"query=SELECT ?m WHERE {{ <{individual(world, 'plate4')}> <{PMK.mass}> ?m }}"
        out = _pmk("query", "*", "sparql", query, "--json", *q_flags)
        assert out.returncode == 0, out.stderr
        replies = {r["agent"]: r["reply"] for r in json.loads(out.stdout)}
        assert set(replies) == {"writer", "keeper", "service"}
        assert all(r["answers"] == [{"m": 0.75}] and r["vv"]["writer"] == seq for r in replies.values())
        table = _pmk("query", "service", "sparql", query, *q_flags)
        assert table.returncode == 0 and "0.75" in table.stdout
        bad = _pmk("query", "service", "no-such", *q_flags)
        assert bad.returncode == 2 and "unknown_predicate" in bad.stdout
        report = json.loads(_pmk("world", "--stats", "--json", *flags).stdout)
        assert {m["agent"] for m in report["members"] if m["alive"]} == {"writer", "keeper", "service"}
        assert report["agree"] is True and report["stats"]["service"]["vv"] == {"writer": seq}
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(20) == 0  # SIGTERM closes the session and exits cleanly
        proc.stderr.close()
    # gone, the service is no member; it never wrote, so it leaves no graph behind
    report = json.loads(_pmk("world", "--json", *flags).stdout)
    assert [m["agent"] for m in report["members"]] == ["keeper", "writer"]
    # the writer departs; its graph stays with the keeper and is shown as a departed agent's
    writer.close()
    keeper.cmd("wait_departed", agent="writer", timeout=5)
    report = json.loads(_pmk("world", "--json", *flags).stdout)
    assert report["departed"] == ["writer"] and report["agree"] is True
    assert [m["agent"] for m in report["members"]] == ["keeper"]
    assert report["members"][0]["vv"] == {"writer": seq}
    text = _pmk("world", *flags).stdout
    assert "departed" in text and "writer" in text


def test_cli_agent_on_a_taken_endpoint_fails_clearly(world, seed_endpoint):
    out = _pmk("agent", "dup", "--world", world, "--listen", seed_endpoint)
    assert out.returncode == 1
    assert "cannot open a zenoh peer session" in out.stderr and "in use" in out.stderr
    assert "Traceback" not in out.stderr
