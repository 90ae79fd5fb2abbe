"""The deployment's zenoh settings and the shared flags (issue 13): what each mode's config says,
that every networked command honours --mode, --listen and --connect or refuses them with a clear
error before it opens anything, and that a lab's flags reach its router."""

from __future__ import annotations

import doctest
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from pmk_net.cli import cli
from pmk_net.cliopts import DEFAULT_ROUTER, world_options
from pmk_net.transport import access, config, router
from pmk_net.transport.config import (BLOCK_WAIT_BEFORE_CLOSE_US, CLIENT_CONNECT_TIMEOUT_MS, CONNECT_RETRY,
                                      ROUTER_WAIT_BEFORE_CLOSE_US, ZenohOptions, file_mode, zenoh_config)

DEPLOYMENT = Path(__file__).resolve().parents[2] / "docs" / "deployment"
WAIT = "transport/link/tx/queue/congestion_control/block/wait_before_close"


@pytest.mark.parametrize("module", [config, access, router])
def test_the_transport_docstring_examples_run(module):
    assert doctest.testmod(module).failed == 0


def _get(cfg, key):
    return json.loads(cfg.get_json(key))


def test_each_mode_gets_the_settings_the_deployment_page_gives():
    client = zenoh_config(ZenohOptions(mode="client", connect=(DEFAULT_ROUTER,)))
    assert _get(client, "connect/timeout_ms") == CLIENT_CONNECT_TIMEOUT_MS
    assert _get(client, "connect/exit_on_failure") is True
    assert _get(client, "scouting/gossip/enabled") is False
    assert _get(client, WAIT) == BLOCK_WAIT_BEFORE_CLOSE_US
    listen = _get(client, "listen/endpoints")  # zenoh's default: a map by mode, a client's empty
    assert (listen.get("client") if isinstance(listen, dict) else listen) in ([], None)
    routr = zenoh_config(ZenohOptions(mode="router", listen=("tcp/127.0.0.1:7447",), connect=("tcp/127.0.0.1:7448",)))
    assert _get(routr, "connect/timeout_ms") == -1 and _get(routr, "connect/exit_on_failure") is False
    assert _get(routr, WAIT) == ROUTER_WAIT_BEFORE_CLOSE_US < BLOCK_WAIT_BEFORE_CLOSE_US
    assert _get(routr, "scouting/gossip/enabled") is False
    assert _get(routr, "connect/retry") == CONNECT_RETRY
    assert _get(routr, "connect/endpoints") == ["tcp/127.0.0.1:7448"]
    peer = zenoh_config(ZenohOptions())
    assert _get(peer, "scouting/gossip/enabled") is True and _get(peer, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    for cfg in (client, routr, peer):
        assert _get(cfg, "scouting/multicast/enabled") is False


def test_a_config_file_names_its_mode_or_not(tmp_path):
    named, bare = tmp_path / "r.json5", tmp_path / "b.json5"
    named.write_text('{ mode: "router", scouting: { multicast: { enabled: false } } }')
    bare.write_text("{ scouting: { multicast: { enabled: false } } }")
    assert file_mode(str(named)) == "router" and file_mode(str(bare)) is None
    with pytest.raises(FileNotFoundError):
        file_mode(str(tmp_path / "missing.json5"))
    broken = tmp_path / "x.json5"
    broken.write_text("{ mode: ")
    with pytest.raises(ValueError, match="x.json5"):
        zenoh_config(ZenohOptions(config_file=str(broken)))


@pytest.mark.parametrize("name", sorted(p.name for p in DEPLOYMENT.glob("*.json5")))
def test_the_deployment_pages_config_files_load_with_the_keys_the_page_explains(name):
    path = DEPLOYMENT / name
    cfg = zenoh_config(ZenohOptions(mode=file_mode(str(path)) or "client", config_file=str(path)))
    assert _get(cfg, "scouting/multicast/enabled") is False, name
    assert _get(cfg, "transport/link/tx/lease") >= 1000, name
    assert _get(cfg, "connect/exit_on_failure") in (True, False), name  # set explicitly, not left to the mode
    assert _get(cfg, "connect/timeout_ms") != 0, name


def test_the_deployment_page_ships_a_router_a_base_station_and_a_client():
    modes = sorted(file_mode(str(p)) for p in DEPLOYMENT.glob("*.json5"))
    assert modes == ["client", "router", "router"], modes


# --- the shared flags -------------------------------------------------------------------------------
def _run(*args: str):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def test_a_client_with_no_connect_flag_connects_to_its_hosts_router(tmp_path):
    import click

    seen = {}

    @click.command()
    @world_options
    def probe(world, zenoh_opts):
        seen["opts"] = zenoh_opts

    assert CliRunner().invoke(probe, []).exit_code == 0
    assert seen["opts"].mode == "client" and seen["opts"].connect == (DEFAULT_ROUTER,)
    assert CliRunner().invoke(probe, ["--mode", "peer", "--listen", "tcp/127.0.0.1:9"]).exit_code == 0
    assert seen["opts"].mode == "peer" and seen["opts"].connect == () and seen["opts"].listen == ("tcp/127.0.0.1:9",)
    # told where to listen and nothing else: a peer others connect to (a seed), as before
    assert CliRunner().invoke(probe, ["--listen", "tcp/127.0.0.1:9"]).exit_code == 0
    assert seen["opts"].mode == "peer" and seen["opts"].connect == ()
    # a client that listens too, when asked for: zenoh honours it
    assert CliRunner().invoke(probe, ["--mode", "client", "--listen", "tcp/127.0.0.1:9"]).exit_code == 0
    assert seen["opts"].mode == "client" and seen["opts"].connect == (DEFAULT_ROUTER,)
    named = tmp_path / "r.json5"
    named.write_text('{ mode: "router" }')
    assert CliRunner().invoke(probe, ["--config", str(named)]).exit_code == 0
    assert seen["opts"].mode == "router" and seen["opts"].connect == ()  # the file decides


@pytest.mark.parametrize("argv, says", [
    (["demo", "serve-wine", "--mode", "peer"], "--mode peer is not possible here: a lab runs a router"),
    (["up", "--mode", "router"], "--mode router is not possible here: a lab runs a router"),
    (["router", "--mode", "client"], "--mode client is not possible here: pmk router is a router"),
    (["router", "--users", __file__], "access control needs both --users"),
    (["agent", "a", "--connect", "127.0.0.1:7447"], "is not of the form tcp/HOST:PORT"),
    (["query", "*", "stats", "--auth", "BAD_AUTH_FILE"], "expected one line 'user:password'"),
    (["world", "--config", "/nonexistent.json5"], "does not exist"),
])
def test_a_flag_a_command_cannot_honour_is_refused_before_anything_opens(argv, says, tmp_path):
    bad = tmp_path / "auth.txt"
    bad.write_text("a user with no password\n")
    res = CliRunner().invoke(cli, [str(bad) if a == "BAD_AUTH_FILE" else a for a in argv])
    assert res.exit_code == 2, (res.exit_code, res.output)
    assert says in res.output, res.output
    assert "Traceback" not in res.output


class _Started(Exception):
    pass


def test_pmk_up_gives_its_listen_and_connect_to_the_labs_router(monkeypatch, tmp_path):
    from pmk_net.lab import up

    got = {}

    def start_lab(sup, **kw):
        got.update(kw)
        raise _Started

    monkeypatch.setattr(up, "start_lab", start_lab)
    with pytest.raises(_Started):
        _run("up", "--logs", str(tmp_path), "--port", "7000", "--listen", "tcp/0.0.0.0:7447",
             "--connect", "tcp/198.18.0.1:7447", "--world", "lab1")
    r = got["router"]
    assert r[:3] == ["router", "--world", "lab1"]
    assert _pairs(r, "--listen") == ["tcp/127.0.0.1:7000", "tcp/0.0.0.0:7447"]
    assert _pairs(r, "--connect") == ["tcp/198.18.0.1:7447"]
    # every other process is a client of the router's loopback endpoint, and nothing else
    assert got["peer"] == ["--world", "lab1", "--mode", "client", "--connect", "tcp/127.0.0.1:7000"]


def test_pmk_demo_gives_its_flags_to_the_labs_router_too(monkeypatch, tmp_path):
    from pmk_net.lab import demo

    got = {}

    def start_lab(sup, **kw):
        got.update(kw)
        raise _Started

    monkeypatch.setattr(demo, "start_lab", start_lab)
    cfg = tmp_path / "router.json5"
    cfg.write_text('{ mode: "router", scouting: { multicast: { enabled: false } } }')
    with pytest.raises(_Started):
        _run("demo", "serve-wine", "--logs", str(tmp_path), "--listen", "tcp/0.0.0.0:7447", "--config", str(cfg))
    r = got["router"]
    assert _pairs(r, "--listen")[1:] == ["tcp/0.0.0.0:7447"] and _pairs(r, "--config") == [str(cfg)]
    seed = _pairs(r, "--listen")[0]
    assert seed.startswith("tcp/127.0.0.1:") and got["peer"][-2:] == ["--connect", seed]


def _pairs(argv: list[str], flag: str) -> list[str]:
    return [argv[i + 1] for i, a in enumerate(argv) if a == flag]
